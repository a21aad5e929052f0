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
                sampling: skylit_sky::Sampling::PerPoint { rays: 16 },
                ..AoSettings::default()
            },
            mode: Mode::Texels,
            max_edge_m: None,
            occlusion: Occlusion::Absolute,
            png16: false,
            look: LookChoice::Occlusion,
            visibility: Default::default(),
            sun: Default::default(),
            facade: Some(Default::default()),
        },
        output_dir: out.to_path_buf(),
        tile_size_m: tile_m,
        halo_m: Some(60.0),
        jobs: 1,
        memory_budget: None,
        geoid: None,
        tiles_per_job: 1,
        recorded: serde_json::Value::Null,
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
    /// Where each exterior ring starts in `points` (and its length).
    rings: Vec<(usize, usize)>,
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
                self.rings
                    .push((self.points.len(), p.exterior.points.len()));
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

/// Largest distance from a tile vertex to the input surface as PROJ
/// places it, metres: to the nearest input vertex, or, for the corners
/// that cutting large ground polygons at tile borders makes, to the
/// polygon they were cut from (a fan of its ring's PROJ positions).
fn worst_placement_m(inputs: &[PathBuf], proj_crs: &str, dir: &Path) -> f64 {
    let mut sink = Points::default();
    for input in inputs {
        skylit_read::read_path(input, &Default::default(), &mut sink).unwrap();
    }
    let reference = cs2cs(proj_crs, &sink.points);
    assert_eq!(reference.len(), sink.points.len());

    // the input's triangles in ECEF, in 10 m cells of their boxes
    const CELL: f64 = 10.0;
    let cell = |p: DVec3| (p / CELL).floor().as_i64vec3().to_array();
    let mut triangles: Vec<[DVec3; 3]> = Vec::new();
    for &(start, n) in &sink.rings {
        for k in 1..n.saturating_sub(1) {
            triangles.push([
                reference[start],
                reference[start + k],
                reference[start + k + 1],
            ]);
        }
    }
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    for (t, tri) in triangles.iter().enumerate() {
        let lo = cell(tri[0].min(tri[1]).min(tri[2]) - DVec3::splat(0.1));
        let hi = cell(tri[0].max(tri[1]).max(tri[2]) + DVec3::splat(0.1));
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    grid.entry([x, y, z]).or_default().push(t as u32);
                }
            }
        }
    }
    let vertices = tile_vertices_ecef(dir);
    assert!(!vertices.is_empty());
    let mut worst: f64 = 0.0;
    for v in vertices {
        let best = grid
            .get(&cell(v))
            .into_iter()
            .flatten()
            .map(|&t| distance_to_triangle(v, &triangles[t as usize]))
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(best);
    }
    worst
}

/// Distance from `p` to the triangle `t` (Ericson's closest point).
fn distance_to_triangle(p: DVec3, t: &[DVec3; 3]) -> f64 {
    let [a, b, c] = *t;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (p - a).length();
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (p - b).length();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (p - (a + ab * v)).length();
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (p - c).length();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (p - (a + ac * w)).length();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (p - (b + (c - b) * w)).length();
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    (p - (a + ab * v + ac * w)).length()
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
        // the options the light was baked with, sampling included
        let recorded = &tileset["asset"]["extras"]["skylit"];
        assert_eq!(recorded["rays"], 16);
        assert_eq!(recorded["sampling"], "per-point directions");
        assert_eq!(recorded["direction_sets"], Value::Null);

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
        skylit_testkit::tree::assert_same_files(&whole, &broken, "the resumed run");
    }
}

mod agreement {
    use super::*;
    use skylit_crs::Georef;

    /// One triangle of a GLB: where it is, how large, its mean light and
    /// the object it belongs to.
    #[derive(Debug, Clone)]
    struct Lit {
        centroid_ecef: DVec3,
        /// Centroid in the GLB's own frame (east, north, up).
        centroid_local: DVec3,
        area_m2: f64,
        light: f64,
        object: String,
        kind: String,
    }

    /// A grey PNG (8 or 16 bit) as values in 0..1.
    fn grey(png_bytes: &[u8]) -> (u32, u32, Vec<f64>) {
        let mut decoder = png::Decoder::new(std::io::Cursor::new(png_bytes));
        decoder.set_transformations(png::Transformations::IDENTITY);
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        let (w, h) = (info.width, info.height);
        let values = match info.bit_depth {
            png::BitDepth::Sixteen => buf
                .chunks_exact(2)
                .map(|c| f64::from(u16::from_be_bytes([c[0], c[1]])) / 65535.0)
                .collect(),
            _ => buf.iter().map(|&b| f64::from(b) / 255.0).collect(),
        };
        (w, h, values)
    }

