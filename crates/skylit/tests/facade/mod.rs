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
    assert_eq!(facade.repeating_images, 0, "repeating walls are unrolled");
    // (colour pages + light pages) × surface types (roof, wall)
    let bound = (facade.pages.len() + summary.pages) * 2;
    assert!(after.0 <= bound, "{after:?} > {bound}");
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

/// Draw calls of a GLB's primitives by material: (primitives with a
/// colour texture, distinct surface types among them, the distinct
/// colour images and the distinct light images they use).
fn textured_draws(doc: &serde_json::Value) -> (usize, usize, usize, usize) {
    let mut kinds = std::collections::BTreeSet::new();
    let (mut colour, mut light) = (
        std::collections::BTreeSet::new(),
        std::collections::BTreeSet::new(),
    );
    let mut n = 0;
    for prim in doc["meshes"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|m| m["primitives"].as_array().unwrap().iter())
    {
        let m = &doc["materials"][prim["material"].as_u64().unwrap() as usize];
        let Some(c) = m["pbrMetallicRoughness"].get("baseColorTexture") else {
            continue;
        };
        n += 1;
        kinds.insert(prim["extras"]["skylit"]["surface"].to_string());
        colour.insert(c["index"].as_u64().unwrap());
        if let Some(o) = m.get("occlusionTexture") {
            light.insert(o["index"].as_u64().unwrap());
        }
    }
    (n, kinds.len(), colour.len(), light.len())
}

