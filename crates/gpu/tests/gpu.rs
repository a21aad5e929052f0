//! The GPU depth-map backend against the CPU one (same rule, same images):
//! the analytic scenes, a slice of the example city, tiling and
//! determinism. Runs on whatever adapter there is (lavapipe in CI); with no
//! adapter at all each test prints a note and passes, unless
//! `SKYLIT_REQUIRE_GPU` is set (scripts/test sets it, so CI fails when the
//! software driver is missing).

use glam::Vec3;
use skylit_gpu::{GpuDepthMaps, Raster};
use skylit_scene::Scene;
use skylit_sky::{Directions, Sky};
use skylit_visibility::depthmap::{extent_m, DepthMapParams, DepthMaps};
use skylit_visibility::directional::{DirectionalBackend, DirectionalJob, PointSums};
use skylit_visibility::offset_ray_origin;

/// The GPU backend, or `None` (with a note) where no adapter exists and
/// none is required.
fn gpu() -> Option<GpuDepthMaps> {
    match GpuDepthMaps::new() {
        Ok(gpu) => {
            eprintln!("adapter: {}", gpu.adapter_info());
            Some(gpu)
        }
        Err(e) => {
            skylit_testkit::skip(skylit_testkit::REQUIRE_GPU, e);
            None
        }
    }
}

/// Sample points: surface points and their unit normals.
struct Points {
    origins: Vec<Vec3>,
    normals: Vec<Vec3>,
}

impl Points {
    fn new(surface: impl IntoIterator<Item = (Vec3, Vec3)>) -> Points {
        let (origins, normals) = surface
            .into_iter()
            .map(|(p, n)| (offset_ray_origin(p, n), n))
            .unzip();
        Points { origins, normals }
    }
}

/// Both rasterisers.
const RASTERS: [Raster; 2] = [Raster::FixedFunction, Raster::Compute];

/// AO per point from the CPU and the GPU backend (rasteriser `raster`) with
/// the same rule.
fn ao_both(
    gpu: GpuDepthMaps,
    raster: Raster,
    triangles: &[[Vec3; 3]],
    points: &Points,
    dirs: &Directions,
    params: DepthMapParams,
) -> (GpuDepthMaps, Vec<f32>, Vec<f32>) {
    let job = DirectionalJob::new(
        triangles,
        &points.origins,
        &points.normals,
        dirs.dirs(),
        dirs.weights(),
        f32::INFINITY,
    )
    .expect("a valid job");
    let run = |backend: &dyn DirectionalBackend| {
        let mut out = vec![PointSums::default(); points.origins.len()];
        let stats = backend.accumulate(&job, &mut out);
        let ao: Vec<f32> = out
            .iter()
            .map(|s| s.num.iter().sum::<f32>() / dirs.horizontal_sum())
            .collect();
        (ao, stats.pairs)
    };
    let (cpu, cpu_pairs) = run(&DepthMaps { params });
    let gpu = gpu.with_params(params).with_raster(raster);
    let (on_gpu, gpu_pairs) = run(&gpu);
    assert_eq!(cpu_pairs, gpu_pairs, "both backends ask the same pairs");
    (gpu, cpu, on_gpu)
}

mod analytic {
    use super::*;
    use skylit_testkit::synthetic::{analytic, Site};

    /// The probes of every scene with `n` directions on rasteriser
    /// `raster`: GPU and CPU depth maps within 0.01 of each other, and with
    /// 1024 directions within 0.02 of the formula (the depth maps' bound).
    fn check_site(site: &Site, raster: Raster, n: u32) {
        let Some(mut gpu) = gpu() else { return };
        let dirs = Directions::fibonacci(n, Sky::Uniform).unwrap();
        for (name, scene, probes) in analytic(site) {
            let triangles = scene.triangle_corners();
            let params = DepthMapParams::auto(0.25, extent_m(&triangles));
            let points = Points::new(probes.iter().map(|p| (p.p, p.n)));
            let (cpu, on_gpu);
            (gpu, cpu, on_gpu) = ao_both(gpu, raster, &triangles, &points, &dirs, params);
            for ((probe, c), g) in probes.iter().zip(&cpu).zip(&on_gpu) {
                eprintln!(
                    "{name} ({raster:?}, {n} directions): {}: formula {:.4} cpu {c:.4} gpu {g:.4}",
                    probe.name, probe.uniform
                );
                assert!(
                    (c - g).abs() <= 0.01,
                    "{name}: {}: cpu {c} gpu {g}",
                    probe.name
                );
                if n >= 1024 {
                    assert!(
                        (f64::from(*g) - probe.uniform).abs() <= 0.02,
                        "{name}: {}: gpu {g}, formula {}",
                        probe.name,
                        probe.uniform
                    );
                }
            }
        }
    }

