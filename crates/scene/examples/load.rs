//! Loads model files into one scene and prints its size, frame, timing and
//! diagnostics: `cargo run -p skylit-scene --example load -- FILE...`.

use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let paths: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    let start = Instant::now();
    match skylit_scene::load(&paths, &skylit_read::ReadOptions::default()) {
        Ok((scene, reports)) => {
            let secs = start.elapsed().as_secs_f64();
            let bytes: u64 = reports.iter().map(|r| r.bytes).sum();
            println!(
                "{} objects, {} surfaces, {} polygons, {} triangles in {secs:.2} s ({:.1} MB of model text)",
                scene.objects.len(),
                scene.surfaces.len(),
                scene.polygons.len(),
                scene.triangles.len(),
                bytes as f64 / 1e6
            );
            println!(
                "frame: origin {} in {:?}",
                scene.frame.origin, scene.frame.crs.name
            );
            if let Some((lo, hi)) = scene.bounds() {
                println!("bounds (local m): {lo} .. {hi}");
            }
            let tri_bytes = std::mem::size_of::<skylit_scene::Triangle>()
                + std::mem::size_of::<[[f32; 2]; 3]>();
            println!(
                "triangle tables: {:.1} MB ({tri_bytes} bytes a triangle)",
                (scene.triangles.len() * tri_bytes) as f64 / 1e6
            );
            for (kind, k) in scene.diagnostics.kinds() {
                let first = k
                    .examples
                    .first()
                    .map(|d| d.to_string())
                    .unwrap_or_default();
                println!("  {kind}: {} ({:?}), e.g. {first}", k.count, k.level);
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
