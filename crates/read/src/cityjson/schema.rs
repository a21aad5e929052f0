//! Serde mirrors of the CityJSON 1.0 / 1.1 / 2.0 members that skylit reads,
//! with the spec's names. Unknown members (attributes, `extensions`,
//! `+Extension` properties) are skipped by serde without being built.
//!
//! Members whose shape depends on a geometry's type (`boundaries`, semantic
//! and appearance `values`) and the city objects themselves stay borrowed
//! [`RawValue`]s: they are parsed typed once their type is known, and a broken
//! one costs only its own object or geometry, never the document.

use std::borrow::Cow;
use std::fmt;
use std::marker::PhantomData;

use serde::de::{self, Deserializer, IgnoredAny, MapAccess, Visitor};
use serde::Deserialize;
use serde_json::value::RawValue;

use crate::model::Lod;

/// The first members any CityJSON text must have: read before anything else
/// so that an old version is reported as such, not as a shape error.
#[derive(Deserialize)]
pub(super) struct Probe<'a> {
    /// "CityJSON" or "CityJSONFeature".
    #[serde(rename = "type", borrow, default)]
    pub kind: Option<Cow<'a, str>>,
    /// "1.0", "1.1", "2.0", …
    #[serde(default)]
    pub version: Option<VersionText>,
}

/// A whole CityJSON document (also the first line of a CityJSONSeq).
#[derive(Deserialize)]
pub(super) struct Document<'a> {
    /// Objects in file order, each still raw.
    #[serde(rename = "CityObjects", borrow, default)]
    pub city_objects: Option<OrderedMap<Cow<'a, str>, &'a RawValue>>,
    /// Vertices: quantised integers with a `transform`, or real numbers.
    #[serde(default)]
    pub vertices: Option<Vec<[f64; 3]>>,
    /// Quantisation.
    #[serde(default)]
    pub transform: Option<Transform>,
    /// Parsed leniently: a broken one costs a warning.
    #[serde(borrow, default)]
    pub metadata: Option<&'a RawValue>,
    /// Parsed leniently: a broken one costs a warning.
    #[serde(borrow, default)]
    pub appearance: Option<&'a RawValue>,
    /// Templates for GeometryInstance.
    #[serde(rename = "geometry-templates", borrow, default)]
    pub geometry_templates: Option<&'a RawValue>,
    /// Extensions the file uses; skylit reads none of them.
    #[serde(borrow, default)]
    pub extensions: Option<OrderedMap<Cow<'a, str>, IgnoredAny>>,
    /// "CityJSON".
    #[serde(rename = "type", borrow, default)]
    pub kind: Option<Cow<'a, str>>,
    /// "1.0", "1.1", "2.0".
    #[serde(default)]
    pub version: Option<VersionText>,
}

/// One line of a CityJSONSeq after the first.
#[derive(Deserialize)]
pub(super) struct Feature<'a> {
    /// "CityJSONFeature".
    #[serde(rename = "type", borrow, default)]
    pub kind: Option<Cow<'a, str>>,
    /// The main object and its parts.
    #[serde(rename = "CityObjects", borrow, default)]
    pub city_objects: Option<OrderedMap<Cow<'a, str>, &'a RawValue>>,
    /// The feature's own vertices, quantised with the header's transform.
    #[serde(default)]
    pub vertices: Option<Vec<[f64; 3]>>,
    /// The feature's own materials, textures and texture vertices.
    #[serde(borrow, default)]
    pub appearance: Option<&'a RawValue>,
}

/// `transform`: real = vertex * scale + translate.
#[derive(Deserialize, Clone, Copy)]
pub(super) struct Transform {
    /// Per axis.
    pub scale: [f64; 3],
    /// Per axis.
    pub translate: [f64; 3],
}

