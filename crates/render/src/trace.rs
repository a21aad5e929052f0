//! The ray loop: per pixel, jittered primary rays to the nearest hit, the
//! light map read at the hit, a shadow ray towards the sun, the samples
//! averaged in linear RGB. Rows run in parallel; each pixel's jitter comes
//! from a hash of its position, so the image never depends on scheduling.

use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;
use skylit_geom::hash::{splitmix64, unit_f32};
use skylit_scene::Scene;
use skylit_visibility::{offset_ray_origin, Bvh, TraceStats};

use crate::camera::Camera;
use crate::font;
use crate::looks::{Light, Looks};
use crate::shade::{shade, Look, RenderSettings};
use crate::RenderError;

/// Everything a render looks at.
///
/// Invariant (checked by [`render`]): `bvh` was built from the scene's
/// triangles in order, and `looks` holds one [`crate::TriangleLook`] per
/// scene triangle whose indices point into its own lists.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// BVH of all scene triangles, in scene order.
    pub bvh: &'a Bvh,
    /// Base colour, texture and light of every triangle.
    pub looks: &'a Looks,
}

/// A rendered image: linear RGB, row-major, first row on top.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height` linear RGB pixels.
    pub rgb: Vec<[f32; 3]>,
}

impl Image {
    /// The pixel at `(x, y)`.
    pub fn pixel(&self, x: u32, y: u32) -> [f32; 3] {
        self.rgb[(y * self.width + x) as usize]
    }
}

/// What a render did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RenderStats {
    /// Primary rays (pixels × samples).
    pub primary_rays: u64,
    /// Shadow rays towards the sun.
    pub shadow_rays: u64,
    /// Primary rays that hit the scene.
    pub hits: u64,
    /// Traversal work of the primary rays.
    pub trace: TraceStats,
    /// Wall time, seconds.
    pub seconds: f64,
}

impl RenderStats {
    fn merge(mut self, o: RenderStats) -> RenderStats {
        self.primary_rays += o.primary_rays;
        self.shadow_rays += o.shadow_rays;
        self.hits += o.hits;
        self.trace.merge(o.trace);
        self
    }
}

/// Renders the view with `settings.look`.
pub fn render(
    view: &View<'_>,
    camera: &Camera,
    settings: &RenderSettings,
) -> Result<(Image, RenderStats), RenderError> {
    render_columns(view, camera, settings, |_| settings.look)
}

/// One image, the left half without AO ([`Look::NoAo`]) and the right half
/// with it ([`Look::Ao`]), split by a thin dark line and labelled "no AO"
/// and "AO".
pub fn render_compare(
    view: &View<'_>,
    camera: &Camera,
    settings: &RenderSettings,
) -> Result<(Image, RenderStats), RenderError> {
    let split = camera.width() / 2;
    let (mut image, stats) = render_columns(view, camera, settings, |x| {
        if x < split {
            Look::NoAo
        } else {
            Look::Ao
        }
    })?;

    // the split line
    let line = if image.width >= 200 { 2 } else { 1 };
    for y in 0..image.height {
        for x in split.saturating_sub(line / 2)..(split + line - line / 2).min(image.width) {
            image.rgb[(y * image.width + x) as usize] = [0.02; 3];
        }
    }

    // the labels
    let scale = (image.height / 120).max(1);
    let margin = 4 * scale;
    draw_label(&mut image, "no AO", margin, margin, scale);
    draw_label(&mut image, "AO", split + margin, margin, scale);
    Ok((image, stats))
}

