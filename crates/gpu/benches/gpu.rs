//! GPU depth-map benchmark: the bench city (`shared/bench/city.gml`), the
//! atlas at its default texel size (or `--texel M`), the global set of 256
//! Fibonacci directions (`--directions N`), the sample points of every
//! covered texel (or `--fraction F` of them: a run of consecutive charts in
//! Morton order, as the bake batches them).
//!
//! Prints the adapter, then for each backend (`--backends
//! gpu,gpu-compute,depth-maps,parallel` by default: the GPU with its
//! fixed-function rasteriser, the GPU with the compute rasteriser, the CPU
//! depth maps with the same rule, the exact parallel projection as the
//! reference): wall
//! time (the GPU's includes upload, all passes and read-back; not opening
//! the device, timed apart), samples/s and pairs/s, and the error against
//! the exact result per texel (mean, 99th percentile, max) and against the
//! CPU depth maps. Fixed inputs, no randomness; the numbers go into the
//! notes, nothing asserts a time.
//!
//! `cargo bench -p skylit-gpu --bench gpu -- --fraction 0.1`

use std::time::Instant;

use glam::Vec3;
use skylit_bake::ao::{estimate_from_sums, global_denominators};
use skylit_bake::directional::chart_order;
use skylit_gpu::{GpuDepthMaps, Raster};
use skylit_sky::{Directions, Sky};
use skylit_testkit::bench::{arg, model, BenchCity};
use skylit_visibility::depthmap::{extent_m, DepthMapParams, DepthMaps};
use skylit_visibility::directional::{DirectionalBackend, DirectionalJob, PointSums};
use skylit_visibility::offset_ray_origin;
use skylit_visibility::parallel::ParallelProjection;

/// The sample points of the measured texels.
struct Samples {
    origins: Vec<Vec3>,
    normals: Vec<Vec3>,
    /// Texel index of each point.
    texel_of: Vec<u32>,
    texels: u32,
}

fn main() {
    let fraction: f64 = arg("--fraction").unwrap_or(1.0);
    let n_dirs: u32 = arg("--directions").unwrap_or(256);
    let texel: Option<f32> = arg("--texel");
    let backends: String =
        arg("--backends").unwrap_or_else(|| "gpu,gpu-compute,depth-maps,parallel".into());
    let Some(path) = model() else { return };

    // the device first: its adapter heads the output
    let t = Instant::now();
    let gpu = match GpuDepthMaps::new() {
        Ok(gpu) => Some(gpu),
        Err(e) => {
            println!("no GPU backend: {e}");
            None
        }
    };
    if let Some(gpu) = &gpu {
        println!(
            "adapter: {} (device opened in {:.2} s)",
            gpu.adapter_info(),
            t.elapsed().as_secs_f64()
        );
    }

    // scene, atlas, directions, points
    let t = Instant::now();
    let city = BenchCity::load(&path, texel);
    let (atlas, covered) = (&city.atlas, city.covered);
    let occluders = city.scene.triangle_corners();
    let set = Directions::fibonacci(n_dirs, Sky::Uniform).expect("directions");
    let samples = samples(&city, fraction);
    println!(
        "scene: {} triangles; texel {:.3} m; {} directions; measured {} texels ({:.1} % of {covered}), {} sample points (setup {:.1} s)",
        occluders.len(),
        atlas.texel_size_m,
        set.len(),
        samples.texels,
        100.0 * f64::from(samples.texels) / covered.max(1) as f64,
        samples.origins.len(),
        t.elapsed().as_secs_f64()
    );

    // the backends, all with the same rule
    let params = DepthMapParams::auto(atlas.texel_size_m, extent_m(&occluders));
    println!(
        "depth pixel {:.3} m, tiles of at most {} px",
        params.pixel_m, params.max_tile_px
    );
    let gpu = gpu.map(|g| g.with_params(params));
    let gpu_compute = if backends.contains("gpu-compute") {
        GpuDepthMaps::new()
            .ok()
            .map(|g| g.with_params(params).with_raster(Raster::Compute))
    } else {
        None
    };
    let cpu = DepthMaps { params };
    let job = DirectionalJob::new(
        &occluders,
        &samples.origins,
        &samples.normals,
        set.dirs(),
        set.weights(),
        f32::INFINITY,
    )
    .expect("a valid job");
    let den = global_denominators(&set);
    let mut results: Vec<(String, Vec<PointSums>)> = Vec::new();
    for name in backends.split(',') {
        let backend: &dyn DirectionalBackend = match (name, &gpu, &gpu_compute) {
            ("gpu", Some(g), _) => g,
            ("gpu-compute", _, Some(g)) => g,
            ("gpu" | "gpu-compute", _, _) => continue,
            ("depth-maps", _, _) => &cpu,
            ("parallel", _, _) => &ParallelProjection,
            (other, _, _) => {
                eprintln!("unknown backend {other}");
                continue;
            }
        };
        let mut sums = vec![PointSums::default(); samples.origins.len()];
        let t = Instant::now();
        let stats = backend.accumulate(&job, &mut sums);
        let secs = t.elapsed().as_secs_f64();
        let whole = secs * covered as f64 / f64::from(samples.texels.max(1));
        println!(
            "{name:>10}: {secs:8.2} s wall, {:8.3} M samples/s, {:8.1} M pairs/s; whole city ≈ {whole:.1} s",
            samples.origins.len() as f64 / secs / 1e6,
            stats.pairs as f64 / secs / 1e6,
        );
        results.push((name.to_string(), sums));
    }

    // errors: against the exact result and against the CPU depth maps
    let find = |n: &str| results.iter().find(|(name, _)| name == n).map(|(_, s)| s);
    for (reference, label) in [("parallel", "exact"), ("depth-maps", "cpu depth-maps")] {
        let Some(reference) = find(reference) else {
            continue;
        };
        for (name, sums) in &results {
            if sums == reference {
                continue;
            }
            let (mean, p99, max) = texel_error(reference, sums, &samples, &set, &den);
            println!(
                "{name:>10} vs {label}: per texel |ΔA| mean {mean:.5}, p99 {p99:.5}, max {max:.5}"
            );
        }
    }
}

