//! Charts: groups of baked triangles that share one orthographic projection
//! (or, for a wall strip, one projection per wall, side by side).
//!
//! Grouping works on facets. A facet of a building surface (roof, wall, door,
//! …) is one whole polygon, so a polygon is never cut by a chart seam. A facet
//! of a relief-like surface (terrain, traffic, water, vegetation) is one
//! triangle, because a TIN may arrive as one polygon of thousands of
//! triangles. Facets join a chart by region growing over shared edges when
//! they belong to the same surface and
//! - building surfaces: are coplanar (normals within [`PLANAR_MAX_DEG`], plane
//!   offset within [`PLANAR_MAX_OFFSET_M`]) — projection without distortion;
//! - relief surfaces: have normals within [`RELIEF_MAX_DEG`] of the seed's
//!   and are projected onto the chart's area-weighted mean plane; the area
//!   distortion is at most `1 - cos(10°)` = 1.5 %;
//!
//! and the chart stays compact: extent at most a quarter page at the estimated
//! texel size, and its bounding box (along the seed's minimal rectangle) at
//! least [`MIN_FILL`] fillable by free facets of the surface — so terrain
//! around building footprints becomes strips, not big rectangles with holes.
//! Growth takes the candidate that enlarges the box least first.
//!
//! Then, in order:
//! - charts whose triangles overlap in their plane (folded or duplicated
//!   faces) are split, with a warning;
//! - vertical walls (|n.z| < `strip::STRIP_MAX_NZ`) of one object whose plan edges
//!   meet (one wall's right end is the next one's left end) are unrolled into
//!   a wall strip while the strip's box stays [`MIN_FILL`] covered: u runs
//!   around the building without a seam at the corners, v is the height.
//!
//! Walls (|n.z| < [`WALL_MAX_NZ`]) get u horizontal and v up; other charts
//! the sides of their minimal-area bounding rectangle, long side as u.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use glam::{Vec2, Vec3};
use skylit_read::SurfaceType;
use skylit_scene::Scene;

use crate::geom2::{min_area_rect_axis, triangles_overlap};
use crate::{AtlasOptions, AtlasWarning};

/// Building facets join a chart only when their normals differ by at most this (degrees).
pub const PLANAR_MAX_DEG: f32 = 1.0;
/// … and their vertices lie at most this far from the seed's plane (metres).
pub const PLANAR_MAX_OFFSET_M: f32 = 0.02;
/// Relief triangles join a chart when their normal is within this of the seed's (degrees).
pub const RELIEF_MAX_DEG: f32 = 10.0;
/// Least fraction of a chart's bounding box its triangles must cover when it grows.
pub const MIN_FILL: f32 = 0.8;
/// Charts whose normal has |z| below this are walls: u horizontal, v up.
pub const WALL_MAX_NZ: f32 = 0.5;

/// A part of a chart with its own orthographic projection: the whole chart,
/// or one wall of a wall strip.
///
/// Plane coordinates of a point p are `a = (p - origin)·axis_u - plane_offset_m[0]`,
/// `b = (p - origin)·axis_v - plane_offset_m[1]` (metres, 0 ≤ a, b ≤ the
/// chart's extent).
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    /// Index into [`Chart::triangles`] of the piece's first triangle; the
    /// piece runs to the next piece's start.
    pub start: u32,
    /// Index into `Scene::surfaces`.
    pub surface: u32,
    /// A vertex of the piece (local metres) that plane coordinates start from.
    pub origin: Vec3,
    /// Subtracted from the plane coordinates so that the chart starts at 0.
    pub plane_offset_m: [f32; 2],
    /// Unit u axis in the local frame.
    pub axis_u: Vec3,
    /// Unit v axis in the local frame.
    pub axis_v: Vec3,
}

impl Piece {
    /// Plane coordinates (metres) of a local point.
    pub fn plane_coords(&self, p_local: Vec3) -> Vec2 {
        let d = p_local - self.origin;
        Vec2::new(d.dot(self.axis_u), d.dot(self.axis_v)) - Vec2::from(self.plane_offset_m)
    }
}

