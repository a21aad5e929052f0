//! `skylit tiles`: a whole city baked tile by tile into 3D Tiles 1.1, in
//! memory bounded by the tile, not the city.
//!
//! Steps:
//! 1. [`plan::partition`] streams every input once into an object store and
//!    cuts the city into a quadtree of tiles (a building with its parts in
//!    exactly one tile, large ground objects in pieces by polygon).
//! 2. Each leaf tile is read back with the objects of its halo as
//!    occluders and baked by [`crate::bake::bake_scene`], the stage `skylit
//!    bake` runs (`tile`), placed on the globe through the CRS
//!    (`skylit_crs`), and written as `content/{level}/{x}/{y}.glb`
//!    atomically, with a record of what went into it in `.skylit/done/`.
//! 3. A run that finds a tile's record with the same inputs and options,
//!    and its GLB intact, keeps the tile: a killed run goes on where it
//!    stopped and ends with the same bytes.
//! 4. `tileset.json` joins the leaves under the quadtree's inner tiles.
//!
//! A tile that fails is reported with its objects and the others go on.
//! Output folder layout: `tileset.json`, `plan.json`, `content/`,
//! `.skylit/` (the object store, `done/`, `failed/`).
//!
//! The same steps run as separate commands, one job at a time on any
//! engine, in [`jobs`]: [`tiles`] is [`jobs::plan`], every job and
//! [`jobs::finish`] on one machine, and writes the same bytes.

pub mod jobs;
pub mod plan;
pub mod spill;
pub mod tile;

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use skylit_crs::Georef;
use skylit_export::tileset::{self, BoundingVolume, Content, Tile, Tileset, TilesetAsset};

use crate::bake::BakeOptions;
use crate::progress::{Progress, Quiet};
use crate::Error;
use plan::{Plan, PlanTile};

/// A tile's place in the quadtree: level 0 is the root; x grows east, y
/// north.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct TileKey {
    /// Depth below the root.
    pub level: u32,
    /// Column at that level.
    pub x: u32,
    /// Row at that level.
    pub y: u32,
}

impl fmt::Display for TileKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}/{}", self.level, self.x, self.y)
    }
}

impl TileKey {
    /// The content file, relative to the tileset.
    pub fn content_uri(&self) -> String {
        format!("content/{}/{}/{}.glb", self.level, self.x, self.y)
    }

    /// The parent's key (the root is its own parent).
    fn parent(&self) -> TileKey {
        if self.level == 0 {
            return *self;
        }
        TileKey {
            level: self.level - 1,
            x: self.x / 2,
            y: self.y / 2,
        }
    }
}

/// Texel size of tiles when none is given, metres: one size for the whole
/// city, so that neighbouring tiles match.
pub const DEFAULT_TEXEL_M: f32 = 0.5;

/// Halo when none is given, metres.
pub const DEFAULT_HALO_M: f64 = 150.0;

/// Triangles of a leaf's own objects at most (about 2 MB of geometry in
/// the GLB at ~120 bytes a triangle), unless one base cell holds more.
pub const LEAF_TRIANGLES: u64 = 16_384;

/// Texels of a leaf at most: half a 4096² page, so that charts and their
/// gutters fit one page.
pub const LEAF_TEXELS: u64 = 4096 * 4096 / 2;

/// Everything `skylit tiles` needs, typed.
#[derive(Debug, Clone)]
pub struct TilesOptions {
    /// The bake of each tile: inputs (the city's files), sky, atlas and
    /// look options as `skylit bake` takes them; `output` must be `None`.
    pub bake: BakeOptions,
    /// The tileset folder.
    pub output_dir: PathBuf,
    /// Leaf side, metres; `None`: leaves split by [`LEAF_TRIANGLES`] and
    /// [`LEAF_TEXELS`].
    pub tile_size_m: Option<f64>,
    /// Occluders taken from around each tile, metres; `None`: [`DEFAULT_HALO_M`].
    pub halo_m: Option<f64>,
    /// Tiles baked at the same time (each bake is itself parallel); 0 or 1: one.
    pub jobs: usize,
    /// Peak memory the run stays under, bytes; `None`: half the machine's.
    pub memory_budget: Option<u64>,
    /// A geoid model (GTX) that lifts orthometric heights to the ellipsoid.
    pub geoid: Option<PathBuf>,
    /// Consecutive tiles in one job of the plan; 0 or 1: one.
    pub tiles_per_job: usize,
    /// The options as the caller gave them (the command line records its
    /// flags), written into `plan.json` for the jobs to read back; the
    /// library does not read it.
    pub recorded: serde_json::Value,
}

