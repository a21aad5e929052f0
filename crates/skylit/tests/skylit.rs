//! End-to-end checks of the commands: bake (light maps against the engine,
//! seams, placement, validator), probe (reference values, determinism,
//! errors), info and check (`check/mod.rs`), on the repository's example city, tiny models written
//! here, and the shared datasets.

mod check;
mod common;
mod facade;
mod sun;

mod bake {
    use glam::Vec3;
    use skylit_atlas::Atlas;

    use super::common::*;

    /// Cancels once it has seen `after` stages start.
    struct CancelAfter {
        after: usize,
        stages: std::sync::atomic::AtomicUsize,
    }

    impl skylit::progress::Progress for CancelAfter {
        fn stage(&self, _name: &str, _total: u64) {
            self.stages
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        fn set(&self, _done: u64) {}
        fn done(&self) {}
        fn cancelled(&self) -> bool {
            self.stages.load(std::sync::atomic::Ordering::Relaxed) >= self.after
        }
    }

    #[test]
    fn a_cancelled_bake_is_error_cancelled_and_writes_nothing() {
        // after reading, after the BVH, after the atlas, after the bake
        for after in 1..=4 {
            let dir = temp_dir(&format!("cancel-{after}"));
            let out = dir.join("district.glb");
            let progress = CancelAfter {
                after,
                stages: Default::default(),
            };
            let e = skylit::bake::bake(
                &quick_bake(vec![example_gml()], out.clone(), 2.0, 8),
                &progress,
            )
            .unwrap_err();
            assert!(matches!(e, skylit::Error::Cancelled), "{after}: {e}");
            let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
            assert!(left.is_empty(), "{after}: {left:?}");
        }
        // the same bake not cancelled writes its GLB
        let dir = temp_dir("cancel-never");
        let out = dir.join("district.glb");
        let progress = CancelAfter {
            after: usize::MAX,
            stages: Default::default(),
        };
        skylit::bake::bake(
            &quick_bake(vec![example_gml()], out.clone(), 2.0, 8),
            &progress,
        )
        .unwrap();
        assert!(out.is_file());
    }

    #[test]
    fn example_city_bake_is_valid_gltf_and_writes_its_pages() {
        let dir = temp_dir("example");
        let out = dir.join("district.glb");
        let summary = run_bake(&quick_bake(vec![example_gml()], out.clone(), 1.0, 16));
        assert!(out.is_file());
        assert!(summary.pages >= 1 && summary.texels > 10_000, "{summary:?}");
        assert!(
            summary.utilisation >= 0.5,
            "utilisation {}",
            summary.utilisation
        );
        for i in 0..summary.pages {
            assert!(dir.join(format!("district_lightmap_{i}.png")).is_file());
        }
        // nothing half-written is left behind
        let names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(
            names
                .iter()
                .all(|n| n.ends_with(".glb") || n.ends_with(".png")),
            "{names:?}"
        );
        if let Some(errors) = gltf_errors(&out) {
            assert_eq!(errors, 0);
        }
    }

    #[test]
    fn the_same_bake_gives_the_same_bytes() {
        let dir = temp_dir("determinism");
        std::fs::create_dir_all(dir.join("a")).unwrap();
        std::fs::create_dir_all(dir.join("b")).unwrap();
        let a = dir.join("a/d.glb");
        let b = dir.join("b/d.glb");
        run_bake(&quick_bake(vec![example_gml()], a.clone(), 2.0, 8));
        // the second run on a one-thread pool: thread count must not matter
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        pool.install(|| run_bake(&quick_bake(vec![example_gml()], b.clone(), 2.0, 8)));
        assert!(
            std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(),
            "GLBs differ"
        );
        let page = |d: &str| std::fs::read(dir.join(d).join("d_lightmap_0.png")).unwrap();
        assert!(page("a") == page("b"), "PNG pages differ");
    }

    /// Texel values against `skylit probe` at the same surface points.
    #[test]
    fn light_map_values_match_the_probe_at_their_surface_points() {
        let dir = temp_dir("vs-probe");
        let out = dir.join("district.glb");
        let options = quick_bake(vec![example_gml()], out, 1.0, 64);
        run_bake(&options);
        let (size, page) = read_page(&dir.join("district_lightmap_0.png"));

        // the same atlas (deterministic) tells where each texel's points are
        let (scene, _) = skylit_scene::load(&options.inputs, &options.read).unwrap();
        let atlas = Atlas::build(&scene, &options.atlas).unwrap();
        let mut picked = Vec::new();
        let mut k = 0u32;
        for chart in atlas.charts_on_page(0) {
            atlas.for_each_texel(&scene, chart, |t, samples| {
                k = k.wrapping_mul(1_103_515_245).wrapping_add(12345);
                if k.is_multiple_of(97) && picked.len() < 150 {
                    picked.push((t, samples.to_vec()));
                }
            });
        }
        assert!(picked.len() >= 100, "{} texels picked", picked.len());

        // the probe at those points, many rays, in the model's own CRS
        let mut csv = String::from("id,x,y,z,nx,ny,nz\n");
        for (i, (_, samples)) in picked.iter().enumerate() {
            for s in samples {
                let p = scene.frame.to_source(s.p.as_dvec3());
                csv.push_str(&format!(
                    "t{i},{:.4},{:.4},{:.4},{},{},{}\n",
                    p.x, p.y, p.z, s.n.x, s.n.y, s.n.z
                ));
            }
        }
        let points = dir.join("points.csv");
        std::fs::write(&points, csv).unwrap();
        let probe = skylit::probe::probe(
            &skylit::probe::ProbeOptions {
                models: options.inputs.clone(),
                read: options.read.clone(),
                ao: skylit_bake::ao::AoSettings {
                    sampling: skylit_sky::Sampling::PerPoint { rays: 512 },
                    ..options.ao
                },
                visibility: Default::default(),
                sun: Default::default(),
            },
            &points,
            &skylit::progress::Quiet,
        )
        .unwrap();

        // texel = mean of its samples; compare within the noise of both
        let per = options.atlas.samples_per_texel as usize;
        let mut outside = 0;
        for (i, (t, _)) in picked.iter().enumerate() {
            let e = &probe.probe.estimates[i * per..(i + 1) * per];
            let reference = e.iter().map(|e| e.value).sum::<f32>() / per as f32;
            let texel = page[(t.y * size + t.x) as usize];
            // 64 rays per texel: σ ≈ 0.5/√64 ≈ 0.06 at worst; 4σ plus quantisation
            if (texel - reference).abs() > 0.25 {
                outside += 1;
            }
        }
        assert!(
            outside * 100 <= picked.len() * 2,
            "{outside} of {} texels off",
            picked.len()
        );
    }

