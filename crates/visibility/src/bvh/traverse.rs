//! Traversal: any-hit (`occluded`) and nearest-hit (`intersect`), one ray or
//! a batch.

use glam::Vec3;

use super::{mt_lane, Bvh, Hit, Node4, Ray, Tri4, EMPTY, LANES, LEAF_BIT, NO_TRIANGLE, STACK_SIZE};
use crate::TraceStats;

/// `1 + 2γ₃` with `γ₃ = 3ε / (1 − 3ε)`: scaling the exit distance by it makes
/// the slab test conservative under f32 rounding (Ize 2013).
const ROBUST_EXIT: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// Smallest |direction component| used for the reciprocal: a zero
/// component becomes ±1e-30 so the reciprocal stays finite (±1e30) and the
/// slab test never sees ∞ · 0 = NaN.
const MIN_DIR_COMPONENT: f32 = 1e-30;

/// A ray prepared for slab tests: reciprocal direction and, per axis, which
/// bound row is the near plane.
struct PreparedRay {
    o: [f32; 3],
    d: [f32; 3],
    inv: [f32; 3],
    near: [usize; 3],
    far: [usize; 3],
    t_max: f32,
}

impl PreparedRay {
    #[inline(always)]
    fn new(origin: Vec3, dir: Vec3, t_max: f32) -> PreparedRay {
        let mut inv = [0.0; 3];
        let mut near = [0; 3];
        let mut far = [0; 3];
        for axis in 0..3 {
            let c = dir[axis];
            let c = if c.abs() < MIN_DIR_COMPONENT {
                MIN_DIR_COMPONENT.copysign(c)
            } else {
                c
            };
            inv[axis] = 1.0 / c;
            let negative = usize::from(inv[axis] < 0.0);
            near[axis] = 2 * axis + negative;
            far[axis] = 2 * axis + 1 - negative;
        }
        PreparedRay {
            o: origin.to_array(),
            d: dir.to_array(),
            inv,
            near,
            far,
            t_max,
        }
    }

    /// Slab test against the 4 child boxes: bit i set when the ray enters
    /// box i within `[0, t_max]`; `t_near` gets the entry distances.
    #[inline(always)]
    fn hit_children(&self, node: &Node4, t_near: &mut [f32; LANES]) -> u32 {
        let b = &node.bounds;
        let (nx, ny, nz) = (&b[self.near[0]], &b[self.near[1]], &b[self.near[2]]);
        let (fx, fy, fz) = (&b[self.far[0]], &b[self.far[1]], &b[self.far[2]]);
        let mut hit = [false; LANES];
        for i in 0..LANES {
            let t0x = (nx[i] - self.o[0]) * self.inv[0];
            let t0y = (ny[i] - self.o[1]) * self.inv[1];
            let t0z = (nz[i] - self.o[2]) * self.inv[2];
            let t1x = (fx[i] - self.o[0]) * self.inv[0];
            let t1y = (fy[i] - self.o[1]) * self.inv[1];
            let t1z = (fz[i] - self.o[2]) * self.inv[2];
            let enter = max(max(t0x, t0y), max(t0z, 0.0));
            let exit = min(min(t1x, t1y), min(t1z, self.t_max));
            t_near[i] = enter;
            hit[i] = enter <= exit * ROBUST_EXIT;
        }
        u32::from(hit[0])
            | (u32::from(hit[1]) << 1)
            | (u32::from(hit[2]) << 2)
            | (u32::from(hit[3]) << 3)
    }

    /// Möller–Trumbore on the 4 lanes of a pack: bit i set when lane i is
    /// hit at `0 < t < t_max`; `t`, `u`, `v` per lane.
    #[inline(always)]
    fn hit_pack(
        &self,
        pack: &Tri4,
        t: &mut [f32; LANES],
        u: &mut [f32; LANES],
        v: &mut [f32; LANES],
    ) -> u32 {
        let mut hit = [false; LANES];
        for i in 0..LANES {
            let v0 = [pack.v0[0][i], pack.v0[1][i], pack.v0[2][i]];
            let e1 = [pack.e1[0][i], pack.e1[1][i], pack.e1[2][i]];
            let e2 = [pack.e2[0][i], pack.e2[1][i], pack.e2[2][i]];
            let (h, ti, ui, vi) = mt_lane(self.o, self.d, v0, e1, e2, self.t_max);
            hit[i] = h;
            t[i] = ti;
            u[i] = ui;
            v[i] = vi;
        }
        u32::from(hit[0])
            | (u32::from(hit[1]) << 1)
            | (u32::from(hit[2]) << 2)
            | (u32::from(hit[3]) << 3)
    }
}

