//! The `skylit` command line: flags become typed options, the library runs,
//! the summary is printed and the exit code chosen.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use serde::{Deserialize, Serialize};
use skylit::bake::{BakeOptions, LookChoice, Mode, Occlusion};
use skylit::options::{AoSettings, AtlasOptions, FacadeOptions, Sampling, Sky};
use skylit::probe::ProbeOptions;
use skylit::tiles::TilesOptions;
use skylit::visibility::VisibilityChoice;
use skylit::{Lod, LodChoice, ReadOptions};

mod bar;
mod check;
mod view;

#[derive(Parser)]
#[command(name = "skylit", version, about = "Bakes daylight into 3D city models")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print what a model file holds: format, CRS, extent, objects, surfaces,
    /// polygons, triangles, appearances and diagnostics.
    Info {
        /// CityGML (.gml, .xml, .gz, .zip) or CityJSON (.json, .jsonl) files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Print one JSON document instead of text.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Bake sky light into light maps and write a GLB (plus PNG pages).
    Bake {
        /// Model files that form one scene (e.g. buildings and terrain).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Output GLB; default: the first input's name with .glb. With
        /// several formats, its name without extension is every output's.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// What to write, comma-separated: glb (the default), citygml or
        /// cityjson (the input, in its own format, copied with the light as
        /// an appearance and skylit_sky_view attributes).
        #[arg(long, value_enum, value_delimiter = ',', default_value = "glb")]
        format: Vec<FormatArg>,
        /// Theme of the appearance written with --format citygml/cityjson.
        #[arg(long, default_value = "skylit")]
        light_theme: String,
        #[command(flatten)]
        bake: BakeArgs,
        #[command(flatten)]
        sun: SunArgs,
        /// No progress bar.
        #[arg(short, long)]
        quiet: bool,
    },
    /// Bake a whole city tile by tile into 3D Tiles 1.1 (tileset.json and
    /// one GLB per tile, placed on the globe), in memory bounded by the tile;
    /// or, on many machines, `tiles plan`, `tiles run` per job, `tiles finish`.
    Tiles(Box<TilesCommand>),
    /// AO / sky view factor at points from a CSV file (`x,y,z[,nx,ny,nz]`, optional `id` first).
    Probe {
        /// Model files that form one scene.
        #[arg(required = true)]
        models: Vec<PathBuf>,
        /// The points file.
        #[arg(long)]
        points: PathBuf,
        /// Output CSV; default: standard output.
        #[arg(short, long)]
        output: Option<PathBuf>,
        #[command(flatten)]
        sky: SkyArgs,
        #[command(flatten)]
        visibility: VisibilityArgs,
        #[command(flatten)]
        sun: SunArgs,
        #[command(flatten)]
        read: ReadArgs,
        /// No progress bar.
        #[arg(short, long)]
        quiet: bool,
    },
    /// Irradiation maps of a bake under another weather file, period or
    /// albedo, from the visibility `bake --sky-patches` kept beside its GLB
    /// (`<stem>_sky_visibility.bin`), without tracing.
    Relight {
        /// The GLB that `skylit bake --sky-patches ...` wrote.
        baked: PathBuf,
        /// EnergyPlus weather file (EPW).
        #[arg(long, value_name = "FILE.epw")]
        weather: PathBuf,
        /// The weather hours to use: START/END (by month, day and time);
        /// default: the whole file.
        #[arg(long, value_name = "PERIOD", value_parser = parse_period)]
        period: Option<skylit::sun::Period>,
        /// Offset of local standard time from UTC (±HH:MM); default: the
        /// weather file's.
        #[arg(long, value_name = "±HH:MM", value_parser = parse_offset, allow_hyphen_values = true)]
        utc_offset: Option<skylit::sun::UtcOffset>,
        /// Ground albedo of the ground-reflected term (0 turns it off).
        #[arg(long, default_value_t = skylit::sun::DEFAULT_ALBEDO)]
        albedo: f64,
        /// Where the maps go: `<stem>_irradiation_<page>.png` after this
        /// name; default: beside BAKED, replacing its maps.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Check buildings against the terrain: floating, sunk, off the terrain,
    /// overlapping, duplicated or far away; a summary, a JSON report, GeoJSON.
    Check(check::CheckArgs),
    /// View the baked city in the browser: sky light on/off, split
    /// comparison, picking (a local web page; Ctrl-C stops).
    View(view::ViewArgs),
    /// Render a PNG view with and without the sky light: city models baked
    /// on the fly, or a GLB that `skylit bake` wrote, with its light maps.
    Render {
        /// Model files that form one scene, or one GLB written by skylit bake.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Output PNG.
        #[arg(short, long)]
        output: PathBuf,
        /// Texel size of the light maps in metres; default: automatic, with
        /// a quarter of skylit bake's texels.
        #[arg(long)]
        texel_size: Option<f32>,
        /// Camera position x,y,z in the model's CRS (with --target).
        #[arg(long, value_parser = parse_xyz, requires = "target")]
        eye: Option<[f64; 3]>,
        /// Point the camera looks at, x,y,z in the model's CRS.
        #[arg(long, value_parser = parse_xyz, requires = "eye")]
        target: Option<[f64; 3]>,
        /// Vertical field of view in degrees.
        #[arg(long, default_value_t = 40.0)]
        fov: f32,
        /// Image size WxH in pixels.
        #[arg(long, value_parser = parse_size, default_value = "1600x1000")]
        size: (u32, u32),
        /// Plan view (parallel projection, north up).
        #[arg(long, conflicts_with = "eye")]
        top: bool,
        /// Flat look: constant ambient light, no AO.
        #[arg(long, conflicts_with_all = ["ao_only", "compare"])]
        no_ao: bool,
        /// The light map alone, in grey.
        #[arg(long, conflicts_with = "compare")]
        ao_only: bool,
        /// Left half without AO, right half with AO.
        #[arg(long)]
        compare: bool,
        /// Jittered samples per pixel (antialiasing).
        #[arg(long, default_value_t = 4)]
        samples: u32,
        /// Sun of the direct light: AZIMUTH,ELEVATION in degrees, azimuth
        /// clockwise from north (0 to 360), elevation above the horizon
        /// (more than 0, at most 90); the default is south-south-west, 45° up.
        #[arg(long, value_parser = parse_sun, default_value = "200,45")]
        sun: skylit::render::Sun,
        /// Colour the buildings that a `skylit check` report (JSON) flags.
        #[arg(long)]
        highlight: Option<PathBuf>,
        #[command(flatten)]
        sky: SkyArgs,
        #[command(flatten)]
        read: ReadArgs,
        /// No progress bar.
        #[arg(short, long)]
        quiet: bool,
    },
}

/// The flags of a bake, shared by `bake` and `tiles`.
#[derive(clap::Args, Serialize, Deserialize)]
struct BakeArgs {
    /// Texel size in metres; default: bake chooses it to fit the texel
    /// budget, tiles take 0.5 m for the whole city.
    #[arg(long)]
    texel_size: Option<f32>,
    /// Texels the automatic texel size aims for (the default is sized for
    /// a district of 1,000 buildings in well under a minute).
    #[arg(long, default_value_t = skylit::options::DEFAULT_TEXEL_BUDGET)]
    texel_budget: u64,
    /// Atlas page size in texels.
    #[arg(long, default_value_t = 4096)]
    page_size: u32,
    /// Sample points per texel.
    #[arg(long, default_value_t = 4)]
    samples_per_texel: u32,
    /// texels (light-map atlas) or vertices (vertex colours).
    #[arg(long, value_enum, default_value_t = ModeArg::Texels)]
    mode: ModeArg,
    /// Per-vertex mode: subdivide triangles to this edge length (metres).
    #[arg(long)]
    max_edge: Option<f32>,
    /// absolute (A as defined) or relative (A / open value of the normal).
    #[arg(long, value_enum, default_value_t = OcclusionArg::Absolute)]
    occlusion: OcclusionArg,
    /// Write 16-bit PNG pages.
    #[arg(long)]
    png16: bool,
    /// occlusion (light map as occlusionTexture) or baked (also multiplied
    /// into the base colour of untextured surfaces, for every viewer).
    #[arg(long, value_enum, default_value_t = LookArg::Occlusion)]
    look: LookArg,
    /// Keep every facade image as its own material instead of re-packing
    /// the parts that polygons use onto shared atlas pages.
    #[arg(long)]
    no_facade_atlas: bool,
    /// Facade atlas: the finest facade texel kept, metres on the surface
    /// (finer photographs are averaged down by powers of two); default:
    /// the source's density.
    #[arg(long)]
    facade_texel: Option<f32>,
    /// Facade atlas page size in texels (a power of two).
    #[arg(long, default_value_t = 4096)]
    facade_page_size: u32,
    /// Facade atlas: mip levels that sample no neighbouring facade (the
    /// gutters and alignment grow as 2^levels).
    #[arg(long, default_value_t = 2)]
    facade_mip_levels: u32,
    /// Facade atlas pages as JPEG of this quality (1 to 100) instead of PNG.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=100))]
    facade_jpeg_quality: Option<u8>,
    #[command(flatten)]
    sky: SkyArgs,
    #[command(flatten)]
    visibility: VisibilityArgs,
    #[command(flatten)]
    read: ReadArgs,
}

impl BakeArgs {
    fn options(self, inputs: Vec<PathBuf>, output: Option<PathBuf>) -> BakeOptions {
        BakeOptions {
            inputs,
            output,
            read: self.read.options(),
            atlas: AtlasOptions {
                texel_size_m: self.texel_size,
                texel_budget: self.texel_budget,
                page_size: self.page_size,
                samples_per_texel: self.samples_per_texel,
                max_texels: self.read.max_texels(),
                ..AtlasOptions::default()
            },
            ao: self.sky.settings(true),
            mode: match self.mode {
                ModeArg::Texels => Mode::Texels,
                ModeArg::Vertices => Mode::Vertices,
            },
            max_edge_m: self.max_edge,
            occlusion: match self.occlusion {
                OcclusionArg::Absolute => Occlusion::Absolute,
                OcclusionArg::Relative => Occlusion::Relative,
            },
            png16: self.png16,
            look: match self.look {
                LookArg::Occlusion => LookChoice::Occlusion,
                LookArg::Baked => LookChoice::Baked,
            },
            visibility: self.visibility.choice(),
            sun: Default::default(),
            facade: (!self.no_facade_atlas).then(|| FacadeOptions {
                page_side: self.facade_page_size,
                mip_levels: self.facade_mip_levels,
                facade_texel_m: self.facade_texel,
                jpeg_quality: self.facade_jpeg_quality,
                ..FacadeOptions::default()
            }),
        }
    }
}

/// `skylit tiles`: the one-machine run, or one of its three steps.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct TilesCommand {
    #[command(subcommand)]
    step: Option<TilesStep>,
    #[command(flatten)]
    city: TilesArgs,
}

