//! The exact per-direction backend: the paper's parallel projection
//! (section 7.3) without a fixed-resolution image, an "irregular z-buffer"
//! (Johnson et al. 2005) whose samples are the bake's own points.
//!
//! Once per job the points are laid out in groups of 4 (origin and normal
//! as lanes, one stream) and the triangles prepared. Then, for each direction
//! `ω` of the set:
//!
//! 1. **Project and bin the points**: every point in front of its surface
//!    (`ω·n > 0`, the driver's own test bit for bit) is projected onto the
//!    plane ⟂ `ω` (the depth images' axes,
//!    [`crate::depthmap::image_basis`]), 4 at a time, and binned into a 2D
//!    grid over the projection of the points' box whose cell holds about
//!    [`POINTS_PER_CELL`] points on average, by a counting sort into one
//!    array of 16-byte records (the ray origin and the point's index: the
//!    projection is recomputed from the origin where it is needed, with
//!    the same operations). Each cell keeps its lowest depth, and so does
//!    each block of 8 × 8 cells (`BLOCK`).
//! 2. **Rasterise the triangles conservatively over the cells**: first 8
//!    consecutive triangles at a time (`RUN`, a sphere around them, made
//!    once per job): a run whose sphere misses the grid, or whose top is
//!    below every point of the blocks under it, is dropped whole (an
//!    eighth of the backend's instructions on the bench city's share jobs
//!    went to such triangles one by one). Then a triangle
//!    whose highest corner is below every point, or below every point of
//!    the blocks under its box, is dropped at once (most are: a batch's
//!    points cover a small part of their projected box). Otherwise, per
//!    grid row, the columns its projection (grown by a rounding margin)
//!    touches, in the blocks with a point below its top; per cell, only
//!    the points below the triangle's plane over that cell (the plane's
//!    largest depth at the cell's corners, capped by the highest corner)
//!    can be behind it, so a cell whose lowest point is above that is
//!    skipped whole, and the rest are looked at 4 at a time: below the
//!    plane at the point, inside the grown projected triangle (three edge
//!    functions) and on the side of the triangle's plane a ray must start
//!    from (this drops the points on the triangle's own surface, offset to
//!    its front, without an exact test).
//! 3. **Test those points exactly**, with the same Möller–Trumbore as the
//!    BVH and the oracle (same operations in the same order, the
//!    direction-dependent part computed once per triangle), so a point is
//!    occluded here exactly when the ray `o + t ω`, `0 < t < t_max`, hits
//!    the triangle there. An occluded point leaves its cell at once (swapped
//!    behind the cell's live points), is never tested again for `ω` and
//!    loses its bit (all start set: the points no triangle hits are lit).
//!
//! The prefilter of steps 1–2 only has to keep every pair the exact test
//! would call a hit; its margin covers the f32 rounding of projection and
//! test ([`margin_m`]), so the results are those of [`crate::oracle`] and
//! [`crate::directional::BvhDirectional`] pair for pair. Directions run in
//! parallel ([`crate::directional`]'s driver: deterministic sums).
//!
//! Work counts go into [`DirectionalStats::trace`]: `nodes_visited` counts
//! grid cells visited by triangles, `rays` live points looked at there, and
//! `packs_tested` exact triangle tests.
//!
//! Working set: shared, the points' groups and records (40 bytes a point), the
//! prepared triangles (52 bytes each) and the driver's visibility bits (64
//! directions, 8 bytes a point); per thread, each point's cell (4 bytes),
//! the binned records (16 bytes a point), the cell table (12 bytes a cell,
//! about one per [`POINTS_PER_CELL`] points) and the blocks (4 bytes per
//! `BLOCK`² cells): about 100 bytes a point on two threads. Callers batch
//! the points of large bakes.

use glam::Vec3;
use wide::{f32x4, CmpGe, CmpGt, CmpLt};

use crate::depthmap::{image_basis, project};
use crate::directional::{
    accumulate_by_direction, DirectionalBackend, DirectionalJob, DirectionalStats, PointSums,
};
use crate::TraceStats;

/// Mean points per grid cell (of all the job's points; about half face a
/// given direction): fewer cells cost triangle rasterisation, more cost
/// points looked at beside the triangle. The bake's jobs hold one sample
/// per texel (each sample gets its share of the direction set), so 2 here
/// is the cell area of 8 when a job held all 4 samples of each texel,
/// where the time was flat from 8 to 32. On the bench city's share jobs
/// (one sample a texel) 2 looks at 2.9 points a pair instead of 4.6 and
/// runs about 9 % fewer instructions than 8.
pub const POINTS_PER_CELL: f32 = 2.0;

/// Grid cells per side of a block: each block keeps the lowest depth of
/// its points, so that a triangle skips the blocks under it that hold no
/// point below its highest corner (most of them: the projected box of a
/// batch is much larger than the area its points cover) without looking
/// at their cells.
const BLOCK: u32 = 8;

/// Most grid cells per direction (the cell table is 12 bytes a cell).
const MAX_CELLS: f32 = (1u32 << 24) as f32;

/// The exact parallel-projection backend.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ParallelProjection;

/// A triangle as the exact test wants it: `v0`, `e1 = v1 − v0`,
/// `e2 = v2 − v0`.
#[derive(Debug, Clone, Copy)]
struct Prepared {
    v0: [f32; 3],
    e1: [f32; 3],
    e2: [f32; 3],
    /// `e1 × e2`.
    normal: [f32; 3],
    /// Centre and radius of a sphere around the triangle, for a cheap
    /// first cull against the points' projected box.
    centre: Vec3,
    radius: f32,
}

/// One grid cell: its points are `start .. start + live` of the binned
/// records (the occluded ones are swapped behind them), `min_s` the lowest
/// depth they had when binned (a triangle entirely below it can occlude
/// none of them; it only grows as points leave, so the stale value stays a
/// bound).
#[derive(Debug, Clone, Copy, Default)]
struct Cell {
    start: u32,
    live: u32,
    min_s: f32,
}

