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
use skylit::render::{render, CameraChoice, RenderOptions, RenderSettings};
use skylit_atlas::{Atlas, AtlasOptions};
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
        sun: Default::default(),
        facade: Some(Default::default()),
    };
    match bake(&options, &Quiet) {
        Ok(_) => "baked without error".into(),
        Err(e) => e.to_string(),
    }
}

/// Reads `path` into a scene, builds its BVH and its atlas at 1 m texels,
/// and says what came out: "N triangles, M charts" and the atlas warnings.
fn scene_and_atlas(path: &Path) -> String {
    let mut loaded =
        match skylit::pipeline::load(&[path.to_path_buf()], &ReadOptions::default(), &Quiet) {
            Ok(l) => l,
            Err(e) => return e.to_string(),
        };
    let bvh = skylit::pipeline::occluders(&mut loaded, &Quiet);
    let options = AtlasOptions {
        texel_size_m: Some(1.0),
        ..AtlasOptions::default()
    };
    match Atlas::build(&loaded.scene, &options) {
        Ok(atlas) => {
            atlas.assert_no_overlap(&loaded.scene);
            let mut text = format!(
                "{} triangles ({} in the BVH), {} charts",
                loaded.scene.triangles.len(),
                bvh.triangle_count(),
                atlas.charts.len()
            );
            let atlas_warnings = atlas.warnings.iter().map(|w| w.to_string());
            for w in loaded.warnings.iter().cloned().chain(atlas_warnings) {
                text.push_str("; ");
                text.push_str(&w);
            }
            text
        }
        Err(e) => e.to_string(),
    }
}

/// Renders `path` (baked on the fly at 2 m texels, 16 rays) into a small PNG.
fn render_text(path: &Path) -> String {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("hostile-render/view.png");
    let _ = std::fs::create_dir_all(out.parent().unwrap());
    let options = RenderOptions {
        inputs: vec![path.to_path_buf()],
        output: out,
        read: ReadOptions::default(),
        atlas: AtlasOptions {
            texel_size_m: Some(2.0),
            ..AtlasOptions::default()
        },
        ao: AoSettings {
            sampling: skylit_sky::Sampling::PerPoint { rays: 16 },
            ..AoSettings::default()
        },
        camera: CameraChoice::Oblique,
        fov_deg: 40.0,
        width: 160,
        height: 100,
        settings: RenderSettings::default(),
        compare: false,
        highlight: None,
    };
    match render(&options, &Quiet) {
        Ok(s) => format!(
            "rendered {} textures; {}",
            s.textures,
            s.warnings.join("; ")
        ),
        Err(e) => e.to_string(),
    }
}

