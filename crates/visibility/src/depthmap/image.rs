//! The CPU backend's depth image of one tile: sparse, in blocks of
//! [`BLOCK`]² pixels, kept only where points are; the scanline rasteriser
//! that draws into it with the coverage and depth rule of
//! [`DepthMapParams`]; the point test.
//!
//! A point reads only its own pixel, so only the pixels of the blocks that
//! hold a point need a depth, and a triangle matters for a block only if it
//! can rise above one of the block's points: when its highest corner is at
//! or below the block's lowest biased point depth (the block's *floor*),
//! every depth it could leave there is ≤ every point's `s + bias`, and no
//! test changes. Such (triangle, block) pairs are skipped; the depths the
//! image holds then differ from the full image's, the test results do not.
//! Blocks with points are a small part of the points' box, and the floors
//! spare much of what is left (`docs/bench/depth-maps.md`).
//!
//! Points address their pixel by a *cell*, `slot << 8 | offset`: the
//! slot of their block (its place in the depth buffer, given out in the
//! order the points first reach the block) and the pixel's offset in it,
//! so that the test is one load. Slot 0, the *void*, holds the points that
//! are not tested, with depth NaN (never lit). The block table numbers the
//! blocks row by row with a power-of-two pitch, so that a point's block is
//! found with shifts, four at a time.

use wide::{f32x4, i32x4, CmpEq, CmpGe, CmpGt, CmpLe, CmpLt};

use super::params::{is_power_of_two, DepthMapParams};

/// Side of a block, pixels: 16 floats are one 64-byte row of a block, the
/// unit the rasteriser writes.
pub(super) const BLOCK: usize = 16;

/// Side of a tile in blocks: 4096 pixels, so that the block tables stay
/// small (at most 256² entries) and a cell fits a u32.
pub(super) const TILE_BLOCKS: usize = 256;

/// Side of a tile in pixels.
pub(super) const TILE_PX: i32 = (TILE_BLOCKS * BLOCK) as i32;

/// The cell of the points that are not tested: the void's first pixel.
pub(super) const VOID_CELL: u32 = 0;

/// Side of a coarse cell of [`BlockImage::may_rise`], blocks.
const COARSE: usize = 4;

/// No slot: a block without points.
const EMPTY: u32 = u32::MAX;

/// Pixels in a block.
const BLOCK_PX: usize = BLOCK * BLOCK;

/// A rectangle of blocks over the pixel grid and the depths of its
/// occupied blocks.
#[derive(Default)]
pub(super) struct BlockImage {
    /// Column of the first pixel of block 0.
    pub i0: i32,
    /// Row of the first pixel of block 0.
    pub j0: i32,
    /// Blocks per row (at most [`TILE_BLOCKS`]).
    pub nbx: usize,
    /// Block rows (at most [`TILE_BLOCKS`]).
    pub nby: usize,
    /// `log2` of the block numbering's row pitch (≥ `nbx`).
    pub pitch_log: u32,
    /// Per block (row by row): index of its depths in `depth`, or
    /// `EMPTY`; slot 0 is the void's.
    slot: Vec<u32>,
    /// Slots given out, the void's included.
    slots: u32,
    /// Per block: the lowest `s + bias` of its points (`+∞` without).
    floor: Vec<f32>,
    /// Per group of [`COARSE`]² blocks (row by row, `nbx` / `COARSE`
    /// rounded up a row): the lowest floor.
    coarse: Vec<f32>,
    /// `BLOCK²` depths per occupied block, row by row, `−∞` where nothing
    /// is drawn.
    depth: Vec<f32>,
    /// [`BlockImage::draw`]'s blocks of one block row: first column, first
    /// depth.
    active: Vec<(i32, usize)>,
    /// The pixel side [`BlockImage::draw`] last saw, and its reciprocal
    /// where multiplying by that is dividing by it exactly.
    grid: (f32, Option<f32>),
    /// [`BlockImage::draw`]'s plane terms `gx (x − a.x)` at the pixel
    /// centres of the triangle's block columns, [`BLOCK`] per column.
    terms: Vec<[f32; BLOCK]>,
}

