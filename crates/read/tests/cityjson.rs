//! CityJSON and CityJSONSeq reading: real files from the shared data folder
//! (expected counts computed independently with Python's json module), tiny
//! documents written here for each feature, and fuzz-style inputs that must
//! never panic.

use std::collections::BTreeMap;
use std::path::Path;

use skylit_read::{
    read_path, CityObject, CollectedModel, Format, Level, Lod, LodChoice, ReadError, ReadOptions,
    ReadReport, SurfaceType, TextureStatus,
};

use skylit_testkit::data;

fn read_file(path: &Path, options: &ReadOptions) -> (CollectedModel, ReadReport) {
    let mut model = CollectedModel::default();
    let report = read_path(path, options, &mut model).unwrap_or_else(|e| panic!("{e}"));
    (model, report)
}

/// Reads a text written in a test from a fresh folder that holds nothing else.
fn read_text(
    text: &[u8],
    seq: bool,
    options: &ReadOptions,
) -> Result<(CollectedModel, ReadReport), ReadError> {
    let dir = skylit_testkit::temp_dir("cityjson");
    let path = dir.join(if seq { "test.city.jsonl" } else { "test.json" });
    std::fs::write(&path, text).unwrap();
    let mut model = CollectedModel::default();
    let result = read_path(&path, options, &mut model);
    Ok((model, result?))
}

fn kinds(model: &CollectedModel) -> BTreeMap<String, usize> {
    let mut out = BTreeMap::new();
    for o in &model.objects {
        *out.entry(o.kind.clone()).or_default() += 1;
    }
    out
}

fn polygon_count(model: &CollectedModel) -> usize {
    model
        .objects
        .iter()
        .flat_map(|o| &o.surfaces)
        .map(|s| s.polygons.len())
        .sum()
}

/// What every reader output must satisfy, whatever the input.
fn assert_well_formed(model: &CollectedModel) {
    for o in &model.objects {
        for s in &o.surfaces {
            for p in &s.polygons {
                for ring in std::iter::once(&p.exterior).chain(&p.interiors) {
                    assert!(ring.points.len() >= 3, "object {}: short ring", o.id);
                    assert!(ring.points.iter().all(|q| q.is_finite()));
                    assert_ne!(ring.points.first(), ring.points.last());
                    if let Some(uv) = &ring.uv {
                        assert_eq!(uv.len(), ring.points.len());
                    }
                }
                if let Some(t) = p.texture {
                    assert!((t as usize) < model.textures.len());
                }
                if let Some(m) = p.material {
                    assert!((m as usize) < model.materials.len());
                }
            }
        }
    }
}

mod real_data {
    use super::*;

    #[test]
    fn zurich_v1_0_has_49_buildings_161_parts_2039_polygons() {
        let Some(path) = data("cityjson_v1.0_zurich_subset_lod2/zurich_subset_lod2.json") else {
            return;
        };
        let (model, report) = read_file(&path, &ReadOptions::default());
        let header = model.header.as_ref().unwrap();
        assert_eq!(header.format, Format::CityJson);
        assert_eq!(header.version, "1.0");
        assert_eq!(header.crs.epsg, Some(2056));
        let env = header.envelope.unwrap();
        assert_eq!(env.min.x, 2678219.194);
        assert_eq!(env.max.z, 620.905);
        let k = kinds(&model);
        assert_eq!(k["Building"], 49);
        assert_eq!(k["BuildingPart"], 161);
        assert_eq!(polygon_count(&model), 2039);
        // every part names its building, and the building exists
        let ids: std::collections::HashSet<&str> =
            model.objects.iter().map(|o| o.id.as_str()).collect();
        for part in model.objects.iter().filter(|o| o.kind == "BuildingPart") {
            let parent = part.parent.as_deref().expect("part without parent");
            assert!(ids.contains(parent));
            assert_eq!(part.lods_present, [Lod::new(2)]);
        }
        // semantics: 1340 wall, 644 roof, 54 ground surfaces, one polygon each
        let mut by_type = BTreeMap::new();
        for s in model.objects.iter().flat_map(|o| &o.surfaces) {
            *by_type.entry(s.kind).or_insert(0) += s.polygons.len();
        }
        assert_eq!(by_type[&SurfaceType::Wall], 1340);
        assert_eq!(by_type[&SurfaceType::Roof], 644);
        assert_eq!(by_type[&SurfaceType::Ground], 55);
        // dequantised into the file's extent
        for p in model
            .objects
            .iter()
            .flat_map(|o| &o.surfaces)
            .flat_map(|s| &s.polygons)
        {
            for q in &p.exterior.points {
                assert!(q.x >= env.min.x - 1e-6 && q.x <= env.max.x + 1e-6);
                assert!(q.z >= env.min.z - 1e-6 && q.z <= env.max.z + 1e-6);
            }
        }
        assert_well_formed(&model);
        assert_eq!(report.diagnostics.count_at(Level::Error), 0);
    }

