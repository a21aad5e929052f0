//! One CityJSON geometry object, parsed by its type into a flat list of
//! polygons (still vertex indices) with their semantic, material and texture
//! entries side by side.
//!
//! Covers MultiSurface, CompositeSurface, Solid (the exterior shell only:
//! inner shells are voids nobody sees), MultiSolid and CompositeSolid (each
//! solid's exterior shell), and GeometryInstance (template, reference point,
//! matrix). MultiPoint and MultiLineString carry no surfaces and are skipped.

use std::borrow::Cow;

use serde::de::DeserializeOwned;
use serde_json::value::RawValue;

use super::schema::{
    GeometryJson, Idx, Leaf, MaterialRefJson, OrderedMap, SemanticsJson, TextureRefJson,
};
use crate::model::{Lod, SurfaceType};

/// One polygon as indices: exterior ring first, then holes.
pub(super) type PolygonIdx = Vec<Vec<Idx>>;

/// Per ring `[texture index, uv index per vertex…]`.
pub(super) type RingTextures = Vec<Vec<Leaf>>;

/// A semantic surface's type: known, or the name as written.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Semantic {
    /// Mapped onto the model's types.
    Known(SurfaceType),
    /// An extension (`+ThermalSurface`) or misspelt type.
    Unknown(String),
}

/// A geometry with surfaces, flattened to polygons.
#[derive(Debug, Default)]
pub(super) struct SurfaceGeometry {
    /// Its level of detail.
    pub lod: Option<Lod>,
    /// The polygons, exterior shells only.
    pub polygons: Vec<PolygonIdx>,
    /// `semantics.surfaces`.
    pub semantic_types: Vec<Semantic>,
    /// Per polygon: index into `semantic_types`.
    pub semantics: Vec<Option<u32>>,
    /// Per theme, per polygon: index into the appearance's materials.
    pub materials: Vec<(String, Vec<Option<u32>>)>,
    /// Per theme, per polygon: texture entries per ring.
    pub textures: Vec<(String, Vec<Option<RingTextures>>)>,
    /// How many `values` entries did not line up with the polygons.
    pub misaligned_values: u32,
    /// Semantics or appearance members that could not be read (the
    /// polygons are kept without them).
    pub value_errors: Vec<String>,
}

/// What a geometry object turned out to be.
#[derive(Debug)]
pub(super) enum Geometry {
    /// Polygons.
    Surfaces(SurfaceGeometry),
    /// A placed template.
    Instance {
        /// Index into `geometry-templates.templates`.
        template: u32,
        /// Index of the reference point in the vertices.
        reference: Idx,
        /// 4x4 row-major.
        matrix: [f64; 16],
    },
    /// A geometry without surfaces (points, lines): nothing to bake.
    NoSurfaces(String),
}

/// Why a geometry object could not be used at all.
#[derive(Debug)]
pub(super) struct GeometryError(pub String);

/// How deep the boundaries nest above the polygon level.
#[derive(Debug, Clone, Copy)]
enum Shape {
    /// MultiSurface, CompositeSurface: `[polygon…]`.
    Surfaces,
    /// Solid: `[shell…]`.
    Solid,
    /// MultiSolid, CompositeSolid: `[solid…]`.
    Solids,
}

