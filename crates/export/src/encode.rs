//! [`ExportModel`] → glTF document ([`Root`]) plus its binary buffer.
//!
//! Layout of the buffer, in this order: per primitive its indices,
//! POSITION, NORMAL, TEXCOORD_0, TEXCOORD_1, COLOR_0, _FEATURE_ID_0 (one
//! buffer view each, vertex views with `byteStride`), then the embedded
//! images, then the property-table columns (values, string offsets) of
//! EXT_structural_metadata. One node, one mesh, one glTF primitive per
//! input primitive, no node transform: positions are f32 local metres and
//! the f64 origin goes to `asset.extras.skylit`.
//!
//! Component choices:
//! - indices: UNSIGNED_SHORT when the primitive has at most 65,535
//!   vertices (so the restart value 65,535 never occurs), else UNSIGNED_INT.
//! - `_FEATURE_ID_0`: glTF forbids UNSIGNED_INT for application-specific
//!   attributes, so ids are UNSIGNED_BYTE when the primitive's largest id
//!   is at most 255, UNSIGNED_SHORT up to 65,535, else FLOAT, which holds
//!   every integer up to 2^24 = 16,777,216 exactly; larger ids are an
//!   error. Vertex attribute elements must start on 4-byte boundaries, so
//!   byte and short ids use a `byteStride` of 4.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::axes::{enu_to_gltf, AXES_NOTE};
use crate::bin_buffer::{f32_bytes, index_u32, BinBuffer};
use crate::gltf_json::{self as gj, Root};
use crate::{ExportError, ExportModel, ImageDef, MaterialDef, Primitive, TextureRef, Wrap};

/// Largest feature id a FLOAT attribute stores exactly.
pub const MAX_FLOAT_FEATURE_ID: u32 = 1 << 24;

/// Schema id, class id and property table name of EXT_structural_metadata.
pub const METADATA_SCHEMA_ID: &str = "skylit";
/// Class of the city-object property table.
pub const METADATA_CLASS: &str = "cityObject";
/// The `sky_view` property's no-data value: an object with no baked surface.
pub const SKY_VIEW_NO_DATA: f32 = -1.0;

/// What skylit writes to `asset.extras`: `{"skylit": {...}}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssetExtras {
    /// skylit's georeference and run facts.
    pub skylit: SkylitExtras,
}

/// The georeference of the local frame and facts about the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkylitExtras {
    /// Local origin in the source CRS, axis order as in the source.
    pub origin: [f64; 3],
    /// Name of the source CRS.
    pub crs: String,
    /// EPSG code, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epsg: Option<u32>,
    /// How glTF axes relate to the local frame ([`AXES_NOTE`]).
    pub axes: String,
    /// [`ExportModel::info`], left out when empty.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub info: BTreeMap<String, serde_json::Value>,
}

/// Where the encoded images go.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ImagePlacement {
    /// Every image in a buffer view (GLB).
    Embedded,
    /// Images with `uri_beside` referenced by that URI, the others embedded
    /// (glTF with external files).
    UriWhereBeside,
}

/// A glTF document and the bytes of its buffer 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Document {
    /// The JSON part.
    pub root: Root,
    /// Buffer 0, padded to 4 bytes; empty when nothing is binary.
    pub bin: Vec<u8>,
}

/// Builds the glTF document of `model`, all images embedded (GLB layout;
/// buffer 0 has no `uri`).
pub fn build_document(model: &ExportModel) -> Result<Document, ExportError> {
    build(model, ImagePlacement::Embedded, None)
}

