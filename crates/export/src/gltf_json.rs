//! glTF 2.0 JSON as serde structs, named as in the specification
//! (<https://registry.khronos.org/glTF/specs/2.0/glTF-2.0.html>).
//!
//! Covers what skylit writes: asset, scenes, nodes, meshes, accessors,
//! buffer views, buffers, materials (metallic-roughness, occlusion),
//! textures, samplers, images, and the extensions EXT_mesh_features
//! (primitive) and EXT_structural_metadata (root: schema and property
//! tables). Left out: cameras, skins, animations, morph targets, sparse
//! accessors, emissive and normal textures, extensionsRequired.
//!
//! Field order is declaration order and maps are `BTreeMap`s, so the same
//! document always serialises to the same bytes.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// `accessor.componentType` UNSIGNED_BYTE.
pub const UNSIGNED_BYTE: u32 = 5121;
/// `accessor.componentType` UNSIGNED_SHORT.
pub const UNSIGNED_SHORT: u32 = 5123;
/// `accessor.componentType` UNSIGNED_INT.
pub const UNSIGNED_INT: u32 = 5125;
/// `accessor.componentType` FLOAT.
pub const FLOAT: u32 = 5126;
/// `bufferView.target` ARRAY_BUFFER (vertex attributes).
pub const ARRAY_BUFFER: u32 = 34962;
/// `bufferView.target` ELEMENT_ARRAY_BUFFER (indices).
pub const ELEMENT_ARRAY_BUFFER: u32 = 34963;
/// `primitive.mode` TRIANGLES.
pub const TRIANGLES: u32 = 4;
/// `sampler.magFilter` / `minFilter` LINEAR.
pub const LINEAR: u32 = 9729;
/// `sampler.minFilter` LINEAR_MIPMAP_LINEAR.
pub const LINEAR_MIPMAP_LINEAR: u32 = 9987;
/// `sampler.wrapS` / `wrapT` CLAMP_TO_EDGE.
pub const CLAMP_TO_EDGE: u32 = 33071;
/// `sampler.wrapS` / `wrapT` MIRRORED_REPEAT.
pub const MIRRORED_REPEAT: u32 = 33648;
/// `sampler.wrapS` / `wrapT` REPEAT.
pub const REPEAT: u32 = 10497;

/// The root object of a glTF document.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Root {
    /// Names of the extensions used anywhere in the document.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extensions_used: Vec<String>,
    /// Metadata about the asset.
    pub asset: Asset,
    /// The default scene.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene: Option<u32>,
    /// Scenes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scenes: Vec<Scene>,
    /// Nodes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub nodes: Vec<Node>,
    /// Meshes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub meshes: Vec<Mesh>,
    /// Materials.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub materials: Vec<Material>,
    /// Textures.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub textures: Vec<Texture>,
    /// Samplers.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub samplers: Vec<Sampler>,
    /// Images.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub images: Vec<Image>,
    /// Accessors.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub accessors: Vec<Accessor>,
    /// Buffer views.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub buffer_views: Vec<BufferView>,
    /// Buffers; in a GLB, buffer 0 without `uri` is the BIN chunk.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub buffers: Vec<Buffer>,
    /// Root extensions.
    #[serde(default, skip_serializing_if = "RootExtensions::is_empty")]
    pub extensions: RootExtensions,
}

/// `asset`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Asset {
    /// glTF version, "2.0".
    pub version: String,
    /// Tool that wrote the file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generator: Option<String>,
    /// Application data; skylit puts the georeference here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extras: Option<serde_json::Value>,
}

/// `scene`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Scene {
    /// Root nodes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub nodes: Vec<u32>,
    /// Name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
}

/// `node`; skylit writes no transform (positions are already local).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Node {
    /// The mesh of this node.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<u32>,
    /// Name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
}

/// `mesh`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Mesh {
    /// Primitives (at least one).
    pub primitives: Vec<MeshPrimitive>,
    /// Name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
}

/// `mesh.primitive`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct MeshPrimitive {
    /// Attribute semantic → accessor index.
    pub attributes: BTreeMap<String, u32>,
    /// Index accessor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub indices: Option<u32>,
    /// Material index.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<u32>,
    /// Topology; skylit always writes TRIANGLES.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<u32>,
    /// Primitive extensions.
    #[serde(default, skip_serializing_if = "PrimitiveExtensions::is_empty")]
    pub extensions: PrimitiveExtensions,
    /// skylit's facts about the primitive.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extras: Option<PrimitiveExtras>,
}

/// `mesh.primitive.extras` as skylit writes it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PrimitiveExtras {
    /// Under skylit's own key, as in `asset.extras`.
    pub skylit: PrimitiveSkylit,
}

/// What skylit says about a primitive's triangles.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PrimitiveSkylit {
    /// Their semantic surface type (`RoofSurface`, `WallSurface`, …).
    pub surface: String,
}

/// `accessor` (no sparse storage).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Accessor {
    /// Buffer view holding the data.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub buffer_view: Option<u32>,
    /// Offset into the buffer view in bytes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub byte_offset: Option<u64>,
    /// Component type (`FLOAT`, `UNSIGNED_SHORT`, …).
    pub component_type: u32,
    /// Whether integers are normalised to 0..1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normalized: Option<bool>,
    /// Number of elements.
    pub count: u64,
    /// "SCALAR", "VEC2", "VEC3", "VEC4".
    #[serde(rename = "type")]
    pub type_: String,
    /// Per-component maximum (required for POSITION). f64 so that f32 data
    /// round-trips exactly through the JSON text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<Vec<f64>>,
    /// Per-component minimum (required for POSITION).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<Vec<f64>>,
    /// Name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
}

