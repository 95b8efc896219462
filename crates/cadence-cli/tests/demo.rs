//! The README's demo, as a user runs it: it converges, the average crank power is within 1 % of
//! 150 W and the cadence is 90 rpm, and it reports the metabolic rate and gross efficiency.
use std::process::Command;

#[test]
fn demo_converges_at_150_w_and_90_rpm() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let out_dir = std::env::temp_dir().join(format!("cadence-demo-test-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_cadence"))
        .current_dir(root)
        .args(["run", "examples/cycling.toml", "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "Optimal");
    let p = summary["average_power_w"].as_f64().unwrap();
    let c = summary["average_cadence_rpm"].as_f64().unwrap();
    println!("average power {p:.3} W, cadence {c:.3} rpm, {} iterations, {:.2} s", summary["iterations"], summary["solve_time_s"]);
    assert!((p - 150.0).abs() < 1.5, "average power {p}");
    assert!((c - 90.0).abs() < 0.01, "cadence {c}");
    assert!(summary["max_violation"].as_f64().unwrap() < 1e-6);
    // The demo's optimum stretches the vasti far past their passive range at top dead centre:
    // said in the output and in summary.json.
    let warnings: Vec<&str> = summary["warnings"].as_array().unwrap().iter().filter_map(|w| w.as_str()).collect();
    assert!(warnings.iter().any(|w| w.starts_with("vasti_r: passive fibre force reaches") && w.contains("x its maximal isometric force")), "{warnings:?}");
    assert!(stdout.contains("warning") && stdout.contains("vasti_r: passive fibre force"), "{stdout}");
    // [task.metabolics]: Umberger 2010 with the basal rate; the gross efficiency is the mean
    // crank power over the mean metabolic rate (measured: 442 W, 33.9 %).
    let m = &summary["metabolics"];
    let (total, eff) = (m["average_total_w"].as_f64().unwrap(), m["gross_efficiency"].as_f64().unwrap());
    assert!((eff - p / total).abs() < 1e-12 && total > 150.0 + m["basal_w"].as_f64().unwrap(), "{m}");
    assert!(stdout.contains("gross efficiency"), "{stdout}");
    for f in ["states.sto", "controls.sto", "outputs.csv", "summary.json"] {
        assert!(out_dir.join(f).exists(), "{f} missing");
    }
    let _ = std::fs::remove_dir_all(&out_dir);
}