    fn accessor_f32(json: &Value, bin: &[u8], index: u64, width: usize) -> Vec<Vec<f64>> {
        let a = &json["accessors"][index as usize];
        let view = &json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        let start = view["byteOffset"].as_u64().unwrap_or(0) as usize
            + a["byteOffset"].as_u64().unwrap_or(0) as usize;
        let stride = view["byteStride"].as_u64().unwrap_or(4 * width as u64) as usize;
        (0..a["count"].as_u64().unwrap() as usize)
            .map(|k| {
                (0..width)
                    .map(|c| {
                        let at = start + k * stride + 4 * c;
                        f64::from(f32::from_le_bytes(bin[at..at + 4].try_into().unwrap()))
                    })
                    .collect()
            })
            .collect()
    }

    fn indices(json: &Value, bin: &[u8], index: u64) -> Vec<usize> {
        let a = &json["accessors"][index as usize];
        let view = &json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        let start = view["byteOffset"].as_u64().unwrap_or(0) as usize;
        let n = a["count"].as_u64().unwrap() as usize;
        match a["componentType"].as_u64().unwrap() {
            5123 => (0..n)
                .map(|k| {
                    u16::from_le_bytes(bin[start + 2 * k..start + 2 * k + 2].try_into().unwrap())
                        as usize
                })
                .collect(),
            _ => (0..n)
                .map(|k| {
                    u32::from_le_bytes(bin[start + 4 * k..start + 4 * k + 4].try_into().unwrap())
                        as usize
                })
                .collect(),
        }
    }

    /// Per feature row: gml_id and type, from the property table.
    fn features(json: &Value, bin: &[u8]) -> Vec<(String, String)> {
        let ext = &json["extensions"]["EXT_structural_metadata"]["propertyTables"][0];
        let count = ext["count"].as_u64().unwrap() as usize;
        let column = |name: &str| -> Vec<String> {
            let p = &ext["properties"][name];
            let view = |i: u64| {
                let v = &json["bufferViews"][i as usize];
                let s = v["byteOffset"].as_u64().unwrap_or(0) as usize;
                &bin[s..s + v["byteLength"].as_u64().unwrap() as usize]
            };
            let values = view(p["values"].as_u64().unwrap());
            let offsets = view(p["stringOffsets"].as_u64().unwrap());
            let off = |k: usize| {
                u32::from_le_bytes(offsets[4 * k..4 * k + 4].try_into().unwrap()) as usize
            };
            (0..count)
                .map(|k| String::from_utf8(values[off(k)..off(k + 1)].to_vec()).unwrap())
                .collect()
        };
        column("gml_id").into_iter().zip(column("type")).collect()
    }

