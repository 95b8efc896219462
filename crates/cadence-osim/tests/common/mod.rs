//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// `shared/data`, found by walking up from this crate (the workspace keeps it at `../shared`).
/// `None` (and a printed note) when it is not there, so tests can skip instead of failing.
pub fn shared_data() -> Option<PathBuf> {
    let mut dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    loop {
        for candidate in [dir.join("shared/data"), dir.join("../shared/data")] {
            if candidate.is_dir() {
                return Some(candidate);
            }
        }
        if !dir.pop() {
            eprintln!("shared/data not found above {}: skipping this test", env!("CARGO_MANIFEST_DIR"));
            return None;
        }
    }
}

pub fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

/// Relative-plus-absolute closeness: |a - b| <= tol * (1 + max(|a|, |b|)).
pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}
