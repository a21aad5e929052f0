//! `skylit bake`: model files in, a GLB with the sky light baked in out,
//! plus the light-map pages as PNG beside it.
//!
//! Steps: load the scene, build the BVH of the occluders and the atlas,
//! bake every texel (all three through [`crate::pipeline`], which
//! `skylit render` shares) or every vertex, then assemble the export model
//! (`model`: one primitive per atlas page and material, light map as
//! `occlusionTexture`, feature ids per vertex) and write it atomically.
//!
//! - [`bake_scene`]: a loaded scene → an [`ExportModel`] and its summary,
//!   in memory; `skylit tiles` bakes every tile through it.
//! - [`bake_in_memory`]: the inputs → the same (`skylit view` shows it).
//! - [`bake`]: [`bake_in_memory`], then the files.

mod formats;
mod model;
mod summary;

pub use formats::{bake_to, Formats};
pub use model::semantic_colour;
pub use summary::{render_summary, sampling_name, BakeSummary, FacadeSummary};

use std::path::{Path, PathBuf};
use std::time::Instant;

use skylit_atlas::AtlasOptions;
use skylit_bake::ao::{AoEngine, AoSettings};
use skylit_bake::lightmap::OpenSky;
use skylit_bake::vertices::bake_vertices;
use skylit_export::ExportModel;
use skylit_read::ReadOptions;

use crate::pipeline::Loaded;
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

impl Occlusion {
    /// The name written into outputs (`absolute`, `relative`).
    pub fn name(self) -> &'static str {
        match self {
            Occlusion::Absolute => "absolute",
            Occlusion::Relative => "relative",
        }
    }
}

/// How the light reaches viewers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LookChoice {
    /// The light map as `occlusionTexture`: viewers apply it to ambient light.
    #[default]
    Occlusion,
    /// Also multiply the light into the base colour of untextured surfaces
    /// (a base-colour atlas per page) and into the facade atlas pages of
    /// textured ones (facade colour × light per facade texel, every polygon
    /// with texels of its own, repeating textures unrolled), so that every
    /// viewer shows it, even one that ignores occlusion. Those materials
    /// then carry no occlusion texture, or viewers that use it would darken
    /// twice. Textures kept whole (`--no-facade-atlas`) keep the light map.
    Baked,
}

impl LookChoice {
    /// The name written into outputs (`occlusion`, `baked`).
    pub fn name(self) -> &'static str {
        match self {
            LookChoice::Occlusion => "occlusion",
            LookChoice::Baked => "baked",
        }
    }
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

impl Mode {
    /// The name written into outputs (`texels`, `vertices`).
    pub fn name(self) -> &'static str {
        match self {
            Mode::Texels => "texels",
            Mode::Vertices => "vertices",
        }
    }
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
    /// Sun hours and irradiation maps per texel (`--sun-hours`,
    /// `--weather`; texel mode only), written beside the GLB as 16-bit
    /// PNGs.
    pub sun: crate::sun::SunOptions,
    /// Facade textures re-packed onto shared atlas pages; `None` keeps
    /// every source image as its own material (`--no-facade-atlas`).
    pub facade: Option<skylit_facade::FacadeOptions>,
}

impl Default for BakeOptions {
    /// What `skylit bake` does with no options: the automatic texel size,
    /// [`Sampling::TEXEL_DEFAULT`](skylit_sky::Sampling::TEXEL_DEFAULT)
    /// under the uniform sky, the automatic visibility backend; no inputs
    /// yet, and the output named after the first input.
    fn default() -> Self {
        BakeOptions {
            inputs: Vec::new(),
            output: None,
            read: ReadOptions::default(),
            atlas: AtlasOptions::default(),
            ao: AoSettings {
                sampling: skylit_sky::Sampling::TEXEL_DEFAULT,
                ..AoSettings::default()
            },
            mode: Mode::default(),
            max_edge_m: None,
            occlusion: Occlusion::default(),
            png16: false,
            look: LookChoice::default(),
            visibility: crate::visibility::VisibilityChoice::default(),
            sun: crate::sun::SunOptions::default(),
            facade: Some(skylit_facade::FacadeOptions::default()),
        }
    }
}

/// A bake held in memory: the model ready to encode, and what was done.
#[derive(Debug, Clone)]
pub struct BakeOutput {
    /// The GLB's content: primitives in the scene's local frame, materials,
    /// light-map and facade images, the city objects that were baked.
    pub model: ExportModel,
    /// What the bake did; `outputs` stays empty until something is written.
    pub summary: BakeSummary,
    /// Files beside the GLB that it does not reference (name, bytes): the
    /// sun-hours and irradiation maps.
    pub beside: Vec<(String, Vec<u8>)>,
}

