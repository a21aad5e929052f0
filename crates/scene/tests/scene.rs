//! Integration tests of the scene stage: the builder fed by hand-made
//! objects, the synthetic scenes, and (when the reader works) real data.

mod common {
    use glam::DVec3;
    use skylit_read::{
        CityObject, Crs, Envelope, Format, Header, Lod, Polygon, Ring, Surface, SurfaceType,
    };

    pub fn header(crs: &str, envelope: Option<Envelope>) -> Header {
        Header {
            format: Format::CityGml,
            version: "2.0".into(),
            crs: Crs::parse(crs),
            envelope,
            late_appearances: false,
        }
    }

    pub fn ring(points: &[DVec3]) -> Ring {
        Ring {
            id: None,
            points: points.to_vec(),
            uv: None,
        }
    }

    pub fn poly(id: Option<&str>, points: &[DVec3], line: u32) -> Polygon {
        Polygon {
            id: id.map(Into::into),
            exterior: ring(points),
            line,
            ..Polygon::default()
        }
    }

    pub fn surface(id: Option<&str>, kind: SurfaceType, polygons: Vec<Polygon>) -> Surface {
        Surface {
            id: id.map(Into::into),
            kind,
            lod: Lod::new(2),
            polygons,
        }
    }

    pub fn object(id: &str, parent: Option<&str>, surfaces: Vec<Surface>) -> CityObject {
        CityObject {
            id: id.into(),
            kind: if parent.is_some() {
                "BuildingPart"
            } else {
                "Building"
            }
            .into(),
            parent: parent.map(Into::into),
            surfaces,
            lods_present: vec![Lod::new(2)],
            line: 7,
        }
    }

    /// A closed box from `lo` to `hi` as Roof / Wall / Ground surfaces,
    /// counter-clockwise seen from outside.
    pub fn box_surfaces(lo: DVec3, hi: DVec3) -> Vec<Surface> {
        let p = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
        let (a, b) = (lo, hi);
        let walls = vec![
            poly(
                None,
                &[
                    p(a.x, a.y, a.z),
                    p(b.x, a.y, a.z),
                    p(b.x, a.y, b.z),
                    p(a.x, a.y, b.z),
                ],
                20,
            ),
            poly(
                None,
                &[
                    p(b.x, a.y, a.z),
                    p(b.x, b.y, a.z),
                    p(b.x, b.y, b.z),
                    p(b.x, a.y, b.z),
                ],
                21,
            ),
            poly(
                None,
                &[
                    p(b.x, b.y, a.z),
                    p(a.x, b.y, a.z),
                    p(a.x, b.y, b.z),
                    p(b.x, b.y, b.z),
                ],
                22,
            ),
            poly(
                None,
                &[
                    p(a.x, b.y, a.z),
                    p(a.x, a.y, a.z),
                    p(a.x, a.y, b.z),
                    p(a.x, b.y, b.z),
                ],
                23,
            ),
        ];
        vec![
            surface(
                Some("roof"),
                SurfaceType::Roof,
                vec![poly(
                    Some("roof-poly"),
                    &[
                        p(a.x, a.y, b.z),
                        p(b.x, a.y, b.z),
                        p(b.x, b.y, b.z),
                        p(a.x, b.y, b.z),
                    ],
                    10,
                )],
            ),
            surface(None, SurfaceType::Wall, walls),
            surface(
                None,
                SurfaceType::Ground,
                vec![poly(
                    None,
                    &[
                        p(a.x, a.y, a.z),
                        p(a.x, b.y, a.z),
                        p(b.x, b.y, a.z),
                        p(b.x, a.y, a.z),
                    ],
                    30,
                )],
            ),
        ]
    }

    /// Signed volume enclosed by a scene's triangles of `object` (positive
    /// for outward-facing closed surfaces), about `centre`.
    pub fn signed_volume(scene: &skylit_scene::Scene, object: u32) -> f64 {
        let c = scene
            .triangles
            .iter()
            .filter(|t| scene.surface_of(t).object == object)
            .map(|t| t.p[0].as_dvec3())
            .next()
            .unwrap_or_default();
        scene
            .triangles
            .iter()
            .filter(|t| scene.surface_of(t).object == object)
            .map(|t| {
                let [a, b, d] = t.p.map(|p| p.as_dvec3() - c);
                a.dot(b.cross(d)) / 6.0
            })
            .sum()
    }

    pub use skylit_testkit::data;
}

mod builder {
    use super::common::*;
    use glam::{DVec3, Vec3};
    use skylit_read::{LateAppearance, Level, Material, ModelSink, SurfaceType};
    use skylit_scene::SceneBuilder;

    fn o() -> DVec3 {
        DVec3::new(390_000.0, 5_819_000.0, 30.0)
    }

