//! The city model as the readers hand it on: objects, surfaces, polygons and
//! appearances in the source CRS, all coordinates f64.
//!
//! Readers stream: they call a [`ModelSink`] once with the [`Header`], then once
//! per [`CityObject`] (each complete, with its own surfaces, chosen LoD only),
//! then with appearance data that arrived after the objects it targets, and
//! finally [`ModelSink::finish`]. Nothing here holds the whole document.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::crs::Crs;

/// Which file format a model came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Format {
    /// OGC CityGML (XML).
    CityGml,
    /// CityJSON (one JSON document).
    CityJson,
    /// CityJSONSeq (`.city.jsonl`, one JSON object a line).
    CityJsonSeq,
}

impl Format {
    /// The name as users know it.
    pub fn name(self) -> &'static str {
        match self {
            Format::CityGml => "CityGML",
            Format::CityJson => "CityJSON",
            Format::CityJsonSeq => "CityJSONSeq",
        }
    }
}

/// An axis-aligned box in the source CRS (in its axis order).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// Smallest coordinates.
    pub min: DVec3,
    /// Largest coordinates.
    pub max: DVec3,
}

impl Envelope {
    /// An empty envelope that any point extends.
    pub const EMPTY: Envelope = Envelope {
        min: DVec3::splat(f64::INFINITY),
        max: DVec3::splat(f64::NEG_INFINITY),
    };

    /// Grows the box to hold `p`.
    pub fn extend(&mut self, p: DVec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// True when no point was added.
    pub fn is_empty(&self) -> bool {
        self.min.x.partial_cmp(&self.max.x) != Some(std::cmp::Ordering::Less)
            && self.min.x != self.max.x
    }

    /// The centre of the box.
    pub fn center(&self) -> DVec3 {
        (self.min + self.max) * 0.5
    }
}

/// What a reader knows before the first object: format, version, CRS, extent.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Header {
    /// The format of the file.
    pub format: Format,
    /// Version as written in the file or derived from its namespaces ("2.0", "1.1", …).
    pub version: String,
    /// The reference system of the coordinates.
    pub crs: Crs,
    /// The file's declared envelope (`gml:boundedBy`, `geographicalExtent`), if any.
    pub envelope: Option<Envelope>,
    /// Whether [`ModelSink::late_appearance`] may be called for this file
    /// (a CityGML file with appearance data). When false, a sink need not
    /// remember which ids its objects had.
    pub late_appearances: bool,
}

/// A level of detail. CityGML LoDs are whole numbers (`minor` = 0); CityJSON
/// writes refined ones such as "2.2".
///
/// Ordered: 1 < 1.2 < 2 < 2.2 < 3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Lod {
    /// 0 to 4.
    pub major: u8,
    /// 0 to 9; 0 when the file gives a whole number.
    pub minor: u8,
}

impl Lod {
    /// A whole-number LoD.
    pub const fn new(major: u8) -> Lod {
        Lod { major, minor: 0 }
    }

    /// Parses "2", "2.2", "lod2" (case-insensitive). `None` for anything else.
    pub fn parse(s: &str) -> Option<Lod> {
        let s = s.trim();
        let s = s
            .strip_prefix("lod")
            .or_else(|| s.strip_prefix("LoD"))
            .or_else(|| s.strip_prefix("LOD"))
            .unwrap_or(s);
        let (a, b) = match s.split_once('.') {
            Some((a, b)) => (a, Some(b)),
            None => (s, None),
        };
        let major: u8 = a.parse().ok()?;
        let minor: u8 = match b {
            Some(b) => b.parse().ok()?,
            None => 0,
        };
        (major <= 4 && minor <= 9).then_some(Lod { major, minor })
    }
}

impl std::fmt::Display for Lod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.minor == 0 {
            write!(f, "{}", self.major)
        } else {
            write!(f, "{}.{}", self.major, self.minor)
        }
    }
}

/// Which LoD the caller wants.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LodChoice {
    /// Per object, its highest LoD that has surfaces.
    #[default]
    Highest,
    /// Exactly this LoD; `2` also takes a CityJSON object's best `2.x`.
    Exact(Lod),
}

