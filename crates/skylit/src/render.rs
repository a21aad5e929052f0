//! `skylit render`: model files (baked on the fly, in memory, nothing else
//! written), a model whose light `skylit bake --format citygml|cityjson`
//! wrote into it (its theme's light maps as they are), or a GLB that
//! `skylit bake` wrote (its light maps as they are) in, a PNG view out.
//!
//! Steps: [`prepare`] — for city models the shared pipeline of `skylit
//! bake` ([`crate::pipeline`]: read, BVH, atlas, light maps), then the looks
//! of every triangle (facade texture, else material, else the neutral
//! per-semantic colour of [`crate::bake::semantic_colour`]; the light-map
//! page and UVs); for a GLB, [`skylit_render::read_glb`] and a BVH. Then
//! choose the camera ([`Prepared::camera`]), render with `skylit_render`
//! (one look, or the no-AO / AO comparison), encode as 8-bit sRGB PNG and
//! write it atomically.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use skylit_atlas::AtlasOptions;
use skylit_bake::ao::AoSettings;
use skylit_read::{ReadOptions, TextureStatus};
use skylit_render::{decode_image, Light, LightMap, Looks, Texture, TriangleLook, View, Wrap};
pub use skylit_render::{Camera, Image, Look, RenderSettings, RenderStats, Sun};
use skylit_scene::Scene;
use skylit_visibility::Bvh;

use crate::pipeline::{Loaded, TexelBake};
use crate::progress::Progress;

/// Why a render failed: the pipeline before it, or the renderer.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// Reading, baking or writing failed.
    #[error(transparent)]
    Pipeline(#[from] crate::Error),
    /// The camera, sun or image size is invalid, the scene is empty, or a
    /// GLB cannot be read back.
    #[error(transparent)]
    Render(#[from] skylit_render::RenderError),
    /// A GLB was given together with other inputs.
    #[error("{glb}: a GLB renders alone; give either one GLB or city model files")]
    GlbNotAlone {
        /// The GLB.
        glb: String,
    },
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
    /// Model files that form one scene, or one GLB that skylit wrote.
    pub inputs: Vec<PathBuf>,
    /// The PNG to write.
    pub output: PathBuf,
    /// What to read.
    pub read: ReadOptions,
    /// Atlas layout of the light maps (city models only).
    pub atlas: AtlasOptions,
    /// Sky and rays per texel of the bake (city models only).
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
    /// A `skylit check` report whose findings colour their buildings
    /// ([`crate::check::highlight`]).
    pub highlight: Option<PathBuf>,
}

/// What a render did: the summary the binary prints.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RenderSummary {
    /// Input files.
    pub inputs: Vec<String>,
    /// Where the light came from: "baked in memory" or "read from GLB".
    pub light: String,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Light-map pages.
    pub pages: usize,
    /// Facade textures drawn.
    pub textures: usize,
    /// Texel size of the light maps, metres (0 when unknown).
    pub texel_size_m: f32,
    /// How an automatic texel size was chosen, and how to ask for finer.
    pub texel_note: Option<String>,
    /// Rays of the bake (0 for a GLB).
    pub bake_rays: u64,
    /// Image size.
    pub width: u32,
    /// Image size.
    pub height: u32,
    /// Primary rays.
    pub primary_rays: u64,
    /// Shadow rays.
    pub shadow_rays: u64,
    /// Seconds: read, bvh, atlas, bake, render, write, total.
    pub seconds: BTreeMap<String, f64>,
    /// Render seconds per megapixel.
    pub render_s_per_megapixel: f64,
    /// Files written.
    pub outputs: Vec<String>,
    /// Objects coloured by `--highlight`.
    pub highlighted: usize,
    /// Diagnostics, atlas warnings and textures drawn without, one line each.
    pub warnings: Vec<String>,
}

