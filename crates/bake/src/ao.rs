//! The per-point AO estimator: how much of the sky a surface point sees.
//!
//! `A(x, n) = Σ w_i V_i max(0, d_i·n) / Σ w_i max(0, d_i·up)` (see
//! `DESIGN.md` and `docs/adr/0002`), with directions either drawn per point
//! (stratified, cosine-weighted around n: then A is `π/E` times the mean of
//! `V·L` over the directions above the horizon, see
//! [`skylit_sky::CosineLattice`]) or taken from global sets
//! ([`skylit_sky::DirectionSets`]: a point sees the whole set its position
//! hashes to). Directions at or below the horizon are dark and never
//! traced.
//!
//! # Standard error
//!
//! The N directions of a point are split into K = min(8, N) interleaved
//! subsets (direction i goes to subset i mod K), each itself a stratified
//! set. Each subset gives its own estimate `A_k` (same formula, its own
//! directions only); the reported standard error is
//! `sd(A_1 … A_K) / √K`, the sample standard deviation (K − 1 in the
//! denominator) of the subset estimates over √K. The subsets share one
//! per-point shift, so this is an estimate, and a conservative one: the
//! full stratified set is more accurate than K independent subsets. With
//! K < 2 (a single direction) the error is unknown and reported as ∞.

use std::sync::Arc;

use glam::Vec3;
use rayon::prelude::*;
use skylit_sky::{CosineLattice, DirectionSets, Directions, PointFrame, Sampling, Sky, SkyError};
use skylit_visibility::directional::PointSums;
use skylit_visibility::{offset_ray_origin, Bvh, TraceStats};

use crate::shares::Share;

/// Interleaved subsets for the standard error (the per-direction backends'
/// [`skylit_visibility::directional::SUBSETS`]).
const SUBSETS: usize = skylit_visibility::directional::SUBSETS;

/// Directions generated and traced together (one traversal stack each).
const BUNDLE: usize = 64;

/// Points per rayon task in [`AoEngine::estimate_many`]: large enough to
/// amortise scheduling, small enough to balance 2 to 64 threads.
const POINTS_PER_TASK: usize = 64;

/// What is wrong with AO settings.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AoError {
    /// Zero directions per point or per set.
    #[error("rays per point must be at least 1, got 0")]
    NoRays,
    /// More directions than [`MAX_RAYS`].
    #[error("{0} rays is more than {MAX_RAYS}, the most a point can use (the estimate's standard error falls as 1/sqrt(rays): at {MAX_RAYS} it is below 0.002, far under the texel and model errors)")]
    TooManyRays(u32),
    /// A maximum occluder distance that is not a positive number.
    #[error("max distance must be > 0 m, got {0}")]
    BadMaxDistance(f32),
    /// The global direction set could not be made.
    #[error("global direction set: {0}")]
    Directions(#[from] SkyError),
}

/// Most directions per point or in a global set: a direction set costs 16
/// bytes a direction and every point traces them all, so without a cap
/// `--rays 4294967295` would ask for 64 GiB before the first ray.
pub const MAX_RAYS: u32 = 1 << 16;

/// How AO is estimated; typed at the edge, no defaults chosen downstream.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AoSettings {
    /// Sky radiance model.
    pub sky: Sky,
    /// Per-point directions or global sets, each with its size (`--rays`;
    /// in a texel bake per texel).
    pub sampling: Sampling,
    /// Occluders farther than this (metres) are ignored; `None`: any distance.
    pub max_distance: Option<f32>,
}

impl AoSettings {
    /// Checks what can be checked before any work: at least one and at most
    /// [`MAX_RAYS`] directions, 1 to [`DirectionSets::MAX`] global sets, a
    /// positive maximum distance.
    pub fn check(&self) -> Result<(), AoError> {
        let n = self.sampling.rays();
        if n == 0 {
            return Err(AoError::NoRays);
        }
        if n > MAX_RAYS {
            return Err(AoError::TooManyRays(n));
        }
        if let Sampling::Global { sets, .. } = self.sampling {
            if sets == 0 || sets > DirectionSets::MAX {
                return Err(AoError::Directions(SkyError::BadSetCount {
                    count: sets,
                    max: DirectionSets::MAX,
                }));
            }
        }
        if let Some(d) = self.max_distance {
            if d.is_nan() || d <= 0.0 {
                return Err(AoError::BadMaxDistance(d));
            }
        }
        Ok(())
    }
}

