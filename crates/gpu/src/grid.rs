//! The depth image of one direction: its plane, resolution, depth range and
//! bias, cut into tiles the device can hold, as the uniforms both shaders
//! read (`shaders/view.wgsl`).
//!
//! The rule itself (axes, texel size, extent, bias) is the CPU depth-map
//! backend's; it is kept behind [`image_for`] and [`Bias`] so that the two
//! backends render the same images and differ only by rasterisation ties
//! and float rounding.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

/// One direction's depth image before tiling, in the recentred frame the
/// GPU sees (scene bounds centre at the origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Image {
    /// Column axis (unit, orthogonal to `d`).
    pub(crate) u: Vec3,
    /// Row axis (unit, orthogonal to `d` and `u`).
    pub(crate) v: Vec3,
    /// The direction towards the sky.
    pub(crate) d: Vec3,
    /// `u` and `v` of the image's first column and row edge (m).
    pub(crate) u0: f32,
    /// See `u0`.
    pub(crate) v0: f32,
    /// Texel edge (m).
    pub(crate) texel_m: f32,
    /// Image size in texels.
    pub(crate) width: u32,
    /// See `width`.
    pub(crate) height: u32,
    /// Depth range along `d` that holds every triangle and point (m).
    pub(crate) s_min: f32,
    /// See `s_min`.
    pub(crate) s_max: f32,
}

/// The self-shadowing bias of a point: `constant_m + per_slope_m * min(tan θ,
/// max_slope)`, θ the angle between the point's normal and the direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Bias {
    /// Metres, whatever the slope.
    pub(crate) constant_m: f32,
    /// Metres per unit of tan θ.
    pub(crate) per_slope_m: f32,
    /// tan θ is clamped here (grazing directions).
    pub(crate) max_slope: f32,
}

/// Axes that are orthonormal with `d`, the same for every call.
fn axes(d: Vec3) -> (Vec3, Vec3) {
    let helper = if d.z.abs() < 0.9 { Vec3::Z } else { Vec3::X };
    let u = helper.cross(d).normalize();
    let v = d.cross(u);
    (u, v)
}

/// The depth image of direction `d` over the box `lo..hi` (recentred
/// frame) at `texel_m`: the box's projection onto the plane orthogonal to
/// `d`, one texel of margin on each side.
pub(crate) fn image_for(d: Vec3, lo: Vec3, hi: Vec3, texel_m: f32) -> Image {
    let (u, v) = axes(d);
    let mut umin = f32::INFINITY;
    let mut umax = f32::NEG_INFINITY;
    let mut vmin = f32::INFINITY;
    let mut vmax = f32::NEG_INFINITY;
    let mut smin = f32::INFINITY;
    let mut smax = f32::NEG_INFINITY;
    for corner in 0..8 {
        let p = Vec3::new(
            if corner & 1 == 0 { lo.x } else { hi.x },
            if corner & 2 == 0 { lo.y } else { hi.y },
            if corner & 4 == 0 { lo.z } else { hi.z },
        );
        let (pu, pv, ps) = (p.dot(u), p.dot(v), p.dot(d));
        umin = umin.min(pu);
        umax = umax.max(pu);
        vmin = vmin.min(pv);
        vmax = vmax.max(pv);
        smin = smin.min(ps);
        smax = smax.max(ps);
    }
    let u0 = umin - texel_m;
    let v0 = vmin - texel_m;
    let width = (((umax + texel_m - u0) / texel_m).ceil() as u32).max(1);
    let height = (((vmax + texel_m - v0) / texel_m).ceil() as u32).max(1);
    // depth margin: triangles exactly on the box never touch the clip planes
    let margin = 1e-3 * (smax - smin).max(1.0);
    Image {
        u,
        v,
        d,
        u0,
        v0,
        texel_m,
        width,
        height,
        s_min: smin - margin,
        s_max: smax + margin,
    }
}

