//! Opening inputs: plain files, gzip streams (`.gz`) and zip archives
//! (`.zip`, the model is the first `.gml`/`.xml`/`.json`/`.jsonl` member and
//! textures are members beside it), and telling the format from the name or,
//! when the name says nothing, from the first bytes (`<` XML, `{` JSON).
//!
//! An [`Input`] can be opened more than once: the CityGML reader takes a
//! cheap first look at the text (which ids are referenced) before it reads.
//! Every stream is decompressed on the fly; nothing is unpacked to disk.

use std::fs::File;
use std::io::{self, BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use crate::input::InputContext;
use crate::ReadError;

/// The model formats an input can hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ModelKind {
    /// CityGML (XML).
    Gml,
    /// One CityJSON document.
    Json,
    /// CityJSONSeq, one JSON object a line.
    JsonSeq,
}

/// How the model text is stored.
#[derive(Debug, Clone)]
enum Storage {
    /// A plain file.
    File(PathBuf),
    /// A gzip file, decompressed while reading.
    Gzip(PathBuf),
    /// A member of a zip archive: where its data starts, how long it is and
    /// whether it is deflated.
    ZipMember {
        archive: PathBuf,
        data_start: u64,
        compressed_size: u64,
        deflated: bool,
    },
    /// Bytes in memory ([`crate::read_bytes`]).
    Memory(std::sync::Arc<[u8]>),
}

/// An opened input: its context (name, texture folder) and its format.
#[derive(Debug, Clone)]
pub(crate) struct Input {
    /// Name and texture base for the readers.
    pub ctx: InputContext,
    /// The format of the model text.
    pub kind: ModelKind,
    storage: Storage,
}

/// Buffer size of every stream: large enough that the XML reader seldom
/// waits for the next block.
const BUF_SIZE: usize = 256 * 1024;

impl Input {
    /// A fresh stream over the model text (decompressed), from its start.
    pub fn open(&self) -> io::Result<Box<dyn BufRead>> {
        Ok(match &self.storage {
            Storage::File(p) => Box::new(BufReader::with_capacity(BUF_SIZE, File::open(p)?)),
            Storage::Memory(bytes) => Box::new(io::Cursor::new(bytes.clone())),
            Storage::Gzip(p) => {
                let file = BufReader::with_capacity(BUF_SIZE, File::open(p)?);
                Box::new(BufReader::with_capacity(
                    BUF_SIZE,
                    flate2::bufread::MultiGzDecoder::new(file),
                ))
            }
            Storage::ZipMember {
                archive,
                data_start,
                compressed_size,
                deflated,
            } => {
                let mut file = File::open(archive)?;
                file.seek(SeekFrom::Start(*data_start))?;
                let raw = BufReader::with_capacity(BUF_SIZE, file.take(*compressed_size));
                if *deflated {
                    Box::new(BufReader::with_capacity(
                        BUF_SIZE,
                        flate2::bufread::DeflateDecoder::new(raw),
                    ))
                } else {
                    Box::new(raw)
                }
            }
        })
    }
}

impl Input {
    /// [`open`](Self::open) with a cap on the decompressed text
    /// ([`crate::limits`]).
    pub(crate) fn open_capped(&self, cap: crate::limits::Cap) -> io::Result<Box<dyn BufRead>> {
        Ok(Box::new(crate::limits::Capped::new(self.open()?, cap)))
    }
}

