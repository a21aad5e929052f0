//! A 3D Tiles tileset's own folder, the one place on disk the viewer reads
//! from: files are served one at a time under [`TILESET_PREFIX`], opened
//! when they are asked for and streamed, never read whole into memory.
//!
//! A request path is never decoded and never allowed to climb. Below the
//! prefix it must be `/`-separated names of `A-Z a-z 0-9 . _ -` that do
//! not start with a dot (so no `.`, `..`, `%2e`, backslash or hidden
//! folder such as `skylit tiles`' `.skylit/` records), at most
//! [`MAX_DEPTH`] deep, ending in `.json` (tileset documents) or `.glb`
//! (tile contents). The file it names, with every link resolved, must lie
//! inside the folder (a link to another file of the folder is followed, a
//! link out is refused) and be a regular file. Every refusal is a 404.
//!
//! Between the check and the open a process that can write into the
//! folder could swap in a link; such a process can already read what the
//! link would reach, so this is not guarded against.

use std::fs::File;
use std::path::{Path, PathBuf};

use crate::ViewerError;

/// Where the tileset's folder appears in the viewer's URL space.
pub const TILESET_PREFIX: &str = "/tileset/";

/// The deepest path below the prefix that is served (names, not bytes);
/// `skylit tiles` writes `content/{level}/{x}/{y}.glb`.
pub const MAX_DEPTH: usize = 32;

/// Longest name of one path segment.
pub const MAX_NAME: usize = 255;

/// The file types served, by extension, with their `Content-Type`.
const TYPES: &[(&str, &str)] = &[("json", "application/json"), ("glb", "model/gltf-binary")];

/// A folder whose tileset files are served.
#[derive(Debug)]
pub struct Folder {
    /// The folder with every link resolved.
    root: PathBuf,
}

/// A file of the folder, opened for streaming.
#[derive(Debug)]
pub struct OpenFile {
    /// The open file.
    pub file: File,
    /// Its length when it was opened, bytes.
    pub len: u64,
    /// Its `Content-Type`.
    pub content_type: &'static str,
}

impl Folder {
    /// The folder `dir`, which must exist and be a folder.
    pub fn new(dir: &Path) -> Result<Folder, ViewerError> {
        let fail = |what: String| ViewerError::Folder {
            dir: dir.display().to_string(),
            what,
        };
        let root = std::fs::canonicalize(dir).map_err(|e| fail(e.to_string()))?;
        if !root.is_dir() {
            return Err(fail("not a folder".into()));
        }
        Ok(Folder { root })
    }

    /// The folder, links resolved.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Opens the file that `rel` (a request path below [`TILESET_PREFIX`],
    /// query cut off) names, or `None` when the rules in the module
    /// documentation refuse it or it does not exist.
    pub fn open(&self, rel: &str) -> Option<OpenFile> {
        let content_type = served_type(rel)?;
        let path = self.root.join(rel);
        let real = std::fs::canonicalize(&path).ok()?;
        if !real.starts_with(&self.root) {
            return None;
        }
        let file = File::open(&real).ok()?;
        let meta = file.metadata().ok()?;
        if !meta.is_file() {
            return None;
        }
        Some(OpenFile {
            file,
            len: meta.len(),
            content_type,
        })
    }
}

/// Whether `name` is a plain name the folder serves: `A-Z a-z 0-9 . _ -`,
/// not starting with a dot, at most [`MAX_NAME`] bytes.
pub fn plain_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= MAX_NAME
        && !name.starts_with('.')
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'))
}

/// The `Content-Type` of a request path below the prefix that passes the
/// name rules, or `None`.
fn served_type(rel: &str) -> Option<&'static str> {
    let mut depth = 0;
    for segment in rel.split('/') {
        depth += 1;
        if depth > MAX_DEPTH || !plain_name(segment) {
            return None;
        }
    }
    let (_, ext) = rel.rsplit_once('.')?;
    TYPES.iter().find(|(e, _)| *e == ext).map(|(_, t)| *t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    fn folder(test: &str) -> (PathBuf, Folder) {
        let dir = std::env::temp_dir().join(format!("skylit-viewer-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("tiles/content/0/0")).unwrap();
        std::fs::write(dir.join("tiles/tileset.json"), "{}").unwrap();
        std::fs::write(dir.join("tiles/content/0/0/0.glb"), "glTF").unwrap();
        std::fs::write(dir.join("secret.json"), "secret").unwrap();
        std::fs::create_dir_all(dir.join("tiles/.skylit/done")).unwrap();
        std::fs::write(dir.join("tiles/.skylit/done/a.json"), "record").unwrap();
        std::fs::write(dir.join("tiles/notes.txt"), "text").unwrap();
        let f = Folder::new(&dir.join("tiles")).unwrap();
        (dir, f)
    }

    fn read(f: &Folder, rel: &str) -> Option<String> {
        let mut open = f.open(rel)?;
        let mut s = String::new();
        open.file.read_to_string(&mut s).unwrap();
        assert_eq!(open.len as usize, s.len());
        Some(s)
    }

    #[test]
    fn the_tileset_and_its_contents_are_served() {
        let (dir, f) = folder("served");
        assert_eq!(read(&f, "tileset.json").as_deref(), Some("{}"));
        assert_eq!(read(&f, "content/0/0/0.glb").as_deref(), Some("glTF"));
        assert_eq!(
            f.open("content/0/0/0.glb").unwrap().content_type,
            "model/gltf-binary"
        );
        assert_eq!(
            f.open("tileset.json").unwrap().content_type,
            "application/json"
        );
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn traversal_hidden_files_other_types_and_folders_are_refused() {
        let (dir, f) = folder("refused");
        for rel in [
            "../secret.json",
            "content/../../secret.json",
            "./tileset.json",
            "content//0/0/0.glb",
            "/etc/passwd.json",
            "%2e%2e/secret.json",
            "..%2fsecret.json",
            "..\\secret.json",
            ".skylit/done/a.json",
            "notes.txt",
            "content",
            "content/0/0/",
            "",
            "missing.glb",
            "tileset.json\0",
            "TILESET.JSON",
            "content/0/0/0.GLB",
        ] {
            assert!(f.open(rel).is_none(), "{rel:?} was served");
        }
        let deep = vec!["a"; MAX_DEPTH + 1].join("/") + ".glb";
        assert!(f.open(&deep).is_none());
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn links_out_of_the_folder_are_refused_links_inside_are_followed() {
        let (dir, f) = folder("links");
        let tiles = dir.join("tiles");
        std::os::unix::fs::symlink(dir.join("secret.json"), tiles.join("out.json")).unwrap();
        std::os::unix::fs::symlink(&dir, tiles.join("up")).unwrap();
        std::os::unix::fs::symlink(tiles.join("tileset.json"), tiles.join("alias.json")).unwrap();
        assert!(f.open("out.json").is_none());
        assert!(f.open("up/secret.json").is_none());
        assert_eq!(read(&f, "alias.json").as_deref(), Some("{}"));
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_folder_must_exist() {
        let e = Folder::new(Path::new("/no/such/folder"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/no/such/folder"), "{e}");
    }
}