    #[test]
    fn courtyard_floor_is_darker_than_open_ground_and_roofs() {
        let dir = temp_dir("courtyard");
        let options = quick_bake(vec![example_gml()], dir.join("d.glb"), 1.0, 32);
        run_bake(&options);
        let (scene, _) = skylit_scene::load(&options.inputs, &options.read).unwrap();
        let atlas = Atlas::build(&scene, &options.atlas).unwrap();
        let (size, page) = read_page(&dir.join("d_lightmap_0.png"));
        // value the viewer shows at a local point on a terrain or roof chart
        let lookup = |p_source: glam::DVec3, up_only: bool| -> f32 {
            let p = scene.frame.to_local(p_source);
            let (ti, _) = scene
                .triangles
                .iter()
                .enumerate()
                .filter(|(_, t)| scene.is_baked(t))
                .filter(|(_, t)| !up_only || scene.polygons[t.polygon as usize].normal.z > 0.9)
                .min_by(|a, b| {
                    let da = dist_to_triangle(p, &a.1.p);
                    let db = dist_to_triangle(p, &b.1.p);
                    da.total_cmp(&db)
                })
                .unwrap();
            let chart = &atlas.charts[atlas.chart_of(ti as u32).unwrap() as usize];
            let k = chart.triangles.binary_search(&(ti as u32)).unwrap();
            let [x, y] = chart.page_texel_coords(k, p);
            let (x, y) = (x as u32, y as u32);
            page[(y * size + x) as usize]
        };
        let z = |x: f64, y: f64| 34.2 + 0.004 * x + 0.0025 * y;
        let court = lookup(
            glam::DVec3::new(391_230.0, 5_820_060.0, z(230.0, 60.0)),
            true,
        );
        let open = lookup(
            glam::DVec3::new(391_310.0, 5_820_005.0, z(310.0, 5.0)),
            true,
        );
        let canyon = lookup(
            glam::DVec3::new(391_100.0, 5_820_150.0, z(100.0, 150.0)),
            true,
        );
        assert!(open > 0.9, "open ground {open}");
        // square courtyard 30 m, 18 m high: (4/π) s atan s with a = L/2H
        let a: f32 = 30.0 / 36.0;
        let s = a / (1.0 + a * a).sqrt();
        let expected = 4.0 / std::f32::consts::PI * s * s.atan();
        assert!(
            (court - expected).abs() < 0.08,
            "courtyard {court}, formula {expected}"
        );
        assert!(
            court < open - 0.3 && canyon < open - 0.3,
            "court {court} canyon {canyon} open {open}"
        );
    }

    fn dist_to_triangle(p: Vec3, t: &[Vec3; 3]) -> f32 {
        // distance to the centroid is enough to find the triangle under a point
        // on large flat charts; refine with the plane distance
        let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
        let inside = {
            let s = |a: Vec3, b: Vec3| (b - a).cross(p - a).dot(n) >= -1e-3;
            s(t[0], t[1]) && s(t[1], t[2]) && s(t[2], t[0])
        };
        let plane = (p - t[0]).dot(n).abs();
        if inside {
            plane
        } else {
            plane + 1000.0 + (p - (t[0] + t[1] + t[2]) / 3.0).length()
        }
    }