/// The job's points in groups of 4 as lanes (origin x, y, z and normal
/// x, y, z), one stream for the pass that bins them, padded with points
/// that face nothing; a point with a non-finite origin gets a zero normal,
/// so that it faces no direction and is never binned.
struct Points {
    groups: Vec<[f32x4; 6]>,
    /// Each point's binned record (ray origin and the bits of its index),
    /// one stream for the counting sort to copy from.
    records: Vec<[f32; 4]>,
}

impl Points {
    fn new(job: &DirectionalJob<'_>) -> Points {
        let mut groups = vec![[f32x4::ZERO; 6]; job.origins.len().div_ceil(4)];
        for (g, (o, n)) in groups
            .iter_mut()
            .zip(job.origins.chunks(4).zip(job.normals.chunks(4)))
        {
            let mut lanes = [[0.0f32; 4]; 6];
            for (l, (p, m)) in o.iter().zip(n).enumerate() {
                let m = if p.is_finite() { *m } else { Vec3::ZERO };
                for k in 0..3 {
                    lanes[k][l] = p[k];
                    lanes[3 + k][l] = m[k];
                }
            }
            *g = lanes.map(f32x4::from);
        }
        let records = job
            .origins
            .iter()
            .enumerate()
            .map(|(i, o)| [o.x, o.y, o.z, f32::from_bits(i as u32)])
            .collect();
        Points { groups, records }
    }
}

/// Per-task buffers, reused from direction to direction.
#[derive(Default)]
struct Scratch {
    /// Each point's cell for this direction (the sentinel: not binned).
    cell_of: Vec<u32>,
    /// The binned points, cell by cell: ray origin (x, y, z; the
    /// projection is recomputed from it, with the same operations, where it
    /// is needed) and the bits of the index in the job, 16 bytes (one
    /// 4-lane load) a point, so that the counting sort moves little and the
    /// exact test finds the origin at hand; 3 padding records at the end so
    /// that 4 records can always be loaded.
    points: Vec<[f32; 4]>,
    /// The grid's cells, row by row, and one sentinel.
    cells: Vec<Cell>,
    /// The lowest depth of each block's points ([`BLOCK`]), row by row.
    blocks: Vec<f32>,
    /// Positions (in the columns) of one cell's points that one triangle
    /// hits.
    hits: Vec<u32>,
}

/// The grid of one direction.
#[derive(Debug, Clone, Copy)]
struct Grid {
    x0: f32,
    y0: f32,
    /// Reciprocal cell size.
    inv_cell: f32,
    cell: f32,
    cols: u32,
    rows: u32,
    /// The lowest depth of the binned points.
    min_s: f32,
    /// Blocks per row.
    block_cols: u32,
}

impl Grid {
    /// A grid over `lo..=hi` with cells for `n` points.
    fn new(lo: [f32; 2], hi: [f32; 2], n: usize) -> Grid {
        let (w, h) = ((hi[0] - lo[0]).max(0.0), (hi[1] - lo[1]).max(0.0));
        let cells = (n as f32 / POINTS_PER_CELL).clamp(1.0, MAX_CELLS);
        // square cells of the area per cell; a degenerate box is one row
        let area = (w * h).max(w.max(h) * w.max(h) / cells).max(1e-12);
        let mut cell = (area / cells).sqrt();
        let fits = |c: f32| (w / c).floor() + 1.0 <= 65_535.0 && (h / c).floor() + 1.0 <= 65_535.0;
        while !fits(cell) {
            cell *= 2.0;
        }
        let cols = (w / cell).floor() as u32 + 1;
        let rows = (h / cell).floor() as u32 + 1;
        Grid {
            x0: lo[0],
            y0: lo[1],
            inv_cell: 1.0 / cell,
            cell,
            cols,
            rows,
            min_s: f32::INFINITY,
            block_cols: cols.div_ceil(BLOCK),
        }
    }

    /// Columns (or rows) touched by `[lo, hi]` along an axis starting at
    /// `origin` with `count` cells; `None` when outside the grid.
    #[inline]
    fn span(&self, lo: f32, hi: f32, origin: f32, count: u32) -> Option<(u32, u32)> {
        let a = (lo - origin) * self.inv_cell;
        let b = (hi - origin) * self.inv_cell;
        if !(b >= 0.0 && a < count as f32) {
            return None;
        }
        // non-negative here (or clamped to 0): truncation is the floor
        Some((a.max(0.0) as u32, (b as u32).min(count - 1)))
    }
}

/// The rounding margin of the prefilter for a job whose coordinates are
/// at most `magnitude` (metres, triangles and origins) and whose largest
/// triangle side is `size`: 32 ε (magnitude + size). The f32 projection of
/// a point is off by a few ε·|p|, and the exact test can call a point a hit
/// only within a few ε·(|o − v0| + side) of the triangle, so 32 ε is
/// several times what any hit needs, and costs nothing measurable (it is a
/// few millimetres at 5 km from the origin).
pub fn margin_m(magnitude: f32, size: f32) -> f32 {
    32.0 * f32::EPSILON * (magnitude + size) + f32::MIN_POSITIVE
}