/// Bakes `options.inputs` in memory: [`crate::pipeline::load`], then
/// [`bake_scene`]. Image names for files beside the GLB follow the output
/// name, as [`bake`] writes them.
pub fn bake_in_memory(options: &BakeOptions, progress: &dyn Progress) -> Result<BakeOutput, Error> {
    let total = Instant::now();
    options.ao.check()?;
    let output = output_path(options)?;
    let loaded = crate::pipeline::load(&options.inputs, &options.read, progress)?;
    crate::progress::check(progress)?;
    let stem = file_stem(&output);
    let mut out = bake_scene(loaded, options, Some(&stem), progress)?;
    out.summary.warnings.extend(ignored_options(options));
    out.summary.inputs = options
        .inputs
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    out.summary
        .seconds
        .insert("total".into(), total.elapsed().as_secs_f64());
    Ok(out)
}

/// Bakes a loaded scene into an export model: texels (BVH, atlas, light
/// maps through [`crate::pipeline::bake_texels_with`]) or vertices, then
/// the model's primitives, materials, images and features. Occluder-only
/// objects (a tile's halo) block light but are neither baked nor part of
/// the model. `beside` is the stem of image files written next to the GLB
/// (`<stem>_lightmap_0.png`); `None` embeds every image only.
pub fn bake_scene(
    loaded: Loaded,
    options: &BakeOptions,
    beside: Option<&str>,
    progress: &dyn Progress,
) -> Result<BakeOutput, Error> {
    bake_scene_keeping(loaded, options, beside, progress).map(|(out, _)| out)
}

/// A texel bake's scene, atlas and light maps, kept after the export
/// model was made (for writing the light back into the city model).
pub(crate) struct KeptTexels {
    pub scene: skylit_scene::Scene,
    pub bake: crate::pipeline::TexelBake,
}

/// [`bake_scene`], keeping the scene, atlas and light maps of a texel bake.
pub(crate) fn bake_scene_keeping(
    mut loaded: Loaded,
    options: &BakeOptions,
    beside: Option<&str>,
    progress: &dyn Progress,
) -> Result<(BakeOutput, Option<KeptTexels>), Error> {
    let mut kept = None;
    let mut summary = BakeSummary {
        rays_per_texel: options.ao.sampling.rays(),
        sampling: summary::sampling_name(options.ao.sampling),
        sky: options.ao.sky.name().into(),
        ..BakeSummary::default()
    };
    let mut beside_files = Vec::new();
    let scene = &loaded.scene;
    summary.objects = scene.objects.iter().filter(|o| !o.occluder_only).count();
    summary.occluder_objects = scene.objects.len() - summary.objects;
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
            summary.visibility_reason = baked.reason.into();
            let (atlas, maps) = (&baked.atlas, &baked.maps);
            let stats = atlas.stats();
            summary.charts = atlas.charts.len();
            summary.pages = atlas.pages.len();
            summary.page_sizes = atlas.pages.iter().map(|p| [p.width, p.height]).collect();
            summary.utilisation = stats.utilisation;
            summary.texel_size_m = atlas.texel_size_m;
            summary.texel_note = crate::pipeline::texel_note(&options.atlas, atlas);
            summary.texels = maps.stats.texels;
            summary.samples = maps.stats.samples;
            summary.rays = maps.stats.rays;
            let bake_s = loaded.seconds.get("bake").copied().unwrap_or(0.0);
            summary.rays_per_second = maps.stats.rays as f64 / bake_s.max(1e-9);
            summary.warnings.append(&mut loaded.warnings);
            // sun hours and irradiation per texel, the same atlas
            if let Some(job) = crate::sun::SunJob::new(&loaded.scene, &options.sun)? {
                let t = Instant::now();
                progress.stage("baking sun", 0);
                let occluders = baked.bvh.triangles();
                let samples = summary.samples as usize;
                let backend = crate::sun::sun_backend(options.visibility, &baked.bvh, samples);
                let mut maps =
                    crate::sun::bake_sun_maps(&loaded.scene, atlas, &*backend, occluders, &job)?;
                progress.done();
                let l = job.placement.location;
                summary.sun = Some(format!(
                    "at {:.5}, {:.5} ({}); {} texel centres × {} directions ({}), visibility {}{}{}{}",
                    l.lat_deg(),
                    l.lon_deg(),
                    job.placement.source,
                    maps.samples,
                    maps.directions,
                    if job.sun_bin_deg > 0.0 {
                        format!("sun in cells of {}°", job.sun_bin_deg)
                    } else {
                        "every sun position".into()
                    },
                    backend.name(),
                    maps.visibility.as_ref().map_or(String::new(), |v| format!(
                        "; visibility kept for relighting: {} patches + {} sun cells a texel",
                        v.patches.patches().len(),
                        v.cells.len()
                    )),
                    job.sun_hours.as_ref().map_or(String::new(), |d| format!(
                        "; sun hours: {} steps, {} with the sun up ({:.2} h), maps of {} h per level",
                        d.steps,
                        d.len(),
                        d.hours_up,
                        crate::sun::SUN_HOURS_SCALE
                    )),
                    job.weather_line().map_or(String::new(), |w| format!(
                        "; {w}; global irradiation maps of {} kWh/m² per level",
                        crate::sun::IRRADIATION_SCALE
                    )),
                ));
                if let Some(stem) = beside {
                    beside_files = maps.pngs(stem)?;
                    if let Some(mut vis) = maps.visibility.take() {
                        vis.fingerprint = format!(
                            "skylit {} bake {:016x}",
                            env!("CARGO_PKG_VERSION"),
                            crate::tiles::fnv1a(
                                format!(
                                    "{:?}|{}",
                                    options.inputs,
                                    crate::tiles::bake_fingerprint(options)
                                )
                                .as_bytes()
                            )
                        );
                        beside_files.push((crate::relight::file_name(stem), vis.to_bytes()));
                    }
                }
                loaded
                    .seconds
                    .insert("sun".into(), t.elapsed().as_secs_f64());
            }
            let model =
                model::texel_model(&loaded.scene, atlas, maps, options, beside, &mut summary)?;
            kept = Some(baked);
            model
        }
        Mode::Vertices => {
            let bvh = crate::pipeline::occluders(&mut loaded, progress);
            let engine = AoEngine::new(bvh, options.ao)?;
            // the vertex bake subdivides as it goes: rays one point at a time
            summary.visibility = "bvh".into();
            summary.visibility_reason = "per-vertex mode traces ray by ray".into();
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
            if options.sun.any() {
                summary.warnings.push(
                    "--sun-hours and --weather bake light maps only (--mode texels); ignored"
                        .into(),
                );
            }
            model::vertex_model(&loaded.scene, &triangles, options, &mut summary)?
        }
    };
    summary.seconds.append(&mut loaded.seconds);
    let kept = kept.map(|bake| KeptTexels {
        scene: loaded.scene,
        bake,
    });
    Ok((
        BakeOutput {
            model,
            summary,
            beside: beside_files,
        },
        kept,
    ))
}

