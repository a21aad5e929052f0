//! Plan, job, finish: `skylit tiles` cut into commands that any engine
//! (Dask, a Kubernetes Indexed Job, a Slurm array, a shell loop) can call,
//! with no scheduler of skylit's own (ADR 0013).
//!
//! - [`plan()`] streams the inputs once, writes the object store
//!   (`.skylit/objects-<hash>.bin`) and `plan.json`: the inputs with their
//!   lengths, the options, a content hash of inputs and options, every
//!   stored object or piece (its store byte range, box and counts) and the
//!   leaf tiles (their squares, content and halo as indices into the
//!   objects), grouped into jobs of `tiles_per_job` consecutive tiles.
//! - [`run_job`] bakes the tiles of one job: it reads `plan.json`, the
//!   store and the inputs' texture files, and writes only its own tiles'
//!   GLBs and records (`content/…`, `.skylit/done/…`, on failure
//!   `.skylit/failed/…`), each atomically. A tile whose record matches and
//!   whose GLB is whole is kept, so a job run twice, or again after being
//!   killed, ends with the same bytes.
//! - [`finish`] checks that every job is done (a record of this plan, a
//!   GLB of the recorded length), names the jobs that are not, and writes
//!   `tileset.json`.
//!
//! Jobs read the spilled store in the tileset folder, not byte ranges of
//! the inputs: a CityGML object is only readable with its document's
//! context (namespaces, CRS, appearances that come later), the store holds
//! each object as the reader handed it on. Shared storage is therefore one
//! folder that every job sees (NFS, a mounted bucket), holding the inputs
//! where `plan.json` names them and the tileset folder.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};
use skylit_crs::{Geoid, Georef};
use skylit_read::Crs;
use skylit_scene::LocalFrame;

use super::plan::{self, Item, LeafLimits, Plan, PlanFile, PlanTile};
use super::{
    hex, release_free_memory, DoneRecord, FailedTile, Fnv, RunLock, TilesOptions, TilesSummary,
    WorkFile, DEFAULT_HALO_M, DEFAULT_TEXEL_M, LEAF_TEXELS, LEAF_TRIANGLES,
};
use crate::bake::BakeOptions;
use crate::progress::Progress;
use crate::Error;

/// The plan's file name in the tileset folder.
pub const PLAN_FILE: &str = "plan.json";

/// What `plan.json` says it is; a job refuses any other.
pub const PLAN_FORMAT: &str = "skylit-tiles-plan/1";

/// One input as the plan saw it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlanInput {
    /// The path, absolute (jobs on other machines see the same shared
    /// folder under the same path).
    pub path: PathBuf,
    /// Its length, bytes.
    pub bytes: u64,
}

/// `plan.json`: everything a job needs besides the store and the inputs.
/// Written compact and deterministic: the same inputs and options give
/// the same bytes, whatever the output folder.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlanDocument {
    /// [`PLAN_FORMAT`].
    pub format: String,
    /// The program that wrote it; a job of another version refuses it.
    pub generator: String,
    /// Content hash (FNV-1a 64) of the program version, the options and
    /// every input's bytes.
    pub hash: String,
    /// Hash of the typed options alone: a job checks that the options it
    /// read back from [`PlanDocument::options`] are the planned ones.
    pub options_hash: String,
    /// The options as the caller recorded them (the command line's flags),
    /// for jobs to read back; the library does not interpret them.
    pub options: serde_json::Value,
    /// Jobs: tiles `k * tiles_per_job ..` of [`PlanDocument::tiles`] are job `k`.
    pub jobs: usize,
    /// Consecutive tiles per job.
    pub tiles_per_job: usize,
    /// The inputs, in the order given.
    pub inputs: Vec<PlanInput>,
    /// Lines of what reading found (diagnostics), for the summary.
    pub warnings: Vec<String>,
    /// The object store, relative to the tileset folder.
    pub store: String,
    /// Its length, bytes.
    pub store_bytes: u64,
    /// The city frame's CRS.
    pub crs: Crs,
    /// The city frame's origin, source coordinates.
    pub origin: DVec3,
    /// Levels of the quadtree.
    pub levels: u32,
    /// Side of the root square, metres.
    pub root_side_m: f64,
    /// The root square's min corner, city frame metres.
    pub root_min: DVec2,
    /// The halo, metres.
    pub halo_m: f64,
    /// Objects read (not counting pieces).
    pub objects: u64,
    /// Appearance tables and headers of the inputs.
    pub files: Vec<PlanFile>,
    /// Every stored object or piece: its store byte range, box, counts.
    pub items: Vec<Item>,
    /// The leaves, in quadtree order; content and halo index `items`.
    pub tiles: Vec<PlanTile>,
}