    #[test]
    fn delft_v2_0_counts_objects_and_36271_polygons() {
        let Some(path) = data("cityjson_v2.0_delft_3dfier/delft.json") else {
            return;
        };
        let (model, report) = read_file(&path, &ReadOptions::default());
        assert_eq!(model.header.as_ref().unwrap().version, "2.0");
        assert_eq!(model.header.as_ref().unwrap().crs.epsg, Some(7415));
        let k = kinds(&model);
        let expected = [
            ("Building", 160),
            ("Road", 143),
            ("PlantCover", 126),
            ("LandUse", 81),
            ("GenericCityObject", 54),
            ("Bridge", 3),
            ("WaterBody", 3),
        ];
        assert_eq!(
            k,
            expected.iter().map(|(n, c)| (n.to_string(), *c)).collect()
        );
        assert_eq!(polygon_count(&model), 36271);
        // no semantics in the file: the object type decides
        let kind_of = |object: &str| {
            let o = model.objects.iter().find(|o| o.kind == object).unwrap();
            o.surfaces[0].kind
        };
        assert_eq!(kind_of("Road"), SurfaceType::Traffic);
        assert_eq!(kind_of("PlantCover"), SurfaceType::Vegetation);
        assert_eq!(kind_of("WaterBody"), SurfaceType::Water);
        assert_eq!(kind_of("Building"), SurfaceType::Unclassified);
        assert_well_formed(&model);
        assert!(report.diagnostics.is_empty(), "{:?}", report.diagnostics);
    }

