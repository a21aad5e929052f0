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
use wide::{f32x4, CmpGt};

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
/// directions.
///
/// Invariant (checked in [`DirectionalJob::new`], the only way to make
/// one): as many normals as origins, unit normals, as many weights as
/// directions, unit directions above the horizon (`z > 0`), finite weights
/// and `t_max > 0`. Backends rely on it without checking again.
#[derive(Debug, Clone, Copy)]
pub struct DirectionalJob<'a> {
    triangles: &'a [[Vec3; 3]],
    origins: &'a [Vec3],
    normals: &'a [Vec3],
    dirs: &'a [Vec3],
    weights: &'a [f32],
    t_max: f32,
}

/// What is wrong with the inputs of a [`DirectionalJob`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JobError {
    /// Origins and normals differ in number.
    #[error("{origins} ray origins but {normals} normals")]
    PointCount {
        /// Origins given.
        origins: usize,
        /// Normals given.
        normals: usize,
    },
    /// Directions and weights differ in number.
    #[error("{dirs} directions but {weights} weights")]
    DirectionCount {
        /// Directions given.
        dirs: usize,
        /// Weights given.
        weights: usize,
    },
    /// A normal that is not a unit vector.
    #[error("normal {index} {normal:?} is not a unit vector")]
    BadNormal {
        /// Its point.
        index: usize,
        /// The normal.
        normal: Vec3,
    },
    /// A direction that is not a unit vector above the horizon.
    #[error("direction {index} {dir:?} is not a unit vector above the horizon")]
    BadDirection {
        /// Its index.
        index: usize,
        /// The direction.
        dir: Vec3,
    },
    /// A weight that is not finite.
    #[error("direction {index} has weight {weight}, needs a finite value")]
    BadWeight {
        /// Its index.
        index: usize,
        /// The weight.
        weight: f32,
    },
    /// A `t_max` that is not a positive number.
    #[error("t_max {0} must be > 0")]
    BadTMax(f32),
}

/// Largest accepted deviation of a normal's or direction's length from 1.
const UNIT_TOLERANCE: f32 = 1e-3;

impl<'a> DirectionalJob<'a> {
    /// A job for the points with (already offset, [`crate::offset_ray_origin`])
    /// ray origins `origins` and unit geometric normals `normals` (the sky
    /// side), against the occluding `triangles` in the local frame (both
    /// faces occlude), for the unit `dirs` above the horizon with their
    /// `weights` (sky radiance × solid angle); occluders farther than
    /// `t_max` are ignored (`f32::INFINITY`: any). Checks the invariant.
    pub fn new(
        triangles: &'a [[Vec3; 3]],
        origins: &'a [Vec3],
        normals: &'a [Vec3],
        dirs: &'a [Vec3],
        weights: &'a [f32],
        t_max: f32,
    ) -> Result<DirectionalJob<'a>, JobError> {
        if origins.len() != normals.len() {
            return Err(JobError::PointCount {
                origins: origins.len(),
                normals: normals.len(),
            });
        }
        if dirs.len() != weights.len() {
            return Err(JobError::DirectionCount {
                dirs: dirs.len(),
                weights: weights.len(),
            });
        }
        let unit = |v: Vec3| (v.length() - 1.0).abs() <= UNIT_TOLERANCE;
        if let Some(index) = normals.iter().position(|&n| !unit(n)) {
            return Err(JobError::BadNormal {
                index,
                normal: normals[index],
            });
        }
        if let Some(index) = dirs.iter().position(|&d| !unit(d) || d.z <= 0.0) {
            return Err(JobError::BadDirection {
                index,
                dir: dirs[index],
            });
        }
        if let Some(index) = weights.iter().position(|w| !w.is_finite()) {
            return Err(JobError::BadWeight {
                index,
                weight: weights[index],
            });
        }
        if t_max.is_nan() || t_max <= 0.0 {
            return Err(JobError::BadTMax(t_max));
        }
        Ok(DirectionalJob {
            triangles,
            origins,
            normals,
            dirs,
            weights,
            t_max,
        })
    }

    /// Occluding triangles in the local frame (both faces occlude).
    pub fn triangles(&self) -> &'a [[Vec3; 3]] {
        self.triangles
    }

    /// Ray origins, already moved off their surface.
    pub fn origins(&self) -> &'a [Vec3] {
        self.origins
    }

    /// Unit geometric normals (the sky side), one per origin.
    pub fn normals(&self) -> &'a [Vec3] {
        self.normals
    }

    /// Unit directions, all above the horizon (`z > 0`).
    pub fn dirs(&self) -> &'a [Vec3] {
        self.dirs
    }

    /// Weight of each direction (sky radiance × solid angle).
    pub fn weights(&self) -> &'a [f32] {
        self.weights
    }

    /// Occluders farther than this are ignored (`f32::INFINITY`: any).
    pub fn t_max(&self) -> f32 {
        self.t_max
    }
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
    /// `out.len() == job.origins().len()`). Deterministic: the same job gives
    /// the same sums whatever the thread count.
    fn accumulate(&self, job: &DirectionalJob<'_>, out: &mut [PointSums]) -> DirectionalStats;

    /// Each point's visibility bit per direction, kept rather than added
    /// up (relightable visibility): `out` holds [`bit_words`]`(dirs)`
    /// words per point, point after point, and bit `j % 64` of word `j /
    /// 64` is set exactly where direction `j` faces the point (`d · n > 0`)
    /// and is free; the rest of `out` is cleared. The default asks
    /// [`DirectionalBackend::accumulate`] one direction at a time;
    /// the per-direction backends keep their bits directly.
    fn lit_bits(&self, job: &DirectionalJob<'_>, out: &mut [u64]) -> DirectionalStats {
        let words = bit_words(job.dirs().len());
        out.fill(0);
        let mut stats = DirectionalStats::default();
        let n = job.origins().len();
        let mut sums = vec![PointSums::default(); n];
        for j in 0..job.dirs().len() {
            let one = DirectionalJob {
                dirs: &job.dirs()[j..=j],
                weights: &job.weights()[j..=j],
                ..*job
            };
            sums.fill(PointSums::default());
            let s = self.accumulate(&one, &mut sums);
            stats.pairs += s.pairs;
            stats.trace.merge(s.trace);
            for (i, p) in sums.iter().enumerate() {
                if p.visible > 0 {
                    out[i * words + j / 64] |= 1 << (j % 64);
                }
            }
        }
        stats
    }
}

