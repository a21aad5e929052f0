//! Traversal: any-hit (`occluded`) and nearest-hit (`intersect`), one ray or
//! a batch.

use glam::Vec3;

use wide::{f32x4, CmpGe, CmpGt, CmpLe, CmpLt, CmpNe};

#[cfg(doc)]
use super::mt_lane;
use super::{Bvh, Hit, Node4, Ray, Tri4, EMPTY, LANES, LEAF_BIT, NO_TRIANGLE, STACK_SIZE};
use crate::TraceStats;

/// `1 + 2γ₃` with `γ₃ = 3ε / (1 − 3ε)`: scaling the exit distance by it makes
/// the slab test conservative under f32 rounding (Ize 2013).
const ROBUST_EXIT: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// Smallest |direction component| used for the reciprocal: a zero
/// component becomes ±1e-30 so the reciprocal stays finite (±1e30) and the
/// slab test never sees ∞ · 0 = NaN.
const MIN_DIR_COMPONENT: f32 = 1e-30;

/// A ray prepared for 4-lane tests: origin, direction and reciprocal
/// direction splatted across the lanes, and per axis whether the direction
/// is negative (then the box maximum is the near plane). A `bool` rather
/// than a row index, so that `2 * axis + usize::from(..)` is provably
/// below 6 and the row loads need no bounds check.
pub(crate) struct PreparedRay {
    o: [f32x4; 3],
    d: [f32x4; 3],
    inv: [f32x4; 3],
    negative: [bool; 3],
    t_max: f32,
}

impl PreparedRay {
    #[inline(always)]
    pub(crate) fn new(origin: Vec3, dir: Vec3, t_max: f32) -> PreparedRay {
        let mut inv = [f32x4::ZERO; 3];
        let mut negative = [false; 3];
        for axis in 0..3 {
            let c = dir[axis];
            let c = if c.abs() < MIN_DIR_COMPONENT {
                MIN_DIR_COMPONENT.copysign(c)
            } else {
                c
            };
            let r = 1.0 / c;
            inv[axis] = f32x4::splat(r);
            negative[axis] = r < 0.0;
        }
        let o = [
            f32x4::splat(origin.x),
            f32x4::splat(origin.y),
            f32x4::splat(origin.z),
        ];
        let d = [
            f32x4::splat(dir.x),
            f32x4::splat(dir.y),
            f32x4::splat(dir.z),
        ];
        PreparedRay {
            o,
            d,
            inv,
            negative,
            t_max,
        }
    }

    /// Slab test against the 4 child boxes: bit i set when the ray enters
    /// box i within `[0, t_max]`; also returns the entry distances.
    #[inline(always)]
    fn hit_children(&self, node: &Node4) -> (u32, f32x4) {
        let b = &node.bounds;
        let near = |axis: usize| f32x4::from(b[2 * axis + usize::from(self.negative[axis])]);
        let far = |axis: usize| f32x4::from(b[2 * axis + usize::from(!self.negative[axis])]);
        let t0x = (near(0) - self.o[0]) * self.inv[0];
        let t0y = (near(1) - self.o[1]) * self.inv[1];
        let t0z = (near(2) - self.o[2]) * self.inv[2];
        let t1x = (far(0) - self.o[0]) * self.inv[0];
        let t1y = (far(1) - self.o[1]) * self.inv[1];
        let t1z = (far(2) - self.o[2]) * self.inv[2];
        // no NaN reaches these (see MIN_DIR_COMPONENT), so the plain max/min do
        let enter = t0x.fast_max(t0y).fast_max(t0z.fast_max(f32x4::ZERO));
        let exit = t1x
            .fast_min(t1y)
            .fast_min(t1z.fast_min(f32x4::splat(self.t_max)));
        let hit = enter.cmp_le(exit * f32x4::splat(ROBUST_EXIT));
        (hit.move_mask() as u32, enter)
    }

    /// Möller–Trumbore on the 4 lanes of a pack: bit i set when lane i is
    /// hit at `0 < t < t_max`; also returns `t`, `u`, `v` per lane. The same
    /// operations in the same order as [`mt_lane`], so the results are the
    /// oracle's bit for bit.
    #[inline(always)]
    pub(crate) fn hit_pack(&self, pack: &Tri4) -> (u32, f32x4, f32x4, f32x4) {
        let [dx, dy, dz] = self.d;
        let [ox, oy, oz] = self.o;
        let v = |a: &[f32; LANES]| f32x4::from(*a);
        let (e1x, e1y, e1z) = (v(&pack.e1[0]), v(&pack.e1[1]), v(&pack.e1[2]));
        let (e2x, e2y, e2z) = (v(&pack.e2[0]), v(&pack.e2[1]), v(&pack.e2[2]));
        // p = d × e2, det = e1 · p
        let px = dy * e2z - dz * e2y;
        let py = dz * e2x - dx * e2z;
        let pz = dx * e2y - dy * e2x;
        let det = e1x * px + e1y * py + e1z * pz;
        let inv = f32x4::ONE / det;
        // s = o − v0, u = (s · p) / det
        let sx = ox - v(&pack.v0[0]);
        let sy = oy - v(&pack.v0[1]);
        let sz = oz - v(&pack.v0[2]);
        let u = (sx * px + sy * py + sz * pz) * inv;
        // q = s × e1, v = (d · q) / det, t = (e2 · q) / det
        let qx = sy * e1z - sz * e1y;
        let qy = sz * e1x - sx * e1z;
        let qz = sx * e1y - sy * e1x;
        let w = (dx * qx + dy * qy + dz * qz) * inv;
        let t = (e2x * qx + e2y * qy + e2z * qz) * inv;
        let hit = det.cmp_ne(f32x4::ZERO)
            & u.cmp_ge(f32x4::ZERO)
            & w.cmp_ge(f32x4::ZERO)
            & (u + w).cmp_le(f32x4::ONE)
            & t.cmp_gt(f32x4::ZERO)
            & t.cmp_lt(f32x4::splat(self.t_max));
        (hit.move_mask() as u32, t, u, w)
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
        let mut stack = [0u32; STACK_SIZE];
        self.occluded_with(&PreparedRay::new(origin, dir, t_max), &mut stack, stats)
    }

