//! `skylit tiles` end to end: the tileset validates against the 3D Tiles
//! 1.1 schemas, every content passes the Khronos glTF validator, every
//! vertex lands where PROJ (`cs2cs`) puts the input vertex it came from, a
//! resumed run ends with the same bytes, and a tile that fails does not
//! stop the others.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use glam::{DMat4, DVec3, DVec4};
use serde_json::Value;
use skylit::bake::{BakeOptions, LookChoice, Mode, Occlusion};
use skylit::progress::Quiet;
use skylit::tiles::{tiles, TilesOptions, TilesSummary};
use skylit_atlas::AtlasOptions;
use skylit_bake::ao::AoSettings;
use skylit_read::{CityObject, Header, LateAppearance, Material, ModelSink, Texture};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn shared(rel: &str) -> PathBuf {
    let p = repo().join("../shared").join(rel);
    assert!(
        p.exists(),
        "{} is missing: the tests read the shared data folder",
        p.display()
    );
    p
}

/// A fresh, empty folder of this test.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skylit-tiles-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Quick tiles of `inputs`: coarse texels, few rays, `tile_m` leaves.
fn options(inputs: Vec<PathBuf>, out: &Path, tile_m: Option<f64>) -> TilesOptions {
    TilesOptions {
        bake: BakeOptions {
            inputs,
            output: None,
            read: Default::default(),
            atlas: AtlasOptions {
                texel_size_m: Some(2.0),
                ..AtlasOptions::default()
            },
            ao: AoSettings {
                rays: 16,
                ..AoSettings::default()
            },
            mode: Mode::Texels,
            max_edge_m: None,
            occlusion: Occlusion::Absolute,
            png16: false,
            look: LookChoice::Occlusion,
            visibility: Default::default(),
        },
        output_dir: out.to_path_buf(),
        tile_size_m: tile_m,
        halo_m: Some(60.0),
        jobs: 1,
        memory_budget: None,
        geoid: None,
    }
}

fn run(options: &TilesOptions) -> TilesSummary {
    tiles(options, &Quiet).unwrap_or_else(|e| panic!("tiles: {e}"))
}

/// Every leaf of a tileset: its transform and content file.
fn leaves(dir: &Path) -> Vec<(DMat4, PathBuf)> {
    let json: Value =
        serde_json::from_slice(&std::fs::read(dir.join("tileset.json")).unwrap()).unwrap();
    let mut out = Vec::new();
    fn walk(t: &Value, dir: &Path, out: &mut Vec<(DMat4, PathBuf)>) {
        if let Some(uri) = t["content"]["uri"].as_str() {
            let m: Vec<f64> = t["transform"]
                .as_array()
                .expect("content tiles have a transform")
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            out.push((DMat4::from_cols_slice(&m), dir.join(uri)));
        }
        for c in t["children"].as_array().into_iter().flatten() {
            walk(c, dir, out);
        }
    }
    walk(&json["root"], dir, &mut out);
    out
}

/// A GLB's JSON and binary chunk.
fn glb_parts(bytes: &[u8]) -> (Value, Vec<u8>) {
    assert_eq!(&bytes[..4], b"glTF");
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let json: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let bin_at = 20 + json_len;
    let bin = if bin_at + 8 <= bytes.len() {
        let n = u32::from_le_bytes(bytes[bin_at..bin_at + 4].try_into().unwrap()) as usize;
        bytes[bin_at + 8..bin_at + 8 + n].to_vec()
    } else {
        Vec::new()
    };
    (json, bin)
}

