//! Per-direction visibility benchmark: the bench city
//! (`shared/bench/city.gml`), the atlas at its default texel size (or
//! `--texel M`), a global set of 256 directions (`--directions N`), every
//! covered texel's sample points or a fixed fraction of the charts
//! (`--fraction F`, a run of consecutive charts in the bake's Morton
//! order holding that fraction of the texels, so as compact as one of the
//! bake's batches: the rate is measured on those and the whole bake's time extrapolated from it).
//!
//! The jobs are the bake's: the set split among each texel's samples
//! ("shares", [`skylit_bake::shares`]), one backend job per share and
//! batch; `--whole-set` gives every sample the whole set instead (4× the
//! pairs, as bakes before the split did).
//!
//! For each backend (`bvh`, `parallel`, `depth-maps`; `--backends a,b`):
//! wall time, sample points per second and point-direction pairs per
//! second, and its error against the exact result (per texel: mean and
//! 99th percentile of |A − A_exact|, and the fraction of pairs whose
//! visibility differs). Threads: rayon's default, so run it once with
//! `RAYON_NUM_THREADS=1` and once with `RAYON_NUM_THREADS=2`. Fixed
//! inputs, no randomness; the numbers go into the notes.
//!
//! `cargo bench -p skylit-bake --bench directional -- --fraction 0.05`

use std::time::Instant;

use glam::Vec3;
use skylit_bake::ao::{estimate_from_sums, global_denominators};
use skylit_bake::directional::chart_order;
use skylit_bake::shares::TexelShares;
use skylit_sky::{Directions, Sky};
use skylit_testkit::bench::{arg, flag, model, BenchCity};
use skylit_visibility::depthmap::{extent_m, DepthMapParams, DepthMaps};
use skylit_visibility::directional::{
    BvhDirectional, DirectionalBackend, DirectionalJob, PointSums,
};
use skylit_visibility::parallel::ParallelProjection;
use skylit_visibility::{offset_ray_origin, Bvh};

/// Points per backend call, as the bake batches them.
const BATCH: usize = 2_000_000;

fn main() {
    let fraction: f64 = arg("--fraction").unwrap_or(1.0);
    let n_dirs: u32 = arg("--directions").unwrap_or(256);
    let texel: Option<f32> = arg("--texel");
    let backends: String = arg("--backends").unwrap_or_else(|| "bvh,parallel,depth-maps".into());
    let whole_set = flag("--whole-set");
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
    let set = Directions::fibonacci(n_dirs, Sky::Uniform).expect("directions");
    let bvh = Bvh::build(&occluders);
    println!(
        "scene: {} triangles; atlas: texel {:.3} m, {} charts, {covered} covered texels; {} directions (setup {:.1} s)",
        occluders.len(),
        atlas.texel_size_m,
        atlas.charts.len(),
        set.len(),
        t.elapsed().as_secs_f64()
    );

    // the sample points of a run of charts in the bake's order, every
    // texel's samples in sample order (a texel whose sample cannot be
    // estimated is left out)
    let order = chart_order(scene, atlas);
    let spt = atlas.options.samples_per_texel as usize;
    let (mut origins, mut normals) = (Vec::new(), Vec::new());
    let texels = city.texel_run(&order, fraction, |_, samples| {
        let ok =
            |s: &skylit_atlas::Sample| s.p.is_finite() && s.n.normalize_or_zero() != Vec3::ZERO;
        let keep = samples.len() == spt && samples.iter().all(ok);
        if keep {
            for s in samples {
                let n = s.n.normalize_or_zero();
                origins.push(offset_ray_origin(s.p, n));
                normals.push(n);
            }
        }
        keep
    });
    let shares = TexelShares::new(&set, if whole_set { 1 } else { spt as u32 });
    println!(
        "measured: a Morton-order run of charts: {texels} texels ({:.2} % of all), {} sample points; {}",
        100.0 * texels as f64 / covered as f64,
        origins.len(),
        if whole_set {
            "every sample the whole set".to_string()
        } else {
            format!("shares: the set split among {spt} samples a texel")
        }
    );

    // run the backends
    let params = DepthMapParams::auto(atlas.texel_size_m, extent_m(&occluders));
    let bvh_backend = BvhDirectional { bvh: &bvh };
    let depth = DepthMaps { params };
    let den = global_denominators(&set);
    let mut exact: Option<Vec<PointSums>> = None;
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
        let t = Instant::now();
        let cpu0 = cpu_seconds();
        let mut sums = vec![PointSums::default(); origins.len()];
        let mut pairs = 0u64;
        let mut work = skylit_visibility::TraceStats::default();
        // batches of whole texels, one job per share (its samples in a row)
        for start in (0..origins.len()).step_by(BATCH) {
            let end = origins.len().min(start + BATCH);
            for k in 0..shares.len() {
                let share = shares.of_sample(k);
                let members: Vec<usize> = (start + k..end).step_by(shares.len()).collect();
                let o: Vec<Vec3> = members.iter().map(|&i| origins[i]).collect();
                let n: Vec<Vec3> = members.iter().map(|&i| normals[i]).collect();
                let job = DirectionalJob {
                    triangles: &occluders,
                    origins: &o,
                    normals: &n,
                    dirs: share.dirs(),
                    weights: share.weights(),
                    t_max: f32::INFINITY,
                };
                let mut got = vec![PointSums::default(); members.len()];
                let s = backend.accumulate(&job, &mut got);
                for (&i, g) in members.iter().zip(got) {
                    sums[i] = g;
                }
                pairs += s.pairs;
                work.merge(s.trace);
            }
        }
        let secs = t.elapsed().as_secs_f64();
        let cpu = cpu_seconds() - cpu0;
        let whole = secs * covered as f64 / texels.max(1) as f64;
        let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
        println!(
            "{name:>10}: {secs:8.2} s wall, {cpu:8.2} s CPU, {:7.3} M samples/s, {:8.2} M pairs/s; whole bake ≈ {whole:.0} s; load {}",
            origins.len() as f64 / secs / 1e6,
            pairs as f64 / secs / 1e6,
            load.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
        );
        let visible: u64 = sums.iter().map(|s| u64::from(s.visible)).sum();
        println!(
            "            {:.1} % of pairs lit; work per pair: {:.2} rays/points looked at, {:.2} nodes/cells visited, {:.2} packs/exact tests",
            100.0 * visible as f64 / pairs.max(1) as f64,
            work.rays as f64 / pairs.max(1) as f64,
            work.nodes_visited as f64 / pairs.max(1) as f64,
            work.packs_tested as f64 / pairs.max(1) as f64
        );
        // error against the exact result (the first exact backend run)
        match &exact {
            None if name != "depth-maps" => exact = Some(sums),
            None => println!("            (no exact result to compare with)"),
            Some(reference) => {
                report_error(reference, &sums, &normals, spt, &shares, &set, &den);
                if name == "parallel" && std::env::var_os("SKYLIT_BENCH_TIES").is_some() {
                    show_ties(reference, &sums, &origins, &normals, &set, &occluders, &bvh);
                }
            }
        }
    }
}