/// Opens `path`: decides the storage from the extension, finds the model in
/// a zip archive, and the format from the (inner) name or the first bytes.
pub(crate) fn open_input(path: &Path) -> Result<Input, ReadError> {
    let io_err = |source: io::Error| ReadError::Io {
        file: path.to_path_buf(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io_err)?;
    if !meta.is_file() {
        return Err(ReadError::UnknownFormat {
            file: path.to_path_buf(),
            reason: "not a file".into(),
        });
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();

    // choose the storage and the name that tells the format
    let (storage, ctx, inner_name) = if name.ends_with(".zip") || is_zip(path) {
        let (storage, ctx, member) = open_zip(path)?;
        (storage, ctx, member.to_ascii_lowercase())
    } else if let Some(stem) = name.strip_suffix(".gz") {
        (
            Storage::Gzip(path.to_path_buf()),
            InputContext::for_file(path),
            stem.to_string(),
        )
    } else if is_gzip(path) {
        (
            Storage::Gzip(path.to_path_buf()),
            InputContext::for_file(path),
            String::new(),
        )
    } else {
        (
            Storage::File(path.to_path_buf()),
            InputContext::for_file(path),
            name.clone(),
        )
    };

    with_kind(storage, ctx, &inner_name, path)
}

/// Model text in memory, named `name` (the extension tells the format, else
/// the first bytes); textures resolve below `base_dir`.
pub(crate) fn memory_input(name: &str, bytes: &[u8], base_dir: &Path) -> Result<Input, ReadError> {
    let ctx = InputContext {
        file: name.to_string(),
        base_dir: base_dir.to_path_buf(),
        zip: None,
        zip_members: Vec::new(),
    };
    let storage = Storage::Memory(bytes.into());
    with_kind(storage, ctx, &name.to_ascii_lowercase(), Path::new(name))
}

/// The input with its format: by name, else by the first meaningful byte.
fn with_kind(
    storage: Storage,
    ctx: InputContext,
    inner_name: &str,
    path: &Path,
) -> Result<Input, ReadError> {
    let io_err = |source: io::Error| ReadError::Io {
        file: path.to_path_buf(),
        source,
    };
    let by_name = if inner_name.ends_with(".gml") || inner_name.ends_with(".xml") {
        Some(ModelKind::Gml)
    } else if inner_name.ends_with(".jsonl") {
        Some(ModelKind::JsonSeq)
    } else if inner_name.ends_with(".json") {
        Some(ModelKind::Json)
    } else {
        None
    };
    let mut input = Input {
        ctx,
        kind: by_name.unwrap_or(ModelKind::Gml),
        storage,
    };
    if by_name.is_none() {
        input.kind = sniff(&input)
            .map_err(io_err)?
            .ok_or_else(|| ReadError::UnknownFormat {
                file: path.to_path_buf(),
                reason: "the text starts with neither '<' nor '{'".into(),
            })?;
    }
    Ok(input)
}

/// The format from the first byte after a BOM and whitespace.
fn sniff(input: &Input) -> io::Result<Option<ModelKind>> {
    let mut head = Vec::with_capacity(4096);
    input.open()?.take(4096).read_to_end(&mut head)?;
    let text = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&head);
    let first = text.iter().find(|b| !b.is_ascii_whitespace());
    Ok(match first {
        Some(b'<') => Some(ModelKind::Gml),
        Some(b'{') => {
            // CityJSONSeq: the first line is a whole object, the next starts another
            let is_seq = text
                .iter()
                .position(|&b| b == b'\n')
                .map(|nl| text[nl + 1..].iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'{'))
                .unwrap_or(false);
            Some(if is_seq {
                ModelKind::JsonSeq
            } else {
                ModelKind::Json
            })
        }
        _ => None,
    })
}

fn starts_with_magic(path: &Path, magic: &[u8]) -> bool {
    let mut head = [0u8; 4];
    File::open(path)
        .and_then(|mut f| f.read_exact(&mut head[..magic.len()]))
        .map(|_| &head[..magic.len()] == magic)
        .unwrap_or(false)
}

fn is_gzip(path: &Path) -> bool {
    starts_with_magic(path, &[0x1f, 0x8b])
}

fn is_zip(path: &Path) -> bool {
    starts_with_magic(path, b"PK\x03\x04")
}

/// Finds the model inside a zip archive (the first `.gml`, else `.xml`,
/// `.json`, `.jsonl` member in archive order) and sets up the context so
/// textures resolve to members beside it.
fn open_zip(path: &Path) -> Result<(Storage, InputContext, String), ReadError> {
    let bad = |reason: String| ReadError::UnknownFormat {
        file: path.to_path_buf(),
        reason,
    };
    let file = File::open(path).map_err(|source| ReadError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    let mut archive =
        zip::ZipArchive::new(BufReader::new(file)).map_err(|e| bad(format!("zip archive: {e}")))?;
    let members: Vec<String> = archive
        .file_names()
        .filter_map(|n| n.ok().map(|n| n.into_owned()))
        .collect();
    let pick = [".gml", ".xml", ".json", ".jsonl"].iter().find_map(|ext| {
        members.iter().position(|m| {
            let lower = m.to_ascii_lowercase();
            lower.ends_with(ext) && !lower.starts_with("__macosx/")
        })
    });
    let Some(index) = pick else {
        return Err(bad(
            "the zip archive holds no .gml, .xml or .json file".into()
        ));
    };
    let member_name = members[index].clone();
    let entry = archive
        .by_index_raw(index)
        .map_err(|e| bad(format!("zip member {member_name}: {e}")))?;
    let deflated = match entry.compression() {
        zip::CompressionMethod::Stored => false,
        zip::CompressionMethod::Deflated => true,
        other => {
            return Err(bad(format!(
                "zip member {member_name}: compression {other} not supported"
            )))
        }
    };
    let Some(data_start) = entry.data_start() else {
        return Err(bad(format!("zip member {member_name}: no data offset")));
    };
    let storage = Storage::ZipMember {
        archive: path.to_path_buf(),
        data_start,
        compressed_size: entry.compressed_size(),
        deflated,
    };
    drop(entry);
    let model_dir = member_name
        .rsplit_once('/')
        .map(|(dir, _)| dir.to_string())
        .unwrap_or_default();
    let mut ctx = InputContext::for_file(path);
    ctx.file = format!("{}!{}", path.display(), member_name);
    ctx.zip = Some((path.to_path_buf(), model_dir));
    ctx.zip_members = members;
    Ok((storage, ctx, member_name))
}