/// `metadata`, the parts the header needs.
#[derive(Deserialize, Default)]
pub(super) struct Metadata<'a> {
    /// URL or URN of the CRS (1.1, 2.0; also most 1.0 files).
    #[serde(rename = "referenceSystem", borrow, default)]
    pub reference_system: Option<Cow<'a, str>>,
    /// [minx, miny, minz, maxx, maxy, maxz].
    #[serde(rename = "geographicalExtent", default)]
    pub geographical_extent: Option<Vec<f64>>,
    /// Pre-1.0 style `"crs": {"epsg": 7415}`, still seen in early 1.0 files.
    #[serde(default)]
    pub crs: Option<LegacyCrs>,
}

/// `metadata.crs` of early files.
#[derive(Deserialize)]
pub(super) struct LegacyCrs {
    /// The EPSG code.
    #[serde(default)]
    pub epsg: Option<u32>,
}

/// `appearance`.
#[derive(Deserialize, Default)]
pub(super) struct AppearanceJson<'a> {
    /// X3D-style materials.
    #[serde(default)]
    pub materials: Option<Vec<MaterialJson>>,
    /// Texture images.
    #[serde(borrow, default)]
    pub textures: Option<Vec<TextureJson<'a>>>,
    /// UV coordinates that rings index into.
    #[serde(rename = "vertices-texture", default)]
    pub vertices_texture: Option<Vec<[f64; 2]>>,
    /// The theme the file wants for textures (optional since 1.0).
    #[serde(rename = "default-theme-texture", borrow, default)]
    pub default_theme_texture: Option<Cow<'a, str>>,
    /// The theme the file wants for materials.
    #[serde(rename = "default-theme-material", borrow, default)]
    pub default_theme_material: Option<Cow<'a, str>>,
}

/// One entry of `appearance.materials`.
#[derive(Deserialize, Clone)]
pub(super) struct MaterialJson {
    /// RGB, 0–1.
    #[serde(rename = "diffuseColor", default)]
    pub diffuse_color: Option<[f64; 3]>,
    /// 0 opaque … 1 transparent.
    #[serde(default)]
    pub transparency: Option<f64>,
}

/// One entry of `appearance.textures`.
#[derive(Deserialize)]
pub(super) struct TextureJson<'a> {
    /// Image URI, relative to the file.
    #[serde(borrow)]
    pub image: Cow<'a, str>,
}

/// `geometry-templates`.
#[derive(Deserialize)]
pub(super) struct TemplatesJson<'a> {
    /// Template geometries, raw.
    #[serde(borrow, default)]
    pub templates: Option<Vec<&'a RawValue>>,
    /// Real (never quantised) template vertices.
    #[serde(rename = "vertices-templates", default)]
    pub vertices_templates: Option<Vec<[f64; 3]>>,
}

/// One city object, geometry still raw.
#[derive(Deserialize)]
pub(super) struct ObjectJson<'a> {
    /// "Building", "+NoiseBuilding", …
    #[serde(rename = "type", borrow)]
    pub kind: Cow<'a, str>,
    /// Parent object ids.
    #[serde(borrow, default)]
    pub parents: Option<Vec<Cow<'a, str>>>,
    /// Child object ids (for parts that do not name their parent).
    #[serde(borrow, default)]
    pub children: Option<Vec<Cow<'a, str>>>,
    /// Geometries, each parsed on its own.
    #[serde(borrow, default)]
    pub geometry: Option<Vec<&'a RawValue>>,
}

/// The theme names of one geometry.
#[derive(Deserialize)]
pub(super) struct GeometryThemes<'a> {
    /// Material themes.
    #[serde(borrow, default)]
    pub material: Option<OrderedMap<Cow<'a, str>, IgnoredAny>>,
    /// Texture themes.
    #[serde(borrow, default)]
    pub texture: Option<OrderedMap<Cow<'a, str>, IgnoredAny>>,
}

