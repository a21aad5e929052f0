//! How the estimator picks directions ([`Sampling`]), and the interleaved
//! copies of a global set that per-direction backends answer
//! ([`DirectionSets`]; why: `docs/adr/0006`).

use glam::Vec3;

use crate::{Directions, Sky, SkyError};
use skylit_geom::hash::{hash_position, splitmix64};

/// How the AO estimator picks its directions, and how many: one value, so
/// a global set cannot carry a per-point ray count that disagrees with it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// `rays` stratified cosine-weighted directions around each point's
    /// normal, rotated per point by a hash of its position
    /// ([`crate::CosineLattice`]). In a texel bake `rays` counts per texel
    /// and is split among the texel's samples.
    PerPoint {
        /// Directions per point (per texel in a texel bake).
        rays: u32,
    },
    /// Global sets of `directions` directions each, `sets` of them
    /// interleaved ([`DirectionSets`]): a texel (or probe point) sees one
    /// whole set and its neighbours the others, so a per-direction backend
    /// answers each direction for all its points at once while the sets'
    /// errors do not line up into stripes. `sets: 1` is the paper's one
    /// set for every point.
    Global {
        /// Directions of each set (per texel in a texel bake).
        directions: u32,
        /// Interleaved sets, 1 to [`DirectionSets::MAX`].
        sets: u32,
    },
}

impl Default for Sampling {
    fn default() -> Sampling {
        Sampling::PerPoint { rays: 256 }
    }
}

impl Sampling {
    /// What a texel bake uses unless told otherwise: 256 directions a
    /// texel in [`DirectionSets::DEFAULT`] interleaved sets, which the
    /// per-direction backends answer, with less error per texel and after
    /// a 3×3 box filter than per-point sampling at the same rays
    /// (`docs/adr/0006`). ([`Sampling::default`], per-point, is what a
    /// probe point gets.)
    pub const TEXEL_DEFAULT: Sampling = Sampling::Global {
        directions: 256,
        sets: DirectionSets::DEFAULT,
    };

    /// Directions a texel or point is asked (`--rays`).
    pub fn rays(self) -> u32 {
        match self {
            Sampling::PerPoint { rays } => rays,
            Sampling::Global { directions, .. } => directions,
        }
    }

    /// True for global sets (what per-direction backends answer).
    pub fn is_global(self) -> bool {
        matches!(self, Sampling::Global { .. })
    }
}

/// `G` global direction sets that interleave: set `g` holds the
/// directions `m ≡ g (mod G)` of the spherical-Fibonacci set of `G · n`
/// ([`Directions::fibonacci`]), so each set is a stratified set of `n` and
/// all of them together the Fibonacci set of `G · n`.
///
/// Neighbouring texels get different sets ([`DirectionSets::of_texel`]):
/// each set's quadrature error is structured (along a street canyon every
/// direction's occluder edge lies at the same distance from the wall, so
/// one set for all leaves stripes), but the sets' structures sit in
/// different places, and what a 3×3 neighbourhood of texels sees together
/// is the `G · n` set, whose structure is `G` times finer and weaker.
///
/// Invariant (checked in [`DirectionSets::interleaved`]): 1 to
/// [`DirectionSets::MAX`] sets, each a [`Directions`] (open flat ground
/// exactly 1.0) of the same size. With one set it is
/// `Directions::fibonacci(n)` itself.
#[derive(Debug, Clone, PartialEq)]
pub struct DirectionSets {
    sets: Vec<Directions>,
}

/// Salt of the probe points' hash.
const POINT_SALT: u64 = 0x5E75_0FD1_AEC7_ED01;

impl DirectionSets {
    /// Most sets a bake may ask for.
    pub const MAX: u32 = 16;

    /// Sets of a texel bake by default: the fewest whose error after a 3×3
    /// box filter was measured below per-point sampling's at the same rays
    /// with a margin, under the uniform and the CIE sky (2 sets pass with
    /// 5 %, 3 with 27 %; `docs/bench/`).
    pub const DEFAULT: u32 = 3;

