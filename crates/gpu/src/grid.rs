//! One direction's depth image as the shaders see it: the CPU depth-map
//! backend's rule ([`DepthMapParams`]: axes, pixel grid anchored at the
//! local origin, tiles, bias) turned into the uniforms of
//! `shaders/view.wgsl`, plus the depth range that maps `s` into the
//! depth buffer's `[0, 1]`.
//!
//! What differs from the CPU rasteriser, and why it does not matter: the
//! GPU samples pixel centres too, but with the top-left rule for centres
//! exactly on an edge and with vertices snapped to the rasteriser's
//! sub-pixel grid; depth is stored as `(s_max - s) / range` in a 32-bit
//! float buffer (error about `range × 2⁻²⁴`, far below the bias). The image
//! covers the projection of the points' bounding box rather than the
//! front-facing points' own box: tiling never changes a pixel's depth, so
//! only cost differs.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use skylit_visibility::depthmap::{image_basis, DepthMapParams, Tile};

/// The projection of box `lo..=hi` onto the image axes `(u, v)` and the
/// direction `w`: `([x, y] min, [x, y] max, [s min, s max])`.
pub(crate) fn project_box(
    lo: Vec3,
    hi: Vec3,
    u: Vec3,
    v: Vec3,
    w: Vec3,
) -> ([f32; 2], [f32; 2], [f32; 2]) {
    let (mut min, mut max) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for corner in 0..8 {
        let p = Vec3::new(
            if corner & 1 == 0 { lo.x } else { hi.x },
            if corner & 2 == 0 { lo.y } else { hi.y },
            if corner & 4 == 0 { lo.z } else { hi.z },
        );
        for (k, axis) in [u, v, w].into_iter().enumerate() {
            let x = p.dot(axis);
            min[k] = min[k].min(x);
            max[k] = max[k].max(x);
        }
    }
    ([min[0], min[1]], [max[0], max[1]], [min[2], max[2]])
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
    tile: [i32; 4],
    index: [u32; 4],
}

/// The views (tiles in order) of direction `index`.
///
/// `points` is the box of the sample points, `all` the box of points and
/// triangles (the depth range); `max_tile_px` the tile side the device
/// allows. Tiles come from [`DepthMapParams::tiles`] so they sit on the
/// CPU backend's pixel grid.
pub(crate) fn views_of(
    params: &DepthMapParams,
    max_tile_px: u32,
    index: usize,
    w: Vec3,
    weight: f32,
    points: (Vec3, Vec3),
    all: (Vec3, Vec3),
) -> Vec<(ViewUniform, Tile)> {
    let (u, v) = image_basis(w);
    let (lo, hi, _) = project_box(points.0, points.1, u, v, w);
    let (_, _, [s_lo, s_hi]) = project_box(all.0, all.1, u, v, w);
    // depth margin: no triangle touches the clip planes, and z = 1 (the
    // clear value) is never a triangle's depth
    let margin = 1e-3 * (s_hi - s_lo).max(1.0);
    let (s_min, s_max) = (s_lo - margin, s_hi + margin);
    let mut p = *params;
    p.max_tile_px = p.max_tile_px.min(max_tile_px);
    p.tiles(lo, hi)
        .into_iter()
        .enumerate()
        .map(|(k, tile)| {
            let uniform = ViewUniform {
                u: [u.x, u.y, u.z, p.pixel_m],
                v: [v.x, v.y, v.z, 0.0],
                d: [w.x, w.y, w.z, s_max],
                depth: [s_max - s_min, weight, 0.0, 0.0],
                bias: [p.bias_px, p.slope_px, p.max_slope, 0.0],
                tile: [
                    tile.i0 as i32,
                    tile.j0 as i32,
                    tile.width as i32,
                    tile.height as i32,
                ],
                // y = 1 on the direction's first tile: it counts the pairs
                index: [index as u32, u32::from(k == 0), 0, 0],
            };
            (uniform, tile)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn view_uniform_is_112_bytes() {
        assert_eq!(std::mem::size_of::<ViewUniform>(), 112);
    }

    #[test]
    fn views_cover_the_points_and_only_the_first_counts_pairs() {
        let mut params = DepthMapParams::auto(0.5, 100.0);
        params.max_tile_px = 16;
        let points = (Vec3::new(-10.0, -5.0, 0.0), Vec3::new(10.0, 5.0, 3.0));
        let w = Vec3::new(0.3, -0.2, 0.9).normalize();
        let views = views_of(&params, 4096, 3, w, 1.0, points, points);
        assert!(views.len() > 1);
        assert!(views.iter().all(|(_, t)| t.width <= 16 && t.height <= 16));
        let firsts: Vec<u32> = views.iter().map(|(u, _)| u.index[1]).collect();
        assert_eq!(firsts.iter().sum::<u32>(), 1);
        assert_eq!(firsts[0], 1);
        // every corner of the box lands in exactly one tile
        let (u, v) = image_basis(w);
        for corner in [points.0, points.1, Vec3::new(-10.0, 5.0, 3.0)] {
            let (i, j) = (
                params.pixel_of(corner.dot(u)),
                params.pixel_of(corner.dot(v)),
            );
            assert_eq!(views.iter().filter(|(_, t)| t.contains(i, j)).count(), 1);
        }
    }
}