/// One chart: triangles of one object, projected orthographically and placed
/// on a page.
///
/// Usually one piece: (near-)coplanar triangles of one surface. A wall strip
/// has one piece per wall: walls of a building that follow each other around
/// it (one's right edge is the next one's left edge) are unrolled side by
/// side, each projected onto its own plane, so u runs along the facade
/// without a seam at the corners and v is the height. Chart texel coordinates
/// are `a / texel_m[0] + 0.5` (same for b), so every texel the chart's
/// triangles touch lies in `0..size`.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Index into `Scene::objects`.
    pub object: u32,
    /// Index into `Scene::surfaces` of the first piece.
    pub surface: u32,
    /// Indices into `Scene::triangles`, piece by piece.
    pub triangles: Vec<u32>,
    /// The pieces, by `start`; at least one.
    pub pieces: Vec<Piece>,
    /// Unit normal of the first piece's projection plane (`axis_u × axis_v`).
    pub normal: Vec3,
    /// Largest a and b of the chart's triangles (metres).
    pub extent_m: [f32; 2],
    /// Nominal texel size of this chart (metres): the atlas's, or coarser
    /// for a chart larger than a page.
    pub texel_size_m: f32,
    /// Texel size along u and v (metres), between half and all of
    /// `texel_size_m`: a chart gets up to 3 more texels a side so that it
    /// fills its block-rounded slot.
    pub texel_m: [f32; 2],
    /// Texels the chart may touch, along u and v.
    pub size: [u32; 2],
    /// Page index.
    pub page: u32,
    /// Page texel of the chart's texel (0, 0).
    pub offset: [u32; 2],
    /// The slot reserved on the page: x, y, width, height in texels, all
    /// multiples of [`crate::BLOCK_TEXELS`]; the chart plus its gutter.
    pub slot: [u32; 4],
    /// Texels whose footprint touches one of the chart's triangles.
    pub covered_texels: u32,
}

impl Chart {
    /// The piece of the chart's `k`-th triangle (`triangles[k]`).
    pub fn piece_of(&self, k: usize) -> &Piece {
        let i = self.pieces.partition_point(|p| p.start as usize <= k);
        &self.pieces[i.saturating_sub(1)]
    }

    /// Plane coordinates (metres) of a point of the chart's `k`-th triangle.
    pub fn plane_coords(&self, k: usize, p_local: Vec3) -> Vec2 {
        self.piece_of(k).plane_coords(p_local)
    }

    /// Chart texel coordinates (texel i spans i..i+1) of a point of the
    /// chart's `k`-th triangle.
    pub fn chart_texel_coords(&self, k: usize, p_local: Vec3) -> Vec2 {
        self.plane_coords(k, p_local) / Vec2::from(self.texel_m) + Vec2::splat(0.5)
    }

    /// Page texel coordinates (texel i spans i..i+1) of a point of the
    /// chart's `k`-th triangle.
    pub fn page_texel_coords(&self, k: usize, p_local: Vec3) -> [f32; 2] {
        let c = self.chart_texel_coords(k, p_local);
        [c.x + self.offset[0] as f32, c.y + self.offset[1] as f32]
    }

    /// Texels along u and v the chart touches at texel size `t`.
    pub(crate) fn size_at(extent_m: [f32; 2], t: f32) -> [u32; 2] {
        extent_m.map(|e| (e / t + 0.5).floor() as u32 + 1)
    }
}

/// Surfaces that are grouped triangle by triangle with bounded normal deviation.
fn is_relief(kind: SurfaceType) -> bool {
    matches!(
        kind,
        SurfaceType::Terrain | SurfaceType::Traffic | SurfaceType::Water | SurfaceType::Vegetation
    )
}

/// A unit of grouping: a polygon's triangles, or one triangle of a relief surface.
struct Facet {
    triangles: Vec<u32>,
    normal: Vec3,
    surface: u32,
    relief: bool,
    area: f32,
}

/// Groups the baked triangles of `scene` into charts with plane frames and
/// extents (texel size and placement are filled in later).
pub(crate) fn build_charts(
    scene: &Scene,
    options: &AtlasOptions,
    texel_estimate_m: f32,
    warnings: &mut Vec<AtlasWarning>,
) -> Vec<Chart> {
    let facets = collect_facets(scene, warnings);
    let adjacency = facet_adjacency(scene, &facets);
    let max_extent_m = (options.page_size / 4) as f32 * texel_estimate_m;
    let groups = grow_regions(scene, &facets, &adjacency, max_extent_m);
    let mut charts = Vec::with_capacity(groups.len());
    for g in groups {
        let chart = make_chart(scene, &facets, &g);
        split_overlaps(scene, chart, &mut charts, warnings);
    }
    crate::strip::build_strips(scene, charts, max_extent_m)
}