    #[test]
    fn rotterdam_v1_1_textures_reach_the_rings() {
        let Some(path) = data("cityjson_v1.1_rotterdam_subset_textured/rotterdam_subset.json")
        else {
            return;
        };
        let (model, report) = read_file(&path, &ReadOptions::default());
        assert_eq!(model.header.as_ref().unwrap().version, "1.1");
        assert_eq!(kinds(&model)["Building"], 16);
        assert_eq!(polygon_count(&model), 248);
        assert_eq!(report.themes, ["rgbTexture"]);

        // 74 images referenced, only one of them shipped
        assert_eq!(model.textures.len(), 74);
        let found: Vec<_> = model
            .textures
            .iter()
            .filter(|t| t.status == TextureStatus::Found)
            .collect();
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].uri, "appearances/0320_4_15.jpg");
        assert_eq!(report.diagnostics.count_of("texture-missing"), 73);

        // 232 polygons textured, uv on every ring of them
        let polygons: Vec<_> = model
            .objects
            .iter()
            .flat_map(|o| &o.surfaces)
            .flat_map(|s| &s.polygons)
            .collect();
        let textured: Vec<_> = polygons.iter().filter(|p| p.texture.is_some()).collect();
        assert_eq!(textured.len(), 232);
        assert!(textured.iter().all(|p| p.exterior.uv.is_some()));
        // the first polygon of the first building, checked by hand
        let first = &model.objects[0];
        assert_eq!(first.id, "{C9D4A5CF-094A-47DA-97E4-4A3BFD75D3AE}");
        let roof = first
            .surfaces
            .iter()
            .find(|s| s.kind == SurfaceType::Roof)
            .unwrap();
        let p = &roof.polygons[0];
        assert!((p.exterior.points[0].x - 90988.791).abs() < 1e-6);
        assert!((p.exterior.points[0].y - 435638.657).abs() < 1e-6);
        assert_eq!(p.exterior.uv.as_ref().unwrap()[0], [0.1514, 0.3331]);
        assert_eq!(
            model.textures[p.texture.unwrap() as usize].uri,
            "appearances/0320_7_8.jpg"
        );
        // five rings repeat their first vertex; the repeat and its uv go
        assert_eq!(report.diagnostics.count_of("ring-closing-point-removed"), 5);
        assert_well_formed(&model);
        assert_eq!(report.diagnostics.count_at(Level::Error), 0);
    }

    /// Objects without the line numbers, which differ between the forms.
    fn without_lines(mut objects: Vec<CityObject>) -> Vec<CityObject> {
        for o in &mut objects {
            o.line = 0;
            for p in o.surfaces.iter_mut().flat_map(|s| &mut s.polygons) {
                p.line = 0;
            }
        }
        objects
    }

    #[test]
    fn bag3d_seq_and_document_give_identical_objects() {
        let (Some(doc), Some(seq)) = (
            data("cityjsonseq_v2.0_3dbag/3dbag_b2.city.json"),
            data("cityjsonseq_v2.0_3dbag/3dbag_b2.city.jsonl"),
        ) else {
            return;
        };
        let (a, ra) = read_file(&doc, &ReadOptions::default());
        let (b, rb) = read_file(&seq, &ReadOptions::default());
        assert_eq!(b.header.as_ref().unwrap().format, Format::CityJsonSeq);
        assert_eq!(
            a.header.as_ref().unwrap().crs,
            b.header.as_ref().unwrap().crs
        );
        assert_eq!(
            a.header.as_ref().unwrap().envelope,
            b.header.as_ref().unwrap().envelope
        );
        assert_eq!(a.objects.len(), 4);
        assert_eq!(polygon_count(&a), 77);
        // the two files list the buildings in different orders
        let mut from_doc = without_lines(a.objects.clone());
        let mut from_seq = without_lines(b.objects.clone());
        from_doc.sort_by(|x, y| x.id.cmp(&y.id));
        from_seq.sort_by(|x, y| x.id.cmp(&y.id));
        for (x, y) in from_doc.iter().zip(&from_seq) {
            assert!(
                x == y,
                "object {} differs between .city.json and .city.jsonl",
                x.id
            );
        }
        assert_eq!(from_doc.len(), from_seq.len());
        // the seq's objects know their lines: two features on lines 2 and 3
        let lines: Vec<u32> = b.objects.iter().map(|o| o.line).collect();
        assert_eq!(lines, [2, 2, 3, 3]);
        for part in a.objects.iter().filter(|o| o.kind == "BuildingPart") {
            assert!(part.parent.is_some());
            assert_eq!(part.surfaces[0].lod, Lod::parse("2.2").unwrap());
        }
        assert!(ra.diagnostics.is_empty() && rb.diagnostics.is_empty());
    }
}

mod features {
    use super::*;

    #[test]
    fn version_0_9_is_refused_with_the_upgrade_command() {
        let text = br#"{"type":"CityJSON","version":"0.9","CityObjects":{},"vertices":[]}"#;
        match read_text(text, false, &ReadOptions::default()) {
            Err(ReadError::UnsupportedVersion { version, hint, .. }) => {
                assert_eq!(version, "0.9");
                assert!(hint.contains("cjio FILE upgrade save OUT.json"), "{hint}");
            }
            other => panic!("expected UnsupportedVersion, got {:?}", other.map(|_| ())),
        }
        // also when an old shape does not parse as a current one
        let odd = br#"{"type":"CityJSON","version":"0.6","CityObjects":[],"vertices":{}}"#;
        assert!(matches!(
            read_text(odd, false, &ReadOptions::default()),
            Err(ReadError::UnsupportedVersion { .. })
        ));
        let not_cityjson = br#"{"type":"FeatureCollection","features":[]}"#;
        assert!(matches!(
            read_text(not_cityjson, false, &ReadOptions::default()),
            Err(ReadError::UnknownFormat { .. })
        ));
    }