/// The steps of a tiles run on many machines (README, "Baking a country").
#[derive(Subcommand)]
enum TilesStep {
    /// Read the inputs once and write DIR/plan.json and the object store;
    /// prints "N jobs" on standard output.
    Plan(Box<TilesArgs>),
    /// Bake job K of DIR's plan (its tiles), keeping what an earlier run
    /// of it finished; writes only that job's files.
    Run {
        /// The tileset folder of `skylit tiles plan`.
        dir: PathBuf,
        /// The job, 0 to N-1; default: $SKYLIT_JOB, $JOB_COMPLETION_INDEX
        /// (Kubernetes Indexed Job) or $SLURM_ARRAY_TASK_ID (Slurm array).
        #[arg(long)]
        job: Option<usize>,
        /// Peak memory to stay under, e.g. 4G or 800M.
        #[arg(long, value_parser = parse_bytes)]
        memory_budget: Option<u64>,
        /// No progress bar.
        #[arg(short, long)]
        quiet: bool,
    },
    /// Check that every job of DIR's plan is done (else name those that
    /// are not and exit 1), then write tileset.json.
    Finish {
        /// The tileset folder.
        dir: PathBuf,
        /// Only print the jobs not done, one number a line on standard
        /// output (for a driver that resubmits them), and write nothing.
        #[arg(long)]
        missing: bool,
    },
}

