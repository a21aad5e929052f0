//! Per-direction visibility benchmark: the bench city
//! (`shared/bench/city.gml`, or `--model PATH`), the atlas at its default
//! texel size (or `--texel M`), global sets of 256 directions
//! (`--directions N`), `--sets G` of them interleaved (default 3; 1 is the
//! paper's one set), and every covered texel's sample points or a fixed
//! fraction of the charts (`--fraction F`, a run of consecutive charts in
//! the bake's Morton order holding that fraction of the texels, so as
//! compact as one of the bake's batches: the rate is measured on those and
//! the whole bake's time extrapolated from it).
//!
//! The texels go through the bake's own batch code
//! ([`skylit_bake::directional::bake_texels`]: a texel's set split among
//! its samples, one backend job per set and share, batches of 2 M sample
//! points). For each backend (`bvh`, `parallel`, `depth-maps`; `--backends
//! a,b`): wall and CPU time, sample points and point-direction pairs per
//! second, the work per pair, and the error of its texel values against
//! the first exact backend's (mean, 99th percentile and maximum of
//! |A − A_exact|, and the share of texels that differ at all). With
//! `--per-point` the BVH's per-point sampling at the same rays a texel (the
//! ray path) is timed too. Threads: rayon's default, so run it once with
//! `RAYON_NUM_THREADS=1` and once with `RAYON_NUM_THREADS=2`. Fixed
//! inputs, no randomness; the numbers go into `docs/bench/`.
//!
//! `cargo bench -p skylit-bake --bench directional -- --fraction 0.05`

use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;
use skylit_atlas::TexelRef;
use skylit_bake::ao::{AoEngine, AoSettings};
use skylit_bake::directional::{bake_texels, chart_order, DirectionalBake};
use skylit_sky::{DirectionSets, Sampling, Sky};
use skylit_testkit::bench::{arg, flag, model, BenchCity};
use skylit_visibility::depthmap::{extent_m, DepthMapParams, DepthMaps};
use skylit_visibility::directional::{BvhDirectional, DirectionalBackend};
use skylit_visibility::parallel::ParallelProjection;
use skylit_visibility::Bvh;

/// Points per backend call, as the bake batches them.
const BATCH: usize = 2_000_000;