/// A scene with its light: what every image of it needs.
#[derive(Debug)]
pub struct Prepared {
    /// The scene.
    pub scene: Scene,
    /// Base colour, texture and light per triangle.
    pub looks: Looks,
    occluders: Arc<Bvh>,
    /// "baked in memory", "read from the model's appearance" or "read from GLB".
    pub light: &'static str,
    /// Light-map texel size, metres (0 when the GLB does not say).
    pub texel_size_m: f32,
    /// How an automatic texel size was chosen, and how to ask for finer.
    pub texel_note: Option<String>,
    /// Rays of the bake (0 for a GLB).
    pub bake_rays: u64,
    /// Seconds per step: read, bvh, atlas, bake.
    pub seconds: BTreeMap<String, f64>,
    /// Diagnostics, atlas warnings and textures drawn without.
    pub warnings: Vec<String>,
}

/// True when `path` names a GLB (by extension, or by its first bytes).
pub fn is_glb(path: &Path) -> bool {
    let by_name = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    by_name || {
        use std::io::Read;
        let mut magic = [0u8; 4];
        std::fs::File::open(path)
            .and_then(|mut f| f.read_exact(&mut magic))
            .is_ok()
            && &magic == b"glTF"
    }
}

/// Loads the inputs with their light: a GLB as it is, city models baked
/// in memory with the same pipeline and splitting of rays as `skylit bake`.
pub fn prepare(
    inputs: &[PathBuf],
    read: &ReadOptions,
    atlas_options: &AtlasOptions,
    ao: &AoSettings,
    progress: &dyn Progress,
) -> Result<Prepared, RenderError> {
    if let Some(glb) = inputs.iter().find(|p| is_glb(p)) {
        if inputs.len() > 1 {
            return Err(RenderError::GlbNotAlone {
                glb: glb.display().to_string(),
            });
        }
        return prepare_glb(glb, progress);
    }
    let mut loaded = crate::pipeline::load(inputs, read, progress)?;
    // only a theme the user names is taken as light: a model's own grey
    // facade images (or a test's huge grey texture) stay textures
    let written = read
        .theme
        .as_ref()
        .and_then(|_| written_light(&loaded.scene));
    if let Some(written) = written {
        // the reader takes materials and textures from one theme: the
        // model's own looks come from a second read with its other theme
        let other = loaded.themes.iter().find(|t| **t != written.theme);
        let looks = match other {
            Some(theme) => {
                let own = ReadOptions {
                    theme: Some(theme.clone()),
                    ..read.clone()
                };
                let base = crate::pipeline::load(inputs, &own, progress)?;
                let same = base.scene.triangles.len() == loaded.scene.triangles.len()
                    && written_light(&base.scene).is_none();
                same.then_some(base)
            }
            None => None,
        };
        return Ok(prepare_written(loaded, written, looks, progress));
    }
    let baked = crate::pipeline::bake_texels(&mut loaded, atlas_options, *ao, None, progress)?;
    let note = crate::pipeline::texel_note(atlas_options, &baked.atlas);
    let mut prepared = prepare_baked(loaded, baked);
    prepared.texel_note = note;
    Ok(prepared)
}

/// A GLB of `skylit bake`: its triangles, looks and light maps, and a BVH.
fn prepare_glb(path: &Path, progress: &dyn Progress) -> Result<Prepared, RenderError> {
    let t = Instant::now();
    progress.stage("reading", 0);
    let model = skylit_render::read_glb(path)?;
    let mut seconds = BTreeMap::new();
    seconds.insert("read".into(), t.elapsed().as_secs_f64());
    let t = Instant::now();
    progress.stage("bvh", 0);
    let bvh = Bvh::build(&model.scene.triangle_corners());
    seconds.insert("bvh".into(), t.elapsed().as_secs_f64());
    let texel_size_m = model
        .info
        .get("texel_size_m")
        .and_then(|v| v.as_f64())
        .unwrap_or(0.0) as f32;
    Ok(Prepared {
        scene: model.scene,
        looks: model.looks,
        occluders: Arc::new(bvh),
        light: "read from GLB",
        texel_size_m,
        texel_note: None,
        bake_rays: 0,
        seconds,
        warnings: model.warnings,
    })
}

