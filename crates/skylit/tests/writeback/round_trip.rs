//! `skylit render OUT.gml --theme skylit` (and OUT.city.json): the light
//! written into the model is read back as light, with no bake, and the
//! CityJSON copy's picture is the one of the GLB of the same bake. (The
//! CityGML copy gives TIN terrain triangles no texture coordinates yet:
//! they are drawn as open sky, so only its buildings are compared.)

use std::path::Path;

use skylit::progress::Quiet;
use skylit::render::{CameraChoice, Prepared};
use skylit_read::ReadOptions;
use skylit_render::{Light, Look, RenderSettings};

use super::common::{self, quick_ao, quick_atlas, read_png, temp_dir};

/// Mean absolute difference of two images in 8-bit sRGB units per
/// channel, and the share of pixels differing by more than 8 units.
fn difference(a: &skylit_render::Image, b: &skylit_render::Image, dir: &Path) -> (f64, f64) {
    let (fa, fb) = (dir.join("a.png"), dir.join("b.png"));
    std::fs::write(&fa, skylit::render::encode_png(a).unwrap()).unwrap();
    std::fs::write(&fb, skylit::render::encode_png(b).unwrap()).unwrap();
    let (_, _, a) = read_png(&fa);
    let (_, _, b) = read_png(&fb);
    let diffs: Vec<f64> = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (f64::from(*x) - f64::from(*y)).abs())
        .collect();
    let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
    let far = diffs
        .chunks(3)
        .filter(|c| c.iter().any(|d| *d > 8.0))
        .count() as f64
        / (diffs.len() / 3) as f64;
    (mean, far)
}

fn prepare(input: &Path, theme: Option<&str>) -> Prepared {
    let read = ReadOptions {
        theme: theme.map(str::to_string),
        ..ReadOptions::default()
    };
    skylit::render::prepare(
        &[input.to_path_buf()],
        &read,
        &quick_atlas(2.0),
        &quick_ao(16),
        &Quiet,
    )
    .expect("prepare")
}

/// Bakes `input` to a GLB and the model copy, renders both from one camera.
fn round_trip(input: &Path, cityjson: bool, name: &str) {
    use skylit_read::SurfaceType as K;
    let dir = temp_dir(&format!("writeback-render-{name}"));
    let mut options = common::quick_bake(vec![input.to_path_buf()], dir.join("d.glb"), 1.0, 32);
    options.png16 = false;
    let formats = skylit::bake::Formats {
        glb: true,
        citygml: !cityjson,
        cityjson,
        theme: "skylit".into(),
    };
    skylit::bake::bake_to(&options, &formats, &Quiet).expect("bake");
    let copy = dir.join(if cityjson { "d.city.json" } else { "d.gml" });

    let glb = prepare(&dir.join("d.glb"), None);
    let model = prepare(&copy, Some("skylit"));
    assert_eq!(model.light, "read from the model's appearance", "{name}");
    assert_eq!(model.bake_rays, 0, "{name}: nothing baked");
    assert_eq!(
        model.scene.frame, glb.scene.frame,
        "{name}: same local frame"
    );
    // the theme is light, not a facade texture (the example has none of its own)
    assert!(model.looks.textures.is_empty(), "{name}");
    let lit = model
        .looks
        .triangles
        .iter()
        .filter(|t| matches!(t.light, Light::Map { .. }))
        .count();
    let baked = (0..model.scene.triangles.len())
        .filter(|&t| {
            let s = model.scene.surface_of(&model.scene.triangles[t]);
            model.scene.surface_is_baked(s)
        })
        .count();
    eprintln!("{name}: {lit} of {baked} baked triangles lit from the theme");
    assert!(lit > 0 && lit <= baked);
    let unlit_kinds: std::collections::BTreeSet<String> = (0..model.scene.triangles.len())
        .filter(|&t| !matches!(model.looks.triangles[t].light, Light::Map { .. }))
        .map(|t| model.scene.surface_of(&model.scene.triangles[t]))
        .filter(|s| model.scene.surface_is_baked(s))
        .map(|s| s.kind.name().to_string())
        .collect();
    if cityjson {
        assert_eq!(lit, baked, "{name}: every baked triangle has its light");
    } else {
        assert_eq!(
            unlit_kinds,
            std::collections::BTreeSet::from([K::Terrain.name().to_string()]),
            "{name}: only the TIN terrain is without light"
        );
        assert!(
            model
                .warnings
                .iter()
                .any(|w| w.contains("have no light in theme 'skylit'")),
            "{:?}",
            model.warnings
        );
    }
    assert_eq!(model.looks.light_maps.len(), glb.looks.light_maps.len());

    let camera = glb.camera(CameraChoice::Oblique, 40.0, 320, 200).unwrap();
    let looks: &[Look] = if cityjson {
        &[Look::Ao, Look::AoOnly]
    } else {
        &[]
    };
    for &look in looks {
        let settings = RenderSettings {
            look,
            ..RenderSettings::default()
        };
        let a = glb.render(&camera, &settings, false).unwrap().0;
        let b = model.render(&camera, &settings, false).unwrap().0;
        let (mean, far) = difference(&a, &b, &dir);
        eprintln!(
            "{name} {look:?}: mean |difference| {mean:.3} of 255, {:.2}% pixels off by more than 8",
            far * 100.0
        );
        assert!(mean < 0.5, "{name} {look:?}: mean difference {mean}");
        assert!(far < 0.005, "{name} {look:?}: {far} of pixels differ");
    }

    // without the grey pages the theme is no light: the model is baked again
    for i in 0..model.looks.light_maps.len() {
        std::fs::remove_file(dir.join(format!("d_lightmap_{i}.png"))).unwrap();
    }
    assert_eq!(prepare(&copy, Some("skylit")).light, "baked in memory");
}

#[test]
fn issue_20_written_citygml_light_renders_like_the_glb() {
    round_trip(&common::example_gml(), false, "gml");
}

#[test]
fn issue_20_written_cityjson_light_renders_like_the_glb() {
    let input = common::repo().join("examples/district.city.json");
    round_trip(&input, true, "cityjson");
}
