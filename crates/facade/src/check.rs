//! How closely the atlas pages reproduce the source images: for every
//! triangle in the atlas, the page sampled (bilinear, clamped) at the
//! texel centres of a mip level inside the triangle, against the source
//! image sampled at the same surface points (bilinear, repeating) at the
//! level of the same texel size. Mip levels are box averages of
//! `2^level` blocks in linear light, as a GPU builds them from an sRGB
//! texture; the source's are taken over its repeated plane, so unrolled
//! crops compare with what the repeating original shows. Differences are
//! in 8-bit sRGB steps, averaged over samples and channels.

use std::sync::OnceLock;

use skylit_scene::Scene;

use crate::decode::Rgb8;
use crate::{FacadeAtlas, PolygonLook};

/// sRGB 8-bit value → linear 0..1.
pub fn srgb_table() -> &'static [f32; 256] {
    static TABLE: OnceLock<[f32; 256]> = OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|i| {
            let c = i as f32 / 255.0;
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        })
    })
}

/// Linear 0..1 → sRGB 0..255, not rounded.
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    let c = if v <= 0.003_130_8 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    c * 255.0
}

/// Linear 0..1 → sRGB 8-bit, rounded.
pub fn linear_to_srgb8(v: f32) -> u8 {
    linear_to_srgb(v).round() as u8
}

/// The result of a comparison.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Comparison {
    /// Points compared.
    pub samples: u64,
    /// Mean |Δ| over samples and channels, 8-bit sRGB steps.
    pub mean_abs: f64,
    /// Largest |Δ| of one channel at one point, 8-bit sRGB steps.
    pub max_abs: f64,
}

/// One mip level of a page: box averages of `2^level` blocks, linear.
struct PageLevel {
    width: u32,
    height: u32,
    lin: Vec<[f32; 3]>,
}

impl PageLevel {
    fn new(page: &Rgb8, level: u32) -> PageLevel {
        let b = 1u32 << level;
        let (width, height) = (page.width.div_ceil(b), page.height.div_ceil(b));
        let lut = srgb_table();
        let mut lin = Vec::with_capacity(width as usize * height as usize);
        for by in 0..height {
            for bx in 0..width {
                let mut sum = [0.0f32; 3];
                let mut n = 0.0;
                for y in by * b..((by + 1) * b).min(page.height) {
                    for x in bx * b..((bx + 1) * b).min(page.width) {
                        let p = page.pixels[(y * page.width + x) as usize];
                        for k in 0..3 {
                            sum[k] += lut[p[k] as usize];
                        }
                        n += 1.0;
                    }
                }
                lin.push(sum.map(|s| s / n));
            }
        }
        PageLevel { width, height, lin }
    }

    fn texel(&self, x: i64, y: i64) -> [f32; 3] {
        let x = x.clamp(0, i64::from(self.width) - 1) as usize;
        let y = y.clamp(0, i64::from(self.height) - 1) as usize;
        self.lin[y * self.width as usize + x]
    }
}

/// The source's level-`level` texel `(x, y)` of its repeated plane.
fn source_texel(image: &Rgb8, level: u32, x: i64, y: i64) -> [f32; 3] {
    let b = 1i64 << level;
    let lut = srgb_table();
    let mut sum = [0.0f32; 3];
    for dy in 0..b {
        for dx in 0..b {
            let p = image.at_wrapped(x * b + dx, y * b + dy);
            for k in 0..3 {
                sum[k] += lut[p[k] as usize];
            }
        }
    }
    sum.map(|s| s / (b * b) as f32)
}

/// Bilinear filtering at `(x, y)` in texel units, centres at `i + 0.5`.
fn bilinear(x: f64, y: f64, texel: impl Fn(i64, i64) -> [f32; 3]) -> [f32; 3] {
    let (fx, fy) = (x - 0.5, y - 0.5);
    let (x0, y0) = (fx.floor(), fy.floor());
    let (ax, ay) = ((fx - x0) as f32, (fy - y0) as f32);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let (a, b, c, d) = (
        texel(x0, y0),
        texel(x0 + 1, y0),
        texel(x0, y0 + 1),
        texel(x0 + 1, y0 + 1),
    );
    std::array::from_fn(|k| {
        let top = a[k] + (b[k] - a[k]) * ax;
        let bottom = c[k] + (d[k] - c[k]) * ax;
        top + (bottom - top) * ay
    })
}

