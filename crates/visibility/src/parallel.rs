//! The exact per-direction backend: the paper's parallel projection
//! (section 7.3) without a fixed-resolution image, an "irregular z-buffer"
//! (Johnson et al. 2005) whose samples are the bake's own points.
//!
//! For each direction `ω` of the set:
//!
//! 1. **Project and bin the points**: every point in front of its surface
//!    (`ω·n > 0`) is projected onto the plane ⟂ `ω` (the depth images' axes,
//!    [`crate::depthmap::image_basis`]) and binned into a 2D grid whose cell
//!    holds about [`POINTS_PER_CELL`] points on average (cell size from the
//!    points' density), by a counting sort into one array of 16-byte
//!    records; each cell keeps its lowest depth.
//! 2. **Rasterise the triangles conservatively over the cells**: per
//!    triangle, per grid row, the columns its projection (grown by a
//!    rounding margin) touches; per cell, only the points below the
//!    triangle's plane over that cell (the plane's largest depth at the
//!    cell's corners, capped by the highest corner) can be behind it, so a
//!    cell whose lowest point is above that is skipped whole, and of the
//!    rest only points inside the grown projected triangle (three edge
//!    functions) go on.
//! 3. **Test those points exactly**, with the same Möller–Trumbore as the
//!    BVH and the oracle (same operations in the same order, the
//!    direction-dependent part computed once per triangle), so a point is
//!    occluded here exactly when the ray `o + t ω`, `0 < t < t_max`, hits
//!    the triangle there. An occluded point leaves its cell at once (swapped
//!    behind the cell's live points) and is never tested again for `ω`.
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
//! Working set per thread: the projected and the binned points (20 + 16
//! bytes each), the cell table (12 bytes per cell, about one per
//! [`POINTS_PER_CELL`] points); shared: the prepared triangles (36 bytes
//! each) and the visibility bits of 32 directions. Callers batch the points
//! of large bakes.

use glam::Vec3;

use crate::depthmap::{image_basis, project};
use crate::directional::{
    accumulate_by_direction, DirectionalBackend, DirectionalJob, DirectionalStats, PointSums,
};
use crate::TraceStats;

/// Mean points per grid cell (of all the job's points; about half face a
/// given direction): fewer cells cost triangle rasterisation, more cost
/// points looked at beside the triangle. On the bench city the time is
/// flat from 8 to 32 and 25 % higher at 2 (the cells' lowest depth spares
/// most looks, so large cells cost little).
pub const POINTS_PER_CELL: f32 = 8.0;

/// Most grid cells per direction (the cell table is 8 bytes a cell).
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

/// A binned point: image-plane coordinates, depth and index in the job.
/// 16 bytes, so that the counting sort moves little; the few points that
/// pass the cheap rejects fetch their ray origin from the job (measured:
/// 1.7× faster than carrying the origin in a 32-byte record).
#[derive(Debug, Clone, Copy, Default)]
struct BinnedPoint {
    x: f32,
    y: f32,
    s: f32,
    index: u32,
}

/// One grid cell: its points are `points[start .. start + live]` (the
/// occluded ones are swapped behind them), `min_s` the lowest depth they
/// had when binned (a triangle entirely below it can occlude none of them;
/// it only grows as points leave, so the stale value stays a bound).
#[derive(Debug, Clone, Copy, Default)]
struct Cell {
    start: u32,
    live: u32,
    min_s: f32,
}

/// Per-task buffers, reused from direction to direction.
#[derive(Default)]
struct Scratch {
    /// Each point in front of its surface, projected, with its cell.
    projected: Vec<(BinnedPoint, u32)>,
    /// The points, cell by cell.
    points: Vec<BinnedPoint>,
    /// The grid's cells, row by row, and one sentinel.
    cells: Vec<Cell>,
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
        }
    }

    /// Column of `x`, clamped into the grid (points are inside it).
    #[inline]
    fn col(&self, x: f32) -> u32 {
        (((x - self.x0) * self.inv_cell).max(0.0) as u32).min(self.cols - 1)
    }

    /// Row of `y`, clamped into the grid.
    #[inline]
    fn row(&self, y: f32) -> u32 {
        (((y - self.y0) * self.inv_cell).max(0.0) as u32).min(self.rows - 1)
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
        accumulate_by_direction(job, out, Scratch::default, |scratch, j, bits| {
            lit(job, bounds, &tris, margin, j, scratch, bits)
        })
    }
}

