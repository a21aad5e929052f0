//! `skylit bake`: model files in, a GLB with the sky light baked in out,
//! plus the light-map pages as PNG beside it.
//!
//! Steps: load the scene, build the BVH of the occluders and the atlas,
//! bake every texel (all three through [`crate::pipeline`], which
//! `skylit render` shares) or every vertex, then assemble the export model — one
//! primitive per atlas page and material, light map as `occlusionTexture`,
//! feature ids per vertex — and write it atomically.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::Vec3;
use skylit_atlas::{Atlas, AtlasOptions};
use skylit_bake::ao::{AoEngine, AoSettings};
use skylit_bake::lightmap::{LightMaps, OpenSky};
use skylit_bake::vertices::{bake_vertices, VertexTriangle};
use skylit_export::{
    ExportModel, Feature, Generator, GreyImage, ImageDef, ImageMime, MaterialDef, PngDepth,
    Primitive, TextureRef,
};
use skylit_read::{ReadOptions, SurfaceType, TextureLocation, TextureStatus};
use skylit_scene::Scene;

use crate::progress::Progress;
use crate::Error;

/// What the light map holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Occlusion {
    /// A as DESIGN.md defines it (open ground 1, open wall 0.5).
    #[default]
    Absolute,
    /// A divided by the open value for the surface's normal (open wall 1),
    /// for viewers whose own lighting already darkens walls.
    Relative,
}

/// How the light reaches viewers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LookChoice {
    /// The light map as `occlusionTexture`: viewers apply it to ambient light.
    #[default]
    Occlusion,
    /// Also multiply the light into the base colour of untextured surfaces
    /// (a base-colour atlas per page), so that every viewer shows it, even
    /// one that ignores occlusion. Those materials then carry no occlusion
    /// texture, or viewers that use it would darken twice.
    Baked,
}

/// Where the light is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Per texel of light-map atlas pages.
    #[default]
    Texels,
    /// Per vertex, as vertex colour.
    Vertices,
}

/// Everything a bake needs, typed.
#[derive(Debug, Clone)]
pub struct BakeOptions {
    /// Model files that form one scene.
    pub inputs: Vec<PathBuf>,
    /// The GLB to write; `None`: the first input's name with `.glb`.
    pub output: Option<PathBuf>,
    /// What to read.
    pub read: ReadOptions,
    /// Atlas layout.
    pub atlas: AtlasOptions,
    /// Sky and sampling; `rays` counts rays per texel (split among its samples).
    pub ao: AoSettings,
    /// Texels or vertices.
    pub mode: Mode,
    /// Per-vertex mode: subdivide triangles down to this edge length (metres).
    pub max_edge_m: Option<f32>,
    /// Absolute or relative occlusion.
    pub occlusion: Occlusion,
    /// 16-bit PNG pages instead of 8-bit.
    pub png16: bool,
    /// Occlusion texture only, or light also baked into base colours.
    pub look: LookChoice,
    /// Which visibility backend answers the rays (`--visibility`).
    pub visibility: crate::visibility::VisibilityChoice,
}

/// What a bake did: the summary the binary prints.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct BakeSummary {
    /// Input files.
    pub inputs: Vec<String>,
    /// City objects.
    pub objects: usize,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Triangles that got light.
    pub baked_triangles: usize,
    /// Charts in the atlas.
    pub charts: usize,
    /// Atlas pages.
    pub pages: usize,
    /// Page sizes in texels, `[width, height]`.
    pub page_sizes: Vec<[u32; 2]>,
    /// Fraction of page area covered by chart texels.
    pub utilisation: f64,
    /// Texel size in metres.
    pub texel_size_m: f32,
    /// Texels baked.
    pub texels: u64,
    /// Sample points estimated.
    pub samples: u64,
    /// Rays traced.
    pub rays: u64,
    /// Rays per texel asked for.
    pub rays_per_texel: u32,
    /// Sky model.
    pub sky: String,
    /// Seconds: reading, atlas, BVH, bake, writing, all.
    pub seconds: BTreeMap<String, f64>,
    /// Rays per second of the bake step.
    pub rays_per_second: f64,
    /// The visibility backend that answered them (`bvh`, `parallel`, …).
    pub visibility: String,
    /// Files written.
    pub outputs: Vec<String>,
    /// Warnings and diagnostics, one line each (counts per kind).
    pub warnings: Vec<String>,
}