/// Parses one raw geometry object.
pub(super) fn parse_geometry(raw: &RawValue) -> Result<Geometry, GeometryError> {
    let g: GeometryJson = serde_json::from_str(raw.get()).map_err(shape_error)?;
    let shape = match g.kind.as_ref() {
        "MultiSurface" | "CompositeSurface" => Shape::Surfaces,
        "Solid" => Shape::Solid,
        "MultiSolid" | "CompositeSolid" => Shape::Solids,
        "GeometryInstance" => return parse_instance(&g),
        "MultiPoint" | "MultiLineString" => return Ok(Geometry::NoSurfaces(g.kind.into_owned())),
        other => return Err(GeometryError(format!("unknown geometry type {other:?}"))),
    };
    let lod = match &g.lod {
        Some(l) => Some(
            l.0.clone()
                .map_err(|text| GeometryError(format!("lod {text} is not a LoD")))?,
        ),
        None => None,
    };
    let Some(boundaries) = g.boundaries else {
        return Err(GeometryError("no boundaries".into()));
    };

    // read the polygons, remembering how many each solid has
    let (polygons, groups) = parse_polygons(boundaries, shape)?;
    let mut out = SurfaceGeometry {
        lod,
        polygons,
        ..SurfaceGeometry::default()
    };

    // semantics, materials, textures: a broken one costs itself, not the polygons
    if let Some(raw) = g.semantics {
        if let Err(e) = read_semantics(raw, shape, &groups, &mut out) {
            out.value_errors.push(format!("semantics ignored: {}", e.0));
        }
    }
    if let Some(raw) = g.material {
        if let Err(e) = read_materials(raw, shape, &groups, &mut out) {
            out.value_errors.push(format!("material ignored: {}", e.0));
        }
    }
    if let Some(raw) = g.texture {
        if let Err(e) = read_textures(raw, shape, &groups, &mut out) {
            out.value_errors.push(format!("texture ignored: {}", e.0));
        }
    }
    Ok(Geometry::Surfaces(out))
}

/// `semantics`: the surfaces, then which polygon has which.
fn read_semantics(
    raw: &RawValue,
    shape: Shape,
    groups: &[usize],
    out: &mut SurfaceGeometry,
) -> Result<(), GeometryError> {
    let sem: SemanticsJson = serde_json::from_str(raw.get()).map_err(shape_error)?;
    let types = sem
        .surfaces
        .iter()
        .flatten()
        .map(|s| match surface_type(&s.kind) {
            Some(t) => Semantic::Known(t),
            None => Semantic::Unknown(s.kind.to_string()),
        })
        .collect();
    if let Some(values) = sem.values {
        let leaves: Vec<Leaf> = per_polygon(values, shape, groups, &mut out.misaligned_values)?;
        out.semantics = leaves.into_iter().map(|l| l.0).collect();
    }
    out.semantic_types = types;
    Ok(())
}

/// `material`: per theme, one material per polygon or one for all.
fn read_materials(
    raw: &RawValue,
    shape: Shape,
    groups: &[usize],
    out: &mut SurfaceGeometry,
) -> Result<(), GeometryError> {
    let themes: OrderedMap<Cow<str>, MaterialRefJson> =
        serde_json::from_str(raw.get()).map_err(shape_error)?;
    for (theme, m) in themes.0 {
        let n = out.polygons.len();
        let per: Vec<Option<u32>> = match (m.values, m.value) {
            (Some(values), _) => {
                per_polygon::<Leaf>(values, shape, groups, &mut out.misaligned_values)?
                    .into_iter()
                    .map(|l| l.0)
                    .collect()
            }
            (None, Some(one)) => vec![one.0; n],
            (None, None) => vec![None; n],
        };
        out.materials.push((theme.into_owned(), per));
    }
    Ok(())
}

/// `texture`: per theme, per polygon, per ring `[texture, uv…]`.
fn read_textures(
    raw: &RawValue,
    shape: Shape,
    groups: &[usize],
    out: &mut SurfaceGeometry,
) -> Result<(), GeometryError> {
    let themes: OrderedMap<Cow<str>, TextureRefJson> =
        serde_json::from_str(raw.get()).map_err(shape_error)?;
    for (theme, t) in themes.0 {
        let per: Vec<Option<RingTextures>> = match t.values {
            Some(values) => per_polygon(values, shape, groups, &mut out.misaligned_values)?,
            None => vec![None; out.polygons.len()],
        };
        out.textures.push((theme.into_owned(), per));
    }
    Ok(())
}