/// Notes on options that do not apply to the bake's mode and are ignored
/// (one line each, naming the flag), so that a user is not left thinking
/// they took effect.
pub fn ignored_options(options: &BakeOptions) -> Vec<String> {
    let mut notes = Vec::new();
    let mut ignored = |flag: &str, applies: &str| {
        notes.push(format!("{flag} applies to {applies} only; ignored"));
    };
    match options.mode {
        Mode::Texels => {
            if options.max_edge_m.is_some() {
                ignored("--max-edge", "--mode vertices");
            }
        }
        Mode::Vertices => {
            if options.atlas.texel_size_m.is_some() {
                ignored("--texel-size", "light maps (--mode texels)");
            }
            if options.look == LookChoice::Baked {
                ignored("--look baked", "light maps (--mode texels)");
            }
            if options.png16 {
                ignored("--png16", "light maps (--mode texels)");
            }
        }
    }
    notes
}

/// Runs a bake and writes the GLB and the images beside it.
pub fn bake(options: &BakeOptions, progress: &dyn Progress) -> Result<BakeSummary, Error> {
    let total = Instant::now();
    // check the settings and the outputs before the long work, so they fail fast
    options.ao.check()?;
    let output = output_path(options)?;
    let mut outputs = checked_outputs(&options.inputs, &output, &["glb"], "a binary glTF (GLB)")?;
    let BakeOutput {
        model,
        summary,
        beside,
    } = bake_in_memory(options, progress)?;
    crate::progress::check(progress)?;

    // write: the images beside, then the GLB, all appearing together
    let t = Instant::now();
    progress.stage("writing", 0);
    let dir = output.parent().unwrap_or(Path::new(""));
    for (name, bytes) in &beside {
        outputs.write(&dir.join(name), bytes)?;
    }
    skylit_export::add_glb(&mut outputs, &output, &model)?;
    commit_outputs(outputs, summary, t, total)
}

/// Renames a bake's outputs into place together and completes its summary:
/// the files written, the seconds of writing (since `write`) and in all
/// (since `total`). Shared by every format a bake writes.
pub(crate) fn commit_outputs(
    outputs: skylit_export::OutputSet,
    mut summary: BakeSummary,
    write: Instant,
    total: Instant,
) -> Result<BakeSummary, Error> {
    let written = outputs.commit()?;
    summary
        .outputs
        .extend(written.files.iter().map(|p| p.display().to_string()));
    summary
        .seconds
        .insert("write".into(), write.elapsed().as_secs_f64());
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

/// The output GLB: `-o`, or the first input with its extensions replaced.
fn output_path(options: &BakeOptions) -> Result<PathBuf, Error> {
    if let Some(o) = &options.output {
        return Ok(o.clone());
    }
    let first = options.inputs.first().ok_or(Error::NoInputs)?;
    Ok(first.with_file_name(format!("{}.glb", model_stem(first))))
}

/// A model file's name without its model extensions: `city.gml.gz`,
/// `x.city.json`, `x.city.jsonl` all give the part before them.
pub fn model_stem(path: &Path) -> String {
    let name = path.file_name().and_then(|s| s.to_str()).unwrap_or("model");
    let mut stem = name.to_string();
    for ext in [".gz", ".zip", ".gml", ".xml", ".jsonl", ".json", ".city"] {
        if let Some(s) = stem.strip_suffix(ext) {
            stem = s.to_string();
        }
    }
    stem
}

/// The output's file name without its extension: the prefix of the images
/// written beside it.
fn file_stem(output: &Path) -> String {
    output
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("skylit")
        .to_string()
}
