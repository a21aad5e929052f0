//! Global direction sets shared among the sample points of a texel.
//!
//! A texel sees one of the interleaved global sets
//! ([`skylit_sky::DirectionSets::of_texel`]: neighbouring texels see
//! different ones). With N directions a set and S samples per texel,
//! sample k of a texel is asked only the directions `j ≡ k (mod S)` of its
//! texel's set: its *share*. A texel then costs N point-direction pairs
//! whatever its supersampling, as the per-point ray path splits `--rays`
//! among a texel's samples, and every direction of the set is still asked
//! once per texel, from one of its sample points.
//!
//! The texel's value is the global-set estimator over all its shares at
//! once (`DESIGN.md`, `docs/adr/0002`):
//!
//! `A = Σ_k Σ_{j ∈ share k} w_j V_kj max(0, d_j·n_k) / Σ_k Σ_{j ∈ share k} w_j d_j.z`,
//!
//! the sums over the texel's samples k that could be estimated (a sample
//! that could not leaves its share's directions out of both sums). Where
//! the samples coincide this is the one-point estimate with the whole set;
//! with one sample per texel it is exactly that estimate.
//!
//! Standard error: direction m of a share (`j = k + m S`) goes to subset
//! `m mod K` of its sample, K = min(8, share size), so each subset of the
//! texel (summed over its samples) holds every S·K-th block of S
//! directions, from every sample point; the error is that of the
//! [`crate::ao`] estimator over these K subsets.

use glam::Vec3;
use skylit_atlas::TexelRef;
use skylit_sky::{DirectionSets, Directions};
use skylit_visibility::directional::SUBSETS;

use crate::ao::{combine, SubsetSums};
use crate::lightmap::OpenCache;

/// The directions one sample of a texel is asked, with their weights and
/// per-subset denominators.
#[derive(Debug, Clone, PartialEq)]
pub struct Share {
    dirs: Vec<Vec3>,
    weights: Vec<f32>,
    /// `Σ w max(0, d.z)` per subset (direction m in subset `m % K`).
    den: [f32; SUBSETS],
}

impl Share {
    /// Its unit directions, in set order.
    pub fn dirs(&self) -> &[Vec3] {
        &self.dirs
    }

    /// Their weights (the set's normalised weights).
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }
}

/// Global sets, each split into one [`Share`] per sample of a texel.
#[derive(Debug, Clone, PartialEq)]
pub struct TexelShares {
    /// The sets, for [`DirectionSets::of_texel`].
    sets: DirectionSets,
    /// `shares[g][k]`: sample k's share of set g.
    shares: Vec<Vec<Share>>,
    /// Subsets of the standard error, K = min(8, largest share).
    subsets: usize,
}

impl TexelShares {
    /// Every set of `sets` split among `samples_per_texel` samples (at
    /// least one; a share may be empty where there are more samples than
    /// directions).
    pub fn new(sets: &DirectionSets, samples_per_texel: u32) -> TexelShares {
        let count = samples_per_texel.max(1) as usize;
        let subsets = SUBSETS.min(sets.directions().div_ceil(count)).max(1);
        let split = |set: &Directions| -> Vec<Share> {
            (0..count)
                .map(|k| {
                    let (mut dirs, mut weights) = (Vec::new(), Vec::new());
                    let mut den = [0.0f32; SUBSETS];
                    for (m, j) in (k..set.len()).step_by(count).enumerate() {
                        let (d, w) = (set.dirs()[j], set.weights()[j]);
                        den[m % subsets] += w * d.z;
                        dirs.push(d);
                        weights.push(w);
                    }
                    Share { dirs, weights, den }
                })
                .collect()
        };
        TexelShares {
            sets: sets.clone(),
            shares: sets.iter().map(split).collect(),
            subsets,
        }
    }

    /// Number of shares of each set: the samples per texel.
    pub fn samples(&self) -> usize {
        self.shares[0].len()
    }