impl TilesOptions {
    /// Checks the options before anything is read.
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |what: String| Error::BadOption { what };
        if self.bake.inputs.is_empty() {
            return Err(Error::NoInputs);
        }
        if self.bake.output.is_some() {
            return Err(bad(
                "a tileset is written to its folder, not to one output file".into(),
            ));
        }
        if let Some(t) = self.tile_size_m {
            if !(t.is_finite() && t >= plan::BASE_CELL_M) {
                return Err(bad(format!(
                    "tile size {t} m: needs at least {} m",
                    plan::BASE_CELL_M
                )));
            }
        }
        if let Some(h) = self.halo_m {
            if !(h.is_finite() && h >= 0.0) {
                return Err(bad(format!("halo {h} m: needs 0 m or more")));
            }
        }
        for input in &self.bake.inputs {
            let same = |a: &Path, b: &Path| matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y);
            if same(input, &self.output_dir) {
                return Err(bad(format!(
                    "{}: the tileset folder is one of the inputs",
                    self.output_dir.display()
                )));
            }
        }
        Ok(())
    }
}

/// A tile that could not be baked.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailedTile {
    /// The tile.
    pub tile: String,
    /// Ids of its objects (the first ones).
    pub objects: Vec<String>,
    /// What went wrong.
    pub error: String,
}

/// What a tiles run did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct TilesSummary {
    /// Input files.
    pub inputs: Vec<String>,
    /// The tileset folder.
    pub output_dir: String,
    /// City objects read.
    pub objects: u64,
    /// Leaf tiles.
    pub tiles: usize,
    /// Leaf tiles kept from an earlier run.
    pub tiles_kept: usize,
    /// Levels of the quadtree.
    pub levels: u32,
    /// Triangles baked (this run), texels, rays.
    pub triangles: u64,
    /// Texels baked (this run).
    pub texels: u64,
    /// Rays traced (this run).
    pub rays: u64,
    /// Texel size, metres.
    pub texel_size_m: f32,
    /// Halo, metres.
    pub halo_m: f64,
    /// Bytes of every tile's content.
    pub content_bytes: u64,
    /// How heights reach the ellipsoid.
    pub heights: String,
    /// Seconds: plan, tiles, total.
    pub seconds: BTreeMap<String, f64>,
    /// Peak resident memory of the process, bytes (Linux; 0 elsewhere).
    pub peak_memory_bytes: u64,
    /// The memory budget that was kept to, bytes.
    pub memory_budget_bytes: u64,
    /// Tiles that failed.
    pub failed: Vec<FailedTile>,
    /// Files written.
    pub outputs: Vec<String>,
    /// Diagnostics (counts per kind).
    pub warnings: Vec<String>,
}

/// What `.skylit/done/<tile>.json` records of a finished tile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct DoneRecord {
    /// The content hash of the plan it was baked for.
    plan: String,
    /// Hash of everything that went into the tile.
    inputs: String,
    /// Length and hash of the GLB written.
    glb_bytes: u64,
    glb_hash: String,
    /// The content's bounding region.
    region: [f64; 6],
    /// Size of the largest object, metres (for the parents' errors).
    largest_object_m: f64,
    /// Counts for the summary.
    objects: u64,
    triangles: u64,
    texels: u64,
    rays: u64,
}

/// A failed tile's report in `.skylit/failed/`, for the plan it ran for.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct FailedRecord {
    /// The content hash of the plan.
    plan: String,
    /// What failed.
    #[serde(flatten)]
    failed: FailedTile,
}

