//! What the benches share: their `--name value` arguments and the bench-city
//! setup (the scene, its atlas at the default or a given texel size, and the
//! texels of a run of charts in the bake's order).

use std::path::{Path, PathBuf};
use std::str::FromStr;

use skylit_atlas::{Atlas, AtlasOptions, Sample, TexelRef};
use skylit_scene::Scene;

/// The value after `--name` on the command line, parsed; `None` when it is
/// absent or does not parse.
pub fn arg<T: FromStr>(name: &str) -> Option<T> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
}

/// Whether `--name` stands on the command line.
pub fn flag(name: &str) -> bool {
    std::env::args().any(|a| a == name)
}

/// The model a bench measures: `--model PATH`, else `SKYLIT_BENCH_CITY`,
/// else the shared bench city; `None` with a note when it is missing.
pub fn model() -> Option<PathBuf> {
    let given = arg::<String>("--model").or_else(|| std::env::var("SKYLIT_BENCH_CITY").ok());
    match given {
        Some(p) if Path::new(&p).exists() => Some(p.into()),
        Some(p) => {
            eprintln!("skipped: {p} missing");
            None
        }
        None => crate::bench_city(),
    }
}

/// A model loaded for a bench, with its atlas.
pub struct BenchCity {
    /// The model's path.
    pub path: PathBuf,
    /// Its scene.
    pub scene: Scene,
    /// Its atlas (default options but the texel size).
    pub atlas: Atlas,
    /// The atlas's covered texels, all charts.
    pub covered: u64,
}

impl BenchCity {
    /// Loads `path` and builds its atlas at `texel_size_m` (`None`: the
    /// default, chosen from the texel budget). Panics on failure: a bench
    /// has no one to report to.
    pub fn load(path: &Path, texel_size_m: Option<f32>) -> BenchCity {
        let (scene, _) = skylit_scene::load(&[path.to_path_buf()], &Default::default())
            .unwrap_or_else(|e| panic!("{} loads: {e}", path.display()));
        let atlas = Atlas::build(
            &scene,
            &AtlasOptions {
                texel_size_m,
                ..AtlasOptions::default()
            },
        )
        .expect("atlas");
        let covered = atlas
            .charts
            .iter()
            .map(|c| u64::from(c.covered_texels))
            .sum();
        BenchCity {
            path: path.to_path_buf(),
            scene,
            atlas,
            covered,
        }
    }

    /// Calls `texel` for each texel of a run of consecutive charts of
    /// `order` (the bake's chart order, `skylit_bake::directional::chart_order`)
    /// that holds `fraction` of the covered texels: as compact a part of the
    /// city as one of the bake's batches. The run starts in the middle of
    /// the order (at its start for a fraction of 1 or more) and stops at the
    /// first chart boundary past the fraction. `texel` returns whether the
    /// texel counts (a bench that leaves some out counts only those it
    /// keeps). Returns the texels counted.
    pub fn texel_run(
        &self,
        order: &[u32],
        fraction: f64,
        mut texel: impl FnMut(TexelRef, &[Sample]) -> bool,
    ) -> u64 {
        let wanted = (self.covered as f64 * fraction.clamp(0.0, 1.0)) as u64;
        let first = if fraction >= 1.0 { 0 } else { order.len() / 2 };
        let mut counted = 0u64;
        for &chart in order.iter().cycle().skip(first).take(order.len()) {
            if counted >= wanted {
                break;
            }
            self.atlas.for_each_texel(&self.scene, chart, |t, samples| {
                if texel(t, samples) {
                    counted += 1;
                }
            });
        }
        counted
    }
}
