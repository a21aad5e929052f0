//! `skylit bake`: model files in, a GLB with the sky light baked in out,
//! plus the light-map pages as PNG beside it.
//!
//! Steps: load the scene, build the atlas, build the BVH of the occluders,
//! bake every texel (or every vertex), then assemble the export model — one
//! primitive per atlas page and material, light map as `occlusionTexture`,
//! feature ids per vertex — and write it atomically.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::Vec3;
use skylit_atlas::{Atlas, AtlasOptions};
use skylit_bake::ao::{AoEngine, AoSettings};
use skylit_bake::lightmap::{bake_lightmaps, LightMaps, OpenSky};
use skylit_export::{
    ExportModel, Feature, Generator, GreyImage, ImageDef, ImageMime, MaterialDef, PngDepth,
    Primitive,
};
use skylit_read::{ReadOptions, SurfaceType, TextureLocation, TextureStatus};
use skylit_scene::Scene;
use skylit_visibility::Bvh;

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
    /// Page sizes in texels.
    pub page_sizes: Vec<u32>,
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

    // read the inputs into one scene
    let t = Instant::now();
    progress.stage("reading", 0);
    let (scene, _reports) = skylit_scene::load(&options.inputs, &options.read)?;
    summary
        .seconds
        .insert("read".into(), t.elapsed().as_secs_f64());
    summary.objects = scene.objects.len();
    summary.triangles = scene.triangles.len();
    summary.baked_triangles = scene.triangles.iter().filter(|t| scene.is_baked(t)).count();
    summary
        .warnings
        .extend(crate::diagnostic_lines(&scene.diagnostics));
    if summary.baked_triangles == 0 {
        return Err(Error::NothingToBake {
            inputs: summary.inputs.join(", "),
        });
    }

    // choose outputs before the long work, so a bad path fails fast
    let output = output_path(options)?;
    let out_dir = output.parent().map(Path::to_path_buf).unwrap_or_default();
    let stem = output
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("skylit")
        .to_string();

    // the atlas
    let t = Instant::now();
    progress.stage("atlas", 0);
    let atlas = Atlas::build(&scene, &options.atlas)?;
    let stats = atlas.stats();
    summary
        .seconds
        .insert("atlas".into(), t.elapsed().as_secs_f64());
    summary.charts = atlas.charts.len();
    summary.pages = atlas.pages.len();
    summary.page_sizes = atlas.pages.iter().map(|p| p.size).collect();
    summary.utilisation = stats.utilisation;
    summary.texel_size_m = atlas.texel_size_m;
    summary
        .warnings
        .extend(atlas.warnings.iter().map(|w| w.to_string()));

    // the occluders
    let t = Instant::now();
    progress.stage("bvh", 0);
    let occluders: Vec<[Vec3; 3]> = scene.triangles.iter().map(|t| t.p).collect();
    let bvh = Bvh::build(&occluders);
    summary
        .seconds
        .insert("bvh".into(), t.elapsed().as_secs_f64());

    // bake every texel; the rays of a texel are split among its samples
    let samples = options.atlas.samples_per_texel.max(1);
    let per_sample = AoSettings {
        rays: options.ao.rays.div_ceil(samples).max(1),
        ..options.ao
    };
    let engine = AoEngine::new(bvh, per_sample)?;
    let t = Instant::now();
    progress.stage("baking texels", stats.covered_texels);
    let open_sky = match options.occlusion {
        Occlusion::Absolute => None,
        Occlusion::Relative => Some(OpenSky::new(options.ao.sky)?),
    };
    let maps = bake_lightmaps(&scene, &atlas, &engine, open_sky.as_ref(), &|done| {
        progress.set(done)
    });
    progress.done();
    let bake_s = t.elapsed().as_secs_f64();
    summary.seconds.insert("bake".into(), bake_s);
    summary.texels = maps.stats.texels;
    summary.samples = maps.stats.samples;
    summary.rays = maps.stats.rays;
    summary.rays_per_second = maps.stats.rays as f64 / bake_s.max(1e-9);

    // assemble and write
    let t = Instant::now();
    progress.stage("writing", 0);
    let model = export_model(&scene, &atlas, &maps, options, &stem, &mut summary)?;
    let written = skylit_export::write_glb(
        &out_dir,
        output
            .file_name()
            .and_then(|s| s.to_str())
            .unwrap_or("skylit.glb"),
        &model,
    )?;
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
fn semantic_colour(kind: SurfaceType) -> [f32; 4] {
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
    Texture(u32),
    Material(u32),
    Semantic(SurfaceType),
}