/// A plan read back: the partition as the tiles need it, and the job
/// table.
#[derive(Debug)]
pub struct LoadedPlan {
    /// The tileset folder.
    pub dir: PathBuf,
    /// The partition (its store path resolved in `dir`).
    pub plan: Plan,
    /// [`PlanDocument::hash`].
    pub hash: String,
    /// [`PlanDocument::options_hash`].
    pub options_hash: String,
    /// [`PlanDocument::options`].
    pub options: serde_json::Value,
    /// Number of jobs.
    pub jobs: usize,
    /// Tiles per job.
    pub tiles_per_job: usize,
    /// [`PlanDocument::warnings`].
    pub warnings: Vec<String>,
    /// The plan file's length (for the summary).
    pub plan_bytes: u64,
}

impl LoadedPlan {
    /// The tiles of job `k` (indices into `plan.tiles`).
    pub fn job_tiles(&self, k: usize) -> std::ops::Range<usize> {
        let n = self.plan.tiles.len();
        (k * self.tiles_per_job).min(n)..((k + 1) * self.tiles_per_job).min(n)
    }

    /// The job that bakes tile `i`.
    pub fn job_of(&self, i: usize) -> usize {
        i / self.tiles_per_job.max(1)
    }
}

/// What `skylit tiles plan` did.
#[derive(Debug, Clone, Serialize)]
pub struct PlanSummary {
    /// `plan.json`.
    pub plan_file: String,
    /// Jobs.
    pub jobs: usize,
    /// Leaf tiles.
    pub tiles: usize,
    /// Tiles per job.
    pub tiles_per_job: usize,
    /// Objects read.
    pub objects: u64,
    /// Levels of the quadtree.
    pub levels: u32,
    /// The content hash of inputs and options.
    pub hash: String,
    /// Bytes of `plan.json` and of the object store.
    pub plan_bytes: u64,
    /// Bytes of the object store.
    pub store_bytes: u64,
    /// Seconds.
    pub seconds: f64,
    /// Peak resident memory, bytes (Linux).
    pub peak_memory_bytes: u64,
    /// Diagnostics lines.
    pub warnings: Vec<String>,
}

/// What one job did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct JobSummary {
    /// The job.
    pub job: usize,
    /// Jobs in the plan.
    pub jobs: usize,
    /// Its tiles.
    pub tiles: Vec<String>,
    /// Tiles kept from an earlier run of the job.
    pub kept: usize,
    /// Tiles baked now.
    pub baked: usize,
    /// Triangles, texels, rays baked now.
    pub triangles: u64,
    /// Texels baked now.
    pub texels: u64,
    /// Rays traced now.
    pub rays: u64,
    /// Tiles that failed.
    pub failed: Vec<FailedTile>,
    /// Seconds.
    pub seconds: f64,
    /// Peak resident memory, bytes (Linux).
    pub peak_memory_bytes: u64,
}

/// The bake options as every tile uses them: the city's one texel size.
pub(super) fn tile_bake_options(options: &TilesOptions) -> BakeOptions {
    let mut bake = options.bake.clone();
    bake.atlas.texel_size_m = Some(bake.atlas.texel_size_m.unwrap_or(DEFAULT_TEXEL_M));
    bake
}

/// Everything in the options that changes a byte of the output, as text.
fn options_fingerprint(options: &TilesOptions) -> String {
    format!(
        "{}|tile {:?}|halo {:?}|geoid {:?}|per job {}",
        super::bake_fingerprint(&tile_bake_options(options)),
        options.tile_size_m,
        options.halo_m.unwrap_or(DEFAULT_HALO_M),
        options.geoid,
        options.tiles_per_job.max(1),
    )
}