    #[test]
    fn walls_of_an_open_building_see_half_the_sky_and_its_roof_has_no_seams() {
        let dir = temp_dir("open-box");
        let model = dir.join("box.gml");
        std::fs::write(
            &model,
            boxes_gml(
                [390_000.0, 5_819_000.0, 30.0],
                &[[0.0, 0.0, 20.0, 10.0, 12.0]],
            ),
        )
        .unwrap();
        let options = quick_bake(vec![model], dir.join("box.glb"), 0.25, 128);
        run_bake(&options);
        let (scene, _) = skylit_scene::load(&options.inputs, &options.read).unwrap();
        let atlas = Atlas::build(&scene, &options.atlas).unwrap();
        let (size, page) = read_page(&dir.join("box_lightmap_0.png"));
        let height = page.len() as u32 / size;
        let page = skylit_render::LightMap::new(size, height, page).unwrap();
        let maps_value = |p: Vec3, normal_z_min: f32, normal_z_max: f32| {
            let (ti, _) = scene
                .triangles
                .iter()
                .enumerate()
                .filter(|(_, t)| {
                    let nz = scene.polygons[t.polygon as usize].normal.z;
                    scene.is_baked(t) && nz >= normal_z_min && nz <= normal_z_max
                })
                .min_by(|a, b| dist_to_triangle(p, &a.1.p).total_cmp(&dist_to_triangle(p, &b.1.p)))
                .unwrap();
            let chart = &atlas.charts[atlas.chart_of(ti as u32).unwrap() as usize];
            let k = chart.triangles.binary_search(&(ti as u32)).unwrap();
            let [x, y] = chart.page_texel_coords(k, p);
            // bilinear, as a viewer samples
            page.sample([x / size as f32, y / height as f32])
        };
        let origin = scene
            .frame
            .to_local(glam::DVec3::new(390_000.0, 5_819_000.0, 30.0));
        // walls at mid-height, away from the corners: 0.5 within noise
        for p in [
            Vec3::new(10.0, 0.0, 6.0),
            Vec3::new(20.0, 5.0, 6.0),
            Vec3::new(10.0, 10.0, 6.0),
        ] {
            let v = maps_value(origin + p, -0.1, 0.1);
            assert!((v - 0.5).abs() < 0.05, "wall at {p}: {v}");
        }
        // across the roof, over the edge shared by its two polygons: open, no dark seam
        for i in 0..=80 {
            let x = 0.3 + 19.4 * i as f32 / 80.0;
            for y in [0.3f32, 5.0, 9.7] {
                let v = maps_value(origin + Vec3::new(x, y, 12.0), 0.9, 1.1);
                assert!(v > 0.97, "roof at ({x}, {y}): {v}");
            }
        }
    }

    #[test]
    fn utm_and_shifted_placement_give_the_same_light_maps() {
        let dir = temp_dir("placement");
        let boxes = [
            [0.0, 0.0, 20.0, 10.0, 12.0],
            [0.0, 16.0, 20.0, 10.0, 18.0],
            [26.0, 0.0, 8.0, 26.0, 9.0],
        ];
        let utm = dir.join("utm.gml");
        let near = dir.join("near.gml");
        std::fs::write(&utm, boxes_gml([390_000.0, 5_819_000.0, 34.0], &boxes)).unwrap();
        std::fs::write(&near, boxes_gml([0.0, 0.0, 0.0], &boxes)).unwrap();
        run_bake(&quick_bake(vec![utm], dir.join("utm.glb"), 0.5, 64));
        run_bake(&quick_bake(vec![near], dir.join("near.glb"), 0.5, 64));
        let (sa, a) = read_page(&dir.join("utm_lightmap_0.png"));
        let (sb, b) = read_page(&dir.join("near_lightmap_0.png"));
        assert_eq!(sa, sb);
        let mean = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum::<f32>() / a.len() as f32;
        assert!(mean < 0.02, "mean difference {mean}");
    }

    #[test]
    fn vertex_mode_writes_vertex_colours_and_subdivides_where_light_varies() {
        let dir = temp_dir("vertices");
        let out = dir.join("v.glb");
        let mut options = quick_bake(vec![example_gml()], out.clone(), 1.0, 32);
        options.mode = skylit::bake::Mode::Vertices;
        let coarse = run_bake(&options);
        options.max_edge_m = Some(4.0);
        let fine = run_bake(&options);
        assert!(
            fine.samples > coarse.samples * 2,
            "{} vs {}",
            fine.samples,
            coarse.samples
        );
        let glb = std::fs::read(&out).unwrap();
        let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
        let json: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
        let prim = &json["meshes"][0]["primitives"][0];
        assert!(prim["attributes"]["COLOR_0"].is_number(), "{prim}");
        if let Some(errors) = gltf_errors(&out) {
            assert_eq!(errors, 0);
        }
    }

    #[test]
    fn baked_look_puts_the_light_into_a_valid_base_colour_atlas() {
        let dir = temp_dir("baked-look");
        let out = dir.join("b.glb");
        let mut options = quick_bake(vec![example_gml()], out.clone(), 2.0, 16);
        options.look = skylit::bake::LookChoice::Baked;
        options.occlusion = skylit::bake::Occlusion::Relative;
        run_bake(&options);
        assert!(dir.join("b_basecolor_0.png").is_file());
        let glb = std::fs::read(&out).unwrap();
        let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
        let json: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
        let baked: Vec<&serde_json::Value> = json["materials"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|m| m["name"].as_str().unwrap_or("").starts_with("baked"))
            .collect();
        assert!(!baked.is_empty());
        for m in baked {
            assert!(
                m["pbrMetallicRoughness"]["baseColorTexture"].is_object(),
                "{m}"
            );
            assert!(m.get("occlusionTexture").is_none(), "{m}");
        }
        if let Some(errors) = gltf_errors(&out) {
            assert_eq!(errors, 0);
        }
    }