    #[test]
    fn v1_0_without_transform_reads_float_vertices_and_numeric_lod() {
        let text = br#"{"type":"CityJSON","version":"1.0",
            "metadata":{"referenceSystem":"urn:ogc:def:crs:EPSG::7415"},
            "CityObjects":{"t":{"type":"TINRelief","geometry":[
                {"type":"CompositeSurface","lod":1,"boundaries":[[[0,1,2]]]}]}},
            "vertices":[[0.5,0.25,1.0],[10.5,0.25,1.0],[10.5,8.75,2.0]]}"#;
        let (model, _) = read_text(text, false, &ReadOptions::default()).unwrap();
        let s = &model.objects[0].surfaces[0];
        assert_eq!(s.lod, Lod::new(1));
        assert_eq!(s.kind, SurfaceType::Terrain);
        assert_eq!(
            s.polygons[0].exterior.points[2],
            glam::DVec3::new(10.5, 8.75, 2.0)
        );
    }

    const INSTANCES: &[u8] = br#"{"type":"CityJSON","version":"2.0",
        "transform":{"scale":[0.01,0.01,0.01],"translate":[1000,2000,0]},
        "CityObjects":{"tree":{"type":"SolitaryVegetationObject","geometry":[
            {"type":"GeometryInstance","template":0,"boundaries":[0],
             "transformationMatrix":[2,0,0,0, 0,2,0,0, 0,0,2,0, 0,0,0,1]}]},
          "bad":{"type":"SolitaryVegetationObject","geometry":[
            {"type":"GeometryInstance","template":5,"boundaries":[0],
             "transformationMatrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}]}},
        "vertices":[[100,200,300]],
        "geometry-templates":{
          "templates":[{"type":"MultiSurface","lod":"3","boundaries":[[[0,1,2,3]],[[0,1,4]]],
             "semantics":{"surfaces":[{"type":"RoofSurface"}],"values":[0,null]}}],
          "vertices-templates":[[0,0,0],[1,0,0],[1,1,0],[0,1,0],[0,0,1]]}}"#;

    #[test]
    fn geometry_instances_place_templates_at_their_reference_point() {
        let (model, report) = read_text(INSTANCES, false, &ReadOptions::default()).unwrap();
        let tree = &model.objects[0];
        assert_eq!(tree.surfaces.len(), 2);
        let roof = &tree.surfaces[0];
        assert_eq!((roof.kind, roof.lod), (SurfaceType::Roof, Lod::new(3)));
        // reference point (1001, 2002, 3); template vertex (1, 1, 0) scaled by 2
        assert_eq!(
            roof.polygons[0].exterior.points[2],
            glam::DVec3::new(1003.0, 2004.0, 3.0)
        );
        assert_eq!(tree.surfaces[1].kind, SurfaceType::Vegetation);
        assert!(model.objects[1].surfaces.is_empty());
        assert_eq!(
            report.diagnostics.count_of("template-index-out-of-range"),
            1
        );
    }

    const THEMES: &[u8] = br#"{"type":"CityJSON","version":"2.0",
        "CityObjects":{"b":{"type":"Building","geometry":[
            {"type":"Solid","lod":"2.2","boundaries":[[[[0,1,2]],[[0,2,3]]]],
             "material":{"summer":{"values":[[0,null]]},"winter":{"value":1}}}]}},
        "vertices":[[0,0,0],[1,0,0],[1,1,0],[0,1,0]],
        "appearance":{"materials":[{"name":"red","diffuseColor":[1,0,0],"transparency":0.5},
                                    {"diffuseColor":[0,0,1]}]}}"#;

    #[test]
    fn materials_follow_the_chosen_theme_or_the_first_one() {
        let (model, report) = read_text(THEMES, false, &ReadOptions::default()).unwrap();
        assert_eq!(report.themes, ["summer", "winter"]);
        let polys = &model.objects[0].surfaces[0].polygons;
        let m = polys[0].material.unwrap() as usize;
        assert_eq!(model.materials[m].diffuse, [1.0, 0.0, 0.0]);
        assert_eq!(model.materials[m].transparency, 0.5);
        assert_eq!(model.materials[m].theme, "summer");
        assert_eq!(polys[1].material, None);

        let winter = ReadOptions {
            theme: Some("winter".into()),
            ..ReadOptions::default()
        };
        let (model, _) = read_text(THEMES, false, &winter).unwrap();
        let polys = &model.objects[0].surfaces[0].polygons;
        assert_eq!(polys[0].material, polys[1].material);
        assert_eq!(model.materials.len(), 1);
        assert_eq!(model.materials[0].diffuse, [0.0, 0.0, 1.0]);

        // a declared default wins over the first theme seen
        let declared = String::from_utf8(THEMES.to_vec()).unwrap().replace(
            r#""appearance":{"#,
            r#""appearance":{"default-theme-material":"winter","#,
        );
        let (model, report) =
            read_text(declared.as_bytes(), false, &ReadOptions::default()).unwrap();
        assert_eq!(report.themes, ["summer", "winter"]);
        assert_eq!(model.materials.len(), 1);
        assert_eq!(model.materials[0].theme, "winter");

        let none = ReadOptions {
            theme: Some("autumn".into()),
            ..ReadOptions::default()
        };
        let (model, report) = read_text(THEMES, false, &none).unwrap();
        assert!(model.materials.is_empty());
        assert_eq!(report.diagnostics.count_of("theme-not-found"), 1);
    }

    #[test]
    fn texture_outside_the_input_folder_is_refused_never_read() {
        let text = br#"{"type":"CityJSON","version":"2.0",
            "CityObjects":{"b":{"type":"Building","geometry":[
                {"type":"MultiSurface","lod":"2","boundaries":[[[0,1,2]],[[0,2,3]]],
                 "texture":{"t":{"values":[[[0,0,1,2]],[[1,0,2,3]]]}}}]}},
            "vertices":[[0,0,0],[1,0,0],[1,1,0],[0,1,0]],
            "appearance":{"textures":[{"type":"PNG","image":"../../etc/passwd"},
                                      {"type":"PNG","image":"/etc/shadow"}],
                          "vertices-texture":[[0,0],[1,0],[1,1],[0,1]]}}"#;
        let (model, report) = read_text(text, false, &ReadOptions::default()).unwrap();
        assert_eq!(model.textures.len(), 2);
        assert!(model
            .textures
            .iter()
            .all(|t| t.status == TextureStatus::Refused && t.location.is_none()));
        assert_eq!(report.diagnostics.count_of("texture-refused"), 2);
        let p = &model.objects[0].surfaces[0].polygons[1];
        assert_eq!(
            p.exterior.uv.as_deref(),
            Some(&[[0.0, 0.0], [1.0, 1.0], [0.0, 1.0]][..])
        );
    }

    #[test]
    fn parents_extensions_and_unknown_semantics_are_graceful() {
        let text = br#"{"type":"CityJSON","version":"1.1",
            "extensions":{"Noise":{"url":"https://example.org/noise.ext.json","version":"1.0"}},
            "CityObjects":{
              "b":{"type":"Building","children":["p"],"+height":3},
              "p":{"type":"BuildingPart","geometry":[
                {"type":"MultiSurface","lod":"2","boundaries":[[[0,1,2]],[[0,2,3]]],
                 "semantics":{"surfaces":[{"type":"+ThermalSurface"},{"type":"WallSurface"}],"values":[0,1]}}]},
              "n":{"type":"+NoiseBuilding","geometry":[]},
              "l":{"type":"Road","geometry":[{"type":"MultiLineString","lod":"1","boundaries":[[0,1]]}]}},
            "vertices":[[0,0,0],[1,0,0],[1,1,0],[0,1,0]]}"#;
        let (model, report) = read_text(text, false, &ReadOptions::default()).unwrap();
        let ids: Vec<&str> = model.objects.iter().map(|o| o.id.as_str()).collect();
        assert_eq!(ids, ["b", "p", "l"]);
        assert_eq!(model.objects[1].parent.as_deref(), Some("b"));
        let kinds: Vec<_> = model.objects[1].surfaces.iter().map(|s| s.kind).collect();
        assert_eq!(kinds, [SurfaceType::Unclassified, SurfaceType::Wall]);
        let d = &report.diagnostics;
        assert_eq!(d.count_of("extension-object-skipped"), 1);
        assert_eq!(d.count_of("extension-ignored"), 1);
        assert_eq!(d.count_of("semantic-type-unknown"), 1);
        assert_eq!(d.count_of("geometry-without-surfaces"), 1);
        assert_eq!(d.count_at(Level::Error) + d.count_at(Level::Warning), 0);
    }
    #[test]
    fn lod_choice_keeps_one_level_and_records_all() {
        let text = br#"{"type":"CityJSON","version":"2.0",
            "CityObjects":{"b":{"type":"Building","geometry":[
                {"type":"MultiSurface","lod":"1","boundaries":[[[0,1,2]]]},
                {"type":"Solid","lod":"2.2","boundaries":[[[[0,1,2]],[[0,2,3]]]]},
                {"type":"CompositeSolid","lod":"2.1","boundaries":[[[[[0,1,2]]]],[[[[0,2,3]]]]]}]}},
            "vertices":[[0,0,0],[1,0,0],[1,1,0],[0,1,0]]}"#;
        let pick = |lod| {
            let options = ReadOptions {
                lod,
                ..ReadOptions::default()
            };
            let (model, _) = read_text(text, false, &options).unwrap();
            model.objects.into_iter().next().unwrap()
        };
        let highest = pick(LodChoice::Highest);
        assert_eq!(
            highest.lods_present,
            [
                Lod::new(1),
                Lod::parse("2.1").unwrap(),
                Lod::parse("2.2").unwrap()
            ]
        );
        assert_eq!(highest.surfaces[0].lod, Lod::parse("2.2").unwrap());
        assert_eq!(highest.surfaces[0].polygons.len(), 2);
        let one = pick(LodChoice::Exact(Lod::new(1)));
        assert_eq!(one.surfaces[0].lod, Lod::new(1));
        let composite = pick(LodChoice::Exact(Lod::parse("2.1").unwrap()));
        assert_eq!(composite.surfaces[0].polygons.len(), 2);
        assert!(pick(LodChoice::Exact(Lod::new(3))).surfaces.is_empty());
    }

    #[test]
    fn seq_features_bring_their_own_appearance_and_use_header_templates() {
        let header = r#"{"type":"CityJSON","version":"2.0","transform":{"scale":[0.5,0.5,0.5],"translate":[100,0,0]},
            "CityObjects":{},"vertices":[],"metadata":{"referenceSystem":"https://www.opengis.net/def/crs/EPSG/0/28992"},
            "geometry-templates":{"templates":[{"type":"MultiSurface","lod":"2","boundaries":[[[0,1,2]]]}],
                                  "vertices-templates":[[0,0,0],[1,0,0],[0,1,0]]}}"#
            .replace('\n', "");
        let feature = |id: &str, colour: &str| {
            format!(
                r#"{{"type":"CityJSONFeature","id":"{id}","CityObjects":{{"{id}":{{"type":"Building","geometry":[
                    {{"type":"MultiSurface","lod":"2","boundaries":[[[0,1,2]]],"material":{{"look":{{"value":0}}}}}},
                    {{"type":"GeometryInstance","template":0,"boundaries":[0],
                      "transformationMatrix":[1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]}}]}}}},
                  "vertices":[[0,0,0],[2,0,0],[0,2,0]],
                  "appearance":{{"materials":[{{"diffuseColor":{colour}}}]}}}}"#
            )
            .replace('\n', "")
        };
        let text = format!(
            "{header}\n{}\n{}\n{}\n",
            feature("a", "[1,0,0]"),
            feature("b", "[0,1,0]"),
            feature("c", "[1,0,0]")
        );
        let (model, report) = read_text(text.as_bytes(), true, &ReadOptions::default()).unwrap();
        assert_eq!(model.header.as_ref().unwrap().crs.epsg, Some(28992));
        assert_eq!(model.objects.len(), 3);
        // equal materials of different features share one index
        assert_eq!(model.materials.len(), 2);
        let material = |o: &CityObject| o.surfaces[0].polygons[0].material;
        assert_eq!(material(&model.objects[0]), material(&model.objects[2]));
        assert_ne!(material(&model.objects[0]), material(&model.objects[1]));
        // the instance sits at the feature's first vertex, (100, 0, 0)
        let placed: Vec<_> = model.objects[0]
            .surfaces
            .iter()
            .flat_map(|s| &s.polygons)
            .collect();
        assert_eq!(placed.len(), 2);
        assert_eq!(
            placed[1].exterior.points[1],
            glam::DVec3::new(101.0, 0.0, 0.0)
        );
        assert_eq!(
            placed[0].exterior.points[1],
            glam::DVec3::new(101.0, 0.0, 0.0)
        );
        assert_eq!(report.themes, ["look"]);
        assert!(report.diagnostics.is_empty(), "{:?}", report.diagnostics);
    }
}

