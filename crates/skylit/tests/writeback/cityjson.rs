//! The light written back into CityJSON (`skylit bake --format cityjson`):
//! for the example district and the shared CityJSON files (Zürich 1.0,
//! Rotterdam 1.1 with its own textures, Delft 2.0 with terrain, 3DBAG 2.0
//! as a document and as CityJSONSeq) every copy passes `cjval` (a file
//! that had errors has the same ones and no more), a CityJSONSeq stays one
//! feature a line, removing what was inserted gives JSON equal to the
//! input, and read back the texture at every texel centre is the bake's
//! light map and each attribute the area-weighted mean of its texels.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde_json::Value;
use skylit::progress::Quiet;
use skylit::visibility::VisibilityChoice;
use skylit::writeback::{write_cityjson, CityJsonReport, Light, ATTRIBUTE};
use skylit_read::ReadOptions;

use super::common::{self, quick_ao, quick_atlas, read_page, temp_dir};

/// What one write-back made, and the bake it came from.
struct Written {
    input: PathBuf,
    output: PathBuf,
    text: String,
    report: CityJsonReport,
    loaded: skylit::pipeline::Loaded,
    bake: skylit::pipeline::TexelBake,
    surface_mean: Vec<Option<f64>>,
    object_mean: Vec<Option<f64>>,
}

/// Bakes `input` coarsely and writes the copy (named like the input) and
/// its 16-bit pages into `dir`.
fn write(input: &Path, dir: &Path, texel_m: f32, theme: &str) -> Written {
    let (loaded, bake, uris) = super::bake_with_pages(input, dir, texel_m);
    let light = Light::new(&loaded.scene, &bake.atlas, &bake.maps);
    let mut bytes = Vec::new();
    let report = write_cityjson(input, 0, &light, &uris, theme, &mut bytes).expect("write");
    let (surface_mean, object_mean) = (light.surface_mean.clone(), light.object_mean.clone());
    drop(light);
    let name = if is_seq(input) {
        "copy.city.jsonl"
    } else {
        "copy.city.json"
    };
    let output = dir.join(name);
    std::fs::write(&output, &bytes).expect("write copy");
    Written {
        input: input.to_path_buf(),
        output,
        text: String::from_utf8(bytes).expect("UTF-8"),
        report,
        loaded,
        bake,
        surface_mean,
        object_mean,
    }
}

fn is_seq(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "jsonl")
}

/// cjval's reports (one per line for a CityJSONSeq, read from stdin as
/// cjval reads a stream).
fn cjval(file: &Path) -> Vec<Value> {
    const INSTALL: &str = "cargo install cjval --locked --features build-binary";
    let mut cmd = Command::new("cjval");
    cmd.arg("--report");
    if is_seq(file) {
        cmd.stdin(Stdio::from(std::fs::File::open(file).expect("open")));
    } else {
        cmd.arg(file);
    }
    let out = cmd.output().unwrap_or_else(|e| {
        panic!("cjval could not run ({e}); run scripts/test (it installs it) or: {INSTALL}")
    });
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "cjval failed on {}:\n{text}\n{}",
        file.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    // one report a line for a stream, one (pretty-printed) for a document
    let reports: Vec<Value> = if is_seq(file) {
        text.lines()
            .filter(|l| l.trim_start().starts_with('{'))
            .map(|l| serde_json::from_str(l).expect("a cjval report is JSON"))
            .collect()
    } else {
        vec![serde_json::from_str(&text).expect("a cjval report is JSON")]
    };
    assert!(!reports.is_empty(), "no cjval report:\n{text}");
    reports
}

/// Every error cjval lists, as `check: message` lines.
fn cjval_errors(reports: &[Value]) -> Vec<String> {
    let mut errors = Vec::new();
    for r in reports {
        let Some(checks) = r["checks"]["errors"].as_object() else {
            panic!("no error checks in the cjval report: {r}");
        };
        for (check, result) in checks {
            for e in result["errors"].as_array().into_iter().flatten() {
                errors.push(format!("{check}: {}", e.as_str().unwrap_or_default()));
            }
        }
    }
    errors
}