/// Builds the export model: one primitive per (page, look).
fn export_model(
    scene: &Scene,
    atlas: &Atlas,
    maps: &LightMaps,
    options: &BakeOptions,
    stem: &str,
    summary: &mut BakeSummary,
) -> Result<ExportModel, Error> {
    let relative = options.occlusion == Occlusion::Relative;

    // light-map pages as images
    let mut images = Vec::new();
    for (i, page) in maps.pages.iter().enumerate() {
        let depth = if options.png16 {
            PngDepth::Sixteen
        } else {
            PngDepth::Eight
        };
        let bytes = skylit_export::encode_grey_png(
            GreyImage {
                width: page.size,
                height: page.size,
                values: &page.values,
            },
            depth,
        )?;
        images.push(ImageDef {
            name: format!("lightmap_{i}"),
            mime: ImageMime::Png,
            bytes,
            uri_beside: Some(format!("{stem}_lightmap_{i}.png")),
        });
    }

    // facade textures that exist, copied into the GLB
    let mut texture_image: BTreeMap<u32, u32> = BTreeMap::new();
    for (ti, tex) in scene.textures.iter().enumerate() {
        if tex.status != TextureStatus::Found {
            continue;
        }
        let Some(location) = &tex.location else {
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

    // group baked triangles by page and look
    let mut groups: BTreeMap<(u32, Look), Primitive> = BTreeMap::new();
    for (ti, tri) in scene.triangles.iter().enumerate() {
        let Some((page, uv_light)) = atlas.triangle_uv(ti as u32) else {
            continue;
        };
        let polygon = &scene.polygons[tri.polygon as usize];
        let surface = &scene.surfaces[polygon.surface as usize];
        let look = match (
            polygon.texture.and_then(|t| texture_image.get(&t)),
            polygon.material,
        ) {
            (Some(_), _) => Look::Texture(polygon.texture.unwrap_or_default()),
            (None, Some(m)) => Look::Material(m),
            (None, None) => Look::Semantic(surface.kind),
        };
        let prim = groups.entry((page, look)).or_default();
        let base = prim.positions_local.len() as u32;
        let n = polygon.normal.to_array();
        for (k, (corner, light)) in tri.p.iter().zip(uv_light).enumerate() {
            prim.positions_local.push(corner.to_array());
            prim.normals_local.push(n);
            match look {
                Look::Texture(_) => {
                    let uv = scene.uvs[ti][k];
                    // CityGML and CityJSON put v = 0 at the image's bottom; glTF at the top.
                    prim.uv0
                        .get_or_insert_with(Vec::new)
                        .push([uv[0], 1.0 - uv[1]]);
                    prim.uv1.get_or_insert_with(Vec::new).push(light);
                }
                _ => prim.uv0.get_or_insert_with(Vec::new).push(light),
            }
            prim.feature_ids
                .get_or_insert_with(Vec::new)
                .push(surface.object);
        }
        prim.indices.extend([base, base + 1, base + 2]);
    }

    // one material per (page, look)
    let mut materials = Vec::new();
    let mut primitives = Vec::new();
    for ((page, look), mut prim) in groups {
        let light = Some(page);
        let material = match look {
            Look::Texture(t) => MaterialDef::textured(
                &format!("texture_{t}_page_{page}"),
                texture_image[&t],
                light,
            ),
            Look::Material(m) => {
                let mat = &scene.materials[m as usize];
                let [r, g, b] = mat.diffuse;
                MaterialDef::untextured(
                    &format!("material_{m}_page_{page}"),
                    [r, g, b, 1.0 - mat.transparency],
                    light,
                )
            }
            Look::Semantic(kind) => MaterialDef::untextured(
                &format!("{}_page_{page}", kind.name()),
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
    info.insert("rays_per_texel".into(), serde_json::json!(options.ao.rays));
    info.insert("texel_size_m".into(), serde_json::json!(atlas.texel_size_m));
    info.insert(
        "occlusion".into(),
        serde_json::json!(if relative { "relative" } else { "absolute" }),
    );
    Ok(ExportModel {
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
    })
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
    let sizes: Vec<String> = s.page_sizes.iter().map(|p| format!("{p}²")).collect();
    let _ = writeln!(
        out,
        "  atlas        {} charts on {} pages ({}), {:.1}% used, texel {:.3} m",
        s.charts,
        s.pages,
        sizes.join(", "),
        s.utilisation * 100.0,
        s.texel_size_m
    );
    let _ = writeln!(
        out,
        "  bake         {} texels, {} samples, {} rays ({} per texel, {} sky)",
        s.texels, s.samples, s.rays, s.rays_per_texel, s.sky
    );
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