fn main() {
    let fraction: f64 = arg("--fraction").unwrap_or(1.0);
    let n_dirs: u32 = arg("--directions").unwrap_or(256);
    let n_sets: u32 = arg("--sets").unwrap_or(3);
    let texel: Option<f32> = arg("--texel");
    let backends: String = arg("--backends").unwrap_or_else(|| "bvh,parallel,depth-maps".into());
    let per_point = flag("--per-point");
    let Some(path) = model() else { return };
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "load average at start: {}; threads: {}",
        load.trim(),
        rayon::current_num_threads()
    );

    // scene, atlas, directions
    let t = Instant::now();
    let city = BenchCity::load(&path, texel);
    let (scene, atlas, covered) = (&city.scene, &city.atlas, city.covered);
    let occluders = scene.triangle_corners();
    let sets = DirectionSets::interleaved(n_dirs, Sky::Uniform, n_sets).expect("directions");
    let bvh = Bvh::build(&occluders);
    println!(
        "scene: {} triangles; atlas: texel {:.3} m, {} charts, {covered} covered texels; {} sets of {} directions (setup {:.1} s)",
        occluders.len(),
        atlas.texel_size_m,
        atlas.charts.len(),
        sets.len(),
        sets.directions(),
        t.elapsed().as_secs_f64()
    );

    // the texels of a contiguous run of charts in the bake's Morton order
    // (a compact part of the city, as one batch of the bake is), starting
    // in the middle
    let order = chart_order(scene, atlas);
    let spt = atlas.options.samples_per_texel;
    let mut texels: Vec<(TexelRef, Vec<(Vec3, Vec3)>)> = Vec::new();
    city.texel_run(&order, fraction, |t, samples| {
        texels.push((t, samples.iter().map(|s| (s.p, s.n)).collect()));
        true
    });
    let points: usize = texels.iter().map(|t| t.1.len()).sum();
    println!(
        "measured: a Morton-order run of charts: {} texels ({:.2} % of all), {points} sample points, {spt} a texel",
        texels.len(),
        100.0 * texels.len() as f64 / covered as f64,
    );
    let report = |name: &str, secs: f64, cpu: f64, pairs: u64| {
        let whole = secs * covered as f64 / texels.len().max(1) as f64;
        let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
        println!(
            "{name:>10}: {secs:8.2} s wall, {cpu:8.2} s CPU, {:7.3} M samples/s, {:8.2} M pairs/s; whole bake ≈ {whole:.0} s; load {}",
            points as f64 / secs / 1e6,
            pairs as f64 / secs / 1e6,
            load.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
        );
    };

    // per-point sampling through the ray path, for comparison
    if per_point {
        let engine = AoEngine::new(
            bvh.clone(),
            AoSettings {
                sampling: Sampling::PerPoint {
                    rays: n_dirs.div_ceil(spt),
                },
                ..AoSettings::default()
            },
        )
        .expect("settings");
        let (t, cpu0) = (Instant::now(), cpu_seconds());
        let rays: u64 = texels
            .par_iter()
            .map(|(_, s)| {
                s.iter()
                    .map(|&(p, n)| u64::from(engine.estimate(p, n).rays_traced))
                    .sum::<u64>()
            })
            .sum();
        report(
            "per-point",
            t.elapsed().as_secs_f64(),
            cpu_seconds() - cpu0,
            rays,
        );
    }

    // run the backends on the bake's batches
    let params = DepthMapParams::auto(atlas.texel_size_m, extent_m(&occluders));
    let bvh_backend = BvhDirectional { bvh: &bvh };
    let depth = DepthMaps { params };
    let mut exact: Option<Vec<f32>> = None;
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
        let bake = DirectionalBake {
            backend,
            occluders: &occluders,
            sets: &sets,
            max_distance: None,
            batch_points: BATCH,
        };
        let (t, cpu0) = (Instant::now(), cpu_seconds());
        let (out, stats) = bake_texels(
            &bake,
            spt,
            texels.iter().map(|(t, s)| (*t, s.as_slice())),
            None,
        )
        .expect("a valid bake");
        report(
            name,
            t.elapsed().as_secs_f64(),
            cpu_seconds() - cpu0,
            stats.rays,
        );
        let pairs = stats.rays.max(1) as f64;
        println!(
            "            work per pair: {:.2} rays/points looked at, {:.2} nodes/cells visited, {:.2} packs/exact tests",
            stats.trace.rays as f64 / pairs,
            stats.trace.nodes_visited as f64 / pairs,
            stats.trace.packs_tested as f64 / pairs
        );
        // error against the exact result (the first exact backend run)
        let values: Vec<f32> = out.iter().map(|t| t.1).collect();
        match &exact {
            None if name != "depth-maps" => exact = Some(values),
            None => println!("            (no exact result to compare with)"),
            Some(reference) => report_error(reference, &values),
        }
    }
}

/// Per-texel |A − A_exact| (mean, p99, max) and the share of texels that
/// differ at all.
fn report_error(exact: &[f32], got: &[f32]) {
    let mut errors: Vec<f64> = exact
        .iter()
        .zip(got)
        .map(|(a, b)| f64::from((a - b).abs()))
        .collect();
    let differing = errors.iter().filter(|e| **e > 0.0).count();
    errors.sort_by(f64::total_cmp);
    let mean = errors.iter().sum::<f64>() / errors.len().max(1) as f64;
    let p99 = errors
        .get(((errors.len() as f64 * 0.99) as usize).min(errors.len().saturating_sub(1)))
        .copied()
        .unwrap_or(0.0);
    println!(
        "            vs exact per texel: mean {mean:.5}, p99 {p99:.5}, max {:.5}; {:.3} % of texels differ",
        errors.last().copied().unwrap_or(0.0),
        100.0 * differing as f64 / errors.len().max(1) as f64
    );
}

/// User + system CPU seconds of this process so far (Linux; 0 elsewhere):
/// on a shared machine a steadier measure than wall time.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // fields after the command name, which is in parentheses
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<f64> = rest
        .split_whitespace()
        .map(|x| x.parse().unwrap_or(0.0))
        .collect();
    // utime and stime are fields 14 and 15 of the line, 12 and 13 here
    (f.get(11).unwrap_or(&0.0) + f.get(12).unwrap_or(&0.0)) / 100.0
}
