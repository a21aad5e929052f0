//! End-to-end checks of `skylit render`: image size and content on the
//! example city and the shared datasets, AO darkening in the courtyard and
//! canyon, the flat look without AO, byte-identical output, the
//! floating building that only AO shows, and `--highlight` of a check report.

mod common;

mod images {
    use super::common::*;
    use skylit::progress::Quiet;
    use skylit::render::CameraChoice;

    #[test]
    fn example_city_image_has_the_size_and_is_not_blank() {
        let dir = temp_dir("example");
        for (name, camera, compare) in [
            ("oblique.png", CameraChoice::Oblique, false),
            ("top.png", CameraChoice::Top, false),
            ("compare.png", CameraChoice::Oblique, true),
        ] {
            let out = dir.join(name);
            let mut options = small(
                vec![repo().join("examples/district.gml")],
                out.clone(),
                1.0,
                32,
            );
            options.camera = camera;
            options.compare = compare;
            let summary = skylit::render::render(&options, &Quiet).expect("render");
            assert_eq!(summary.primary_rays, 240 * 150 * 4);
            let (w, h, px) = read_png(&out);
            assert_eq!((w, h), (240, 150), "{name}");
            assert_not_blank(&px, background_u8(), name);
        }
    }

    #[test]
    fn shared_datasets_render_to_images_that_are_not_blank() {
        let dir = temp_dir("shared");
        for (rel, whole) in [
            ("london_lod2_citygml20/London_LOD2.gml", true),
            // 49 buildings spread over 9 km x 10 km: the whole model is a few
            // specks, so this one looks at its first building
            (
                "cityjson_v1.0_zurich_subset_lod2/zurich_subset_lod2.json",
                false,
            ),
        ] {
            let Some(input) = data(rel) else { continue };
            let p = prepare(&[input], 2.0, 16);
            let choice = if whole {
                CameraChoice::Oblique
            } else {
                let first = &p.scene.triangles[0];
                let c = (first.p[0] + first.p[1] + first.p[2]) / 3.0;
                let target = p.scene.frame.to_source(c.as_dvec3());
                let eye = target + glam::DVec3::new(-60.0, -60.0, 60.0);
                CameraChoice::LookAt {
                    eye: eye.to_array(),
                    target: target.to_array(),
                }
            };
            let camera = p.camera(choice, 40.0, 240, 150).unwrap();
            let settings = skylit_render::RenderSettings::default();
            let (image, _) = p.render(&camera, &settings, true).unwrap();
            let out = dir.join("view.png");
            std::fs::write(&out, skylit::render::encode_png(&image).unwrap()).unwrap();
            let (w, h, px) = read_png(&out);
            assert_eq!((w, h), (240, 150), "{rel}");
            assert_not_blank(&px, background_u8(), rel);
        }
    }

    #[test]
    fn same_command_gives_identical_png_bytes() {
        let dir = temp_dir("twice");
        let mut bytes = Vec::new();
        for name in ["a.png", "b.png"] {
            let out = dir.join(name);
            let mut options = small(
                vec![repo().join("examples/district.gml")],
                out.clone(),
                1.5,
                16,
            );
            options.compare = true;
            skylit::render::render(&options, &Quiet).expect("render");
            bytes.push(std::fs::read(&out).unwrap());
        }
        assert!(bytes[0] == bytes[1], "two renders differ");
    }

    #[test]
    fn bad_camera_is_an_error_not_a_panic() {
        let dir = temp_dir("bad");
        let mut options = small(
            vec![repo().join("examples/district.gml")],
            dir.join("x.png"),
            2.0,
            8,
        );
        let p = [391230.0, 5820060.0, 50.0];
        options.camera = CameraChoice::LookAt { eye: p, target: p };
        assert!(skylit::render::render(&options, &Quiet).is_err());
        assert!(!dir.join("x.png").exists());
    }
}