/// `skylit bake --format`.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum FormatArg {
    /// Binary glTF with the light map as occlusion texture.
    Glb,
    /// The CityGML input with the light written back.
    Citygml,
    /// The CityJSON or CityJSONSeq input with the light written back.
    Cityjson,
}

/// Flags of `skylit tiles` and `skylit tiles plan`.
#[derive(clap::Args)]
struct TilesArgs {
    /// Model files that form one city (a folder's tiles, buildings and
    /// terrain, CityJSONSeq).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// The tileset folder (tileset.json, content/).
    #[arg(short, long, required = true)]
    output: Option<PathBuf>,
    /// Tiles baked at the same time (each bake uses every core; the
    /// one-machine run only).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Peak memory to stay under, e.g. 4G or 800M; default: half the machine's.
    #[arg(long, value_parser = parse_bytes)]
    memory_budget: Option<u64>,
    #[command(flatten)]
    planned: PlannedArgs,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
}

/// The flags that shape the tiles: recorded in plan.json, read back by
/// every job.
#[derive(clap::Args, Serialize, Deserialize)]
struct PlannedArgs {
    /// Leaf tile side in metres; default: split until a tile holds at most
    /// about 16 k triangles and half a 4096² light-map page.
    #[arg(long)]
    tile_size: Option<f64>,
    /// Occluders taken from around each tile, metres.
    #[arg(long)]
    halo: Option<f64>,
    /// Geoid model (GTX grid, e.g. /usr/share/proj/egm96_15.gtx): orthometric
    /// heights become ellipsoidal (h = H + N).
    #[arg(long)]
    geoid: Option<PathBuf>,
    /// Consecutive tiles in one job of the plan.
    #[arg(long, default_value_t = 1)]
    tiles_per_job: usize,
    #[command(flatten)]
    bake: BakeArgs,
}

impl PlannedArgs {
    /// The options of a run over `inputs` into `dir`, with these flags
    /// recorded for the jobs.
    fn options(
        mut self,
        inputs: Vec<PathBuf>,
        dir: PathBuf,
        jobs: usize,
        memory_budget: Option<u64>,
    ) -> Result<TilesOptions> {
        if let Some(g) = &self.geoid {
            // jobs elsewhere find it where the plan says
            self.geoid = Some(std::path::absolute(g).with_context(|| g.display().to_string())?);
        }
        let recorded = serde_json::to_value(&self).context("recording the options")?;
        Ok(TilesOptions {
            output_dir: dir,
            tile_size_m: self.tile_size,
            halo_m: self.halo,
            jobs,
            memory_budget,
            geoid: self.geoid,
            tiles_per_job: self.tiles_per_job,
            recorded,
            bake: self.bake.options(inputs, None),
        })
    }

    /// The options a plan recorded, for its jobs and its finish.
    fn of_plan(
        loaded: &skylit::tiles::jobs::LoadedPlan,
        memory_budget: Option<u64>,
    ) -> Result<TilesOptions> {
        let flags: PlannedArgs =
            serde_json::from_value(loaded.options.clone()).with_context(|| {
                format!(
                    "{}: its options are not those of this skylit",
                    loaded.dir.join(skylit::tiles::jobs::PLAN_FILE).display()
                )
            })?;
        flags.options(
            skylit::tiles::jobs::plan_inputs(loaded),
            loaded.dir.clone(),
            1,
            memory_budget,
        )
    }
}

