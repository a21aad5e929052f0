//! The paper's depth images (section 7.3): per direction `ω`, one
//! orthographic depth image of the whole scene along `ω`; a point is lit
//! from `ω` when nothing in the image lies in front of it by more than the
//! bias. Fast and approximate: aliasing at the image's resolution and the
//! bias let light leak under close occluders and thin occluders slip
//! between pixel centres. The exact variant is [`crate::parallel`].
//!
//! [`DepthMapParams`] holds the whole rule (axes, pixel grid, coverage,
//! depth, bias, tiles), shared with the GPU backend. [`DepthMaps`] is the
//! CPU backend: directions in parallel, tile by tile, a scanline rasteriser
//! per triangle. `t_max` is not honoured (an image keeps only the nearest
//! surface towards the sky, not how far it is): the backend answers for
//! `t_max = ∞` whatever the job says.

mod params;

pub use params::{image_basis, project, DepthMapParams, Tile, MAX_IMAGE_SIDE_PX, PIXELS_PER_TEXEL};

use glam::Vec3;

use crate::TraceStats;

use crate::directional::{
    accumulate_by_direction, DirectionalBackend, DirectionalJob, DirectionalStats, PointSums,
};

/// The CPU depth-map backend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthMaps {
    /// The resolution and bias rule.
    pub params: DepthMapParams,
}

/// Per-task buffers, reused from direction to direction.
#[derive(Default)]
struct Scratch {
    /// Projected points in front of their surface: `x, y, s + bias`, index.
    points: Vec<([f32; 3], u32)>,
    /// Projected triangles: `(x, y, s)` per corner.
    tris: Vec<[[f32; 3]; 3]>,
    /// One tile's depths.
    depth: Vec<f32>,
}

impl DirectionalBackend for DepthMaps {
    fn name(&self) -> &'static str {
        "depth-maps"
    }

    fn accumulate(&self, job: &DirectionalJob<'_>, out: &mut [PointSums]) -> DirectionalStats {
        accumulate_by_direction(job, out, Scratch::default, |scratch, j, bits| {
            self.lit(job, j, scratch, bits);
            TraceStats::default()
        })
    }
}

impl DepthMaps {
    /// Sets the bits of the points lit from direction `j`.
    fn lit(&self, job: &DirectionalJob<'_>, j: usize, scratch: &mut Scratch, bits: &mut [u64]) {
        let p = &self.params;
        let w = job.dirs[j];
        let (u, v) = image_basis(w);

        // project the points in front of their surface, with their bias
        scratch.points.clear();
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for (i, (o, n)) in job.origins.iter().zip(job.normals).enumerate() {
            let cos = w.dot(*n);
            if cos <= 0.0 {
                continue;
            }
            let [x, y, s] = project(*o, u, v, w);
            if !(x.is_finite() && y.is_finite() && s.is_finite()) {
                continue;
            }
            lo = [lo[0].min(x), lo[1].min(y)];
            hi = [hi[0].max(x), hi[1].max(y)];
            scratch.points.push(([x, y, s + p.bias_m(cos)], i as u32));
        }
        if scratch.points.is_empty() {
            return;
        }

        // project the triangles once for all tiles
        scratch.tris.clear();
        scratch.tris.extend(
            job.triangles
                .iter()
                .filter(|t| t.iter().all(|c| c.is_finite()))
                .map(|t| t.map(|c| project(c, u, v, w))),
        );

        // render each tile, then test its points
        for tile in p.tiles(lo, hi) {
            let len = tile.width as usize * tile.height as usize;
            scratch.depth.clear();
            scratch.depth.resize(len, f32::NEG_INFINITY);
            for t in &scratch.tris {
                rasterise(p, &tile, t, &mut scratch.depth);
            }
            for &([x, y, s_biased], i) in &scratch.points {
                let (pi, pj) = (p.pixel_of(x), p.pixel_of(y));
                if !tile.contains(pi, pj) {
                    continue;
                }
                let k = (pj - tile.j0) as usize * tile.width as usize + (pi - tile.i0) as usize;
                if scratch.depth[k] <= s_biased {
                    bits[i as usize / 64] |= 1 << (i % 64);
                }
            }
        }
    }
}