impl BlockImage {
    /// Starts an empty image of `nbx × nby` blocks (each at most
    /// [`TILE_BLOCKS`]) whose first pixel is `(i0, j0)`.
    pub fn reset(&mut self, i0: i32, j0: i32, nbx: usize, nby: usize) {
        debug_assert!(nbx <= TILE_BLOCKS && nby <= TILE_BLOCKS);
        self.i0 = i0;
        self.j0 = j0;
        self.nbx = nbx;
        self.nby = nby;
        self.pitch_log = nbx.next_power_of_two().trailing_zeros();
        let blocks = nby << self.pitch_log;
        self.slots = 1;
        self.slot.clear();
        self.slot.resize(blocks, EMPTY);
        self.floor.clear();
        self.floor.resize(blocks, f32::INFINITY);
        self.depth.clear();
    }

    /// The slot of `block` (a block of the tile), given it if it has none
    /// (its depths are made by [`BlockImage::allocate`]).
    #[inline]
    pub fn slot_of(&mut self, block: usize) -> u32 {
        let slot = &mut self.slot[block];
        if *slot == EMPTY {
            *slot = self.slots;
            self.slots += 1;
        }
        *slot
    }

    /// Lowers the floor of `block` to `s_biased`.
    #[inline]
    pub fn lower_floor(&mut self, block: usize, s_biased: f32) {
        let floor = &mut self.floor[block];
        if s_biased < *floor {
            *floor = s_biased;
        }
    }

    /// Gives every block with a slot its depths, all `−∞`, after the
    /// void's NaN.
    pub fn allocate(&mut self) {
        let per_row = self.nbx.div_ceil(COARSE);
        self.coarse.clear();
        self.coarse
            .resize(per_row * self.nby.div_ceil(COARSE), f32::INFINITY);
        for by in 0..self.nby {
            let row = &self.floor[by << self.pitch_log..][..self.nbx];
            let coarse = &mut self.coarse[by / COARSE * per_row..][..per_row];
            for (bx, &f) in row.iter().enumerate() {
                let c = &mut coarse[bx / COARSE];
                if f < *c {
                    *c = f;
                }
            }
        }
        self.depth.clear();
        self.depth.resize(BLOCK_PX, f32::NAN);
        self.depth
            .resize(self.slots as usize * BLOCK_PX, f32::NEG_INFINITY);
    }

    /// Sets bit `k` of `lit` for each point `k` of the groups of four
    /// `groups` whose depth `s_biased[k]` is at or above the image's depth
    /// at its cell `cells[k]` (the rule's test; the void's NaN never
    /// passes).
    pub fn test(
        &self,
        groups: std::ops::Range<usize>,
        cells: &[u32],
        s_biased: &[f32],
        lit: &mut [u64],
    ) {
        let points = 4 * groups.start..4 * groups.end;
        let quads = cells[points.clone()]
            .chunks_exact(4)
            .zip(s_biased[points].chunks_exact(4));
        let d = &self.depth;
        for (g, (c, s)) in groups.zip(quads) {
            let c: [u32; 4] = c.try_into().expect("4 lanes");
            let depth = f32x4::from([
                d[c[0] as usize],
                d[c[1] as usize],
                d[c[2] as usize],
                d[c[3] as usize],
            ]);
            let s = f32x4::from(<[f32; 4]>::try_from(s).expect("4 lanes"));
            let bits = depth.cmp_le(s).move_mask() as u64;
            lit[g / 16] |= bits << (4 * (g % 16));
        }
    }

    /// The block and the offset in it of pixel `(i, j)` (tests).
    #[cfg(test)]
    fn locate(&self, i: i32, j: i32) -> (usize, usize) {
        let (x, y) = ((i - self.i0) as usize, (j - self.j0) as usize);
        (
            ((y / BLOCK) << self.pitch_log) + x / BLOCK,
            (y % BLOCK) * BLOCK + x % BLOCK,
        )
    }