/// A bake in memory: the looks from the scene's appearance and the atlas.
fn prepare_baked(loaded: Loaded, baked: TexelBake) -> Prepared {
    let Loaded {
        scene,
        seconds,
        mut warnings,
        ..
    } = loaded;
    let TexelBake {
        atlas, maps, bvh, ..
    } = baked;
    let (textures, texture_index) = facade_textures(&scene, &mut warnings);
    let triangles = scene
        .triangles
        .iter()
        .enumerate()
        .map(|(ti, t)| {
            let look = unlit_look(&scene, ti, scene.surface_of(t).kind, &texture_index);
            let light = match atlas.triangle_uv(ti as u32) {
                Some((page, uv)) => Light::Map { page, uv },
                // not baked (GroundSurface): open sky
                None => Light::Open,
            };
            TriangleLook { light, ..look }
        })
        .collect();
    let bake_rays = maps.stats.rays;
    let light_maps = maps
        .pages
        .into_iter()
        .filter_map(|p| LightMap::new(p.width, p.height, p.values))
        .collect();
    Prepared {
        scene,
        looks: Looks {
            triangles,
            textures,
            light_maps,
        },
        occluders: bvh,
        light: "baked in memory",
        texel_size_m: atlas.texel_size_m,
        texel_note: None,
        bake_rays,
        seconds,
        warnings,
    }
}

/// Light that `skylit bake --format citygml|cityjson` wrote into a model,
/// found in the theme that was read: its light-map pages and which scene
/// texture is which page.
struct WrittenLight {
    maps: Vec<LightMap>,
    page_of: BTreeMap<u32, u32>,
    theme: String,
}

/// The textures of the theme read, as light maps, when every texture a
/// polygon uses is a one-channel (grey) PNG: skylit writes its light-map
/// pages so, facade images are colour. Asked only for a theme named by
/// `--theme`. `None` otherwise (a missing page
/// too): the model is then baked as any other.
fn written_light(scene: &Scene) -> Option<WrittenLight> {
    let used: std::collections::BTreeSet<u32> =
        scene.polygons.iter().filter_map(|p| p.texture).collect();
    let mut maps = Vec::with_capacity(used.len());
    let mut page_of = BTreeMap::new();
    let mut theme = String::new();
    for ti in used {
        let tex = &scene.textures[ti as usize];
        let location = tex
            .location
            .as_ref()
            .filter(|_| tex.status == TextureStatus::Found)?;
        let bytes = skylit_read::input::read_texture_bytes(location).ok()?;
        if !is_grey_png(&bytes) {
            return None;
        }
        let map = LightMap::from_red(&decode_image(&bytes).ok()?)?;
        page_of.insert(ti, maps.len() as u32);
        maps.push(map);
        theme.clone_from(&tex.theme);
    }
    (!maps.is_empty()).then_some(WrittenLight {
        maps,
        page_of,
        theme,
    })
}

/// A PNG whose colour type (IHDR byte 9) is greyscale without alpha.
fn is_grey_png(bytes: &[u8]) -> bool {
    bytes.len() > 25
        && bytes.starts_with(b"\x89PNG\r\n\x1a\n")
        && &bytes[12..16] == b"IHDR"
        && bytes[25] == 0
}

