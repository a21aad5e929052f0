//! The light written back into CityGML (`skylit bake --format citygml`):
//! for the example district (2.0) and shared data of each version (NRW
//! 1.0, London 2.0, OGC 3.0) the copy validates against the offline
//! CityGML schemas (xmllint with the catalog), is the input byte for byte
//! once the inserted parts are removed, and read back gives every baked
//! triangle the light-map coordinates of the bake, pages equal to the
//! light maps, and per surface and object the area-weighted texel mean.
//! Bad input: duplicate ids, a theme that is already there, the output
//! on the input. CityJSON and CityJSONSeq: [`cityjson`].

#[path = "writeback/cityjson.rs"]
mod cityjson;
mod common;
#[path = "writeback/round_trip.rs"]
mod round_trip;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{quick_ao, quick_atlas, read_page, temp_dir};
use skylit::progress::Quiet;
use skylit::visibility::VisibilityChoice;
use skylit::writeback::{write_citygml, CityGmlReport, Light};
use skylit_export::{GreyImage, PngDepth};
use skylit_read::ReadOptions;

/// What one write-back made, and the bake it came from.
struct Written {
    input: PathBuf,
    output: PathBuf,
    text: String,
    report: CityGmlReport,
    loaded: skylit::pipeline::Loaded,
    bake: skylit::pipeline::TexelBake,
    surface_mean: Vec<Option<f64>>,
    object_mean: Vec<Option<f64>>,
}

/// A coarse bake of `input`, its 16-bit pages written into `dir` as
/// `copy_lightmap_<i>.png`: what the CityGML and the CityJSON write-backs
/// start from. Returns the load, the bake and the pages' URIs.
fn bake_with_pages(
    input: &Path,
    dir: &Path,
    texel_m: f32,
) -> (
    skylit::pipeline::Loaded,
    skylit::pipeline::TexelBake,
    Vec<String>,
) {
    let mut loaded =
        skylit::pipeline::load(&[input.to_path_buf()], &ReadOptions::default(), &Quiet)
            .expect("load");
    let bake = skylit::pipeline::bake_texels_with(
        &mut loaded,
        &quick_atlas(texel_m),
        quick_ao(8),
        VisibilityChoice::Auto,
        None,
        &Quiet,
    )
    .expect("bake");
    let uris: Vec<String> = (0..bake.maps.pages.len())
        .map(|i| format!("copy_lightmap_{i}.png"))
        .collect();
    for (page, uri) in bake.maps.pages.iter().zip(&uris) {
        let image = GreyImage {
            width: page.width,
            height: page.height,
            values: &page.values,
        };
        let png = skylit_export::encode_grey_png(image, PngDepth::Sixteen).expect("png");
        std::fs::write(dir.join(uri), png).expect("write page");
    }
    (loaded, bake, uris)
}

/// Bakes `input` coarsely and writes the copy and its 16-bit pages into `dir`.
fn write(input: &Path, dir: &Path, texel_m: f32) -> Written {
    let (loaded, bake, uris) = bake_with_pages(input, dir, texel_m);
    let light = Light::new(&loaded.scene, &bake.atlas, &bake.maps);
    let mut bytes = Vec::new();
    let report =
        write_citygml(input, 0, &light, &uris, "skylit", &mut bytes).expect("write_citygml");
    let (surface_mean, object_mean) = (light.surface_mean.clone(), light.object_mean.clone());
    drop(light);
    let output = dir.join("copy.gml");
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

/// xmllint with every module of the version, offline through the catalog.
fn assert_valid(file: &Path, version: &str) {
    let Some(catalog) = skylit_testkit::shared("schemas/catalog.xml") else {
        return;
    };
    let schemas = catalog.with_file_name("");
    let out = Command::new("xmllint")
        .current_dir(&schemas)
        .env("XML_CATALOG_FILES", &catalog)
        .args(["--nonet", "--noout", "--schema"])
        .arg(schemas.join(format!("wrappers/citygml-{version}-all.xsd")))
        .arg(file)
        .output()
        .unwrap_or_else(|e| panic!("xmllint (apt-get install libxml2-utils): {e}"));
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "{} does not validate against CityGML {version}:\n{}",
        file.display(),
        text.lines().take(20).collect::<Vec<_>>().join("\n")
    );
}

