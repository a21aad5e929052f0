//! Fixed direction sets shared by every point (the paper's Ω′).

use glam::Vec3;

use crate::{Sky, SkyError};

/// A set of sky directions with weights.
///
/// Invariant (checked in [`Directions::new`]): every direction is a unit
/// vector strictly above the horizon (`d.z > 0`), every weight is finite and
/// positive, and the weights are normalised so that open horizontal ground
/// gets exactly 1.0: [`Directions::horizontal_sum`] — `Σ w_i max(0, d_i·up)`
/// summed in index order in f32 — is the denominator of
/// `A = Σ w_i V_i max(0, d_i·n) / Σ w_i max(0, d_i·up)`, so with `n = up`
/// and nothing in the way both sums are the same float and A is 1.0 exactly.
/// A weight is the direction's solid angle times the sky radiance L(d).
#[derive(Debug, Clone, PartialEq)]
pub struct Directions {
    dirs: Vec<Vec3>,
    weights: Vec<f32>,
    horizontal_sum: f32,
}

/// Largest accepted deviation of a direction's length from 1.
const UNIT_TOLERANCE: f32 = 1e-4;

impl Directions {
    /// Checks the invariant and normalises the weights (their scale is free).
    pub fn new(dirs: Vec<Vec3>, weights: Vec<f32>) -> Result<Directions, SkyError> {
        // check the shape of the set
        if dirs.is_empty() {
            return Err(SkyError::Empty);
        }
        if dirs.len() != weights.len() {
            return Err(SkyError::LengthMismatch {
                directions: dirs.len(),
                weights: weights.len(),
            });
        }
        // check every direction and weight
        for (index, (&dir, &weight)) in dirs.iter().zip(&weights).enumerate() {
            let length = dir.length();
            if !length.is_finite() || (length - 1.0).abs() > UNIT_TOLERANCE {
                return Err(SkyError::NotUnit { index, dir, length });
            }
            if dir.z <= 0.0 {
                return Err(SkyError::BelowHorizon { index, dir });
            }
            if !weight.is_finite() || weight <= 0.0 {
                return Err(SkyError::BadWeight { index, weight });
            }
        }
        // normalise so that open ground sums to 1 (in f64, then rounded)
        let total: f64 = dirs
            .iter()
            .zip(&weights)
            .map(|(d, &w)| f64::from(w) * f64::from(d.z))
            .sum();
        let weights: Vec<f32> = weights
            .iter()
            .map(|&w| (f64::from(w) / total) as f32)
            .collect();
        if let Some(index) = weights.iter().position(|&w| w <= 0.0 || !w.is_finite()) {
            return Err(SkyError::BadWeight {
                index,
                weight: weights[index],
            });
        }
        let horizontal_sum = dirs
            .iter()
            .zip(&weights)
            .fold(0.0f32, |s, (d, &w)| s + w * d.z.max(0.0));
        Ok(Directions {
            dirs,
            weights,
            horizontal_sum,
        })
    }

    /// `n` spherical-Fibonacci points on the upper hemisphere (equal solid
    /// angle 2π/n each, so weight = L(d)): `z_i = 1 − (i + ½)/n`,
    /// `φ_i = 2π i / golden ratio`. Deterministic, no seed.
    pub fn fibonacci(n: u32, sky: Sky) -> Result<Directions, SkyError> {
        let golden = (1.0 + 5.0f64.sqrt()) / 2.0;
        let dirs: Vec<Vec3> = (0..n)
            .map(|i| {
                let z = 1.0 - (f64::from(i) + 0.5) / f64::from(n);
                let r = (1.0 - z * z).max(0.0).sqrt();
                let phi = std::f64::consts::TAU * (f64::from(i) / golden).fract();
                Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32)
            })
            .collect();
        let weights = dirs.iter().map(|&d| sky.radiance(d)).collect();
        Directions::new(dirs, weights)
    }

    /// Number of directions.
    pub fn len(&self) -> usize {
        self.dirs.len()
    }

    /// Never true: `new` refuses empty sets (kept for the `len` convention).
    pub fn is_empty(&self) -> bool {
        self.dirs.is_empty()
    }

    /// The unit directions, all with `z > 0`.
    pub fn dirs(&self) -> &[Vec3] {
        &self.dirs
    }

    /// The normalised weights, parallel to [`Directions::dirs`].
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }

    /// `Σ w_i max(0, d_i.z)` summed in index order: the AO denominator (≈ 1).
    pub fn horizontal_sum(&self) -> f32 {
        self.horizontal_sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall_value(set: &Directions) -> f32 {
        let n = Vec3::X;
        let num: f32 = set
            .dirs()
            .iter()
            .zip(set.weights())
            .map(|(d, w)| w * d.dot(n).max(0.0))
            .sum();
        num / set.horizontal_sum()
    }

    #[test]
    fn new_rejects_directions_below_the_horizon() {
        let err = Directions::new(vec![Vec3::Z, Vec3::X], vec![1.0, 1.0]).unwrap_err();
        assert!(matches!(err, SkyError::BelowHorizon { index: 1, .. }));
    }

    #[test]
    fn new_rejects_non_unit_and_bad_weights() {
        assert!(matches!(
            Directions::new(vec![Vec3::new(0.0, 0.0, 2.0)], vec![1.0]),
            Err(SkyError::NotUnit { .. })
        ));
        assert!(matches!(
            Directions::new(vec![Vec3::Z], vec![0.0]),
            Err(SkyError::BadWeight { .. })
        ));
        assert!(matches!(
            Directions::new(vec![Vec3::Z], vec![]),
            Err(SkyError::LengthMismatch { .. })
        ));
        assert!(matches!(
            Directions::new(vec![], vec![]),
            Err(SkyError::Empty)
        ));
    }

    #[test]
    fn open_ground_gets_exactly_one_under_both_skies() {
        for sky in [Sky::Uniform, Sky::CieOvercast] {
            let set = Directions::fibonacci(1000, sky).unwrap();
            let num = set
                .dirs()
                .iter()
                .zip(set.weights())
                .fold(0.0f32, |s, (d, w)| s + w * d.dot(Vec3::Z).max(0.0));
            assert_eq!(num / set.horizontal_sum(), 1.0);
        }
    }

    #[test]
    fn fibonacci_wall_matches_uniform_and_cie_references() {
        let uniform = Directions::fibonacci(1024, Sky::Uniform).unwrap();
        let cie = Directions::fibonacci(1024, Sky::CieOvercast).unwrap();
        assert!(
            (wall_value(&uniform) - 0.5).abs() < 2e-3,
            "{}",
            wall_value(&uniform)
        );
        assert!(
            (wall_value(&cie) - 0.396).abs() < 2e-3,
            "{}",
            wall_value(&cie)
        );
    }
}