/// Draws one projected triangle into `depth` (the tile's pixels, row by
/// row), keeping the largest `s` per pixel: the coverage rule of
/// [`DepthMapParams`] (pixel centre inside or on an edge), evaluated a row
/// at a time as the span of centres where all three edge functions are
/// ≥ 0, and the plane's depth at each centre, clamped to the corners'
/// range (rounding never lifts a surface above its highest corner).
fn rasterise(p: &DepthMapParams, tile: &Tile, t: &[[f32; 3]; 3], depth: &mut [f32]) {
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

    // the pixel rows and columns the triangle's box touches in this tile
    let xmin = a[0].min(b[0]).min(c[0]);
    let xmax = a[0].max(b[0]).max(c[0]);
    let ymin = a[1].min(b[1]).min(c[1]);
    let ymax = a[1].max(b[1]).max(c[1]);
    let col0 = p.pixel_of(xmin).max(tile.i0);
    let col1 = p.pixel_of(xmax).min(tile.i0 + i64::from(tile.width) - 1);
    let row0 = p.pixel_of(ymin).max(tile.j0);
    let row1 = p.pixel_of(ymax).min(tile.j0 + i64::from(tile.height) - 1);
    if col0 > col1 || row0 > row1 {
        return;
    }

    // the plane: s = a.s + gx (x − a.x) + gy (y − a.y)
    let (e1, e2) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
    let (ds1, ds2) = (b[2] - a[2], c[2] - a[2]);
    let gx = (ds1 * e2[1] - ds2 * e1[1]) / area2;
    let gy = (ds2 * e1[0] - ds1 * e2[0]) / area2;
    let smin = a[2].min(b[2]).min(c[2]);
    let smax = a[2].max(b[2]).max(c[2]);

    let edges = [(a, b), (b, c), (c, a)];
    let width = tile.width as usize;
    for row in row0..=row1 {
        let y = p.pixel_centre(row);
        // span of x where every edge function (b − a) × (q − a) is ≥ 0,
        // E(x) = (bx − ax)(y − ay) − (by − ay)(x − ax); the crossing of
        // each edge is computed from its corners in a canonical order, so
        // two triangles sharing an edge get the same x and a centre on it
        // is covered by both (no cracks)
        let (mut x_lo, mut x_hi) = (f32::NEG_INFINITY, f32::INFINITY);
        for (ea, eb) in edges {
            let dy = eb[1] - ea[1];
            if dy == 0.0 {
                if (eb[0] - ea[0]) * (y - ea[1]) < 0.0 {
                    x_hi = f32::NEG_INFINITY;
                }
                continue;
            }
            let (q0, q1) = if (ea[1], ea[0]) < (eb[1], eb[0]) {
                (ea, eb)
            } else {
                (eb, ea)
            };
            let x = q0[0] + (q1[0] - q0[0]) * ((y - q0[1]) / (q1[1] - q0[1]));
            if dy > 0.0 {
                x_hi = x_hi.min(x);
            } else {
                x_lo = x_lo.max(x);
            }
        }
        if x_lo.is_nan() || x_hi.is_nan() || x_lo > x_hi {
            continue;
        }
        // centres (i + ½) a in [x_lo, x_hi]
        let first = (-floor_i64(-(x_lo / p.pixel_m - 0.5))).max(col0);
        let last = floor_i64(x_hi / p.pixel_m - 0.5).min(col1);
        if first > last {
            continue;
        }
        let base = a[2] + gy * (y - a[1]);
        let line = (row - tile.j0) as usize * width;
        for col in first..=last {
            let x = p.pixel_centre(col);
            let s = (base + gx * (x - a[0])).clamp(smin, smax);
            let d = &mut depth[line + (col - tile.i0) as usize];
            if s > *d {
                *d = s;
            }
        }
    }
}