/// Hashes a file's bytes into `h`, streaming.
fn hash_file(h: &mut Fnv, path: &Path) -> Result<u64, Error> {
    let io = |source| Error::Io {
        file: path.display().to_string(),
        source,
    };
    let mut f = std::fs::File::open(path).map_err(io)?;
    let mut buf = vec![0u8; 1 << 20];
    let mut total = 0u64;
    loop {
        let n = f.read(&mut buf).map_err(io)?;
        if n == 0 {
            return Ok(total);
        }
        h.write(&buf[..n]);
        total += n as u64;
    }
}

/// The inputs as absolute paths, so that jobs started elsewhere find them.
fn absolute_inputs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, Error> {
    inputs
        .iter()
        .map(|p| {
            std::path::absolute(p).map_err(|source| Error::Io {
                file: p.display().to_string(),
                source,
            })
        })
        .collect()
}

/// `skylit tiles plan`: reads the inputs once, writes the object store and
/// `plan.json`, removes a `tileset.json` of an earlier plan. Holds the
/// folder's run lock meanwhile.
pub fn plan(options: &TilesOptions, progress: &dyn Progress) -> Result<PlanSummary, Error> {
    options.validate()?;
    let dir = &options.output_dir;
    std::fs::create_dir_all(dir.join(".skylit/done")).map_err(|source| Error::Io {
        file: dir.display().to_string(),
        source,
    })?;
    let _lock = RunLock::take(dir)?;
    plan_locked(options, progress)
}

