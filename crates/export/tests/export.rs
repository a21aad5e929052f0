//! Integration tests of skylit-export: small models built here, written as
//! GLB / glTF, checked with the Khronos validator (node, `npm ci` in the
//! repo root; `SKYLIT_SKIP_NODE=1` skips it explicitly), with the JSON
//! schemas in shared/schemas, and read back for axes and determinism.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;
use skylit_export::*;
use skylit_testkit::temp_dir;

const REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

/// Test models that speak the domain: walls, boxes, light maps.
mod models {
    use super::*;

    /// A quad `origin + s*u + t*v` (s, t in 0..1), counter-clockwise seen
    /// from the side `u x v` points to; uv = (s, 1 - t).
    pub fn quad(origin: [f32; 3], u: [f32; 3], v: [f32; 3], material: u32) -> Primitive {
        let at = |s: f32, t: f32| [0, 1, 2].map(|k| origin[k] + s * u[k] + t * v[k]);
        let n = cross(u, v);
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let corners = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
        Primitive {
            positions_local: corners.iter().map(|&(s, t)| at(s, t)).collect(),
            normals_local: vec![n.map(|c| c / len); 4],
            uv0: Some(corners.iter().map(|&(s, t)| [s, 1.0 - t]).collect()),
            indices: vec![0, 1, 2, 0, 2, 3],
            material,
            ..Default::default()
        }
    }

    pub fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }

    /// The six outward faces of an axis-aligned box `w x l x h` (east,
    /// north, up) standing on the origin.
    pub fn box_faces(w: f32, l: f32, h: f32, material: u32) -> Vec<Primitive> {
        vec![
            quad([0.0, 0.0, 0.0], [0.0, l, 0.0], [w, 0.0, 0.0], material), // bottom
            quad([0.0, 0.0, h], [w, 0.0, 0.0], [0.0, l, 0.0], material),   // roof
            quad([0.0, 0.0, 0.0], [w, 0.0, 0.0], [0.0, 0.0, h], material), // south
            quad([w, l, 0.0], [-w, 0.0, 0.0], [0.0, 0.0, h], material),    // north
            quad([0.0, l, 0.0], [0.0, -l, 0.0], [0.0, 0.0, h], material),  // west
            quad([w, 0.0, 0.0], [0.0, l, 0.0], [0.0, 0.0, h], material),   // east
        ]
    }

    /// An 8 x 8 grey baseline JPEG, built by hand: one DC-only block (value
    /// 128), one-code Huffman tables. Readable, and no encoder dependency.
    pub fn tiny_jpeg() -> Vec<u8> {
        let mut j = vec![0xFF, 0xD8]; // SOI
        j.extend_from_slice(&[0xFF, 0xE0, 0, 16]); // APP0 JFIF 1.1, no thumbnail
        j.extend_from_slice(b"JFIF\0");
        j.extend_from_slice(&[1, 1, 0, 0, 1, 0, 1, 0, 0]);
        j.extend_from_slice(&[0xFF, 0xDB, 0, 67, 0]); // DQT 0: all ones
        j.extend_from_slice(&[1; 64]);
        j.extend_from_slice(&[0xFF, 0xC0, 0, 11, 8, 0, 8, 0, 8, 1, 1, 0x11, 0]); // SOF0 8x8 grey
        for class in [0x00, 0x10] {
            // DHT: DC / AC table 0 with one 1-bit code for symbol 0
            j.extend_from_slice(&[0xFF, 0xC4, 0, 20, class, 1]);
            j.extend_from_slice(&[0; 15]);
            j.push(0);
        }
        j.extend_from_slice(&[0xFF, 0xDA, 0, 8, 1, 1, 0x00, 0, 63, 0]); // SOS
        j.push(0b0011_1111); // DC category 0 ("0"), EOB ("0"), 1-padding
        j.extend_from_slice(&[0xFF, 0xD9]); // EOI
        j
    }

    /// A light-map page: a grey gradient as PNG.
    pub fn light_map(name: &str, size: u32, depth: PngDepth, beside: &str) -> ImageDef {
        let values: Vec<f32> = (0..size * size)
            .map(|i| 0.25 + 0.75 * (i % size) as f32 / (size - 1) as f32)
            .collect();
        let image = GreyImage {
            width: size,
            height: size,
            values: &values,
        };
        ImageDef::grey_png(name, image, depth, Some(beside.into())).unwrap()
    }

    pub fn features(n: usize) -> Vec<Feature> {
        (0..n)
            .map(|i| Feature {
                id: format!("DEBE{i:08}"),
                kind: if i % 2 == 0 {
                    "Building"
                } else {
                    "BuildingPart"
                }
                .into(),
                sky_view: Some(0.5 + (i % 10) as f32 * 0.01),
            })
            .collect()
    }

    /// The model the issue asks for: a textured wall quad (JPEG colour
    /// texture, 8-bit light map on TEXCOORD_1, feature id 300 -> ushort), an
    /// untextured box (16-bit light map on TEXCOORD_0, vertex colours,
    /// feature id 70,000 -> float) and a ground quad (feature id 7 -> ubyte)
    /// sharing the box's material; 2 materials, 3 images.
    pub fn city_block() -> ExportModel {
        // textured wall facing south, 4 m east of the origin
        let mut wall = quad([4.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 3.0], 0);
        wall.uv1 = Some(vec![[0.1, 0.9], [0.9, 0.9], [0.9, 0.1], [0.1, 0.1]]);
        wall.feature_ids = Some(vec![300; 4]);

        // untextured box with per-vertex AO colours, merged to one primitive
        let mut faces = box_faces(3.0, 2.0, 5.0, 1);
        for (f, face) in faces.iter_mut().enumerate() {
            face.colors = Some(vec![[0.5 + 0.05 * f as f32, 0.7, 0.9, 1.0]; 4]);
            face.feature_ids = Some(vec![70_000; 4]);
        }
        let mut ground = quad([-5.0, -5.0, 0.0], [15.0, 0.0, 0.0], [0.0, 15.0, 0.0], 1);
        ground.colors = Some(vec![[1.0; 4]; 4]);
        ground.feature_ids = Some(vec![7; 4]);

        let mut primitives = vec![wall];
        primitives.extend(merge_by_material(faces).unwrap());
        primitives.push(ground);

        let mut info = BTreeMap::new();
        info.insert("sky".to_string(), Value::from("uniform"));
        info.insert("directions".to_string(), Value::from(256));
        ExportModel {
            name: "city block".into(),
            origin: [390_000.125, 5_819_000.75, 34.5],
            crs_name: "urn:ogc:def:crs:EPSG::25833".into(),
            epsg: Some(25833),
            primitives,
            materials: vec![
                MaterialDef::textured("facade", 0, Some(1)),
                MaterialDef {
                    double_sided: true,
                    ..MaterialDef::untextured("plain", [0.8, 0.75, 0.7, 1.0], Some(2))
                },
            ],
            images: vec![
                ImageDef {
                    name: "facade".into(),
                    mime: ImageMime::Jpeg,
                    bytes: tiny_jpeg(),
                    uri_beside: None,
                },
                light_map("light map 0", 16, PngDepth::Eight, "city_block_lm0.png"),
                light_map(
                    "light map 1",
                    8,
                    PngDepth::Sixteen,
                    "maps/city_block_lm1.png",
                ),
            ],
            features: features(70_001),
            generator: Generator::skylit_export(),
            info,
        }
    }

    /// One feature-less, texture-less triangle with a known corner.
    pub fn one_triangle(corner: [f32; 3]) -> ExportModel {
        ExportModel {
            name: "triangle".into(),
            origin: [0.0; 3],
            crs_name: "local".into(),
            epsg: None,
            primitives: vec![Primitive {
                positions_local: vec![corner, [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]],
                normals_local: vec![[0.0, 0.0, 1.0]; 3],
                indices: vec![1, 2, 0],
                material: 0,
                ..Default::default()
            }],
            materials: vec![MaterialDef::untextured("grey", [0.5, 0.5, 0.5, 1.0], None)],
            images: vec![],
            features: vec![],
            generator: Generator::skylit_export(),
            info: BTreeMap::new(),
        }
    }
}