/// Runs a bake.
pub fn bake(options: &BakeOptions, progress: &dyn Progress) -> Result<BakeSummary, Error> {
    let total = Instant::now();
    let mut summary = BakeSummary {
        inputs: options
            .inputs
            .iter()
            .map(|p| p.display().to_string())
            .collect(),
        rays_per_texel: options.ao.rays,
        sky: format!("{:?}", options.ao.sky),
        ..BakeSummary::default()
    };

    // check the settings and the outputs before the long work, so they fail fast
    options.ao.check()?;
    let output = output_path(options)?;
    let mut outputs = output_set(&options.inputs, &output)?;
    let stem = output
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("skylit")
        .to_string();

    // read the inputs into one scene (fails when nothing gets light)
    let mut loaded = crate::pipeline::load(&options.inputs, &options.read, progress)?;
    let scene = &loaded.scene;
    summary.objects = scene.objects.len();
    summary.triangles = scene.triangles.len();
    summary.baked_triangles = loaded.baked_triangles;

    let open_sky = match options.occlusion {
        Occlusion::Absolute => None,
        Occlusion::Relative => Some(OpenSky::new(options.ao.sky)?),
    };

    let model = match options.mode {
        Mode::Texels => {
            // BVH, atlas and light maps: the pipeline `skylit render` shares
            let baked = crate::pipeline::bake_texels_with(
                &mut loaded,
                &options.atlas,
                options.ao,
                options.visibility,
                open_sky.as_ref(),
                progress,
            )?;
            summary.visibility = baked.backend.name().into();
            let (atlas, maps) = (&baked.atlas, &baked.maps);
            let stats = atlas.stats();
            summary.charts = atlas.charts.len();
            summary.pages = atlas.pages.len();
            summary.page_sizes = atlas.pages.iter().map(|p| [p.width, p.height]).collect();
            summary.utilisation = stats.utilisation;
            summary.texel_size_m = atlas.texel_size_m;
            summary.texels = maps.stats.texels;
            summary.samples = maps.stats.samples;
            summary.rays = maps.stats.rays;
            let bake_s = loaded.seconds.get("bake").copied().unwrap_or(0.0);
            summary.rays_per_second = maps.stats.rays as f64 / bake_s.max(1e-9);
            summary.warnings.append(&mut loaded.warnings);
            texel_model(&loaded.scene, atlas, maps, options, &stem, &mut summary)?
        }
        Mode::Vertices => {
            let bvh = crate::pipeline::occluders(&mut loaded, progress);
            let engine = AoEngine::new(bvh, options.ao)?;
            // the vertex bake subdivides as it goes: rays one point at a time
            summary.visibility = "bvh".into();
            if !matches!(
                options.visibility,
                crate::visibility::VisibilityChoice::Auto
                    | crate::visibility::VisibilityChoice::Bvh
            ) {
                summary.warnings.push(
                    "per-vertex mode: --visibility answered by bvh (per-direction backends bake texels only)"
                        .into(),
                );
            }
            let t = Instant::now();
            progress.stage("baking vertices", summary.baked_triangles as u64);
            let (triangles, stats) = bake_vertices(
                &loaded.scene,
                &engine,
                options.max_edge_m,
                open_sky.as_ref(),
                &|done| progress.set(done),
            );
            progress.done();
            let bake_s = t.elapsed().as_secs_f64();
            loaded.seconds.insert("bake".into(), bake_s);
            summary.samples = stats.samples;
            summary.rays = stats.rays;
            summary.rays_per_second = stats.rays as f64 / bake_s.max(1e-9);
            summary.warnings.append(&mut loaded.warnings);
            summary.warnings.push(format!(
                "per-vertex mode: {} source triangles became {}",
                stats.source_triangles, stats.triangles
            ));
            vertex_model(&loaded.scene, &triangles, options, &stem, &mut summary)?
        }
    };
    summary.seconds.append(&mut loaded.seconds);

    // assemble and write
    let t = Instant::now();
    progress.stage("writing", 0);
    skylit_export::add_glb(&mut outputs, &output, &model)?;
    let written = outputs.commit()?;
    summary
        .outputs
        .extend(written.files.iter().map(|p| p.display().to_string()));
    summary
        .seconds
        .insert("write".into(), t.elapsed().as_secs_f64());
    summary
        .seconds
        .insert("total".into(), total.elapsed().as_secs_f64());
    Ok(summary)
}