/// One geometry object; `boundaries` and `values` wait for the type.
#[derive(Deserialize)]
pub(super) struct GeometryJson<'a> {
    /// "MultiSurface", "Solid", "GeometryInstance", …
    #[serde(rename = "type", borrow)]
    pub kind: Cow<'a, str>,
    /// "2.2" or 2 (1.0 files write numbers).
    #[serde(default)]
    pub lod: Option<LodJson>,
    /// Nested vertex indices.
    #[serde(borrow, default)]
    pub boundaries: Option<&'a RawValue>,
    /// Semantic surfaces and which polygon has which ([`SemanticsJson`]);
    /// raw so that a broken one costs the semantics, not the polygons.
    #[serde(borrow, default)]
    pub semantics: Option<&'a RawValue>,
    /// Materials per theme ([`MaterialRefJson`]), raw likewise.
    #[serde(borrow, default)]
    pub material: Option<&'a RawValue>,
    /// Textures per theme ([`TextureRefJson`]), raw likewise.
    #[serde(borrow, default)]
    pub texture: Option<&'a RawValue>,
    /// GeometryInstance: index into the templates.
    #[serde(default)]
    pub template: Option<Leaf>,
    /// GeometryInstance: 4x4 row-major.
    #[serde(rename = "transformationMatrix", default)]
    pub transformation_matrix: Option<Vec<f64>>,
}

/// `semantics`.
#[derive(Deserialize)]
pub(super) struct SemanticsJson<'a> {
    /// The semantic surfaces; `values` index into them.
    #[serde(borrow, default)]
    pub surfaces: Option<Vec<SemanticSurfaceJson<'a>>>,
    /// Nested like the boundaries, one level less.
    #[serde(borrow, default)]
    pub values: Option<&'a RawValue>,
}

/// One semantic surface.
#[derive(Deserialize)]
pub(super) struct SemanticSurfaceJson<'a> {
    /// "RoofSurface", "+ThermalSurface", …
    #[serde(rename = "type", borrow)]
    pub kind: Cow<'a, str>,
}

/// A geometry's material for one theme.
#[derive(Deserialize)]
pub(super) struct MaterialRefJson<'a> {
    /// One material index per surface, nested like semantic values.
    #[serde(borrow, default)]
    pub values: Option<&'a RawValue>,
    /// One material for every surface.
    #[serde(default)]
    pub value: Option<Leaf>,
}

/// A geometry's texture for one theme.
#[derive(Deserialize)]
pub(super) struct TextureRefJson<'a> {
    /// Per surface, per ring: [texture index, uv index per vertex…].
    #[serde(borrow, default)]
    pub values: Option<&'a RawValue>,
}

/// A JSON object read into a vector, keeping the file's order (serde's maps
/// would sort or hash it away; output must follow the file).
pub(super) struct OrderedMap<K, V>(pub Vec<(K, V)>);

impl<'de, K: Deserialize<'de>, V: Deserialize<'de>> Deserialize<'de> for OrderedMap<K, V> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V2<K, V>(PhantomData<(K, V)>);
        impl<'de, K: Deserialize<'de>, V: Deserialize<'de>> Visitor<'de> for V2<K, V> {
            type Value = OrderedMap<K, V>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some(entry) = map.next_entry()? {
                    out.push(entry);
                }
                Ok(OrderedMap(out))
            }
        }
        d.deserialize_map(V2(PhantomData))
    }
}

/// A vertex (or uv) index as written. Any number that is not a u32 (negative,
/// fractional, too big) becomes [`Idx::INVALID`], so the range check of its
/// polygon rejects it; anything that is not a number is a shape error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Idx(pub u32);

impl Idx {
    /// Never a valid index: vertex arrays are capped below it.
    pub const INVALID: Idx = Idx(u32::MAX);
}

struct IdxVisitor;

impl Visitor<'_> for IdxVisitor {
    type Value = Idx;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a vertex index")
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Idx, E> {
        Ok(u32::try_from(v)
            .ok()
            .filter(|&v| v != u32::MAX)
            .map_or(Idx::INVALID, Idx))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Idx, E> {
        match u64::try_from(v) {
            Ok(v) => self.visit_u64(v),
            Err(_) => Ok(Idx::INVALID),
        }
    }
    fn visit_f64<E: de::Error>(self, _: f64) -> Result<Idx, E> {
        Ok(Idx::INVALID)
    }
}

impl<'de> Deserialize<'de> for Idx {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(IdxVisitor)
    }
}

/// An index that may be `null` (semantic, material and texture values).
/// Numbers that are no u32 become `Some(u32::MAX)`, which no range check
/// passes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(super) struct Leaf(pub Option<u32>);

