//! `skylit check`: the generated example town (examples/misplaced.city.json,
//! scripts/make_check_example.py) gives exactly the findings it was built
//! with; the light is brighter at floating feet; the report matches its
//! schema and the GeoJSON RFC 7946 (and GDAL's reader); every shared dataset
//! runs, with its counts pinned.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use skylit::check::{check, CheckOptions, CheckResult, FindingKind};
use skylit::progress::Quiet;

use super::common::*;

/// The example town of misplaced buildings.
fn town() -> PathBuf {
    repo().join("examples/misplaced.city.json")
}

fn run(models: Vec<PathBuf>) -> CheckResult {
    check(&CheckOptions::new(models), &Quiet).unwrap()
}

/// (id, kind) of every finding, sorted.
fn kinds(r: &CheckResult) -> Vec<(String, FindingKind)> {
    let mut v: Vec<_> = r
        .report
        .findings
        .iter()
        .map(|f| (f.id.clone(), f.kind))
        .collect();
    v.sort();
    v
}

fn finding<'a>(r: &'a CheckResult, id: &str, kind: FindingKind) -> &'a skylit::check::Finding {
    r.report
        .findings
        .iter()
        .find(|f| f.id == id && f.kind == kind)
        .unwrap_or_else(|| panic!("no {kind} finding for {id}"))
}

/// What the generator built (scripts/make_check_example.py, BUILDINGS).
const GAPS: [(&str, FindingKind, f64); 5] = [
    ("float-0.5", FindingKind::Floating, 0.5),
    ("float-1.5", FindingKind::Floating, 1.5),
    ("float-4", FindingKind::Floating, 4.0),
    ("sunk-1", FindingKind::Sunk, -1.0),
    ("two-parts-annex", FindingKind::Floating, 0.8),
];

#[test]
fn misplaced_town_gives_exactly_the_findings_it_was_built_with() {
    let r = run(vec![town()]);
    let mut expected: Vec<(String, FindingKind)> = GAPS
        .iter()
        .map(|(id, k, _)| (id.to_string(), *k))
        .chain(
            [
                ("off-terrain", FindingKind::NoTerrain),
                ("far-away", FindingKind::NoTerrain),
                ("far-away", FindingKind::FarOutside),
                ("overlap-b", FindingKind::Intersecting),
                ("copy-b", FindingKind::Duplicate),
            ]
            .map(|(id, k)| (id.to_string(), k)),
        )
        .collect();
    expected.sort();
    assert_eq!(kinds(&r), expected, "no false alarm, nothing missed");

    // the gaps, to the centimetre (built exactly; the check is exact)
    for (id, kind, gap) in GAPS {
        let f = finding(&r, id, kind);
        let got = f.gap_m.unwrap();
        assert!((got - gap).abs() <= 0.05, "{id}: gap {got}, built {gap}");
        let (base, terrain) = (f.base_z.unwrap(), f.terrain_z.unwrap());
        assert!(
            (terrain + got - base).abs() < 1e-6,
            "{id}: base {base} = terrain {terrain} + gap"
        );
    }
    // the floating part is reported with its parent; the building of two
    // parts is checked through them
    assert_eq!(
        finding(&r, "two-parts-annex", FindingKind::Floating)
            .parent
            .as_deref(),
        Some("two-parts")
    );
    let c = &r.report.counts;
    assert_eq!((c.buildings, c.checked, c.without_geometry), (19, 18, 1));
    assert_eq!(c.well_placed, 11);
    assert_eq!((c.floating, c.sunk, c.no_terrain), (4, 1, 2));
    assert_eq!((c.intersecting, c.duplicate, c.far_outside), (1, 1, 1));

    // the extras say with what and by how much
    let i = finding(&r, "overlap-b", FindingKind::Intersecting);
    assert_eq!(i.other.as_ref().unwrap().id, "overlap-a");
    assert!((i.overlap_m2.unwrap() - 48.0).abs() < 1e-3, "{i:?}");
    let d = finding(&r, "copy-b", FindingKind::Duplicate);
    assert_eq!(d.other.as_ref().unwrap().id, "copy-a");
    let far = finding(&r, "far-away", FindingKind::FarOutside);
    // 20 km east, the declared extent ends at 280 m
    assert!((far.distance_m.unwrap() - 19_720.0).abs() < 1.0, "{far:?}");

    // where: the footprint's centre at the base, in the input CRS
    let f = finding(&r, "float-4", FindingKind::Floating);
    assert_eq!(f.location, [392_198.0, 5_821_056.0, f.base_z.unwrap()]);
    assert_eq!(f.footprint_area_m2, Some(192.0));
    assert_eq!(f.low_point.unwrap()[..2], [392_190.0, 5_821_050.0]);
    assert_eq!(f.line, None, "CityJSON documents have no useful lines");
}

