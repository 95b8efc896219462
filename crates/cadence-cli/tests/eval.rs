//! `cadence eval`: the CSV it prints for a shared model against OpenSim 4.6 (the fixture of
//! tools/reference/osim_eval_reference.py), `--out`, `--pose` from a motion file in degrees, and
//! exit code 2 with a message naming the file and item for bad input.

#[macro_use]
mod common;

use common::{cadence, text};
use std::collections::HashMap;
use std::path::Path;

/// The CSV as (element, name, quantity, about) -> value; checks the header and the field count.
fn table(csv: &str) -> HashMap<(String, String, String, String), f64> {
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("element,name,quantity,about,value"), "header:\n{csv}");
    let mut out = HashMap::new();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), 5, "line `{l}`");
        let v: f64 = f[4].parse().unwrap_or_else(|_| panic!("line `{l}`: value"));
        out.insert((f[0].into(), f[1].into(), f[2].into(), f[3].into()), v);
    }
    out
}

fn key(e: &str, n: &str, q: &str, a: &str) -> (String, String, String, String) {
    (e.into(), n.into(), q.into(), a.into())
}

/// OpenSim's values for gait10dof18musc at the default pose (the fixture's sample 0), activation
/// 0.5, keyed (quantity, name, index).
fn fixture() -> HashMap<(String, String, String), f64> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cadence-osim/tests/fixtures/gait10dof18musc_eval.csv");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    text.lines()
        .skip(1)
        .filter(|l| l.starts_with("0,"))
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            ((f[1].to_string(), f[2].to_string(), f[3].to_string()), f[4].parse::<f64>().unwrap())
        })
        .collect()
}

