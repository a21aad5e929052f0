//! Which rasteriser draws the depth images, and the compute rasteriser's
//! preparation: triangles split so that no invocation loops over many
//! pixels (`shaders/raster.wgsl` gives each (triangle, view) one
//! invocation).

use glam::Vec3;

/// Who draws the depth images.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Raster {
    /// The GPU's fixed-function rasteriser (render passes into a depth
    /// texture array): top-left rule and sub-pixel snapping at ties.
    #[default]
    FixedFunction,
    /// A compute shader with the CPU backend's coverage rule exactly
    /// (centre inside or on an edge) and `atomicMax` into a storage buffer:
    /// for GPUs with weak fixed-function raster (data-centre parts).
    Compute,
}

/// Longest triangle edge the compute rasteriser gets, in depth pixels: a
/// projected triangle then spans at most 32 × 32 pixels.
pub(crate) const MAX_EDGE_PX: f32 = 32.0;

/// Halvings of one triangle at most (4⁸ = 65,536 pieces): an image is at
/// most 65,536 pixels a side, so this reaches 256-pixel edges even for a
/// triangle across the whole image.
const MAX_LEVELS: u32 = 8;

/// The finite triangles of `triangles`, each cut into four at its edge
/// midpoints until no edge is longer than `max_edge_m`, as nine floats
/// each. A projection never lengthens an edge, so the bound holds in every
/// image. Midpoints are computed from the two ends alone, so two triangles
/// that share an edge cut it at the same points.
pub(crate) fn split_triangles(triangles: &[[Vec3; 3]], max_edge_m: f32) -> Vec<[f32; 9]> {
    let mut out = Vec::with_capacity(triangles.len());
    let mut stack = Vec::new();
    for t in triangles.iter().filter(|t| t.iter().all(|c| c.is_finite())) {
        stack.push((*t, 0));
        while let Some(([a, b, c], level)) = stack.pop() {
            let longest = (b - a).length().max((c - b).length()).max((a - c).length());
            if longest <= max_edge_m || level >= MAX_LEVELS {
                out.push([a.x, a.y, a.z, b.x, b.y, b.z, c.x, c.y, c.z]);
                continue;
            }
            let (ab, bc, ca) = ((a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5);
            for piece in [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]] {
                stack.push((piece, level + 1));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_keeps_the_area_and_bounds_the_edges() {
        let t = [[
            Vec3::ZERO,
            Vec3::new(10.0, 0.0, 0.0),
            Vec3::new(0.0, 7.0, 3.0),
        ]];
        let area = |p: &[f32; 9]| {
            let (a, b, c) = (
                Vec3::new(p[0], p[1], p[2]),
                Vec3::new(p[3], p[4], p[5]),
                Vec3::new(p[6], p[7], p[8]),
            );
            0.5 * (b - a).cross(c - a).length()
        };
        let pieces = split_triangles(&t, 1.0);
        let whole = area(&split_triangles(&t, 100.0)[0]);
        let sum: f32 = pieces.iter().map(area).sum();
        assert!((sum - whole).abs() < 1e-3 * whole);
        for p in &pieces {
            let (a, b) = (Vec3::new(p[0], p[1], p[2]), Vec3::new(p[3], p[4], p[5]));
            assert!((b - a).length() <= 1.0);
        }
    }

    #[test]
    fn split_drops_non_finite_triangles() {
        let t = [[Vec3::ZERO, Vec3::X, Vec3::new(f32::NAN, 0.0, 0.0)]];
        assert!(split_triangles(&t, 1.0).is_empty());
    }
}
