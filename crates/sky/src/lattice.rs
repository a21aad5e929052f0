//! Per-point stratified cosine-weighted directions around a normal.
//!
//! # The estimator
//!
//! With directions drawn with density `p(d) = max(0, d·n)/π` (cosine-weighted
//! around the surface normal n), the AO formula of `DESIGN.md` in the
//! continuum, `A = ∫ V(d) L(d) max(0, d·n) dω / ∫_{d.z>0} L(d) d.z dω`, has the
//! unbiased estimator
//!
//! ```text
//! A ≈ (1/N) Σ_i V_i [d_i.z > 0] L(d_i) (d_i·n) / p(d_i) / E
//!   = (π / E) (1/N) Σ_i V_i [d_i.z > 0] L(d_i)
//! ```
//!
//! where `E = Sky::horizontal_irradiance()` (π uniform, 7π/3 CIE): the
//! cosines cancel. Uniform sky: A is the plain fraction of unblocked
//! directions above the horizon; open ground gives exactly 1.0 (every sample
//! is above the horizon), an open wall 0.5 in expectation (half the cosine
//! lobe is below the horizon). CIE: the wall expectation is
//! `(3/7)(1/2 + 4/(3π)) = 0.396`.
//!
//! # The samples
//!
//! Stratification: a rank-1 (Fibonacci) lattice in the unit square,
//! `(u_i, v_i) = ((i + ½)/N, frac(i/φ))`, any N. It is mapped to the disk by
//! the polar map `r = √u, angle = 2πv` (area preserving, so u strata are
//! equal-area rings) and lifted to the hemisphere (`z = √(1 − u)`: Malley's
//! method gives the cosine density). Per point, a Cranley–Patterson shift
//! `(s_u, s_v)` from a hash of the point's position randomises the lattice:
//! each sample is then uniformly (cosine-) distributed, so the estimator is
//! unbiased and neighbouring points get unrelated patterns (no banding). The
//! shift in v is a rotation about n, so cos/sin of the lattice angles are
//! precomputed and only one sin/cos per point is needed: per direction the
//! cost is two square roots and a few multiply-adds.

use glam::Vec3;

use skylit_geom::hash::{hash_position, splitmix64, unit_f32};

/// Salt of the per-point hash, so other users of `hash_position` get other streams.
const LATTICE_SALT: u64 = 0x5EED_0F5C_711A_7710;

/// A rank-1 lattice of N cosine-weighted directions, precomputed once and
/// rotated per point. Invariant: `u` in (0, 1), `cos_phi² + sin_phi² ≈ 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct CosineLattice {
    u: Vec<f32>,
    cos_phi: Vec<f32>,
    sin_phi: Vec<f32>,
}

/// The per-point part of a lattice rotation: the frame around n and the shift.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointFrame {
    /// Tangent.
    pub t: Vec3,
    /// Bitangent.
    pub b: Vec3,
    /// The normal.
    pub n: Vec3,
    /// Cranley–Patterson shift of u, in [0, 1).
    pub shift_u: f32,
    /// cos of the rotation about n (the shift of v).
    pub cos_rot: f32,
    /// sin of the rotation about n.
    pub sin_rot: f32,
}

impl CosineLattice {
    /// The lattice for `n` directions (`n = 0` gives an empty lattice).
    pub fn new(n: u32) -> CosineLattice {
        let golden = (1.0 + 5.0f64.sqrt()) / 2.0;
        let mut lattice = CosineLattice {
            u: Vec::new(),
            cos_phi: Vec::new(),
            sin_phi: Vec::new(),
        };
        for i in 0..n {
            let u = (f64::from(i) + 0.5) / f64::from(n);
            let phi = std::f64::consts::TAU * (f64::from(i) / golden).fract();
            lattice.u.push(u as f32);
            lattice.cos_phi.push(phi.cos() as f32);
            lattice.sin_phi.push(phi.sin() as f32);
        }
        lattice
    }

    /// Number of directions per point.
    pub fn len(&self) -> usize {
        self.u.len()
    }