/// One point's AO.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// A in [0, 1] (1 = open horizontal ground); NaN for a non-finite
    /// point or a normal that cannot be normalised.
    pub value: f32,
    /// Standard error of `value` (see the module doc); 0 where every
    /// subset agrees, ∞ with a single direction.
    pub std_error: f32,
    /// Rays actually traced (directions above the horizon).
    pub rays_traced: u32,
}

/// The directions the engine draws from.
#[derive(Debug, Clone)]
enum Sampler {
    /// Per-point lattice and the factor π / E of the sky.
    PerPoint { lattice: CosineLattice, scale: f32 },
    /// The global sets.
    Global(DirectionSets),
}

/// Estimates AO of surface points against one BVH (shared, so that a
/// texel bake can make its own per-sample engine over the caller's BVH).
#[derive(Debug, Clone)]
pub struct AoEngine {
    bvh: Arc<Bvh>,
    settings: AoSettings,
    sampler: Sampler,
}

/// Per-subset sums of one point (or texel): numerator and denominator of
/// each subset's A, and the rays traced.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SubsetSums {
    pub(crate) num: [f32; SUBSETS],
    pub(crate) den: [f32; SUBSETS],
    pub(crate) traced: u32,
}

impl AoEngine {
    /// An engine for `bvh` with `settings` (checked here, once).
    pub fn new(bvh: impl Into<Arc<Bvh>>, settings: AoSettings) -> Result<AoEngine, AoError> {
        if let Some(d) = settings.max_distance {
            if d.is_nan() || d <= 0.0 {
                return Err(AoError::BadMaxDistance(d));
            }
        }
        let n = settings.sampling.rays();
        if n > MAX_RAYS {
            return Err(AoError::TooManyRays(n));
        }
        let sampler = match settings.sampling {
            Sampling::PerPoint { rays } => {
                if rays == 0 {
                    return Err(AoError::NoRays);
                }
                let scale = std::f32::consts::PI / settings.sky.horizontal_irradiance();
                Sampler::PerPoint {
                    lattice: CosineLattice::new(rays),
                    scale,
                }
            }
            Sampling::Global { directions, sets } => {
                if directions == 0 {
                    return Err(AoError::NoRays);
                }
                Sampler::Global(DirectionSets::interleaved(directions, settings.sky, sets)?)
            }
        };
        Ok(AoEngine {
            bvh: bvh.into(),
            settings,
            sampler,
        })
    }

    /// The BVH traced against.
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// The BVH, shared.
    pub fn shared_bvh(&self) -> &Arc<Bvh> {
        &self.bvh
    }

    /// The settings.
    pub fn settings(&self) -> &AoSettings {
        &self.settings
    }

    /// AO of the surface point `p` with geometric normal `n` (the side that
    /// faces the sky; normalised here).
    pub fn estimate(&self, p: Vec3, n: Vec3) -> Estimate {
        self.estimate_counted(p, n, &mut TraceStats::default())
    }

    /// [`AoEngine::estimate`], adding the traversal work to `stats`.
    pub fn estimate_counted(&self, p: Vec3, n: Vec3, stats: &mut TraceStats) -> Estimate {
        // refuse what cannot be a surface point
        let n = n.normalize_or_zero();
        if !p.is_finite() || n == Vec3::ZERO {
            return Estimate {
                value: f32::NAN,
                std_error: f32::NAN,
                rays_traced: 0,
            };
        }
        // offset the origin along the geometric normal
        let origin = offset_ray_origin(p, n);
        let t_max = self.settings.max_distance.unwrap_or(f32::INFINITY);
        // trace into subset sums, then combine
        let (sums, count, value_scale) = match &self.sampler {
            Sampler::PerPoint { lattice, scale } => match self.settings.sky {
                Sky::Uniform => (
                    self.trace_lattice(lattice, lattice.frame(p, n), origin, t_max, |_| 1.0, stats),
                    lattice.len(),
                    *scale,
                ),
                Sky::CieOvercast => (
                    self.trace_lattice(
                        lattice,
                        lattice.frame(p, n),
                        origin,
                        t_max,
                        |d| Sky::CieOvercast.radiance(d),
                        stats,
                    ),
                    lattice.len(),
                    *scale,
                ),
            },
            Sampler::Global(sets) => {
                let set = sets.get(sets.of_point(p));
                (
                    self.trace_global(set.dirs(), set.weights(), n, origin, t_max, stats),
                    set.len(),
                    1.0,
                )
            }
        };
        combine(
            &sums,
            count,
            value_scale,
            matches!(self.sampler, Sampler::Global(_)),
        )
    }

