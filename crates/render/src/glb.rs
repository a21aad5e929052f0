//! Reads a GLB that `skylit bake` wrote back into a [`Scene`] and its
//! [`Looks`], so that it renders with the light maps in the file (no new
//! bake).
//!
//! Covers glTF 2.0 GLB as skylit writes it (`crates/export`): one BIN
//! chunk holding every buffer view, embedded PNG / JPEG images, TRIANGLES
//! primitives with indices (or none), POSITION, TEXCOORD_0/1, COLOR_0 and
//! `_FEATURE_ID_0` (EXT_mesh_features) in any component type the
//! specification allows, `byteStride`, `normalized`; materials with a base
//! colour factor, `baseColorTexture` and `occlusionTexture` on either
//! texture coordinate set; samplers' wrap modes; the city objects of the
//! EXT_structural_metadata property table (`gml_id`, `type`); the origin
//! and CRS in `asset.extras.skylit`. Left out, as skylit never writes them,
//! and an error when found: node transforms (every mesh is taken as placed
//! in the local frame), sparse accessors, required extensions (Draco,
//! meshopt), external buffers, primitive modes other than triangles.
//! External images leave their surfaces to the colour factor (colour
//! textures, with a warning) or fail (light maps). Node hierarchies and
//! optional extensions such as KHR_texture_transform are ignored.
//!
//! glTF axes `(x, y, z) = (east, up, -north)` go back to the local frame
//! (east, north, up) through [`skylit_export::gltf_to_enu`]. Each triangle
//! becomes one scene polygon; its surface type comes from the material
//! name skylit gives semantic materials (`RoofSurface_page_0`), else
//! `Unclassified`.

use std::collections::BTreeMap;
use std::path::Path;

use glam::{DVec3, Vec3};
use skylit_export::gltf_json::{self as gj, Root};
use skylit_read::{Crs, Diagnostics, Lod, SurfaceType};
use skylit_scene::{LocalFrame, Scene, SceneObject, ScenePolygon, SceneSurface, Triangle};

use crate::image::{decode_image, LightMap, Texture, Wrap};
use crate::looks::{Light, Looks, TriangleLook};
use crate::RenderError;

/// `accessor.componentType` BYTE.
const BYTE: u32 = 5120;
/// `accessor.componentType` SHORT.
const SHORT: u32 = 5122;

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
    root: Root,
    bin: &'a [u8],
    warnings: Vec<String>,
    /// (image, wrap) → index into `looks.textures`, or `None` when it failed.
    textures: BTreeMap<(u32, WrapKey), Option<u32>>,
    /// image → index into `looks.light_maps`.
    light_maps: BTreeMap<u32, u32>,
    looks: Looks,
}

/// A wrap mode as a map key.
type WrapKey = u8;

/// A texture use resolved: the image, its wrap mode and coordinate set.
struct TextureUse {
    image: u32,
    wrap: Wrap,
    tex_coord: u32,
}

