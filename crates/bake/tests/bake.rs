//! Integration tests of the bake stage: the AO estimator against the
//! analytic references of `DESIGN.md`, at local and georeferenced
//! placement, its convergence and its determinism.

/// Analytic test scenes, built in f64 world coordinates and moved into a
/// local frame the way the scene stage does (subtract an f64 origin, then
/// round to f32).
mod scenes {
    use glam::DVec3;
    pub use skylit_testkit::world::{to_local, World};

    /// A long street canyon along y centred on `c` (floor at `c.z`): two
    /// closed boxes `thick` wide, gap `w`, height `h`, length `len`, on a
    /// large ground plane.
    pub fn street_canyon(c: DVec3, w: f64, h: f64, len: f64) -> World {
        let mut world = World::default();
        world.ground(c, len);
        let thick = 10.0;
        world.closed_box(
            c + DVec3::new(-w / 2.0 - thick, -len / 2.0, 0.0),
            c + DVec3::new(-w / 2.0, len / 2.0, h),
        );
        world.closed_box(
            c + DVec3::new(w / 2.0, -len / 2.0, 0.0),
            c + DVec3::new(w / 2.0 + thick, len / 2.0, h),
        );
        world
    }

    /// A circular well of radius `r` and depth `h` (a thin wall of `segments`
    /// quads whose flat sides touch the circle... outside it by at most
    /// r (1/cos(π/segments) − 1)), floor at `c.z`.
    pub fn circular_well(c: DVec3, r: f64, h: f64, segments: usize) -> World {
        let mut world = World::default();
        world.ground(c, 4.0 * r);
        // corners on a circle of radius r / cos(π/m): the flat sides are tangent to r
        let rc = r / (std::f64::consts::PI / segments as f64).cos();
        let corner = |k: usize| {
            let a = std::f64::consts::TAU * k as f64 / segments as f64;
            c + DVec3::new(rc * a.cos(), rc * a.sin(), 0.0)
        };
        for k in 0..segments {
            let (a, b) = (corner(k), corner(k + 1));
            world.quad(a, b, b + DVec3::Z * h, a + DVec3::Z * h);
        }
        world
    }

    /// A square courtyard of side `l` and height `h`: four closed wall boxes.
    pub fn square_courtyard(c: DVec3, l: f64, h: f64) -> World {
        let mut world = World::default();
        world.ground(c, 4.0 * l);
        let (s, t) = (l / 2.0, 8.0);
        let b = |x0: f64, y0: f64, x1: f64, y1: f64| {
            (c + DVec3::new(x0, y0, 0.0), c + DVec3::new(x1, y1, h))
        };
        for (lo, hi) in [
            b(-s - t, -s - t, s + t, -s),
            b(-s - t, s, s + t, s + t),
            b(-s - t, -s, -s, s),
            b(s, -s, s + t, s),
        ] {
            world.closed_box(lo, hi);
        }
        world
    }

    /// The placements each reference runs at: world origin at the local
    /// origin, the scene 2 km off the local origin, and the scene at UTM
    /// coordinates moved to a local origin about 2 km away.
    pub fn placements() -> [(&'static str, DVec3, DVec3); 3] {
        [
            ("local", DVec3::ZERO, DVec3::ZERO),
            (
                "local offset",
                DVec3::new(2000.0, -2000.0, 0.0),
                DVec3::ZERO,
            ),
            (
                "utm",
                DVec3::new(390_000.0, 5_819_000.0, 34.0),
                DVec3::new(388_000.0, 5_821_000.0, 0.0),
            ),
        ]
    }
}

/// AO against the closed-form references of DESIGN.md.
mod analytic {
    use super::scenes::{
        circular_well, placements, square_courtyard, street_canyon, to_local, World,
    };
    use glam::{DVec3, Vec3};
    use skylit_bake::ao::{AoEngine, AoSettings};
    use skylit_sky::{Sampling, Sky};
    use skylit_visibility::Bvh;

    const TOLERANCE: f32 = 0.01;