/// max that maps to one `maxps` (no NaN reaches it, see `MIN_DIR_COMPONENT`).
#[inline(always)]
fn max(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// min that maps to one `minps`.
#[inline(always)]
fn min(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

impl Bvh {
    /// True when any triangle (either face) lies on the ray at `0 < t < t_max`.
    /// Stops at the first hit found.
    #[inline]
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        let mut stats = TraceStats::default();
        self.occluded_counted(origin, dir, t_max, &mut stats)
    }

    /// [`Bvh::occluded`], adding its work to `stats`.
    pub fn occluded_counted(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_max: f32,
        stats: &mut TraceStats,
    ) -> bool {
        let ray = PreparedRay::new(origin, dir, t_max);
        stats.rays += 1;
        let mut stack = [0u32; STACK_SIZE];
        let mut sp = 0usize;
        let mut node = 0u32;
        let mut t_near = [0.0f32; LANES];
        let (mut t, mut u, mut v) = ([0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES]);
        loop {
            // test the 4 children; leaves at once, inner nodes onto the stack
            let n = &self.nodes[node as usize];
            stats.nodes_visited += 1;
            let mut mask = ray.hit_children(n, &mut t_near);
            while mask != 0 {
                let slot = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let link = n.child[slot];
                if link & LEAF_BIT != 0 {
                    stats.packs_tested += 1;
                    if ray.hit_pack(
                        &self.packs[(link & !LEAF_BIT) as usize],
                        &mut t,
                        &mut u,
                        &mut v,
                    ) != 0
                    {
                        return true;
                    }
                } else if sp < STACK_SIZE {
                    stack[sp] = link;
                    sp += 1;
                }
            }
            // next node
            if sp == 0 {
                return false;
            }
            sp -= 1;
            node = stack[sp];
        }
    }

    /// The nearest triangle (either face) on the ray at `0 < t < t_max`.
    #[inline]
    pub fn intersect(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Hit> {
        let mut stats = TraceStats::default();
        self.intersect_counted(origin, dir, t_max, &mut stats)
    }

    /// [`Bvh::intersect`], adding its work to `stats`. Children are visited
    /// nearest first and the search distance shrinks with every hit.
    pub fn intersect_counted(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_max: f32,
        stats: &mut TraceStats,
    ) -> Option<Hit> {
        let mut ray = PreparedRay::new(origin, dir, t_max);
        stats.rays += 1;
        let mut best: Option<Hit> = None;
        // stack entries carry their entry distance, to skip boxes behind the best hit
        let mut stack = [(0u32, 0.0f32); STACK_SIZE];
        let mut sp = 0usize;
        stack[0] = (0, 0.0);
        sp += 1;
        let mut t_near = [0.0f32; LANES];
        let (mut t, mut u, mut v) = ([0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES]);
        while sp > 0 {
            sp -= 1;
            let (node, entry) = stack[sp];
            if entry > ray.t_max * ROBUST_EXIT {
                continue;
            }
            let n = &self.nodes[node as usize];
            stats.nodes_visited += 1;
            let mask = ray.hit_children(n, &mut t_near);
            // order the inner children far to near so the nearest is popped first
            let mut inner = [(0u32, 0.0f32); LANES];
            let mut count = 0;
            let mut bits = mask;
            while bits != 0 {
                let slot = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let link = n.child[slot];
                if link == EMPTY {
                    continue;
                }
                if link & LEAF_BIT != 0 {
                    let pack = (link & !LEAF_BIT) as usize;
                    stats.packs_tested += 1;
                    let mut hits = ray.hit_pack(&self.packs[pack], &mut t, &mut u, &mut v);
                    while hits != 0 {
                        let lane = hits.trailing_zeros() as usize;
                        hits &= hits - 1;
                        let id = self.pack_ids[pack][lane];
                        if t[lane] < ray.t_max && id != NO_TRIANGLE {
                            ray.t_max = t[lane];
                            best = Some(Hit {
                                t: t[lane],
                                triangle: id,
                                u: u[lane],
                                v: v[lane],
                            });
                        }
                    }
                } else {
                    inner[count] = (link, t_near[slot]);
                    count += 1;
                }
            }
            inner[..count].sort_unstable_by(|a, b| b.1.total_cmp(&a.1));
            for &entry in &inner[..count] {
                if sp < STACK_SIZE {
                    stack[sp] = entry;
                    sp += 1;
                }
            }
        }
        best
    }

    /// [`Bvh::occluded`] for a batch of rays with one `t_max`; `out[i]` gets
    /// the answer for `rays[i]` (`out` must be as long as `rays`; extra
    /// entries on either side are ignored). Returns the work done.
    pub fn occluded_batch(&self, rays: &[Ray], t_max: f32, out: &mut [bool]) -> TraceStats {
        let mut stats = TraceStats::default();
        for (ray, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.occluded_counted(ray.origin, ray.dir, t_max, &mut stats);
        }
        stats
    }
}