mod bad_input {
    use super::*;

    #[test]
    fn malformed_json_names_line_and_column() {
        let text = b"{\"type\":\"CityJSON\",\n\"version\":\"2.0\",\n\"CityObjects\": {,}}";
        match read_text(text, false, &ReadOptions::default()) {
            Err(ReadError::Malformed { line, column, .. }) => {
                assert_eq!((line, column), (3, 17));
            }
            other => panic!("expected Malformed, got {:?}", other.map(|_| ())),
        }
        let not_utf8 = b"{\"type\":\"CityJSON\",\n\"version\":\"2\xff.0\"}";
        assert!(matches!(
            read_text(not_utf8, false, &ReadOptions::default()),
            Err(ReadError::Malformed { line: 2, .. })
        ));
    }

    const HEADER: &str = r#"{"type":"CityJSON","version":"2.0","transform":{"scale":[1,1,1],"translate":[0,0,0]},"CityObjects":{},"vertices":[]}"#;

    fn feature(id: &str) -> String {
        format!(
            r#"{{"type":"CityJSONFeature","id":"{id}","CityObjects":{{"{id}":{{"type":"Building","geometry":[{{"type":"MultiSurface","lod":"1","boundaries":[[[0,1,2]]]}}]}}}},"vertices":[[0,0,0],[1,0,0],[1,1,0]]}}"#
        )
    }