/// Reading a written GLB back: JSON chunk and accessor data.
mod readback {
    use super::*;

    pub struct Glb {
        pub json: Value,
        pub bin: Vec<u8>,
    }

    pub fn read(bytes: &[u8]) -> Glb {
        let chunks = split_glb(bytes).unwrap();
        Glb {
            json: serde_json::from_slice(chunks.json).unwrap(),
            bin: chunks.bin.unwrap_or_default().to_vec(),
        }
    }

    impl Glb {
        /// Elements of a FLOAT accessor with `n` components.
        pub fn floats<const N: usize>(&self, accessor: u64) -> Vec<[f32; N]> {
            let a = &self.json["accessors"][accessor as usize];
            assert_eq!(a["componentType"], 5126);
            let view = &self.json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
            let start = view["byteOffset"].as_u64().unwrap_or(0) as usize;
            let stride = view["byteStride"].as_u64().map_or(N * 4, |s| s as usize);
            (0..a["count"].as_u64().unwrap() as usize)
                .map(|i| {
                    std::array::from_fn(|k| {
                        let at = start + i * stride + k * 4;
                        f32::from_le_bytes(self.bin[at..at + 4].try_into().unwrap())
                    })
                })
                .collect()
        }

        /// Index or feature-id values of an integer SCALAR accessor.
        pub fn uints(&self, accessor: u64) -> Vec<u32> {
            let a = &self.json["accessors"][accessor as usize];
            let view = &self.json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
            let start = view["byteOffset"].as_u64().unwrap_or(0) as usize;
            let (size, read): (usize, fn(&[u8]) -> u32) = match a["componentType"].as_u64() {
                Some(5121) => (1, |b| b[0] as u32),
                Some(5123) => (2, |b| u16::from_le_bytes([b[0], b[1]]) as u32),
                Some(5125) => (4, |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                Some(5126) => (4, |b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u32),
                other => panic!("component type {other:?}"),
            };
            let stride = view["byteStride"].as_u64().map_or(size, |s| s as usize);
            (0..a["count"].as_u64().unwrap() as usize)
                .map(|i| read(&self.bin[start + i * stride..]))
                .collect()
        }

        pub fn primitive(&self, i: usize) -> &Value {
            &self.json["meshes"][0]["primitives"][i]
        }

        pub fn attribute(&self, primitive: usize, semantic: &str) -> u64 {
            self.primitive(primitive)["attributes"][semantic]
                .as_u64()
                .unwrap()
        }
    }
}

/// The Khronos glTF validator through scripts/validate-gltf.mjs.
mod validator {
    use super::models::*;
    use super::*;
    use std::process::Command;

