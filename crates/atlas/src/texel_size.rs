//! Choosing the texel size: the smallest size at which every chart's slot
//! (chart texels, gutter and block rounding) fits the texel budget, clamped to
//! [`MIN_TEXEL_SIZE_M`]–[`MAX_TEXEL_SIZE_M`]; the clamp wins over the budget.

use skylit_scene::Scene;

use crate::chart::Chart;
use crate::{AtlasOptions, AtlasWarning, BLOCK_TEXELS, MAX_TEXEL_SIZE_M, MIN_TEXEL_SIZE_M};

/// Guess of the texel size before charts exist (for the chart size limit):
/// baked area over the budget, assuming 60 % of the budget ends up covered.
pub(crate) fn estimate(scene: &Scene, options: &AtlasOptions) -> f32 {
    if let Some(t) = options.texel_size_m {
        return t;
    }
    let area: f64 = scene
        .triangles
        .iter()
        .filter(|t| {
            scene
                .polygons
                .get(t.polygon as usize)
                .and_then(|p| scene.surfaces.get(p.surface as usize))
                .is_some_and(|s| scene.surface_is_baked(s))
        })
        .map(|t| ((t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]).length() * 0.5) as f64)
        .filter(|a| a.is_finite())
        .sum();
    let t = (area / (options.texel_budget as f64 * 0.6)).sqrt() as f32;
    t.clamp(MIN_TEXEL_SIZE_M, MAX_TEXEL_SIZE_M)
}

fn round_up(x: u32, m: u32) -> u32 {
    x.div_ceil(m) * m
}

/// Slot side (texels, block multiple) of a chart side of `size` texels.
pub(crate) fn slot_side(size: u32, gutter: u32) -> u32 {
    round_up(size + gutter, BLOCK_TEXELS)
}

/// The texel size a chart gets at scene texel size `t`: `t`, or coarser when
/// its slot would not fit on a page.
fn chart_texel_size(extent_m: [f32; 2], t: f32, options: &AtlasOptions) -> f32 {
    let max_size = options.page_size - options.gutter_texels;
    let fits = |t: f32| Chart::size_at(extent_m, t).iter().all(|&s| s <= max_size);
    if fits(t) {
        return t;
    }
    let e = extent_m[0].max(extent_m[1]);
    let mut tc = (e / (max_size as f32 - 1.0)).max(t);
    while !fits(tc) {
        tc *= 1.001;
    }
    tc
}

/// Texels of all slots at texel size `t`.
pub(crate) fn slot_texels(charts: &[Chart], t: f32, options: &AtlasOptions) -> u64 {
    charts
        .iter()
        .map(|c| {
            let tc = chart_texel_size(c.extent_m, t, options);
            let s = Chart::size_at(c.extent_m, tc);
            slot_side(s[0], options.gutter_texels) as u64
                * slot_side(s[1], options.gutter_texels) as u64
        })
        .sum()
}

/// Share of the budget the slots may take at first; packing loses some.
const SLOT_SHARE: f64 = 0.98;

/// The scene's texel size: the override, or the budget's choice (clamped).
pub(crate) fn choose(
    charts: &[Chart],
    options: &AtlasOptions,
    warnings: &mut Vec<AtlasWarning>,
) -> f32 {
    if let Some(t) = options.texel_size_m {
        return t;
    }
    let budget = (options.texel_budget as f64 * SLOT_SHARE) as u64;
    let (lo, hi) = (MIN_TEXEL_SIZE_M, MAX_TEXEL_SIZE_M);
    let at_lo = slot_texels(charts, lo, options);
    if at_lo <= budget {
        // the budget would allow finer texels than the clamp
        if at_lo > 0 && (at_lo as f64) < budget as f64 * 0.99 {
            warnings.push(AtlasWarning::TexelSizeClamped {
                wanted_m: lo * (at_lo as f64 / budget as f64).sqrt() as f32,
                used_m: lo,
                texels: at_lo,
            });
        }
        return lo;
    }
    let at_hi = slot_texels(charts, hi, options);
    if at_hi > budget {
        warnings.push(AtlasWarning::TexelSizeClamped {
            wanted_m: hi * (at_hi as f64 / budget as f64).sqrt() as f32,
            used_m: hi,
            texels: at_hi,
        });
        return hi;
    }
    // bisection on a log scale: smallest t whose slots fit the budget
    let (mut a, mut b) = (lo.ln(), hi.ln());
    for _ in 0..40 {
        let m = 0.5 * (a + b);
        if slot_texels(charts, m.exp(), options) <= budget {
            b = m;
        } else {
            a = m;
        }
    }
    b.exp()
}

/// Gives every chart its texel size and size in texels; warns for coarsened ones.
pub(crate) fn apply(
    scene: &Scene,
    charts: &mut [Chart],
    t: f32,
    options: &AtlasOptions,
    warnings: &mut Vec<AtlasWarning>,
) {
    for (i, c) in charts.iter_mut().enumerate() {
        let tc = chart_texel_size(c.extent_m, t, options);
        if tc > t {
            warnings.push(AtlasWarning::ChartCoarsened {
                chart: i as u32,
                object: scene
                    .objects
                    .get(c.object as usize)
                    .map(|o| o.id.clone())
                    .unwrap_or_default(),
                texel_size_m: tc,
            });
        }
        c.texel_size_m = tc;
        let size = Chart::size_at(c.extent_m, tc);
        // stretch the texels so the chart fills its block-rounded slot: the
        // rounding buys resolution instead of empty texels
        #[allow(clippy::needless_range_loop)] // k indexes four arrays alike
        for k in 0..2 {
            let slot = slot_side(size[k], options.gutter_texels);
            let s = slot - options.gutter_texels;
            let e = c.extent_m[k];
            c.texel_m[k] = tc;
            c.size[k] = size[k];
            if s > size[k] && e > 0.0 {
                let tk = e / (s - 1) as f32;
                // at most 2× finer, so slivers stay slivers in texel space
                if (e / tk + 0.5).floor() as u32 + 1 == s && tk <= tc && tk >= 0.5 * tc {
                    c.texel_m[k] = tk;
                    c.size[k] = s;
                }
            }
        }
    }
}
