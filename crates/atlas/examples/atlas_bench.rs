//! Times the atlas stages on a model (default: the shared bench city).
//!
//! `cargo run --release -p skylit-atlas --example atlas_bench [model] [texel_size_m]`

use std::path::PathBuf;
use std::time::Instant;

use skylit_atlas::{Atlas, AtlasOptions};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args
        .get(1)
        .map(PathBuf::from)
        .or_else(skylit_testkit::bench_city)
    else {
        return;
    };
    let options = AtlasOptions {
        texel_size_m: args.get(2).and_then(|s| s.parse().ok()),
        ..Default::default()
    };
    let t = Instant::now();
    let (scene, _) = match skylit_scene::load(std::slice::from_ref(&path), &Default::default()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    println!("load: {:.0} ms, {} triangles", ms(t), scene.triangles.len());

    let t = Instant::now();
    let atlas = Atlas::build(&scene, &options).expect("valid options");
    let build = ms(t);
    let t = Instant::now();
    let mut covered = 0u64;
    for c in 0..atlas.charts.len() as u32 {
        atlas.for_each_covered_texel(&scene, c, |_| covered += 1);
    }
    let raster = ms(t);
    println!(
        "build: {build:.0} ms (of which the coverage raster, run again: {raster:.0} ms); \
         charts + texel size + packing about {:.0} ms",
        build - raster
    );
    let st = atlas.stats();
    println!(
        "{} charts, {} pages (last {}), texel {:.3} m, covered {} texels, utilisation {:.1} % \
         (slots {:.1} %), {} warnings",
        st.charts,
        st.pages,
        atlas
            .pages
            .last()
            .map_or(String::new(), |p| format!("{}×{}", p.width, p.height)),
        st.texel_size_m,
        st.covered_texels,
        st.utilisation * 100.0,
        st.slot_utilisation * 100.0,
        atlas.warnings.len()
    );

    let t = Instant::now();
    let mut samples = 0u64;
    for c in 0..atlas.charts.len() as u32 {
        atlas.for_each_texel(&scene, c, |_, s| samples += s.len() as u64);
    }
    let dt = ms(t);
    println!(
        "samples: {samples} in {dt:.0} ms ({:.1} M samples/s, one thread)",
        samples as f64 / dt / 1e3
    );

    let t = Instant::now();
    atlas.assert_no_overlap(&scene);
    println!("assert_no_overlap: {:.0} ms", ms(t));

    let t = Instant::now();
    let page = atlas.pages[0];
    let mut values = vec![0.0f32; page.texels()];
    atlas.dilate_page(&scene, 0, &mut values);
    println!(
        "dilate_page(0), {}×{}: {:.0} ms",
        page.width,
        page.height,
        ms(t)
    );
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}