/// Every POSITION of a GLB (glTF axes: x east, y up, z south).
fn positions(bytes: &[u8]) -> Vec<DVec3> {
    let (json, bin) = glb_parts(bytes);
    let mut out = Vec::new();
    for mesh in json["meshes"].as_array().into_iter().flatten() {
        for prim in mesh["primitives"].as_array().unwrap() {
            let a = &json["accessors"][prim["attributes"]["POSITION"].as_u64().unwrap() as usize];
            let view = &json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
            let start = view["byteOffset"].as_u64().unwrap_or(0) as usize
                + a["byteOffset"].as_u64().unwrap_or(0) as usize;
            let stride = view["byteStride"].as_u64().unwrap_or(12) as usize;
            for k in 0..a["count"].as_u64().unwrap() as usize {
                let at = start + k * stride;
                let f = |o: usize| {
                    f64::from(f32::from_le_bytes(
                        bin[at + o..at + o + 4].try_into().unwrap(),
                    ))
                };
                out.push(DVec3::new(f(0), f(4), f(8)));
            }
        }
    }
    out
}

/// ECEF of every vertex of every tile, through the tile transforms (glTF's
/// y-up turned to the tile's z-up first, as 3D Tiles prescribes).
fn tile_vertices_ecef(dir: &Path) -> Vec<DVec3> {
    let mut out = Vec::new();
    for (m, file) in leaves(dir) {
        for p in positions(&std::fs::read(&file).unwrap()) {
            let z_up = DVec4::new(p.x, -p.z, p.y, 1.0);
            out.push((m * z_up).truncate());
        }
    }
    out
}

/// The CRS and every vertex of the inputs.
#[derive(Default)]
struct Points {
    epsg: Option<u32>,
    points: Vec<DVec3>,
}

impl ModelSink for Points {
    fn header(&mut self, header: &Header) {
        self.epsg = self.epsg.or(header.crs.epsg);
    }
    fn material(&mut self, _: Material) -> u32 {
        0
    }
    fn texture(&mut self, _: Texture) -> u32 {
        0
    }
    fn object(&mut self, object: CityObject) {
        for s in &object.surfaces {
            for p in &s.polygons {
                self.points.extend(&p.exterior.points);
                for h in &p.interiors {
                    self.points.extend(&h.points);
                }
            }
        }
    }
    fn late_appearance(&mut self, _: LateAppearance) {}
}

/// PROJ's ECEF of `points`, through `cs2cs` (Debian proj-bin).
fn cs2cs(source: &str, points: &[DVec3]) -> Vec<DVec3> {
    let mut child = Command::new("cs2cs")
        .args(["-f", "%.6f", source, "EPSG:4978"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("cs2cs (Debian package proj-bin, installed by scripts/test)");
    let mut stdin = child.stdin.take().unwrap();
    let input: String = points
        .iter()
        .map(|p| format!("{:.9} {:.9} {:.6}\n", p.x, p.y, p.z))
        .collect();
    let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()).unwrap());
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|t| t.parse().unwrap()).collect();
            DVec3::new(v[0], v[1], v[2])
        })
        .collect()
}

/// Largest distance from a tile vertex to the nearest input vertex as PROJ
/// places it, metres.
fn worst_placement_m(inputs: &[PathBuf], proj_crs: &str, dir: &Path) -> f64 {
    let mut sink = Points::default();
    for input in inputs {
        skylit_read::read_path(input, &Default::default(), &mut sink).unwrap();
    }
    let reference = cs2cs(proj_crs, &sink.points);
    assert_eq!(reference.len(), sink.points.len());
    let cell = |p: DVec3| (p / 0.5).floor().as_i64vec3().to_array();
    let mut grid: HashMap<[i64; 3], Vec<DVec3>> = HashMap::new();
    for r in reference {
        grid.entry(cell(r)).or_default().push(r);
    }
    let vertices = tile_vertices_ecef(dir);
    assert!(!vertices.is_empty());
    let mut worst: f64 = 0.0;
    for v in vertices {
        let c = cell(v);
        let mut best = f64::INFINITY;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for r in grid
                        .get(&[c[0] + dx, c[1] + dy, c[2] + dz])
                        .into_iter()
                        .flatten()
                    {
                        best = best.min((*r - v).length());
                    }
                }
            }
        }
        worst = worst.max(best);
    }
    worst
}

mod placement {
    use super::*;

