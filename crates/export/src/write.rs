//! Files on disk. Every output goes through an [`OutputSet`]: a set of files
//! that appear together or not at all.
//!
//! - Each file is written to a fresh, exclusively created temporary file in
//!   its target folder (`tempfile`: a random name opened with `O_EXCL`, never
//!   a fixed `<name>.tmp`), so a symlink planted there is never followed and
//!   two runs writing the same output never share a temporary file.
//! - [`OutputSet::commit`] syncs every file, then renames them over their
//!   targets in the order they were created, then syncs each target folder.
//!   Until then nothing is visible; on an error, or when the set is dropped
//!   without a commit, the temporary files are removed. Each rename is
//!   atomic, the set's renames follow each other: a kill between two of them
//!   leaves the earlier ones done, so callers create their main file (the
//!   GLB, the tileset) last.
//! - An output that is one of the inputs given to [`OutputSet::protect`]
//!   (the same canonical path or the same file, hard links included), or an
//!   existing folder, or a name ending in `/`, is refused before anything is
//!   written.
//!
//! Names given by callers for files beside a document are checked to stay
//! inside the output folder ([`path_inside`]).

use std::ffi::OsString;
use std::fs;
use std::io::{self, BufWriter, Write};
use std::path::{Component, Path, PathBuf};

use tempfile::NamedTempFile;

use crate::encode::{build, uri_escape, ImagePlacement};
use crate::glb::glb_from_document;
use crate::{ExportError, ExportModel};

/// Output files that appear together or not at all (see the module doc).
///
/// ```no_run
/// # fn main() -> Result<(), skylit_export::ExportError> {
/// use std::io::Write;
/// let mut outputs = skylit_export::OutputSet::new();
/// outputs.protect(["city.gml"])?;
/// outputs.write("out/page_0.png".as_ref(), b"...")?;
/// writeln!(outputs.create("out/city.glb".as_ref())?, "...").map_err(|source| {
///     skylit_export::ExportError::Io { path: "out/city.glb".into(), source }
/// })?;
/// let written = outputs.commit()?; // both files appear now, page first
/// # Ok(()) }
/// ```
#[derive(Debug, Default)]
pub struct OutputSet {
    inputs: Vec<Protected>,
    files: Vec<OutputFile>,
}

/// An input that no output may replace.
#[derive(Debug)]
struct Protected {
    path: PathBuf,
    canonical: Option<PathBuf>,
    identity: Option<(u64, u64)>,
}

/// One file of an [`OutputSet`] being written: a buffered temporary file in
/// the target's folder. Write to it with [`std::io::Write`].
#[derive(Debug)]
pub struct OutputFile {
    target: PathBuf,
    file: BufWriter<NamedTempFile>,
}

impl OutputFile {
    /// The path the file will have after [`OutputSet::commit`].
    pub fn target(&self) -> &Path {
        &self.target
    }
}