/// Removes every `start … end` span whose start matches.
fn remove_spans(text: &str, start: &str, end: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find(start) {
        out.push_str(&rest[..i]);
        let tail = &rest[i + start.len()..];
        let j = tail.find(end).expect("an inserted element is closed") + end.len();
        rest = &tail[j..];
    }
    out.push_str(rest);
    out
}

/// The copy without what skylit inserted: the appearance member, the
/// attributes and the ids it gave.
fn strip(w: &Written) -> String {
    let t = remove_spans(
        &w.text,
        "\n<app:appearanceMember ",
        "</app:appearanceMember>",
    );
    let t = remove_spans(&t, "\n<core:appearanceMember ", "</core:appearanceMember>");
    let t = remove_spans(
        &t,
        "<gen:doubleAttribute xmlns:gen=",
        "</gen:doubleAttribute>",
    );
    let t = remove_spans(
        &t,
        "<core:genericAttribute xmlns",
        "</core:genericAttribute>",
    );
    remove_spans(&t, " gml:id=\"skylit-", "\"")
}

/// The value of the first skylit attribute after `gml:id="id"`.
fn attribute_after(text: &str, id: &str) -> Option<f64> {
    let at = text.find(&format!("gml:id=\"{id}\""))?;
    let rest = &text[at..];
    let a = rest.find(skylit::writeback::ATTRIBUTE)?;
    let rest = &rest[a..];
    let v = rest.find("<gen:value>")? + "<gen:value>".len();
    let rest = &rest[v..];
    rest[..rest.find('<')?].parse().ok()
}

/// Every check on one written copy.
fn check(w: &Written, version: &str) {
    // 1. outside the insertions, the copy is the input
    let input = std::fs::read_to_string(&w.input).expect("read input");
    let stripped = strip(w);
    if stripped != input {
        let i = stripped
            .bytes()
            .zip(input.bytes())
            .position(|(a, b)| a != b)
            .unwrap_or(stripped.len().min(input.len()));
        panic!(
            "the copy differs from the input at byte {i}: {:?} vs {:?}",
            &stripped[i.saturating_sub(40)..(i + 80).min(stripped.len())],
            &input[i.saturating_sub(40)..(i + 80).min(input.len())]
        );
    }
    assert!(w.report.polygons > 0, "{:?}", w.report);
    assert_eq!(w.report.version, version);

    // 2. valid
    assert_valid(&w.output, version);

    // 3. read back with the theme: the same triangles with the bake's light-map coordinates
    let read = ReadOptions {
        theme: Some("skylit".into()),
        ..ReadOptions::default()
    };
    let (back, _) =
        skylit_scene::load(std::slice::from_ref(&w.output), &read).expect("read the copy");
    let scene = &w.loaded.scene;
    assert_eq!(back.triangles.len(), scene.triangles.len());
    let atlas = &w.bake.atlas;
    let (mut compared, mut baked) = (0usize, 0usize);
    for (t, tri) in scene.triangles.iter().enumerate() {
        assert_eq!(back.triangles[t].p, tri.p, "triangle {t} moved");
        let Some((page, uv)) = atlas.triangle_uv(t as u32) else {
            continue;
        };
        // TIN patches (gml:Triangle) are no texture targets: buildings only
        use skylit_read::SurfaceType as K;
        let relief = matches!(
            scene.surface_of(tri).kind,
            K::Terrain | K::Traffic | K::Water | K::Vegetation
        );
        if relief {
            continue;
        }
        baked += 1;
        let polygon = &back.polygons[back.triangles[t].polygon as usize];
        let Some(texture) = polygon.texture else {
            continue;
        };
        let tex = &back.textures[texture as usize];
        assert_eq!(tex.theme, "skylit");
        assert_eq!(tex.uri, format!("copy_lightmap_{page}.png"));
        for (k, uv) in uv.iter().enumerate() {
            let [s, tt] = back.uvs[t][k];
            assert!(
                (s - uv[0]).abs() < 2e-6 && (tt - (1.0 - uv[1])).abs() < 2e-6,
                "triangle {t} corner {k}: written ({s}, {tt}), bake ({}, {})",
                uv[0],
                1.0 - uv[1]
            );
        }
        compared += 1;
    }
    assert!(baked > 0);
    assert_eq!(
        compared, baked,
        "only {compared} of {baked} baked building triangles textured"
    );

    // the pages beside hold the light maps: the texture at every covered texel centre is the bake's
    for (i, map) in w.bake.maps.pages.iter().enumerate() {
        let (width, values) = read_page(&w.output.with_file_name(format!("copy_lightmap_{i}.png")));
        assert_eq!(width, map.width);
        for (a, b) in values.iter().zip(&map.values) {
            assert!((a - b.clamp(0.0, 1.0)).abs() <= 1.0 / 65535.0, "{a} vs {b}");
        }
    }

    // 4. the attributes: the area-weighted mean of the texels, per surface and object
    let mut sums = vec![(0.0f64, 0.0f64); scene.surfaces.len()];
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
            sums[chart.surface as usize].0 += area * sum / f64::from(n);
            sums[chart.surface as usize].1 += area;
        }
    }
    let mut checked = 0;
    for (si, surface) in scene.surfaces.iter().enumerate() {
        let (Some(id), Some(mean)) = (&surface.id, w.surface_mean[si]) else {
            continue;
        };
        let expected = sums[si].0 / sums[si].1;
        assert!((mean - expected).abs() < 1e-9);
        let written = attribute_after(&w.text, id)
            .unwrap_or_else(|| panic!("surface {id} has no {}", skylit::writeback::ATTRIBUTE));
        assert!(
            (written - expected).abs() <= 1e-9,
            "surface {id}: {written} vs {expected}"
        );
        checked += 1;
    }
    assert_eq!(checked, w.report.surface_attributes);
    let objects = scene
        .objects
        .iter()
        .enumerate()
        .filter(|(oi, _)| w.object_mean[*oi].is_some())
        .count();
    assert!(w.report.object_attributes > 0 && w.report.object_attributes <= objects);
}