    /// Per-point directions, one global set and interleaved sets, at 1024
    /// directions.
    fn samplings() -> [Sampling; 3] {
        [
            Sampling::PerPoint { rays: 1024 },
            Sampling::Global {
                directions: 1024,
                sets: 1,
            },
            Sampling::Global {
                directions: 1024,
                sets: 3,
            },
        ]
    }

    fn engine(world: &World, origin: DVec3, sky: Sky, sampling: Sampling) -> AoEngine {
        let bvh = Bvh::build(&world.local(origin));
        bvh.assert_well_formed();
        AoEngine::new(
            bvh,
            AoSettings {
                sky,
                sampling,
                max_distance: None,
            },
        )
        .unwrap()
    }

    /// Points sampled per check: the reference point moved up to 1 cm in its
    /// tangent plane (A does not change measurably), so that each gets its
    /// own per-point direction pattern.
    const JITTERED: usize = 16;

    /// Checks `expected` at the world point `p` (normal `n`) of the scene
    /// built by `make` around each placement: every estimate within
    /// `TOLERANCE`, and the placements' means within 0.005 of each other
    /// (means, because per-point patterns are seeded from local positions,
    /// which differ between placements: single values differ by sampling
    /// noise, while a precision problem would shift them all).
    fn check(
        name: &str,
        make: impl Fn(DVec3) -> World,
        p: DVec3,
        n: Vec3,
        sky: Sky,
        expected: f32,
    ) {
        let (t, b) = skylit_sky::tangent_frame(n);
        let jitter = |k: usize| {
            let a = k as f64 * 2.399_963;
            let r = 0.01 * ((k as f64 + 0.5) / JITTERED as f64).sqrt();
            t.as_dvec3() * (r * a.cos()) + b.as_dvec3() * (r * a.sin())
        };
        for sampling in samplings() {
            let mut means = Vec::new();
            for (placement, centre, origin) in placements() {
                let world = make(centre);
                let engine = engine(&world, origin, sky, sampling);
                let mut sum = 0.0;
                for k in 0..JITTERED {
                    let value = engine
                        .estimate(to_local(centre + p + jitter(k), origin), n)
                        .value;
                    assert!(
                        (value - expected).abs() <= TOLERANCE,
                        "{name} {sampling:?} {placement}: {value} vs {expected}"
                    );
                    sum += value;
                }
                means.push(sum / JITTERED as f32);
            }
            let spread = means.iter().fold(f32::MIN, |a, &b| a.max(b))
                - means.iter().fold(f32::MAX, |a, &b| a.min(b));
            assert!(
                spread <= 0.005,
                "{name} {sampling:?}: placements disagree: {means:?} (expected {expected})"
            );
        }
    }

    #[test]
    fn open_ground_is_exactly_one() {
        for sampling in samplings() {
            for (_, centre, origin) in placements() {
                let mut world = World::default();
                world.ground(centre, 1000.0);
                let p = to_local(centre, origin);
                let uniform = engine(&world, origin, Sky::Uniform, sampling).estimate(p, Vec3::Z);
                assert_eq!(uniform.value, 1.0, "{sampling:?}");
                assert_eq!(uniform.std_error, 0.0);
                let cie = engine(&world, origin, Sky::CieOvercast, sampling)
                    .estimate(p, Vec3::Z)
                    .value;
                match sampling {
                    Sampling::Global { .. } => assert_eq!(cie, 1.0),
                    Sampling::PerPoint { .. } => {
                        assert!((cie - 1.0).abs() <= TOLERANCE, "{cie}")
                    }
                }
            }
        }
    }

    fn wall(c: DVec3) -> World {
        let mut world = World::default();
        world.ground(c, 2000.0);
        world.closed_box(
            c + DVec3::new(-20.0, -500.0, 0.0),
            c + DVec3::new(0.0, 500.0, 1000.0),
        );
        world
    }

    #[test]
    fn vertical_wall_is_half_uniform_and_0_396_cie() {
        let p = DVec3::new(0.0, 0.0, 10.0);
        check("wall", wall, p, Vec3::X, Sky::Uniform, 0.5);
        check("wall", wall, p, Vec3::X, Sky::CieOvercast, 0.396);
    }

