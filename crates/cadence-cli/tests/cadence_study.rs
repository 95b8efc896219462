//! examples/cadence-study.toml (Neptune & Hull 1999's three cadences at 265 W) as a user runs
//! it: every cadence converges at 265 W; each case's Neptune & Hull measures agree with its own
//! files (peak force and activation with outputs.csv and states.sto, stress and endurance with
//! the force and F_max); and the findings docs/cadence-study.md reports hold: the summed mean
//! activation, the summed mean force and the metabolic rate are least at 90 rpm, and with their
//! muscle set (the adductor magnus on the gluteus maximus's excitation) every summed measure but
//! iACT is.

use std::path::{Path, PathBuf};
use std::process::Command;

fn read_sto(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let body = &text[text.find("endheader").unwrap()..];
    let mut lines = body.lines().skip(1);
    let labels = lines.next().unwrap().split('\t').map(str::to_string).collect();
    (labels, lines.filter(|l| !l.trim().is_empty()).map(|l| l.split('\t').map(|x| x.parse().unwrap()).collect()).collect())
}

/// `cadence sweep examples/<example> <args>` into a fresh folder, which must succeed; the folder.
fn sweep_example(example: &str, args: &[&str]) -> PathBuf {
    let study = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples").join(example);
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("cadence-cli-{example}"));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_cadence")).args(["sweep", study.to_str().unwrap(), "--out", out.to_str().unwrap()]).args(args).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    out
}