    /// [`Bvh::occluded`] for rays that share one origin (the directions of
    /// one surface point): `out[i]` gets the answer for `dirs[i]` (extra
    /// entries on either side are ignored). One traversal stack serves all.
    pub fn occluded_bundle(
        &self,
        origin: Vec3,
        dirs: &[Vec3],
        t_max: f32,
        out: &mut [bool],
        stats: &mut TraceStats,
    ) {
        let mut stack = [0u32; STACK_SIZE];
        for (&dir, o) in dirs.iter().zip(out.iter_mut()) {
            *o = self.occluded_with(&PreparedRay::new(origin, dir, t_max), &mut stack, stats);
        }
    }

    /// The any-hit traversal. Leaves are tested as soon as their box is
    /// hit; the traversal then descends straight into the nearest hit inner
    /// child and pushes the others far to near, so an occluded ray tends to
    /// find its occluder early.
    ///
    /// Shaped for branch prediction: the slab test's hit mask is split into
    /// leaves and inner nodes by the node's leaf mask; a single hit inner
    /// child (the common case: the ray's origin lies in it) is entered
    /// without touching the stack, and only two or more are ordered.
    #[inline]
    fn occluded_with(
        &self,
        ray: &PreparedRay,
        stack: &mut [u32; STACK_SIZE],
        stats: &mut TraceStats,
    ) -> bool {
        stats.rays += 1;
        let mut sp = 0usize;
        let mut node = 0u32;
        loop {
            let n = &self.nodes[node as usize];
            stats.nodes_visited += 1;
            let (mask, t_near) = ray.hit_children(n);
            // leaves at once: an occluded ray may stop here
            let mut leaves = mask & n.leaves;
            while leaves != 0 {
                let slot = leaves.trailing_zeros() as usize;
                leaves &= leaves - 1;
                stats.packs_tested += 1;
                if ray
                    .hit_pack(&self.packs[(n.child[slot] & !LEAF_BIT) as usize])
                    .0
                    != 0
                {
                    return true;
                }
            }
            // inner children: none, one, or several to order
            let inner = mask & !n.leaves;
            let first = inner.trailing_zeros() as usize;
            let rest = inner & inner.wrapping_sub(1);
            if inner == 0 {
                if sp == 0 {
                    return false;
                }
                sp -= 1;
                node = stack[sp];
            } else if rest == 0 {
                node = n.child[first];
            } else {
                node = self.order_children(n, inner, t_near, stack, &mut sp);
            }
        }
    }

    /// Two or more hit inner children (bits of `inner`): pushes all but the
    /// nearest far to near and returns the nearest.
    #[inline]
    fn order_children(
        &self,
        n: &Node4,
        mut inner: u32,
        t_near: f32x4,
        stack: &mut [u32; STACK_SIZE],
        sp: &mut usize,
    ) -> u32 {
        let t_near = t_near.to_array();
        let mut sorted = [(0.0f32, 0u32); LANES];
        let mut count = 0;
        while inner != 0 {
            let slot = inner.trailing_zeros() as usize;
            inner &= inner - 1;
            sorted[count] = (t_near[slot], n.child[slot]);
            count += 1;
        }
        // far to near (insertion sort of at most 4)
        for i in 1..count {
            let mut j = i;
            while j > 0 && sorted[j - 1].0 < sorted[j].0 {
                sorted.swap(j - 1, j);
                j -= 1;
            }
        }
        for &(_, link) in &sorted[..count - 1] {
            if *sp < STACK_SIZE {
                stack[*sp] = link;
                *sp += 1;
            }
        }
        sorted[count - 1].1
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
        while sp > 0 {
            sp -= 1;
            let (node, entry) = stack[sp];
            if entry > ray.t_max * ROBUST_EXIT {
                continue;
            }
            let n = &self.nodes[node as usize];
            stats.nodes_visited += 1;
            let (mask, t_near) = ray.hit_children(n);
            let t_near = t_near.to_array();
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
                    let (mut hits, t, u, v) = ray.hit_pack(&self.packs[pack]);
                    let (t, u, v) = (t.to_array(), u.to_array(), v.to_array());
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
        let mut stack = [0u32; STACK_SIZE];
        for (ray, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.occluded_with(
                &PreparedRay::new(ray.origin, ray.dir, t_max),
                &mut stack,
                &mut stats,
            );
        }
        stats
    }
}