#[test]
fn district_citygml_2_0_round_trip() {
    let dir = temp_dir("writeback-district");
    let w = write(&common::example_gml(), &dir, 2.0);
    check(&w, "2.0");
    // the example's polygons have ids, its rings none: each added once, as reported
    assert_eq!(w.report.polygon_ids_added, 0);
    assert!(w.report.ring_ids_added > 0);
    assert_eq!(
        w.text.matches(" gml:id=\"skylit-r").count(),
        w.report.ring_ids_added
    );
    // deterministic bytes
    let again = write(&common::example_gml(), &temp_dir("writeback-again"), 2.0);
    assert_eq!(again.text, w.text);
}

#[test]
fn nrw_citygml_1_0_round_trip() {
    let Some(input) = common::data("nrw_lod2_tile_citygml10/LoD2_32_334_5730_1_NW.gml") else {
        return;
    };
    let dir = temp_dir("writeback-nrw");
    let w = write(&input, &dir, 4.0);
    check(&w, "1.0");
}

#[test]
fn london_citygml_2_0_round_trip() {
    let Some(input) = common::data("london_lod2_citygml20/London_LOD2.gml") else {
        return;
    };
    let dir = temp_dir("writeback-london");
    let w = write(&input, &dir, 8.0);
    check(&w, "2.0");
}

#[test]
fn ogc_citygml_3_0_round_trip() {
    let Some(input) = common::data(
        "ogc_citygml30_buildings/Building_CityGML3.0_LOD2_with_several_attributes.gml",
    ) else {
        return;
    };
    let dir = temp_dir("writeback-ogc");
    let w = write(&input, &dir, 0.5);
    check(&w, "3.0");
}

#[test]
fn xlink_shared_polygons_get_one_coordinate_list_per_ring() {
    let Some(input) = common::data("ogc_citygml30_buildings/BuildingUnits_Storeys_xlink.gml")
    else {
        return;
    };
    let dir = temp_dir("writeback-xlink");
    let w = write(&input, &dir, 0.5);
    check(&w, "3.0");
    // every target and every ring named once
    let mut seen = std::collections::HashSet::new();
    for part in w.text.split("<app:target>").skip(1) {
        let target = &part[..part.find('<').expect("closed")];
        assert!(seen.insert(target.to_string()), "{target} targeted twice");
    }
    let mut rings = std::collections::HashSet::new();
    for part in w.text.split("<app:ring>").skip(1) {
        let ring = &part[..part.find('<').expect("closed")];
        assert!(
            rings.insert(ring.to_string()),
            "{ring} has two coordinate lists"
        );
    }
    assert_eq!(seen.len(), w.report.polygons);
}

