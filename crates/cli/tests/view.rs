//! `skylit view` end to end: the binary bakes the example city in memory
//! (or reads a GLB, or serves a tileset's folder), serves it, answers only
//! its own files, stops on Ctrl-C, and — in headless Chromium, driven by
//! `scripts/viewer-test.mjs` through playwright-core — draws the city with
//! and without AO, splits, and picks the tower by its gml:id, from one GLB
//! and streamed from the example city's tileset. The same tileset is
//! loaded into CesiumJS (`scripts/cesium-test.mjs`): drawn, and changed by
//! skylit's occlusion shader.
//!
//! The browser tests need Debian's chromium (`scripts/test` installs it)
//! and `npm ci` in the repository root; they are skipped with a note when
//! `SKYLIT_SKIP_NODE=1` or when no chromium is installed.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{mpsc, OnceLock};
use std::time::{Duration, Instant};

use skylit_testkit::{repo, temp_dir};

/// Flags that keep the example city's bake to about a second: coarse
/// texels, few rays (the light is noisy but clearly there).
const QUICK_BAKE: [&str; 4] = ["--texel-size", "1", "--rays", "32"];

/// A running `skylit view`; killed when dropped.
struct View {
    child: Child,
    url: String,
    addr: String,
    stdout: mpsc::Receiver<String>,
}