/// Runs `skylit tiles`: the plan, every job (`jobs` tiles at a time within
/// the memory budget) and the finish on this machine; the same bytes as
/// [`jobs::plan`], [`jobs::run_job`] for every job and [`jobs::finish`].
pub fn tiles(options: &TilesOptions, progress: &dyn Progress) -> Result<TilesSummary, Error> {
    let total = Instant::now();
    options.validate()?;
    let dir = &options.output_dir;
    std::fs::create_dir_all(dir.join(".skylit/done")).map_err(|source| Error::Io {
        file: dir.display().to_string(),
        source,
    })?;
    let _lock = RunLock::take(dir)?;

    // 1. the plan, written and read back as a job reads it
    let planned = jobs::plan_locked(options, progress)?;
    let loaded = jobs::read_plan(dir)?;
    let mut run_options = options.clone();
    run_options.bake.inputs = jobs::plan_inputs(&loaded);
    let georef = jobs::check_options(&loaded, &run_options)?;
    let bake = jobs::tile_bake_options(&run_options);
    let plan = &loaded.plan;

    // 2. the leaves, `jobs` at a time, within the memory budget
    let t = Instant::now();
    let budget = options.memory_budget.unwrap_or_else(default_memory_budget);
    let threads = options.jobs.max(1);
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    let kept = AtomicUsize::new(0);
    let gate = MemoryGate::new(budget);
    progress.stage("tiles", plan.tiles.len() as u64);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                let mut store = None;
                let ctx = TileRun {
                    plan,
                    bake: &bake,
                    georef: &georef,
                    dir,
                    plan_hash: &loaded.hash,
                    gate: &gate,
                    kept: &kept,
                };
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(tile) = plan.tiles.get(i) else {
                        break;
                    };
                    // a failure is on disk (`.skylit/failed/`) for the finish
                    let _ = run_tile(&ctx, tile, &mut store);
                    progress.set(finished.fetch_add(1, Ordering::Relaxed) as u64 + 1);
                }
            });
        }
    });
    progress.done();
    let tiles_s = t.elapsed().as_secs_f64();

    // 3. the tileset of what was baked
    let mut summary = jobs::finish(&loaded, &run_options, true)?;
    summary.tiles_kept = kept.load(Ordering::Relaxed);
    summary.memory_budget_bytes = budget;
    summary.seconds.insert("plan".into(), planned.seconds);
    summary.seconds.insert("tiles".into(), tiles_s);
    summary
        .seconds
        .insert("total".into(), total.elapsed().as_secs_f64());
    summary.peak_memory_bytes = peak_memory_bytes();
    Ok(summary)
}

/// What every tile of a run shares.
struct TileRun<'a> {
    plan: &'a Plan,
    bake: &'a BakeOptions,
    georef: &'a Georef,
    dir: &'a Path,
    plan_hash: &'a str,
    gate: &'a MemoryGate,
    kept: &'a AtomicUsize,
}

/// Bakes one leaf, or keeps it from an earlier run (then `Ok(None)`); a
/// failure is data, also written to `.skylit/failed/` for the finish.
fn run_tile(
    ctx: &TileRun<'_>,
    tile: &PlanTile,
    store: &mut Option<tile::Store>,
) -> Result<Option<DoneRecord>, FailedTile> {
    let TileRun {
        plan,
        bake,
        georef,
        dir,
        plan_hash,
        gate,
        kept,
    } = *ctx;
    let glb_path = dir.join(tile.key.content_uri());
    let record_path = jobs::record_path(dir, tile);
    let failed_path = jobs::failed_path(dir, tile);
    let mut attempt = || -> Result<Option<DoneRecord>, Error> {
        if store.is_none() {
            *store = Some(tile::Store::open(plan)?);
        }
        let store = store.as_mut().expect("opened above");
        let inputs = tile_hash(plan, tile, bake, georef, store)?;
        if let Some(mut record) = kept_record(&record_path, &glb_path, &inputs) {
            kept.fetch_add(1, Ordering::Relaxed);
            if record.plan != plan_hash {
                // the same tile in a new plan: its record says so
                record.plan = plan_hash.to_string();
                let json =
                    serde_json::to_vec_pretty(&record).map_err(skylit_export::ExportError::from)?;
                skylit_export::write_atomic(&record_path, &json)?;
            }
            return Ok(None);
        }
        let _memory = gate.enter(estimate_bytes(plan, tile, bake));
        let Some(loaded) = tile::load(plan, tile, store)? else {
            return Err(Error::NothingToBake {
                inputs: format!("tile {}", tile.key),
            });
        };
        let placed = tile::bake(tile, loaded, bake, georef, &Quiet)?;
        let glb = skylit_export::glb_from_document(&skylit_export::build_document(&placed.model)?)?;
        if let Some(parent) = glb_path.parent() {
            std::fs::create_dir_all(parent).map_err(|source| Error::Io {
                file: parent.display().to_string(),
                source,
            })?;
        }
        let record = DoneRecord {
            plan: plan_hash.to_string(),
            inputs,
            glb_bytes: glb.len() as u64,
            glb_hash: hex(fnv1a(&glb)),
            region: placed.region,
            largest_object_m: largest_object_m(plan, tile),
            objects: placed.summary.objects as u64,
            triangles: placed.summary.baked_triangles as u64,
            texels: placed.summary.texels,
            rays: placed.summary.rays,
        };
        let json = serde_json::to_vec_pretty(&record).map_err(skylit_export::ExportError::from)?;
        // the GLB, then its record: a record never names a GLB that is not there
        let mut outputs = skylit_export::OutputSet::new();
        outputs.protect(&bake.inputs)?;
        outputs.write(&glb_path, &glb)?;
        outputs.write(&record_path, &json)?;
        outputs.commit()?;
        Ok(Some(record))
    };
    let outcome = attempt();
    match outcome {
        Ok(record) => {
            if failed_path.exists() {
                let _ = std::fs::remove_file(&failed_path);
            }
            Ok(record)
        }
        Err(e) => {
            let failed = FailedTile {
                tile: tile.key.to_string(),
                objects: object_ids(plan, tile, store.as_mut(), 5),
                error: e.to_string(),
            };
            let record = FailedRecord {
                plan: plan_hash.to_string(),
                failed: failed.clone(),
            };
            if let Ok(json) = serde_json::to_vec_pretty(&record) {
                if let Some(parent) = failed_path.parent() {
                    let _ = std::fs::create_dir_all(parent);
                }
                let _ = skylit_export::write_atomic(&failed_path, &json);
            }
            Err(failed)
        }
    }
}