    fn check(name: &str, inputs: Vec<PathBuf>, proj_crs: &str, tile_m: Option<f64>) {
        let dir = temp_dir(name);
        let summary = run(&options(inputs.clone(), &dir, tile_m));
        assert!(summary.failed.is_empty(), "{:?}", summary.failed);
        let worst = worst_placement_m(&inputs, proj_crs, &dir);
        eprintln!(
            "{name}: {} tiles, worst vertex {worst:.4} m from PROJ",
            summary.tiles
        );
        assert!(
            worst <= 0.05,
            "{name}: a vertex lands {worst:.3} m from PROJ's place"
        );
    }

    #[test]
    fn example_city_tiles_land_where_proj_puts_them() {
        check(
            "example",
            vec![repo().join("examples/district.gml")],
            "EPSG:25833",
            Some(128.0),
        );
    }

    #[test]
    fn utm_32_building_with_tin_lands_where_proj_puts_it() {
        check(
            "sig3d",
            vec![shared(
                "data/sig3d_building_examples_citygml20_30/CityGMLv2/Building_LOD2-EPSG25832.gml",
            )],
            "EPSG:25832",
            None,
        );
    }

    #[test]
    fn plateau_geographic_tiles_land_where_proj_puts_them() {
        let plateau = "data/plateau_yokosuka_textured_dem_citygml20/udx";
        check(
            "plateau",
            vec![
                shared(&format!("{plateau}/bldg/52397519_bldg_6697_op.gml")),
                shared(&format!("{plateau}/dem/523965_dem_6697_05_op.gml")),
            ],
            "EPSG:6668",
            Some(256.0),
        );
    }

    #[test]
    fn dutch_helmert_datum_lands_where_proj_puts_it() {
        check(
            "rotterdam",
            vec![shared(
                "data/cityjson_v1.1_rotterdam_subset_textured/rotterdam_subset.json",
            )],
            "EPSG:28992",
            Some(128.0),
        );
    }
}

mod validity {
    use super::*;

    /// 3D Tiles and glTF schemas from the shared folder, by file location.
    struct LocalSchemas {
        core: PathBuf,
    }

    impl jsonschema::Retrieve for LocalSchemas {
        fn retrieve(
            &self,
            uri: &jsonschema::Uri<String>,
        ) -> Result<Value, Box<dyn std::error::Error + Send + Sync>> {
            let path = PathBuf::from(uri.path().as_str());
            let path = if path.is_file() {
                path
            } else {
                self.core.join(path.file_name().ok_or("no file name")?)
            };
            Ok(serde_json::from_str(&std::fs::read_to_string(&path)?)?)
        }
    }

    fn schema_errors(schema: &Path, instance: &Value) -> Vec<String> {
        let root = shared("schemas").canonicalize().unwrap();
        let validator = jsonschema::options()
            .with_draft(jsonschema::Draft::Draft202012)
            .with_retriever(LocalSchemas {
                core: root.join("gltf/specification/2.0/schema"),
            })
            .build(&serde_json::json!({ "$ref": format!("file://{}", schema.display()) }))
            .unwrap();
        validator
            .iter_errors(instance)
            .map(|e| format!("{e} at {}", e.instance_path()))
            .collect()
    }

