//! Test and bench scaffolding shared by skylit's crates: a dev-dependency
//! only, never part of the library.
//!
//! - [`data`], [`bench_city`], [`shared`]: files of the shared folder beside
//!   the repository (`../shared`), or `None` with a note when missing — a
//!   failure instead when `SKYLIT_REQUIRE_DATA` is set (`scripts/test` sets
//!   it), so that a green run means the real-data tests ran.
//! - [`python`]: the Python of the test references (pvlib, Dask), the
//!   virtual environment that `scripts/test` installs.
//! - [`temp_dir`]: a fresh, unique folder per call, removed when dropped.
//! - [`Rng`]: a seeded SplitMix64 stream.
//! - [`synthetic`]: the analytic scenes of `DESIGN.md` with their reference
//!   probe points, built through the scene builder.
//! - [`tree`]: folders compared file by file (same files, same bytes).
//! - [`world`]: triangle soups in f64 world coordinates (quads, closed
//!   boxes, ground squares).
//! - [`fuzz`]: the readers' contract that the fuzz targets check.
//! - [`bench`](mod@bench): the benches' command-line arguments and their bench-city
//!   setup (scene, atlas, a run of charts in the bake's order).

pub mod bench;
pub mod fuzz;
pub mod synthetic;
pub mod textured;
pub mod tree;
pub mod world;

use std::fmt::Display;
use std::ops::Deref;
use std::path::{Path, PathBuf};

use skylit_geom::hash::splitmix64;

/// The variable that makes a missing shared file a failure.
pub const REQUIRE_DATA: &str = "SKYLIT_REQUIRE_DATA";

/// The variable that makes a missing GPU adapter a failure.
pub const REQUIRE_GPU: &str = "SKYLIT_REQUIRE_GPU";

/// Whether the environment variable `var` asks for a failure instead of a
/// skip: set, and neither empty nor `0`.
pub fn required(var: &str) -> bool {
    std::env::var_os(var).is_some_and(|v| !v.is_empty() && v != "0")
}

/// Notes that a check is skipped because of `why`; panics instead when
/// `var` is [`required`].
pub fn skip(var: &str, why: impl Display) {
    if required(var) {
        panic!("{var} is set: {why}");
    }
    eprintln!("skipped: {why} (set {var}=1 to make this a failure)");
}

/// The shared folder beside the repository (`<repo>/../shared`).
pub fn shared_dir() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")).to_path_buf()
}

/// `<repo>/../shared/<rel>`, or `None` with a note when it is missing
/// ([`skip`] under [`REQUIRE_DATA`]).
pub fn shared(rel: &str) -> Option<PathBuf> {
    let p = shared_dir().join(rel);
    if p.exists() {
        Some(p)
    } else {
        skip(REQUIRE_DATA, format_args!("{} is missing", p.display()));
        None
    }
}

/// A real city model of the shared data folder, `<repo>/../shared/data/<rel>`
/// (see [`shared`]).
pub fn data(rel: &str) -> Option<PathBuf> {
    shared(&format!("data/{rel}"))
}

/// The bench city, `<repo>/../shared/bench/city.gml` (see [`shared`]).
pub fn bench_city() -> Option<PathBuf> {
    shared("bench/city.gml")
}

/// The Python interpreter of the tests' PyPI references
/// (`scripts/requirements-test.txt`): `$SKYLIT_PYTHON` (set by
/// `scripts/test`), else `<repo>/target/pyenv/bin/python3` where
/// `scripts/test` puts it, provided it imports every module of `modules`;
/// `None` with a note otherwise ([`skip`] under [`REQUIRE_DATA`]).
pub fn python(modules: &[&str]) -> Option<PathBuf> {
    let python = std::env::var_os("SKYLIT_PYTHON")
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join("target/pyenv/bin/python3"));
    let import = format!("import {}", modules.join(", "));
    let ok = std::process::Command::new(&python)
        .args(["-c", &import])
        .status()
        .is_ok_and(|s| s.success());
    if ok {
        Some(python)
    } else {
        skip(
            REQUIRE_DATA,
            format_args!(
                "{} cannot `{import}` (scripts/test installs scripts/requirements-test.txt there)",
                python.display()
            ),
        );
        None
    }
}

/// Runs a Python `script` with the tests' interpreter ([`python`]), which
/// must import every module of `modules`, and returns its stdout as lines
/// of whitespace-separated numbers; `None` with [`python`]'s note where
/// the modules are missing. Panics when the script fails.
pub fn python_numbers(modules: &[&str], script: &str) -> Option<Vec<Vec<f64>>> {
    let python = python(modules)?;
    let out = std::process::Command::new(python)
        .args(["-c", script])
        .output()
        .expect("the tests' Python runs");
    assert!(
        out.status.success(),
        "python: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(
        String::from_utf8(out.stdout)
            .expect("UTF-8 output")
            .lines()
            .map(|l| {
                l.split_whitespace()
                    .map(|v| v.parse().unwrap_or_else(|e| panic!("{v:?}: {e}")))
                    .collect()
            })
            .collect(),
    )
}

/// The repository root.
pub fn repo() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).to_path_buf()
}

/// The example city of the repository (`examples/district.gml`).
pub fn example_gml() -> PathBuf {
    repo().join("examples/district.gml")
}

/// A fresh folder of its own, removed when dropped; derefs to its path.
#[derive(Debug)]
pub struct TempDir(tempfile::TempDir);

impl Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        self.0.path()
    }
}

impl AsRef<Path> for TempDir {
    fn as_ref(&self) -> &Path {
        self.0.path()
    }
}

/// A fresh, empty folder whose name starts with `skylit-<name>-` and is
/// unique however many tests or processes ask for the same name.
pub fn temp_dir(name: &str) -> TempDir {
    let dir = tempfile::Builder::new()
        .prefix(&format!("skylit-{name}-"))
        .tempdir()
        .unwrap_or_else(|e| panic!("a temporary folder for {name}: {e}"));
    TempDir(dir)
}

/// A SplitMix64 stream: deterministic for a seed, no state beyond it.
#[derive(Debug, Clone)]
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let z = splitmix64(self.0);
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z
    }

    /// Uniform in [0, 1).
    pub fn f32(&mut self) -> f32 {
        skylit_geom::hash::unit_f32(self.next_u64())
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }

    /// A uniform unit vector.
    pub fn unit(&mut self) -> glam::Vec3 {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, std::f32::consts::TAU);
        let r = (1.0 - z * z).max(0.0).sqrt();
        glam::Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_is_the_splitmix64_stream() {
        // the first outputs of SplitMix64 seeded with 0 (Vigna's reference)
        let mut r = Rng(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn temp_dirs_of_one_name_are_distinct_and_removed() {
        let (a, b) = (temp_dir("same"), temp_dir("same"));
        assert_ne!(&*a, &*b);
        let kept = a.to_path_buf();
        assert!(kept.is_dir());
        drop(a);
        assert!(!kept.exists());
    }

    #[test]
    fn required_means_set_and_not_zero() {
        // a name no one sets
        assert!(!required("SKYLIT_TESTKIT_NEVER_SET"));
    }
}