    /// Every shared dataset bakes into a GLB the validator accepts.
    #[test]
    fn every_shared_dataset_bakes_to_a_valid_glb() {
        let sets: &[&[&str]] = &[
            &["london_lod2_citygml20/London_LOD2.gml"],
            &["nrw_lod2_tile_citygml10/LoD2_32_334_5730_1_NW.gml"],
            &[
                "plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml",
                "plateau_yokosuka_textured_dem_citygml20/udx/dem/523965_dem_6697_05_op.gml",
            ],
            &["ogc_citygml30_buildings/Opera-Lyon_CityGML3.0_LOD2_with_xAL3_FullyStructured.gml"],
            &["cityjson_v1.0_zurich_subset_lod2/zurich_subset_lod2.json"],
            &["cityjson_v1.1_rotterdam_subset_textured/rotterdam_subset.json"],
            &["cityjson_v2.0_delft_3dfier/delft.json"],
            &["cityjsonseq_v2.0_3dbag/3dbag_b2.city.jsonl"],
            &["sig3d_building_examples_citygml20_30/CityGMLv2/Building_LOD2-EPSG25832.gml"],
            &["sig3d_building_examples_citygml20_30/CityGMLv3/Building_LOD3-EPSG25832.gml"],
        ];
        let dir = temp_dir("shared");
        for (i, set) in sets.iter().enumerate() {
            let Some(inputs) = set.iter().map(|r| data(r)).collect::<Option<Vec<_>>>() else {
                continue;
            };
            let out = dir.join(format!("set{i}.glb"));
            let mut options = quick_bake(inputs, out.clone(), 2.0, 4);
            options.atlas.texel_size_m = None;
            options.atlas.texel_budget = 1 << 20;
            options.atlas.samples_per_texel = 1;
            let summary = skylit::bake::bake(&options, &skylit::progress::Quiet)
                .unwrap_or_else(|e| panic!("{set:?}: {e}"));
            assert!(summary.texels > 0, "{set:?}");
            if let Some(errors) = gltf_errors(&out) {
                assert_eq!(errors, 0, "{set:?}");
            }
        }
    }
}

mod probe {
    use skylit::points::parse_points;

    use super::common::*;

    fn probe_csv(
        models: Vec<std::path::PathBuf>,
        csv: &str,
        rays: u32,
    ) -> skylit::probe::ProbeResult {
        let dir = temp_dir(&format!("probe-{}", csv.len()));
        let points = dir.join("p.csv");
        std::fs::write(&points, csv).unwrap();
        let result = skylit::probe::probe(
            &skylit::probe::ProbeOptions {
                models,
                read: skylit::ReadOptions::default(),
                ao: skylit_bake::ao::AoSettings {
                    sampling: skylit_sky::Sampling::PerPoint { rays },
                    ..Default::default()
                },
                visibility: Default::default(),
                sun: Default::default(),
            },
            &points,
            &skylit::progress::Quiet,
        )
        .unwrap();
        // the stages' seconds are parts of the whole
        let s = result.probe.stages;
        let parts = [s.points, s.model, s.setup, s.trace, s.csv];
        assert!(parts.iter().all(|t| *t >= 0.0), "{s:?}");
        assert!(parts.iter().sum::<f64>() <= result.seconds + 1e-6, "{s:?}");
        result
    }

    #[test]
    fn probe_gives_sky_view_factors_at_sensor_points_of_the_example_city() {
        let z = |x: f64, y: f64| 34.2 + 0.004 * x + 0.0025 * y;
        let csv = format!(
            "id,x,y,z\nopen,391310,5820005,{:.3}\ncourt,391230,5820060,{:.3}\nunder,391230,5820045,{:.3}\n",
            z(310.0, 5.0) + 0.01,
            z(230.0, 60.0) + 0.01,
            z(230.0, 38.0) - 1.0,
        );
        let r = probe_csv(vec![example_gml()], &csv, 1024);
        let v: Vec<f32> = r.probe.estimates.iter().map(|e| e.value).collect();
        assert!((v[0] - 1.0).abs() < 0.02, "open ground {}", v[0]);
        assert!(v[1] > 0.2 && v[1] < 0.6, "courtyard {}", v[1]);
        assert!(v[2] < 0.05, "under the ground {}", v[2]);
        assert!(r
            .probe
            .estimates
            .iter()
            .all(|e| e.std_error.is_finite() && e.std_error < 0.05));
        let lines: Vec<&str> = r.csv.lines().collect();
        assert_eq!(lines[0], "id,x,y,z,ao,std_error");
        assert!(lines[1].starts_with("open,391310,5820005,"), "{}", lines[1]);
        assert_eq!(lines.len(), 4);
    }