    #[test]
    fn street_canyon_floor_midpoint() {
        for (w, h) in [(10.0f64, 10.0f64), (20.0, 10.0), (10.0, 25.0)] {
            let len = 60.0 * w.max(h);
            let expected = (w / (w * w + 4.0 * h * h).sqrt()) as f32;
            check(
                "canyon floor",
                |c| street_canyon(c, w, h, len),
                DVec3::ZERO,
                Vec3::Z,
                Sky::Uniform,
                expected,
            );
        }
    }

    #[test]
    fn street_canyon_off_centre_floor_point() {
        let (w, h) = (20.0f64, 12.0f64);
        for x in [-7.0f64, 4.0, 9.0] {
            let (d1, d2) = (w / 2.0 + x, w / 2.0 - x);
            let (a1, a2) = ((d1 / h).atan(), (d2 / h).atan());
            let expected = ((a1.sin() + a2.sin()) / 2.0) as f32;
            let p = DVec3::new(x, 0.0, 0.0);
            check(
                "canyon off-centre",
                |c| street_canyon(c, w, h, 60.0 * w),
                p,
                Vec3::Z,
                Sky::Uniform,
                expected,
            );
        }
    }

    #[test]
    fn street_canyon_wall_point_at_height() {
        let (w, h) = (15.0f64, 20.0f64);
        for z in [0.5f64, 5.0, 12.0, 19.0] {
            let e = (1.0 - (h - z) / (w * w + (h - z) * (h - z)).sqrt()) / 2.0;
            // on the inner face of the left wall, facing +x
            let p = DVec3::new(-w / 2.0, 0.0, z);
            check(
                "canyon wall",
                |c| street_canyon(c, w, h, 60.0 * h),
                p,
                Vec3::X,
                Sky::Uniform,
                e as f32,
            );
        }
    }

    #[test]
    fn circular_well_floor_centre() {
        for (r, h) in [(10.0f64, 10.0f64), (5.0, 20.0), (20.0, 8.0)] {
            let expected = (r * r / (r * r + h * h)) as f32;
            check(
                "well",
                |c| circular_well(c, r, h, 256),
                DVec3::ZERO,
                Vec3::Z,
                Sky::Uniform,
                expected,
            );
        }
    }

    #[test]
    fn square_courtyard_centre() {
        for (l, h) in [(20.0f64, 10.0f64), (10.0, 20.0), (40.0, 12.0)] {
            let a = l / (2.0 * h);
            let s = a / (1.0 + a * a).sqrt();
            let expected = (4.0 / std::f64::consts::PI * s * s.atan()) as f32;
            check(
                "courtyard",
                |c| square_courtyard(c, l, h),
                DVec3::ZERO,
                Vec3::Z,
                Sky::Uniform,
                expected,
            );
        }
    }

    #[test]
    fn point_under_the_ground_and_inside_a_box_is_dark() {
        let world = street_canyon(DVec3::ZERO, 10.0, 10.0, 600.0);
        let e = engine(&world, DVec3::ZERO, Sky::Uniform, Sampling::default());
        assert_eq!(e.estimate(Vec3::new(0.0, 0.0, -1.0), Vec3::Z).value, 0.0);
        assert_eq!(e.estimate(Vec3::new(-10.0, 0.0, 5.0), Vec3::Z).value, 0.0);
    }

    #[test]
    fn max_distance_ignores_far_occluders() {
        let world = street_canyon(DVec3::ZERO, 10.0, 10.0, 600.0);
        let bvh = Bvh::build(&world.local(DVec3::ZERO));
        let near = AoEngine::new(
            bvh,
            AoSettings {
                max_distance: Some(1.0),
                sampling: skylit_sky::Sampling::PerPoint { rays: 1024 },
                ..AoSettings::default()
            },
        )
        .unwrap();
        // walls are 5 m away: within 1 m nothing occludes
        assert_eq!(near.estimate(Vec3::ZERO, Vec3::Z).value, 1.0);
    }
}

/// The estimator converges and reports its error honestly.
mod convergence {
    use super::scenes::{street_canyon, to_local};
    use glam::{DVec3, Vec3};
    use skylit_bake::ao::{AoEngine, AoSettings};
    use skylit_visibility::Bvh;