/// `⌊q⌋` as an integer without a libm call (saturating for huge `q`).
#[inline]
fn floor_i64(q: f32) -> i64 {
    let i = q as i64;
    i - i64::from((i as f32) > q)
}

/// A scene's bounding-box diagonal, metres (for [`DepthMapParams::auto`]).
pub fn extent_m(triangles: &[[Vec3; 3]]) -> f32 {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for c in triangles.iter().flatten().filter(|c| c.is_finite()) {
        lo = lo.min(*c);
        hi = hi.max(*c);
    }
    if lo.x <= hi.x {
        (hi - lo).length()
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(pixel_m: f32) -> DepthMapParams {
        DepthMapParams {
            pixel_m,
            ..DepthMapParams::auto(pixel_m, 100.0)
        }
    }

    #[test]
    fn rasterise_fills_the_centres_inside_with_the_plane_depth() {
        let p = params(1.0);
        let tile = Tile {
            i0: 0,
            j0: 0,
            width: 4,
            height: 4,
        };
        let mut depth = vec![f32::NEG_INFINITY; 16];
        // right triangle (0,0)-(4,0)-(0,4), s = x
        let t = [[0.0, 0.0, 0.0], [4.0, 0.0, 4.0], [0.0, 4.0, 0.0]];
        rasterise(&p, &tile, &t, &mut depth);
        // centres with x + y <= 4 are covered: 4 + 3 + 2 + 1
        assert_eq!(depth.iter().filter(|d| d.is_finite()).count(), 10);
        assert_eq!(depth[0], 0.5);
        assert_eq!(depth[2], 2.5);
        // the same triangle clockwise gives the same image
        let mut again = vec![f32::NEG_INFINITY; 16];
        rasterise(&p, &tile, &[t[0], t[2], t[1]], &mut again);
        assert_eq!(depth, again);
    }

    #[test]
    fn edge_on_triangles_cover_nothing() {
        let p = params(1.0);
        let tile = Tile {
            i0: -2,
            j0: -2,
            width: 4,
            height: 4,
        };
        let mut depth = vec![f32::NEG_INFINITY; 16];
        rasterise(
            &p,
            &tile,
            &[[-1.0, 0.0, 0.0], [1.0, 0.0, 1.0], [0.0, 0.0, 2.0]],
            &mut depth,
        );
        assert!(depth.iter().all(|d| *d == f32::NEG_INFINITY));
    }

    #[test]
    fn roof_shadows_the_point_under_it_and_not_the_one_beside() {
        let roof = [
            [
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(1.0, -1.0, 1.0),
                Vec3::new(1.0, 1.0, 1.0),
            ],
            [
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(1.0, 1.0, 1.0),
                Vec3::new(-1.0, 1.0, 1.0),
            ],
        ];
        let origins = [Vec3::new(0.0, 0.0, 0.001), Vec3::new(10.0, 0.0, 0.001)];
        let normals = [Vec3::Z, Vec3::Z];
        let dirs = [Vec3::Z, Vec3::new(0.9, 0.0, 0.1).normalize()];
        let weights = [1.0, 2.0];
        let job = DirectionalJob {
            triangles: &roof,
            origins: &origins,
            normals: &normals,
            dirs: &dirs,
            weights: &weights,
            t_max: f32::INFINITY,
        };
        let mut out = [PointSums::default(); 2];
        let backend = DepthMaps {
            params: params(0.1),
        };
        let stats = backend.accumulate(&job, &mut out);
        assert_eq!(out[0].visible, 1);
        assert_eq!(out[0].num[0], 0.0);
        assert_eq!(out[1].visible, 2);
        assert_eq!(stats.pairs, 4);
    }

    #[test]
    fn extent_is_the_box_diagonal() {
        let t = [[
            Vec3::ZERO,
            Vec3::new(3.0, 0.0, 0.0),
            Vec3::new(0.0, 4.0, 0.0),
        ]];
        assert_eq!(extent_m(&t), 5.0);
        assert_eq!(extent_m(&[]), 0.0);
    }
}