    #[test]
    fn probe_points_is_the_csv_probe_without_the_text() {
        let csv = "id,x,y,z,nx,ny,nz\n\"court, inner\",391230,5820060,35.3,0,0,1\nwall,391100,5820144.5,40,0,1,0\n";
        let from_csv = probe_csv(vec![example_gml()], csv, 64);
        let options = skylit::probe::ProbeOptions {
            models: vec![example_gml()],
            ao: skylit_bake::ao::AoSettings {
                sampling: skylit_sky::Sampling::PerPoint { rays: 64 },
                ..Default::default()
            },
            ..Default::default()
        };
        let points = [
            (glam::DVec3::new(391230.0, 5820060.0, 35.3), glam::DVec3::Z),
            (glam::DVec3::new(391100.0, 5820144.5, 40.0), glam::DVec3::Y),
        ];
        let typed =
            skylit::probe::probe_points(&options, &points, &skylit::progress::Quiet).unwrap();
        assert_eq!(typed.estimates, from_csv.probe.estimates);
        assert_eq!(typed.rays, from_csv.probe.rays);
        assert!(from_csv
            .csv
            .lines()
            .nth(1)
            .unwrap()
            .starts_with("\"court, inner\",391230,"));
        // a point that cannot be placed: its index here, its line in the file
        let far = [points[0], (glam::DVec3::splat(1e300), glam::DVec3::Z)];
        let e = skylit::probe::probe_points(&options, &far, &skylit::progress::Quiet).unwrap_err();
        assert!(
            matches!(&e, skylit::Error::Point(p) if p.index == 1 && p.message.contains("too far")),
            "{e}"
        );
        let dir = temp_dir("probe-far-point");
        let file = dir.join("p.csv");
        std::fs::write(&file, "x,y,z\n391230,5820060,35.3\n\n1e300,1e300,1e300\n").unwrap();
        let e = skylit::probe::probe(&options, &file, &skylit::progress::Quiet).unwrap_err();
        assert!(
            e.to_string()
                .starts_with(&format!("{}:4: point (1e300", file.display())),
            "{e}"
        );
    }

    #[test]
    fn probe_output_is_the_same_with_one_and_two_threads() {
        let csv = "x,y,z,nx,ny,nz\n391100,5820150,35.0,0,0,1\n391100,5820144.5,40,0,1,0\n391230,5820060,35.3,0,0,1\n";
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| probe_csv(vec![example_gml()], csv, 256));
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| probe_csv(vec![example_gml()], csv, 256));
        assert_eq!(one.csv, two.csv);
    }

    #[test]
    fn probe_reads_geographic_models_in_their_axis_order() {
        let Some(bldg) =
            data("plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml")
        else {
            return;
        };
        let Some(dem) =
            data("plateau_yokosuka_textured_dem_citygml20/udx/dem/523965_dem_6697_05_op.gml")
        else {
            return;
        };
        // lat, lon, h: high above the model sees the whole sky
        let r = probe_csv(vec![bldg, dem], "x,y,z\n35.2600,139.7390,300\n", 256);
        assert!(
            (r.probe.estimates[0].value - 1.0).abs() < 0.01,
            "{:?}",
            r.probe.estimates[0]
        );
    }

    #[test]
    fn a_malformed_points_line_is_an_error_naming_the_line() {
        let e = parse_points("p.csv", "x,y,z\n1,2,3\n4,5\n").unwrap_err();
        assert_eq!(e.line, 3);
    }
}

mod info {
    use super::common::*;

    #[test]
    fn info_counts_the_example_city() {
        let r = skylit::info::info_file(&example_gml(), &skylit::ReadOptions::default()).unwrap();
        assert_eq!(r.format, "CityGML");
        assert_eq!(r.version, "2.0");
        assert!(r.objects["Building"] >= 30, "{:?}", r.objects);
        assert_eq!(r.objects["TINRelief"], 1);
        assert!(r.triangles > r.polygons);
        assert!(
            r.diagnostics
                .iter()
                .all(|d| d.level != skylit_read::Level::Error),
            "{:?}",
            r.diagnostics
        );
        let json = serde_json::to_value(&r).unwrap();
        assert!(json["objects"]["Building"].is_number());
    }

    #[test]
    fn info_counts_london_as_computed_independently() {
        let Some(london) = data("london_lod2_citygml20/London_LOD2.gml") else {
            return;
        };
        let r = skylit::info::info_file(&london, &skylit::ReadOptions::default()).unwrap();
        assert_eq!(r.objects["Building"], 425);
        assert_eq!(r.polygons, 7389);
        let total = skylit::info::total(&[r.clone(), r]);
        assert_eq!(total.objects["Building"], 850);
    }

    #[test]
    fn issue_14_11_plateau_textures_given_after_the_objects_are_counted() {
        let Some(bldg) =
            data("plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml")
        else {
            return;
        };
        let Some(dem) =
            data("plateau_yokosuka_textured_dem_citygml20/udx/dem/523965_dem_6697_05_op.gml")
        else {
            return;
        };
        let options = skylit::ReadOptions::default();
        let b = skylit::info::info_file(&bldg, &options).unwrap();
        assert!(b.textures.found > 0, "{:?}", b.textures);
        assert!(
            b.textured_polygons > 100,
            "{} textured polygons",
            b.textured_polygons
        );
        let d = skylit::info::info_file(&dem, &options).unwrap();
        // the total names the LoDs used, as each file does
        let total = skylit::info::total(&[b.clone(), d.clone()]);
        assert!(!total.lods_used.is_empty());
        for l in b.lods_used.iter().chain(&d.lods_used) {
            assert!(total.lods_used.contains(l), "{:?}", total.lods_used);
        }
        let text = skylit::info::render_text(&total);
        assert!(!text.contains("(used: )"), "{text}");
        assert_eq!(
            total.textured_polygons,
            b.textured_polygons + d.textured_polygons
        );
    }

    #[test]
    fn info_fails_on_a_file_that_is_no_city_model() {
        let dir = temp_dir("not-a-model");
        let f = dir.join("x.gml");
        std::fs::write(&f, "this is not xml").unwrap();
        assert!(skylit::info::info_file(&f, &skylit::ReadOptions::default()).is_err());
    }
}