/// Builds the document; `bin_uri` names buffer 0's external file.
pub(crate) fn build(
    model: &ExportModel,
    placement: ImagePlacement,
    bin_uri: Option<&str>,
) -> Result<Document, ExportError> {
    let mut root = Root::default();
    let mut bin = BinBuffer::default();

    // check the origin, the images and the materials' references to them
    if !model.origin.iter().all(|c| c.is_finite()) {
        return Err(ExportError::NonFiniteOrigin {
            origin: model.origin,
        });
    }
    check_images(&model.images)?;
    for (m, material) in model.materials.iter().enumerate() {
        check_material(m, material, model.images.len())?;
    }

    // textures and samplers, in order of first use
    let mut textures = TextureTable::default();
    root.materials = model
        .materials
        .iter()
        .map(|m| material_json(m, &mut textures))
        .collect();

    // primitives: geometry, attributes, feature ids
    let mut primitives = Vec::new();
    for (i, primitive) in model.primitives.iter().enumerate() {
        if primitive.indices.is_empty() {
            continue; // glTF accessors need count >= 1; an empty list draws nothing
        }
        check_primitive(i, primitive, model)?;
        primitives.push(primitive_json(i, primitive, &mut root.accessors, &mut bin)?);
    }
    let uses_mesh_features = primitives
        .iter()
        .any(|p: &gj::MeshPrimitive| p.extensions.ext_mesh_features.is_some());
    if !primitives.is_empty() {
        root.meshes.push(gj::Mesh {
            primitives,
            name: Some(model.name.clone()),
        });
        root.nodes.push(gj::Node {
            mesh: Some(0),
            name: Some(model.name.clone()),
        });
    }
    root.scenes.push(gj::Scene {
        nodes: (0..root.nodes.len() as u32).collect(),
        name: Some(model.name.clone()),
    });
    root.scene = Some(0);

    // images (after the geometry so that vertex data comes first); those no
    // material uses stay out of the document, which a validator would flag
    // (UNUSED_OBJECT), and are only written beside if they have a place there
    let mut new_index = vec![None; model.images.len()];
    for (i, image) in model.images.iter().enumerate() {
        if textures.uses(i as u32) {
            new_index[i] = Some(root.images.len() as u32);
            root.images.push(image_json(image, placement, &mut bin)?);
        }
    }
    (root.textures, root.samplers) = textures.finish(&new_index);

    // city objects: EXT_structural_metadata property table
    if !model.features.is_empty() {
        let metadata = structural_metadata(model, &mut bin)?;
        root.extensions.ext_structural_metadata = Some(metadata);
        if uses_mesh_features {
            root.extensions_used.push("EXT_mesh_features".into());
        }
        root.extensions_used.push("EXT_structural_metadata".into());
    }

    // buffer 0 and the asset
    let (bytes, views) = bin.finish();
    root.buffer_views = views;
    if !bytes.is_empty() {
        root.buffers.push(gj::Buffer {
            uri: bin_uri.map(str::to_string),
            byte_length: bytes.len() as u64,
        });
    }
    root.asset = asset_json(model)?;
    Ok(Document { root, bin: bytes })
}

fn asset_json(model: &ExportModel) -> Result<gj::Asset, ExportError> {
    let extras = AssetExtras {
        skylit: SkylitExtras {
            origin: model.origin,
            crs: model.crs_name.clone(),
            epsg: model.epsg,
            axes: AXES_NOTE.to_string(),
            info: model.info.clone(),
        },
    };
    Ok(gj::Asset {
        version: "2.0".into(),
        generator: Some(format!(
            "{} {}",
            model.generator.name, model.generator.version
        )),
        extras: Some(serde_json::to_value(extras)?),
    })
}

fn check_images(images: &[ImageDef]) -> Result<(), ExportError> {
    for (i, image) in images.iter().enumerate() {
        if !image.mime.matches(&image.bytes) {
            return Err(ExportError::ImageSignature {
                image: i,
                name: image.name.clone(),
                mime: image.mime.as_str(),
            });
        }
    }
    Ok(())
}

fn check_material(m: usize, material: &MaterialDef, images: usize) -> Result<(), ExportError> {
    let refs = [material.base_color_texture, material.occlusion_texture];
    for t in refs.into_iter().flatten() {
        if t.image as usize >= images {
            return Err(ExportError::ImageOutOfRange {
                material: m,
                name: material.name.clone(),
                image: t.image,
                images,
            });
        }
        if t.tex_coord > 1 {
            return Err(ExportError::TexCoordSet {
                material: m,
                name: material.name.clone(),
                set: t.tex_coord,
            });
        }
    }
    Ok(())
}