    /// True for the empty lattice.
    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }

    /// The frame and shift for the point `p` with unit normal `n`.
    #[inline]
    pub fn frame(&self, p: Vec3, n: Vec3) -> PointFrame {
        let h = hash_position(p, LATTICE_SALT);
        let shift_u = unit_f32(h);
        let angle = std::f32::consts::TAU * unit_f32(splitmix64(h));
        let (sin_rot, cos_rot) = angle.sin_cos();
        let (t, b) = tangent_frame(n);
        PointFrame {
            t,
            b,
            n,
            shift_u,
            cos_rot,
            sin_rot,
        }
    }

    /// Direction `i` (< `len()`) of the point with frame `f`: a unit vector
    /// with `d·n > 0`; it may be below the horizon (`d.z <= 0`), and then it is
    /// dark and must not be traced.
    #[inline]
    pub fn direction(&self, f: &PointFrame, i: usize) -> Vec3 {
        // shift u (wrap into [0, 1)), rotate the lattice angle
        let mut u = self.u[i] + f.shift_u;
        if u >= 1.0 {
            u -= 1.0;
        }
        let r = u.sqrt();
        let z = (1.0 - u).max(0.0).sqrt();
        let c = self.cos_phi[i] * f.cos_rot - self.sin_phi[i] * f.sin_rot;
        let s = self.sin_phi[i] * f.cos_rot + self.cos_phi[i] * f.sin_rot;
        // lift into the frame around n
        f.t * (r * c) + f.b * (r * s) + f.n * z
    }

    /// All directions of the point `p` with unit normal `n`, in lattice order.
    pub fn directions(&self, p: Vec3, n: Vec3) -> impl Iterator<Item = Vec3> + '_ {
        let f = self.frame(p, n);
        (0..self.len()).map(move |i| self.direction(&f, i))
    }
}

/// An orthonormal tangent frame `(t, b)` for the unit vector `n` (Duff et
/// al. 2017, "Building an Orthonormal Basis, Revisited": branchless, no
/// singularity).
#[inline]
pub fn tangent_frame(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_directions_are_unit_and_in_the_normal_hemisphere() {
        let lattice = CosineLattice::new(256);
        for n in [
            Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.5, 0.8).normalize(),
            -Vec3::Z,
        ] {
            for d in lattice.directions(Vec3::new(10.0, 20.0, 3.0), n) {
                assert!((d.length() - 1.0).abs() < 1e-5);
                assert!(d.dot(n) >= 0.0);
            }
        }
    }

    #[test]
    fn lattice_mean_cosine_matches_cosine_density() {
        // E[d·n] under p = cos/π is 2/3; the lattice with shift hits it closely.
        let lattice = CosineLattice::new(1024);
        let n = Vec3::new(0.2, 0.1, 0.9).normalize();
        let mean: f32 = lattice
            .directions(Vec3::new(1.0, 2.0, 3.0), n)
            .map(|d| d.dot(n))
            .sum::<f32>()
            / 1024.0;
        assert!((mean - 2.0 / 3.0).abs() < 1e-3, "{mean}");
    }

    #[test]
    fn same_point_same_directions_other_point_other_directions() {
        let lattice = CosineLattice::new(16);
        let a: Vec<Vec3> = lattice
            .directions(Vec3::new(1.0, 2.0, 3.0), Vec3::Z)
            .collect();
        let b: Vec<Vec3> = lattice
            .directions(Vec3::new(1.0, 2.0, 3.0), Vec3::Z)
            .collect();
        let c: Vec<Vec3> = lattice
            .directions(Vec3::new(1.5, 2.0, 3.0), Vec3::Z)
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn tangent_frame_is_orthonormal() {
        for n in [Vec3::Z, -Vec3::Z, Vec3::X, Vec3::new(0.6, 0.0, -0.8)] {
            let (t, b) = tangent_frame(n);
            assert!(t.dot(b).abs() < 1e-6 && t.dot(n).abs() < 1e-6 && b.dot(n).abs() < 1e-6);
            assert!((t.length() - 1.0).abs() < 1e-6 && (b.length() - 1.0).abs() < 1e-6);
        }
    }
}