/// The record of an earlier run, when it was made from the same inputs
/// and its GLB is there, whole.
fn kept_record(record_path: &Path, glb_path: &Path, inputs: &str) -> Option<DoneRecord> {
    let record: DoneRecord = serde_json::from_slice(&std::fs::read(record_path).ok()?).ok()?;
    if record.inputs != inputs {
        return None;
    }
    let glb = std::fs::read(glb_path).ok()?;
    (glb.len() as u64 == record.glb_bytes && hex(fnv1a(&glb)) == record.glb_hash).then_some(record)
}

/// The ids of a tile's first objects, for reports.
fn object_ids(
    plan: &Plan,
    tile: &PlanTile,
    store: Option<&mut tile::Store>,
    n: usize,
) -> Vec<String> {
    let Some(store) = store else {
        return Vec::new();
    };
    tile.content
        .iter()
        .take(n)
        .map(|&i| {
            let span = plan.items[i as usize].span;
            match store.record(span) {
                Ok(spill::Record::Object(o)) => o.id,
                _ => format!(
                    "object {i} (store bytes {}..{}, damaged)",
                    span.offset,
                    span.offset + u64::from(span.len)
                ),
            }
        })
        .collect()
}

/// Every bake option that can change a byte of a tile, as text: shared by
/// the tile records' hashes and the plan's options fingerprint, so that an
/// option added to one is never missing from the other.
pub(crate) fn bake_fingerprint(bake: &BakeOptions) -> String {
    format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|facade {:?}|sun {:?}",
        bake.read,
        bake.atlas,
        bake.ao,
        bake.mode,
        bake.max_edge_m,
        bake.occlusion,
        bake.png16,
        bake.look,
        bake.visibility,
        bake.facade,
        bake.sun,
    )
}

/// Everything a tile's bytes depend on, hashed: the program, the bake
/// options, the tile's place and frame, the stored records of its content
/// and halo and the appearance tables and texture bytes they use.
fn tile_hash(
    plan: &Plan,
    tile: &PlanTile,
    bake: &BakeOptions,
    georef: &Georef,
    store: &mut tile::Store,
) -> Result<String, Error> {
    let mut h = Fnv::default();
    h.write(concat!("skylit-tiles 1 ", env!("CARGO_PKG_VERSION")).as_bytes());
    h.write(bake_fingerprint(bake).as_bytes());
    h.write(
        format!(
            "{}|{:?}|{:?}",
            tile.key,
            tile::tile_origin(plan, tile),
            georef
        )
        .as_bytes(),
    );
    let mut files = std::collections::BTreeSet::new();
    for (role, list) in [(b'c', &tile.content), (b'h', &tile.halo)] {
        for &i in list.iter() {
            let item = &plan.items[i as usize];
            files.insert(item.file);
            h.write(&[role]);
            h.write(&store.bytes(item.span)?);
            for &span in &item.late {
                h.write(&store.bytes(span)?);
            }
        }
    }
    for f in files {
        let file = &plan.files[f as usize];
        h.write(format!("{:?}{:?}", file.materials, file.textures).as_bytes());
        for t in &file.textures {
            if let Some(skylit_read::TextureLocation::File(p)) = &t.location {
                if let Ok(bytes) = std::fs::read(p) {
                    h.write(&bytes);
                }
            }
        }
    }
    Ok(hex(h.0))
}

