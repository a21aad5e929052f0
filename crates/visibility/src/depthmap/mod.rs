//! The paper's depth images (section 7.3): per direction `ω`, one
//! orthographic depth image of the whole scene along `ω`; a point is lit
//! from `ω` when nothing in the image lies in front of it by more than the
//! bias. Fast and approximate: aliasing at the image's resolution and the
//! bias let light leak under close occluders and thin occluders slip
//! between pixel centres. The exact variant is [`crate::parallel`].
//!
//! [`DepthMapParams`] holds the whole rule (axes, pixel grid, coverage,
//! depth, bias, tiles), shared with the GPU backend. [`DepthMaps`] is the
//! CPU backend. It gives every point exactly the rule's answer, but draws
//! only what a point can see (a unit test compares it bit for bit with the
//! plain full image):
//!
//! 1. once per job, the points are transposed into groups of four, their
//!    distinct normals numbered and the groups cut into runs that share
//!    one normal (`points`), and the triangles grouped in runs of eight
//!    with their boxes (`triangles`);
//! 2. per direction (directions in parallel, `accumulate_by_direction`),
//!    the bias of each distinct normal (NaN where it faces away); the
//!    points' pixel box from their 3D box; one tile of at most 4096²
//!    pixels over it, or the tiles that hold points;
//! 3. per tile, the points projected four at a time, a run facing away
//!    skipped whole: each point's cell in a sparse image of 16² pixel
//!    blocks that exist only where points are (`image`), and each block's
//!    *floor*, its points' lowest `s + bias`;
//! 4. the triangles drawn by scanline into those blocks only, skipping a
//!    run whose box and a triangle whose highest corner lie at or below
//!    the floors there (it cannot rise above any of those points, so no
//!    answer changes); a triangle's spans four rows at a time and its
//!    depths four pixels at a time, in lanes, with the rule's operations;
//! 5. each point in front tested against its pixel, four at a time.
//!
//! Drawing only the blocks that hold points, and there only what may rise
//! above their floors, gives the whole image's answers at a fraction of
//! the work: most of a direction's image holds no point. The pixel stays one per texel ([`PIXELS_PER_TEXEL`]). What was
//! measured for these choices, and what was tried and dropped, is in
//! `docs/bench/depth-maps.md`.
//!
//! `t_max` is not honoured (an image keeps only the nearest surface
//! towards the sky, not how far it is): the backend answers for
//! `t_max = ∞` whatever the job says. Points more than 2^30 pixels from
//! the image origin are lit (nothing is drawn there).

mod image;
mod params;
mod points;
mod triangles;

pub use params::{image_basis, project, DepthMapParams, Tile, MAX_IMAGE_SIDE_PX, PIXELS_PER_TEXEL};

use glam::Vec3;

use image::{BlockImage, BLOCK, TILE_PX};
use points::Points;
use triangles::Triangles;

use crate::TraceStats;

use crate::directional::{
    accumulate_by_direction, bits_by_direction, DirectionalBackend, DirectionalJob,
    DirectionalStats, PointSums,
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
    /// Per point: its cell in the tile's image.
    cells: Vec<u32>,
    /// Per point: depth plus bias.
    s_biased: Vec<f32>,
    /// Per distinct normal: the bias, NaN where it faces away.
    biases: Vec<f32>,
    /// The tiles with points, where there is more than one.
    tiles: Vec<(i32, i32)>,
    /// The sparse image of one tile.
    image: BlockImage,
}

impl DirectionalBackend for DepthMaps {
    fn name(&self) -> &'static str {
        "depth-maps"
    }

    fn accumulate(&self, job: &DirectionalJob<'_>, out: &mut [PointSums]) -> DirectionalStats {
        let points = Points::new(job.origins(), job.normals());
        let triangles = Triangles::new(job.triangles());
        accumulate_by_direction(job, out, Scratch::default, |scratch, j, bits| {
            self.lit(job, &points, &triangles, j, scratch, bits);
            TraceStats::default()
        })
    }

    fn lit_bits(&self, job: &DirectionalJob<'_>, out: &mut [u64]) -> DirectionalStats {
        let points = Points::new(job.origins(), job.normals());
        let triangles = Triangles::new(job.triangles());
        bits_by_direction(job, out, Scratch::default, |scratch, j, bits| {
            self.lit(job, &points, &triangles, j, scratch, bits);
            TraceStats::default()
        })
    }
}

