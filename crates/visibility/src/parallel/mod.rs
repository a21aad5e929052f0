//! The exact per-direction backend: the paper's parallel projection
//! (section 7.3) without a fixed-resolution image, an "irregular z-buffer"
//! (Johnson et al. 2005) whose samples are the bake's own points.
//!
//! Once per job the points are laid out in groups of 4 (origin and normal
//! as lanes, one stream) and the triangles prepared. Then, for each direction
//! `ω` of the set:
//!
//! 1. **Project and bin the points**: every point in front of its surface
//!    (`ω·n > 0`, the driver's own test bit for bit) is projected onto the
//!    plane ⟂ `ω` (the depth images' axes,
//!    [`crate::depthmap::image_basis`]), 4 at a time, and binned into a 2D
//!    grid over the projection of the points' box whose cell holds about
//!    [`POINTS_PER_CELL`] points on average, by a counting sort into one
//!    array of 16-byte records (the ray origin and the point's index: the
//!    projection is recomputed from the origin where it is needed, with
//!    the same operations). Each cell keeps its lowest depth, and so does
//!    each block of 8 × 8 cells (`BLOCK`).
//! 2. **Rasterise the triangles conservatively over the cells**: first 8
//!    consecutive triangles at a time (`RUN`, a sphere around them, made
//!    once per job): a run whose sphere misses the grid, or whose top is
//!    below every point of the blocks under it, is dropped whole (an
//!    eighth of the backend's instructions on the bench city's share jobs
//!    went to such triangles one by one). Then a triangle
//!    whose highest corner is below every point, or below every point of
//!    the blocks under its box, is dropped at once (most are: a batch's
//!    points cover a small part of their projected box). Otherwise, per
//!    grid row, the columns its projection (grown by a rounding margin)
//!    touches, in the blocks with a point below its top; per cell, only
//!    the points below the triangle's plane over that cell (the plane's
//!    largest depth at the cell's corners, capped by the highest corner)
//!    can be behind it, so a cell whose lowest point is above that is
//!    skipped whole, and the rest are looked at 4 at a time: below the
//!    plane at the point, inside the grown projected triangle (three edge
//!    functions) and on the side of the triangle's plane a ray must start
//!    from (this drops the points on the triangle's own surface, offset to
//!    its front, without an exact test).
//! 3. **Test those points exactly**, with the same Möller–Trumbore as the
//!    BVH and the oracle (same operations in the same order, the
//!    direction-dependent part computed once per triangle), so a point is
//!    occluded here exactly when the ray `o + t ω`, `0 < t < t_max`, hits
//!    the triangle there. An occluded point leaves its cell at once (swapped
//!    behind the cell's live points), is never tested again for `ω` and
//!    loses its bit (all start set: the points no triangle hits are lit).
//!
//! The prefilter of steps 1–2 only has to keep every pair the exact test
//! would call a hit; its margin covers the f32 rounding of projection and
//! test ([`margin_m`]), so the results are those of [`crate::oracle`] and
//! [`crate::directional::BvhDirectional`] pair for pair. Directions run in
//! parallel ([`crate::directional`]'s driver: deterministic sums).
//!
//! Step 1 lives in `bin`, steps 2 and 3 in `raster`, the 4-lane prefilter
//! in `lanes`; this module prepares the job and runs the directions.
//!
//! Work counts go into [`DirectionalStats::trace`]: `nodes_visited` counts
//! grid cells visited by triangles, `rays` live points looked at there, and
//! `packs_tested` exact triangle tests.
//!
//! Working set: shared, the points' groups and records (40 bytes a point), the
//! prepared triangles (64 bytes each) and the driver's visibility bits (64
//! directions, 8 bytes a point); per thread, each point's cell (4 bytes),
//! the binned records (16 bytes a point), the cell table (12 bytes a cell,
//! about one per [`POINTS_PER_CELL`] points) and the blocks (4 bytes per
//! `BLOCK`² cells): about 100 bytes a point on two threads. Callers batch
//! the points of large bakes.

mod bin;
mod lanes;
mod raster;

use glam::Vec3;
use wide::f32x4;

use crate::depthmap::image_basis;
use crate::directional::{
    accumulate_by_direction, bits_by_direction, DirectionalBackend, DirectionalJob,
    DirectionalStats, PointSums,
};
use crate::TraceStats;

use bin::{bin_points, Points, Scratch};
use raster::{occlude, Run, RUN};