    /// Runs the validator script; `None` when SKYLIT_SKIP_NODE=1.
    fn validate(file: &Path) -> Option<Value> {
        if std::env::var("SKYLIT_SKIP_NODE").as_deref() == Ok("1") {
            eprintln!(
                "SKYLIT_SKIP_NODE=1: glTF validator skipped for {}",
                file.display()
            );
            return None;
        }
        let repo = Path::new(REPO);
        let hint = "run `npm ci` in the repository root (or set SKYLIT_SKIP_NODE=1 to skip)";
        assert!(
            repo.join("node_modules/gltf-validator/package.json")
                .is_file(),
            "node_modules/gltf-validator is missing: {hint}"
        );
        let out = Command::new("node")
            .arg(repo.join("scripts/validate-gltf.mjs"))
            .arg(file)
            .arg("--json")
            .output()
            .unwrap_or_else(|e| panic!("cannot run node ({e}): install Node.js, then {hint}"));
        let report: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
            panic!(
                "validator gave no report ({e}), status {}: {}",
                out.status,
                String::from_utf8_lossy(&out.stderr)
            )
        });
        for m in report["issues"]["messages"].as_array().unwrap() {
            eprintln!(
                "  severity {}: {} {} {}",
                m["severity"], m["code"], m["pointer"], m["message"]
            );
        }
        let issues = &report["issues"];
        eprintln!(
            "{}: errors {}, warnings {}, infos {}, hints {}",
            file.display(),
            issues["numErrors"],
            issues["numWarnings"],
            issues["numInfos"],
            issues["numHints"]
        );
        assert_eq!(
            out.status.success(),
            issues["numErrors"] == 0,
            "exit status follows numErrors"
        );
        Some(report)
    }

    fn assert_clean(report: &Value) {
        let issues = &report["issues"];
        assert_eq!(
            issues["numErrors"], 0,
            "validator errors: {:#}",
            issues["messages"]
        );
        assert_eq!(
            issues["numWarnings"], 0,
            "validator warnings: {:#}",
            issues["messages"]
        );
    }

    #[test]
    fn city_block_glb_has_no_validator_errors_or_warnings() {
        let dir = temp_dir("validator_glb");
        write_glb(&dir, "city_block.glb", &city_block()).unwrap();
        if let Some(report) = validate(&dir.join("city_block.glb")) {
            assert_clean(&report);
            let info = &report["info"];
            assert_eq!(info["drawCallCount"], 3);
            assert_eq!(info["totalVertexCount"], 4 + 24 + 4);
            assert_eq!(info["totalTriangleCount"], 2 + 12 + 2);
        }
    }

    #[test]
    fn city_block_gltf_with_external_files_has_no_validator_errors() {
        let dir = temp_dir("validator_gltf");
        let written = write_gltf(&dir, "city_block", &city_block()).unwrap();
        assert!(written
            .files
            .iter()
            .any(|f| f.ends_with("maps/city_block_lm1.png")));
        if let Some(report) = validate(&dir.join("city_block.gltf")) {
            assert_clean(&report);
            let resources = report["info"]["resources"].as_array().unwrap();
            let external = resources
                .iter()
                .filter(|r| r["storage"] == "external")
                .count();
            assert_eq!(external, 3, "bin + 2 light maps: {resources:#?}");
        }
    }

    #[cfg(unix)]
    #[test]
    fn validator_script_loads_nothing_from_outside_the_files_folder() {
        let dir = temp_dir("validator_confined");
        let inner = dir.join("model");
        std::fs::create_dir(&inner).unwrap();
        write_gltf(&inner, "m", &one_triangle([0.0, 1.0, 0.0])).unwrap();
        std::fs::rename(inner.join("m.bin"), dir.join("m.bin")).unwrap();
        let gltf: Value =
            serde_json::from_slice(&std::fs::read(inner.join("m.gltf")).unwrap()).unwrap();
        let with_uri = |uri: &str| {
            let mut g = gltf.clone();
            g["buffers"][0]["uri"] = uri.into();
            serde_json::to_vec(&g).unwrap()
        };
        // the buffer exists one folder up, and through a link to it
        std::fs::write(inner.join("up.gltf"), with_uri("../m.bin")).unwrap();
        std::os::unix::fs::symlink(dir.join("m.bin"), inner.join("link.bin")).unwrap();
        std::fs::write(inner.join("link.gltf"), with_uri("link.bin")).unwrap();
        for file in ["up.gltf", "link.gltf"] {
            if let Some(report) = validate(&inner.join(file)) {
                let messages = report["issues"]["messages"].as_array().unwrap();
                assert!(
                    messages.iter().any(|m| m["code"] == "IO_ERROR"),
                    "{file}: {messages:#?}"
                );
            }
        }
    }

    #[test]
    fn issue_14_11_an_image_no_material_uses_stays_out_of_the_glb() {
        // the light map of a page whose triangles all carry the light in
        // their base colour (`--look baked`): written beside, not embedded
        let dir = temp_dir("validator_unused_image");
        let mut model = city_block();
        model.images.insert(
            1,
            light_map("unused light map", 8, PngDepth::Eight, "unused_lm.png"),
        );
        for m in &mut model.materials {
            for t in [&mut m.base_color_texture, &mut m.occlusion_texture]
                .into_iter()
                .flatten()
            {
                if t.image >= 1 {
                    t.image += 1;
                }
            }
        }
        let written = write_glb(&dir, "unused.glb", &model).unwrap();
        assert!(written.files.iter().any(|f| f.ends_with("unused_lm.png")));
        let glb = std::fs::read(dir.join("unused.glb")).unwrap();
        let root = split_glb(&glb).unwrap().root().unwrap();
        assert_eq!(root.images.len(), 3, "{:?}", root.images);
        assert!(root
            .images
            .iter()
            .all(|i| i.name.as_deref() != Some("unused light map")));
        if let Some(report) = validate(&dir.join("unused.glb")) {
            assert_clean(&report);
            let messages = report["issues"]["messages"].as_array().unwrap();
            // (the property table's buffer views stay "unused" to a
            // validator that does not know EXT_structural_metadata)
            assert!(
                !messages.iter().any(|m| m["code"] == "UNUSED_OBJECT"
                    && m["pointer"]
                        .as_str()
                        .is_some_and(|p| p.starts_with("/images") || p.starts_with("/textures"))),
                "{messages:#?}"
            );
        }
    }

    #[test]
    fn model_without_triangles_is_valid_gltf() {
        let dir = temp_dir("validator_empty");
        let mut model = one_triangle([0.0, 1.0, 0.0]);
        model.primitives[0].indices.clear();
        write_glb(&dir, "empty.glb", &model).unwrap();
        if let Some(report) = validate(&dir.join("empty.glb")) {
            assert_clean(&report);
        }
    }

    #[test]
    fn validator_script_reports_errors_with_nonzero_exit() {
        let dir = temp_dir("validator_broken");
        let mut glb = encode_glb(&one_triangle([0.0, 1.0, 0.0])).unwrap();
        // claim a POSITION max the data does not have
        let chunks = split_glb(&glb).unwrap();
        let mut root = chunks.root().unwrap();
        let bin = chunks.bin.unwrap().to_vec();
        root.accessors[1].max = Some(vec![9.0, 9.0, 9.0]);
        glb = glb_from_parts(&serde_json::to_vec(&root).unwrap(), &bin).unwrap();
        std::fs::write(dir.join("broken.glb"), glb).unwrap();
        if let Some(report) = validate(&dir.join("broken.glb")) {
            assert!(report["issues"]["numErrors"].as_u64().unwrap() > 0);
        }
    }
}

