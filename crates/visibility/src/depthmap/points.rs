//! The job's sample points, transposed once per job into one array per
//! coordinate with their normals numbered, and their projection for one
//! direction four at a time (`wide::f32x4`): the cosine and bias once per
//! distinct normal, then per point the pixel, the depth plus bias, the
//! cell in the tile's [`BlockImage`] and the blocks' floors. The
//! arithmetic is the rule's ([`project`](super::project),
//! [`DepthMapParams::pixel_of`], [`DepthMapParams::bias_m`]) operation for
//! operation, so the lanes give the scalar functions' bits (a normal's
//! bias depends on its bits only, so computing it once per normal changes
//! nothing), and per point it was a large part of the projection's time.

use std::collections::HashMap;

use glam::Vec3;
use wide::{f32x4, i32x4, CmpEq, CmpGe, CmpGt, CmpLt};

use super::image::{BlockImage, TILE_PX, VOID_CELL};
use super::params::{is_power_of_two, DepthMapParams};

/// Pixels this far from the image origin or farther are never drawn: a
/// point there is lit (the image is two billion pixels wide before that).
pub(super) const MAX_PIXEL: i32 = 1 << 30;

/// The job's ray origins, four points at a time (x, y, z), padded to a
/// multiple of 4, and their normals as indices into the job's distinct
/// normals (a chart's points share a handful), so that a direction's
/// cosine and bias are computed once per distinct normal
/// ([`Points::biases`]) and not per point. Padding and points with a
/// non-finite coordinate get origin zero and the zero normal (index 0):
/// never in front of their surface, never lit.
pub(super) struct Points {
    /// Per group of four points: origins' x, y, z.
    groups: Vec<[f32x4; 3]>,
    /// Per group: each lane's normal index.
    normal_of: Vec<[u32; 4]>,
    /// Consecutive groups in runs: a run's end (exclusive) and the normal
    /// all its points share, or [`MIXED`] for a single group whose lanes
    /// differ. Points come surface by surface, so runs are long.
    runs: Vec<(u32, u32)>,
    /// The distinct normals, four at a time (x, y, z), padded with zero
    /// normals; normal 0 is the zero normal.
    normals: Vec<[f32x4; 3]>,
    /// Box of the origins (`lo > hi` if there are none).
    lo: Vec3,
    /// See `lo`.
    hi: Vec3,
}

/// The normal index of a run of groups whose lanes have different normals.
const MIXED: u32 = u32::MAX;

/// A pixel rectangle, inclusive: columns `i.0 ..= i.1`, rows `j.0 ..= j.1`.
pub(super) type PixelBox = ((i32, i32), (i32, i32));

impl Points {
    /// Transposes the job's points and numbers their distinct normals (by
    /// their bits, in the order they first occur).
    pub fn new(origins: &[Vec3], normals: &[Vec3]) -> Points {
        let len = origins.len().min(normals.len());
        let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        // the distinct normals (most points repeat the one before)
        let key = |n: Vec3| [n.x.to_bits(), n.y.to_bits(), n.z.to_bits()];
        let mut index: HashMap<[u32; 3], u32> = HashMap::new();
        let mut distinct = vec![Vec3::ZERO];
        index.insert(key(Vec3::ZERO), 0);
        let mut last = (key(Vec3::ZERO), 0u32);

        let n_groups = len.div_ceil(4);
        let mut groups = Vec::with_capacity(n_groups);
        let mut normal_of = Vec::with_capacity(n_groups);
        let mut runs: Vec<(u32, u32)> = Vec::new();
        for (g, (origins, normals)) in origins[..len]
            .chunks(4)
            .zip(normals[..len].chunks(4))
            .enumerate()
        {
            let mut lanes = [[0.0f32; 4]; 3];
            let mut ids = [0u32; 4];
            for (l, (o, n)) in origins.iter().zip(normals).enumerate() {
                if !(o.is_finite() && n.is_finite()) {
                    continue;
                }
                lo = lo.min(*o);
                hi = hi.max(*o);
                [lanes[0][l], lanes[1][l], lanes[2][l]] = [o.x, o.y, o.z];
                let k = key(*n);
                if k != last.0 {
                    let next = distinct.len() as u32;
                    let id = *index.entry(k).or_insert(next);
                    if id == next {
                        distinct.push(*n);
                    }
                    last = (k, id);
                }
                ids[l] = last.1;
            }
            groups.push(lanes.map(f32x4::from));
            normal_of.push(ids);
            let id = if ids.iter().all(|&n| n == ids[0]) {
                ids[0]
            } else {
                MIXED
            };
            match runs.last_mut() {
                Some((end, run)) if *run == id && id != MIXED => *end += 1,
                _ => runs.push((g as u32 + 1, id)),
            }
        }
        let normals = distinct
            .chunks(4)
            .map(|c| {
                let lane = |f: &dyn Fn(Vec3) -> f32| {
                    f32x4::from([0, 1, 2, 3].map(|l| c.get(l).map_or(0.0, |n| f(*n))))
                };
                [lane(&|n| n.x), lane(&|n| n.y), lane(&|n| n.z)]
            })
            .collect();
        Points {
            groups,
            normal_of,
            runs,
            normals,
            lo,
            hi,
        }
    }