mod light {
    use glam::DVec3;
    use skylit::render::CameraChoice;
    use skylit_render::{Look, RenderSettings};
    use skylit_visibility::offset_ray_origin;

    use super::common::*;

    /// The example city, its courtyard centre and canyon floor (world).
    const COURTYARD: [f64; 3] = [391230.0, 5820060.0, 35.3];
    const CANYON: [f64; 3] = [391100.0, 5820150.0, 35.0];

    #[test]
    fn courtyard_and_canyon_floors_are_darker_than_open_roofs_with_ao() {
        let p = prepare(&[repo().join("examples/district.gml")], 1.0, 64);
        let camera = p.camera(CameraChoice::Top, 40.0, 480, 300).unwrap();
        let render = |look| {
            let settings = RenderSettings {
                look,
                ..RenderSettings::default()
            };
            p.render(&camera, &settings, false).unwrap().0
        };
        let (ao_only, ao, flat) = (render(Look::AoOnly), render(Look::Ao), render(Look::NoAo));
        let at = |w: [f64; 3]| {
            camera
                .project(p.scene.frame.to_local(DVec3::from_array(w)))
                .expect("in view")
        };

        // open roofs: the median over large flat roof triangles
        let mut roofs: Vec<(f32, f32)> = flat_roof_centroids(&p, 20.0)
            .into_iter()
            .filter_map(|(_, c)| camera.project(c))
            .map(|px| (lum_at(&ao_only, px), lum_at(&ao, px) / lum_at(&flat, px)))
            .collect();
        assert!(roofs.len() >= 10, "{} roofs", roofs.len());
        roofs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (roof_a, roof_ratio) = roofs[roofs.len() / 2];
        for (name, w) in [("courtyard", COURTYARD), ("canyon", CANYON)] {
            let px = at(w);
            let a = lum_at(&ao_only, px);
            let ratio = lum_at(&ao, px) / lum_at(&flat, px);
            eprintln!(
                "{name}: A {a:.3} (roofs {roof_a:.3}), AO/flat {ratio:.3} (roofs {roof_ratio:.3})"
            );
            assert!(a < 0.7 * roof_a, "{name}: light map {a} vs roofs {roof_a}");
            assert!(
                ratio < 0.8 * roof_ratio,
                "{name}: AO look darkens by {ratio}, roofs by {roof_ratio}"
            );
        }
    }

    #[test]
    fn no_ao_image_is_uniform_on_sunlit_flat_roofs_of_one_colour() {
        let p = prepare(&[repo().join("examples/district.gml")], 1.0, 32);
        let camera = p.camera(CameraChoice::Top, 40.0, 480, 300).unwrap();
        let settings = RenderSettings {
            look: Look::NoAo,
            ..RenderSettings::default()
        };
        let (flat, _) = p.render(&camera, &settings, false).unwrap();
        let sun = settings.sun.dir();

        // pixels whose four corners all see a sunlit flat roof of one colour
        let reference = p.looks.triangles[flat_roof_centroids(&p, 20.0)[0].0 as usize].base;
        let good = |x: f32, y: f32| {
            let (o, d) = camera.ray(x, y);
            let Some(hit) = p.bvh().intersect(o, d, f32::MAX) else {
                return false;
            };
            let tri = &p.scene.triangles[hit.triangle as usize];
            let [a, b, c] = tri.p;
            let n = (b - a).cross(c - a).normalize_or_zero();
            let hit_p = a + (b - a) * hit.u + (c - a) * hit.v;
            p.scene.surface_of(tri).kind == skylit_read::SurfaceType::Roof
                && n.z.abs() > 0.999
                && p.looks.triangles[hit.triangle as usize].base == reference
                && !p
                    .bvh()
                    .occluded(offset_ray_origin(hit_p, glam::Vec3::Z), sun, f32::MAX)
        };
        let mut values = Vec::new();
        for (_, c) in flat_roof_centroids(&p, 20.0) {
            let Some((x, y)) = camera.project(c) else {
                continue;
            };
            let (x, y) = (x.floor(), y.floor());
            if good(x, y) && good(x + 1.0, y) && good(x, y + 1.0) && good(x + 1.0, y + 1.0) {
                values.push(flat.pixel(x as u32, y as u32));
            }
        }
        assert!(
            values.len() >= 5,
            "only {} sunlit roof pixels",
            values.len()
        );
        for v in &values {
            for k in 0..3 {
                assert!(
                    (v[k] - values[0][k]).abs() < 1e-4,
                    "flat look not uniform: {v:?} vs {:?}",
                    values[0]
                );
            }
        }
    }
}