    #[test]
    fn objects_become_tables_with_parents_resolved_late() {
        let mut b = SceneBuilder::new();
        b.begin_input(std::path::Path::new("a.gml"));
        b.header(&header("EPSG:25833", None));
        // the part arrives before its building
        let mut part = box_surfaces(
            o() + DVec3::new(10.0, 0.0, 0.0),
            o() + DVec3::new(14.0, 4.0, 6.0),
        );
        part.push(surface(
            Some("closure"),
            SurfaceType::Closure,
            vec![poly(None, &[o(), o() + DVec3::X, o() + DVec3::Y], 3)],
        ));
        part.push(surface(
            None,
            SurfaceType::Interior,
            vec![poly(None, &[o(), o() + DVec3::X, o() + DVec3::Y], 4)],
        ));
        b.object(object("part", Some("house"), part));
        let mut house = box_surfaces(o(), o() + DVec3::new(10.0, 8.0, 9.0));
        house.push(surface(
            None,
            SurfaceType::Door,
            vec![poly(
                None,
                &[
                    o(),
                    o() + DVec3::X,
                    o() + DVec3::X + DVec3::Z,
                    o() + DVec3::Z,
                ],
                5,
            )],
        ));
        b.object(object("house", None, house));
        b.finish();
        let s = b.build();
        s.assert_well_formed();

        assert_eq!(s.objects.len(), 2);
        assert_eq!(s.objects[0].parent, Some(1));
        assert_eq!(s.objects[1].parent, None);
        // closure and interior dropped and counted; door and ground kept
        assert!(s
            .surfaces
            .iter()
            .all(|x| x.kind != SurfaceType::Closure && x.kind != SurfaceType::Interior));
        assert_eq!(s.diagnostics.count_of("closure-surface-dropped"), 1);
        assert_eq!(s.diagnostics.count_of("interior-surface-dropped"), 1);
        assert!(s.surfaces.iter().any(|x| x.kind == SurfaceType::Door));
        let ground: Vec<_> = s
            .triangles
            .iter()
            .filter(|t| s.surface_of(t).kind == SurfaceType::Ground)
            .collect();
        assert_eq!(ground.len(), 4);
        assert!(ground.iter().all(|t| !s.is_baked(t)));
        // 6 faces x 2 triangles per box, plus the door
        assert_eq!(s.triangles.len(), 12 + 12 + 2);
        // no envelope: the first object's first point (its roof corner)
        // fixes the origin, in whole metres
        assert_eq!(s.frame.origin, o() + DVec3::new(10.0, 0.0, 6.0));
        let (lo, hi) = s.bounds().unwrap();
        assert_eq!(lo, Vec3::new(-10.0, 0.0, -6.0));
        assert_eq!(hi, Vec3::new(4.0, 8.0, 3.0));
        // normals point out of the boxes
        assert!(super::common::signed_volume(&s, 1) > 0.0);
        assert!((super::common::signed_volume(&s, 0) - 96.0).abs() < 1e-3);
        for p in &s.polygons {
            let t = &s.triangles[p.triangles.start as usize];
            let n = (t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]).normalize();
            assert!(
                (n - p.normal).length() < 1e-5,
                "triangle winds like its polygon"
            );
        }
    }

    #[test]
    fn broken_polygons_become_diagnostics_with_file_line_and_object() {
        let mut b = SceneBuilder::new();
        b.begin_input(std::path::Path::new("broken.gml"));
        b.header(&header("EPSG:25833", None));
        let line = poly(
            Some("p-line"),
            &[o(), o() + DVec3::X, o() + 2.0 * DVec3::X],
            4812,
        );
        let two = poly(None, &[o(), o() + DVec3::X, o()], 4813);
        let dup = poly(
            None,
            &[o(), o() + DVec3::X, o() + DVec3::X, o() + DVec3::Y, o()],
            4814,
        );
        b.object(object(
            "B-17",
            None,
            vec![surface(None, SurfaceType::Roof, vec![line, two, dup])],
        ));
        b.finish();
        let s = b.build();
        s.assert_well_formed();
        assert_eq!(s.polygons.len(), 1, "the repaired one is kept");
        assert_eq!(s.diagnostics.count_of("degenerate-polygon"), 2);
        assert_eq!(s.diagnostics.count_of("polygon-repaired"), 2);
        let (_, k) = s
            .diagnostics
            .kinds()
            .find(|(k, _)| *k == "degenerate-polygon")
            .unwrap();
        assert_eq!(k.level, Level::Error);
        let text = k.examples[0].to_string();
        assert!(
            text.starts_with("broken.gml:4812: object B-17: polygon p-line:"),
            "{text}"
        );
        assert!(text.contains("zero area"), "{text}");
    }

    #[test]
    fn late_appearances_reach_polygons_rings_and_surfaces() {
        let mut b = SceneBuilder::new();
        b.begin_input(std::path::Path::new("tex.gml"));
        b.header(&header("EPSG:25833", None));
        let m = b.material(Material {
            theme: "t".into(),
            diffuse: [1.0, 0.0, 0.0],
            transparency: 0.0,
        });
        let tex = b.texture(skylit_read::Texture {
            theme: "t".into(),
            uri: "a.jpg".into(),
            location: None,
            status: skylit_read::TextureStatus::Missing,
        });
        // an L-shaped roof with a hole: every ring vertex gets its own uv
        let ext = [
            (0.0, 0.0),
            (6.0, 0.0),
            (6.0, 3.0),
            (3.0, 3.0),
            (3.0, 6.0),
            (0.0, 6.0),
        ];
        let hole = [(1.0, 1.0), (1.0, 2.0), (2.0, 2.0), (2.0, 1.0)];
        let pts = |xy: &[(f64, f64)]| {
            xy.iter()
                .map(|&(x, y)| o() + DVec3::new(x, y, 10.0))
                .collect::<Vec<_>>()
        };
        let mut roof = poly(Some("roof-1"), &pts(&ext), 11);
        roof.exterior.id = Some("ring-ext".into());
        roof.interiors.push(ring(&pts(&hole)));
        roof.interiors[0].id = Some("ring-hole".into());
        let mut surfaces = box_surfaces(o(), o() + DVec3::new(6.0, 6.0, 10.0));
        surfaces[0] = surface(Some("roof-surface"), SurfaceType::Roof, vec![roof]);
        b.object(object("tex-house", None, surfaces));
        let uv_of = |x: f64, y: f64| [(x / 6.0) as f32, (y / 6.0) as f32];
        b.late_appearance(LateAppearance::TexCoords {
            polygon: "roof-1".into(),
            ring: "ring-ext".into(),
            texture: tex,
            uv: ext.iter().map(|&(x, y)| uv_of(x, y)).collect(),
        });
        b.late_appearance(LateAppearance::TexCoords {
            polygon: "roof-1".into(),
            ring: "ring-hole".into(),
            texture: tex,
            uv: hole.iter().map(|&(x, y)| uv_of(x, y)).collect(),
        });
        b.late_appearance(LateAppearance::Material {
            target: "roof-surface".into(),
            material: m,
        });
        b.late_appearance(LateAppearance::Material {
            target: "nowhere".into(),
            material: m,
        });
        b.finish();
        let s = b.build();
        s.assert_well_formed();
        let roof = &s.polygons[0];
        assert_eq!(roof.texture, Some(tex));
        assert_eq!(roof.material, Some(m));
        assert_eq!(s.diagnostics.count_of("appearance-target-not-found"), 1);
        // every corner's uv is its position / 6: corners are ring vertices
        let origin = s.frame.origin;
        for t in roof.triangles.clone() {
            let tri = &s.triangles[t as usize];
            for c in 0..3 {
                let p = tri.p[c].as_dvec3() + origin - o();
                let want = uv_of(p.x, p.y);
                let got = s.uvs[t as usize][c];
                assert!(
                    (got[0] - want[0]).abs() < 1e-6 && (got[1] - want[1]).abs() < 1e-6,
                    "{got:?} vs {want:?}"
                );
            }
        }
        // area: L (27) minus hole (1)
        let area: f32 = roof
            .triangles
            .clone()
            .map(|t| {
                let p = s.triangles[t as usize].p;
                (p[1] - p[0]).cross(p[2] - p[0]).z / 2.0
            })
            .sum();
        assert!((area - 26.0).abs() < 1e-4, "{area}");
    }

    #[test]
    fn hostile_input_becomes_diagnostics_not_panics() {
        let mut b = SceneBuilder::new();
        b.begin_input(std::path::Path::new("hostile.gml"));
        b.header(&header("EPSG:25833", None));
        let mut nan = poly(Some("nan"), &[o(), o() + DVec3::X, o() + DVec3::Y], 2);
        nan.exterior.points[1].x = f64::NAN;
        let empty = poly(Some("empty"), &[], 3);
        let mut bad_hole = poly(
            Some("holey"),
            &[
                o(),
                o() + 4.0 * DVec3::X,
                o() + 4.0 * DVec3::X + 4.0 * DVec3::Y,
                o() + 4.0 * DVec3::Y,
            ],
            4,
        );
        bad_hole.interiors.push(ring(&[
            o() + DVec3::new(10.0, 10.0, 0.0),
            o() + DVec3::new(11.0, 10.0, 0.0),
            o() + DVec3::new(11.0, 11.0, 0.0),
        ]));
        bad_hole.exterior.id = Some("holey-ext".into());
        b.object(object(
            "h1",
            None,
            vec![surface(None, SurfaceType::Roof, vec![nan, empty, bad_hole])],
        ));
        b.object(object("h2", Some("nobody"), vec![]));
        b.object(object("h1", None, vec![]));
        // wrong count, unknown ring, closing coordinate repeated
        b.late_appearance(LateAppearance::TexCoords {
            polygon: "holey".into(),
            ring: "holey-ext".into(),
            texture: 0,
            uv: vec![[0.0, 0.0]; 2],
        });
        b.late_appearance(LateAppearance::TexCoords {
            polygon: "x".into(),
            ring: "x-ring".into(),
            texture: 0,
            uv: vec![],
        });
        b.finish();
        let s = b.build();
        s.assert_well_formed();
        assert_eq!(s.polygons.len(), 1, "the polygon with a stray hole is kept");
        assert_eq!(s.diagnostics.count_of("degenerate-polygon"), 2);
        assert_eq!(s.diagnostics.count_of("texcoords-count-mismatch"), 1);
        assert_eq!(s.diagnostics.count_of("appearance-target-not-found"), 1);
        assert_eq!(s.diagnostics.count_of("parent-not-found"), 1);
        assert_eq!(s.diagnostics.count_of("duplicate-object-id"), 1);
        assert_eq!(s.polygons[0].texture, None);
    }

    #[test]
    fn inline_texture_coordinates_are_carried() {
        let mut b = SceneBuilder::new();
        b.header(&header("EPSG:28992", None));
        let tex = b.texture(skylit_read::Texture {
            theme: "rgbTexture".into(),
            uri: "a.jpg".into(),
            location: None,
            status: skylit_read::TextureStatus::Missing,
        });
        let mut p = poly(
            None,
            &[
                o(),
                o() + DVec3::X,
                o() + DVec3::X + DVec3::Y,
                o() + DVec3::Y,
                o() + 0.5 * DVec3::Y,
            ],
            1,
        );
        p.exterior.uv = Some(vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.0, 0.5],
        ]);
        p.texture = Some(tex);
        b.object(object(
            "cj",
            None,
            vec![surface(None, SurfaceType::Wall, vec![p])],
        ));
        b.finish();
        let s = b.build();
        s.assert_well_formed();
        assert_eq!(s.polygons[0].texture, Some(tex));
        for (t, uv) in s.triangles.iter().zip(&s.uvs) {
            for (corner, uv) in t.p.iter().zip(uv) {
                let p = corner.as_dvec3() + s.frame.origin - o();
                assert!((uv[0] as f64 - p.x).abs() < 1e-6 && (uv[1] as f64 - p.y).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn a_second_file_in_another_crs_is_skipped_with_an_error() {
        let mut b = SceneBuilder::new();
        b.begin_input(std::path::Path::new("a.gml"));
        b.header(&header("EPSG:25833", None));
        b.object(object("a", None, box_surfaces(o(), o() + DVec3::ONE)));
        b.finish();
        b.begin_input(std::path::Path::new("b.gml"));
        b.header(&header("urn:ogc:def:crs:EPSG::25833", None));
        b.object(object("b", None, box_surfaces(o(), o() + DVec3::ONE)));
        b.finish();
        b.begin_input(std::path::Path::new("c.gml"));
        b.header(&header("EPSG:4326", None));
        b.object(object("c", None, box_surfaces(o(), o() + DVec3::ONE)));
        b.finish();
        let s = b.build();
        s.assert_well_formed();
        assert_eq!(s.objects.len(), 2);
        assert_eq!(s.objects[1].input, 1);
        assert_eq!(s.diagnostics.count_of("crs-mismatch"), 1);
        assert_eq!(s.diagnostics.count_of("object-skipped-crs"), 1);
        assert_eq!(s.inputs.len(), 3);
    }

    #[test]
    fn a_model_shifted_by_whole_metres_gives_the_same_local_triangles() {
        let build = |shift: DVec3| {
            let mut b = SceneBuilder::new();
            let lo = o() + shift;
            let env = skylit_read::Envelope {
                min: lo,
                max: lo + DVec3::new(30.3, 20.7, 15.1),
            };
            b.header(&header("EPSG:25833", Some(env)));
            for k in 0..3 {
                let base = lo + DVec3::new(10.1 * k as f64, 0.37 * k as f64, 0.0);
                b.object(object(
                    &format!("b{k}"),
                    None,
                    box_surfaces(base, base + DVec3::new(9.3, 20.7, 15.1)),
                ));
            }
            b.finish();
            b.build()
        };
        let utm = build(DVec3::ZERO);
        let near_zero = build(-DVec3::new(390_000.0, 5_819_000.0, 0.0));
        assert_eq!(utm.triangles.len(), near_zero.triangles.len());
        assert_eq!(
            utm.frame.origin - near_zero.frame.origin,
            DVec3::new(390_000.0, 5_819_000.0, 0.0)
        );
        for (a, b) in utm.triangles.iter().zip(&near_zero.triangles) {
            for c in 0..3 {
                assert!(
                    (a.p[c] - b.p[c]).length() < 1e-3,
                    "{} vs {}",
                    a.p[c],
                    b.p[c]
                );
            }
        }
    }

    #[test]
    fn geographic_coordinates_end_up_in_metres() {
        // a 10 m x 20 m x 12 m box near Yokosuka, written in lat/lon/h
        let (lat, lon) = (35.26, 139.74);
        let dlat = 20.0 / 110_946.0; // metres per degree of latitude there, about
        let dlon = 10.0 / 91_012.0;
        let mut b = SceneBuilder::new();
        b.header(&header("http://www.opengis.net/def/crs/EPSG/0/6697", None));
        b.object(object(
            "jp",
            None,
            box_surfaces(
                DVec3::new(lat, lon, 3.0),
                DVec3::new(lat + dlat, lon + dlon, 15.0),
            ),
        ));
        b.finish();
        let s = b.build();
        s.assert_well_formed();
        let (lo, hi) = s.bounds().unwrap();
        let size = hi - lo;
        // lat, lon order: the box's first axis is north
        assert!((size.y - 20.0).abs() < 0.05, "{size}");
        assert!((size.x - 10.0).abs() < 0.05, "{size}");
        assert!((size.z - 12.0).abs() < 0.01, "{size}");
        // box_surfaces assumes x east: with lat first the handedness flips,
        // so the volume is negative here; real files are written for it
        assert!(super::common::signed_volume(&s, 0).abs() > 2300.0);
    }
}

mod synthetic {
    use std::collections::HashMap;

    use skylit_scene::Scene;
    use skylit_testkit::synthetic::{self, Probe, Site};

    /// Every directed edge of each closed object is matched by the reverse
    /// edge: the surface is watertight and consistently oriented.
    fn assert_closed(scene: &Scene, object: u32) {
        let mut edges: HashMap<([u32; 3], [u32; 3]), i32> = HashMap::new();
        let key = |p: glam::Vec3| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
        for t in scene
            .triangles
            .iter()
            .filter(|t| scene.surface_of(t).object == object)
        {
            for k in 0..3 {
                let (a, b) = (key(t.p[k]), key(t.p[(k + 1) % 3]));
                *edges.entry((a, b)).or_default() += 1;
                *edges.entry((b, a)).or_default() -= 1;
            }
        }
        // edges split by T-junctions (collinear vertices on long walls)
        // would show up here too; the scenes have none
        let open = edges.values().filter(|&&v| v != 0).count();
        assert_eq!(
            open, 0,
            "object {} has {open} unmatched edges",
            scene.objects[object as usize].id
        );
    }

    fn buildings(scene: &Scene) -> Vec<u32> {
        (0..scene.objects.len() as u32)
            .filter(|&o| scene.objects[o as usize].kind == "Building")
            .collect()
    }

    /// The probe lies on a triangle of the scene facing along its normal.
    fn assert_on_surface(scene: &Scene, probe: &Probe) {
        let hit = scene.triangles.iter().any(|t| {
            let n = (t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]);
            if n.length() == 0.0 || n.normalize().dot(probe.n) < 0.999 {
                return false;
            }
            let bary = |a: glam::Vec3, b: glam::Vec3| {
                (b - a).cross(probe.p - a).dot(n) >= -1e-4 * n.length()
            };
            (n.normalize().dot(probe.p - t.p[0])).abs() < 1e-3
                && bary(t.p[0], t.p[1])
                && bary(t.p[1], t.p[2])
                && bary(t.p[2], t.p[0])
        });
        assert!(
            hit,
            "probe {} is on no surface facing {}",
            probe.name, probe.n
        );
    }

    #[test]
    fn synthetic_buildings_are_closed_outward_solids() {
        let cases: Vec<(Scene, f64)> = vec![
            (synthetic::wall(10.0, 6.0, 0.5), 10.0 * 6.0 * 0.5),
            (
                synthetic::street_canyon(10.0, 10.0, 200.0),
                2.0 * 10.0 * 10.0 * 200.0,
            ),
            (
                synthetic::square_courtyard(20.0, 10.0),
                (40.0 * 40.0 - 20.0 * 20.0) * 10.0,
            ),
            (synthetic::circular_well(5.0, 10.0, 64), 0.0),
        ];
        for (scene, volume) in cases {
            scene.assert_well_formed();
            assert!(
                scene.diagnostics.count_at(skylit_read::Level::Error) == 0,
                "{:?}",
                scene.diagnostics
            );
            assert!(scene.diagnostics.count_of("triangulation-fallback") == 0);
            let mut total = 0.0;
            for o in buildings(&scene) {
                assert_closed(&scene, o);
                let v = super::common::signed_volume(&scene, o);
                assert!(v > 0.0, "object {o} faces inward");
                total += v;
            }
            if volume > 0.0 {
                assert!(
                    (total - volume).abs() < 1e-3 * volume,
                    "{total} vs {volume}"
                );
            }
            // the terrain faces up everywhere
            for t in scene
                .triangles
                .iter()
                .filter(|t| scene.objects[scene.surface_of(t).object as usize].kind == "TINRelief")
            {
                assert!((t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]).z > 0.0);
            }
        }
    }

    #[test]
    fn well_keeps_the_circle_area_and_its_formula() {
        let (r, h) = (5.0, 10.0);
        let s = synthetic::circular_well(r, h, 64);
        let floor_area: f64 = s
            .polygons
            .iter()
            .filter(|p| s.surfaces[p.surface as usize].kind == skylit_read::SurfaceType::Terrain)
            .map(|p| {
                p.triangles
                    .clone()
                    .map(|t| {
                        let q = s.triangles[t as usize].p;
                        ((q[1] - q[0]).cross(q[2] - q[0]).z / 2.0) as f64
                    })
                    .sum::<f64>()
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            (floor_area - std::f64::consts::PI * r * r).abs() < 1e-3,
            "{floor_area}"
        );
        let probes = synthetic::circular_well_probes(r, h);
        assert!((probes[0].uniform - 0.2).abs() < 1e-12);
        for p in &probes {
            assert_on_surface(&s, p);
        }
    }

    #[test]
    fn probe_points_lie_on_the_scenes_and_match_the_formulas() {
        let (w, h) = (10.0, 20.0);
        let canyon = synthetic::street_canyon(w, h, 20.0 * h);
        let probes = synthetic::street_canyon_probes(w, h);
        assert!((probes[0].uniform - w / (w * w + 4.0 * h * h).sqrt()).abs() < 1e-12);
        for p in &probes {
            assert_on_surface(&canyon, p);
        }
        for p in synthetic::wall_probes(6.0, 0.5) {
            assert_on_surface(&synthetic::wall(10.0, 6.0, 0.5), &p);
        }
        for p in synthetic::open_ground_probes() {
            assert_on_surface(&synthetic::open_ground(100.0), &p);
        }
        let court = synthetic::square_courtyard_probes(20.0, 10.0);
        // a = 1, s = 1/sqrt 2: (4/pi)(0.7071)(0.6155) = 0.5541
        assert!((court[0].uniform - 0.5541).abs() < 1e-3);
        assert_on_surface(&synthetic::square_courtyard(20.0, 10.0), &court[0]);
    }

    #[test]
    fn utm_site_gives_the_same_local_scene_as_the_local_site() {
        let a = Site::local().street_canyon(12.0, 18.0, 400.0);
        let b = Site::utm().street_canyon(12.0, 18.0, 400.0);
        assert_eq!(
            b.frame.origin,
            glam::DVec3::new(390_000.0, 5_819_000.0, 35.0)
        );
        assert_eq!(a.triangles.len(), b.triangles.len());
        for (x, y) in a.triangles.iter().zip(&b.triangles) {
            for c in 0..3 {
                assert!((x.p[c] - y.p[c]).length() < 1e-3);
            }
        }
    }
}

mod real_data {
    use super::common::*;
    use skylit_read::ReadOptions;
    use skylit_scene::{load, Scene};

    /// Loads a shared-data file, or `None` (with a note) when the data is
    /// missing; a file the reader fails on fails the test.
    fn try_load(rel: &str) -> Option<Scene> {
        let path = data(rel)?;
        match load(&[path], &ReadOptions::default()) {
            Ok((scene, _)) => {
                eprintln!(
                    "{rel}: {} objects, {} polygons, {} triangles",
                    scene.objects.len(),
                    scene.polygons.len(),
                    scene.triangles.len()
                );
                for (kind, k) in scene.diagnostics.kinds() {
                    eprintln!(
                        "  {kind}: {} ({:?}), e.g. {}",
                        k.count,
                        k.level,
                        k.examples
                            .first()
                            .map(|d| d.to_string())
                            .unwrap_or_default()
                    );
                }
                Some(scene)
            }
            Err(e) => panic!("{rel}: {e}"),
        }
    }

    /// Sum of triangle area vectors equals the polygon's vector area for
    /// every polygon (checked through the normals: the triangles of a
    /// polygon all face its side).
    fn assert_triangles_face_their_polygons(scene: &Scene) {
        let mut backward = 0usize;
        for p in &scene.polygons {
            let sum: glam::DVec3 = p
                .triangles
                .clone()
                .map(|t| {
                    let q = scene.triangles[t as usize].p.map(|v| v.as_dvec3());
                    (q[1] - q[0]).cross(q[2] - q[0]) / 2.0
                })
                .sum();
            if sum.length() > 1e-4 && sum.normalize().dot(p.normal.as_dvec3()) < 0.99 {
                backward += 1;
            }
        }
        assert!(
            backward * 1000 <= scene.polygons.len(),
            "{backward} of {} polygons face away from their normal",
            scene.polygons.len()
        );
    }

    /// Closed solids (objects with a GroundSurface) enclose a positive
    /// signed volume: their polygons face outward. Nine in ten at least
    /// (real data has open and inverted shells).
    fn assert_solids_face_outward(s: &Scene) {
        let mut positive = 0;
        let mut total = 0;
        for o in 0..s.objects.len() as u32 {
            let has_ground = s
                .surfaces
                .iter()
                .any(|x| x.object == o && x.kind == skylit_read::SurfaceType::Ground);
            let v = signed_volume(s, o);
            if has_ground && v.abs() > 1.0 {
                total += 1;
                if v > 0.0 {
                    positive += 1;
                }
            }
        }
        eprintln!("  {positive} of {total} closed solids enclose a positive volume");
        assert!(
            total > 0 && positive * 10 >= total * 9,
            "{positive} of {total} solids face outward"
        );
    }

    #[test]
    fn london_citygml_builds_a_well_formed_outward_scene() {
        let Some(s) = try_load("london_lod2_citygml20/London_LOD2.gml") else {
            return;
        };
        s.assert_well_formed();
        assert!(s.triangles.len() > 10_000);
        assert_triangles_face_their_polygons(&s);
        assert_solids_face_outward(&s);
        // watertightness, measured: directed edges (by f32 bit pattern)
        // without their reverse, over all triangles
        let mut edges: std::collections::HashMap<([u32; 3], [u32; 3]), i32> = Default::default();
        let key = |p: glam::Vec3| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
        for t in &s.triangles {
            for k in 0..3 {
                let (a, b) = (key(t.p[k]), key(t.p[(k + 1) % 3]));
                *edges.entry((a, b)).or_default() += 1;
                *edges.entry((b, a)).or_default() -= 1;
            }
        }
        let open = edges.values().filter(|&&v| v > 0).count();
        eprintln!(
            "  {open} of {} directed edges have no reverse",
            s.triangles.len() * 3
        );
    }

    /// Replays a collected model into a builder with every coordinate (and
    /// the envelope) shifted.
    fn replay_shifted(model: &skylit_read::CollectedModel, shift: glam::DVec3) -> Scene {
        use skylit_read::ModelSink;
        let mut b = skylit_scene::SceneBuilder::new();
        let mut header = model.header.clone().expect("header");
        if let Some(e) = &mut header.envelope {
            e.min += shift;
            e.max += shift;
        }
        b.header(&header);
        for m in &model.materials {
            b.material(m.clone());
        }
        for t in &model.textures {
            b.texture(t.clone());
        }
        for o in &model.objects {
            let mut o = o.clone();
            for p in o.surfaces.iter_mut().flat_map(|s| s.polygons.iter_mut()) {
                for r in std::iter::once(&mut p.exterior).chain(p.interiors.iter_mut()) {
                    r.points.iter_mut().for_each(|q| *q += shift);
                }
            }
            b.object(o);
        }
        for l in &model.late {
            b.late_appearance(l.clone());
        }
        b.finish();
        b.build()
    }

    #[test]
    fn real_file_at_utm_and_shifted_near_zero_gives_the_same_local_triangles() {
        let Some(path) = data("nrw_lod2_tile_citygml10/LoD2_32_334_5730_1_NW.gml") else {
            return;
        };
        let mut model = skylit_read::CollectedModel::default();
        skylit_read::read_path(&path, &ReadOptions::default(), &mut model)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let utm = replay_shifted(&model, glam::DVec3::ZERO);
        let near_zero = replay_shifted(&model, -glam::DVec3::new(334_000.0, 5_730_000.0, 0.0));
        assert!(utm.frame.origin.x > 300_000.0 && near_zero.frame.origin.x.abs() < 2_000.0);
        assert_eq!(utm.triangles.len(), near_zero.triangles.len());
        assert!(utm.triangles.len() > 1000);
        let mut worst = 0.0f32;
        for (a, b) in utm.triangles.iter().zip(&near_zero.triangles) {
            for c in 0..3 {
                worst = worst.max((a.p[c] - b.p[c]).length());
            }
        }
        eprintln!("  worst corner difference {worst} m");
        assert!(worst < 1e-3, "{worst} m");
    }

    #[test]
    fn lod3_doors_and_windows_are_kept_and_lod4_interiors_dropped() {
        use skylit_read::SurfaceType;
        let dir = "sig3d_building_examples_citygml20_30";
        for v in ["CityGMLv2", "CityGMLv3"] {
            let Some(s) = try_load(&format!("{dir}/{v}/Building_LOD3-EPSG25832.gml")) else {
                return;
            };
            s.assert_well_formed();
            for kind in [SurfaceType::Door, SurfaceType::Window] {
                assert!(
                    s.triangles
                        .iter()
                        .any(|t| s.surface_of(t).kind == kind && s.is_baked(t)),
                    "{v}: no baked {} triangles",
                    kind.name()
                );
            }
        }
        let Some(s) = try_load(&format!("{dir}/CityGMLv2/Building_LOD4-EPSG25832.gml")) else {
            return;
        };
        s.assert_well_formed();
        assert!(s.diagnostics.count_of("interior-surface-dropped") > 0);
        assert!(s.surfaces.iter().all(|x| x.kind != SurfaceType::Interior));
    }

    #[test]
    fn nrw_citygml10_solids_face_outward() {
        let Some(s) = try_load("nrw_lod2_tile_citygml10/LoD2_32_334_5730_1_NW.gml") else {
            return;
        };
        s.assert_well_formed();
        assert_triangles_face_their_polygons(&s);
        assert_solids_face_outward(&s);
    }

    #[test]
    fn plateau_buildings_and_terrain_share_one_geographic_frame() {
        let base = "plateau_yokosuka_textured_dem_citygml20/udx";
        let (Some(bldg), Some(dem)) = (
            data(&format!("{base}/bldg/52397519_bldg_6697_op.gml")),
            data(&format!("{base}/dem/523965_dem_6697_05_op.gml")),
        ) else {
            return;
        };
        let (s, reports) = load(&[bldg, dem], &ReadOptions::default()).expect("PLATEAU loads");
        s.assert_well_formed();
        assert_eq!(reports.len(), 2);
        assert_eq!(s.diagnostics.count_of("crs-mismatch"), 0);
        assert!(s.objects.iter().any(|o| o.input == 0) && s.objects.iter().any(|o| o.input == 1));
        assert!(s
            .surfaces
            .iter()
            .any(|x| x.kind == skylit_read::SurfaceType::Terrain));
        assert_solids_face_outward(&s);
        // the terrain lies within a few tens of metres of the buildings' feet
        let (lo, hi) = s.bounds().unwrap();
        assert!(hi.z - lo.z < 500.0, "{lo} {hi}");
    }

    #[test]
    fn a_file_in_another_crs_is_skipped_with_an_error() {
        let (Some(london), Some(plateau)) = (
            data("london_lod2_citygml20/London_LOD2.gml"),
            data("plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml"),
        ) else {
            return;
        };
        let (s, _) = load(&[london, plateau], &ReadOptions::default()).expect("both load");
        s.assert_well_formed();
        assert_eq!(s.diagnostics.count_of("crs-mismatch"), 1);
        assert!(s.objects.iter().all(|o| o.input == 0));
        assert!(s.diagnostics.count_of("object-skipped-crs") > 0);
    }

    #[test]
    fn plateau_geographic_buildings_end_up_in_metres_with_texture_coordinates() {
        let Some(s) =
            try_load("plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml")
        else {
            return;
        };
        s.assert_well_formed();
        assert!(s.frame.crs.is_geographic());
        let mut checked = 0;
        for o in 0..s.objects.len() as u32 {
            let zs: Vec<f32> = s
                .triangles
                .iter()
                .filter(|t| s.surface_of(t).object == o)
                .flat_map(|t| t.p.map(|p| p.z))
                .collect();
            if zs.is_empty() || s.objects[o as usize].parent.is_some() {
                continue;
            }
            let h = zs.iter().cloned().fold(f32::MIN, f32::max)
                - zs.iter().cloned().fold(f32::MAX, f32::min);
            assert!(
                (2.0..=200.0).contains(&h),
                "building {} is {h} m high",
                s.objects[o as usize].id
            );
            checked += 1;
        }
        assert!(checked > 0);
        assert_solids_face_outward(&s);
        let textured = s.polygons.iter().filter(|p| p.texture.is_some()).count();
        assert!(textured > 0, "late texture coordinates reached no polygon");
        let non_zero = s
            .polygons
            .iter()
            .filter(|p| p.texture.is_some())
            .flat_map(|p| p.triangles.clone())
            .filter(|&t| {
                s.uvs[t as usize]
                    .iter()
                    .any(|uv| uv[0] != 0.0 || uv[1] != 0.0)
            })
            .count();
        assert!(non_zero > 0);
        // PLATEAU atlases use [0, 1] texture space
        let inside = s
            .polygons
            .iter()
            .filter(|p| p.texture.is_some())
            .flat_map(|p| p.triangles.clone())
            .flat_map(|t| s.uvs[t as usize])
            .filter(|uv| (-0.01..=1.01).contains(&uv[0]) && (-0.01..=1.01).contains(&uv[1]))
            .count();
        assert!(
            inside * 100 >= non_zero * 3 * 99,
            "{inside} of {} corners inside [0, 1]",
            non_zero * 3
        );
        assert_triangles_face_their_polygons(&s);
    }

    #[test]
    fn rotterdam_cityjson_carries_inline_texture_coordinates() {
        let Some(s) = try_load("cityjson_v1.1_rotterdam_subset_textured/rotterdam_subset.json")
        else {
            return;
        };
        s.assert_well_formed();
        let textured: Vec<_> = s.polygons.iter().filter(|p| p.texture.is_some()).collect();
        assert!(!textured.is_empty(), "no textured polygon");
        let uv_ok = textured.iter().flat_map(|p| p.triangles.clone()).all(|t| {
            s.uvs[t as usize]
                .iter()
                .all(|uv| uv[0].is_finite() && uv[1].is_finite())
        });
        assert!(uv_ok);
        assert!(textured
            .iter()
            .flat_map(|p| p.triangles.clone())
            .any(|t| s.uvs[t as usize] != [[0.0; 2]; 3]));
    }
}

mod triangulation_on_real_data {
    use glam::DVec3;
    use skylit_geom::{newell, triangulate, Repair};
    use skylit_read::{
        CityObject, Header, LateAppearance, Material, ModelSink, ReadOptions, Texture,
    };
    use skylit_scene::LocalFrame;

    /// Triangulates every polygon of a file (in local metres) and checks
    /// the area-vector property on it.
    #[derive(Default)]
    struct Check {
        frame: Option<LocalFrame>,
        crs: Option<skylit_read::Crs>,
        polygons: u64,
        rejected: u64,
        fallback: u64,
        worst: f64,
        bad: Vec<String>,
    }

    impl ModelSink for Check {
        fn header(&mut self, header: &Header) {
            self.crs = Some(header.crs.clone());
        }
        fn material(&mut self, _: Material) -> u32 {
            0
        }
        fn texture(&mut self, _: Texture) -> u32 {
            0
        }
        fn late_appearance(&mut self, _: LateAppearance) {}
        fn object(&mut self, object: CityObject) {
            for surface in &object.surfaces {
                for p in &surface.polygons {
                    let Some(&first) = p.exterior.points.first() else {
                        continue;
                    };
                    let crs = self
                        .crs
                        .clone()
                        .unwrap_or_else(|| skylit_read::Crs::unknown(""));
                    let frame = self.frame.get_or_insert_with(|| {
                        let (o, _) = LocalFrame::choose_origin(&crs, None, Some(first));
                        LocalFrame::new(crs, o)
                    });
                    let t = frame.transform();
                    let ext: Vec<DVec3> = p
                        .exterior
                        .points
                        .iter()
                        .map(|&q| t.to_local_f64(q))
                        .collect();
                    let holes: Vec<Vec<DVec3>> = p
                        .interiors
                        .iter()
                        .map(|r| r.points.iter().map(|&q| t.to_local_f64(q)).collect())
                        .collect();
                    let refs: Vec<&[DVec3]> = holes.iter().map(Vec::as_slice).collect();
                    self.polygons += 1;
                    let Ok(tri) = triangulate(&ext, &refs) else {
                        self.rejected += 1;
                        continue;
                    };
                    if tri.repairs.contains(&Repair::FallbackUsed) {
                        self.fallback += 1;
                    }
                    // expected: exterior minus holes, computed here
                    let o = ext[0];
                    let n_ext = newell(ext.iter().copied(), o) / 2.0;
                    let mut expected = n_ext;
                    for h in &holes {
                        let nh = newell(h.iter().copied(), o) / 2.0;
                        expected += if nh.dot(n_ext) > 0.0 { -nh } else { nh };
                    }
                    let all: Vec<DVec3> =
                        ext.iter().chain(holes.iter().flatten()).copied().collect();
                    let sum: DVec3 = tri
                        .triangles
                        .iter()
                        .map(|i| {
                            let [a, b, c] = i.map(|k| all[k as usize] - o);
                            (b - a).cross(c - a) / 2.0
                        })
                        .sum();
                    let rel = (sum - expected).length() / expected.length().max(1e-300);
                    self.worst = self.worst.max(rel);
                    if rel > 1e-6 && self.bad.len() < 5 {
                        self.bad.push(format!(
                            "object {} polygon {:?} line {}: off by {rel:e}",
                            object.id, p.id, p.line
                        ));
                    }
                }
            }
        }
    }

    #[test]
    fn triangle_area_vectors_sum_to_the_polygon_on_every_shared_dataset() {
        let files = [
            "london_lod2_citygml20/London_LOD2.gml",
            "nrw_lod2_tile_citygml10/LoD2_32_334_5730_1_NW.gml",
            "plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml",
            "plateau_yokosuka_textured_dem_citygml20/udx/dem/523965_dem_6697_05_op.gml",
            "ogc_citygml30_buildings/Opera-Lyon_CityGML3.0_LOD2_with_xAL3_FullyStructured.gml",
            "cityjson_v1.0_zurich_subset_lod2/zurich_subset_lod2.json",
            "cityjson_v1.1_rotterdam_subset_textured/rotterdam_subset.json",
            "cityjson_v2.0_delft_3dfier/delft.json",
            "cityjsonseq_v2.0_3dbag/3dbag_b2.city.jsonl",
            "ogc_citygml30_buildings/BuildingUnits_Storeys_xlink.gml",
            "ogc_citygml30_buildings/Building_CityGML3.0_LOD2_with_several_attributes.gml",
            "sig3d_building_examples_citygml20_30/CityGMLv2/Building_LOD3-EPSG25832.gml",
            "sig3d_building_examples_citygml20_30/CityGMLv2/Building_LOD4-EPSG25832.gml",
            "sig3d_building_examples_citygml20_30/CityGMLv2/Building_and_garage_LOD2-EPSG25832.gml",
            "sig3d_building_examples_citygml20_30/CityGMLv3/Building_LOD3-EPSG25832.gml",
            "sig3d_building_examples_citygml20_30/CityGMLv3/Building_LOD1-LocalEngineeringCRS.gml",
        ];
        let paths = files
            .iter()
            .map(|f| (f.to_string(), super::common::data(f)))
            .chain([("bench city".to_string(), skylit_testkit::bench_city())]);
        for (f, path) in paths {
            let Some(path) = path else { continue };
            let mut check = Check::default();
            skylit_read::read_path(&path, &ReadOptions::default(), &mut check)
                .unwrap_or_else(|e| panic!("{f}: {e}"));
            eprintln!(
                "{f}: {} polygons, {} rejected, {} by fallback, worst relative error {:e}",
                check.polygons, check.rejected, check.fallback, check.worst
            );
            assert!(check.bad.is_empty(), "{f}: {:#?}", check.bad);
        }
    }
}