impl DirectionalBackend for ParallelProjection {
    fn name(&self) -> &'static str {
        "parallel"
    }

    fn accumulate(&self, job: &DirectionalJob<'_>, out: &mut [PointSums]) -> DirectionalStats {
        // the triangles once for all directions; the rounding margin
        let mut magnitude = 0.0f32;
        let mut size = 0.0f32;
        let tris: Vec<Prepared> = job
            .triangles
            .iter()
            .filter(|t| t.iter().all(|c| c.is_finite()))
            .map(|t| {
                for c in t {
                    magnitude = magnitude.max(c.abs().max_element());
                }
                let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
                size = size
                    .max(e1.length())
                    .max(e2.length())
                    .max((t[2] - t[1]).length());
                let centre = (t[0] + t[1] + t[2]) / 3.0;
                let radius = t.iter().map(|c| c.distance(centre)).fold(0.0, f32::max);
                Prepared {
                    v0: t[0].to_array(),
                    e1: e1.to_array(),
                    e2: e2.to_array(),
                    normal: e1.cross(e2).to_array(),
                    centre,
                    radius,
                }
            })
            .collect();
        let (mut blo, mut bhi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for o in job.origins.iter().filter(|o| o.is_finite()) {
            magnitude = magnitude.max(o.abs().max_element());
            blo = blo.min(*o);
            bhi = bhi.max(*o);
        }
        let bounds = (blo, bhi);
        let z_low = blo.z;
        // every direction climbs (z > 0, the job's contract): a triangle
        // wholly below the lowest point can occlude none
        let climbing = job.dirs.iter().all(|d| d.z > 0.0);
        let tris: Vec<Prepared> = tris
            .into_iter()
            .filter(|t| {
                if !climbing {
                    return true;
                }
                let top = t.v0[2].max(t.v0[2] + t.e1[2]).max(t.v0[2] + t.e2[2]);
                top + 1e-3 * (1.0 + top.abs()) >= z_low
            })
            .collect();
        let margin = margin_m(magnitude, size);
        let runs: Vec<Run> = tris.chunks(RUN).map(Run::new).collect();
        let points = Points::new(job);
        accumulate_by_direction(job, out, Scratch::default, |scratch, j, bits| {
            lit(
                job,
                &points,
                bounds,
                (&tris, &runs),
                margin,
                j,
                scratch,
                bits,
            )
        })
    }
}

/// Sets the bits of the points lit from direction `j`.
#[allow(clippy::too_many_arguments)]
fn lit(
    job: &DirectionalJob<'_>,
    points: &Points,
    bounds: (Vec3, Vec3),
    (tris, runs): (&[Prepared], &[Run]),
    margin: f32,
    j: usize,
    scratch: &mut Scratch,
    bits: &mut [u64],
) -> TraceStats {
    // every point lit until a triangle hits it (the driver reads only the
    // bits of points in front of their surface; a point with a non-finite
    // origin is never binned and stays lit, as it is for the BVH)
    bits.fill(!0);
    let w = job.dirs[j];
    let (u, v) = image_basis(w);
    let Some(grid) = bin_points(points, bounds, job.origins.len(), w, u, v, scratch) else {
        return TraceStats::default();
    };
    let mut work = TraceStats::default();
    let frame = Frame {
        d: w.to_array(),
        u,
        v,
        w,
        axes: Axes::new(u, v, w),
        t_max: job.t_max,
    };
    for (run, tris) in runs.iter().zip(tris.chunks(RUN)) {
        if !run.may_occlude(&frame, &grid, margin, &scratch.blocks) {
            continue;
        }
        for t in tris {
            occlude(t, &frame, &grid, margin, scratch, bits, &mut work);
        }
    }
    work
}

/// Consecutive triangles (the scene's order keeps an object's together)
/// tested together first, per direction.
const RUN: usize = 8;

/// A sphere around a run of [`RUN`] triangles.
#[derive(Debug, Clone, Copy)]
struct Run {
    centre: Vec3,
    radius: f32,
}

impl Run {
    fn new(tris: &[Prepared]) -> Run {
        let corners = || {
            tris.iter().flat_map(|t| {
                let v0 = Vec3::from_array(t.v0);
                [v0, v0 + Vec3::from_array(t.e1), v0 + Vec3::from_array(t.e2)]
            })
        };
        let (lo, hi) = corners().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), c| {
            (lo.min(c), hi.max(c))
        });
        let centre = (lo + hi) * 0.5;
        let radius = corners().map(|c| c.distance(centre)).fold(0.0, f32::max);
        Run { centre, radius }
    }

    /// Whether any triangle of the run can pass [`occlude`]'s first tests
    /// (its projection on the points' grid, its top above the lowest point
    /// of a block under it). The sphere holds every corner, and its bounds
    /// are grown by one more margin than a triangle's, far more than the
    /// rounding of projecting corners and centre: when this says no, each
    /// triangle's own box and top would say no.
    fn may_occlude(&self, f: &Frame, grid: &Grid, margin: f32, blocks: &[f32]) -> bool {
        let [cx, cy, cs] = project(self.centre, f.u, f.v, f.w);
        let r = self.radius * (1.0 + 1e-5) + 2.0 * margin;
        let top = cs + r;
        if grid.min_s >= top {
            return false;
        }
        let Some((row0, row1)) = grid.span(cy - r, cy + r, grid.y0, grid.rows) else {
            return false;
        };
        let Some((col0, col1)) = grid.span(cx - r, cx + r, grid.x0, grid.cols) else {
            return false;
        };
        (row0 / BLOCK..row1 / BLOCK + 1).any(|row| {
            (col0 / BLOCK..col1 / BLOCK + 1)
                .any(|b| blocks[(row * grid.block_cols + b) as usize] < top)
        })
    }
}

/// The direction and its image axes.
struct Frame {
    d: [f32; 3],
    u: Vec3,
    v: Vec3,
    w: Vec3,
    axes: Axes,
    /// The job's `t_max`.
    t_max: f32,
}

/// The image axes `u`, `v`, `w` as lanes, for 4 points at a time.
struct Axes {
    u: [f32x4; 3],
    v: [f32x4; 3],
    w: [f32x4; 3],
}

impl Axes {
    fn new(u: Vec3, v: Vec3, w: Vec3) -> Axes {
        let lanes = |a: Vec3| [f32x4::splat(a.x), f32x4::splat(a.y), f32x4::splat(a.z)];
        Axes {
            u: lanes(u),
            v: lanes(v),
            w: lanes(w),
        }
    }