mod floating {
    use glam::DVec3;
    use skylit::render::CameraChoice;
    use skylit_render::{Look, RenderSettings};

    use super::common::*;

    /// A 60 m × 60 m generic ground plane at z = 0 and a 10 × 10 × 6 m box
    /// centred on the origin, its bottom at `lift_m`.
    fn box_on_ground_gml(lift_m: f64) -> String {
        let ring = |pts: &[(f64, f64, f64)]| {
            let mut s: Vec<String> = pts.iter().map(|(x, y, z)| format!("{x} {y} {z}")).collect();
            s.push(s[0].clone());
            format!(
                "<gml:Polygon><gml:exterior><gml:LinearRing><gml:posList srsDimension=\"3\">{}</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon>",
                s.join(" ")
            )
        };
        let (z0, z1) = (lift_m, lift_m + 6.0);
        let (a, b) = (-5.0, 5.0);
        let surface = |kind: &str, pts: &[(f64, f64, f64)]| {
            format!(
                "<bldg:boundedBy><bldg:{kind}><bldg:lod2MultiSurface><gml:MultiSurface><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface></bldg:lod2MultiSurface></bldg:{kind}></bldg:boundedBy>\n",
                ring(pts)
            )
        };
        let mut s = String::from(
            r#"<?xml version="1.0" encoding="UTF-8"?>
<core:CityModel xmlns:core="http://www.opengis.net/citygml/2.0" xmlns:bldg="http://www.opengis.net/citygml/building/2.0" xmlns:gen="http://www.opengis.net/citygml/generics/2.0" xmlns:gml="http://www.opengis.net/gml">
<core:cityObjectMember><gen:GenericCityObject gml:id="ground"><gen:lod2Geometry><gml:MultiSurface><gml:surfaceMember>"#,
        );
        s.push_str(&ring(&[
            (-30.0, -30.0, 0.0),
            (30.0, -30.0, 0.0),
            (30.0, 30.0, 0.0),
            (-30.0, 30.0, 0.0),
        ]));
        s.push_str("</gml:surfaceMember></gml:MultiSurface></gen:lod2Geometry></gen:GenericCityObject></core:cityObjectMember>\n");
        s.push_str("<core:cityObjectMember><bldg:Building gml:id=\"box\">\n");
        s.push_str(&surface(
            "RoofSurface",
            &[(a, a, z1), (b, a, z1), (b, b, z1), (a, b, z1)],
        ));
        s.push_str(&surface(
            "GroundSurface",
            &[(a, a, z0), (a, b, z0), (b, b, z0), (b, a, z0)],
        ));
        s.push_str(&surface(
            "WallSurface",
            &[(a, a, z0), (b, a, z0), (b, a, z1), (a, a, z1)],
        ));
        s.push_str(&surface(
            "WallSurface",
            &[(b, a, z0), (b, b, z0), (b, b, z1), (b, a, z1)],
        ));
        s.push_str(&surface(
            "WallSurface",
            &[(b, b, z0), (a, b, z0), (a, b, z1), (b, b, z1)],
        ));
        s.push_str(&surface(
            "WallSurface",
            &[(a, b, z0), (a, a, z0), (a, a, z1), (a, b, z1)],
        ));
        s.push_str("</bldg:Building></core:cityObjectMember>\n</core:CityModel>\n");
        s
    }

