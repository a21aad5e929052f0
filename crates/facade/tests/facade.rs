//! Integration tests of the facade atlas: the PLATEAU and Rotterdam
//! textured models, and generated cities with hundreds of small facade
//! images written by the test. Every page is compared with its sources at
//! the texel centres and at each promised mip level.

use std::path::{Path, PathBuf};

use skylit_facade::check::{assert_well_formed, compare_page};
use skylit_facade::{FacadeAtlas, FacadeOptions, PolygonLook};
use skylit_scene::Scene;

fn load(path: &Path) -> Scene {
    let (scene, _) =
        skylit_scene::load(&[path.to_path_buf()], &skylit_read::ReadOptions::default())
            .expect("model loads");
    scene
}

/// Paints every page and compares it with the sources at levels
/// `0..=mip_levels`; returns the worst (mean, max) |Δ| per level.
fn compare_all(atlas: &FacadeAtlas, scene: &Scene) -> Vec<(f64, f64, u64)> {
    let levels = atlas.options.mip_levels;
    let mut worst = vec![(0.0f64, 0.0f64, 0u64); levels as usize + 1];
    for page in 0..atlas.pages.len() as u32 {
        let (pixels, problems) = atlas.paint_page(scene, page);
        assert!(problems.is_empty(), "{problems:?}");
        for level in 0..=levels {
            let c = compare_page(atlas, scene, page, &pixels, level);
            let w = &mut worst[level as usize];
            w.0 = w.0.max(c.mean_abs);
            w.1 = w.1.max(c.max_abs);
            w.2 += c.samples;
        }
    }
    worst
}

fn assert_faithful(name: &str, atlas: &FacadeAtlas, scene: &Scene, max_bound: f64) {
    assert_well_formed(atlas);
    let worst = compare_all(atlas, scene);
    let s = atlas.stats;
    eprintln!(
        "{name}: {} images, {} polygons in {} regions on {} pages {:?}, occupancy {:.1} %, \
         {} repeating polygons; per level (mean, max |Δ|, samples): {worst:?}",
        s.images,
        s.polygons,
        atlas.regions.len(),
        atlas.pages.len(),
        atlas
            .pages
            .iter()
            .map(|p| (p.width, p.height))
            .collect::<Vec<_>>(),
        100.0 * s.occupancy(),
        s.repeating_polygons,
    );
    for (level, &(mean, max, samples)) in worst.iter().enumerate() {
        assert!(samples > 0, "{name}: level {level} compared nothing");
        let bound = if level == 0 { 2.0 } else { 4.0 };
        assert!(
            mean <= bound,
            "{name}: level {level}: mean |Δ| {mean} > {bound}"
        );
        assert!(
            max <= max_bound,
            "{name}: level {level}: max |Δ| {max}: bleeding"
        );
    }
}

mod real {
    //! The shared textured models.

    use super::*;
    use skylit_testkit::data;

    #[test]
    fn plateau_facades_reproduce_their_sources_at_every_promised_level() {
        let Some(path) =
            data("plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml")
        else {
            return;
        };
        let scene = load(&path);
        let atlas = FacadeAtlas::build(&scene, &FacadeOptions::default()).unwrap();
        assert!(atlas.problems.is_empty(), "{:?}", atlas.problems);
        assert_eq!(atlas.stats.images, 3);
        assert!(atlas.stats.polygons > 100, "{:?}", atlas.stats);
        // three images of 1024², 512 × 1024 and 128²: one page
        assert_eq!(atlas.pages.len(), 1);
        assert_faithful("PLATEAU", &atlas, &scene, 3.0);
    }

    #[test]
    fn rotterdam_facades_reproduce_their_source() {
        let Some(path) = data("cityjson_v1.1_rotterdam_subset_textured/rotterdam_subset.json")
        else {
            return;
        };
        let scene = load(&path);
        let atlas = FacadeAtlas::build(&scene, &FacadeOptions::default()).unwrap();
        assert!(atlas.problems.is_empty(), "{:?}", atlas.problems);
        assert_eq!(atlas.stats.images, 1);
        assert_eq!(atlas.pages.len(), 1);
        assert_faithful("Rotterdam", &atlas, &scene, 3.0);
    }
}

mod generated {
    //! A generated city: boxes whose walls each have their own small PNG,
    //! some sharing an image with overlapping regions, some repeating.

    use super::*;
    use serde_json::json;
    use skylit_facade::decode::{encode_png, Rgb8};

    /// What the generated city holds, for the assertions.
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

