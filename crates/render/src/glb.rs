//! Reads a GLB that `skylit bake` wrote back into a [`Scene`] and its
//! [`Looks`], so that it renders with the light maps in the file (no new
//! bake).
//!
//! Covers glTF 2.0 GLB as skylit writes it (`crates/export`): one BIN
//! chunk holding every buffer view, embedded PNG / JPEG images, TRIANGLES
//! primitives with indices (or none), POSITION, TEXCOORD_0/1, COLOR_0 and
//! `_FEATURE_ID_0` (EXT_mesh_features) in the component types the
//! specification allows, `byteStride`, `normalized`; materials with a base
//! colour factor, `baseColorTexture` and `occlusionTexture` on either
//! texture coordinate set; samplers' wrap modes; each primitive's semantic
//! surface type (`extras.skylit.surface`); the city objects of the
//! EXT_structural_metadata property table (`gml_id`, `type`); the origin
//! and CRS in `asset.extras.skylit`. Left out, as skylit never writes them,
//! and an error when found: node transforms (every mesh is taken as placed
//! in the local frame), sparse accessors, required extensions (Draco,
//! meshopt), external buffers, primitive modes other than triangles.
//! External images leave their surfaces to the colour factor (colour
//! textures, with a warning) or fail (light maps). Node hierarchies and
//! optional extensions such as KHR_texture_transform are ignored.
//!
//! The `gltf` crate reads the JSON into its typed document, validates it
//! (every index in range) and decodes the accessors (strides, component
//! types, normalisation). Read here, where it has no API: the container
//! (`skylit_export::split_glb`; the crate's own underflows on a header
//! length below 12), `asset.extras.skylit`, the primitives' extras and the
//! property table. Its accessor reader trusts what the JSON says (an element
//! type it does not expect is `unreachable!`, a stride below the element
//! size or a range past the view panics), so every accessor is checked
//! here first ([`Reader::checked`]); so are the POSITION indices its
//! validation looks up unchecked.
//!
//! glTF axes `(x, y, z) = (east, up, -north)` go back to the local frame
//! (east, north, up) through [`skylit_export::gltf_to_enu`]. Each triangle
//! becomes one scene polygon; its surface type is its primitive's
//! `extras.skylit.surface` (`RoofSurface`), else `Unclassified`.

use std::collections::BTreeMap;
use std::path::Path;

use glam::{DVec3, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::{Mode, Semantic};
use gltf::texture::WrappingMode;
use skylit_export::gltf_json::{PrimitiveExtras, StructuralMetadata};
use skylit_read::{Crs, Diagnostics, Lod, SurfaceType};
use skylit_scene::{LocalFrame, Scene, SceneObject, ScenePolygon, SceneSurface, Triangle};

use crate::image::{decode_image, LightMap, Texture, Wrap};
use crate::looks::{Light, Looks, TriangleLook};
use crate::RenderError;

/// A GLB read back: the scene in its local frame, how each triangle looks,
/// and what skylit wrote about the run.
#[derive(Debug, Clone)]
pub struct GlbModel {
    /// Triangles in the local frame, one polygon each, with objects and
    /// surface types.
    pub scene: Scene,
    /// Base colour, texture and light per scene triangle.
    pub looks: Looks,
    /// `asset.extras.skylit.info` (sky, rays, texel size, mode, …).
    pub info: BTreeMap<String, serde_json::Value>,
    /// What could not be used and was drawn without (a facade texture that
    /// does not decode), one line each.
    pub warnings: Vec<String>,
}

/// Reads a GLB file that skylit wrote. Every problem is an error naming
/// the file and the glTF object, never a panic.
pub fn read_glb(path: &Path) -> Result<GlbModel, RenderError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| RenderError::Glb {
        file: file.clone(),
        what: e.to_string(),
    })?;
    let mut model = read_glb_bytes(&bytes, &file)?;
    model.scene.inputs = vec![path.to_path_buf()];
    Ok(model)
}

/// Reads GLB bytes; `file` names them in errors.
pub fn read_glb_bytes(bytes: &[u8], file: &str) -> Result<GlbModel, RenderError> {
    Reader::new(bytes, file)?.read()
}

/// One GLB being read.
struct Reader<'a> {
    file: &'a str,
    doc: gltf::Document,
    bin: &'a [u8],
    warnings: Vec<String>,
    /// (image, wrap) → index into `looks.textures`, or `None` when it failed.
    textures: BTreeMap<(usize, WrapKey), Option<u32>>,
    /// image → index into `looks.light_maps`.
    light_maps: BTreeMap<usize, u32>,
    looks: Looks,
}

/// A wrap mode as a map key.
type WrapKey = u8;