/// The output set of a bake or render: `output` checked (a UTF-8 file name
/// with the extension of what is written, not a folder, not an input) and
/// the inputs protected.
pub(crate) fn checked_outputs(
    inputs: &[PathBuf],
    output: &Path,
    extensions: &'static [&'static str],
    writes: &'static str,
) -> Result<skylit_export::OutputSet, Error> {
    let mut outputs = skylit_export::OutputSet::new();
    outputs.protect(inputs)?;
    outputs.check(output)?;
    if output.file_name().and_then(|n| n.to_str()).is_none() {
        return Err(Error::OutputName {
            path: output.to_path_buf(),
        });
    }
    skylit_export::check_extension(output, extensions, writes)?;
    Ok(outputs)
}

fn output_set(inputs: &[PathBuf], output: &Path) -> Result<skylit_export::OutputSet, Error> {
    checked_outputs(inputs, output, &["glb"], "a binary glTF (GLB)")
}

/// The output GLB: `-o`, or the first input with its extensions replaced.
fn output_path(options: &BakeOptions) -> Result<PathBuf, Error> {
    if let Some(o) = &options.output {
        return Ok(o.clone());
    }
    let first = options.inputs.first().ok_or(Error::NoInputs)?;
    let name = first
        .file_name()
        .and_then(|s| s.to_str())
        .unwrap_or("model");
    // strip every model extension: city.gml.gz, x.city.json, x.city.jsonl
    let mut stem = name.to_string();
    for ext in [".gz", ".zip", ".gml", ".xml", ".jsonl", ".json", ".city"] {
        if let Some(s) = stem.strip_suffix(ext) {
            stem = s.to_string();
        }
    }
    Ok(first.with_file_name(format!("{stem}.glb")))
}

/// Neutral linear base colours per semantic type, for untextured surfaces.
pub fn semantic_colour(kind: SurfaceType) -> [f32; 4] {
    let srgb = |r: f32, g: f32, b: f32| {
        let lin = |c: f32| ((c + 0.055) / 1.055).powf(2.4);
        [lin(r), lin(g), lin(b), 1.0]
    };
    match kind {
        SurfaceType::Roof => srgb(0.72, 0.45, 0.38),
        SurfaceType::Wall | SurfaceType::Unclassified => srgb(0.90, 0.88, 0.84),
        SurfaceType::OuterCeiling | SurfaceType::OuterFloor => srgb(0.80, 0.78, 0.74),
        SurfaceType::Door => srgb(0.45, 0.32, 0.22),
        SurfaceType::Window => srgb(0.55, 0.65, 0.75),
        SurfaceType::Terrain => srgb(0.62, 0.66, 0.52),
        SurfaceType::Traffic => srgb(0.55, 0.55, 0.55),
        SurfaceType::Water => srgb(0.45, 0.60, 0.75),
        SurfaceType::Vegetation => srgb(0.42, 0.58, 0.34),
        SurfaceType::Ground | SurfaceType::Closure | SurfaceType::Interior => srgb(0.6, 0.6, 0.6),
    }
}