/// A model with its light read back from its appearance: no bake; each
/// textured triangle's light is its texture, the rest open sky (as the
/// GLB draws surfaces it did not bake). Base colours and facade textures
/// come from `looks` (the same model read with its default theme) when
/// given, else from the materials and semantic colours of `loaded`.
fn prepare_written(
    mut loaded: Loaded,
    written: WrittenLight,
    looks: Option<Loaded>,
    progress: &dyn Progress,
) -> Prepared {
    let bvh = crate::pipeline::occluders(&mut loaded, progress);
    let Loaded {
        scene,
        seconds,
        mut warnings,
        ..
    } = loaded;
    let look_scene = looks.as_ref().map_or(&scene, |l| &l.scene);
    let (textures, texture_index) = match &looks {
        Some(l) => facade_textures(&l.scene, &mut warnings),
        None => (Vec::new(), BTreeMap::new()),
    };
    let mut unlit = 0usize;
    let triangles = scene
        .triangles
        .iter()
        .enumerate()
        .map(|(ti, t)| {
            let polygon = &scene.polygons[t.polygon as usize];
            let surface = scene.surface_of(t);
            let look = unlit_look(look_scene, ti, surface.kind, &texture_index);
            let page = polygon
                .texture
                .and_then(|i| written.page_of.get(&i).copied());
            let light = match page {
                Some(page) => Light::Map {
                    page,
                    uv: scene.uvs[ti].map(|[s, t]| [s, 1.0 - t]),
                },
                None => {
                    if scene.surface_is_baked(surface) {
                        unlit += 1;
                    }
                    Light::Open
                }
            };
            TriangleLook { light, ..look }
        })
        .collect();
    if unlit > 0 {
        warnings.push(format!(
            "{unlit} triangles of baked surfaces have no light in theme '{}' (drawn as open sky)",
            written.theme
        ));
    }
    Prepared {
        scene,
        looks: Looks {
            triangles,
            textures,
            light_maps: written.maps,
        },
        occluders: Arc::new(bvh),
        light: "read from the model's appearance",
        texel_size_m: 0.0,
        texel_note: None,
        bake_rays: 0,
        seconds,
        warnings,
    }
}

/// Decodes the facade textures the scene uses; returns them and scene
/// texture index → index among them. A texture that is missing, refused
/// or does not decode leaves its surfaces to their material or semantic
/// colour, with a warning.
/// Triangle `ti`'s look in `scene` without its light (open sky): its facade
/// texture (index into the render's textures, v flipped: CityGML and
/// CityJSON put v = 0 at the image's bottom) and base colour, white under a
/// texture, else its material's colour, else its surface kind's.
fn unlit_look(
    scene: &Scene,
    ti: usize,
    kind: skylit_read::SurfaceType,
    texture_index: &BTreeMap<u32, u32>,
) -> TriangleLook {
    let polygon = &scene.polygons[scene.triangles[ti].polygon as usize];
    let texture = polygon
        .texture
        .and_then(|i| texture_index.get(&i).copied())
        .map(|i| (i, scene.uvs[ti].map(|[s, t]| [s, 1.0 - t])));
    let base = match (texture, polygon.material) {
        (Some(_), _) => [1.0; 3],
        (None, Some(m)) => scene.materials[m as usize].diffuse,
        (None, None) => {
            let [r, g, b, _] = crate::bake::semantic_colour(kind);
            [r, g, b]
        }
    };
    TriangleLook {
        base,
        texture,
        light: Light::Open,
    }
}

fn facade_textures(
    scene: &Scene,
    warnings: &mut Vec<String>,
) -> (Vec<Texture>, BTreeMap<u32, u32>) {
    let used: std::collections::BTreeSet<u32> =
        scene.polygons.iter().filter_map(|p| p.texture).collect();
    let mut textures = Vec::new();
    let mut index = BTreeMap::new();
    let mut unavailable = Vec::new();
    for ti in used {
        let tex = &scene.textures[ti as usize];
        let location = tex
            .location
            .as_ref()
            .filter(|_| tex.status == TextureStatus::Found);
        let Some(location) = location else {
            unavailable.push(tex.uri.clone());
            continue;
        };
        let decoded = skylit_read::input::read_texture_bytes(location)
            .map_err(|e| e.to_string())
            .and_then(|bytes| decode_image(&bytes));
        match decoded {
            Ok(image) => {
                index.insert(ti, textures.len() as u32);
                textures.push(Texture::from_srgb(&image, Wrap::Repeat));
            }
            Err(e) => warnings.push(format!(
                "texture {}: {e}; its surfaces are drawn in their material or semantic colour",
                tex.uri
            )),
        }
    }
    if let Some(first) = unavailable.first() {
        // counted as the reader counts them: every texture the inputs name
        let named = scene
            .textures
            .iter()
            .filter(|t| t.status != TextureStatus::Found)
            .count();
        let drawn = if named == unavailable.len() {
            String::new()
        } else {
            format!(", {} of them on surfaces drawn", unavailable.len())
        };
        warnings.push(format!(
            "{named} textures missing or refused (first: {first}{drawn}); their surfaces are drawn in their material or semantic colour"
        ));
    }
    (textures, index)
}