/// Mean points per grid cell (of all the job's points; about half face a
/// given direction): fewer cells cost triangle rasterisation, more cost
/// points looked at beside the triangle. The bake's jobs hold one sample
/// per texel (each sample gets its share of the direction set), so 2 here
/// is the cell area of 8 when a job held all 4 samples of each texel,
/// where the time was flat from 8 to 32. On the bench city's share jobs
/// (one sample a texel) 2 looks at 2.9 points a pair instead of 4.6 and
/// runs about 9 % fewer instructions than 8.
pub const POINTS_PER_CELL: f32 = 2.0;

/// Grid cells per side of a block: each block keeps the lowest depth of
/// its points, so that a triangle skips the blocks under it that hold no
/// point below its highest corner (most of them: the projected box of a
/// batch is much larger than the area its points cover) without looking
/// at their cells.
const BLOCK: u32 = 8;

/// Most grid cells per direction (the cell table is 12 bytes a cell).
const MAX_CELLS: f32 = (1u32 << 24) as f32;

/// The exact parallel-projection backend.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ParallelProjection;

/// A triangle as the exact test wants it: `v0`, `e1 = v1 − v0`,
/// `e2 = v2 − v0`.
#[derive(Debug, Clone, Copy)]
struct Prepared {
    v0: [f32; 3],
    e1: [f32; 3],
    e2: [f32; 3],
    /// `e1 × e2`.
    normal: [f32; 3],
    /// Centre and radius of a sphere around the triangle, for a cheap
    /// first cull against the points' projected box.
    centre: Vec3,
    radius: f32,
}

// the sizes the module doc counts: a prepared triangle, a point's group
// share (24 bytes) and its record
const _: () = assert!(std::mem::size_of::<Prepared>() == 64);
const _: () = assert!(std::mem::size_of::<[f32x4; 6]>() == 4 * 24);
const _: () = assert!(std::mem::size_of::<[f32; 4]>() == 16);

/// The rounding margin of the prefilter for a job whose coordinates are
/// at most `magnitude` (metres, triangles and origins) and whose largest
/// triangle side is `size`: 32 ε (magnitude + size). The f32 projection of
/// a point is off by a few ε·|p|, and the exact test can call a point a hit
/// only within a few ε·(|o − v0| + side) of the triangle, so 32 ε is
/// several times what any hit needs, and costs nothing measurable (it is a
/// few millimetres at 5 km from the origin).
pub fn margin_m(magnitude: f32, size: f32) -> f32 {
    32.0 * f32::EPSILON * (magnitude + size) + f32::MIN_POSITIVE
}

impl DirectionalBackend for ParallelProjection {
    fn name(&self) -> &'static str {
        "parallel"
    }

    fn accumulate(&self, job: &DirectionalJob<'_>, out: &mut [PointSums]) -> DirectionalStats {
        self.run(job, |lit| {
            accumulate_by_direction(job, out, Scratch::default, lit)
        })
    }

    fn lit_bits(&self, job: &DirectionalJob<'_>, out: &mut [u64]) -> DirectionalStats {
        self.run(job, |lit| {
            bits_by_direction(job, out, Scratch::default, lit)
        })
    }
}