    /// RMS error and mean reported standard error over 200 floor points of a
    /// canyon at `rays` directions each.
    fn rms_error(rays: u32) -> (f64, f64) {
        let (w, h) = (20.0f64, 12.0f64);
        let world = street_canyon(DVec3::ZERO, w, h, 60.0 * w);
        let bvh = Bvh::build(&world.local(DVec3::ZERO));
        let engine = AoEngine::new(
            bvh,
            AoSettings {
                sampling: skylit_sky::Sampling::PerPoint { rays },
                ..AoSettings::default()
            },
        )
        .unwrap();
        let (mut sq, mut se) = (0.0, 0.0);
        let count = 200;
        for k in 0..count {
            let x = -9.0 + 18.0 * (k as f64 + 0.5) / count as f64;
            let y = (k as f64 * 7.3) % 100.0 - 50.0;
            let (a1, a2) = (((w / 2.0 + x) / h).atan(), ((w / 2.0 - x) / h).atan());
            let expected = (a1.sin() + a2.sin()) / 2.0;
            let e = engine.estimate(to_local(DVec3::new(x, y, 0.0), DVec3::ZERO), Vec3::Z);
            sq += (f64::from(e.value) - expected).powi(2);
            se += f64::from(e.std_error);
        }
        ((sq / count as f64).sqrt(), se / count as f64)
    }

    #[test]
    fn error_shrinks_at_least_as_fast_as_one_over_sqrt_n() {
        let errors: Vec<(f64, f64)> = [64, 256, 1024].into_iter().map(rms_error).collect();
        eprintln!("(RMS error, mean reported std error) at 64, 256, 1024 directions: {errors:?}");
        for pair in errors.windows(2) {
            // 4× the directions must at least halve the RMS error
            assert!(pair[1].0 <= pair[0].0 / 2.0, "{errors:?}");
        }
        for &(rms, std_error) in &errors {
            // the reported standard error is conservative but of the right order
            assert!(std_error >= rms && std_error <= 20.0 * rms, "{errors:?}");
        }
    }
}

/// Same input, same bits, whatever the thread count.
mod determinism {
    use super::scenes::street_canyon;
    use glam::{DVec3, Vec3};
    use skylit_bake::ao::{AoEngine, AoSettings};
    use skylit_sky::{Sampling, Sky};
    use skylit_visibility::Bvh;

    #[test]
    fn estimate_many_is_bit_identical_on_1_and_2_threads() {
        let world = street_canyon(DVec3::ZERO, 12.0, 18.0, 1000.0);
        let bvh = Bvh::build(&world.local(DVec3::ZERO));
        let points: Vec<(Vec3, Vec3)> = (0..3000)
            .map(|k| {
                let t = k as f32 / 3000.0;
                if k % 2 == 0 {
                    (Vec3::new(-5.9 + 11.8 * t, 400.0 * t - 200.0, 0.0), Vec3::Z)
                } else {
                    (Vec3::new(-6.0, 300.0 - 600.0 * t, 18.0 * t), Vec3::X)
                }
            })
            .collect();
        for settings in [
            AoSettings {
                sampling: Sampling::PerPoint { rays: 64 },
                ..AoSettings::default()
            },
            AoSettings {
                sky: Sky::CieOvercast,
                sampling: Sampling::Global {
                    directions: 128,
                    sets: 3,
                },
                ..AoSettings::default()
            },
        ] {
            let engine = AoEngine::new(bvh.clone(), settings).unwrap();
            let run = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| engine.estimate_many_counted(&points))
            };
            let ((one, s1), (two, s2)) = (run(1), run(2));
            let bits = |v: &[skylit_bake::ao::Estimate]| {
                v.iter()
                    .map(|e| (e.value.to_bits(), e.std_error.to_bits(), e.rays_traced))
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&one), bits(&two));
            assert_eq!(s1, s2);
            // and the batch equals single calls
            assert_eq!(one[17], engine.estimate(points[17].0, points[17].1));
            assert!(s1.rays > 0);
        }
    }
}