/// The copy passes cjval; an input that had errors keeps exactly those.
fn assert_cjval(w: &Written) {
    let out = cjval(&w.output);
    let before = cjval_errors(&cjval(&w.input));
    let after = cjval_errors(&out);
    assert_eq!(
        after,
        before,
        "{}: cjval finds other errors in the copy than in the input",
        w.output.display()
    );
    if before.is_empty() {
        for r in &out {
            assert_eq!(r["valid"], Value::Bool(true), "{r}");
        }
    }
    let textures = out
        .iter()
        .all(|r| r["checks"]["errors"]["textures"]["valid"] == Value::Bool(true));
    assert!(textures, "cjval's texture check fails");
}

/// The JSON texts of the model: one for a document, one per non-blank line
/// of a CityJSONSeq.
fn documents(text: &str, seq: bool) -> Vec<Value> {
    if seq {
        text.lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| serde_json::from_str(l).expect("every line is one JSON value"))
            .collect()
    } else {
        vec![serde_json::from_str(text).expect("JSON")]
    }
}

/// `out` without what skylit inserted, given the input `input` it came from.
fn strip(out: &mut Value, input: &Value, theme: &str) {
    let Some(objects) = out.get_mut("CityObjects").and_then(Value::as_object_mut) else {
        return;
    };
    for (id, object) in objects.iter_mut() {
        let before = &input["CityObjects"][id];
        if let Some(a) = object.get_mut("attributes").and_then(Value::as_object_mut) {
            a.remove(ATTRIBUTE);
            if a.is_empty() && before.get("attributes").is_none() {
                object.as_object_mut().unwrap().remove("attributes");
            }
        }
        for (g, geometry) in object
            .get_mut("geometry")
            .and_then(Value::as_array_mut)
            .into_iter()
            .flatten()
            .enumerate()
        {
            let had_texture = before["geometry"][g].get("texture").is_some();
            let geometry = geometry.as_object_mut().unwrap();
            if let Some(t) = geometry.get_mut("texture").and_then(Value::as_object_mut) {
                t.remove(theme);
                if t.is_empty() && !had_texture {
                    geometry.remove("texture");
                }
            }
            let surfaces = geometry
                .get_mut("semantics")
                .and_then(|s| s.get_mut("surfaces"))
                .and_then(Value::as_array_mut);
            for s in surfaces.into_iter().flatten() {
                s.as_object_mut().unwrap().remove(ATTRIBUTE);
            }
        }
    }
    let before = input.get("appearance");
    let top = out.as_object_mut().unwrap();
    match before {
        None => {
            top.remove("appearance");
        }
        Some(before) => {
            let a = top["appearance"].as_object_mut().unwrap();
            for key in ["textures", "vertices-texture"] {
                match before.get(key).and_then(Value::as_array) {
                    Some(list) => a
                        .get_mut(key)
                        .unwrap()
                        .as_array_mut()
                        .unwrap()
                        .truncate(list.len()),
                    None => {
                        a.remove(key);
                    }
                }
            }
        }
    }
}