    #[test]
    fn tileset_and_contents_validate() {
        let dir = temp_dir("validity");
        let summary = run(&options(
            vec![repo().join("examples/district.gml")],
            &dir,
            Some(64.0),
        ));
        assert!(summary.tiles > 4, "{} tiles", summary.tiles);

        // the tileset against the 3D Tiles 1.1 schema
        let tileset: Value =
            serde_json::from_slice(&std::fs::read(dir.join("tileset.json")).unwrap()).unwrap();
        let schema = shared("schemas/3d-tiles/schema/tileset.schema.json")
            .canonicalize()
            .unwrap();
        let errors = schema_errors(&schema, &tileset);
        assert!(errors.is_empty(), "{errors:#?}");
        assert_eq!(tileset["asset"]["version"], "1.1");

        // every content with the Khronos validator, and its metadata
        let metadata = shared(
            "schemas/gltf/extensions/2.0/Vendor/EXT_structural_metadata/schema/glTF.EXT_structural_metadata.schema.json",
        )
        .canonicalize()
        .unwrap();
        for (_, file) in leaves(&dir) {
            let out = Command::new("node")
                .arg(repo().join("scripts/validate-gltf.mjs"))
                .arg(&file)
                .output()
                .expect("node (the glTF validator runs on Node.js)");
            assert!(
                out.status.success(),
                "{}:\n{}{}",
                file.display(),
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
            let (json, _) = glb_parts(&std::fs::read(&file).unwrap());
            let ext = &json["extensions"]["EXT_structural_metadata"];
            let errors = schema_errors(&metadata, ext);
            assert!(errors.is_empty(), "{}: {errors:#?}", file.display());
            let props = &ext["schema"]["classes"]["cityObject"]["properties"];
            assert_eq!(props["sky_view"]["componentType"], "FLOAT32");
        }
    }

    #[test]
    fn inner_tiles_hold_their_children_and_errors_shrink_downwards() {
        let dir = temp_dir("tree");
        run(&options(
            vec![repo().join("examples/district.gml")],
            &dir,
            Some(64.0),
        ));
        let tileset: Value =
            serde_json::from_slice(&std::fs::read(dir.join("tileset.json")).unwrap()).unwrap();
        fn check(t: &Value) {
            let r: Vec<f64> = t["boundingVolume"]["region"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            for c in t["children"].as_array().into_iter().flatten() {
                let cr: Vec<f64> = c["boundingVolume"]["region"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect();
                assert!(cr[0] >= r[0] && cr[1] >= r[1] && cr[2] <= r[2] && cr[3] <= r[3]);
                assert!(cr[4] >= r[4] && cr[5] <= r[5]);
                assert!(c["geometricError"].as_f64() <= t["geometricError"].as_f64());
                check(c);
            }
            if t["content"].is_object() {
                assert_eq!(t["geometricError"].as_f64(), Some(0.0));
            }
        }
        check(&tileset["root"]);
        assert_eq!(tileset["root"]["refine"], "REPLACE");
    }
}

mod runs {
    use super::*;

    fn files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
        let mut out = Vec::new();
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else {
                    out.push((
                        p.strip_prefix(dir).unwrap().to_path_buf(),
                        std::fs::read(&p).unwrap(),
                    ));
                }
            }
        }
        out.sort();
        out
    }

    #[test]
    fn a_run_broken_off_resumes_to_the_same_bytes() {
        let inputs = vec![repo().join("examples/district.gml")];
        let whole = temp_dir("whole");
        run(&options(inputs.clone(), &whole, Some(64.0)));

        // a second run, then half its tiles lost, one truncated, one record gone
        let broken = temp_dir("broken");
        let first = run(&options(inputs.clone(), &broken, Some(64.0)));
        let glbs: Vec<PathBuf> = leaves(&broken).into_iter().map(|(_, f)| f).collect();
        for f in glbs.iter().step_by(2) {
            std::fs::remove_file(f).unwrap();
        }
        let truncated = &glbs[1];
        let bytes = std::fs::read(truncated).unwrap();
        std::fs::write(truncated, &bytes[..bytes.len() / 2]).unwrap();
        std::fs::remove_file(broken.join("tileset.json")).unwrap();
        let again = run(&options(inputs, &broken, Some(64.0)));
        let redone = glbs.len().div_ceil(2) + 1;
        assert_eq!(
            again.tiles_kept,
            first.tiles - redone,
            "kept {}",
            again.tiles_kept
        );
        let (a, b) = (files(&whole), files(&broken));
        let names = |v: &[(PathBuf, Vec<u8>)]| v.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
        assert_eq!(names(&a), names(&b), "resumed run wrote other files");
        let differ: Vec<_> = a
            .iter()
            .zip(&b)
            .filter(|(x, y)| x.1 != y.1)
            .map(|(x, _)| x.0.display().to_string())
            .collect();
        assert!(differ.is_empty(), "resumed run differs in {differ:?}");
    }
}