/// A GeometryInstance: `template`, `boundaries: [reference point]`,
/// `transformationMatrix`.
fn parse_instance(g: &GeometryJson) -> Result<Geometry, GeometryError> {
    let template = g
        .template
        .and_then(|t| t.0)
        .ok_or_else(|| GeometryError("GeometryInstance without a template index".into()))?;
    let reference: Vec<Idx> = match g.boundaries {
        Some(b) => serde_json::from_str(b.get()).map_err(shape_error)?,
        None => Vec::new(),
    };
    let [reference] = reference[..] else {
        return Err(GeometryError(format!(
            "GeometryInstance boundaries hold {} vertices, need exactly 1 reference point",
            reference.len()
        )));
    };
    let matrix: [f64; 16] = match &g.transformation_matrix {
        Some(m) => m.as_slice().try_into().map_err(|_| {
            GeometryError(format!(
                "transformationMatrix has {} numbers, needs 16",
                m.len()
            ))
        })?,
        None => IDENTITY,
    };
    Ok(Geometry::Instance {
        template,
        reference,
        matrix,
    })
}

/// The 4x4 identity, row-major.
const IDENTITY: [f64; 16] = [
    1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
];

fn shape_error(e: serde_json::Error) -> GeometryError {
    GeometryError(strip_position(&e))
}

/// serde's message without its "at line 1 column 80" tail: positions inside
/// a raw member mean nothing to the user.
pub(super) fn strip_position(e: &serde_json::Error) -> String {
    let text = e.to_string();
    match text.rfind(" at line ") {
        Some(i) => text[..i].to_string(),
        None => text,
    }
}

/// The polygons of the exterior shells, and per solid (or the whole
/// geometry) how many there are.
fn parse_polygons(
    raw: &RawValue,
    shape: Shape,
) -> Result<(Vec<PolygonIdx>, Vec<usize>), GeometryError> {
    let text = raw.get();
    Ok(match shape {
        Shape::Surfaces => {
            let p: Vec<PolygonIdx> = serde_json::from_str(text).map_err(shape_error)?;
            let n = p.len();
            (p, vec![n])
        }
        Shape::Solid => {
            let shells: Vec<Vec<PolygonIdx>> = serde_json::from_str(text).map_err(shape_error)?;
            let p = shells.into_iter().next().unwrap_or_default();
            let n = p.len();
            (p, vec![n])
        }
        Shape::Solids => {
            let solids: Vec<Vec<Vec<PolygonIdx>>> =
                serde_json::from_str(text).map_err(shape_error)?;
            let mut all = Vec::new();
            let mut groups = Vec::with_capacity(solids.len());
            for solid in solids {
                let p = solid.into_iter().next().unwrap_or_default();
                groups.push(p.len());
                all.extend(p);
            }
            (all, groups)
        }
    })
}

/// MultiSolid `values`: per solid, per shell, per polygon; any level may be null.
type SolidsValues<T> = Option<Vec<Option<Vec<Option<Vec<T>>>>>>;

/// A `values` array nested like the boundaries (one entry per polygon),
/// flattened to the exterior shells' polygons. Entries missing or extra
/// against `groups` are padded or dropped and counted in `misaligned`.
fn per_polygon<T: DeserializeOwned + Default + Clone>(
    raw: &RawValue,
    shape: Shape,
    groups: &[usize],
    misaligned: &mut u32,
) -> Result<Vec<T>, GeometryError> {
    let text = raw.get();
    let per_group: Vec<Vec<T>> = match shape {
        Shape::Surfaces => vec![serde_json::from_str::<Option<Vec<T>>>(text)
            .map_err(shape_error)?
            .unwrap_or_default()],
        Shape::Solid => {
            let shells: Option<Vec<Option<Vec<T>>>> =
                serde_json::from_str(text).map_err(shape_error)?;
            vec![shells
                .unwrap_or_default()
                .into_iter()
                .next()
                .flatten()
                .unwrap_or_default()]
        }
        Shape::Solids => {
            let solids: SolidsValues<T> = serde_json::from_str(text).map_err(shape_error)?;
            let mut solids = solids.unwrap_or_default();
            // a null or missing solid has no values, not fewer solids
            solids.resize(groups.len().max(solids.len()), None);
            solids
                .into_iter()
                .map(|s| {
                    s.unwrap_or_default()
                        .into_iter()
                        .next()
                        .flatten()
                        .unwrap_or_default()
                })
                .collect()
        }
    };
    let mut out = Vec::with_capacity(groups.iter().sum());
    for (i, &n) in groups.iter().enumerate() {
        let mut values = per_group.get(i).cloned().unwrap_or_default();
        if values.len() != n {
            *misaligned += 1;
            values.resize(n, T::default());
        }
        out.extend(values);
    }
    if per_group.len() > groups.len() {
        *misaligned += 1;
    }
    Ok(out)
}

