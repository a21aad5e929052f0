//! Integration tests of the visibility stage: the BVH against the
//! brute-force oracle, the validator, and self-intersection avoidance.

use glam::Vec3;
use skylit_visibility::{offset_ray_origin, oracle, Bvh, Ray};

/// Test scenes and a deterministic random source.
mod scenes {
    use glam::{DVec3, Vec3};
    use skylit_testkit::world::World;
    pub use skylit_testkit::Rng;

    /// A generated city: `nx × ny` boxes on 40 m lots with random
    /// footprints and heights, on a ground plane with a 60 m border.
    pub fn box_city(nx: usize, ny: usize, seed: u64) -> Vec<[Vec3; 3]> {
        let mut rng = Rng(seed);
        let mut world = World::default();
        let (w, h) = (nx as f32 * 40.0, ny as f32 * 40.0);
        let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z).as_dvec3();
        world.quad(
            p(-60.0, -60.0, 0.0),
            p(w + 60.0, -60.0, 0.0),
            p(w + 60.0, h + 60.0, 0.0),
            p(-60.0, h + 60.0, 0.0),
        );
        for i in 0..nx {
            for j in 0..ny {
                let size = rng.range(14.0, 32.0);
                let x = i as f32 * 40.0 + rng.range(2.0, 38.0 - size);
                let y = j as f32 * 40.0 + rng.range(2.0, 38.0 - size);
                let height = (rng.range(0.0, 1.0) * 2.5).exp() * 6.0;
                world.closed_box(p(x, y, 0.0), p(x + size, y + size * 0.8, height));
            }
        }
        // every coordinate came from f32: the frame at 0 gives them back exactly
        world.local(DVec3::ZERO)
    }
}

/// The BVH answers exactly what the brute-force oracle answers.
mod against_oracle {
    use super::scenes::{box_city, Rng};
    use super::*;

    fn random_rays(triangles: &[[Vec3; 3]], count: usize, seed: u64) -> Vec<(Ray, f32)> {
        let mut rng = Rng(seed);
        (0..count)
            .map(|k| {
                // half from surface points (offset), half from anywhere in the city's box
                let origin = if k % 2 == 0 {
                    let t = triangles[(rng.next_u64() % triangles.len() as u64) as usize];
                    let (mut u, mut v) = (rng.f32(), rng.f32());
                    if u + v > 1.0 {
                        (u, v) = (1.0 - u, 1.0 - v);
                    }
                    let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
                    offset_ray_origin(t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v, n)
                } else {
                    Vec3::new(
                        rng.range(-80.0, 900.0),
                        rng.range(-80.0, 900.0),
                        rng.range(-5.0, 80.0),
                    )
                };
                let t_max = if k % 3 == 0 {
                    rng.range(1.0, 200.0)
                } else {
                    f32::INFINITY
                };
                (
                    Ray {
                        origin,
                        dir: rng.unit(),
                    },
                    t_max,
                )
            })
            .collect()
    }

    #[test]
    fn occlusion_matches_brute_force_on_100k_rays_in_a_box_city() {
        let triangles = box_city(20, 20, 7);
        let bvh = Bvh::build(&triangles);
        bvh.assert_well_formed();
        let mut occluded = 0;
        for (ray, t_max) in random_rays(&triangles, 100_000, 11) {
            let expected = oracle::occluded(&triangles, ray.origin, ray.dir, t_max);
            assert_eq!(
                bvh.occluded(ray.origin, ray.dir, t_max),
                expected,
                "ray {ray:?} t_max {t_max}"
            );
            occluded += usize::from(expected);
        }
        // both outcomes must be well represented for the test to mean anything
        assert!(
            occluded > 20_000 && occluded < 80_000,
            "{occluded} occluded"
        );
    }

    #[test]
    fn nearest_hit_matches_brute_force() {
        let triangles = box_city(8, 8, 3);
        let bvh = Bvh::build(&triangles);
        for (ray, t_max) in random_rays(&triangles, 20_000, 5) {
            let expected = oracle::intersect(&triangles, ray.origin, ray.dir, t_max);
            let got = bvh.intersect(ray.origin, ray.dir, t_max);
            assert_eq!(got.is_some(), expected.is_some(), "ray {ray:?}");
            if let (Some(h), Some((t_oracle, _))) = (got, expected) {
                // the oracle's t is the least computed t; the BVH may skip a box whose
                // entry rounds past a near-coplanar hit, but only within rounding
                assert!(
                    h.t >= t_oracle && h.t - t_oracle <= 1e-4 * t_oracle.max(1.0),
                    "ray {ray:?}: {} vs {t_oracle}",
                    h.t
                );
                // same distance; the triangle may differ only where two share the point
                let t = triangles[h.triangle as usize];
                let p = t[0] + (t[1] - t[0]) * h.u + (t[2] - t[0]) * h.v;
                assert!((p - (ray.origin + ray.dir * h.t)).length() < 1e-3);
            }
        }
    }