/// The job to run: `--job`, else the first of $SKYLIT_JOB,
/// $JOB_COMPLETION_INDEX and $SLURM_ARRAY_TASK_ID that is set.
fn job_index(job: Option<usize>) -> Result<usize> {
    if let Some(k) = job {
        return Ok(k);
    }
    for var in ["SKYLIT_JOB", "JOB_COMPLETION_INDEX", "SLURM_ARRAY_TASK_ID"] {
        if let Ok(v) = std::env::var(var) {
            return v
                .trim()
                .parse()
                .with_context(|| format!("${var}={v:?} is not a job number"));
        }
    }
    anyhow::bail!(
        "which job? give --job K, or set SKYLIT_JOB, JOB_COMPLETION_INDEX or SLURM_ARRAY_TASK_ID"
    )
}

/// `800M`, `4G`, `1.5G` or plain bytes (`--memory-budget`).
fn parse_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let (num, unit) = match t.char_indices().find(|(_, c)| c.is_ascii_alphabetic()) {
        Some((i, _)) => (&t[..i], t[i..].to_ascii_uppercase()),
        None => (t, String::new()),
    };
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a size such as 800M or 4G"))?;
    let scale = match unit.trim_end_matches('B').trim_end_matches('I') {
        "" => 1.0,
        "K" => 1024.0,
        "M" => 1024.0 * 1024.0,
        "G" => 1024.0 * 1024.0 * 1024.0,
        _ => return Err(format!("'{s}': unit must be K, M or G")),
    };
    if !(v.is_finite() && v > 0.0) {
        return Err(format!("'{s}' must be more than 0"));
    }
    Ok((v * scale) as u64)
}

/// `x,y,z` as three numbers (`--eye`, `--target`).
fn parse_xyz(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("'{s}': {e}"))?;
    <[f64; 3]>::try_from(v).map_err(|_| format!("'{s}' is not x,y,z"))
}

/// `AZIMUTH,ELEVATION` in degrees (`--sun`), checked by the library.
fn parse_sun(s: &str) -> Result<skylit::render::Sun, String> {
    let (az, el) = s
        .split_once(',')
        .ok_or_else(|| format!("'{s}' is not AZIMUTH,ELEVATION"))?;
    let deg = |v: &str| v.trim().parse::<f32>().map_err(|e| format!("'{s}': {e}"));
    skylit::render::Sun::new(deg(az)?, deg(el)?).map_err(|e| e.to_string())
}

/// `WxH` in pixels (`--size`).
fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{s}' is not WxH"))?;
    let px = |v: &str| v.trim().parse::<u32>().map_err(|e| format!("'{s}': {e}"));
    Ok((px(w)?, px(h)?))
}

/// Flags of the sky and the sampling.
#[derive(clap::Args, Serialize, Deserialize)]
struct SkyArgs {
    /// Directions per point (per texel in bake).
    #[arg(long, default_value_t = 256)]
    rays: u32,
    /// Sky radiance model.
    #[arg(long, value_enum, default_value_t = SkyArg::Uniform)]
    sky: SkyArg,
    /// Each point its own directions (traced by the BVH; the default of
    /// probe) instead of global direction sets (the default of bake,
    /// render and view).
    #[arg(long, conflicts_with_all = ["global_directions", "direction_sets"])]
    per_point: bool,
    /// Global direction sets for every point (the default of bake, render
    /// and view): what the per-direction backends answer.
    #[arg(long)]
    global_directions: bool,
    /// Interleaved global sets, neighbouring texels seeing different ones
    /// (default 3; 1: one set for every point, which leaves stripes in
    /// street canyons).
    #[arg(long)]
    direction_sets: Option<u32>,
    /// Ignore occluders farther than this (metres).
    #[arg(long)]
    max_distance: Option<f32>,
}

impl SkyArgs {
    /// The settings, with global sets unless `--per-point` (or, where
    /// `global_by_default` is false, unless neither `--global-directions`
    /// nor `--direction-sets` asked for them).
    fn settings(&self, global_by_default: bool) -> AoSettings {
        let global = !self.per_point
            && (global_by_default || self.global_directions || self.direction_sets.is_some());
        AoSettings {
            sky: match self.sky {
                SkyArg::Uniform => Sky::Uniform,
                SkyArg::CieOvercast => Sky::CieOvercast,
            },
            sampling: if global {
                Sampling::Global {
                    directions: self.rays,
                    sets: self
                        .direction_sets
                        .unwrap_or(skylit::options::DirectionSets::DEFAULT),
                }
            } else {
                Sampling::PerPoint { rays: self.rays }
            },
            max_distance: self.max_distance,
        }
    }
}

