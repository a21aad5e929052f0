//! The examples in `examples/` are valid by the formats' own validators, and
//! they are exactly what `scripts/make_example_city.py` (the district) and
//! `scripts/make_check_example.py` (the town of misplaced buildings) write;
//! `skylit check` on the town writes its files and picks its exit codes.
//!
//! The validators are external programs that `scripts/test` installs:
//! `xmllint` (Debian package libxml2-utils) with the offline schemas in
//! `<repo>/../shared/schemas`, and `cjval` (`cargo install cjval --locked
//! --features build-binary`). A missing program fails the test with the
//! install step; a missing `shared/schemas` folder skips the CityGML check
//! with a printed note (a failure under `SKYLIT_REQUIRE_DATA`), as for all
//! shared data.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use skylit_testkit::{repo, temp_dir};

fn example(name: &str) -> PathBuf {
    repo().join("examples").join(name)
}

/// `<repo>/../shared/schemas`, or `None` (with a note) when it is missing
/// (a failure under `SKYLIT_REQUIRE_DATA`).
fn schemas() -> Option<PathBuf> {
    skylit_testkit::shared("schemas/catalog.xml").map(|catalog| catalog.with_file_name(""))
}

/// Runs a program, failing with the install step when it is not there.
fn run(cmd: &mut Command, install: &str) -> Output {
    let program = cmd.get_program().to_string_lossy().into_owned();
    match cmd.output() {
        Ok(out) => out,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            panic!("`{program}` is not installed; run scripts/test (it installs it) or: {install}")
        }
        Err(e) => panic!("could not run `{program}`: {e}"),
    }
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

mod citygml {
    use super::*;

    const INSTALL: &str = "apt-get install libxml2-utils";

    /// xmllint against every CityGML 2.0 module, offline, through the catalog.
    fn xmllint(schemas: &Path, file: &Path) -> Output {
        run(
            Command::new("xmllint")
                .current_dir(schemas)
                .env("XML_CATALOG_FILES", schemas.join("catalog.xml"))
                .args(["--nonet", "--noout", "--schema"])
                .arg(schemas.join("wrappers/citygml-2.0-all.xsd"))
                .arg(file),
            INSTALL,
        )
    }

    #[test]
    fn district_gml_validates_against_citygml_2_0_schemas() {
        let Some(schemas) = schemas() else { return };
        let out = xmllint(&schemas, &example("district.gml"));
        assert!(
            out.status.success(),
            "examples/district.gml does not validate (xmllint exit {:?}):\n{}",
            out.status.code(),
            text(&out)
        );
    }

    /// Guards the check above: a schema that failed to load, or a validator
    /// that accepts anything, would let every file through.
    #[test]
    fn schema_check_rejects_an_unknown_building_element() {
        let Some(schemas) = schemas() else { return };
        let original = std::fs::read_to_string(example("district.gml")).expect("read district.gml");
        let broken = original.replacen(
            "<bldg:measuredHeight",
            "<bldg:bogusHeight>1</bldg:bogusHeight><bldg:measuredHeight",
            1,
        );
        assert_ne!(original, broken, "district.gml has no bldg:measuredHeight");
        let dir = temp_dir("schema_check_rejects");
        let file = dir.join("broken.gml");
        std::fs::write(&file, broken).expect("write broken.gml");

        let out = xmllint(&schemas, &file);
        // Exit 3 is "validation errors"; 5 would mean the schema did not compile.
        assert_eq!(
            out.status.code(),
            Some(3),
            "xmllint should report a validation error:\n{}",
            text(&out)
        );
        assert!(text(&out).contains("bogusHeight"), "{}", text(&out));
    }
}

mod cityjson {
    use super::*;

    const INSTALL: &str = "cargo install cjval --locked --features build-binary";