    #[test]
    fn floating_building_shows_in_the_ao_render_and_hardly_without() {
        let dir = temp_dir("floating");
        // from the north-east (walls away from the sun), looking at the base;
        // model coordinates (the local frame's origin is the first point)
        let view = CameraChoice::LookAt {
            eye: [22.0, 22.0, 17.0],
            target: [3.0, 3.0, 0.5],
        };
        let mut camera = None;
        let mut frame = None;
        let mut renders = Vec::new();
        for lift in [0.0, 1.0] {
            let path = dir.join(format!("box_{lift}.gml"));
            std::fs::write(&path, box_on_ground_gml(lift)).unwrap();
            let p = prepare(&[path], 0.25, 64);
            let camera = *camera.get_or_insert(p.camera(view, 40.0, 240, 150).unwrap());
            frame.get_or_insert(p.scene.frame.clone());
            let render = |look| {
                let settings = RenderSettings {
                    look,
                    ..RenderSettings::default()
                };
                p.render(&camera, &settings, false).unwrap().0
            };
            let (ao, flat) = (render(Look::Ao), render(Look::NoAo));
            renders.push((ao, flat));
        }

        // the strip 0.3..0.7 m above the ground along the north and east
        // walls, away from the far corners (where sun shines in under the
        // floating box from the south and west)
        let mut base = Vec::new();
        for i in 0..7 {
            let s = -2.0 + f64::from(i);
            for z in [0.3, 0.5, 0.7] {
                base.push(DVec3::new(s, 5.0, z));
                base.push(DVec3::new(5.0, s, z));
            }
        }
        let (camera, frame) = (camera.unwrap(), frame.unwrap());
        let pixels: Vec<(f32, f32)> = base
            .iter()
            .filter_map(|&q| camera.project(frame.to_local(q)))
            .collect();
        assert!(pixels.len() == 42, "{} base points in view", pixels.len());
        let difference = |on: &skylit_render::Image, off: &skylit_render::Image| {
            let (mut diff, mut sum) = (0.0, 0.0);
            for &px in &pixels {
                let (a, b) = (lum_at(on, px), lum_at(off, px));
                diff += (a - b).abs();
                sum += a;
            }
            diff / sum
        };
        let ao = difference(&renders[0].0, &renders[1].0);
        let flat = difference(&renders[0].1, &renders[1].1);
        eprintln!("relative difference at the base: AO {ao:.3}, no AO {flat:.3}");
        assert!(ao > 0.3, "AO render hardly differs: {ao}");
        assert!(flat < 0.05, "no-AO render differs: {flat}");
    }
}

mod glb {
    use skylit::progress::Quiet;
    use skylit::render::CameraChoice;
    use skylit_render::{Look, RenderSettings};

    use super::common::*;

