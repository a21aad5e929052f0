//! Per-direction visibility: the contract of the backends that answer all
//! points of a bake for one direction at a time (the paper's parallel
//! projection, section 7.3), and the BVH backend that answers the same
//! question ray by ray, as the reference.
//!
//! The question, for a global direction set `d_j` with weights `w_j` and
//! sample points with (already offset) ray origins `o_i` and unit normals
//! `n_i`: for every pair with `d_j · n_i > 0`, is the ray `o_i + t d_j`,
//! `0 < t < t_max`, free of triangles? The answer is accumulated per point
//! into [`PointSums`]: `num[j % K]` gets `w_j (d_j · n_i)` for every free
//! pair (K = [`SUBSETS`], the AO estimator's interleaved subsets), and
//! `visible` counts the free pairs. Directions with `d_j · n_i <= 0` are
//! never asked and never counted. The estimator adds the point-independent
//! denominators itself.
//!
//! Every backend takes the same [`DirectionalJob`] and must give the same
//! `visible` counts as [`BvhDirectional`] (exact backends, up to ties on
//! triangle edges) or say how far it is off (depth images).

use std::sync::Mutex;

use glam::Vec3;

use crate::{Bvh, TraceStats};

/// Interleaved direction subsets of the AO estimator's standard error.
pub const SUBSETS: usize = 8;

/// One point's accumulated visibility over a direction set.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PointSums {
    /// `Σ w_j (d_j · n)` over the free directions `j` with `j % SUBSETS == k`.
    pub num: [f32; SUBSETS],
    /// Free direction count (directions in front of the surface only).
    pub visible: u32,
}

/// Everything a backend needs: the occluders, the sample points and the
/// directions. Slices `origins` and `normals` have the same length;
/// `dirs` and `weights` too.
#[derive(Debug, Clone, Copy)]
pub struct DirectionalJob<'a> {
    /// Occluding triangles in the local frame (both faces occlude).
    pub triangles: &'a [[Vec3; 3]],
    /// Ray origins, already moved off their surface
    /// ([`crate::offset_ray_origin`]).
    pub origins: &'a [Vec3],
    /// Unit geometric normals (the sky side) of the points.
    pub normals: &'a [Vec3],
    /// Unit directions, all above the horizon (`z > 0`).
    pub dirs: &'a [Vec3],
    /// Weight of each direction (sky radiance × solid angle).
    pub weights: &'a [f32],
    /// Occluders farther than this are ignored (`f32::INFINITY`: any).
    pub t_max: f32,
}

/// What a backend did, for the summary.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DirectionalStats {
    /// Point-direction pairs answered (`d · n > 0`).
    pub pairs: u64,
    /// BVH work, where the backend traces rays.
    pub trace: TraceStats,
}

/// A visibility backend that answers whole direction sets for many points.
pub trait DirectionalBackend: Sync {
    /// Short name for the summary (`bvh`, `parallel`, `depth-maps`, `gpu`).
    fn name(&self) -> &'static str;

    /// Adds the visibility of `job`'s points to `out` (one entry per point,
    /// `out.len() == job.origins.len()`). Deterministic: the same job gives
    /// the same sums whatever the thread count.
    fn accumulate(&self, job: &DirectionalJob<'_>, out: &mut [PointSums]) -> DirectionalStats;
}

/// The reference backend: every pair traced as a ray through a [`Bvh`]
/// built over `job.triangles` (the caller passes the BVH it already has;
/// it must hold the same triangles).
#[derive(Debug, Clone, Copy)]
pub struct BvhDirectional<'a> {
    /// The BVH of the job's triangles.
    pub bvh: &'a Bvh,
}

/// Directions traced together from one origin (one traversal stack).
const BUNDLE: usize = 64;