/// Words of visibility bits per point for `dirs` directions
/// ([`DirectionalBackend::lit_bits`]).
pub fn bit_words(dirs: usize) -> usize {
    dirs.div_ceil(64)
}

/// The reference backend: every pair traced as a ray through a [`Bvh`]
/// built over `job.triangles()` (the caller passes the BVH it already has;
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

    fn lit_bits(&self, job: &DirectionalJob<'_>, out: &mut [u64]) -> DirectionalStats {
        use rayon::prelude::*;

        let words = bit_words(job.dirs().len());
        if words == 0 {
            return DirectionalStats::default();
        }
        out.par_chunks_mut(MERGE_BLOCK * words)
            .enumerate()
            .map(|(block, bits)| self.bits_block(job, block * MERGE_BLOCK, bits))
            .reduce(DirectionalStats::default, |mut a, b| {
                a.pairs += b.pairs;
                a.trace.merge(b.trace);
                a
            })
    }
}

impl BvhDirectional<'_> {
    /// [`DirectionalBackend::lit_bits`] for the points `first ..` whose
    /// words are `out`, on one thread.
    fn bits_block(
        &self,
        job: &DirectionalJob<'_>,
        first: usize,
        out: &mut [u64],
    ) -> DirectionalStats {
        let words = bit_words(job.dirs().len());
        let mut stats = DirectionalStats::default();
        let mut dirs = [Vec3::ZERO; BUNDLE];
        let mut index = [0usize; BUNDLE];
        let mut occluded = [false; BUNDLE];
        for (k, point) in out.chunks_mut(words).enumerate() {
            point.fill(0);
            let i = first + k;
            let (origin, n) = (job.origins()[i], job.normals()[i]);
            for start in (0..job.dirs().len()).step_by(BUNDLE) {
                let mut m = 0;
                for j in start..job.dirs().len().min(start + BUNDLE) {
                    if job.dirs()[j].dot(n) > 0.0 {
                        dirs[m] = job.dirs()[j];
                        index[m] = j;
                        m += 1;
                    }
                }
                self.bvh.occluded_bundle(
                    origin,
                    &dirs[..m],
                    job.t_max(),
                    &mut occluded[..m],
                    &mut stats.trace,
                );
                stats.pairs += m as u64;
                for (&j, &o) in index[..m].iter().zip(&occluded[..m]) {
                    if !o {
                        point[j / 64] |= 1 << (j % 64);
                    }
                }
            }
        }
        stats
    }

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
            let (origin, n) = (job.origins()[i], job.normals()[i]);
            for start in (0..job.dirs().len()).step_by(BUNDLE) {
                // directions in front of the surface
                let mut m = 0;
                for j in start..job.dirs().len().min(start + BUNDLE) {
                    let cos = job.dirs()[j].dot(n);
                    if cos > 0.0 {
                        dirs[m] = job.dirs()[j];
                        contribution[m] = (j % SUBSETS, job.weights()[j] * cos);
                        m += 1;
                    }
                }
                // trace, then add up the free ones
                self.bvh.occluded_bundle(
                    origin,
                    &dirs[..m],
                    job.t_max(),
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
    by_direction(job, Out::Sums(out), init, lit)
}

/// [`accumulate_by_direction`] keeping the bits: `out` as
/// [`DirectionalBackend::lit_bits`] fills it.
pub(crate) fn bits_by_direction<S: Send>(
    job: &DirectionalJob<'_>,
    out: &mut [u64],
    init: impl Fn() -> S + Sync + Send,
    lit: impl Fn(&mut S, usize, &mut [u64]) -> TraceStats + Sync + Send,
) -> DirectionalStats {
    out.fill(0);
    by_direction(job, Out::Bits(out), init, lit)
}

/// Where [`by_direction`] puts a chunk's bits.
enum Out<'a> {
    /// Added up per point.
    Sums(&'a mut [PointSums]),
    /// Kept, point-major, one word per point and chunk.
    Bits(&'a mut [u64]),
}

fn by_direction<S: Send>(
    job: &DirectionalJob<'_>,
    mut out: Out<'_>,
    init: impl Fn() -> S + Sync + Send,
    lit: impl Fn(&mut S, usize, &mut [u64]) -> TraceStats + Sync + Send,
) -> DirectionalStats {
    use rayon::prelude::*;

    let words_per_point = bit_words(job.dirs().len());
    let n = match &out {
        Out::Sums(s) => job.origins().len().min(s.len()),
        Out::Bits(b) => job.origins().len().min(b.len() / words_per_point.max(1)),
    };
    let words = n.div_ceil(64);
    let mut stats = DirectionalStats::default();
    let chunk = DIRECTION_CHUNK.min(job.dirs().len());
    let mut bits: Vec<Vec<u64>> = (0..chunk).map(|_| vec![0u64; words]).collect();
    let mut work = vec![TraceStats::default(); chunk];
    // scratch of finished directions, taken by the next ones
    let pool: Mutex<Vec<S>> = Mutex::new(Vec::new());
    for start in (0..job.dirs().len()).step_by(DIRECTION_CHUNK) {
        let end = job.dirs().len().min(start + DIRECTION_CHUNK);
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
        let bits = &*bits;
        let pairs: u64 = match &mut out {
            // added up per point, in direction order
            Out::Sums(out) => {
                let lanes = MergeLanes::new(job, start, end);
                out[..n]
                    .par_chunks_mut(MERGE_BLOCK)
                    .enumerate()
                    .map(|(block, sums)| lanes.add(job, bits, block * MERGE_BLOCK, sums))
                    .sum()
            }
            // kept: a point's word of this chunk, facing directions only
            Out::Bits(out) => out[..n * words_per_point]
                .par_chunks_mut(MERGE_BLOCK * words_per_point)
                .enumerate()
                .map(|(block, words)| {
                    keep_bits(
                        job,
                        bits,
                        start,
                        end,
                        block * MERGE_BLOCK,
                        words,
                        words_per_point,
                    )
                })
                .sum(),
        };
        stats.pairs += pairs;
    }
    stats
}

/// Writes the chunk `start..end`'s bits of the points `first ..` into their
/// words (`words` of them a point in `out`), masked to the directions that
/// face each point; returns the facing pairs.
fn keep_bits(
    job: &DirectionalJob<'_>,
    bits: &[Vec<u64>],
    start: usize,
    end: usize,
    first: usize,
    out: &mut [u64],
    words: usize,
) -> u64 {
    let mut pairs = 0u64;
    let mut lit64 = [0u64; 64];
    let dirs = &job.dirs()[start..end];
    for (k, point) in out.chunks_mut(words).enumerate() {
        if k % 64 == 0 {
            let word = (first + k) / 64;
            for (to, b) in lit64.iter_mut().zip(bits) {
                *to = b[word];
            }
            lit64[end - start..].fill(0);
            transpose_bits(&mut lit64);
        }
        let n = job.normals()[first + k];
        let mut facing = 0u64;
        for (j, d) in dirs.iter().enumerate() {
            if d.dot(n) > 0.0 {
                facing |= 1 << j;
            }
        }
        pairs += u64::from(facing.count_ones());
        point[start / 64] = lit64[k % 64] & facing;
    }
    pairs
}

// the merge adds 4 directions at a time into half of a point's subsets,
// takes a chunk's bits of a point as one word and 64 points at a time
const _: () = assert!(
    SUBSETS == 8
        && DIRECTION_CHUNK.is_multiple_of(SUBSETS)
        && DIRECTION_CHUNK <= 64
        && MERGE_BLOCK.is_multiple_of(64)
);

/// Set bits of each 4-bit pattern (`count_ones` is no single instruction
/// on baseline x86-64).
const ONES: [u32; 16] = [0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4];

/// Transposes a 64 × 64 bit matrix: afterwards bit `c` of `a[r]` is what
/// bit `r` of `a[c]` was. Swaps the off-diagonal blocks of halves, then of
/// quarters, and so on down to single bits.
fn transpose_bits(a: &mut [u64; 64]) {
    let mut size = 32;
    let mut low: u64 = 0x0000_0000_FFFF_FFFF;
    while size > 0 {
        for r in (0..64).filter(|r| r & size == 0) {
            let t = ((a[r] >> size) ^ a[r + size]) & low;
            a[r] ^= t << size;
            a[r + size] ^= t;
        }
        size >>= 1;
        low ^= low << size;
    }
}

/// One chunk's directions and weights as lanes, 4 directions to a group
/// (padded with zero directions, which face no point), for the merge.
struct MergeLanes {
    start: usize,
    count: usize,
    dirs: Vec<[f32x4; 3]>,
    weights: Vec<f32x4>,
    /// The lane mask of each 4-bit pattern.
    masks: [f32x4; 16],
}

impl MergeLanes {
    fn new(job: &DirectionalJob<'_>, start: usize, end: usize) -> MergeLanes {
        let count = end - start;
        let lane = |g: usize, f: &dyn Fn(usize) -> f32| {
            f32x4::from([0, 1, 2, 3].map(|l| {
                let j = 4 * g + l;
                if j < count {
                    f(start + j)
                } else {
                    0.0
                }
            }))
        };
        let groups = count.div_ceil(4);
        MergeLanes {
            start,
            count,
            dirs: (0..groups)
                .map(|g| {
                    [
                        lane(g, &|j| job.dirs()[j].x),
                        lane(g, &|j| job.dirs()[j].y),
                        lane(g, &|j| job.dirs()[j].z),
                    ]
                })
                .collect(),
            weights: (0..groups)
                .map(|g| lane(g, &|j| job.weights()[j]))
                .collect(),
            masks: std::array::from_fn(|m| {
                f32x4::from([0, 1, 2, 3].map(|l| {
                    if m >> l & 1 == 1 {
                        f32::from_bits(u32::MAX)
                    } else {
                        0.0
                    }
                }))
            }),
        }
    }

    /// Adds the chunk's free pairs of the points `first ..` (whose sums
    /// are `sums`) in direction order and returns the pairs counted. Per
    /// pair the operations of [`BvhDirectional`]: `cos = d · n` (the same
    /// products and sums in the same order, 4 directions in lanes), and a
    /// free pair's subset sum becomes `num + w cos`; the others keep their
    /// value (a blend, no branch: which way it goes is noise).
    fn add(
        &self,
        job: &DirectionalJob<'_>,
        bits: &[Vec<u64>],
        first: usize,
        sums: &mut [PointSums],
    ) -> u64 {
        let mut pairs = 0u64;
        // `first` is a multiple of 64: 64 points are one word of each
        // direction's bits, turned into one word of directions per point
        let mut lit64 = [0u64; 64];
        for (k, (s, normal)) in sums.iter_mut().zip(&job.normals()[first..]).enumerate() {
            if k % 64 == 0 {
                let word = (first + k) / 64;
                for (to, b) in lit64.iter_mut().zip(bits) {
                    *to = b[word];
                }
                lit64[self.count..].fill(0);
                transpose_bits(&mut lit64);
            }
            let lit_dirs = lit64[k % 64];
            let n = [normal.x, normal.y, normal.z].map(f32x4::splat);
            let half = |h: usize| f32x4::from([0, 1, 2, 3].map(|l| s.num[4 * h + l]));
            let mut num = [half(0), half(1)];
            for (g, (d, w)) in self.dirs.iter().zip(&self.weights).enumerate() {
                let cos = d[0] * n[0] + d[1] * n[1] + d[2] * n[2];
                let facing = cos.cmp_gt(f32x4::ZERO).move_mask() as usize;
                let free = facing & (lit_dirs >> (4 * g) & 15) as usize;
                pairs += u64::from(ONES[facing]);
                s.visible += ONES[free];
                // `start` is a multiple of 8: groups alternate halves
                let h = (self.start / 4 + g) % 2;
                num[h] = self.masks[free].blend(num[h] + *w * cos, num[h]);
            }
            for (h, half) in num.iter().enumerate() {
                s.num[4 * h..4 * h + 4].copy_from_slice(&half.to_array());
            }
        }
        pairs
    }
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
        DirectionalJob::new(triangles, origins, normals, dirs, weights, f32::INFINITY).unwrap()
    }

    #[test]
    fn jobs_are_checked_when_made() {
        let (o, n, d, w) = ([Vec3::ZERO], [Vec3::Z], [Vec3::Z], [1.0]);
        let t = f32::INFINITY;
        assert!(DirectionalJob::new(&[], &o, &n, &d, &w, t).is_ok());
        let check = |r: Result<DirectionalJob<'_>, JobError>| r.unwrap_err();
        assert!(matches!(
            check(DirectionalJob::new(&[], &o, &[], &d, &w, t)),
            JobError::PointCount { .. }
        ));
        assert!(matches!(
            check(DirectionalJob::new(&[], &o, &n, &d, &[], t)),
            JobError::DirectionCount { .. }
        ));
        assert!(matches!(
            check(DirectionalJob::new(&[], &o, &[Vec3::X * 2.0], &d, &w, t)),
            JobError::BadNormal { index: 0, .. }
        ));
        for bad in [Vec3::X, -Vec3::Z, Vec3::new(0.0, 0.0, 2.0)] {
            assert!(matches!(
                check(DirectionalJob::new(&[], &o, &n, &[bad], &w, t)),
                JobError::BadDirection { index: 0, .. }
            ));
        }
        assert!(matches!(
            check(DirectionalJob::new(&[], &o, &n, &d, &[f32::NAN], t)),
            JobError::BadWeight { .. }
        ));
        for bad in [0.0, -1.0, f32::NAN] {
            assert!(matches!(
                check(DirectionalJob::new(&[], &o, &n, &d, &w, bad)),
                JobError::BadTMax(_)
            ));
        }
    }

    #[test]
    fn transpose_bits_swaps_rows_and_columns() {
        let mut a = [0u64; 64];
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        for r in &mut a {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            *r = x;
        }
        let mut t = a;
        transpose_bits(&mut t);
        for (r, row) in t.iter().enumerate() {
            for (c, column) in a.iter().enumerate() {
                assert_eq!(row >> c & 1, column >> r & 1, "{r} {c}");
            }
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
        // the second point on a wall facing +x, 10 m away
        let origins = [Vec3::new(0.0, 0.0, 0.001), Vec3::new(10.0, 0.0, 0.5)];
        let normals = [Vec3::Z, Vec3::X];
        let dirs = [
            Vec3::Z,
            Vec3::new(0.9, 0.0, 0.1).normalize(),
            Vec3::new(-0.9, 0.0, 0.1).normalize(),
        ];
        let weights = [1.0, 2.0, 3.0];
        let mut out = [PointSums::default(); 2];
        let stats = BvhDirectional { bvh: &bvh }
            .accumulate(&job(&roof, &origins, &normals, &dirs, &weights), &mut out);
        // under the roof: straight up blocked, the low ones free
        assert_eq!(out[0].visible, 2);
        assert_eq!(out[0].num[0], 0.0);
        assert!((out[0].num[1] - 2.0 * dirs[1].z).abs() < 1e-6);
        // the wall: up and the one towards -x are behind it, never asked
        assert_eq!(out[1].visible, 1);
        assert!((out[1].num[1] - 2.0 * dirs[1].x).abs() < 1e-6);
        assert_eq!(stats.pairs, 4);
    }
}