/// The largest object of a tile: the longest side of its box, metres.
fn largest_object_m(plan: &Plan, tile: &PlanTile) -> f64 {
    tile.content
        .iter()
        .map(|&i| {
            let it = &plan.items[i as usize];
            let d = it.max - it.min;
            d.x.max(d.y).max(d.z)
        })
        .fold(0.0, f64::max)
}

/// The tileset: leaves with their content, inner tiles of the quadtree
/// above them without content. An inner tile's geometric error is what is
/// lost when it is drawn instead of its children: every object below it,
/// so the size of the largest one.
fn tileset_of(
    plan: &Plan,
    done: &BTreeMap<TileKey, DoneRecord>,
    bake: &BakeOptions,
    georef: &Georef,
) -> Tileset {
    // leaves, then every ancestor up to the root
    let mut nodes: BTreeMap<TileKey, Tile> = BTreeMap::new();
    let mut largest: BTreeMap<TileKey, f64> = BTreeMap::new();
    for tile in &plan.tiles {
        let Some(record) = done.get(&tile.key) else {
            continue;
        };
        let origin = georef
            .geodetic(tile::tile_origin(plan, tile))
            .map(|g| g.enu())
            .ok();
        let transform = origin.map(|enu| {
            let r = enu.rotation; // rows: east, north, up in ECEF
            let row = |k: usize| [r.x_axis[k], r.y_axis[k], r.z_axis[k]];
            tileset::frame_matrix(row(0), row(1), row(2), enu.origin_ecef.to_array())
        });
        nodes.insert(
            tile.key,
            Tile {
                bounding_volume: BoundingVolume {
                    region: record.region,
                },
                geometric_error: 0.0,
                refine: None,
                transform,
                content: Some(Content {
                    uri: tile.key.content_uri(),
                }),
                children: Vec::new(),
            },
        );
        largest.insert(tile.key, record.largest_object_m);
    }
    let mut level = plan.levels.saturating_sub(1);
    while level > 0 {
        let at_level: Vec<TileKey> = nodes.keys().filter(|k| k.level == level).copied().collect();
        for key in at_level {
            let child = nodes.remove(&key).expect("listed above");
            let child_largest = largest.get(&key).copied().unwrap_or(0.0);
            let parent = key.parent();
            let p = nodes.entry(parent).or_insert_with(|| Tile {
                bounding_volume: child.bounding_volume.clone(),
                geometric_error: 0.0,
                refine: None,
                transform: None,
                content: None,
                children: Vec::new(),
            });
            p.bounding_volume = p.bounding_volume.union(&child.bounding_volume);
            p.children.push(child);
            let l = largest.entry(parent).or_insert(0.0);
            *l = l.max(child_largest);
            p.geometric_error = *l;
        }
        level -= 1;
    }
    let mut root = nodes.into_values().next().expect("at least one tile");
    if root.content.is_some() && !root.children.is_empty() {
        unreachable!("a leaf has no children");
    }
    root.refine = Some("REPLACE".into());
    let geometric_error = largest
        .values()
        .copied()
        .fold(0.0, f64::max)
        .max(root.geometric_error);
    Tileset {
        asset: TilesetAsset {
            version: "1.1".into(),
            extras: Some(serde_json::json!({
                "skylit": {
                    "generator": concat!("skylit ", env!("CARGO_PKG_VERSION")),
                    "crs": plan.frame.crs.name,
                    "epsg": plan.frame.crs.epsg,
                    "heights": georef.height_note(),
                    "texel_size_m": bake.atlas.texel_size_m,
                    "halo_m": plan.halo_m,
                    "rays": bake.ao.sampling.rays(),
                    "sampling": crate::bake::sampling_name(bake.ao.sampling),
                    "direction_sets": match bake.ao.sampling {
                        skylit_sky::Sampling::Global { sets, .. } => Some(sets),
                        skylit_sky::Sampling::PerPoint { .. } => None,
                    },
                    "sky": bake.ao.sky.name(),
                    "occlusion": bake.occlusion.name(),
                    "look": bake.look.name(),
                    "mode": bake.mode.name(),
                }
            })),
        },
        geometric_error,
        root,
    }
}

