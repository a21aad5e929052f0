//! `skylit render`: model files in, a PNG view out, with the sky light baked
//! on the fly (in memory, nothing else written).
//!
//! Steps: load the scene, build the atlas and the BVH, bake the light maps
//! as `skylit bake` does ([`prepare`]), choose the camera
//! ([`Prepared::camera`]), render with `skylit_render` (one look, or the
//! no-AO / AO comparison), encode as 8-bit sRGB PNG and write it atomically.
//! Base colours are the materials' diffuse colours, else the neutral
//! per-semantic colours of the bake ([`crate::bake::semantic_colour`]);
//! facade textures are not decoded (their surfaces get the semantic colour).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use glam::DVec3;
use skylit_atlas::{Atlas, AtlasOptions};
use skylit_bake::ao::{AoEngine, AoSettings};
use skylit_bake::lightmap::{bake_lightmaps, per_sample_settings, LightMaps};
use skylit_read::ReadOptions;
use skylit_render::View;
pub use skylit_render::{Camera, Image, Look, RenderSettings, RenderStats, Sun};
use skylit_scene::Scene;
use skylit_visibility::Bvh;

use crate::progress::Progress;

/// Why a render failed: the pipeline before it, or the renderer.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// Reading, baking or writing failed.
    #[error(transparent)]
    Pipeline(#[from] crate::Error),
    /// The camera or image size is invalid, or the scene is empty.
    #[error(transparent)]
    Render(#[from] skylit_render::RenderError),
}

/// Where the camera is.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum CameraChoice {
    /// From the south-west at 35° elevation, framing the model.
    #[default]
    Oblique,
    /// Plan view (parallel projection, north up).
    Top,
    /// Perspective from `eye` to `target`, both in the model's CRS
    /// (source coordinates and axis order).
    LookAt {
        /// Eye in source coordinates.
        eye: [f64; 3],
        /// Target in source coordinates.
        target: [f64; 3],
    },
}

/// Everything a render needs, typed.
#[derive(Debug, Clone)]
pub struct RenderOptions {
    /// Model files that form one scene.
    pub inputs: Vec<PathBuf>,
    /// The PNG to write.
    pub output: PathBuf,
    /// What to read.
    pub read: ReadOptions,
    /// Atlas layout of the light maps.
    pub atlas: AtlasOptions,
    /// Sky and rays per texel of the bake.
    pub ao: AoSettings,
    /// Camera placement.
    pub camera: CameraChoice,
    /// Vertical field of view, degrees (perspective cameras).
    pub fov_deg: f32,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Look, sun, samples per pixel.
    pub settings: RenderSettings,
    /// Left half without AO, right half with AO (ignores `settings.look`).
    pub compare: bool,
}

/// What a render did: the summary the binary prints.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RenderSummary {
    /// Input files.
    pub inputs: Vec<String>,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Atlas pages baked.
    pub pages: usize,
    /// Texel size of the light maps, metres.
    pub texel_size_m: f32,
    /// Rays of the bake.
    pub bake_rays: u64,
    /// Image size.
    pub width: u32,
    /// Image size.
    pub height: u32,
    /// Primary rays.
    pub primary_rays: u64,
    /// Shadow rays.
    pub shadow_rays: u64,
    /// Seconds: read, atlas, bake, render, write, total.
    pub seconds: BTreeMap<String, f64>,
    /// Render seconds per megapixel.
    pub render_s_per_megapixel: f64,
    /// Files written.
    pub outputs: Vec<String>,
    /// Diagnostics and atlas warnings, one line each.
    pub warnings: Vec<String>,
}

/// A scene with its light maps baked: what every image of it needs.
#[derive(Debug)]
pub struct Prepared {
    /// The scene.
    pub scene: Scene,
    /// Its light-map atlas.
    pub atlas: Atlas,
    /// The baked light maps.
    pub maps: LightMaps,
    /// The AO engine (holds the BVH of all scene triangles).
    pub engine: AoEngine,
    /// Linear base colour per triangle.
    pub base_colours: Vec<[f32; 3]>,
    /// Seconds per step: read, atlas, bake.
    pub seconds: BTreeMap<String, f64>,
    /// Diagnostics and atlas warnings.
    pub warnings: Vec<String>,
}