#[test]
fn duplicate_ids_leave_the_polygon_untextured_with_a_note() {
    let text = std::fs::read_to_string(common::example_gml()).expect("read");
    let marker = "<gml:Polygon gml:id=\"";
    let first = text.find(marker).expect("a polygon with id") + marker.len();
    let id = &text[first..first + text[first..].find('"').expect("closed")];
    let second = first + text[first..].find(marker).expect("a second polygon") + marker.len();
    let end = second + text[second..].find('"').expect("closed");
    let broken = format!("{}{id}{}", &text[..second], &text[end..]);
    let dir = temp_dir("writeback-duplicate");
    let input = dir.join("duplicate.gml");
    std::fs::write(&input, &broken).expect("write");
    let out = dir.join("out");
    std::fs::create_dir(&out).expect("mkdir");
    let w = write(&input, &out, 4.0);
    let note = w
        .report
        .notes
        .iter()
        .find(|n| n.contains(&format!("gml:id '{id}' is not unique")))
        .unwrap_or_else(|| panic!("no note on {id}: {:?}", w.report.notes));
    assert!(note.contains("duplicate.gml:"), "{note}");
    assert!(
        !w.text.contains(&format!("uri=\"#{id}\"")),
        "{id} was targeted"
    );
    assert!(w.report.polygons > 0);
}

#[test]
fn a_second_write_with_the_same_theme_is_refused() {
    let dir = temp_dir("writeback-twice");
    let w = write(&common::example_gml(), &dir, 4.0);
    let again = temp_dir("writeback-twice-2");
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
    let err = write_citygml(&w.output, 0, &light, &[], "skylit", &mut Vec::new())
        .expect_err("a second skylit theme");
    let message = err.to_string();
    assert!(
        message.contains("already has an appearance of theme 'skylit'"),
        "{message}"
    );
    assert!(message.contains("copy.gml"), "{message}");
    // another theme name is fine, and the first theme's textures stay
    let mut bytes = Vec::new();
    write_citygml(&w.output, 0, &light, &[], "skylit-2", &mut bytes).expect("another theme");
    let text = String::from_utf8(bytes).expect("UTF-8");
    assert!(text.contains("<app:theme>skylit</app:theme>"));
    assert!(text.contains("<app:theme>skylit-2</app:theme>"));
    drop(again);
}

#[test]
fn output_on_the_input_is_refused_before_the_bake() {
    let dir = temp_dir("writeback-refuse");
    let input = dir.join("city.gml");
    std::fs::copy(common::example_gml(), &input).expect("copy");
    let options = common::quick_bake(vec![input.clone()], input.clone(), 4.0, 4);
    let formats = skylit::bake::Formats {
        glb: false,
        citygml: true,
        cityjson: false,
        theme: "skylit".into(),
    };
    let err = skylit::bake::bake_to(&options, &formats, &Quiet).expect_err("output = input");
    assert!(err.to_string().contains("city.gml"), "{err}");
    assert_eq!(
        std::fs::read(&input).expect("read"),
        std::fs::read(common::example_gml()).expect("read")
    );
}

#[test]
fn bake_to_writes_glb_gml_and_shared_pages() {
    let dir = temp_dir("writeback-formats");
    let options = common::quick_bake(
        vec![common::example_gml()],
        dir.join("district.glb"),
        4.0,
        4,
    );
    let formats = skylit::bake::Formats {
        glb: true,
        citygml: true,
        cityjson: false,
        theme: "skylit".into(),
    };
    let summary = skylit::bake::bake_to(&options, &formats, &Quiet).expect("bake");
    for name in ["district.glb", "district.gml", "district_lightmap_0.png"] {
        assert!(
            dir.join(name).is_file(),
            "{name} missing: {:?}",
            summary.outputs
        );
    }
    let text = std::fs::read_to_string(dir.join("district.gml")).expect("read");
    assert!(text.contains("<app:imageURI>district_lightmap_0.png</app:imageURI>"));
    assert!(
        summary
            .model_notes
            .iter()
            .any(|n| n.contains("gml:id added")),
        "{:?}",
        summary.model_notes
    );
    assert_valid(&dir.join("district.gml"), "2.0");
}