/// What the surface is, as far as light is concerned. Names follow CityGML;
/// CityJSON semantic names map onto the same variants.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum SurfaceType {
    /// RoofSurface.
    Roof,
    /// WallSurface.
    Wall,
    /// GroundSurface: occludes, never baked.
    Ground,
    /// ClosureSurface: virtual, neither occludes nor is baked.
    Closure,
    /// OuterCeilingSurface.
    OuterCeiling,
    /// OuterFloorSurface.
    OuterFloor,
    /// Door (LoD3+), kept.
    Door,
    /// Window (LoD3+), kept.
    Window,
    /// Interior surfaces (InteriorWall, Floor, Ceiling, rooms): left out by the scene.
    Interior,
    /// Terrain (TINRelief, other relief).
    Terrain,
    /// Traffic / transportation surfaces.
    Traffic,
    /// Water surfaces.
    Water,
    /// Vegetation.
    Vegetation,
    /// Geometry without a thematic surface (plain lodXSolid, lodXMultiSurface).
    Unclassified,
}

impl SurfaceType {
    /// Every surface type, in declaration order.
    pub const ALL: [SurfaceType; 14] = [
        SurfaceType::Roof,
        SurfaceType::Wall,
        SurfaceType::Ground,
        SurfaceType::Closure,
        SurfaceType::OuterCeiling,
        SurfaceType::OuterFloor,
        SurfaceType::Door,
        SurfaceType::Window,
        SurfaceType::Interior,
        SurfaceType::Terrain,
        SurfaceType::Traffic,
        SurfaceType::Water,
        SurfaceType::Vegetation,
        SurfaceType::Unclassified,
    ];

    /// The type whose [`name`](SurfaceType::name) is `name`.
    pub fn from_name(name: &str) -> Option<SurfaceType> {
        SurfaceType::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The name used in summaries and JSON output.
    pub fn name(self) -> &'static str {
        match self {
            SurfaceType::Roof => "RoofSurface",
            SurfaceType::Wall => "WallSurface",
            SurfaceType::Ground => "GroundSurface",
            SurfaceType::Closure => "ClosureSurface",
            SurfaceType::OuterCeiling => "OuterCeilingSurface",
            SurfaceType::OuterFloor => "OuterFloorSurface",
            SurfaceType::Door => "Door",
            SurfaceType::Window => "Window",
            SurfaceType::Interior => "Interior",
            SurfaceType::Terrain => "Terrain",
            SurfaceType::Traffic => "TrafficArea",
            SurfaceType::Water => "WaterSurface",
            SurfaceType::Vegetation => "Vegetation",
            SurfaceType::Unclassified => "Unclassified",
        }
    }

    /// Blocks sky light (everything but ClosureSurface and interiors).
    pub fn occludes(self) -> bool {
        !matches!(self, SurfaceType::Closure | SurfaceType::Interior)
    }

    /// Gets light-map texels (visible outer surfaces).
    pub fn is_baked(self) -> bool {
        self.occludes() && self != SurfaceType::Ground
    }
}

/// A closed ring of vertices, without the repeated closing point.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Ring {
    /// gml:id of the ring, when it has one (texture coordinates target rings).
    pub id: Option<String>,
    /// Vertices in the source CRS and axis order.
    pub points: Vec<DVec3>,
    /// Texture coordinates, one per point, when the ring is textured.
    pub uv: Option<Vec<[f32; 2]>>,
}

/// A planar-ish polygon: one exterior ring and zero or more holes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Polygon {
    /// gml:id of the polygon, if any.
    pub id: Option<String>,
    /// Outer boundary, counter-clockwise seen from the side the polygon faces.
    pub exterior: Ring,
    /// Holes.
    pub interiors: Vec<Ring>,
    /// Index into the model's materials (see [`ModelSink::material`]).
    pub material: Option<u32>,
    /// Index into the model's textures; the rings carry the coordinates.
    pub texture: Option<u32>,
    /// Source line of the polygon's start, for diagnostics.
    pub line: u32,
    /// Where the polygon is in its file, for writers that copy the file
    /// and insert into it: in CityGML the byte offset just past the
    /// polygon's start tag (its `>`) in the decompressed input; in
    /// CityJSON [`cityjson_source`] (which geometry of its object, which
    /// polygon of it). `None` for polygons made in memory and for those of
    /// CityJSON geometry templates. A polygon an xlink shares keeps the
    /// offset of its one definition.
    pub source: Option<u64>,
}