    /// The lit triangles of a GLB; `to_ecef` places a POSITION (glTF axes).
    fn lit_triangles(bytes: &[u8], to_ecef: &dyn Fn(DVec3) -> DVec3) -> Vec<Lit> {
        let (json, bin) = glb_parts(bytes);
        let rows = features(&json, &bin);
        let image_bytes = |image: u64| {
            let v = &json["bufferViews"][json["images"][image as usize]["bufferView"]
                .as_u64()
                .unwrap() as usize];
            let s = v["byteOffset"].as_u64().unwrap_or(0) as usize;
            bin[s..s + v["byteLength"].as_u64().unwrap() as usize].to_vec()
        };
        let mut out = Vec::new();
        for prim in json["meshes"][0]["primitives"].as_array().unwrap() {
            let material = &json["materials"][prim["material"].as_u64().unwrap() as usize];
            let occlusion = &material["occlusionTexture"];
            let Some(texture) = occlusion["index"].as_u64() else {
                continue;
            };
            let set = occlusion["texCoord"].as_u64().unwrap_or(0);
            let image = json["textures"][texture as usize]["source"]
                .as_u64()
                .unwrap();
            let (w, h, values) = grey(&image_bytes(image));
            let attrs = &prim["attributes"];
            let p = accessor_f32(&json, &bin, attrs["POSITION"].as_u64().unwrap(), 3);
            let uv = accessor_f32(
                &json,
                &bin,
                attrs[format!("TEXCOORD_{set}")].as_u64().unwrap(),
                2,
            );
            let fid = accessor_f32(&json, &bin, attrs["_FEATURE_ID_0"].as_u64().unwrap(), 1);
            let fid: Vec<usize> = if json["accessors"]
                [attrs["_FEATURE_ID_0"].as_u64().unwrap() as usize]["componentType"]
                == 5126
            {
                fid.iter().map(|v| v[0] as usize).collect()
            } else {
                // byte and short ids: read the raw little-endian integers
                let a = &json["accessors"][attrs["_FEATURE_ID_0"].as_u64().unwrap() as usize];
                let view = &json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
                let start = view["byteOffset"].as_u64().unwrap_or(0) as usize;
                let stride = view["byteStride"].as_u64().unwrap_or(4) as usize;
                let short = a["componentType"] == 5123;
                (0..a["count"].as_u64().unwrap() as usize)
                    .map(|k| {
                        let at = start + k * stride;
                        if short {
                            u16::from_le_bytes(bin[at..at + 2].try_into().unwrap()) as usize
                        } else {
                            bin[at] as usize
                        }
                    })
                    .collect()
            };
            let sample = |u: f64, v: f64| {
                let x = ((u * f64::from(w)).floor() as i64).clamp(0, i64::from(w) - 1) as usize;
                let y = ((v * f64::from(h)).floor() as i64).clamp(0, i64::from(h) - 1) as usize;
                values[y * w as usize + x]
            };
            let idx = indices(&json, &bin, prim["indices"].as_u64().unwrap());
            for t in idx.chunks_exact(3) {
                let gltf: Vec<DVec3> = t
                    .iter()
                    .map(|&i| DVec3::new(p[i][0], p[i][1], p[i][2]))
                    .collect();
                let local = gltf
                    .iter()
                    .map(|g| DVec3::new(g.x, -g.z, g.y))
                    .fold(DVec3::ZERO, |a, b| a + b)
                    / 3.0;
                let q: Vec<DVec3> = gltf.iter().map(|&g| to_ecef(g)).collect();
                let area_m2 = (q[1] - q[0]).cross(q[2] - q[0]).length() * 0.5;
                // the mean light over the triangle: a 4 × 4 barycentric grid
                let mut light = 0.0;
                let mut n = 0.0;
                for a in 0..4 {
                    for b in 0..4 - a {
                        let (s, r) = ((a as f64 + 0.33) / 4.0, (b as f64 + 0.33) / 4.0);
                        let u = uv[t[0]][0]
                            + (uv[t[1]][0] - uv[t[0]][0]) * s
                            + (uv[t[2]][0] - uv[t[0]][0]) * r;
                        let v = uv[t[0]][1]
                            + (uv[t[1]][1] - uv[t[0]][1]) * s
                            + (uv[t[2]][1] - uv[t[0]][1]) * r;
                        light += sample(u, v);
                        n += 1.0;
                    }
                }
                let (object, kind) = rows[fid[t[0]]].clone();
                out.push(Lit {
                    centroid_ecef: (q[0] + q[1] + q[2]) / 3.0,
                    centroid_local: local,
                    area_m2,
                    light: light / n,
                    object,
                    kind,
                });
            }
        }
        out
    }

