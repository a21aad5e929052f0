//! Where a model comes from, and the one place texture URIs are checked.
//!
//! A texture URI from a file is never trusted: it resolves relative to the
//! input's folder (or inside the input's zip archive), and anything that
//! would leave that folder — an absolute path, a drive letter, a `..` that
//! climbs above the folder, a URL with a scheme, a symbolic link (of the file
//! or of a folder on the way) whose real path lies outside the input folder's
//! real path — is refused and never read. Zip members that are symbolic
//! links are refused too.

use std::path::{Component, Path, PathBuf};

use crate::model::{TextureLocation, TextureStatus};

/// The input a reader works on: its name for messages, and where its
/// textures may be.
#[derive(Debug, Clone)]
pub struct InputContext {
    /// The file name as given by the user, for diagnostics.
    pub file: String,
    /// The folder that holds the input; textures must lie below it.
    pub base_dir: PathBuf,
    /// When the model came from a zip archive: the archive, and the folder of
    /// the model inside it (textures are archive members relative to it).
    pub zip: Option<(PathBuf, String)>,
    /// Names of all members of the zip archive, to tell found from missing.
    pub zip_members: Vec<String>,
}

impl InputContext {
    /// The context of a plain file on disk.
    pub fn for_file(path: &Path) -> InputContext {
        let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        InputContext {
            file: path.display().to_string(),
            base_dir,
            zip: None,
            zip_members: Vec::new(),
        }
    }

    /// Resolves a texture URI as written in the model. Refused URIs get no
    /// location; allowed ones are `Found` or `Missing`.
    pub fn resolve_texture(&self, uri: &str) -> (Option<TextureLocation>, TextureStatus) {
        let Some(relative) = safe_relative_path(uri) else {
            return (None, TextureStatus::Refused);
        };
        match &self.zip {
            Some((archive, model_dir)) => {
                let member = if model_dir.is_empty() {
                    relative
                } else {
                    format!("{model_dir}/{relative}")
                };
                let found = self.zip_members.iter().any(|m| m == &member);
                let location = TextureLocation::ZipMember {
                    archive: archive.clone(),
                    member,
                };
                let status = if found {
                    TextureStatus::Found
                } else {
                    TextureStatus::Missing
                };
                (Some(location), status)
            }
            None => {
                let path = self.base_dir.join(&relative);
                if !path.is_file() {
                    return (Some(TextureLocation::File(path)), TextureStatus::Missing);
                }
                // links are followed only while the real path stays inside the real folder
                let base = if self.base_dir.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    &self.base_dir
                };
                match (std::fs::canonicalize(&path), std::fs::canonicalize(base)) {
                    (Ok(real), Ok(real_base)) if real.starts_with(&real_base) => {
                        (Some(TextureLocation::File(real)), TextureStatus::Found)
                    }
                    _ => (None, TextureStatus::Refused),
                }
            }
        }
    }
}

/// Largest texture image read, bytes: a guard against a hostile archive
/// member that inflates without end.
pub const MAX_TEXTURE_BYTES: u64 = 256 * 1024 * 1024;

/// Reads the bytes of an accepted texture image, from disk or from the
/// input's zip archive. Only locations made by
/// [`InputContext::resolve_texture`] are ever passed here.
pub fn read_texture_bytes(location: &TextureLocation) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let too_big = || std::io::Error::other(format!("larger than {MAX_TEXTURE_BYTES} bytes"));
    match location {
        TextureLocation::File(path) => {
            let file = std::fs::File::open(path)?;
            if file.metadata()?.len() > MAX_TEXTURE_BYTES {
                return Err(too_big());
            }
            let mut bytes = Vec::new();
            file.take(MAX_TEXTURE_BYTES).read_to_end(&mut bytes)?;
            Ok(bytes)
        }
        TextureLocation::ZipMember { archive, member } => {
            let file = std::fs::File::open(archive)?;
            let mut zip = zip::ZipArchive::new(file).map_err(std::io::Error::other)?;
            let entry = zip.by_name(member).map_err(std::io::Error::other)?;
            if entry.is_symlink() {
                return Err(std::io::Error::other(
                    "is a symbolic link inside the archive; refused",
                ));
            }
            let mut bytes = Vec::new();
            entry.take(MAX_TEXTURE_BYTES + 1).read_to_end(&mut bytes)?;
            if bytes.len() as u64 > MAX_TEXTURE_BYTES {
                return Err(too_big());
            }
            Ok(bytes)
        }
    }
}