/// How a triangle looks: its facade texture, its material, or its semantic colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Look {
    /// Untextured surfaces of one page with the light in a base-colour atlas.
    BakedPage,
    Texture(u32),
    Material(u32),
    Semantic(SurfaceType),
}

/// The export model of a texel bake: one primitive per (page, look).
fn texel_model(
    scene: &Scene,
    atlas: &Atlas,
    maps: &LightMaps,
    options: &BakeOptions,
    stem: &str,
    summary: &mut BakeSummary,
) -> Result<ExportModel, Error> {
    // light-map pages as images, then the facade textures
    let mut images = Vec::new();
    let depth = if options.png16 {
        PngDepth::Sixteen
    } else {
        PngDepth::Eight
    };
    for (i, page) in maps.pages.iter().enumerate() {
        let image = GreyImage {
            width: page.width,
            height: page.height,
            values: &page.values,
        };
        images.push(ImageDef {
            name: format!("lightmap_{i}"),
            mime: ImageMime::Png,
            bytes: skylit_export::encode_grey_png(image, depth)?,
            uri_beside: Some(format!("{stem}_lightmap_{i}.png")),
        });
    }
    let texture_image = facade_images(scene, &mut images, summary);
    let colour_pages = match options.look {
        LookChoice::Occlusion => Vec::new(),
        LookChoice::Baked => colour_atlas(scene, atlas, maps, &texture_image, stem, &mut images)?,
    };

    // group baked triangles by page and look
    let mut groups: BTreeMap<(u32, Look), Primitive> = BTreeMap::new();
    for (ti, tri) in scene.triangles.iter().enumerate() {
        let Some((page, uv_light)) = atlas.triangle_uv(ti as u32) else {
            continue;
        };
        let look = match look_of(scene, tri.polygon, &texture_image) {
            Look::Texture(t) => Look::Texture(t),
            _ if options.look == LookChoice::Baked => Look::BakedPage,
            other => other,
        };
        let prim = groups.entry((page, look)).or_default();
        let corners = std::array::from_fn(|k| Corner {
            p: tri.p[k],
            uv_texture: scene.uvs[ti][k],
            uv_light: Some(uv_light[k]),
            ao: None,
        });
        push_triangle(scene, prim, tri.polygon, look, &corners);
    }
    let groups = groups
        .into_iter()
        .map(|((page, look), prim)| (look, Some(page), prim));
    let looks = Looks {
        texture_image: &texture_image,
        colour_pages: &colour_pages,
    };
    Ok(finish_model(
        scene, options, stem, groups, images, &looks, summary,
    ))
}

/// Base-colour atlas pages for `--look baked`: per covered texel of an
/// untextured chart, its base colour times the light; dilated like the
/// light maps; sRGB-encoded as glTF wants base colours. Returns the image
/// index of each page.
fn colour_atlas(
    scene: &Scene,
    atlas: &Atlas,
    maps: &LightMaps,
    texture_image: &BTreeMap<u32, u32>,
    stem: &str,
    images: &mut Vec<ImageDef>,
) -> Result<Vec<u32>, Error> {
    let mut indices = Vec::new();
    for (pi, page) in maps.pages.iter().enumerate() {
        let n = page.values.len();
        let mut channels = [vec![0.0f32; n], vec![0.0f32; n], vec![0.0f32; n]];
        for chart in atlas.charts_on_page(pi as u32) {
            let c = &atlas.charts[chart as usize];
            let Some(&first) = c.triangles.first() else {
                continue;
            };
            let polygon = scene.triangles[first as usize].polygon;
            let colour = match look_of(scene, polygon, texture_image) {
                Look::Texture(_) | Look::BakedPage => continue,
                Look::Material(m) => scene.materials[m as usize].diffuse,
                Look::Semantic(kind) => {
                    let [r, g, b, _] = semantic_colour(kind);
                    [r, g, b]
                }
            };
            atlas.for_each_covered_texel(scene, chart, |t| {
                let i = (t.y * page.width + t.x) as usize;
                for (ch, col) in channels.iter_mut().zip(colour) {
                    ch[i] = col * page.values[i];
                }
            });
        }
        for ch in &mut channels {
            atlas.dilate_page(scene, pi as u32, ch);
        }
        let rgb: Vec<[f32; 3]> = (0..n)
            .map(|i| [channels[0][i], channels[1][i], channels[2][i]])
            .collect();
        indices.push(images.len() as u32);
        images.push(ImageDef {
            name: format!("basecolor_{pi}"),
            mime: ImageMime::Png,
            bytes: skylit_export::encode_srgb_png(page.width, page.height, &rgb)?,
            uri_beside: Some(format!("{stem}_basecolor_{pi}.png")),
        });
    }
    Ok(indices)
}

