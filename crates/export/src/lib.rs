//! Writes baked models as GLB / glTF 2.0 and light maps as PNG.
//!
//! In: an [`ExportModel`] — plain types the bake stage fills: triangle
//! [`Primitive`]s in the local frame (east, north, up; f32 metres) with
//! normals, texture coordinates, vertex colours and feature ids, plus
//! [`MaterialDef`]s, encoded [`ImageDef`]s, city-object [`Feature`]s and the
//! f64 origin with its CRS. Out: GLB bytes or files, written atomically.
//!
//! Map of the crate:
//! - [`model`](ExportModel): the input types.
//! - `encode`: model → glTF document ([`build_document`]); axis change in
//!   [`enu_to_gltf`], georeference in `asset.extras.skylit`
//!   ([`AssetExtras`]), light maps as occlusion textures, feature ids as
//!   EXT_mesh_features, city objects as an EXT_structural_metadata table.
//! - [`gltf_json`]: serde structs mirroring the glTF 2.0 JSON.
//! - `glb`: the binary container ([`encode_glb`], [`split_glb`]).
//! - `grey_png`: 8- and 16-bit grey PNGs from f32 ([`encode_grey_png`]).
//! - [`srgb`]: the sRGB transfer function, both ways.
//! - `write`: files that appear together or not at all ([`OutputSet`]:
//!   fresh temporary files, synced, renamed at the end; inputs protected),
//!   [`write_atomic`], [`write_glb`], [`add_glb`], [`write_gltf`].
//! - `merge`: one primitive per material ([`merge_by_material`]).
//! - [`tileset`]: 3D Tiles 1.1 `tileset.json`.
//!
//! Errors: [`ExportError`]. Output is deterministic: the same model gives
//! the same bytes.

mod axes;
mod bin_buffer;
mod colour_png;
mod encode;
mod error;
mod glb;
pub mod gltf_json;
mod grey_png;
mod merge;
mod model;
pub mod srgb;
pub mod tileset;
mod write;

pub use axes::{enu_to_gltf, gltf_to_enu, AXES_NOTE};
pub use colour_png::encode_srgb_png;
pub use encode::{
    build_document, AssetExtras, Document, SkylitExtras, MAX_FLOAT_FEATURE_ID, METADATA_CLASS,
    METADATA_SCHEMA_ID, SKY_VIEW_NO_DATA,
};
pub use error::ExportError;
pub use glb::{encode_glb, glb_from_document, glb_from_parts, split_glb, GlbChunks};
pub use grey_png::{encode_grey_png, write_grey_png, GreyImage, PngDepth};
pub use merge::merge_by_material;
pub use model::{
    ExportModel, Feature, Generator, ImageDef, ImageMime, MaterialDef, Primitive, TextureRef, Wrap,
};
pub use write::{
    add_glb, check_extension, path_inside, write_atomic, write_glb, write_gltf, OutputFile,
    OutputSet, Written,
};