/// A material as the renderer needs it.
struct MaterialLook {
    base: [f32; 3],
    kind: SurfaceType,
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
        let raw: serde_json::Value = serde_json::from_slice(chunks.json)
            .map_err(|e| bad(format!("glTF JSON does not parse: {e}")))?;
        unsupported(&raw).map_err(bad)?;
        let root: Root = serde_json::from_value(raw)
            .map_err(|e| bad(format!("glTF JSON does not fit glTF 2.0: {e}")))?;
        if !root.asset.version.starts_with("2.") {
            return Err(bad(format!(
                "glTF version {:?}, only 2.x is read",
                root.asset.version
            )));
        }
        Ok(Reader {
            file,
            root,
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
        let extras = self
            .root
            .asset
            .extras
            .clone()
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
        let meshes = std::mem::take(&mut self.root.meshes);
        for (mi, mesh) in meshes.iter().enumerate() {
            for (pi, primitive) in mesh.primitives.iter().enumerate() {
                self.primitive(mi, pi, primitive, &mut scene, &mut surfaces)?;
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
        mi: usize,
        pi: usize,
        primitive: &gj::MeshPrimitive,
        scene: &mut Scene,
        surfaces: &mut BTreeMap<(u32, SurfaceType), u32>,
    ) -> Result<(), RenderError> {
        let what = format!("mesh {mi} primitive {pi}");
        if let Some(mode) = primitive.mode.filter(|&m| m != gj::TRIANGLES) {
            return Err(self.err(format!("{what}: mode {mode}, only triangles (4) are read")));
        }
        let attribute = |name: &str| primitive.attributes.get(name).copied();

        // vertex attributes
        let position = attribute("POSITION")
            .ok_or_else(|| self.err(format!("{what}: no POSITION attribute")))?;
        let positions = self.floats(position, &["VEC3"], &format!("{what} POSITION"))?;
        let n = positions.len();
        let optional =
            |s: &Self, name: &str, types: &[&str]| -> Result<Option<Vec<[f32; 4]>>, RenderError> {
                match attribute(name) {
                    None => Ok(None),
                    Some(a) => {
                        let v = s.floats(a, types, &format!("{what} {name}"))?;
                        if v.len() != n {
                            return Err(s.err(format!(
                                "{what}: {name} has {} elements for {n} positions",
                                v.len()
                            )));
                        }
                        Ok(Some(v))
                    }
                }
            };
        let uv = [
            optional(self, "TEXCOORD_0", &["VEC2"])?,
            optional(self, "TEXCOORD_1", &["VEC2"])?,
        ];
        let colours = optional(self, "COLOR_0", &["VEC3", "VEC4"])?;
        let feature_ids = optional(self, "_FEATURE_ID_0", &["SCALAR"])?;
        let indices = match primitive.indices {
            Some(a) => self.indices(a, n, &format!("{what} indices"))?,
            None => (0..n as u32).collect(),
        };
        if indices.len() % 3 != 0 {
            return Err(self.err(format!(
                "{what}: {} indices, not whole triangles",
                indices.len()
            )));
        }

        // the material: colour, texture, light map, surface type
        let material = self.material(primitive.material, &what)?;
        let uv_set = |s: &Self, set: u32, role: &str| -> Result<&Vec<[f32; 4]>, RenderError> {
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
            let p = c.map(|i| {
                let [x, y, z, _] = positions[i];
                Vec3::from_array(skylit_export::gltf_to_enu([x, y, z]))
            });
            if !p.iter().all(|q| q.is_finite()) {
                return Err(self.err(format!("{what}: a position is not finite")));
            }
            let object = feature_ids
                .as_ref()
                .map(|f| f[c[0]][0])
                .filter(|&id| id >= 0.0 && (id as u32) < object_count)
                .map_or(object_count - 1, |id| id as u32);
            let next = scene.surfaces.len() as u32;
            let surface = *surfaces.entry((object, material.kind)).or_insert(next);
            if surface == next {
                scene.surfaces.push(SceneSurface {
                    object,
                    id: None,
                    kind: material.kind,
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
            });
            scene.triangles.push(Triangle { p, polygon });
            let texture = colour_uv.map(|(t, uv)| (t, c.map(|i| [uv[i][0], uv[i][1]])));
            // the scene keeps texture coordinates as CityGML has them (v up)
            scene
                .uvs
                .push(texture.map_or([[0.0; 2]; 3], |(_, q)| q.map(|[s, t]| [s, 1.0 - t])));
            let light = match (light_uv, &colours) {
                (Some((page, uv)), _) => Light::Map {
                    page,
                    uv: c.map(|i| [uv[i][0], uv[i][1]]),
                },
                (None, Some(col)) => Light::Vertex(c.map(|i| col[i][0])),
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
    /// property table; empty when there is none.
    fn property_table(&self) -> Result<Vec<SceneObject>, String> {
        let Some(meta) = &self.root.extensions.ext_structural_metadata else {
            return Ok(Vec::new());
        };
        let Some(table) = meta.property_tables.first() else {
            return Ok(Vec::new());
        };
        let column = |name: &str| -> Result<Vec<String>, String> {
            let Some(p) = table.properties.get(name) else {
                return Ok(vec![String::new(); table.count as usize]);
            };
            let values = self.view(p.values).map_err(|e| e.to_string())?.0;
            let offsets_view = p
                .string_offsets
                .ok_or_else(|| format!("column {name}: no string offsets"))?;
            let offsets = self.view(offsets_view).map_err(|e| e.to_string())?.0;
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

    /// The renderer's view of material `index` (none: white, no textures).
    fn material(&mut self, index: Option<u32>, what: &str) -> Result<MaterialLook, RenderError> {
        let Some(index) = index else {
            return Ok(MaterialLook {
                base: [1.0; 3],
                kind: SurfaceType::Unclassified,
                colour: None,
                light_map: None,
            });
        };
        let m = self
            .root
            .materials
            .get(index as usize)
            .cloned()
            .ok_or_else(|| self.err(format!("{what}: material {index} does not exist")))?;
        let pbr = m.pbr_metallic_roughness.clone().unwrap_or_default();
        let factor = pbr.base_color_factor.unwrap_or([1.0; 4]);
        let base =
            [factor[0], factor[1], factor[2]].map(|c| if c.is_finite() { c.max(0.0) } else { 1.0 });
        let kind = surface_kind(m.name.as_deref().unwrap_or(""));

        // the light map must be there: it is what the render shows
        let light_map = match &m.occlusion_texture {
            Some(o) => {
                let t = self.texture_use(
                    o.index,
                    o.tex_coord,
                    &format!("material {index} occlusionTexture"),
                )?;
                Some((self.light_map(t.image, index)?, t.tex_coord))
            }
            None => None,
        };
        // a facade texture that fails falls back to the factor, with a warning
        let colour = match &pbr.base_color_texture {
            Some(b) => {
                let t = self.texture_use(
                    b.index,
                    b.tex_coord,
                    &format!("material {index} baseColorTexture"),
                )?;
                self.colour_texture(&t, index).map(|i| (i, t.tex_coord))
            }
            None => None,
        };
        Ok(MaterialLook {
            base,
            kind,
            colour,
            light_map,
        })
    }

    /// Texture `index` → its image, wrap mode and coordinate set.
    fn texture_use(
        &self,
        index: u32,
        tex_coord: u32,
        what: &str,
    ) -> Result<TextureUse, RenderError> {
        let texture = self
            .root
            .textures
            .get(index as usize)
            .ok_or_else(|| self.err(format!("{what}: texture {index} does not exist")))?;
        let image = texture
            .source
            .ok_or_else(|| self.err(format!("{what}: texture {index} has no image")))?;
        let wrap = match texture.sampler {
            None => Wrap::Repeat,
            Some(s) => {
                let sampler = self
                    .root
                    .samplers
                    .get(s as usize)
                    .ok_or_else(|| self.err(format!("{what}: sampler {s} does not exist")))?;
                // skylit writes one mode for both directions; wrapS decides
                match sampler.wrap_s.unwrap_or(gj::REPEAT) {
                    gj::CLAMP_TO_EDGE => Wrap::ClampToEdge,
                    gj::MIRRORED_REPEAT => Wrap::MirroredRepeat,
                    _ => Wrap::Repeat,
                }
            }
        };
        Ok(TextureUse {
            image,
            wrap,
            tex_coord,
        })
    }

    /// The bytes of image `index` (embedded in a buffer view).
    fn image_bytes(&self, index: u32) -> Result<&'a [u8], String> {
        let image = self
            .root
            .images
            .get(index as usize)
            .ok_or_else(|| format!("image {index} does not exist"))?;
        match (image.buffer_view, &image.uri) {
            (Some(v), _) => self.view(v).map(|(b, _)| b).map_err(|e| e.to_string()),
            (None, Some(uri)) => Err(format!(
                "image {index}: external image {uri:?} (only embedded images are read)"
            )),
            (None, None) => Err(format!("image {index}: neither bufferView nor uri")),
        }
    }

    /// Image `image` as a light map (decoded once).
    fn light_map(&mut self, image: u32, material: u32) -> Result<u32, RenderError> {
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
    fn colour_texture(&mut self, t: &TextureUse, material: u32) -> Option<u32> {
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

    /// The bytes of buffer view `index` and its stride; it must lie in the
    /// BIN chunk.
    fn view(&self, index: u32) -> Result<(&'a [u8], Option<u32>), RenderError> {
        let view = self
            .root
            .buffer_views
            .get(index as usize)
            .ok_or_else(|| self.err(format!("buffer view {index} does not exist")))?;
        let buffer = self.root.buffers.get(view.buffer as usize);
        if view.buffer != 0 || buffer.is_none_or(|b| b.uri.is_some()) {
            return Err(self.err(format!(
                "buffer view {index}: buffer {} is not the GLB's BIN chunk (external buffers are not read)",
                view.buffer
            )));
        }
        let start = view.byte_offset.unwrap_or(0);
        let end = start.checked_add(view.byte_length);
        let bin = self.bin;
        match end {
            Some(end) if end <= bin.len() as u64 => {
                Ok((&bin[start as usize..end as usize], view.byte_stride))
            }
            _ => Err(self.err(format!(
                "buffer view {index}: bytes {start}..{} run past the BIN chunk ({} bytes)",
                start.saturating_add(view.byte_length),
                bin.len()
            ))),
        }
    }

    /// Accessor `index` as up to 4 floats per element (integers normalised
    /// when the accessor says so); its type must be one of `types`.
    fn floats(&self, index: u32, types: &[&str], what: &str) -> Result<Vec<[f32; 4]>, RenderError> {
        let a = self.accessor(index, what)?;
        if !types.contains(&a.type_.as_str()) {
            return Err(self.err(format!(
                "{what}: accessor {index} is {}, expected {}",
                a.type_,
                types.join(" or ")
            )));
        }
        let components = components(&a.type_);
        let size = component_size(a.component_type).ok_or_else(|| {
            self.err(format!(
                "{what}: accessor {index}: component type {}",
                a.component_type
            ))
        })?;
        let normalized = a.normalized.unwrap_or(false);
        let elements = self.elements(index, &a, components * size, what)?;
        let mut out = Vec::with_capacity(elements.len());
        for e in elements {
            let mut v = [0.0f32; 4];
            for (k, slot) in v.iter_mut().enumerate().take(components) {
                let b = &e[k * size..(k + 1) * size];
                *slot = component(a.component_type, b, normalized);
            }
            if !v.iter().all(|c| c.is_finite()) {
                return Err(self.err(format!(
                    "{what}: accessor {index} holds a value that is not finite"
                )));
            }
            out.push(v);
        }
        Ok(out)
    }

    /// Accessor `index` as triangle corner indices, each below `vertices`.
    fn indices(&self, index: u32, vertices: usize, what: &str) -> Result<Vec<u32>, RenderError> {
        let a = self.accessor(index, what)?;
        let size = match (a.type_.as_str(), a.component_type) {
            ("SCALAR", gj::UNSIGNED_BYTE) => 1,
            ("SCALAR", gj::UNSIGNED_SHORT) => 2,
            ("SCALAR", gj::UNSIGNED_INT) => 4,
            (t, c) => {
                return Err(self.err(format!(
                    "{what}: accessor {index} is {t} of component type {c}, indices must be unsigned integer scalars"
                )))
            }
        };
        let elements = self.elements(index, &a, size, what)?;
        let mut out = Vec::with_capacity(elements.len());
        for e in elements {
            let i = match size {
                1 => u32::from(e[0]),
                2 => u32::from(u16::from_le_bytes([e[0], e[1]])),
                _ => u32::from_le_bytes([e[0], e[1], e[2], e[3]]),
            };
            if i as usize >= vertices {
                return Err(self.err(format!("{what}: index {i} with {vertices} vertices")));
            }
            out.push(i);
        }
        Ok(out)
    }

    fn accessor(&self, index: u32, what: &str) -> Result<gj::Accessor, RenderError> {
        self.root
            .accessors
            .get(index as usize)
            .cloned()
            .ok_or_else(|| self.err(format!("{what}: accessor {index} does not exist")))
    }

    /// The `count` elements of accessor `a` (`element` bytes each), with
    /// the view's stride; every byte checked to lie in the view.
    fn elements(
        &self,
        index: u32,
        a: &gj::Accessor,
        element: usize,
        what: &str,
    ) -> Result<Vec<&'a [u8]>, RenderError> {
        let count = usize::try_from(a.count).unwrap_or(usize::MAX);
        let Some(view_index) = a.buffer_view else {
            // no buffer view: all zeros (glTF 2.0, 3.6.2.1)
            return Ok(vec![&ZEROS[..element.min(ZEROS.len())]; count.min(1 << 26)]);
        };
        let (bytes, stride) = self.view(view_index)?;
        let stride = stride.map_or(element, |s| s as usize);
        if stride < element {
            return Err(self.err(format!(
                "{what}: accessor {index}: byteStride {stride} is smaller than an element ({element} bytes)"
            )));
        }
        let offset = usize::try_from(a.byte_offset.unwrap_or(0)).unwrap_or(usize::MAX);
        let needed = count
            .checked_sub(1)
            .map(|c| {
                c.checked_mul(stride)
                    .and_then(|x| x.checked_add(element))
                    .and_then(|x| x.checked_add(offset))
            })
            .unwrap_or(Some(0));
        match needed {
            Some(n) if n <= bytes.len() => {}
            _ => {
                return Err(self.err(format!(
                    "{what}: accessor {index}: {count} elements of {element} bytes (stride {stride}, offset {offset}) run past buffer view {view_index} ({} bytes)",
                    bytes.len()
                )))
            }
        }
        Ok((0..count)
            .map(|i| &bytes[offset + i * stride..offset + i * stride + element])
            .collect())
    }
}

/// What the typed reading would silently get wrong: required extensions
/// (compression, texture transforms), sparse accessors, node transforms.
fn unsupported(raw: &serde_json::Value) -> Result<(), String> {
    if let Some(required) = raw["extensionsRequired"]
        .as_array()
        .filter(|r| !r.is_empty())
    {
        let names: Vec<&str> = required.iter().filter_map(|v| v.as_str()).collect();
        return Err(format!(
            "requires the extensions {}, which are not read",
            names.join(", ")
        ));
    }
    let list = |key: &str| raw[key].as_array().cloned().unwrap_or_default();
    if let Some(i) = list("accessors")
        .iter()
        .position(|a| a.get("sparse").is_some())
    {
        return Err(format!("accessor {i} is sparse, which is not read"));
    }
    for (i, node) in list("nodes").iter().enumerate() {
        let identity = match node.get("matrix").and_then(|m| m.as_array()) {
            None => true,
            Some(m) => m
                .iter()
                .enumerate()
                .all(|(k, v)| v.as_f64() == Some(if k % 5 == 0 { 1.0 } else { 0.0 })),
        };
        let moved = ["translation", "rotation", "scale"]
            .iter()
            .any(|k| node.get(*k).is_some());
        if !identity || moved {
            return Err(format!(
                "node {i} has a transform; skylit writes meshes in the local frame and reads only those"
            ));
        }
    }
    Ok(())
}

/// Enough zero bytes for any element of an accessor without a buffer view.
const ZEROS: [u8; 64] = [0; 64];

fn components(type_: &str) -> usize {
    match type_ {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        _ => 4,
    }
}

fn component_size(component_type: u32) -> Option<usize> {
    match component_type {
        BYTE | gj::UNSIGNED_BYTE => Some(1),
        SHORT | gj::UNSIGNED_SHORT => Some(2),
        gj::UNSIGNED_INT | gj::FLOAT => Some(4),
        _ => None,
    }
}

/// One component as f32; normalised integers as glTF 2.0 (3.11) defines.
fn component(component_type: u32, b: &[u8], normalized: bool) -> f32 {
    let (value, max) = match component_type {
        gj::FLOAT => return f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        BYTE => (f32::from(b[0] as i8), 127.0),
        gj::UNSIGNED_BYTE => (f32::from(b[0]), 255.0),
        SHORT => (f32::from(i16::from_le_bytes([b[0], b[1]])), 32767.0),
        gj::UNSIGNED_SHORT => (f32::from(u16::from_le_bytes([b[0], b[1]])), 65535.0),
        _ => (
            u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
            4_294_967_295.0,
        ),
    };
    if normalized {
        (value / max).max(-1.0)
    } else {
        value
    }
}

/// The surface type in a material name as skylit writes it
/// (`RoofSurface_page_0`, `WallSurface`); `Unclassified` otherwise.
fn surface_kind(material_name: &str) -> SurfaceType {
    const KINDS: [SurfaceType; 14] = [
        SurfaceType::Roof,
        SurfaceType::Wall,
        SurfaceType::Ground,
        SurfaceType::Closure,
        SurfaceType::OuterCeiling,
        SurfaceType::OuterFloor,
        SurfaceType::Door,
        SurfaceType::Window,
        SurfaceType::Interior,
        SurfaceType::Terrain,
        SurfaceType::Traffic,
        SurfaceType::Water,
        SurfaceType::Vegetation,
        SurfaceType::Unclassified,
    ];
    let stem = material_name.split("_page_").next().unwrap_or("");
    KINDS
        .into_iter()
        .find(|k| k.name() == stem)
        .unwrap_or(SurfaceType::Unclassified)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalised_components_follow_the_spec() {
        assert_eq!(component(gj::UNSIGNED_BYTE, &[255], true), 1.0);
        assert_eq!(component(BYTE, &[0x80], true), -1.0);
        assert_eq!(component(gj::UNSIGNED_SHORT, &[0xFF, 0xFF], true), 1.0);
        assert_eq!(component(gj::UNSIGNED_SHORT, &[7, 0], false), 7.0);
        assert_eq!(component(gj::FLOAT, &1.5f32.to_le_bytes(), false), 1.5);
    }

    #[test]
    fn surface_kind_comes_from_skylit_material_names() {
        assert_eq!(surface_kind("RoofSurface_page_3"), SurfaceType::Roof);
        assert_eq!(surface_kind("WallSurface"), SurfaceType::Wall);
        assert_eq!(surface_kind("material_2_page_0"), SurfaceType::Unclassified);
    }

    #[test]
    fn broken_glbs_are_errors_that_name_the_problem() {
        let err = |bytes: &[u8]| read_glb_bytes(bytes, "x.glb").unwrap_err().to_string();
        assert!(err(b"not a glb at all, just text").starts_with("x.glb: "));
        let glb =
            |json: &str, bin: &[u8]| skylit_export::glb_from_parts(json.as_bytes(), bin).unwrap();
        let e = err(&glb(r#"{"asset":{"version":"2.0"}}"#, &[]));
        assert!(e.contains("asset.extras.skylit"), "{e}");
        let extras = r#""extras":{"skylit":{"origin":[0,0,0],"crs":"","axes":""}}"#;
        let e = err(&glb(
            &format!(r#"{{"asset":{{"version":"2.0",{extras}}}}}"#),
            &[],
        ));
        assert!(e.contains("no triangles"), "{e}");
        // an accessor that runs past its view
        let json = format!(
            r#"{{"asset":{{"version":"2.0",{extras}}},"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}}],
            "bufferViews":[{{"buffer":0,"byteLength":24}}],"buffers":[{{"byteLength":24}}]}}"#
        );
        let e = err(&glb(&json, &[0; 24]));
        assert!(e.contains("accessor 0") && e.contains("run past"), "{e}");
        // what the typed reading would get wrong
        let moved = json.replace(
            r#""meshes""#,
            r#""nodes":[{"mesh":0,"translation":[1,0,0]}],"meshes""#,
        );
        assert!(err(&glb(&moved, &[0; 24])).contains("node 0 has a transform"));
        let sparse = json.replace(r#""type":"VEC3""#, r#""type":"VEC3","sparse":{}"#);
        assert!(err(&glb(&sparse, &[0; 24])).contains("accessor 0 is sparse"));
        let draco = json.replace(
            r#""meshes""#,
            r#""extensionsRequired":["KHR_draco_mesh_compression"],"meshes""#,
        );
        assert!(err(&glb(&draco, &[0; 24])).contains("KHR_draco_mesh_compression"));
        // a mode other than triangles
        let json = json.replace(r#""attributes""#, r#""mode":1,"attributes""#);
        let e = err(&glb(&json, &[0; 24]));
        assert!(e.contains("mode 1"), "{e}");
    }
}