impl DirectionalBackend for BvhDirectional<'_> {
    fn name(&self) -> &'static str {
        "bvh"
    }

    fn accumulate(&self, job: &DirectionalJob<'_>, out: &mut [PointSums]) -> DirectionalStats {
        use rayon::prelude::*;

        // points in parallel, in fixed blocks: each point's sums depend on
        // that point alone, so the thread count changes nothing
        out.par_chunks_mut(MERGE_BLOCK)
            .enumerate()
            .map(|(block, sums)| self.accumulate_block(job, block * MERGE_BLOCK, sums))
            .reduce(DirectionalStats::default, |mut a, b| {
                a.pairs += b.pairs;
                a.trace.merge(b.trace);
                a
            })
    }
}

impl BvhDirectional<'_> {
    /// [`DirectionalBackend::accumulate`] for the points `first ..` of the
    /// job whose sums are `out`, on one thread.
    fn accumulate_block(
        &self,
        job: &DirectionalJob<'_>,
        first: usize,
        out: &mut [PointSums],
    ) -> DirectionalStats {
        let mut stats = DirectionalStats::default();
        let mut dirs = [Vec3::ZERO; BUNDLE];
        let mut contribution = [(0usize, 0.0f32); BUNDLE];
        let mut occluded = [false; BUNDLE];
        for (k, sums) in out.iter_mut().enumerate() {
            let i = first + k;
            let (origin, n) = (job.origins[i], job.normals[i]);
            for start in (0..job.dirs.len()).step_by(BUNDLE) {
                // directions in front of the surface
                let mut m = 0;
                for j in start..job.dirs.len().min(start + BUNDLE) {
                    let cos = job.dirs[j].dot(n);
                    if cos > 0.0 {
                        dirs[m] = job.dirs[j];
                        contribution[m] = (j % SUBSETS, job.weights[j] * cos);
                        m += 1;
                    }
                }
                // trace, then add up the free ones
                self.bvh.occluded_bundle(
                    origin,
                    &dirs[..m],
                    job.t_max,
                    &mut occluded[..m],
                    &mut stats.trace,
                );
                stats.pairs += m as u64;
                for j in 0..m {
                    if !occluded[j] {
                        sums.num[contribution[j].0] += contribution[j].1;
                        sums.visible += 1;
                    }
                }
            }
        }
        stats
    }
}

/// Directions whose visibility bits are computed at once by the
/// per-direction backends before they are added up: enough tasks for two
/// threads to balance directions of uneven cost (the last one of a chunk
/// idles at most one direction's time), and only `DIRECTION_CHUNK ×
/// points / 8` bytes of bits (16 MB for a batch of 2 M points).
const DIRECTION_CHUNK: usize = 64;

/// Points per task when the per-direction bits are added up.
const MERGE_BLOCK: usize = 4096;