/// Bytes a tile's bake is expected to need at most: per triangle (scene,
/// BVH, atlas) and per texel (light maps, samples, images), measured on the
/// bench city with headroom.
fn estimate_bytes(plan: &Plan, tile: &PlanTile, bake: &BakeOptions) -> u64 {
    const PER_TRIANGLE: u64 = 600;
    const PER_TEXEL: u64 = 48;
    let halo: u64 = tile
        .halo
        .iter()
        .map(|&i| u64::from(plan.items[i as usize].triangles))
        .sum();
    let area: f64 = tile
        .content
        .iter()
        .map(|&i| plan.items[i as usize].baked_area_m2)
        .sum();
    let t = f64::from(bake.atlas.texel_size_m.unwrap_or(DEFAULT_TEXEL_M)).max(1e-3);
    let texels = (area / (t * t)) as u64;
    (tile.triangles + halo) * PER_TRIANGLE + texels * PER_TEXEL
}

/// Half of the machine's memory (Linux `MemTotal`), else 4 GiB.
fn default_memory_budget() -> u64 {
    let total = std::fs::read_to_string("/proc/meminfo").ok().and_then(|s| {
        s.lines()
            .find(|l| l.starts_with("MemTotal:"))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
            .map(|kb| kb * 1024)
    });
    total.map_or(4 << 30, |t| t / 2)
}

/// Hands the memory the plan freed back to the system before the tiles are
/// baked. glibc keeps freed memory in the arena of the thread that freed it
/// and the bakes allocate in their worker threads' arenas, so without this
/// the plan's passing peak (the reader's buffers, the grouping) stays
/// resident beside every tile: for 100 k buildings a peak of 140 MB where
/// one malloc arena gives 96 MB (docs/bench/2026-12-21-tiles-city-scale.md). The workspace's one
/// `unsafe` (ADR 0009).
#[allow(unsafe_code)]
fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim takes no pointers and only returns free pages.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// Peak resident memory of this process (Linux `VmHWM`), bytes.
pub fn peak_memory_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

/// Lets tiles run together while their estimated memory fits the budget;
/// one tile always runs, however large.
struct MemoryGate {
    budget: u64,
    in_use: Mutex<u64>,
    freed: std::sync::Condvar,
}

/// A tile's share of the budget, returned when dropped.
struct MemoryShare<'a> {
    gate: &'a MemoryGate,
    bytes: u64,
}

impl MemoryGate {
    fn new(budget: u64) -> MemoryGate {
        MemoryGate {
            budget,
            in_use: Mutex::new(0),
            freed: std::sync::Condvar::new(),
        }
    }

    fn enter(&self, bytes: u64) -> MemoryShare<'_> {
        let mut in_use = self.in_use.lock().expect("no panics while held");
        while *in_use > 0 && *in_use + bytes > self.budget {
            in_use = self.freed.wait(in_use).expect("no panics while held");
        }
        *in_use += bytes;
        MemoryShare { gate: self, bytes }
    }
}

impl Drop for MemoryShare<'_> {
    fn drop(&mut self) {
        if let Ok(mut in_use) = self.gate.in_use.lock() {
            *in_use = in_use.saturating_sub(self.bytes);
        }
        self.gate.freed.notify_all();
    }
}

/// One run at a time writes a tileset folder: `.skylit/lock` holds the
/// writer's process id. The lock of a process that is gone (killed) is
/// taken over, and the temporary files that process left are removed.
struct RunLock {
    path: PathBuf,
}