#[test]
fn gait10dof18musc_default_pose_matches_opensim() {
    let data = data_or_skip!();
    let model = data.join("opensim-models/gait10dof18musc.osim");
    let o = cadence(&["eval", model.to_str().unwrap(), "--pose", "default", "--activation", "0.5"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{err}");
    let t = table(&out);
    let f = fixture();
    let theirs = |q: &str, n: &str, i: &str| *f.get(&(q.into(), n.into(), i.into())).unwrap_or_else(|| panic!("fixture: no {q} {n} {i}"));
    let ours = |e: &str, n: &str, q: &str, a: &str| *t.get(&key(e, n, q, a)).unwrap_or_else(|| panic!("no row {e},{n},{q},{a}:\n{out}"));
    assert_eq!(ours("state", "", "activation", ""), 0.5);
    for m in ["vasti_r", "gastroc_l", "hamstrings_r"] {
        assert!((ours("muscle", m, "length", "") - theirs("length", m, "")).abs() < 1e-6, "{m} length");
        let force = theirs("tendon_force", m, "");
        assert!((ours("muscle", m, "tendon_force", "") - force).abs() < 1e-5 * force.abs().max(1.0), "{m} tendon force");
    }
    for (m, c) in [("vasti_r", "knee_angle_r"), ("gastroc_l", "ankle_angle_l"), ("gastroc_l", "knee_angle_l"), ("hamstrings_r", "hip_flexion_r")] {
        assert!((ours("muscle", m, "moment_arm", c) - theirs("ma", m, c)).abs() < 1e-4, "{m} moment arm about {c}");
    }
    for c in ["pelvis_ty", "hip_flexion_r", "lumbar_extension"] {
        let tau = theirs("tau_id", c, "");
        assert!((ours("coordinate", c, "inverse_dynamics", "") - tau).abs() < 1e-8 * tau.abs().max(1.0), "{c} inverse dynamics");
    }
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        assert!((ours("body", "tibia_r", "position", axis) - theirs("pos", "tibia_r", &i.to_string())).abs() < 1e-10, "tibia_r {axis}");
    }
    // --out writes the same table.
    let dir = std::env::temp_dir().join(format!("cadence-eval-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("eval.csv");
    let o = cadence(&["eval", model.to_str().unwrap(), "--out", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), out);
}

/// Park's model is a 3.x file: with OpenSim 4's rounding and wrapping it gives OpenSim 4.6's
/// lengths; without the rounding, the file's own values (measured: 1.2e-7 m off).
#[test]
fn like_opensim_options_reproduce_opensim_on_a_3x_file() {
    let data = data_or_skip!();
    let model = data.join("park2020/Pedaling_Model.osim");
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cadence-osim/tests/fixtures/Pedaling_Model_eval.csv");
    let fixture = std::fs::read_to_string(&p).unwrap();
    let theirs: f64 = fixture.lines().find(|l| l.starts_with("0,length,recfem_r_NoPatella,")).and_then(|l| l.rsplit(',').next()?.parse().ok()).unwrap();
    let length = |extra: &[&str]| {
        let mut args = vec!["eval", model.to_str().unwrap(), "--wrap", "opensim"];
        args.extend(extra);
        let o = cadence(&args);
        assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
        table(&text(&o).0)[&key("muscle", "recfem_r_NoPatella", "length", "")]
    };
    assert!((length(&["--round-like-opensim4"]) - theirs).abs() < 1e-12);
    assert!((length(&[]) - theirs).abs() > 1e-8);
}

#[test]
fn pose_from_a_motion_file_in_degrees() {
    let data = data_or_skip!();
    let model = data.join("opensim-models/gait10dof18musc.osim");
    let motion = data.join("opensim-models/subject01_walk_IK.mot");
    let run = |time: &str| {
        let o = cadence(&["eval", model.to_str().unwrap(), "--pose", motion.to_str().unwrap(), "--time", time]);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(0), "stderr:\n{err}");
        table(&out)
    };
    // First row of the file: hip_flexion_r -29.10815989 deg, pelvis_tx 0.61213494 m.
    let t0 = run("0");
    let q = |t: &HashMap<_, f64>, c: &str| t[&key("coordinate", c, "value", "")];
    assert!((q(&t0, "hip_flexion_r") - (-29.10815989f64).to_radians()).abs() < 1e-12);
    assert!((q(&t0, "pelvis_tx") - 0.61213494).abs() < 1e-12);
    // Halfway between the first two rows, linear.
    let table_rows = cadence_rows(&motion);
    let (r0, r1) = (&table_rows[0], &table_rows[1]);
    let mid = run(&format!("{}", 0.5 * (r0[0] + r1[0])));
    assert!((q(&mid, "hip_flexion_r") - (0.5 * (r0[4] + r1[4])).to_radians()).abs() < 1e-12);
    // The muscle lengths change with the pose.
    assert!((t0[&key("muscle", "vasti_r", "length", "")] - mid[&key("muscle", "vasti_r", "length", "")]).abs() > 0.0);
}

/// The numeric rows of a storage file (time first).
fn cadence_rows(path: &Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let body = &text[text.find("endheader").unwrap()..];
    body.lines().skip(2).map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect()).collect()
}

#[test]
fn bad_input_is_exit_2_naming_file_and_item() {
    let data = data_or_skip!();
    let model = data.join("opensim-models/gait10dof18musc.osim");
    let m = model.to_str().unwrap();
    let motion = data.join("opensim-models/subject01_walk_IK.mot");
    let arm_motion = motion.to_str().unwrap();
    let arm26 = data.join("opensim-models/arm26.osim");
    for (args, needles) in [
        (vec!["eval", m, "--pose", arm_motion, "--time", "100"], vec![arm_motion, "time 100", "outside"]),
        (vec!["eval", arm26.to_str().unwrap(), "--pose", arm_motion], vec![arm_motion, "r_shoulder_elev"]),
        (vec!["eval", m, "--pose", "/no/such/pose.sto"], vec!["/no/such/pose.sto"]),
        (vec!["eval", "/no/such/model.osim"], vec!["/no/such/model.osim"]),
        (vec!["eval", m, "--activation", "2"], vec!["--activation", "`2`"]),
        (vec!["eval", m, "--time", "soon"], vec!["--time", "`soon`"]),
        (vec!["eval", m, "--wrap", "tight"], vec!["--wrap", "`tight`"]),
        (vec!["eval", m, "--frobnicate"], vec!["--frobnicate"]),
        (vec!["eval"], vec!["needs a model file"]),
    ] {
        let o = cadence(&args);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: stdout:\n{out}\nstderr:\n{err}");
        assert!(err.starts_with("error: "), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
        }
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// `--function-based-paths`: Moco's example3DWalking model with its polynomial paths, lengths and
/// moment arms at the default pose against OpenSim 4.6 (the fixture of
/// tools/reference/osim_function_paths_reference.py, sample 0).
#[test]
fn function_based_paths_at_the_default_pose_match_opensim() {
    let data = data_or_skip!();
    let dir = data.join("moco-examples/example3DWalking");
    let model = dir.join("subject_walk_scaled.osim");
    let paths = dir.join("subject_walk_scaled_FunctionBasedPathSet.xml");
    let o = cadence(&["eval", model.to_str().unwrap(), "--function-based-paths", paths.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "stderr:\n{err}");
    let t = table(&out);
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cadence-osim/tests/fixtures/subject_walk_scaled_fbp.csv");
    let fixture = std::fs::read_to_string(&p).unwrap();
    let mut checked = 0;
    for l in fixture.lines().skip(1).filter(|l| l.starts_with("0,")) {
        let f: Vec<&str> = l.split(',').collect();
        let want: f64 = f[4].parse().unwrap();
        let got = match f[1] {
            "length" => t[&key("muscle", f[2], "length", "")],
            "ma" => t[&key("muscle", f[2], "moment_arm", f[3])],
            _ => continue,
        };
        assert!((got - want).abs() < 1e-12, "{} {} {}: Cadence {got}, OpenSim {want}", f[1], f[2], f[3]);
        checked += 1;
    }
    assert_eq!(checked, 80 + 198, "every length and moment arm of sample 0");
    let bad = cadence(&["eval", model.to_str().unwrap(), "--function-based-paths", "/nonexistent.xml"]);
    assert_eq!(bad.status.code(), Some(2));
}