/// The extension JSON against the EXT_mesh_features / EXT_structural_metadata
/// schemas, and the whole document against glTF.schema.json.
mod schemas {
    use super::models::*;
    use super::*;

    /// Reads `file://` schemas from disk; names that are not beside the
    /// referencing extension schema come from the glTF core folder (as
    /// shared/schemas/README.md describes).
    struct LocalSchemas {
        core: PathBuf,
    }

    impl jsonschema::Retrieve for LocalSchemas {
        fn retrieve(
            &self,
            uri: &jsonschema::Uri<String>,
        ) -> Result<Value, Box<dyn std::error::Error + Send + Sync>> {
            if uri.scheme().as_str() != "file" {
                return Err(format!("not a local schema: {}", uri.as_str()).into());
            }
            let path = PathBuf::from(uri.path().as_str());
            let path = if path.is_file() {
                path
            } else {
                self.core.join(path.file_name().ok_or("no file name")?)
            };
            Ok(serde_json::from_str(&std::fs::read_to_string(&path)?)?)
        }
    }

    /// Validation errors of `instance` against the schema file `schema`
    /// (relative to shared/schemas); `None` when the folder is missing.
    fn errors(schema: &str, instance: &Value) -> Option<Vec<String>> {
        let root = skylit_testkit::shared("schemas")?.canonicalize().unwrap();
        let file = root.join(schema);
        assert!(file.is_file(), "{} missing", file.display());
        let validator = jsonschema::options()
            .with_draft(jsonschema::Draft::Draft202012)
            .with_retriever(LocalSchemas {
                core: root.join("gltf/specification/2.0/schema"),
            })
            .build(&serde_json::json!({ "$ref": format!("file://{}", file.display()) }))
            .unwrap_or_else(|e| panic!("schema {schema} does not build: {e}"));
        Some(
            validator
                .iter_errors(instance)
                .map(|e| format!("{} at {}", e, e.instance_path()))
                .collect(),
        )
    }

    const MESH_FEATURES: &str =
        "gltf/extensions/2.0/Vendor/EXT_mesh_features/schema/mesh.primitive.EXT_mesh_features.schema.json";
    const METADATA: &str =
        "gltf/extensions/2.0/Vendor/EXT_structural_metadata/schema/glTF.EXT_structural_metadata.schema.json";
    const CORE: &str = "gltf/specification/2.0/schema/glTF.schema.json";