/// Turns a URI into a normalised relative path below its base folder, or
/// `None` when it could leave the folder. Percent-escapes (`%2e%2e`) are
/// decoded before the check, and `\` counts as a separator.
pub fn safe_relative_path(uri: &str) -> Option<String> {
    let decoded = percent_decode(uri.trim())?;
    let lower = decoded.to_ascii_lowercase();
    // A scheme such as http:, file:, data: or a drive letter C: is refused.
    if lower.contains(':') {
        return None;
    }
    let unified = decoded.replace('\\', "/");
    if unified.starts_with('/') {
        return None;
    }
    let mut parts: Vec<&str> = Vec::new();
    for component in Path::new(&unified).components() {
        match component {
            Component::Normal(s) => parts.push(s.to_str()?),
            Component::CurDir => {}
            // Any `..` is refused, even one that would stay inside: a path
            // that climbs at all is not what a model's own texture folder needs.
            Component::ParentDir | Component::RootDir | Component::Prefix(_) => return None,
        }
    }
    if parts.is_empty() {
        return None;
    }
    Some(parts.join("/"))
}

fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = s.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    let decoded = String::from_utf8(out).ok()?;
    // Nul bytes never belong in a file name.
    (!decoded.contains('\0')).then_some(decoded)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texture_paths_never_leave_the_input_folder() {
        assert_eq!(
            safe_relative_path("tex/a.jpg").as_deref(),
            Some("tex/a.jpg")
        );
        assert_eq!(
            safe_relative_path("./tex/./a.jpg").as_deref(),
            Some("tex/a.jpg")
        );
        assert_eq!(
            safe_relative_path("tex\\a.jpg").as_deref(),
            Some("tex/a.jpg")
        );
        for bad in [
            "../a.jpg",
            "tex/../../a.jpg",
            "/etc/passwd",
            "C:\\x.jpg",
            "file:///etc/passwd",
            "http://example.org/a.jpg",
            "%2e%2e/a.jpg",
            "tex/%2E%2E/%2e%2e/a.jpg",
            "",
            "a%00.jpg",
        ] {
            assert_eq!(safe_relative_path(bad), None, "{bad} must be refused");
        }
    }

    #[test]
    fn issue_14_2_texture_links_that_leave_the_input_folder_are_refused() {
        let root = std::env::temp_dir().join(format!("skylit-issue-14-2-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let (model_dir, outside) = (root.join("model"), root.join("outside"));
        std::fs::create_dir_all(model_dir.join("tex")).unwrap();
        std::fs::create_dir_all(&outside).unwrap();
        std::fs::write(outside.join("secret.png"), "secret").unwrap();
        std::fs::write(model_dir.join("tex/real.png"), "png").unwrap();
        let link =
            |to: &Path, at: &str| std::os::unix::fs::symlink(to, model_dir.join(at)).unwrap();
        link(&outside.join("secret.png"), "tex/leak.png");
        link(&outside, "linked_dir");
        link(Path::new("/etc/passwd"), "passwd.png");
        link(&model_dir.join("tex/real.png"), "inside.png");
        let ctx = InputContext::for_file(&model_dir.join("city.gml"));
        for uri in ["tex/leak.png", "linked_dir/secret.png", "passwd.png"] {
            let (location, status) = ctx.resolve_texture(uri);
            assert_eq!(status, TextureStatus::Refused, "{uri}");
            assert!(location.is_none(), "{uri}: no location, so never read");
        }
        for uri in ["tex/real.png", "inside.png"] {
            assert_eq!(ctx.resolve_texture(uri).1, TextureStatus::Found, "{uri}");
        }
        assert_eq!(
            ctx.resolve_texture("tex/none.png").1,
            TextureStatus::Missing
        );
    }
}
