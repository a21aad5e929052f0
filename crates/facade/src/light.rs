//! The baked look: a painted page multiplied, texel by texel, by the light
//! of the surface point the texel shows, so that a viewer that ignores
//! `occlusionTexture` still shows the light (the paper's light maps
//! exported as facade texture atlases).
//!
//! Per region: its triangles are rasterised at the texel centres (each
//! triangle writes at least the texel under its centroid, so slivers are
//! not lost); the region's other texels (gutters, unused parts of a merged
//! crop) take the value of the nearest written texel, found breadth first
//! inside the region, so that bilinear filtering and the promised mip
//! levels read the region's own light. Colours are multiplied in linear
//! light and stored back as 8-bit sRGB. Holds one region's values at a
//! time (4 bytes and 1 byte a texel).

use std::collections::VecDeque;

use skylit_scene::Scene;

use crate::check::{linear_to_srgb8, srgb_table};
use crate::decode::Rgb8;
use crate::{FacadeAtlas, PolygonLook};

pub(crate) fn bake_light(
    atlas: &FacadeAtlas,
    scene: &Scene,
    page: u32,
    pixels: &mut Rgb8,
    light: &dyn Fn(u32, [f64; 3]) -> f32,
) {
    // the polygons of each region on the page
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); atlas.regions.len()];
    for (p, look) in atlas.polygons.iter().enumerate() {
        if let PolygonLook::Atlas(r) = *look {
            if atlas.regions[r as usize].page == page {
                members[r as usize].push(p as u32);
            }
        }
    }
    let size = atlas.pages[page as usize];
    let lut = srgb_table();
    for (r, polygons) in members.iter().enumerate() {
        if polygons.is_empty() {
            continue;
        }
        let region = &atlas.regions[r];
        let [w, h] = region.size();
        let mut values = vec![0.0f32; w as usize * h as usize];
        let mut written = vec![false; values.len()];
        // rasterise the region's triangles in region texels
        for &p in polygons {
            for t in scene.polygons[p as usize].triangles.clone() {
                let st = scene.uvs[t as usize];
                let mut q = [[0.0f64; 2]; 3];
                for k in 0..3 {
                    let Some((_, [u, v])) = atlas.map_uv(p, st[k]) else {
                        continue;
                    };
                    q[k] = [
                        f64::from(u) * f64::from(size.width) - f64::from(region.at[0]),
                        f64::from(v) * f64::from(size.height) - f64::from(region.at[1]),
                    ];
                }
                raster(&q, [w, h], |x, y, bary| {
                    let i = y as usize * w as usize + x as usize;
                    values[i] = light(t, bary);
                    written[i] = true;
                });
            }
        }
        fill_nearest(&mut values, &written, [w, h]);
        // multiply in linear light
        for y in 0..h {
            let row = (region.at[1] + y) as usize * pixels.width as usize;
            for x in 0..w {
                let f = values[(y * w + x) as usize].max(0.0);
                let px = &mut pixels.pixels[row + (region.at[0] + x) as usize];
                *px = px.map(|c| linear_to_srgb8(lut[c as usize] * f));
            }
        }
    }
}

/// Calls `f(x, y, barycentric)` for every texel whose centre lies inside
/// triangle `q` (texel units of a `size` grid), and for the texel under
/// the centroid when no centre does.
fn raster(q: &[[f64; 2]; 3], size: [u32; 2], mut f: impl FnMut(u32, u32, [f64; 3])) {
    let edge = |a: [f64; 2], b: [f64; 2], p: [f64; 2]| {
        (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
    };
    let area = edge(q[0], q[1], q[2]);
    let centroid = [
        (q[0][0] + q[1][0] + q[2][0]) / 3.0,
        (q[0][1] + q[1][1] + q[2][1]) / 3.0,
    ];
    let inside = |v: f64, n: u32| v >= 0.0 && v < f64::from(n);
    if area.abs() < 1e-12 {
        if inside(centroid[0], size[0]) && inside(centroid[1], size[1]) {
            f(
                centroid[0] as u32,
                centroid[1] as u32,
                [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
            );
        }
        return;
    }
    let lo = [0, 1].map(|c| q.iter().map(|p| p[c]).fold(f64::MAX, f64::min));
    let hi = [0, 1].map(|c| q.iter().map(|p| p[c]).fold(f64::MIN, f64::max));
    let x0 = ((lo[0] - 0.5).ceil().max(0.0)) as u32;
    let y0 = ((lo[1] - 0.5).ceil().max(0.0)) as u32;
    let x1 = ((hi[0] - 0.5).floor()).min(f64::from(size[0]) - 1.0);
    let y1 = ((hi[1] - 0.5).floor()).min(f64::from(size[1]) - 1.0);
    let mut any = false;
    if x1 >= 0.0 && y1 >= 0.0 {
        for y in y0..=y1 as u32 {
            for x in x0..=x1 as u32 {
                let p = [f64::from(x) + 0.5, f64::from(y) + 0.5];
                let b = [
                    edge(q[1], q[2], p) / area,
                    edge(q[2], q[0], p) / area,
                    edge(q[0], q[1], p) / area,
                ];
                if b.iter().all(|&v| v >= 0.0) {
                    f(x, y, b);
                    any = true;
                }
            }
        }
    }
    if !any && inside(centroid[0], size[0]) && inside(centroid[1], size[1]) {
        f(
            centroid[0] as u32,
            centroid[1] as u32,
            [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
        );
    }
}

/// Gives every texel not `written` the value of its nearest written texel
/// (breadth first, 4-neighbours; ties to the first reached); all 1.0 when
/// nothing was written.
fn fill_nearest(values: &mut [f32], written: &[bool], [w, h]: [u32; 2]) {
    let mut done = written.to_vec();
    let mut queue: VecDeque<usize> = (0..values.len()).filter(|&i| done[i]).collect();
    if queue.is_empty() {
        values.fill(1.0);
        return;
    }
    let (w, h) = (w as usize, h as usize);
    while let Some(i) = queue.pop_front() {
        let (x, y) = (i % w, i / w);
        let v = values[i];
        let mut visit = |j: usize| {
            if !done[j] {
                done[j] = true;
                values[j] = v;
                queue.push_back(j);
            }
        };
        if x > 0 {
            visit(i - 1);
        }
        if x + 1 < w {
            visit(i + 1);
        }
        if y > 0 {
            visit(i - w);
        }
        if y + 1 < h {
            visit(i + w);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_triangle_writes_its_texel_centres_and_the_rest_is_filled_from_the_nearest() {
        let mut hits = Vec::new();
        raster(&[[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]], [4, 4], |x, y, b| {
            assert!((b.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            hits.push((x, y));
        });
        // centres (x + 0.5) + (y + 0.5) <= 4
        assert_eq!(hits.len(), 10, "{hits:?}");
        // a sliver with no centre still writes the texel under its centroid
        let mut sliver = Vec::new();
        raster(&[[1.1, 1.1], [1.4, 1.2], [1.2, 1.4]], [4, 4], |x, y, _| {
            sliver.push((x, y))
        });
        assert_eq!(sliver, vec![(1, 1)]);
        let mut values = vec![0.0, 0.0, 0.0, 0.5, 0.0, 0.0];
        let written = [false, false, false, true, false, false];
        fill_nearest(&mut values, &written, [3, 2]);
        assert_eq!(values, vec![0.5; 6]);
    }
}