impl Prepared {
    /// What the renderer looks at.
    pub fn view(&self) -> View<'_> {
        View {
            scene: &self.scene,
            bvh: self.bvh(),
            looks: &self.looks,
        }
    }

    /// The BVH of all scene triangles.
    pub fn bvh(&self) -> &Bvh {
        &self.occluders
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
    options.ao.check().map_err(crate::Error::from)?;
    let mut outputs =
        crate::bake::checked_outputs(&options.inputs, &options.output, &["png"], "a PNG image")?;
    // a report that cannot be read stops the render before the bake
    let highlight = match &options.highlight {
        Some(path) => Some((path, crate::check::highlight::read_report(path)?)),
        None => None,
    };
    let mut prepared = prepare(
        &options.inputs,
        &options.read,
        &options.atlas,
        &options.ao,
        progress,
    )?;
    let mut highlighted = 0;
    if let Some((path, report)) = &highlight {
        let (painted, missing) =
            crate::check::highlight::apply(&prepared.scene, &mut prepared.looks, report);
        highlighted = painted;
        if missing > 0 {
            prepared.warnings.push(format!(
                "{}: {missing} findings name no object of the inputs",
                path.display()
            ));
        }
    }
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
    outputs
        .write(&options.output, &bytes)
        .and_then(|()| outputs.commit())
        .map_err(crate::Error::from)?;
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
        light: prepared.light.to_string(),
        triangles: prepared.scene.triangles.len(),
        pages: prepared.looks.light_maps.len(),
        textures: prepared.looks.textures.len(),
        texel_size_m: prepared.texel_size_m,
        texel_note: prepared.texel_note.clone(),
        bake_rays: prepared.bake_rays,
        width: image.width,
        height: image.height,
        primary_rays: stats.primary_rays,
        shadow_rays: stats.shadow_rays,
        render_s_per_megapixel: stats.seconds / megapixels.max(1e-12),
        seconds,
        outputs: vec![options.output.display().to_string()],
        highlighted,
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
        "  light maps   {}: {} triangles, {} pages, texel {:.3} m, {} rays, {} facade textures",
        s.light, s.triangles, s.pages, s.texel_size_m, s.bake_rays, s.textures
    );
    if let Some(note) = &s.texel_note {
        let _ = writeln!(out, "               {note}");
    }
    let _ = writeln!(
        out,
        "  image        {}x{}, {} primary rays, {} shadow rays, {:.3} s per megapixel",
        s.width, s.height, s.primary_rays, s.shadow_rays, s.render_s_per_megapixel
    );
    let _ = writeln!(
        out,
        "  time         {:.2} s total: read {:.2}, bvh {:.2}, atlas {:.2}, bake {:.2}, render {:.2}, write {:.2}",
        secs("total"),
        secs("read"),
        secs("bvh"),
        secs("atlas"),
        secs("bake"),
        secs("render"),
        secs("write")
    );
    if s.highlighted > 0 {
        let _ = writeln!(out, "  highlighted  {} objects", s.highlighted);
    }
    for w in &s.warnings {
        // diagnostic lines say their own level (info, warning, error)
        let (level, text) = match w.split_once(' ') {
            Some((l, rest)) if matches!(l, "info" | "warning" | "error") => (l, rest),
            _ => ("warning", w.as_str()),
        };
        let _ = writeln!(out, "  {level:<12} {text}");
    }
    for o in &s.outputs {
        let _ = writeln!(out, "  wrote        {o}");
    }
    out
}
