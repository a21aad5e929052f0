//! The per-texel bake: every covered texel of every atlas page gets the AO
//! of the surface points it stands for.
//!
//! A texel stands for `samples_per_texel` sample points (the atlas jitters
//! them inside the texel footprint, clipped to the polygon), and its
//! directions are split among them, so a texel costs `rays` rays whatever
//! the supersampling:
//! - per-point directions: each sample traces `rays / samples` directions
//!   of its own lattice, and the texel's value is the mean of its samples'
//!   estimates;
//! - global sets: a texel sees one of the interleaved sets, sample k
//!   traces the directions `j ≡ k (mod samples)` of it
//!   ([`crate::shares`]), and the texel's value is the global-set
//!   estimator over all of them at once.
//!
//! After the bake the
//! values are dilated into the gutters so that bilinear filtering and mip
//! levels never pull in unbaked texels.
//!
//! Charts are baked in parallel; every texel depends only on its own sample
//! points (whose directions are seeded from their positions), so the pages
//! are the same whatever the thread count. Each chart's texels are written
//! into their pages as soon as the chart is done, so the bake holds the
//! pages (9 bytes per page texel: value, standard error, covered) and the
//! texel lists of the charts in flight (12 + 8 bytes per texel), not a list
//! of every texel of the model.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;
use skylit_atlas::{Atlas, TexelRef};
use skylit_scene::Scene;
use skylit_sky::{Directions, Sampling, Sky, SkyError};
use skylit_visibility::{Bvh, TraceStats};

use crate::ao::{AoEngine, AoError, AoSettings, Estimate};
use crate::shares::TexelShares;

/// One baked page: values row-major, `width × height`.
#[derive(Debug, Clone, PartialEq)]
pub struct LightMapPage {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// A per texel (dilated into gutters and empty space).
    pub values: Vec<f32>,
    /// Standard error per covered texel (0 elsewhere).
    pub std_error: Vec<f32>,
    /// Which texels were baked (the rest was filled by dilation).
    pub covered: Vec<bool>,
}

/// What a texel bake did, for the summary.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LightMapStats {
    /// Covered texels baked.
    pub texels: u64,
    /// Sample points estimated.
    pub samples: u64,
    /// Rays traced (directions above the horizon and in front of the surface).
    pub rays: u64,
    /// Traversal work.
    pub trace: TraceStats,
    /// Wall time of the bake, seconds.
    pub seconds: f64,
}

impl LightMapStats {
    /// The counts of `self` and `other` added up (the time is `self`'s).
    pub fn merged(mut self, other: LightMapStats) -> LightMapStats {
        self.texels += other.texels;
        self.samples += other.samples;
        self.rays += other.rays;
        self.trace.merge(other.trace);
        self
    }
}

/// The light maps of a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct LightMaps {
    /// One per atlas page.
    pub pages: Vec<LightMapPage>,
    /// Counts and time.
    pub stats: LightMapStats,
}

/// A texel with its value and standard error.
pub type BakedTexel = (TexelRef, f32, f32);

/// The open-sky value of a surface with normal `n`: A with nothing in the
/// way (1 for flat ground, 0.5 for a wall under the uniform sky). Dividing
/// by it gives `--occlusion relative`.
#[derive(Debug, Clone)]
pub struct OpenSky {
    directions: Directions,
}

impl OpenSky {
    /// Dense global directions (4096) of `sky`: the open value to about 1e-4.
    pub fn new(sky: Sky) -> Result<OpenSky, SkyError> {
        Ok(OpenSky {
            directions: Directions::fibonacci(4096, sky)?,
        })
    }

    /// A of an unobstructed surface with unit normal `n`.
    pub fn value(&self, n: Vec3) -> f32 {
        let num: f32 = self
            .directions
            .dirs()
            .iter()
            .zip(self.directions.weights())
            .map(|(d, w)| w * d.dot(n).max(0.0))
            .sum();
        num / self.directions.horizontal_sum()
    }
}

/// Open-sky values for `--occlusion relative`, remembering the last normal
/// asked: a value costs 4096 products, and a texel's samples and most of a
/// polygon's texels share one normal. One per thread of a texel bake.
#[derive(Debug)]
pub struct OpenCache<'a> {
    sky: &'a OpenSky,
    last: Option<(Vec3, f32)>,
}