/// Several hundred facade images on several colour pages and several
/// light pages: the textured draw calls stay within (colour pages + light
/// pages) × surface types, as the colour pages are filled in the light
/// atlas's chart order; a product of the two would not.
#[test]
fn draw_calls_are_bounded_by_the_sum_of_colour_and_light_pages() {
    let dir = temp_dir("facade-city-bound");
    let city = textured_city(&dir, 100, 23);
    assert!(city.images >= 300, "{}", city.images);
    let out = dir.join("bound.glb");
    let mut options = quick_bake(vec![city.path.clone()], out.clone(), 0.5, 4);
    options.atlas.page_size = 256;
    if let Some(f) = options.facade.as_mut() {
        f.page_side = 256;
    }
    let summary = run_bake(&options);
    let facade = summary.facade.clone().expect("a facade atlas");
    let (prims, kinds, colour, light) = textured_draws(&glb_json(&out));
    eprintln!(
        "generated 100, 256² pages: {prims} textured draw calls over {kinds} surface types; {} colour pages ({colour} used), {} light pages ({light} used); product would allow {}",
        facade.pages.len(),
        summary.pages,
        facade.pages.len() * summary.pages * kinds
    );
    assert!(
        facade.pages.len() >= 4 && summary.pages >= 4,
        "{} / {}",
        facade.pages.len(),
        summary.pages
    );
    assert_eq!(facade.repeating_images, 0);
    let bound = (facade.pages.len() + summary.pages) * kinds;
    assert!(prims <= bound, "{prims} textured draw calls > {bound}");
    if let Some(errors) = gltf_errors(&out) {
        assert_eq!(errors, 0);
    }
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

mod baked {
    //! `--look baked` on textured models: the facade pages carry colour ×
    //! light. Checked against the occlusion look's GLB content of the same
    //! bake (its facade page, tested equal to the sources, times its light
    //! map) at the baked page's texel centres, triangle by triangle.

    use std::collections::HashMap;

    use skylit::bake::{bake_in_memory, BakeOptions, LookChoice};
    use skylit::progress::Quiet;
    use skylit_export::ExportModel;
    use skylit_facade::check::{linear_to_srgb, srgb_table};
    use skylit_facade::decode::{decode, Rgb8};

    use super::*;

    /// Bilinear sample between texel centres of an image, clamped, linear
    /// (`srgb`: the image holds sRGB colours; else its values are data).
    fn sample(image: &Rgb8, uv: [f64; 2], srgb: bool) -> [f32; 3] {
        let lut = srgb_table();
        let (x, y) = (
            uv[0] * f64::from(image.width) - 0.5,
            uv[1] * f64::from(image.height) - 0.5,
        );
        let (x0, y0) = (x.floor(), y.floor());
        let (ax, ay) = ((x - x0) as f32, (y - y0) as f32);
        let texel = |x: f64, y: f64| {
            let x = x.clamp(0.0, f64::from(image.width) - 1.0) as usize;
            let y = y.clamp(0.0, f64::from(image.height) - 1.0) as usize;
            image.pixels[y * image.width as usize + x].map(|c| {
                if srgb {
                    lut[c as usize]
                } else {
                    f32::from(c) / 255.0
                }
            })
        };
        let (a, b, c, d) = (
            texel(x0, y0),
            texel(x0 + 1.0, y0),
            texel(x0, y0 + 1.0),
            texel(x0 + 1.0, y0 + 1.0),
        );
        std::array::from_fn(|k| {
            let top = a[k] + (b[k] - a[k]) * ax;
            let bottom = c[k] + (d[k] - c[k]) * ax;
            top + (bottom - top) * ay
        })
    }

    /// A triangle of a model's textured primitives: its corners' colour
    /// and light coordinates and its images.
    struct Tri {
        uv0: [[f32; 2]; 3],
        uv1: Option<[[f32; 2]; 3]>,
        colour: u32,
        light: Option<u32>,
    }

    /// The triangles of a model's materials named `prefix…`, by their
    /// corner positions.
    fn textured_triangles(model: &ExportModel, prefix: &str) -> HashMap<[u32; 9], Tri> {
        let mut out = HashMap::new();
        for prim in &model.primitives {
            let m = &model.materials[prim.material as usize];
            let Some(colour) = m.base_color_texture.filter(|_| m.name.starts_with(prefix)) else {
                continue;
            };
            let Some(uv0) = prim.uv0.as_ref() else {
                continue;
            };
            for t in prim.indices.chunks(3) {
                let c = [t[0], t[1], t[2]].map(|i| i as usize);
                let key: Vec<u32> = c
                    .iter()
                    .flat_map(|&i| prim.positions_local[i].map(f32::to_bits))
                    .collect();
                out.insert(
                    key.try_into().unwrap(),
                    Tri {
                        uv0: c.map(|i| uv0[i]),
                        uv1: prim.uv1.as_ref().map(|uv1| c.map(|i| uv1[i])),
                        colour: colour.image,
                        light: m.occlusion_texture.map(|o| o.image),
                    },
                );
            }
        }
        out
    }

    /// Texel centres of a `w × h` page inside triangle `uv` (0..1), as
    /// barycentric weights, and the centroid.
    fn centres(uv: &[[f32; 2]; 3], w: u32, h: u32) -> Vec<[f64; 3]> {
        let p = uv.map(|[u, v]| [f64::from(u) * f64::from(w), f64::from(v) * f64::from(h)]);
        let edge = |a: [f64; 2], b: [f64; 2], q: [f64; 2]| {
            (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])
        };
        let area = edge(p[0], p[1], p[2]);
        let mut out = vec![[1.0 / 3.0; 3]];
        if area.abs() < 1e-9 {
            return out;
        }
        let lo = [0, 1].map(|c| p.iter().map(|q| q[c]).fold(f64::MAX, f64::min));
        let hi = [0, 1].map(|c| p.iter().map(|q| q[c]).fold(f64::MIN, f64::max));
        for y in (lo[1] - 0.5).ceil() as i64..=(hi[1] - 0.5).floor() as i64 {
            for x in (lo[0] - 0.5).ceil() as i64..=(hi[0] - 0.5).floor() as i64 {
                let q = [x as f64 + 0.5, y as f64 + 0.5];
                let b = [
                    edge(p[1], p[2], q) / area,
                    edge(p[2], p[0], q) / area,
                    edge(p[0], p[1], q) / area,
                ];
                if b.iter().all(|&v| v >= 0.0) {
                    out.push(b);
                }
            }
        }
        out
    }

    fn at(uv: &[[f32; 2]; 3], w: [f64; 3]) -> [f64; 2] {
        std::array::from_fn(|c| (0..3).map(|k| w[k] * f64::from(uv[k][c])).sum())
    }

    /// Bakes `input` in both looks; returns the baked model, its summary
    /// and (mean, max) |Δ| in 8-bit sRGB steps of the baked facade pages
    /// against the occlusion look's facade page × light map, and the
    /// samples compared.
    fn compare_looks(
        input: &Path,
        name: &str,
    ) -> (ExportModel, skylit::bake::BakeSummary, f64, f64, u64) {
        let dir = temp_dir(name);
        let bake = |look: LookChoice| {
            let mut options: BakeOptions = quick_bake(
                vec![input.to_path_buf()],
                dir.join(format!("{name}.glb")),
                2.0,
                8,
            );
            options.look = look;
            // repeating walls unrolled at full density in both looks (the
            // baked look always unrolls them so)
            if let Some(f) = options.facade.as_mut() {
                f.unroll_limit = f32::INFINITY;
            }
            bake_in_memory(&options, &Quiet).expect("bake")
        };
        let occlusion = bake(LookChoice::Occlusion);
        let baked = bake(LookChoice::Baked);
        let images = |m: &ExportModel| -> Vec<Option<Rgb8>> {
            m.images.iter().map(|i| decode(&i.bytes).ok()).collect()
        };
        let (occl_images, baked_images) = (images(&occlusion.model), images(&baked.model));
        let reference = textured_triangles(&occlusion.model, "facade_");
        let (mut sum, mut max, mut n) = (0.0f64, 0.0f64, 0u64);
        let lit = textured_triangles(&baked.model, "baked_facade_");
        let matched = lit.keys().filter(|k| reference.contains_key(*k)).count();
        assert!(
            matched > 0 && matched == lit.len(),
            "{} baked facade triangles, {matched} of them among {} occlusion-look ones",
            lit.len(),
            reference.len()
        );
        for (key, tri) in lit {
            assert!(
                tri.light.is_none() && tri.uv1.is_none(),
                "a baked facade has no light map"
            );
            let Some(r) = reference.get(&key) else {
                continue;
            };
            let page = baked_images[tri.colour as usize].as_ref().unwrap();
            let colour = occl_images[r.colour as usize].as_ref().unwrap();
            let light = occl_images[r.light.expect("occlusion look has a light map") as usize]
                .as_ref()
                .unwrap();
            for w in centres(&tri.uv0, page.width, page.height) {
                let got = sample(page, at(&tri.uv0, w), true);
                let c = sample(colour, at(&r.uv0, w), true);
                let l = sample(light, at(&r.uv1.unwrap(), w), false)[0];
                for k in 0..3 {
                    let d = f64::from((linear_to_srgb(got[k]) - linear_to_srgb(c[k] * l)).abs());
                    sum += d;
                    max = max.max(d);
                }
                n += 1;
            }
        }
        let mean = sum / (3 * n.max(1)) as f64;
        (baked.model, baked.summary, mean, max, n)
    }

    /// Draw calls of a model: (primitives, materials with a colour texture
    /// and an occlusion texture).
    fn lit_textured(model: &ExportModel) -> usize {
        model
            .materials
            .iter()
            .filter(|m| m.base_color_texture.is_some() && m.occlusion_texture.is_some())
            .count()
    }

    #[test]
    fn plateau_baked_facades_are_colour_times_light() {
        let Some(input) =
            data("plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml")
        else {
            return;
        };
        let (model, summary, mean, max, n) = compare_looks(&input, "facade-baked-plateau");
        eprintln!("PLATEAU baked facades vs facade × light: mean |Δ| {mean:.3}, max {max:.1}, {n} samples; {} primitives", model.primitives.len());
        assert!(n > 10_000, "{n} samples");
        assert!(mean <= 2.0, "mean |Δ| {mean}");
        assert_eq!(lit_textured(&model), 0, "no facade keeps a light map");
        // one baked facade material per facade page
        let facade = summary.facade.expect("a facade atlas");
        let baked_facades = model
            .materials
            .iter()
            .filter(|m| m.name.starts_with("baked_facade_"))
            .count();
        assert_eq!(baked_facades, facade.pages.len());
    }

    #[test]
    fn generated_city_baked_facades_are_colour_times_light_and_validate() {
        let dir = temp_dir("facade-city-baked-look");
        let city = textured_city(&dir, 30, 17);
        let (model, summary, mean, max, n) = compare_looks(&city.path, "facade-baked-city");
        eprintln!("generated 30 baked facades vs facade × light: mean |Δ| {mean:.3}, max {max:.1}, {n} samples");
        assert!(n > 10_000, "{n} samples");
        assert!(mean <= 2.0, "mean |Δ| {mean}");
        assert_eq!(
            lit_textured(&model),
            0,
            "repeating walls are unrolled and lit too"
        );
        assert_eq!(summary.facade.unwrap().repeating_images, 0);
        // the written GLB validates
        let out = dir.join("baked.glb");
        let mut options = quick_bake(vec![city.path.clone()], out.clone(), 2.0, 4);
        options.look = LookChoice::Baked;
        run_bake(&options);
        if let Some(errors) = gltf_errors(&out) {
            assert_eq!(errors, 0);
        }
    }
}