    /// Per-point lattice: subset k sums `L(d)` of the unblocked directions
    /// above the horizon in `num`, and counts its directions in `den`.
    /// Directions are generated and traced in bundles of [`BUNDLE`], which
    /// share one traversal stack.
    #[inline]
    fn trace_lattice(
        &self,
        lattice: &CosineLattice,
        frame: PointFrame,
        origin: Vec3,
        t_max: f32,
        radiance: impl Fn(Vec3) -> f32,
        stats: &mut TraceStats,
    ) -> SubsetSums {
        let mut sums = SubsetSums {
            num: [0.0; SUBSETS],
            den: [0.0; SUBSETS],
            traced: 0,
        };
        let k = SUBSETS.min(lattice.len());
        let mut dirs = [Vec3::ZERO; BUNDLE];
        let mut subset_of = [0usize; BUNDLE];
        let mut occluded = [false; BUNDLE];
        let mut subset = 0;
        for start in (0..lattice.len()).step_by(BUNDLE) {
            // generate; reject directions below the horizon: dark, not traced
            let mut m = 0;
            for i in start..lattice.len().min(start + BUNDLE) {
                let d = lattice.direction(&frame, i);
                sums.den[subset] += 1.0;
                if d.z > 0.0 {
                    dirs[m] = d;
                    subset_of[m] = subset;
                    m += 1;
                }
                subset += 1;
                if subset == k {
                    subset = 0;
                }
            }
            // trace, then add up the unblocked ones
            self.bvh
                .occluded_bundle(origin, &dirs[..m], t_max, &mut occluded[..m], stats);
            sums.traced += m as u32;
            for j in 0..m {
                if !occluded[j] {
                    sums.num[subset_of[j]] += radiance(dirs[j]);
                }
            }
        }
        sums
    }

    /// The global sets this engine traces, if it was made for them.
    pub fn global_sets(&self) -> Option<&DirectionSets> {
        match &self.sampler {
            Sampler::Global(sets) => Some(sets),
            Sampler::PerPoint { .. } => None,
        }
    }

    /// The per-subset sums `Σ w V max(0, d·n)` of the surface point `p`
    /// (normal `n`, normalised here) over one texel sample's `share` of a
    /// global set, and the rays traced; `None` for a point that cannot be
    /// estimated. The texel's value comes from
    /// [`crate::shares::TexelShares::texel_value`].
    pub fn share_sums(
        &self,
        share: &Share,
        p: Vec3,
        n: Vec3,
        stats: &mut TraceStats,
    ) -> Option<([f32; SUBSETS], u32)> {
        let n = n.normalize_or_zero();
        if !p.is_finite() || n == Vec3::ZERO {
            return None;
        }
        let origin = offset_ray_origin(p, n);
        let t_max = self.settings.max_distance.unwrap_or(f32::INFINITY);
        let sums = self.trace_global(share.dirs(), share.weights(), n, origin, t_max, stats);
        Some((sums.num, sums.traced))
    }