    /// A small deterministic generator (SplitMix64).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        fn below(&mut self, n: u64) -> u64 {
            self.next() % n
        }
    }

    /// A facade image: a base hue per image, window stripes and noise, so
    /// a wrong offset or a neighbour's texel shows.
    fn facade_image(rng: &mut Rng, w: u32, h: u32) -> Rgb8 {
        let base = [
            rng.below(256) as u8,
            rng.below(256) as u8,
            rng.below(256) as u8,
        ];
        let pixels = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let window = (x / 4) % 2 == 1 && (y / 6) % 2 == 1;
                let noise = rng.below(24) as u8;
                base.map(|c| {
                    let c = if window { c / 3 } else { c };
                    c.saturating_add(noise)
                })
            })
            .collect();
        Rgb8 {
            width: w,
            height: h,
            pixels,
        }
    }

    /// Writes a city of `n` buildings into `dir`: four walls each, each
    /// wall its own image except that every fifth building's first two
    /// walls share one with overlapping regions; every seventh building's
    /// first wall repeats 1.5 times (unrolled), every eleventh's 6 times
    /// (kept repeating); one image is broken and one is missing. `n` ≥ 2.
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
                8_000 + rng.below(6) as i64 * 1000,
                8_000 + rng.below(6) as i64 * 1000,
                6_000 + rng.below(20) as i64 * 1000,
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
                    let (iw, ih) = (8 + rng.below(40) as u32, 16 + rng.below(48) as u32);
                    std::fs::write(
                        dir.join(&name),
                        encode_png(&facade_image(&mut rng, iw, ih)).unwrap(),
                    )
                    .unwrap();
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

    #[test]
    fn hundreds_of_small_facades_share_few_pages_and_keep_their_colours() {
        let dir = skylit_testkit::temp_dir("facade-city");
        let city = textured_city(&dir, 100, 7);
        let scene = load(&city.path);
        let atlas = FacadeAtlas::build(&scene, &FacadeOptions::default()).unwrap();
        // the broken image is named and the rest goes on
        assert_eq!(atlas.stats.broken_images, 1, "{:?}", atlas.problems);
        assert!(
            atlas.problems.iter().any(|p| p.contains(&city.broken[0])),
            "{:?}",
            atlas.problems
        );
        assert_eq!(atlas.stats.images, city.images);
        assert!(city.images >= 300, "{}", city.images);
        assert_eq!(atlas.stats.repeating_polygons, city.repeating_walls);
        // every wall with a good image is in the atlas or repeating
        let walls = scene
            .polygons
            .iter()
            .enumerate()
            .filter(|(i, p)| {
                p.texture.is_some_and(|t| atlas.sizes[t as usize].is_some())
                    && !matches!(atlas.look(*i as u32), PolygonLook::Untextured)
            })
            .count();
        assert_eq!(walls, 4 * 100 - 1, "all walls but the missing image's");
        // the shared images' two walls overlap: one region each
        assert!(
            atlas.regions.len() < walls,
            "{} regions",
            atlas.regions.len()
        );
        assert_eq!(atlas.pages.len(), 1, "{:?}", atlas.pages);
        assert_faithful("generated 100", &atlas, &scene, 3.0);

        // the comparison sees a page shifted by one texel
        let (mut pixels, _) = atlas.paint_page(&scene, 0);
        pixels.pixels.rotate_right(1);
        let shifted = compare_page(&atlas, &scene, 0, &pixels, 0);
        assert!(shifted.mean_abs > 4.0, "{shifted:?}");
    }

    #[test]
    fn small_pages_and_a_texel_limit_spread_and_shrink_regions_faithfully() {
        let dir = skylit_testkit::temp_dir("facade-city-small");
        let city = textured_city(&dir, 40, 11);
        let scene = load(&city.path);
        let options = FacadeOptions {
            page_side: 128,
            ..FacadeOptions::default()
        };
        let atlas = FacadeAtlas::build(&scene, &options).unwrap();
        assert!(atlas.pages.len() > 2, "{:?}", atlas.pages);
        assert_faithful("generated 40, 128² pages", &atlas, &scene, 3.0);
        // a texel limit coarser than the sources averages regions down
        let coarse = FacadeOptions {
            facade_texel_m: Some(0.5),
            ..FacadeOptions::default()
        };
        let shrunk = FacadeAtlas::build(&scene, &coarse).unwrap();
        assert!(shrunk.stats.shrunk_regions > 0, "{:?}", shrunk.stats);
        assert!(shrunk.stats.region_texels < atlas.stats.region_texels);
        assert_faithful("generated 40, 0.5 m texels", &shrunk, &scene, 3.0);
    }

    #[test]
    fn the_same_city_gives_the_same_page_bytes() {
        let dir = skylit_testkit::temp_dir("facade-city-bytes");
        let city = textured_city(&dir, 12, 3);
        let scene = load(&city.path);
        let png = |scene: &Scene| {
            let atlas = FacadeAtlas::build(scene, &FacadeOptions::default()).unwrap();
            let (pixels, _) = atlas.paint_page(scene, 0);
            encode_png(&pixels).unwrap()
        };
        assert_eq!(png(&scene), png(&load(&city.path)));
    }
}