    /// `cjval --report`, read as (valid, has_warnings). cjval exits 0 even
    /// for invalid files, so the verdict comes from the JSON report.
    fn cjval(file: &Path) -> (bool, bool, String) {
        let out = run(Command::new("cjval").arg("--report").arg(file), INSTALL);
        let report = text(&out);
        assert!(out.status.success(), "cjval failed:\n{report}");
        (
            flag(&report, "valid"),
            flag(&report, "has_warnings"),
            report,
        )
    }

    /// The first `"key": true|false` of the report; the report's top-level
    /// verdicts come before its per-check details.
    fn flag(report: &str, key: &str) -> bool {
        let needle = format!("\"{key}\":");
        let at = report
            .find(&needle)
            .unwrap_or_else(|| panic!("no {needle} in the cjval report:\n{report}"));
        let rest = report[at + needle.len()..].trim_start();
        if rest.starts_with("true") {
            true
        } else if rest.starts_with("false") {
            false
        } else {
            panic!("{needle} is neither true nor false in:\n{report}")
        }
    }

    #[test]
    fn district_city_json_is_valid_without_warnings() {
        let (valid, warnings, report) = cjval(&example("district.city.json"));
        assert!(valid, "examples/district.city.json is invalid:\n{report}");
        assert!(
            !warnings,
            "examples/district.city.json has warnings:\n{report}"
        );
    }

    #[test]
    fn misplaced_city_json_is_valid_without_warnings() {
        let (valid, warnings, report) = cjval(&example("misplaced.city.json"));
        assert!(valid, "examples/misplaced.city.json is invalid:\n{report}");
        assert!(
            !warnings,
            "examples/misplaced.city.json has warnings:\n{report}"
        );
    }

    /// Guards the check above: cjval must see a vertex index out of range.
    #[test]
    fn cjval_check_rejects_a_wrong_vertex_index() {
        let original = std::fs::read_to_string(example("district.city.json"))
            .expect("read district.city.json");
        let broken = original.replacen("\"boundaries\":[[[[", "\"boundaries\":[[[[999999,", 1);
        assert_ne!(
            original, broken,
            "district.city.json has no Solid boundaries"
        );
        let dir = temp_dir("cjval_check_rejects");
        let file = dir.join("broken.city.json");
        std::fs::write(&file, broken).expect("write broken.city.json");

        let (valid, _, report) = cjval(&file);
        assert!(
            !valid,
            "cjval accepted a vertex index out of range:\n{report}"
        );
    }
}

mod generator {
    use super::*;

    /// Someone edited the examples by hand, or changed the script without
    /// regenerating: run `python3 scripts/make_example_city.py` and commit.
    #[test]
    fn examples_are_what_the_generator_writes() {
        let dir = temp_dir("examples_are_what_the_generator_writes");
        let out = run(
            Command::new("python3")
                .arg(repo().join("scripts/make_example_city.py"))
                .arg("--out")
                .arg(&*dir),
            "apt-get install python3",
        );
        assert!(out.status.success(), "generator failed:\n{}", text(&out));
        for name in ["district.gml", "district.city.json"] {
            let fresh = std::fs::read(dir.join(name)).expect("read generated file");
            let committed = std::fs::read(example(name)).expect("read committed example");
            assert!(
                fresh == committed,
                "examples/{name} differs from what scripts/make_example_city.py writes; \
                 regenerate with `python3 scripts/make_example_city.py` and commit"
            );
        }
    }

    /// As above, for `python3 scripts/make_check_example.py`.
    #[test]
    fn check_example_is_what_its_generator_writes() {
        let dir = temp_dir("check_example_is_what_its_generator_writes");
        let out = run(
            Command::new("python3")
                .arg(repo().join("scripts/make_check_example.py"))
                .arg("--out")
                .arg(&*dir),
            "apt-get install python3",
        );
        assert!(out.status.success(), "generator failed:\n{}", text(&out));
        let fresh = std::fs::read(dir.join("misplaced.city.json")).expect("read generated file");
        let committed =
            std::fs::read(example("misplaced.city.json")).expect("read committed example");
        assert!(
            fresh == committed,
            "examples/misplaced.city.json differs from what scripts/make_check_example.py \
             writes; regenerate with `python3 scripts/make_check_example.py` and commit"
        );
    }
}