/// Sun positions, sun hours and irradiation (probe, bake).
#[derive(clap::Args)]
struct SunArgs {
    /// Sun hours over a period of local standard time: DATE or
    /// START/END, ISO 8601 dates (whole days) or date-times
    /// (2026-06-21T06:00); adds a `sun_hours` column: hours in which the
    /// sun is up, in front of the surface and not blocked.
    #[arg(long, value_name = "PERIOD", value_parser = parse_period)]
    sun_hours: Option<skylit::sun::Period>,
    /// Time step of the sun's path (10m, 5min, 1h, 30s); each step's sun
    /// position is taken at its middle.
    #[arg(long, value_parser = parse_step, default_value = "10m")]
    step: skylit::sun::Step,
    /// Where the model stands (LAT,LON in degrees, WGS 84); default: its
    /// origin through its CRS.
    #[arg(long, value_name = "LAT,LON", value_parser = parse_location, allow_hyphen_values = true)]
    location: Option<skylit::sun::Location>,
    /// Offset of local standard time from UTC (±HH:MM, no daylight
    /// saving); default: UTC.
    #[arg(long, value_name = "±HH:MM", value_parser = parse_offset, allow_hyphen_values = true)]
    utc_offset: Option<skylit::sun::UtcOffset>,
    /// EnergyPlus weather file (EPW): adds direct_kwh_m2, diffuse_kwh_m2
    /// and global_kwh_m2 over its hours (the sun at each hour's middle;
    /// the diffuse sky by the Perez all-weather model on sky patches).
    #[arg(long, value_name = "FILE.epw")]
    weather: Option<PathBuf>,
    /// The weather hours to use: START/END (by month, day and time, as a
    /// typical year mixes years); default: the whole file.
    #[arg(long, value_name = "PERIOD", value_parser = parse_period)]
    period: Option<skylit::sun::Period>,
    /// Sky patches of the diffuse sky: tregenza (145, the default) or
    /// reinhart (577). Given to `bake`, each texel's visibility to every
    /// patch and to the cells of the year's sun is kept beside the GLB
    /// (`<stem>_sky_visibility.bin`) for `skylit relight`.
    #[arg(long, value_enum)]
    sky_patches: Option<SkyPatchesArg>,
    /// Sun positions binned into sky cells of about DEG degrees, each
    /// traced once along its centre (the hours' DNI × direction summed, so
    /// only shadows move, by at most about 0.73 DEG); 0 traces every position.
    /// Default: 1 for bake, 0 for probe.
    #[arg(long, value_name = "DEG")]
    sun_bin: Option<f64>,
    /// Ground albedo of the ground-reflected term (isotropic, unshaded; 0
    /// turns it off).
    #[arg(long, default_value_t = skylit::sun::DEFAULT_ALBEDO)]
    albedo: f64,
}

#[derive(Clone, Copy, ValueEnum)]
enum SkyPatchesArg {
    Tregenza,
    Reinhart,
}

impl SunArgs {
    /// The options of `bake`: sun cells by default, visibility kept with
    /// `--sky-patches`.
    fn bake_options(&self) -> skylit::sun::SunOptions {
        skylit::sun::SunOptions {
            sun_bin_deg: self
                .sun_bin
                .unwrap_or(skylit::sun::DEFAULT_BAKE_SUN_BIN_DEG),
            relightable: self.sky_patches.is_some(),
            ..self.options()
        }
    }

    fn options(&self) -> skylit::sun::SunOptions {
        skylit::sun::SunOptions {
            location: self.location,
            utc_offset: self.utc_offset,
            sun_hours: self.sun_hours,
            step: self.step,
            weather: self.weather.clone(),
            period: self.period,
            sky_patches: match self.sky_patches {
                None | Some(SkyPatchesArg::Tregenza) => skylit::sun::SkyPatches::Tregenza,
                Some(SkyPatchesArg::Reinhart) => skylit::sun::SkyPatches::Reinhart,
            },
            albedo: self.albedo,
            sun_bin_deg: self.sun_bin.unwrap_or(0.0),
            relightable: false,
        }
    }
}

fn parse_period(text: &str) -> Result<skylit::sun::Period, String> {
    skylit::sun::Period::parse(text).map_err(|e| e.to_string())
}

fn parse_step(text: &str) -> Result<skylit::sun::Step, String> {
    skylit::sun::Step::parse(text).map_err(|e| e.to_string())
}

fn parse_location(text: &str) -> Result<skylit::sun::Location, String> {
    skylit::sun::Location::parse(text).map_err(|e| e.to_string())
}

fn parse_offset(text: &str) -> Result<skylit::sun::UtcOffset, String> {
    skylit::sun::UtcOffset::parse(text).map_err(|e| e.to_string())
}

/// The visibility backend flag (bake and probe).
#[derive(clap::Args, Serialize, Deserialize)]
struct VisibilityArgs {
    /// Who answers "is the sky visible?": auto (chosen by the job; the
    /// summary says which and why), bvh (ray by ray), parallel (exact
    /// parallel projection per direction), depth-maps (the paper's depth
    /// images, approximate), gpu (depth images on the GPU; needs the gpu
    /// feature). The per-direction ones answer global direction sets.
    #[arg(long, value_enum, default_value_t = VisibilityArg::Auto)]
    visibility: VisibilityArg,
}

