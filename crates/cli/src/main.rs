//! The `skylit` command line.
fn main() {}
