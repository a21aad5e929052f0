//! The skylit library: typed options in, pipeline runs, summaries out.
//!
//! The binary turns flags into the option types here and calls one function
//! per command; everything a test may want to call lives here, not in the
//! binary. Stages: `skylit_read` → `skylit_scene` → `skylit_atlas` →
//! `skylit_sky` / `skylit_visibility` → `skylit_bake` → `skylit_export`.
//!
//! - [`info`]: what a model file holds (`skylit info`).
//! - [`check`]: buildings against the terrain — floating, sunk, off the
//!   terrain, overlapping, duplicated, far away (`skylit check`).
//! - [`probe`]: sky view factor / AO at given points (`skylit probe`).
//! - [`pipeline`]: read → scene → BVH → atlas → light maps in memory, the
//!   steps `bake` and `render` share.
//! - [`bake`]: light maps and GLB (`skylit bake`).
//! - [`sun`]: sun hours at points: the model's place, the sun's path, a
//!   per-direction backend.
//! - [`relight`]: sun cells, each texel's kept sky visibility and `skylit
//!   relight`.
//! - [`render`]: PNG views with and without the light (`skylit render`).
//! - [`points`]: the probe points file.
//! - [`plausible`]: warnings about input that reads but is probably not
//!   what was meant (coordinates outside the CRS, inputs far apart).
//! - [`progress`]: how long work reports progress.
//! - [`options`], [`output`]: the inner crates' option types and output
//!   helpers, re-exported.

pub mod bake;
pub mod check;
pub mod info;
pub mod pipeline;
pub mod plausible;
pub mod points;
pub mod probe;
pub mod progress;
pub mod relight;
pub mod render;
pub mod sun;
pub mod tiles;
pub mod visibility;
pub mod writeback;

pub use skylit_read::{Level, Lod, LodChoice, ReadLimits, ReadOptions, MIB};

/// The option types of the inner crates that the library's own options
/// hold, so that a program embedding skylit (and the `skylit` binary)
/// needs no other crate to fill them in.
pub mod options {
    pub use skylit_atlas::{AtlasOptions, DEFAULT_TEXEL_BUDGET};
    pub use skylit_bake::ao::AoSettings;
    pub use skylit_facade::FacadeOptions;
    pub use skylit_sky::{DirectionSets, Sampling, Sky};
}

/// Writing results: the GLB encoder and the set of outputs that are
/// created as fresh temporary files and renamed together at the end.
pub mod output {
    pub use skylit_export::{check_extension, encode_glb, OutputSet};
}