/// The export model of a vertex bake: one primitive per look, AO as vertex colour.
fn vertex_model(
    scene: &Scene,
    triangles: &[VertexTriangle],
    options: &BakeOptions,
    stem: &str,
    summary: &mut BakeSummary,
) -> Result<ExportModel, Error> {
    let mut images = Vec::new();
    let texture_image = facade_images(scene, &mut images, summary);
    let mut groups: BTreeMap<Look, Primitive> = BTreeMap::new();
    for vt in triangles {
        let tri = &scene.triangles[vt.source as usize];
        let look = look_of(scene, tri.polygon, &texture_image);
        let prim = groups.entry(look).or_default();
        // texture coordinates of subdivided corners by barycentric interpolation
        let uv_src = scene.uvs[vt.source as usize];
        let corners = std::array::from_fn(|k| {
            let w = barycentric(&tri.p, vt.p[k]);
            let uv =
                [0, 1].map(|c| w[0] * uv_src[0][c] + w[1] * uv_src[1][c] + w[2] * uv_src[2][c]);
            Corner {
                p: vt.p[k],
                uv_texture: uv,
                uv_light: None,
                ao: Some(vt.ao[k]),
            }
        });
        push_triangle(scene, prim, tri.polygon, look, &corners);
    }
    let groups = groups.into_iter().map(|(look, prim)| (look, None, prim));
    let looks = Looks {
        texture_image: &texture_image,
        colour_pages: &[],
    };
    Ok(finish_model(
        scene, options, stem, groups, images, &looks, summary,
    ))
}

/// One triangle corner on its way into a primitive.
struct Corner {
    p: Vec3,
    uv_texture: [f32; 2],
    uv_light: Option<[f32; 2]>,
    ao: Option<f32>,
}

/// Appends one triangle to `prim`: texture coordinates on TEXCOORD_0 for
/// textured looks (light map then on TEXCOORD_1), else the light map on
/// TEXCOORD_0; AO as vertex colour in the vertex mode.
fn push_triangle(
    scene: &Scene,
    prim: &mut Primitive,
    polygon: u32,
    look: Look,
    corners: &[Corner; 3],
) {
    let polygon = &scene.polygons[polygon as usize];
    let object = scene.surfaces[polygon.surface as usize].object;
    let base = prim.positions_local.len() as u32;
    for c in corners {
        prim.positions_local.push(c.p.to_array());
        prim.normals_local.push(polygon.normal.to_array());
        if let Look::Texture(_) = look {
            // CityGML and CityJSON put v = 0 at the image's bottom; glTF at the top.
            prim.uv0
                .get_or_insert_with(Vec::new)
                .push([c.uv_texture[0], 1.0 - c.uv_texture[1]]);
            if let Some(l) = c.uv_light {
                prim.uv1.get_or_insert_with(Vec::new).push(l);
            }
        } else if let Some(l) = c.uv_light {
            prim.uv0.get_or_insert_with(Vec::new).push(l);
        }
        if let Some(a) = c.ao {
            prim.colors
                .get_or_insert_with(Vec::new)
                .push([a, a, a, 1.0]);
        }
        prim.feature_ids.get_or_insert_with(Vec::new).push(object);
    }
    prim.indices.extend([base, base + 1, base + 2]);
}