    #[test]
    fn extension_json_matches_the_published_schemas() {
        let glb = readback::read(&encode_glb(&city_block()).unwrap());
        for i in 0..3 {
            let ext = &glb.primitive(i)["extensions"]["EXT_mesh_features"];
            assert!(ext.is_object(), "primitive {i} has EXT_mesh_features");
            if let Some(errors) = errors(MESH_FEATURES, ext) {
                assert!(errors.is_empty(), "primitive {i}: {errors:#?}");
            }
        }
        let metadata = &glb.json["extensions"]["EXT_structural_metadata"];
        if let Some(errors) = errors(METADATA, metadata) {
            assert!(errors.is_empty(), "{errors:#?}");
        }
    }

    #[test]
    fn whole_document_matches_the_gltf_core_schema() {
        let glb = readback::read(&encode_glb(&city_block()).unwrap());
        if let Some(errors) = errors(CORE, &glb.json) {
            assert!(errors.is_empty(), "{errors:#?}");
        }
        // guards the check itself: referenced core schemas are applied
        let mut broken = glb.json.clone();
        broken["accessors"][0]["count"] = 0.into();
        broken["materials"][0]["occlusionTexture"]["strength"] = 2.0.into();
        if let Some(errors) = errors(CORE, &broken) {
            assert_eq!(errors.len(), 2, "{errors:#?}");
        }
    }

    #[test]
    fn schema_check_rejects_a_zero_feature_count() {
        // guards the check itself: a broken instance must fail
        let glb = readback::read(&encode_glb(&city_block()).unwrap());
        let mut ext = glb.primitive(0)["extensions"]["EXT_mesh_features"].clone();
        ext["featureIds"][0]["featureCount"] = 0.into();
        if let Some(errors) = errors(MESH_FEATURES, &ext) {
            assert!(!errors.is_empty());
        }
    }
}

/// What the document says, read back from the bytes.
mod content {
    use super::models::*;
    use super::*;

    #[test]
    fn point_east_north_up_lands_at_gltf_x_minus_z_y() {
        let glb = readback::read(&encode_glb(&one_triangle([1.0, 2.0, 3.0])).unwrap());
        let positions = glb.floats::<3>(glb.attribute(0, "POSITION"));
        assert_eq!(positions[0], [1.0, 3.0, -2.0]);
        let normals = glb.floats::<3>(glb.attribute(0, "NORMAL"));
        assert_eq!(normals[0], [0.0, 1.0, 0.0], "local up is glTF +y");
        let a = &glb.json["accessors"][glb.attribute(0, "POSITION") as usize];
        assert_eq!(a["min"], serde_json::json!([0.0, 0.0, -2.0]));
        assert_eq!(a["max"], serde_json::json!([1.0, 3.0, 0.0]));
    }

    #[test]
    fn winding_stays_counter_clockwise_around_the_normal() {
        let glb = readback::read(&encode_glb(&city_block()).unwrap());
        for p in 0..3 {
            let positions = glb.floats::<3>(glb.attribute(p, "POSITION"));
            let normals = glb.floats::<3>(glb.attribute(p, "NORMAL"));
            let indices = glb.uints(glb.primitive(p)["indices"].as_u64().unwrap());
            for t in indices.chunks(3) {
                let [a, b, c] = [0, 1, 2].map(|k| positions[t[k] as usize]);
                let face = cross(
                    [0, 1, 2].map(|k| b[k] - a[k]),
                    [0, 1, 2].map(|k| c[k] - a[k]),
                );
                let n = normals[t[0] as usize];
                let dot: f32 = (0..3).map(|k| face[k] * n[k]).sum();
                assert!(dot > 0.0, "primitive {p} triangle {t:?} turned around");
            }
        }
    }

    #[test]
    fn origin_and_crs_are_in_asset_extras_exactly() {
        let model = city_block();
        let glb = readback::read(&encode_glb(&model).unwrap());
        let extras: AssetExtras =
            serde_json::from_value(glb.json["asset"]["extras"].clone()).unwrap();
        assert_eq!(extras.skylit.origin, model.origin);
        assert_eq!(extras.skylit.crs, "urn:ogc:def:crs:EPSG::25833");
        assert_eq!(extras.skylit.epsg, Some(25833));
        assert_eq!(extras.skylit.axes, AXES_NOTE);
        assert_eq!(extras.skylit.info["directions"], 256);
        assert!(
            glb.json["nodes"][0].get("translation").is_none(),
            "no node transform"
        );
    }

    #[test]
    fn feature_ids_use_ubyte_ushort_or_float_as_they_fit() {
        let glb = readback::read(&encode_glb(&city_block()).unwrap());
        // primitive 0: id 300, 1: 70,000, 2: 7
        for (p, component, id) in [(0, 5123, 300), (1, 5126, 70_000), (2, 5121, 7)] {
            let accessor = glb.attribute(p, "_FEATURE_ID_0");
            assert_eq!(
                glb.json["accessors"][accessor as usize]["componentType"],
                component
            );
            assert!(
                glb.uints(accessor).iter().all(|&x| x == id),
                "primitive {p}"
            );
            let view = glb.json["accessors"][accessor as usize]["bufferView"]
                .as_u64()
                .unwrap();
            assert_eq!(glb.json["bufferViews"][view as usize]["byteStride"], 4);
            let set = &glb.primitive(p)["extensions"]["EXT_mesh_features"]["featureIds"][0];
            assert_eq!(set["featureCount"], 1);
            assert_eq!(set["propertyTable"], 0);
        }
        assert_eq!(
            glb.json["extensionsUsed"],
            serde_json::json!(["EXT_mesh_features", "EXT_structural_metadata"])
        );
    }