/// Why a command failed as a whole.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An input could not be read at all.
    #[error(transparent)]
    Read {
        /// The reader's error, naming the file.
        source: skylit_read::ReadError,
    },
    /// The inputs could not be made into a scene.
    #[error(transparent)]
    Scene(#[from] skylit_scene::SceneError),
    /// The atlas could not be built.
    #[error(transparent)]
    Atlas(#[from] skylit_atlas::AtlasError),
    /// The facade atlas options are invalid or a page did not encode.
    #[error(transparent)]
    Facade(#[from] skylit_facade::FacadeError),
    /// The AO settings are invalid.
    #[error(transparent)]
    Ao(#[from] skylit_bake::ao::AoError),
    /// A per-direction backend job could not be made.
    #[error(transparent)]
    Job(#[from] skylit_visibility::directional::JobError),
    /// A sky could not be set up.
    #[error(transparent)]
    Sky(#[from] skylit_sky::SkyError),
    /// Writing the output failed.
    #[error(transparent)]
    Export(#[from] skylit_export::ExportError),
    /// The points file is malformed.
    #[error(transparent)]
    Points(#[from] points::PointsError),
    /// A point given to [`probe::probe_points`] cannot be probed.
    #[error(transparent)]
    Point(#[from] probe::PointError),
    /// Writing a file failed.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// An output file name that is not UTF-8 (glTF names its files in UTF-8).
    #[error("{}: output names must be UTF-8", path.display())]
    OutputName {
        /// The output asked for.
        path: std::path::PathBuf,
    },
    /// The caller's [`progress::Progress::cancelled`] asked to stop.
    #[error("cancelled")]
    Cancelled,
    /// No input file was given.
    #[error("no input files")]
    NoInputs,
    /// An option has a value the command cannot use.
    #[error("{option}: {reason}")]
    InvalidOption {
        /// The option as the command line spells it.
        option: &'static str,
        /// What is wrong with the value.
        reason: String,
    },
    /// A check report (`--highlight`) could not be read.
    #[error("{file}: not a skylit check report: {reason}")]
    BadReport {
        /// The file.
        file: String,
        /// What the JSON reader found.
        reason: String,
    },
    /// `--visibility gpu` cannot run: no `gpu` feature, or no usable adapter.
    #[error("--visibility gpu: {reason}")]
    GpuUnavailable {
        /// Why.
        reason: String,
    },
    /// `--max-distance` with a depth-image backend, which keeps only the
    /// nearest surface towards the sky per pixel and so cannot tell how far
    /// an occluder is.
    #[error("--max-distance cannot be honoured by --visibility {backend}: a depth image keeps only the surface nearest the sky, not how far it is; use --visibility parallel or bvh")]
    MaxDistanceUnsupported {
        /// The backend asked for (`depth-maps`, `gpu`).
        backend: &'static str,
    },
    /// An option is out of range or contradicts another.
    #[error("{what}")]
    BadOption {
        /// What is wrong, naming the option.
        what: String,
    },
    /// Another run is writing the tileset folder.
    #[error("{dir}: another skylit tiles run (process {pid}) is writing this folder; wait for it, or remove {dir}/.skylit/lock if that process is gone")]
    TilesetBusy {
        /// The tileset folder.
        dir: String,
        /// The other run's process id.
        pid: String,
    },
    /// Every tile of a tiles run failed.
    #[error("none of the {tiles} tiles could be baked; the first: {first}")]
    NoTileBaked {
        /// Tiles that failed.
        tiles: usize,
        /// The first failure.
        first: String,
    },
    /// `plan.json` is unreadable, of another version, or does not fit the
    /// options or the folder.
    #[error("{file}: {message}")]
    Plan {
        /// The plan file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// `skylit tiles finish` found jobs not done.
    #[error("{dir}: {missing} of {jobs} jobs not done (the first: job {first}); run them with skylit tiles run {dir} --job K, then finish again:\n  {list}")]
    JobsMissing {
        /// The tileset folder.
        dir: String,
        /// Jobs not done.
        missing: usize,
        /// Jobs of the plan.
        jobs: usize,
        /// The first job not done.
        first: usize,
        /// One line per job not done: its tiles and what each reported.
        list: String,
    },
    /// The tile plan's object store could not be read back.
    #[error("{file}: {message}")]
    Store {
        /// The store file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A tile could not be placed on the globe.
    #[error("tile {tile}: {message}")]
    Placement {
        /// The tile.
        tile: String,
        /// Why.
        message: String,
    },
    /// The model's CRS cannot be placed on the globe.
    #[error(transparent)]
    Crs(#[from] skylit_crs::CrsError),
    /// A sun or weather input cannot be used.
    #[error(transparent)]
    Sun(#[from] skylit_sun::SunError),
    /// Per-point directions asked of a per-direction backend, which
    /// answers global direction sets only.
    #[error("--visibility {backend} answers global direction sets, not per-point directions (--per-point needs --visibility bvh or auto)")]
    PerPointNeedsRays {
        /// The backend asked for.
        backend: &'static str,
    },
    /// The light could not be written back into the city model.
    #[error(transparent)]
    WriteBack(#[from] writeback::WriteBackError),
    /// The inputs hold no surface that gets light.
    #[error("{inputs}: no surface to bake (no roofs, walls, terrain or other outer surfaces)")]
    NothingToBake {
        /// The inputs.
        inputs: String,
    },
}

/// `text` made safe to print on a terminal: every control character but
/// line feed and tab (C0, DEL, C1; ESC and BEL among them) becomes a
/// `\u{..}` escape, so names read from a file (object ids, texture paths)
/// can neither move the cursor, clear the screen nor set the window title.
/// Every text the binary prints from input goes through it.
pub fn escape_for_terminal(text: &str) -> std::borrow::Cow<'_, str> {
    let unsafe_char = |c: char| c.is_control() && c != '\n' && c != '\t';
    if !text.chars().any(unsafe_char) {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if unsafe_char(c) {
            out.push_str(&format!("\\u{{{:x}}}", u32::from(c)));
        } else {
            out.push(c);
        }
    }
    std::borrow::Cow::Owned(out)
}

/// One line per diagnostic kind: `level kind ×count: first example`.
pub fn diagnostic_lines(diagnostics: &skylit_read::Diagnostics) -> Vec<String> {
    diagnostics
        .kinds()
        .map(|(kind, s)| {
            let first = s
                .examples
                .first()
                .map(|d| d.to_string())
                .unwrap_or_default();
            let level = format!("{:?}", s.level).to_lowercase();
            format!("{level} {kind} ×{}: {first}", s.count)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn issue_14_7_control_characters_are_escaped_for_the_terminal() {
        assert_eq!(escape_for_terminal("B-17\tok\n"), "B-17\tok\n");
        assert_eq!(
            escape_for_terminal("a\u{1b}]0;title\u{7}b\u{1b}[2J\u{9b}c\r\u{7f}"),
            "a\\u{1b}]0;title\\u{7}b\\u{1b}[2J\\u{9b}c\\u{d}\\u{7f}"
        );
        assert!(matches!(
            escape_for_terminal("plain"),
            std::borrow::Cow::Borrowed(_)
        ));
    }
}
