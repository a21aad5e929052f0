//! The streaming partition: every input is read once; each city object is
//! written to the object store ([`super::spill`]) and remembered only by its
//! place, its box and its size; then objects are grouped with their parts,
//! each group is given to the base cell under its box's centre, and a
//! quadtree over the base cells yields the tiles, each with the objects of
//! its halo.
//!
//! Rules (DESIGN.md, "Tiles"):
//! - A building with its parts (every object below one root object) is one
//!   unit and never straddles two tiles: it belongs to the tile under the
//!   centre of the unit's box.
//! - Large ground objects (all surfaces terrain, traffic, water or
//!   vegetation, wider than [`PIECE_MIN_M`]) are cut into pieces by
//!   polygon: each polygon goes to the base cell under its box's centre.
//!   Neighbouring pieces share the polygons' own vertices, so the terrain
//!   has no cracks between tiles.
//! - A leaf tile is a quadtree node of at most [`LeafLimits`] triangles and
//!   texels (or of `--tile-size`); its halo is every unit or piece whose box
//!   comes within the halo distance of the tile's square.
//!
//! Memory: per stored object about 100 bytes (place, box, counts) plus,
//! for the file being read only and only when it has appearance data, 16
//! bytes for each id that a late appearance may target.
//! Geometry is never held beyond the object being read.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use glam::{DVec2, DVec3};
use skylit_read::{
    CityObject, Crs, Diagnostic, Diagnostics, Header, LateAppearance, Level, Material, ModelSink,
    ReadOptions, SurfaceType, Texture,
};
use skylit_scene::{FrameTransform, LocalFrame};

use super::spill::Encoder;
use super::TileKey;
use crate::progress::Progress;
use crate::Error;

/// Side of a base cell of the partition, metres: tiles are squares of
/// 2^k base cells.
pub const BASE_CELL_M: f64 = 32.0;

/// A ground object wider than this (metres, in x or y) is cut into pieces.
pub const PIECE_MIN_M: f64 = 2.0 * BASE_CELL_M;

/// Where a record lies in the object store.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Span {
    /// Byte offset.
    pub offset: u64,
    /// Byte length.
    pub len: u32,
}

/// A stored object, or a piece of a large ground object.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Item {
    /// Index of its input file.
    pub file: u32,
    /// The object record.
    pub span: Span,
    /// Late appearances that target its polygons.
    pub late: Vec<Span>,
    /// Box in the city frame, metres (+∞ for an object without points).
    #[serde(with = "corner_min")]
    pub min: DVec3,
    /// Box in the city frame, metres (−∞ for an object without points).
    #[serde(with = "corner_max")]
    pub max: DVec3,
    /// Triangles it will have (polygon vertices − 2, + 2 per hole).
    pub triangles: u32,
    /// Area of its baked surfaces, m².
    pub baked_area_m2: f64,
    /// For pieces: the serial of the object they were cut from (pieces of
    /// one object in one tile are merged back into one object).
    pub piece_of: Option<u32>,
}

/// A box corner in `plan.json`: JSON has no infinities, so the corner of
/// an empty box (an object without points) is written as `null`.
mod corner {
    use glam::DVec3;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &DVec3, s: S) -> Result<S::Ok, S::Error> {
        v.is_finite().then_some(*v).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D, empty: f64) -> Result<DVec3, D::Error> {
        Ok(Option::<DVec3>::deserialize(d)?.unwrap_or(DVec3::splat(empty)))
    }
}

mod corner_min {
    pub use super::corner::serialize;
    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<glam::DVec3, D::Error> {
        super::corner::deserialize(d, f64::INFINITY)
    }
}

mod corner_max {
    pub use super::corner::serialize;
    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<glam::DVec3, D::Error> {
        super::corner::deserialize(d, f64::NEG_INFINITY)
    }
}

/// Limits of a leaf tile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeafLimits {
    /// Triangles of the tile's own objects.
    pub triangles: u64,
    /// Baked area over the texel size squared.
    pub texels: u64,
    /// Texel size, metres.
    pub texel_size_m: f64,
    /// Fixed leaf side (`--tile-size`), metres; `None`: split by the limits.
    pub tile_size_m: Option<f64>,
}