/// A texture use resolved: the image, its wrap mode and coordinate set.
struct TextureUse {
    image: usize,
    wrap: Wrap,
    tex_coord: u32,
}

/// A material as the renderer needs it.
struct MaterialLook {
    base: [f32; 3],
    colour: Option<(u32, u32)>,
    light_map: Option<(u32, u32)>,
}

impl<'a> Reader<'a> {
    fn new(bytes: &'a [u8], file: &'a str) -> Result<Reader<'a>, RenderError> {
        let bad = |what: String| RenderError::Glb {
            file: file.to_string(),
            what,
        };
        let chunks = skylit_export::split_glb(bytes).map_err(|e| bad(e.to_string()))?;
        let root = gltf::json::deserialize::from_slice::<gltf::json::Root>(chunks.json)
            .map_err(|e| bad(format!("glTF JSON does not parse as glTF 2.0: {e}")))?;
        unsupported(&root).map_err(bad)?;
        let doc = gltf::Document::from_json(root)
            .map_err(|e| bad(format!("glTF JSON does not fit glTF 2.0: {e}")))?;
        if !doc.as_json().asset.version.starts_with("2.") {
            return Err(bad(format!(
                "glTF version {:?}, only 2.x is read",
                doc.as_json().asset.version
            )));
        }
        Ok(Reader {
            file,
            doc,
            bin: chunks.bin.unwrap_or(&[]),
            warnings: Vec::new(),
            textures: BTreeMap::new(),
            light_maps: BTreeMap::new(),
            looks: Looks::default(),
        })
    }

    fn err(&self, what: impl Into<String>) -> RenderError {
        RenderError::Glb {
            file: self.file.to_string(),
            what: what.into(),
        }
    }

    fn read(mut self) -> Result<GlbModel, RenderError> {
        // the georeference: origin and CRS of the local frame
        let extras: Option<serde_json::Value> = match &self.doc.as_json().asset.extras {
            Some(raw) => serde_json::from_str(raw.get()).ok(),
            None => None,
        };
        let extras = extras
            .filter(|e| e.get("skylit").is_some())
            .ok_or_else(|| {
                self.err("not written by skylit bake: asset.extras.skylit (origin, CRS) missing")
            })?;
        let extras: skylit_export::AssetExtras = serde_json::from_value(extras)
            .map_err(|e| self.err(format!("asset.extras.skylit: {e}")))?;
        let skylit = extras.skylit;
        if !skylit.origin.iter().all(|c| c.is_finite()) {
            return Err(self.err(format!(
                "asset.extras.skylit.origin {:?} is not finite",
                skylit.origin
            )));
        }
        let mut crs = Crs::parse(&skylit.crs);
        crs.epsg = crs.epsg.or(skylit.epsg);
        let frame = LocalFrame::new(crs, DVec3::from_array(skylit.origin));

        // the city objects, then every primitive's triangles
        let objects = self.objects();
        let mut scene = Scene {
            frame,
            inputs: Vec::new(),
            objects,
            surfaces: Vec::new(),
            polygons: Vec::new(),
            triangles: Vec::new(),
            uvs: Vec::new(),
            materials: Vec::new(),
            textures: Vec::new(),
            diagnostics: Diagnostics::default(),
        };
        let mut surfaces: BTreeMap<(u32, SurfaceType), u32> = BTreeMap::new();
        let doc = self.doc.clone();
        for mesh in doc.meshes() {
            for primitive in mesh.primitives() {
                let what = format!("mesh {} primitive {}", mesh.index(), primitive.index());
                self.primitive(&what, &primitive, &mut scene, &mut surfaces)?;
            }
        }
        if scene.triangles.is_empty() {
            return Err(self.err("no triangles"));
        }
        Ok(GlbModel {
            scene,
            looks: self.looks,
            info: skylit.info,
            warnings: self.warnings,
        })
    }

    /// Appends the triangles of one primitive to the scene and the looks.
    fn primitive(
        &mut self,
        what: &str,
        primitive: &gltf::Primitive<'_>,
        scene: &mut Scene,
        surfaces: &mut BTreeMap<(u32, SurfaceType), u32>,
    ) -> Result<(), RenderError> {
        if primitive.mode() != Mode::Triangles {
            return Err(self.err(format!(
                "{what}: mode {}, only triangles (4) are read",
                primitive.mode().as_gl_enum()
            )));
        }

        // vertex attributes, each checked before the reader decodes it
        const FLOAT_OR_NORMALISED: [DataType; 3] = [DataType::F32, DataType::U8, DataType::U16];
        let bin = self.bin;
        let reader = primitive.reader(|b| (b.index() == 0).then_some(bin));
        let position = primitive
            .get(&Semantic::Positions)
            .ok_or_else(|| self.err(format!("{what}: no POSITION attribute")))?;
        let n = self.checked(
            &position,
            &format!("{what} POSITION"),
            &[DataType::F32],
            &[Dimensions::Vec3],
            None,
        )?;
        let positions: Vec<[f32; 3]> = reader
            .read_positions()
            .map(Iterator::collect)
            .unwrap_or_default();
        if !positions.iter().flatten().all(|c| c.is_finite()) {
            return Err(self.err(format!("{what}: a position is not finite")));
        }
        let mut uv: [Option<Vec<[f32; 2]>>; 2] = [None, None];
        for (set, slot) in uv.iter_mut().enumerate() {
            if let Some(a) = primitive.get(&Semantic::TexCoords(set as u32)) {
                let name = format!("{what} TEXCOORD_{set}");
                self.checked_vertices(&a, &name, &FLOAT_OR_NORMALISED, &[Dimensions::Vec2], n)?;
                let values: Vec<[f32; 2]> = reader
                    .read_tex_coords(set as u32)
                    .map(|r| r.into_f32().collect())
                    .unwrap_or_default();
                self.finite(values.iter().flatten(), &name)?;
                *slot = Some(values);
            }
        }
        let colours: Option<Vec<f32>> = match primitive.get(&Semantic::Colors(0)) {
            None => None,
            Some(a) => {
                let name = format!("{what} COLOR_0");
                let dims = [Dimensions::Vec3, Dimensions::Vec4];
                self.checked_vertices(&a, &name, &FLOAT_OR_NORMALISED, &dims, n)?;
                let grey: Vec<f32> = reader
                    .read_colors(0)
                    .map(|r| r.into_rgb_f32().map(|c| c[0]).collect())
                    .unwrap_or_default();
                self.finite(grey.iter(), &name)?;
                Some(grey)
            }
        };
        let feature_ids = match primitive.get(&Semantic::Extras("FEATURE_ID_0".into())) {
            None => None,
            Some(a) => Some(self.feature_ids(&a, &format!("{what} _FEATURE_ID_0"), n)?),
        };
        let indices: Vec<u32> = match primitive.indices() {
            Some(a) => {
                let name = format!("{what} indices");
                let types = [DataType::U8, DataType::U16, DataType::U32];
                self.checked(&a, &name, &types, &[Dimensions::Scalar], Some(false))?;
                let indices: Vec<u32> = reader
                    .read_indices()
                    .map(|r| r.into_u32().collect())
                    .unwrap_or_default();
                if let Some(i) = indices.iter().find(|&&i| i as usize >= n) {
                    return Err(self.err(format!("{name}: index {i} with {n} vertices")));
                }
                indices
            }
            None => (0..n as u32).collect(),
        };
        if !indices.len().is_multiple_of(3) {
            return Err(self.err(format!(
                "{what}: {} indices, not whole triangles",
                indices.len()
            )));
        }

        // the material (colour, texture, light map) and the surface type
        let material = self.material(&primitive.material())?;
        let kind = surface_kind(primitive.extras());
        let uv_set = |s: &Self, set: u32, role: &str| -> Result<&Vec<[f32; 2]>, RenderError> {
            uv.get(set as usize)
                .and_then(Option::as_ref)
                .ok_or_else(|| {
                    s.err(format!(
                        "{what}: {role} reads TEXCOORD_{set}, which is missing"
                    ))
                })
        };
        let colour_uv = match material.colour {
            Some((t, set)) => Some((t, uv_set(self, set, "baseColorTexture")?)),
            None => None,
        };
        let light_uv = match material.light_map {
            Some((page, set)) => Some((page, uv_set(self, set, "occlusionTexture")?)),
            None => None,
        };

        // the triangles, back in the local frame
        let object_count = scene.objects.len() as u32;
        for corners in indices.chunks_exact(3) {
            let c = [
                corners[0] as usize,
                corners[1] as usize,
                corners[2] as usize,
            ];
            let p = c.map(|i| Vec3::from_array(skylit_export::gltf_to_enu(positions[i])));
            let object = feature_ids
                .as_ref()
                .map(|f| f[c[0]])
                .filter(|&id| id >= 0.0 && (id as u32) < object_count)
                .map_or(object_count - 1, |id| id as u32);
            let next = scene.surfaces.len() as u32;
            let surface = *surfaces.entry((object, kind)).or_insert(next);
            if surface == next {
                scene.surfaces.push(SceneSurface {
                    object,
                    id: None,
                    kind,
                    lod: Lod::new(2),
                });
            }
            let polygon = scene.polygons.len() as u32;
            let triangle = scene.triangles.len() as u32;
            let normal = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            scene.polygons.push(ScenePolygon {
                surface,
                id: None,
                normal: if normal == Vec3::ZERO {
                    Vec3::Z
                } else {
                    normal
                },
                material: None,
                texture: None,
                triangles: triangle..triangle + 1,
                source: None,
            });
            scene.triangles.push(Triangle { p, polygon });
            let texture = colour_uv.map(|(t, uv)| (t, c.map(|i| uv[i])));
            // the scene keeps texture coordinates as CityGML has them (v up)
            scene
                .uvs
                .push(texture.map_or([[0.0; 2]; 3], |(_, q)| q.map(|[s, t]| [s, 1.0 - t])));
            let light = match (light_uv, &colours) {
                (Some((page, uv)), _) => Light::Map {
                    page,
                    uv: c.map(|i| uv[i]),
                },
                (None, Some(col)) => Light::Vertex(c.map(|i| col[i])),
                (None, None) => Light::Open,
            };
            self.looks.triangles.push(TriangleLook {
                base: material.base,
                texture,
                light,
            });
        }
        Ok(())
    }

    /// Checks what the `gltf` reader takes on trust before it reads
    /// accessor `a`: not sparse, one of the component `types` and
    /// `dimensions`, integers normalised as `normalized` says (`None`:
    /// either), at least one element, a stride no smaller than an element,
    /// and every element inside its buffer view, which lies in the BIN
    /// chunk. Returns the element count.
    fn checked(
        &self,
        a: &gltf::Accessor<'_>,
        what: &str,
        types: &[DataType],
        dimensions: &[Dimensions],
        normalized: Option<bool>,
    ) -> Result<usize, RenderError> {
        let index = a.index();
        if a.sparse().is_some() {
            return Err(self.err(format!(
                "{what}: accessor {index} is sparse, which is not read"
            )));
        }
        let (t, d) = (a.data_type(), a.dimensions());
        if !types.contains(&t) || !dimensions.contains(&d) {
            return Err(self.err(format!(
                "{what}: accessor {index} is {d:?} of {t:?}, expected {dimensions:?} of {types:?}"
            )));
        }
        if let Some(wanted) = normalized.filter(|_| t != DataType::F32) {
            if a.normalized() != wanted {
                return Err(self.err(format!(
                    "{what}: accessor {index} has normalized {}, needs {wanted}",
                    a.normalized()
                )));
            }
        }
        let Some(view) = a.view() else {
            return Err(self.err(format!("{what}: accessor {index} has no buffer view")));
        };
        let bytes = self.view_bytes(&view).map_err(|e| self.err(e))?;
        let (count, element) = (a.count(), a.size());
        let stride = view.stride().unwrap_or(element);
        if count == 0 {
            return Err(self.err(format!("{what}: accessor {index} has no elements")));
        }
        if stride < element {
            return Err(self.err(format!(
                "{what}: accessor {index}: byteStride {stride} is smaller than an element ({element} bytes)"
            )));
        }
        let offset = a.offset();
        let end = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(element))
            .and_then(|x| x.checked_add(offset));
        match end {
            Some(end) if end <= bytes.len() => Ok(count),
            _ => Err(self.err(format!(
                "{what}: accessor {index}: {count} elements of {element} bytes (stride {stride}, offset {offset}) run past buffer view {} ({} bytes)",
                view.index(),
                bytes.len()
            ))),
        }
    }

    /// [`Reader::checked`] for a vertex attribute (integers normalised) that
    /// must have one element per position.
    fn checked_vertices(
        &self,
        a: &gltf::Accessor<'_>,
        what: &str,
        types: &[DataType],
        dimensions: &[Dimensions],
        vertices: usize,
    ) -> Result<(), RenderError> {
        let count = self.checked(a, what, types, dimensions, Some(true))?;
        if count != vertices {
            return Err(self.err(format!("{what}: {count} elements for {vertices} positions")));
        }
        Ok(())
    }

    /// Fails when a decoded value is not finite.
    fn finite<'v>(
        &self,
        values: impl IntoIterator<Item = &'v f32>,
        what: &str,
    ) -> Result<(), RenderError> {
        if values.into_iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(self.err(format!("{what}: a value is not finite")))
        }
    }

    /// The feature id of every vertex (EXT_mesh_features: unsigned integers
    /// or floats holding them, never normalised).
    fn feature_ids(
        &self,
        a: &gltf::Accessor<'_>,
        what: &str,
        vertices: usize,
    ) -> Result<Vec<f32>, RenderError> {
        let types = [DataType::U8, DataType::U16, DataType::U32, DataType::F32];
        let count = self.checked(a, what, &types, &[Dimensions::Scalar], Some(false))?;
        if count != vertices {
            return Err(self.err(format!("{what}: {count} elements for {vertices} positions")));
        }
        let bin = self.bin;
        let get = |b: gltf::Buffer<'_>| (b.index() == 0).then_some(bin);
        let ids: Option<Vec<f32>> =
            match a.data_type() {
                DataType::U8 => gltf::accessor::Iter::<u8>::new(a.clone(), get)
                    .map(|i| i.map(f32::from).collect()),
                DataType::U16 => gltf::accessor::Iter::<u16>::new(a.clone(), get)
                    .map(|i| i.map(f32::from).collect()),
                DataType::U32 => gltf::accessor::Iter::<u32>::new(a.clone(), get)
                    .map(|i| i.map(|v| v as f32).collect()),
                _ => gltf::accessor::Iter::<f32>::new(a.clone(), get).map(Iterator::collect),
            };
        let ids = ids.unwrap_or_default();
        self.finite(ids.iter(), what)?;
        Ok(ids)
    }

    /// The bytes of buffer view `view`; it must lie in the BIN chunk.
    fn view_bytes(&self, view: &gltf::buffer::View<'_>) -> Result<&'a [u8], String> {
        let index = view.index();
        let buffer = view.buffer();
        if buffer.index() != 0 || !matches!(buffer.source(), gltf::buffer::Source::Bin) {
            return Err(format!(
                "buffer view {index}: buffer {} is not the GLB's BIN chunk (external buffers are not read)",
                buffer.index()
            ));
        }
        let (start, length) = (view.offset(), view.length());
        match start.checked_add(length) {
            Some(end) if end <= self.bin.len() => Ok(&self.bin[start..end]),
            _ => Err(format!(
                "buffer view {index}: bytes {start}..{} run past the BIN chunk ({} bytes)",
                start.saturating_add(length),
                self.bin.len()
            )),
        }
    }

    /// The bytes of buffer view `index`, named by an extension (which the
    /// `gltf` validation does not check).
    fn view_by_index(&self, index: usize) -> Result<&'a [u8], String> {
        let view = self
            .doc
            .views()
            .nth(index)
            .ok_or_else(|| format!("buffer view {index} does not exist"))?;
        self.view_bytes(&view)
    }

    /// The city objects of the property table, and one more for triangles
    /// without a (valid) feature id.
    fn objects(&mut self) -> Vec<SceneObject> {
        let mut objects = match self.property_table() {
            Ok(rows) => rows,
            Err(what) => {
                self.warnings.push(format!(
                    "{}: city objects not read ({what}); triangles are drawn without them",
                    self.file
                ));
                Vec::new()
            }
        };
        objects.push(SceneObject {
            id: "(no feature id)".into(),
            kind: String::new(),
            parent: None,
            input: 0,
            occluder_only: false,
        });
        objects
    }

    /// The rows `gml_id`, `type` of the first EXT_structural_metadata
    /// property table; empty when there is none. The `gltf` crate keeps
    /// the extension as JSON; its typed form is the writer's.
    fn property_table(&self) -> Result<Vec<SceneObject>, String> {
        let Some(meta) = self.doc.extension_value("EXT_structural_metadata") else {
            return Ok(Vec::new());
        };
        let meta: StructuralMetadata = serde_json::from_value(meta.clone())
            .map_err(|e| format!("EXT_structural_metadata: {e}"))?;
        let Some(table) = meta.property_tables.first() else {
            return Ok(Vec::new());
        };
        let column = |name: &str| -> Result<Vec<String>, String> {
            let Some(p) = table.properties.get(name) else {
                return Ok(vec![String::new(); table.count as usize]);
            };
            let values = self.view_by_index(p.values as usize)?;
            let offsets_view = p
                .string_offsets
                .ok_or_else(|| format!("column {name}: no string offsets"))?;
            let offsets = self.view_by_index(offsets_view as usize)?;
            let wide = match p.string_offset_type.as_deref().unwrap_or("UINT32") {
                "UINT32" => 4,
                "UINT16" => 2,
                "UINT8" => 1,
                other => return Err(format!("column {name}: offset type {other}")),
            };
            let offset = |i: usize| -> Option<usize> {
                let b = offsets.get(i * wide..(i + 1) * wide)?;
                Some(match wide {
                    4 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize,
                    2 => u16::from_le_bytes([b[0], b[1]]) as usize,
                    _ => b[0] as usize,
                })
            };
            (0..table.count as usize)
                .map(|i| {
                    let (a, b) = offset(i)
                        .zip(offset(i + 1))
                        .ok_or_else(|| "offsets run short".to_string())?;
                    let bytes = values
                        .get(a..b)
                        .ok_or_else(|| "offsets past the values".to_string())?;
                    String::from_utf8(bytes.to_vec()).map_err(|_| "not UTF-8".to_string())
                })
                .collect::<Result<_, String>>()
                .map_err(|e| format!("column {name}: {e}"))
        };
        let ids = column("gml_id")?;
        let kinds = column("type")?;
        Ok(ids
            .into_iter()
            .zip(kinds)
            .map(|(id, kind)| SceneObject {
                id,
                kind,
                parent: None,
                input: 0,
                occluder_only: false,
            })
            .collect())
    }

    /// The renderer's view of a material (the default one: white, no
    /// textures).
    fn material(&mut self, m: &gltf::Material<'_>) -> Result<MaterialLook, RenderError> {
        let Some(index) = m.index() else {
            return Ok(MaterialLook {
                base: [1.0; 3],
                colour: None,
                light_map: None,
            });
        };
        let pbr = m.pbr_metallic_roughness();
        let factor = pbr.base_color_factor();
        let base =
            [factor[0], factor[1], factor[2]].map(|c| if c.is_finite() { c.max(0.0) } else { 1.0 });

        // the light map must be there: it is what the render shows
        let light_map = match m.occlusion_texture() {
            Some(o) => {
                let t = texture_use(&o.texture(), o.tex_coord());
                Some((self.light_map(t.image, index)?, t.tex_coord))
            }
            None => None,
        };
        // a facade texture that fails falls back to the factor, with a warning
        let colour = match pbr.base_color_texture() {
            Some(b) => {
                let t = texture_use(&b.texture(), b.tex_coord());
                self.colour_texture(&t, index).map(|i| (i, t.tex_coord))
            }
            None => None,
        };
        Ok(MaterialLook {
            base,
            colour,
            light_map,
        })
    }

    /// The bytes of image `index` (embedded in a buffer view). Read from the
    /// JSON: the crate's `Image::source` unwraps a missing MIME type.
    fn image_bytes(&self, index: usize) -> Result<&'a [u8], String> {
        let image = self
            .doc
            .as_json()
            .images
            .get(index)
            .ok_or_else(|| format!("image {index} does not exist"))?;
        match (&image.buffer_view, &image.uri) {
            (Some(v), _) => self.view_by_index(v.value()),
            (None, Some(uri)) => Err(format!(
                "image {index}: external image {uri:?} (only embedded images are read)"
            )),
            (None, None) => Err(format!("image {index}: neither bufferView nor uri")),
        }
    }

    /// Image `image` as a light map (decoded once).
    fn light_map(&mut self, image: usize, material: usize) -> Result<u32, RenderError> {
        if let Some(&i) = self.light_maps.get(&image) {
            return Ok(i);
        }
        let decoded = self
            .image_bytes(image)
            .and_then(|b| decode_image(b).map_err(|e| format!("image {image}: {e}")))
            .map_err(|e| self.err(format!("light map of material {material}: {e}")))?;
        let map = LightMap::from_red(&decoded)
            .ok_or_else(|| self.err(format!("light map image {image}: empty")))?;
        let i = self.looks.light_maps.len() as u32;
        self.looks.light_maps.push(map);
        self.light_maps.insert(image, i);
        Ok(i)
    }

    /// Image `t.image` as a colour texture (decoded once per wrap mode);
    /// `None`, with a warning, when it cannot be decoded.
    fn colour_texture(&mut self, t: &TextureUse, material: usize) -> Option<u32> {
        let key = (t.image, t.wrap as u8);
        if let Some(&i) = self.textures.get(&key) {
            return i;
        }
        let result = self
            .image_bytes(t.image)
            .and_then(|b| decode_image(b).map_err(|e| format!("image {}: {e}", t.image)));
        let index = match result {
            Ok(decoded) => {
                self.looks
                    .textures
                    .push(Texture::from_srgb(&decoded, t.wrap));
                Some(self.looks.textures.len() as u32 - 1)
            }
            Err(e) => {
                self.warnings.push(format!(
                    "{}: base colour texture of material {material}: {e}; drawn with its colour factor",
                    self.file
                ));
                None
            }
        };
        self.textures.insert(key, index);
        index
    }
}