impl View {
    /// Starts `skylit view ARGS --no-open --port 0` and waits for its URL.
    fn start(args: &[&str]) -> View {
        let mut child = Command::new(env!("CARGO_BIN_EXE_skylit"))
            .current_dir(repo())
            .arg("view")
            .args(args)
            .args(["--no-open", "--port", "0", "--quiet"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start skylit view");
        let (tx, rx) = mpsc::channel();
        let out = child.stdout.take().expect("stdout");
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let deadline = Instant::now() + Duration::from_secs(120);
        let url = loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let line = rx
                .recv_timeout(left)
                .unwrap_or_else(|_| panic!("skylit view printed no URL in time"));
            if let Some(at) = line.find("http://") {
                break line[at..].trim().to_string();
            }
        };
        let addr = url
            .trim_start_matches("http://")
            .trim_end_matches('/')
            .to_string();
        View {
            child,
            url,
            addr,
            stdout: rx,
        }
    }

    /// Sends `raw` bytes and returns the whole answer.
    fn raw(&self, raw: &[u8]) -> Vec<u8> {
        let mut s = TcpStream::connect(&self.addr).expect("connect");
        s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
        s.write_all(raw).unwrap();
        let mut out = Vec::new();
        s.read_to_end(&mut out).expect("read answer");
        out
    }

    fn get(&self, method: &str, target: &str) -> (String, Vec<u8>) {
        let req = format!("{method} {target} HTTP/1.1\r\nHost: {}\r\n\r\n", self.addr);
        let answer = self.raw(req.as_bytes());
        let end = answer
            .windows(4)
            .position(|w| w == b"\r\n\r\n")
            .expect("a response head");
        let head = String::from_utf8_lossy(&answer[..end]).into_owned();
        (head, answer[end + 4..].to_vec())
    }
}

impl Drop for View {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn status(head: &str) -> u16 {
    head.split(' ')
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0)
}

#[test]
fn view_serves_the_page_and_the_model_and_nothing_else() {
    let view = View::start(&[&["examples/district.gml"][..], &QUICK_BAKE].concat());
    assert!(view.url.starts_with("http://127.0.0.1:"), "{}", view.url);

    // the page, its modules and the model
    let (head, body) = view.get("GET", "/");
    assert_eq!(status(&head), 200, "{head}");
    assert!(head.contains("Content-Type: text/html"), "{head}");
    assert!(String::from_utf8_lossy(&body).contains("main.js"));
    let (head, _) = view.get("GET", "/main.js");
    assert!(head.contains("Content-Type: text/javascript"), "{head}");
    let (head, glb) = view.get("GET", "/model.glb");
    assert_eq!(status(&head), 200, "{head}");
    assert!(head.contains("Content-Type: model/gltf-binary"), "{head}");
    assert_eq!(&glb[..4], b"glTF");
    let (head, body) = view.get("HEAD", "/model.glb");
    assert!(body.is_empty());
    assert!(
        head.contains(&format!("Content-Length: {}\r\n", glb.len())),
        "{head}"
    );

    // traversal, other files, other methods
    for target in [
        "/../Cargo.toml",
        "/../../../etc/passwd",
        "/%2e%2e/%2e%2e/Cargo.toml",
        "/%2E%2E%2FCargo.toml",
        "/..%2F..%2FCargo.toml",
        "/%252e%252e/Cargo.toml",
        "/..\\Cargo.toml",
        "//etc/passwd",
        "/crates/viewer/web/main.js",
        "/examples/district.gml",
        "/Cargo.toml",
        "http://127.0.0.1/../Cargo.toml",
    ] {
        let (head, body) = view.get("GET", target);
        assert_eq!(status(&head), 404, "{target}: {head}");
        assert!(
            !String::from_utf8_lossy(&body).contains("[workspace]"),
            "{target}"
        );
    }
    let (head, _) = view.get("POST", "/model.glb");
    assert_eq!(status(&head), 405, "{head}");
    let answer = view.raw(b"GET / HTTP/1.1\r\nHost: attacker.example\r\n\r\n");
    assert!(answer.starts_with(b"HTTP/1.1 421 "), "DNS rebinding host");
}

#[cfg(unix)]
#[test]
fn view_stops_cleanly_on_ctrl_c() {
    let mut view = View::start(&[&["examples/district.gml"][..], &QUICK_BAKE].concat());
    let pid = view.child.id().to_string();
    let sent = Command::new("kill").args(["-INT", &pid]).status();
    assert!(sent.is_ok_and(|s| s.success()), "kill -INT {pid}");
    let deadline = Instant::now() + Duration::from_secs(20);
    let exit = loop {
        if let Some(s) = view.child.try_wait().expect("wait") {
            break s;
        }
        assert!(Instant::now() < deadline, "skylit view did not stop");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(exit.success(), "exit status {exit}");
    let said: Vec<String> = view.stdout.try_iter().collect();
    assert!(said.iter().any(|l| l.contains("stopped")), "{said:?}");
}

#[test]
fn view_serves_a_glb_as_it_is_and_refuses_other_files() {
    let dir = temp_dir("view_glb");
    let glb = dir.join("district.glb");
    let baked = Command::new(env!("CARGO_BIN_EXE_skylit"))
        .current_dir(repo())
        .args(["bake", "examples/district.gml", "--quiet", "-o"])
        .arg(&glb)
        .args(QUICK_BAKE)
        .output()
        .expect("run skylit bake");
    assert!(baked.status.success(), "{baked:?}");
    let bytes = std::fs::read(&glb).unwrap();
    let view = View::start(&[glb.to_str().unwrap()]);
    let (_, served) = view.get("GET", "/model.glb");
    assert!(served == bytes, "the GLB is served byte for byte");
    drop(view);

    let fake = dir.join("fake.glb");
    std::fs::write(&fake, "<CityModel/>").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_skylit"))
        .args(["view", "--no-open"])
        .arg(&fake)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not a GLB"), "{err}");
}

/// The example city as 3D Tiles, baked once for the tests that need it:
/// 64 m tiles (a tree of several levels) and few rays, in cargo's
/// temporary folder for tests (replaced on every run).
fn example_tileset() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("view-example-tiles");
        let _ = std::fs::remove_dir_all(&dir);
        let out = Command::new(env!("CARGO_BIN_EXE_skylit"))
            .current_dir(repo())
            .args([
                "tiles",
                "examples/district.gml",
                "--quiet",
                "--tile-size",
                "64",
            ])
            .args(QUICK_BAKE)
            .arg("-o")
            .arg(dir.join("tiles"))
            .output()
            .expect("run skylit tiles");
        assert!(out.status.success(), "skylit tiles: {out:?}");
        dir.join("tiles")
    })
}