impl RunLock {
    fn take(dir: &Path) -> Result<RunLock, Error> {
        let path = dir.join(".skylit/lock");
        let io = |source| Error::Io {
            file: path.display().to_string(),
            source,
        };
        loop {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    use std::io::Write;
                    write!(f, "{}", std::process::id()).map_err(io)?;
                    return Ok(RunLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let pid = std::fs::read_to_string(&path).unwrap_or_default();
                    let pid = pid.trim();
                    if process_alive(pid) {
                        return Err(Error::TilesetBusy {
                            dir: dir.display().to_string(),
                            pid: pid.to_string(),
                        });
                    }
                    remove_stale_temporaries(dir);
                    std::fs::remove_file(&path).map_err(io)?;
                }
                Err(e) => return Err(io(e)),
            }
        }
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Whether the process of a lock runs (Linux: `/proc/<pid>`; elsewhere a
/// lock is taken as held, and the message says to remove it).
fn process_alive(pid: &str) -> bool {
    if pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return false;
    }
    if Path::new("/proc/self").exists() {
        return Path::new("/proc").join(pid).exists();
    }
    true
}

/// Removes what a killed run left: temporary outputs (`.<name>.<random>.tmp`)
/// and object stores (`.skylit/objects-*.tmp`) in the tileset's folders.
fn remove_stale_temporaries(dir: &Path) {
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            let Ok(kind) = e.file_type() else {
                continue;
            };
            if kind.is_dir() {
                stack.push(p);
            } else if kind.is_file()
                && name.ends_with(".tmp")
                && (name.starts_with('.') || name.starts_with("objects-"))
            {
                let _ = std::fs::remove_file(&p);
            }
        }
    }
}

/// A work file in the output folder with a fresh name, removed when dropped.
struct WorkFile {
    path: PathBuf,
}

impl WorkFile {
    fn create(dir: &Path, what: &str) -> Result<WorkFile, Error> {
        let work = dir.join(".skylit");
        for n in 0u32.. {
            let path = work.join(format!("{what}-{}-{n}.tmp", std::process::id()));
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(_) => return Ok(WorkFile { path }),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(source) => {
                    return Err(Error::Io {
                        file: path.display().to_string(),
                        source,
                    })
                }
            }
        }
        unreachable!("u32 names run out only after 4 G files")
    }

    fn path(&self) -> &Path {
        &self.path
    }

    /// Syncs the file and renames it to `to`: it is kept.
    fn persist(mut self, to: &Path) -> Result<(), Error> {
        let io = |file: &Path| {
            let file = file.display().to_string();
            move |source| Error::Io { file, source }
        };
        std::fs::File::open(&self.path)
            .and_then(|f| f.sync_all())
            .map_err(io(&self.path))?;
        std::fs::rename(&self.path, to).map_err(io(to))?;
        self.path = PathBuf::new();
        Ok(())
    }
}

impl Drop for WorkFile {
    fn drop(&mut self) {
        if self.path.as_os_str().is_empty() {
            return; // persisted
        }
        let _ = std::fs::remove_file(&self.path);
    }
}

/// FNV-1a, 64 bits: detects changed inputs and damaged outputs (not an
/// adversary's collisions).
#[derive(Debug)]
struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h = Fnv::default();
    h.write(bytes);
    h.0
}

fn hex(v: u64) -> String {
    format!("{v:016x}")
}

/// The summary as text for the terminal.
pub fn render_summary(s: &TilesSummary) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let secs = |k: &str| s.seconds.get(k).copied().unwrap_or(0.0);
    let mb = |b: u64| b as f64 / (1024.0 * 1024.0);
    let _ = writeln!(out, "skylit tiles");
    let _ = writeln!(out, "  input        {}", s.inputs.join(", "));
    let _ = writeln!(
        out,
        "  city         {} objects in {} tiles ({} levels), {} kept from an earlier run",
        s.objects, s.tiles, s.levels, s.tiles_kept
    );
    let _ = writeln!(
        out,
        "  bake         {} triangles, {} texels of {:.3} m, {} rays; halo {:.0} m",
        s.triangles, s.texels, s.texel_size_m, s.rays, s.halo_m
    );
    let _ = writeln!(out, "  heights      {}", s.heights);
    let _ = writeln!(
        out,
        "  time         {:.2} s total: plan {:.2}, tiles {:.2}",
        secs("total"),
        secs("plan"),
        secs("tiles")
    );
    let _ = writeln!(
        out,
        "  memory       peak {:.0} MB (budget {:.0} MB); content {:.1} MB",
        mb(s.peak_memory_bytes),
        mb(s.memory_budget_bytes),
        mb(s.content_bytes)
    );
    for f in &s.failed {
        let _ = writeln!(
            out,
            "  failed       tile {} ({}): {}",
            f.tile,
            f.objects.join(", "),
            f.error
        );
    }
    for o in &s.outputs {
        let _ = writeln!(out, "  wrote        {o}");
    }
    for w in &s.warnings {
        let _ = writeln!(out, "  note         {w}");
    }
    out
}