/// Barycentric weights of `q` (on the triangle's plane) in triangle `p`.
fn barycentric(p: &[Vec3; 3], q: Vec3) -> [f32; 3] {
    let (e0, e1, e2) = (p[1] - p[0], p[2] - p[0], q - p[0]);
    let (d00, d01, d11) = (e0.dot(e0), e0.dot(e1), e1.dot(e1));
    let (d20, d21) = (e2.dot(e0), e2.dot(e1));
    let den = d00 * d11 - d01 * d01;
    if den.abs() < f32::MIN_POSITIVE {
        return [1.0, 0.0, 0.0];
    }
    let v = (d11 * d20 - d01 * d21) / den;
    let w = (d00 * d21 - d01 * d20) / den;
    [1.0 - v - w, v, w]
}

/// How a polygon looks: its facade texture when the image could be
/// loaded, else its material, else its semantic colour.
fn look_of(scene: &Scene, polygon: u32, texture_image: &BTreeMap<u32, u32>) -> Look {
    let polygon = &scene.polygons[polygon as usize];
    match (
        polygon.texture.filter(|t| texture_image.contains_key(t)),
        polygon.material,
    ) {
        (Some(t), _) => Look::Texture(t),
        (None, Some(m)) => Look::Material(m),
        (None, None) => Look::Semantic(scene.surfaces[polygon.surface as usize].kind),
    }
}

/// Copies the facade textures that exist into `images`; returns scene
/// texture index → image index.
fn facade_images(
    scene: &Scene,
    images: &mut Vec<ImageDef>,
    summary: &mut BakeSummary,
) -> BTreeMap<u32, u32> {
    let mut texture_image = BTreeMap::new();
    for (ti, tex) in scene.textures.iter().enumerate() {
        let Some(location) = tex
            .location
            .as_ref()
            .filter(|_| tex.status == TextureStatus::Found)
        else {
            continue;
        };
        match load_texture(location) {
            Some((bytes, mime)) => {
                texture_image.insert(ti as u32, images.len() as u32);
                images.push(ImageDef {
                    name: tex.uri.clone(),
                    mime,
                    bytes,
                    uri_beside: None,
                });
            }
            None => summary.warnings.push(format!(
                "texture {}: not a PNG or JPEG image, drawn without it",
                tex.uri
            )),
        }
    }
    texture_image
}

/// The images that looks refer to.
struct Looks<'a> {
    /// Scene texture index → image index of the facade textures.
    texture_image: &'a BTreeMap<u32, u32>,
    /// Per atlas page, the image index of its base-colour atlas (`--look baked`).
    colour_pages: &'a [u32],
}