#[test]
fn three_cadences_at_265_w_with_neptune_and_hull_measures() {
    let out = sweep_example("cadence-study.toml", &["--jobs", "2"]);
    let summary = |case: &str| -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(out.join(case).join("summary.json")).unwrap()).unwrap() };
    let mut sums = vec![];
    for (case, rpm) in [("75rpm", 75.0), ("90rpm", 90.0), ("105rpm", 105.0)] {
        let s = summary(case);
        assert_eq!(s["status"], "Optimal", "{case}");
        assert!((s["average_cadence_rpm"].as_f64().unwrap() - rpm).abs() < 1e-6, "{case}");
        // The gear makes a steady `rpm` cost 265 W; the crank speed's fluctuation adds a little.
        let power = s["average_power_w"].as_f64().unwrap();
        assert!((power - 265.0).abs() < 0.1, "{case}: {power} W");
        let mq = &s["muscle_quantities"];
        let (labels, rows) = read_sto(&out.join(case).join("states.sto"));
        let outputs = std::fs::read_to_string(out.join(case).join("outputs.csv")).unwrap();
        let header: Vec<&str> = outputs.lines().next().unwrap().split(',').collect();
        let table: Vec<Vec<f64>> = outputs.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
        for muscle in ["vasti_r", "glut_max_r", "soleus_l"] {
            let q = &mq["muscles"][muscle];
            let a = labels.iter().position(|l| *l == format!("{muscle}_activation")).unwrap();
            let peak_a = rows.iter().map(|r| r[a]).fold(f64::NEG_INFINITY, f64::max);
            // (summary.json's numbers may lose the last bit in the JSON text.)
            assert!((q["peak_activation"].as_f64().unwrap() - peak_a).abs() <= 1e-15, "{case} {muscle}");
            let f = header.iter().position(|h| *h == format!("{muscle}_tendon_force_N")).unwrap();
            let peak_f = table.iter().map(|r| r[f]).fold(f64::NEG_INFINITY, f64::max);
            let got = q["peak_force_n"].as_f64().unwrap();
            assert!((got - peak_f).abs() <= 1e-9 * peak_f, "{case} {muscle}: {got} vs {peak_f}");
            // Stress = 0.8 MPa x F / F_max; endurance = stress^2 at the peak.
            let stress = q["peak_stress_mpa"].as_f64().unwrap();
            let f_max = 0.8 * got / stress;
            assert!(f_max > 1000.0 && f_max < 6000.0, "{case} {muscle}: F_max {f_max}");
            assert!((q["peak_endurance_mpa2"].as_f64().unwrap() - stress * stress).abs() < 1e-12);
            // Integrated activation = mean activation x the revolution's duration.
            let duration = 60.0 / rpm;
            assert!((q["integrated_activation_s"].as_f64().unwrap() - q["mean_activation"].as_f64().unwrap() * duration).abs() < 1e-12);
        }
        let sum = &mq["sum"];
        sums.push([sum["mean_activation"].as_f64().unwrap(), sum["mean_force_n"].as_f64().unwrap(), s["metabolics"]["average_total_w"].as_f64().unwrap()]);
    }
    for (k, what) in ["summed mean activation", "summed mean force", "metabolic rate"].iter().enumerate() {
        let v: Vec<f64> = sums.iter().map(|s| s[k]).collect();
        assert!(v[1] < v[0] && v[1] < v[2], "{what} at 75, 90, 105 rpm: {v:?}: no longer least at 90 rpm");
    }
    // Their muscle set (the adductor magnus added, driven by the gluteus maximus's excitation):
    // the two excitations are one at every point, and every summed mean and peak measure but
    // iACT, and the metabolic rate, is least at 90 rpm (docs/cadence-study.md).
    let (labels, rows) = read_sto(&out.join("90rpm_admag/controls.sto"));
    for side in ["r", "l"] {
        let col = |name: String| labels.iter().position(|l| *l == name).unwrap();
        let (g, a) = (col(format!("glut_max_{side}_excitation")), col(format!("adductor_magnus_{side}_excitation")));
        assert!(rows.iter().all(|r| (r[g] - r[a]).abs() < 1e-9), "adductor magnus {side} not on the gluteus maximus's excitation");
    }
    let measures = ["mean_activation", "peak_activation", "mean_force_n", "peak_force_n", "mean_stress_mpa", "peak_stress_mpa", "mean_endurance_mpa2", "peak_endurance_mpa2"];
    let with_admag: Vec<serde_json::Value> = ["75rpm_admag", "90rpm_admag", "105rpm_admag"].iter().map(|c| summary(c)).collect();
    for s in &with_admag {
        assert_eq!(s["status"], "Optimal");
        assert!(s["muscle_quantities"]["muscles"]["adductor_magnus_l"]["mean_force_n"].as_f64().unwrap() > 50.0, "the adductor magnus does no work");
    }
    for m in measures {
        let v: Vec<f64> = with_admag.iter().map(|s| s["muscle_quantities"]["sum"][m].as_f64().unwrap()).collect();
        assert!(v[1] < v[0] && v[1] < v[2], "with the adductor magnus, summed {m} at 75, 90, 105 rpm: {v:?}: no longer least at 90 rpm");
    }
    let metabolic: Vec<f64> = with_admag.iter().map(|s| s["metabolics"]["average_total_w"].as_f64().unwrap()).collect();
    assert!(metabolic[1] < metabolic[0] && metabolic[1] < metabolic[2], "{metabolic:?}");
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert!(csv.lines().next().unwrap().contains(",sum_mean_activation,sum_peak_activation,sum_integrated_activation_s,"), "{csv}");
    // report.html: the trend over cadence, normalised to 90 rpm (their Fig. 1), with every
    // summed measure and the metabolic rate.
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(report.contains("Trends over task.cadence_rpm") && report.contains("Normalised to 90rpm (task.cadence_rpm = 90.0)"), "no trend plot");
    for m in ["metabolic_rate_w", "sum_mean_activation", "sum_mean_endurance_mpa2"] {
        assert!(report.contains(&format!("<title>{m}</title>")), "the trend plot lacks {m}");
    }
    // The nine measures per muscle and summed, a table per case.
    let per_muscle = &report[report.find("<h2>Muscle measures per case").expect("no per-muscle tables")..];
    for case in ["75rpm", "90rpm", "105rpm"] {
        let table = &per_muscle[per_muscle.find(&format!("<h3>{case}</h3>")).unwrap_or_else(|| panic!("no table for {case}"))..];
        assert!(table.contains("<td>vasti_r</td>") && table.contains("<td>sum</td>"), "{case}");
    }
    // Their published summed average activation beside Cadence's ([[report.published]]), in the
    // cases' order, with both trends normalised to 90 rpm.
    let published = &report[report.find("<h2>Published values</h2>").expect("no published values")..];
    assert!(published.contains("<th>Cadence / 90rpm</th><th>published / 90rpm</th>"), "{published}");
    assert!(published.contains("<tr><td>75rpm</td><td>2.3619</td><td>5.8400</td><td>1.003</td><td>1.275</td></tr>"), "{published}");
    assert!(published.find(">75rpm<") < published.find(">90rpm<") && published.find(">90rpm<") < published.find(">105rpm<"));
}