/// Checks lengths, indices, finiteness and references of one primitive.
fn check_primitive(i: usize, p: &Primitive, model: &ExportModel) -> Result<(), ExportError> {
    let n = p.positions_local.len();
    let lengths = [
        ("normals_local", Some(p.normals_local.len())),
        ("uv0", p.uv0.as_ref().map(Vec::len)),
        ("uv1", p.uv1.as_ref().map(Vec::len)),
        ("colors", p.colors.as_ref().map(Vec::len)),
        ("feature_ids", p.feature_ids.as_ref().map(Vec::len)),
    ];
    for (attribute, len) in lengths {
        if let Some(found) = len.filter(|&len| len != n) {
            return Err(ExportError::AttributeLength {
                primitive: i,
                attribute,
                found,
                expected: n,
            });
        }
    }
    // u32 indices must stay below the restart value 2^32 - 1
    if n >= u32::MAX as usize {
        return Err(ExportError::TooLarge {
            what: "vertex count of a primitive",
            size: n as u64,
            limit: u32::MAX as u64 - 1,
        });
    }
    if !p.indices.len().is_multiple_of(3) {
        return Err(ExportError::IndexCount {
            primitive: i,
            count: p.indices.len(),
        });
    }
    if let Some((position, &index)) = p.indices.iter().enumerate().find(|(_, &x)| x as usize >= n) {
        return Err(ExportError::IndexOutOfRange {
            primitive: i,
            position,
            index,
            vertices: n,
        });
    }

    // finite values everywhere (the validator rejects NaN and infinities)
    let non_finite = |attribute, vertex| ExportError::NonFinite {
        primitive: i,
        attribute,
        vertex,
    };
    if let Some(v) = p.positions_local.iter().position(|v| !all_finite(v)) {
        return Err(non_finite("positions_local", v));
    }
    if let Some(v) = p.normals_local.iter().position(|v| !all_finite(v)) {
        return Err(non_finite("normals_local", v));
    }
    for (attribute, uv) in [("uv0", &p.uv0), ("uv1", &p.uv1)] {
        if let Some(v) = uv.iter().flatten().position(|v| !all_finite(v)) {
            return Err(non_finite(attribute, v));
        }
    }
    if let Some(v) = p.colors.iter().flatten().position(|v| !all_finite(v)) {
        return Err(non_finite("colors", v));
    }

    // material and the texture coordinate sets it reads
    let Some(material) = model.materials.get(p.material as usize) else {
        return Err(ExportError::MaterialOutOfRange {
            primitive: i,
            material: p.material,
            materials: model.materials.len(),
        });
    };
    let refs = [material.base_color_texture, material.occlusion_texture];
    for t in refs.into_iter().flatten() {
        let present = if t.tex_coord == 0 { &p.uv0 } else { &p.uv1 };
        if present.is_none() {
            return Err(ExportError::MissingTexCoord {
                primitive: i,
                material: p.material,
                set: t.tex_coord,
            });
        }
    }

    // feature ids index the property table
    for (vertex, &id) in p.feature_ids.iter().flatten().enumerate() {
        if id > MAX_FLOAT_FEATURE_ID {
            return Err(ExportError::FeatureIdTooLarge { primitive: i, id });
        }
        if id as usize >= model.features.len() {
            return Err(ExportError::FeatureOutOfRange {
                primitive: i,
                vertex,
                id,
                features: model.features.len(),
            });
        }
    }
    Ok(())
}

fn all_finite<const N: usize>(v: &[f32; N]) -> bool {
    v.iter().all(|c| c.is_finite())
}