    /// Global directions `dirs` with weights `weights`: subset k sums
    /// `w V max(0, d·n)` in `num` and `w max(0, d.z)` in `den` (direction
    /// i in subset `i % K`); directions behind the surface are not traced.
    #[inline]
    fn trace_global(
        &self,
        set_dirs: &[Vec3],
        set_weights: &[f32],
        n: Vec3,
        origin: Vec3,
        t_max: f32,
        stats: &mut TraceStats,
    ) -> SubsetSums {
        let mut sums = SubsetSums {
            num: [0.0; SUBSETS],
            den: [0.0; SUBSETS],
            traced: 0,
        };
        let k = SUBSETS.min(set_dirs.len());
        let mut dirs = [Vec3::ZERO; BUNDLE];
        let mut contribution = [(0usize, 0.0f32); BUNDLE];
        let mut occluded = [false; BUNDLE];
        for start in (0..set_dirs.len()).step_by(BUNDLE) {
            // directions in front of the surface
            let mut m = 0;
            for i in start..set_dirs.len().min(start + BUNDLE) {
                let (d, w) = (set_dirs[i], set_weights[i]);
                sums.den[i % k] += w * d.z;
                let cos = d.dot(n);
                if cos > 0.0 {
                    dirs[m] = d;
                    contribution[m] = (i % k, w * cos);
                    m += 1;
                }
            }
            // trace, then add up the unblocked ones
            self.bvh
                .occluded_bundle(origin, &dirs[..m], t_max, &mut occluded[..m], stats);
            sums.traced += m as u32;
            for j in 0..m {
                if !occluded[j] {
                    sums.num[contribution[j].0] += contribution[j].1;
                }
            }
        }
        sums
    }

    /// AO of many points in parallel. Deterministic whatever the thread
    /// count: each point's directions (or set) come from its own position, and the
    /// points are traced in Morton order (coherent memory access) but
    /// returned in input order.
    pub fn estimate_many(&self, points: &[(Vec3, Vec3)]) -> Vec<Estimate> {
        self.estimate_many_counted(points).0
    }

    /// [`AoEngine::estimate_many`] with the summed traversal work.
    pub fn estimate_many_counted(&self, points: &[(Vec3, Vec3)]) -> (Vec<Estimate>, TraceStats) {
        // sort spatially so neighbouring tasks touch the same BVH nodes
        let order = morton_order(points);
        // trace in chunks, each with its own counters
        let chunks: Vec<(Vec<Estimate>, TraceStats)> = order
            .par_chunks(POINTS_PER_TASK)
            .map(|chunk| {
                let mut stats = TraceStats::default();
                let estimates = chunk
                    .iter()
                    .map(|&i| {
                        let (p, n) = points[i as usize];
                        self.estimate_counted(p, n, &mut stats)
                    })
                    .collect();
                (estimates, stats)
            })
            .collect();
        // back to input order
        let mut out = vec![
            Estimate {
                value: f32::NAN,
                std_error: f32::NAN,
                rays_traced: 0
            };
            points.len()
        ];
        let mut stats = TraceStats::default();
        for (chunk, (estimates, s)) in order.chunks(POINTS_PER_TASK).zip(chunks) {
            stats.merge(s);
            for (&i, e) in chunk.iter().zip(estimates) {
                out[i as usize] = e;
            }
        }
        (out, stats)
    }
}

/// The point-independent half of the global-set estimator: per subset,
/// `Σ w max(0, d.z)` over the set's directions (subset `i % K`), summed in
/// the same order as the ray path so that both give the same bits.
pub fn global_denominators(set: &Directions) -> [f32; SUBSETS] {
    let mut den = [0.0f32; SUBSETS];
    let k = SUBSETS.min(set.len()).max(1);
    for (i, (d, w)) in set.dirs().iter().zip(set.weights()).enumerate() {
        den[i % k] += w * d.z;
    }
    den
}

/// A point's estimate from the sums a per-direction backend accumulated
/// for it over the global set (`den` from [`global_denominators`] of the
/// same set, `traced` the directions in front of its surface): the same
/// formula and standard error as [`AoEngine::estimate`] with that set.
pub fn estimate_from_sums(
    sums: &PointSums,
    den: &[f32; SUBSETS],
    count: usize,
    traced: u32,
) -> Estimate {
    combine(
        &SubsetSums {
            num: sums.num,
            den: *den,
            traced,
        },
        count,
        1.0,
        true,
    )
}

/// The estimate of a point that cannot be estimated (non-finite position,
/// normal that cannot be normalised).
pub const NO_ESTIMATE: Estimate = Estimate {
    value: f32::NAN,
    std_error: f32::NAN,
    rays_traced: 0,
};