    /// Number of sets.
    pub fn sets(&self) -> usize {
        self.shares.len()
    }

    /// The set texel `t` sees.
    pub fn set_of(&self, t: TexelRef) -> usize {
        self.sets.of_texel(t.x, t.y)
    }

    /// The share of sample `k` of a texel that sees set `g`.
    pub fn share(&self, g: usize, k: usize) -> &Share {
        let set = &self.shares[g];
        &set[k % set.len()]
    }

    /// A texel's value and standard error from its estimated samples, for
    /// a texel that sees set `g`:
    /// `(k, num, n)` per sample, with `k` its index in the texel, `num` its
    /// per-subset sums `Σ w V max(0, d·n)` over its share and `n` its
    /// normal. With `relative`, both are divided by the mean open-sky value
    /// of the normals (the value at most 1). `(0, 0)` when no sample could
    /// be estimated.
    pub fn texel_value(
        &self,
        g: usize,
        samples: impl IntoIterator<Item = (usize, [f32; SUBSETS], Vec3)>,
        mut relative: Option<&mut OpenCache<'_>>,
    ) -> (f32, f32) {
        // the texel's subset sums
        let mut sums = SubsetSums {
            num: [0.0; SUBSETS],
            den: [0.0; SUBSETS],
            traced: 0,
        };
        let (mut open, mut n) = (0.0f32, 0u32);
        for (k, num, normal) in samples {
            let share = self.share(g, k);
            for (s, (total, den)) in sums.num.iter_mut().zip(&mut sums.den).enumerate() {
                *total += num[s];
                *den += share.den[s];
            }
            open += relative
                .as_deref_mut()
                .map_or(1.0, |o| o.value(normal).max(1e-3));
            n += 1;
        }
        // the estimator over them
        let e = combine(&sums, self.subsets, 1.0, true);
        if n == 0 || !e.value.is_finite() {
            return (0.0, 0.0);
        }
        match relative {
            None => (e.value, e.std_error),
            Some(_) => {
                let open = open / n as f32;
                ((e.value / open).min(1.0), e.std_error / open)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ao::{estimate_from_sums, global_denominators};
    use crate::lightmap::OpenSky;
    use skylit_sky::Sky;
    use skylit_visibility::directional::PointSums;

    /// Per-subset sums of an unobstructed point with normal `n` over `share`.
    fn open_sums(share: &Share, subsets: usize, n: Vec3) -> [f32; SUBSETS] {
        let mut num = [0.0; SUBSETS];
        for (m, (d, w)) in share.dirs().iter().zip(share.weights()).enumerate() {
            let cos = d.dot(n);
            if cos > 0.0 {
                num[m % subsets] += w * cos;
            }
        }
        num
    }

    fn one_set(n: u32, sky: Sky) -> (Directions, DirectionSets) {
        let sets = DirectionSets::interleaved(n, sky, 1).unwrap();
        (sets.get(0).clone(), sets)
    }

    #[test]
    fn shares_partition_the_set_in_interleaved_order() {
        let (set, sets) = one_set(10, Sky::Uniform);
        let shares = TexelShares::new(&sets, 4);
        assert_eq!((shares.samples(), shares.sets()), (4, 1));
        let sizes: Vec<usize> = (0..4).map(|k| shares.share(0, k).dirs().len()).collect();
        assert_eq!(sizes, [3, 3, 2, 2]);
        assert_eq!(shares.share(0, 1).dirs()[2], set.dirs()[9]);
        assert_eq!(shares.share(0, 5), shares.share(0, 1));
        // more samples than directions: the extra shares are empty
        let few = TexelShares::new(&sets, 12);
        assert_eq!(few.share(0, 10).dirs().len(), 0);
        assert_eq!(few.share(0, 9).dirs(), &set.dirs()[9..10]);
    }

    #[test]
    fn each_set_is_split_and_texels_see_the_sets_in_their_pattern() {
        let sets = DirectionSets::interleaved(64, Sky::Uniform, 3).unwrap();
        let shares = TexelShares::new(&sets, 4);
        assert_eq!(shares.sets(), 3);
        for g in 0..3 {
            assert_eq!(shares.share(g, 2).dirs()[1], sets.get(g).dirs()[6]);
        }
        let t = |x, y| TexelRef { page: 0, x, y };
        assert_eq!(shares.set_of(t(4, 7)), sets.of_texel(4, 7));
        assert_ne!(shares.set_of(t(4, 7)), shares.set_of(t(5, 7)));
    }

    #[test]
    fn one_sample_per_texel_is_the_one_point_estimate() {
        let (set, sets) = one_set(256, Sky::CieOvercast);
        let shares = TexelShares::new(&sets, 1);
        let n = Vec3::new(0.6, 0.0, 0.8);
        let mut sums = PointSums {
            num: open_sums(shares.share(0, 0), 8, n),
            visible: 0,
        };
        sums.num[3] *= 0.5;
        let one = estimate_from_sums(&sums, &global_denominators(&set), set.len(), 0);
        let (value, se) = shares.texel_value(0, [(0, sums.num, n)], None);
        assert_eq!((value, se), (one.value, one.std_error));
    }

    #[test]
    fn open_texels_get_the_whole_sets_value() {
        // flat open ground is exactly 1 and a wall about 1/2 (the set's
        // own value), whatever the split, the set and with a missing sample
        let sets = DirectionSets::interleaved(256, Sky::Uniform, 3).unwrap();
        for spt in [2, 4, 9] {
            let shares = TexelShares::new(&sets, spt);
            for g in 0..3 {
                for (n, expected) in [(Vec3::Z, 1.0), (Vec3::X, 0.5)] {
                    let texel: Vec<_> = (0..spt as usize)
                        .map(|k| (k, open_sums(shares.share(g, k), shares.subsets, n), n))
                        .collect();
                    let (value, _) = shares.texel_value(g, texel.iter().copied(), None);
                    assert!((value - expected).abs() < 0.01, "{spt} {n}: {value}");
                    let (partial, _) = shares.texel_value(g, texel[1..].iter().copied(), None);
                    assert!((partial - expected).abs() < 0.02, "{spt} {n}: {partial}");
                }
                let ground: Vec<_> = (0..spt as usize)
                    .map(|k| {
                        (
                            k,
                            open_sums(shares.share(g, k), shares.subsets, Vec3::Z),
                            Vec3::Z,
                        )
                    })
                    .collect();
                let (value, se) = shares.texel_value(g, ground, None);
                assert!((value - 1.0).abs() < 1e-5 && se < 1e-5, "{value} {se}");
            }
        }
    }

    #[test]
    fn relative_divides_by_the_open_value_of_the_normals() {
        // an open wall is 1 relative to itself; half its sky blocked, 1/2
        let (_, sets) = one_set(256, Sky::Uniform);
        let shares = TexelShares::new(&sets, 4);
        let open = OpenSky::new(Sky::Uniform).unwrap();
        let wall: Vec<_> = (0..4)
            .map(|k| {
                (
                    k,
                    open_sums(shares.share(0, k), shares.subsets, Vec3::X),
                    Vec3::X,
                )
            })
            .collect();
        let mut open = OpenCache::new(&open);
        let (value, _) = shares.texel_value(0, wall.iter().copied(), Some(&mut open));
        assert!((value - 1.0).abs() < 0.01, "{value}");
        let half = wall.iter().map(|&(k, num, n)| (k, num.map(|x| x / 2.0), n));
        let (value, _) = shares.texel_value(0, half, Some(&mut open));
        assert!((value - 0.5).abs() < 0.01, "{value}");
    }

    #[test]
    fn texels_without_samples_are_zero_not_nan() {
        let (_, sets) = one_set(64, Sky::Uniform);
        let shares = TexelShares::new(&sets, 4);
        assert_eq!(shares.texel_value(0, [], None), (0.0, 0.0));
    }
}