    /// [`project`] of 4 points: the same operations in the same order
    /// (`p.x a.x + p.y a.y + p.z a.z`), so the same values bit for bit.
    #[inline(always)]
    fn project(&self, o: &[f32x4; 3]) -> [f32x4; 3] {
        let dot = |a: &[f32x4; 3]| o[0] * a[0] + o[1] * a[1] + o[2] * a[2];
        [dot(&self.u), dot(&self.v), dot(&self.w)]
    }
}

/// The origins of the 4 binned points from `k`, as lanes.
#[inline(always)]
fn origins(points: &[[f32; 4]], k: usize) -> [f32x4; 3] {
    let four: &[[f32; 4]; 4] = points[k..k + 4].try_into().expect("4 records");
    let [x, y, z, _] = f32x4::transpose(four.map(f32x4::from));
    [x, y, z]
}

/// Step 1: projects the points in front of their surface and bins them
/// (counting sort by cell). `None` when there are none.
// out of line (one call per direction), so that profiles show the steps apart
#[inline(never)]
fn bin_points(
    points: &Points,
    bounds: (Vec3, Vec3),
    n: usize,
    w: Vec3,
    u: Vec3,
    v: Vec3,
    scratch: &mut Scratch,
) -> Option<Grid> {
    // the grid over the projection of the points' box (known before the
    // points are projected, so one pass projects, bins and counts)
    let (blo, bhi) = bounds;
    if blo.x > bhi.x {
        return None;
    }
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for k in 0..8 {
        let corner = Vec3::new(
            if k & 1 == 0 { blo.x } else { bhi.x },
            if k & 2 == 0 { blo.y } else { bhi.y },
            if k & 4 == 0 { blo.z } else { bhi.z },
        );
        let [x, y, _] = project(corner, u, v, w);
        lo = [lo[0].min(x), lo[1].min(y)];
        hi = [hi[0].max(x), hi[1].max(y)];
    }
    let mut grid = Grid::new(lo, hi, n);
    let ncells = grid.cols as usize * grid.rows as usize;
    let cells = &mut scratch.cells;
    cells.clear();
    cells.resize(
        ncells + 1,
        Cell {
            start: 0,
            live: 0,
            min_s: f32::INFINITY,
        },
    );

    // project (4 points at a time), bin and count
    let axes = Axes::new(u, v, w);
    let dir = [f32x4::splat(w.x), f32x4::splat(w.y), f32x4::splat(w.z)];
    let (x0, y0, inv) = (
        f32x4::splat(grid.x0),
        f32x4::splat(grid.y0),
        f32x4::splat(grid.inv_cell),
    );
    let (last_col, last_row) = (
        f32x4::splat((grid.cols - 1) as f32),
        f32x4::splat((grid.rows - 1) as f32),
    );
    // every entry is written below (the length is the job's, padded)
    scratch.cell_of.resize(4 * points.groups.len(), u32::MAX);
    // points not in front of their surface go to the sentinel cell, so that
    // counting needs no branch
    let sentinel = ncells as u32;
    let mut binned = 0usize;
    let mut min_s = f32x4::splat(f32::INFINITY);
    for (g, ids) in points
        .groups
        .iter()
        .zip(scratch.cell_of.chunks_exact_mut(4))
    {
        let [ox, oy, oz, nx, ny, nz] = *g;
        let o = [ox, oy, oz];
        // w · n in the order of `Vec3::dot` (the merge's test, bit for bit)
        let facing = (dir[0] * nx + dir[1] * ny + dir[2] * nz).cmp_gt(f32x4::ZERO);
        let mask = facing.move_mask();
        if mask == 0 {
            ids.fill(sentinel);
            continue;
        }
        let [x, y, s] = axes.project(&o);
        // column and row, clamped into the grid (whose bounds are whole
        // numbers) and truncated
        let col = ((x - x0) * inv).fast_max(f32x4::ZERO).fast_min(last_col);
        let row = ((y - y0) * inv).fast_max(f32x4::ZERO).fast_min(last_row);
        let (col, row) = (col.trunc_int().to_array(), row.trunc_int().to_array());
        min_s = min_s.fast_min(facing.blend(s, f32x4::splat(f32::INFINITY)));
        binned += mask.count_ones() as usize;
        let s = s.to_array();
        for l in 0..4 {
            let c = if mask >> l & 1 == 1 {
                row[l] as u32 * grid.cols + col[l] as u32
            } else {
                sentinel
            };
            ids[l] = c;
            let cell = &mut cells[c as usize];
            cell.live += 1;
            cell.min_s = if s[l] < cell.min_s { s[l] } else { cell.min_s };
        }
    }
    if binned == 0 {
        return None;
    }
    grid.min_s = min_s.to_array().into_iter().fold(f32::INFINITY, f32::min);
    cells[ncells] = Cell {
        start: 0,
        live: 0,
        min_s: f32::INFINITY,
    };

    // the blocks' lowest depths, and each cell's place (`live` is the
    // fill cursor meanwhile), in one pass over the cells
    scratch.blocks.clear();
    scratch.blocks.resize(
        (grid.block_cols * grid.rows.div_ceil(BLOCK)) as usize,
        f32::INFINITY,
    );
    let mut start = 0;
    for (row, cells) in cells[..ncells]
        .chunks_exact_mut(grid.cols as usize)
        .enumerate()
    {
        let blocks = &mut scratch.blocks[row / BLOCK as usize * grid.block_cols as usize..];
        for (col, c) in cells.iter_mut().enumerate() {
            let b = &mut blocks[col / BLOCK as usize];
            if c.min_s < *b {
                *b = c.min_s;
            }
            c.start = start;
            start += c.live;
            c.live = 0;
        }
    }

    // every record up to `binned` is written below; the padding's stale
    // contents are masked out where they are loaded
    scratch.points.resize(binned + 3, [0.0; 4]);
    for (&c, record) in scratch.cell_of[..n].iter().zip(&points.records) {
        if c == sentinel {
            continue;
        }
        let cell = &mut cells[c as usize];
        let at = (cell.start + cell.live) as usize;
        cell.live += 1;
        scratch.points[at] = *record;
    }
    Some(grid)
}