/// `--visibility`: the backend named in the summary, the per-direction
/// backends agreeing with the BVH on a whole bake, gpu refused without
/// its feature.
mod visibility {
    use skylit::visibility::VisibilityChoice;
    use skylit_sky::Sampling;

    use super::common::*;

    #[test]
    fn parallel_bake_matches_the_bvh_with_the_same_global_set_and_names_itself() {
        let dir = temp_dir("visibility");
        let bake = |choice: VisibilityChoice, name: &str| {
            let mut options = quick_bake(vec![example_gml()], dir.join(name), 2.0, 32);
            options.ao.sampling = Sampling::Global {
                directions: 32,
                sets: 3,
            };
            options.visibility = choice;
            let summary = run_bake(&options);
            let text = skylit::bake::render_summary(&summary);
            (summary, text)
        };
        let (bvh, _) = bake(VisibilityChoice::Bvh, "bvh.glb");
        let (parallel, text) = bake(VisibilityChoice::Parallel, "parallel.glb");
        let (depth, _) = bake(VisibilityChoice::DepthMaps, "depth.glb");
        assert_eq!(bvh.visibility, "bvh");
        assert_eq!(parallel.visibility, "parallel");
        assert_eq!(depth.visibility, "depth-maps");
        assert!(text.contains("visibility   parallel"), "{text}");
        assert_eq!(parallel.rays, bvh.rays);
        assert_eq!(parallel.texels, bvh.texels);
        // auto on per-point sampling is the BVH, on global sets of a
        // texel bake the depth images, and the summary says why
        let mut options = quick_bake(vec![example_gml()], dir.join("auto.glb"), 2.0, 16);
        options.visibility = VisibilityChoice::Auto;
        let per_point = run_bake(&options);
        assert_eq!(per_point.visibility, "bvh");
        assert!(per_point.visibility_reason.contains("per-point"));
        options.ao.sampling = Sampling::TEXEL_DEFAULT;
        let global = run_bake(&options);
        assert_eq!(global.visibility, "depth-maps");
        let text = skylit::bake::render_summary(&global);
        assert!(text.contains("below the bake's own noise"), "{text}");
        assert!(text.contains("3 interleaved global sets"), "{text}");
        // and per-point directions are refused by a per-direction backend
        options.ao.sampling = Sampling::PerPoint { rays: 16 };
        options.visibility = VisibilityChoice::Parallel;
        let err = skylit::bake::bake(&options, &skylit::progress::Quiet).unwrap_err();
        assert!(err.to_string().contains("--per-point"), "{err}");
    }

    #[cfg(not(feature = "gpu"))]
    #[test]
    fn gpu_without_the_feature_is_a_clear_error() {
        let dir = temp_dir("visibility-gpu");
        let mut options = quick_bake(vec![example_gml()], dir.join("gpu.glb"), 2.0, 16);
        options.ao.sampling = Sampling::TEXEL_DEFAULT;
        options.visibility = VisibilityChoice::Gpu;
        let err = skylit::bake::bake(&options, &skylit::progress::Quiet).unwrap_err();
        assert!(
            err.to_string().contains("built without the gpu feature"),
            "{err}"
        );
    }

    /// With the feature (CI: lavapipe) the GPU bakes what the CPU depth
    /// maps bake and names itself; with no adapter at all it is a clear
    /// error, which passes only where SKYLIT_REQUIRE_GPU is unset.
    #[cfg(feature = "gpu")]
    #[test]
    fn gpu_bakes_like_the_depth_maps_and_names_itself() {
        let dir = temp_dir("visibility-gpu");
        let bake = |choice: VisibilityChoice, name: &str| {
            let mut options = quick_bake(vec![example_gml()], dir.join(name), 2.0, 32);
            options.ao.sampling = Sampling::Global {
                directions: 32,
                sets: 3,
            };
            options.visibility = choice;
            skylit::bake::bake(&options, &skylit::progress::Quiet)
        };
        let gpu = match bake(VisibilityChoice::Gpu, "gpu.glb") {
            Ok(summary) => summary,
            Err(e) => {
                skylit_testkit::skip(skylit_testkit::REQUIRE_GPU, e);
                return;
            }
        };
        let depth = bake(VisibilityChoice::DepthMaps, "depth.glb").unwrap();
        assert_eq!(gpu.visibility, "gpu");
        assert_eq!(gpu.texels, depth.texels);
        assert_eq!(gpu.rays, depth.rays);
    }
}

/// The fuzz targets' regression inputs (`fuzz/regressions/<target>/`),
/// replayed on stable Rust through the same entry points: each must give an
/// error or a well-formed result, never a panic.
mod fuzz_replay {
    use std::path::{Path, PathBuf};

    fn inputs(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fuzz/regressions")
            .join(target);
        let mut out: Vec<_> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .map(|p| {
                let bytes = std::fs::read(&p).unwrap();
                (p, bytes)
            })
            .collect();
        out.sort();
        assert!(!out.is_empty(), "no inputs in {}", dir.display());
        out
    }

