//! The depth-image rule: image axes per direction, pixel size, pixel grid,
//! tiling, the coverage and depth rule, and the bias. Every depth-map
//! backend (this crate's CPU one and the GPU one) uses exactly these
//! functions, so their results agree up to rasteriser rounding.
//!
//! # The rule, in full
//!
//! For a unit direction `ω` (towards the sky, `ω.z > 0`):
//!
//! 1. **Axes**: [`image_basis`] gives `u, v` with `(u, v, ω)` orthonormal
//!    and right-handed (Duff et al., "Building an Orthonormal Basis,
//!    Revisited", JCGT 2017, the branch for `ω.z >= 0`). A local-frame
//!    point `p` projects to `x = p·u`, `y = p·v` and depth `s = p·ω` ("how
//!    far towards the sky"), all in f32 ([`project`]).
//! 2. **Pixel grid**: anchored at `x = y = 0`; pixel `(i, j)` covers
//!    `[i·a, (i+1)·a) × [j·a, (j+1)·a)` with `a = pixel_m`; a point lies in
//!    pixel `(⌊x/a⌋, ⌊y/a⌋)` ([`DepthMapParams::pixel_of`]). Its centre is
//!    `((i + ½)·a, (j + ½)·a)` ([`DepthMapParams::pixel_centre`]).
//! 3. **Coverage and depth**: a triangle covers pixel `(i, j)` when the
//!    pixel centre lies inside its projection or on an edge (edge functions
//!    all ≥ 0 or all ≤ 0; edge-on triangles, projected area 0, cover
//!    nothing). The pixel's depth is the largest `s` of the covering
//!    triangles' planes at the centre (barycentric interpolation of the
//!    corners' `s`); a pixel no triangle covers has depth −∞. Both faces
//!    count.
//! 4. **Test**: a point with depth `s_p` in pixel `(i, j)`, normal `n`,
//!    `c = n·ω > 0`, is lit from `ω` when
//!    `depth(i, j) <= s_p + bias(c)` ([`DepthMapParams::bias_m`]).
//! 5. **Tiles**: the image covers the pixels of the points' bounding box
//!    (plus [`DepthMapParams::margin_px`]); where it is wider or taller than
//!    [`DepthMapParams::max_tile_px`] it is cut into tiles of at most that
//!    side, aligned to the same grid, and each tile is rendered on its own
//!    ([`DepthMapParams::tiles`]). Tiling never changes a result: a pixel's
//!    depth depends only on the pixel.
//!
//! # Why this bias
//!
//! A point's own surface is drawn into the image too, and at the pixel
//! centre its depth differs from the point's by up to the distance to the
//! centre (≤ `a √2 / 2`) times the surface's depth slope `tan θ =
//! √(1 − c²) / c` (θ between `n` and `ω`). The slope term covers that
//! (clamped at [`DepthMapParams::max_slope`]: at grazing angles the bias
//! would grow without bound, and there `c` and so the contribution are
//! small); the constant term covers f32 rounding of `s` and neighbouring
//! surfaces at a shared edge. A larger bias lets light leak under
//! occluders closer than the bias; a smaller one darkens surfaces by
//! self-shadowing ("shadow acne").

use glam::Vec3;

/// Depth pixels per bake texel along each axis in [`DepthMapParams::auto`]:
/// one depth pixel per texel (before the rounding to a power of two): a
/// coarser pixel saves little time, as the points, not the pixels, cost
/// most, and raises the error (`docs/bench/depth-maps.md`).
pub const PIXELS_PER_TEXEL: f32 = 1.0;

/// Largest depth-image side in pixels per direction over the whole extent
/// before the pixel grows ([`DepthMapParams::auto`]): 65,536² pixels is the
/// most a direction may cost, however small the texel.
pub const MAX_IMAGE_SIDE_PX: f32 = 65_536.0;

/// How the depth images of one bake are made and read.
///
/// Invariant: `pixel_m` is finite and > 0, `max_tile_px >= 16`, the bias
/// terms are finite and >= 0 ([`DepthMapParams::auto`] makes such values).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthMapParams {
    /// Side of one depth pixel on the image plane, metres.
    pub pixel_m: f32,
    /// Largest tile side in pixels (a 4096² f32 tile is 64 MiB).
    pub max_tile_px: u32,
    /// Pixels of border around the points' box (occluders just outside it
    /// still land in the image; points on the box edge keep their pixel).
    pub margin_px: u32,
    /// Constant bias term, in pixels.
    pub bias_px: f32,
    /// Slope bias term, in pixels per unit of `tan θ`.
    pub slope_px: f32,
    /// Largest `tan θ` the slope term uses.
    pub max_slope: f32,
}

