//! Steps 2 and 3 of a direction: each triangle rasterised conservatively
//! over the grid's cells (runs of triangles first, then a triangle's box,
//! rows and column spans, the blocks and cells with a point below it),
//! the points there prefiltered 4 at a time ([`super::lanes`]) and tested
//! exactly; a hit point leaves its cell and loses its bit.

use glam::Vec3;
use wide::f32x4;

use super::bin::{origins, Grid, Scratch};
use super::lanes::LaneTests;
use super::{hits, Frame, Prepared, BLOCK};
use crate::depthmap::project;
use crate::TraceStats;

/// Consecutive triangles (the scene's order keeps an object's together)
/// tested together first, per direction.
pub(super) const RUN: usize = 8;

/// A sphere around a run of [`RUN`] triangles.
#[derive(Debug, Clone, Copy)]
pub(super) struct Run {
    pub(super) centre: Vec3,
    pub(super) radius: f32,
}

impl Run {
    pub(super) fn new(tris: &[Prepared]) -> Run {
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
    pub(super) fn may_occlude(&self, f: &Frame, grid: &Grid, margin: f32, blocks: &[f32]) -> bool {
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

/// Steps 2 and 3 for one triangle: the live points its projection may
/// cover (2D edge functions grown by the margin), that lie below its plane
/// and on the side of it a ray must start from, 4 at a time, are tested
/// exactly; the hit ones leave their cell and lose their bit.
// out of line (one call per triangle and direction), as `bin_points`
#[inline(never)]
pub(super) fn occlude(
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

/// A projected triangle's three edges as `a x + b y + c`, scaled to signed
/// distance and offset by the margin, positive inside whatever the
/// triangle's orientation.
pub(super) struct Edges {
    pub(super) a: [f32; 3],
    pub(super) b: [f32; 3],
    pub(super) c: [f32; 3],
}

impl Edges {
    /// Whether `(x, y)` is inside the triangle grown by the margin (the
    /// one-point form of [`LaneTests::pass`]'s edge test).
    #[cfg(test)]
    pub(super) fn inside(&self, x: f32, y: f32) -> bool {
        (0..3).all(|k| self.a[k] * x + self.b[k] * y + self.c[k] >= 0.0)
    }
}

/// The edges of the projected triangle `c` (twice its signed area `area2`),
/// each grown outwards by `margin` (and by the rounding of evaluating it,
/// a few ε of the coordinates); all-pass (zero) for edges of zero length
/// or a sliver whose orientation rounding cannot tell.
pub(super) fn edge_functions(c: &[[f32; 3]; 3], area2: f32, margin: f32) -> Edges {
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
pub(super) fn strip_extent(c: &[[f32; 3]; 3], y_lo: f32, y_hi: f32) -> Option<(f32, f32)> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strip_extent_clips_edges() {
        let c = [[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [0.0, 4.0, 0.0]];
        assert_eq!(strip_extent(&c, 1.0, 2.0), Some((0.0, 3.0)));
        assert_eq!(strip_extent(&c, 5.0, 6.0), None);
        assert_eq!(strip_extent(&c, -1.0, 0.0), Some((0.0, 4.0)));
    }
}