/// One input file as the plan keeps it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct PlanFile {
    /// The path.
    pub path: PathBuf,
    /// Its header, when it was read.
    pub header: Option<Header>,
    /// Its materials, in the order the reader registered them.
    pub materials: Vec<Material>,
    /// Its textures, likewise.
    pub textures: Vec<Texture>,
    /// False when the file's objects were skipped (unreadable, other CRS).
    pub used: bool,
}

/// A leaf tile: its square and its objects.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct PlanTile {
    /// Where it sits in the quadtree.
    pub key: TileKey,
    /// Its square in the city frame, metres (min corner).
    pub min: DVec2,
    /// Its square in the city frame, metres (max corner).
    pub max: DVec2,
    /// Items baked in it, in store order.
    pub content: Vec<u32>,
    /// Items that only occlude, in store order.
    pub halo: Vec<u32>,
    /// Triangles of its content.
    pub triangles: u64,
}

/// The partition of a city into tiles.
#[derive(Debug)]
pub struct Plan {
    /// The city frame: CRS and origin of the partition's metres.
    pub frame: LocalFrame,
    /// The inputs.
    pub files: Vec<PlanFile>,
    /// Every stored object and piece.
    pub items: Vec<Item>,
    /// The leaves, in quadtree order (level, then Morton order).
    pub tiles: Vec<PlanTile>,
    /// Levels of the quadtree (the root is level 0).
    pub levels: u32,
    /// Side of the root square, metres.
    pub root_side_m: f64,
    /// The root square's min corner in the city frame, metres.
    pub root_min: DVec2,
    /// The halo distance, metres.
    pub halo_m: f64,
    /// Objects read (not counting pieces).
    pub objects: u64,
    /// What reading found.
    pub diagnostics: Diagnostics,
    /// The object store.
    pub store: PathBuf,
    /// Bytes in the store.
    pub store_bytes: u64,
}

/// Reads every input into the store at `store` and partitions it.
pub fn partition(
    inputs: &[PathBuf],
    read: &ReadOptions,
    limits: &LeafLimits,
    halo_m: f64,
    store: &Path,
    progress: &dyn Progress,
) -> Result<Plan, Error> {
    if inputs.is_empty() {
        return Err(Error::NoInputs);
    }
    let file = File::create(store).map_err(|source| Error::Io {
        file: store.display().to_string(),
        source,
    })?;
    let mut sink = Partitioner {
        out: BufWriter::with_capacity(1 << 20, file),
        store: store.to_path_buf(),
        written: 0,
        error: None,
        frame: None,
        files: Vec::new(),
        skip_file: false,
        items: Vec::new(),
        objects: 0,
        diagnostics: Diagnostics::default(),
        ids: Vec::new(),
        targets: Vec::new(),
        targets_sorted: true,
        track_targets: true,
    };
    progress.stage("reading", inputs.len() as u64);
    for (i, path) in inputs.iter().enumerate() {
        sink.begin_file(path);
        match skylit_read::read_path(path, read, &mut sink) {
            Ok(report) => sink.diagnostics.merge(report.diagnostics),
            Err(e) => {
                // one unreadable file never stops a city
                sink.diagnostics.push(Diagnostic {
                    level: Level::Error,
                    kind: "file-unreadable",
                    file: path.display().to_string(),
                    line: None,
                    column: None,
                    object: None,
                    message: format!("{e}; its objects are left out"),
                });
                if let Some(f) = sink.files.last_mut() {
                    f.used = false;
                }
            }
        }
        sink.end_file();
        progress.set(i as u64 + 1);
    }
    progress.done();
    if let Some(e) = sink.error.take() {
        return Err(e);
    }
    sink.out.flush().map_err(|source| Error::Io {
        file: store.display().to_string(),
        source,
    })?;
    let Some((frame, _)) = sink.frame.take() else {
        return Err(Error::NothingToBake {
            inputs: inputs
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
        });
    };
    let (units, members) = sink.units();
    let mut plan = Plan {
        frame,
        files: sink.files,
        items: sink.items,
        tiles: Vec::new(),
        levels: 0,
        root_side_m: 0.0,
        root_min: DVec2::ZERO,
        halo_m,
        objects: sink.objects,
        diagnostics: sink.diagnostics,
        store: sink.store,
        store_bytes: sink.written,
    };
    quadtree(&mut plan, &units, &members, limits);
    Ok(plan)
}