    #[test]
    fn analytic_scenes_match_the_cpu_depth_maps_in_local_coordinates() {
        check_site(&Site::local(), Raster::FixedFunction, 1024);
    }

    #[test]
    fn analytic_scenes_match_the_cpu_depth_maps_in_utm_coordinates() {
        check_site(&Site::utm(), Raster::FixedFunction, 1024);
    }

    /// Fewer directions: the compute rasteriser is slow on a software
    /// driver (it loops over pixels per triangle on the CPU's threads).
    #[test]
    fn analytic_scenes_match_the_cpu_depth_maps_with_the_compute_rasteriser() {
        check_site(&Site::local(), Raster::Compute, 128);
    }
}

mod city {
    use super::*;

    fn district() -> Option<Scene> {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/district.gml");
        match skylit_scene::load(&[path.into()], &skylit_read::ReadOptions::default()) {
            Ok((scene, _)) => Some(scene),
            Err(e) => panic!("examples/district.gml: {e}"),
        }
    }

    /// Points on every baked triangle: the centroid and two fixed
    /// barycentric points, with the triangle's normal.
    fn points_on(scene: &Scene) -> Points {
        let mut surface = Vec::new();
        for t in scene.triangles.iter().filter(|t| scene.is_baked(t)) {
            let [a, b, c] = t.p;
            let n = (b - a).cross(c - a);
            if n.length() < 1e-6 {
                continue;
            }
            let n = n.normalize();
            for (wa, wb) in [(1.0 / 3.0, 1.0 / 3.0), (0.6, 0.25), (0.15, 0.7)] {
                surface.push((a * wa + b * wb + c * (1.0 - wa - wb), n));
            }
        }
        Points::new(surface)
    }

    #[test]
    fn example_city_matches_the_cpu_depth_maps() {
        let Some(mut gpu) = gpu() else { return };
        let Some(scene) = district() else { return };
        let triangles = scene.triangle_corners();
        let points = points_on(&scene);
        let dirs = Directions::fibonacci(256, Sky::Uniform).unwrap();
        let params = DepthMapParams::auto(0.5, extent_m(&triangles));
        for raster in RASTERS {
            let (cpu, on_gpu);
            (gpu, cpu, on_gpu) = ao_both(gpu, raster, &triangles, &points, &dirs, params);
            let diffs: Vec<f32> = cpu
                .iter()
                .zip(&on_gpu)
                .map(|(c, g)| (c - g).abs())
                .collect();
            let mean = diffs.iter().sum::<f32>() / diffs.len() as f32;
            let max = diffs.iter().copied().fold(0.0, f32::max);
            let over = diffs.iter().filter(|d| **d > 0.01).count();
            eprintln!(
                "example city ({raster:?}): {} points, mean |gpu - cpu| {mean:.5}, max {max:.4}, {over} over 0.01",
                diffs.len()
            );
            assert!(mean <= 0.001, "{raster:?}: mean difference {mean}");
            // rasteriser ties (edge rules, rounding) flip single directions
            // of a few points
            assert!(
                over * 1000 <= diffs.len(),
                "{raster:?}: {over} of {} points differ by more than 0.01",
                diffs.len()
            );
        }
    }
}

mod backend {
    use super::*;

    /// A small city block: the courtyard scene with points on its floor.
    fn block() -> (Vec<[Vec3; 3]>, Points) {
        let scene = skylit_testkit::synthetic::square_courtyard(20.0, 10.0);
        let points = Points::new((0..400).map(|k| {
            let (x, y) = ((k % 20) as f32 - 9.5, (k / 20) as f32 - 9.5);
            (Vec3::new(x, y, 0.0), Vec3::Z)
        }));
        (scene.triangle_corners(), points)
    }

