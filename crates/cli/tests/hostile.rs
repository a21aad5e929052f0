//! The binary against hostile input and hostile surroundings (issue 14 and
//! the robustness points of issue 16): outputs that are inputs, planted
//! links, folders as outputs, closed pipes, control characters in names.
//! Each test is named after the finding it protects.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn district() -> PathBuf {
    repo().join("examples/district.gml")
}

/// A scratch folder of this test's own, emptied first.
fn scratch(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("hostile")
        .join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch folder");
    dir
}

fn skylit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_skylit"))
}

fn run(cmd: &mut Command) -> Output {
    cmd.stdin(Stdio::null()).output().expect("run skylit")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A one-building CityJSON whose object id is `id` (JSON-escaped here),
/// with one broken ring so that a diagnostic names the object.
fn cityjson_with_id(id_json: &str) -> String {
    format!(
        r#"{{"type":"CityJSON","version":"2.0","transform":{{"scale":[1,1,1],"translate":[0,0,0]}},
"metadata":{{"referenceSystem":"https://www.opengis.net/def/crs/EPSG/0/25833"}},
"CityObjects":{{"{id_json}":{{"type":"Building","geometry":[{{"type":"MultiSurface","lod":"2",
"boundaries":[[[0,1,2,3]],[[4,5,6,7]],[[0,1]]],"semantics":{{"surfaces":[{{"type":"RoofSurface"}},{{"type":"WallSurface"}}],"values":[0,1,1]}}}}]}}}},
"vertices":[[0,0,10],[10,0,10],[10,10,10],[0,10,10],[0,0,0],[10,0,0],[10,0,10],[0,0,10]]}}"#
    )
}

mod outputs {
    use super::*;

    #[test]
    fn issue_14_5_bake_refuses_to_write_over_its_input() {
        let dir = scratch("bake_over_input");
        let model = dir.join("d.gml");
        std::fs::copy(district(), &model).unwrap();
        let before = std::fs::read(&model).unwrap();
        std::fs::hard_link(&model, dir.join("hard.glb")).unwrap();
        for output in [model.clone(), dir.join("hard.glb")] {
            let out = run(skylit()
                .args(["bake", "--texel-size", "2", "--rays", "16", "-q", "-o"])
                .arg(&output)
                .arg(&model));
            assert!(!out.status.success(), "{output:?}");
            assert!(stderr(&out).contains("is an input"), "{}", stderr(&out));
        }
        assert_eq!(std::fs::read(&model).unwrap(), before);
    }

    #[test]
    fn issue_20_bake_format_writes_the_citygml_copy_with_the_glb_or_alone() {
        let dir = scratch("formats");
        let model = dir.join("d.gml");
        std::fs::copy(district(), &model).unwrap();
        let before = std::fs::read(&model).unwrap();
        let bake = |args: &[&str], output: Option<&Path>| {
            let mut cmd = skylit();
            cmd.args(["bake", "--texel-size", "2", "--rays", "16", "-q"])
                .args(args);
            if let Some(o) = output {
                cmd.arg("-o").arg(o);
            }
            run(cmd.arg(&model))
        };
        // both: every output named after -o
        let out = bake(&["--format", "glb,citygml"], Some(&dir.join("both/x.glb")));
        assert!(out.status.success(), "{}", stderr(&out));
        for f in ["x.glb", "x.gml", "x_lightmap_0.png"] {
            assert!(dir.join("both").join(f).is_file(), "{f}");
        }
        let copy = std::fs::read_to_string(dir.join("both/x.gml")).unwrap();
        assert!(copy.contains("<app:theme>skylit</app:theme>"));
        assert!(copy.contains("skylit_sky_view"));
        // the copy alone, without -o: beside the input, never over it, no GLB
        let out = bake(&["--format", "citygml", "--light-theme", "light"], None);
        assert!(out.status.success(), "{}", stderr(&out));
        let copy = std::fs::read_to_string(dir.join("d_skylit.gml")).unwrap();
        assert!(copy.contains("<app:theme>light</app:theme>"));
        assert!(!dir.join("d.glb").exists() && !dir.join("d_skylit.glb").exists());
        // a copy named like its input is refused before anything is written
        let out = bake(&["--format", "citygml"], Some(&model));
        assert!(!out.status.success());
        assert!(stderr(&out).contains("is an input"), "{}", stderr(&out));
        assert_eq!(std::fs::read(&model).unwrap(), before);
    }