/// Pair tests that [`split_overlaps`] may spend on a chart of `n`
/// triangles, for the search and again for the split: a clean chart needs a
/// few per triangle; thousands of stacked copies of one face would need n².
fn overlap_work(n: usize) -> u64 {
    64 * n as u64 + 65_536
}

/// Pushes `chart`, or, when two of its triangles overlap in the plane (a
/// folded or self-overlapping polygon, duplicated faces), several charts
/// whose triangles do not overlap, with a warning.
///
/// Most charts have no overlap, and the sweep that shows it looks at a few
/// pairs a triangle. A chart with overlaps is split greedily (each triangle
/// joins the first part it does not overlap). Both steps have a work cap
/// ([`overlap_work`]): past it (stacked copies of one face, thousands of
/// polygons over each other) the chart is split by polygon instead, and a
/// polygon whose own triangles overlap (a fallback triangulation) by
/// triangle. That costs more charts but stays linear.
fn split_overlaps(
    scene: &Scene,
    chart: Chart,
    out: &mut Vec<Chart>,
    warnings: &mut Vec<AtlasWarning>,
) {
    let q: Vec<[Vec2; 3]> = chart
        .triangles
        .iter()
        .map(|&t| {
            scene.triangles[t as usize]
                .p
                .map(|p| chart.pieces[0].plane_coords(p))
        })
        .collect();
    let boxes: Vec<(Vec2, Vec2)> = q
        .iter()
        .map(|t| (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2])))
        .collect();
    let work = std::cell::Cell::new(overlap_work(q.len()));
    // false also once the work is spent (checked by the callers)
    let hit = |i: usize, j: usize| {
        let left = work.get();
        if left == 0 {
            return false;
        }
        work.set(left - 1);
        let (a, b) = (boxes[i], boxes[j]);
        a.0.cmplt(b.1).all() && b.0.cmplt(a.1).all() && triangles_overlap(&q[i], &q[j])
    };
    // sweep along u for any overlapping pair
    let mut order: Vec<usize> = (0..q.len()).collect();
    order.sort_by(|&a, &b| boxes[a].0.x.total_cmp(&boxes[b].0.x).then(a.cmp(&b)));
    let mut open: Vec<usize> = Vec::new();
    let mut any = false;
    'sweep: for &i in &order {
        open.retain(|&j| boxes[j].1.x > boxes[i].0.x);
        for &j in &open {
            if hit(i, j) {
                any = true;
                break 'sweep;
            }
            if work.get() == 0 {
                break 'sweep;
            }
        }
        open.push(i);
    }
    if !any && work.get() > 0 {
        out.push(chart);
        return;
    }
    // greedy: each triangle joins the first part it does not overlap
    work.set(overlap_work(q.len()));
    let mut parts: Vec<Vec<usize>> = Vec::new();
    for i in 0..q.len() {
        match parts.iter_mut().find(|p| p.iter().all(|&j| !hit(i, j))) {
            Some(p) if work.get() > 0 => p.push(i),
            _ if work.get() > 0 => parts.push(vec![i]),
            _ => break,
        }
    }
    let tri_sets: Vec<Vec<u32>> = if work.get() > 0 {
        parts
            .iter()
            .map(|p| p.iter().map(|&i| chart.triangles[i]).collect())
            .collect()
    } else {
        split_by_polygon(scene, &chart, &q)
    };
    // the work ran out on a chart that the split by polygon leaves whole
    // (one large polygon whose long thin triangles' boxes overlap: a
    // 100 000-spike star): nothing overlaps, nothing to warn about
    if tri_sets.len() == 1 {
        out.push(chart);
        return;
    }
    warnings.push(AtlasWarning::OverlappingTriangles {
        object: scene
            .objects
            .get(chart.object as usize)
            .map(|o| o.id.clone())
            .unwrap_or_default(),
        triangles: chart.triangles.len() as u32,
        charts: tri_sets.len() as u32,
    });
    for tris in tri_sets {
        out.push(frame_chart(scene, tris, chart.normal, chart.surface));
    }
}

