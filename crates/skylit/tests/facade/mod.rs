//! Facade atlases through the bake: draw calls with and without the atlas
//! (counted in the GLB), the glTF validator, the vertex mode, the summary.

use std::path::Path;

use skylit::bake::Mode;
use skylit_testkit::{data, temp_dir, textured::textured_city};

use super::common::*;

/// The GLB's JSON document.
fn glb_json(path: &Path) -> serde_json::Value {
    let bytes = std::fs::read(path).unwrap();
    let chunks = skylit_export::split_glb(&bytes).unwrap();
    serde_json::from_slice(chunks.json).unwrap()
}

/// Draw calls of a GLB: (primitives, primitives with a colour texture,
/// materials with a colour texture).
fn draw_calls(doc: &serde_json::Value) -> (usize, usize, usize) {
    let textured = |m: u64| {
        doc["materials"][m as usize]["pbrMetallicRoughness"]
            .get("baseColorTexture")
            .is_some()
    };
    let prims: Vec<u64> = doc["meshes"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|m| m["primitives"].as_array().unwrap().iter())
        .map(|p| p["material"].as_u64().unwrap())
        .collect();
    let materials = doc["materials"].as_array().unwrap().len() as u64;
    (
        prims.len(),
        prims.iter().filter(|&&m| textured(m)).count(),
        (0..materials).filter(|&m| textured(m)).count(),
    )
}

/// Bakes `input` with and without the facade atlas; returns both GLBs'
/// draw calls and the atlas bake's summary, after validating both.
fn before_after(
    input: &Path,
    name: &str,
    mode: Mode,
) -> (
    (usize, usize, usize),
    (usize, usize, usize),
    skylit::bake::BakeSummary,
) {
    let dir = temp_dir(name);
    let mut counts = Vec::new();
    let mut summary = None;
    for atlas in [false, true] {
        let out = dir.join(format!("{name}_{atlas}.glb"));
        let mut options = quick_bake(vec![input.to_path_buf()], out.clone(), 2.0, 4);
        options.mode = mode;
        if !atlas {
            options.facade = None;
        }
        let s = run_bake(&options);
        if let Some(errors) = gltf_errors(&out) {
            assert_eq!(errors, 0, "{name}, atlas {atlas}");
        }
        counts.push(draw_calls(&glb_json(&out)));
        summary = Some(s);
    }
    (counts[0], counts[1], summary.unwrap())
}

#[test]
fn plateau_facades_share_one_atlas_page() {
    let Some(input) =
        data("plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml")
    else {
        return;
    };
    let (before, after, summary) = before_after(&input, "facade-plateau", Mode::Texels);
    eprintln!("PLATEAU draw calls (primitives, textured primitives, textured materials): before {before:?}, after {after:?}");
    let facade = summary.facade.expect("a facade atlas");
    assert_eq!(facade.pages.len(), 1);
    assert_eq!(before.2, 3, "one material per image before");
    // one facade page and the light pages: one textured material per light page
    assert!(
        after.2 <= summary.pages,
        "{after:?}, {} light pages",
        summary.pages
    );
    assert!(after.0 < before.0, "{before:?} -> {after:?}");
}

#[test]
fn hundreds_of_facade_images_bake_in_a_few_draw_calls() {
    let dir = temp_dir("facade-city-bake");
    let city = textured_city(&dir, 100, 5);
    let (before, after, summary) = before_after(&city.path, "facade-city", Mode::Texels);
    let facade = summary.facade.clone().expect("a facade atlas");
    eprintln!(
        "generated 100: draw calls before {before:?}, after {after:?}; {} facade pages, {} repeating images, {} light pages",
        facade.pages.len(),
        facade.repeating_images,
        summary.pages
    );
    assert!(before.2 >= city.images, "{before:?}");
    // (colour pages + repeating images) × light pages × surface types (roof, wall)
    let bound = (facade.pages.len() + facade.repeating_images) * summary.pages * 2;
    assert!(after.1 <= bound, "{after:?} > {bound}");
    assert!(after.0 * 10 < before.0, "{before:?} -> {after:?}");
    // the broken image is named, the rest goes on
    assert!(
        summary.warnings.iter().any(|w| w.contains("broken.png")),
        "{:?}",
        summary.warnings
    );
    // the summary tells the atlas
    let text = skylit::bake::render_summary(&summary);
    assert!(text.contains("facades "), "{text}");
}

#[test]
fn jpeg_facade_pages_validate() {
    let dir = temp_dir("facade-city-jpeg");
    let city = textured_city(&dir, 12, 4);
    let out = dir.join("jpeg.glb");
    let mut options = quick_bake(vec![city.path.clone()], out.clone(), 2.0, 4);
    if let Some(f) = options.facade.as_mut() {
        f.jpeg_quality = Some(90);
    }
    run_bake(&options);
    assert!(dir.join("jpeg_facade_0.jpg").exists());
    if let Some(errors) = gltf_errors(&out) {
        assert_eq!(errors, 0);
    }
    let doc = glb_json(&out);
    assert!(
        doc["images"]
            .as_array()
            .unwrap()
            .iter()
            .any(|i| i["mimeType"] == "image/jpeg"),
        "{}",
        doc["images"]
    );
}

#[test]
fn vertex_mode_maps_facades_onto_the_atlas_too() {
    let dir = temp_dir("facade-city-vertices");
    let city = textured_city(&dir, 12, 9);
    let (before, after, _) = before_after(&city.path, "facade-vertices", Mode::Vertices);
    assert!(after.0 < before.0, "{before:?} -> {after:?}");
}