/// Writes one primitive's buffer views and accessors.
fn primitive_json(
    i: usize,
    p: &Primitive,
    accessors: &mut Vec<gj::Accessor>,
    bin: &mut BinBuffer,
) -> Result<gj::MeshPrimitive, ExportError> {
    let count = p.positions_local.len() as u64;
    let mut out = gj::MeshPrimitive {
        material: Some(p.material),
        mode: Some(gj::TRIANGLES),
        extras: p.surface.clone().map(|surface| gj::PrimitiveExtras {
            skylit: gj::PrimitiveSkylit { surface },
        }),
        ..Default::default()
    };
    let mut add = |accessor: gj::Accessor| -> Result<u32, ExportError> {
        let index = index_u32(accessors.len(), "accessor count")?;
        accessors.push(accessor);
        Ok(index)
    };

    // indices: u16 when every index fits below the restart value
    let (component_type, bytes) = if count <= u16::MAX as u64 {
        let b = p.indices.iter().flat_map(|&x| (x as u16).to_le_bytes());
        (gj::UNSIGNED_SHORT, b.collect::<Vec<u8>>())
    } else {
        let b = p.indices.iter().flat_map(|&x| x.to_le_bytes());
        (gj::UNSIGNED_INT, b.collect::<Vec<u8>>())
    };
    let view = bin.push_view(&bytes, None, Some(gj::ELEMENT_ARRAY_BUFFER))?;
    out.indices = Some(add(accessor(
        view,
        component_type,
        p.indices.len(),
        "SCALAR",
    ))?);

    // positions in glTF axes, with the min/max the spec requires
    let positions: Vec<[f32; 3]> = p.positions_local.iter().map(|&v| enu_to_gltf(v)).collect();
    let view = bin.push_view(&f32_bytes(&positions), Some(12), Some(gj::ARRAY_BUFFER))?;
    let (min, max) = bounds(&positions);
    let mut position = accessor(view, gj::FLOAT, positions.len(), "VEC3");
    position.min = Some(min.iter().map(|&c| f64::from(c)).collect());
    position.max = Some(max.iter().map(|&c| f64::from(c)).collect());
    out.attributes.insert("POSITION".into(), add(position)?);

    // normals in glTF axes, renormalised in f32
    let mut normals = Vec::with_capacity(p.normals_local.len());
    for (vertex, &n) in p.normals_local.iter().enumerate() {
        let [x, y, z] = enu_to_gltf(n);
        let len = (x * x + y * y + z * z).sqrt();
        if len < 1e-12 {
            return Err(ExportError::ZeroNormal {
                primitive: i,
                vertex,
            });
        }
        normals.push([x / len, y / len, z / len]);
    }
    let view = bin.push_view(&f32_bytes(&normals), Some(12), Some(gj::ARRAY_BUFFER))?;
    out.attributes.insert(
        "NORMAL".into(),
        add(accessor(view, gj::FLOAT, normals.len(), "VEC3"))?,
    );

    // texture coordinates
    for (semantic, uv) in [("TEXCOORD_0", &p.uv0), ("TEXCOORD_1", &p.uv1)] {
        if let Some(uv) = uv {
            let view = bin.push_view(&f32_bytes(uv), Some(8), Some(gj::ARRAY_BUFFER))?;
            out.attributes.insert(
                semantic.into(),
                add(accessor(view, gj::FLOAT, uv.len(), "VEC2"))?,
            );
        }
    }

    // vertex colours, clamped to 0..1
    if let Some(colors) = &p.colors {
        let clamped: Vec<[f32; 4]> = colors
            .iter()
            .map(|c| c.map(|x| x.clamp(0.0, 1.0)))
            .collect();
        let view = bin.push_view(&f32_bytes(&clamped), Some(16), Some(gj::ARRAY_BUFFER))?;
        out.attributes.insert(
            "COLOR_0".into(),
            add(accessor(view, gj::FLOAT, clamped.len(), "VEC4"))?,
        );
    }

    // feature ids: EXT_mesh_features attribute 0, property table 0
    if let Some(ids) = &p.feature_ids {
        let (component_type, bytes) = feature_id_bytes(ids);
        let view = bin.push_view(&bytes, Some(4), Some(gj::ARRAY_BUFFER))?;
        out.attributes.insert(
            "_FEATURE_ID_0".into(),
            add(accessor(view, component_type, ids.len(), "SCALAR"))?,
        );
        out.extensions.ext_mesh_features = Some(gj::MeshFeatures {
            feature_ids: vec![gj::FeatureId {
                feature_count: distinct_count(ids),
                attribute: Some(0),
                property_table: Some(0),
                label: Some(METADATA_CLASS.into()),
            }],
        });
    }
    Ok(out)
}