    /// Mean absolute difference of two images in 8-bit sRGB units per
    /// channel, and the share of pixels differing by more than 8 units.
    fn difference(a: &skylit_render::Image, b: &skylit_render::Image) -> (f64, f64) {
        let pa = skylit::render::encode_png(a).unwrap();
        let pb = skylit::render::encode_png(b).unwrap();
        let dir = temp_dir("glb-diff");
        let (fa, fb) = (dir.join("a.png"), dir.join("b.png"));
        std::fs::write(&fa, pa).unwrap();
        std::fs::write(&fb, pb).unwrap();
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

    /// Bakes `input` to a GLB (8-bit light maps, as `skylit bake` writes by
    /// default), reads it back and renders both from the same camera.
    fn round_trip(input: std::path::PathBuf, name: &str, texel_m: f32, rays: u32) -> usize {
        let dir = temp_dir(&format!("glb-{name}"));
        let glb = dir.join(format!("{name}.glb"));
        let mut bake = quick_bake(vec![input.clone()], glb.clone(), texel_m, rays);
        bake.png16 = false;
        skylit::bake::bake(&bake, &Quiet).expect("bake");

        let city = prepare(&[input], texel_m, rays);
        let back = prepare(&[glb], texel_m, rays);
        assert_eq!(back.light, "read from GLB");
        assert_eq!(
            city.scene.frame, back.scene.frame,
            "{name}: same local frame"
        );
        // the GLB holds the facade atlas's pages, the city its source images
        // the city objects came back from EXT_structural_metadata
        let ids = |p: &skylit::render::Prepared| -> Vec<String> {
            p.scene.objects.iter().map(|o| o.id.clone()).collect()
        };
        let back_ids = ids(&back);
        assert_eq!(
            back_ids[..back_ids.len() - 1],
            ids(&city)[..],
            "{name}: objects"
        );
        eprintln!(
            "{name}: {} textures, {} light-map pages, {} and {} triangles",
            city.looks.textures.len(),
            city.looks.light_maps.len(),
            city.scene.triangles.len(),
            back.scene.triangles.len()
        );
        assert_eq!(city.looks.light_maps.len(), back.looks.light_maps.len());
        let camera = city.camera(CameraChoice::Oblique, 40.0, 320, 200).unwrap();
        for look in [Look::Ao, Look::AoOnly, Look::NoAo] {
            let settings = RenderSettings {
                look,
                ..RenderSettings::default()
            };
            let a = city.render(&camera, &settings, false).unwrap().0;
            let b = back.render(&camera, &settings, false).unwrap().0;
            let (mean, far) = difference(&a, &b);
            eprintln!(
                "{name} {look:?}: mean |difference| {mean:.3} of 255, {:.2}% pixels off by more than 8",
                far * 100.0
            );
            assert!(mean < 0.5, "{name} {look:?}: mean difference {mean}");
            assert!(far < 0.005, "{name} {look:?}: {far} of pixels differ");
        }
        back.looks.textures.len()
    }

    #[test]
    fn baked_example_city_glb_renders_like_the_city_model() {
        round_trip(example_gml(), "district", 1.0, 32);
    }

    #[test]
    fn baked_textured_glb_renders_like_the_city_model() {
        let Some(input) =
            data("plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml")
        else {
            return;
        };
        // the picture from the atlas equals the one from the source images
        let textures = round_trip(input, "plateau", 1.0, 16);
        assert_eq!(
            textures, 1,
            "the three PLATEAU facade textures on one atlas page"
        );
    }

    #[test]
    fn vertex_mode_glb_renders_its_vertex_light() {
        let dir = temp_dir("glb-vertices");
        let glb = dir.join("district.glb");
        let mut bake = quick_bake(vec![example_gml()], glb.clone(), 2.0, 16);
        bake.mode = skylit::bake::Mode::Vertices;
        skylit::bake::bake(&bake, &Quiet).expect("bake");
        let p = prepare(&[glb], 2.0, 16);
        assert!(p.looks.light_maps.is_empty());
        let vertex = p
            .looks
            .triangles
            .iter()
            .filter(|t| matches!(t.light, skylit_render::Light::Vertex(_)))
            .count();
        assert_eq!(
            vertex,
            p.looks.triangles.len(),
            "every triangle has vertex light"
        );
        let camera = p.camera(CameraChoice::Top, 40.0, 240, 150).unwrap();
        let settings = RenderSettings {
            look: Look::AoOnly,
            ..RenderSettings::default()
        };
        let (image, _) = p.render(&camera, &settings, false).unwrap();
        let out = dir.join("ao.png");
        std::fs::write(&out, skylit::render::encode_png(&image).unwrap()).unwrap();
        let (_, _, px) = read_png(&out);
        assert_not_blank(&px, background_u8(), "vertex-mode GLB");
    }

    #[test]
    fn broken_glb_is_an_error_naming_the_file() {
        let dir = temp_dir("glb-broken");
        let glb = dir.join("district.glb");
        let bake = quick_bake(vec![example_gml()], glb.clone(), 4.0, 4);
        skylit::bake::bake(&bake, &Quiet).expect("bake");
        let bytes = std::fs::read(&glb).unwrap();
        let cut = dir.join("cut.glb");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let options = small(vec![cut.clone()], dir.join("x.png"), 4.0, 4);
        let err = skylit::render::render(&options, &Quiet)
            .unwrap_err()
            .to_string();
        assert!(err.starts_with(&cut.display().to_string()), "{err}");
        assert!(!dir.join("x.png").exists());
        let options = small(vec![glb, example_gml()], dir.join("x.png"), 4.0, 4);
        let err = skylit::render::render(&options, &Quiet)
            .unwrap_err()
            .to_string();
        assert!(err.contains("renders alone"), "{err}");
    }
}

mod textures {
    use skylit_render::{Camera, Look, RenderSettings};

