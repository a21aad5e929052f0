//! Buildings as the check sees them: each Building and BuildingPart with
//! geometry of its own becomes a [`Footprint`] — its base height, top, and
//! the triangles of its footprint in the plane — taken from the scene.
//!
//! The base is the lowest point of the GroundSurface, or of the walls
//! where there is no GroundSurface (their bottom edges), or of the whole
//! object where it has neither (LoD1 solids without semantics, LoD0).
//! The footprint is, in this order of preference: the GroundSurface; the
//! downward-facing polygons at the base (the bottom of a LoD1 solid); the
//! projection of the polygons that are not vertical (roofs: the footprint
//! with its overhangs). [`Footprint::source`] says which one it was.

use std::collections::{HashMap, HashSet};

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};
use skylit_read::SurfaceType;
use skylit_scene::Scene;

use super::grid::Box2;
use super::plane::{ccw, cross, signed_area};

/// The object types that are checked.
pub const BUILDING_TYPES: [&str; 2] = ["Building", "BuildingPart"];

/// A polygon with a normal's z below this faces down (a solid's bottom).
const FACING_DOWN_Z: f32 = -0.5;
/// A downward-facing polygon is the bottom only when its lowest point lies
/// within this of the base, metres (a passage's ceiling is not).
const BOTTOM_NEAR_BASE_M: f64 = 0.5;
/// Polygons steeper than this (|normal z| below it) are walls and do not
/// project onto the footprint.
const NOT_VERTICAL_Z: f32 = 0.1;

/// Where a footprint came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FootprintSource {
    /// The GroundSurface.
    GroundSurface,
    /// The downward-facing polygons at the base.
    Bottom,
    /// The projection of the roofs and other polygons that are not vertical.
    Projection,
}

/// A building or building part, reduced to what the check needs.
#[derive(Debug, Clone)]
pub struct Footprint {
    /// Index into [`Scene::objects`].
    pub object: u32,
    /// Footprint triangles in the plane, counter-clockwise, local metres.
    pub triangles: Vec<[DVec2; 3]>,
    /// Which polygons gave the footprint.
    pub source: FootprintSource,
    /// Lowest point of the base (see the module doc), local metres.
    pub base_m: f64,
    /// Highest point of the object, local metres.
    pub top_m: f64,
    /// Area of the footprint triangles, m².
    pub area_m2: f64,
    /// Area-weighted centre of the footprint.
    pub centre: DVec2,
    /// Box around the footprint.
    pub bounds: Box2,
}

/// What the scene's buildings came to.
#[derive(Debug, Clone, Default)]
pub struct Buildings {
    /// Buildings and parts with a footprint, in scene order.
    pub footprints: Vec<Footprint>,
    /// Buildings and parts in the scene.
    pub objects: usize,
    /// Of them without triangles of their own (a Building made only of its
    /// parts): not checked themselves.
    pub without_geometry: usize,
    /// Of them whose polygons give no footprint (only vertical ones).
    pub without_footprint: usize,
}

/// Every Building and BuildingPart of the scene with its footprint.
pub fn buildings(scene: &Scene) -> Buildings {
    // the triangles of each building object
    let is_building: Vec<bool> = scene
        .objects
        .iter()
        .map(|o| BUILDING_TYPES.contains(&o.kind.as_str()))
        .collect();
    let mut triangles_of: HashMap<u32, Vec<u32>> = HashMap::new();
    for (ti, t) in scene.triangles.iter().enumerate() {
        let object = scene.surface_of(t).object;
        if is_building[object as usize] {
            triangles_of.entry(object).or_default().push(ti as u32);
        }
    }

    let mut out = Buildings::default();
    for (oi, _) in is_building.iter().enumerate().filter(|(_, b)| **b) {
        out.objects += 1;
        let Some(tris) = triangles_of.get(&(oi as u32)) else {
            out.without_geometry += 1;
            continue;
        };
        match footprint(scene, oi as u32, tris) {
            Some(f) => out.footprints.push(f),
            None => out.without_footprint += 1,
        }
    }
    out
}