    /// `count` interleaved sets of `n` directions each, weighted for `sky`.
    pub fn interleaved(n: u32, sky: Sky, count: u32) -> Result<DirectionSets, SkyError> {
        if count == 0 || count > DirectionSets::MAX {
            return Err(SkyError::BadSetCount {
                count,
                max: DirectionSets::MAX,
            });
        }
        if count == 1 {
            return Ok(DirectionSets {
                sets: vec![Directions::fibonacci(n, sky)?],
            });
        }
        let all = Directions::fibonacci(n.saturating_mul(count), sky)?;
        let sets = (0..count as usize)
            .map(|g| {
                let dirs: Vec<Vec3> = all
                    .dirs()
                    .iter()
                    .skip(g)
                    .step_by(count as usize)
                    .copied()
                    .collect();
                let weights = dirs.iter().map(|&d| sky.radiance(d)).collect();
                Directions::new(dirs, weights)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(DirectionSets { sets })
    }

    /// Number of sets.
    pub fn len(&self) -> usize {
        self.sets.len()
    }

    /// Never true: there is at least one set.
    pub fn is_empty(&self) -> bool {
        self.sets.is_empty()
    }

    /// Set `g` (< `len()`).
    pub fn get(&self, g: usize) -> &Directions {
        &self.sets[g]
    }

    /// The sets in order.
    pub fn iter(&self) -> impl Iterator<Item = &Directions> {
        self.sets.iter()
    }

    /// Directions per set.
    pub fn directions(&self) -> usize {
        self.sets[0].len()
    }

    /// The set of the texel at column `x`, row `y` of its page:
    /// `(x + (G − 1) y) mod G`, constant along one diagonal and cycling
    /// along rows and columns, so that every 3×3 neighbourhood holds every
    /// set (exactly 3 times each for G = 3) and no two texels side by side
    /// share one.
    pub fn of_texel(&self, x: u32, y: u32) -> usize {
        let g = self.sets.len() as u64;
        ((u64::from(x) + (g - 1) * u64::from(y)) % g) as usize
    }

    /// The set of a point that is no texel (a probe point): by a hash of
    /// its position, so the same point always gets the same set.
    pub fn of_point(&self, p: Vec3) -> usize {
        (splitmix64(hash_position(p, POINT_SALT)) % self.sets.len() as u64) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn value(set: &Directions, n: Vec3) -> f32 {
        let num = set
            .dirs()
            .iter()
            .zip(set.weights())
            .fold(0.0f32, |s, (d, w)| s + w * d.dot(n).max(0.0));
        num / set.horizontal_sum()
    }

    #[test]
    fn one_set_is_the_fibonacci_set_and_more_sets_interleave_a_denser_one() {
        let one = DirectionSets::interleaved(64, Sky::CieOvercast, 1).unwrap();
        assert_eq!(
            one.get(0),
            &Directions::fibonacci(64, Sky::CieOvercast).unwrap()
        );
        let sets = DirectionSets::interleaved(64, Sky::CieOvercast, 3).unwrap();
        let all = Directions::fibonacci(192, Sky::CieOvercast).unwrap();
        assert_eq!((sets.len(), sets.directions()), (3, 64));
        for (m, d) in all.dirs().iter().enumerate() {
            assert_eq!(sets.get(m % 3).dirs()[m / 3], *d);
        }
    }

    #[test]
    fn every_set_keeps_open_ground_at_exactly_one_and_walls_near_their_value() {
        for (sky, wall) in [(Sky::Uniform, 0.5), (Sky::CieOvercast, 0.396)] {
            for count in [2, 3, 4] {
                let sets = DirectionSets::interleaved(256, sky, count).unwrap();
                for set in sets.iter() {
                    assert_eq!(value(set, Vec3::Z), 1.0);
                    let v = value(set, Vec3::X);
                    assert!((v - wall).abs() < 0.01, "{sky:?} {count}: {v}");
                }
            }
        }
    }

    #[test]
    fn every_3x3_neighbourhood_holds_every_set_and_neighbours_differ() {
        for count in 2..=4u32 {
            let sets = DirectionSets::interleaved(16, Sky::Uniform, count).unwrap();
            for (x0, y0) in [(0, 0), (5, 7), (1000, 3)] {
                let mut seen = vec![0; count as usize];
                for y in y0..y0 + 3 {
                    for x in x0..x0 + 3 {
                        seen[sets.of_texel(x, y)] += 1;
                        assert_ne!(sets.of_texel(x, y), sets.of_texel(x + 1, y));
                        assert_ne!(sets.of_texel(x, y), sets.of_texel(x, y + 1));
                    }
                }
                assert!(seen.iter().all(|&s| s >= 2), "{count}: {seen:?}");
                if count == 3 {
                    assert_eq!(seen, [3, 3, 3]);
                }
            }
        }
    }

    #[test]
    fn set_counts_are_checked() {
        for count in [0, DirectionSets::MAX + 1] {
            assert!(matches!(
                DirectionSets::interleaved(16, Sky::Uniform, count),
                Err(SkyError::BadSetCount { .. })
            ));
        }
        let sets = DirectionSets::interleaved(16, Sky::Uniform, 3).unwrap();
        let p = Vec3::new(1.0, 2.0, 3.0);
        assert_eq!(sets.of_point(p), sets.of_point(p));
        assert_eq!(Sampling::default(), Sampling::PerPoint { rays: 256 });
        let global = Sampling::Global {
            directions: 128,
            sets: 3,
        };
        assert_eq!((global.rays(), global.is_global()), (128, true));
    }
}