/// CityJSON semantic surface names onto the model's types. `None` for
/// names skylit does not know (extensions among them).
pub(super) fn surface_type(name: &str) -> Option<SurfaceType> {
    Some(match name {
        "RoofSurface" => SurfaceType::Roof,
        "WallSurface" => SurfaceType::Wall,
        "GroundSurface" => SurfaceType::Ground,
        "ClosureSurface" | "WaterClosureSurface" => SurfaceType::Closure,
        "OuterCeilingSurface" => SurfaceType::OuterCeiling,
        "OuterFloorSurface" => SurfaceType::OuterFloor,
        "Window" => SurfaceType::Window,
        "Door" => SurfaceType::Door,
        "InteriorWallSurface" | "FloorSurface" | "CeilingSurface" => SurfaceType::Interior,
        "TrafficArea" | "AuxiliaryTrafficArea" | "TransportationMarking" | "TransportationHole" => {
            SurfaceType::Traffic
        }
        "WaterSurface" | "WaterGroundSurface" => SurfaceType::Water,
        "TINRelief" => SurfaceType::Terrain,
        _ => return None,
    })
}

/// The type of polygons without semantics, from the object's type: a
/// TINRelief is terrain whether or not its triangles say so.
pub(super) fn default_surface_type(object_kind: &str) -> SurfaceType {
    match object_kind {
        "TINRelief" | "LandUse" => SurfaceType::Terrain,
        "PlantCover" | "SolitaryVegetationObject" => SurfaceType::Vegetation,
        "WaterBody" => SurfaceType::Water,
        "Road" | "Railway" | "TransportSquare" | "Waterway" => SurfaceType::Traffic,
        _ => SurfaceType::Unclassified,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Geometry, GeometryError> {
        let raw: Box<RawValue> = serde_json::from_str(text).unwrap();
        parse_geometry(&raw)
    }

    #[test]
    fn solid_keeps_only_the_exterior_shell() {
        let g = parse(
            r#"{"type":"Solid","lod":"2.2","boundaries":[[[[0,1,2]],[[2,1,3]]],[[[4,5,6]]]],
                "semantics":{"surfaces":[{"type":"RoofSurface"}],"values":[[0,null],[0]]}}"#,
        )
        .unwrap();
        let Geometry::Surfaces(s) = g else { panic!() };
        assert_eq!(s.polygons.len(), 2);
        assert_eq!(s.semantics, [Some(0), None]);
        assert_eq!(s.lod, Lod::parse("2.2"));
        assert_eq!(s.misaligned_values, 0);
    }

    #[test]
    fn multisolid_values_line_up_per_solid() {
        let g = parse(
            r#"{"type":"MultiSolid","lod":2,"boundaries":[[[[[0,1,2]],[[0,2,3]]]],[[[[4,5,6]]]]],
                "material":{"m":{"values":[[[1,2]],null]}}}"#,
        )
        .unwrap();
        let Geometry::Surfaces(s) = g else { panic!() };
        assert_eq!(s.polygons.len(), 3);
        assert_eq!(s.materials[0].1, [Some(1), Some(2), None]);
        assert_eq!(s.misaligned_values, 1);
    }

    #[test]
    fn wrong_nesting_is_an_error_not_a_panic() {
        for bad in [
            r#"{"type":"MultiSurface","lod":2,"boundaries":[0,1,2]}"#,
            r#"{"type":"Solid","lod":2,"boundaries":[[0,1,2]]}"#,
            r#"{"type":"MultiSurface","lod":"x","boundaries":[]}"#,
            r#"{"type":"Blob","lod":2,"boundaries":[]}"#,
            r#"{"type":"GeometryInstance","template":0,"boundaries":[1,2]}"#,
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }
}