    #[test]
    fn property_table_holds_the_gml_ids_in_feature_order() {
        let model = city_block();
        let glb = readback::read(&encode_glb(&model).unwrap());
        let table = &glb.json["extensions"]["EXT_structural_metadata"]["propertyTables"][0];
        assert_eq!(table["count"], 70_001);
        let column = &table["properties"]["gml_id"];
        let view = |key: &str| {
            let v = &glb.json["bufferViews"][column[key].as_u64().unwrap() as usize];
            let start = v["byteOffset"].as_u64().unwrap() as usize;
            &glb.bin[start..start + v["byteLength"].as_u64().unwrap() as usize]
        };
        let offsets: Vec<usize> = view("stringOffsets")
            .chunks(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()) as usize)
            .collect();
        assert_eq!(offsets.len(), 70_002);
        let values = view("values");
        for i in [0, 7, 300, 70_000] {
            let s = std::str::from_utf8(&values[offsets[i]..offsets[i + 1]]).unwrap();
            assert_eq!(s, model.features[i].id);
        }
    }

    #[test]
    fn light_maps_are_occlusion_textures_on_the_right_texcoord() {
        let glb = readback::read(&encode_glb(&city_block()).unwrap());
        let json = &glb.json;
        let textured = &json["materials"][0];
        assert_eq!(
            textured["pbrMetallicRoughness"]["baseColorTexture"]["texCoord"],
            0
        );
        assert_eq!(textured["occlusionTexture"]["texCoord"], 1);
        assert_eq!(textured["occlusionTexture"]["strength"], 1.0);
        assert_eq!(textured["pbrMetallicRoughness"]["metallicFactor"], 0.0);
        assert_eq!(textured["pbrMetallicRoughness"]["roughnessFactor"], 1.0);
        let plain = &json["materials"][1];
        assert_eq!(plain["occlusionTexture"]["texCoord"], 0);
        assert!(plain["pbrMetallicRoughness"]
            .get("baseColorTexture")
            .is_none());
        // light maps clamp, colour textures repeat; both filter with mipmaps
        let sampler_of = |t: &Value| {
            &json["samplers"][json["textures"][t["index"].as_u64().unwrap() as usize]["sampler"]
                .as_u64()
                .unwrap() as usize]
        };
        let light = sampler_of(&textured["occlusionTexture"]);
        assert_eq!(light["wrapS"], 33071);
        assert_eq!(light["minFilter"], 9987);
        assert_eq!(light["magFilter"], 9729);
        assert_eq!(
            sampler_of(&textured["pbrMetallicRoughness"]["baseColorTexture"])["wrapS"],
            10497
        );
        // images embedded with their MIME types
        let mimes: Vec<&Value> = json["images"]
            .as_array()
            .unwrap()
            .iter()
            .map(|i| &i["mimeType"])
            .collect();
        assert_eq!(mimes, ["image/jpeg", "image/png", "image/png"]);
        assert!(json["images"]
            .as_array()
            .unwrap()
            .iter()
            .all(|i| i["bufferView"].is_u64()));
    }

    #[test]
    fn glb_layout_is_aligned_and_padded() {
        let bytes = encode_glb(&city_block()).unwrap();
        assert_eq!(&bytes[0..4], b"glTF");
        assert_eq!(
            u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize,
            bytes.len()
        );
        let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        assert_eq!(json_len % 4, 0);
        let glb = readback::read(&bytes);
        for a in glb.json["accessors"].as_array().unwrap() {
            let view = &glb.json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
            assert_eq!(view["byteOffset"].as_u64().unwrap() % 4, 0);
        }
        assert_eq!(
            glb.json["buffers"][0]["byteLength"].as_u64().unwrap() as usize,
            glb.bin.len()
        );
    }
}

/// Files on disk.
mod files {
    use super::models::*;
    use super::*;

    #[test]
    fn same_model_written_twice_is_byte_identical() {
        let (a, b) = (temp_dir("determinism_a"), temp_dir("determinism_b"));
        write_glb(&a, "m.glb", &city_block()).unwrap();
        write_glb(&b, "m.glb", &city_block()).unwrap();
        for f in ["m.glb", "city_block_lm0.png", "maps/city_block_lm1.png"] {
            assert_eq!(
                std::fs::read(a.join(f)).unwrap(),
                std::fs::read(b.join(f)).unwrap(),
                "{f}"
            );
        }
    }

    #[test]
    fn atomic_write_leaves_no_temp_file() {
        let dir = temp_dir("atomic");
        let written = write_glb(&dir, "m.glb", &city_block()).unwrap();
        assert_eq!(written.files.len(), 3);
        write_atomic(&dir.join("m.glb"), b"replaced").unwrap();
        assert_eq!(std::fs::read(dir.join("m.glb")).unwrap(), b"replaced");
        let mut names = Vec::new();
        for entry in walk(&dir) {
            names.push(entry.strip_prefix(&dir).unwrap().display().to_string());
        }
        names.sort();
        assert_eq!(
            names,
            ["city_block_lm0.png", "m.glb", "maps/city_block_lm1.png"]
        );
    }