fn accessor(view: u32, component_type: u32, count: usize, type_: &str) -> gj::Accessor {
    gj::Accessor {
        buffer_view: Some(view),
        byte_offset: None,
        component_type,
        normalized: None,
        count: count as u64,
        type_: type_.into(),
        max: None,
        min: None,
        name: None,
    }
}

fn bounds(points: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            min[k] = min[k].min(p[k]);
            max[k] = max[k].max(p[k]);
        }
    }
    (min, max)
}

/// The smallest allowed component type for the ids, each element padded
/// to a 4-byte stride (see the module doc).
fn feature_id_bytes(ids: &[u32]) -> (u32, Vec<u8>) {
    let max = ids.iter().copied().max().unwrap_or(0);
    let mut bytes = Vec::with_capacity(ids.len() * 4);
    let component_type = if max <= u8::MAX as u32 {
        for &id in ids {
            bytes.extend_from_slice(&[id as u8, 0, 0, 0]);
        }
        gj::UNSIGNED_BYTE
    } else if max <= u16::MAX as u32 {
        for &id in ids {
            bytes.extend_from_slice(&(id as u16).to_le_bytes());
            bytes.extend_from_slice(&[0, 0]);
        }
        gj::UNSIGNED_SHORT
    } else {
        // exact: check_primitive refused ids above 2^24
        for &id in ids {
            bytes.extend_from_slice(&(id as f32).to_le_bytes());
        }
        gj::FLOAT
    };
    (component_type, bytes)
}

fn distinct_count(ids: &[u32]) -> u32 {
    let mut sorted = ids.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    sorted.len() as u32
}

/// Textures are (image, wrap) pairs, samplers are wrap modes; both are
/// numbered in order of first use so the output does not depend on hashing.
#[derive(Default)]
struct TextureTable {
    textures: Vec<(u32, Wrap)>,
    samplers: Vec<Wrap>,
}

impl TextureTable {
    fn index(&mut self, t: TextureRef) -> u32 {
        if !self.samplers.contains(&t.wrap) {
            self.samplers.push(t.wrap);
        }
        let key = (t.image, t.wrap);
        match self.textures.iter().position(|&k| k == key) {
            Some(i) => i as u32,
            None => {
                self.textures.push(key);
                (self.textures.len() - 1) as u32
            }
        }
    }

    /// Whether a texture shows image `image`.
    fn uses(&self, image: u32) -> bool {
        self.textures.iter().any(|&(i, _)| i == image)
    }

    /// The textures and samplers; `new_index` maps a model image to its
    /// index in the document.
    fn finish(self, new_index: &[Option<u32>]) -> (Vec<gj::Texture>, Vec<gj::Sampler>) {
        let sampler_of = |wrap: Wrap| {
            self.samplers
                .iter()
                .position(|&w| w == wrap)
                .map(|i| i as u32)
        };
        let textures = self
            .textures
            .iter()
            .map(|&(image, wrap)| gj::Texture {
                sampler: sampler_of(wrap),
                source: new_index.get(image as usize).copied().flatten(),
                name: None,
            })
            .collect();
        let samplers = self
            .samplers
            .iter()
            .map(|&wrap| {
                let mode = match wrap {
                    Wrap::Repeat => gj::REPEAT,
                    Wrap::MirroredRepeat => gj::MIRRORED_REPEAT,
                    Wrap::ClampToEdge => gj::CLAMP_TO_EDGE,
                };
                gj::Sampler {
                    mag_filter: Some(gj::LINEAR),
                    min_filter: Some(gj::LINEAR_MIPMAP_LINEAR),
                    wrap_s: Some(mode),
                    wrap_t: Some(mode),
                    name: None,
                }
            })
            .collect();
        (textures, samplers)
    }
}

