//! A program that embeds skylit: it bakes a city model in memory, reads
//! each building's mean sky view from the result, and encodes the GLB
//! without writing anything but what it chooses to.
//!
//! ```text
//! cargo run --release -p skylit --example embed -- examples/district.gml [OUT.glb]
//! ```

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicU64, Ordering};

use skylit::bake::{bake_in_memory, BakeOptions};
use skylit::options::Sampling;
use skylit::progress::Progress;

/// Progress as a line per stage, and the units done when it ends.
#[derive(Default)]
struct Lines {
    done: AtomicU64,
}

impl Progress for Lines {
    fn stage(&self, name: &str, total: u64) {
        self.done.store(0, Ordering::Relaxed);
        if total > 0 {
            eprintln!("{name} ({total})");
        } else {
            eprintln!("{name}");
        }
    }
    fn set(&self, done: u64) {
        self.done.fetch_max(done, Ordering::Relaxed);
    }
    fn done(&self) {}
}

fn main() -> ExitCode {
    let mut args = std::env::args_os().skip(1).map(PathBuf::from);
    let Some(model) = args.next() else {
        eprintln!("usage: embed MODEL [OUT.glb]");
        return ExitCode::from(2);
    };
    let out = args.next();

    // The defaults are `skylit bake`'s; a quick look needs fewer rays.
    let mut options = BakeOptions {
        inputs: vec![model],
        ..BakeOptions::default()
    };
    options.atlas.texel_size_m = Some(2.0);
    options.ao.sampling = Sampling::Global {
        directions: 64,
        sets: skylit::options::DirectionSets::DEFAULT,
    };

    let baked = match bake_in_memory(&options, &Lines::default()) {
        Ok(baked) => baked,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let s = &baked.summary;
    println!(
        "{} objects, {} texels of {} m, {} rays with the {} backend",
        s.objects, s.texels, s.texel_size_m, s.rays, s.visibility
    );
    for warning in &s.warnings {
        eprintln!("{warning}");
    }

    // The darkest buildings: their area-weighted mean sky view.
    let mut features: Vec<_> = baked
        .model
        .features
        .iter()
        .filter_map(|f| Some((f.sky_view?, f.id.as_str(), f.kind.as_str())))
        .collect();
    features.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(b.1)));
    for (sky_view, id, kind) in features.iter().take(5) {
        println!("  {sky_view:.3}  {kind} {id}");
    }

    match skylit::output::encode_glb(&baked.model) {
        Ok(glb) => {
            println!("GLB: {} bytes", glb.len());
            if let Some(out) = out {
                // a fresh temporary file beside `out`, renamed at the end
                let mut outputs = skylit::output::OutputSet::new();
                if let Err(e) = outputs.write(&out, &glb).and_then(|()| outputs.commit()) {
                    eprintln!("error: {}: {e}", out.display());
                    return ExitCode::FAILURE;
                }
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