#[test]
fn floating_feet_are_lighter_than_their_neighbours_feet() {
    let r = run(vec![town()]);
    // the annex's gap shows only in the corner against its main part, the
    // 0.5 m one only a little: the three floating buildings are compared
    for id in ["float-4", "float-1.5", "float-0.5"] {
        let l = finding(&r, id, FindingKind::Floating)
            .light
            .clone()
            .unwrap();
        let (foot, near) = (l.foot.unwrap(), l.neighbours.unwrap());
        assert!(l.foot_points >= 8 && l.neighbour_count == 5, "{id}: {l:?}");
        assert!(
            foot > near + 0.05,
            "{id}: sky light at the foot {foot}, neighbours {near}"
        );
    }
    let big = finding(&r, "float-4", FindingKind::Floating)
        .light
        .clone()
        .unwrap();
    assert!(
        big.foot.unwrap() > big.neighbours.unwrap() + 0.15,
        "{big:?}"
    );
    // no light without flagged buildings, and none when not asked for
    let quiet = check(
        &CheckOptions {
            light_rays: None,
            ..CheckOptions::new(vec![town()])
        },
        &Quiet,
    )
    .unwrap();
    assert!(quiet.report.findings.iter().all(|f| f.light.is_none()));
    assert_eq!(quiet.rays, 0);
}

#[test]
fn terrain_in_another_file_and_no_terrain_at_all() {
    // the town split into its buildings and its terrain: the same findings
    let dir = temp_dir("check-split");
    let mut doc: Value = serde_json::from_str(&std::fs::read_to_string(town()).unwrap()).unwrap();
    let terrain = doc["CityObjects"]
        .as_object_mut()
        .unwrap()
        .remove("terrain")
        .unwrap();
    let buildings = dir.join("buildings.city.json");
    std::fs::write(&buildings, doc.to_string()).unwrap();
    let mut tin = doc.clone();
    tin["CityObjects"] = serde_json::json!({ "terrain": terrain });
    let terrain_file = dir.join("terrain.city.json");
    std::fs::write(&terrain_file, tin.to_string()).unwrap();
    let whole = run(vec![town()]);
    let split = run(vec![buildings.clone(), terrain_file]);
    assert_eq!(kinds(&split), kinds(&whole));

    // buildings alone: ground contact is not checked, the extras are
    let alone = run(vec![buildings]);
    assert!(!alone.report.terrain.contact_checked);
    let mut k: Vec<FindingKind> = alone.report.findings.iter().map(|f| f.kind).collect();
    k.sort();
    assert_eq!(
        k,
        [
            FindingKind::Intersecting,
            FindingKind::Duplicate,
            FindingKind::FarOutside
        ]
    );
    assert!(alone.summary().contains("ground contact not checked"));
}

#[test]
fn bad_options_are_refused() {
    for tolerance_m in [-0.1, f64::NAN] {
        let e = check(
            &CheckOptions {
                tolerance_m,
                ..CheckOptions::new(vec![town()])
            },
            &Quiet,
        )
        .unwrap_err();
        assert!(e.to_string().contains("--tolerance"), "{e}");
    }
    let e = check(
        &CheckOptions::new(vec![PathBuf::from("no/such.gml")]),
        &Quiet,
    )
    .unwrap_err();
    assert!(e.to_string().contains("no/such.gml"), "{e}");
}