    fn read(name: &str, bytes: &[u8]) {
        let mut model = skylit_read::CollectedModel::default();
        let textures = Path::new("/nonexistent/skylit-fuzz");
        let options = skylit_read::ReadOptions::default();
        if let Ok(report) = skylit_read::read_bytes(name, bytes, textures, &options, &mut model) {
            skylit_testkit::fuzz::assert_read_contract(&model, &report);
        }
    }

    #[test]
    fn citygml_regressions_read_without_panic() {
        for (_, bytes) in inputs("citygml") {
            read("fuzz.gml", &bytes);
        }
    }

    #[test]
    fn cityjson_regressions_read_without_panic() {
        for (_, bytes) in inputs("cityjson") {
            if let Some((&first, text)) = bytes.split_first() {
                read(
                    if first & 1 == 0 {
                        "fuzz.json"
                    } else {
                        "fuzz.jsonl"
                    },
                    text,
                );
            }
        }
    }

    #[test]
    fn glb_regressions_read_without_panic() {
        for (_, bytes) in inputs("glb") {
            let _ = skylit_render::read_glb_bytes(&bytes, "fuzz.glb");
        }
    }

    #[test]
    fn probe_csv_regressions_parse_without_panic() {
        for (path, bytes) in inputs("probe_csv") {
            if let Ok(text) = std::str::from_utf8(&bytes) {
                if let Ok(file) = skylit::points::parse_points(&path.display().to_string(), text) {
                    assert!(file
                        .points
                        .iter()
                        .all(|p| p.p_source.iter().all(|c| c.is_finite())));
                }
            }
        }
    }
}

/// Flags that do not apply to the bake's mode are named, not silently
/// dropped (issue 14, finding 11).
mod ignored_options {
    use skylit::bake::{ignored_options, LookChoice, Mode};

    use super::common::*;

    #[test]
    fn issue_14_11_flags_of_the_other_mode_are_noted() {
        let dir = temp_dir("ignored-options");
        let mut texels = quick_bake(vec![example_gml()], dir.join("t.glb"), 2.0, 8);
        texels.max_edge_m = Some(1.0);
        assert_eq!(
            ignored_options(&texels),
            ["--max-edge applies to --mode vertices only; ignored"]
        );
        let mut vertices = texels.clone();
        vertices.mode = Mode::Vertices;
        vertices.look = LookChoice::Baked;
        vertices.png16 = true;
        let notes = ignored_options(&vertices);
        for flag in ["--texel-size", "--look baked", "--png16"] {
            assert!(
                notes
                    .iter()
                    .any(|n| n.starts_with(flag) && n.ends_with("ignored")),
                "{flag}: {notes:?}"
            );
        }
        assert!(!notes.iter().any(|n| n.contains("--max-edge")));
        // and the bake's summary carries them
        vertices.output = Some(dir.join("v.glb"));
        let summary = run_bake(&vertices);
        let text = skylit::bake::render_summary(&summary);
        assert!(
            text.contains("--look baked applies to light maps"),
            "{text}"
        );
        let mut plain = quick_bake(vec![example_gml()], dir.join("p.glb"), 2.0, 8);
        plain.png16 = false;
        assert!(ignored_options(&plain).is_empty());
    }
}

/// Input that reads but is probably not what was meant gets a warning
/// (issue 14, finding 12).
mod plausible {
    use std::path::{Path, PathBuf};

    use super::common::*;

    /// Three boxes at `offset`, declared in `srs` (none when empty).
    fn model(dir: &Path, name: &str, srs: &str, offset: [f64; 3]) -> PathBuf {
        let boxes = [[0.0, 0.0, 20.0, 10.0, 12.0], [0.0, 16.0, 20.0, 10.0, 18.0]];
        let mut text = boxes_gml(offset, &boxes);
        if !srs.is_empty() {
            let at = text.find("\">\n").expect("the CityModel tag") + 3;
            text.insert_str(
                at,
                &format!(
                    "<gml:boundedBy><gml:Envelope srsName=\"{srs}\" srsDimension=\"3\">\
                     <gml:lowerCorner>{} {} {}</gml:lowerCorner>\
                     <gml:upperCorner>{} {} {}</gml:upperCorner></gml:Envelope></gml:boundedBy>\n",
                    offset[0],
                    offset[1],
                    offset[2],
                    offset[0] + 20.0,
                    offset[1] + 26.0,
                    offset[2] + 18.0
                ),
            );
        }
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }

    fn warnings(inputs: &[PathBuf]) -> Vec<String> {
        skylit::pipeline::load(
            inputs,
            &skylit::ReadOptions::default(),
            &skylit::progress::Quiet,
        )
        .unwrap()
        .warnings
    }

    fn has(warnings: &[String], kind: &str, holds: &str) -> bool {
        warnings
            .iter()
            .any(|w| w.starts_with(&format!("warning {kind}")) && w.contains(holds))
    }

    const UTM: [f64; 3] = [390_000.0, 5_819_000.0, 34.0];

    #[test]
    fn issue_14_12_plain_utm_models_get_no_warning() {
        let dir = temp_dir("plausible-clean");
        let utm = model(&dir, "utm.gml", "EPSG:25833", UTM);
        let near = model(
            &dir,
            "utm_near.gml",
            "EPSG:25833",
            [390_100.0, 5_819_000.0, 34.0],
        );
        let local = model(&dir, "local.gml", "", [0.0; 3]);
        // a file without a reference system: the reader's one note only
        let w = warnings(&[local]);
        assert!(
            w.len() == 1 && w[0].starts_with("warning crs-unknown ×1"),
            "{w:?}"
        );
        for inputs in [vec![utm.clone()], vec![utm, near]] {
            // (the two UTM files use the same object ids)
            let w: Vec<String> = warnings(&inputs)
                .into_iter()
                .filter(|w| !w.contains("duplicate-object-id"))
                .collect();
            assert!(w.is_empty(), "{inputs:?}: {w:?}");
        }
    }