/// A group of items that goes to one tile as a whole.
#[derive(Debug, Clone)]
struct Unit {
    /// Its items: a range of the partition's member list.
    members: std::ops::Range<u32>,
    min: DVec3,
    max: DVec3,
    triangles: u64,
    baked_area_m2: f64,
}

impl Unit {
    fn centre(&self) -> DVec2 {
        ((self.min + self.max) * 0.5).truncate()
    }
}

/// The [`ModelSink`] of the partition.
struct Partitioner {
    out: BufWriter<File>,
    store: PathBuf,
    written: u64,
    error: Option<Error>,
    frame: Option<(LocalFrame, FrameTransform)>,
    files: Vec<PlanFile>,
    skip_file: bool,
    items: Vec<Item>,
    objects: u64,
    diagnostics: Diagnostics,
    /// Per item that is a whole object: its id and parent id.
    ids: Vec<Option<(String, Option<String>)>>,
    /// The file being read, when it may have late appearances: (hash of an
    /// id they may target, item), sorted by [`Partitioner::late_appearance`]
    /// before its first look-up. 16 bytes an id, and nothing for a file
    /// without appearance data.
    targets: Vec<(u64, u32)>,
    /// `targets` is sorted and free of repeats.
    targets_sorted: bool,
    /// The file being read may hand on late appearances (its header says so).
    track_targets: bool,
}

impl Partitioner {
    fn begin_file(&mut self, path: &Path) {
        self.files.push(PlanFile {
            path: path.to_path_buf(),
            header: None,
            materials: Vec::new(),
            textures: Vec::new(),
            used: true,
        });
        self.skip_file = false;
        self.track_targets = true;
        self.targets = Vec::new();
    }

    fn end_file(&mut self) {
        self.targets = Vec::new();
    }

    fn file_index(&self) -> u32 {
        self.files.len().saturating_sub(1) as u32
    }

    fn file_name(&self) -> String {
        self.files
            .last()
            .map(|f| f.path.display().to_string())
            .unwrap_or_default()
    }

    /// Appends encoded bytes to the store; returns their span.
    fn store(&mut self, bytes: &[u8]) -> Span {
        let span = Span {
            offset: self.written,
            len: u32::try_from(bytes.len()).unwrap_or(u32::MAX),
        };
        if let Err(source) = self.out.write_all(bytes) {
            self.error.get_or_insert(Error::Io {
                file: self.store.display().to_string(),
                source,
            });
        }
        self.written += bytes.len() as u64;
        span
    }

    /// Stores `object` as one item.
    fn push_item(
        &mut self,
        object: &CityObject,
        piece_of: Option<u32>,
        tf: &FrameTransform,
    ) -> u32 {
        let mut e = Encoder::default();
        e.object(object);
        let span = self.store(&e.bytes);
        let (min, max, triangles, baked_area_m2) = measure(object, tf);
        let index = self.items.len() as u32;
        self.items.push(Item {
            file: self.file_index(),
            span,
            late: Vec::new(),
            min,
            max,
            triangles,
            baked_area_m2,
            piece_of,
        });
        self.ids.push(
            piece_of
                .is_none()
                .then(|| (object.id.clone(), object.parent.clone())),
        );
        // what late appearances may name: the object, its surfaces, polygons
        if self.track_targets {
            let targets = &mut self.targets;
            let mut target = |id: &str| targets.push((id_hash(id), index));
            target(&object.id);
            for s in &object.surfaces {
                if let Some(id) = &s.id {
                    target(id);
                }
                for p in &s.polygons {
                    if let Some(id) = &p.id {
                        target(id);
                    }
                }
            }
            self.targets_sorted = false;
        }
        index
    }