/// Per-texel |A − A_exact| (mean, p99, max) and the fraction of pairs whose
/// visibility differs. Texels are `spt` samples in a row; with one share
/// (the whole set) a texel is the mean of its samples' estimates, else the
/// estimate over its shares, as the bake computes them.
fn report_error(
    exact: &[PointSums],
    got: &[PointSums],
    normals: &[Vec3],
    spt: usize,
    shares: &TexelShares,
    set: &Directions,
    den: &[f32; 8],
) {
    let mut diff_pairs = 0u64;
    for (a, b) in exact.iter().zip(got) {
        diff_pairs += u64::from(a.visible.abs_diff(b.visible));
    }
    let pairs: u64 = exact
        .iter()
        .zip(normals)
        .enumerate()
        .map(|(i, (_, n))| {
            let share = shares.of_sample(i % spt);
            share.dirs().iter().filter(|d| d.dot(*n) > 0.0).count() as u64
        })
        .sum();
    let value = |sums: &[PointSums], t: usize| -> f64 {
        let range = t * spt..(t + 1) * spt;
        if shares.len() == 1 {
            let v: f64 = range
                .map(|i| {
                    let traced = set
                        .dirs()
                        .iter()
                        .filter(|d| d.dot(normals[i]) > 0.0)
                        .count();
                    f64::from(estimate_from_sums(&sums[i], den, set.len(), traced as u32).value)
                })
                .sum();
            v / spt as f64
        } else {
            let samples = range.map(|i| (i % spt, sums[i].num, normals[i]));
            f64::from(shares.texel_value(samples, None).0)
        }
    };
    let mut errors: Vec<f64> = (0..exact.len() / spt)
        .map(|t| (value(exact, t) - value(got, t)).abs())
        .collect();
    errors.sort_by(f64::total_cmp);
    let mean = errors.iter().sum::<f64>() / errors.len().max(1) as f64;
    let p99 = errors
        .get(((errors.len() as f64 * 0.99) as usize).min(errors.len().saturating_sub(1)))
        .copied()
        .unwrap_or(0.0);
    println!(
        "            vs exact per texel: mean {mean:.5}, p99 {p99:.5}, max {:.5}; visible-count difference {:.5} % of pairs",
        errors.last().copied().unwrap_or(0.0),
        100.0 * diff_pairs as f64 / pairs.max(1) as f64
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

/// The first few pairs on which an exact backend differs from the BVH,
/// with the brute force's verdict (`SKYLIT_BENCH_TIES=1`).
fn show_ties(
    exact: &[PointSums],
    got: &[PointSums],
    origins: &[Vec3],
    normals: &[Vec3],
    set: &Directions,
    occluders: &[[Vec3; 3]],
    bvh: &Bvh,
) {
    let brute = skylit_visibility::oracle::Packed::new(occluders);
    let mut shown = 0;
    for i in 0..exact.len() {
        if exact[i].visible == got[i].visible || shown >= 8 {
            continue;
        }
        for (j, d) in set.dirs().iter().enumerate() {
            if d.dot(normals[i]) <= 0.0 {
                continue;
            }
            let one = DirectionalJob {
                triangles: occluders,
                origins: &origins[i..=i],
                normals: &normals[i..=i],
                dirs: &set.dirs()[j..=j],
                weights: &set.weights()[j..=j],
                t_max: f32::INFINITY,
            };
            let mut s = [PointSums::default()];
            ParallelProjection.accumulate(&one, &mut s);
            let b = !bvh.occluded(origins[i], *d, f32::INFINITY);
            let o = !brute.occluded(origins[i], *d, f32::INFINITY);
            if (s[0].visible == 1) != b {
                let hit =
                    skylit_visibility::oracle::intersect(occluders, origins[i], *d, f32::INFINITY);
                println!(
                    "tie: point {i} {} n {} dir {j} {d}: bvh lit {b}, oracle lit {o}, parallel lit {}; nearest hit {hit:?}",
                    origins[i], normals[i], s[0].visible == 1
                );
                if let Some((_, t)) = hit {
                    println!("     triangle {:?}", occluders[t as usize]);
                }
                shown += 1;
            }
        }
    }
}