    #[test]
    fn batch_matches_single_rays_and_counts_work() {
        let triangles = box_city(6, 6, 9);
        let bvh = Bvh::build(&triangles);
        let rays: Vec<Ray> = random_rays(&triangles, 5_000, 2)
            .into_iter()
            .map(|r| r.0)
            .collect();
        let mut out = vec![false; rays.len()];
        let stats = bvh.occluded_batch(&rays, 50.0, &mut out);
        for (ray, &o) in rays.iter().zip(&out) {
            assert_eq!(o, bvh.occluded(ray.origin, ray.dir, 50.0));
        }
        assert_eq!(stats.rays, 5_000);
        assert!(stats.nodes_visited >= 5_000 && stats.packs_tested > 0);
    }

    #[test]
    fn london_lod2_occlusion_matches_brute_force_on_100k_rays() {
        let Some(path) = skylit_testkit::data("london_lod2_citygml20/London_LOD2.gml") else {
            return;
        };
        let (scene, _) = skylit_scene::load(&[path], &skylit_read::ReadOptions::default())
            .expect("London loads");
        let triangles: Vec<[Vec3; 3]> = scene.triangles.iter().map(|t| t.p).collect();
        assert!(triangles.len() > 1000, "{} triangles", triangles.len());
        eprintln!("London: {} triangles", triangles.len());
        let bvh = Bvh::build(&triangles);
        bvh.assert_well_formed();
        // rays from the surfaces and from anywhere in the model's box
        let (lo, hi) = bvh.bounds();
        let mut rng = Rng(2024);
        let brute = oracle::Packed::new(&triangles);
        let mut occluded = 0;
        for (k, (ray, t_max)) in random_rays(&triangles, 100_000, 13).into_iter().enumerate() {
            let origin = if k % 2 == 0 {
                ray.origin
            } else {
                lo + (hi - lo) * Vec3::new(rng.f32(), rng.f32(), rng.f32())
            };
            let expected = brute.occluded(origin, ray.dir, t_max);
            if k < 2_000 {
                // the packed brute force is the scalar one, only faster
                assert_eq!(
                    expected,
                    oracle::occluded(&triangles, origin, ray.dir, t_max)
                );
            }
            assert_eq!(
                bvh.occluded(origin, ray.dir, t_max),
                expected,
                "origin {origin:?} dir {:?} t_max {t_max}",
                ray.dir
            );
            occluded += usize::from(expected);
        }
        assert!(
            occluded > 10_000 && occluded < 90_000,
            "{occluded} occluded"
        );
    }
}

/// The validator and odd inputs.
mod structure {
    use super::scenes::{box_city, Rng};
    use super::*;

    #[test]
    fn empty_scene_occludes_nothing() {
        let bvh = Bvh::build(&[]);
        bvh.assert_well_formed();
        assert!(!bvh.occluded(Vec3::ZERO, Vec3::Z, f32::INFINITY));
        assert!(bvh.intersect(Vec3::ZERO, Vec3::Z, f32::INFINITY).is_none());
    }