    /// The groups of items: every object with its descendants, and each
    /// piece on its own, in the order of their first item; `members` holds
    /// each unit's items, in store order, one unit after the other.
    ///
    /// Memory: the ids are dropped once every item knows its root, and the
    /// units are one flat list (about 80 bytes a unit and 4 an item).
    fn units(&mut self) -> (Vec<Unit>, Vec<u32>) {
        let n = self.items.len();
        self.items.shrink_to_fit();
        let ids = std::mem::take(&mut self.ids);
        // ids → items, first one wins (duplicates are the reader's diagnostic)
        let mut by_id: HashMap<&str, u32> = HashMap::with_capacity(ids.len());
        for (i, id) in ids.iter().enumerate() {
            if let Some((id, _)) = id {
                by_id.entry(id.as_str()).or_insert(i as u32);
            }
        }
        // each object's root, by following parents (a cycle stops at the start)
        let root_of = |start: u32| -> u32 {
            let mut at = start;
            for _ in 0..64 {
                let parent = ids[at as usize]
                    .as_ref()
                    .and_then(|(_, p)| p.as_deref())
                    .and_then(|p| by_id.get(p).copied());
                match parent {
                    Some(p) if p != start => at = p,
                    _ => break,
                }
            }
            at
        };
        let mut keyed: Vec<(u32, u32)> = (0..n as u32)
            .map(|i| {
                let root = if self.items[i as usize].piece_of.is_some() {
                    i
                } else {
                    root_of(i)
                };
                (root, i)
            })
            .collect();
        drop(by_id);
        drop(ids);
        keyed.sort_unstable();
        let members: Vec<u32> = keyed.iter().map(|&(_, i)| i).collect();
        let mut units = Vec::with_capacity(keyed.chunk_by(|a, b| a.0 == b.0).count());
        let mut at = 0u32;
        for group in keyed.chunk_by(|a, b| a.0 == b.0) {
            let mut u = Unit {
                members: at..at + group.len() as u32,
                min: DVec3::splat(f64::INFINITY),
                max: DVec3::splat(f64::NEG_INFINITY),
                triangles: 0,
                baked_area_m2: 0.0,
            };
            at = u.members.end;
            for &(_, i) in group {
                let it = &self.items[i as usize];
                u.min = u.min.min(it.min);
                u.max = u.max.max(it.max);
                u.triangles += u64::from(it.triangles);
                u.baked_area_m2 += it.baked_area_m2;
            }
            if u.min.is_finite() && u.max.is_finite() {
                units.push(u);
            }
        }
        (units, members)
    }
}

impl ModelSink for Partitioner {
    fn header(&mut self, header: &Header) {
        if let Some(f) = self.files.last_mut() {
            f.header = Some(header.clone());
        }
        self.track_targets = header.late_appearances;
        if let Some((frame, _)) = &self.frame {
            if !frame.accepts(&header.crs) {
                self.diagnostics.push(Diagnostic {
                    level: Level::Error,
                    kind: "crs-mismatch",
                    file: self.file_name(),
                    line: None,
                    column: None,
                    object: None,
                    message: format!(
                        "reference system {:?} differs from the city's {:?}; the file's objects are skipped",
                        header.crs.name, frame.crs.name
                    ),
                });
                self.skip_file = true;
                if let Some(f) = self.files.last_mut() {
                    f.used = false;
                }
            }
        }
    }

    fn material(&mut self, material: Material) -> u32 {
        let f = self.files.last_mut().expect("begin_file before reading");
        f.materials.push(material);
        f.materials.len() as u32 - 1
    }

    fn texture(&mut self, texture: Texture) -> u32 {
        let f = self.files.last_mut().expect("begin_file before reading");
        f.textures.push(texture);
        f.textures.len() as u32 - 1
    }

    fn object(&mut self, object: CityObject) {
        if self.skip_file {
            return;
        }
        // the city frame: the first object's file fixes CRS and origin
        if self.frame.is_none() {
            let header = self.files.last().and_then(|f| f.header.clone());
            let crs = header
                .as_ref()
                .map(|h| h.crs.clone())
                .unwrap_or_else(|| Crs::unknown(""));
            let first = object
                .surfaces
                .iter()
                .flat_map(|s| &s.polygons)
                .flat_map(|p| p.exterior.points.first())
                .next()
                .copied();
            let (origin, _) = LocalFrame::choose_origin(
                &crs,
                header.as_ref().and_then(|h| h.envelope.as_ref()),
                first,
            );
            let frame = LocalFrame::new(crs, origin);
            let tf = frame.transform();
            self.frame = Some((frame, tf));
        }
        let tf = self.frame.as_ref().map(|(_, tf)| *tf).expect("set above");
        self.objects += 1;
        let (min, max, _, _) = measure(&object, &tf);
        let wide = (max.x - min.x).max(max.y - min.y) > PIECE_MIN_M;
        if wide && is_ground(&object) {
            let serial = self.objects as u32;
            for piece in cut_into_pieces(&object, &tf) {
                self.push_item(&piece, Some(serial), &tf);
            }
        } else {
            self.push_item(&object, None, &tf);
        }
    }

