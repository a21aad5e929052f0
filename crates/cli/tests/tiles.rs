//! `skylit tiles` as a process: killed halfway (SIGKILL) and started again
//! it ends with the same bytes as a run that was never stopped, and it
//! leaves nothing of the killed run behind.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A scratch folder for one test, emptied first.
fn scratch(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch folder");
    dir
}

fn tiles(out: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_skylit"));
    c.current_dir(repo())
        .args(["tiles", "examples/district.gml", "--tile-size", "64"])
        .args(["--texel-size", "0.5", "--rays", "64", "-q", "-o"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

#[test]
fn a_killed_run_started_again_gives_the_same_bytes() {
    let whole = scratch("tiles-whole");
    let out = tiles(&whole).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // the bake's default sampling, recorded with the tileset
    let tileset: serde_json::Value =
        serde_json::from_slice(&std::fs::read(whole.join("tileset.json")).unwrap()).unwrap();
    let recorded = &tileset["asset"]["extras"]["skylit"];
    assert_eq!(recorded["rays"], 64);
    assert_eq!(recorded["sampling"], "3 interleaved global sets");
    assert_eq!(recorded["direction_sets"], 3);

    // the same run, killed once a few tiles are done
    let killed = scratch("tiles-killed");
    let mut child = tiles(&killed).spawn().unwrap();
    let done = killed.join(".skylit/done");
    let start = Instant::now();
    loop {
        let n = std::fs::read_dir(&done).map(|d| d.count()).unwrap_or(0);
        if n >= 3 || start.elapsed() > Duration::from_secs(600) {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap(); // SIGKILL: no clean-up of any kind
    child.wait().unwrap();
    assert!(
        !killed.join("tileset.json").exists(),
        "the run finished before it could be killed"
    );

    // started again: it keeps the finished tiles and ends like the whole run
    let out = tiles(&killed).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    skylit_testkit::tree::assert_same_files(&whole, &killed, "the killed run started again");
}

#[test]
fn a_second_run_on_a_busy_folder_is_refused() {
    let dir = scratch("tiles-busy");
    std::fs::create_dir_all(dir.join(".skylit")).unwrap();
    // this test's own process holds the lock
    std::fs::write(dir.join(".skylit/lock"), std::process::id().to_string()).unwrap();
    let out = tiles(&dir).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("another skylit tiles run"), "{err}");
    assert!(!dir.join("tileset.json").exists());
}