impl Write for OutputFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file.write(buf)
    }
    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.file.write_all(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

impl OutputSet {
    /// An empty set.
    pub fn new() -> OutputSet {
        OutputSet::default()
    }

    /// Inputs that no output of this set may replace: each is compared by
    /// canonical path and by file identity (device and inode). Inputs that
    /// do not exist are remembered by path only.
    pub fn protect<P: AsRef<Path>>(
        &mut self,
        inputs: impl IntoIterator<Item = P>,
    ) -> Result<(), ExportError> {
        for input in inputs {
            let path = input.as_ref();
            self.inputs.push(Protected {
                path: path.to_path_buf(),
                canonical: fs::canonicalize(path).ok(),
                identity: fs::metadata(path).ok().and_then(|m| identity(&m)),
            });
        }
        Ok(())
    }

    /// Whether `path` may become an output of this set: it names a file (not
    /// an existing folder, no trailing `/`), is none of the protected inputs
    /// and is not already in the set. [`create`](Self::create) checks the
    /// same; call this early to fail before long work.
    pub fn check(&self, path: &Path) -> Result<(), ExportError> {
        let bytes = path.as_os_str().as_encoded_bytes();
        if path.file_name().is_none() || bytes.ends_with(b"/") || bytes.ends_with(b"/.") {
            return Err(ExportError::OutputIsFolder {
                path: path.to_path_buf(),
            });
        }
        let meta = fs::metadata(path).ok();
        if meta.as_ref().is_some_and(fs::Metadata::is_dir) {
            return Err(ExportError::OutputIsFolder {
                path: path.to_path_buf(),
            });
        }
        let here = resolved(path);
        let id = meta.as_ref().and_then(identity);
        for input in &self.inputs {
            let same_file = id.is_some() && id == input.identity;
            let same_path = input
                .canonical
                .as_ref()
                .map_or(input.path == path, |c| *c == here);
            if same_file || same_path {
                return Err(ExportError::OutputIsInput {
                    output: path.to_path_buf(),
                    input: input.path.clone(),
                });
            }
        }
        if self.files.iter().any(|f| resolved(&f.target) == here) {
            return Err(ExportError::BadOutputName {
                name: path.display().to_string(),
                reason: "is already used by another output file",
            });
        }
        Ok(())
    }

    /// Starts the output `path`: checks it ([`check`](Self::check)), creates
    /// its folder if missing, and opens a fresh temporary file beside it.
    pub fn create(&mut self, path: &Path) -> Result<&mut OutputFile, ExportError> {
        self.check(path)?;
        let io = |source| ExportError::Io {
            path: path.to_path_buf(),
            source,
        };
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        fs::create_dir_all(dir).map_err(|source| ExportError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let file = temp_builder_in(dir, path).map_err(io)?;
        self.files.push(OutputFile {
            target: path.to_path_buf(),
            file: BufWriter::new(file),
        });
        let last = self.files.len() - 1;
        Ok(&mut self.files[last])
    }

    /// [`create`](Self::create) and write all of `bytes`.
    pub fn write(&mut self, path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
        let file = self.create(path)?;
        file.write_all(bytes).map_err(|source| ExportError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// The targets in the set so far, in the order created.
    pub fn targets(&self) -> impl Iterator<Item = &Path> {
        self.files.iter().map(|f| f.target.as_path())
    }

    /// Syncs every file, renames each over its target (in the order
    /// created) and syncs the target folders. On an error the files not yet
    /// renamed are removed.
    pub fn commit(self) -> Result<Written, ExportError> {
        // every file complete and on disk before any becomes visible
        let mut ready = Vec::with_capacity(self.files.len());
        for f in self.files {
            let target = f.target;
            let io = |source| ExportError::Io {
                path: target.clone(),
                source,
            };
            let file = f.file.into_inner().map_err(|e| io(e.into_error()))?;
            file.as_file().sync_all().map_err(io)?;
            ready.push((target, file));
        }

        // the renames, then the folders that hold the new names
        let mut written = Written::default();
        let mut dirs: Vec<PathBuf> = Vec::new();
        for (target, file) in ready {
            file.persist(&target).map_err(|e| ExportError::Io {
                path: target.clone(),
                source: e.error,
            })?;
            let dir = match target.parent() {
                Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                _ => PathBuf::from("."),
            };
            if !dirs.contains(&dir) {
                dirs.push(dir);
            }
            written.files.push(target);
        }
        for dir in dirs {
            sync_dir(&dir).map_err(|source| ExportError::Io { path: dir, source })?;
        }
        Ok(written)
    }
}

/// A fresh temporary file in `dir` for the output `target`, named
/// `.<target name>.<random>.tmp`, readable as a plain output would be.
fn temp_builder_in(dir: &Path, target: &Path) -> io::Result<NamedTempFile> {
    let mut prefix = OsString::from(".");
    let name = target.file_name().unwrap_or_default();
    // keep the whole name under the usual 255-byte limit
    if name.len() <= 120 {
        prefix.push(name);
    } else {
        prefix.push("skylit-output");
    }
    prefix.push(".");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // as `File::create` would: 0666 less the umask
        builder.permissions(fs::Permissions::from_mode(0o666));
    }
    builder.tempfile_in(dir)
}

/// `path` with its folder canonicalised (the file itself may not exist yet).
fn resolved(path: &Path) -> PathBuf {
    if let Ok(c) = fs::canonicalize(path) {
        return c;
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    match (fs::canonicalize(dir), path.file_name()) {
        (Ok(d), Some(name)) => d.join(name),
        _ => path.to_path_buf(),
    }
}

#[cfg(unix)]
fn identity(meta: &fs::Metadata) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    Some((meta.dev(), meta.ino()))
}

#[cfg(not(unix))]
fn identity(_meta: &fs::Metadata) -> Option<(u64, u64)> {
    None
}

/// Makes the folder's new entries durable (a no-op where folders cannot be
/// opened as files).
fn sync_dir(dir: &Path) -> io::Result<()> {
    #[cfg(unix)]
    {
        fs::File::open(dir)?.sync_all()
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        Ok(())
    }
}

/// Checks that `path` ends in one of `extensions` (without the dot, any
/// case): an output named for one format must not hold another.
pub fn check_extension(
    path: &Path,
    extensions: &'static [&'static str],
    writes: &'static str,
) -> Result<(), ExportError> {
    let ok = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| extensions.iter().any(|x| x.eq_ignore_ascii_case(e)));
    if ok {
        Ok(())
    } else {
        Err(ExportError::WrongExtension {
            path: path.to_path_buf(),
            writes,
            extensions,
        })
    }
}

/// Writes `bytes` to `path` as a one-file [`OutputSet`]: a fresh temporary
/// file in the same folder, synced, renamed, the folder synced.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    let mut set = OutputSet::new();
    set.write(path, bytes)?;
    set.commit().map(|_| ())
}