/// A texture's image, wrap mode (skylit writes one mode for both
/// directions; wrapS decides) and coordinate set.
fn texture_use(texture: &gltf::Texture<'_>, tex_coord: u32) -> TextureUse {
    let wrap = match texture.sampler().wrap_s() {
        WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        WrappingMode::Repeat => Wrap::Repeat,
    };
    TextureUse {
        image: texture.source().index(),
        wrap,
        tex_coord,
    }
}

/// What the reading would silently get wrong (required extensions:
/// compression, texture transforms; sparse accessors; node transforms) and
/// what the `gltf` validation itself would trip over (a POSITION attribute
/// naming an accessor that does not exist): checked before validation.
fn unsupported(root: &gltf::json::Root) -> Result<(), String> {
    if !root.extensions_required.is_empty() {
        return Err(format!(
            "requires the extensions {}, which are not read",
            root.extensions_required.join(", ")
        ));
    }
    if let Some(i) = root.accessors.iter().position(|a| a.sparse.is_some()) {
        return Err(format!("accessor {i} is sparse, which is not read"));
    }
    for (mi, mesh) in root.meshes.iter().enumerate() {
        for (pi, p) in mesh.primitives.iter().enumerate() {
            let position = gltf::json::validation::Checked::Valid(Semantic::Positions);
            if let Some(a) = p.attributes.get(&position) {
                if a.value() >= root.accessors.len() {
                    return Err(format!(
                        "mesh {mi} primitive {pi}: POSITION names accessor {}, which does not exist",
                        a.value()
                    ));
                }
            }
        }
    }
    const IDENTITY: [f32; 16] = [
        1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ];
    for (i, node) in root.nodes.iter().enumerate() {
        let moved = node.matrix.is_some_and(|m| m != IDENTITY)
            || node.translation.is_some_and(|t| t != [0.0; 3])
            || node.rotation.is_some_and(|r| r.0 != [0.0, 0.0, 0.0, 1.0])
            || node.scale.is_some_and(|s| s != [1.0; 3]);
        if moved {
            return Err(format!(
                "node {i} has a transform; skylit writes meshes in the local frame and reads only those"
            ));
        }
    }
    Ok(())
}

