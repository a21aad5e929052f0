//! Ray benchmark: AO rays on the benchmark district `shared/bench/city.gml`
//! (28,008 triangles, 26,008 baked).
//!
//! Run with `cargo bench -p skylit-bake --bench rays` (optionally
//! `-- --points N`). Reports BVH build time, occlusion rays/s for tracing
//! only (rays generated beforehand), and whole samples/s through
//! `AoEngine::estimate_many` (direction generation, origin offset, Morton
//! ordering, tracing, standard error), single thread and all threads.
//! Fixed seeds; the numbers go into the notes, no assertion on time.
//!
//! The scene comes from `skylit_scene::load` (reader + triangulation +
//! local frame), with `Scene::is_baked` telling which triangles get points.
//! Should that fail, a minimal reader of this one file's structure stands
//! in (every `gml:posList` is one convex ring or TIN triangle, fanned into
//! triangles; rings inside `bldg:GroundSurface` occlude but are not baked;
//! moved to a local origin in f64 before becoming f32): the same 28,008
//! triangles. The first line of output says which one was used.

use std::time::Instant;

use glam::{DVec3, Vec3};
use skylit_bake::ao::{AoEngine, AoSettings};
use skylit_sky::CosineLattice;
use skylit_visibility::{offset_ray_origin, Bvh, Ray, TraceStats};

/// Directions per point, as in the reference figures.
const DIRECTIONS: u32 = 64;
/// Points whose rays are generated at once for the tracing-only timing.
const BLOCK_POINTS: usize = 125_000;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let points_wanted = args
        .iter()
        .position(|a| a == "--points")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000usize);
    let Some(path) = skylit_testkit::bench_city() else {
        return;
    };
    let text = std::fs::read_to_string(&path).expect("bench city");

    // load the scene
    let t = Instant::now();
    let (scene, loader) = match skylit_scene::load(&[path], &skylit_read::ReadOptions::default()) {
        Ok((scene, _)) => {
            let triangles = scene
                .triangles
                .iter()
                .map(|t| SceneTriangle {
                    p: t.p,
                    baked: scene.is_baked(t),
                })
                .collect();
            (triangles, "skylit_scene::load")
        }
        Err(e) => {
            eprintln!("skylit_scene::load failed ({e}); using the minimal fallback reader");
            (parse_city(&text), "fallback reader")
        }
    };
    let baked = scene.iter().filter(|t| t.baked).count();
    println!(
        "scene: {} triangles, {} baked (loaded by {loader} in {:.2} s)",
        scene.len(),
        baked,
        t.elapsed().as_secs_f64()
    );
    let triangles: Vec<[Vec3; 3]> = scene.iter().map(|t| t.p).collect();

    // build the BVH (best of 5)
    let mut build_s = f64::INFINITY;
    let mut bvh = Bvh::build(&triangles);
    for _ in 0..5 {
        let t = Instant::now();
        bvh = Bvh::build(&triangles);
        build_s = build_s.min(t.elapsed().as_secs_f64());
    }
    bvh.assert_well_formed();
    println!(
        "bvh build: {:.1} ms ({} nodes, 4-wide, {:.2} children/node, {} packs, {:.2} triangles/pack)",
        build_s * 1e3,
        bvh.node_count(),
        bvh.mean_children(),
        bvh.pack_count(),
        triangles.len() as f32 / bvh.pack_count() as f32
    );

    // area-weighted surface points on the baked triangles, in random order
    let points = surface_points(&scene, points_wanted, 0x5EED);
    let threads = rayon::current_num_threads();
    println!(
        "points: {} area-weighted, {} directions each, {} threads available",
        points.len(),
        DIRECTIONS,
        threads
    );

    // tracing only, points in Morton order as the engine traces them
    let sorted: Vec<(Vec3, Vec3)> = skylit_bake::ao::morton_order(&points)
        .into_iter()
        .map(|i| points[i as usize])
        .collect();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let (rays_1, secs_1, stats_1) = one.install(|| trace_only(&bvh, &sorted));
    let (rays_n, secs_n, _) = trace_only(&bvh, &sorted);
    println!(
        "rays: {} above the horizon of {} directions; {:.2} nodes/ray, {:.2} packs/ray",
        rays_1,
        points.len() as u64 * u64::from(DIRECTIONS),
        stats_1.nodes_visited as f64 / stats_1.rays as f64,
        stats_1.packs_tested as f64 / stats_1.rays as f64
    );
    let rate = |n: f64, (wall, cpu): (f64, f64)| {
        (
            n / wall / 1e6,
            if cpu > 0.0 { n / cpu / 1e6 } else { f64::NAN },
        )
    };
    let (w1, c1) = rate(rays_1 as f64, secs_1);
    let (wn, cn) = rate(rays_n as f64, secs_n);
    println!("tracing only, 1 thread : {w1:>6.2} M rays/s wall, {c1:>6.2} M rays per CPU-second");
    println!(
        "tracing only, {threads} threads: {wn:>6.2} M rays/s wall, {cn:>6.2} M rays per CPU-second"
    );

    // end to end through the engine
    let engine = AoEngine::new(
        bvh,
        AoSettings {
            sampling: skylit_sky::Sampling::PerPoint { rays: DIRECTIONS },
            ..AoSettings::default()
        },
    )
    .expect("settings");
    for (label, pool_threads) in [("1 thread ", 1), ("all      ", threads)] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(pool_threads)
            .build()
            .expect("thread pool");
        let t = Stopwatch::start();
        let (estimates, stats) = pool.install(|| engine.estimate_many_counted(&points));
        let secs = t.read();
        let samples = points.len() as f64 * f64::from(DIRECTIONS);
        let mean =
            estimates.iter().map(|e| f64::from(e.value)).sum::<f64>() / estimates.len() as f64;
        let (sw, sc) = rate(samples, secs);
        let (rw, rc) = rate(stats.rays as f64, secs);
        println!(
            "end to end, {label}: {sw:>6.2} M samples/s wall, {sc:>6.2} per CPU-second; traced rays {rw:>6.2} M/s wall, {rc:>6.2} per CPU-second ({:.2} s wall, {:.2} s CPU, mean AO {mean:.4})",
            secs.0, secs.1
        );
    }
}

