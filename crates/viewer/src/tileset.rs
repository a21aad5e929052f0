//! The check the viewer makes on a tileset before serving it: the file is
//! a 3D Tiles 1.0 or 1.1 `tileset.json` (an `asset` with a `version` and a
//! `root` tile), read as a stream into a skeleton of its tree (children and
//! contents only), so a large tileset costs little memory. The page reads
//! the rest; a tile it cannot show is reported there.

use std::path::Path;

use serde::de::IgnoredAny;
use serde::Deserialize;

use crate::ViewerError;

/// What the check found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TilesetFacts {
    /// `asset.version`.
    pub version: String,
    /// Tiles in the tree.
    pub tiles: usize,
    /// Contents of those tiles (`content`, or each of `contents`).
    pub contents: usize,
}

#[derive(Deserialize)]
struct Document {
    asset: Asset,
    root: Tile,
}

#[derive(Deserialize)]
struct Asset {
    version: String,
}

#[derive(Deserialize)]
struct Tile {
    #[serde(default)]
    children: Vec<Tile>,
    #[serde(default)]
    content: Option<IgnoredAny>,
    #[serde(default)]
    contents: Vec<IgnoredAny>,
}

/// Checks that `path` is a 3D Tiles tileset and counts its tiles.
pub fn check_tileset(path: &Path) -> Result<TilesetFacts, ViewerError> {
    let fail = |what: String| ViewerError::NotTileset {
        file: path.display().to_string(),
        what,
    };
    let file = std::fs::File::open(path).map_err(|e| fail(e.to_string()))?;
    let doc: Document =
        serde_json::from_reader(std::io::BufReader::new(file)).map_err(|e| fail(e.to_string()))?;
    if !matches!(doc.asset.version.as_str(), "1.0" | "1.1") {
        return Err(fail(format!(
            "asset.version {:?}, expected \"1.0\" or \"1.1\"",
            doc.asset.version
        )));
    }
    let (mut tiles, mut contents) = (0, 0);
    let mut stack = vec![&doc.root];
    while let Some(t) = stack.pop() {
        tiles += 1;
        contents += usize::from(t.content.is_some()) + t.contents.len();
        stack.extend(&t.children);
    }
    Ok(TilesetFacts {
        version: doc.asset.version,
        tiles,
        contents,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(test: &str, text: &str) -> Result<TilesetFacts, String> {
        let path = std::env::temp_dir().join(format!("skylit-{test}-{}.json", std::process::id()));
        std::fs::write(&path, text).unwrap();
        let r = check_tileset(&path).map_err(|e| e.to_string());
        std::fs::remove_file(&path).unwrap();
        r
    }

    #[test]
    fn a_tree_is_counted() {
        let facts = check(
            "tree",
            r#"{"asset":{"version":"1.1"},"geometricError":10,"root":{"geometricError":5,
               "boundingVolume":{"region":[0,0,1,1,0,1]},
               "children":[{"content":{"uri":"a.glb"}},{"contents":[{"uri":"b.glb"},{"uri":"c.glb"}]}]}}"#,
        )
        .unwrap();
        assert_eq!(
            facts,
            TilesetFacts {
                version: "1.1".into(),
                tiles: 3,
                contents: 3
            }
        );
    }

    #[test]
    fn other_json_is_refused_with_the_reason() {
        let e = check(
            "cityjson",
            r#"{"type":"CityJSON","version":"2.0","CityObjects":{}}"#,
        )
        .unwrap_err();
        assert!(
            e.contains("not a 3D Tiles tileset") && e.contains("asset"),
            "{e}"
        );
        let e = check("version", r#"{"asset":{"version":"2.0"},"root":{}}"#).unwrap_err();
        assert!(e.contains("asset.version"), "{e}");
    }
}