/// Loads the inputs and bakes their light maps in memory, with the same
/// pieces and splitting of rays as `skylit bake`.
pub fn prepare(
    inputs: &[PathBuf],
    read: &ReadOptions,
    atlas_options: &AtlasOptions,
    ao: &AoSettings,
    progress: &dyn Progress,
) -> Result<Prepared, RenderError> {
    let mut seconds = BTreeMap::new();

    // read the inputs into one scene
    let t = Instant::now();
    progress.stage("reading", 0);
    let (scene, _reports) = skylit_scene::load(inputs, read).map_err(crate::Error::from)?;
    seconds.insert("read".into(), t.elapsed().as_secs_f64());
    let mut warnings = crate::diagnostic_lines(&scene.diagnostics);

    // the atlas and the BVH of every triangle (the renderer's hits index it)
    let t = Instant::now();
    progress.stage("atlas", 0);
    let atlas = Atlas::build(&scene, atlas_options).map_err(crate::Error::from)?;
    warnings.extend(atlas.warnings.iter().map(|w| w.to_string()));
    let occluders = scene.triangle_corners();
    let bvh = Bvh::build(&occluders);
    seconds.insert("atlas".into(), t.elapsed().as_secs_f64());

    // bake: the rays of a texel are split among its samples, as in bake
    let per_sample = per_sample_settings(*ao, atlas_options.samples_per_texel);
    let engine = AoEngine::new(bvh, per_sample).map_err(crate::Error::from)?;
    let t = Instant::now();
    progress.stage("baking texels", atlas.stats().covered_texels);
    let maps = bake_lightmaps(&scene, &atlas, &engine, None, &|done| progress.set(done));
    progress.done();
    seconds.insert("bake".into(), t.elapsed().as_secs_f64());

    let base_colours = base_colours(&scene);
    Ok(Prepared {
        scene,
        atlas,
        maps,
        engine,
        base_colours,
        seconds,
        warnings,
    })
}

impl Prepared {
    /// What the renderer looks at.
    pub fn view(&self) -> View<'_> {
        View {
            scene: &self.scene,
            atlas: &self.atlas,
            maps: &self.maps,
            bvh: self.engine.bvh(),
            base_colours: &self.base_colours,
        }
    }

    /// The BVH of all scene triangles.
    pub fn bvh(&self) -> &Bvh {
        self.engine.bvh()
    }

    /// The camera for a choice; eye and target go through the scene's frame.
    pub fn camera(
        &self,
        choice: CameraChoice,
        fov_deg: f32,
        width: u32,
        height: u32,
    ) -> Result<Camera, skylit_render::RenderError> {
        let (lo, hi) = self
            .scene
            .bounds()
            .ok_or(skylit_render::RenderError::EmptyScene)?;
        match choice {
            CameraChoice::Oblique => Camera::oblique(lo, hi, fov_deg, width, height),
            CameraChoice::Top => Camera::top(lo, hi, width, height),
            CameraChoice::LookAt { eye, target } => Camera::look_at(
                self.scene.frame.to_local(DVec3::from_array(eye)),
                self.scene.frame.to_local(DVec3::from_array(target)),
                fov_deg,
                width,
                height,
            ),
        }
    }

    /// Renders one image: the comparison, or `settings.look`.
    pub fn render(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
        compare: bool,
    ) -> Result<(Image, RenderStats), skylit_render::RenderError> {
        if compare {
            skylit_render::render_compare(&self.view(), camera, settings)
        } else {
            skylit_render::render(&self.view(), camera, settings)
        }
    }
}