/// Steps 2 and 3 for one triangle: the live points its projection may
/// cover (2D edge functions grown by the margin), that lie below its plane
/// and on the side of it a ray must start from, 4 at a time, are tested
/// exactly; the hit ones leave their cell and lose their bit.
// out of line (one call per triangle and direction), as `bin_points`
#[inline(never)]
fn occlude(
    t: &Prepared,
    f: &Frame,
    grid: &Grid,
    margin: f32,
    scratch: &mut Scratch,
    bits: &mut [u64],
    work: &mut TraceStats,
) {
    // the sphere around the triangle misses the points' box: nothing to do
    let (cx, cy) = (t.centre.dot(f.u), t.centre.dot(f.v));
    let r = t.radius * (1.0 + 1e-5) + margin;
    if cx + r < grid.x0
        || cy + r < grid.y0
        || cx - r > grid.x0 + grid.cols as f32 * grid.cell
        || cy - r > grid.y0 + grid.rows as f32 * grid.cell
    {
        return;
    }
    // the projected corners; a triangle wholly below every point can
    // occlude none (each cell's bound below is at most `smax`)
    let v0 = Vec3::from_array(t.v0);
    let (e1, e2) = (t.e1, t.e2);
    let c = [
        project(v0, f.u, f.v, f.w),
        project(v0 + Vec3::from_array(e1), f.u, f.v, f.w),
        project(v0 + Vec3::from_array(e2), f.u, f.v, f.w),
    ];
    let smax = c[0][2].max(c[1][2]).max(c[2][2]) + margin;
    if grid.min_s >= smax {
        return;
    }
    // the direction's part of Möller–Trumbore: p = d × e2, det = e1 · p
    let d = f.d;
    let px = d[1] * e2[2] - d[2] * e2[1];
    let py = d[2] * e2[0] - d[0] * e2[2];
    let pz = d[0] * e2[1] - d[1] * e2[0];
    let det = e1[0] * px + e1[1] * py + e1[2] * pz;
    if det == 0.0 || !det.is_finite() {
        // the exact test never hits (see `mt_lane`)
        return;
    }
    let inv = 1.0 / det;
    // which side of the plane the ray must start on to meet it at t > 0
    let normal = t.normal;
    let facing = normal[0] * d[0] + normal[1] * d[1] + normal[2] * d[2];

    // the box, grown by the margin
    let xmin = c[0][0].min(c[1][0]).min(c[2][0]) - margin;
    let xmax = c[0][0].max(c[1][0]).max(c[2][0]) + margin;
    let ymin = c[0][1].min(c[1][1]).min(c[2][1]) - margin;
    let ymax = c[0][1].max(c[1][1]).max(c[2][1]) + margin;
    let Some((row0, row1)) = grid.span(ymin, ymax, grid.y0, grid.rows) else {
        return;
    };
    let Some((col0, col1)) = grid.span(xmin, xmax, grid.x0, grid.cols) else {
        return;
    };
    // a triangle over blocks with no point below its top does nothing
    let below = |b: u32, row: u32| scratch.blocks[(row * grid.block_cols + b) as usize] < smax;
    // (half-open ranges: they iterate without the inclusive ones' checks)
    if !(row0 / BLOCK..row1 / BLOCK + 1)
        .any(|row| (col0 / BLOCK..col1 / BLOCK + 1).any(|b| below(b, row)))
    {
        return;
    }

    // the plane's depth s = s0 + gx (x − x0) + gy (y − y0); near edge-on
    // (gradients huge or not finite) only the highest corner bounds it
    let (a1, a2) = (
        [c[1][0] - c[0][0], c[1][1] - c[0][1], c[1][2] - c[0][2]],
        [c[2][0] - c[0][0], c[2][1] - c[0][1], c[2][2] - c[0][2]],
    );
    let area2 = a1[0] * a2[1] - a1[1] * a2[0];
    let gx = (a1[2] * a2[1] - a2[2] * a1[1]) / area2;
    let gy = (a2[2] * a1[0] - a1[2] * a2[0]) / area2;
    let plane_ok = gx.is_finite() && gy.is_finite() && gx.abs() < 1e3 && gy.abs() < 1e3;
    let plane_margin = margin * (2.0 + gx.abs() + gy.abs());

    // edge functions as signed distances, ≥ −margin inside (either
    // orientation); a sliver too thin to orient keeps only its box
    let edges = edge_functions(&c, area2, margin);
    let tests = LaneTests::new(
        t,
        &c,
        plane_ok.then_some((gx, gy, plane_margin)),
        &edges,
        facing,
    );

    for row in row0..row1 + 1 {
        // the x extent of the triangle within this row's strip
        let y_lo = (grid.y0 + row as f32 * grid.cell).max(ymin);
        let y_hi = (grid.y0 + (row + 1) as f32 * grid.cell).min(ymax);
        let Some((x_lo, x_hi)) = strip_extent(&c, y_lo - margin, y_hi + margin) else {
            continue;
        };
        let Some((col0, col1)) = grid.span(
            (x_lo - margin).max(xmin),
            (x_hi + margin).min(xmax),
            grid.x0,
            grid.cols,
        ) else {
            continue;
        };
        let block_row = row / BLOCK * grid.block_cols;
        for col in (col0 / BLOCK..col1 / BLOCK + 1)
            .filter(|b| scratch.blocks[(block_row + b) as usize] < smax)
            .flat_map(|b| (b * BLOCK).max(col0)..(b * BLOCK + BLOCK).min(col1 + 1))
        {
            let cell_index = (row * grid.cols + col) as usize;
            work.nodes_visited += 1;
            let cell = scratch.cells[cell_index];
            if cell.live == 0 {
                continue;
            }
            // how high the triangle can be over this cell
            let bound = if plane_ok {
                let cx_lo = (grid.x0 + col as f32 * grid.cell).max(xmin);
                let cx_hi = (grid.x0 + (col + 1) as f32 * grid.cell).min(xmax);
                let x = if gx > 0.0 { cx_hi } else { cx_lo };
                let y = if gy > 0.0 { y_hi } else { y_lo };
                (c[0][2] + gx * (x - c[0][0]) + gy * (y - c[0][1]) + plane_margin).min(smax)
            } else {
                smax
            };
            if cell.min_s >= bound {
                continue;
            }
            // the live points below it, inside and in front, 4 at a time;
            // those tested exactly and hit are noted
            let first = cell.start as usize;
            let end = first + cell.live as usize;
            work.rays += u64::from(cell.live);
            let bound4 = f32x4::splat(bound);
            scratch.hits.clear();
            for k in (first..end).step_by(4) {
                let o = origins(&scratch.points, k);
                let mut mask = tests.pass(&f.axes, &o, bound4) & ((1u32 << (end - k).min(4)) - 1);
                while mask != 0 {
                    let l = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    let at = k + l;
                    let [x, y, z, _] = scratch.points[at];
                    let o = [x, y, z];
                    work.packs_tested += 1;
                    if hits(o, d, t, [px, py, pz], det, inv, f.t_max) {
                        scratch.hits.push(at as u32);
                    }
                }
            }
            // the hit ones swapped behind the live ones, the highest
            // first (so that what comes from the end is never a hit)
            let mut live = end;
            for &at in scratch.hits.iter().rev() {
                let i = scratch.points[at as usize][3].to_bits() as usize;
                bits[i / 64] &= !(1 << (i % 64));
                live -= 1;
                scratch.points.swap(at as usize, live);
            }
            scratch.cells[cell_index].live = (live - first) as u32;
        }
    }
}