    #[test]
    fn single_triangle_is_hit_from_both_sides() {
        let t = [[
            Vec3::new(-1.0, -1.0, 1.0),
            Vec3::new(1.0, -1.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
        ]];
        let bvh = Bvh::build(&t);
        bvh.assert_well_formed();
        assert!(bvh.occluded(Vec3::ZERO, Vec3::Z, f32::INFINITY));
        assert!(bvh.occluded(Vec3::new(0.0, 0.0, 2.0), -Vec3::Z, f32::INFINITY));
        assert!(
            !bvh.occluded(Vec3::ZERO, Vec3::Z, 0.5),
            "t_max stops the ray"
        );
        let hit = bvh.intersect(Vec3::ZERO, Vec3::Z, f32::INFINITY).unwrap();
        assert_eq!((hit.t, hit.triangle), (1.0, 0));
    }

    #[test]
    fn a_ray_in_a_box_face_plane_finds_what_the_oracle_finds() {
        // the triangle's top edge lies in the plane y = 0, and so does the
        // ray (direction y = 0): it meets the edge at (5, 0, 0); the box of
        // the triangle ends at y = 0, where the ray starts
        let t = [[
            Vec3::new(5.0, 0.0, -1.0),
            Vec3::new(5.0, 0.0, 1.0),
            Vec3::new(5.0, -1.0, 0.0),
        ]];
        let bvh = Bvh::build(&t);
        bvh.assert_well_formed();
        for dir in [Vec3::X, Vec3::new(1.0, 0.0, 0.1).normalize()] {
            let want = skylit_visibility::oracle::occluded(&t, Vec3::ZERO, dir, f32::INFINITY);
            assert!(want, "the oracle counts the edge as a hit");
            assert_eq!(bvh.occluded(Vec3::ZERO, dir, f32::INFINITY), want, "{dir}");
        }
    }

    #[test]
    fn identical_and_degenerate_triangles_build_a_valid_tree() {
        let mut triangles = vec![[Vec3::ZERO, Vec3::X, Vec3::Y]; 1000];
        triangles.push([Vec3::ONE; 3]);
        triangles.push([Vec3::ZERO, Vec3::X, Vec3::X * 2.0]);
        triangles.push([Vec3::new(f32::NAN, 0.0, 0.0), Vec3::X, Vec3::Y]);
        let bvh = Bvh::build(&triangles);
        bvh.assert_well_formed();
        assert_eq!(bvh.non_finite_triangles(), 1);
        assert!(bvh.occluded(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z, f32::INFINITY));
        assert!(!bvh.occluded(Vec3::new(1.0, 1.0, 2.0), -Vec3::Z, 0.5));
    }

    #[test]
    fn random_soups_and_cities_are_well_formed() {
        let mut rng = Rng(1);
        for size in [1usize, 2, 3, 4, 5, 7, 17, 100, 2000] {
            let soup: Vec<[Vec3; 3]> = (0..size)
                .map(|_| {
                    let c = Vec3::new(
                        rng.range(-100.0, 100.0),
                        rng.range(-100.0, 100.0),
                        rng.range(0.0, 10.0),
                    );
                    [
                        c,
                        c + rng.unit() * rng.range(0.0, 20.0),
                        c + rng.unit() * rng.range(0.0, 20.0),
                    ]
                })
                .collect();
            Bvh::build(&soup).assert_well_formed();
        }
        Bvh::build(&box_city(30, 30, 4)).assert_well_formed();
    }
}

/// Rays leave their own surface cleanly at any magnitude of the local frame.
mod self_intersection {
    use super::scenes::Rng;
    use super::*;

    /// A random triangle around `c` (sides 1–50 m), a random point on it
    /// computed in f32 as the bake does, and its unit normal.
    fn random_triangle(rng: &mut Rng, c: Vec3) -> ([Vec3; 3], Vec3, Vec3) {
        loop {
            let t = [
                c,
                c + rng.unit() * rng.range(1.0, 50.0),
                c + rng.unit() * rng.range(1.0, 50.0),
            ];
            let cross = (t[1] - t[0]).cross(t[2] - t[0]);
            let (e1, e2) = ((t[1] - t[0]).length(), (t[2] - t[0]).length());
            // skip slivers (angle below ~10°)
            if cross.length() < 0.17 * e1 * e2 {
                continue;
            }
            // barycentrics at least 0.1 inside, so a ray leaving at 60° stays over the triangle
            let (mut u, mut v) = (rng.f32(), rng.f32());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let (u, v) = (0.1 + 0.7 * u, 0.1 + 0.7 * v);
            let p = t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v;
            return (t, p, cross.normalize());
        }
    }

    /// A uniform direction in the hemisphere of n (grazing ones included).
    fn hemisphere(rng: &mut Rng, n: Vec3) -> Vec3 {
        let d = rng.unit();
        if d.dot(n) < 0.0 {
            -d
        } else {
            d
        }
    }

    fn centre(rng: &mut Rng, reach: f32) -> Vec3 {
        Vec3::new(
            rng.range(-reach, reach),
            rng.range(-reach, reach),
            rng.range(-100.0, 500.0),
        )
    }