/// The committed schema of the report.
fn schema() -> jsonschema::Validator {
    let path = repo().join("docs/schemas/check-report.schema.json");
    let schema: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    jsonschema::options()
        .with_draft(jsonschema::Draft::Draft202012)
        .build(&schema)
        .expect("the schema builds")
}

fn schema_errors(validator: &jsonschema::Validator, report: &Value) -> Vec<String> {
    validator
        .iter_errors(report)
        .map(|e| format!("{e} at {}", e.instance_path()))
        .collect()
}

#[test]
fn report_matches_its_schema_and_is_deterministic() {
    let validator = schema();
    let r = run(vec![town()]);
    let json = serde_json::to_value(&r.report).unwrap();
    let errors = schema_errors(&validator, &json);
    assert!(errors.is_empty(), "{errors:#?}");
    // the same bytes every time
    let again = run(vec![town()]);
    assert_eq!(
        serde_json::to_string(&r.report).unwrap(),
        serde_json::to_string(&again.report).unwrap()
    );
    // the schema is strict: a misspelt key or a wrong kind fails it
    let mut bad = json.clone();
    bad["findings"][0]["gap"] = Value::from(1.0);
    assert!(!schema_errors(&validator, &bad).is_empty());
    let mut bad = json.clone();
    bad["findings"][0]["kind"] = Value::from("hovering");
    assert!(!schema_errors(&validator, &bad).is_empty());
    // and the report reads back as the library's type
    let back: skylit::check::Report = serde_json::from_value(json).unwrap();
    assert_eq!(back, r.report);
}

/// Twice the signed area of a GeoJSON ring (closed).
fn ring_area(ring: &[Value]) -> f64 {
    let p: Vec<(f64, f64)> = ring
        .iter()
        .map(|q| (q[0].as_f64().unwrap(), q[1].as_f64().unwrap()))
        .collect();
    p.windows(2)
        .map(|w| w[0].0 * w[1].1 - w[1].0 * w[0].1)
        .sum()
}

/// Checks the RFC 7946 structure the check writes: a FeatureCollection of
/// Features with MultiPolygon or Point geometry and object properties;
/// positions of 2 numbers; rings closed, of 4 positions or more, exteriors
/// counter-clockwise and holes clockwise (§3.1.6).
fn assert_rfc7946(doc: &Value) {
    assert_eq!(doc["type"], "FeatureCollection");
    let position = |p: &Value| {
        let a = p.as_array().expect("a position is an array");
        assert!(a.len() == 2 && a.iter().all(Value::is_f64), "position {p}");
    };
    for f in doc["features"].as_array().expect("features") {
        assert_eq!(f["type"], "Feature");
        assert!(f["properties"].is_object());
        let g = &f["geometry"];
        match g["type"].as_str() {
            Some("Point") => position(&g["coordinates"]),
            Some("MultiPolygon") => {
                let polys = g["coordinates"].as_array().unwrap();
                assert!(!polys.is_empty());
                for poly in polys {
                    for (k, ring) in poly.as_array().unwrap().iter().enumerate() {
                        let ring = ring.as_array().unwrap();
                        assert!(ring.len() >= 4, "a linear ring has 4 positions or more");
                        ring.iter().for_each(position);
                        assert_eq!(ring.first(), ring.last(), "rings are closed");
                        let area = ring_area(ring);
                        assert!(
                            if k == 0 { area > 0.0 } else { area < 0.0 },
                            "ring {k} winds {area}"
                        );
                    }
                }
            }
            other => panic!("geometry {other:?}"),
        }
    }
}