impl DepthMaps {
    /// Sets the bits of the points lit from direction `j` (`points` and
    /// `triangles` are the job's).
    fn lit(
        &self,
        job: &DirectionalJob<'_>,
        points: &Points,
        triangles: &Triangles,
        j: usize,
        scratch: &mut Scratch,
        bits: &mut [u64],
    ) {
        let p = &self.params;
        let w = job.dirs()[j];
        let (u, v) = image_basis(w);
        let Some(whole) = points.pixel_box(p, u, v) else {
            return;
        };

        // one tile over the points' box, or the tiles that hold points
        let ((i0, i1), (j0, j1)) = whole;
        let one = i64::from(i1) - i64::from(i0) < i64::from(TILE_PX)
            && i64::from(j1) - i64::from(j0) < i64::from(TILE_PX);
        points.biases(p, w, &mut scratch.biases);
        scratch.tiles.clear();
        if one {
            scratch.tiles.push((0, 0));
        } else {
            points.tiles(p, w, &scratch.biases, whole, &mut scratch.tiles);
        }

        // per tile: the points' cells and the blocks' floors, the
        // triangles, the tests
        let Scratch {
            cells,
            s_biased,
            biases,
            tiles,
            image,
        } = scratch;
        for &(ti, tj) in tiles.iter() {
            let (ci, cj) = (i0 + ti * TILE_PX, j0 + tj * TILE_PX);
            let width = (i64::from(i1) - i64::from(ci) + 1).min(i64::from(TILE_PX)) as usize;
            let height = (i64::from(j1) - i64::from(cj) + 1).min(i64::from(TILE_PX)) as usize;
            image.reset(ci, cj, width.div_ceil(BLOCK), height.div_ceil(BLOCK));
            points.project(p, w, biases, one, image, cells, s_biased, bits);
            image.allocate();
            triangles.draw(p, (u, v, w), image);
            for groups in points.front_groups(biases) {
                image.test(groups, cells, s_biased, bits);
            }
        }
    }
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

    /// An image over pixels `0..4 × 0..4`, each holding a point at depth
    /// −∞ (so that every triangle is drawn).
    fn image_4x4() -> BlockImage {
        let mut image = BlockImage::default();
        image.reset(0, 0, 1, 1);
        for j in 0..4 {
            for i in 0..4 {
                image.add_point(i, j, f32::NEG_INFINITY);
            }
        }
        image.allocate();
        image
    }

    fn depths_4x4(image: &BlockImage) -> Vec<f32> {
        (0..16).map(|k| image.depth_at(k % 4, k / 4)).collect()
    }

    #[test]
    fn draw_fills_the_centres_inside_with_the_plane_depth() {
        let p = params(1.0);
        let mut image = image_4x4();
        // right triangle (0,0)-(4,0)-(0,4), s = x
        let t = [[0.0, 0.0, 0.0], [4.0, 0.0, 4.0], [0.0, 4.0, 0.0]];
        image.draw(&p, &t);
        let depth = depths_4x4(&image);
        // centres with x + y <= 4 are covered: 4 + 3 + 2 + 1
        assert_eq!(depth.iter().filter(|d| d.is_finite()).count(), 10);
        assert_eq!(depth[0], 0.5);
        assert_eq!(depth[2], 2.5);
        // the same triangle clockwise gives the same image
        let mut again = image_4x4();
        again.draw(&p, &[t[0], t[2], t[1]]);
        assert_eq!(depth, depths_4x4(&again));
    }

    #[test]
    fn edge_on_triangles_cover_nothing() {
        let p = params(1.0);
        let mut image = image_4x4();
        image.draw(&p, &[[1.0, 2.0, 0.0], [3.0, 2.0, 1.0], [2.0, 2.0, 2.0]]);
        assert!(depths_4x4(&image).iter().all(|d| *d == f32::NEG_INFINITY));
    }