#[test]
fn view_serves_a_tileset_from_its_folder_and_nothing_else() {
    // a folder with a tileset, a hidden record, links out and a file beside it
    let dir = temp_dir("view_tileset_folder");
    let tiles = dir.join("tiles");
    std::fs::create_dir_all(tiles.join("content/0/0")).unwrap();
    std::fs::create_dir_all(tiles.join(".skylit/done")).unwrap();
    let tileset = r#"{"asset":{"version":"1.1"},"geometricError":1,"root":{"geometricError":0,
        "boundingVolume":{"region":[0.2,0.9,0.2001,0.9001,0,10]},"content":{"uri":"content/0/0/0.glb"}}}"#;
    std::fs::write(tiles.join("tileset.json"), tileset).unwrap();
    let glb = b"glTF\x02\x00\x00\x00tile bytes";
    std::fs::write(tiles.join("content/0/0/0.glb"), glb).unwrap();
    std::fs::write(tiles.join(".skylit/done/0-0-0.json"), "record").unwrap();
    std::fs::write(dir.join("outside.json"), "outside").unwrap();
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(dir.join("outside.json"), tiles.join("leak.json")).unwrap();
        std::os::unix::fs::symlink(&dir, tiles.join("up")).unwrap();
        std::os::unix::fs::symlink(repo().join("Cargo.toml"), tiles.join("cargo.json")).unwrap();
    }
    let view = View::start(&[tiles.join("tileset.json").to_str().unwrap()]);

    // what the page is told, the tileset and its content, byte for byte
    let (head, body) = view.get("GET", "/view.json");
    assert_eq!(status(&head), 200, "{head}");
    let body = String::from_utf8_lossy(&body);
    assert!(
        body.contains(r#""kind":"tileset","url":"/tileset/tileset.json""#),
        "{body}"
    );
    let (head, body) = view.get("GET", "/tileset/tileset.json");
    assert_eq!(status(&head), 200, "{head}");
    assert!(head.contains("Content-Type: application/json"), "{head}");
    assert_eq!(body, tileset.as_bytes());
    let (head, body) = view.get("GET", "/tileset/content/0/0/0.glb");
    assert!(head.contains("Content-Type: model/gltf-binary"), "{head}");
    assert_eq!(body, glb);
    let (head, body) = view.get("HEAD", "/tileset/content/0/0/0.glb");
    assert!(body.is_empty());
    assert!(
        head.contains(&format!("Content-Length: {}\r\n", glb.len())),
        "{head}"
    );

    // nothing outside the folder, nothing hidden, no other file types, no model
    for target in [
        "/tileset/../outside.json",
        "/tileset/../../../Cargo.toml",
        "/tileset/%2e%2e/outside.json",
        "/tileset/%2E%2E%2Foutside.json",
        "/tileset/..%2Foutside.json",
        "/tileset/..\\outside.json",
        "/tileset//etc/passwd",
        "/tileset/.skylit/done/0-0-0.json",
        "/tileset/leak.json",
        "/tileset/up/outside.json",
        "/tileset/cargo.json",
        "/tileset/content",
        "/tileset/",
        "/outside.json",
        "/model.glb",
        "/Cargo.toml",
        "http://127.0.0.1/tileset/../outside.json",
    ] {
        let (head, body) = view.get("GET", target);
        assert_eq!(status(&head), 404, "{target}: {head}");
        let body = String::from_utf8_lossy(&body);
        assert!(
            !body.contains("outside") && !body.contains("record") && !body.contains("[workspace]"),
            "{target}: {body}"
        );
    }
    drop(view);

    // a tileset.json that is not one
    let fake = dir.join("fake");
    std::fs::create_dir_all(&fake).unwrap();
    std::fs::write(fake.join("tileset.json"), r#"{"type":"CityJSON"}"#).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_skylit"))
        .args(["view", "--no-open"])
        .arg(&fake)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not a 3D Tiles tileset"), "{err}");
}

/// Debian's chromium, or `None` with a note (and with SKYLIT_SKIP_NODE=1).
fn chromium() -> Option<PathBuf> {
    if std::env::var("SKYLIT_SKIP_NODE").as_deref() == Ok("1") {
        eprintln!("note: SKYLIT_SKIP_NODE=1: headless viewer test skipped");
        return None;
    }
    let path = std::env::var_os("SKYLIT_CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    if path.is_file() {
        Some(path)
    } else {
        eprintln!(
            "note: no chromium at {} (scripts/test installs it); headless viewer test skipped",
            path.display()
        );
        None
    }
}

#[test]
fn view_in_headless_chromium_draws_splits_and_picks() {
    let Some(chromium) = chromium() else {
        return;
    };
    let view = View::start(&[&["examples/district.gml"][..], &QUICK_BAKE].concat());
    let out = node(&chromium, &["scripts/viewer-test.mjs", &view.url]);
    assert!(out.contains("viewer-test: all checks passed"), "{out}");
}

/// The textured PLATEAU model in the viewer: fewer draw calls on the
/// facade atlas than with every source image as its own material, as the
/// viewer counts them.
#[test]
fn view_draws_the_textured_model_in_fewer_calls_with_the_facade_atlas() {
    let Some(chromium) = chromium() else {
        return;
    };
    let Some(model) = skylit_testkit::data(
        "plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml",
    ) else {
        return;
    };
    let dir = skylit_testkit::temp_dir("view-facade");
    let draw_calls = |extra: &[&str]| {
        let glb = dir.join(format!("plateau{}.glb", extra.len()));
        let baked = Command::new(env!("CARGO_BIN_EXE_skylit"))
            .arg("bake")
            .arg(&model)
            .arg("-o")
            .arg(&glb)
            .args(["--texel-size", "2", "--rays", "8", "-q"])
            .args(extra)
            .output()
            .expect("run skylit bake");
        assert!(baked.status.success(), "{baked:?}");
        let view = View::start(&[glb.to_str().unwrap()]);
        let out = node(&chromium, &["scripts/viewer-stats.mjs", &view.url]);
        let line = out.lines().rfind(|l| l.starts_with('{')).unwrap_or("");
        let doc: serde_json::Value =
            serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {out}"));
        assert_eq!(doc["problems"], serde_json::json!([]), "{out}");
        doc["stats"]["drawCalls"]
            .as_u64()
            .unwrap_or_else(|| panic!("{out}"))
    };
    let with = draw_calls(&[]);
    let without = draw_calls(&["--no-facade-atlas"]);
    eprintln!(
        "PLATEAU in the viewer: {without} draw calls without the facade atlas, {with} with it"
    );
    assert!(with < without, "{with} with the atlas, {without} without");
}

#[test]
fn view_of_a_tileset_in_headless_chromium_streams_draws_and_picks() {
    let Some(chromium) = chromium() else {
        return;
    };
    let tiles = example_tileset();
    let view = View::start(&[tiles.join("tileset.json").to_str().unwrap()]);
    let out = node(
        &chromium,
        &["scripts/viewer-test.mjs", &view.url, "--tileset"],
    );
    assert!(out.contains("viewer-test: all checks passed"), "{out}");
}

#[test]
fn cesium_draws_the_tileset_and_the_snippet_shows_its_light() {
    let Some(chromium) = chromium() else {
        return;
    };
    let hint = "run `npm ci` in the repository root (or set SKYLIT_SKIP_NODE=1 to skip)";
    assert!(
        repo()
            .join("node_modules/cesium/Build/Cesium/Cesium.js")
            .is_file(),
        "cesium is not installed: {hint}"
    );
    let tiles = example_tileset();
    // where the example city is, from PROJ (its heights are DHHN2016, taken
    // as ellipsoidal without --geoid): the envelope's corners, an open roof
    // and a street canyon's floor (scripts/make_example_city.py: origin
    // 391000 E, 5820000 N; the tower's 20 m square at (250, 180) with its
    // roof 60 m over the ground at 35.65 m; the canyon's street 12 m wide
    // along y = 150, the terrain a plane of 34.2 m + 0.004 x + 0.0025 y)
    let (x0, y0) = (391_000.0, 5_820_000.0);
    let terrain = |x: f64, y: f64| 34.2 + 0.004 * x + 0.0025 * y;
    let corners = [
        (-20.0, -10.0),
        (320.0, -10.0),
        (-20.0, 270.0),
        (320.0, 270.0),
    ];
    let mut points: Vec<[f64; 3]> = corners
        .iter()
        .map(|&(x, y)| [x0 + x, y0 + y, 0.0])
        .collect();
    points.push([x0 + 260.0, y0 + 190.0, 95.65]);
    points.push([x0 + 101.0, y0 + 150.0, terrain(101.0, 150.0)]);
    let geo = lon_lat(&points);
    let lon = |k: usize| geo[k][0];
    let lat = |k: usize| geo[k][1];
    let expect = format!(
        "{:.9},{:.9},{:.9},{:.9},{},{}",
        (0..4).map(lon).fold(f64::INFINITY, f64::min),
        (0..4).map(lat).fold(f64::INFINITY, f64::min),
        (0..4).map(lon).fold(f64::NEG_INFINITY, f64::max),
        (0..4).map(lat).fold(f64::NEG_INFINITY, f64::max),
        34.095,
        95.65
    );
    let roof = format!("roof=tower,{:.9},{:.9},{:.3}", lon(4), lat(4), geo[4][2]);
    let canyon = format!(
        "canyon=terrain_tin,{:.9},{:.9},{:.3}",
        lon(5),
        lat(5),
        geo[5][2]
    );
    let out = node(
        &chromium,
        &[
            "scripts/cesium-test.mjs",
            tiles.to_str().unwrap(),
            "--expect",
            &expect,
            "--point",
            &roof,
            "--point",
            &canyon,
        ],
    );
    assert!(out.contains("cesium-test: all checks passed"), "{out}");
    // the README shows the calls and the shader that were tested
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let page = std::fs::read_to_string(repo().join("scripts/cesium/page.js")).unwrap();
    let module =
        std::fs::read_to_string(repo().join("scripts/cesium/skylit-occlusion.js")).unwrap();
    for line in [
        "baseLayer: false,",
        "terrainProvider: new Cesium.EllipsoidTerrainProvider(),",
        "Cesium.Cesium3DTileset.fromUrl(",
    ] {
        assert!(readme.contains(line) && page.contains(line), "{line}");
    }
    for line in [
        "material.diffuse *= material.occlusion;",
        "material.occlusion = 1.0;",
    ] {
        assert!(readme.contains(line) && module.contains(line), "{line}");
    }
}

/// Longitude, latitude (degrees) and height of UTM 33N points (EPSG:25833)
/// through PROJ's `cs2cs` (Debian proj-bin, installed by scripts/test).
fn lon_lat(points: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let mut child = Command::new("cs2cs")
        .args(["-f", "%.9f", "EPSG:25833", "EPSG:4326"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("cs2cs (Debian package proj-bin, installed by scripts/test)");
    let input: String = points
        .iter()
        .map(|p| format!("{:.3} {:.3} {:.3}\n", p[0], p[1], p[2]))
        .collect();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "cs2cs: {out:?}");
    let geo: Vec<[f64; 3]> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            // EPSG:4326 is latitude first
            let v: Vec<f64> = l.split_whitespace().map(|t| t.parse().unwrap()).collect();
            [v[1], v[0], v[2]]
        })
        .collect();
    assert_eq!(geo.len(), points.len());
    geo
}

