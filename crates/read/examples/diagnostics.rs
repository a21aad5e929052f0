//! Reads model files and prints object, polygon and diagnostic counts:
//! `cargo run -p skylit-read --example diagnostics -- FILE…`.

use skylit_read::{read_path, CollectedModel, ReadOptions};

fn main() {
    for arg in std::env::args().skip(1) {
        let mut model = CollectedModel::default();
        match read_path(arg.as_ref(), &ReadOptions::default(), &mut model) {
            Ok(report) => {
                let polygons: usize = model
                    .objects
                    .iter()
                    .flat_map(|o| &o.surfaces)
                    .map(|s| s.polygons.len())
                    .sum();
                println!(
                    "{arg}: {} objects, {polygons} polygons, {} textures, {} materials, {} late",
                    model.objects.len(),
                    model.textures.len(),
                    model.materials.len(),
                    model.late.len()
                );
                for (kind, s) in report.diagnostics.kinds() {
                    println!("  {:?} {kind} x{}", s.level, s.count);
                    if let Some(e) = s.examples.first() {
                        println!("      e.g. {e}");
                    }
                }
            }
            Err(e) => println!("{arg}: error: {e}"),
        }
    }
}
