//! The skylit library: typed options in, pipeline runs, summaries out.
//!
//! The binary turns flags into the option types here and calls one function
//! per command; everything a test may want to call lives here, not in the
//! binary. Stages: `skylit_read` → `skylit_scene` → `skylit_atlas` →
//! `skylit_sky` / `skylit_visibility` → `skylit_bake` → `skylit_export`.
//!
//! - [`info`]: what a model file holds (`skylit info`).
//! - [`probe`]: sky view factor / AO at given points (`skylit probe`).
//! - [`pipeline`]: read → scene → BVH → atlas → light maps in memory, the
//!   steps `bake` and `render` share.
//! - [`bake`]: light maps and GLB (`skylit bake`).
//! - [`render`]: PNG views with and without the light (`skylit render`).
//! - [`points`]: the probe points file.
//! - [`progress`]: how long work reports progress.

pub mod bake;
pub mod info;
pub mod pipeline;
pub mod points;
pub mod probe;
pub mod progress;
pub mod render;
pub mod visibility;

pub use skylit_read::{Lod, LodChoice, ReadOptions};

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
    /// The AO settings are invalid.
    #[error(transparent)]
    Ao(#[from] skylit_bake::ao::AoError),
    /// A sky could not be set up.
    #[error(transparent)]
    Sky(#[from] skylit_sky::SkyError),
    /// Writing the output failed.
    #[error(transparent)]
    Export(#[from] skylit_export::ExportError),
    /// The points file is malformed.
    #[error(transparent)]
    Points(#[from] points::PointsError),
    /// Writing a file failed.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// No input file was given.
    #[error("no input files")]
    NoInputs,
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
    /// The inputs hold no surface that gets light.
    #[error("{inputs}: no surface to bake (no roofs, walls, terrain or other outer surfaces)")]
    NothingToBake {
        /// The inputs.
        inputs: String,
    },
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
