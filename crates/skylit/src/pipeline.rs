//! The in-memory pipeline that `skylit bake` and `skylit render` share, so
//! the light a picture shows is the light a bake writes:
//! [`load`] (read → scene, diagnostics), then [`occluders`] (the BVH of
//! every triangle) or [`bake_texels`] (BVH, atlas, light maps with the
//! rays of a texel split among its samples).
//!
//! Each step adds its time to [`Loaded::seconds`] (`read`, `bvh`, `atlas`,
//! `bake`) and what it survived to [`Loaded::warnings`].

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use skylit_atlas::{Atlas, AtlasOptions};
use skylit_bake::ao::AoSettings;
use skylit_bake::lightmap::{LightMaps, OpenSky};
use skylit_read::ReadOptions;
use skylit_scene::Scene;
use skylit_visibility::Bvh;

use crate::progress::Progress;
use crate::visibility::{bake_lightmaps_with, Backend, VisibilityChoice};
use crate::Error;

/// Texels the automatic texel size of `skylit view` and `skylit render`
/// aims for: a quarter of the bake's default
/// ([`skylit_atlas::DEFAULT_TEXEL_BUDGET`]), so a picture or the viewer of
/// a city district comes in seconds.
pub const PREVIEW_TEXEL_BUDGET: u64 = skylit_atlas::DEFAULT_TEXEL_BUDGET / 4;

/// The inputs read into one scene.
#[derive(Debug)]
pub struct Loaded {
    /// The scene.
    pub scene: Scene,
    /// Triangles that get light (not GroundSurface); at least one.
    pub baked_triangles: usize,
    /// Seconds per step done so far: `read`, then `bvh`, `atlas`, `bake`.
    pub seconds: BTreeMap<String, f64>,
    /// Diagnostics of reading (one line per kind) and atlas warnings.
    pub warnings: Vec<String>,
    /// Appearance themes the inputs hold, in the order first seen.
    pub themes: Vec<String>,
}

/// Light maps baked in memory.
#[derive(Debug)]
pub struct TexelBake {
    /// The atlas: which triangle has which light-map texels.
    pub atlas: Atlas,
    /// One light map per atlas page.
    pub maps: LightMaps,
    /// The BVH of every triangle it was baked with.
    pub bvh: Arc<Bvh>,
    /// The visibility backend that answered the rays.
    pub backend: Backend,
    /// Why that backend (`auto`'s reason, or "asked for").
    pub reason: &'static str,
}