/// The per-direction backends in the bake: the analytic references on
/// every backend, the texel bake identical to the ray path for exact
/// backends, and the depth images close to exact on the bench city.
mod directional_backends {
    use glam::Vec3;
    use skylit_atlas::{Atlas, AtlasOptions};
    use skylit_bake::ao::{AoEngine, AoSettings};
    use skylit_bake::directional::{
        bake_lightmaps_directional, chart_order, estimate_points, DirectionalBake,
    };
    use skylit_bake::lightmap::bake_lightmaps;
    use skylit_scene::Scene;
    use skylit_sky::{DirectionSets, Sampling, Sky};
    use skylit_testkit::synthetic::{analytic, Site};
    use skylit_visibility::depthmap::{extent_m, DepthMapParams, DepthMaps};
    use skylit_visibility::directional::{BvhDirectional, DirectionalBackend};
    use skylit_visibility::parallel::ParallelProjection;
    use skylit_visibility::Bvh;
    use std::sync::Arc;

    /// The texel size the depth images are sized for in the analytic
    /// checks (about the bench city's automatic texel, 0.56 m).
    const TEXEL_M: f32 = 0.5;

    /// Points per probe for the depth images (see the analytic test).
    const JITTERED: usize = 16;

    #[test]
    fn analytic_scenes_pass_on_every_backend() {
        let sets = DirectionSets::interleaved(1024, Sky::Uniform, 3).unwrap();
        for site in [Site::local(), Site::utm()] {
            for (name, scene, probes) in analytic(&site) {
                let occluders = scene.triangle_corners();
                let bvh = Bvh::build(&occluders);
                let bvh_backend = BvhDirectional { bvh: &bvh };
                let depth = DepthMaps {
                    params: DepthMapParams::auto(TEXEL_M, extent_m(&occluders)),
                };
                let backends: [(&dyn DirectionalBackend, f64); 3] = [
                    (&bvh_backend, 0.01),
                    (&ParallelProjection, 0.01),
                    (&depth, 0.02),
                ];
                // each probe, and copies of it spread over one depth pixel
                // in its tangent plane: a depth image's answer depends on
                // where in its pixel a point falls, so its error is a mean
                // over pixel phase, as over a light map's texels
                let points: Vec<(Vec3, Vec3)> = probes
                    .iter()
                    .flat_map(|p| {
                        let (t, b) = skylit_sky::tangent_frame(p.n);
                        (0..JITTERED).map(move |k| {
                            let a = k as f32 * 2.399_963;
                            let r = TEXEL_M / 2.0 * ((k as f32 + 0.5) / JITTERED as f32).sqrt();
                            let q = if k == 0 {
                                p.p
                            } else {
                                p.p + t * (r * a.cos()) + b * (r * a.sin())
                            };
                            (q, p.n)
                        })
                    })
                    .collect();
                for (backend, tolerance) in backends {
                    let bake = DirectionalBake {
                        backend,
                        occluders: &occluders,
                        sets: &sets,
                        max_distance: None,
                        batch_points: 1000,
                    };
                    let (estimates, _) = estimate_points(&bake, &points).unwrap();
                    for (probe, e) in probes.iter().zip(estimates.chunks(JITTERED)) {
                        // exact backends at the probe itself, depth maps on the mean
                        let value = if backend.name() == "depth-maps" {
                            e.iter().map(|e| f64::from(e.value)).sum::<f64>() / JITTERED as f64
                        } else {
                            f64::from(e[0].value)
                        };
                        let error = (value - probe.uniform).abs();
                        assert!(
                            error <= tolerance,
                            "{name} {} {:?} on {}: {value} vs {}",
                            probe.name,
                            site.crs,
                            backend.name(),
                            probe.uniform
                        );
                    }
                }
            }
        }
    }