    #[test]
    fn points_up_to_5000_m_out_never_hit_their_own_triangle_in_1e5_rays() {
        let mut rng = Rng(42);
        let mut rays = 0;
        for reach in [1.0f32, 100.0, 1000.0, 5000.0] {
            for _ in 0..250 {
                let (t, p, n) = {
                    let c = centre(&mut rng, reach);
                    random_triangle(&mut rng, c)
                };
                let bvh = Bvh::build(&[t]);
                let origin = offset_ray_origin(p, n);
                for _ in 0..100 {
                    let d = hemisphere(&mut rng, n);
                    assert!(
                        !bvh.occluded(origin, d, f32::INFINITY),
                        "self-hit: p {p:?} n {n:?} d {d:?}"
                    );
                    rays += 1;
                }
            }
        }
        assert_eq!(rays, 100_000);
    }

    #[test]
    fn an_occluder_1_mm_away_is_still_hit_up_to_5000_m_out() {
        let mut rng = Rng(7);
        for reach in [1.0f32, 100.0, 1000.0, 5000.0] {
            // axis-aligned walls and roofs (exact planes) and random orientations
            for k in 0..300 {
                let (t, p, n) = if k % 3 == 0 {
                    let c = centre(&mut rng, reach);
                    let t = [
                        c,
                        c + Vec3::new(10.0, 0.0, 0.0),
                        c + Vec3::new(0.0, 10.0, 0.0),
                    ];
                    (t, c + Vec3::new(2.0, 3.0, 0.0), Vec3::Z)
                } else if k % 3 == 1 {
                    let c = centre(&mut rng, reach);
                    let t = [
                        c,
                        c + Vec3::new(0.0, 10.0, 0.0),
                        c + Vec3::new(0.0, 0.0, 10.0),
                    ];
                    (t, c + Vec3::new(0.0, 2.0, 3.0), Vec3::X)
                } else {
                    {
                        let c = centre(&mut rng, reach);
                        random_triangle(&mut rng, c)
                    }
                };
                let lid = t.map(|c| c + n * 1e-3);
                let bvh = Bvh::build(&[t, lid]);
                let origin = offset_ray_origin(p, n);
                for _ in 0..20 {
                    let mut d = hemisphere(&mut rng, n);
                    // directions steep enough to meet the lid above the point
                    if d.dot(n) < 0.5 {
                        d = (d + n).normalize();
                    }
                    let hit = bvh.intersect(origin, d, f32::INFINITY);
                    assert_eq!(
                        hit.map(|h| h.triangle),
                        Some(1),
                        "lid missed: reach {reach} p {p:?} n {n:?} d {d:?}"
                    );
                }
            }
        }
    }
}

/// The per-direction backends against the BVH: the exact parallel
/// projection pair for pair on real models, the depth images within their
/// documented error.
mod directional_backends {
    use super::scenes::Rng;
    use super::*;
    use skylit_visibility::depthmap::{extent_m, DepthMapParams, DepthMaps};
    use skylit_visibility::directional::{
        BvhDirectional, DirectionalBackend, DirectionalJob, PointSums,
    };
    use skylit_visibility::parallel::ParallelProjection;

    /// A model's occluders and about `count` sample points on its baked
    /// surfaces (area-weighted, deterministic), offset along the polygon
    /// normal as the bake does.
    pub struct Sampled {
        pub triangles: Vec<[Vec3; 3]>,
        pub origins: Vec<Vec3>,
        pub normals: Vec<Vec3>,
    }

    pub fn sampled(path: &std::path::Path, count: usize, seed: u64) -> Sampled {
        let (scene, _) = skylit_scene::load(&[path.into()], &skylit_read::ReadOptions::default())
            .expect("model loads");
        let triangles = scene.triangle_corners();
        let baked: Vec<_> = scene
            .triangles
            .iter()
            .filter(|t| scene.is_baked(t))
            .collect();
        let area =
            |t: &skylit_scene::Triangle| (t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]).length() / 2.0;
        let total: f32 = baked.iter().map(|t| area(t)).sum();
        let mut rng = Rng(seed);
        let (mut origins, mut normals) = (Vec::new(), Vec::new());
        for t in baked {
            // expected count, rounded at random
            let want = area(t) / total * count as f32;
            let k = want.floor() as usize + usize::from(rng.f32() < want.fract());
            let n = scene.polygons[t.polygon as usize].normal;
            for _ in 0..k {
                let (mut u, mut v) = (rng.f32(), rng.f32());
                if u + v > 1.0 {
                    (u, v) = (1.0 - u, 1.0 - v);
                }
                let p = t.p[0] + (t.p[1] - t.p[0]) * u + (t.p[2] - t.p[0]) * v;
                origins.push(offset_ray_origin(p, n));
                normals.push(n);
            }
        }
        Sampled {
            triangles,
            origins,
            normals,
        }
    }