/// Renders with a look chosen per pixel column.
fn render_columns(
    view: &View<'_>,
    camera: &Camera,
    settings: &RenderSettings,
    look_of_column: impl Fn(u32) -> Look + Sync,
) -> Result<(Image, RenderStats), RenderError> {
    let start = Instant::now();
    let triangles = view.scene.triangles.len();
    if view.looks.triangles.len() != triangles || view.bvh.triangle_count() != triangles {
        return Err(RenderError::LooksMismatch {
            looks: view.looks.triangles.len(),
            bvh: view.bvh.triangle_count(),
            triangles,
        });
    }
    if let Some(triangle) = view.looks.first_bad_index() {
        return Err(RenderError::BadLook { triangle });
    }
    let (width, height) = (camera.width(), camera.height());
    let mut rgb = vec![[0.0f32; 3]; width as usize * height as usize];
    let spp = settings.samples_per_pixel.max(1);
    let strata = (spp as f32).sqrt().ceil() as u32;

    // one row per task
    let stats = rgb
        .par_chunks_mut(width as usize)
        .enumerate()
        .map(|(y, row)| {
            let y = y as u32;
            let mut stats = RenderStats::default();
            for (x, out) in row.iter_mut().enumerate() {
                let x = x as u32;
                let look = look_of_column(x);
                let mut sum = [0.0f32; 3];
                for s in 0..spp {
                    let (jx, jy) = jitter(x, y, s);
                    let px = x as f32 + ((s % strata) as f32 + jx) / strata as f32;
                    let py = y as f32 + ((s / strata) as f32 + jy) / strata as f32;
                    let c = sample(view, camera, settings, look, px, py, strata, &mut stats);
                    for k in 0..3 {
                        sum[k] += c[k];
                    }
                }
                *out = sum.map(|v| v / spp as f32);
            }
            stats
        })
        .reduce(RenderStats::default, RenderStats::merge);
    Ok((
        Image { width, height, rgb },
        RenderStats {
            seconds: start.elapsed().as_secs_f64(),
            ..stats
        },
    ))
}

/// The colour seen along the ray through image point `(px, py)`; one
/// sample covers `1 / strata` of a pixel's side (for the texture's level
/// of detail).
#[allow(clippy::too_many_arguments)]
fn sample(
    view: &View<'_>,
    camera: &Camera,
    settings: &RenderSettings,
    look: Look,
    px: f32,
    py: f32,
    strata: u32,
    stats: &mut RenderStats,
) -> [f32; 3] {
    let (origin, dir) = camera.ray(px, py);
    stats.primary_rays += 1;
    let Some(hit) = view
        .bvh
        .intersect_counted(origin, dir, f32::MAX, &mut stats.trace)
    else {
        return settings.background;
    };
    stats.hits += 1;
    let ti = hit.triangle as usize;
    let tri = &view.scene.triangles[ti];
    let surface = &view.looks.triangles[ti];

    // the hit point from barycentrics (more exact than origin + t·dir far away)
    let [a, b, c] = tri.p;
    let (u, v) = (hit.u, hit.v);
    let w = 1.0 - u - v;
    let p = a + (b - a) * u + (c - a) * v;
    let lerp2 = |q: &[[f32; 2]; 3]| {
        [
            q[0][0] * w + q[1][0] * u + q[2][0] * v,
            q[0][1] * w + q[1][1] * u + q[2][1] * v,
        ]
    };

    // the geometric normal, turned towards the viewer (both faces render)
    let cross = (b - a).cross(c - a);
    let mut n = cross.normalize_or_zero();
    if n == Vec3::ZERO {
        n = view.scene.polygons[tri.polygon as usize].normal;
    }
    if n.dot(dir) > 0.0 {
        n = -n;
    }

    // the light map as a GPU samples it: interpolated UV, bilinear filter
    let ao = match surface.light {
        Light::Map { page, uv } => view.looks.light_maps[page as usize].sample(lerp2(&uv)),
        Light::Vertex(corners) => corners[0] * w + corners[1] * u + corners[2] * v,
        Light::Open => 1.0,
    };

    // base colour: the factor times the texture, filtered for the footprint
    let base = match surface.texture {
        Some((t, uv)) if look != Look::AoOnly => {
            let texture = &view.looks.textures[t as usize];
            let lod = texture_lod(texture, &uv, cross.length(), n.dot(dir).abs(), || {
                camera.pixel_size_m(hit.t) / strata as f32
            });
            let texel = texture.sample(lerp2(&uv), lod);
            std::array::from_fn(|k| surface.base[k] * texel[k])
        }
        _ => surface.base,
    };

    // the sun, with a shadow ray
    let sun = settings.sun.dir();
    let sun_cos = n.dot(sun).max(0.0);
    let sun_visible = if sun_cos > 0.0 && look != Look::AoOnly {
        stats.shadow_rays += 1;
        !view.bvh.occluded(offset_ray_origin(p, n), sun, f32::MAX)
    } else {
        false
    };
    shade(settings, look, base, ao, sun_cos, sun_visible)
}