    use super::common::*;

    /// Renders the textured buildings of `rel` without AO, once with their
    /// facade textures and once with them taken away (white base factor),
    /// and compares the pixels whose primary hit is a textured triangle.
    fn textured_pixels_show_the_texture(rel: &str, textures: usize) {
        let Some(input) = data(rel) else { return };
        let mut p = prepare(&[input], 2.0, 8);
        assert_eq!(p.looks.textures.len(), textures, "{rel}: decoded textures");
        let textured: Vec<usize> = (0..p.looks.triangles.len())
            .filter(|&i| p.looks.triangles[i].texture.is_some())
            .collect();
        assert!(!textured.is_empty(), "{rel}: no textured triangle");

        // frame the textured triangles
        let corners = textured.iter().flat_map(|&i| p.scene.triangles[i].p);
        let (lo, hi) = corners.fold(
            (glam::Vec3::splat(f32::MAX), glam::Vec3::splat(f32::MIN)),
            |(lo, hi), q| (lo.min(q), hi.max(q)),
        );
        let camera = Camera::oblique(lo, hi, 40.0, 320, 200).unwrap();
        let settings = RenderSettings {
            look: Look::NoAo,
            ..RenderSettings::default()
        };
        let with = p.render(&camera, &settings, false).unwrap().0;
        // kept for a look: the picture with textures
        let dir = temp_dir(&format!("textures-{textures}"));
        let out = dir.join("with.png");
        std::fs::write(&out, skylit::render::encode_png(&with).unwrap()).unwrap();
        eprintln!("{rel}: wrote {}", out.display());
        for t in &mut p.looks.triangles {
            t.texture = None;
        }
        let without = p.render(&camera, &settings, false).unwrap().0;

        // pixels that see a textured triangle at their centre
        let mut seen = Vec::new();
        for y in 0..camera.height() {
            for x in 0..camera.width() {
                let (o, d) = camera.ray(x as f32 + 0.5, y as f32 + 0.5);
                if let Some(hit) = p.bvh().intersect(o, d, f32::MAX) {
                    if textured.binary_search(&(hit.triangle as usize)).is_ok() {
                        seen.push((x, y));
                    }
                }
            }
        }
        assert!(seen.len() > 200, "{rel}: {} textured pixels", seen.len());
        let lum = |c: [f32; 3]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
        let stats = |image: &skylit_render::Image| {
            let v: Vec<f32> = seen.iter().map(|&(x, y)| lum(image.pixel(x, y))).collect();
            let mean = v.iter().sum::<f32>() / v.len() as f32;
            let var = v.iter().map(|l| (l - mean).powi(2)).sum::<f32>() / v.len() as f32;
            (mean, var.sqrt())
        };
        let diff = seen
            .iter()
            .map(|&(x, y)| (lum(with.pixel(x, y)) - lum(without.pixel(x, y))).abs())
            .sum::<f32>()
            / seen.len() as f32;
        let ((m_with, sd_with), (m_without, sd_without)) = (stats(&with), stats(&without));
        eprintln!(
            "{rel}: {} textured pixels; luminance {m_with:.3} ± {sd_with:.3} with textures, {m_without:.3} ± {sd_without:.3} without; mean |difference| {diff:.3}",
            seen.len()
        );
        assert!(
            diff > 0.03,
            "{rel}: textures hardly change the picture ({diff})"
        );
        assert!(
            sd_with > 1.3 * sd_without,
            "{rel}: textured pixels vary no more than untextured ones ({sd_with} vs {sd_without})"
        );
    }