    #[test]
    fn issue_20_bake_format_cityjson_writes_the_copy_in_the_input_s_own_format() {
        let dir = scratch("formats_cityjson");
        let model = dir.join("d.city.json");
        std::fs::copy(repo().join("examples/district.city.json"), &model).unwrap();
        let before = std::fs::read(&model).unwrap();
        let bake = |args: &[&str], input: &Path, output: Option<&Path>| {
            let mut cmd = skylit();
            cmd.args(["bake", "--texel-size", "2", "--rays", "16", "-q"])
                .args(args);
            if let Some(o) = output {
                cmd.arg("-o").arg(o);
            }
            run(cmd.arg(input))
        };
        // both: every output named after -o
        let out = bake(
            &["--format", "glb,cityjson"],
            &model,
            Some(&dir.join("both/x.glb")),
        );
        assert!(out.status.success(), "{}", stderr(&out));
        for f in ["x.glb", "x.city.json", "x_lightmap_0.png"] {
            assert!(dir.join("both").join(f).is_file(), "{f}");
        }
        let copy = std::fs::read_to_string(dir.join("both/x.city.json")).unwrap();
        assert!(copy.contains("\"skylit\":{\"values\""));
        assert!(copy.contains("\"image\":\"x_lightmap_0.png\""));
        assert!(copy.contains("skylit_sky_view"));
        assert!(
            stderr(&out).contains("CityJSON 2.0: texture theme 'skylit'"),
            "{}",
            stderr(&out)
        );
        // the copy alone, without -o: beside the input, never over it, no GLB
        let out = bake(
            &["--format", "cityjson", "--light-theme", "light"],
            &model,
            None,
        );
        assert!(out.status.success(), "{}", stderr(&out));
        let copy = std::fs::read_to_string(dir.join("d_skylit.city.json")).unwrap();
        assert!(copy.contains("\"light\":{\"values\""));
        assert!(!dir.join("d.glb").exists() && !dir.join("d_skylit.glb").exists());
        // a CityJSONSeq stays one: .city.jsonl, one line a feature
        if let Some(shared) = skylit_testkit::data("cityjsonseq_v2.0_3dbag/3dbag_b2.city.jsonl") {
            let seq = dir.join("s.city.jsonl");
            std::fs::copy(&shared, &seq).unwrap();
            let out = bake(&["--format", "cityjson"], &seq, None);
            assert!(out.status.success(), "{}", stderr(&out));
            let copy = std::fs::read_to_string(dir.join("s_skylit.city.jsonl")).unwrap();
            let input = std::fs::read_to_string(&shared).unwrap();
            assert_eq!(copy.lines().count(), input.lines().count());
            assert!(
                stderr(&out).contains("CityJSONSeq 2.0 (2 features"),
                "{}",
                stderr(&out)
            );
        }
        // a copy named like its input, or another format than the input's, is refused
        let out = bake(&["--format", "cityjson"], &model, Some(&model));
        assert!(!out.status.success());
        assert!(stderr(&out).contains("is an input"), "{}", stderr(&out));
        let out = bake(&["--format", "citygml"], &model, None);
        assert!(!out.status.success());
        assert!(stderr(&out).contains("no CityGML"), "{}", stderr(&out));
        let out = bake(&["--format", "cityjson"], &district(), None);
        assert!(!out.status.success());
        assert!(
            stderr(&out).contains("no CityJSON file"),
            "{}",
            stderr(&out)
        );
        assert_eq!(std::fs::read(&model).unwrap(), before);
    }

