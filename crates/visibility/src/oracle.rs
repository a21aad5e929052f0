//! Brute-force reference: every triangle, no hierarchy. Uses the same
//! per-triangle test as the BVH, so both must agree exactly.

use glam::Vec3;

use crate::bvh::mt_lane;

/// True when any triangle lies on the ray at `0 < t < t_max` (both faces).
pub fn occluded(triangles: &[[Vec3; 3]], origin: Vec3, dir: Vec3, t_max: f32) -> bool {
    triangles
        .iter()
        .any(|t| hit(t, origin, dir, t_max).is_some())
}

/// The nearest hit as `(t, triangle index)`.
pub fn intersect(
    triangles: &[[Vec3; 3]],
    origin: Vec3,
    dir: Vec3,
    t_max: f32,
) -> Option<(f32, u32)> {
    let mut best: Option<(f32, u32)> = None;
    for (i, t) in triangles.iter().enumerate() {
        if let Some(d) = hit(t, origin, dir, best.map_or(t_max, |b| b.0)) {
            best = Some((d, i as u32));
        }
    }
    best
}

/// Distance to one triangle, if hit at `0 < t < t_max`.
fn hit(t: &[Vec3; 3], origin: Vec3, dir: Vec3, t_max: f32) -> Option<f32> {
    if !t.iter().all(|p| p.is_finite()) {
        return None;
    }
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let (h, d, _, _) = mt_lane(
        origin.to_array(),
        dir.to_array(),
        t[0].to_array(),
        e1.to_array(),
        e2.to_array(),
        t_max,
    );
    h.then_some(d)
}