    fn sums(gpu: &GpuDepthMaps, triangles: &[[Vec3; 3]], points: &Points) -> Vec<PointSums> {
        let dirs = Directions::fibonacci(256, Sky::Uniform).unwrap();
        let job = DirectionalJob::new(
            triangles,
            &points.origins,
            &points.normals,
            dirs.dirs(),
            dirs.weights(),
            f32::INFINITY,
        )
        .expect("a valid job");
        let mut out = vec![PointSums::default(); points.origins.len()];
        gpu.accumulate(&job, &mut out);
        out
    }

    /// Free pairs that differ between two runs, and all free pairs.
    fn flipped(a: &[PointSums], b: &[PointSums]) -> (u32, u32) {
        let flipped = a
            .iter()
            .zip(b)
            .map(|(a, b)| a.visible.abs_diff(b.visible))
            .sum();
        (flipped, a.iter().map(|s| s.visible).sum())
    }

    #[test]
    fn tiling_does_not_change_the_sums() {
        let Some(mut gpu) = gpu() else { return };
        let (triangles, points) = block();
        let params = DepthMapParams::auto(0.25, extent_m(&triangles));
        let tiny_tiles = DepthMapParams {
            max_tile_px: 32,
            ..params
        };
        for raster in RASTERS {
            gpu = gpu.with_raster(raster);
            gpu.set_params(params);
            let whole = sums(&gpu, &triangles, &points);
            gpu.set_params(tiny_tiles);
            let tiled = sums(&gpu, &triangles, &points);
            // the same pixels; only ties at tile-local rounding (and, for
            // the fixed-function rasteriser, sub-pixel snapping and
            // clipping) may flip single directions
            let (flipped, pairs) = flipped(&whole, &tiled);
            eprintln!("tiling ({raster:?}): {flipped} of {pairs} free pairs differ");
            assert!(
                flipped * 1000 <= pairs,
                "{raster:?}: {flipped} of {pairs} differ"
            );
            assert!(whole.iter().any(|s| s.visible > 0 && s.visible < 256));
        }
    }

    #[test]
    fn both_rasterisers_draw_the_same_images() {
        let Some(gpu) = gpu() else { return };
        let (triangles, points) = block();
        let fixed = sums(&gpu, &triangles, &points);
        let gpu = gpu.with_raster(Raster::Compute);
        let compute = sums(&gpu, &triangles, &points);
        let (flipped, pairs) = flipped(&fixed, &compute);
        eprintln!("fixed-function vs compute: {flipped} of {pairs} free pairs differ");
        assert!(flipped * 1000 <= pairs, "{flipped} of {pairs} differ");
    }

    #[test]
    fn same_job_gives_bit_identical_sums() {
        let Some(gpu) = gpu() else { return };
        let (triangles, points) = block();
        assert_eq!(
            sums(&gpu, &triangles, &points),
            sums(&gpu, &triangles, &points)
        );
    }

    #[test]
    fn sums_are_added_to_what_the_caller_has() {
        let Some(gpu) = gpu() else { return };
        let (triangles, points) = block();
        let once = sums(&gpu, &triangles, &points);
        let dirs = Directions::fibonacci(256, Sky::Uniform).unwrap();
        let job = DirectionalJob::new(
            &triangles,
            &points.origins,
            &points.normals,
            dirs.dirs(),
            dirs.weights(),
            f32::INFINITY,
        )
        .expect("a valid job");
        let mut twice = once.clone();
        gpu.accumulate(&job, &mut twice);
        for (a, b) in once.iter().zip(&twice) {
            assert_eq!(b.visible, 2 * a.visible);
        }
    }

    #[test]
    fn an_empty_job_changes_nothing() {
        let Some(gpu) = gpu() else { return };
        let job = DirectionalJob::new(&[], &[], &[], &[Vec3::Z], &[1.0], f32::INFINITY)
            .expect("a valid job");
        assert_eq!(gpu.accumulate(&job, &mut []).pairs, 0);
        // no triangles: everything in front of its surface is free
        let origins = [Vec3::ZERO];
        let job = DirectionalJob::new(&[], &origins, &[Vec3::Z], &[Vec3::Z], &[1.0], f32::INFINITY)
            .expect("a valid job");
        let mut out = [PointSums::default()];
        assert_eq!(gpu.accumulate(&job, &mut out).pairs, 1);
        assert_eq!(out[0].visible, 1);
    }
}
