//! Step 1 of a direction: the points in front of their surface projected
//! onto the plane ⟂ ω and binned into the grid of cells (a counting sort
//! into one stream of 16-byte records), each cell and block of cells
//! keeping its lowest depth.

use glam::Vec3;
use wide::{f32x4, CmpGt};

use super::{Axes, BLOCK, MAX_CELLS, POINTS_PER_CELL};
use crate::depthmap::project;
use crate::directional::DirectionalJob;

/// One grid cell: its points are `start .. start + live` of the binned
/// records (the occluded ones are swapped behind them), `min_s` the lowest
/// depth they had when binned (a triangle entirely below it can occlude
/// none of them; it only grows as points leave, so the stale value stays a
/// bound).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Cell {
    pub(super) start: u32,
    pub(super) live: u32,
    pub(super) min_s: f32,
}

// the cell table's 12 bytes a cell (module doc, `MAX_CELLS`)
const _: () = assert!(std::mem::size_of::<Cell>() == 12);

/// The job's points in groups of 4 as lanes (origin x, y, z and normal
/// x, y, z), one stream for the pass that bins them, padded with points
/// that face nothing; a point with a non-finite origin gets a zero normal,
/// so that it faces no direction and is never binned.
pub(super) struct Points {
    pub(super) groups: Vec<[f32x4; 6]>,
    /// Each point's binned record (ray origin and the bits of its index),
    /// one stream for the counting sort to copy from.
    pub(super) records: Vec<[f32; 4]>,
}

impl Points {
    pub(super) fn new(job: &DirectionalJob<'_>) -> Points {
        let mut groups = vec![[f32x4::ZERO; 6]; job.origins().len().div_ceil(4)];
        for (g, (o, n)) in groups
            .iter_mut()
            .zip(job.origins().chunks(4).zip(job.normals().chunks(4)))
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
            .origins()
            .iter()
            .enumerate()
            .map(|(i, o)| [o.x, o.y, o.z, f32::from_bits(i as u32)])
            .collect();
        Points { groups, records }
    }
}

/// Per-task buffers, reused from direction to direction.
#[derive(Default)]
pub(super) struct Scratch {
    /// Each point's cell for this direction (the sentinel: not binned).
    pub(super) cell_of: Vec<u32>,
    /// The binned points, cell by cell: ray origin (x, y, z; the
    /// projection is recomputed from it, with the same operations, where it
    /// is needed) and the bits of the index in the job, 16 bytes (one
    /// 4-lane load) a point, so that the counting sort moves little and the
    /// exact test finds the origin at hand; 3 padding records at the end so
    /// that 4 records can always be loaded.
    pub(super) points: Vec<[f32; 4]>,
    /// The grid's cells, row by row, and one sentinel.
    pub(super) cells: Vec<Cell>,
    /// The lowest depth of each block's points ([`BLOCK`]), row by row.
    pub(super) blocks: Vec<f32>,
    /// Positions (in the columns) of one cell's points that one triangle
    /// hits.
    pub(super) hits: Vec<u32>,
}

/// The grid of one direction.
#[derive(Debug, Clone, Copy)]
pub(super) struct Grid {
    pub(super) x0: f32,
    pub(super) y0: f32,
    /// Reciprocal cell size.
    pub(super) inv_cell: f32,
    pub(super) cell: f32,
    pub(super) cols: u32,
    pub(super) rows: u32,
    /// The lowest depth of the binned points.
    pub(super) min_s: f32,
    /// Blocks per row.
    pub(super) block_cols: u32,
}

impl Grid {
    /// A grid over `lo..=hi` with cells for `n` points.
    pub(super) fn new(lo: [f32; 2], hi: [f32; 2], n: usize) -> Grid {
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
    pub(super) fn span(&self, lo: f32, hi: f32, origin: f32, count: u32) -> Option<(u32, u32)> {
        let a = (lo - origin) * self.inv_cell;
        let b = (hi - origin) * self.inv_cell;
        if !(b >= 0.0 && a < count as f32) {
            return None;
        }
        // non-negative here (or clamped to 0): truncation is the floor
        Some((a.max(0.0) as u32, (b as u32).min(count - 1)))
    }
}

/// The origins of the 4 binned points from `k`, as lanes.
#[inline(always)]
pub(super) fn origins(points: &[[f32; 4]], k: usize) -> [f32x4; 3] {
    let four: &[[f32; 4]; 4] = points[k..k + 4].try_into().expect("4 records");
    let [x, y, z, _] = f32x4::transpose(four.map(f32x4::from));
    [x, y, z]
}

/// Step 1: projects the points in front of their surface and bins them
/// (counting sort by cell). `None` when there are none.
// out of line (one call per direction), so that profiles show the steps apart
#[inline(never)]
pub(super) fn bin_points(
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