impl VisibilityArgs {
    fn choice(&self) -> VisibilityChoice {
        match self.visibility {
            VisibilityArg::Auto => VisibilityChoice::Auto,
            VisibilityArg::Bvh => VisibilityChoice::Bvh,
            VisibilityArg::Parallel => VisibilityChoice::Parallel,
            VisibilityArg::DepthMaps => VisibilityChoice::DepthMaps,
            VisibilityArg::Gpu => VisibilityChoice::Gpu,
        }
    }
}

#[derive(Clone, Copy, ValueEnum, Serialize, Deserialize)]
enum VisibilityArg {
    Auto,
    Bvh,
    Parallel,
    DepthMaps,
    Gpu,
}

#[derive(Clone, Copy, ValueEnum, Serialize, Deserialize)]
enum SkyArg {
    /// Uniform sky: the value is the sky view factor.
    Uniform,
    /// CIE standard overcast sky (L ∝ 1 + 2 cos θz).
    CieOvercast,
}

#[derive(Clone, Copy, ValueEnum, Serialize, Deserialize)]
enum ModeArg {
    Texels,
    Vertices,
}

#[derive(Clone, Copy, ValueEnum, Serialize, Deserialize)]
enum LookArg {
    Occlusion,
    Baked,
}

#[derive(Clone, Copy, ValueEnum, Serialize, Deserialize)]
enum OcclusionArg {
    Absolute,
    Relative,
}

/// Flags that choose what is read.
#[derive(clap::Args, Serialize, Deserialize)]
struct ReadArgs {
    /// Level of detail to use (e.g. 2 or 2.2); default: each object's highest.
    #[arg(long, value_parser = parse_lod)]
    lod: Option<Lod>,
    /// Appearance theme to use; default: the first theme in the file.
    #[arg(long)]
    theme: Option<String>,
    /// Raise or lower a memory cap (repeatable): text-mib (longest CityGML
    /// text or CityJSONSeq line, 128), document-mib (largest CityJSON
    /// document, 2048), texels (light-map texels per run, 268435456). The
    /// README lists what each bounds.
    #[arg(long = "limit", value_name = "NAME=N", value_parser = parse_limit)]
    limits: Vec<(Limit, u64)>,
    /// Exit with code 2 when the inputs have error-level diagnostics
    /// (truncated files, unusable geometry), after writing the outputs.
    #[arg(long)]
    strict: bool,
}

/// The caps `--limit` can set.
#[derive(Clone, Copy, PartialEq, Eq, Debug, Serialize, Deserialize)]
enum Limit {
    TextMib,
    DocumentMib,
    Texels,
}

fn parse_limit(s: &str) -> Result<(Limit, u64), String> {
    let usage = "expected NAME=N with NAME text-mib, document-mib or texels";
    let (name, value) = s.split_once('=').ok_or(usage)?;
    let limit = match name {
        "text-mib" => Limit::TextMib,
        "document-mib" => Limit::DocumentMib,
        "texels" => Limit::Texels,
        _ => return Err(format!("unknown limit '{name}'; {usage}")),
    };
    let n = value
        .parse::<u64>()
        .ok()
        .filter(|&n| n > 0)
        .ok_or_else(|| format!("'{value}' is not a positive whole number"))?;
    Ok((limit, n))
}

impl ReadArgs {
    fn options(&self) -> ReadOptions {
        let mut limits = skylit::ReadLimits::default();
        for &(limit, n) in &self.limits {
            let bytes = n.saturating_mul(skylit::MIB);
            match limit {
                Limit::TextMib => {
                    limits.max_text_bytes = bytes;
                    limits.max_line_bytes = bytes;
                }
                Limit::DocumentMib => limits.max_document_bytes = bytes,
                Limit::Texels => {}
            }
        }
        ReadOptions {
            lod: self.lod.map_or(LodChoice::Highest, LodChoice::Exact),
            theme: self.theme.clone(),
            limits,
        }
    }

    /// The atlas options' cap on texels: `--limit texels=N` or the default.
    fn max_texels(&self) -> u64 {
        self.limits
            .iter()
            .rev()
            .find(|(l, _)| *l == Limit::Texels)
            .map_or(AtlasOptions::default().max_texels, |&(_, n)| n)
    }
}

fn parse_lod(s: &str) -> Result<Lod, String> {
    Lod::parse(s).ok_or_else(|| format!("'{s}' is not a LoD (0 to 4, optionally with .1 to .9)"))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            if is_broken_pipe(&e) {
                return ExitCode::SUCCESS;
            }
            if e.chain()
                .any(|c| matches!(c.downcast_ref(), Some(skylit::Error::Cancelled)))
            {
                say("skylit: cancelled (Ctrl-C); no output written\n");
                return ExitCode::from(130);
            }
            say(&format!("skylit: {}\n", error_text(&e)));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes, each cause only where the text so far does not
/// already say it (library errors often print their source themselves).
fn error_text(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text.push_str(": ");
            text.push_str(&cause);
        }
    }
    text
}

/// Whether the run failed because standard output was closed (`| head`).
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// Writes `text` to standard output. A reader that has gone (`skylit info …
/// | head`) ends the run quietly with exit code 0, as ripgrep does.
fn print_out(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        r => r.context("writing to standard output"),
    }
}