    /// Records a point with `s_biased` in pixel `(i, j)` (tests).
    #[cfg(test)]
    pub fn add_point(&mut self, i: i32, j: i32, s_biased: f32) {
        let (b, _) = self.locate(i, j);
        self.slot_of(b);
        self.lower_floor(b, s_biased);
    }

    /// The depth of pixel `(i, j)`, which holds a point (tests).
    #[cfg(test)]
    pub fn depth_at(&self, i: i32, j: i32) -> f32 {
        let (b, k) = self.locate(i, j);
        self.depth[self.slot[b] as usize * BLOCK_PX + k]
    }

    /// Whether something no higher than `s_max` over the pixels `cols ×
    /// rows` (inclusive, global) may rise above a point of the image: a
    /// coarse cell there has a lower floor (after [`BlockImage::allocate`]).
    pub fn may_rise(&self, cols: (i64, i64), rows: (i64, i64), s_max: f32) -> bool {
        let (i0, j0) = (i64::from(self.i0), i64::from(self.j0));
        let span = |(a, b): (i64, i64), first: i64, blocks: usize| {
            let last = first + (blocks * BLOCK) as i64 - 1;
            let (a, b) = (a.max(first), b.min(last));
            (a <= b).then(|| {
                let cell = |x: i64| (x - first) as usize / (BLOCK * COARSE);
                (cell(a), cell(b))
            })
        };
        let (Some((c0, c1)), Some((r0, r1))) = (span(cols, i0, self.nbx), span(rows, j0, self.nby))
        else {
            return false;
        };
        let per_row = self.nbx.div_ceil(COARSE);
        (r0..=r1).any(|r| {
            self.coarse[r * per_row + c0..=r * per_row + c1]
                .iter()
                .any(|&f| f < s_max)
        })
    }

