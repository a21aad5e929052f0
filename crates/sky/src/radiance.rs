//! Sky radiance models L(d), relative units.

use glam::Vec3;
use std::f32::consts::PI;

/// How bright the sky is in each direction above the horizon (relative
/// units; only ratios matter because A is normalised by open ground).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Sky {
    /// L = 1: the paper's overcast approximation; A is the sky view factor.
    #[default]
    Uniform,
    /// CIE standard overcast sky, L ∝ 1 + 2 cos θz; an open vertical wall gets 0.396.
    CieOvercast,
}

impl Sky {
    /// The stable name that flags and outputs use (`uniform`, `cie-overcast`).
    pub fn name(self) -> &'static str {
        match self {
            Sky::Uniform => "uniform",
            Sky::CieOvercast => "cie-overcast",
        }
    }

    /// Relative radiance towards `d` (a unit vector with `d.z > 0`).
    #[inline]
    pub fn radiance(self, d: Vec3) -> f32 {
        match self {
            Sky::Uniform => 1.0,
            Sky::CieOvercast => 1.0 + 2.0 * d.z,
        }
    }

    /// `∫ L(d) cos θz dω` over the upper hemisphere: what open horizontal
    /// ground receives, the denominator of the AO formula in the continuum.
    /// Uniform: π. CIE: 2π ∫₀¹ (μ + 2μ²) dμ = 7π/3.
    pub fn horizontal_irradiance(self) -> f32 {
        match self {
            Sky::Uniform => PI,
            Sky::CieOvercast => 7.0 * PI / 3.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn horizontal_irradiance_matches_numeric_integral() {
        for sky in [Sky::Uniform, Sky::CieOvercast] {
            // midpoint rule in μ = cos θz; dω = 2π dμ
            let n = 100_000;
            let sum: f64 = (0..n)
                .map(|i| {
                    let mu = (i as f64 + 0.5) / n as f64;
                    let d = Vec3::new((1.0 - mu * mu).sqrt() as f32, 0.0, mu as f32);
                    f64::from(sky.radiance(d)) * mu
                })
                .sum::<f64>()
                * 2.0
                * std::f64::consts::PI
                / n as f64;
            assert!((sum - f64::from(sky.horizontal_irradiance())).abs() < 1e-4);
        }
    }
}