/// [`Polygon::source`] of a CityJSON polygon: the geometry's index in its
/// object's `geometry` array (high 32 bits) and the polygon's index among
/// the geometry's exterior-shell polygons in boundary order (low 32 bits;
/// a MultiSolid's solids one after the other, inner shells not counted).
pub fn cityjson_source(geometry: u32, polygon: u32) -> u64 {
    (u64::from(geometry) << 32) | u64::from(polygon)
}

/// A thematic surface (or a group of untyped polygons of one geometry).
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    /// gml:id of the thematic surface, if any.
    pub id: Option<String>,
    /// Semantic type.
    pub kind: SurfaceType,
    /// The LoD of the geometry it belongs to.
    pub lod: Lod,
    /// The polygons.
    pub polygons: Vec<Polygon>,
}

/// One city object with its own surfaces. Nested objects (BuildingPart,
/// BuildingInstallation, …) are separate objects naming their parent.
#[derive(Debug, Clone, PartialEq)]
pub struct CityObject {
    /// gml:id or the CityJSON object key. Objects without an id get a generated one.
    pub id: String,
    /// The type as the standards spell it, without namespace prefix:
    /// "Building", "BuildingPart", "TINRelief", "Road", "SolitaryVegetationObject", …
    pub kind: String,
    /// The id of the enclosing object, for nested objects.
    pub parent: Option<String>,
    /// Surfaces of the chosen LoD.
    pub surfaces: Vec<Surface>,
    /// LoDs that had geometry in the file (before the choice).
    pub lods_present: Vec<Lod>,
    /// Source line where the object starts (1 for CityJSON documents).
    pub line: u32,
}

impl CityObject {
    /// Keeps only the surfaces of the chosen LoD and records which LoDs were
    /// present. `Highest` keeps the highest LoD that has polygons; `Exact(l)`
    /// keeps `l` (for a whole-number `l`, the object's best `l.x`). An object
    /// without the asked LoD ends up with no surfaces.
    pub fn select_lod(&mut self, choice: LodChoice) {
        let mut present: Vec<Lod> = self
            .surfaces
            .iter()
            .filter(|s| !s.polygons.is_empty())
            .map(|s| s.lod)
            .collect();
        present.sort();
        present.dedup();
        let keep = match choice {
            LodChoice::Highest => present.last().copied(),
            LodChoice::Exact(l) if l.minor == 0 => {
                present.iter().rev().find(|p| p.major == l.major).copied()
            }
            LodChoice::Exact(l) => present.iter().find(|p| **p == l).copied(),
        };
        self.surfaces
            .retain(|s| Some(s.lod) == keep && !s.polygons.is_empty());
        for l in present {
            if !self.lods_present.contains(&l) {
                self.lods_present.push(l);
            }
        }
        self.lods_present.sort();
    }
}

/// An X3DMaterial or CityJSON material.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Appearance theme.
    pub theme: String,
    /// Linear RGB diffuse colour, 0–1.
    pub diffuse: [f32; 3],
    /// 0 opaque … 1 fully transparent.
    pub transparency: f32,
}

/// Whether a texture image could be used.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum TextureStatus {
    /// The image exists at `path`.
    Found,
    /// The path is allowed but no file is there.
    Missing,
    /// The URI would leave the input's folder (absolute, `..`, a URL): never read.
    Refused,
}

/// A texture image referenced by the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Texture {
    /// Appearance theme.
    pub theme: String,
    /// The URI as written in the file.
    pub uri: String,
    /// Where the image is: a path on disk below the input's folder, or a
    /// member name inside the input's zip archive.
    pub location: Option<TextureLocation>,
    /// Found, missing or refused.
    pub status: TextureStatus,
}