/// The chart's triangles by polygon (the triangles of one polygon cover it
/// once when its triangulation passed the area check); a polygon whose
/// triangles overlap each other (some face backwards: the fallback's fan)
/// by triangle. `q`: the triangles in the chart's plane.
fn split_by_polygon(scene: &Scene, chart: &Chart, q: &[[Vec2; 3]]) -> Vec<Vec<u32>> {
    let mut by_poly: Vec<(u32, usize)> = chart
        .triangles
        .iter()
        .enumerate()
        .map(|(k, &t)| (scene.triangles[t as usize].polygon, k))
        .collect();
    by_poly.sort_unstable();
    let mut sets = Vec::new();
    for run in by_poly.chunk_by(|a, b| a.0 == b.0) {
        let (signed, absolute) = run.iter().fold((0.0f64, 0.0f64), |(s, a), &(_, k)| {
            let x = f64::from(crate::geom2::cross2(q[k][0], q[k][1], q[k][2]));
            (s + x, a + x.abs())
        });
        let tris = run.iter().map(|&(_, k)| chart.triangles[k]);
        if absolute <= signed.abs() * (1.0 + 1e-4) {
            sets.push(tris.collect());
        } else {
            sets.extend(tris.map(|t| vec![t]));
        }
    }
    sets
}

/// Collect facets: whole polygons of building surfaces, single triangles of relief.
fn collect_facets(scene: &Scene, warnings: &mut Vec<AtlasWarning>) -> Vec<Facet> {
    let mut facets = Vec::new();
    for (pi, poly) in scene.polygons.iter().enumerate() {
        let Some(surface) = scene.surfaces.get(poly.surface as usize) else {
            continue;
        };
        if !scene.surface_is_baked(surface) {
            continue;
        }
        if poly.triangles.end as usize > scene.triangles.len() {
            warnings.push(AtlasWarning::BadTriangleRange { polygon: pi as u32 });
            continue;
        }
        let finite = |t: &u32| scene.triangles[*t as usize].p.iter().all(|p| p.is_finite());
        if !poly.triangles.clone().all(|t| finite(&t)) {
            warnings.push(AtlasWarning::NonFiniteTriangles { polygon: pi as u32 });
        }
        let relief = is_relief(surface.kind);
        let tri_normal = |t: u32| {
            let p = scene.triangles[t as usize].p;
            (p[1] - p[0]).cross(p[2] - p[0])
        };
        let fallback = if poly.normal.is_finite() && poly.normal.length_squared() > 0.5 {
            poly.normal.normalize()
        } else {
            let n: Vec3 = poly.triangles.clone().filter(finite).map(tri_normal).sum();
            n.try_normalize().unwrap_or(Vec3::Z)
        };
        if relief {
            for t in poly.triangles.clone().filter(finite) {
                let n2 = tri_normal(t);
                facets.push(Facet {
                    triangles: vec![t],
                    normal: n2.try_normalize().unwrap_or(fallback),
                    surface: poly.surface,
                    relief,
                    area: n2.length() * 0.5,
                });
            }
        } else if poly.triangles.clone().any(|t| finite(&t)) {
            let area = poly
                .triangles
                .clone()
                .filter(finite)
                .map(|t| tri_normal(t).length() * 0.5)
                .sum();
            facets.push(Facet {
                triangles: poly.triangles.clone().filter(finite).collect(),
                normal: fallback,
                surface: poly.surface,
                relief,
                area,
            });
        }
    }
    facets
}

/// Vertex key for edge matching: millimetres (i64 so big local extents fit).
fn vkey(p: Vec3) -> [i64; 3] {
    [p.x, p.y, p.z].map(|c| (c as f64 * 1000.0).round() as i64)
}

/// An edge shared by more facets than this (bad data: a fan of faces on
/// one edge, stacked copies of a face) links them in a chain and to its
/// first facet instead of each to each, so k copies cost O(k) links, not k².
const EDGE_LINKS_ALL_MAX: usize = 8;

