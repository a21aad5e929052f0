//! Helpers of both test binaries (`skylit.rs`: bake, probe, info;
//! `render.rs`: render): paths, temporary folders, quick options, PNG
//! decoding, the glTF validator, tiny models. Each binary uses a part, so
//! unused ones are allowed.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::Vec3;
use skylit::bake::{BakeOptions, BakeSummary, Mode, Occlusion};
use skylit::progress::Quiet;
use skylit::render::{CameraChoice, Prepared, RenderOptions};
use skylit_atlas::AtlasOptions;
use skylit_bake::ao::AoSettings;
use skylit_render::{Image, RenderSettings};

pub use skylit_testkit::{data, example_gml, repo, temp_dir};

#[test]
fn issue_14_10_two_calls_with_one_name_get_two_folders() {
    assert_ne!(
        temp_dir("same").to_path_buf(),
        temp_dir("same").to_path_buf()
    );
}

/// Coarse and quick light maps.
pub fn quick_atlas(texel_m: f32) -> AtlasOptions {
    AtlasOptions {
        texel_size_m: Some(texel_m),
        ..AtlasOptions::default()
    }
}

/// Few rays per texel, each sample its own directions.
pub fn quick_ao(rays: u32) -> AoSettings {
    AoSettings {
        sampling: skylit_sky::Sampling::PerPoint { rays },
        ..AoSettings::default()
    }
}

/// Bake options for tests: coarse and few rays, 16-bit pages.
pub fn quick_bake(inputs: Vec<PathBuf>, output: PathBuf, texel_m: f32, rays: u32) -> BakeOptions {
    BakeOptions {
        inputs,
        output: Some(output),
        read: skylit::ReadOptions::default(),
        atlas: quick_atlas(texel_m),
        ao: quick_ao(rays),
        mode: Mode::Texels,
        max_edge_m: None,
        occlusion: Occlusion::Absolute,
        png16: true,
        look: skylit::bake::LookChoice::Occlusion,
        visibility: skylit::visibility::VisibilityChoice::Auto,
        sun: Default::default(),
        facade: Some(Default::default()),
    }
}

/// Runs a bake quietly.
pub fn run_bake(options: &BakeOptions) -> BakeSummary {
    skylit::bake::bake(options, &Quiet).expect("bake")
}

/// Loads and bakes in memory quietly (or reads a GLB).
pub fn prepare(inputs: &[PathBuf], texel_m: f32, rays: u32) -> Prepared {
    skylit::render::prepare(
        inputs,
        &skylit::ReadOptions::default(),
        &quick_atlas(texel_m),
        &quick_ao(rays),
        &Quiet,
    )
    .expect("prepare")
}

/// Render options for a small test image.
pub fn small(inputs: Vec<PathBuf>, output: PathBuf, texel_m: f32, rays: u32) -> RenderOptions {
    RenderOptions {
        inputs,
        output,
        read: skylit::ReadOptions::default(),
        atlas: quick_atlas(texel_m),
        ao: quick_ao(rays),
        camera: CameraChoice::Oblique,
        fov_deg: 40.0,
        width: 240,
        height: 150,
        settings: RenderSettings::default(),
        compare: false,
        highlight: None,
    }
}

/// Decodes a PNG: its info and samples.
fn decode_png(path: &Path) -> (png::OutputInfo, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    (info, buf)
}

/// Decodes an 8-bit RGB PNG: width, height, samples.
pub fn read_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let (info, buf) = decode_png(path);
    assert_eq!(info.color_type, png::ColorType::Rgb);
    (info.width, info.height, buf)
}

/// Decodes a 16-bit grey PNG page into values 0..1.
pub fn read_page(path: &Path) -> (u32, Vec<f32>) {
    let (info, buf) = decode_png(path);
    assert_eq!(info.color_type, png::ColorType::Grayscale);
    assert_eq!(info.bit_depth, png::BitDepth::Sixteen);
    let values = buf
        .chunks_exact(2)
        .map(|c| u16::from_be_bytes([c[0], c[1]]) as f32 / 65535.0)
        .collect();
    (info.width, values)
}

/// The Khronos glTF validator on `file`: number of errors. Fails the
/// test when node or the npm package are missing (scripts/test installs
/// them), unless SKYLIT_SKIP_NODE=1.
pub fn gltf_errors(file: &Path) -> Option<u64> {
    if std::env::var("SKYLIT_SKIP_NODE").as_deref() == Ok("1") {
        eprintln!(
            "SKYLIT_SKIP_NODE=1: validator skipped for {}",
            file.display()
        );
        return None;
    }
    let out = Command::new("node")
        .arg(repo().join("scripts/validate-gltf.mjs"))
        .arg(file)
        .arg("--json")
        .output()
        .expect("node not found: run scripts/test (it installs node packages), or set SKYLIT_SKIP_NODE=1");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "validator gave no JSON ({e}); run `npm ci` in the repository root\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    let errors = report["issues"]["numErrors"].as_u64().expect("numErrors");
    if errors > 0 {
        eprintln!(
            "{}",
            serde_json::to_string_pretty(&report["issues"]).unwrap()
        );
    }
    Some(errors)
}