    /// Draws one projected triangle, keeping the largest `s` per pixel:
    /// the coverage rule of [`DepthMapParams`] (pixel centre inside or on
    /// an edge), evaluated as the span of centres of each row where all
    /// three edge functions are ≥ 0 (four rows at a time in lanes, the
    /// rule's arithmetic per lane: [`Edges::spans`]), and the plane's
    /// depth at each centre, clamped to the corners' range (rounding never lifts a
    /// surface above its highest corner). Only blocks with points whose
    /// floor is below the triangle's highest corner are drawn.
    pub fn draw(&mut self, p: &DepthMapParams, t: &[[f32; 3]; 3]) {
        // orient counter-clockwise; edge-on triangles cover nothing
        let [a, mut b, mut c] = *t;
        let area2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if area2 == 0.0 || !area2.is_finite() {
            return;
        }
        if area2 < 0.0 {
            std::mem::swap(&mut b, &mut c);
        }
        let area2 = area2.abs();

        // the pixel rows and columns the triangle's box touches in the image
        // (`DepthMapParams::pixel_of`, multiplying where that is exact)
        if self.grid.0 != p.pixel_m {
            self.grid = (
                p.pixel_m,
                is_power_of_two(p.pixel_m).then(|| 1.0 / p.pixel_m),
            );
        }
        let grid = self.grid;
        let pixel_of = |x: f32| {
            let q = match grid.1 {
                Some(inv) => x * inv,
                None => x / grid.0,
            };
            let i = q as i64;
            i - i64::from((i as f32) > q)
        };
        let xmin = a[0].min(b[0]).min(c[0]);
        let xmax = a[0].max(b[0]).max(c[0]);
        let ymin = a[1].min(b[1]).min(c[1]);
        let ymax = a[1].max(b[1]).max(c[1]);
        let (i0, j0) = (i64::from(self.i0), i64::from(self.j0));
        let col0 = pixel_of(xmin).max(i0);
        let col1 = pixel_of(xmax).min(i0 + (self.nbx * BLOCK) as i64 - 1);
        let row0 = pixel_of(ymin).max(j0);
        let row1 = pixel_of(ymax).min(j0 + (self.nby * BLOCK) as i64 - 1);
        if col0 > col1 || row0 > row1 {
            return;
        }
        let smax = a[2].max(b[2]).max(c[2]);

        // the plane, s = a.s + gx (x − a.x) + gy (y − a.y), and the edges,
        // made when a block needs them (most triangles that get here
        // have none)
        let setup = || {
            let (e1, e2) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
            let (ds1, ds2) = (b[2] - a[2], c[2] - a[2]);
            let gx = (ds1 * e2[1] - ds2 * e1[1]) / area2;
            let gy = (ds2 * e1[0] - ds1 * e2[0]) / area2;
            (gx, gy, Edges::new(grid, [a, b, c]))
        };
        let mut plane = None;
        let smin = a[2].min(b[2]).min(c[2]);

        // columns as offsets from the image's first (they fit an i32)
        let (col0, col1) = ((col0 - i0) as i32, (col1 - i0) as i32);
        let cols = (self.i0 + col0, self.i0 + col1);
        let (bc0, bc1) = (col0 as usize / BLOCK, col1 as usize / BLOCK);
        let (br0, br1) = ((row0 - j0) as usize / BLOCK, (row1 - j0) as usize / BLOCK);
        let mut active = std::mem::take(&mut self.active);
        let mut terms = std::mem::take(&mut self.terms);
        terms.clear();
        for br in br0..=br1 {
            // the blocks of this block row with a point the triangle may
            // rise above
            active.clear();
            for bc in bc0..=bc1 {
                let k = (br << self.pitch_log) + bc;
                if self.slot[k] != EMPTY && self.floor[k] < smax {
                    active.push(((bc * BLOCK) as i32, self.slot[k] as usize * BLOCK_PX));
                }
            }
            if active.is_empty() {
                continue;
            }
            let &mut (gx, gy, ref edges) = plane.get_or_insert_with(setup);
            // the plane's x terms of every column, once per triangle
            if terms.is_empty() {
                let a_m = p.pixel_m;
                terms.extend((bc0..=bc1).map(|bc| {
                    let col = self.i0 + (bc * BLOCK) as i32;
                    std::array::from_fn(|k| {
                        // the rule's pixel centre, (i + ½) a
                        let x = ((col + k as i32) as f32 + 0.5) * a_m;
                        gx * (x - a[0])
                    })
                }));
            }
            // the rows, four at a time (global rows fit an i32)
            let first_row = self.j0 + (br * BLOCK) as i32;
            let last_row = row1.min(i64::from(first_row) + BLOCK as i64 - 1) as i32;
            let mut row4 = row0.max(i64::from(first_row)) as i32;
            while row4 <= last_row {
                let spans = edges.spans(row4, cols, (a, gy));
                let mut rows = spans.rows & !(-1 << (last_row - row4 + 1).min(4));
                while rows != 0 {
                    let l = rows.trailing_zeros() as usize;
                    rows &= rows - 1;
                    let (first, last) = (spans.first[l] - self.i0, spans.last[l] - self.i0);
                    let plane = Plane {
                        base: spans.base[l],
                        smin,
                        smax,
                    };
                    let r = (row4 + l as i32 - first_row) as usize * BLOCK;
                    for &(c0, start) in &active {
                        if c0 > last || c0 + (BLOCK as i32) <= first {
                            continue;
                        }
                        let line: &mut [f32; BLOCK] = (&mut self.depth
                            [start + r..start + r + BLOCK])
                            .try_into()
                            .expect("a block row is BLOCK pixels");
                        let terms = &terms[c0 as usize / BLOCK - bc0];
                        plane.fill(line, terms, first - c0, last - c0);
                    }
                }
                row4 += 4;
            }
        }
        self.active = active;
        self.terms = terms;
    }
}

/// A triangle's plane along one pixel row: `s = base + gx (x − a.x)`,
/// clamped to `smin ..= smax` (the terms `gx (x − a.x)` of the centres
/// come per block column).
struct Plane {
    base: f32,
    smin: f32,
    smax: f32,
}