    /// The light of the tiles and of one bake of the same model, on the
    /// same triangles (matched by their centroids on the globe).
    fn paired(dir: &Path, inputs: &[PathBuf], bake: &BakeOptions) -> Vec<(Lit, Lit)> {
        // one bake of the whole model, placed through its CRS
        let whole = skylit::bake::bake_in_memory(bake, &Quiet).unwrap();
        let glb =
            skylit_export::glb_from_document(&skylit_export::build_document(&whole.model).unwrap())
                .unwrap();
        let (scene, _) = skylit_scene::load(inputs, &Default::default()).unwrap();
        let georef = Georef::new(&scene.frame.crs, None).unwrap();
        let origin = DVec3::from_array(whole.model.origin);
        let frame = skylit_scene::LocalFrame::new(scene.frame.crs.clone(), origin).transform();
        let whole_lit = lit_triangles(&glb, &|p| {
            let enu = DVec3::new(p.x, -p.z, p.y);
            georef.ecef(frame.to_source(enu)).unwrap()
        });

        // the tiles
        let mut tiles_lit = Vec::new();
        for (m, file) in leaves(dir) {
            let bytes = std::fs::read(&file).unwrap();
            tiles_lit.extend(lit_triangles(&bytes, &|p| {
                (m * DVec4::new(p.x, -p.z, p.y, 1.0)).truncate()
            }));
        }
        let key = |p: DVec3| (p / 0.05).floor().as_i64vec3().to_array();
        let mut by_place: HashMap<[i64; 3], Vec<Lit>> = HashMap::new();
        for l in whole_lit {
            by_place.entry(key(l.centroid_ecef)).or_default().push(l);
        }
        let nearest = |p: DVec3| -> Option<Lit> {
            let c = key(p);
            let mut best: Option<(f64, &Lit)> = None;
            for d in 0..27 {
                let k = [c[0] + d % 3 - 1, c[1] + (d / 3) % 3 - 1, c[2] + d / 9 - 1];
                for l in by_place.get(&k).into_iter().flatten() {
                    let dist = (l.centroid_ecef - p).length();
                    if dist < 0.01 && best.is_none_or(|(b, _)| dist < b) {
                        best = Some((dist, l));
                    }
                }
            }
            best.map(|(_, l)| l.clone())
        };
        tiles_lit
            .into_iter()
            .filter_map(|t| nearest(t.centroid_ecef).map(|w| (t, w)))
            .collect()
    }

    #[test]
    fn tiles_light_agrees_with_one_bake_and_has_no_seams() {
        let inputs = vec![repo().join("examples/district.gml")];
        let dir = temp_dir("agreement");
        let mut opts = options(inputs.clone(), &dir, Some(64.0));
        opts.bake.atlas.texel_size_m = Some(1.0);
        opts.bake.ao.sampling = skylit_sky::Sampling::PerPoint { rays: 256 };
        opts.halo_m = None; // the default halo
        let summary = run(&opts);
        assert!(summary.tiles > 8);
        let pairs = paired(&dir, &inputs, &opts.bake);
        assert!(pairs.len() > 800, "{} triangles matched", pairs.len());

        // per object, area-weighted: the light of every building
        let mut objects: HashMap<String, (f64, f64, f64)> = HashMap::new();
        for (t, w) in &pairs {
            if t.kind.contains("Relief") || t.kind.contains("TIN") {
                continue;
            }
            let e = objects.entry(t.object.clone()).or_default();
            e.0 += t.area_m2 * t.light;
            e.1 += w.area_m2 * w.light;
            e.2 += t.area_m2;
        }
        let diffs: Vec<f64> = objects
            .values()
            .map(|(a, b, area)| ((a - b) / area).abs())
            .collect();
        let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
        let max = diffs.iter().copied().fold(0.0, f64::max);
        eprintln!(
            "{} buildings: mean |ΔA| {mean:.4}, max {max:.4}",
            diffs.len()
        );
        assert!(
            mean < 0.01 && max < 0.04,
            "buildings differ: mean {mean:.4}, max {max:.4}"
        );

        // terrain next to tile borders agrees as well as terrain elsewhere:
        // the tiles' squares from the plan, in the frame of the whole bake
        let limits = skylit::tiles::plan::LeafLimits {
            triangles: skylit::tiles::LEAF_TRIANGLES,
            texels: skylit::tiles::LEAF_TEXELS,
            texel_size_m: 1.0,
            tile_size_m: Some(64.0),
        };
        let plan = skylit::tiles::plan::partition(
            &inputs,
            &Default::default(),
            &limits,
            150.0,
            &dir.join("plan-for-test.bin"),
            &Quiet,
        )
        .unwrap();
        let border_m = |p: DVec3| {
            plan.tiles
                .iter()
                .filter(|t| p.x >= t.min.x && p.x < t.max.x && p.y >= t.min.y && p.y < t.max.y)
                .map(|t| {
                    (p.x - t.min.x)
                        .min(t.max.x - p.x)
                        .min(p.y - t.min.y)
                        .min(t.max.y - p.y)
                })
                .fold(f64::INFINITY, f64::min)
        };
        let terrain: Vec<&(Lit, Lit)> = pairs
            .iter()
            .filter(|(t, _)| t.kind.contains("TIN"))
            .collect();
        let mean_of = |v: &[&(Lit, Lit)]| {
            v.iter()
                .map(|(a, b)| (a.light - b.light).abs())
                .sum::<f64>()
                / v.len().max(1) as f64
        };
        type Pairs<'a> = Vec<&'a (Lit, Lit)>;
        let (border, inside): (Pairs, Pairs) = terrain
            .iter()
            .partition(|(_, w)| border_m(w.centroid_local) < 3.0);
        let (b, i) = (mean_of(&border), mean_of(&inside));
        eprintln!(
            "terrain: {} triangles within 3 m of a tile border, mean |ΔA| {b:.4}; {} elsewhere, {i:.4}",
            border.len(),
            inside.len()
        );
        assert!(border.len() > 20 && inside.len() > 20);
        assert!(
            b <= 1.5 * i + 0.005,
            "a seam: terrain at tile borders differs by {b:.4}, elsewhere {i:.4}"
        );
    }
}