/// Where an accepted texture image lives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum TextureLocation {
    /// A file below the input's folder.
    File(std::path::PathBuf),
    /// A member of the zip archive the model came from.
    ZipMember {
        /// The archive.
        archive: std::path::PathBuf,
        /// The member's name in the archive.
        member: String,
    },
}

/// Appearance data that targets a polygon or ring by id, delivered after the
/// object that holds the target was already handed on.
#[derive(Debug, Clone, PartialEq)]
pub enum LateAppearance {
    /// Material for a polygon (or every polygon of a surface / geometry) with this gml:id.
    Material {
        /// Target gml:id without '#'.
        target: String,
        /// Index into the materials.
        material: u32,
    },
    /// Texture coordinates for one ring with this gml:id, of the polygon `polygon`.
    TexCoords {
        /// gml:id of the polygon the coordinates belong to.
        polygon: String,
        /// gml:id of the ring.
        ring: String,
        /// Index into the textures.
        texture: u32,
        /// One coordinate pair per ring vertex (without closing point).
        uv: Vec<[f32; 2]>,
    },
}

/// Receives a model as it is read. Readers call `header` once first,
/// `material` / `texture` before any object or appearance that uses the
/// index they return, then objects and late appearances in file order, and
/// `finish` last.
pub trait ModelSink {
    /// The file's header; called once before anything else.
    fn header(&mut self, header: &Header);
    /// Registers a material; returns its index.
    fn material(&mut self, material: Material) -> u32;
    /// Registers a texture image; returns its index.
    fn texture(&mut self, texture: Texture) -> u32;
    /// One complete city object.
    fn object(&mut self, object: CityObject);
    /// Appearance that targets an object handed on earlier.
    fn late_appearance(&mut self, appearance: LateAppearance);
    /// End of the file.
    fn finish(&mut self) {}
}

/// A sink that keeps everything: handy for tests and small files.
#[derive(Debug, Default)]
pub struct CollectedModel {
    /// The header, once seen.
    pub header: Option<Header>,
    /// Materials in registration order.
    pub materials: Vec<Material>,
    /// Textures in registration order.
    pub textures: Vec<Texture>,
    /// Objects in file order.
    pub objects: Vec<CityObject>,
    /// Late appearances in file order.
    pub late: Vec<LateAppearance>,
}

impl ModelSink for CollectedModel {
    fn header(&mut self, header: &Header) {
        self.header = Some(header.clone());
    }
    fn material(&mut self, material: Material) -> u32 {
        self.materials.push(material);
        (self.materials.len() - 1) as u32
    }
    fn texture(&mut self, texture: Texture) -> u32 {
        self.textures.push(texture);
        (self.textures.len() - 1) as u32
    }
    fn object(&mut self, object: CityObject) {
        self.objects.push(object);
    }
    fn late_appearance(&mut self, appearance: LateAppearance) {
        self.late.push(appearance);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lod_parses_and_orders() {
        assert_eq!(Lod::parse("2.2"), Some(Lod { major: 2, minor: 2 }));
        assert_eq!(Lod::parse("lod3"), Some(Lod::new(3)));
        assert_eq!(Lod::parse("5"), None);
        assert!(Lod::new(1) < Lod::parse("1.2").unwrap());
        assert!(Lod::parse("1.3").unwrap() < Lod::new(2));
        assert_eq!(Lod::parse("2.2").unwrap().to_string(), "2.2");
    }

    #[test]
    fn surface_names_read_back() {
        for kind in SurfaceType::ALL {
            assert_eq!(SurfaceType::from_name(kind.name()), Some(kind));
        }
        assert_eq!(SurfaceType::from_name("RoofSurface_page_0"), None);
    }

    #[test]
    fn semantics_decide_occlusion_and_baking() {
        assert!(SurfaceType::Ground.occludes() && !SurfaceType::Ground.is_baked());
        assert!(!SurfaceType::Closure.occludes() && !SurfaceType::Closure.is_baked());
        assert!(SurfaceType::Roof.is_baked());
    }
}