    /// A street canyon in UTM coordinates and its atlas at 1 m texels (4
    /// samples a texel, the default).
    fn canyon_at_1_m_texels() -> (Scene, Atlas) {
        let scene = Site::utm().street_canyon(10.0, 12.0, 60.0);
        let atlas = Atlas::build(
            &scene,
            &AtlasOptions {
                texel_size_m: Some(1.0),
                page_size: 256,
                ..AtlasOptions::default()
            },
        )
        .unwrap();
        (scene, atlas)
    }

    #[test]
    fn exact_backends_bake_the_same_pages_as_the_ray_path() {
        let (scene, atlas) = canyon_at_1_m_texels();
        let occluders = scene.triangle_corners();
        let bvh = Arc::new(Bvh::build(&occluders));
        let mut one_set = None;
        for count in [1, 3] {
            let settings = AoSettings {
                sampling: Sampling::Global {
                    directions: 64,
                    sets: count,
                },
                ..AoSettings::default()
            };
            let rays = bake_lightmaps(&scene, &atlas, &bvh, settings, None, &|_| {}).unwrap();
            let sets = DirectionSets::interleaved(64, Sky::Uniform, count).unwrap();
            let bvh_backend = BvhDirectional { bvh: &bvh };
            let backends: [&dyn DirectionalBackend; 2] = [&bvh_backend, &ParallelProjection];
            for backend in backends {
                // small batches, so that charts are split between them
                let bake = DirectionalBake {
                    backend,
                    occluders: &occluders,
                    sets: &sets,
                    max_distance: None,
                    batch_points: 500,
                };
                let maps =
                    bake_lightmaps_directional(&scene, &atlas, &bake, None, &|_| {}).unwrap();
                assert_eq!(maps.stats.texels, rays.stats.texels);
                assert_eq!(maps.stats.rays, rays.stats.rays, "{}", backend.name());
                if backend.name() == "bvh" {
                    // the same rays through the same BVH: the same bits
                    assert!(maps.pages == rays.pages, "bvh: pages differ");
                    continue;
                }
                // the parallel projection agrees with the brute force where
                // the BVH misses a hit of a ray lying exactly in a box face
                // (axis-aligned walls, a direction with a zero component: 13
                // of 2.6 M pairs here), so a few texels may differ, by little
                let (mut differing, mut covered) = (0, 0);
                for (a, b) in maps.pages.iter().zip(&rays.pages) {
                    assert_eq!(a.covered, b.covered);
                    for ((x, y), c) in a.values.iter().zip(&b.values).zip(&a.covered) {
                        covered += usize::from(*c);
                        if c & (x != y) {
                            differing += 1;
                            assert!((x - y).abs() < 0.05, "parallel {x} vs ray path {y}");
                        }
                    }
                }
                assert!(
                    differing * 1000 <= covered,
                    "{differing} of {covered} texels differ"
                );
            }
            // three sets are not one set: neighbouring texels see others
            match &one_set {
                None => one_set = Some(rays),
                Some(one) => assert!(one.pages != rays.pages),
            }
        }
        let rays = one_set.expect("one set baked");
        // and the bake shades: the canyon floor is darker than open ground
        let covered: Vec<f32> = rays.pages[0]
            .values
            .iter()
            .zip(&rays.pages[0].covered)
            .filter(|(_, c)| **c)
            .map(|(v, _)| *v)
            .collect();
        assert!(covered.iter().any(|v| *v < 0.5) && covered.iter().any(|v| *v > 0.9));
    }