/// The per-point prefilter of one triangle for 4 points at a time, all
/// as lanes: below the cell's bound and the plane (when it has usable
/// gradients), inside the grown projection ([`Edges`]) and `in_front`,
/// each with the same operations as the one-point form.
struct LaneTests {
    /// `s0`, `x0`, `y0` (the first corner), `gx`, `gy` and the margin of the
    /// plane's depth (`s0 = ∞` when there is no plane test).
    plane: [f32x4; 6],
    /// `a`, `b`, `c` of each edge.
    edges: [[f32x4; 3]; 3],
    v0: [f32x4; 3],
    normal: [f32x4; 3],
    /// `|normal|₁`.
    normal_l1: f32x4,
    /// `normal · d > 0`.
    facing_up: bool,
}

impl LaneTests {
    fn new(
        t: &Prepared,
        c: &[[f32; 3]; 3],
        plane: Option<(f32, f32, f32)>,
        edges: &Edges,
        facing: f32,
    ) -> LaneTests {
        let sp = f32x4::splat;
        let n = t.normal;
        LaneTests {
            plane: match plane {
                Some((gx, gy, pm)) => [c[0][2], c[0][0], c[0][1], gx, gy, pm].map(sp),
                None => [f32::INFINITY, 0.0, 0.0, 0.0, 0.0, 0.0].map(sp),
            },
            edges: [0, 1, 2].map(|k| [sp(edges.a[k]), sp(edges.b[k]), sp(edges.c[k])]),
            v0: t.v0.map(sp),
            normal: n.map(sp),
            normal_l1: sp(n[0].abs() + n[1].abs() + n[2].abs()),
            facing_up: facing > 0.0,
        }
    }

    /// The lanes (bit `l` for point `l`) of the origins `o` that pass.
    #[inline(always)]
    fn pass(&self, axes: &Axes, o: &[f32x4; 3], bound: f32x4) -> u32 {
        let [x, y, s] = axes.project(o);
        let [s0, x0, y0, gx, gy, pm] = self.plane;
        let mut ok = s.cmp_lt(bound) & s.cmp_lt(s0 + gx * (x - x0) + gy * (y - y0) + pm);
        for [a, b, c] in self.edges {
            ok &= (a * x + b * y + c).cmp_ge(f32x4::ZERO);
        }
        if ok.move_mask() == 0 {
            return 0;
        }
        // `in_front`
        let r = [self.v0[0] - o[0], self.v0[1] - o[1], self.v0[2] - o[2]];
        let dist = r[0] * self.normal[0] + r[1] * self.normal[1] + r[2] * self.normal[2];
        let slack = f32x4::splat(1e-6)
            * (r[0].abs() + r[1].abs() + r[2].abs() + f32x4::ONE)
            * self.normal_l1;
        ok &= if self.facing_up {
            dist.cmp_gt(-slack)
        } else {
            dist.cmp_lt(slack)
        };
        ok.move_mask() as u32
    }
}

/// A projected triangle's three edges as `a x + b y + c`, scaled to signed
/// distance and offset by the margin, positive inside whatever the
/// triangle's orientation.
struct Edges {
    a: [f32; 3],
    b: [f32; 3],
    c: [f32; 3],
}

impl Edges {
    /// Whether `(x, y)` is inside the triangle grown by the margin (the
    /// one-point form of [`LaneTests::pass`]'s edge test).
    #[cfg(test)]
    fn inside(&self, x: f32, y: f32) -> bool {
        (0..3).all(|k| self.a[k] * x + self.b[k] * y + self.c[k] >= 0.0)
    }
}

