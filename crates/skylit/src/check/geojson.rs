//! `skylit check --geojson`: the findings as a GeoJSON FeatureCollection
//! (RFC 7946) for QGIS and other GIS: one Feature per finding, the
//! footprint as a MultiPolygon (a Point for objects that have none), the
//! finding's fields as flat properties.
//!
//! Positions are easting, northing (longitude, latitude for a geographic
//! CRS) in the input CRS, without height; rings are closed, exteriors
//! counter-clockwise and holes clockwise. RFC 7946 expects WGS 84
//! longitude, latitude: other CRS only "by prior arrangement". So the
//! collection names its CRS in the older GeoJSON 2008 `crs` member (a
//! foreign member under RFC 7946, which GDAL and QGIS read), as
//! `urn:ogc:def:crs:EPSG::<code>` when the input's EPSG code is known.

use glam::DVec2;
use serde::Serialize;

use super::report::{Finding, FindingKind};

/// A footprint (or a point) in the input CRS, easting first.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Polygons, each an exterior ring and its holes, closed or not.
    Polygons(Vec<Vec<Vec<DVec2>>>),
    /// A point.
    Point(DVec2),
}

/// The collection.
#[derive(Debug, Clone, Serialize)]
pub struct FeatureCollection {
    #[serde(rename = "type")]
    kind: &'static str,
    /// GeoJSON 2008 named CRS (foreign member under RFC 7946).
    #[serde(skip_serializing_if = "Option::is_none")]
    crs: Option<NamedCrs>,
    features: Vec<Feature>,
}

#[derive(Debug, Clone, Serialize)]
struct NamedCrs {
    #[serde(rename = "type")]
    kind: &'static str,
    properties: CrsName,
}

#[derive(Debug, Clone, Serialize)]
struct CrsName {
    name: String,
}

#[derive(Debug, Clone, Serialize)]
struct Feature {
    #[serde(rename = "type")]
    kind: &'static str,
    geometry: Geometry,
    properties: Properties,
}

#[derive(Debug, Clone, Serialize)]
#[serde(tag = "type")]
enum Geometry {
    MultiPolygon {
        coordinates: Vec<Vec<Vec<[f64; 2]>>>,
    },
    Point {
        coordinates: [f64; 2],
    },
}

/// Flat properties: GIS tables have no nested values.
#[derive(Debug, Clone, Serialize)]
struct Properties {
    id: String,
    #[serde(rename = "type")]
    object_type: String,
    kind: FindingKind,
    gap_m: Option<f64>,
    footprint_area_m2: Option<f64>,
    base_z: Option<f64>,
    terrain_z: Option<f64>,
    file: String,
    line: Option<u32>,
    parent: Option<String>,
    other: Option<String>,
    overlap_m2: Option<f64>,
    distance_m: Option<f64>,
    foot_light: Option<f64>,
    neighbours_light: Option<f64>,
}

/// The findings and their shapes (parallel) as a FeatureCollection;
/// `epsg` names the CRS of the positions, `decimals` rounds them (3 for
/// metres, 8 for degrees).
pub fn collection(
    findings: &[Finding],
    shapes: &[Shape],
    epsg: Option<u32>,
    decimals: i32,
) -> FeatureCollection {
    let scale = 10f64.powi(decimals);
    let pos = |p: DVec2| [(p.x * scale).round() / scale, (p.y * scale).round() / scale];
    let features = findings
        .iter()
        .zip(shapes)
        .map(|(f, shape)| Feature {
            kind: "Feature",
            geometry: match shape {
                Shape::Polygons(polys) => Geometry::MultiPolygon {
                    coordinates: polys
                        .iter()
                        .map(|rings| {
                            rings
                                .iter()
                                .map(|r| closed(r.iter().map(|&p| pos(p)).collect()))
                                .collect()
                        })
                        .collect(),
                },
                Shape::Point(p) => Geometry::Point {
                    coordinates: pos(*p),
                },
            },
            properties: Properties {
                id: f.id.clone(),
                object_type: f.object_type.clone(),
                kind: f.kind,
                gap_m: f.gap_m,
                footprint_area_m2: f.footprint_area_m2,
                base_z: f.base_z,
                terrain_z: f.terrain_z,
                file: f.file.clone(),
                line: f.line,
                parent: f.parent.clone(),
                other: f.other.as_ref().map(|o| o.id.clone()),
                overlap_m2: f.overlap_m2,
                distance_m: f.distance_m,
                foot_light: f.light.as_ref().and_then(|l| l.foot),
                neighbours_light: f.light.as_ref().and_then(|l| l.neighbours),
            },
        })
        .collect();
    FeatureCollection {
        kind: "FeatureCollection",
        crs: epsg.map(|code| NamedCrs {
            kind: "name",
            properties: CrsName {
                name: format!("urn:ogc:def:crs:EPSG::{code}"),
            },
        }),
        features,
    }
}

/// A ring with its first position repeated at the end (RFC 7946 §3.1.6).
fn closed(mut ring: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    if let (Some(first), Some(last)) = (ring.first().copied(), ring.last()) {
        if first != *last {
            ring.push(first);
        }
    }
    ring
}

/// Rings with the footprint on their left (exteriors counter-clockwise,
/// holes clockwise, as [`super::footprint::outline`] gives them) grouped
/// into polygons: each hole goes to the smallest exterior that holds it.
pub fn polygons(rings: Vec<Vec<DVec2>>) -> Vec<Vec<Vec<DVec2>>> {
    use super::plane::signed_area;
    let (exteriors, holes): (Vec<_>, Vec<_>) =
        rings.into_iter().partition(|r| signed_area(r) > 0.0);
    let mut polys: Vec<Vec<Vec<DVec2>>> = exteriors.into_iter().map(|e| vec![e]).collect();
    for hole in holes {
        let p = hole[0];
        let holder = polys
            .iter()
            .enumerate()
            .filter(|(_, poly)| contains(&poly[0], p))
            .min_by(|a, b| signed_area(&a.1[0]).total_cmp(&signed_area(&b.1[0])))
            .map(|(i, _)| i);
        if let Some(i) = holder {
            polys[i].push(hole);
        }
    }
    polys
}

/// Even-odd point in ring.
fn contains(ring: &[DVec2], p: DVec2) -> bool {
    let mut inside = false;
    let n = ring.len();
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
    }
    inside
}