/// The surface type skylit writes into a primitive's extras
/// (`{"skylit": {"surface": "RoofSurface"}}`); `Unclassified` otherwise.
fn surface_kind(extras: &gltf::json::Extras) -> SurfaceType {
    extras
        .as_ref()
        .and_then(|raw| serde_json::from_str::<PrimitiveExtras>(raw.get()).ok())
        .and_then(|e| SurfaceType::from_name(&e.skylit.surface))
        .unwrap_or(SurfaceType::Unclassified)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A GLB of `json` (with `{extras}` standing for skylit's asset extras)
    /// and `bin`.
    fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
        let extras = r#""extras":{"skylit":{"origin":[0,0,0],"crs":"","axes":""}}"#;
        let json = json.replace("{extras}", extras);
        skylit_export::glb_from_parts(json.as_bytes(), bin).unwrap()
    }

    fn err(bytes: &[u8]) -> String {
        read_glb_bytes(bytes, "x.glb").unwrap_err().to_string()
    }

    /// One triangle: positions interleaved with a pad (stride 16), u8
    /// indices, normalised u16 texture coordinates, float feature ids.
    fn interleaved() -> (String, Vec<u8>) {
        let mut bin = Vec::new();
        for p in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]] {
            for c in p {
                bin.extend(c.to_le_bytes());
            }
            bin.extend([0xAB; 4]);
        }
        for uv in [[0u16, 0], [65535, 0], [0, 32768]] {
            for c in uv {
                bin.extend(c.to_le_bytes());
            }
        }
        bin.extend([2u8, 1, 0, 0]);
        for _ in 0..3 {
            bin.extend(0.0f32.to_le_bytes());
        }
        let json = r#"{"asset":{"version":"2.0",{extras}},
            "meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1,"_FEATURE_ID_0":3},"indices":2,
                "extras":{"skylit":{"surface":"RoofSurface"}}}]}],
            "accessors":[
              {"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,-1],"max":[1,0,0]},
              {"bufferView":1,"componentType":5123,"normalized":true,"count":3,"type":"VEC2"},
              {"bufferView":2,"componentType":5121,"count":3,"type":"SCALAR"},
              {"bufferView":3,"componentType":5126,"count":3,"type":"SCALAR"}],
            "bufferViews":[{"buffer":0,"byteLength":48,"byteStride":16},{"buffer":0,"byteOffset":48,"byteLength":12},
              {"buffer":0,"byteOffset":60,"byteLength":3},{"buffer":0,"byteOffset":64,"byteLength":12}],
            "buffers":[{"byteLength":76}]}"#;
        (json.to_string(), bin)
    }

    #[test]
    fn strides_normalised_coordinates_and_the_surface_type_are_read() {
        let (json, bin) = interleaved();
        let m = read_glb_bytes(&glb(&json, &bin), "x.glb").unwrap();
        assert_eq!(m.scene.triangles.len(), 1);
        // indices 2, 1, 0; glTF (x, y, z) = (east, up, -north)
        let p = m.scene.triangles[0].p;
        assert_eq!(p, [Vec3::new(0.0, 1.0, 0.0), Vec3::X, Vec3::ZERO]);
        assert_eq!(m.scene.surfaces[0].kind, SurfaceType::Roof);
        // u16 65535 is 1, 32768 is 0.50001; no texture, so the scene keeps zeros
        assert_eq!(m.scene.uvs[0], [[0.0; 2]; 3]);
    }

    #[test]
    fn surface_kind_comes_from_the_primitive_extras() {
        let raw = |s: &str| Some(serde_json::value::RawValue::from_string(s.into()).unwrap());
        assert_eq!(
            surface_kind(&raw(r#"{"skylit":{"surface":"WallSurface"}}"#)),
            SurfaceType::Wall
        );
        assert_eq!(
            surface_kind(&raw(r#"{"other":1}"#)),
            SurfaceType::Unclassified
        );
        assert_eq!(surface_kind(&None), SurfaceType::Unclassified);
    }

    #[test]
    fn broken_glbs_are_errors_that_name_the_problem() {
        assert!(err(b"not a glb at all, just text").starts_with("x.glb: "));
        let e =
            err(&skylit_export::glb_from_parts(br#"{"asset":{"version":"2.0"}}"#, &[]).unwrap());
        assert!(e.contains("asset.extras.skylit"), "{e}");
        let e = err(&glb(r#"{"asset":{"version":"2.0",{extras}}}"#, &[]));
        assert!(e.contains("no triangles"), "{e}");
        // an accessor that runs past its view
        let json = r#"{"asset":{"version":"2.0",{extras}},"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
            "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[0,0,0]}],
            "bufferViews":[{"buffer":0,"byteLength":24}],"buffers":[{"byteLength":24}]}"#;
        let e = err(&glb(json, &[0; 24]));
        assert!(e.contains("accessor 0") && e.contains("run past"), "{e}");
        // what the typed reading would get wrong
        let moved = json.replace(
            r#""meshes""#,
            r#""nodes":[{"mesh":0,"translation":[1,0,0]}],"meshes""#,
        );
        assert!(err(&glb(&moved, &[0; 24])).contains("node 0 has a transform"));
        let sparse = json.replace(
            r#""type":"VEC3""#,
            r#""type":"VEC3","sparse":{"count":1,"indices":{"bufferView":0,"componentType":5121},"values":{"bufferView":0}}"#,
        );
        assert!(err(&glb(&sparse, &[0; 24])).contains("accessor 0 is sparse"));
        let draco = json.replace(
            r#""meshes""#,
            r#""extensionsRequired":["KHR_draco_mesh_compression"],"meshes""#,
        );
        assert!(err(&glb(&draco, &[0; 24])).contains("KHR_draco_mesh_compression"));
        // a mode other than triangles
        let lines = json.replace(r#""attributes""#, r#""mode":1,"attributes""#);
        let e = err(&glb(&lines, &[0; 24]));
        assert!(e.contains("mode 1"), "{e}");
    }

    /// What the `gltf` crate would panic on is an error here.
    #[test]
    fn what_the_gltf_reader_trusts_is_checked_first() {
        let (json, bin) = interleaved();
        let cases = [
            // POSITION naming no accessor (the crate's validation indexes it)
            (
                r#""POSITION":0,"TEXCOORD_0""#,
                r#""POSITION":9,"TEXCOORD_0""#,
                "accessor 9",
            ),
            // float indices (the crate's index reader: unreachable)
            (
                r#""componentType":5121,"count":3"#,
                r#""componentType":5126,"count":3"#,
                "indices",
            ),
            // signed texture coordinates (unreachable too)
            (
                r#""componentType":5123,"normalized":true"#,
                r#""componentType":5122,"normalized":true"#,
                "TEXCOORD_0",
            ),
            // a stride below the element size (a short slice)
            (r#""byteStride":16"#, r#""byteStride":8"#, "byteStride 8"),
            // no elements (count - 1 underflows)
            (
                r#""count":3,"type":"VEC2""#,
                r#""count":0,"type":"VEC2""#,
                "no elements",
            ),
            // a view past the BIN chunk
            (
                r#""byteOffset":64,"byteLength":12"#,
                r#""byteOffset":64,"byteLength":120"#,
                "run past the BIN chunk",
            ),
        ];
        for (from, to, expected) in cases {
            assert!(json.contains(from), "{from}");
            let e = err(&glb(&json.replace(from, to), &bin));
            assert!(e.contains(expected), "{to}: {e}");
        }
    }
}