/// Writes `text` to standard error with control characters escaped (names
/// read from input may hold ESC or BEL); a closed standard error is ignored.
pub(crate) fn say(text: &str) {
    use std::io::Write;
    let _ = std::io::stderr()
        .lock()
        .write_all(skylit::escape_for_terminal(text).as_bytes());
}

fn run(cli: Cli) -> Result<ExitCode> {
    if !matches!(
        cli.command,
        Command::View(_) | Command::Check(_) | Command::Info { .. }
    ) {
        // Ctrl-C: the library stops at its next stage, writes nothing, and
        // the run ends with "cancelled" (view has its own handler)
        ctrlc::set_handler(|| bar::CANCELLED.store(true, std::sync::atomic::Ordering::Relaxed))
            .context("installing the Ctrl-C handler")?;
    }
    match cli.command {
        Command::Info { files, json, read } => info(&files, json, &read.options(), read.strict),
        Command::Bake {
            files,
            output,
            format,
            light_theme,
            bake,
            sun,
            quiet,
        } => {
            let strict = bake.read.strict;
            let options = BakeOptions {
                sun: sun.bake_options(),
                ..bake.options(files, output)
            };
            let formats = skylit::bake::Formats {
                glb: format.contains(&FormatArg::Glb),
                citygml: format.contains(&FormatArg::Citygml),
                cityjson: format.contains(&FormatArg::Cityjson),
                theme: light_theme,
            };
            let progress = bar::Bar::new(quiet);
            let summary = skylit::bake::bake_to(&options, &formats, &progress)?;
            say(&skylit::bake::render_summary(&summary));
            Ok(strict_exit(strict, &summary.warnings))
        }
        Command::Tiles(tiles) => match (tiles.step, tiles.city) {
            (None, args) => {
                let strict = args.planned.bake.read.strict;
                let progress = bar::Bar::new(args.quiet);
                let output = args.output.context("--output DIR is needed")?;
                let options =
                    args.planned
                        .options(args.files, output, args.jobs, args.memory_budget)?;
                let summary = skylit::tiles::tiles(&options, &progress)?;
                say(&skylit::tiles::render_summary(&summary));
                if !summary.failed.is_empty() {
                    return Ok(ExitCode::from(2));
                }
                Ok(strict_exit(strict, &summary.warnings))
            }
            (Some(TilesStep::Plan(args)), _) => {
                let strict = args.planned.bake.read.strict;
                let progress = bar::Bar::new(args.quiet);
                let output = args.output.context("--output DIR is needed")?;
                let options =
                    args.planned
                        .options(args.files, output, args.jobs, args.memory_budget)?;
                let summary = skylit::tiles::jobs::plan(&options, &progress)?;
                say(&skylit::tiles::jobs::render_plan_summary(&summary));
                print_out(&format!("{} jobs\n", summary.jobs))?;
                Ok(strict_exit(strict, &summary.warnings))
            }
            (
                Some(TilesStep::Run {
                    dir,
                    job,
                    memory_budget,
                    quiet,
                }),
                _,
            ) => {
                let k = job_index(job)?;
                let loaded = skylit::tiles::jobs::read_plan(&dir)?;
                let options = PlannedArgs::of_plan(&loaded, memory_budget)?;
                let progress = bar::Bar::new(quiet);
                let summary = skylit::tiles::jobs::run_job(&loaded, k, &options, &progress)?;
                say(&skylit::tiles::jobs::render_job_summary(&summary));
                Ok(if summary.failed.is_empty() {
                    ExitCode::SUCCESS
                } else {
                    ExitCode::from(2)
                })
            }
            (Some(TilesStep::Finish { dir, missing }), _) => {
                let loaded = skylit::tiles::jobs::read_plan(&dir)?;
                if missing {
                    let jobs = skylit::tiles::jobs::missing_jobs(&loaded);
                    let text: String = jobs.keys().map(|k| format!("{k}\n")).collect();
                    print_out(&text)?;
                    return Ok(ExitCode::SUCCESS);
                }
                let options = PlannedArgs::of_plan(&loaded, None)?;
                let summary = skylit::tiles::jobs::finish(&loaded, &options, false)?;
                say(&skylit::tiles::render_summary(&summary));
                Ok(ExitCode::SUCCESS)
            }
        },
        Command::Probe {
            models,
            points,
            output,
            sky,
            visibility,
            sun,
            read,
            quiet,
        } => {
            let options = ProbeOptions {
                models,
                read: read.options(),
                ao: sky.settings(false),
                visibility: visibility.choice(),
                sun: sun.options(),
            };
            // the output checked before the work: a CSV, and none of the inputs
            let outputs = match &output {
                Some(path) => {
                    let mut outputs = skylit::output::OutputSet::new();
                    outputs.protect(
                        options
                            .models
                            .iter()
                            .chain([&points])
                            .chain(options.sun.weather.as_ref()),
                    )?;
                    outputs.check(path)?;
                    skylit::output::check_extension(path, &["csv"], "CSV")?;
                    Some((outputs, path))
                }
                None => None,
            };
            let progress = bar::Bar::new(quiet);
            let result = skylit::probe::probe(&options, &points, &progress)?;
            match outputs {
                Some((mut outputs, path)) => {
                    outputs.write(path, result.csv.as_bytes())?;
                    outputs.commit()?;
                }
                None => print_out(&result.csv)?,
            }
            let probe = &result.probe;
            if !quiet {
                for w in &probe.warnings {
                    say(&format!("skylit: {w}\n"));
                }
                say(&format!(
                    "skylit probe: {} points, {} triangles, {} rays in {:.2} s (visibility {})\n  time: {}\n",
                    probe.estimates.len(),
                    probe.triangles,
                    probe.rays,
                    result.seconds,
                    probe.visibility,
                    probe.stages.render()
                ));
                if let Some(sun) = &probe.sun {
                    say(&format!("  {}\n", sun.render()));
                }
            }
            Ok(strict_exit(read.strict, &probe.warnings))
        }
        Command::Relight {
            baked,
            weather,
            period,
            utc_offset,
            albedo,
            output,
        } => {
            let s = skylit::relight::relight(&skylit::relight::RelightOptions {
                baked,
                weather,
                period,
                utc_offset,
                albedo,
                output,
            })?;
            let mut text = format!(
                "skylit relight: {} texels, {} weather hours (GHI {:.1} kWh/m²){}, bake {}\n  time: read {:.2} s, relight {:.2} s, write {:.2} s\n",
                s.texels,
                s.hours,
                s.ghi_kwh,
                if s.strays > 0 {
                    format!(
                        "; {} hours of direct sun outside the kept sun cells, the nearest cell's shadow used",
                        s.strays
                    )
                } else {
                    String::new()
                },
                s.fingerprint,
                s.seconds[0],
                s.seconds[1],
                s.seconds[2]
            );
            for o in &s.outputs {
                text.push_str(&format!("  wrote {}\n", o.display()));
            }
            say(&text);
            Ok(ExitCode::SUCCESS)
        }
        Command::Check(args) => check::run(args),
        Command::View(args) => view::run(args),
        Command::Render {
            files,
            output,
            texel_size,
            eye,
            target,
            fov,
            size,
            top,
            no_ao,
            ao_only,
            compare,
            samples,
            sun,
            highlight,
            sky,
            read,
            quiet,
        } => {
            use skylit::render::{CameraChoice, Look, RenderOptions, RenderSettings};
            let options = RenderOptions {
                inputs: files,
                output,
                read: read.options(),
                atlas: AtlasOptions {
                    texel_size_m: texel_size,
                    max_texels: read.max_texels(),
                    texel_budget: skylit::pipeline::PREVIEW_TEXEL_BUDGET,
                    ..AtlasOptions::default()
                },
                ao: sky.settings(true),
                camera: match (eye, target) {
                    (Some(eye), Some(target)) => CameraChoice::LookAt { eye, target },
                    _ if top => CameraChoice::Top,
                    _ => CameraChoice::Oblique,
                },
                fov_deg: fov,
                width: size.0,
                height: size.1,
                settings: RenderSettings {
                    look: if no_ao {
                        Look::NoAo
                    } else if ao_only {
                        Look::AoOnly
                    } else {
                        Look::Ao
                    },
                    samples_per_pixel: samples,
                    sun,
                    ..RenderSettings::default()
                },
                compare,
                highlight,
            };
            let progress = bar::Bar::new(quiet);
            let summary = skylit::render::render(&options, &progress)?;
            if !quiet {
                say(&skylit::render::render_summary(&summary));
            }
            Ok(strict_exit(read.strict, &summary.warnings))
        }
    }
}