/// Compares page `page` (its pixels in `pixels`) with the source images at
/// mip level `level`; decodes each source image of the page once.
pub fn compare_page(
    atlas: &FacadeAtlas,
    scene: &Scene,
    page: u32,
    pixels: &Rgb8,
    level: u32,
) -> Comparison {
    compare(atlas, scene, page, pixels, level, None)
}

/// Compares a page of the baked look ([`FacadeAtlas::bake_light`] with
/// `light`) with the source images times `light(triangle, barycentric)`
/// at the same surface points, at mip level `level` (the source's level
/// times the light at the point: exact at level 0, close where the light
/// varies little across a texel of the level).
pub fn compare_baked_page(
    atlas: &FacadeAtlas,
    scene: &Scene,
    page: u32,
    pixels: &Rgb8,
    level: u32,
    light: &dyn Fn(u32, [f64; 3]) -> f32,
) -> Comparison {
    compare(atlas, scene, page, pixels, level, Some(light))
}

fn compare(
    atlas: &FacadeAtlas,
    scene: &Scene,
    page: u32,
    pixels: &Rgb8,
    level: u32,
    light: Option<&dyn Fn(u32, [f64; 3]) -> f32>,
) -> Comparison {
    let page_level = PageLevel::new(pixels, level);
    let size = atlas.pages[page as usize];
    let scale = f64::from(1u32 << level);
    // the page's polygons, by image
    let mut polygons: Vec<(u32, u32)> = (0..scene.polygons.len() as u32)
        .filter_map(|p| match atlas.look(p) {
            PolygonLook::Atlas(r) if atlas.regions[r as usize].page == page => {
                Some((atlas.regions[r as usize].texture, p))
            }
            _ => None,
        })
        .collect();
    polygons.sort_unstable();
    let (mut sum, mut max, mut samples) = (0.0f64, 0.0f64, 0u64);
    let mut current: Option<(u32, Rgb8)> = None;
    for (texture, p) in polygons {
        if current.as_ref().is_none_or(|(t, _)| *t != texture) {
            match crate::layout::load(scene, texture) {
                Ok(image) => current = Some((texture, image)),
                Err(_) => continue,
            }
        }
        let Some((_, image)) = &current else { continue };
        let PolygonLook::Atlas(r) = atlas.look(p) else {
            continue;
        };
        let src_level = level + atlas.regions[r as usize].shrink;
        let src_scale = f64::from(1u32 << src_level);
        for t in scene.polygons[p as usize].triangles.clone() {
            let st = scene.uvs[t as usize];
            // corners in page level-0 texels and in source pixels
            let mut page_px = [[0.0f64; 2]; 3];
            let mut src_px = [[0.0f64; 2]; 3];
            for k in 0..3 {
                let Some((_, [u, v])) = atlas.map_uv(p, st[k]) else {
                    continue;
                };
                page_px[k] = [
                    f64::from(u) * f64::from(size.width),
                    f64::from(v) * f64::from(size.height),
                ];
                src_px[k] = [
                    f64::from(st[k][0]) * f64::from(image.width),
                    (1.0 - f64::from(st[k][1])) * f64::from(image.height),
                ];
            }
            for q in sample_points(&page_px, scale) {
                let Some(w) = barycentric(&page_px, q) else {
                    continue;
                };
                let s: [f64; 2] = std::array::from_fn(|c| {
                    w[0] * src_px[0][c] + w[1] * src_px[1][c] + w[2] * src_px[2][c]
                });
                let a = bilinear(q[0] / scale, q[1] / scale, |x, y| page_level.texel(x, y));
                let mut b = bilinear(s[0] / src_scale, s[1] / src_scale, |x, y| {
                    source_texel(image, src_level, x, y)
                });
                if let Some(light) = light {
                    let f = light(t, w).max(0.0);
                    b = b.map(|c| c * f);
                }
                for k in 0..3 {
                    let d = f64::from((linear_to_srgb(a[k]) - linear_to_srgb(b[k])).abs());
                    sum += d;
                    max = max.max(d);
                }
                samples += 1;
            }
        }
    }
    Comparison {
        samples,
        mean_abs: if samples == 0 {
            0.0
        } else {
            sum / (samples * 3) as f64
        },
        max_abs: max,
    }
}

