//! Evidence from the light: a building that stands on the ground darkens
//! the terrain at its foot (its walls hide half the sky there); one that
//! floats lets the sky in under it, so its foot is lighter than the feet
//! of well-placed neighbours. This is the contact shadow whose absence the
//! seed paper says ambient occlusion makes visible.
//!
//! For each building asked about, probe points lie on the terrain
//! [`FOOT_OFFSET_M`] outside and inside its footprint's outline, in pairs
//! spaced along it (at most [`MAX_POINTS`]), each with the terrain's
//! normal. Under a well-placed building the inner points are in the solid
//! and dark; under a floating one the sky reaches them through the gap,
//! which is what a viewer sees. Points off the terrain, and points in
//! another building's footprint, are dropped. Their AO
//! comes from the engine every command uses ([`AoEngine`], the BVH of the
//! whole scene, per-point directions under the uniform sky): the mean is
//! the building's sky light at its foot, a sky view factor.

use glam::{DVec2, Vec3};
use skylit_bake::ao::{AoEngine, AoSettings};
use skylit_scene::Scene;
use skylit_visibility::Bvh;

use super::footprint::{outline, Footprint};
use super::grid::{Box2, Grid};
use super::plane::in_triangle;
use super::terrain::Ground;

/// How far outside and inside the outline the probe points lie, metres
/// (within the 1 m where the contact shadow is darkest).
pub const FOOT_OFFSET_M: f64 = 0.5;
/// Probe points per building at most (half outside, half inside): with
/// 64 rays each the mean's standard error is about 0.01.
pub const MAX_POINTS: usize = 32;
/// Candidate points this far apart along the outline, metres.
const SPACING_M: f64 = 1.0;

/// The mean sky light at the foot of each building asked about.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Foot {
    /// Mean AO of the probe points (uniform sky: sky view factor); NaN
    /// when no point could be placed.
    pub ao: f64,
    /// Probe points used.
    pub points: usize,
}

/// Which footprints cover a point (probe points under another building
/// are dropped).
pub struct Covered<'a> {
    footprints: &'a [Footprint],
    owner: Vec<(u32, u32)>,
    grid: Grid,
}

impl<'a> Covered<'a> {
    /// An index over every footprint triangle.
    pub fn new(footprints: &'a [Footprint]) -> Covered<'a> {
        let mut owner = Vec::new();
        let mut boxes = Vec::new();
        for (fi, f) in footprints.iter().enumerate() {
            for (ti, t) in f.triangles.iter().enumerate() {
                owner.push((fi as u32, ti as u32));
                boxes.push(Box2::around(*t));
            }
        }
        Covered {
            footprints,
            grid: Grid::build(&boxes),
            owner,
        }
    }

    /// True when `p` lies in a footprint other than footprint `own`.
    pub fn covers_other(&self, p: DVec2, own: usize) -> bool {
        let Some(c) = self.grid.cell_of(p) else {
            return false;
        };
        self.grid.cell_items(c).iter().any(|&i| {
            let (f, t) = self.owner[i as usize];
            f as usize != own && in_triangle(p, &self.footprints[f as usize].triangles[t as usize])
        })
    }
}

/// Probe points at the foot of footprint `fi`: local metres, with the
/// terrain's normal; with `below`, only the pairs whose outer point's
/// ground lies below that height (where a floating building's gap shows).
fn foot_points(
    fi: usize,
    below: Option<f64>,
    ground: &Ground,
    covered: &Covered,
) -> Vec<(DVec2, f64, glam::DVec3)> {
    let f = &covered.footprints[fi];
    // candidates every metre along the outline, then thinned evenly: a gap
    // that shows along a few metres only still gets its points
    let mut points = Vec::new();
    for ring in outline(&f.triangles) {
        for i in 0..ring.len() {
            let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
            let len = (b - a).length();
            if len < 1e-6 {
                continue;
            }
            // the footprint lies left of its outline: outward is right
            let along = (b - a) / len;
            let outward = DVec2::new(along.y, -along.x);
            let n = (len / SPACING_M).floor().max(1.0) as usize;
            for k in 0..n {
                let on = a + along * (len * (k as f64 + 0.5) / n as f64);
                let outer = ground.surface_at(on + outward * FOOT_OFFSET_M);
                if below.is_some_and(|b| outer.is_none_or(|(z, _)| z >= b)) {
                    continue;
                }
                for side in [1.0, -1.0] {
                    let p = on + outward * (side * FOOT_OFFSET_M);
                    if covered.covers_other(p, fi) {
                        continue;
                    }
                    if let Some((z, normal)) = ground.surface_at(p) {
                        points.push((p, z, normal));
                    }
                }
            }
        }
    }
    // evenly thinned to at most MAX_POINTS
    if points.len() > MAX_POINTS {
        let n = points.len();
        points = (0..MAX_POINTS)
            .map(|k| points[k * n / MAX_POINTS])
            .collect();
    }
    points
}

/// The sky light at the foot of each footprint in `which` (with `below`,
/// only where the ground lies below that height, where the gap shows),
/// traced with `rays` per-point directions under the uniform sky against
/// every triangle of the scene. Returns the feet (parallel to `which`) and
/// the rays traced.
pub fn feet(
    scene: &Scene,
    footprints: &[Footprint],
    which: &[(usize, Option<f64>)],
    ground: &Ground,
    rays: u32,
) -> Result<(Vec<Foot>, u64), skylit_bake::ao::AoError> {
    let covered = Covered::new(footprints);
    let mut points: Vec<(Vec3, Vec3)> = Vec::new();
    let mut ranges = Vec::with_capacity(which.len());
    for &(fi, below) in which {
        let start = points.len();
        for (p, z, n) in foot_points(fi, below, ground, &covered) {
            // local metres already (widened from the scene's f32): narrowing
            // back is exact to the scene's own precision
            points.push((p.extend(z).as_vec3(), n.as_vec3()));
        }
        ranges.push(start..points.len());
    }
    let engine = AoEngine::new(
        Bvh::build(&scene.triangle_corners()),
        AoSettings {
            sampling: skylit_sky::Sampling::PerPoint { rays },
            ..AoSettings::default()
        },
    )?;
    let estimates = engine.estimate_many(&points);
    let traced = estimates.iter().map(|e| u64::from(e.rays_traced)).sum();
    let feet = ranges
        .into_iter()
        .map(|r| {
            let values: Vec<f64> = estimates[r]
                .iter()
                .map(|e| f64::from(e.value))
                .filter(|v| v.is_finite())
                .collect();
            Foot {
                ao: if values.is_empty() {
                    f64::NAN
                } else {
                    values.iter().sum::<f64>() / values.len() as f64
                },
                points: values.len(),
            }
        })
        .collect();
    Ok((feet, traced))
}