mod check_command {
    use super::*;

    fn skylit() -> Command {
        Command::new(env!("CARGO_BIN_EXE_skylit"))
    }

    /// 0 when the check ran, findings or not; 3 for a finding of a
    /// `--fail-on` kind; 1 when it could not run.
    #[test]
    fn exit_codes_say_whether_it_ran_and_what_to_fail_on() {
        let town = example("misplaced.city.json");
        let status = |args: &[&str]| {
            let out = skylit()
                .arg("check")
                .arg(&town)
                .args(args)
                .arg("-q")
                .output()
                .unwrap();
            out.status.code()
        };
        assert_eq!(status(&[]), Some(0), "findings alone do not fail");
        assert_eq!(status(&["--fail-on", "floating,sunk"]), Some(3));
        assert_eq!(status(&["--fail-on", "duplicate"]), Some(3));
        let out = skylit()
            .args(["check", "no/such/town.json"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1));
        assert!(text(&out).contains("no/such/town.json"), "{}", text(&out));
        let out = skylit()
            .arg("check")
            .arg(&town)
            .args(["--fail-on", "hovering"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "a usage error");
        assert!(text(&out).contains("floating, sunk"), "{}", text(&out));
    }

    #[test]
    fn check_writes_its_report_geojson_and_summary() {
        let dir = temp_dir("check_writes_its_report_geojson_and_summary");
        let (report, geojson) = (dir.join("report.json"), dir.join("town.geojson"));
        let out = skylit()
            .arg("check")
            .arg(example("misplaced.city.json"))
            .arg("-o")
            .arg(&report)
            .arg("--geojson")
            .arg(&geojson)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", text(&out));
        let summary = String::from_utf8_lossy(&out.stdout);
        for line in [
            "floating     4",
            "sunk         1",
            "gap +4.00 m  float-4 (Building)",
        ] {
            assert!(summary.contains(line), "{line:?} in:\n{summary}");
        }
        let doc: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        assert_eq!(doc["counts"]["floating"], 4);
        let features: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&geojson).unwrap()).unwrap();
        assert_eq!(features["type"], "FeatureCollection");
        // nothing half-written is left behind
        let names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");

        // --json: the report on standard output, the summary on standard error
        let out = skylit()
            .arg("check")
            .arg(example("misplaced.city.json"))
            .args(["--json", "--no-light"])
            .output()
            .unwrap();
        let doc: serde_json::Value =
            serde_json::from_slice(&out.stdout).expect("stdout is the report");
        assert_eq!(doc["options"]["light_rays"], serde_json::Value::Null);
        assert!(String::from_utf8_lossy(&out.stderr).contains("skylit check"));
    }

    /// The README's example summary is what the command prints (less the
    /// files written and the time, which it names only with -o and varies).
    #[test]
    fn readme_example_summary_is_what_check_prints() {
        let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
        let start = readme
            .find("    skylit check  examples/misplaced.city.json\n")
            .expect("the README shows the example summary");
        let shown: Vec<&str> = readme[start..]
            .lines()
            .take_while(|l| l.starts_with("    "))
            .map(|l| &l[4..])
            .filter(|l| !l.trim_start().starts_with("wrote "))
            .collect();
        let out = skylit()
            .current_dir(repo())
            .args(["check", "examples/misplaced.city.json"])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", text(&out));
        let stdout = String::from_utf8_lossy(&out.stdout);
        let printed: Vec<&str> = stdout
            .lines()
            .filter(|l| !l.trim_start().starts_with("time "))
            .collect();
        assert_eq!(
            printed, shown,
            "README.md's example summary differs from what skylit check prints"
        );
    }
}