/// The edges of the projected triangle `c` (twice its signed area `area2`),
/// each grown outwards by `margin` (and by the rounding of evaluating it,
/// a few ε of the coordinates); all-pass (zero) for edges of zero length
/// or a sliver whose orientation rounding cannot tell.
fn edge_functions(c: &[[f32; 3]; 3], area2: f32, margin: f32) -> Edges {
    let mut e = Edges {
        a: [0.0; 3],
        b: [0.0; 3],
        c: [1.0; 3],
    };
    let scale = c
        .iter()
        .map(|p| p[0].abs().max(p[1].abs()))
        .fold(0.0f32, f32::max);
    let sign = if area2 > 0.0 { 1.0 } else { -1.0 };
    let thick = area2.abs() > 64.0 * f32::EPSILON * scale * scale;
    if !thick {
        return e;
    }
    for k in 0..3 {
        let (p, q) = (c[k], c[(k + 1) % 3]);
        let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
        let len = (dx * dx + dy * dy).sqrt();
        if len.is_nan() || len <= 0.0 {
            continue;
        }
        // inside of a counter-clockwise triangle: (q − p) × (x − p) ≥ 0
        let a = -dy * sign / len;
        let b = dx * sign / len;
        e.a[k] = a;
        e.b[k] = b;
        e.c[k] = -(a * p[0] + b * p[1]) + margin + 8.0 * f32::EPSILON * scale;
    }
    e
}