impl Plane {
    /// Keeps in `line` (one block row) the larger of its depth and the
    /// plane's at the centres of the pixels `first ..= last` (offsets in
    /// the row, possibly beyond it), whose x terms are `terms`; four
    /// pixels at a time, every pixel computed and those outside masked.
    /// The clamp is `max` then `min` (where they differ from comparing
    /// both ends, at a bound equal to `s`, the value is the same up to the
    /// sign of zero, which no comparison sees); a NaN depth (a degenerate
    /// plane) is never kept.
    #[inline]
    fn fill(&self, line: &mut [f32; BLOCK], terms: &[f32; BLOCK], first: i32, last: i32) {
        let s4 = f32x4::splat;
        let (base, smin, smax) = (s4(self.base), s4(self.smin), s4(self.smax));
        // offsets within ±4096: exact as f32
        let (first, last) = (s4(first as f32), s4(last as f32));
        let lanes = |x: &[f32; BLOCK], q: usize| {
            f32x4::from([x[4 * q], x[4 * q + 1], x[4 * q + 2], x[4 * q + 3]])
        };
        for q in 0..BLOCK / 4 {
            let k = s4((4 * q) as f32) + f32x4::from([0.0, 1.0, 2.0, 3.0]);
            let s = base + lanes(terms, q);
            let kept = k.cmp_ge(first) & k.cmp_le(last) & s.cmp_eq(s);
            let s = kept.blend(s.fast_max(smin).fast_min(smax), s4(f32::NEG_INFINITY));
            // `s > d ? s : d`: −∞ keeps `d`
            let d = s.fast_max(lanes(line, q)).to_array();
            line[4 * q..4 * q + 4].copy_from_slice(&d);
        }
    }
}

/// A triangle's edges, ready to give the pixel centres inside it (or on
/// an edge) four rows at a time ([`Edges::spans`]).
///
/// A row's span is the x where every edge function `(b − a) × (q − a)` of
/// the counter-clockwise triangle is ≥ 0, `E(x) = (bx − ax)(y − ay) − (by
/// − ay)(x − ax)`: each edge that goes up (`dy > 0`) bounds it from above
/// at its crossing with the row, each that goes down from below, and a
/// horizontal edge keeps the row only on its inner side. The crossing is
/// computed from the edge's corners in a canonical order, so two
/// triangles sharing an edge get the same x and a centre on it is covered
/// by both (no cracks).
struct Edges {
    /// Edges bounding the span from above, then from below: `q0.x`,
    /// `q0.y`, `q1.x − q0.x`, `q1.y − q0.y` (canonical corners).
    upper: [[f32; 4]; 3],
    /// How many of `upper` are used.
    n_upper: usize,
    /// See `upper`.
    lower: [[f32; 4]; 3],
    /// How many of `lower` are used.
    n_lower: usize,
    /// Horizontal edges: `b.x − a.x`, `a.y` (a row is kept where their
    /// product with `y − a.y` is not negative).
    flat: [[f32; 2]; 3],
    /// How many of `flat` are used.
    n_flat: usize,
    /// The pixel side, and its reciprocal where multiplying by that is
    /// dividing by it exactly (a power of two).
    pixel_m: f32,
    /// See `pixel_m`.
    inverse: Option<f32>,
}

/// The spans of four rows ([`Edges::spans`]), global columns.
struct Spans {
    /// Bit `l`: row `l` has a pixel centre in the triangle and the columns.
    rows: i32,
    /// First column inside, per row.
    first: [i32; 4],
    /// Last column inside, per row.
    last: [i32; 4],
    /// The plane's depth at `x = a.x` on the row's centre line.
    base: [f32; 4],
}

/// Clamp of the pixel quotients before they become integers: beyond every
/// column of the image (within ±2^30 + 4096) and of an i32.
const QUOTIENT_LIMIT: f32 = 1.5 * (1u32 << 30) as f32;