    #[test]
    fn plateau_facades_are_drawn_with_their_textures() {
        textured_pixels_show_the_texture(
            "plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml",
            3,
        );
    }

    #[test]
    fn rotterdam_draws_its_one_present_texture_and_falls_back_for_the_rest() {
        let rel = "cityjson_v1.1_rotterdam_subset_textured/rotterdam_subset.json";
        textured_pixels_show_the_texture(rel, 1);
        if let Some(input) = data(rel) {
            let p = prepare(&[input], 2.0, 8);
            assert!(
                p.warnings.iter().any(|w| w.contains("textures missing")),
                "{:?}",
                p.warnings
            );
            // issue 14, finding 11: the render's count is the reader's count
            let reader = p
                .warnings
                .iter()
                .find_map(|w| w.split("texture-missing ×").nth(1))
                .and_then(|n| n.split(':').next())
                .expect("the reader's texture-missing line");
            assert!(
                p.warnings
                    .iter()
                    .any(|w| w.starts_with(&format!("{reader} textures missing"))),
                "{:?}",
                p.warnings
            );
        }
    }
}

mod sun {
    use skylit::render::CameraChoice;
    use skylit_render::{Look, RenderSettings, Sun};

    use super::common::*;

    #[test]
    fn a_wall_facing_the_sun_is_brighter_than_with_the_sun_behind_it() {
        // one 10 m box; look at its south wall from the south
        let dir = temp_dir("sun");
        let path = dir.join("box.gml");
        std::fs::write(&path, boxes_gml([0.0; 3], &[[0.0, 0.0, 10.0, 10.0, 8.0]])).unwrap();
        let p = prepare(&[path], 1.0, 16);
        let camera = p
            .camera(
                CameraChoice::LookAt {
                    eye: [5.0, -30.0, 4.0],
                    target: [5.0, 0.0, 4.0],
                },
                40.0,
                160,
                100,
            )
            .unwrap();
        let wall = camera
            .project(p.scene.frame.to_local(glam::DVec3::new(5.0, 0.0, 4.0)))
            .unwrap();
        let lum_with_sun = |azimuth: f32| {
            let settings = RenderSettings {
                look: Look::Ao,
                sun: Sun::new(azimuth, 30.0).unwrap(),
                ..RenderSettings::default()
            };
            lum_at(&p.render(&camera, &settings, false).unwrap().0, wall)
        };
        let (facing, behind, side) = (lum_with_sun(180.0), lum_with_sun(0.0), lum_with_sun(90.0));
        eprintln!("south wall: sun south {facing:.3}, east {side:.3}, north {behind:.3}");
        assert!(facing > 1.5 * behind, "{facing} vs {behind}");
        assert!(
            facing > side && side >= behind,
            "{facing}, {side}, {behind}"
        );
    }
}

mod summary {
    use skylit::render::{render_summary, RenderSummary};

    #[test]
    fn issue_14_11_each_diagnostic_keeps_its_own_level() {
        let s = RenderSummary {
            warnings: vec![
                "info dtd-entities-ignored ×1: a.gml:1: the DOCTYPE declares entities".into(),
                "error truncated ×1: a.gml:9: the file ends inside an object".into(),
                "texture t.png: not a PNG; its surfaces are drawn in their material colour".into(),
            ],
            ..RenderSummary::default()
        };
        let text = render_summary(&s);
        assert!(
            text.contains("\n  info         dtd-entities-ignored ×1"),
            "{text}"
        );
        assert!(text.contains("\n  error        truncated ×1"), "{text}");
        assert!(text.contains("\n  warning      texture t.png"), "{text}");
        assert!(!text.contains("warning      info"), "{text}");
    }
}

mod highlight {
    use super::common::*;
    use glam::Vec3;
    use skylit::check::{check, CheckOptions};
    use skylit::progress::Quiet;
    use skylit::render::CameraChoice;
    use skylit_render::RenderSettings;