/// examples/cadence-free.toml's minimum-effort case at 265 W: the cadence is a variable; the solve
/// converges to a cadence inside the range, the revolution's duration in states.sto is that
/// cadence's, the pedals deliver the load's 265 W, and the prediction is the one
/// docs/cadence-study.md reports (94.1 rpm).
#[test]
fn the_cadence_is_predicted_when_it_is_free() {
    let out = sweep_example("cadence-free.toml", &["--cases", "effort_265W"]);
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("effort_265W/summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "Optimal");
    let rpm = s["average_cadence_rpm"].as_f64().unwrap();
    let (_, rows) = read_sto(&out.join("effort_265W/states.sto"));
    let duration = rows.last().unwrap()[0] - rows[0][0];
    assert!((rpm - 60.0 / duration).abs() < 1e-6 * rpm, "{rpm} rpm against a revolution of {duration} s");
    assert!((rpm - 94.13).abs() < 0.05, "predicted cadence {rpm} rpm");
    assert!((s["average_power_w"].as_f64().unwrap() - 265.0).abs() < 0.01);
}

/// examples/cadence-criteria.toml: re-optimised with Neptune & Hull's summed iACT at the three
/// cadences and with the summed mean endurance at 90 rpm. Each case converges; each criterion's
/// objective is the summed quantity summary.json reports (the goal and the output are the same
/// number); and the finding docs/cadence-study.md reports holds: the iACT optimum falls with
/// cadence, so 90 rpm is not its minimum (as in their verification).
#[test]
fn each_criterion_re_optimised_at_three_cadences() {
    let out = sweep_example("cadence-criteria.toml", &["--jobs", "2", "--cases", "iact_75rpm,iact_90rpm,iact_105rpm,endurance_90rpm"]);
    let summary = |case: &str| -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(out.join(case).join("summary.json")).unwrap()).unwrap() };
    let mut iact = vec![];
    for (case, quantity) in [("iact_75rpm", "integrated_activation_s"), ("iact_90rpm", "integrated_activation_s"), ("iact_105rpm", "integrated_activation_s"), ("endurance_90rpm", "mean_endurance_mpa2")] {
        let s = summary(case);
        assert_eq!(s["status"], "Optimal", "{case}");
        let objective = s["objective"].as_f64().unwrap();
        let reported = s["muscle_quantities"]["sum"][quantity].as_f64().unwrap();
        assert!((objective - reported).abs() < 1e-9 * reported, "{case}: objective {objective} against the reported {quantity} {reported}");
        if case.starts_with("iact") {
            iact.push(objective);
        } else {
            // Against minimum effort's 1.116 MPa^2 at 90 rpm (docs/cadence-study.md).
            assert!((objective - 0.790064).abs() < 1e-4, "{case}: {objective}");
        }
    }
    assert!(iact[0] > iact[1] && iact[1] > iact[2], "iACT at 75, 90, 105 rpm: {iact:?}");
    assert!((iact[1] - 1.079844).abs() < 1e-4, "iACT at 90 rpm: {}", iact[1]);
}

/// examples/cadence-free.toml's mean-endurance case at 265 W: the free cadence it predicts.
#[test]
fn the_endurance_criterion_predicts_a_cadence() {
    let out = sweep_example("cadence-free.toml", &["--cases", "endurance_265W"]);
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("endurance_265W/summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "Optimal");
    let rpm = s["average_cadence_rpm"].as_f64().unwrap();
    assert!((rpm - 100.46).abs() < 0.05, "predicted cadence {rpm} rpm");
    assert!((s["objective"].as_f64().unwrap() - s["muscle_quantities"]["sum"]["mean_endurance_mpa2"].as_f64().unwrap()).abs() < 1e-9);
}

/// examples/cadence-blocks.toml at 90 rpm: block excitations converge; every muscle has its
/// block in summary.json (onset and offset within a revolution, the duration within the range
/// allowed, the magnitude within its own), the excitations follow their blocks (largest
/// deviation as docs/cadence-study.md reports), and the effort is above free excitations'
/// optimum (0.1371 in cadence-study.toml): blocks are a restriction.
#[test]
fn block_excitations_at_90_rpm() {
    let out = sweep_example("cadence-blocks.toml", &["--cases", "90rpm"]);
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("90rpm/summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "Optimal");
    let blocks = s["block_excitations"].as_object().expect("summary.json's block_excitations");
    assert_eq!(blocks.len(), 18);
    let mut worst: f64 = 0.0;
    for (muscle, b) in blocks {
        let num = |k: &str| b[k].as_f64().unwrap();
        assert!((0.0..360.0).contains(&num("onset_deg")) && (0.0..360.0).contains(&num("offset_deg")), "{muscle}: {b}");
        assert!(num("duration_deg") >= 20.0 - 1e-9 && num("duration_deg") <= 340.0 + 1e-9, "{muscle}: {b}");
        assert!((num("onset_deg") + num("duration_deg") - num("offset_deg")).rem_euclid(360.0).min(360.0 - (num("onset_deg") + num("duration_deg") - num("offset_deg")).rem_euclid(360.0)) < 1e-9);
        assert!(num("magnitude") >= 0.05 - 1e-9 && num("magnitude") <= 1.0 + 1e-9, "{muscle}: {b}");
        worst = worst.max(num("largest_deviation"));
    }
    assert!(worst < 0.01, "an excitation strays {worst} from its block");
    let effort = s["term_groups"]["effort"].as_f64().unwrap();
    assert!(effort > 0.1371 && (effort - 0.226788).abs() < 1e-4, "effort {effort}");
    println!("largest deviation from a block: {worst:.2e}");
}