/// Facets sharing an edge (in either direction), deduplicated, ascending.
fn facet_adjacency(scene: &Scene, facets: &[Facet]) -> Vec<Vec<u32>> {
    let mut edges: Vec<([i64; 3], [i64; 3], u32)> = Vec::new();
    for (fi, f) in facets.iter().enumerate() {
        for &t in &f.triangles {
            let k = scene.triangles[t as usize].p.map(vkey);
            for i in 0..3 {
                let (a, b) = (k[i], k[(i + 1) % 3]);
                if a != b {
                    edges.push((a.min(b), a.max(b), fi as u32));
                }
            }
        }
    }
    edges.sort_unstable();
    edges.dedup();
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); facets.len()];
    let mut link = |a: u32, b: u32| {
        adj[a as usize].push(b);
        adj[b as usize].push(a);
    };
    for run in edges.chunk_by(|x, y| x.0 == y.0 && x.1 == y.1) {
        // facets ascending, each once (the sort and dedup above)
        if run.len() <= EDGE_LINKS_ALL_MAX {
            for (k, a) in run.iter().enumerate() {
                for b in &run[k + 1..] {
                    link(a.2, b.2);
                }
            }
        } else {
            for k in 1..run.len() {
                link(run[0].2, run[k].2);
                if k > 1 {
                    link(run[k - 1].2, run[k].2);
                }
            }
        }
    }
    for a in &mut adj {
        a.sort_unstable();
        a.dedup();
    }
    adj
}

/// The seed frame used while growing: wall axes or east-based axes.
fn seed_axes(n: Vec3) -> (Vec3, Vec3) {
    let u = if n.z.abs() < WALL_MAX_NZ {
        Vec3::Z.cross(n).try_normalize()
    } else {
        (Vec3::X - n * n.x).try_normalize()
    }
    .unwrap_or_else(|| n.any_orthonormal_vector());
    (u, n.cross(u))
}

/// Facets by the ground-plan cell of their centroid, for "which free facets
/// lie in this box" while growing.
struct FacetGrid {
    cell_m: f32,
    cells: std::collections::HashMap<(i32, i32), Vec<u32>>,
}

impl FacetGrid {
    fn new(scene: &Scene, facets: &[Facet]) -> FacetGrid {
        let cell_m = 8.0;
        let mut cells: std::collections::HashMap<(i32, i32), Vec<u32>> = Default::default();
        for (i, f) in facets.iter().enumerate() {
            let c = Self::centroid(scene, f);
            let key = ((c.x / cell_m).floor() as i32, (c.y / cell_m).floor() as i32);
            cells.entry(key).or_default().push(i as u32);
        }
        FacetGrid { cell_m, cells }
    }

    fn centroid(scene: &Scene, f: &Facet) -> Vec3 {
        let p = scene.triangles[f.triangles[0] as usize].p;
        (p[0] + p[1] + p[2]) / 3.0
    }

    /// Calls `f` for every facet whose first triangle's centroid lies in the
    /// ground-plan cells over `lo..hi`, in a fixed order (cells row by row,
    /// facets ascending), so sums over them are deterministic.
    fn for_each_in(&self, lo: Vec3, hi: Vec3, mut f: impl FnMut(u32)) {
        let (x0, x1) = (
            (lo.x / self.cell_m).floor() as i32,
            (hi.x / self.cell_m).floor() as i32,
        );
        let (y0, y1) = (
            (lo.y / self.cell_m).floor() as i32,
            (hi.y / self.cell_m).floor() as i32,
        );
        for y in y0..=y1 {
            for x in x0..=x1 {
                if let Some(list) = self.cells.get(&(x, y)) {
                    list.iter().for_each(|&i| f(i));
                }
            }
        }
    }
}