/// One object's footprint from its triangles (indices into the scene).
fn footprint(scene: &Scene, object: u32, tris: &[u32]) -> Option<Footprint> {
    let kind_of = |ti: u32| scene.surface_of(&scene.triangles[ti as usize]).kind;
    let normal_z = |ti: u32| {
        scene.polygons[scene.triangles[ti as usize].polygon as usize]
            .normal
            .z
    };
    let corners = |ti: u32| scene.triangles[ti as usize].p.map(|p| p.as_dvec3());
    let lowest = |sel: &mut dyn Iterator<Item = u32>| -> Option<f64> {
        sel.flat_map(corners).map(|p| p.z).reduce(f64::min)
    };

    // the base: ground, else walls' bottom edges, else everything
    let ground: Vec<u32> = tris
        .iter()
        .copied()
        .filter(|&t| kind_of(t) == SurfaceType::Ground)
        .collect();
    let base_m = lowest(&mut ground.iter().copied())
        .or_else(|| {
            lowest(
                &mut tris
                    .iter()
                    .copied()
                    .filter(|&t| kind_of(t) == SurfaceType::Wall),
            )
        })
        .or_else(|| lowest(&mut tris.iter().copied()))?;
    let top_m = tris
        .iter()
        .flat_map(|&t| corners(t))
        .map(|p| p.z)
        .fold(f64::NEG_INFINITY, f64::max);

    // the footprint: ground, else the bottom, else the projection
    let bottom = || -> Vec<u32> {
        tris.iter()
            .copied()
            .filter(|&t| {
                normal_z(t) < FACING_DOWN_Z
                    && !matches!(
                        kind_of(t),
                        SurfaceType::OuterFloor | SurfaceType::OuterCeiling
                    )
            })
            .filter(|&t| {
                corners(t)
                    .iter()
                    .all(|p| p.z <= base_m + BOTTOM_NEAR_BASE_M)
            })
            .collect()
    };
    let projection = || -> Vec<u32> {
        tris.iter()
            .copied()
            .filter(|&t| normal_z(t).abs() >= NOT_VERTICAL_Z && kind_of(t) != SurfaceType::Wall)
            .collect()
    };
    let (source, chosen) = if !ground.is_empty() {
        (FootprintSource::GroundSurface, ground)
    } else {
        let b = bottom();
        if !b.is_empty() {
            (FootprintSource::Bottom, b)
        } else {
            (FootprintSource::Projection, projection())
        }
    };

    // flat, counter-clockwise, without degenerate triangles
    let triangles: Vec<[DVec2; 3]> = chosen
        .iter()
        .map(|&t| ccw(corners(t).map(DVec3::truncate)))
        .filter(|t| cross(t[0], t[1], t[2]) > 1e-9)
        .collect();
    if triangles.is_empty() {
        return None;
    }
    let mut area_m2 = 0.0;
    let mut weighted = DVec2::ZERO;
    for t in &triangles {
        let a = cross(t[0], t[1], t[2]) * 0.5;
        area_m2 += a;
        weighted += (t[0] + t[1] + t[2]) / 3.0 * a;
    }
    let bounds = Box2::around(triangles.iter().flatten().copied());
    Some(Footprint {
        object,
        source,
        base_m,
        top_m,
        area_m2,
        centre: weighted / area_m2,
        bounds,
        triangles,
    })
}

/// The outline of a set of counter-clockwise triangles: the rings of their
/// union where edges are shared exactly (as the triangles of one polygon,
/// or polygons with common corners, share them), each with the footprint
/// on its left (exteriors counter-clockwise, holes clockwise). Overlapping
/// triangles give overlapping rings; an edge whose chain does not close is
/// dropped.
pub fn outline(triangles: &[[DVec2; 3]]) -> Vec<Vec<DVec2>> {
    type Key = (u64, u64);
    let key = |p: DVec2| (p.x.to_bits(), p.y.to_bits());
    // directed edges that no opposite edge cancels
    let mut edges: HashSet<(Key, Key)> = HashSet::new();
    let mut order: Vec<(Key, Key)> = Vec::new();
    for t in triangles {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            if a == b {
                continue;
            }
            if !edges.remove(&(key(b), key(a))) {
                edges.insert((key(a), key(b)));
                order.push((key(a), key(b)));
            }
        }
    }
    // chain them, in the order first seen (deterministic)
    let mut from: HashMap<Key, Vec<(Key, Key)>> = HashMap::new();
    for e in order.iter().filter(|e| edges.contains(e)) {
        from.entry(e.0).or_default().push(*e);
    }
    let mut rings = Vec::new();
    for start in order {
        if !edges.contains(&start) {
            continue;
        }
        let mut ring = Vec::new();
        let mut e = start;
        let closed = loop {
            edges.remove(&e);
            ring.push(DVec2::new(f64::from_bits(e.0 .0), f64::from_bits(e.0 .1)));
            if e.1 == start.0 {
                break true;
            }
            let next = from
                .get(&e.1)
                .and_then(|list| list.iter().find(|n| edges.contains(n)));
            match next {
                Some(n) => e = *n,
                None => break false,
            }
        };
        if closed && ring.len() >= 3 && signed_area(&ring).abs() > 1e-9 {
            rings.push(ring);
        }
    }
    rings
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> DVec2 {
        DVec2::new(x, y)
    }

    #[test]
    fn outline_of_a_square_with_a_hole() {
        // a 4 × 4 square with a 2 × 2 hole, as eight triangles
        let o = [v(0.0, 0.0), v(4.0, 0.0), v(4.0, 4.0), v(0.0, 4.0)];
        let h = [v(1.0, 1.0), v(3.0, 1.0), v(3.0, 3.0), v(1.0, 3.0)];
        let mut tris = Vec::new();
        for i in 0..4 {
            let j = (i + 1) % 4;
            tris.push(ccw([o[i], o[j], h[j]]));
            tris.push(ccw([o[i], h[j], h[i]]));
        }
        let rings = outline(&tris);
        assert_eq!(rings.len(), 2, "{rings:?}");
        let mut areas: Vec<f64> = rings.iter().map(|r| signed_area(r)).collect();
        areas.sort_by(f64::total_cmp);
        assert_eq!(
            areas,
            vec![-4.0, 16.0],
            "hole clockwise, exterior counter-clockwise"
        );
    }
}
