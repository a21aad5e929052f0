//! Estimator benchmark: how close a texel bake's values come to a dense
//! reference, per way of choosing directions, at the same cost per texel.
//!
//! The bench city (`shared/bench/city.gml`) or `--model PATH`, the atlas at
//! its default texel size (`--texel M`), and the texels of a run of charts
//! in the bake's Morton order holding `--fraction F` of them (default
//! 0.01). Per texel (4 samples), with `--rays N` (default 256) per texel:
//! - `per-point`: each sample its own lattice of N / 4 directions (the
//!   default bake, `--visibility bvh`), the texel the mean of its samples;
//! - `shares`: one global set of N, split among the samples (what every
//!   per-direction backend bakes, [`skylit_bake::shares`]);
//! - `whole-set`: every sample the whole global set (4 N rays a texel, the
//!   per-direction bakes before the split).
//!
//! The reference is per-point with 16 N directions a texel (`--reference
//! K` for K N). Printed per
//! way: rays a texel, time, and |A − A_ref| per texel (mean, p99, mean
//! signed), and the same after a 3×3 box filter over the page's covered
//! neighbours: noise averages out under the filter, structured error
//! (banding of a global set) does not. `--sky cie` for the CIE overcast
//! sky. Fixed inputs, deterministic; the numbers go into the notes.
//!
//! `cargo bench -p skylit-bake --bench estimators -- --fraction 0.01`

use std::collections::HashMap;
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;
use skylit_atlas::TexelRef;
use skylit_bake::ao::{AoEngine, AoSettings};
use skylit_bake::directional::chart_order;
use skylit_bake::shares::TexelShares;
use skylit_sky::{DirectionSet, Sky};
use skylit_testkit::bench::{arg, model, BenchCity};
use skylit_visibility::{Bvh, TraceStats};

/// One way of estimating a texel from its samples `(p, n)`: value and rays.
type Way<'a> = Box<dyn Fn(&[(Vec3, Vec3)]) -> (f32, u64) + Sync + 'a>;

fn main() {
    let fraction: f64 = arg("--fraction").unwrap_or(0.01);
    let rays: u32 = arg("--rays").unwrap_or(256);
    let dense: u32 = arg("--reference").unwrap_or(16);
    let texel: Option<f32> = arg("--texel");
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
    let mut texels: Vec<(TexelRef, Vec<(Vec3, Vec3)>)> = Vec::new();
    city.texel_run(&order, fraction, |t, samples| {
        texels.push((t, samples.iter().map(|s| (s.p, s.n)).collect()));
        true
    });
    println!(
        "{}: texel {:.3} m, {} of {covered} texels, {spt} samples each; {rays} rays a texel, {sky:?} sky; threads {}",
        model.display(),
        atlas.texel_size_m,
        texels.len(),
        rayon::current_num_threads()
    );

    // the engines
    let bvh = Bvh::build(&scene.triangle_corners());
    let engine = |sampling, rays| {
        AoEngine::new(
            bvh.clone(),
            AoSettings {
                sky,
                sampling,
                rays,
                max_distance: None,
            },
        )
        .expect("settings")
    };
    let per_point = engine(DirectionSet::PerPoint, rays.div_ceil(spt));
    let reference = engine(DirectionSet::PerPoint, (dense * rays).div_ceil(spt));
    let global = engine(DirectionSet::Global(rays), rays);
    let shares = TexelShares::new(global.global_set().expect("a global set"), spt);
    let mean_of = |e: &AoEngine| -> Way<'_> {
        let e = e.clone();
        Box::new(move |samples| {
            let (mut sum, mut n, mut traced) = (0.0f32, 0u32, 0u64);
            for &(p, normal) in samples {
                let x = e.estimate(p, normal);
                traced += u64::from(x.rays_traced);
                if x.value.is_finite() {
                    sum += x.value;
                    n += 1;
                }
            }
            (if n > 0 { sum / n as f32 } else { 0.0 }, traced)
        })
    };
    let split: Way<'_> = Box::new(|samples| {
        let mut traced = 0u64;
        let mut stats = TraceStats::default();
        let sums = samples.iter().enumerate().filter_map(|(k, &(p, n))| {
            let (num, t) = global.share_sums(shares.of_sample(k), p, n, &mut stats)?;
            traced += u64::from(t);
            Some((k, num, n))
        });
        let value = shares.texel_value(sums, None).0;
        (value, traced)
    });

    // the reference, then each way against it
    let run = |way: &Way<'_>| -> (Vec<f32>, u64, f64) {
        let t = Instant::now();
        let out: Vec<(f32, u64)> = texels.par_iter().map(|(_, s)| way(s)).collect();
        let secs = t.elapsed().as_secs_f64();
        let rays = out.iter().map(|o| o.1).sum();
        (out.into_iter().map(|o| o.0).collect(), rays, secs)
    };
    let (truth, truth_rays, truth_secs) = run(&mean_of(&reference));
    println!(
        "reference: per-point, {:.0} rays a texel, {truth_secs:.1} s",
        truth_rays as f64 / texels.len() as f64
    );
    let ways: [(&str, Way<'_>); 3] = [
        ("per-point", mean_of(&per_point)),
        ("shares", split),
        ("whole-set", mean_of(&global)),
    ];
    for (name, way) in &ways {
        let (values, rays, secs) = run(way);
        let error: Vec<f64> = values
            .iter()
            .zip(&truth)
            .map(|(a, b)| f64::from(a - b))
            .collect();
        let smooth = box_filtered(&texels, &error);
        let (mean, p99, bias) = stats(&error);
        let (smean, sp99, _) = stats(&smooth);
        println!(
            "{name:>10}: {:6.0} rays a texel, {secs:6.2} s; vs reference: mean {mean:.5}, p99 {p99:.5}, signed {bias:+.5}; 3×3 box: mean {smean:.5}, p99 {sp99:.5}",
            rays as f64 / texels.len() as f64
        );
    }
}

/// Each texel's error averaged over the covered texels of its 3×3
/// neighbourhood in the page.
fn box_filtered(texels: &[(TexelRef, Vec<(Vec3, Vec3)>)], error: &[f64]) -> Vec<f64> {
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