/// Region growing over facets; returns groups of facet indices.
fn grow_regions(
    scene: &Scene,
    facets: &[Facet],
    adjacency: &[Vec<u32>],
    max_extent_m: f32,
) -> Vec<Vec<u32>> {
    let cos_planar = PLANAR_MAX_DEG.to_radians().cos();
    let cos_relief = RELIEF_MAX_DEG.to_radians().cos();
    let mut assigned = vec![false; facets.len()];
    let mut groups = Vec::new();
    let mut heap = BinaryHeap::new();
    let grid = FacetGrid::new(scene, facets);
    for seed in 0..facets.len() {
        if assigned[seed] {
            continue;
        }
        assigned[seed] = true;
        let sf = &facets[seed];
        let n0 = sf.normal;
        let (mut u0, mut v0) = seed_axes(n0);
        let p0 = scene.triangles[sf.triangles[0] as usize].p[0];
        if n0.z.abs() >= WALL_MAX_NZ {
            // measure boxes along the seed's own minimal rectangle, so a
            // rotated roof or street is not judged by its east-north box
            let pts: Vec<Vec2> = sf
                .triangles
                .iter()
                .flat_map(|&t| scene.triangles[t as usize].p)
                .map(|x| Vec2::new((x - p0).dot(u0), (x - p0).dot(v0)))
                .collect();
            let a = min_area_rect_axis(&pts);
            let (nu, nv) = (u0 * a.x + v0 * a.y, u0 * -a.y + v0 * a.x);
            u0 = nu.normalize_or(u0);
            v0 = nv.normalize_or(v0);
        }
        let project = |f: &Facet| {
            let (mut lo, mut hi) = (Vec2::MAX, Vec2::MIN);
            let mut off = 0.0f32;
            let mut area = 0.0f32;
            for &t in &f.triangles {
                let p = scene.triangles[t as usize].p;
                let q = p.map(|x| Vec2::new((x - p0).dot(u0), (x - p0).dot(v0)));
                for (x, qq) in p.iter().zip(q) {
                    lo = lo.min(qq);
                    hi = hi.max(qq);
                    off = off.max((*x - p0).dot(n0).abs());
                }
                area += crate::geom2::cross2(q[0], q[1], q[2]).abs() * 0.5;
            }
            (lo, hi, off, area)
        };
        let (mut lo, mut hi, _, mut area) = project(sf);
        let mut group = vec![seed as u32];
        // candidates by the bounding-box area they would give (smallest first),
        // so a chart fills its box before it grows; keys go stale as the box
        // grows and are refreshed when popped
        let box_key = |lo: Vec2, hi: Vec2, f: &Facet| {
            let (flo, fhi, _, _) = project(f);
            let e = hi.max(fhi) - lo.min(flo);
            (e.x * e.y).max(0.0).to_bits()
        };
        heap.clear();
        for &g in &adjacency[seed] {
            heap.push(Reverse((box_key(lo, hi, &facets[g as usize]), g)));
        }
        while let Some(Reverse((key, fi))) = heap.pop() {
            let f = &facets[fi as usize];
            if assigned[fi as usize] || f.surface != sf.surface || f.relief != sf.relief {
                continue;
            }
            let fresh = box_key(lo, hi, f);
            if fresh > key {
                heap.push(Reverse((fresh, fi)));
                continue;
            }
            let cos = f.normal.dot(n0);
            let (flo, fhi, off, farea) = project(f);
            let ok_plane = if sf.relief {
                cos >= cos_relief
            } else {
                cos >= cos_planar && off <= PLANAR_MAX_OFFSET_M
            };
            if !ok_plane {
                continue;
            }
            let (nlo, nhi) = (lo.min(flo), hi.max(fhi));
            let ext = nhi - nlo;
            if ext.x > max_extent_m || ext.y > max_extent_m {
                continue;
            }
            let box_area = (ext.x * ext.y).max(1e-12);
            let old_box = ((hi - lo).x * (hi - lo).y).max(1e-12);
            if box_area > old_box * 1.0001 && (area + farea) / box_area < MIN_FILL {
                // the box may grow when free facets of the surface can fill
                // it (the rest of a terrain row); not across a footprint hole.
                // Facets only partly inside count with the inside share of
                // their own box (irregular TINs of long slivers)
                let (blo, bhi) = (nlo - Vec2::splat(1e-3), nhi + Vec2::splat(1e-3));
                let corners = [
                    p0 + u0 * blo.x + v0 * blo.y,
                    p0 + u0 * bhi.x + v0 * blo.y,
                    p0 + u0 * bhi.x + v0 * bhi.y,
                    p0 + u0 * blo.x + v0 * bhi.y,
                ];
                let (clo, chi) = corners
                    .iter()
                    .fold((Vec3::MAX, Vec3::MIN), |(a, b), c| (a.min(*c), b.max(*c)));
                let slack = Vec3::splat(ext.max_element() * 0.2 + 0.1);
                let mut extra = 0.0f32;
                grid.for_each_in(clo - slack, chi + slack, |g| {
                    let gf = &facets[g as usize];
                    if assigned[g as usize] || g == fi || gf.surface != sf.surface {
                        return;
                    }
                    // a facet counts with the share of its box inside the new box
                    let (glo, ghi, _, garea) = project(gf);
                    let inter = (ghi.min(bhi) - glo.max(blo)).max(Vec2::ZERO);
                    let own = (ghi - glo).max(Vec2::splat(1e-9));
                    let share = ((inter.x * inter.y) / (own.x * own.y)).min(1.0);
                    if share > 0.0 {
                        extra += garea * share;
                    }
                });
                if (area + farea + extra) / box_area < MIN_FILL {
                    continue;
                }
            }
            assigned[fi as usize] = true;
            group.push(fi);
            lo = nlo;
            hi = nhi;
            area += farea;
            for &g in &adjacency[fi as usize] {
                if !assigned[g as usize] {
                    heap.push(Reverse((box_key(lo, hi, &facets[g as usize]), g)));
                }
            }
        }
        groups.push(group);
    }
    groups
}