    #[test]
    fn issue_14_5_probe_refuses_to_write_over_its_inputs() {
        let dir = scratch("probe_over_input");
        let points = dir.join("p.csv");
        std::fs::write(&points, "x,y,z\n391000,5820000,40\n").unwrap();
        for output in [points.clone(), district()] {
            let out = run(skylit()
                .arg("probe")
                .arg(district())
                .arg("--points")
                .arg(&points)
                .arg("-q")
                .arg("-o")
                .arg(&output));
            assert!(!out.status.success());
            let err = stderr(&out);
            assert!(err.contains("is an input") || err.contains(".csv"), "{err}");
        }
        assert_eq!(
            std::fs::read_to_string(&points).unwrap(),
            "x,y,z\n391000,5820000,40\n"
        );
    }

    #[test]
    fn issue_14_5_an_extension_that_does_not_match_what_is_written_is_refused() {
        let dir = scratch("extensions");
        for name in ["d.gltf", "d.b3dm", "d.gml"] {
            let out = run(skylit()
                .args(["bake", "--texel-size", "2", "--rays", "16", "-q", "-o"])
                .arg(dir.join(name))
                .arg(district()));
            assert!(!out.status.success(), "{name}");
            assert!(stderr(&out).contains("name it .glb"), "{}", stderr(&out));
        }
        let out = run(skylit()
            .args(["render", "--texel-size", "2", "--rays", "16", "-q", "-o"])
            .arg(dir.join("x.jpg"))
            .arg(district()));
        assert!(stderr(&out).contains("name it .png"), "{}", stderr(&out));
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            0,
            "nothing written"
        );
    }

    #[test]
    fn issue_14_8_a_folder_as_output_writes_nothing() {
        let dir = scratch("folder_output");
        std::fs::create_dir(dir.join("existing_dir.glb")).unwrap();
        std::fs::create_dir(dir.join("sub")).unwrap();
        for output in ["existing_dir.glb", "sub/"] {
            let out = run(skylit()
                .args(["bake", "--texel-size", "2", "--rays", "16", "-q", "-o"])
                .arg(format!("{}/{output}", dir.display()))
                .arg(district()));
            assert!(!out.status.success(), "{output}");
            assert!(stderr(&out).contains("is a folder"), "{}", stderr(&out));
        }
        let mut names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        assert_eq!(
            names,
            ["existing_dir.glb", "sub"],
            "no PNG beside, none in the parent"
        );
    }

    #[test]
    fn issue_14_1_a_link_planted_at_the_temporary_name_is_not_followed() {
        let dir = scratch("planted_link");
        let victim = dir.join("v.txt");
        std::fs::write(&victim, "VICTIM\n").unwrap();
        std::fs::create_dir(dir.join("p")).unwrap();
        std::os::unix::fs::symlink(&victim, dir.join("p/x.glb.tmp")).unwrap();
        std::os::unix::fs::symlink(&victim, dir.join("p/x_lightmap_0.png.tmp")).unwrap();
        let out = run(skylit()
            .args(["bake", "--texel-size", "2", "--rays", "16", "-q", "-o"])
            .arg(dir.join("p/x.glb"))
            .arg(district()));
        assert!(out.status.success(), "{}", stderr(&out));
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "VICTIM\n");
        let glb = std::fs::symlink_metadata(dir.join("p/x.glb")).unwrap();
        assert!(glb.file_type().is_file());
    }

    #[test]
    fn issue_14_9_a_non_utf8_output_name_is_refused_not_renamed() {
        use std::os::unix::ffi::OsStrExt;
        let dir = scratch("non_utf8");
        let name = std::ffi::OsStr::from_bytes(b"caf\xe9.glb");
        let out = run(skylit()
            .args(["bake", "--texel-size", "2", "--rays", "16", "-q", "-o"])
            .arg(dir.join(name))
            .arg(district()));
        assert!(!out.status.success());
        assert!(stderr(&out).contains("UTF-8"), "{}", stderr(&out));
        assert!(!dir.join("skylit.glb").exists());
    }
}

