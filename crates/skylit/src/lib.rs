//! The skylit library: typed options in, pipeline runs, summaries out.
//!
//! The binary turns flags into the option types here and calls one function
//! per command; everything a test may want to call lives here, not in the
//! binary. Stages: `skylit_read` → `skylit_scene` → atlas → sky/visibility →
//! bake → export.

pub mod info;
pub mod points;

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
}