/// Per triangle: its material's diffuse colour, else its semantic colour.
fn base_colours(scene: &Scene) -> Vec<[f32; 3]> {
    scene
        .triangles
        .iter()
        .map(|t| {
            let polygon = &scene.polygons[t.polygon as usize];
            match polygon.material {
                Some(m) => scene.materials[m as usize].diffuse,
                None => {
                    let [r, g, b, _] = crate::bake::semantic_colour(scene.surface_of(t).kind);
                    [r, g, b]
                }
            }
        })
        .collect()
}

/// An image as an 8-bit sRGB PNG (deterministic bytes).
pub fn encode_png(image: &Image) -> Result<Vec<u8>, crate::Error> {
    Ok(skylit_export::encode_srgb_png(
        image.width,
        image.height,
        &image.rgb,
    )?)
}

/// Runs a render: bake in memory, render, write the PNG atomically.
pub fn render(
    options: &RenderOptions,
    progress: &dyn Progress,
) -> Result<RenderSummary, RenderError> {
    let total = Instant::now();
    let prepared = prepare(
        &options.inputs,
        &options.read,
        &options.atlas,
        &options.ao,
        progress,
    )?;
    let camera = prepared.camera(
        options.camera,
        options.fov_deg,
        options.width,
        options.height,
    )?;

    // render
    progress.stage("rendering", 0);
    let (image, stats) = prepared.render(&camera, &options.settings, options.compare)?;
    progress.done();

    // encode and write
    let t = Instant::now();
    let bytes = encode_png(&image)?;
    skylit_export::write_atomic(&options.output, &bytes).map_err(crate::Error::from)?;
    let mut seconds = prepared.seconds.clone();
    seconds.insert("render".into(), stats.seconds);
    seconds.insert("write".into(), t.elapsed().as_secs_f64());
    seconds.insert("total".into(), total.elapsed().as_secs_f64());
    let megapixels = f64::from(image.width) * f64::from(image.height) / 1e6;
    Ok(RenderSummary {
        inputs: options
            .inputs
            .iter()
            .map(|p| p.display().to_string())
            .collect(),
        triangles: prepared.scene.triangles.len(),
        pages: prepared.atlas.pages.len(),
        texel_size_m: prepared.atlas.texel_size_m,
        bake_rays: prepared.maps.stats.rays,
        width: image.width,
        height: image.height,
        primary_rays: stats.primary_rays,
        shadow_rays: stats.shadow_rays,
        render_s_per_megapixel: stats.seconds / megapixels.max(1e-12),
        seconds,
        outputs: vec![options.output.display().to_string()],
        warnings: prepared.warnings,
    })
}

/// The summary as text for the terminal.
pub fn render_summary(s: &RenderSummary) -> String {
    use std::fmt::Write;
    let secs = |k: &str| s.seconds.get(k).copied().unwrap_or(0.0);
    let mut out = String::new();
    let _ = writeln!(out, "skylit render");
    let _ = writeln!(out, "  input        {}", s.inputs.join(", "));
    let _ = writeln!(
        out,
        "  light maps   {} triangles, {} pages, texel {:.3} m, {} rays",
        s.triangles, s.pages, s.texel_size_m, s.bake_rays
    );
    let _ = writeln!(
        out,
        "  image        {}x{}, {} primary rays, {} shadow rays, {:.3} s per megapixel",
        s.width, s.height, s.primary_rays, s.shadow_rays, s.render_s_per_megapixel
    );
    let _ = writeln!(
        out,
        "  time         {:.2} s total: read {:.2}, atlas {:.2}, bake {:.2}, render {:.2}, write {:.2}",
        secs("total"),
        secs("read"),
        secs("atlas"),
        secs("bake"),
        secs("render"),
        secs("write")
    );
    for w in &s.warnings {
        let _ = writeln!(out, "  warning      {w}");
    }
    for o in &s.outputs {
        let _ = writeln!(out, "  wrote        {o}");
    }
    out
}