impl<'de> Deserialize<'de> for Leaf {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct LeafVisitor;
        impl<'de> Visitor<'de> for LeafVisitor {
            type Value = Leaf;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an index or null")
            }
            fn visit_unit<E: de::Error>(self) -> Result<Leaf, E> {
                Ok(Leaf(None))
            }
            fn visit_none<E: de::Error>(self) -> Result<Leaf, E> {
                Ok(Leaf(None))
            }
            fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Leaf, D::Error> {
                d.deserialize_any(self)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Leaf, E> {
                IdxVisitor.visit_u64(v).map(|i| Leaf(Some(i.0)))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Leaf, E> {
                IdxVisitor.visit_i64(v).map(|i| Leaf(Some(i.0)))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Leaf, E> {
                IdxVisitor.visit_f64(v).map(|i| Leaf(Some(i.0)))
            }
        }
        d.deserialize_any(LeafVisitor)
    }
}

/// `version`, a string in the spec; some writers put a number.
pub(super) struct VersionText(pub String);

impl<'de> Deserialize<'de> for VersionText {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct VersionVisitor;
        impl Visitor<'_> for VersionVisitor {
            type Value = VersionText;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a version such as \"2.0\"")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<VersionText, E> {
                Ok(VersionText(v.to_string()))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<VersionText, E> {
                Ok(VersionText(format!("{v}.0")))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<VersionText, E> {
                Ok(VersionText(v.to_string()))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<VersionText, E> {
                Ok(VersionText(format!("{v:?}")))
            }
        }
        d.deserialize_any(VersionVisitor)
    }
}

/// A geometry's `lod`: `Ok` with the level, or `Err` with what was written.
pub(super) struct LodJson(pub Result<Lod, String>);

impl<'de> Deserialize<'de> for LodJson {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct LodVisitor;
        impl Visitor<'_> for LodVisitor {
            type Value = LodJson;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a LoD such as \"2.2\" or 2")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<LodJson, E> {
                Ok(LodJson(Lod::parse(v).ok_or_else(|| format!("{v:?}"))))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<LodJson, E> {
                let lod = u8::try_from(v).ok().filter(|&m| m <= 4).map(Lod::new);
                Ok(LodJson(lod.ok_or_else(|| v.to_string())))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<LodJson, E> {
                Ok(LodJson(Err(v.to_string())))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<LodJson, E> {
                // 1.0 files write 2 or 2.0; a refined 2.2 prints as "2.2".
                let text = format!("{v}");
                Ok(LodJson(Lod::parse(&text).ok_or(text)))
            }
        }
        d.deserialize_any(LodVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_outside_u32_become_invalid_not_errors() {
        let v: Vec<Idx> = serde_json::from_str("[0, 7, -1, 2.5, 99999999999]").unwrap();
        assert_eq!(
            v,
            [Idx(0), Idx(7), Idx::INVALID, Idx::INVALID, Idx::INVALID]
        );
        assert!(serde_json::from_str::<Vec<Idx>>("[[0]]").is_err());
        let l: Vec<Leaf> = serde_json::from_str("[null, 3, -2]").unwrap();
        assert_eq!(l, [Leaf(None), Leaf(Some(3)), Leaf(Some(u32::MAX))]);
    }

    #[test]
    fn lod_reads_strings_and_numbers() {
        let l: Vec<LodJson> = serde_json::from_str(r#"["2.2", 2, 1.0, 2.2, "x", 7]"#).unwrap();
        let got: Vec<_> = l.into_iter().map(|l| l.0.ok()).collect();
        assert_eq!(
            got,
            [
                Lod::parse("2.2"),
                Some(Lod::new(2)),
                Some(Lod::new(1)),
                Lod::parse("2.2"),
                None,
                None
            ]
        );
    }

    #[test]
    fn ordered_map_keeps_file_order() {
        let m: OrderedMap<String, u32> = serde_json::from_str(r#"{"b":1,"a":2,"c":3}"#).unwrap();
        let keys: Vec<_> = m.0.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["b", "a", "c"]);
    }
}