    #[test]
    fn issue_14_12_utm_coordinates_declared_as_latitude_and_longitude_are_doubted() {
        let dir = temp_dir("plausible-4326");
        let p = model(&dir, "m.gml", "EPSG:4326", UTM);
        let w = warnings(&[p]);
        assert!(has(&w, "crs-domain", "cannot be in EPSG:4326"), "{w:?}");
    }

    #[test]
    fn issue_14_12_an_epsg_code_skylit_does_not_know_is_named() {
        let dir = temp_dir("plausible-unknown");
        let p = model(&dir, "m.gml", "EPSG:99999", UTM);
        let w = warnings(&[p]);
        assert!(has(&w, "crs-unknown", "EPSG:99999"), "{w:?}");
        // a name the reader cannot read: its own warning, once
        let q = model(&dir, "n.gml", "my-own-grid", UTM);
        let w = warnings(&[q]);
        assert_eq!(
            w.iter().filter(|l| l.contains("crs-unknown")).count(),
            1,
            "{w:?}"
        );
    }

    #[test]
    fn issue_14_12_inputs_6_km_apart_are_named() {
        let dir = temp_dir("plausible-apart");
        let a = model(&dir, "a.gml", "EPSG:25833", UTM);
        let b = model(&dir, "b.gml", "EPSG:25833", [396_000.0, 5_819_000.0, 34.0]);
        let w = warnings(&[a, b.clone()]);
        assert!(
            has(&w, "inputs-apart", &format!("{} lies 6.0 km", b.display())),
            "{w:?}"
        );
    }

    #[test]
    fn issue_14_12_probe_points_far_outside_the_model_are_counted() {
        let dir = temp_dir("plausible-probe");
        let m = model(&dir, "m.gml", "EPSG:25833", UTM);
        let points = dir.join("points.csv");
        std::fs::write(
            &points,
            "x,y,z\n390010,5819005,34.5\n390010,5829005,34.5\n391010,5819005,34.5\n",
        )
        .unwrap();
        let result = skylit::probe::probe(
            &skylit::probe::ProbeOptions {
                models: vec![m],
                read: skylit::ReadOptions::default(),
                ao: skylit_bake::ao::AoSettings {
                    sampling: skylit_sky::Sampling::PerPoint { rays: 16 },
                    ..Default::default()
                },
                visibility: Default::default(),
                sun: Default::default(),
            },
            &points,
            &skylit::progress::Quiet,
        )
        .unwrap();
        let line = format!("first: {}:3, 10.0 km away", points.display());
        assert!(
            has(&result.probe.warnings, "probe-far-outside", "1 of 3 points")
                && has(&result.probe.warnings, "probe-far-outside", &line),
            "{:?}",
            result.probe.warnings
        );
    }
}

/// The texel size a default bake reports is the one it used (issue 14,
/// finding 11: "texel 0.103 m" beside "0.097 m would fit the budget;
/// clamped to 0.100 m").
mod texel_size_words {
    use skylit_atlas::{Atlas, AtlasOptions, AtlasWarning};

    use super::common::*;

    #[test]
    fn issue_14_11_the_example_city_at_the_default_texel_size_names_one_size() {
        let loaded = skylit::pipeline::load(
            &[example_gml()],
            &skylit::ReadOptions::default(),
            &skylit::progress::Quiet,
        )
        .unwrap();
        let atlas = Atlas::build(&loaded.scene, &AtlasOptions::default()).unwrap();
        for w in &atlas.warnings {
            if let AtlasWarning::TexelSizeClamped { used_m, .. } = w {
                assert_eq!(*used_m, atlas.texel_size_m, "{w}");
            }
        }
    }
}

/// The bake's summary says how many rays a texel traced, not only how many
/// were asked for (issue 14, finding 11: "32 per texel" where about 27 were
/// traced).
mod rays_words {
    use skylit::bake::{render_summary, BakeSummary};

    #[test]
    fn issue_14_11_the_summary_gives_the_rays_traced_per_texel() {
        let texels = BakeSummary {
            texels: 1000,
            samples: 3700,
            rays: 27_400,
            rays_per_texel: 32,
            sky: "uniform".into(),
            sampling: "3 interleaved global sets".into(),
            ..BakeSummary::default()
        };
        let text = render_summary(&texels);
        assert!(
            text.contains(
                "27400 rays (32 per texel asked, 27.4 traced on average, uniform sky, 3 interleaved global sets)"
            ),
            "{text}"
        );
        let vertices = BakeSummary {
            samples: 500,
            rays: 16_000,
            rays_per_texel: 32,
            sky: "uniform".into(),
            sampling: "per-point directions".into(),
            ..BakeSummary::default()
        };
        let text = render_summary(&vertices);
        assert!(
            text.contains("(32 per vertex, uniform sky, per-point directions)"),
            "{text}"
        );
    }
}