/// [`plan()`] for a caller that holds the lock.
pub(super) fn plan_locked(
    options: &TilesOptions,
    progress: &dyn Progress,
) -> Result<PlanSummary, Error> {
    let t = Instant::now();
    let dir = &options.output_dir;
    let io = |file: &Path| {
        let file = file.display().to_string();
        move |source| Error::Io { file, source }
    };
    let inputs = absolute_inputs(&options.bake.inputs)?;
    let bake = tile_bake_options(options);
    let tileset_path = dir.join("tileset.json");
    if tileset_path.exists() {
        std::fs::remove_file(&tileset_path).map_err(io(&tileset_path))?;
    }

    // the content hash: program, options, every input's bytes
    let fingerprint = options_fingerprint(options);
    let options_hash = {
        let mut h = Fnv::default();
        h.write(fingerprint.as_bytes());
        hex(h.0)
    };
    let mut h = Fnv::default();
    h.write(concat!("skylit-tiles-plan 1 ", env!("CARGO_PKG_VERSION")).as_bytes());
    h.write(fingerprint.as_bytes());
    let mut plan_inputs = Vec::with_capacity(inputs.len());
    for path in &inputs {
        h.write(path.display().to_string().as_bytes());
        let bytes = hash_file(&mut h, path)?;
        h.write(&bytes.to_le_bytes());
        plan_inputs.push(PlanInput {
            path: path.clone(),
            bytes,
        });
    }
    if let Some(g) = &options.geoid {
        hash_file(&mut h, g)?;
    }
    let hash = hex(h.0);

    // the partition, into a fresh store renamed once complete
    let work = WorkFile::create(dir, "objects")?;
    let limits = LeafLimits {
        triangles: LEAF_TRIANGLES,
        texels: LEAF_TEXELS,
        texel_size_m: f64::from(bake.atlas.texel_size_m.unwrap_or(DEFAULT_TEXEL_M)),
        tile_size_m: options.tile_size_m,
    };
    let halo_m = options.halo_m.unwrap_or(DEFAULT_HALO_M);
    let plan = plan::partition(&inputs, &bake.read, &limits, halo_m, work.path(), progress)?;
    if plan.tiles.is_empty() {
        return Err(Error::NothingToBake {
            inputs: inputs
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    let store_name = format!(".skylit/objects-{hash}.bin");
    let store_path = dir.join(&store_name);
    work.persist(&store_path)?;
    let warnings: Vec<String> = crate::diagnostic_lines(&plan.diagnostics)
        .into_iter()
        .chain(crate::bake::ignored_options(&bake))
        .collect();
    let per_job = options.tiles_per_job.max(1);
    let mut files = plan.files;
    for f in &mut files {
        // a job builds each tile at its own origin: the envelope is not
        // needed, and an empty one (infinite corners) has no JSON form
        if let Some(h) = &mut f.header {
            if h.envelope
                .is_some_and(|e| !(e.min.is_finite() && e.max.is_finite()))
            {
                h.envelope = None;
            }
        }
    }
    let document = PlanDocument {
        format: PLAN_FORMAT.into(),
        generator: concat!("skylit ", env!("CARGO_PKG_VERSION")).into(),
        hash: hash.clone(),
        options_hash,
        options: options.recorded.clone(),
        jobs: plan.tiles.len().div_ceil(per_job),
        tiles_per_job: per_job,
        inputs: plan_inputs,
        warnings: warnings.clone(),
        store: store_name.clone(),
        store_bytes: plan.store_bytes,
        crs: plan.frame.crs.clone(),
        origin: plan.frame.origin,
        levels: plan.levels,
        root_side_m: plan.root_side_m,
        root_min: plan.root_min,
        halo_m: plan.halo_m,
        objects: plan.objects,
        files,
        items: plan.items,
        tiles: plan.tiles,
    };
    let summary_tiles = document.tiles.len();
    let plan_path = dir.join(PLAN_FILE);
    let mut out = skylit_export::OutputSet::new();
    out.protect(&inputs)?;
    let file = out.create(&plan_path)?;
    serde_json::to_writer(&mut *file, &document).map_err(skylit_export::ExportError::from)?;
    out.commit()?;
    let plan_bytes = std::fs::metadata(&plan_path).map_err(io(&plan_path))?.len();
    remove_other_stores(dir, &store_name);
    release_free_memory();
    Ok(PlanSummary {
        plan_file: plan_path.display().to_string(),
        jobs: document.jobs,
        tiles: summary_tiles,
        tiles_per_job: per_job,
        objects: document.objects,
        levels: document.levels,
        hash,
        plan_bytes,
        store_bytes: document.store_bytes,
        seconds: t.elapsed().as_secs_f64(),
        peak_memory_bytes: super::peak_memory_bytes(),
        warnings,
    })
}

/// Removes the stores of earlier plans (other hashes) from `.skylit/`.
fn remove_other_stores(dir: &Path, keep: &str) {
    let keep = Path::new(keep).file_name().map(|n| n.to_owned());
    let Ok(entries) = std::fs::read_dir(dir.join(".skylit")) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let s = name.to_string_lossy();
        if s.starts_with("objects-") && s.ends_with(".bin") && Some(&name) != keep.as_ref() {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Reads `DIR/plan.json` back, checking its format, version and store.
pub fn read_plan(dir: &Path) -> Result<LoadedPlan, Error> {
    let path = dir.join(PLAN_FILE);
    let bad = |message: String| Error::Plan {
        file: path.display().to_string(),
        message,
    };
    let bytes = std::fs::read(&path).map_err(|source| Error::Io {
        file: path.display().to_string(),
        source,
    })?;
    let doc: PlanDocument = serde_json::from_slice(&bytes)
        .map_err(|e| bad(format!("not a plan of skylit tiles plan: {e}")))?;
    if doc.format != PLAN_FORMAT {
        return Err(bad(format!(
            "format {:?}, expected {PLAN_FORMAT:?}",
            doc.format
        )));
    }
    let generator = concat!("skylit ", env!("CARGO_PKG_VERSION"));
    if doc.generator != generator {
        return Err(bad(format!(
            "written by {}, this is {generator}: plan again with this version",
            doc.generator
        )));
    }
    if doc.tiles_per_job == 0 || doc.jobs != doc.tiles.len().div_ceil(doc.tiles_per_job) {
        return Err(bad(format!(
            "{} jobs of {} tiles do not cover its {} tiles",
            doc.jobs,
            doc.tiles_per_job,
            doc.tiles.len()
        )));
    }
    let n = doc.items.len();
    if let Some(t) = doc
        .tiles
        .iter()
        .find(|t| t.content.iter().chain(&t.halo).any(|&i| i as usize >= n))
    {
        return Err(bad(format!(
            "tile {} names an object beyond its {n}",
            t.key
        )));
    }
    let store_rel = Path::new(&doc.store);
    if store_rel.is_absolute() || store_rel.components().any(|c| c.as_os_str() == "..") {
        return Err(bad(format!(
            "store {:?} is not inside the folder",
            doc.store
        )));
    }
    let store = dir.join(store_rel);
    let store_len = std::fs::metadata(&store)
        .map_err(|source| Error::Io {
            file: store.display().to_string(),
            source,
        })?
        .len();
    if store_len != doc.store_bytes {
        return Err(Error::Store {
            file: store.display().to_string(),
            message: format!(
                "{store_len} bytes, the plan wrote {}: plan again",
                doc.store_bytes
            ),
        });
    }
    let plan = Plan {
        frame: LocalFrame::new(doc.crs, doc.origin),
        files: doc.files,
        items: doc.items,
        tiles: doc.tiles,
        levels: doc.levels,
        root_side_m: doc.root_side_m,
        root_min: doc.root_min,
        halo_m: doc.halo_m,
        objects: doc.objects,
        diagnostics: skylit_read::Diagnostics::default(),
        store,
        store_bytes: doc.store_bytes,
    };
    Ok(LoadedPlan {
        dir: dir.to_path_buf(),
        plan,
        hash: doc.hash,
        options_hash: doc.options_hash,
        options: doc.options,
        jobs: doc.jobs,
        tiles_per_job: doc.tiles_per_job,
        warnings: doc.warnings,
        plan_bytes: bytes.len() as u64,
    })
}

/// The inputs of a plan, as [`TilesOptions::bake`]'s inputs.
pub fn plan_inputs(loaded: &LoadedPlan) -> Vec<PathBuf> {
    loaded.plan.files.iter().map(|f| f.path.clone()).collect()
}

/// Checks that `options` are the planned ones and opens the georeference.
pub(super) fn check_options(loaded: &LoadedPlan, options: &TilesOptions) -> Result<Georef, Error> {
    let mut h = Fnv::default();
    h.write(options_fingerprint(options).as_bytes());
    if hex(h.0) != loaded.options_hash {
        return Err(Error::Plan {
            file: loaded.dir.join(PLAN_FILE).display().to_string(),
            message: "the options read back differ from the planned ones".into(),
        });
    }
    let geoid = options
        .geoid
        .as_deref()
        .map(Geoid::from_gtx)
        .transpose()
        .map_err(skylit_crs::CrsError::from)?;
    Ok(Georef::new(&loaded.plan.frame.crs, geoid)?)
}

/// `skylit tiles run DIR --job K`: bakes the tiles of job `k`, keeping
/// those an earlier run finished. Writes only the job's own files.
pub fn run_job(
    loaded: &LoadedPlan,
    k: usize,
    options: &TilesOptions,
    progress: &dyn Progress,
) -> Result<JobSummary, Error> {
    let t = Instant::now();
    if k >= loaded.jobs {
        return Err(Error::BadOption {
            what: format!(
                "job {k}: the plan has jobs 0 to {}",
                loaded.jobs.saturating_sub(1)
            ),
        });
    }
    let georef = check_options(loaded, options)?;
    let bake = tile_bake_options(options);
    let plan = &loaded.plan;
    let range = loaded.job_tiles(k);
    let mut summary = JobSummary {
        job: k,
        jobs: loaded.jobs,
        tiles: plan.tiles[range.clone()]
            .iter()
            .map(|t| t.key.to_string())
            .collect(),
        ..JobSummary::default()
    };
    let budget = options.memory_budget.unwrap_or(u64::MAX);
    let gate = super::MemoryGate::new(budget);
    let kept = std::sync::atomic::AtomicUsize::new(0);
    let mut store = None;
    progress.stage("tiles", range.len() as u64);
    for (n, tile) in plan.tiles[range].iter().enumerate() {
        let ctx = super::TileRun {
            plan,
            bake: &bake,
            georef: &georef,
            dir: &loaded.dir,
            plan_hash: &loaded.hash,
            gate: &gate,
            kept: &kept,
        };
        match super::run_tile(&ctx, tile, &mut store) {
            Ok(Some(record)) => {
                summary.baked += 1;
                summary.triangles += record.triangles;
                summary.texels += record.texels;
                summary.rays += record.rays;
            }
            Ok(None) => {}
            Err(failed) => summary.failed.push(failed),
        }
        progress.set(n as u64 + 1);
    }
    progress.done();
    summary.kept = kept.into_inner();
    summary.seconds = t.elapsed().as_secs_f64();
    summary.peak_memory_bytes = super::peak_memory_bytes();
    Ok(summary)
}

/// A tile's record file.
pub(super) fn record_path(dir: &Path, tile: &PlanTile) -> PathBuf {
    dir.join(format!(
        ".skylit/done/{}-{}-{}.json",
        tile.key.level, tile.key.x, tile.key.y
    ))
}

/// A failed tile's report file.
pub(super) fn failed_path(dir: &Path, tile: &PlanTile) -> PathBuf {
    dir.join(format!(
        ".skylit/failed/{}-{}-{}.json",
        tile.key.level, tile.key.x, tile.key.y
    ))
}

/// The record of a finished tile of this plan whose GLB has the recorded
/// length (a cheap check: the job checks the GLB's hash before it keeps it).
fn finished_record(loaded: &LoadedPlan, tile: &PlanTile) -> Option<DoneRecord> {
    let record: DoneRecord =
        serde_json::from_slice(&std::fs::read(record_path(&loaded.dir, tile)).ok()?).ok()?;
    let glb = std::fs::metadata(loaded.dir.join(tile.key.content_uri())).ok()?;
    (record.plan == loaded.hash && glb.len() == record.glb_bytes).then_some(record)
}

/// The failure a job reported for `tile`, for this plan.
fn failure_of(loaded: &LoadedPlan, tile: &PlanTile) -> Option<FailedTile> {
    std::fs::read(failed_path(&loaded.dir, tile))
        .ok()
        .and_then(|b| serde_json::from_slice::<super::FailedRecord>(&b).ok())
        .filter(|r| r.plan == loaded.hash)
        .map(|r| r.failed)
}

/// A tile not done, for the list of missing jobs.
fn missing_line(tile: &PlanTile, failed: Option<&FailedTile>) -> String {
    match failed {
        Some(f) => format!(
            "tile {} failed: {} (objects {})",
            f.tile,
            f.error,
            f.objects.join(", ")
        ),
        None => format!("tile {} not baked", tile.key),
    }
}

/// The jobs not done (none of their tiles' records missing, of another
/// plan, or naming a GLB of another length), each with its tiles not done.
pub fn missing_jobs(loaded: &LoadedPlan) -> BTreeMap<usize, Vec<String>> {
    let mut missing: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    for (i, tile) in loaded.plan.tiles.iter().enumerate() {
        if finished_record(loaded, tile).is_none() {
            let failed = failure_of(loaded, tile);
            missing
                .entry(loaded.job_of(i))
                .or_default()
                .push(missing_line(tile, failed.as_ref()));
        }
    }
    missing
}

/// `skylit tiles finish DIR`: every job done, else [`Error::JobsMissing`]
/// naming them; then the tileset. With `partial` (the one-machine run) the
/// tileset holds what was baked and the failures are in the summary.
pub fn finish(
    loaded: &LoadedPlan,
    options: &TilesOptions,
    partial: bool,
) -> Result<TilesSummary, Error> {
    let t = Instant::now();
    let georef = check_options(loaded, options)?;
    let bake = tile_bake_options(options);
    let plan = &loaded.plan;
    let dir = &loaded.dir;
    let mut done = BTreeMap::new();
    let mut summary = TilesSummary {
        inputs: plan
            .files
            .iter()
            .map(|f| f.path.display().to_string())
            .collect(),
        output_dir: dir.display().to_string(),
        objects: plan.objects,
        tiles: plan.tiles.len(),
        levels: plan.levels,
        texel_size_m: bake.atlas.texel_size_m.unwrap_or(DEFAULT_TEXEL_M),
        halo_m: plan.halo_m,
        heights: georef.height_note(),
        warnings: loaded.warnings.clone(),
        ..TilesSummary::default()
    };
    let mut missing: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    for (i, tile) in plan.tiles.iter().enumerate() {
        match finished_record(loaded, tile) {
            Some(record) => {
                summary.triangles += record.triangles;
                summary.texels += record.texels;
                summary.rays += record.rays;
                summary.content_bytes += record.glb_bytes;
                done.insert(tile.key, record);
            }
            None => {
                let failed = failure_of(loaded, tile);
                missing
                    .entry(loaded.job_of(i))
                    .or_default()
                    .push(missing_line(tile, failed.as_ref()));
                summary.failed.extend(failed);
            }
        }
    }
    if !missing.is_empty() && !partial {
        const SHOWN: usize = 20;
        let mut list: Vec<String> = missing
            .iter()
            .take(SHOWN)
            .map(|(k, tiles)| format!("job {k}: {}", tiles.join("; ")))
            .collect();
        if missing.len() > SHOWN {
            list.push(format!("and {} more", missing.len() - SHOWN));
        }
        return Err(Error::JobsMissing {
            dir: dir.display().to_string(),
            missing: missing.len(),
            jobs: loaded.jobs,
            first: missing.keys().next().copied().unwrap_or(0),
            list: list.join("\n  "),
        });
    }
    if done.is_empty() {
        let first = summary.failed.first();
        return Err(Error::NoTileBaked {
            tiles: plan.tiles.len(),
            first: first
                .map(|f| format!("tile {}: {}", f.tile, f.error))
                .unwrap_or_default(),
        });
    }
    // every job's writes are over: what killed jobs left is removed
    super::remove_stale_temporaries(dir);
    let tileset = super::tileset_of(plan, &done, &bake, &georef);
    let json = serde_json::to_vec_pretty(&tileset).map_err(skylit_export::ExportError::from)?;
    let tileset_path = dir.join("tileset.json");
    skylit_export::write_atomic(&tileset_path, &json)?;
    summary.outputs.push(tileset_path.display().to_string());
    summary
        .seconds
        .insert("finish".into(), t.elapsed().as_secs_f64());
    summary.peak_memory_bytes = super::peak_memory_bytes();
    Ok(summary)
}

/// The job summary as text for the terminal.
pub fn render_job_summary(s: &JobSummary) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "skylit tiles run: job {} of {} (tiles {})",
        s.job,
        s.jobs,
        s.tiles.join(", ")
    );
    let _ = writeln!(
        out,
        "  tiles        {} baked, {} kept from an earlier run, {} failed",
        s.baked,
        s.kept,
        s.failed.len()
    );
    let _ = writeln!(
        out,
        "  bake         {} triangles, {} texels, {} rays",
        s.triangles, s.texels, s.rays
    );
    let _ = writeln!(
        out,
        "  time         {:.2} s; peak memory {:.0} MB",
        s.seconds,
        s.peak_memory_bytes as f64 / (1024.0 * 1024.0)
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
    out
}

/// The plan summary as text (the command prints "N jobs" on its own).
pub fn render_plan_summary(s: &PlanSummary) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(out, "skylit tiles plan");
    let _ = writeln!(
        out,
        "  plan         {} objects in {} tiles ({} levels), {} a job; hash {}",
        s.objects, s.tiles, s.levels, s.tiles_per_job, s.hash
    );
    let _ = writeln!(
        out,
        "  wrote        {} ({:.1} MB), object store {:.1} MB",
        s.plan_file,
        s.plan_bytes as f64 / 1e6,
        s.store_bytes as f64 / 1e6
    );
    let _ = writeln!(
        out,
        "  time         {:.2} s; peak memory {:.0} MB",
        s.seconds,
        s.peak_memory_bytes as f64 / (1024.0 * 1024.0)
    );
    for w in &s.warnings {
        let _ = writeln!(out, "  note         {w}");
    }
    out
}