/// Runs a per-direction backend: `lit(scratch, j, bits)` sets bit `i` of
/// `bits` (zeroed, one bit per point, 64 to a word) for the points lit
/// from direction `j` (only bits of points in front of their surface, `d_j
/// · n_i > 0`, are read) and returns the work it did, in the backend's own
/// terms. Directions are computed in parallel, a chunk at a time; the
/// scratch of a finished direction (made by `init` when none is free) and
/// the bit buffers are reused for the next, so the working set is one
/// scratch per thread and one chunk of bits. The bits are then added to
/// `out` point by point in direction order, with the same operations as
/// [`BvhDirectional`], so equal visibility gives bit-identical sums whatever
/// the thread count.
pub(crate) fn accumulate_by_direction<S: Send>(
    job: &DirectionalJob<'_>,
    out: &mut [PointSums],
    init: impl Fn() -> S + Sync + Send,
    lit: impl Fn(&mut S, usize, &mut [u64]) -> TraceStats + Sync + Send,
) -> DirectionalStats {
    use rayon::prelude::*;

    let n = job.origins.len().min(out.len());
    let words = n.div_ceil(64);
    let mut stats = DirectionalStats::default();
    let chunk = DIRECTION_CHUNK.min(job.dirs.len());
    let mut bits: Vec<Vec<u64>> = (0..chunk).map(|_| vec![0u64; words]).collect();
    let mut work = vec![TraceStats::default(); chunk];
    // scratch of finished directions, taken by the next ones
    let pool: Mutex<Vec<S>> = Mutex::new(Vec::new());
    for start in (0..job.dirs.len()).step_by(DIRECTION_CHUNK) {
        let end = job.dirs.len().min(start + DIRECTION_CHUNK);
        let bits = &mut bits[..end - start];
        // the visibility bits of a chunk of directions, in parallel
        bits.par_iter_mut()
            .zip(&mut work[..end - start])
            .enumerate()
            .for_each(|(k, (b, w))| {
                let free = pool.lock().ok().and_then(|mut p| p.pop());
                let mut scratch = free.unwrap_or_else(&init);
                b.fill(0);
                *w = lit(&mut scratch, start + k, b);
                if let Ok(mut p) = pool.lock() {
                    p.push(scratch);
                }
            });
        for w in &work[..end - start] {
            stats.trace.merge(*w);
        }
        // added up per point, in direction order
        let bits = &*bits;
        let pairs: u64 = out[..n]
            .par_chunks_mut(MERGE_BLOCK)
            .enumerate()
            .map(|(block, sums)| {
                let first = block * MERGE_BLOCK;
                let mut pairs = 0u64;
                let (dirs, weights) = (&job.dirs[start..end], &job.weights[start..end]);
                for (k, (s, normal)) in sums.iter_mut().zip(&job.normals[first..]).enumerate() {
                    let i = first + k;
                    let (word, bit) = (i / 64, i % 64);
                    // without branches (which way they go is noise): a
                    // free pair's sum gets exactly the operation above,
                    // the others keep their value
                    for (j, ((d, w), b)) in dirs.iter().zip(weights).zip(bits).enumerate() {
                        let cos = d.dot(*normal);
                        let facing = cos > 0.0;
                        let free = facing & (b[word] >> bit & 1 != 0);
                        pairs += u64::from(facing);
                        let num = &mut s.num[(start + j) % SUBSETS];
                        let added = *num + w * cos;
                        *num = if free { added } else { *num };
                        s.visible += u32::from(free);
                    }
                }
                pairs
            })
            .sum();
        stats.pairs += pairs;
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job<'a>(
        triangles: &'a [[Vec3; 3]],
        origins: &'a [Vec3],
        normals: &'a [Vec3],
        dirs: &'a [Vec3],
        weights: &'a [f32],
    ) -> DirectionalJob<'a> {
        DirectionalJob {
            triangles,
            origins,
            normals,
            dirs,
            weights,
            t_max: f32::INFINITY,
        }
    }

    #[test]
    fn roof_over_a_point_blocks_only_the_directions_it_covers() {
        // a 2 m × 2 m roof 1 m above the origin
        let roof = [
            [
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(1.0, -1.0, 1.0),
                Vec3::new(1.0, 1.0, 1.0),
            ],
            [
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(1.0, 1.0, 1.0),
                Vec3::new(-1.0, 1.0, 1.0),
            ],
        ];
        let bvh = Bvh::build(&roof);
        let origins = [Vec3::new(0.0, 0.0, 0.001), Vec3::new(10.0, 0.0, 0.001)];
        let normals = [Vec3::Z, Vec3::Z];
        let dirs = [
            Vec3::Z,
            Vec3::new(0.9, 0.0, 0.1).normalize(),
            Vec3::new(-1.0, 0.0, -0.1).normalize(),
        ];
        let weights = [1.0, 2.0, 3.0];
        let mut out = [PointSums::default(); 2];
        let stats = BvhDirectional { bvh: &bvh }
            .accumulate(&job(&roof, &origins, &normals, &dirs, &weights), &mut out);
        // under the roof: straight up blocked, the low one free; below the
        // horizon never asked
        assert_eq!(out[0].visible, 1);
        assert_eq!(out[0].num[0], 0.0);
        assert!((out[0].num[1] - 2.0 * dirs[1].z).abs() < 1e-6);
        // out in the open both free
        assert_eq!(out[1].visible, 2);
        assert_eq!(stats.pairs, 4);
    }
}