    #[test]
    fn a_texels_shares_give_the_whole_sets_value_at_a_quarter_of_the_rays() {
        // a canyon at 1 m texels, 4 samples a texel, 256 global directions
        let (scene, atlas) = canyon_at_1_m_texels();
        assert_eq!(atlas.options.samples_per_texel, 4);
        let settings = AoSettings {
            sampling: Sampling::Global {
                directions: 256,
                sets: 1,
            },
            ..AoSettings::default()
        };
        let engine = AoEngine::new(Bvh::build(&scene.triangle_corners()), settings).unwrap();
        let split =
            bake_lightmaps(&scene, &atlas, engine.shared_bvh(), settings, None, &|_| {}).unwrap();
        // every sample with the whole set, the texel the mean of its samples
        let (mut errors, mut whole_rays) = (Vec::new(), 0u64);
        for chart in 0..atlas.charts.len() as u32 {
            atlas.for_each_texel(&scene, chart, |t, samples| {
                let e: Vec<_> = samples.iter().map(|s| engine.estimate(s.p, s.n)).collect();
                whole_rays += e.iter().map(|e| u64::from(e.rays_traced)).sum::<u64>();
                let whole = e.iter().map(|e| e.value).sum::<f32>() / e.len() as f32;
                let page = &split.pages[t.page as usize];
                let got = page.values[(t.y * page.width + t.x) as usize];
                errors.push(f64::from((got - whole).abs()));
            });
        }
        // a texel's samples trace 256 directions between them, not each
        assert_eq!(split.stats.texels as usize, errors.len());
        assert!(split.stats.rays <= split.stats.texels * 256);
        assert!(
            split.stats.rays * 4 == whole_rays,
            "{} {whole_rays}",
            split.stats.rays
        );
        // and give the texel nearly the same value
        errors.sort_by(f64::total_cmp);
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        let p99 = errors[errors.len() * 99 / 100];
        println!(
            "shares vs whole set per texel: mean {mean:.5}, p99 {p99:.5}, max {:.5}",
            errors[errors.len() - 1]
        );
        assert!(mean < 0.01 && p99 < 0.03, "mean {mean}, p99 {p99}");
    }

    #[test]
    fn depth_maps_stay_within_0_02_of_exact_on_the_bench_city() {
        let Some(path) = skylit_testkit::bench_city() else {
            return;
        };
        let (scene, _) = skylit_scene::load(&[path], &skylit_read::ReadOptions::default()).unwrap();
        let atlas = Atlas::build(&scene, &AtlasOptions::default()).unwrap();
        let occluders = scene.triangle_corners();

        // the texels of a run of charts in the bake's order, in the middle
        let order = chart_order(&scene, &atlas);
        let (mut points, mut texel_of) = (Vec::new(), Vec::new());
        let mut texels = 0usize;
        for &chart in &order[order.len() / 2..] {
            if texels >= 15_000 {
                break;
            }
            atlas.for_each_texel(&scene, chart, |_, samples| {
                points.extend(samples.iter().map(|s| (s.p, s.n)));
                texel_of.extend(std::iter::repeat_n(texels, samples.len()));
                texels += 1;
            });
        }
        let sets = DirectionSets::interleaved(64, Sky::Uniform, 1).unwrap();
        let run = |backend: &dyn DirectionalBackend| {
            let bake = DirectionalBake {
                backend,
                occluders: &occluders,
                sets: &sets,
                max_distance: None,
                batch_points: 1 << 20,
            };
            let values: Vec<f32> = estimate_points(&bake, &points)
                .unwrap()
                .0
                .iter()
                .map(|e| e.value)
                .collect();
            let mut per_texel = vec![0.0f64; texels];
            for (v, &t) in values.iter().zip(&texel_of) {
                per_texel[t] += f64::from(*v) / atlas.options.samples_per_texel as f64;
            }
            per_texel
        };
        let exact = run(&ParallelProjection);
        let params = DepthMapParams::auto(atlas.texel_size_m, extent_m(&occluders));
        let approx = run(&DepthMaps { params });
        let mut errors: Vec<f64> = exact
            .iter()
            .zip(&approx)
            .map(|(a, b)| (a - b).abs())
            .collect();
        errors.sort_by(f64::total_cmp);
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        let p99 = errors[errors.len() * 99 / 100];
        eprintln!(
            "bench city, {texels} texels at {:.2} m, 64 directions: depth maps vs exact per texel: mean {mean:.4}, p99 {p99:.4}",
            atlas.texel_size_m
        );
        assert!(mean <= 0.02, "mean {mean}");
        assert!(
            exact.iter().any(|v| *v < 0.6),
            "a part of the city that shades itself"
        );
    }
}