    fn late_appearance(&mut self, appearance: LateAppearance) {
        if self.skip_file {
            return;
        }
        let target = match &appearance {
            LateAppearance::Material { target, .. } => target,
            LateAppearance::TexCoords { polygon, .. } => polygon,
        };
        if !self.targets_sorted {
            self.targets.sort_unstable();
            self.targets.dedup();
            self.targets_sorted = true;
        }
        let hash = id_hash(target);
        let from = self.targets.partition_point(|&(h, _)| h < hash);
        let to = self.targets.partition_point(|&(h, _)| h <= hash);
        if from == to {
            // the scene builder reports unknown targets; the plan only routes
            return;
        }
        let mut e = Encoder::default();
        e.late(&appearance);
        let span = self.store(&e.bytes);
        for &(_, i) in &self.targets[from..to] {
            self.items[i as usize].late.push(span);
        }
    }
}

/// A 64-bit FNV-1a hash of an id: two ids of one file share it with a
/// chance of about n² / 2⁶⁵, and then a late appearance is also stored with
/// the other id's object, where the scene builder finds no target for it.
fn id_hash(id: &str) -> u64 {
    id.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Box (city frame, metres), triangle estimate and baked area of an object.
fn measure(object: &CityObject, tf: &FrameTransform) -> (DVec3, DVec3, u32, f64) {
    let mut min = DVec3::splat(f64::INFINITY);
    let mut max = DVec3::splat(f64::NEG_INFINITY);
    let mut triangles = 0u64;
    let mut area = 0.0;
    for s in &object.surfaces {
        for p in &s.polygons {
            let mut newell = DVec3::ZERO;
            let ring = &p.exterior.points;
            let local: Vec<DVec3> = ring.iter().map(|&q| tf.to_local_f64(q)).collect();
            for (k, &a) in local.iter().enumerate() {
                if a.is_finite() {
                    min = min.min(a);
                    max = max.max(a);
                }
                let b = local[(k + 1) % local.len()];
                newell += a.cross(b);
            }
            let holes = p.interiors.len() as u64;
            triangles += (ring.len() as u64).saturating_sub(2)
                + p.interiors
                    .iter()
                    .map(|h| h.points.len() as u64)
                    .sum::<u64>()
                + 2 * holes;
            if s.kind.is_baked() && newell.is_finite() {
                area += 0.5 * newell.length();
            }
        }
    }
    (min, max, triangles.min(u64::from(u32::MAX)) as u32, area)
}

/// True when every surface is ground-like: terrain, traffic areas, water,
/// vegetation. Such objects may be cut; buildings and bridges never are.
fn is_ground(object: &CityObject) -> bool {
    !object.surfaces.is_empty()
        && object.surfaces.iter().all(|s| {
            matches!(
                s.kind,
                SurfaceType::Terrain
                    | SurfaceType::Traffic
                    | SurfaceType::Water
                    | SurfaceType::Vegetation
            )
        })
}

/// Cuts a ground object into one object per base cell. A polygon goes
/// whole to the cell under its box's centre, unless it is wider than a cell
/// and has no holes (the long border triangles of a TIN, one large road
/// polygon): then it is clipped to every cell it covers, so that no piece
/// reaches far into other tiles. Neighbouring cells clip along the same
/// lines from the same edges, so the pieces meet without cracks.
fn cut_into_pieces(object: &CityObject, tf: &FrameTransform) -> Vec<CityObject> {
    let mut cells: BTreeMap<(i64, i64), CityObject> = BTreeMap::new();
    for s in &object.surfaces {
        for p in &s.polygons {
            let local: Vec<DVec3> = p
                .exterior
                .points
                .iter()
                .map(|&q| tf.to_local_f64(q))
                .collect();
            let mut lo = DVec2::splat(f64::INFINITY);
            let mut hi = DVec2::splat(f64::NEG_INFINITY);
            for l in &local {
                if l.is_finite() {
                    lo = lo.min(l.truncate());
                    hi = hi.max(l.truncate());
                }
            }
            let wide = lo.is_finite() && (hi - lo).max_element() > BASE_CELL_M;
            let parts: Vec<((i64, i64), skylit_read::Polygon)> = if wide && p.interiors.is_empty() {
                clip_to_cells(p, &local, lo, hi, tf)
            } else {
                let c = if lo.is_finite() {
                    (lo + hi) * 0.5
                } else {
                    DVec2::ZERO
                };
                vec![(cell_of(c), p.clone())]
            };
            for (key, part) in parts {
                let piece = cells.entry(key).or_insert_with(|| CityObject {
                    id: object.id.clone(),
                    kind: object.kind.clone(),
                    parent: object.parent.clone(),
                    surfaces: Vec::new(),
                    lods_present: object.lods_present.clone(),
                    line: object.line,
                });
                // one surface per source surface and cell
                let same = piece.surfaces.last().is_some_and(|last| {
                    last.id == s.id && last.kind == s.kind && last.lod == s.lod
                });
                if !same {
                    piece.surfaces.push(skylit_read::Surface {
                        id: s.id.clone(),
                        kind: s.kind,
                        lod: s.lod,
                        polygons: Vec::new(),
                    });
                }
                piece
                    .surfaces
                    .last_mut()
                    .expect("pushed above")
                    .polygons
                    .push(part);
            }
        }
    }
    cells.into_values().collect()
}

/// The parts of a polygon without holes in each base cell it covers
/// (Sutherland–Hodgman against the cell's square in the city frame),
/// heights and texture coordinates interpolated along the cut edges, each
/// part back in source coordinates. A clipped part keeps the polygon's id
/// only in the cell of the polygon's centre (ids stay unique).
fn clip_to_cells(
    p: &skylit_read::Polygon,
    local: &[DVec3],
    lo: DVec2,
    hi: DVec2,
    tf: &FrameTransform,
) -> Vec<((i64, i64), skylit_read::Polygon)> {
    let uv = p.exterior.uv.as_deref();
    let ring: Vec<Corner> = local
        .iter()
        .enumerate()
        .map(|(k, &q)| Corner {
            p: q,
            uv: uv
                .and_then(|u| u.get(k))
                .map(|&[a, b]| [f64::from(a), f64::from(b)]),
        })
        .collect();
    let home = cell_of((lo + hi) * 0.5);
    let (i0, j0) = cell_of(lo);
    let (i1, j1) = cell_of(hi);
    let mut out = Vec::new();
    for j in j0..=j1 {
        // rows first, then columns: neighbours cut the same edges
        let y0 = j as f64 * BASE_CELL_M;
        let row = clip(&clip(&ring, 1, y0, true), 1, y0 + BASE_CELL_M, false);
        if row.len() < 3 {
            continue;
        }
        for i in i0..=i1 {
            let x0 = i as f64 * BASE_CELL_M;
            let part = clip(&clip(&row, 0, x0, true), 0, x0 + BASE_CELL_M, false);
            if part.len() < 3 {
                continue;
            }
            let points = part.iter().map(|c| tf.to_source(c.p)).collect();
            let uv = p.exterior.uv.as_ref().map(|_| {
                part.iter()
                    .map(|c| c.uv.map_or([0.0; 2], |[a, b]| [a as f32, b as f32]))
                    .collect()
            });
            out.push((
                (i, j),
                skylit_read::Polygon {
                    id: if (i, j) == home { p.id.clone() } else { None },
                    exterior: skylit_read::Ring {
                        id: if (i, j) == home {
                            p.exterior.id.clone()
                        } else {
                            None
                        },
                        points,
                        uv,
                    },
                    interiors: Vec::new(),
                    material: p.material,
                    texture: p.texture,
                    line: p.line,
                    source: None,
                },
            ));
        }
    }
    out
}

/// A polygon corner while clipping: city-frame position and texture
/// coordinates.
#[derive(Debug, Clone, Copy)]
struct Corner {
    p: DVec3,
    uv: Option<[f64; 2]>,
}

/// One Sutherland–Hodgman pass: keeps the part of `ring` with
/// `p[axis] >= at` (`keep_above`) or `<= at`.
fn clip(ring: &[Corner], axis: usize, at: f64, keep_above: bool) -> Vec<Corner> {
    let inside = |c: &Corner| {
        if keep_above {
            c.p[axis] >= at
        } else {
            c.p[axis] <= at
        }
    };
    let mut out = Vec::with_capacity(ring.len() + 2);
    for k in 0..ring.len() {
        let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
        if inside(&a) {
            out.push(a);
        }
        if inside(&a) != inside(&b) {
            // the crossing, always parameterised from the lower end of the
            // edge along the axis so both sides compute the same point
            let (u, v) = if a.p[axis] <= b.p[axis] {
                (a, b)
            } else {
                (b, a)
            };
            let t = (at - u.p[axis]) / (v.p[axis] - u.p[axis]);
            let mut p = u.p + (v.p - u.p) * t;
            p[axis] = at;
            let uv = match (u.uv, v.uv) {
                (Some(x), Some(y)) => Some([x[0] + (y[0] - x[0]) * t, x[1] + (y[1] - x[1]) * t]),
                _ => None,
            };
            out.push(Corner { p, uv });
        }
    }
    out
}

/// The base cell under a point of the city frame.
pub fn cell_of(p: DVec2) -> (i64, i64) {
    (
        (p.x / BASE_CELL_M).floor() as i64,
        (p.y / BASE_CELL_M).floor() as i64,
    )
}

/// Builds the quadtree over the units and fills `plan.tiles` with its
/// leaves and their halos.
fn quadtree(plan: &mut Plan, units: &[Unit], unit_items: &[u32], limits: &LeafLimits) {
    if units.is_empty() {
        return;
    }
    // the root: the smallest power-of-two square of base cells over every centre
    let cells: Vec<(i64, i64)> = units.iter().map(|u| cell_of(u.centre())).collect();
    let (i0, j0) = cells
        .iter()
        .fold((i64::MAX, i64::MAX), |(a, b), &(i, j)| (a.min(i), b.min(j)));
    let (i1, j1) = cells
        .iter()
        .fold((i64::MIN, i64::MIN), |(a, b), &(i, j)| (a.max(i), b.max(j)));
    let span = ((i1 - i0).max(j1 - j0) + 1) as u64;
    let levels = span.next_power_of_two().trailing_zeros();
    plan.levels = levels + 1;
    plan.root_side_m = BASE_CELL_M * (1u64 << levels) as f64;
    plan.root_min = DVec2::new(i0 as f64, j0 as f64) * BASE_CELL_M;

    // split nodes that are too large (by the limits, or wider than --tile-size)
    let too_big = |side_m: f64, members: &[u32]| -> bool {
        if side_m <= BASE_CELL_M {
            return false;
        }
        if let Some(t) = limits.tile_size_m {
            return side_m > t;
        }
        let triangles: u64 = members.iter().map(|&u| units[u as usize].triangles).sum();
        let area: f64 = members
            .iter()
            .map(|&u| units[u as usize].baked_area_m2)
            .sum();
        let texels = area / (limits.texel_size_m * limits.texel_size_m);
        triangles > limits.triangles || texels > limits.texels as f64
    };
    let mut leaves: Vec<(TileKey, Vec<u32>)> = Vec::new();
    let mut stack = vec![(
        TileKey {
            level: 0,
            x: 0,
            y: 0,
        },
        (0..units.len() as u32).collect::<Vec<u32>>(),
    )];
    while let Some((key, members)) = stack.pop() {
        let side_cells = 1i64 << (levels - key.level);
        let side_m = side_cells as f64 * BASE_CELL_M;
        if !too_big(side_m, &members) {
            leaves.push((key, members));
            continue;
        }
        let half = side_cells / 2;
        let mut quads: [Vec<u32>; 4] = Default::default();
        for u in members {
            let (i, j) = cells[u as usize];
            let qx = ((i - i0 - key.x as i64 * side_cells) >= half) as usize;
            let qy = ((j - j0 - key.y as i64 * side_cells) >= half) as usize;
            quads[qy * 2 + qx].push(u);
        }
        // children in reverse so that the stack pops them in Morton order
        for q in (0..4).rev() {
            let members = std::mem::take(&mut quads[q]);
            if members.is_empty() {
                continue;
            }
            stack.push((
                TileKey {
                    level: key.level + 1,
                    x: key.x * 2 + (q % 2) as u32,
                    y: key.y * 2 + (q / 2) as u32,
                },
                members,
            ));
        }
    }
    leaves.sort_by_key(|(k, _)| (k.level, morton(k.x, k.y)));

    // halos: units whose box comes within the halo of the leaf's square
    let mut by_cell: BTreeMap<(i64, i64), Vec<u32>> = BTreeMap::new();
    let mut reach = 0.0f64;
    for (u, &c) in cells.iter().enumerate() {
        by_cell.entry(c).or_default().push(u as u32);
        let unit = &units[u];
        let half = ((unit.max - unit.min) * 0.5).truncate();
        reach = reach.max(half.x).max(half.y);
    }
    for (key, members) in leaves {
        let side_m = BASE_CELL_M * (1u64 << (levels - key.level)) as f64;
        let min = plan.root_min + DVec2::new(key.x as f64, key.y as f64) * side_m;
        let max = min + DVec2::splat(side_m);
        // the halo surrounds the content, which may reach beyond the square
        let (content_lo, content_hi) = members.iter().fold((min, max), |(lo, hi), &u| {
            let unit = &units[u as usize];
            (lo.min(unit.min.truncate()), hi.max(unit.max.truncate()))
        });
        let lo = content_lo - DVec2::splat(plan.halo_m);
        let hi = content_hi + DVec2::splat(plan.halo_m);
        let (ci0, cj0) = cell_of(lo - DVec2::splat(reach));
        let (ci1, cj1) = cell_of(hi + DVec2::splat(reach));
        let mut own: Vec<u32> = members.clone();
        own.sort_unstable();
        let mut halo_units = Vec::new();
        for (_, list) in (ci0..=ci1).flat_map(|i| by_cell.range((i, cj0)..=(i, cj1))) {
            for &u in list {
                let unit = &units[u as usize];
                let overlaps = unit.max.x >= lo.x
                    && unit.min.x <= hi.x
                    && unit.max.y >= lo.y
                    && unit.min.y <= hi.y;
                if overlaps && own.binary_search(&u).is_err() {
                    halo_units.push(u);
                }
            }
        }
        let items_of = |list: &[u32]| {
            let mut items: Vec<u32> = list
                .iter()
                .flat_map(|&u| {
                    let r = &units[u as usize].members;
                    unit_items[r.start as usize..r.end as usize].iter().copied()
                })
                .collect();
            items.sort_unstable();
            items
        };
        let triangles = members.iter().map(|&u| units[u as usize].triangles).sum();
        plan.tiles.push(PlanTile {
            key,
            min,
            max,
            content: items_of(&members),
            halo: items_of(&halo_units),
            triangles,
        });
    }
}

/// Interleaves the bits of x and y (x in the even bits).
fn morton(x: u32, y: u32) -> u64 {
    let spread = |v: u32| {
        let mut v = u64::from(v);
        v = (v | (v << 16)) & 0x0000_FFFF_0000_FFFF;
        v = (v | (v << 8)) & 0x00FF_00FF_00FF_00FF;
        v = (v | (v << 4)) & 0x0F0F_0F0F_0F0F_0F0F;
        v = (v | (v << 2)) & 0x3333_3333_3333_3333;
        (v | (v << 1)) & 0x5555_5555_5555_5555
    };
    spread(x) | (spread(y) << 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_interleaves() {
        assert_eq!(morton(0, 0), 0);
        assert_eq!(morton(1, 0), 1);
        assert_eq!(morton(0, 1), 2);
        assert_eq!(morton(3, 3), 15);
    }

    #[test]
    fn cells_floor_negative_coordinates() {
        assert_eq!(cell_of(DVec2::new(-0.5, 31.9)), (-1, 0));
        assert_eq!(cell_of(DVec2::new(32.0, -32.0)), (1, -1));
    }
}
