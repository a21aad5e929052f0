//! Folders compared file by file: the resume and determinism tests ask that
//! two runs wrote the same files with the same bytes.

use std::path::{Path, PathBuf};

/// Every file below `dir` with its bytes, by path relative to `dir`, sorted.
pub fn files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display())) {
            let path = entry.expect("a folder entry").path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let bytes =
                    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                let rel = path.strip_prefix(dir).expect("below the folder");
                out.push((rel.to_path_buf(), bytes));
            }
        }
    }
    out.sort();
    out
}

/// Panics unless `a` and `b` hold the same files with the same bytes,
/// naming the files that differ; `what` says which run `b` is.
pub fn assert_same_files(a: &Path, b: &Path, what: &str) {
    let (a, b) = (files(a), files(b));
    let names = |v: &[(PathBuf, Vec<u8>)]| v.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    assert_eq!(names(&a), names(&b), "{what} wrote other files");
    let differ: Vec<String> = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| x.1 != y.1)
        .map(|(x, _)| x.0.display().to_string())
        .collect();
    assert!(differ.is_empty(), "{what}: bytes differ in {differ:?}");
}
