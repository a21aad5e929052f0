//! The export input: plain types that the bake stage fills. Nothing here
//! knows about scenes, atlases or bakes; the export writes what it gets.
//!
//! Coordinates are f32 metres in the local frame (east, north, up); the
//! f64 origin that makes them georeferenced travels in [`ExportModel::origin`].
//! The conversion to glTF axes happens in the encoder, nowhere else.

use std::collections::BTreeMap;

use crate::{encode_grey_png, ExportError, GreyImage, PngDepth};

/// One model to write as one GLB: geometry in a local frame plus the
/// georeference, materials, images and city objects.
///
/// Indices in the lists (`Primitive::material`, [`TextureRef::image`],
/// `Primitive::feature_ids`) must point into the lists of the same model;
/// the encoder checks them and reports an [`ExportError`].
#[derive(Debug, Clone, PartialEq)]
pub struct ExportModel {
    /// Name of the model, used for the glTF node and mesh.
    pub name: String,
    /// Local origin in the source CRS, axis order as in the source.
    pub origin: [f64; 3],
    /// Name of the source CRS as read (e.g. "urn:ogc:def:crs:EPSG::25833").
    pub crs_name: String,
    /// EPSG code of the source CRS, when known.
    pub epsg: Option<u32>,
    /// Triangle lists; one glTF primitive each, in this order.
    pub primitives: Vec<Primitive>,
    /// Materials, referenced by `Primitive::material`.
    pub materials: Vec<MaterialDef>,
    /// Images, referenced by [`TextureRef::image`].
    pub images: Vec<ImageDef>,
    /// City objects, indexed by `Primitive::feature_ids`. Empty: no
    /// EXT_mesh_features / EXT_structural_metadata is written.
    pub features: Vec<Feature>,
    /// Who wrote the file.
    pub generator: Generator,
    /// Free-form facts about the run (sky model, direction count, …),
    /// written to `asset.extras.skylit.info`. A `BTreeMap` keeps the order,
    /// and so the bytes, stable.
    pub info: BTreeMap<String, serde_json::Value>,
}

/// The program that wrote a file, for `asset.generator`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Generator {
    /// Program name, e.g. "skylit".
    pub name: String,
    /// Program version, e.g. "0.1.0".
    pub version: String,
}

impl Generator {
    /// This crate's name and version; for tests and callers without their own.
    pub fn skylit_export() -> Self {
        Generator {
            name: env!("CARGO_PKG_NAME").to_string(),
            version: env!("CARGO_PKG_VERSION").to_string(),
        }
    }
}

/// One triangle list with one material.
///
/// All per-vertex lists have the length of `positions_local`; `indices`
/// holds whole triangles, counter-clockwise seen from the front.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Primitive {
    /// Vertex positions in local metres (east, north, up).
    pub positions_local: Vec<[f32; 3]>,
    /// Unit vertex normals in the local frame (east, north, up).
    pub normals_local: Vec<[f32; 3]>,
    /// First texture coordinate set (glTF TEXCOORD_0): u right, v down from
    /// the image's top-left corner. CityGML and CityJSON put the origin at
    /// the bottom-left, so their coordinates enter as (s, 1 - t).
    pub uv0: Option<Vec<[f32; 2]>>,
    /// Second texture coordinate set (glTF TEXCOORD_1).
    pub uv1: Option<Vec<[f32; 2]>>,
    /// Linear RGBA vertex colours in 0..=1 (glTF COLOR_0), e.g. per-vertex
    /// AO. Values outside 0..=1 are clamped.
    pub colors: Option<Vec<[f32; 4]>>,
    /// Per-vertex index into [`ExportModel::features`] (EXT_mesh_features
    /// attribute `_FEATURE_ID_0`).
    pub feature_ids: Option<Vec<u32>>,
    /// Triangle corner indices into the vertex lists.
    pub indices: Vec<u32>,
    /// Index into [`ExportModel::materials`].
    pub material: u32,
    /// The semantic surface type of every triangle, by name
    /// (`SurfaceType::name`: `RoofSurface`), written as the primitive's
    /// `extras.skylit.surface`; `None` when the triangles mix types.
    pub surface: Option<String>,
}

/// A glTF metallic-roughness material reduced to what skylit writes:
/// metallic 0, roughness 1, an optional colour texture and the light map
/// as occlusion texture.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialDef {
    /// Material name.
    pub name: String,
    /// Linear RGBA base colour factor; written clamped to 0..=1, with
    /// non-finite components as 1.
    pub base_color: [f32; 4],
    /// Colour texture (facade, roof photo).
    pub base_color_texture: Option<TextureRef>,
    /// Light map: occlusion texture, R channel, linear.
    pub occlusion_texture: Option<TextureRef>,
    /// Whether back faces are shown.
    pub double_sided: bool,
}