    #[test]
    fn failed_write_removes_its_temp_file() {
        let dir = temp_dir("atomic_fail");
        std::fs::create_dir(dir.join("taken")).unwrap(); // rename onto a folder fails
        assert!(write_atomic(&dir.join("taken"), b"x").is_err());
        assert_eq!(walk(&dir), [dir.join("taken")]);
    }

    #[test]
    fn names_leaving_the_output_folder_are_refused_before_writing() {
        let dir = temp_dir("escape");
        let mut model = city_block();
        model.images[1].uri_beside = Some("../outside.png".into());
        let err = write_glb(&dir, "m.glb", &model).unwrap_err();
        assert!(matches!(err, ExportError::BadOutputName { .. }), "{err}");
        assert!(write_glb(&dir, "../m.glb", &city_block()).is_err());
        let mut model = city_block();
        model.images[1].uri_beside = Some("m.glb".into());
        assert!(
            write_glb(&dir, "m.glb", &model).is_err(),
            "image onto the GLB"
        );
        let mut model = city_block();
        model.images[2].uri_beside = model.images[1].uri_beside.clone();
        assert!(
            write_glb(&dir, "m.glb", &model).is_err(),
            "two images, one file"
        );
        assert!(walk(&dir).is_empty(), "nothing written");
    }

    #[test]
    fn beside_png_is_the_embedded_image() {
        let dir = temp_dir("beside");
        let model = city_block();
        write_glb(&dir, "m.glb", &model).unwrap();
        assert_eq!(
            std::fs::read(dir.join("city_block_lm0.png")).unwrap(),
            model.images[1].bytes
        );
    }

    #[test]
    fn issue_14_1_planted_symlink_at_the_old_temp_name_is_never_followed() {
        let dir = temp_dir("planted_link");
        let victim = dir.join("victim.txt");
        std::fs::write(&victim, "VICTIM").unwrap();
        let out = dir.join("p");
        std::fs::create_dir(&out).unwrap();
        // the fixed names an older writer used, and the output itself
        std::os::unix::fs::symlink(&victim, out.join("x.glb.tmp")).unwrap();
        std::os::unix::fs::symlink(&victim, out.join("city_block_lm0.png.tmp")).unwrap();
        std::os::unix::fs::symlink(&victim, out.join("city_block_lm0.png")).unwrap();
        write_glb(&out, "x.glb", &city_block()).unwrap();
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "VICTIM");
        let meta = std::fs::symlink_metadata(out.join("city_block_lm0.png")).unwrap();
        assert!(
            meta.file_type().is_file(),
            "the link was replaced, not followed"
        );
        assert_eq!(&std::fs::read(out.join("x.glb")).unwrap()[..4], b"glTF");
    }

    #[test]
    fn issue_14_1_two_sets_writing_one_output_do_not_collide() {
        let dir = temp_dir("two_sets");
        let target = dir.join("m.csv");
        let (mut a, mut b) = (OutputSet::new(), OutputSet::new());
        a.write(&target, &[b'a'; 10_000]).unwrap();
        b.write(&target, &[b'b'; 20_000]).unwrap();
        b.commit().unwrap();
        a.commit().unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), vec![b'a'; 10_000]);
        assert_eq!(walk(&dir), [target]);
    }

    #[test]
    fn issue_14_5_outputs_that_are_inputs_are_refused() {
        let dir = temp_dir("output_is_input");
        let input = dir.join("city.gml");
        std::fs::write(&input, "<CityModel/>").unwrap();
        std::fs::hard_link(&input, dir.join("hard.glb")).unwrap();
        std::os::unix::fs::symlink(&dir, dir.join("again")).unwrap();
        let mut set = OutputSet::new();
        set.protect([&input]).unwrap();
        for output in [
            input.clone(),
            dir.join("hard.glb"),
            dir.join("again/city.gml"),
            dir.join("./city.gml"),
        ] {
            let err = set.create(&output).unwrap_err();
            assert!(
                matches!(err, ExportError::OutputIsInput { .. }),
                "{output:?}: {err}"
            );
            assert!(err.to_string().contains("is an input"), "{err}");
        }
        drop(set);
        assert_eq!(std::fs::read_to_string(&input).unwrap(), "<CityModel/>");
    }

    #[test]
    fn issue_14_8_a_folder_as_output_is_refused_before_anything_is_written() {
        let dir = temp_dir("folder_output");
        std::fs::create_dir(dir.join("existing_dir.glb")).unwrap();
        for bad in ["existing_dir.glb", "sub/", "."] {
            let err = OutputSet::new().create(&dir.join(bad)).unwrap_err();
            assert!(
                matches!(err, ExportError::OutputIsFolder { .. }),
                "{bad}: {err}"
            );
        }
        let err = write_glb(&dir, "existing_dir.glb", &city_block()).unwrap_err();
        assert!(matches!(err, ExportError::OutputIsFolder { .. }), "{err}");
        assert_eq!(walk(&dir), [dir.join("existing_dir.glb")], "no PNG beside");
    }

    #[test]
    fn issue_14_8_a_set_appears_whole_or_not_at_all() {
        let dir = temp_dir("whole_or_nothing");
        // dropped before commit: nothing left, not even temporary files
        let mut set = OutputSet::new();
        set.write(&dir.join("page_0.png"), b"png").unwrap();
        set.write(&dir.join("sub/page_1.png"), b"png").unwrap();
        drop(set);
        assert!(walk(&dir).iter().all(|p| p.is_dir()), "{:?}", walk(&dir));
        // the second file cannot be made: the first never appears
        std::fs::write(dir.join("blocker"), "a file, not a folder").unwrap();
        let mut set = OutputSet::new();
        set.write(&dir.join("page_0.png"), b"png").unwrap();
        assert!(set.create(&dir.join("blocker/m.glb")).is_err());
        drop(set);
        assert!(!dir.join("page_0.png").exists());
        // committed: both, in order, and no temporary file
        let mut set = OutputSet::new();
        set.write(&dir.join("page_0.png"), b"png").unwrap();
        set.write(&dir.join("m.glb"), b"glb").unwrap();
        let written = set.commit().unwrap();
        assert_eq!(written.files, [dir.join("page_0.png"), dir.join("m.glb")]);
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .filter(|n| n.ends_with(".tmp"))
            .collect();
        assert!(names.is_empty(), "{names:?}");
    }

    #[test]
    fn issue_14_8_outputs_get_the_usual_file_mode() {
        use std::os::unix::fs::PermissionsExt;
        let dir = temp_dir("mode");
        write_atomic(&dir.join("m.png"), b"png").unwrap();
        let mode = std::fs::metadata(dir.join("m.png"))
            .unwrap()
            .permissions()
            .mode();
        assert_ne!(
            mode & 0o044,
            0,
            "readable by others as File::create makes it: {mode:o}"
        );
    }

    #[test]
    fn issue_14_5_extension_must_match_what_is_written() {
        for (name, ok) in [
            ("a.glb", true),
            ("a.GLB", true),
            ("a.gltf", false),
            ("a.gml", false),
            ("a", false),
        ] {
            let r = check_extension(Path::new(name), &["glb"], "a binary glTF (GLB)");
            assert_eq!(r.is_ok(), ok, "{name}");
        }
        let err =
            check_extension(Path::new("d.b3dm"), &["glb"], "a binary glTF (GLB)").unwrap_err();
        assert_eq!(
            err.to_string(),
            "d.b3dm: this writes a binary glTF (GLB); name it .glb"
        );
    }

    fn walk(dir: &Path) -> Vec<PathBuf> {
        let mut out = Vec::new();
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() && path.read_dir().unwrap().next().is_some() {
                out.extend(walk(&path));
            } else {
                out.push(path);
            }
        }
        out.sort();
        out
    }
}