/// Exit code 2 under `--strict` when a warning line is an error-level
/// diagnostic (`diagnostic_lines` starts those with "error").
fn strict_exit(strict: bool, warnings: &[String]) -> ExitCode {
    if strict && warnings.iter().any(|w| w.starts_with("error ")) {
        say("skylit: --strict: the inputs have error-level diagnostics (listed above)\n");
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    }
}

fn info(files: &[PathBuf], json: bool, options: &ReadOptions, strict: bool) -> Result<ExitCode> {
    let mut reports = Vec::new();
    let mut failed = false;
    for file in files {
        match skylit::info::info_file(file, options) {
            Ok(r) => reports.push(r),
            Err(e) => {
                say(&format!("skylit: {e}\n"));
                failed = true;
            }
        }
    }
    if json {
        let doc = if files.len() == 1 {
            serde_json::to_value(reports.first())?
        } else {
            serde_json::json!({ "files": reports, "total": skylit::info::total(&reports) })
        };
        let mut text = serde_json::to_string_pretty(&doc).context("writing JSON")?;
        text.push('\n');
        print_out(&text)?;
    } else {
        // human-readable text: names from the file with control characters escaped
        let mut text = String::new();
        for r in &reports {
            text.push_str(&skylit::info::render_text(r));
        }
        if reports.len() > 1 {
            text.push_str(&skylit::info::render_text(&skylit::info::total(&reports)));
        }
        print_out(&skylit::escape_for_terminal(&text))?;
    }
    let errors = reports.iter().any(|r| {
        r.diagnostics
            .iter()
            .any(|d| d.level == skylit::Level::Error)
    });
    Ok(if failed {
        ExitCode::FAILURE
    } else if strict && errors {
        say("skylit: --strict: the inputs have error-level diagnostics (listed above)\n");
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}