impl<'a> OpenCache<'a> {
    /// A cache of `sky`'s values, empty.
    pub fn new(sky: &'a OpenSky) -> OpenCache<'a> {
        OpenCache { sky, last: None }
    }

    /// [`OpenSky::value`] of `n`.
    pub fn value(&mut self, n: Vec3) -> f32 {
        match self.last {
            Some((m, v)) if m == n => v,
            _ => {
                let v = self.sky.value(n);
                self.last = Some((n, v));
                v
            }
        }
    }
}

/// The AO settings for one sample point of a texel: per-point rays are
/// split among its `samples_per_texel` points (at least one ray each), so a
/// texel costs its rays whatever the supersampling (global sets keep
/// their size: the texel bake splits them, [`crate::shares`]).
fn per_sample_settings(texel: AoSettings, samples_per_texel: u32) -> AoSettings {
    let samples = samples_per_texel.max(1);
    AoSettings {
        sampling: match texel.sampling {
            Sampling::PerPoint { rays } => Sampling::PerPoint {
                rays: rays.div_ceil(samples).max(1),
            },
            global => global,
        },
        ..texel
    }
}

/// Bakes every covered texel of `atlas`, tracing through `bvh` (of every
/// occluding triangle). `texel` counts rays per texel: the bake makes its
/// own engine, with per-point rays split among a texel's samples and
/// global sets split among them by shares ([`crate::shares`]). With
/// `relative`, each sample's A is divided by its open-sky value (with
/// global sets: the texel's, by the mean of its samples'). `progress` is
/// called with the number of texels done so far, from any thread.
pub fn bake_lightmaps(
    scene: &Scene,
    atlas: &Atlas,
    bvh: &Arc<Bvh>,
    texel: AoSettings,
    relative: Option<&OpenSky>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<LightMaps, AoError> {
    let start = Instant::now();
    let done = AtomicU64::new(0);
    let spt = atlas.options.samples_per_texel;
    let engine = AoEngine::new(bvh.clone(), per_sample_settings(texel, spt))?;
    let shares = engine.global_sets().map(|sets| TexelShares::new(sets, spt));

    // bake chart by chart, in parallel; each chart's texels go into their
    // pages as soon as it is done (each texel belongs to one chart, so the
    // order of the writes changes nothing)
    let pages = Mutex::new(empty_pages(atlas));
    let mut stats = (0..atlas.charts.len() as u32)
        .into_par_iter()
        .map(|chart| {
            let mut stats = LightMapStats::default();
            let mut out = Vec::new();
            let mut open = relative.map(OpenCache::new);
            atlas.for_each_texel(scene, chart, |texel, samples| {
                let (value, se) = match &shares {
                    // each sample its own directions
                    None => {
                        let estimates = samples.iter().map(|s| {
                            let e = engine.estimate_counted(s.p, s.n, &mut stats.trace);
                            stats.rays += u64::from(e.rays_traced);
                            (e, s.n)
                        });
                        texel_value(estimates, open.as_mut())
                    }
                    // each sample its share of the texel's global set
                    Some(shares) => {
                        let g = shares.set_of(texel);
                        let sums = samples.iter().enumerate().filter_map(|(k, s)| {
                            let share = shares.share(g, k);
                            let (num, traced) =
                                engine.share_sums(share, s.p, s.n, &mut stats.trace)?;
                            stats.rays += u64::from(traced);
                            Some((k, num, s.n))
                        });
                        shares.texel_value(g, sums, open.as_mut())
                    }
                };
                stats.samples += samples.len() as u64;
                stats.texels += 1;
                out.push((texel, value, se));
            });
            {
                let mut pages = pages.lock().unwrap_or_else(PoisonError::into_inner);
                for &t in &out {
                    put_texel(&mut pages, t);
                }
            }
            let total = done.fetch_add(out.len() as u64, Ordering::Relaxed) + out.len() as u64;
            progress(total);
            stats
        })
        .reduce(LightMapStats::default, LightMapStats::merged);

    // dilate into gutters and empty space
    let mut pages = pages.into_inner().unwrap_or_else(PoisonError::into_inner);
    dilate_pages(scene, atlas, &mut pages);
    stats.seconds = start.elapsed().as_secs_f64();
    Ok(LightMaps { pages, stats })
}

/// A texel's value and standard error from its samples' estimates (and
/// normals, for `relative`): the mean of the finite ones, each divided by
/// its open-sky value with `relative` (at most 1); `(0, 0)` when none is
/// finite. Shared by every texel bake.
pub(crate) fn texel_value(
    estimates: impl Iterator<Item = (Estimate, Vec3)>,
    mut relative: Option<&mut OpenCache<'_>>,
) -> (f32, f32) {
    let (mut sum, mut var, mut n) = (0.0f32, 0.0f32, 0u32);
    for (e, normal) in estimates {
        let open = relative
            .as_deref_mut()
            .map_or(1.0, |o| o.value(normal).max(1e-3));
        if e.value.is_finite() {
            sum += (e.value / open).min(1.0);
            var += (e.std_error / open).powi(2);
            n += 1;
        }
    }
    if n > 0 {
        (sum / n as f32, var.sqrt() / n as f32)
    } else {
        (0.0, 0.0)
    }
}

/// One zeroed, uncovered page per atlas page.
pub(crate) fn empty_pages(atlas: &Atlas) -> Vec<LightMapPage> {
    atlas
        .pages
        .iter()
        .map(|p| {
            let n = p.texels();
            LightMapPage {
                width: p.width,
                height: p.height,
                values: vec![0.0; n],
                std_error: vec![0.0; n],
                covered: vec![false; n],
            }
        })
        .collect()
}

/// Writes one baked texel into its page.
pub(crate) fn put_texel(pages: &mut [LightMapPage], (t, value, se): BakedTexel) {
    let page = &mut pages[t.page as usize];
    let i = t.y as usize * page.width as usize + t.x as usize;
    page.values[i] = value;
    page.std_error[i] = se;
    page.covered[i] = true;
}

/// Dilates every page's values into gutters and empty space.
pub(crate) fn dilate_pages(scene: &Scene, atlas: &Atlas, pages: &mut [LightMapPage]) {
    pages.par_iter_mut().enumerate().for_each(|(i, page)| {
        atlas.dilate_page(scene, i as u32, &mut page.values);
    });
}