mod failures {
    use super::*;

    /// A CityGML 2.0 box building (roof, four walls, ground) with its
    /// south-west corner at (x, y), ground at z = 0.
    fn box_building(id: &str, x: f64, y: f64, side: f64, height: f64) -> String {
        let ring = |pts: &[[f64; 3]]| {
            let mut v: Vec<String> = pts
                .iter()
                .map(|p| format!("{} {} {}", p[0], p[1], p[2]))
                .collect();
            v.push(v[0].clone());
            format!(
                "<gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList srsDimension=\"3\">{}</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember>",
                v.join(" ")
            )
        };
        let (a, b, h) = ([x, y], [x + side, y + side], height);
        let surface = |kind: &str, rings: Vec<String>| {
            format!(
                "<bldg:boundedBy><bldg:{kind}><bldg:lod2MultiSurface><gml:MultiSurface>{}</gml:MultiSurface></bldg:lod2MultiSurface></bldg:{kind}></bldg:boundedBy>",
                rings.join("")
            )
        };
        let roof = ring(&[
            [a[0], a[1], h],
            [b[0], a[1], h],
            [b[0], b[1], h],
            [a[0], b[1], h],
        ]);
        let ground = ring(&[
            [a[0], a[1], 0.0],
            [a[0], b[1], 0.0],
            [b[0], b[1], 0.0],
            [b[0], a[1], 0.0],
        ]);
        let walls = vec![
            ring(&[
                [a[0], a[1], 0.0],
                [b[0], a[1], 0.0],
                [b[0], a[1], h],
                [a[0], a[1], h],
            ]),
            ring(&[
                [b[0], a[1], 0.0],
                [b[0], b[1], 0.0],
                [b[0], b[1], h],
                [b[0], a[1], h],
            ]),
            ring(&[
                [b[0], b[1], 0.0],
                [a[0], b[1], 0.0],
                [a[0], b[1], h],
                [b[0], b[1], h],
            ]),
            ring(&[
                [a[0], b[1], 0.0],
                [a[0], a[1], 0.0],
                [a[0], a[1], h],
                [a[0], b[1], h],
            ]),
        ];
        format!(
            "<core:cityObjectMember><bldg:Building gml:id=\"{id}\">{}{}{}</bldg:Building></core:cityObjectMember>\n",
            surface("RoofSurface", vec![roof]),
            surface("WallSurface", walls),
            surface("GroundSurface", vec![ground])
        )
    }

    fn city(buildings: &[String]) -> String {
        format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<core:CityModel xmlns:core=\"http://www.opengis.net/citygml/2.0\" xmlns:bldg=\"http://www.opengis.net/citygml/building/2.0\" xmlns:gml=\"http://www.opengis.net/gml\"><gml:boundedBy><gml:Envelope srsName=\"EPSG:25833\" srsDimension=\"3\"><gml:lowerCorner>391000 5820000 0</gml:lowerCorner><gml:upperCorner>391100 5820100 30</gml:upperCorner></gml:Envelope></gml:boundedBy>\n{}</core:CityModel>\n",
            buildings.concat()
        )
    }

    #[test]
    fn a_tile_that_cannot_be_placed_is_reported_and_the_others_are_written() {
        let dir = temp_dir("failures");
        let model = dir.join("city.gml");
        // the last building lies far outside the projection's domain
        std::fs::write(
            &model,
            city(&[
                box_building("good_1", 391_000.0, 5_820_000.0, 20.0, 15.0),
                box_building("good_2", 391_200.0, 5_820_000.0, 20.0, 25.0),
                box_building("lost", 9.0e8, 5_820_000.0, 20.0, 10.0),
            ]),
        )
        .unwrap();
        let out = dir.join("tiles");
        let summary = run(&options(vec![model], &out, Some(64.0)));
        assert_eq!(summary.tiles, 3, "{summary:?}");
        assert_eq!(summary.failed.len(), 1, "{:?}", summary.failed);
        let failed = &summary.failed[0];
        assert_eq!(failed.objects, vec!["lost".to_string()]);
        assert!(
            failed.error.contains("cannot be converted") || failed.error.contains("domain"),
            "{}",
            failed.error
        );
        // the good tiles are in the tileset
        assert_eq!(leaves(&out).len(), 2);
        let text = skylit::tiles::render_summary(&summary);
        assert!(text.contains("failed") && text.contains("lost"), "{text}");
    }

    #[test]
    fn tiles_baked_two_at_a_time_are_the_same_bytes() {
        let inputs = vec![repo().join("examples/district.gml")];
        let one = temp_dir("jobs-1");
        let two = temp_dir("jobs-2");
        run(&options(inputs.clone(), &one, Some(64.0)));
        let mut o = options(inputs, &two, Some(64.0));
        o.jobs = 2;
        run(&o);
        skylit_testkit::tree::assert_same_files(&one, &two, "--jobs 2");
    }
}