/// The bias rule for images of `texel_m`: half a texel diagonal of surface
/// slope, plus a small constant for depth rounding.
pub(crate) fn bias_for(texel_m: f32) -> Bias {
    Bias {
        constant_m: 0.05 * texel_m,
        per_slope_m: std::f32::consts::FRAC_1_SQRT_2 * texel_m,
        max_slope: 10.0,
    }
}

/// What `shaders/view.wgsl` calls `View`: one tile of one direction's
/// image. 112 bytes, a multiple of 16 as uniform arrays need.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct ViewUniform {
    u: [f32; 4],
    v: [f32; 4],
    d: [f32; 4],
    depth: [f32; 4],
    bias: [f32; 4],
    tile: [u32; 4],
    index: [u32; 4],
}

/// One tile: a rectangle of an image's texels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Tile {
    /// First column and row.
    pub(crate) x0: u32,
    /// See `x0`.
    pub(crate) y0: u32,
    /// Size in texels (at most the tile edge asked for).
    pub(crate) width: u32,
    /// See `width`.
    pub(crate) height: u32,
}

/// Cuts `image` into tiles of at most `edge` × `edge` texels, row by row.
pub(crate) fn tiles(image: &Image, edge: u32) -> Vec<Tile> {
    let mut out = Vec::new();
    for y0 in (0..image.height).step_by(edge as usize) {
        for x0 in (0..image.width).step_by(edge as usize) {
            out.push(Tile {
                x0,
                y0,
                width: edge.min(image.width - x0),
                height: edge.min(image.height - y0),
            });
        }
    }
    out
}

impl ViewUniform {
    /// The uniform of `tile` of `image`, direction `index` with `weight`.
    pub(crate) fn new(
        image: &Image,
        tile: Tile,
        index: usize,
        weight: f32,
        bias: Bias,
        t_max: f32,
    ) -> ViewUniform {
        ViewUniform {
            u: [image.u.x, image.u.y, image.u.z, image.u0],
            v: [image.v.x, image.v.y, image.v.z, image.v0],
            d: [image.d.x, image.d.y, image.d.z, image.s_max],
            depth: [1.0 / image.texel_m, image.s_max - image.s_min, weight, 0.0],
            // shaders do not see infinities: f32::MAX stands for "no limit"
            bias: [
                bias.constant_m,
                bias.per_slope_m,
                bias.max_slope,
                t_max.min(f32::MAX),
            ],
            tile: [tile.x0, tile.y0, tile.width, tile.height],
            index: [index as u32, 0, 0, 0],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn view_uniform_is_112_bytes() {
        assert_eq!(std::mem::size_of::<ViewUniform>(), 112);
    }

    #[test]
    fn image_axes_are_orthonormal_for_zenith_and_grazing_directions() {
        for d in [
            Vec3::Z,
            Vec3::new(1.0, 0.0, 0.01).normalize(),
            Vec3::new(0.3, -0.4, 0.8).normalize(),
        ] {
            let image = image_for(d, Vec3::splat(-5.0), Vec3::splat(5.0), 0.5);
            assert!(image.u.dot(image.v).abs() < 1e-6);
            assert!(image.u.dot(d).abs() < 1e-6);
            assert!(image.v.dot(d).abs() < 1e-6);
            assert!((image.u.length() - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn image_covers_the_box_with_a_texel_of_margin() {
        let image = image_for(Vec3::Z, Vec3::new(-5.0, -2.0, 0.0), Vec3::new(5.0, 2.0, 3.0), 0.5);
        // 10 m × 4 m at 0.5 m plus one texel each side
        assert_eq!((image.width.max(image.height), image.width.min(image.height)), (22, 10));
        assert!(image.s_min < 0.0 && image.s_max > 3.0);
    }

    #[test]
    fn tiles_cover_the_image_once() {
        let image = image_for(Vec3::Z, Vec3::splat(-50.0), Vec3::splat(50.0), 0.5);
        let tiles = tiles(&image, 64);
        let area: u64 = tiles.iter().map(|t| t.width as u64 * t.height as u64).sum();
        assert_eq!(area, image.width as u64 * image.height as u64);
        assert!(tiles.iter().all(|t| t.width <= 64 && t.height <= 64));
    }
}