/// Runs a node script from the repository root with chromium, its output
/// printed; fails the test if it exits non-zero or runs over 240 s.
fn node(chromium: &Path, args: &[&str]) -> String {
    let hint = "run `npm ci` in the repository root (or set SKYLIT_SKIP_NODE=1 to skip)";
    assert!(
        repo()
            .join("node_modules/playwright-core/package.json")
            .is_file(),
        "playwright-core is not installed: {hint}"
    );
    let mut node = Command::new("node")
        .current_dir(repo())
        .args(args)
        .env("SKYLIT_CHROMIUM", chromium)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("node: {e}: {hint}"));
    // read both pipes on threads so neither fills up; bound the run
    let mut out_pipe = node.stdout.take().unwrap();
    let mut err_pipe = node.stderr.take().unwrap();
    let out = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = out_pipe.read_to_string(&mut s);
        s
    });
    let err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err_pipe.read_to_string(&mut s);
        s
    });
    let deadline = Instant::now() + Duration::from_secs(240);
    let exit = loop {
        if let Some(s) = node.try_wait().expect("wait for node") {
            break Some(s);
        }
        if Instant::now() > deadline {
            let _ = node.kill();
            let _ = node.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let (out, err) = (out.join().unwrap(), err.join().unwrap());
    println!("{out}{err}");
    let exit = exit.unwrap_or_else(|| panic!("{} ran over 240 s", args[0]));
    assert!(exit.success(), "{} failed:\n{out}{err}", args[0]);
    out
}