mod textures {
    use super::*;

    /// The facade images of a GLB (each material's base colour texture), as
    /// their bytes.
    fn facade_images(bytes: &[u8]) -> Vec<Vec<u8>> {
        let (json, bin) = glb_parts(bytes);
        let mut out = Vec::new();
        for m in json["materials"].as_array().into_iter().flatten() {
            let Some(t) = m["pbrMetallicRoughness"]["baseColorTexture"]["index"].as_u64() else {
                continue;
            };
            let image =
                &json["images"][json["textures"][t as usize]["source"].as_u64().unwrap() as usize];
            let v = &json["bufferViews"][image["bufferView"].as_u64().unwrap() as usize];
            let s = v["byteOffset"].as_u64().unwrap_or(0) as usize;
            out.push(bin[s..s + v["byteLength"].as_u64().unwrap() as usize].to_vec());
        }
        out.sort();
        out.dedup();
        out
    }

    /// PLATEAU keeps its appearances after the buildings (late appearances,
    /// routed by the partition to the objects they target): every facade
    /// image of one bake of the file is in some tile, and the tiles have no
    /// other.
    #[test]
    fn facade_textures_of_late_appearances_reach_the_tiles() {
        let file = shared(
            "data/plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml",
        );
        let dir = temp_dir("textures");
        let mut o = options(vec![file], &dir, Some(128.0));
        // the source images themselves, not per-tile atlas pages, are compared
        o.bake.facade = None;
        let summary = run(&o);
        assert!(summary.failed.is_empty(), "{:?}", summary.failed);
        let whole = skylit::bake::bake_in_memory(&o.bake, &Quiet).unwrap();
        let glb =
            skylit_export::glb_from_document(&skylit_export::build_document(&whole.model).unwrap())
                .unwrap();
        let expected = facade_images(&glb);
        let mut got: Vec<Vec<u8>> = leaves(&dir)
            .iter()
            .flat_map(|(_, f)| facade_images(&std::fs::read(f).unwrap()))
            .collect();
        got.sort();
        got.dedup();
        eprintln!(
            "{} facade images in one bake, {} in {} tiles",
            expected.len(),
            got.len(),
            summary.tiles
        );
        assert_eq!(expected.len(), 3, "the file has three facade images");
        assert_eq!(got.len(), expected.len(), "facade images lost or added");
        assert!(got == expected, "facade image bytes differ");
    }
}

/// A tile finished with one facade layout is not kept when the run is
/// started again with another: the facade options are part of every
/// tile's record, as of the plan's fingerprint.
#[test]
fn a_run_started_again_with_other_facade_options_rebakes_its_tiles() {
    let dir = temp_dir("facade-rerun");
    let city = skylit_testkit::textured::textured_city(&dir.join("city"), 6, 3);
    let out = dir.join("tiles");
    let with_atlas = options(vec![city.path.clone()], &out, None);
    run(&with_atlas);
    let mut without = with_atlas.clone();
    without.bake.facade = None;
    run(&without); // the same folder, other facade options
    let fresh = dir.join("fresh");
    without.output_dir = fresh.clone();
    run(&without);
    skylit_testkit::tree::assert_same_files(&fresh, &out, "started again without the atlas");
}