impl ParallelProjection {
    /// Prepares `job`'s triangles and points once and hands `go` the
    /// per-direction function that sets a direction's lit bits.
    fn run(
        &self,
        job: &DirectionalJob<'_>,
        go: impl FnOnce(
            &(dyn Fn(&mut Scratch, usize, &mut [u64]) -> TraceStats + Sync + Send),
        ) -> DirectionalStats,
    ) -> DirectionalStats {
        // the triangles once for all directions; the rounding margin
        let mut magnitude = 0.0f32;
        let mut size = 0.0f32;
        let tris: Vec<Prepared> = job
            .triangles()
            .iter()
            .filter(|t| t.iter().all(|c| c.is_finite()))
            .map(|t| {
                for c in t {
                    magnitude = magnitude.max(c.abs().max_element());
                }
                let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
                size = size
                    .max(e1.length())
                    .max(e2.length())
                    .max((t[2] - t[1]).length());
                let centre = (t[0] + t[1] + t[2]) / 3.0;
                let radius = t.iter().map(|c| c.distance(centre)).fold(0.0, f32::max);
                Prepared {
                    v0: t[0].to_array(),
                    e1: e1.to_array(),
                    e2: e2.to_array(),
                    normal: e1.cross(e2).to_array(),
                    centre,
                    radius,
                }
            })
            .collect();
        let (mut blo, mut bhi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for o in job.origins().iter().filter(|o| o.is_finite()) {
            magnitude = magnitude.max(o.abs().max_element());
            blo = blo.min(*o);
            bhi = bhi.max(*o);
        }
        let bounds = (blo, bhi);
        let z_low = blo.z;
        // every direction climbs (z > 0, the job's contract): a triangle
        // wholly below the lowest point can occlude none
        let climbing = job.dirs().iter().all(|d| d.z > 0.0);
        let tris: Vec<Prepared> = tris
            .into_iter()
            .filter(|t| {
                if !climbing {
                    return true;
                }
                let top = t.v0[2].max(t.v0[2] + t.e1[2]).max(t.v0[2] + t.e2[2]);
                top + 1e-3 * (1.0 + top.abs()) >= z_low
            })
            .collect();
        let margin = margin_m(magnitude, size);
        let runs: Vec<Run> = tris.chunks(RUN).map(Run::new).collect();
        let points = Points::new(job);
        go(&|scratch: &mut Scratch, j: usize, bits: &mut [u64]| {
            lit(
                job,
                &points,
                bounds,
                (&tris, &runs),
                margin,
                j,
                scratch,
                bits,
            )
        })
    }
}

/// Sets the bits of the points lit from direction `j`.
#[allow(clippy::too_many_arguments)]
fn lit(
    job: &DirectionalJob<'_>,
    points: &Points,
    bounds: (Vec3, Vec3),
    (tris, runs): (&[Prepared], &[Run]),
    margin: f32,
    j: usize,
    scratch: &mut Scratch,
    bits: &mut [u64],
) -> TraceStats {
    // every point lit until a triangle hits it (the driver reads only the
    // bits of points in front of their surface; a point with a non-finite
    // origin is never binned and stays lit, as it is for the BVH)
    bits.fill(!0);
    let w = job.dirs()[j];
    let (u, v) = image_basis(w);
    let Some(grid) = bin_points(points, bounds, job.origins().len(), w, u, v, scratch) else {
        return TraceStats::default();
    };
    let mut work = TraceStats::default();
    let frame = Frame {
        d: w.to_array(),
        u,
        v,
        w,
        axes: Axes::new(u, v, w),
        t_max: job.t_max(),
    };
    for (run, tris) in runs.iter().zip(tris.chunks(RUN)) {
        if !run.may_occlude(&frame, &grid, margin, &scratch.blocks) {
            continue;
        }
        for t in tris {
            occlude(t, &frame, &grid, margin, scratch, bits, &mut work);
        }
    }
    work
}

/// The direction and its image axes.
struct Frame {
    d: [f32; 3],
    u: Vec3,
    v: Vec3,
    w: Vec3,
    axes: Axes,
    /// The job's `t_max`.
    t_max: f32,
}

/// The image axes `u`, `v`, `w` as lanes, for 4 points at a time.
struct Axes {
    u: [f32x4; 3],
    v: [f32x4; 3],
    w: [f32x4; 3],
}

impl Axes {
    fn new(u: Vec3, v: Vec3, w: Vec3) -> Axes {
        let lanes = |a: Vec3| [f32x4::splat(a.x), f32x4::splat(a.y), f32x4::splat(a.z)];
        Axes {
            u: lanes(u),
            v: lanes(v),
            w: lanes(w),
        }
    }

    /// [`project`](crate::depthmap::project) of 4 points: the same
    /// operations in the same order (`p.x a.x + p.y a.y + p.z a.z`), so the
    /// same values bit for bit.
    #[inline(always)]
    fn project(&self, o: &[f32x4; 3]) -> [f32x4; 3] {
        let dot = |a: &[f32x4; 3]| o[0] * a[0] + o[1] * a[1] + o[2] * a[2];
        [dot(&self.u), dot(&self.v), dot(&self.w)]
    }
}

/// Möller–Trumbore for one point, with the triangle's direction-dependent
/// part (`p = d × e2`, `det`, `1 / det`) precomputed: the same operations
/// in the same order as [`crate::bvh::mt_lane`], so the same answer bit
/// for bit.
#[inline(always)]
fn hits(
    o: [f32; 3],
    d: [f32; 3],
    t: &Prepared,
    p: [f32; 3],
    det: f32,
    inv: f32,
    t_max: f32,
) -> bool {
    let (v0, e1, e2) = (t.v0, t.e1, t.e2);
    let sx = o[0] - v0[0];
    let sy = o[1] - v0[1];
    let sz = o[2] - v0[2];
    let u = (sx * p[0] + sy * p[1] + sz * p[2]) * inv;
    let qx = sy * e1[2] - sz * e1[1];
    let qy = sz * e1[0] - sx * e1[2];
    let qz = sx * e1[1] - sy * e1[0];
    let v = (d[0] * qx + d[1] * qy + d[2] * qz) * inv;
    let tt = (e2[0] * qx + e2[1] * qy + e2[2] * qz) * inv;
    det != 0.0 && u >= 0.0 && v >= 0.0 && u + v <= 1.0 && tt > 0.0 && tt < t_max
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::bvh::mt_lane;
    use crate::directional::BvhDirectional;
    use crate::Bvh;

    /// SplitMix64 in [0, 1).
    pub(crate) fn rng(state: &mut u64) -> f32 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }

    #[test]
    fn precomputed_test_is_mt_lane_bit_for_bit() {
        let mut st = 7u64;
        let mut r = || rng(&mut st) * 4.0 - 2.0;
        for _ in 0..10_000 {
            let (v0, e1, e2) = ([r(), r(), r()], [r(), r(), r()], [r(), r(), r()]);
            let o = [r(), r(), r()];
            let d = Vec3::new(r(), r(), r().abs() + 0.01).normalize().to_array();
            let px = d[1] * e2[2] - d[2] * e2[1];
            let py = d[2] * e2[0] - d[0] * e2[2];
            let pz = d[0] * e2[1] - d[1] * e2[0];
            let det = e1[0] * px + e1[1] * py + e1[2] * pz;
            let normal = Vec3::from_array(e1).cross(Vec3::from_array(e2)).to_array();
            let t = Prepared {
                v0,
                e1,
                e2,
                normal,
                centre: Vec3::ZERO,
                radius: 0.0,
            };
            let mine = hits(o, d, &t, [px, py, pz], det, 1.0 / det, 3.0);
            assert_eq!(mine, mt_lane(o, d, v0, e1, e2, 3.0).0);
        }
    }

    #[test]
    fn random_soup_matches_the_bvh_pair_for_pair() {
        // 300 random triangles, 2000 points on random surfaces, 64 directions
        let mut st = 42u64;
        let mut r = |lo: f32, hi: f32| lo + (hi - lo) * rng(&mut st);
        let mut tris = Vec::new();
        for _ in 0..300 {
            let c = Vec3::new(r(-20.0, 20.0), r(-20.0, 20.0), r(0.0, 10.0));
            let e = |r: &mut dyn FnMut(f32, f32) -> f32| {
                Vec3::new(r(-3.0, 3.0), r(-3.0, 3.0), r(-3.0, 3.0))
            };
            tris.push([c, c + e(&mut r), c + e(&mut r)]);
        }
        let (mut origins, mut normals) = (Vec::new(), Vec::new());
        for k in 0..2000 {
            let t = tris[k % tris.len()];
            let (a, b) = (r(0.0, 1.0), r(0.0, 1.0));
            let (a, b) = if a + b > 1.0 {
                (1.0 - a, 1.0 - b)
            } else {
                (a, b)
            };
            let p = t[0] + a * (t[1] - t[0]) + b * (t[2] - t[0]);
            let mut n = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
            if k % 2 == 0 {
                n = -n;
            }
            origins.push(crate::offset_ray_origin(p, n));
            normals.push(n);
        }
        let dirs: Vec<Vec3> = (0..64)
            .map(|_| Vec3::new(r(-1.0, 1.0), r(-1.0, 1.0), r(0.01, 1.0)).normalize())
            .collect();
        let weights: Vec<f32> = (0..64).map(|k| 0.5 + k as f32 * 0.01).collect();
        for t_max in [f32::INFINITY, 5.0] {
            let job = DirectionalJob::new(&tris, &origins, &normals, &dirs, &weights, t_max)
                .expect("a valid job");
            let bvh = Bvh::build(&tris);
            let mut want = vec![PointSums::default(); origins.len()];
            let ws = BvhDirectional { bvh: &bvh }.accumulate(&job, &mut want);
            let mut got = vec![PointSums::default(); origins.len()];
            let gs = ParallelProjection.accumulate(&job, &mut got);
            assert_eq!(ws.pairs, gs.pairs);
            assert_eq!(want, got, "t_max {t_max}");
        }
    }
}