    /// Fibonacci directions over the upper hemisphere, equal weights.
    pub fn directions(n: usize) -> (Vec<Vec3>, Vec<f32>) {
        let golden = std::f32::consts::PI * (3.0 - 5.0f32.sqrt());
        let dirs = (0..n)
            .map(|i| {
                let z = 1.0 - (i as f32 + 0.5) / n as f32;
                let r = (1.0 - z * z).sqrt();
                let phi = golden * i as f32;
                Vec3::new(r * phi.cos(), r * phi.sin(), z)
            })
            .collect();
        (dirs, vec![1.0 / n as f32; n])
    }

    /// Runs `backend` on the sampled model.
    pub fn run(
        s: &Sampled,
        dirs: &[Vec3],
        weights: &[f32],
        backend: &dyn DirectionalBackend,
    ) -> Vec<PointSums> {
        let job = DirectionalJob::new(
            &s.triangles,
            &s.origins,
            &s.normals,
            dirs,
            weights,
            f32::INFINITY,
        )
        .expect("a valid job");
        let mut out = vec![PointSums::default(); s.origins.len()];
        backend.accumulate(&job, &mut out);
        out
    }

    /// Largest fraction of pairs on which the exact backends may disagree:
    /// rays through a triangle edge or a point within f32 rounding of an
    /// occluder's plane, decided differently by the prefilter's safe
    /// rejects (see `skylit_visibility::parallel`).
    const TIE_FRACTION: f64 = 1e-5;

    /// Parallel projection and BVH per point; returns the fraction of pairs
    /// whose visible count differs.
    fn compare_exact(name: &str, s: &Sampled, n_dirs: usize) -> f64 {
        let (dirs, weights) = directions(n_dirs);
        let bvh = Bvh::build(&s.triangles);
        let want = run(s, &dirs, &weights, &BvhDirectional { bvh: &bvh });
        let got = run(s, &dirs, &weights, &ParallelProjection);
        let pairs: u64 = s
            .normals
            .iter()
            .map(|n| dirs.iter().filter(|d| d.dot(*n) > 0.0).count() as u64)
            .sum();
        let lit: u64 = want.iter().map(|p| u64::from(p.visible)).sum();
        let mut differing = 0u64;
        for (i, (w, g)) in want.iter().zip(&got).enumerate() {
            if w.visible != g.visible {
                differing += u64::from(w.visible.abs_diff(g.visible));
                // name the rays, checked against the brute force
                for d in &dirs {
                    if d.dot(s.normals[i]) <= 0.0 {
                        continue;
                    }
                    let o = s.origins[i];
                    let brute = oracle::occluded(&s.triangles, o, *d, f32::INFINITY);
                    if brute != bvh.occluded(o, *d, f32::INFINITY) {
                        eprintln!("{name}: BVH differs from the oracle at {o} {d}");
                    }
                }
            } else {
                assert_eq!(w, g, "{name}: equal counts give equal sums");
            }
        }
        let fraction = differing as f64 / pairs as f64;
        eprintln!(
            "{name}: {} points, {pairs} pairs, {:.1} % lit, {differing} differ ({:.2e})",
            s.origins.len(),
            100.0 * lit as f64 / pairs as f64,
            fraction
        );
        assert!(
            lit > pairs / 4 && lit < pairs,
            "{name}: a model that shades itself"
        );
        fraction
    }