/// The texture coordinates of every written texture vertex the read-back
/// scene gives a triangle corner, compared with the bake's; and per covered
/// texel centre of every baked triangle, the written texture sampled there
/// (through the written coordinates, on the written page) is the light map.
fn check_read_back(w: &Written) {
    let read = ReadOptions {
        theme: Some("skylit".into()),
        ..ReadOptions::default()
    };
    let (back, _) =
        skylit_scene::load(std::slice::from_ref(&w.output), &read).expect("read the copy");
    let scene = &w.loaded.scene;
    assert_eq!(back.triangles.len(), scene.triangles.len());
    let atlas = &w.bake.atlas;
    let pages: Vec<(u32, Vec<f32>)> = (0..w.bake.maps.pages.len())
        .map(|i| read_page(&w.output.with_file_name(format!("copy_lightmap_{i}.png"))))
        .collect();
    let (mut compared, mut baked, mut texels) = (0usize, 0usize, 0usize);
    for (t, tri) in scene.triangles.iter().enumerate() {
        assert_eq!(back.triangles[t].p, tri.p, "triangle {t} moved");
        let Some((page, uv)) = atlas.triangle_uv(t as u32) else {
            continue;
        };
        let polygon = scene.triangles[t].polygon;
        let chart = atlas.chart_of(t as u32).unwrap();
        // a relief polygon cut over several charts is not textured
        let split = scene.polygons[polygon as usize]
            .triangles
            .clone()
            .any(|u| atlas.chart_of(u) != Some(chart));
        if split || scene.polygons[polygon as usize].source.is_none() {
            continue;
        }
        baked += 1;
        let bp = &back.polygons[back.triangles[t].polygon as usize];
        let Some(texture) = bp.texture else {
            continue;
        };
        let tex = &back.textures[texture as usize];
        assert_eq!(tex.theme, "skylit");
        assert_eq!(tex.uri, format!("copy_lightmap_{page}.png"));
        let written = back.uvs[t];
        for (k, uv) in uv.iter().enumerate() {
            let [s, tt] = written[k];
            assert!(
                (s - uv[0]).abs() < 2e-6 && (tt - (1.0 - uv[1])).abs() < 2e-6,
                "triangle {t} corner {k}: written ({s}, {tt}), bake ({}, {})",
                uv[0],
                1.0 - uv[1]
            );
        }
        compared += 1;

        // the texel centres inside the triangle, through the written coordinates
        let map = &w.bake.maps.pages[page as usize];
        let (width, values) = (&pages[page as usize].0, &pages[page as usize].1);
        let (pw, ph) = (map.width as f64, map.height as f64);
        let px: Vec<[f64; 2]> = uv
            .iter()
            .map(|c| [f64::from(c[0]) * pw, f64::from(c[1]) * ph])
            .collect();
        let (x0, x1) = (
            px.iter().map(|p| p[0]).fold(f64::MAX, f64::min).floor() as i64,
            px.iter().map(|p| p[0]).fold(f64::MIN, f64::max).ceil() as i64,
        );
        let (y0, y1) = (
            px.iter().map(|p| p[1]).fold(f64::MAX, f64::min).floor() as i64,
            px.iter().map(|p| p[1]).fold(f64::MIN, f64::max).ceil() as i64,
        );
        let area = (px[1][0] - px[0][0]) * (px[2][1] - px[0][1])
            - (px[2][0] - px[0][0]) * (px[1][1] - px[0][1]);
        if area.abs() < 1e-12 {
            continue;
        }
        for y in y0.max(0)..y1.min(map.height as i64) {
            for x in x0.max(0)..x1.min(map.width as i64) {
                let c = [x as f64 + 0.5, y as f64 + 0.5];
                let b1 = ((c[0] - px[0][0]) * (px[2][1] - px[0][1])
                    - (px[2][0] - px[0][0]) * (c[1] - px[0][1]))
                    / area;
                let b2 = ((px[1][0] - px[0][0]) * (c[1] - px[0][1])
                    - (c[0] - px[0][0]) * (px[1][1] - px[0][1]))
                    / area;
                let b0 = 1.0 - b1 - b2;
                // clear of the edges, where the nearest texel is not in doubt
                if b0.min(b1).min(b2) < 1e-3 {
                    continue;
                }
                let st: [f64; 2] = [0, 1].map(|a| {
                    b0 * f64::from(written[0][a])
                        + b1 * f64::from(written[1][a])
                        + b2 * f64::from(written[2][a])
                });
                let (sx, sy) = (
                    (st[0] * pw).floor() as usize,
                    ((1.0 - st[1]) * ph).floor() as usize,
                );
                let sampled = values[sy * *width as usize + sx];
                let baked_value = map.values[y as usize * map.width as usize + x as usize];
                assert!(
                    (sampled - baked_value.clamp(0.0, 1.0)).abs() <= 1.0 / 65535.0,
                    "triangle {t} texel ({x}, {y}): texture {sampled}, light map {baked_value}"
                );
                texels += 1;
            }
        }
    }
    assert!(
        baked > 0 && texels > 0,
        "{baked} triangles, {texels} texels"
    );
    assert_eq!(
        compared, baked,
        "only {compared} of {baked} baked triangles textured"
    );
}

/// The exterior-shell polygons' semantic surface indices of a geometry,
/// in the order [`skylit_read::cityjson_source`] counts them.
fn semantics_per_polygon(geometry: &Value) -> Vec<Option<usize>> {
    let values = &geometry["semantics"]["values"];
    let boundaries = &geometry["boundaries"];
    let leaf = |v: &Value| v.as_u64().map(|s| s as usize);
    let list = |b: &Value, v: &Value| -> Vec<Option<usize>> {
        let n = b.as_array().map_or(0, Vec::len);
        (0..n).map(|i| leaf(&v[i])).collect()
    };
    match geometry["type"].as_str() {
        Some("MultiSurface" | "CompositeSurface") => list(boundaries, values),
        Some("Solid") => list(&boundaries[0], &values[0]),
        Some("MultiSolid" | "CompositeSolid") => {
            let n = boundaries.as_array().map_or(0, Vec::len);
            (0..n)
                .flat_map(|k| list(&boundaries[k][0], &values[k][0]))
                .collect()
        }
        _ => Vec::new(),
    }
}