mod terminal {
    use super::*;

    #[test]
    fn issue_16_6_a_closed_pipe_ends_info_and_probe_quietly_with_0() {
        let dir = scratch("broken_pipe");
        let points = dir.join("p.csv");
        let mut csv = String::from("x,y,z\n");
        for i in 0..5000 {
            csv.push_str(&format!("{},{},30\n", 390950 + i % 100, 5819950 + i / 100));
        }
        std::fs::write(&points, csv).unwrap();
        let mut info = skylit();
        info.arg("info").arg(district());
        let mut probe = skylit();
        probe
            .arg("probe")
            .arg(district())
            .arg("--points")
            .arg(&points)
            .args(["--rays", "8", "-q"]);
        for cmd in [&mut info, &mut probe] {
            let mut child = cmd
                .stdin(Stdio::null())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            drop(child.stdout.take()); // the reader goes away at once, as `| head -0` would
            let out = child.wait_with_output().unwrap();
            let err = stderr(&out);
            assert!(out.status.success(), "{:?}: {err}", out.status);
            assert!(
                !err.contains("panicked") && !err.contains("Broken pipe"),
                "{err}"
            );
        }
    }

    #[test]
    fn issue_14_7_control_characters_in_object_ids_are_escaped() {
        let dir = scratch("escapes");
        let model = dir.join("evil.city.json");
        std::fs::write(
            &model,
            cityjson_with_id("B\\u001b]0;pwned\\u0007\\u001b[2J"),
        )
        .unwrap();
        let info = run(skylit().arg("info").arg(&model));
        let glb = dir.join("evil.glb");
        let bake = run(skylit()
            .args(["bake", "--texel-size", "1", "--rays", "8", "-q", "-o"])
            .arg(&glb)
            .arg(&model));
        for out in [&info, &bake] {
            let all = [&out.stdout[..], &out.stderr[..]].concat();
            assert!(
                !all.contains(&0x1b) && !all.contains(&0x07),
                "{}",
                String::from_utf8_lossy(&all)
            );
        }
        for out in [&info, &bake] {
            let all = [&out.stdout[..], &out.stderr[..]].concat();
            let all = String::from_utf8_lossy(&all);
            assert!(
                all.contains("B\\u{1b}]0;pwned\\u{7}\\u{1b}[2J"),
                "the id, escaped: {all}"
            );
        }
    }

    #[test]
    fn issue_14_13_progress_lines_where_stderr_is_not_a_terminal() {
        let dir = scratch("progress_lines");
        let bake = |quiet: bool| {
            let mut cmd = skylit();
            cmd.args(["bake", "--texel-size", "2", "--rays", "16", "-o"])
                .arg(dir.join("x.glb"))
                .arg(district());
            if quiet {
                cmd.arg("-q");
            }
            run(&mut cmd)
        };
        let loud = stderr(&bake(false));
        assert!(loud.contains("skylit: writing\n"), "{loud}");
        let quiet = stderr(&bake(true));
        assert!(!quiet.contains("skylit: writing"), "{quiet}");
    }

    #[test]
    fn issue_14_12_strict_makes_error_level_diagnostics_a_failure() {
        let dir = scratch("strict");
        let model = dir.join("broken.city.json");
        std::fs::write(&model, cityjson_with_id("B1")).unwrap();
        let plain = run(skylit().arg("info").arg(&model));
        assert_eq!(plain.status.code(), Some(0), "{}", stderr(&plain));
        let strict = run(skylit().args(["info", "--strict"]).arg(&model));
        assert_eq!(strict.status.code(), Some(2), "{}", stderr(&strict));
        assert!(stderr(&strict).contains("--strict"), "{}", stderr(&strict));
        let bake = run(skylit()
            .args([
                "bake",
                "--strict",
                "--texel-size",
                "1",
                "--rays",
                "8",
                "-q",
                "-o",
            ])
            .arg(dir.join("b.glb"))
            .arg(&model));
        assert_eq!(bake.status.code(), Some(2), "{}", stderr(&bake));
        assert!(dir.join("b.glb").is_file(), "the outputs are still written");
    }