/// Reads the inputs into one scene. Fails when nothing in them gets light.
pub fn load(
    inputs: &[PathBuf],
    read: &ReadOptions,
    progress: &dyn Progress,
) -> Result<Loaded, Error> {
    let t = Instant::now();
    progress.stage("reading", 0);
    let (scene, reports) = skylit_scene::load(inputs, read)?;
    let mut themes: Vec<String> = Vec::new();
    for t in reports.into_iter().flat_map(|r| r.themes) {
        if !themes.contains(&t) {
            themes.push(t);
        }
    }
    let mut seconds = BTreeMap::new();
    seconds.insert("read".into(), t.elapsed().as_secs_f64());
    let baked_triangles = scene.triangles.iter().filter(|t| scene.is_baked(t)).count();
    if baked_triangles == 0 {
        return Err(Error::NothingToBake {
            inputs: inputs
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    let mut warnings = crate::diagnostic_lines(&scene.diagnostics);
    warnings.extend(crate::plausible::scene_warnings(&scene));
    Ok(Loaded {
        scene,
        baked_triangles,
        seconds,
        warnings,
        themes,
    })
}

impl Loaded {
    /// A scene built elsewhere (a tile of `skylit tiles`), read in
    /// `read_s` seconds; `None` when nothing in it gets light.
    pub fn from_scene(scene: Scene, read_s: f64) -> Option<Loaded> {
        let baked_triangles = scene.triangles.iter().filter(|t| scene.is_baked(t)).count();
        if baked_triangles == 0 {
            return None;
        }
        let mut seconds = BTreeMap::new();
        seconds.insert("read".into(), read_s);
        let warnings = crate::diagnostic_lines(&scene.diagnostics);
        Some(Loaded {
            scene,
            baked_triangles,
            seconds,
            warnings,
            themes: Vec::new(),
        })
    }
}

/// The BVH of every scene triangle, in scene order (all kept surfaces
/// occlude; renderers index their hits with it).
pub fn occluders(loaded: &mut Loaded, progress: &dyn Progress) -> Bvh {
    let t = Instant::now();
    progress.stage("bvh", 0);
    let bvh = Bvh::build(&loaded.scene.triangle_corners());
    loaded
        .seconds
        .insert("bvh".into(), t.elapsed().as_secs_f64());
    bvh
}

/// Builds the BVH and the atlas and bakes every covered texel. `ao`'s
/// rays count per texel: the texel bake splits them among its samples.
/// With `relative`, each sample's A is divided by its open-sky value
/// (`--occlusion relative`).
pub fn bake_texels(
    loaded: &mut Loaded,
    atlas_options: &AtlasOptions,
    ao: AoSettings,
    relative: Option<&OpenSky>,
    progress: &dyn Progress,
) -> Result<TexelBake, Error> {
    bake_texels_with(
        loaded,
        atlas_options,
        ao,
        VisibilityChoice::Auto,
        relative,
        progress,
    )
}

/// [`bake_texels`] with the visibility backend chosen by `visibility`
/// (`--visibility`; see [`crate::visibility`]).
pub fn bake_texels_with(
    loaded: &mut Loaded,
    atlas_options: &AtlasOptions,
    ao: AoSettings,
    visibility: VisibilityChoice,
    relative: Option<&OpenSky>,
    progress: &dyn Progress,
) -> Result<TexelBake, Error> {
    let bvh = occluders(loaded, progress);

    // the atlas
    let t = Instant::now();
    crate::progress::check(progress)?;
    progress.stage("atlas", 0);
    let atlas = Atlas::build(&loaded.scene, atlas_options)?;
    loaded
        .seconds
        .insert("atlas".into(), t.elapsed().as_secs_f64());
    loaded
        .warnings
        .extend(atlas.warnings.iter().map(|w| w.to_string()));

    // every texel; the rays of a texel are split among its samples
    let samples = atlas.stats().covered_texels * u64::from(atlas_options.samples_per_texel);
    let (backend, reason) = visibility.for_texels(&ao, samples)?;
    let bvh = Arc::new(bvh);
    let t = Instant::now();
    crate::progress::check(progress)?;
    progress.stage("baking texels", atlas.stats().covered_texels);
    let maps = bake_lightmaps_with(
        backend,
        &loaded.scene,
        &atlas,
        &bvh,
        &ao,
        relative,
        &|done| progress.set(done),
    )?;
    progress.done();
    crate::progress::check(progress)?;
    loaded
        .seconds
        .insert("bake".into(), t.elapsed().as_secs_f64());
    Ok(TexelBake {
        atlas,
        maps,
        bvh,
        backend,
        reason,
    })
}

/// How the automatic texel size of `atlas` was chosen, and how to ask for
/// finer texels; `None` where `options` asked for a texel size.
pub fn texel_note(options: &AtlasOptions, atlas: &Atlas) -> Option<String> {
    if options.texel_size_m.is_some() {
        return None;
    }
    let t = atlas.texel_size_m;
    let mega = |texels: u64| texels as f64 / (1024.0 * 1024.0);
    let why = if t <= skylit_atlas::MIN_TEXEL_SIZE_M * 1.0001 {
        "the finest automatic size".to_string()
    } else if options.texel_budget == skylit_atlas::DEFAULT_TEXEL_BUDGET {
        format!(
            "automatic: the atlas fits the default {:.0} M texels, sized for a district of 1,000 buildings in well under a minute on 2 cores",
            mega(options.texel_budget)
        )
    } else if options.texel_budget == PREVIEW_TEXEL_BUDGET {
        format!(
            "automatic: the atlas fits {:.0} M texels, the lighter default of view and render; skylit bake's is {:.0} M",
            mega(options.texel_budget),
            mega(skylit_atlas::DEFAULT_TEXEL_BUDGET)
        )
    } else {
        format!(
            "automatic: the atlas fits {:.1} M texels",
            mega(options.texel_budget)
        )
    };
    // half the size: four times the texels, about four times the bake
    let finer = (t * 50.0).floor().max(1.0) / 100.0;
    Some(format!(
        "texel {t:.3} m ({why}); finer texels cost time in proportion to their number: --texel-size {finer:.2} is about {:.0}× this bake",
        (t / finer).powi(2)
    ))
}