/// The smallest and largest x of the triangle `c` (projected corners)
/// between `y_lo` and `y_hi`: its corners in the strip and its edges'
/// crossings of the strip's bounds. `None` when it misses the strip.
#[inline]
fn strip_extent(c: &[[f32; 3]; 3], y_lo: f32, y_hi: f32) -> Option<(f32, f32)> {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for k in 0..3 {
        let (a, b) = (c[k], c[(k + 1) % 3]);
        // clip the edge a–b to the strip
        let (ya, yb) = (a[1], b[1]);
        let (t0, t1) = if ya == yb {
            if ya < y_lo || ya > y_hi {
                continue;
            }
            (0.0, 1.0)
        } else {
            let ta = (y_lo - ya) / (yb - ya);
            let tb = (y_hi - ya) / (yb - ya);
            let (t0, t1) = (ta.min(tb).max(0.0), ta.max(tb).min(1.0));
            if t0 > t1 {
                continue;
            }
            (t0, t1)
        };
        for t in [t0, t1] {
            let x = a[0] + t * (b[0] - a[0]);
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// Whether origin `o` lies on the side of the triangle's plane that a ray
/// along `d` (with `facing = normal · d`) must start from to meet it at
/// t > 0, or within rounding of the plane: a cheap and safe reject before
/// the exact test (in exact arithmetic a hit needs `(v0 − o) · normal` of
/// the sign of `facing`; the slack of 1e-6 of the scale is far above the
/// f32 error of the relative vector `o − v0` and far below the ray
/// origins' offset of 1e-4 m, so points on the triangle's own plane, which
/// are offset to the far side, are rejected here and never reach the
/// exact test).
// the one-point form of the test in `LaneTests::pass`
#[cfg(test)]
fn in_front(o: [f32; 3], t: &Prepared, normal: [f32; 3], facing: f32) -> bool {
    let rx = t.v0[0] - o[0];
    let ry = t.v0[1] - o[1];
    let rz = t.v0[2] - o[2];
    let dist = rx * normal[0] + ry * normal[1] + rz * normal[2];
    let slack = 1e-6
        * (rx.abs() + ry.abs() + rz.abs() + 1.0)
        * (normal[0].abs() + normal[1].abs() + normal[2].abs());
    if facing > 0.0 {
        dist > -slack
    } else {
        dist < slack
    }
}

/// Möller–Trumbore for one point, with the triangle's direction-dependent
/// part (`p = d × e2`, `det`, `1 / det`) precomputed: the same operations
/// in the same order as [`crate::bvh::mt_lane`], so the same answer bit
/// for bit.
#[inline(always)]
fn hits(
    o: [f32; 3],
    d: [f32; 3],
    t: &Prepared,
    p: [f32; 3],
    det: f32,
    inv: f32,
    t_max: f32,
) -> bool {
    let (v0, e1, e2) = (t.v0, t.e1, t.e2);
    let sx = o[0] - v0[0];
    let sy = o[1] - v0[1];
    let sz = o[2] - v0[2];
    let u = (sx * p[0] + sy * p[1] + sz * p[2]) * inv;
    let qx = sy * e1[2] - sz * e1[1];
    let qy = sz * e1[0] - sx * e1[2];
    let qz = sx * e1[1] - sy * e1[0];
    let v = (d[0] * qx + d[1] * qy + d[2] * qz) * inv;
    let tt = (e2[0] * qx + e2[1] * qy + e2[2] * qz) * inv;
    det != 0.0 && u >= 0.0 && v >= 0.0 && u + v <= 1.0 && tt > 0.0 && tt < t_max
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::mt_lane;
    use crate::directional::BvhDirectional;
    use crate::Bvh;

    /// SplitMix64 in [0, 1).
    fn rng(state: &mut u64) -> f32 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }

    #[test]
    fn precomputed_test_is_mt_lane_bit_for_bit() {
        let mut st = 7u64;
        let mut r = || rng(&mut st) * 4.0 - 2.0;
        for _ in 0..10_000 {
            let (v0, e1, e2) = ([r(), r(), r()], [r(), r(), r()], [r(), r(), r()]);
            let o = [r(), r(), r()];
            let d = Vec3::new(r(), r(), r().abs() + 0.01).normalize().to_array();
            let px = d[1] * e2[2] - d[2] * e2[1];
            let py = d[2] * e2[0] - d[0] * e2[2];
            let pz = d[0] * e2[1] - d[1] * e2[0];
            let det = e1[0] * px + e1[1] * py + e1[2] * pz;
            let normal = Vec3::from_array(e1).cross(Vec3::from_array(e2)).to_array();
            let t = Prepared {
                v0,
                e1,
                e2,
                normal,
                centre: Vec3::ZERO,
                radius: 0.0,
            };
            let mine = hits(o, d, &t, [px, py, pz], det, 1.0 / det, 3.0);
            assert_eq!(mine, mt_lane(o, d, v0, e1, e2, 3.0).0);
        }
    }

    #[test]
    fn lane_prefilter_is_the_one_point_prefilter() {
        // random triangles, directions and points near them: the 4-lane
        // tests pass exactly the lanes the one-point tests pass
        let mut st = 11u64;
        let mut r = || rng(&mut st) * 4.0 - 2.0;
        let mut passed = 0;
        for _ in 0..2_000 {
            let tri = [0, 1, 2].map(|_| Vec3::new(r(), r(), r()));
            let (e1, e2) = (tri[1] - tri[0], tri[2] - tri[0]);
            let t = Prepared {
                v0: tri[0].to_array(),
                e1: e1.to_array(),
                e2: e2.to_array(),
                normal: e1.cross(e2).to_array(),
                centre: Vec3::ZERO,
                radius: 0.0,
            };
            let w = Vec3::new(r(), r(), r().abs() + 0.01).normalize();
            let (u, v) = image_basis(w);
            let c = tri.map(|p| project(p, u, v, w));
            let a1 = [c[1][0] - c[0][0], c[1][1] - c[0][1], c[1][2] - c[0][2]];
            let a2 = [c[2][0] - c[0][0], c[2][1] - c[0][1], c[2][2] - c[0][2]];
            let area2 = a1[0] * a2[1] - a1[1] * a2[0];
            let gx = (a1[2] * a2[1] - a2[2] * a1[1]) / area2;
            let gy = (a2[2] * a1[0] - a1[2] * a2[0]) / area2;
            let margin = 0.01 * r().abs();
            let edges = edge_functions(&c, area2, margin);
            let normal = t.normal;
            let facing = normal[0] * w.x + normal[1] * w.y + normal[2] * w.z;
            let plane = (r() > 0.0).then_some((gx, gy, margin));
            let tests = LaneTests::new(&t, &c, plane, &edges, facing);
            let axes = Axes::new(u, v, w);
            let o = [0, 1, 2, 3]
                .map(|_| tri[0] + 0.5 * (e1 + e2) * r() + 0.1 * Vec3::new(r(), r(), r()));
            let bound = c[0][2] + r();
            let lanes = [0, 1, 2].map(|k| f32x4::from(o.map(|p| p[k])));
            let mask = tests.pass(&axes, &lanes, f32x4::splat(bound));
            for (l, p) in o.iter().enumerate() {
                let [x, y, s] = project(*p, u, v, w);
                let below = match plane {
                    Some((gx, gy, pm)) => {
                        s < c[0][2] + gx * (x - c[0][0]) + gy * (y - c[0][1]) + pm
                    }
                    None => true,
                };
                let want = s < bound
                    && below
                    && edges.inside(x, y)
                    && in_front(p.to_array(), &t, normal, facing);
                assert_eq!(mask >> l & 1 == 1, want);
                passed += usize::from(want);
            }
        }
        // the test means something: some lanes pass, most do not
        assert!(passed > 100 && passed < 4_000, "{passed}");
    }

    #[test]
    fn strip_extent_clips_edges() {
        let c = [[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [0.0, 4.0, 0.0]];
        assert_eq!(strip_extent(&c, 1.0, 2.0), Some((0.0, 3.0)));
        assert_eq!(strip_extent(&c, 5.0, 6.0), None);
        assert_eq!(strip_extent(&c, -1.0, 0.0), Some((0.0, 4.0)));
    }

    #[test]
    fn random_soup_matches_the_bvh_pair_for_pair() {
        // 300 random triangles, 2000 points on random surfaces, 64 directions
        let mut st = 42u64;
        let mut r = |lo: f32, hi: f32| lo + (hi - lo) * rng(&mut st);
        let mut tris = Vec::new();
        for _ in 0..300 {
            let c = Vec3::new(r(-20.0, 20.0), r(-20.0, 20.0), r(0.0, 10.0));
            let e = |r: &mut dyn FnMut(f32, f32) -> f32| {
                Vec3::new(r(-3.0, 3.0), r(-3.0, 3.0), r(-3.0, 3.0))
            };
            tris.push([c, c + e(&mut r), c + e(&mut r)]);
        }
        let (mut origins, mut normals) = (Vec::new(), Vec::new());
        for k in 0..2000 {
            let t = tris[k % tris.len()];
            let (a, b) = (r(0.0, 1.0), r(0.0, 1.0));
            let (a, b) = if a + b > 1.0 {
                (1.0 - a, 1.0 - b)
            } else {
                (a, b)
            };
            let p = t[0] + a * (t[1] - t[0]) + b * (t[2] - t[0]);
            let mut n = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
            if k % 2 == 0 {
                n = -n;
            }
            origins.push(crate::offset_ray_origin(p, n));
            normals.push(n);
        }
        let dirs: Vec<Vec3> = (0..64)
            .map(|_| Vec3::new(r(-1.0, 1.0), r(-1.0, 1.0), r(0.01, 1.0)).normalize())
            .collect();
        let weights: Vec<f32> = (0..64).map(|k| 0.5 + k as f32 * 0.01).collect();
        for t_max in [f32::INFINITY, 5.0] {
            let job = DirectionalJob {
                triangles: &tris,
                origins: &origins,
                normals: &normals,
                dirs: &dirs,
                weights: &weights,
                t_max,
            };
            let bvh = Bvh::build(&tris);
            let mut want = vec![PointSums::default(); origins.len()];
            let ws = BvhDirectional { bvh: &bvh }.accumulate(&job, &mut want);
            let mut got = vec![PointSums::default(); origins.len()];
            let gs = ParallelProjection.accumulate(&job, &mut got);
            assert_eq!(ws.pairs, gs.pairs);
            assert_eq!(want, got, "t_max {t_max}");
        }
    }
}