/// The texture's level of detail at a hit: log2 of the full-image texels
/// that one sample's footprint covers. The texel density is the
/// triangle's texture area over its area in metres (the mapping is
/// affine); the footprint is the sample's size at the hit, stretched by
/// `1 / sqrt(cos)` of the viewing angle — the side of a square of the same
/// area, between the blur of the GPU's `1 / cos` and the aliasing of none.
fn texture_lod(
    texture: &crate::image::Texture,
    uv: &[[f32; 2]; 3],
    twice_area_m2: f32,
    cos_view: f32,
    sample_size_m: impl FnOnce() -> f32,
) -> f32 {
    let (du1, dv1) = (uv[1][0] - uv[0][0], uv[1][1] - uv[0][1]);
    let (du2, dv2) = (uv[2][0] - uv[0][0], uv[2][1] - uv[0][1]);
    let twice_area_uv =
        (du1 * dv2 - du2 * dv1).abs() * texture.width() as f32 * texture.height() as f32;
    if twice_area_m2 <= 0.0 || twice_area_uv <= 0.0 {
        return 0.0;
    }
    let texels_per_m = (twice_area_uv / twice_area_m2).sqrt();
    let footprint_m = sample_size_m() / cos_view.max(0.02).sqrt();
    (footprint_m * texels_per_m).log2()
}

/// A deterministic jitter in [0, 1)² for sample `s` of pixel `(x, y)`
/// (SplitMix64 of the three).
fn jitter(x: u32, y: u32, s: u32) -> (f32, f32) {
    let z = splitmix64((u64::from(x) << 40) ^ (u64::from(y) << 16) ^ u64::from(s));
    (unit_f32(z), unit_f32(z << 24))
}

/// White text on a dark box with its top-left corner at `(x0, y0)`.
fn draw_label(image: &mut Image, text: &str, x0: u32, y0: u32, scale: u32) {
    let cols = text.chars().count() as u32 * font::CELL_W;
    let pad = scale;
    let (w, h) = ((cols + 1) * scale + 2 * pad, font::CELL_H * scale + 2 * pad);
    for y in y0..(y0 + h).min(image.height) {
        for x in x0..(x0 + w).min(image.width) {
            let (fx, fy) = (x - x0, y - y0);
            let ink = fx >= pad
                && fy >= pad
                && font::is_set(text, (fx - pad) / scale, (fy - pad) / scale);
            image.rgb[(y * image.width + x) as usize] = if ink { [1.0; 3] } else { [0.01; 3] };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texture_lod_is_log2_of_texels_per_sample() {
        use crate::image::{Decoded, Texture, Wrap};
        let image = Decoded {
            width: 256,
            height: 256,
            rgb: vec![[0.5; 3]; 256 * 256],
        };
        let texture = Texture::from_srgb(&image, Wrap::Repeat);
        // the whole texture on a 1 m × 1 m right triangle pair: 256 texels per metre
        let uv = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let lod = |sample_m: f32, cos: f32| texture_lod(&texture, &uv, 1.0, cos, || sample_m);
        assert!((lod(1.0 / 256.0, 1.0)).abs() < 1e-4, "one texel per sample");
        assert!(
            (lod(4.0 / 256.0, 1.0) - 2.0).abs() < 1e-4,
            "four texels per sample"
        );
        assert!(
            (lod(1.0 / 256.0, 0.25) - 1.0).abs() < 1e-4,
            "oblique: 1/sqrt(cos)"
        );
        assert_eq!(texture_lod(&texture, &[[0.0; 2]; 3], 1.0, 1.0, || 1.0), 0.0);
    }

    #[test]
    fn jitter_is_in_the_unit_square_and_varies() {
        let mut seen = std::collections::BTreeSet::new();
        for s in 0..16 {
            let (a, b) = jitter(3, 7, s);
            assert!((0.0..1.0).contains(&a) && (0.0..1.0).contains(&b));
            seen.insert((a.to_bits(), b.to_bits()));
        }
        assert_eq!(seen.len(), 16);
        assert_eq!(jitter(3, 7, 2), jitter(3, 7, 2));
    }
}