/// Value and standard error from the subset sums.
///
/// Per-point lattice: `A = scale · Σ num / N`, subset `A_k = scale · num_k / den_k`
/// (`den_k` counts the subset's directions). Global set: `A = Σ num / Σ den`,
/// `A_k = num_k / den_k`.
pub(crate) fn combine(sums: &SubsetSums, count: usize, scale: f32, global: bool) -> Estimate {
    let k = SUBSETS.min(count);
    let num: f32 = sums.num[..k].iter().sum();
    let den: f32 = sums.den[..k].iter().sum();
    let value = if global {
        num / den
    } else {
        scale * num / count as f32
    };
    let subset_value = |j: usize| {
        if sums.den[j] > 0.0 {
            scale * sums.num[j] / sums.den[j]
        } else {
            0.0
        }
    };
    let std_error = if k < 2 {
        f32::INFINITY
    } else {
        let mean = (0..k).map(subset_value).sum::<f32>() / k as f32;
        let var = (0..k)
            .map(|j| (subset_value(j) - mean).powi(2))
            .sum::<f32>()
            / (k - 1) as f32;
        (var / k as f32).sqrt()
    };
    Estimate {
        value,
        std_error,
        rays_traced: sums.traced,
    }
}

/// Indices of `points` sorted by the Morton code of their position (10 bits
/// per axis in the points' box; ties by index, so the order is
/// deterministic). Neighbours in this order are neighbours in space.
pub fn morton_order(points: &[(Vec3, Vec3)]) -> Vec<u32> {
    // quantise positions into the points' box, 10 bits per axis
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for (p, _) in points.iter().filter(|(p, _)| p.is_finite()) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let scale = 1023.0 / (hi - lo).max(Vec3::splat(1e-6));
    let mut keyed: Vec<(u32, u32)> = points
        .iter()
        .enumerate()
        .map(|(i, (p, _))| {
            let q = ((*p - lo) * scale).clamp(Vec3::ZERO, Vec3::splat(1023.0));
            let q = if q.is_finite() { q } else { Vec3::ZERO };
            (
                spread3(q.x as u32) | (spread3(q.y as u32) << 1) | (spread3(q.z as u32) << 2),
                i as u32,
            )
        })
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Spreads the low 10 bits of `x` to every third bit.
fn spread3(mut x: u32) -> u32 {
    x &= 0x3ff;
    x = (x | (x << 16)) & 0x030000ff;
    x = (x | (x << 8)) & 0x0300f00f;
    x = (x | (x << 4)) & 0x030c30c3;
    x = (x | (x << 2)) & 0x09249249;
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread3_interleaves_bits() {
        assert_eq!(spread3(0b111), 0b1001001);
        assert_eq!(spread3(0x3ff).count_ones(), 10);
    }

    #[test]
    fn morton_order_is_a_permutation() {
        let pts: Vec<(Vec3, Vec3)> = (0..100)
            .map(|i| (Vec3::new((i * 37 % 100) as f32, i as f32, 0.0), Vec3::Z))
            .collect();
        let mut order = morton_order(&pts);
        order.sort_unstable();
        assert_eq!(order, (0..100).collect::<Vec<u32>>());
    }

    #[test]
    fn settings_are_checked() {
        let bvh = Arc::new(Bvh::build(&[]));
        for sampling in [
            Sampling::PerPoint { rays: 0 },
            Sampling::Global {
                directions: 0,
                sets: 1,
            },
        ] {
            let bad = AoSettings {
                sampling,
                ..AoSettings::default()
            };
            assert_eq!(
                AoEngine::new(bvh.clone(), bad).unwrap_err(),
                AoError::NoRays
            );
        }
        let bad = AoSettings {
            sampling: Sampling::Global {
                directions: 64,
                sets: 0,
            },
            ..AoSettings::default()
        };
        assert!(matches!(
            AoEngine::new(bvh.clone(), bad),
            Err(AoError::Directions(SkyError::BadSetCount { .. }))
        ));
        let bad = AoSettings {
            max_distance: Some(-1.0),
            ..AoSettings::default()
        };
        assert!(matches!(
            AoEngine::new(bvh, bad),
            Err(AoError::BadMaxDistance(_))
        ));
    }

    #[test]
    fn bad_points_give_nan_not_a_panic() {
        let engine = AoEngine::new(Bvh::build(&[]), AoSettings::default()).unwrap();
        assert!(engine
            .estimate(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::Z)
            .value
            .is_nan());
        assert!(engine.estimate(Vec3::ZERO, Vec3::ZERO).value.is_nan());
    }
}
