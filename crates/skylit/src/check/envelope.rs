//! Objects far outside their file's envelope: a placeholder at (0, 0), a
//! building whose coordinates lost a digit or took another CRS, a height
//! of −9999.
//!
//! The envelope is the file's declared one (`gml:boundedBy`, CityJSON
//! `geographicalExtent`) when at least half of its objects lie in it;
//! otherwise (none declared, or one that misses the data) the box of the
//! middle 80 % of the objects' centres on each axis, when the file has at
//! least [`ROBUST_MIN_OBJECTS`] objects; otherwise nothing is far. An
//! object is far when its box lies more than [`FAR_MIN_M`] and
//! [`FAR_SHARE`] of the envelope's diagonal outside it.

use glam::DVec3;
use skylit_scene::Scene;

use super::load::InputFile;

/// Nothing nearer than this to the envelope is far, metres.
pub const FAR_MIN_M: f64 = 100.0;
/// ... nor nearer than this share of the envelope's horizontal diagonal.
pub const FAR_SHARE: f64 = 0.5;
/// Files with fewer objects and no usable envelope are not checked.
pub const ROBUST_MIN_OBJECTS: usize = 10;

/// A 3D box, local metres.
pub type Box3 = (DVec3, DVec3);

/// Each object's box (local metres) from its triangles; `None` for
/// objects without any.
pub fn object_boxes(scene: &Scene) -> Vec<Option<Box3>> {
    let mut boxes: Vec<Option<Box3>> = vec![None; scene.objects.len()];
    for t in &scene.triangles {
        let o = scene.surface_of(t).object as usize;
        for p in t.p {
            let p = p.as_dvec3();
            let b = boxes[o].get_or_insert((p, p));
            b.0 = b.0.min(p);
            b.1 = b.1.max(p);
        }
    }
    boxes
}

/// Distance between two boxes (0 when they overlap).
fn distance(a: &Box3, b: &Box3) -> f64 {
    let gap = (b.0 - a.1).max(a.0 - b.1).max(DVec3::ZERO);
    gap.length()
}

/// Objects far outside their file's envelope, with their distance to it,
/// metres; in scene order.
pub fn far_outside(
    scene: &Scene,
    files: &[InputFile],
    boxes: &[Option<Box3>],
) -> Vec<(usize, f64)> {
    let transform = scene.frame.transform();
    let mut out = Vec::new();
    for (fi, file) in files.iter().enumerate() {
        let members: Vec<usize> = (0..scene.objects.len())
            .filter(|&o| scene.objects[o].input as usize == fi && boxes[o].is_some())
            .collect();
        let centre = |o: usize| {
            let (lo, hi) = boxes[o].unwrap_or_default();
            (lo + hi) * 0.5
        };

        // the declared envelope, when it holds the data
        let declared = file
            .envelope
            .filter(|e| !e.is_empty() && e.min.is_finite() && e.max.is_finite())
            .map(|e| {
                let mut lo = DVec3::splat(f64::INFINITY);
                let mut hi = DVec3::splat(f64::NEG_INFINITY);
                for k in 0..8 {
                    let pick = |bit: usize, a: f64, b: f64| if k & bit == 0 { a } else { b };
                    let corner = DVec3::new(
                        pick(1, e.min.x, e.max.x),
                        pick(2, e.min.y, e.max.y),
                        pick(4, e.min.z, e.max.z),
                    );
                    let p = transform.to_local_f64(corner);
                    lo = lo.min(p);
                    hi = hi.max(p);
                }
                (lo, hi)
            });
        let holds = |b: &Box3| {
            let inside = members
                .iter()
                .filter(|&&o| distance(b, &(centre(o), centre(o))) <= 1.0)
                .count();
            2 * inside >= members.len()
        };
        let reference = match declared {
            Some(b) if holds(&b) => Some(b),
            _ if members.len() >= ROBUST_MIN_OBJECTS => Some(robust_box(
                &members.iter().map(|&o| centre(o)).collect::<Vec<_>>(),
            )),
            _ => None,
        };
        let Some(reference) = reference else {
            continue;
        };
        let diagonal = (reference.1 - reference.0).truncate().length();
        let margin = FAR_MIN_M.max(FAR_SHARE * diagonal);
        for &o in &members {
            let d = boxes[o].map_or(0.0, |b| distance(&b, &reference));
            if d > margin {
                out.push((o, d));
            }
        }
    }
    out
}

/// The box of the middle 80 % of the points on each axis.
fn robust_box(points: &[DVec3]) -> Box3 {
    let mut lo = DVec3::ZERO;
    let mut hi = DVec3::ZERO;
    for axis in 0..3 {
        let mut v: Vec<f64> = points.iter().map(|p| p[axis]).collect();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        lo[axis] = at(0.1);
        hi[axis] = at(0.9);
    }
    (lo, hi)
}
