//! `cadence sweep` of an inverse study: Moco's exampleMocoInverse with the knee-load goal at two
//! weights. The cases converge, the heavier weight lowers the peak knee forces, results.csv
//! lists them and is the same with 1 and 2 jobs, and `--resume` keeps finished cases and redoes
//! a deleted one from its parent's files with the same result (to round-off).

#[macro_use]
mod common;

use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cadence-inverse-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sweep(study: &Path, data: &Path, out: &Path, extra: &[&str]) -> String {
    let mut args = vec!["sweep", study.to_str().unwrap(), "--data", data.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = common::cadence(&args);
    let (stdout, stderr) = common::text(&o);
    assert!(o.status.success(), "{stdout}\n{stderr}");
    stdout
}

#[test]
fn inverse_study_sweeps_are_deterministic_and_resumable() {
    let shared = data_or_skip!();
    let data = shared.join("moco-examples/example3DWalking");
    let examples = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/inverse3d");
    let mut text = std::fs::read_to_string(examples.join("walking.toml")).unwrap();
    text.push_str("\n[[task.joint_load]]\njoint = \"walker_knee_r\"\nweight = 1e-7\n\n[[task.joint_load]]\njoint = \"walker_knee_l\"\nweight = 1e-7\n");
    text.push_str("\n[sweep.grid]\n\"task.joint_load.*.weight\" = [1e-7, 1e-6]\n");
    let dir = scratch("study");
    let study = dir.join("walking-knee-sweep.toml");
    std::fs::write(&study, text).unwrap();
    let (a, b) = (dir.join("a"), dir.join("b"));
    let printed = sweep(&study, &data, &a, &["--jobs", "2"]);
    assert!(printed.contains("[2/2]"), "{printed}");
    sweep(&study, &data, &b, &["--jobs", "1"]);
    let results = std::fs::read_to_string(a.join("results.csv")).unwrap();
    assert_eq!(results, std::fs::read_to_string(b.join("results.csv")).unwrap(), "results.csv depends on --jobs");
    let rows: Vec<Vec<&str>> = results.lines().map(|l| l.split(',').collect()).collect();
    let col = |name: &str| rows[0].iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name} in {:?}", rows[0]));
    let (status, knee, from) = (col("status"), col("walker_knee_r_peak_force_n"), col("warm_start_from"));
    assert_eq!(rows.len(), 3);
    for r in &rows[1..] {
        assert_eq!(r[status], "Optimal", "{r:?}");
    }
    let peak = |r: &Vec<&str>| r[knee].parse::<f64>().unwrap();
    println!("peak right knee force {} N at 1e-7, {} N at 1e-6", peak(&rows[1]), peak(&rows[2]));
    assert!(peak(&rows[2]) < peak(&rows[1]));
    assert_eq!(rows[2][from], rows[1][0], "the second case starts from the first");
    col("max_equilibrium_error");
    // The case's summary.json names the case and where it started.
    let second = a.join(rows[2][0]);
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(second.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["case"], rows[2][0]);
    assert_eq!(s["warm_start_from"], rows[1][0]);
    assert!(s["warm_start"].as_str().unwrap().contains("the solution of case"), "{}", s["warm_start"]);
    // --resume keeps both; with the second deleted, it is solved again from the first's files.
    let kept = sweep(&study, &data, &a, &["--resume"]);
    assert_eq!(kept.matches("kept").count(), 2, "{kept}");
    std::fs::remove_dir_all(&second).unwrap();
    let redone = sweep(&study, &data, &a, &["--resume"]);
    assert_eq!(redone.matches("kept").count(), 1, "{redone}");
    assert!(redone.contains(&format!("from case {}", rows[1][0])), "{redone}");
    // The same solve: the files hold the data's time (`t + t0`), shifted back by floating-point
    // subtraction, so the start agrees to round-off, not bit for bit as a cycling case's does;
    // every column but the equilibrium's round-off-level error is the same.
    let again = std::fs::read_to_string(a.join("results.csv")).unwrap();
    let eq = col("max_equilibrium_error");
    for (r1, r2) in results.lines().zip(again.lines()).skip(1) {
        let (c1, c2): (Vec<&str>, Vec<&str>) = (r1.split(',').collect(), r2.split(',').collect());
        for (k, (x, y)) in c1.iter().zip(&c2).enumerate() {
            if k == eq {
                assert!(x.parse::<f64>().unwrap() < 1e-10 && y.parse::<f64>().unwrap() < 1e-10, "{x} {y}");
            } else {
                assert_eq!(x, y, "column {} differs after --resume: {r1} / {r2}", rows[0][k]);
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