    /// The groups with a point that may face direction `w` (whose
    /// [`Points::biases`] are `biases`), in order, as ranges of group
    /// indices: each run whose normal faces `w`, and each mixed group.
    pub fn front_groups<'a>(
        &'a self,
        biases: &'a [f32],
    ) -> impl Iterator<Item = std::ops::Range<usize>> + 'a {
        let starts = std::iter::once(0).chain(self.runs.iter().map(|r| r.0));
        starts
            .zip(&self.runs)
            .filter(|(_, &(_, normal))| normal == MIXED || !biases[normal as usize].is_nan())
            .map(|(start, &(end, _))| start as usize..end as usize)
    }

    /// Per distinct normal, for direction `w`: the bias in metres
    /// ([`DepthMapParams::bias_m`] of `w·n`, four lanes at a time with the
    /// same operations), or NaN where the normal does not face `w` (`w·n
    /// <= 0`, and the zero normal).
    pub fn biases(&self, p: &DepthMapParams, w: Vec3, out: &mut Vec<f32>) {
        let s4 = f32x4::splat;
        let (one, a) = (s4(1.0), s4(p.pixel_m));
        let (bias_px, slope_px, max_slope) = (s4(p.bias_px), s4(p.slope_px), s4(p.max_slope));
        let wl = [s4(w.x), s4(w.y), s4(w.z)];
        out.clear();
        for n in &self.normals {
            // w·n (the order of `Vec3::dot`)
            let cos = wl[0] * n[0] + wl[1] * n[1] + wl[2] * n[2];
            let front = cos.cmp_gt(f32x4::ZERO);
            let c = cos.fast_max(s4(1e-6)).fast_min(one);
            let tan = (one - c * c).fast_max(f32x4::ZERO).sqrt() / c;
            let bias = a * (bias_px + slope_px * tan.fast_min(max_slope));
            out.extend_from_slice(&front.blend(bias, s4(f32::NAN)).to_array());
        }
    }

    /// The biases ([`Points::biases`]) of group `g` of run `normal`, and
    /// the lanes in front of their surface (bias not NaN).
    #[inline]
    fn group_bias(&self, biases: &[f32], normal: u32, g: usize) -> (f32x4, f32x4) {
        let b = if normal == MIXED {
            f32x4::from(self.normal_of[g].map(|n| biases[n as usize]))
        } else {
            f32x4::splat(biases[normal as usize])
        };
        (b, b.cmp_eq(b))
    }

    /// Points, padding included.
    pub fn padded_len(&self) -> usize {
        4 * self.groups.len()
    }

    /// A pixel box that holds every point's pixel for the image axes
    /// `(u, v)`, within `±MAX_PIXEL`: the origins' box projected with
    /// interval arithmetic and padded well beyond f32 rounding. `None` if
    /// there are no points or the box lies beyond `MAX_PIXEL`.
    pub fn pixel_box(&self, p: &DepthMapParams, u: Vec3, v: Vec3) -> Option<PixelBox> {
        if !(self.lo.cmple(self.hi).all()) {
            return None;
        }
        let range = |axis: Vec3| {
            let (a, b) = (self.lo * axis, self.hi * axis);
            let (lo, hi) = (a.min(b), a.max(b));
            // a dot product's rounding error is below 3.6e-7 of Σ |o_k u_k|
            let pad = 1e-5 * (a.abs().max(b.abs())).element_sum() + p.pixel_m;
            let lo = p
                .pixel_of(lo.element_sum() - pad)
                .max(-i64::from(MAX_PIXEL) + 1);
            let hi = p
                .pixel_of(hi.element_sum() + pad)
                .min(i64::from(MAX_PIXEL) - 1);
            (lo <= hi).then_some((lo as i32, hi as i32))
        };
        Some((range(u)?, range(v)?))
    }

    /// The 4096-pixel tiles of `whole` (a [`Points::pixel_box`]) that hold
    /// a point in front of its surface, as `(column, row)` of the tile
    /// grid that starts at `whole`'s first pixel, sorted. `biases`: the
    /// direction's [`Points::biases`].
    pub fn tiles(
        &self,
        p: &DepthMapParams,
        w: Vec3,
        biases: &[f32],
        whole: PixelBox,
        out: &mut Vec<(i32, i32)>,
    ) {
        let (u, v) = super::image_basis(w);
        out.clear();
        let frame = Frame::new(p, w, u, v);
        let (i0, j0) = (i32x4::splat(whole.0 .0), i32x4::splat(whole.1 .0));
        let shift = TILE_PX.trailing_zeros();
        let mut start = 0;
        for &(end, normal) in &self.runs {
            let groups = start as usize..end as usize;
            start = end;
            for g in groups {
                let (_, front) = self.group_bias(biases, normal, g);
                if front.none() {
                    // the run's normal faces away (or the mixed group's)
                    break;
                }
                let (fi, fj, _) = frame.pixel(self.groups[g]);
                let near = frame.near(fi, fj);
                let keep = (front & near).move_mask();
                // the box is within ±2^30, so the offsets fit an i32
                let ti = ((fi.fast_trunc_int() - i0) >> shift).to_array();
                let tj = ((fj.fast_trunc_int() - j0) >> shift).to_array();
                for l in (0..4).filter(|l| keep >> l & 1 != 0) {
                    out.push((tj[l], ti[l]));
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        for t in out.iter_mut() {
            *t = (t.1, t.0);
        }
    }

    /// Projects the points for direction `w` into `image` (reset for its
    /// tile): `cells[k]` and `s_biased[k]` for every point of the
    /// [`Points::front_groups`] (the void cell for those behind their
    /// surface or outside the tile; the other groups are left as they
    /// are), the blocks
    /// with points and their floors; the bits of the points beyond
    /// `MAX_PIXEL` are set in `lit`. `biases`: the direction's
    /// [`Points::biases`]. `single`: the tile is the whole
    /// [`Points::pixel_box`], so that a point in front outside it is
    /// beyond. A run of points whose normal faces away is skipped whole.
    #[allow(clippy::too_many_arguments)]
    pub fn project(
        &self,
        p: &DepthMapParams,
        w: Vec3,
        biases: &[f32],
        single: bool,
        image: &mut BlockImage,
        cells: &mut Vec<u32>,
        s_biased: &mut Vec<f32>,
        lit: &mut [u64],
    ) {
        let (u, v) = super::image_basis(w);
        let padded = self.padded_len();
        cells.resize(padded, 0);
        s_biased.resize(padded, 0.0);
        let frame = Frame::new(p, w, u, v);
        let s4 = f32x4::splat;
        // the tile
        let (i0, j0) = (s4(image.i0 as f32), s4(image.j0 as f32));
        let (w_px, h_px) = (s4((image.nbx * 16) as f32), s4((image.nby * 16) as f32));
        let pitch_log = image.pitch_log;
        let low = i32x4::splat(15);

        // the block of the last point, its slot and the lowest depth seen
        // in it since it became the last (written back when it changes)
        let mut run = Run {
            block: usize::MAX,
            cell0: 0,
            floor: f32::INFINITY,
        };
        let mut start = 0;
        for &(end, normal) in &self.runs {
            let groups = start as usize..end as usize;
            start = end;
            if normal != MIXED && biases[normal as usize].is_nan() {
                // not tested (Points::front_groups)
                continue;
            }
            let outputs = cells[4 * groups.start..4 * groups.end]
                .chunks_exact_mut(4)
                .zip(s_biased[4 * groups.start..4 * groups.end].chunks_exact_mut(4));
            let origins = &self.groups[groups.clone()];
            for ((g, o), (cells, s_biased)) in groups.zip(origins).zip(outputs) {
                let (bias, front) = self.group_bias(biases, normal, g);
                if front.none() {
                    cells.copy_from_slice(&[VOID_CELL; 4]);
                    continue;
                }
                let (fi, fj, s) = frame.pixel(*o);
                let sb = s + bias;
                s_biased.copy_from_slice(&sb.to_array());

                // in the tile; the others in front are lit if beyond the image
                let (li, lj) = (fi - i0, fj - j0);
                let inside = (front
                    & li.cmp_ge(f32x4::ZERO)
                    & li.cmp_lt(w_px)
                    & lj.cmp_ge(f32x4::ZERO)
                    & lj.cmp_lt(h_px))
                .move_mask();
                let outside = front.move_mask() & !inside;
                if outside != 0 {
                    let beyond = if single {
                        outside
                    } else {
                        outside & !frame.near(fi, fj).move_mask()
                    };
                    for l in (0..4).filter(|l| beyond >> l & 1 != 0) {
                        let index = 4 * g + l;
                        lit[index / 64] |= 1 << (index % 64);
                    }
                }

                // block (row, column) and offset in it (row, column)
                let (li, lj) = (li.fast_trunc_int(), lj.fast_trunc_int());
                let block = ((lj >> 4u32) << pitch_log) | (li >> 4u32);
                let offset = ((lj & low) << 4u32) | (li & low);
                let b0 = block.as_array_ref()[0];
                let sb = sb.to_array();
                // mostly all four in one block (the points come chart by chart)
                if inside == 0b1111 && block.cmp_eq(i32x4::splat(b0)).move_mask() == 0b1111 {
                    let min = |a: f32, b: f32| if b < a { b } else { a };
                    let m = min(min(sb[0], sb[1]), min(sb[2], sb[3]));
                    let cell0 = run.enter(image, b0 as usize, m);
                    // cells < 2^24: the i32 sum is the u32 one
                    let c = (offset + i32x4::splat(cell0 as i32)).to_array();
                    cells.copy_from_slice(&[c[0] as u32, c[1] as u32, c[2] as u32, c[3] as u32]);
                    continue;
                }
                let (block, offset) = (block.to_array(), offset.to_array());
                for l in 0..4 {
                    cells[l] = if inside >> l & 1 != 0 {
                        run.enter(image, block[l] as usize, sb[l]) + offset[l] as u32
                    } else {
                        VOID_CELL
                    };
                }
            }
        }
        run.leave(image);
    }
}

/// The image axes of one direction, four lanes wide.
struct Frame {
    w: [f32x4; 3],
    u: [f32x4; 3],
    v: [f32x4; 3],
    pixel_m: f32x4,
    /// `1 / pixel_m` where multiplying by it is dividing by `pixel_m`
    /// exactly (a power of two, as [`DepthMapParams::auto`] makes).
    inverse: Option<f32x4>,
}

impl Frame {
    fn new(p: &DepthMapParams, w: Vec3, u: Vec3, v: Vec3) -> Frame {
        let s4 = |v: Vec3| [f32x4::splat(v.x), f32x4::splat(v.y), f32x4::splat(v.z)];
        Frame {
            w: s4(w),
            u: s4(u),
            v: s4(v),
            pixel_m: f32x4::splat(p.pixel_m),
            inverse: is_power_of_two(p.pixel_m).then(|| f32x4::splat(1.0 / p.pixel_m)),
        }
    }

    /// Pixel column and row (exact integers as f32) and depth of origins
    /// `o` (the order of `project` and `DepthMapParams::pixel_of`).
    #[inline]
    fn pixel(&self, o: [f32x4; 3]) -> (f32x4, f32x4, f32x4) {
        let dot = |a: &[f32x4; 3]| o[0] * a[0] + o[1] * a[1] + o[2] * a[2];
        let (x, y, s) = (dot(&self.u), dot(&self.v), dot(&self.w));
        // ⌊q⌋: truncate, one less where that went up (out of range and
        // NaN give −2^31: beyond the image)
        let floor = |q: f32x4| {
            let t = q.fast_trunc_int().round_float();
            t.cmp_gt(q).blend(t - f32x4::ONE, t)
        };
        match self.inverse {
            Some(inv) => (floor(x * inv), floor(y * inv), s),
            None => (floor(x / self.pixel_m), floor(y / self.pixel_m), s),
        }
    }

    /// Lanes within `MAX_PIXEL` of the origin.
    #[inline]
    fn near(&self, fi: f32x4, fj: f32x4) -> f32x4 {
        let far = f32x4::splat(MAX_PIXEL as f32);
        fi.cmp_lt(far) & fi.cmp_gt(-far) & fj.cmp_lt(far) & fj.cmp_gt(-far)
    }
}

/// The block the last points fell in (points come in runs per block).
struct Run {
    /// Block index, `usize::MAX` before the first.
    block: usize,
    /// The cell of its first pixel.
    cell0: u32,
    /// The lowest `s + bias` seen in it during this run.
    floor: f32,
}

impl Run {
    /// A point with `s_biased` in `block`: returns the cell of the block's
    /// first pixel.
    #[inline]
    fn enter(&mut self, image: &mut BlockImage, block: usize, s_biased: f32) -> u32 {
        if block != self.block {
            self.leave(image);
            self.block = block;
            self.cell0 = image.slot_of(block) << 8;
            self.floor = s_biased;
        } else if s_biased < self.floor {
            self.floor = s_biased;
        }
        self.cell0
    }

    /// Writes the run's floor back.
    #[inline]
    fn leave(&mut self, image: &mut BlockImage) {
        if self.block != usize::MAX {
            image.lower_floor(self.block, self.floor);
        }
    }
}
