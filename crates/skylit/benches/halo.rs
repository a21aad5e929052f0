//! Halo benchmark: how much light a tile's bake gets wrong because it sees
//! only the occluders within the halo around the tile.
//!
//! The bench city (`shared/bench/city.gml`) or `--model PATH` is cut into
//! tiles as `skylit tiles` cuts it (`--tile-size M`, default the automatic
//! leaves). On each tile's baked surfaces `--points N` points (default
//! 2,000 a tile, area-weighted, fixed seed) get A from the tile's scene
//! (its objects and its halo) and from the whole city, with one global set
//! of `--rays` (default 256) directions for both, so that the difference is
//! the halo's alone. Printed per halo: mean, p99 and max of |ΔA|, and the
//! mean standard error of A at the same rays, the bake's own noise.
//!
//! `cargo bench -p skylit --bench halo -- --tile-size 256`

use std::path::PathBuf;

use glam::{DVec3, Vec3};
use skylit::progress::Quiet;
use skylit::tiles::plan::{partition, LeafLimits};
use skylit::tiles::tile::{load, Store};
use skylit_bake::ao::{AoEngine, AoSettings};
use skylit_sky::Sampling;
use skylit_visibility::Bvh;

fn arg<T: std::str::FromStr>(name: &str) -> Option<T> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
}

/// SplitMix64: a small deterministic generator for the sample points.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn main() {
    let default_model = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/bench/city.gml"
    );
    let model: PathBuf = arg::<String>("--model")
        .unwrap_or_else(|| default_model.into())
        .into();
    if !model.exists() {
        eprintln!("skipped: {} missing", model.display());
        return;
    }
    let tile_size: Option<f64> = arg("--tile-size");
    let per_tile: usize = arg("--points").unwrap_or(2000);
    let rays: u32 = arg("--rays").unwrap_or(256);
    let show_worst: usize = arg("--worst").unwrap_or(0);
    let halos: Vec<f64> = arg::<String>("--halos")
        .unwrap_or_else(|| "0,30,60,100,150,200,300,100000".into())
        .split(',')
        .map(|h| h.parse().expect("halos are metres"))
        .collect();
    let settings = AoSettings {
        sampling: Sampling::Global {
            directions: rays,
            sets: 1,
        },
        ..AoSettings::default()
    };

    // the whole city: the reference occluders
    let (city, _) =
        skylit_scene::load(std::slice::from_ref(&model), &Default::default()).expect("model loads");
    let city_frame = city.frame.transform();
    let whole = AoEngine::new(Bvh::build(&city.triangle_corners()), settings).expect("engine");
    println!(
        "halo bench: {}, {} triangles, {} directions, tile size {}",
        model.display(),
        city.triangles.len(),
        rays,
        tile_size.map_or("auto".into(), |t| format!("{t} m"))
    );
    println!("| halo m | tiles | points | mean |ΔA| | p99 |ΔA| | max |ΔA| | mean std error |");
    println!("|---|---|---|---|---|---|---|");
    let work = std::env::temp_dir().join(format!("skylit-halo-bench-{}", std::process::id()));
    std::fs::create_dir_all(&work).expect("work folder");
    for &halo in &halos {
        let limits = LeafLimits {
            triangles: skylit::tiles::LEAF_TRIANGLES,
            texels: skylit::tiles::LEAF_TEXELS,
            texel_size_m: f64::from(skylit::tiles::DEFAULT_TEXEL_M),
            tile_size_m: tile_size,
        };
        let store = work.join("objects.bin");
        let plan = partition(
            std::slice::from_ref(&model),
            &Default::default(),
            &limits,
            halo,
            &store,
            &Quiet,
        )
        .expect("partition");
        let mut store = Store::open(&plan).expect("store");
        let mut errors = Vec::new();
        let mut std_errors = Vec::new();
        let mut worst: Vec<(f32, String)> = Vec::new();
        let mut rng = Rng(0x5eed);
        for tile in &plan.tiles {
            let Some(loaded) = load(&plan, tile, &mut store).expect("tile loads") else {
                continue;
            };
            let scene = &loaded.scene;
            let frame = scene.frame.transform();
            let engine =
                AoEngine::new(Bvh::build(&scene.triangle_corners()), settings).expect("engine");
            // area-weighted points on the tile's baked triangles
            let baked: Vec<(usize, f64)> = scene
                .triangles
                .iter()
                .enumerate()
                .filter(|(_, t)| scene.is_baked(t))
                .map(|(i, t)| {
                    let a = f64::from((t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]).length()) * 0.5;
                    (i, a)
                })
                .collect();
            let total: f64 = baked.iter().map(|(_, a)| a).sum();
            let mut cumulative = Vec::with_capacity(baked.len());
            let mut acc = 0.0;
            for (i, a) in &baked {
                acc += a;
                cumulative.push((acc, *i));
            }
            let mut tile_points = Vec::new();
            let mut city_points = Vec::new();
            for _ in 0..per_tile {
                let r = rng.next() * total;
                let k = cumulative
                    .partition_point(|(c, _)| *c < r)
                    .min(cumulative.len() - 1);
                let t = &scene.triangles[cumulative[k].1];
                let (mut u, mut v) = (rng.next() as f32, rng.next() as f32);
                if u + v > 1.0 {
                    (u, v) = (1.0 - u, 1.0 - v);
                }
                let p = t.p[0] + (t.p[1] - t.p[0]) * u + (t.p[2] - t.p[0]) * v;
                let n = scene.polygons[t.polygon as usize].normal;
                let source = frame.to_source(p.as_dvec3());
                let q = city_frame.to_local_f64(source);
                tile_points.push((p, n));
                city_points.push((to_f32(q), n));
            }
            let a = engine.estimate_many(&tile_points);
            let b = whole.estimate_many(&city_points);
            for (k, (x, y)) in a.iter().zip(&b).enumerate() {
                if x.value.is_finite() && y.value.is_finite() {
                    let e = (x.value - y.value).abs();
                    errors.push(e);
                    std_errors.push(y.std_error);
                    if show_worst > 0 && e > 0.2 {
                        let (p, n) = tile_points[k];
                        worst.push((
                            e,
                            format!(
                                "tile {} p {:?} n {:?} source {:?}: tile {:.3} city {:.3}",
                                tile.key,
                                p,
                                n,
                                frame.to_source(p.as_dvec3()),
                                x.value,
                                y.value
                            ),
                        ));
                    }
                }
            }
        }
        errors.sort_by(f32::total_cmp);
        let n = errors.len().max(1);
        let mean = errors.iter().sum::<f32>() / n as f32;
        let p99 = errors.get(n * 99 / 100).copied().unwrap_or(0.0);
        let max = errors.last().copied().unwrap_or(0.0);
        let se = std_errors.iter().filter(|s| s.is_finite()).sum::<f32>() / n as f32;
        println!(
            "| {halo:.0} | {} | {} | {mean:.5} | {p99:.4} | {max:.4} | {se:.4} |",
            plan.tiles.len(),
            errors.len()
        );
        worst.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (_, w) in worst.iter().take(show_worst) {
            println!("    worst: {w}");
        }
    }
    let _ = std::fs::remove_dir_all(&work);
}

/// Local metres of the city frame as f32 (small numbers near its origin).
fn to_f32(p: DVec3) -> Vec3 {
    p.as_vec3()
}