/// Per object and per semantic surface, the written attribute is the
/// area-weighted mean of the texels of its charts.
fn check_attributes(w: &Written) {
    let scene = &w.loaded.scene;
    let atlas = &w.bake.atlas;
    let mut sums = vec![(0.0f64, 0.0f64); scene.surfaces.len()];
    let mut object_sums = vec![(0.0f64, 0.0f64); scene.objects.len()];
    for (ci, chart) in atlas.charts.iter().enumerate() {
        let page = &w.bake.maps.pages[chart.page as usize];
        let (mut sum, mut n) = (0.0f64, 0u32);
        atlas.for_each_covered_texel(scene, ci as u32, |t| {
            sum += f64::from(page.values[(t.y * page.width + t.x) as usize]);
            n += 1;
        });
        let area: f64 = chart
            .triangles
            .iter()
            .map(|&t| {
                let p = scene.triangles[t as usize].p;
                f64::from((p[1] - p[0]).cross(p[2] - p[0]).length()) / 2.0
            })
            .sum();
        if n > 0 {
            for s in [
                &mut sums[chart.surface as usize],
                &mut object_sums[chart.object as usize],
            ] {
                s.0 += area * sum / f64::from(n);
                s.1 += area;
            }
        }
    }
    let docs = documents(&w.text, w.report.seq);
    let object_json = |id: &str| {
        docs.iter()
            .find_map(|d| d["CityObjects"].get(id))
            .unwrap_or_else(|| panic!("object {id} is not in the copy"))
    };
    let (mut objects, mut surfaces) = (0usize, 0usize);
    for (oi, o) in scene.objects.iter().enumerate() {
        let json = object_json(&o.id);
        let written = json["attributes"][ATTRIBUTE].as_f64();
        let Some(mean) = w.object_mean[oi] else {
            assert!(written.is_none(), "object {} has no texels", o.id);
            continue;
        };
        let expected = object_sums[oi].0 / object_sums[oi].1;
        assert!((mean - expected).abs() < 1e-9);
        let written = written.unwrap_or_else(|| panic!("object {} has no {ATTRIBUTE}", o.id));
        assert!(
            (written - expected).abs() <= 1e-9,
            "object {}: {written} vs {expected}",
            o.id
        );
        objects += 1;
    }
    // each scene surface is one semantic surface of one geometry
    let mut seen = std::collections::HashSet::new();
    for p in &scene.polygons {
        let (Some(source), Some(mean)) = (p.source, w.surface_mean[p.surface as usize]) else {
            continue;
        };
        let surface = &scene.surfaces[p.surface as usize];
        let object = &scene.objects[surface.object as usize];
        let (g, k) = ((source >> 32) as usize, (source & 0xffff_ffff) as usize);
        let geometry = &object_json(&object.id)["geometry"][g];
        let Some(Some(s)) = semantics_per_polygon(geometry).get(k).copied() else {
            continue;
        };
        if !seen.insert((surface.object, g, s)) {
            continue;
        }
        let expected = sums[p.surface as usize].0 / sums[p.surface as usize].1;
        assert!((mean - expected).abs() < 1e-9);
        let written = geometry["semantics"]["surfaces"][s][ATTRIBUTE]
            .as_f64()
            .unwrap_or_else(|| {
                panic!(
                    "object {} geometry {g} surface {s} has no {ATTRIBUTE}",
                    object.id
                )
            });
        assert!(
            (written - expected).abs() <= 1e-9,
            "object {} surface {s}: {written} vs {expected}",
            object.id
        );
        surfaces += 1;
    }
    assert_eq!(objects, w.report.object_attributes);
    assert_eq!(surfaces, w.report.surface_attributes);
}