    #[test]
    fn seq_bad_line_is_reported_and_the_rest_goes_on() {
        let text = format!(
            "{HEADER}\n{}\n{{\"type\":\"CityJSONFeature\",\"CityObj\n\nÃ\n{}\n",
            feature("a"),
            feature("b")
        );
        let mut bytes = text.into_bytes();
        // a line that is not UTF-8 costs only itself
        let pos = bytes.iter().position(|&b| b == 0xc3).unwrap();
        bytes[pos] = 0xff;
        let (model, report) = read_text(&bytes, true, &ReadOptions::default()).unwrap();
        let ids: Vec<&str> = model.objects.iter().map(|o| o.id.as_str()).collect();
        assert_eq!(ids, ["a", "b"]);
        assert_eq!(model.objects[1].line, 6);
        let bad = report
            .diagnostics
            .kinds()
            .find(|(k, _)| *k == "seq-line-malformed")
            .unwrap()
            .1;
        assert_eq!(bad.count, 2);
        assert_eq!(bad.examples[0].line, Some(3));
        assert_eq!(bad.examples[1].line, Some(5));
    }

    #[test]
    fn broken_polygons_cost_only_themselves() {
        let text = br#"{"type":"CityJSON","version":"2.0",
            "transform":{"scale":[1e300,1,1],"translate":[0,0,0]},
            "CityObjects":{
              "ok":{"type":"Building","geometry":[{"type":"MultiSurface","lod":"2","boundaries":[
                [[0,1,2]], [[0,1,99]], [[0,1]], [[0,1,2],[0,1]], [], [[0,1,-1]], [[0,1,2,0]], [[0,3,1]]]}]},
              "nest":{"type":"Building","geometry":[{"type":"MultiSurface","lod":"2","boundaries":[0,1,2]},
                                                     {"type":"Solid","lod":"2","boundaries":[[[[0,1,2]]]],
                                                      "semantics":{"surfaces":[],"values":[[5]]}}]},
              "typ":{"type":5},
              "sem":{"type":"Building","geometry":[{"type":"MultiSurface","lod":"2","boundaries":[[[0,1,2]]],
                     "semantics":{"surfaces":5},"material":{"m":{"values":"x"}}}]},
              "nolod":{"type":"Building","geometry":[{"type":"MultiSurface","boundaries":[[[0,1,2]]]}]}},
            "vertices":[[0,0,0],[0,1,0],[0,0,1],[1e10,0,0]]}"#;
        let (model, report) = read_text(text, false, &ReadOptions::default()).unwrap();
        assert_well_formed(&model);
        let ok = &model.objects[0];
        // kept: the good one, the one with a bad hole (hole dropped), the closed one
        assert_eq!(ok.surfaces[0].polygons.len(), 3);
        let d = &report.diagnostics;
        assert_eq!(d.count_of("vertex-index-out-of-range"), 2);
        assert_eq!(d.count_of("ring-too-few-points"), 2);
        assert_eq!(d.count_of("hole-too-few-points"), 1);
        assert_eq!(d.count_of("coordinate-not-finite"), 1);
        assert_eq!(d.count_of("geometry-malformed"), 1);
        assert_eq!(d.count_of("semantic-index-out-of-range"), 1);
        assert_eq!(d.count_of("object-malformed"), 1);
        assert_eq!(d.count_of("lod-missing"), 1);
        // broken semantics and materials cost themselves, not the polygon
        let sem = model.objects.iter().find(|o| o.id == "sem").unwrap();
        assert_eq!(sem.surfaces[0].polygons.len(), 1);
        assert_eq!(d.count_of("values-malformed"), 2);
        let example = &d
            .kinds()
            .find(|(k, _)| *k == "vertex-index-out-of-range")
            .unwrap()
            .1
            .examples[0];
        assert_eq!(example.object.as_deref(), Some("ok"));
        assert!(example.to_string().contains("99"), "{example}");
    }
}

