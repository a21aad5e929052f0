//! Memory bounds on hostile input (issue 14, finding 3).
//!
//! `scripts/hostile_corpus.py` writes files that are small on disk and
//! large when expanded (gzip), each aimed at one cap. Every case here reads
//! one of them (or asks for one oversized run) with the caps in force and
//! asserts the error a user sees and that the peak resident memory of this
//! process stays under the case's bound, far below the expanded size. The
//! peak is `VmHWM` in `/proc/self/status`, reset before each case through
//! `/proc/self/clear_refs`; the cases run one after another in one process
//! (`harness = false`), so a peak belongs to its case. Where the kernel
//! refuses the reset, the peak since the start is checked, which only makes
//! the test stricter.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use skylit::bake::{bake, BakeOptions};
use skylit::progress::Quiet;
use skylit_atlas::AtlasOptions;
use skylit_bake::ao::AoSettings;
use skylit_read::{read_path, CollectedModel, ReadLimits, ReadOptions, MIB};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The corpus, written once per run into this test's own folder.
fn corpus() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("hostile-corpus");
    let _ = std::fs::remove_dir_all(&dir);
    let status = Command::new("python3")
        .arg(repo().join("scripts/hostile_corpus.py"))
        .arg(&dir)
        .status()
        .expect("python3 runs scripts/hostile_corpus.py (Debian package python3)");
    assert!(status.success(), "hostile_corpus.py failed");
    dir
}

/// Peak resident memory of this process, MiB.
fn peak_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    let kb: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmHWM in /proc/self/status");
    kb / 1024.0
}

/// Resets the peak to the present resident size (Linux: write 5 to clear_refs).
fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

fn read_error(path: &Path, limits: ReadLimits) -> String {
    let options = ReadOptions {
        limits,
        ..ReadOptions::default()
    };
    match read_path(path, &options, &mut CollectedModel::default()) {
        Ok(_) => "read without error".into(),
        Err(e) => e.to_string(),
    }
}

fn bake_error(ao: AoSettings, atlas: AtlasOptions) -> String {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("hostile-bake/x.glb");
    let options = BakeOptions {
        inputs: vec![repo().join("examples/district.gml")],
        output: Some(out),
        read: ReadOptions::default(),
        atlas,
        ao,
        mode: Default::default(),
        max_edge_m: None,
        occlusion: Default::default(),
        png16: false,
        look: Default::default(),
        visibility: Default::default(),
    };
    match bake(&options, &Quiet) {
        Ok(_) => "baked without error".into(),
        Err(e) => e.to_string(),
    }
}

/// One case: what it runs, the text its error must hold, its memory bound.
struct Case {
    name: &'static str,
    run: Box<dyn Fn() -> String>,
    error_holds: &'static str,
    bound_mib: f64,
}

fn main() -> ExitCode {
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    let dir = corpus();
    let file = |name: &str| dir.join(name);
    let default = ReadLimits::default();
    let small_document = ReadLimits {
        max_document_bytes: 64 * MIB,
        ..default
    };
    let cases = [
        Case {
            name: "issue_14_3_gml_poslist_of_160_mib_whitespace_stops_at_the_text_cap",
            run: Box::new({
                let p = file("poslist-whitespace.gml.gz");
                move || read_error(&p, default)
            }),
            error_holds: "raise the cap with --limit text-mib=N",
            bound_mib: 300.0,
        },
        Case {
            name: "issue_14_3_gml_attribute_of_160_mib_stops_at_the_text_cap",
            run: Box::new({
                let p = file("attribute-value.gml.gz");
                move || read_error(&p, default)
            }),
            error_holds: "raise the cap with --limit text-mib=N",
            bound_mib: 300.0,
        },
        Case {
            name: "issue_14_3_gml_text_node_of_160_mib_stops_at_the_text_cap",
            run: Box::new({
                let p = file("string-attribute.gml.gz");
                move || read_error(&p, default)
            }),
            error_holds: "raise the cap with --limit text-mib=N",
            bound_mib: 300.0,
        },
        Case {
            name: "issue_14_3_cityjson_document_over_its_cap_stops_there",
            run: Box::new({
                let p = file("attribute.city.json.gz");
                move || read_error(&p, small_document)
            }),
            error_holds: "raise the cap with --limit document-mib=N",
            bound_mib: 160.0,
        },
        Case {
            name: "issue_14_3_cityjsonseq_line_of_160_mib_stops_at_the_line_cap",
            run: Box::new({
                let p = file("line.city.jsonl.gz");
                move || read_error(&p, default)
            }),
            error_holds: "raise the cap with --limit text-mib=N",
            bound_mib: 300.0,
        },
        Case {
            name: "issue_14_3_a_micrometre_texel_is_refused_before_any_texel_exists",
            run: Box::new(|| {
                bake_error(
                    AoSettings {
                        rays: 1,
                        ..AoSettings::default()
                    },
                    AtlasOptions {
                        texel_size_m: Some(1e-6),
                        ..AtlasOptions::default()
                    },
                )
            }),
            error_holds: "raise the cap with --limit texels=N",
            bound_mib: 200.0,
        },
        Case {
            name: "issue_14_3_four_billion_rays_are_refused_before_any_direction_exists",
            run: Box::new(|| {
                bake_error(
                    AoSettings {
                        rays: u32::MAX,
                        ..AoSettings::default()
                    },
                    AtlasOptions::default(),
                )
            }),
            error_holds: "rays is more than 65536",
            bound_mib: 100.0,
        },
    ];

    let (mut passed, mut failed) = (0, 0);
    for case in &cases {
        if filter
            .as_ref()
            .is_some_and(|f| !case.name.contains(f.as_str()))
        {
            continue;
        }
        reset_peak();
        let error = (case.run)();
        let peak = peak_mib();
        let ok = error.contains(case.error_holds) && peak < case.bound_mib;
        if ok {
            passed += 1;
            println!("test {} ... ok (peak {peak:.0} MiB)", case.name);
        } else {
            failed += 1;
            println!(
                "test {} ... FAILED: peak {peak:.0} MiB (bound {} MiB), error: {error}",
                case.name, case.bound_mib
            );
        }
    }
    println!(
        "\ntest result: {}. {passed} passed; {failed} failed",
        if failed == 0 { "ok" } else { "FAILED" }
    );
    if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
