//! Estimator benchmark: how close a texel bake's values come to a dense
//! reference, per way of choosing directions, at the same cost per texel.
//!
//! The bench city (`shared/bench/city.gml`) or `--model PATH`, the atlas at
//! its default texel size (`--texel M`), and the texels of a run of charts
//! in the bake's Morton order holding `--fraction F` of them (default
//! 0.01). Per texel (4 samples), with `--rays N` (default 256) per texel:
//! - `per-point`: each sample its own lattice of N / 4 directions, the
//!   texel the mean of its samples (`Sampling::PerPoint`);
//! - `sets G`: G interleaved global sets of N directions, a texel seeing
//!   one of them, split among its samples (`Sampling::Global`, what the
//!   per-direction backends bake; [`skylit_bake::shares`]), for each G of
//!   `--sets` (default `1,2,3,4`; 1 is the paper's one set), answered by
//!   each backend of `--backends` (default `bvh`, the ray path, whose
//!   values the exact `parallel` backend shares; `depth-maps` adds the
//!   depth images' own error).
//!
//! The reference is per-point with 64 N directions a texel (`--reference
//! K` for K N). Printed per way: rays a texel, time, and |A − A_ref| per
//! texel (mean, p99, mean signed), and the same after a 3×3 box filter
//! over the page's covered neighbours: noise averages out under the
//! filter, structured error (stripes of a global set) does not. `--sky
//! cie` for the CIE overcast sky. Fixed inputs, deterministic; the numbers
//! go into `docs/bench/`. `SKYLIT_REFERENCE_CACHE=FILE` keeps the
//! reference's values in FILE between runs with the same arguments.
//!
//! `cargo bench -p skylit-bake --bench estimators -- --fraction 0.002 --reference 64`

use std::collections::HashMap;
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;
use skylit_atlas::TexelRef;
use skylit_bake::ao::{AoEngine, AoSettings};
use skylit_bake::directional::{bake_texels, chart_order, DirectionalBake};
use skylit_sky::{DirectionSets, Sampling, Sky};
use skylit_testkit::bench::{arg, model, BenchCity};
use skylit_visibility::depthmap::{extent_m, DepthMapParams, DepthMaps};
use skylit_visibility::directional::{BvhDirectional, DirectionalBackend};
use skylit_visibility::parallel::ParallelProjection;
use skylit_visibility::Bvh;

/// A measured texel: where it is and its samples `(p, n)`.
type Texel = (TexelRef, Vec<(Vec3, Vec3)>);