/// Materials for the groups, features and the georeference: the model.
fn finish_model(
    scene: &Scene,
    options: &BakeOptions,
    stem: &str,
    groups: impl Iterator<Item = (Look, Option<u32>, Primitive)>,
    images: Vec<ImageDef>,
    looks: &Looks<'_>,
    summary: &BakeSummary,
) -> ExportModel {
    let mut materials = Vec::new();
    let mut primitives = Vec::new();
    for (look, light, mut prim) in groups {
        let page = light.map_or(String::new(), |p| format!("_page_{p}"));
        let material = match look {
            // light in the base colour: no occlusion, or viewers darken twice
            Look::BakedPage => {
                let image = looks.colour_pages[light.unwrap_or_default() as usize];
                let mut m = MaterialDef::untextured(&format!("baked{page}"), [1.0; 4], None);
                m.base_color_texture = Some(TextureRef::color(image, 0));
                m
            }
            Look::Texture(t) => {
                let image = looks.texture_image[&t];
                MaterialDef::textured(&format!("texture_{t}{page}"), image, light)
            }
            Look::Material(m) => {
                let mat = &scene.materials[m as usize];
                let [r, g, b] = mat.diffuse;
                let colour = [r, g, b, 1.0 - mat.transparency];
                MaterialDef::untextured(&format!("material_{m}{page}"), colour, light)
            }
            Look::Semantic(kind) => MaterialDef::untextured(
                &format!("{}{page}", kind.name()),
                semantic_colour(kind),
                light,
            ),
        };
        prim.material = materials.len() as u32;
        materials.push(material);
        primitives.push(prim);
    }
    let features = scene
        .objects
        .iter()
        .map(|o| Feature {
            id: o.id.clone(),
            kind: o.kind.clone(),
        })
        .collect();
    let mut info = BTreeMap::new();
    info.insert("sky".into(), serde_json::json!(summary.sky));
    info.insert(
        "look".into(),
        serde_json::json!(match options.look {
            LookChoice::Occlusion => "occlusion",
            LookChoice::Baked => "baked",
        }),
    );
    info.insert("rays".into(), serde_json::json!(options.ao.rays));
    info.insert(
        "mode".into(),
        serde_json::json!(match options.mode {
            Mode::Texels => "texels",
            Mode::Vertices => "vertices",
        }),
    );
    if options.mode == Mode::Texels {
        info.insert(
            "texel_size_m".into(),
            serde_json::json!(summary.texel_size_m),
        );
    }
    info.insert(
        "occlusion".into(),
        serde_json::json!(match options.occlusion {
            Occlusion::Absolute => "absolute",
            Occlusion::Relative => "relative",
        }),
    );
    ExportModel {
        name: stem.to_string(),
        origin: scene.frame.origin.to_array(),
        crs_name: scene.frame.crs.name.clone(),
        epsg: scene.frame.crs.epsg,
        primitives,
        materials,
        images,
        features,
        generator: Generator {
            name: "skylit".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        },
        info,
    }
}

/// Reads an accepted texture image (from disk or the input's zip archive).
fn load_texture(location: &TextureLocation) -> Option<(Vec<u8>, ImageMime)> {
    let bytes = skylit_read::input::read_texture_bytes(location).ok()?;
    [ImageMime::Png, ImageMime::Jpeg]
        .into_iter()
        .find(|m| m.matches(&bytes))
        .map(|m| (bytes, m))
}

/// The summary as text for the terminal.
pub fn render_summary(s: &BakeSummary) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let secs = |k: &str| s.seconds.get(k).copied().unwrap_or(0.0);
    let _ = writeln!(out, "skylit bake");
    let _ = writeln!(out, "  input        {}", s.inputs.join(", "));
    let _ = writeln!(
        out,
        "  scene        {} objects, {} triangles ({} baked)",
        s.objects, s.triangles, s.baked_triangles
    );
    if s.pages > 0 {
        let sizes: Vec<String> = s
            .page_sizes
            .iter()
            .map(|&[w, h]| {
                if w == h {
                    format!("{w}²")
                } else {
                    format!("{w}×{h}")
                }
            })
            .collect();
        let _ = writeln!(
            out,
            "  atlas        {} charts on {} pages ({}), {:.1}% used, texel {:.3} m",
            s.charts,
            s.pages,
            sizes.join(", "),
            s.utilisation * 100.0,
            s.texel_size_m
        );
    }
    let _ = writeln!(
        out,
        "  bake         {} texels, {} samples, {} rays ({} per texel or vertex, {} sky)",
        s.texels, s.samples, s.rays, s.rays_per_texel, s.sky
    );
    let _ = writeln!(out, "  visibility   {}", s.visibility);
    let _ = writeln!(
        out,
        "  time         {:.2} s total: read {:.2}, atlas {:.2}, bvh {:.2}, bake {:.2} ({:.1} M rays/s), write {:.2}",
        secs("total"),
        secs("read"),
        secs("atlas"),
        secs("bvh"),
        secs("bake"),
        s.rays_per_second / 1e6,
        secs("write")
    );
    for o in &s.outputs {
        let _ = writeln!(out, "  wrote        {o}");
    }
    for w in &s.warnings {
        let _ = writeln!(out, "  note         {w}");
    }
    out
}