/// Every check on one written copy.
fn check(w: &Written, version: &str) {
    let seq = is_seq(&w.input);
    assert_eq!(w.report.seq, seq);
    assert_eq!(w.report.version, version);
    assert!(w.report.polygons > 0, "{:?}", w.report);

    // 1. valid, and a CityJSONSeq stays one JSON value a line
    assert_cjval(w);
    let input_text = std::fs::read_to_string(&w.input).expect("read input");
    if seq {
        assert_eq!(w.text.lines().count(), input_text.lines().count());
        assert!(w.report.features > 0);
    }

    // 2. without the insertions, the copy is the input (as JSON)
    let inputs = documents(&input_text, seq);
    let mut outputs = documents(&w.text, seq);
    assert_eq!(outputs.len(), inputs.len());
    for (i, (out, input)) in outputs.iter_mut().zip(&inputs).enumerate() {
        strip(out, input, "skylit");
        assert!(
            out == input,
            "{}: JSON value {i} differs from the input once the light is taken out",
            w.output.display()
        );
    }

    // 3. read back: texture coordinates and texels; 4. the attributes
    check_read_back(w);
    check_attributes(w);
}

#[test]
fn district_city_json_round_trip() {
    let input = common::repo().join("examples/district.city.json");
    let dir = temp_dir("writeback-cj-district");
    let w = write(&input, &dir, 2.0, "skylit");
    check(&w, "2.0");
    // deterministic bytes
    let again_dir = temp_dir("writeback-cj-again");
    let again = write(&input, &again_dir, 2.0, "skylit");
    assert_eq!(again.text, w.text);
}

#[test]
fn zurich_cityjson_1_0_round_trip() {
    let Some(input) = common::data("cityjson_v1.0_zurich_subset_lod2/zurich_subset_lod2.json")
    else {
        return;
    };
    let dir = temp_dir("writeback-cj-zurich");
    check(&write(&input, &dir, 2.0, "skylit"), "1.0");
}

#[test]
fn rotterdam_cityjson_1_1_keeps_its_own_textures() {
    let Some(shared) =
        common::data("cityjson_v1.1_rotterdam_subset_textured/rotterdam_subset.json")
    else {
        return;
    };
    // The shared file's metadata is in the 1.0 style, which cjval's schema
    // check refuses before it runs any other check (textures among them):
    // the test's input is the file with a 1.1 metadata member.
    let dir = temp_dir("writeback-cj-rotterdam");
    let mut model: Value =
        serde_json::from_str(&std::fs::read_to_string(&shared).unwrap()).unwrap();
    model["metadata"] = serde_json::json!({
        "referenceSystem": "https://www.opengis.net/def/crs/EPSG/0/7415"
    });
    let input = dir.join("rotterdam.json");
    std::fs::write(&input, serde_json::to_string(&model).unwrap()).unwrap();
    assert!(
        cjval_errors(&cjval(&input)).is_empty(),
        "the input is valid"
    );
    let out = dir.join("out");
    std::fs::create_dir(&out).unwrap();
    let w = write(&input, &out, 1.0, "skylit");
    check(&w, "1.1");
    // the file's own theme and images are all still there, first
    let after: Value = serde_json::from_str(&w.text).unwrap();
    let before = model["appearance"]["textures"].as_array().unwrap();
    let n = before.len();
    assert_eq!(
        after["appearance"]["textures"].as_array().unwrap()[..n],
        before[..]
    );
    assert_eq!(
        after["appearance"]["textures"][n]["image"],
        "copy_lightmap_0.png"
    );
}

#[test]
fn delft_cityjson_2_0_with_terrain_round_trip() {
    let Some(input) = common::data("cityjson_v2.0_delft_3dfier/delft.json") else {
        return;
    };
    let dir = temp_dir("writeback-cj-delft");
    check(&write(&input, &dir, 4.0, "skylit"), "2.0");
}

#[test]
fn bag_cityjson_and_cityjsonseq_give_the_same_light() {
    let (Some(doc), Some(seq)) = (
        common::data("cityjsonseq_v2.0_3dbag/3dbag_b2.city.json"),
        common::data("cityjsonseq_v2.0_3dbag/3dbag_b2.city.jsonl"),
    ) else {
        return;
    };
    let (doc_dir, seq_dir) = (
        temp_dir("writeback-cj-bag"),
        temp_dir("writeback-cj-bagseq"),
    );
    let w_doc = write(&doc, &doc_dir, 0.5, "skylit");
    check(&w_doc, "2.0");
    let w_seq = write(&seq, &seq_dir, 0.5, "skylit");
    check(&w_seq, "2.0");
    assert_eq!(w_seq.report.features, 2);
    assert_eq!(w_seq.report.polygons, w_doc.report.polygons);
    assert_eq!(
        w_seq.report.object_attributes,
        w_doc.report.object_attributes
    );
}