mod speed {
    use super::*;

    /// CPU seconds this thread has run (/proc/thread-self/schedstat): on a
    /// loaded machine it tells the reader's speed better than the clock.
    fn cpu_seconds() -> Option<f64> {
        let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
        Some(s.split_whitespace().next()?.parse::<f64>().ok()? / 1e9)
    }

    /// A measurement, not a check: `cargo test -p skylit-read --test cityjson
    /// -- --ignored --nocapture` prints how long Delft (1.4 MB) takes.
    #[test]
    #[ignore]
    fn delft_read_time() {
        let Some(path) = data("cityjson_v2.0_delft_3dfier/delft.json") else {
            return;
        };
        for _ in 0..5 {
            let wall = std::time::Instant::now();
            let cpu = cpu_seconds().unwrap_or(0.0);
            let (model, _) = read_file(&path, &ReadOptions::default());
            println!(
                "delft.json: {} objects, {} polygons in {:.1} ms wall, {:.1} ms CPU",
                model.objects.len(),
                polygon_count(&model),
                wall.elapsed().as_secs_f64() * 1e3,
                (cpu_seconds().unwrap_or(0.0) - cpu) * 1e3
            );
        }
    }

    /// Prints what each shared file reports: `cargo test -p skylit-read
    /// --test cityjson -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn shared_data_diagnostics() {
        for rel in [
            "cityjson_v1.0_zurich_subset_lod2/zurich_subset_lod2.json",
            "cityjson_v1.1_rotterdam_subset_textured/rotterdam_subset.json",
            "cityjson_v2.0_delft_3dfier/delft.json",
            "cityjsonseq_v2.0_3dbag/3dbag_b2.city.json",
            "cityjsonseq_v2.0_3dbag/3dbag_b2.city.jsonl",
        ] {
            let Some(path) = data(rel) else {
                continue;
            };
            let (_, report) = read_file(&path, &ReadOptions::default());
            println!("{rel}:");
            for (kind, summary) in report.diagnostics.kinds() {
                println!("  {kind} ({:?}): {}", summary.level, summary.count);
            }
        }
    }
}