    #[test]
    fn triangles_below_a_blocks_points_are_not_drawn_there() {
        let p = params(1.0);
        let mut image = BlockImage::default();
        image.reset(0, 0, 1, 1);
        image.add_point(1, 1, 5.0);
        image.allocate();
        // a triangle at s = 5 everywhere cannot rise above the point
        image.draw(&p, &[[0.0, 0.0, 5.0], [4.0, 0.0, 5.0], [0.0, 4.0, 5.0]]);
        assert_eq!(image.depth_at(1, 1), f32::NEG_INFINITY);
        image.draw(&p, &[[0.0, 0.0, 5.0], [4.0, 0.0, 5.0], [0.0, 4.0, 6.0]]);
        assert!(image.depth_at(1, 1) > 5.0);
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
        let job = DirectionalJob::new(&roof, &origins, &normals, &dirs, &weights, f32::INFINITY)
            .expect("a valid job");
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

    /// The rule computed the plain way: every tile of the points' box
    /// drawn in full, every triangle into every tile, each point read from
    /// its pixel (the backend before the sparse image; kept as the oracle
    /// of the skipping).
    mod dense {
        use super::super::*;

        pub fn lit(p: &DepthMapParams, job: &DirectionalJob<'_>, j: usize) -> Vec<u64> {
            let mut bits = vec![0u64; job.origins().len().div_ceil(64)];
            let w = job.dirs()[j];
            let (u, v) = image_basis(w);
            let mut points = Vec::new();
            let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
            for (i, (o, n)) in job.origins().iter().zip(job.normals()).enumerate() {
                let cos = w.dot(*n);
                if cos <= 0.0 {
                    continue;
                }
                let [x, y, s] = project(*o, u, v, w);
                lo = [lo[0].min(x), lo[1].min(y)];
                hi = [hi[0].max(x), hi[1].max(y)];
                points.push(([x, y, s + p.bias_m(cos)], i));
            }
            let tris: Vec<_> = job
                .triangles()
                .iter()
                .map(|t| t.map(|c| project(c, u, v, w)))
                .collect();
            for tile in p.tiles(lo, hi) {
                let mut depth = vec![f32::NEG_INFINITY; tile.width as usize * tile.height as usize];
                for t in &tris {
                    rasterise(p, &tile, t, &mut depth);
                }
                for &([x, y, s_biased], i) in &points {
                    let (pi, pj) = (p.pixel_of(x), p.pixel_of(y));
                    if !tile.contains(pi, pj) {
                        continue;
                    }
                    let k = (pj - tile.j0) as usize * tile.width as usize + (pi - tile.i0) as usize;
                    if depth[k] <= s_biased {
                        bits[i / 64] |= 1 << (i % 64);
                    }
                }
            }
            bits
        }

        fn rasterise(p: &DepthMapParams, tile: &Tile, t: &[[f32; 3]; 3], depth: &mut [f32]) {
            let [a, mut b, mut c] = *t;
            let area2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            if area2 == 0.0 || !area2.is_finite() {
                return;
            }
            if area2 < 0.0 {
                std::mem::swap(&mut b, &mut c);
            }
            let area2 = area2.abs();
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
                let first = ((x_lo / p.pixel_m - 0.5).ceil() as i64).max(col0);
                let last = ((x_hi / p.pixel_m - 0.5).floor() as i64).min(col1);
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
    }

    /// A small random city: boxes on a ground plane, sample points on
    /// every face, offset as the bake does.
    fn random_city(seed: u64, boxes: usize, size_m: f32) -> (Vec<[Vec3; 3]>, Vec<Vec3>, Vec<Vec3>) {
        let mut state = seed;
        let mut rnd = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut tris = Vec::new();
        let quad = |tris: &mut Vec<[Vec3; 3]>, a: Vec3, b: Vec3, c: Vec3, d: Vec3| {
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        };
        let h = size_m / 2.0;
        quad(
            &mut tris,
            Vec3::new(-h, -h, 0.0),
            Vec3::new(h, -h, 0.0),
            Vec3::new(h, h, 0.0),
            Vec3::new(-h, h, 0.0),
        );
        for _ in 0..boxes {
            let c = Vec3::new((rnd() - 0.5) * size_m, (rnd() - 0.5) * size_m, 0.0);
            let e = Vec3::new(
                1.0 + rnd() * size_m / 8.0,
                1.0 + rnd() * size_m / 8.0,
                1.0 + rnd() * size_m / 4.0,
            );
            let p = |x: f32, y: f32, z: f32| c + Vec3::new(x * e.x, y * e.y, z * e.z);
            quad(
                &mut tris,
                p(-1.0, -1.0, 1.0),
                p(1.0, -1.0, 1.0),
                p(1.0, 1.0, 1.0),
                p(-1.0, 1.0, 1.0),
            );
            quad(
                &mut tris,
                p(-1.0, -1.0, 0.0),
                p(1.0, -1.0, 0.0),
                p(1.0, -1.0, 1.0),
                p(-1.0, -1.0, 1.0),
            );
            quad(
                &mut tris,
                p(1.0, -1.0, 0.0),
                p(1.0, 1.0, 0.0),
                p(1.0, 1.0, 1.0),
                p(1.0, -1.0, 1.0),
            );
            quad(
                &mut tris,
                p(1.0, 1.0, 0.0),
                p(-1.0, 1.0, 0.0),
                p(-1.0, 1.0, 1.0),
                p(1.0, 1.0, 1.0),
            );
            quad(
                &mut tris,
                p(-1.0, 1.0, 0.0),
                p(-1.0, -1.0, 0.0),
                p(-1.0, -1.0, 1.0),
                p(-1.0, 1.0, 1.0),
            );
        }
        let (mut origins, mut normals) = (Vec::new(), Vec::new());
        // 39 to 41 points a triangle: groups of four with mixed normals
        for (k, t) in tris.iter().enumerate() {
            let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
            for _ in 0..39 + k % 3 {
                let (mut a, mut b) = (rnd(), rnd());
                if a + b > 1.0 {
                    (a, b) = (1.0 - a, 1.0 - b);
                }
                let q = t[0] + a * (t[1] - t[0]) + b * (t[2] - t[0]);
                origins.push(crate::offset_ray_origin(q, n));
                normals.push(n);
            }
        }
        (tris, origins, normals)
    }

    fn directions() -> Vec<Vec3> {
        (0..24)
            .map(|k| {
                let z = 0.02 + 0.97 * (k as f32 + 0.5) / 24.0;
                let phi = k as f32 * 2.4;
                Vec3::new(
                    (1.0 - z * z).sqrt() * phi.cos(),
                    (1.0 - z * z).sqrt() * phi.sin(),
                    z,
                )
            })
            .collect()
    }

    #[test]
    fn sparse_image_gives_the_dense_images_results() {
        // one tile, and several (4096-pixel tiles at 1 cm pixels)
        for (seed, pixel_m) in [(1, 0.5), (2, 0.25), (3, 0.01)] {
            let (tris, origins, normals) = random_city(seed, 12, 60.0);
            let dirs = directions();
            let weights = vec![1.0; dirs.len()];
            let job =
                DirectionalJob::new(&tris, &origins, &normals, &dirs, &weights, f32::INFINITY)
                    .expect("a valid job");
            let backend = DepthMaps {
                params: params(pixel_m),
            };
            let mut scratch = Scratch::default();
            let points = Points::new(&origins, &normals);
            let triangles = Triangles::new(&tris);
            let (mut lit, mut unlit) = (0, 0);
            // the dense image at 1 cm is large: a few directions
            let step = if pixel_m < 0.1 { 6 } else { 1 };
            for j in (0..dirs.len()).step_by(step) {
                let mut bits = vec![0u64; origins.len().div_ceil(64)];
                backend.lit(&job, &points, &triangles, j, &mut scratch, &mut bits);
                let expected = dense::lit(&backend.params, &job, j);
                assert_eq!(
                    bits, expected,
                    "seed {seed}, pixel {pixel_m} m, direction {j}"
                );
                let ones: u32 = bits.iter().map(|b| b.count_ones()).sum();
                lit += ones;
                unlit += origins.len() as u32 - ones;
            }
            // a test that cannot fail is worthless: both answers occur
            assert!(lit > 200 && unlit > 200, "{lit} lit, {unlit} not");
        }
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