impl Edges {
    /// The edges of the counter-clockwise triangle `t`, for pixels of
    /// side `pixel_m` (and its exact reciprocal, if it has one).
    fn new((pixel_m, inverse): (f32, Option<f32>), t: [[f32; 3]; 3]) -> Edges {
        let mut e = Edges {
            upper: [[0.0; 4]; 3],
            n_upper: 0,
            lower: [[0.0; 4]; 3],
            n_lower: 0,
            flat: [[0.0; 2]; 3],
            n_flat: 0,
            pixel_m,
            inverse,
        };
        for (ea, eb) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let dy = eb[1] - ea[1];
            if dy == 0.0 {
                e.flat[e.n_flat] = [eb[0] - ea[0], ea[1]];
                e.n_flat += 1;
                continue;
            }
            let (q0, q1) = if (ea[1], ea[0]) < (eb[1], eb[0]) {
                (ea, eb)
            } else {
                (eb, ea)
            };
            let edge = [q0[0], q0[1], q1[0] - q0[0], q1[1] - q0[1]];
            if dy > 0.0 {
                e.upper[e.n_upper] = edge;
                e.n_upper += 1;
            } else {
                e.lower[e.n_lower] = edge;
                e.n_lower += 1;
            }
        }
        e
    }

    /// The spans of rows `row ..= row + 3` within columns `cols` (global,
    /// inclusive), and the depth bases of the plane through corner `a`
    /// with row slope `gy`. Per row the rule's arithmetic, four rows in
    /// lanes: the centre `y = (row + ½) a`, each edge's crossing `x = q0.x
    /// + (q1.x − q0.x) ((y − q0.y) / (q1.y − q0.y))`, the least upper and
    /// the largest lower crossing (a NaN crossing is ignored, as
    /// `f32::min` and `max` do), the centres `(i + ½) a` in between.
    #[inline]
    fn spans(&self, row: i32, cols: (i32, i32), (a, gy): ([f32; 3], f32)) -> Spans {
        let s4 = f32x4::splat;
        let rows = i32x4::splat(row) + i32x4::from([0, 1, 2, 3]);
        let y = (rows.round_float() + s4(0.5)) * s4(self.pixel_m);
        let crossing = |e: &[f32; 4]| s4(e[0]) + s4(e[2]) * ((y - s4(e[1])) / s4(e[3]));
        let mut x_hi = s4(f32::INFINITY);
        for e in &self.upper[..self.n_upper] {
            x_hi = crossing(e).fast_min(x_hi);
        }
        let mut x_lo = s4(f32::NEG_INFINITY);
        for e in &self.lower[..self.n_lower] {
            x_lo = crossing(e).fast_max(x_lo);
        }
        let mut kept = x_lo.cmp_le(x_hi).move_mask();
        for f in &self.flat[..self.n_flat] {
            kept &= !(s4(f[0]) * (y - s4(f[1]))).cmp_lt(f32x4::ZERO).move_mask();
        }
        // centres (i + ½) a in [x_lo, x_hi]: the first is −⌊−(x_lo / a −
        // ½)⌋, the last ⌊x_hi / a − ½⌋
        let quotient = |x: f32x4| match self.inverse {
            Some(inv) => x * s4(inv) - s4(0.5),
            None => x / s4(self.pixel_m) - s4(0.5),
        };
        let floor = |q: f32x4| {
            let q = q.fast_max(s4(-QUOTIENT_LIMIT)).fast_min(s4(QUOTIENT_LIMIT));
            let t = q.fast_trunc_int().round_float();
            (t - (t.cmp_gt(q) & f32x4::ONE)).fast_trunc_int()
        };
        let first = (i32x4::ZERO - floor(-quotient(x_lo))).max(i32x4::splat(cols.0));
        let last = floor(quotient(x_hi)).min(i32x4::splat(cols.1));
        kept &= !first.cmp_gt(last).move_mask();
        let base = s4(a[2]) + s4(gy) * (y - s4(a[1]));
        Spans {
            rows: kept,
            first: first.to_array(),
            last: last.to_array(),
            base: base.to_array(),
        }
    }
}
