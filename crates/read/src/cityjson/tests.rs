//! Fuzz-style inputs (truncations, flipped bytes, deep nesting) read from
//! memory: whatever the bytes, the reader returns an error or a well-formed
//! model, and never panics.

use std::io::Cursor;

use super::{read_cityjson, read_cityjson_seq};
use crate::input::InputContext;
use crate::{CollectedModel, ReadError, ReadOptions, ReadReport};

/// A shared data file's bytes, or `None` (with a note) when it is missing.
fn data(rel: &str) -> Option<Vec<u8>> {
    skylit_testkit::data(rel).map(|p| std::fs::read(p).unwrap())
}

fn read_text(
    text: &[u8],
    seq: bool,
    options: &ReadOptions,
) -> Result<(CollectedModel, ReadReport), ReadError> {
    let ctx = InputContext {
        file: if seq { "fuzz.city.jsonl" } else { "fuzz.json" }.into(),
        base_dir: std::env::temp_dir().join("skylit-cityjson-fuzz-none"),
        zip: None,
        zip_members: Vec::new(),
    };
    let mut model = CollectedModel::default();
    let report = if seq {
        read_cityjson_seq(&mut Cursor::new(text), &ctx, options, &mut model)
    } else {
        read_cityjson(&mut Cursor::new(text), &ctx, options, &mut model)
    }?;
    Ok((model, report))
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

const HEADER: &str = r#"{"type":"CityJSON","version":"2.0","transform":{"scale":[1,1,1],"translate":[0,0,0]},"CityObjects":{},"vertices":[]}"#;

fn feature(id: &str) -> String {
    format!(
        r#"{{"type":"CityJSONFeature","id":"{id}","CityObjects":{{"{id}":{{"type":"Building","geometry":[{{"type":"MultiSurface","lod":"1","boundaries":[[[0,1,2]]]}}]}}}},"vertices":[[0,0,0],[1,0,0],[1,1,0]]}}"#
    )
}

/// xorshift64*: a fixed-seed byte source, so failures reproduce.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
}

/// Any outcome but a panic is fine; what comes out must be well formed.
fn survive(bytes: &[u8], seq: bool) {
    if let Ok((model, _)) = read_text(bytes, seq, &ReadOptions::default()) {
        assert_well_formed(&model);
    }
}

fn samples() -> Vec<(Vec<u8>, bool)> {
    let mut out = vec![
        (INSTANCES_SAMPLE.as_bytes().to_vec(), false),
        (
            format!("{HEADER}\n{}\n{}\n", feature("a"), feature("b")).into_bytes(),
            true,
        ),
    ];
    for (rel, seq) in [
        ("cityjsonseq_v2.0_3dbag/3dbag_b2.city.json", false),
        ("cityjsonseq_v2.0_3dbag/3dbag_b2.city.jsonl", true),
        (
            "cityjson_v1.1_rotterdam_subset_textured/rotterdam_subset.json",
            false,
        ),
    ] {
        if let Some(p) = data(rel) {
            out.push((p, seq));
        }
    }
    out
}

const INSTANCES_SAMPLE: &str = r#"{"type":"CityJSON","version":"2.0","transform":{"scale":[0.01,0.01,0.01],"translate":[1000,2000,0]},"CityObjects":{"tree":{"type":"SolitaryVegetationObject","geometry":[{"type":"GeometryInstance","template":0,"boundaries":[0],"transformationMatrix":[2,0,0,0,0,2,0,0,0,0,2,0,0,0,0,1]}]},"b":{"type":"Building","geometry":[{"type":"MultiSolid","lod":"2","boundaries":[[[[[0,1,2]]]]],"material":{"m":{"values":[[[0]]]}},"texture":{"m":{"values":[[[[[0,0,1,2]]]]]}}}]}},"vertices":[[100,200,300],[0,0,0],[1,1,1]],"appearance":{"materials":[{"diffuseColor":[1,0,0]}],"textures":[{"type":"PNG","image":"a.png"}],"vertices-texture":[[0,0],[1,0],[1,1]]},"geometry-templates":{"templates":[{"type":"MultiSurface","lod":"3","boundaries":[[[0,1,2,3]]]}],"vertices-templates":[[0,0,0],[1,0,0],[1,1,0],[0,1,0]]}}"#;

#[test]
fn truncated_files_never_panic() {
    for (bytes, seq) in samples() {
        let step = (bytes.len() / 150).max(1);
        for cut in (0..bytes.len()).step_by(step) {
            survive(&bytes[..cut], seq);
        }
    }
}

#[test]
fn flipped_bytes_never_panic() {
    let mut rng = Rng(0x5EED_C17F);
    let alphabet = b"[]{},:\"0123456789-.e null";
    for (bytes, seq) in samples() {
        for _ in 0..150 {
            let mut b = bytes.clone();
            for _ in 0..1 + rng.next() % 4 {
                let i = (rng.next() % b.len() as u64) as usize;
                b[i] = if rng.next().is_multiple_of(2) {
                    alphabet[(rng.next() % alphabet.len() as u64) as usize]
                } else {
                    rng.next() as u8
                };
            }
            survive(&b, seq);
        }
    }
}

#[test]
fn deeply_nested_arrays_are_errors_not_stack_overflows() {
    let deep = |n: usize| format!("{}0{}", "[".repeat(n), "]".repeat(n));
    let doc = format!(
        r#"{{"type":"CityJSON","version":"2.0","CityObjects":{{"b":{{"type":"Building","geometry":[{{"type":"MultiSurface","lod":"2","boundaries":{}}}]}}}},"vertices":[]}}"#,
        deep(100_000)
    );
    // raw members are skipped without recursion; typed parsing stops at
    // serde_json's depth limit: either way one geometry is lost
    for depth in [100_000, 60] {
        let doc = doc.replace(&deep(100_000), &deep(depth));
        let (model, report) = read_text(doc.as_bytes(), false, &ReadOptions::default()).unwrap();
        assert_eq!(report.diagnostics.count_of("geometry-malformed"), 1);
        assert_eq!(model.objects.len(), 1);
    }
    let top = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    assert!(matches!(
        read_text(top.as_bytes(), false, &ReadOptions::default()),
        Err(ReadError::Malformed { .. })
    ));
    let seq = format!("{HEADER}\n{}\n{}\n", deep(100_000), feature("a"));
    let (model, report) = read_text(seq.as_bytes(), true, &ReadOptions::default()).unwrap();
    assert_eq!(model.objects.len(), 1);
    assert_eq!(report.diagnostics.count_of("seq-line-malformed"), 1);
}

#[test]
fn versions_after_2_0_are_read_with_a_warning() {
    let text = br#"{"type":"CityJSON","version":"3.0","CityObjects":{},"vertices":[]}"#;
    let (model, report) = read_text(text, false, &ReadOptions::default()).unwrap();
    assert_eq!(model.header.unwrap().version, "3.0");
    assert_eq!(report.diagnostics.count_of("version-unknown"), 1);
    for old in ["0.9", "0.6", "x", ""] {
        let text = format!(r#"{{"type":"CityJSON","version":"{old}","CityObjects":{{}}}}"#);
        assert!(matches!(
            read_text(text.as_bytes(), false, &ReadOptions::default()),
            Err(ReadError::UnsupportedVersion { .. })
        ));
    }
}
