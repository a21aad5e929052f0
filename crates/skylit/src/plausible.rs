//! Warnings about input that reads without error but is probably not what
//! the user meant: coordinates that cannot be in the declared CRS, a CRS
//! skylit does not know, inputs that lie far apart, probe points far
//! outside the model. Each is one line for the summary, starting with
//! `warning` like the reader's diagnostic lines; nothing here stops a run.

use glam::{DVec3, Vec3};
use skylit_crs::{CrsError, Georef};
use skylit_read::CrsKind;
use skylit_scene::Scene;

/// Inputs whose boxes lie further apart than this (metres, in plan) are
/// reported as not overlapping: farther than any halo or street, nearer
/// than the neighbouring tiles of a portal (1–2 km).
pub const APART_M: f64 = 500.0;

/// Probe points further than this outside the model's box (metres) are
/// reported: nothing of the model can shade them.
pub const FAR_OUTSIDE_M: f64 = 1000.0;

/// The scene's warnings: its CRS and the inputs' positions.
pub fn scene_warnings(scene: &Scene) -> Vec<String> {
    let mut out = crs_warnings(scene);
    out.extend(apart_warnings(scene));
    out
}

/// An unknown CRS, and coordinates outside the CRS's domain.
fn crs_warnings(scene: &Scene) -> Vec<String> {
    let crs = &scene.frame.crs;
    let name = if crs.name.is_empty() {
        "(none given)"
    } else {
        crs.name.as_str()
    };
    let mut out = Vec::new();
    // a name the reader cannot read is its own warning (crs-unknown); a
    // file without any reference system is local data: nothing to doubt
    if crs.kind == CrsKind::Unknown {
        return out;
    }
    // the box's corners in source coordinates (exact for grid CRS; for
    // geographic ones the origin alone is checked: the frame is built on it)
    let transform = scene.frame.transform();
    let mut points = vec![scene.frame.origin];
    if !crs.is_geographic() {
        if let Some((lo, hi)) = scene.bounds() {
            for p in [lo, hi] {
                points.push(transform.to_source(p.as_dvec3()));
            }
        }
    }
    if crs.is_geographic() {
        // latitude first (the files' axis order), then longitude
        if let Some(p) = points
            .iter()
            .find(|p| p.x.abs() > 90.0 || p.y.abs() > 180.0)
        {
            out.push(format!(
                "warning crs-domain: coordinates ({}, {}) cannot be in {name}: it is geographic \
                 (latitude, longitude in degrees), so they would be a latitude beyond ±90° or a \
                 longitude beyond ±180°; is the reference system right?",
                short(p.x),
                short(p.y)
            ));
            return out;
        }
    }
    let Some(code) = crs.epsg else {
        return out;
    };
    match Georef::new(crs, None) {
        Err(CrsError::UnknownCode { .. }) => out.push(format!(
            "warning crs-unknown: EPSG:{code} is not a reference system skylit knows; \
             coordinates are read as metres and the model cannot be placed on the globe"
        )),
        Err(_) => {}
        Ok(georef) => {
            if let Some(p) = points.iter().find(|p| georef.geodetic(**p).is_err()) {
                out.push(format!(
                    "warning crs-domain: coordinates ({}, {}) lie outside the area that \
                     EPSG:{code} can describe; is the reference system right?",
                    short(p.x),
                    short(p.y)
                ));
            }
        }
    }
    out
}

/// Inputs whose plan boxes are far from the others'.
fn apart_warnings(scene: &Scene) -> Vec<String> {
    if scene.inputs.len() < 2 {
        return Vec::new();
    }
    let empty = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    let mut boxes = vec![empty; scene.inputs.len()];
    for t in &scene.triangles {
        let input = scene.object_of(t).input as usize;
        if let Some(b) = boxes.get_mut(input) {
            for p in t.p {
                b.0 = b.0.min(p);
                b.1 = b.1.max(p);
            }
        }
    }
    let mut out = Vec::new();
    for (i, b) in boxes.iter().enumerate() {
        if b.0.x > b.1.x {
            continue;
        }
        // the box of every other input
        let others = boxes
            .iter()
            .enumerate()
            .filter(|&(j, o)| j != i && o.0.x <= o.1.x)
            .fold(empty, |acc, (_, o)| (acc.0.min(o.0), acc.1.max(o.1)));
        if others.0.x > others.1.x {
            continue;
        }
        let gap = gap_m(*b, others);
        if gap > APART_M {
            out.push(format!(
                "warning inputs-apart: {} lies {:.1} km from the other inputs (their boxes \
                 do not overlap); is it the right file?",
                scene.inputs[i].display(),
                gap / 1000.0
            ));
        }
    }
    out
}

/// Plan distance between two boxes (0 when they overlap).
fn gap_m(a: (Vec3, Vec3), b: (Vec3, Vec3)) -> f64 {
    let dx = (b.0.x - a.1.x).max(a.0.x - b.1.x).max(0.0) as f64;
    let dy = (b.0.y - a.1.y).max(a.0.y - b.1.y).max(0.0) as f64;
    dx.hypot(dy)
}

/// How far `p_local` lies outside the box `bounds` (metres; 0 inside, and
/// 0 without a box). The box is the scene's, [`Scene::bounds`], computed
/// once by the caller: it is a pass over every triangle, and a probe asks
/// this for each of up to millions of points.
pub fn outside_m(bounds: Option<(Vec3, Vec3)>, p_local: DVec3) -> f64 {
    let Some((lo, hi)) = bounds else {
        return 0.0;
    };
    let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
    (lo - p_local).max(p_local - hi).max(DVec3::ZERO).length()
}

/// A coordinate for a message: short, whole where it is whole.
fn short(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{v:.0}")
    } else {
        format!("{v:.6}")
    }
}
