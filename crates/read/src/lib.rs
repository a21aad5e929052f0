//! Reads CityGML (1.0, 2.0, 3.0) and CityJSON (1.0, 1.1, 2.0, CityJSONSeq)
//! into a stream of [`CityObject`]s with surfaces, polygons and appearances,
//! all coordinates f64 in the source CRS.
//!
//! In: a path (`.gml`, `.xml`, `.json`, `.jsonl`, any of them `.gz`, or a
//! `.zip` holding the model and its textures). Out: calls on a
//! [`ModelSink`], plus a [`ReadReport`] with [`Diagnostics`]. Readers stream:
//! one city object at a time is in memory, never the document tree.
//!
//! Map: [`read_path`] opens the input (`open`: plain, gzip, zip member;
//! format by name or first byte) and hands it to the CityGML reader
//! (`citygml`: a quick-xml event loop with an explicit frame stack) or the
//! CityJSON readers (`cityjson`). [`model`] holds the output types and the
//! sink, [`crs`] names reference systems, [`input`] checks texture paths,
//! [`diagnostics`] counts what was skipped or repaired.

mod citygml;
mod cityjson;
pub mod crs;
pub mod diagnostics;
pub mod input;
pub mod limits;
pub mod model;
mod open;

pub use crs::{Crs, CrsKind};
pub use diagnostics::{Diagnostic, Diagnostics, Level};
pub use limits::{ReadLimits, MIB};
pub use model::*;

use std::path::{Path, PathBuf};

/// What the caller wants from a read.
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    /// Which LoD to keep per object.
    pub lod: LodChoice,
    /// Appearance theme to apply; `None` takes the first theme the file uses.
    pub theme: Option<String>,
    /// Caps on text run and document sizes ([`ReadLimits`]).
    pub limits: ReadLimits,
}

/// What a successful read reports besides the model.
#[derive(Debug, Clone, Default)]
pub struct ReadReport {
    /// Everything the reader skipped, repaired or could not use.
    pub diagnostics: Diagnostics,
    /// Bytes of model text read (after decompression).
    pub bytes: u64,
    /// Appearance themes seen in the file.
    pub themes: Vec<String>,
}

/// Why a file could not be read at all.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The format is not one skylit reads.
    #[error("{file}: not a CityGML or CityJSON file ({reason})")]
    UnknownFormat {
        /// The file.
        file: PathBuf,
        /// What was found instead.
        reason: String,
    },
    /// A CityJSON version before 1.0.
    #[error("{file}: CityJSON version {version} is not supported; {hint}")]
    UnsupportedVersion {
        /// The file.
        file: PathBuf,
        /// The version found.
        version: String,
        /// How to upgrade the file.
        hint: String,
    },
    /// The document is broken before any object could be read.
    #[error("{file}:{line}:{column}: {message}")]
    Malformed {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: u32,
        /// 1-based column.
        column: u32,
        /// What is wrong.
        message: String,
    },
}

/// Reads one model file into `sink`.
///
/// The format comes from the name (`.gml`/`.xml` CityGML, `.json` CityJSON,
/// `.jsonl` CityJSONSeq, each optionally `.gz`; `.zip` holds one of them and
/// its textures) or, when the name tells nothing, from the first byte of the
/// text (`<` XML, `{` JSON).
pub fn read_path(
    path: &Path,
    options: &ReadOptions,
    sink: &mut dyn ModelSink,
) -> Result<ReadReport, ReadError> {
    read_input(&open::open_input(path)?, options, sink)
}

/// A fresh stream over a model file's text as the readers see it
/// (decompressed from `.gz`, the model member of a `.zip`), from its
/// first byte: byte offsets such as [`Polygon::source`] count in it.
pub fn open_text(path: &Path) -> Result<Box<dyn std::io::BufRead>, ReadError> {
    open::open_input(path)?
        .open()
        .map_err(|source| ReadError::Io {
            file: path.to_path_buf(),
            source,
        })
}

/// The format [`read_path`] would read `path` as (by name, else by its
/// first bytes), without reading it.
pub fn format_of(path: &Path) -> Result<Format, ReadError> {
    Ok(match open::open_input(path)?.kind {
        open::ModelKind::Gml => Format::CityGml,
        open::ModelKind::Json => Format::CityJson,
        open::ModelKind::JsonSeq => Format::CityJsonSeq,
    })
}

/// Reads model text held in memory into `sink`, as [`read_path`] reads a
/// plain file named `name` (its extension, else the first byte, tells the
/// format). Texture URIs resolve below `texture_dir`.
pub fn read_bytes(
    name: &str,
    bytes: &[u8],
    texture_dir: &Path,
    options: &ReadOptions,
    sink: &mut dyn ModelSink,
) -> Result<ReadReport, ReadError> {
    read_input(
        &open::memory_input(name, bytes, texture_dir)?,
        options,
        sink,
    )
}

fn read_input(
    input: &open::Input,
    options: &ReadOptions,
    sink: &mut dyn ModelSink,
) -> Result<ReadReport, ReadError> {
    match input.kind {
        open::ModelKind::Gml => citygml::read_citygml(input, options, sink),
        open::ModelKind::Json | open::ModelKind::JsonSeq => {
            let cap = if input.kind == open::ModelKind::Json {
                limits::Cap::Total(options.limits.max_document_bytes)
            } else {
                limits::Cap::Line(options.limits.max_line_bytes)
            };
            let mut stream = input.open_capped(cap).map_err(|source| ReadError::Io {
                file: PathBuf::from(&input.ctx.file),
                source,
            })?;
            if input.kind == open::ModelKind::Json {
                cityjson::read_cityjson(&mut stream, &input.ctx, options, sink)
            } else {
                cityjson::read_cityjson_seq(&mut stream, &input.ctx, options, sink)
            }
        }
    }
}
