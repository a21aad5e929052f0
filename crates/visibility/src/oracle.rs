//! Brute-force reference: every triangle, no hierarchy. Uses the same
//! per-triangle test as the BVH, so both must agree exactly.

use glam::Vec3;

use crate::bvh::traverse::PreparedRay;
use crate::bvh::{mt_lane, Tri4, LANES};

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

/// The brute force for large scenes: all triangles in input order, 4 at a
/// time with the BVH's 4-lane test (bit-identical to [`occluded`], only
/// faster), still without any hierarchy.
#[derive(Debug, Clone)]
pub struct Packed {
    packs: Vec<Tri4>,
}

impl Packed {
    /// Packs `triangles` (non-finite ones never hit).
    pub fn new(triangles: &[[Vec3; 3]]) -> Packed {
        let packs = triangles
            .chunks(LANES)
            .map(|chunk| {
                let mut pack = Tri4 {
                    v0: [[0.0; LANES]; 3],
                    e1: [[0.0; LANES]; 3],
                    e2: [[0.0; LANES]; 3],
                };
                for (lane, t) in chunk
                    .iter()
                    .enumerate()
                    .filter(|(_, t)| t.iter().all(|p| p.is_finite()))
                {
                    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
                    for axis in 0..3 {
                        pack.v0[axis][lane] = t[0][axis];
                        pack.e1[axis][lane] = e1[axis];
                        pack.e2[axis][lane] = e2[axis];
                    }
                }
                pack
            })
            .collect();
        Packed { packs }
    }

    /// [`occluded`] over the packed triangles.
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        let ray = PreparedRay::new(origin, dir, t_max);
        self.packs.iter().any(|p| ray.hit_pack(p).0 != 0)
    }
}
