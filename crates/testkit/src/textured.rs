//! A generated textured city for the facade atlas's tests and benchmarks:
//! boxes whose walls each carry their own small PNG (base hue, window
//! stripes and noise, so a wrong offset or a neighbour's texel shows),
//! written as CityJSON 1.1 with its images in `appearances/`.

use std::path::{Path, PathBuf};

use serde_json::json;

use crate::Rng;

/// Writes an 8-bit RGB PNG.
fn write_png(path: &Path, width: u32, height: u32, rgb: &[u8]) {
    let file = std::fs::File::create(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().expect("PNG header");
    writer.write_image_data(rgb).expect("PNG data");
}

/// What the generated city holds, for the assertions.
#[derive(Debug, Clone)]
pub struct City {
    /// The CityJSON file.
    pub path: PathBuf,
    /// Images that decode.
    pub images: usize,
    /// Walls whose texture repeats beyond the unroll limit.
    pub repeating_walls: usize,
    /// Names of the broken images.
    pub broken: Vec<String>,
}

fn below(rng: &mut Rng, n: u64) -> u64 {
    rng.next_u64() % n
}

/// A facade image: a base hue per image, window stripes and noise, so
/// a wrong offset or a neighbour's texel shows.
fn facade_image(rng: &mut Rng, w: u32, h: u32) -> Vec<u8> {
    let base = [
        below(rng, 256) as u8,
        below(rng, 256) as u8,
        below(rng, 256) as u8,
    ];
    (0..w * h)
        .flat_map(|i| {
            let (x, y) = (i % w, i / w);
            let window = (x / 4) % 2 == 1 && (y / 6) % 2 == 1;
            let noise = below(rng, 24) as u8;
            base.map(|c| {
                let c = if window { c / 3 } else { c };
                c.saturating_add(noise)
            })
        })
        .collect()
}

/// Writes a city of `n` buildings into `dir`: four walls each, each
/// wall its own image except that every fifth building's first two
/// walls share one with overlapping regions; every seventh building's
/// first wall repeats 1.5 times (unrolled), every eleventh's 6 times
/// (beyond the unroll limit: unrolled averaged down); one image is broken and one is missing. `n` ≥ 2.
pub fn textured_city(dir: &Path, n: usize, seed: u64) -> City {
    let mut rng = Rng(seed);
    std::fs::create_dir_all(dir.join("appearances")).unwrap();
    let side = (n as f64).sqrt().ceil() as usize;
    let mut vertices = Vec::new();
    let mut uvs: Vec<[f64; 2]> = Vec::new();
    let mut textures = Vec::new();
    let mut objects = serde_json::Map::new();
    let mut repeating_walls = 0;
    for b in 0..n {
        let (gx, gy) = ((b % side) as i64 * 20_000, (b / side) as i64 * 20_000);
        let (w, d, h) = (
            8_000 + below(&mut rng, 6) as i64 * 1000,
            8_000 + below(&mut rng, 6) as i64 * 1000,
            6_000 + below(&mut rng, 20) as i64 * 1000,
        );
        let base = vertices.len();
        for &(x, y) in &[(0, 0), (w, 0), (w, d), (0, d)] {
            vertices.push([gx + x, gy + y, 0]);
        }
        for &(x, y) in &[(0, 0), (w, 0), (w, d), (0, d)] {
            vertices.push([gx + x, gy + y, h]);
        }
        let mut boundaries = vec![json!([[base + 4, base + 5, base + 6, base + 7]])];
        let mut tex_values = vec![json!([[null]])];
        let mut shared: Option<usize> = None;
        for k in 0..4 {
            let (a, c) = (base + k, base + (k + 1) % 4);
            boundaries.push(json!([[a, c, c + 4, a + 4]]));
            // the wall's image and its coordinate range
            let (t, u0, u1) = if b % 5 == 0 && k == 1 {
                (shared.unwrap(), 0.4, 1.0)
            } else {
                let t = textures.len();
                let name = format!("appearances/b{b}_w{k}.png");
                let (iw, ih) = (
                    8 + below(&mut rng, 40) as u32,
                    16 + below(&mut rng, 48) as u32,
                );
                let pixels = facade_image(&mut rng, iw, ih);
                write_png(&dir.join(&name), iw, ih, &pixels);
                textures.push(json!({"type": "PNG", "image": name}));
                if b % 5 == 0 && k == 0 {
                    shared = Some(t);
                    (t, 0.0, 0.6)
                } else if b % 11 == 0 && k == 0 {
                    repeating_walls += 1;
                    (t, 0.0, 6.0)
                } else if b % 7 == 0 && k == 0 {
                    (t, 0.0, 1.5)
                } else {
                    (t, 0.0, 1.0)
                }
            };
            let uv = uvs.len();
            uvs.extend([[u0, 0.0], [u1, 0.0], [u1, 1.0], [u0, 1.0]]);
            tex_values.push(json!([[t, uv, uv + 1, uv + 2, uv + 3]]));
        }
        objects.insert(
            format!("b{b}"),
            json!({
                "type": "Building",
                "geometry": [{
                    "type": "MultiSurface",
                    "lod": "2",
                    "boundaries": boundaries,
                    "semantics": {
                        "surfaces": [{"type": "RoofSurface"}, {"type": "WallSurface"}],
                        "values": [0, 1, 1, 1, 1]
                    },
                    "texture": {"facade": {"values": tex_values}}
                }]
            }),
        );
    }
    // one broken and one missing image, on the second building's roof and
    // first wall (whose own image then goes unused)
    let broken_name = "appearances/broken.png";
    std::fs::write(dir.join(broken_name), b"\x89PNG\r\n\x1a\nnot really").unwrap();
    textures.push(json!({"type": "PNG", "image": broken_name}));
    textures.push(json!({"type": "PNG", "image": "appearances/missing.png"}));
    let last = objects.get_mut("b1").unwrap();
    let values = &mut last["geometry"][0]["texture"]["facade"]["values"];
    let uv = uvs.len();
    uvs.extend([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    values[0] = json!([[textures.len() - 2, uv, uv + 1, uv + 2, uv + 3]]);
    values[1] = json!([[textures.len() - 1, uv, uv + 1, uv + 2, uv + 3]]);
    let images = textures.len() - 3;
    let model = json!({
        "type": "CityJSON",
        "version": "1.1",
        "transform": {"scale": [0.001, 0.001, 0.001], "translate": [0.0, 0.0, 0.0]},
        "metadata": {"referenceSystem": "https://www.opengis.net/def/crs/EPSG/0/7415"},
        "CityObjects": objects,
        "vertices": vertices,
        "appearance": {"textures": textures, "vertices-texture": uvs}
    });
    let path = dir.join("city.json");
    std::fs::write(&path, serde_json::to_vec(&model).unwrap()).unwrap();
    City {
        path,
        images,
        repeating_walls,
        broken: vec![broken_name.into()],
    }
}
