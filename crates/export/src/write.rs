//! Files on disk: every output is written to `<name>.tmp` in its target
//! folder and renamed over `<name>` when complete, so a reader never sees
//! half a file. Names given by callers are checked to stay inside the
//! output folder.

use std::fs;
use std::io::Write;
use std::path::{Component, Path, PathBuf};

use crate::encode::{build, uri_escape, ImagePlacement};
use crate::glb::glb_from_document;
use crate::{ExportError, ExportModel};

/// Writes `bytes` to `path` through a temporary file in the same folder
/// (`<file name>.tmp`), synced, then renamed; the temporary file is removed
/// when writing fails.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    let io = |source| ExportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let Some(file_name) = path.file_name() else {
        return Err(ExportError::BadOutputName {
            name: path.display().to_string(),
            reason: "has no file name",
        });
    };
    let mut tmp_name = file_name.to_os_string();
    tmp_name.push(".tmp");
    let tmp = path.with_file_name(tmp_name);

    let result = (|| {
        let mut file = fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        drop(file);
        fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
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
/// and each image with `uri_beside` as `dir/<uri_beside>`.
pub fn write_glb(dir: &Path, file_name: &str, model: &ExportModel) -> Result<Written, ExportError> {
    let glb_path = path_inside(dir, file_name)?;
    let beside = beside_paths(dir, model, &[&glb_path])?;
    let doc = build(model, ImagePlacement::Embedded, None)?;
    let glb = glb_from_document(&doc)?;

    let mut written = Written::default();
    write_images_beside(model, &beside, &mut written)?;
    write_file(&glb_path, &glb, &mut written)?;
    Ok(written)
}

/// Writes `model` as `dir/<stem>.gltf` (JSON) with its buffer in
/// `dir/<stem>.bin`; images with `uri_beside` are written beside and
/// referenced by URI, the others are embedded in the buffer.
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

    let mut written = Written::default();
    write_images_beside(model, &beside, &mut written)?;
    if !doc.bin.is_empty() {
        write_file(&bin_path, &doc.bin, &mut written)?;
    }
    write_file(&gltf_path, &json, &mut written)?;
    Ok(written)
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

fn write_images_beside(
    model: &ExportModel,
    beside: &[Option<PathBuf>],
    written: &mut Written,
) -> Result<(), ExportError> {
    for (image, path) in model.images.iter().zip(beside) {
        if let Some(path) = path {
            write_file(path, &image.bytes, written)?;
        }
    }
    Ok(())
}

fn write_file(path: &Path, bytes: &[u8], written: &mut Written) -> Result<(), ExportError> {
    if let Some(parent) = path.parent() {
        fs::create_dir_all(parent).map_err(|source| ExportError::Io {
            path: parent.to_path_buf(),
            source,
        })?;
    }
    write_atomic(path, bytes)?;
    written.files.push(path.to_path_buf());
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