#[test]
fn a_second_write_with_the_same_theme_is_refused() {
    let input = common::repo().join("examples/district.city.json");
    let dir = temp_dir("writeback-cj-twice");
    let w = write(&input, &dir, 4.0, "skylit");
    let mut loaded = skylit::pipeline::load(
        std::slice::from_ref(&w.output),
        &ReadOptions::default(),
        &Quiet,
    )
    .expect("load the copy");
    let bake = skylit::pipeline::bake_texels_with(
        &mut loaded,
        &quick_atlas(4.0),
        quick_ao(4),
        VisibilityChoice::Auto,
        None,
        &Quiet,
    )
    .expect("bake");
    let light = Light::new(&loaded.scene, &bake.atlas, &bake.maps);
    let uris: Vec<String> = (0..bake.maps.pages.len())
        .map(|i| format!("again_lightmap_{i}.png"))
        .collect();
    let err = write_cityjson(&w.output, 0, &light, &uris, "skylit", &mut Vec::new())
        .expect_err("a second skylit theme");
    let message = err.to_string();
    assert!(
        message.contains("already has a texture of theme 'skylit'"),
        "{message}"
    );
    assert!(message.contains("copy.city.json"), "{message}");
    // another theme: both themes there, the attributes replaced in place
    let mut bytes = Vec::new();
    let report =
        write_cityjson(&w.output, 0, &light, &uris, "skylit-2", &mut bytes).expect("another theme");
    let text = String::from_utf8(bytes).unwrap();
    assert!(text.contains("\"skylit\":{\"values\"") && text.contains("\"skylit-2\":{\"values\""));
    assert!(report.replaced_attributes > 0);
    let value: Value = serde_json::from_str(&text).expect("JSON");
    assert!(value.is_object());
}

#[test]
fn output_on_the_input_and_a_citygml_input_are_refused_before_the_bake() {
    let dir = temp_dir("writeback-cj-refuse");
    let input = dir.join("city.city.json");
    std::fs::copy(common::repo().join("examples/district.city.json"), &input).expect("copy");
    let formats = skylit::bake::Formats {
        glb: false,
        citygml: false,
        cityjson: true,
        theme: "skylit".into(),
    };
    let options = common::quick_bake(vec![input.clone()], input.clone(), 4.0, 4);
    let err = skylit::bake::bake_to(&options, &formats, &Quiet).expect_err("output = input");
    assert!(err.to_string().contains("city.city.json"), "{err}");
    let options = common::quick_bake(vec![common::example_gml()], dir.join("x.glb"), 4.0, 4);
    let err = skylit::bake::bake_to(&options, &formats, &Quiet).expect_err("CityGML input");
    assert!(err.to_string().contains("no CityJSON file"), "{err}");
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        1,
        "nothing written"
    );
}

#[test]
fn bake_to_writes_glb_city_json_and_shared_pages() {
    let dir = temp_dir("writeback-cj-formats");
    let input = common::repo().join("examples/district.city.json");
    let options = common::quick_bake(vec![input], dir.join("district.glb"), 4.0, 4);
    let formats = skylit::bake::Formats {
        glb: true,
        citygml: false,
        cityjson: true,
        theme: "skylit".into(),
    };
    let summary = skylit::bake::bake_to(&options, &formats, &Quiet).expect("bake");
    for name in [
        "district.glb",
        "district.city.json",
        "district_lightmap_0.png",
    ] {
        assert!(
            dir.join(name).is_file(),
            "{name} missing: {:?}",
            summary.outputs
        );
    }
    let text = std::fs::read_to_string(dir.join("district.city.json")).expect("read");
    assert!(text.contains("\"image\":\"district_lightmap_0.png\""));
    assert!(
        summary
            .model_notes
            .iter()
            .any(|n| n.starts_with("CityJSON 2.0: texture theme 'skylit'")),
        "{:?}",
        summary.model_notes
    );
}