#[test]
fn geojson_follows_rfc_7946_and_names_its_crs() {
    let r = run(vec![town()]);
    let doc = serde_json::to_value(r.geojson()).unwrap();
    assert_rfc7946(&doc);
    let features = doc["features"].as_array().unwrap();
    assert_eq!(features.len(), r.report.findings.len());
    assert_eq!(
        doc["crs"]["properties"]["name"],
        "urn:ogc:def:crs:EPSG::25833"
    );
    // float-4's footprint is its box, in the input CRS
    let f = features
        .iter()
        .find(|f| f["properties"]["id"] == "float-4")
        .unwrap();
    assert_eq!(f["properties"]["kind"], "floating");
    assert_eq!(f["properties"]["gap_m"], 4.0);
    let ring = f["geometry"]["coordinates"][0][0].as_array().unwrap();
    let mut corners: Vec<(f64, f64)> = ring[..4]
        .iter()
        .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect();
    corners.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(
        corners,
        [
            (392_190.0, 5_821_050.0),
            (392_190.0, 5_821_062.0),
            (392_206.0, 5_821_050.0),
            (392_206.0, 5_821_062.0)
        ]
    );
    // the building 20 km away is a point
    assert!(features.iter().any(|f| f["geometry"]["type"] == "Point"));
}

