//! Moving a surface point off its own surface before it becomes a ray
//! origin, in the style of Wächter & Binder, "A Fast and Robust Method for
//! Avoiding Self-Intersection" (Ray Tracing Gems, ch. 6).
//!
//! A point computed on a triangle in f32 is off the triangle's plane by the
//! rounding of its coordinates: up to half an ulp per component, so up to
//! `½ Σ |n_i| ulp(p_i)` along the normal. A fixed epsilon is too small far
//! from the origin (at 5000 m one ulp is 0.49 mm) and too large near it. So
//! each component steps whole ulps away from the surface (in the direction
//! of its normal component), which moves the point `Σ |n_i| ulp(p_i)` along
//! n: twice the rounding error, whatever the magnitude. Components whose
//! normal component is 0 do not move (a plane along that axis has no error
//! across it). Near the origin ulps are tiny but the intersection test's own
//! error is not (it grows with the triangle's size, about ε·L), so a small
//! absolute floor, [`OFFSET_FLOOR_M`] along n, applies there.

use glam::Vec3;

/// Absolute floor of the offset along the normal, in metres: 0.1 mm covers
/// the f32 Möller–Trumbore error (≈ 4 ε L / sin θ) of triangles up to about
/// 100 m with angles above 10°; far from the origin the ulp step is larger.
pub const OFFSET_FLOOR_M: f32 = 1e-4;

/// Whole ulps each component steps away from the surface.
const ULP_STEPS: i32 = 1;

/// The ray origin for the surface point `p` with geometric normal `n_geom`
/// (unit length, pointing to the side the ray leaves): `p` moved just far
/// enough off the surface that rays do not hit their own triangle, and no
/// farther, so occluders a millimetre away still count.
pub fn offset_ray_origin(p: Vec3, n_geom: Vec3) -> Vec3 {
    Vec3::new(
        offset_component(p.x, n_geom.x),
        offset_component(p.y, n_geom.y),
        offset_component(p.z, n_geom.z),
    )
}

/// One component: whole ulps in the direction of `n`, at least `n · floor`.
#[inline]
fn offset_component(p: f32, n: f32) -> f32 {
    if n == 0.0 || !p.is_finite() || !n.is_finite() {
        return p;
    }
    let floored = p + n * OFFSET_FLOOR_M;
    let stepped = step_ulps(p, n > 0.0, ULP_STEPS);
    if n > 0.0 {
        stepped.max(floored)
    } else {
        stepped.min(floored)
    }
}

/// `p` moved `k` representable floats up (`up`) or down.
#[inline]
fn step_ulps(p: f32, up: bool, k: i32) -> f32 {
    if p == 0.0 {
        // ±0: the floor handles it
        return p;
    }
    let bits = p.to_bits() as i32;
    // for positive floats larger bits are larger values; for negative, smaller
    let towards_larger_magnitude = up == (p > 0.0);
    let bits = if towards_larger_magnitude {
        bits.wrapping_add(k)
    } else {
        bits.wrapping_sub(k)
    };
    f32::from_bits(bits as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offset_moves_whole_ulps_far_from_the_origin() {
        let p = Vec3::new(5000.0, -5000.0, 30.0);
        let o = offset_ray_origin(p, Vec3::new(1.0, -0.0, 0.0));
        assert_eq!(o.x, f32::from_bits(5000.0f32.to_bits() + 1));
        assert_eq!(o.y, p.y);
        assert_eq!(o.z, p.z);
        let o = offset_ray_origin(p, Vec3::new(0.0, -1.0, 0.0));
        assert_eq!(o.y, f32::from_bits((-5000.0f32).to_bits() + 1));
    }

    #[test]
    fn offset_uses_the_floor_near_the_origin() {
        let o = offset_ray_origin(Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.0, -1.0));
        assert_eq!(o.z, -OFFSET_FLOOR_M);
        let o = offset_ray_origin(Vec3::new(0.0, 1.0, -2.0), Vec3::Z);
        assert!((o.z - (-2.0 + OFFSET_FLOOR_M)).abs() < 1e-7);
    }

    #[test]
    fn offset_crosses_zero_without_trouble() {
        let o = offset_ray_origin(Vec3::new(-1e-30, 0.0, 0.0), Vec3::X);
        assert!(o.x > 0.0);
    }
}