/// Sets the bits of the points lit from direction `j`.
fn lit(
    job: &DirectionalJob<'_>,
    bounds: (Vec3, Vec3),
    tris: &[Prepared],
    margin: f32,
    j: usize,
    scratch: &mut Scratch,
    bits: &mut [u64],
) -> TraceStats {
    let w = job.dirs[j];
    let (u, v) = image_basis(w);
    let Some(grid) = bin_points(job, bounds, w, u, v, scratch) else {
        return TraceStats::default();
    };
    let mut work = TraceStats::default();
    let frame = Frame {
        d: w.to_array(),
        u,
        v,
        w,
    };
    for t in tris {
        occlude(t, &frame, &grid, margin, job, scratch, &mut work);
    }
    // the points still live are lit
    for c in &scratch.cells[..scratch.cells.len() - 1] {
        let first = c.start as usize;
        for p in &scratch.points[first..first + c.live as usize] {
            let i = p.index as usize;
            bits[i / 64] |= 1 << (i % 64);
        }
    }
    work
}

/// The direction and its image axes.
struct Frame {
    d: [f32; 3],
    u: Vec3,
    v: Vec3,
    w: Vec3,
}

/// Step 1: projects the points in front of their surface and bins them
/// (counting sort by cell). `None` when there are none.
// out of line (one call per direction), so that profiles show the steps apart
#[inline(never)]
fn bin_points(
    job: &DirectionalJob<'_>,
    bounds: (Vec3, Vec3),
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
    let grid = Grid::new(lo, hi, job.origins.len());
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

    // project, bin and count
    let projected = &mut scratch.projected;
    projected.clear();
    for (i, (o, n)) in job.origins.iter().zip(job.normals).enumerate() {
        if w.dot(*n) <= 0.0 || !o.is_finite() {
            continue;
        }
        let [x, y, s] = project(*o, u, v, w);
        let c = grid.row(y) * grid.cols + grid.col(x);
        let cell = &mut cells[c as usize];
        cell.live += 1;
        cell.min_s = cell.min_s.min(s);
        projected.push((
            BinnedPoint {
                x,
                y,
                s,
                index: i as u32,
            },
            c,
        ));
    }
    if projected.is_empty() {
        return None;
    }

    // place (`live` is the fill cursor meanwhile)
    let mut start = 0;
    for c in cells.iter_mut() {
        c.start = start;
        start += c.live;
        c.live = 0;
    }
    scratch
        .points
        .resize(projected.len(), BinnedPoint::default());
    for &(p, c) in projected.iter() {
        let cell = &mut cells[c as usize];
        scratch.points[(cell.start + cell.live) as usize] = p;
        cell.live += 1;
    }
    Some(grid)
}

/// Steps 2 and 3 for one triangle: the live points its projection may
/// cover (2D edge functions grown by the margin) and that lie below its
/// plane are tested exactly; the hit ones leave their cell.
// out of line (one call per triangle and direction), as `bin_points`
#[inline(never)]
fn occlude(
    t: &Prepared,
    f: &Frame,
    grid: &Grid,
    margin: f32,
    job: &DirectionalJob<'_>,
    scratch: &mut Scratch,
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
    // the direction's part of Möller–Trumbore: p = d × e2, det = e1 · p
    let (d, e1, e2) = (f.d, t.e1, t.e2);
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

    // the projected corners and the box, grown by the margin
    let v0 = Vec3::from_array(t.v0);
    let c = [
        project(v0, f.u, f.v, f.w),
        project(v0 + Vec3::from_array(e1), f.u, f.v, f.w),
        project(v0 + Vec3::from_array(e2), f.u, f.v, f.w),
    ];
    let xmin = c[0][0].min(c[1][0]).min(c[2][0]) - margin;
    let xmax = c[0][0].max(c[1][0]).max(c[2][0]) + margin;
    let ymin = c[0][1].min(c[1][1]).min(c[2][1]) - margin;
    let ymax = c[0][1].max(c[1][1]).max(c[2][1]) + margin;
    let smax = c[0][2].max(c[1][2]).max(c[2][2]) + margin;
    let Some((row0, row1)) = grid.span(ymin, ymax, grid.y0, grid.rows) else {
        return;
    };
    if grid.span(xmin, xmax, grid.x0, grid.cols).is_none() {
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

    for row in row0..=row1 {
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
        for col in col0..=col1 {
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
            // the live points below it and inside, tested exactly
            let first = cell.start as usize;
            let mut live = cell.live as usize;
            let mut k = first;
            while k < first + live {
                work.rays += 1;
                let q = scratch.points[k];
                if q.s < bound
                    && (!plane_ok
                        || q.s
                            < c[0][2] + gx * (q.x - c[0][0]) + gy * (q.y - c[0][1]) + plane_margin)
                    && edges.inside(q.x, q.y)
                    && {
                        let o = job.origins[q.index as usize].to_array();
                        in_front(o, t, normal, facing) && {
                            work.packs_tested += 1;
                            hits(o, d, t, [px, py, pz], det, inv, job.t_max)
                        }
                    }
                {
                    // swap behind the live ones; look at the new k again
                    live -= 1;
                    scratch.points.swap(k, first + live);
                } else {
                    k += 1;
                }
            }
            scratch.cells[cell_index].live = live as u32;
        }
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
    /// Whether `(x, y)` is inside the triangle grown by the margin.
    #[inline(always)]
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
#[inline(always)]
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