fn material_json(m: &MaterialDef, textures: &mut TextureTable) -> gj::Material {
    let base_color_texture = m.base_color_texture.map(|t| gj::TextureInfo {
        index: textures.index(t),
        tex_coord: t.tex_coord,
    });
    let occlusion_texture = m.occlusion_texture.map(|t| gj::OcclusionTextureInfo {
        index: textures.index(t),
        tex_coord: t.tex_coord,
        strength: 1.0,
    });
    gj::Material {
        name: Some(m.name.clone()),
        pbr_metallic_roughness: Some(gj::PbrMetallicRoughness {
            base_color_factor: Some(m.base_color.map(|c| {
                if c.is_finite() {
                    c.clamp(0.0, 1.0)
                } else {
                    1.0
                }
            })),
            base_color_texture,
            metallic_factor: Some(0.0),
            roughness_factor: Some(1.0),
        }),
        occlusion_texture,
        double_sided: Some(m.double_sided),
    }
}

fn image_json(
    image: &ImageDef,
    placement: ImagePlacement,
    bin: &mut BinBuffer,
) -> Result<gj::Image, ExportError> {
    let name = Some(image.name.clone());
    if let (ImagePlacement::UriWhereBeside, Some(uri)) = (placement, &image.uri_beside) {
        return Ok(gj::Image {
            uri: Some(uri_escape(uri)),
            mime_type: Some(image.mime.as_str().into()),
            buffer_view: None,
            name,
        });
    }
    let view = bin.push_view(&image.bytes, None, None)?;
    Ok(gj::Image {
        uri: None,
        mime_type: Some(image.mime.as_str().into()),
        buffer_view: Some(view),
        name,
    })
}

/// Percent-escapes the characters a relative URI reference cannot hold
/// as they are (file names are checked to be plain names before).
pub(crate) fn uri_escape(path: &str) -> String {
    let mut out = String::with_capacity(path.len());
    for b in path.bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'.' | b'_' | b'~' | b'/' => {
                out.push(b as char)
            }
            _ => out.push_str(&format!("%{b:02X}")),
        }
    }
    out
}