/// One case: what it runs, the text its answer (the error, or what came
/// out) must hold, its memory bound.
struct Case {
    name: &'static str,
    run: Box<dyn Fn() -> String>,
    holds: &'static str,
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
            holds: "raise the cap with --limit text-mib=N",
            bound_mib: 300.0,
        },
        Case {
            name: "issue_14_3_gml_attribute_of_160_mib_stops_at_the_text_cap",
            run: Box::new({
                let p = file("attribute-value.gml.gz");
                move || read_error(&p, default)
            }),
            holds: "raise the cap with --limit text-mib=N",
            bound_mib: 300.0,
        },
        Case {
            name: "issue_14_3_gml_text_node_of_160_mib_stops_at_the_text_cap",
            run: Box::new({
                let p = file("string-attribute.gml.gz");
                move || read_error(&p, default)
            }),
            holds: "raise the cap with --limit text-mib=N",
            bound_mib: 300.0,
        },
        Case {
            name: "issue_14_3_cityjson_document_over_its_cap_stops_there",
            run: Box::new({
                let p = file("attribute.city.json.gz");
                move || read_error(&p, small_document)
            }),
            holds: "raise the cap with --limit document-mib=N",
            bound_mib: 160.0,
        },
        Case {
            name: "issue_14_3_cityjsonseq_line_of_160_mib_stops_at_the_line_cap",
            run: Box::new({
                let p = file("line.city.jsonl.gz");
                move || read_error(&p, default)
            }),
            holds: "raise the cap with --limit text-mib=N",
            bound_mib: 300.0,
        },
        Case {
            name: "issue_14_3_a_micrometre_texel_is_refused_before_any_texel_exists",
            run: Box::new(|| {
                bake_error(
                    AoSettings {
                        sampling: skylit_sky::Sampling::PerPoint { rays: 1 },
                        ..AoSettings::default()
                    },
                    AtlasOptions {
                        texel_size_m: Some(1e-6),
                        ..AtlasOptions::default()
                    },
                )
            }),
            holds: "raise the cap with --limit texels=N",
            bound_mib: 200.0,
        },
        Case {
            name: "issue_14_3_four_billion_rays_are_refused_before_any_direction_exists",
            run: Box::new(|| {
                bake_error(
                    AoSettings {
                        sampling: skylit_sky::Sampling::PerPoint { rays: u32::MAX },
                        ..AoSettings::default()
                    },
                    AtlasOptions::default(),
                )
            }),
            holds: "rays is more than 65536",
            bound_mib: 100.0,
        },
        Case {
            name: "issue_14_3_one_polygon_named_100_000_times_in_its_object_is_one_polygon",
            run: Box::new({
                let p = file("xlink-local.gml.gz");
                move || scene_and_atlas(&p)
            }),
            holds: "2 triangles (2 in the BVH), 1 charts",
            bound_mib: 150.0,
        },
        Case {
            name: "issue_14_3_one_polygon_named_100_000_times_by_another_object_comes_in_once",
            run: Box::new({
                let p = file("xlink-other-object.gml.gz");
                move || scene_and_atlas(&p)
            }),
            holds: "4 triangles (4 in the BVH), 2 charts",
            bound_mib: 150.0,
        },
        Case {
            name: "issue_14_3_one_polygon_shared_by_100_000_objects_has_no_quadratic_atlas",
            run: Box::new({
                let p = file("xlink-shared.gml.gz");
                move || scene_and_atlas(&p)
            }),
            holds: "200002 triangles (200002 in the BVH), 100001 charts",
            bound_mib: 600.0,
        },
        Case {
            name: "issue_14_3_ten_thousand_copies_of_a_polygon_in_one_building_stay_linear",
            run: Box::new({
                let p = file("identical-polygons.gml.gz");
                move || scene_and_atlas(&p)
            }),
            holds: "20000 triangles (20000 in the BVH), 10000 charts",
            bound_mib: 200.0,
        },
        Case {
            name: "issue_14_3_ten_thousand_copies_in_one_surface_are_split_by_polygon",
            run: Box::new({
                let p = file("identical-polygons-one-surface.gml.gz");
                move || scene_and_atlas(&p)
            }),
            holds: "20000 triangles overlap in their plane; split into 10000 charts",
            bound_mib: 200.0,
        },
        Case {
            name: "issue_14_4_a_100_000_spike_star_roof_is_one_chart_that_nothing_overlaps",
            run: Box::new({
                let p = file("star-roof.gml.gz");
                move || {
                    // the sweep's triangles cover the star once: no
                    // fallback note, no overlap split, no overlap warning
                    let text = scene_and_atlas(&p);
                    if text.contains("overlap") || text.contains("fallback") {
                        text
                    } else {
                        format!("clean: {text}")
                    }
                }
            }),
            holds: "clean: 99998 triangles (99998 in the BVH), 1 charts",
            bound_mib: 200.0,
        },
        Case {
            name: "issue_14_3_render_of_a_16384_pixel_texture_decodes_it_downsampled",
            run: Box::new({
                let p = file("huge-texture.gml");
                move || render_text(&p)
            }),
            holds: "rendered 1 textures",
            bound_mib: 400.0,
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
        let ok = error.contains(case.holds) && peak < case.bound_mib;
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