impl DepthMapParams {
    /// The rule for a bake with texel size `texel_m` over a scene whose
    /// bounding box has diagonal `extent_m`: one pixel per texel, grown
    /// only where an image over the whole extent would have more than
    /// [`MAX_IMAGE_SIDE_PX`] pixels a side, then rounded to the nearest
    /// power of two metres (on a log scale, so within a factor √2; up
    /// where that would break the side limit). With a power of two,
    /// `x / a` equals `x · (1 / a)` bit for bit, and the CPU backend
    /// multiplies (its two divisions per point and direction were 13 % of
    /// its time). Non-finite or non-positive inputs fall back to 1 m
    /// texels and a 1 m extent.
    pub fn auto(texel_m: f32, extent_m: f32) -> DepthMapParams {
        let texel_m = if texel_m.is_finite() && texel_m > 0.0 {
            texel_m
        } else {
            1.0
        };
        let extent_m = if extent_m.is_finite() && extent_m > 0.0 {
            extent_m
        } else {
            1.0
        };
        let least_m = extent_m / MAX_IMAGE_SIDE_PX;
        let pixel_m = nearest_power_of_two((texel_m / PIXELS_PER_TEXEL).max(least_m));
        let pixel_m = if pixel_m < least_m {
            2.0 * pixel_m
        } else {
            pixel_m
        };
        DepthMapParams {
            pixel_m,
            max_tile_px: 4096,
            margin_px: 2,
            bias_px: 0.5,
            slope_px: 1.0,
            max_slope: 8.0,
        }
    }

    /// The bias in metres for a point whose normal makes `cos_theta = n·ω`
    /// (> 0) with the direction: `pixel_m · (bias_px + slope_px ·
    /// min(tan θ, max_slope))`, `tan θ = √(1 − c²) / c`.
    #[inline]
    pub fn bias_m(&self, cos_theta: f32) -> f32 {
        let c = cos_theta.clamp(1e-6, 1.0);
        let tan = ((1.0 - c * c).max(0.0)).sqrt() / c;
        self.pixel_m * (self.bias_px + self.slope_px * tan.min(self.max_slope))
    }

    /// The pixel holding image-plane coordinate `x` (either axis).
    #[inline]
    pub fn pixel_of(&self, x: f32) -> i64 {
        // ⌊x / a⌋ without a libm call (baseline x86-64 has no SSE4.1 floor)
        let q = x / self.pixel_m;
        let i = q as i64;
        i - i64::from((i as f32) > q)
    }

    /// Image-plane coordinate of the centre of pixel `i` (either axis).
    #[inline]
    pub fn pixel_centre(&self, i: i64) -> f32 {
        (i as f32 + 0.5) * self.pixel_m
    }

    /// The tiles of the image over image-plane box `lo..=hi` (the points'
    /// projected box): pixel ranges aligned to the global grid, at most
    /// `max_tile_px` a side, row by row. Empty for an empty box.
    pub fn tiles(&self, lo: [f32; 2], hi: [f32; 2]) -> Vec<Tile> {
        if !(lo[0] <= hi[0] && lo[1] <= hi[1]) {
            return Vec::new();
        }
        let m = i64::from(self.margin_px);
        let (i0, i1) = (self.pixel_of(lo[0]) - m, self.pixel_of(hi[0]) + m);
        let (j0, j1) = (self.pixel_of(lo[1]) - m, self.pixel_of(hi[1]) + m);
        let step = i64::from(self.max_tile_px.max(16));
        let mut tiles = Vec::new();
        let mut j = j0;
        while j <= j1 {
            let h = (j1 - j + 1).min(step);
            let mut i = i0;
            while i <= i1 {
                let w = (i1 - i + 1).min(step);
                tiles.push(Tile {
                    i0: i,
                    j0: j,
                    width: w as u32,
                    height: h as u32,
                });
                i += w;
            }
            j += h;
        }
        tiles
    }
}

/// The power of two nearest to `x` (finite, > 0) on a log scale, clamped
/// to the normal f32 range; from the bits, so the same on every platform.
fn nearest_power_of_two(x: f32) -> f32 {
    let exponent = ((x.to_bits() >> 23) & 0xff) as i32;
    let down = f32::from_bits((exponent.clamp(1, 254) as u32) << 23);
    if x >= down * std::f32::consts::SQRT_2 && exponent < 254 {
        2.0 * down
    } else {
        down
    }
}

/// Whether `x` is a power of two (a normal f32 with no mantissa bits), so
/// that dividing by it equals multiplying by its reciprocal exactly.
pub(super) fn is_power_of_two(x: f32) -> bool {
    x.is_normal() && x > 0.0 && x.to_bits() & 0x007f_ffff == 0 && (1.0 / x).is_normal()
}

/// A rectangle of pixels of the global grid: columns `i0 .. i0 + width`,
/// rows `j0 .. j0 + height`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tile {
    /// First column.
    pub i0: i64,
    /// First row.
    pub j0: i64,
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
}