/// Builds a chart's frame and extent from its facets.
fn make_chart(scene: &Scene, facets: &[Facet], group: &[u32]) -> Chart {
    // projection plane: area-weighted mean normal (exact for coplanar facets)
    let first = &facets[group[0] as usize];
    let n_sum: Vec3 = group
        .iter()
        .map(|&f| facets[f as usize].normal * facets[f as usize].area.max(1e-9))
        .sum();
    let normal = n_sum.try_normalize().unwrap_or(first.normal);
    let mut triangles: Vec<u32> = group
        .iter()
        .flat_map(|&f| facets[f as usize].triangles.iter().copied())
        .collect();
    triangles.sort_unstable();
    frame_chart(scene, triangles, normal, first.surface)
}

/// Builds a chart over `triangles` projected along `normal`: axes, origin, extent.
fn frame_chart(scene: &Scene, triangles: Vec<u32>, normal: Vec3, surface: u32) -> Chart {
    let (mut u, mut v) = seed_axes(normal);
    let pts = |u: Vec3, v: Vec3| -> Vec<Vec2> {
        triangles
            .iter()
            .flat_map(|&t| scene.triangles[t as usize].p)
            .map(|p| Vec2::new(p.dot(u), p.dot(v)))
            .collect()
    };

    // orientation: walls keep u horizontal; others the minimal-area rectangle
    if normal.z.abs() >= WALL_MAX_NZ {
        let axis = min_area_rect_axis(&pts(u, v));
        let (nu, nv) = (u * axis.x + v * axis.y, u * -axis.y + v * axis.x);
        u = nu.normalize();
        v = nv.normalize();
    }
    let q = pts(u, v);
    let (mut lo, mut hi) = (Vec2::MAX, Vec2::MIN);
    for p in &q {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    if normal.z.abs() >= WALL_MAX_NZ && (hi - lo).y > (hi - lo).x {
        // long side along u: rotate the frame by 90° (keeps u × v = n)
        let (nu, nv) = (v, -u);
        u = nu;
        v = nv;
        lo = Vec2::MAX;
        hi = Vec2::MIN;
        for p in pts(u, v) {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    // plane coordinates are measured from a vertex of the chart: differences
    // of nearby f32 points are exact, so scenes far from their local origin
    // keep sub-millimetre chart coordinates
    let origin = scene.triangles[triangles[0] as usize].p[0];
    let mut piece = Piece {
        start: 0,
        surface,
        origin,
        plane_offset_m: [0.0; 2],
        axis_u: u,
        axis_v: v,
    };
    let (mut lo, mut hi) = (Vec2::MAX, Vec2::MIN);
    for &t in &triangles {
        for p in scene.triangles[t as usize].p {
            let q = piece.plane_coords(p);
            lo = lo.min(q);
            hi = hi.max(q);
        }
    }
    piece.plane_offset_m = [lo.x, lo.y];
    Chart {
        object: scene.surfaces[surface as usize].object,
        surface,
        triangles,
        pieces: vec![piece],
        normal,
        extent_m: [(hi.x - lo.x).max(0.0), (hi.y - lo.y).max(0.0)],
        texel_size_m: 0.0,
        texel_m: [0.0; 2],
        size: [0, 0],
        page: 0,
        offset: [0, 0],
        slot: [0; 4],
        covered_texels: 0,
    }
}