fn main() {
    let fraction: f64 = arg("--fraction").unwrap_or(0.01);
    let rays: u32 = arg("--rays").unwrap_or(256);
    let dense: u32 = arg("--reference").unwrap_or(64);
    let texel: Option<f32> = arg("--texel");
    let sets: Vec<u32> = arg::<String>("--sets")
        .unwrap_or_else(|| "1,2,3,4".into())
        .split(',')
        .filter_map(|s| s.parse().ok())
        .collect();
    let backends: String = arg("--backends").unwrap_or_else(|| "bvh".into());
    let sky = match arg::<String>("--sky").as_deref() {
        Some("cie") => Sky::CieOvercast,
        _ => Sky::Uniform,
    };
    let Some(model) = model() else { return };

    // scene, atlas, the measured texels
    let city = BenchCity::load(&model, texel);
    let (scene, atlas, covered) = (&city.scene, &city.atlas, city.covered);
    let spt = atlas.options.samples_per_texel;
    let order = chart_order(scene, atlas);
    let mut texels: Vec<Texel> = Vec::new();
    city.texel_run(&order, fraction, |t, samples| {
        texels.push((t, samples.iter().map(|s| (s.p, s.n)).collect()));
        true
    });
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "{}: texel {:.3} m, {} of {covered} texels, {spt} samples each; {rays} rays a texel, {sky:?} sky; threads {}; load {}",
        model.display(),
        atlas.texel_size_m,
        texels.len(),
        rayon::current_num_threads(),
        load.trim()
    );

    // per-point sampling through the ray path: the texel the mean of its
    // samples' estimates
    let occluders = scene.triangle_corners();
    let bvh = Bvh::build(&occluders);
    let per_point = |rays: u32| -> (Vec<f32>, u64, f64) {
        let engine = AoEngine::new(
            bvh.clone(),
            AoSettings {
                sky,
                sampling: Sampling::PerPoint {
                    rays: rays.div_ceil(spt),
                },
                max_distance: None,
            },
        )
        .expect("settings");
        let t = Instant::now();
        let out: Vec<(f32, u64)> = texels
            .par_iter()
            .map(|(_, samples)| {
                let (mut sum, mut n, mut traced) = (0.0f32, 0u32, 0u64);
                for &(p, normal) in samples {
                    let x = engine.estimate(p, normal);
                    traced += u64::from(x.rays_traced);
                    if x.value.is_finite() {
                        sum += x.value;
                        n += 1;
                    }
                }
                (if n > 0 { sum / n as f32 } else { 0.0 }, traced)
            })
            .collect();
        let secs = t.elapsed().as_secs_f64();
        let rays = out.iter().map(|o| o.1).sum();
        (out.into_iter().map(|o| o.0).collect(), rays, secs)
    };

    // the reference (from the cache where it holds these texels)
    let cache = std::env::var("SKYLIT_REFERENCE_CACHE").ok();
    let cached: Option<(Vec<f32>, u64)> = cache.as_ref().and_then(|p| {
        let text = std::fs::read_to_string(p).ok()?;
        let mut lines = text.lines();
        let rays: u64 = lines.next()?.parse().ok()?;
        let v: Vec<f32> = lines.map(|l| l.parse().unwrap_or(f32::NAN)).collect();
        (v.len() == texels.len()).then_some((v, rays))
    });
    let (truth, truth_rays) = match cached {
        Some(c) => c,
        None => {
            let (v, r, secs) = per_point(dense * rays);
            println!("reference computed in {secs:.1} s");
            if let Some(p) = &cache {
                let mut text = format!("{r}\n");
                for x in &v {
                    text.push_str(&format!("{x}\n"));
                }
                let _ = std::fs::write(p, text);
            }
            (v, r)
        }
    };
    println!(
        "reference: per-point, {:.0} rays a texel",
        truth_rays as f64 / texels.len() as f64
    );
    println!("| way | rays a texel | s | mean | p99 | signed | 3×3 box mean | 3×3 box p99 |");
    println!("|---|---|---|---|---|---|---|---|");
    let report = |name: &str, (values, rays, secs): (Vec<f32>, u64, f64)| {
        let error: Vec<f64> = values
            .iter()
            .zip(&truth)
            .map(|(a, b)| f64::from(a - b))
            .collect();
        let smooth = box_filtered(&texels, &error);
        let (mean, p99, bias) = stats(&error);
        let (smean, sp99, _) = stats(&smooth);
        println!(
            "| {name} | {:.0} | {secs:.2} | {mean:.5} | {p99:.5} | {bias:+.5} | {smean:.5} | {sp99:.5} |",
            rays as f64 / texels.len() as f64
        );
    };

    // each way against it
    report("per-point", per_point(rays));
    let depth = DepthMaps {
        params: DepthMapParams::auto(atlas.texel_size_m, extent_m(&occluders)),
    };
    let bvh_backend = BvhDirectional { bvh: &bvh };
    for name in backends.split(',') {
        let backend: &dyn DirectionalBackend = match name {
            "bvh" => &bvh_backend,
            "parallel" => &ParallelProjection,
            "depth-maps" => &depth,
            other => {
                eprintln!("unknown backend {other}");
                continue;
            }
        };
        for &g in &sets {
            let sets = DirectionSets::interleaved(rays, sky, g).expect("sets");
            let bake = DirectionalBake {
                backend,
                occluders: &occluders,
                sets: &sets,
                max_distance: None,
                batch_points: 2_000_000,
            };
            let t = Instant::now();
            let (out, stats) = bake_texels(
                &bake,
                spt,
                texels.iter().map(|(t, s)| (*t, s.as_slice())),
                None,
            )
            .expect("a valid bake");
            let secs = t.elapsed().as_secs_f64();
            let values = out.iter().map(|t| t.1).collect();
            report(&format!("sets {g}, {name}"), (values, stats.rays, secs));
        }
    }
}

/// Each texel's error averaged over the covered texels of its 3×3
/// neighbourhood in the page.
fn box_filtered(texels: &[Texel], error: &[f64]) -> Vec<f64> {
    let at: HashMap<(u32, u32, u32), f64> = texels
        .iter()
        .zip(error)
        .map(|((t, _), e)| ((t.page, t.x, t.y), *e))
        .collect();
    texels
        .iter()
        .map(|(t, _)| {
            let (mut sum, mut n) = (0.0, 0.0);
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (x, y) = (i64::from(t.x) + dx, i64::from(t.y) + dy);
                    if x < 0 || y < 0 {
                        continue;
                    }
                    if let Some(e) = at.get(&(t.page, x as u32, y as u32)) {
                        sum += e;
                        n += 1.0;
                    }
                }
            }
            sum / n
        })
        .collect()
}

/// Mean |e|, 99th percentile of |e| and mean e.
fn stats(error: &[f64]) -> (f64, f64, f64) {
    let mut abs: Vec<f64> = error.iter().map(|e| e.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let n = abs.len().max(1) as f64;
    let p99 = abs
        .get((abs.len() * 99 / 100).min(abs.len().saturating_sub(1)))
        .copied()
        .unwrap_or(0.0);
    (
        abs.iter().sum::<f64>() / n,
        p99,
        error.iter().sum::<f64>() / n,
    )
}