/// Bad input becomes an error naming what is wrong, never a panic.
mod errors {
    use super::models::*;
    use super::*;

    fn err(model: &ExportModel) -> String {
        encode_glb(model).unwrap_err().to_string()
    }

    #[test]
    fn inconsistent_primitives_are_errors() {
        let mut m = one_triangle([0.0, 1.0, 0.0]);
        m.primitives[0].indices.push(7);
        assert_eq!(err(&m), "primitive 0: 4 indices is not a multiple of 3");
        m.primitives[0].indices.extend([0, 9]);
        assert_eq!(
            err(&m),
            "primitive 0: index 3 is 7, but there are 3 vertices"
        );

        let mut m = one_triangle([0.0, 1.0, 0.0]);
        m.primitives[0].normals_local.pop();
        assert!(err(&m).contains("normals_local has 2 values"));

        let mut m = one_triangle([0.0, 1.0, 0.0]);
        m.origin[1] = f64::NAN;
        assert!(err(&m).contains("origin [0.0, NaN, 0.0] is not finite"));

        let mut m = one_triangle([f32::NAN, 1.0, 0.0]);
        assert_eq!(
            err(&m),
            "primitive 0: vertex 0: positions_local is not finite"
        );
        m.primitives[0].positions_local[0] = [0.0; 3];
        m.primitives[0].normals_local[2] = [0.0; 3];
        assert_eq!(err(&m), "primitive 0: vertex 2: normal has zero length");
    }

    #[test]
    fn dangling_references_are_errors() {
        let mut m = one_triangle([0.0, 1.0, 0.0]);
        m.primitives[0].material = 3;
        assert!(err(&m).contains("material 3 does not exist"));

        let mut m = one_triangle([0.0, 1.0, 0.0]);
        m.primitives[0].feature_ids = Some(vec![0; 3]);
        assert!(err(&m).contains("feature id 0 does not exist (0 features)"));

        let mut m = one_triangle([0.0, 1.0, 0.0]);
        m.materials[0].occlusion_texture = Some(TextureRef::light_map(0, 0));
        assert!(err(&m).contains("image 0 does not exist"));

        let mut m = city_block();
        m.primitives[0].uv1 = None;
        assert_eq!(
            err(&m),
            "primitive 0: material 0 reads TEXCOORD_1, but uv1 is missing"
        );

        let mut m = city_block();
        m.images[0].mime = ImageMime::Png;
        assert!(err(&m).contains("bytes are not image/png"));
    }

    #[test]
    fn feature_ids_beyond_float_precision_are_errors() {
        let mut m = one_triangle([0.0, 1.0, 0.0]);
        m.primitives[0].feature_ids = Some(vec![MAX_FLOAT_FEATURE_ID + 1; 3]);
        assert!(matches!(
            encode_glb(&m),
            Err(ExportError::FeatureIdTooLarge { .. })
        ));
    }
}