/// The city-object schema and one property table with the columns
/// `gml_id` and `type` (STRING, UINT32 offsets).
fn structural_metadata(
    model: &ExportModel,
    bin: &mut BinBuffer,
) -> Result<gj::StructuralMetadata, ExportError> {
    let count = index_u32(model.features.len(), "feature count")?;
    let string_property = |description: &str| gj::ClassProperty {
        description: Some(description.into()),
        type_: "STRING".into(),
        required: Some(true),
        ..Default::default()
    };
    let mut class = gj::MetadataClass {
        name: Some("City object".into()),
        description: Some("A CityGML / CityJSON object; feature ids index its rows.".into()),
        properties: BTreeMap::new(),
    };
    class.properties.insert(
        "gml_id".into(),
        string_property("gml:id or CityJSON object key"),
    );
    class
        .properties
        .insert("type".into(), string_property("Object type, e.g. Building"));
    class.properties.insert(
        "sky_view".into(),
        gj::ClassProperty {
            description: Some(
                "Area-weighted mean sky light A of the object's baked surfaces (open ground 1, open wall 0.5 under the uniform sky); -1: none baked"
                    .into(),
            ),
            type_: "SCALAR".into(),
            component_type: Some("FLOAT32".into()),
            no_data: Some(serde_json::json!(SKY_VIEW_NO_DATA)),
            required: Some(false),
        },
    );

    let mut properties = BTreeMap::new();
    let gml_ids = string_column(model.features.iter().map(|f| f.id.as_str()))?;
    let kinds = string_column(model.features.iter().map(|f| f.kind.as_str()))?;
    for (name, (values, offsets)) in [("gml_id", gml_ids), ("type", kinds)] {
        let values = bin.push_view(&values, None, None)?;
        let string_offsets = bin.push_view(&offsets, None, None)?;
        properties.insert(
            name.to_string(),
            gj::PropertyTableProperty {
                values,
                string_offsets: Some(string_offsets),
                string_offset_type: Some("UINT32".into()),
            },
        );
    }
    let sky_view: Vec<f32> = model
        .features
        .iter()
        .map(|f| {
            f.sky_view
                .filter(|v| v.is_finite())
                .unwrap_or(SKY_VIEW_NO_DATA)
        })
        .collect();
    let bytes: Vec<u8> = sky_view.iter().flat_map(|v| v.to_le_bytes()).collect();
    let values = bin.push_view(&bytes, None, None)?;
    properties.insert(
        "sky_view".into(),
        gj::PropertyTableProperty {
            values,
            string_offsets: None,
            string_offset_type: None,
        },
    );

    let mut classes = BTreeMap::new();
    classes.insert(METADATA_CLASS.to_string(), class);
    Ok(gj::StructuralMetadata {
        schema: gj::MetadataSchema {
            id: METADATA_SCHEMA_ID.into(),
            name: Some("skylit city objects".into()),
            classes,
        },
        property_tables: vec![gj::PropertyTable {
            name: Some("city objects".into()),
            class: METADATA_CLASS.into(),
            count,
            properties,
        }],
    })
}

/// UTF-8 bytes of the strings end to end, and count + 1 u32 offsets.
fn string_column<'a>(
    strings: impl Iterator<Item = &'a str>,
) -> Result<(Vec<u8>, Vec<u8>), ExportError> {
    let mut values = Vec::new();
    let mut offsets = 0u32.to_le_bytes().to_vec();
    for s in strings {
        values.extend_from_slice(s.as_bytes());
        let end = index_u32(values.len(), "property table string bytes")?;
        offsets.extend_from_slice(&end.to_le_bytes());
    }
    Ok((values, offsets))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feature_ids_pick_the_smallest_allowed_component_type() {
        assert_eq!(feature_id_bytes(&[0, 255]).0, gj::UNSIGNED_BYTE);
        assert_eq!(feature_id_bytes(&[256]).0, gj::UNSIGNED_SHORT);
        assert_eq!(feature_id_bytes(&[65_535]).0, gj::UNSIGNED_SHORT);
        let (ty, bytes) = feature_id_bytes(&[65_536, MAX_FLOAT_FEATURE_ID]);
        assert_eq!(ty, gj::FLOAT);
        let back = f32::from_le_bytes(bytes[4..8].try_into().unwrap());
        assert_eq!(back as u32, MAX_FLOAT_FEATURE_ID);
    }

    #[test]
    fn byte_and_short_feature_ids_keep_a_4_byte_stride() {
        assert_eq!(
            feature_id_bytes(&[1, 2, 3]).1,
            [1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0]
        );
        assert_eq!(feature_id_bytes(&[300]).1, [44, 1, 0, 0]);
    }

    #[test]
    fn string_column_offsets_end_at_the_byte_length() {
        let (values, offsets) = string_column(["ab", "", "cäd"].into_iter()).unwrap();
        assert_eq!(values, "abcäd".as_bytes());
        let offsets: Vec<u32> = offsets
            .chunks(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(offsets, [0, 2, 2, 6]);
    }

    #[test]
    fn uri_escape_keeps_plain_names_and_escapes_spaces() {
        assert_eq!(uri_escape("light/page_0.png"), "light/page_0.png");
        assert_eq!(uri_escape("a b.png"), "a%20b.png");
    }
}
