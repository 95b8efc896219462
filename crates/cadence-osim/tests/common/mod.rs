//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::collections::HashMap;
use std::path::{Path, PathBuf};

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

/// One sampled state of a reference fixture written by tools/reference: scalar values keyed by
/// (quantity, name) and indexed values keyed by (quantity, name, index).
#[derive(Default)]
pub struct Sample {
    pub scalar: HashMap<(String, String), f64>,
    pub indexed: HashMap<(String, String, String), f64>,
}

/// Read a fixture CSV (`sample,quantity,name,index,value`) into its samples.
pub fn read_fixture(path: &Path) -> Vec<Sample> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut samples: Vec<Sample> = vec![];
    for (ln, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), 5, "{}:{}", path.display(), ln + 1);
        let k: usize = f[0].parse().unwrap();
        let v: f64 = f[4].parse().unwrap();
        while samples.len() <= k {
            samples.push(Sample::default());
        }
        if f[3].is_empty() {
            samples[k].scalar.insert((f[1].into(), f[2].into()), v);
        } else {
            samples[k].indexed.insert((f[1].into(), f[2].into(), f[3].into()), v);
        }
    }
    samples
}

/// The text of a file in tests/fixtures.
pub fn fixture_text(name: &str) -> String {
    std::fs::read_to_string(fixtures().join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Line (1-based) of the first occurrence of `needle` in `text`.
pub fn line_of(text: &str, needle: &str) -> usize {
    text[..text.find(needle).unwrap_or_else(|| panic!("{needle} not in text"))].matches('\n').count() + 1
}

/// The force and the torque about `origin` that `applied` puts on `body` (ground frame), as
/// OpenSim's force record values give them.
pub fn load_on_body(applied: &cadence_model::force::AppliedForces<f64>, body: usize, origin: cadence_model::spatial::Vec3<f64>) -> ([f64; 3], [f64; 3]) {
    let (mut force, mut torque) = ([0.0; 3], [0.0; 3]);
    for l in applied.loads.iter().filter(|l| l.body == body) {
        let t = (l.point - origin).cross(&l.force) + l.torque;
        for i in 0..3 {
            force[i] += l.force.0[i];
            torque[i] += t.0[i];
        }
    }
    (force, torque)
}
