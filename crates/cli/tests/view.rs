//! `skylit view` end to end: the binary bakes the example city in memory
//! (or reads a GLB), serves it, answers only its own files, stops on
//! Ctrl-C, and — in headless Chromium, driven by `scripts/viewer-test.mjs`
//! through playwright-core — draws the city with and without AO, splits,
//! and picks the tower by its gml:id.
//!
//! The browser test needs Debian's chromium (`scripts/test` installs it)
//! and `npm ci` in the repository root; it is skipped with a note when
//! `SKYLIT_SKIP_NODE=1` or when no chromium is installed.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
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
    let hint = "run `npm ci` in the repository root (or set SKYLIT_SKIP_NODE=1 to skip)";
    assert!(
        repo()
            .join("node_modules/playwright-core/package.json")
            .is_file(),
        "playwright-core is not installed: {hint}"
    );
    let view = View::start(&[&["examples/district.gml"][..], &QUICK_BAKE].concat());
    let mut node = Command::new("node")
        .current_dir(repo())
        .arg("scripts/viewer-test.mjs")
        .arg(&view.url)
        .env("SKYLIT_CHROMIUM", &chromium)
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
    let deadline = Instant::now() + Duration::from_secs(180);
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
    let exit = exit.expect("scripts/viewer-test.mjs ran over 180 s");
    assert!(exit.success(), "viewer checks failed:\n{out}{err}");
    assert!(out.contains("viewer-test: all checks passed"), "{out}");
}
