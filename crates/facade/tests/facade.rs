//! Integration tests of the facade atlas: the PLATEAU and Rotterdam
//! textured models, and generated cities with hundreds of small facade
//! images written by the test. Every page is compared with its sources at
//! the texel centres and at each promised mip level.

use std::path::Path;

use skylit_facade::check::{assert_well_formed, compare_baked_page, compare_page};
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
        // three images of 1024², 512 × 1024 and 128²: one page, cut to a
        // width that holds two side by side
        assert_eq!(atlas.pages.len(), 1);
        assert!(
            atlas.stats.occupancy() >= 0.85,
            "{:.1} % occupied, {:?}",
            100.0 * atlas.stats.occupancy(),
            atlas.pages
        );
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
    use skylit_facade::decode::encode_png;
    use skylit_testkit::textured::textured_city;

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
        // walls repeating beyond the unroll limit are unrolled averaged down
        assert_eq!(atlas.stats.repeating_polygons, 0);
        assert!(city.repeating_walls > 0);
        assert!(
            atlas.stats.shrunk_regions >= city.repeating_walls,
            "{:?}",
            atlas.stats
        );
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
    fn pages_filled_in_rank_order_follow_the_rank() {
        let dir = skylit_testkit::temp_dir("facade-city-ranked");
        let city = textured_city(&dir, 100, 19);
        let scene = load(&city.path);
        let options = FacadeOptions {
            page_side: 256,
            ..FacadeOptions::default()
        };
        // rank: the polygon's building, in reverse
        let rank: Vec<u32> = scene
            .polygons
            .iter()
            .map(|p| u32::MAX - 1 - scene.surfaces[p.surface as usize].object)
            .collect();
        let ranked: Vec<(u32, u32)> = rank.iter().map(|&r| (0, r)).collect();
        let atlas = FacadeAtlas::build_in_order(&scene, &options, &ranked).unwrap();
        let first_fit = FacadeAtlas::build(&scene, &options).unwrap();
        assert!(atlas.pages.len() > 3, "{:?}", atlas.pages);
        assert_faithful("generated 100, ranked, 256² pages", &atlas, &scene, 3.0);
        // light pages stand-in: ten runs of consecutive ranks; the pairs
        // (colour page, run) are about colour pages + runs when pages follow
        // the rank, near their product when they do not
        let pairs = |atlas: &FacadeAtlas| {
            let mut ranks: Vec<u32> = rank.clone();
            ranks.sort_unstable();
            ranks.dedup();
            let run = |r: u32| ranks.binary_search(&r).unwrap_or(0) * 10 / ranks.len();
            let set: std::collections::BTreeSet<(u32, usize)> = (0..scene.polygons.len())
                .filter_map(|p| match atlas.look(p as u32) {
                    PolygonLook::Atlas(r) => Some((atlas.regions[r as usize].page, run(rank[p]))),
                    _ => None,
                })
                .collect();
            set.len()
        };
        let (ranked, unranked) = (pairs(&atlas), pairs(&first_fit));
        eprintln!(
            "ranked: {} pages, {:.1} % occupied, {ranked} (page, run) pairs; first fit: {} pages, {:.1} %, {unranked} pairs",
            atlas.pages.len(),
            100.0 * atlas.stats.occupancy(),
            first_fit.pages.len(),
            100.0 * first_fit.stats.occupancy()
        );
        assert!(ranked <= atlas.pages.len() + 10, "{ranked} pairs");
        assert!(unranked > 2 * ranked, "{unranked} pairs first fit");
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

mod baked {
    //! The baked look: pages times a light that varies across every wall
    //! (a smooth function of the surface point), against the sources times
    //! the same light at the texel centres and the promised mip levels.

    use super::*;
    use skylit_testkit::data;
    use skylit_testkit::textured::textured_city;

    /// A light that differs between walls facing east-west (about 1) and
    /// north-south (about 0.35) and changes smoothly over some metres.
    fn light_of(scene: &Scene) -> impl Fn(u32, [f64; 3]) -> f32 + '_ {
        |t, w| {
            let tri = &scene.triangles[t as usize];
            let p = tri.p;
            let q = p[0] * w[0] as f32 + p[1] * w[1] as f32 + p[2] * w[2] as f32;
            let n = scene.polygons[tri.polygon as usize].normal;
            (0.35 + 0.65 * n.x.abs()) * (0.8 + 0.2 * (0.3 * (q.x + q.y + q.z)).sin())
        }
    }

    fn baked_options() -> FacadeOptions {
        FacadeOptions {
            unique_texels: true,
            unroll_limit: f32::INFINITY,
            ..FacadeOptions::default()
        }
    }

    /// Worst (mean, max, samples) per level of every baked page.
    fn compare_baked(atlas: &FacadeAtlas, scene: &Scene) -> Vec<(f64, f64, u64)> {
        let light = light_of(scene);
        let mut worst = vec![(0.0f64, 0.0f64, 0u64); atlas.options.mip_levels as usize + 1];
        for page in 0..atlas.pages.len() as u32 {
            let (mut pixels, problems) = atlas.paint_page(scene, page);
            assert!(problems.is_empty(), "{problems:?}");
            atlas.bake_light(scene, page, &mut pixels, &light);
            for (level, w) in worst.iter_mut().enumerate() {
                let c = compare_baked_page(atlas, scene, page, &pixels, level as u32, &light);
                w.0 = w.0.max(c.mean_abs);
                w.1 = w.1.max(c.max_abs);
                w.2 += c.samples;
            }
        }
        worst
    }

    fn assert_baked_faithful(name: &str, atlas: &FacadeAtlas, scene: &Scene) {
        assert_well_formed(atlas);
        let worst = compare_baked(atlas, scene);
        eprintln!(
            "{name} baked: {} regions on {} pages, occupancy {:.1} %; per level (mean, max |Δ|, samples): {worst:?}",
            atlas.regions.len(),
            atlas.pages.len(),
            100.0 * atlas.stats.occupancy()
        );
        for (level, &(mean, _, samples)) in worst.iter().enumerate() {
            assert!(samples > 0, "{name}: level {level} compared nothing");
            let bound = if level == 0 { 2.0 } else { 4.0 };
            assert!(
                mean <= bound,
                "{name}: level {level}: mean |Δ| {mean} > {bound}"
            );
        }
    }

    #[test]
    fn plateau_baked_pages_are_the_sources_times_the_light() {
        let Some(path) =
            data("plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml")
        else {
            return;
        };
        let scene = load(&path);
        let atlas = FacadeAtlas::build(&scene, &baked_options()).unwrap();
        assert_eq!(atlas.stats.repeating_polygons, 0);
        assert_baked_faithful("PLATEAU", &atlas, &scene);
    }

    #[test]
    fn shared_images_get_texels_of_their_own_for_their_own_light() {
        let dir = skylit_testkit::temp_dir("facade-city-baked");
        let city = textured_city(&dir, 40, 13);
        let scene = load(&city.path);
        let shared = FacadeAtlas::build(&scene, &FacadeOptions::default()).unwrap();
        let atlas = FacadeAtlas::build(&scene, &baked_options()).unwrap();
        // every polygon its own texels: more regions, nothing kept repeating
        assert!(
            atlas.regions.len() > shared.regions.len(),
            "{} vs {}",
            atlas.regions.len(),
            shared.regions.len()
        );
        assert_eq!(atlas.stats.repeating_polygons, 0);
        assert_eq!(
            atlas.stats.polygons,
            shared.stats.polygons + shared.stats.repeating_polygons
        );
        assert_baked_faithful("generated 40", &atlas, &scene);
        // the shared layout cannot hold two walls' light in one texel: the
        // comparison sees it where walls share an image
        let light = light_of(&scene);
        let worst = |atlas: &FacadeAtlas| {
            let mut worst = 0.0f64;
            for page in 0..atlas.pages.len() as u32 {
                let (mut pixels, _) = atlas.paint_page(&scene, page);
                atlas.bake_light(&scene, page, &mut pixels, &light);
                worst =
                    worst.max(compare_baked_page(atlas, &scene, page, &pixels, 0, &light).max_abs);
            }
            worst
        };
        let (own, shared_max) = (worst(&atlas), worst(&shared));
        eprintln!("max |Δ| at level 0: own texels {own:.1}, shared {shared_max:.1}");
        assert!(own <= 4.0, "{own}");
        assert!(shared_max > 20.0, "shared texels gave max |Δ| {shared_max}");
    }
}