/// The level's texel centres inside a triangle (page level-0 coordinates)
/// and its centroid.
fn sample_points(p: &[[f64; 2]; 3], scale: f64) -> Vec<[f64; 2]> {
    let mut out = vec![[
        (p[0][0] + p[1][0] + p[2][0]) / 3.0,
        (p[0][1] + p[1][1] + p[2][1]) / 3.0,
    ]];
    let lo = [0, 1].map(|c| p.iter().map(|q| q[c]).fold(f64::MAX, f64::min) / scale);
    let hi = [0, 1].map(|c| p.iter().map(|q| q[c]).fold(f64::MIN, f64::max) / scale);
    let edge = |a: [f64; 2], b: [f64; 2], q: [f64; 2]| {
        (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])
    };
    let area = edge(p[0], p[1], p[2]);
    if area.abs() < 1e-12 {
        return out;
    }
    for y in (lo[1] - 0.5).ceil() as i64..=((hi[1] - 0.5).floor() as i64) {
        for x in (lo[0] - 0.5).ceil() as i64..=((hi[0] - 0.5).floor() as i64) {
            let q = [(x as f64 + 0.5) * scale, (y as f64 + 0.5) * scale];
            let e = [
                edge(p[0], p[1], q) * area.signum(),
                edge(p[1], p[2], q) * area.signum(),
                edge(p[2], p[0], q) * area.signum(),
            ];
            if e.iter().all(|&v| v >= 0.0) {
                out.push(q);
            }
        }
    }
    out
}

/// Barycentric weights of `q` in triangle `p`; `None` when degenerate.
fn barycentric(p: &[[f64; 2]; 3], q: [f64; 2]) -> Option<[f64; 3]> {
    let d = (p[1][1] - p[2][1]) * (p[0][0] - p[2][0]) + (p[2][0] - p[1][0]) * (p[0][1] - p[2][1]);
    if d.abs() < 1e-12 {
        return None;
    }
    let a = ((p[1][1] - p[2][1]) * (q[0] - p[2][0]) + (p[2][0] - p[1][0]) * (q[1] - p[2][1])) / d;
    let b = ((p[2][1] - p[0][1]) * (q[0] - p[2][0]) + (p[0][0] - p[2][0]) * (q[1] - p[2][1])) / d;
    Some([a, b, 1.0 - a - b])
}

/// Panics unless every region lies on its page, aligned to the mip block,
/// and no two regions share a texel: the layout's invariant.
pub fn assert_well_formed(atlas: &FacadeAtlas) {
    let block = 1u32 << atlas.options.mip_levels;
    let mut grids: Vec<Vec<u32>> = atlas
        .pages
        .iter()
        .map(|p| {
            assert!(p.width % block == 0 && p.height % block == 0, "page {p:?}");
            vec![u32::MAX; (p.width / block * (p.height / block)) as usize]
        })
        .collect();
    for (ri, r) in atlas.regions.iter().enumerate() {
        let page = atlas.pages[r.page as usize];
        let [w, h] = r.size();
        let b = i64::from(block) << r.shrink;
        assert!(
            r.src.iter().all(|v| v.rem_euclid(b) == 0),
            "region {ri}: source {:?} not aligned to {b}",
            r.src
        );
        assert!(r.at[0] % block == 0 && r.at[1] % block == 0, "region {ri}");
        assert!(
            r.at[0] + w <= page.width && r.at[1] + h <= page.height,
            "region {ri} leaves page {}",
            r.page
        );
        let gw = page.width / block;
        for y in r.at[1] / block..(r.at[1] + h) / block {
            for x in r.at[0] / block..(r.at[0] + w) / block {
                let cell = &mut grids[r.page as usize][(y * gw + x) as usize];
                assert_eq!(*cell, u32::MAX, "regions {} and {ri} overlap", *cell);
                *cell = ri as u32;
            }
        }
    }
    for (p, look) in atlas.polygons.iter().enumerate() {
        if let PolygonLook::Atlas(r) = look {
            assert!((*r as usize) < atlas.regions.len(), "polygon {p}");
        }
    }
}