    /// The roof centre of a box building of the example town, by id.
    fn roof_centre(p: &skylit::render::Prepared, id: &str) -> Vec3 {
        let roofs: Vec<Vec3> = p
            .scene
            .triangles
            .iter()
            .filter(|t| p.scene.object_of(t).id == id)
            .filter(|t| p.scene.surface_of(t).kind == skylit_read::SurfaceType::Roof)
            .flat_map(|t| t.p)
            .collect();
        roofs.iter().copied().sum::<Vec3>() / roofs.len() as f32
    }

    #[test]
    fn highlight_paints_flagged_buildings_and_leaves_the_rest() {
        let town = repo().join("examples/misplaced.city.json");
        let report = check(&CheckOptions::new(vec![town.clone()]), &Quiet)
            .unwrap()
            .report;
        let plain = prepare(std::slice::from_ref(&town), 1.0, 16);
        let mut painted = prepare(std::slice::from_ref(&town), 1.0, 16);
        let (objects, missing) =
            skylit::check::highlight::apply(&painted.scene, &mut painted.looks, &report);
        // floating 4, sunk 1, no terrain 2, overlap-b, copy-b
        assert_eq!((objects, missing), (9, 0));

        // over the town (the plan view would frame the building 20 km away too)
        let choice = CameraChoice::LookAt {
            eye: [392_120.0, 5_820_990.0, 330.0],
            target: [392_120.0, 5_821_080.0, 45.0],
        };
        let camera = plain.camera(choice, 40.0, 400, 260).unwrap();
        let settings = RenderSettings::default();
        let (a, _) = plain.render(&camera, &settings, false).unwrap();
        let (b, _) = painted.render(&camera, &settings, false).unwrap();
        let at = |image: &skylit_render::Image, id: &str| {
            let (x, y) = camera.project(roof_centre(&plain, id)).unwrap();
            image.pixel(x as u32, y as u32)
        };
        // float-4 is red, float-0.5 yellow, sunk-1 blue; well placed unchanged
        let [r, g, bl] = at(&b, "float-4");
        assert!(r > 4.0 * g && r > 4.0 * bl, "float-4 {:?}", [r, g, bl]);
        let [r, g, bl] = at(&b, "float-0.5");
        assert!(
            r > 0.5 * g.max(0.01) && g > 2.0 * bl,
            "float-0.5 {:?}",
            [r, g, bl]
        );
        let [r, g, bl] = at(&b, "sunk-1");
        assert!(bl > 2.0 * r && bl > g, "sunk-1 {:?}", [r, g, bl]);
        for id in ["slope-west", "valley", "two-parts-main"] {
            assert_eq!(at(&a, id), at(&b, id), "{id} is well placed");
        }
        // the light still shows: the painted roof is as bright as AO makes it
        assert!(at(&b, "float-4")[0] > 0.1);
    }

    #[test]
    fn render_with_a_report_that_is_not_one_fails_before_the_bake() {
        let dir = temp_dir("highlight-bad");
        let bad = dir.join("report.json");
        std::fs::write(&bad, "{\"findings\": 3}").unwrap();
        let mut options = small(
            vec![repo().join("examples/misplaced.city.json")],
            dir.join("view.png"),
            2.0,
            4,
        );
        options.highlight = Some(bad);
        let e = skylit::render::render(&options, &Quiet).unwrap_err();
        assert!(e.to_string().contains("not a skylit check report"), "{e}");
        assert!(!dir.join("view.png").exists());
    }
}