/// `name` joined to `dir`, when `name` is a relative path of plain names
/// (no root, no `..`, no `.`) and so stays inside `dir`.
pub fn path_inside(dir: &Path, name: &str) -> Result<PathBuf, ExportError> {
    let refuse = |reason| ExportError::BadOutputName {
        name: name.to_string(),
        reason,
    };
    if name.is_empty() {
        return Err(refuse("is empty"));
    }
    if name.contains('\\') {
        return Err(refuse("contains a backslash"));
    }
    let relative = Path::new(name);
    let mut components = 0;
    for c in relative.components() {
        match c {
            Component::Normal(_) => components += 1,
            _ => {
                return Err(refuse(
                    "must be a relative path of plain names (no '..', '.', root)",
                ))
            }
        }
    }
    if components == 0 || name.ends_with('/') {
        return Err(refuse("names no file"));
    }
    Ok(dir.join(relative))
}

/// The files one call wrote, in the order written.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Written {
    /// Paths of the files written.
    pub files: Vec<PathBuf>,
}

/// Writes `model` as `dir/file_name` (a GLB with every image embedded)
/// and each image with `uri_beside` as `dir/<uri_beside>`, as one
/// [`OutputSet`].
pub fn write_glb(dir: &Path, file_name: &str, model: &ExportModel) -> Result<Written, ExportError> {
    let mut outputs = OutputSet::new();
    add_glb(&mut outputs, &path_inside(dir, file_name)?, model)?;
    outputs.commit()
}

/// Adds `model` to `outputs` as the GLB `glb_path` (every image embedded),
/// each image with `uri_beside` as a file beside it, the GLB last.
pub fn add_glb(
    outputs: &mut OutputSet,
    glb_path: &Path,
    model: &ExportModel,
) -> Result<(), ExportError> {
    let dir = glb_path.parent().unwrap_or(Path::new(""));
    let beside = beside_paths(dir, model, &[glb_path])?;
    let doc = build(model, ImagePlacement::Embedded, None)?;
    let glb = glb_from_document(&doc)?;
    outputs.check(glb_path)?;
    add_images_beside(outputs, model, &beside)?;
    outputs.write(glb_path, &glb)
}

/// Writes `model` as `dir/<stem>.gltf` (JSON) with its buffer in
/// `dir/<stem>.bin`; images with `uri_beside` are written beside and
/// referenced by URI, the others are embedded in the buffer. One
/// [`OutputSet`], the `.gltf` last.
pub fn write_gltf(dir: &Path, stem: &str, model: &ExportModel) -> Result<Written, ExportError> {
    let gltf_path = path_inside(dir, &format!("{stem}.gltf"))?;
    let bin_name = format!("{stem}.bin");
    let bin_path = path_inside(dir, &bin_name)?;
    let beside = beside_paths(dir, model, &[&gltf_path, &bin_path])?;
    let bin_uri = uri_escape(
        bin_path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or(&bin_name),
    );
    let doc = build(model, ImagePlacement::UriWhereBeside, Some(&bin_uri))?;
    let json = serde_json::to_vec_pretty(&doc.root)?;

    let mut outputs = OutputSet::new();
    outputs.check(&gltf_path)?;
    add_images_beside(&mut outputs, model, &beside)?;
    if !doc.bin.is_empty() {
        outputs.write(&bin_path, &doc.bin)?;
    }
    outputs.write(&gltf_path, &json)?;
    outputs.commit()
}

/// Checks every `uri_beside` before anything is written: inside `dir`,
/// and no two files (images or the document's own `taken` files) on one path.
fn beside_paths(
    dir: &Path,
    model: &ExportModel,
    taken: &[&Path],
) -> Result<Vec<Option<PathBuf>>, ExportError> {
    let mut used: Vec<PathBuf> = taken.iter().map(|p| p.to_path_buf()).collect();
    let mut out = Vec::with_capacity(model.images.len());
    for image in &model.images {
        let Some(name) = image.uri_beside.as_deref() else {
            out.push(None);
            continue;
        };
        let path = path_inside(dir, name)?;
        if used.contains(&path) {
            return Err(ExportError::BadOutputName {
                name: name.to_string(),
                reason: "is already used by another output file",
            });
        }
        used.push(path.clone());
        out.push(Some(path));
    }
    Ok(out)
}

fn add_images_beside(
    outputs: &mut OutputSet,
    model: &ExportModel,
    beside: &[Option<PathBuf>],
) -> Result<(), ExportError> {
    for (image, path) in model.images.iter().zip(beside) {
        if let Some(path) = path {
            outputs.write(path, &image.bytes)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_that_leave_the_folder_are_refused() {
        let dir = Path::new("/out");
        for bad in ["", "../x.glb", "/etc/x", "a/../../b", "./x", "a\\b", "dir/"] {
            assert!(path_inside(dir, bad).is_err(), "{bad:?}");
        }
        assert_eq!(
            path_inside(dir, "maps/p0.png").unwrap(),
            Path::new("/out/maps/p0.png")
        );
    }
}
