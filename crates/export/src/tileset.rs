//! 3D Tiles 1.1 `tileset.json`: serde structs mirroring the specification's
//! names (schema `tileset.schema.json`), no extensions. What skylit writes:
//! an explicit tree of tiles; bounding volumes as `region` (west, south,
//! east, north in radians, lowest and highest height above the WGS 84
//! ellipsoid in metres), which no tile transform affects; content as glTF
//! binary (`.glb`, 3D Tiles 1.1 takes glTF directly); a `transform` only on
//! tiles with content (their east-north-up frame → ECEF), so transforms
//! never compose. Left out: implicit tiling, metadata groups, external
//! tilesets.

use serde::{Deserialize, Serialize};

/// The tileset document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Tileset {
    /// Version and producer.
    pub asset: TilesetAsset,
    /// Error (metres) when the tileset is not drawn at all.
    pub geometric_error: f64,
    /// The root tile.
    pub root: Tile,
}

/// `asset`: the 3D Tiles version and free-form facts about the producer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct TilesetAsset {
    /// "1.1".
    pub version: String,
    /// Producer facts (program, version, CRS, options).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extras: Option<serde_json::Value>,
}

/// A tile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Tile {
    /// Contains the tile's content and its children's.
    pub bounding_volume: BoundingVolume,
    /// Error (metres) when this tile is drawn and its children are not.
    pub geometric_error: f64,
    /// "REPLACE" or "ADD"; inherited from the parent when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refine: Option<String>,
    /// Column-major 4×4 from the tile's frame to its parent's (here: ECEF).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transform: Option<[f64; 16]>,
    /// The tile's content.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub content: Option<Content>,
    /// Child tiles.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub children: Vec<Tile>,
}

/// A bounding volume: skylit writes regions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct BoundingVolume {
    /// West, south, east, north (radians), minimum and maximum height (m).
    pub region: [f64; 6],
}

/// A tile's content.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Content {
    /// URI relative to the tileset.
    pub uri: String,
}

impl BoundingVolume {
    /// The smallest region holding both.
    pub fn union(&self, other: &BoundingVolume) -> BoundingVolume {
        let (a, b) = (self.region, other.region);
        BoundingVolume {
            region: [
                a[0].min(b[0]),
                a[1].min(b[1]),
                a[2].max(b[2]),
                a[3].max(b[3]),
                a[4].min(b[4]),
                a[5].max(b[5]),
            ],
        }
    }
}

/// The column-major 4×4 of a frame given by its axes and origin in ECEF.
pub fn frame_matrix(east: [f64; 3], north: [f64; 3], up: [f64; 3], origin: [f64; 3]) -> [f64; 16] {
    [
        east[0], east[1], east[2], 0.0, //
        north[0], north[1], north[2], 0.0, //
        up[0], up[1], up[2], 0.0, //
        origin[0], origin[1], origin[2], 1.0,
    ]
}