/// The sample points of a Morton-order run of charts holding `fraction` of
/// the covered texels (all of them for 1).
fn samples(city: &BenchCity, fraction: f64) -> Samples {
    let order = chart_order(&city.scene, &city.atlas);
    let mut out = Samples {
        origins: Vec::new(),
        normals: Vec::new(),
        texel_of: Vec::new(),
        texels: 0,
    };
    city.texel_run(&order, fraction, |_, points| {
        for s in points {
            let n = s.n.normalize_or_zero();
            if s.p.is_finite() && n != Vec3::ZERO {
                out.origins.push(offset_ray_origin(s.p, n));
                out.normals.push(n);
                out.texel_of.push(out.texels);
            }
        }
        out.texels += 1;
        true
    });
    out
}

/// Per-texel |A − A_reference|: mean, 99th percentile, max.
fn texel_error(
    reference: &[PointSums],
    got: &[PointSums],
    samples: &Samples,
    set: &Directions,
    den: &[f32; 8],
) -> (f64, f64, f64) {
    let mut sum = vec![(0.0f64, 0.0f64, 0u32); samples.texels as usize];
    for i in 0..reference.len() {
        let traced = set
            .dirs()
            .iter()
            .filter(|d| d.dot(samples.normals[i]) > 0.0)
            .count() as u32;
        let a = estimate_from_sums(&reference[i], den, set.len(), traced).value;
        let b = estimate_from_sums(&got[i], den, set.len(), traced).value;
        let s = &mut sum[samples.texel_of[i] as usize];
        s.0 += f64::from(a);
        s.1 += f64::from(b);
        s.2 += 1;
    }
    let mut errors: Vec<f64> = sum
        .iter()
        .filter(|s| s.2 > 0)
        .map(|s| ((s.0 - s.1) / f64::from(s.2)).abs())
        .collect();
    errors.sort_by(f64::total_cmp);
    let mean = errors.iter().sum::<f64>() / errors.len().max(1) as f64;
    let p99 = errors
        .get(((errors.len() as f64 * 0.99) as usize).min(errors.len().saturating_sub(1)))
        .copied()
        .unwrap_or(0.0);
    (mean, p99, errors.last().copied().unwrap_or(0.0))
}