impl MaterialDef {
    /// A material with a colour texture on TEXCOORD_0 and, when given, its
    /// light map on TEXCOORD_1: the layout skylit uses for textured surfaces.
    pub fn textured(name: &str, color_image: u32, light_map: Option<u32>) -> Self {
        MaterialDef {
            name: name.to_string(),
            base_color: [1.0; 4],
            base_color_texture: Some(TextureRef::color(color_image, 0)),
            occlusion_texture: light_map.map(|image| TextureRef::light_map(image, 1)),
            double_sided: false,
        }
    }

    /// A material with a plain colour and, when given, its light map on
    /// TEXCOORD_0: the layout skylit uses for untextured surfaces.
    pub fn untextured(name: &str, base_color: [f32; 4], light_map: Option<u32>) -> Self {
        MaterialDef {
            name: name.to_string(),
            base_color,
            base_color_texture: None,
            occlusion_texture: light_map.map(|image| TextureRef::light_map(image, 0)),
            double_sided: false,
        }
    }
}

/// A texture use: which image, which texture coordinate set, how it wraps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TextureRef {
    /// Index into [`ExportModel::images`].
    pub image: u32,
    /// Texture coordinate set: 0 (uv0) or 1 (uv1).
    pub tex_coord: u32,
    /// Wrap mode in both directions.
    pub wrap: Wrap,
}

impl TextureRef {
    /// A light-map use: clamped, so atlas pages do not bleed at their edges.
    pub fn light_map(image: u32, tex_coord: u32) -> Self {
        TextureRef {
            image,
            tex_coord,
            wrap: Wrap::ClampToEdge,
        }
    }

    /// A colour-texture use: repeated, as CityGML textures may tile.
    pub fn color(image: u32, tex_coord: u32) -> Self {
        TextureRef {
            image,
            tex_coord,
            wrap: Wrap::Repeat,
        }
    }
}

/// Texture wrap mode (glTF sampler `wrapS` / `wrapT`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Wrap {
    /// Coordinates outside 0..1 repeat the image.
    Repeat,
    /// Coordinates outside 0..1 repeat the image mirrored.
    MirroredRepeat,
    /// Coordinates are clamped to the edge texels.
    ClampToEdge,
}

/// An encoded image, embedded in the GLB and optionally written beside it.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageDef {
    /// Image name.
    pub name: String,
    /// Encoding of `bytes`.
    pub mime: ImageMime,
    /// The encoded file.
    pub bytes: Vec<u8>,
    /// When set, the writer also stores `bytes` under this relative path
    /// in the GLB's folder (a path of plain names, no `..`).
    pub uri_beside: Option<String>,
}

impl ImageDef {
    /// A grey PNG (light map) from linear values; see [`encode_grey_png`].
    pub fn grey_png(
        name: &str,
        image: GreyImage<'_>,
        depth: PngDepth,
        uri_beside: Option<String>,
    ) -> Result<Self, ExportError> {
        Ok(ImageDef {
            name: name.to_string(),
            mime: ImageMime::Png,
            bytes: encode_grey_png(image, depth)?,
            uri_beside,
        })
    }
}

/// Image encodings glTF 2.0 core allows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ImageMime {
    /// `image/png`.
    Png,
    /// `image/jpeg`.
    Jpeg,
}

impl ImageMime {
    /// The MIME type string glTF expects.
    pub fn as_str(self) -> &'static str {
        match self {
            ImageMime::Png => "image/png",
            ImageMime::Jpeg => "image/jpeg",
        }
    }

    /// True when `bytes` start with this format's signature.
    pub fn matches(self, bytes: &[u8]) -> bool {
        match self {
            ImageMime::Png => bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
            ImageMime::Jpeg => bytes.starts_with(&[0xFF, 0xD8, 0xFF]),
        }
    }
}

/// A city object: one row of the property table.
#[derive(Debug, Clone, PartialEq)]
pub struct Feature {
    /// gml:id or CityJSON key.
    pub id: String,
    /// Object type as the standards spell it ("Building", "TINRelief", …).
    pub kind: String,
    /// Area-weighted mean light (A) of its baked surfaces; `None` when it
    /// has none (written as the property's no-data value).
    pub sky_view: Option<f32>,
}