/// `ogrinfo` (Debian gdal-bin) summary of a file, or a failure naming the
/// install step.
fn ogrinfo(path: &Path) -> String {
    let out = Command::new("ogrinfo")
        .args(["-ro", "-al", "-so"])
        .arg(path)
        .output()
        .unwrap_or_else(|e| panic!("ogrinfo: {e}; run scripts/test (it installs gdal-bin)"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn geojson_opens_in_gdal() {
    let dir = temp_dir("check-gdal");
    let r = run(vec![town()]);
    let path = dir.join("town.geojson");
    std::fs::write(&path, serde_json::to_string_pretty(&r.geojson()).unwrap()).unwrap();
    let info = ogrinfo(&path);
    let n = r.report.findings.len();
    assert!(info.contains(&format!("Feature Count: {n}")), "{info}");
    assert!(
        info.contains("ID[\"EPSG\",25833]"),
        "GDAL reads the CRS: {info}"
    );
    for field in ["gap_m: Real", "kind: String", "foot_light: Real"] {
        assert!(info.contains(field), "{field}: {info}");
    }

    // a geographic input (PLATEAU, JGD2011): longitude first
    let Some(bldg) =
        data("plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml")
    else {
        return;
    };
    let dem =
        data("plateau_yokosuka_textured_dem_citygml20/udx/dem/523965_dem_6697_05_op.gml").unwrap();
    let r = run(vec![bldg, dem]);
    let doc = serde_json::to_value(r.geojson()).unwrap();
    assert_rfc7946(&doc);
    let p = &doc["features"][0]["geometry"]["coordinates"][0][0][0];
    let (lon, lat) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
    assert!(
        (139.0..140.0).contains(&lon) && (35.0..36.0).contains(&lat),
        "{p}"
    );
    let path = dir.join("plateau.geojson");
    std::fs::write(&path, serde_json::to_string(&doc).unwrap()).unwrap();
    let info = ogrinfo(&path);
    assert!(
        info.contains(&format!("Feature Count: {}", r.report.findings.len())),
        "{info}"
    );
}

/// A shared dataset, its files, and what the check finds in it: counts of
/// (checked, well placed, floating, sunk, no-terrain, intersecting,
/// duplicate, far outside), and whether it has terrain.
struct Dataset {
    files: &'static [&'static str],
    counts: [usize; 8],
    terrain: bool,
}

const DATASETS: &[Dataset] = &[
    Dataset {
        // 3dfier: LoD1 on land use, roads and water with the buildings cut out
        files: &["cityjson_v2.0_delft_3dfier/delft.json"],
        counts: [160, 159, 1, 0, 0, 0, 0, 0],
        terrain: true,
    },
    Dataset {
        // buildings and a DEM tile from elsewhere: none lies on it
        files: &[
            "plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml",
            "plateau_yokosuka_textured_dem_citygml20/udx/dem/523965_dem_6697_05_op.gml",
        ],
        counts: [14, 0, 0, 0, 14, 0, 0, 0],
        terrain: true,
    },
    Dataset {
        files: &["cityjson_v1.0_zurich_subset_lod2/zurich_subset_lod2.json"],
        counts: [161, 0, 0, 0, 0, 0, 0, 0],
        terrain: false,
    },
    Dataset {
        files: &["cityjson_v1.1_rotterdam_subset_textured/rotterdam_subset.json"],
        counts: [16, 0, 0, 0, 0, 0, 0, 0],
        terrain: false,
    },
    Dataset {
        files: &["cityjsonseq_v2.0_3dbag/3dbag_b2.city.json"],
        counts: [2, 0, 0, 0, 0, 0, 0, 0],
        terrain: false,
    },
    Dataset {
        files: &["cityjsonseq_v2.0_3dbag/3dbag_b2.city.jsonl"],
        counts: [2, 0, 0, 0, 0, 0, 0, 0],
        terrain: false,
    },
    Dataset {
        files: &["london_lod2_citygml20/London_LOD2.gml"],
        counts: [425, 0, 0, 0, 0, 0, 0, 0],
        terrain: false,
    },
    Dataset {
        files: &["nrw_lod2_tile_citygml10/LoD2_32_334_5730_1_NW.gml"],
        counts: [165, 0, 0, 0, 0, 0, 0, 0],
        terrain: false,
    },
    Dataset {
        files: &["ogc_citygml30_buildings/BuildingUnits_Storeys_xlink.gml"],
        counts: [1, 0, 0, 0, 0, 0, 0, 0],
        terrain: false,
    },
    Dataset {
        files: &["ogc_citygml30_buildings/Building_CityGML3.0_LOD2_with_several_attributes.gml"],
        counts: [1, 0, 0, 0, 0, 0, 0, 0],
        terrain: false,
    },
    Dataset {
        files: &[
            "ogc_citygml30_buildings/Opera-Lyon_CityGML3.0_LOD2_with_xAL3_FullyStructured.gml",
        ],
        counts: [1, 0, 0, 0, 0, 0, 0, 0],
        terrain: false,
    },
];

/// The SIG3D examples: one building (two with the garage) on its terrain.
const SIG3D: &[&str] = &[
    "CityGMLv2/Building_LOD0-EPSG25832.gml",
    "CityGMLv2/Building_LOD1-EPSG25832.gml",
    "CityGMLv2/Building_LOD1-LocalEngineeringCRS.gml",
    "CityGMLv2/Building_LOD2-EPSG25832.gml",
    "CityGMLv2/Building_LOD3-EPSG25832.gml",
    "CityGMLv2/Building_LOD4-EPSG25832.gml",
    "CityGMLv2/Building_and_garage_LOD2-EPSG25832.gml",
    "CityGMLv3/Building_LOD0-EPSG25832.gml",
    "CityGMLv3/Building_LOD1-EPSG25832.gml",
    "CityGMLv3/Building_LOD1-LocalEngineeringCRS.gml",
    "CityGMLv3/Building_LOD2-EPSG25832.gml",
    "CityGMLv3/Building_LOD3-EPSG25832.gml",
    "CityGMLv3/Building_and_garage_LOD2-EPSG25832.gml",
];

fn counts(r: &CheckResult) -> [usize; 8] {
    let c = &r.report.counts;
    [
        c.checked,
        c.well_placed,
        c.floating,
        c.sunk,
        c.no_terrain,
        c.intersecting,
        c.duplicate,
        c.far_outside,
    ]
}

#[test]
fn every_shared_dataset_runs_with_its_findings() {
    let validator = schema();
    let mut cases: Vec<(Vec<PathBuf>, [usize; 8], bool)> = Vec::new();
    for d in DATASETS {
        let files: Option<Vec<PathBuf>> = d.files.iter().map(|f| data(f)).collect();
        cases.extend(files.map(|f| (f, d.counts, d.terrain)));
    }
    for f in SIG3D {
        let garage = f.contains("garage");
        let n = if garage { 2 } else { 1 };
        if let Some(p) = data(&format!("sig3d_building_examples_citygml20_30/{f}")) {
            cases.push((vec![p], [n, n, 0, 0, 0, 0, 0, 0], true));
        }
    }
    // the bench city: terrain with the footprints cut out, all well placed
    if let Some(bench) = skylit_testkit::bench_city() {
        cases.push((vec![bench], [1000, 1000, 0, 0, 0, 0, 0, 0], true));
    }
    for (files, expected, terrain) in cases {
        let r = run(files.clone());
        assert_eq!(counts(&r), expected, "{files:?}:\n{}", r.summary());
        assert_eq!(r.report.terrain.contact_checked, terrain, "{files:?}");
        let errors = schema_errors(&validator, &serde_json::to_value(&r.report).unwrap());
        assert!(errors.is_empty(), "{files:?}: {errors:#?}");
        assert_rfc7946(&serde_json::to_value(r.geojson()).unwrap());
    }
}

#[test]
fn delft_floating_building_is_the_one_seen_in_the_picture() {
    let Some(delft) = data("cityjson_v2.0_delft_3dfier/delft.json") else {
        return;
    };
    let r = run(vec![delft]);
    let f = finding(
        &r,
        "b31be22a3-00ba-11e6-b420-2bdcc4ab5d7f",
        FindingKind::Floating,
    );
    // its flat base at 0.30 m; the land use dips to -0.34 m at its west corner
    assert_eq!(
        (f.gap_m, f.base_z, f.terrain_z),
        (Some(0.64), Some(0.3), Some(-0.34))
    );
    assert_eq!(f.low_point.unwrap()[..2], [85_008.734, 447_525.149]);
}

#[test]
fn geojson_in_wgs84_agrees_with_proj() {
    let r = run(vec![town()]);
    let doc = serde_json::to_value(r.geojson_wgs84().unwrap()).unwrap();
    assert_rfc7946(&doc);
    assert!(doc.get("crs").is_none(), "RFC 7946: WGS 84, no crs member");
    // float-4's corners against PROJ's cs2cs (proj-bin, as crates/crs's tests)
    let f = doc["features"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["properties"]["id"] == "float-4")
        .unwrap();
    let ring = f["geometry"]["coordinates"][0][0].as_array().unwrap();
    let corners = [
        (392_190.0, 5_821_050.0),
        (392_190.0, 5_821_062.0),
        (392_206.0, 5_821_050.0),
        (392_206.0, 5_821_062.0),
    ];
    let input: String = corners.iter().map(|(x, y)| format!("{x} {y}\n")).collect();
    let mut child = Command::new("cs2cs")
        .args(["EPSG:25833", "EPSG:4326", "-f", "%.9f"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("cs2cs (Debian proj-bin); run scripts/test, it installs it");
    use std::io::Write;
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let proj: Vec<(f64, f64)> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|t| t.parse().unwrap()).collect();
            (v[1], v[0]) // lon, lat
        })
        .collect();
    assert_eq!(proj.len(), 4);
    for (lon, lat) in proj {
        let near = ring.iter().any(|p| {
            (p[0].as_f64().unwrap() - lon).abs() < 1e-7
                && (p[1].as_f64().unwrap() - lat).abs() < 1e-7
        });
        assert!(near, "PROJ's ({lon}, {lat}) is a corner of {ring:?}");
    }
    // a CRS without an EPSG code cannot be placed: a clear error
    let Some(local) = data(
        "sig3d_building_examples_citygml20_30/CityGMLv2/Building_LOD1-LocalEngineeringCRS.gml",
    ) else {
        return;
    };
    let dir = temp_dir("check-wgs84");
    let e = check(
        &CheckOptions {
            wgs84: true,
            geojson: Some(dir.join("local.geojson")),
            ..CheckOptions::new(vec![local])
        },
        &Quiet,
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("--wgs84") && e.to_string().contains("no EPSG code"),
        "{e}"
    );
}