    #[test]
    fn issue_14_11_an_error_says_its_cause_once() {
        let out = run(skylit().args(["bake", "/nonexistent/skylit.gml", "-q"]));
        assert!(!out.status.success());
        let err = stderr(&out);
        let cause = "No such file or directory";
        assert_eq!(err.matches(cause).count(), 1, "{err}");
    }

    #[test]
    fn issue_14_11_summaries_use_the_users_words_not_debug_forms() {
        let dir = scratch("words");
        let info = run(skylit().arg("info").arg(district()));
        let text = String::from_utf8_lossy(&info.stdout).into_owned();
        assert!(text.contains("(projected, metres)"), "{text}");
        assert!(!text.contains("Projected {"), "{text}");
        let json = run(skylit().args(["info", "--json"]).arg(district()));
        let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
        let crs = &v["crs"];
        assert_eq!(crs["kind"], "projected", "{crs}");
        assert_eq!(crs["xy_to_m"], 1.0, "{crs}");
        assert_eq!(crs["epsg"], 25833, "{crs}");
        // A file that names no reference system is told so, not that "" is unknown.
        let bare = dir.join("bare.gml");
        let gml = std::fs::read_to_string(district()).unwrap();
        let without = gml.replace(
            "srsName=\"urn:ogc:def:crs,crs:EPSG::25833,crs:EPSG::7837\"",
            "",
        );
        assert_ne!(gml, without, "the example names its CRS this way");
        std::fs::write(&bare, without).unwrap();
        let info = run(skylit().arg("info").arg(&bare));
        let all = format!("{}{}", String::from_utf8_lossy(&info.stdout), stderr(&info));
        assert!(
            all.contains("(none given) (coordinates read as metres)"),
            "{all}"
        );
        assert!(!all.contains("not recognised"), "{all}");
        let bake = run(skylit()
            .args(["bake", "--texel-size", "2", "--rays", "16", "-q", "-o"])
            .arg(dir.join("x.glb"))
            .args(["--sky", "cie-overcast"])
            .arg(district()));
        let err = stderr(&bake);
        assert!(err.contains("cie-overcast sky"), "{err}");
        assert!(!err.contains("CieOvercast"), "{err}");
    }

    #[test]
    fn issue_14_9_probe_refuses_points_and_normals_it_cannot_place() {
        let dir = scratch("probe_non_finite");
        for (name, csv, says) in [
            ("far.csv", "x,y,z\n1e300,5820000,40\n", "too far"),
            (
                "normal.csv",
                "x,y,z,nx,ny,nz\n391000,5820000,40,1e300,1e300,1e300\n",
                "ok",
            ),
        ] {
            let points = dir.join(name);
            std::fs::write(&points, csv).unwrap();
            let out = run(skylit()
                .arg("probe")
                .arg(district())
                .arg("--points")
                .arg(&points)
                .args(["--rays", "8", "-q"]));
            let text = String::from_utf8_lossy(&out.stdout).into_owned();
            assert!(!text.contains("NaN"), "{name}: {text}");
            if says == "ok" {
                // a normal of 1e300 is a direction like any other
                assert!(out.status.success(), "{name}: {}", stderr(&out));
            } else {
                assert!(!out.status.success(), "{name}");
                assert!(stderr(&out).contains(says), "{name}: {}", stderr(&out));
                assert!(
                    stderr(&out).contains(":2:"),
                    "names the line: {}",
                    stderr(&out)
                );
            }
        }
    }
}