    /// A backend that only adds up, so that `lit_bits` is the trait's
    /// default (one direction at a time).
    struct SumsOnly<'a>(BvhDirectional<'a>);

    impl DirectionalBackend for SumsOnly<'_> {
        fn name(&self) -> &'static str {
            "sums-only"
        }
        fn accumulate(
            &self,
            job: &DirectionalJob<'_>,
            out: &mut [PointSums],
        ) -> skylit_visibility::directional::DirectionalStats {
            self.0.accumulate(job, out)
        }
    }

    #[test]
    fn kept_bits_are_the_added_up_visibility_on_the_example_district() {
        use skylit_visibility::directional::bit_words;
        // 150 directions: three words a point, the last one partly used
        let s = sampled(&skylit_testkit::example_gml(), 3_000, 4);
        let (dirs, weights) = directions(150);
        let words = bit_words(dirs.len());
        assert_eq!(words, 3);
        let job = DirectionalJob::new(
            &s.triangles,
            &s.origins,
            &s.normals,
            &dirs,
            &weights,
            f32::INFINITY,
        )
        .expect("a valid job");
        let bvh = Bvh::build(&s.triangles);
        let backends: [&dyn DirectionalBackend; 3] = [
            &BvhDirectional { bvh: &bvh },
            &ParallelProjection,
            &SumsOnly(BvhDirectional { bvh: &bvh }),
        ];
        let mut kept = Vec::new();
        for b in backends {
            // stale words are cleared
            let mut bits = vec![u64::MAX; s.origins.len() * words];
            b.lit_bits(&job, &mut bits);
            let sums = run(&s, &dirs, &weights, b);
            let mut lit = 0u64;
            for (i, p) in sums.iter().enumerate() {
                let point = &bits[i * words..(i + 1) * words];
                let ones: u32 = point.iter().map(|w| w.count_ones()).sum();
                assert_eq!(ones, p.visible, "{}: point {i}", b.name());
                for (j, d) in dirs.iter().enumerate() {
                    if point[j / 64] >> (j % 64) & 1 == 1 {
                        assert!(
                            d.dot(s.normals[i]) > 0.0,
                            "{}: a bit behind the surface",
                            b.name()
                        );
                    }
                }
                assert_eq!(
                    point[2] >> (150 - 128),
                    0,
                    "{}: bits past the last direction",
                    b.name()
                );
                lit += u64::from(ones);
            }
            assert!(lit > 0);
            kept.push(bits);
        }
        // the default is the BVH's own answer; the projection ties at most
        assert_eq!(kept[0], kept[2]);
        let differing: u32 = kept[0]
            .iter()
            .zip(&kept[1])
            .map(|(a, b)| (a ^ b).count_ones())
            .sum();
        let pairs: usize = s
            .normals
            .iter()
            .map(|n| dirs.iter().filter(|d| d.dot(*n) > 0.0).count())
            .sum();
        assert!(
            f64::from(differing) <= TIE_FRACTION * pairs as f64 + 1.0,
            "{differing} of {pairs}"
        );
    }

    #[test]
    fn parallel_matches_bvh_on_the_example_district() {
        let s = sampled(&skylit_testkit::example_gml(), 20_000, 1);
        assert!(compare_exact("district", &s, 128) <= TIE_FRACTION);
    }

    #[test]
    fn parallel_matches_bvh_on_london_lod2() {
        let Some(path) = skylit_testkit::data("london_lod2_citygml20/London_LOD2.gml") else {
            return;
        };
        let s = sampled(&path, 20_000, 2);
        assert!(compare_exact("London", &s, 64) <= TIE_FRACTION);
    }

    #[test]
    fn parallel_matches_bvh_on_zurich_lod2() {
        let Some(path) =
            skylit_testkit::data("cityjson_v1.0_zurich_subset_lod2/zurich_subset_lod2.json")
        else {
            return;
        };
        let s = sampled(&path, 20_000, 3);
        assert!(compare_exact("Zurich", &s, 64) <= TIE_FRACTION);
    }

    #[test]
    fn depth_maps_stay_close_to_exact_on_the_example_district() {
        let s = sampled(&skylit_testkit::example_gml(), 20_000, 4);
        let (dirs, weights) = directions(128);
        let bvh = Bvh::build(&s.triangles);
        let exact = run(&s, &dirs, &weights, &BvhDirectional { bvh: &bvh });
        let params = DepthMapParams::auto(0.25, extent_m(&s.triangles));
        let approx = run(&s, &dirs, &weights, &DepthMaps { params });
        // per point: the fraction of its sky weight that differs
        let mut err = 0.0f64;
        for (e, a) in exact.iter().zip(&approx) {
            let ne: f32 = e.num.iter().sum();
            let na: f32 = a.num.iter().sum();
            err += f64::from((ne - na).abs());
        }
        // weights sum to 1 over the hemisphere; open ground has Σ w cos ≈ 1/2
        let mean = err / exact.len() as f64 / 0.5;
        eprintln!("district depth maps at 0.25 m: mean |ΔA| ≈ {mean:.4}");
        assert!(mean < 0.02, "{mean}");
    }
}