/// A CityGML 2.0 file with boxes (x0, y0, w, d, h) on open ground at
/// `offset`, flat roofs split into two polygons along x, and gml:ids.
pub fn boxes_gml(offset: [f64; 3], boxes: &[[f64; 5]]) -> String {
    let mut s = String::from(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<core:CityModel xmlns:core="http://www.opengis.net/citygml/2.0" xmlns:bldg="http://www.opengis.net/citygml/building/2.0" xmlns:gml="http://www.opengis.net/gml">
"#,
    );
    let p = |x: f64, y: f64, z: f64| {
        format!(
            "{:.3} {:.3} {:.3}",
            x + offset[0],
            y + offset[1],
            z + offset[2]
        )
    };
    let poly = |s: &mut String, id: &str, kind: &str, ring: &[(f64, f64, f64)]| {
        let mut pts: Vec<String> = ring.iter().map(|&(x, y, z)| p(x, y, z)).collect();
        pts.push(pts[0].clone());
        s.push_str(&format!(
            "<bldg:boundedBy><bldg:{kind}><bldg:lod2MultiSurface><gml:MultiSurface><gml:surfaceMember><gml:Polygon gml:id=\"{id}\"><gml:exterior><gml:LinearRing><gml:posList srsDimension=\"3\">{}</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember></gml:MultiSurface></bldg:lod2MultiSurface></bldg:{kind}></bldg:boundedBy>\n",
            pts.join(" ")
        ));
    };
    for (i, &[x0, y0, w, d, h]) in boxes.iter().enumerate() {
        s.push_str(&format!(
            "<core:cityObjectMember><bldg:Building gml:id=\"B{i}\">\n"
        ));
        let (x1, y1) = (x0 + w, y0 + d);
        let xm = x0 + w / 2.0;
        let id = |n: &str| format!("B{i}_{n}");
        poly(
            &mut s,
            &id("roof_a"),
            "RoofSurface",
            &[(x0, y0, h), (xm, y0, h), (xm, y1, h), (x0, y1, h)],
        );
        poly(
            &mut s,
            &id("roof_b"),
            "RoofSurface",
            &[(xm, y0, h), (x1, y0, h), (x1, y1, h), (xm, y1, h)],
        );
        poly(
            &mut s,
            &id("ground"),
            "GroundSurface",
            &[(x0, y0, 0.0), (x0, y1, 0.0), (x1, y1, 0.0), (x1, y0, 0.0)],
        );
        poly(
            &mut s,
            &id("wall_s"),
            "WallSurface",
            &[(x0, y0, 0.0), (x1, y0, 0.0), (x1, y0, h), (x0, y0, h)],
        );
        poly(
            &mut s,
            &id("wall_e"),
            "WallSurface",
            &[(x1, y0, 0.0), (x1, y1, 0.0), (x1, y1, h), (x1, y0, h)],
        );
        poly(
            &mut s,
            &id("wall_n"),
            "WallSurface",
            &[(x1, y1, 0.0), (x0, y1, 0.0), (x0, y1, h), (x1, y1, h)],
        );
        poly(
            &mut s,
            &id("wall_w"),
            "WallSurface",
            &[(x0, y1, 0.0), (x0, y0, 0.0), (x0, y0, h), (x0, y1, h)],
        );
        s.push_str("</bldg:Building></core:cityObjectMember>\n");
    }
    s.push_str("</core:CityModel>\n");
    s
}

/// Checks that an RGB8 image shows something: most pixels are not the
/// background and their brightness varies.
pub fn assert_not_blank(rgb8: &[u8], background: [u8; 3], what: &str) {
    let pixels: Vec<[u8; 3]> = rgb8.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    let model = pixels.iter().filter(|p| **p != background).count();
    let frac = model as f64 / pixels.len() as f64;
    assert!(
        frac > 0.04,
        "{what}: only {:.1}% model pixels",
        frac * 100.0
    );
    let lum: Vec<f64> = pixels
        .iter()
        .map(|p| f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2]))
        .collect();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    let sd = (lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lum.len() as f64).sqrt();
    assert!(sd > 10.0, "{what}: flat image, sd {sd}");
}

/// The background as the PNG stores it.
pub fn background_u8() -> [u8; 3] {
    let bg = RenderSettings::default().background;
    let bytes = skylit_export::encode_srgb_png(1, 1, &[bg]).unwrap();
    let dir = temp_dir("bg");
    let path = dir.join("bg.png");
    std::fs::write(&path, bytes).unwrap();
    let (_, _, px) = read_png(&path);
    [px[0], px[1], px[2]]
}

/// Mean linear luminance of the 3×3 pixels around image point `(x, y)`.
pub fn lum_at(image: &Image, (x, y): (f32, f32)) -> f32 {
    let (cx, cy) = (x as i64, y as i64);
    let mut sum = 0.0;
    let mut n = 0.0;
    for dy in -1..=1 {
        for dx in -1..=1 {
            let (px, py) = (cx + dx, cy + dy);
            if px >= 0 && py >= 0 && px < i64::from(image.width) && py < i64::from(image.height) {
                let c = image.pixel(px as u32, py as u32);
                sum += 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
                n += 1.0;
            }
        }
    }
    sum / n
}

/// Centroids of flat roof triangles of at least `min_area` m².
pub fn flat_roof_centroids(p: &Prepared, min_area: f32) -> Vec<(u32, Vec3)> {
    p.scene
        .triangles
        .iter()
        .enumerate()
        .filter(|(_, t)| p.scene.surface_of(t).kind == skylit_read::SurfaceType::Roof)
        .filter_map(|(i, t)| {
            let [a, b, c] = t.p;
            let cross = (b - a).cross(c - a);
            let n = cross.normalize_or_zero();
            (n.z.abs() > 0.99 && cross.length() * 0.5 >= min_area)
                .then(|| (i as u32, (a + b + c) / 3.0))
        })
        .collect()
}