/// `bufferView`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct BufferView {
    /// Buffer index.
    pub buffer: u32,
    /// Offset into the buffer in bytes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub byte_offset: Option<u64>,
    /// Length in bytes.
    pub byte_length: u64,
    /// Stride between vertex attribute elements in bytes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub byte_stride: Option<u32>,
    /// `ARRAY_BUFFER` or `ELEMENT_ARRAY_BUFFER`; none for images and tables.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<u32>,
    /// Name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
}

/// `buffer`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Buffer {
    /// External file; none for the GLB BIN chunk.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uri: Option<String>,
    /// Length in bytes.
    pub byte_length: u64,
}

/// `material`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Material {
    /// Name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Metallic-roughness parameters.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pbr_metallic_roughness: Option<PbrMetallicRoughness>,
    /// Ambient occlusion (skylit's light map).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub occlusion_texture: Option<OcclusionTextureInfo>,
    /// Whether back faces are shown.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub double_sided: Option<bool>,
}

/// `material.pbrMetallicRoughness`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct PbrMetallicRoughness {
    /// Linear RGBA factor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_color_factor: Option<[f32; 4]>,
    /// Colour texture.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_color_texture: Option<TextureInfo>,
    /// Metalness, 0..1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metallic_factor: Option<f32>,
    /// Roughness, 0..1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roughness_factor: Option<f32>,
}

/// `textureInfo`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct TextureInfo {
    /// Texture index.
    pub index: u32,
    /// Texture coordinate set (TEXCOORD_n).
    pub tex_coord: u32,
}

/// `material.occlusionTextureInfo`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct OcclusionTextureInfo {
    /// Texture index.
    pub index: u32,
    /// Texture coordinate set (TEXCOORD_n).
    pub tex_coord: u32,
    /// How much occlusion applies, 0..1.
    pub strength: f32,
}

/// `texture`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Texture {
    /// Sampler index.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sampler: Option<u32>,
    /// Image index.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<u32>,
    /// Name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
}

/// `sampler`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Sampler {
    /// Magnification filter.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mag_filter: Option<u32>,
    /// Minification filter.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_filter: Option<u32>,
    /// Wrap mode along u.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wrap_s: Option<u32>,
    /// Wrap mode along v.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wrap_t: Option<u32>,
    /// Name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
}

/// `image`: either a `uri` or a `bufferView` with `mimeType`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Image {
    /// External file, relative to the document.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uri: Option<String>,
    /// "image/png" or "image/jpeg".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mime_type: Option<String>,
    /// Buffer view holding the encoded image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub buffer_view: Option<u32>,
    /// Name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
}

/// Extensions on the root object.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RootExtensions {
    /// Schema and property tables.
    #[serde(
        rename = "EXT_structural_metadata",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub ext_structural_metadata: Option<StructuralMetadata>,
}

impl RootExtensions {
    /// True when no extension is set (the object is then left out).
    pub fn is_empty(&self) -> bool {
        self.ext_structural_metadata.is_none()
    }
}

/// Extensions on a mesh primitive.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PrimitiveExtensions {
    /// Feature ids.
    #[serde(
        rename = "EXT_mesh_features",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub ext_mesh_features: Option<MeshFeatures>,
}

impl PrimitiveExtensions {
    /// True when no extension is set (the object is then left out).
    pub fn is_empty(&self) -> bool {
        self.ext_mesh_features.is_none()
    }
}

/// `EXT_mesh_features` on a primitive.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct MeshFeatures {
    /// Feature id sets (at least one).
    pub feature_ids: Vec<FeatureId>,
}

/// `EXT_mesh_features` feature id set.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct FeatureId {
    /// Number of distinct features in the set (at least 1).
    pub feature_count: u32,
    /// n of the `_FEATURE_ID_n` attribute.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attribute: Option<u32>,
    /// Property table (EXT_structural_metadata) the ids index.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub property_table: Option<u32>,
    /// Label of the set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
}

/// `EXT_structural_metadata` on the root.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct StructuralMetadata {
    /// Embedded schema.
    pub schema: MetadataSchema,
    /// Property tables (at least one).
    pub property_tables: Vec<PropertyTable>,
}

/// `EXT_structural_metadata` schema.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct MetadataSchema {
    /// Schema id, an identifier (`^[a-zA-Z_][a-zA-Z0-9_]*$`).
    pub id: String,
    /// Name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Class id → class.
    pub classes: BTreeMap<String, MetadataClass>,
}

/// `EXT_structural_metadata` class.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct MetadataClass {
    /// Name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Description.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Property id → property.
    pub properties: BTreeMap<String, ClassProperty>,
}

/// `EXT_structural_metadata` class property.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct ClassProperty {
    /// Description.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// "STRING", "SCALAR", …
    #[serde(rename = "type")]
    pub type_: String,
    /// Whether every feature has a value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub required: Option<bool>,
    /// "FLOAT32", … for SCALAR properties.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub component_type: Option<String>,
    /// The value that stands for "no value".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub no_data: Option<serde_json::Value>,
}

/// `EXT_structural_metadata` property table.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct PropertyTable {
    /// Name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Class id in the schema.
    pub class: String,
    /// Number of rows (features), at least 1.
    pub count: u32,
    /// Property id → column.
    pub properties: BTreeMap<String, PropertyTableProperty>,
}

/// `EXT_structural_metadata` property table column.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct PropertyTableProperty {
    /// Buffer view with the values (UTF-8 bytes for strings).
    pub values: u32,
    /// Buffer view with the string offsets (count + 1 entries).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub string_offsets: Option<u32>,
    /// "UINT32" for skylit's string offsets.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub string_offset_type: Option<String>,
}