impl Tile {
    /// Whether pixel `(i, j)` is in the tile.
    #[inline]
    pub fn contains(&self, i: i64, j: i64) -> bool {
        i >= self.i0
            && j >= self.j0
            && i < self.i0 + i64::from(self.width)
            && j < self.j0 + i64::from(self.height)
    }
}

/// Image axes `(u, v)` for direction `w` (unit, `w.z >= 0`): `(u, v, w)`
/// orthonormal and right-handed (Duff et al. 2017, the `sign = +1` branch;
/// the result is exact enough for `w.z` down to 0).
#[inline]
pub fn image_basis(w: Vec3) -> (Vec3, Vec3) {
    // sign = 1 for w.z >= 0 (every sky direction)
    let a = -1.0 / (1.0 + w.z);
    let b = w.x * w.y * a;
    let u = Vec3::new(1.0 + w.x * w.x * a, b, -w.x);
    let v = Vec3::new(b, 1.0 + w.y * w.y * a, -w.y);
    (u, v)
}

/// `(x, y, s)` of point `p` for the axes `(u, v)` of direction `w`:
/// image-plane coordinates and depth towards the sky.
#[inline]
pub fn project(p: Vec3, u: Vec3, v: Vec3, w: Vec3) -> [f32; 3] {
    [p.dot(u), p.dot(v), p.dot(w)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_basis_is_orthonormal_and_right_handed() {
        for w in [
            Vec3::Z,
            Vec3::new(1.0, 0.0, 1e-3).normalize(),
            Vec3::new(-0.3, 0.8, 0.2).normalize(),
            Vec3::new(0.0, -1.0, 0.0),
        ] {
            let (u, v) = image_basis(w);
            assert!((u.length() - 1.0).abs() < 1e-5, "{w}");
            assert!((v.length() - 1.0).abs() < 1e-5);
            assert!(u.dot(v).abs() < 1e-5 && u.dot(w).abs() < 1e-5 && v.dot(w).abs() < 1e-5);
            assert!((u.cross(v) - w).length() < 1e-5);
        }
    }

    #[test]
    fn bias_grows_with_the_slope_and_is_clamped() {
        let p = DepthMapParams::auto(0.5, 1000.0);
        assert_eq!(p.pixel_m, 0.5);
        assert!((p.bias_m(1.0) - 0.25).abs() < 1e-6);
        assert!(p.bias_m(0.5) > p.bias_m(0.9));
        assert!((p.bias_m(1e-4) - 0.5 * (0.5 + 8.0)).abs() < 1e-5);
    }

    #[test]
    fn pixel_is_the_nearest_power_of_two() {
        for (texel, pixel) in [
            (0.56, 0.5),
            (0.25, 0.25),
            (0.7, 0.5),
            (0.71, 1.0),
            (3.0, 4.0),
        ] {
            let p = DepthMapParams::auto(texel, 100.0);
            assert_eq!(p.pixel_m, pixel, "texel {texel}");
            assert!(is_power_of_two(p.pixel_m));
        }
        // never finer than the side limit allows
        let p = DepthMapParams::auto(0.01, 65_536.0 * 1.5);
        assert_eq!(p.pixel_m, 2.0);
        assert!(!is_power_of_two(0.56) && !is_power_of_two(0.0) && !is_power_of_two(f32::INFINITY));
    }

    #[test]
    fn pixel_grows_only_for_huge_extents() {
        assert_eq!(DepthMapParams::auto(0.25, 2000.0).pixel_m, 0.25);
        let p = DepthMapParams::auto(0.01, 65_536.0 * 2.0);
        assert!((p.pixel_m - 2.0).abs() < 1e-6);
        assert_eq!(DepthMapParams::auto(f32::NAN, -1.0).pixel_m, 1.0);
        let p = DepthMapParams::auto(0.5, 100.0);
        for x in [
            -1.25f32,
            -1.0,
            -0.5,
            -0.25,
            0.0,
            0.25,
            0.5,
            0.75,
            1e4 + 0.3,
            -1e4 - 0.3,
        ] {
            assert_eq!(p.pixel_of(x), (x / 0.5).floor() as i64, "{x}");
        }
    }

    #[test]
    fn tiles_cover_the_box_once_and_stay_on_the_grid() {
        let mut p = DepthMapParams::auto(1.0, 100.0);
        p.max_tile_px = 16;
        let tiles = p.tiles([-10.2, 3.0], [30.7, 5.5]);
        let covered: i64 = tiles
            .iter()
            .map(|t| i64::from(t.width) * i64::from(t.height))
            .sum();
        // columns -11-2 ..= 30+2, rows 3-2 ..= 5+2
        assert_eq!(covered, (32 + 13 + 1) * (7 - 1 + 1));
        assert!(tiles.iter().all(|t| t.width <= 16 && t.height <= 16));
        assert!(tiles.iter().any(|t| t.contains(-13, 1)));
        assert!(p.tiles([1.0, 0.0], [0.0, 0.0]).is_empty());
    }
}