/// CPU seconds of this process so far (user + system, all threads), from
/// `/proc/self/stat` in 10 ms ticks; 0 where that is unavailable. The
/// machine is shared, so rates per CPU-second are what compare across runs;
/// wall-clock rates are printed beside them.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // fields after the ")" that closes the command name; utime, stime are 14, 15
    let after = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|s| s.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (ticks(11) + ticks(12)) / 100.0
}

/// A wall-clock and CPU-time stopwatch.
struct Stopwatch {
    wall: Instant,
    cpu: f64,
}

impl Stopwatch {
    fn start() -> Stopwatch {
        Stopwatch {
            wall: Instant::now(),
            cpu: cpu_seconds(),
        }
    }
    /// (wall seconds, CPU seconds) since start.
    fn read(&self) -> (f64, f64) {
        (self.wall.elapsed().as_secs_f64(), cpu_seconds() - self.cpu)
    }
}

/// A triangle of the benchmark scene.
struct SceneTriangle {
    p: [Vec3; 3],
    baked: bool,
}

/// Reads the triangles of `city.gml` (see the module doc for what is assumed).
fn parse_city(text: &str) -> Vec<SceneTriangle> {
    let origin = DVec3::new(390_000.0, 5_819_000.0, 0.0);
    let mut out = Vec::new();
    let mut in_ground = false;
    let mut rest = text;
    while let Some(i) = rest.find('<') {
        rest = &rest[i..];
        if rest.starts_with("<bldg:GroundSurface") {
            in_ground = true;
        } else if rest.starts_with("</bldg:GroundSurface") {
            in_ground = false;
        } else if rest.starts_with("<gml:posList") {
            let start = rest.find('>').map_or(rest.len(), |j| j + 1);
            let end = rest.find("</gml:posList>").unwrap_or(rest.len());
            let numbers: Vec<f64> = rest[start..end]
                .split_ascii_whitespace()
                .filter_map(|s| s.parse().ok())
                .collect();
            let mut ring: Vec<Vec3> = numbers
                .chunks_exact(3)
                .map(|c| (DVec3::new(c[0], c[1], c[2]) - origin).as_vec3())
                .collect();
            if ring.len() > 1 && ring.first() == ring.last() {
                ring.pop();
            }
            for k in 1..ring.len().saturating_sub(1) {
                out.push(SceneTriangle {
                    p: [ring[0], ring[k], ring[k + 1]],
                    baked: !in_ground,
                });
            }
            rest = &rest[end..];
        }
        rest = &rest[1..];
    }
    out
}

/// `count` points spread over the baked triangles by area, with their
/// unit geometric normals; seeded.
fn surface_points(scene: &[SceneTriangle], count: usize, seed: u64) -> Vec<(Vec3, Vec3)> {
    // cumulative areas of the baked triangles
    let baked: Vec<&SceneTriangle> = scene.iter().filter(|t| t.baked).collect();
    let mut cdf = Vec::with_capacity(baked.len());
    let mut total = 0.0f64;
    for t in &baked {
        total += 0.5 * f64::from((t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]).length());
        cdf.push(total);
    }
    // pick a triangle by area, then a uniform point on it
    let mut state = seed;
    let mut next = || {
        state = skylit_geom::hash::splitmix64(state);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..count)
        .map(|_| {
            let target = next() * total;
            let t = baked[cdf.partition_point(|&c| c < target).min(baked.len() - 1)];
            let (mut u, mut v) = (next() as f32, next() as f32);
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let p = t.p[0] + (t.p[1] - t.p[0]) * u + (t.p[2] - t.p[0]) * v;
            (p, (t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]).normalize())
        })
        .collect()
}

/// Traces the AO rays of all points, generated block by block beforehand
/// (not timed); returns rays traced, seconds spent tracing, and the work.
fn trace_only(bvh: &Bvh, points: &[(Vec3, Vec3)]) -> (u64, (f64, f64), TraceStats) {
    use rayon::prelude::*;
    let lattice = CosineLattice::new(DIRECTIONS);
    let mut secs = (0.0, 0.0);
    let mut stats = TraceStats::default();
    for block in points.chunks(BLOCK_POINTS) {
        // generate: the engine's origins and directions, above the horizon only
        let rays: Vec<Ray> = block
            .par_iter()
            .flat_map_iter(|&(p, n)| {
                let origin = offset_ray_origin(p, n);
                lattice
                    .directions(p, n)
                    .filter(|d| d.z > 0.0)
                    .map(move |dir| Ray { origin, dir })
            })
            .collect();
        let mut hits = vec![false; rays.len()];
        // trace
        let t = Stopwatch::start();
        let s = rays
            .par_chunks(4096)
            .zip(hits.par_chunks_mut(4096))
            .map(|(r, h)| bvh.occluded_batch(r, f32::INFINITY, h))
            .reduce(TraceStats::default, |a, b| a + b);
        let (wall, cpu) = t.read();
        secs = (secs.0 + wall, secs.1 + cpu);
        stats.merge(s);
    }
    (stats.rays, secs, stats)
}
