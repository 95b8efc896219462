//! `cadence inspect`: summaries of the shared OpenSim models, and exit code 2 with a message
//! naming the file (and line) for files that cannot be read.

#[macro_use]
mod common;

use common::{cadence, shared_data, text};
use std::path::PathBuf;

fn temp_file(name: &str, contents: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cadence-inspect-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, contents).unwrap();
    p
}

#[test]
fn park_pedaling_model() {
    let data = data_or_skip!();
    let model = data.join("park2020/Pedaling_Model.osim");
    let o = cadence(&["inspect", model.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "stdout:\n{out}\nstderr:\n{err}");
    for c in ["crank_angle", "hip_flexion_r", "knee_angle_r", "ankle_angle_r", "hip_flexion_l", "knee_angle_l", "ankle_angle_l"] {
        assert!(out.contains(c), "coordinate {c} missing:\n{out}");
    }
    assert!(out.contains("Coordinates (7):"), "{out}");
    assert!(out.contains("Millard2012EquilibriumMuscle"), "{out}");
    assert!(out.contains("Muscles (18):"), "{out}");
    assert_eq!(out.matches("Millard2012EquilibriumMuscle").count(), 18, "{out}");
    assert!(out.contains("PointToPointSpring"), "{out}");
    assert!(out.contains("PrescribedForce"), "{out}");
    assert!(out.contains("Unsupported (") && out.contains("Ignored (") && out.contains("Warnings ("), "{out}");
    // Rotational ranges in degrees and radians.
    assert!(out.contains("range [-30.00, 120.00] deg ([-0.5236, 2.0944] rad)"), "{out}");
}

#[test]
fn opensim_models_list_their_muscles() {
    let data = data_or_skip!();
    for (file, muscles) in [
        ("arm26.osim", &["TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA"][..]),
        ("gait10dof18musc.osim", &["hamstrings_r", "bifemsh_r", "glut_max_r", "iliopsoas_r", "rect_fem_r", "vasti_r", "gastroc_r", "soleus_r", "tib_ant_r", "tib_ant_l"][..]),
    ] {
        let model = data.join("opensim-models").join(file);
        let o = cadence(&["inspect", model.to_str().unwrap()]);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(0), "{file}: stdout:\n{out}\nstderr:\n{err}");
        assert!(out.contains(&format!("Muscles ({}):", if file == "arm26.osim" { 6 } else { 18 })), "{file}:\n{out}");
        for m in muscles {
            assert!(out.contains(m), "{file}: muscle {m} missing:\n{out}");
        }
    }
}

#[test]
fn truncated_model_is_an_error_naming_file_and_line() {
    let data = data_or_skip!();
    let full = std::fs::read_to_string(data.join("park2020/Pedaling_Model.osim")).unwrap();
    let cut = full.char_indices().nth(full.len() / 2).map(|(i, _)| i).unwrap_or(full.len() / 2);
    let p = temp_file("truncated.osim", &full[..cut]);
    let o = cadence(&["inspect", p.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "stdout:\n{out}\nstderr:\n{err}");
    assert!(err.starts_with("error: "), "{err}");
    let named = format!("{}:", p.display());
    let at = err.find(&named).unwrap_or_else(|| panic!("file not named: {err}"));
    let rest = &err[at + named.len()..];
    assert!(rest.chars().next().is_some_and(|c| c.is_ascii_digit()), "no line number: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn missing_file_is_an_error() {
    let o = cadence(&["inspect", "/no/such/dir/model.osim"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "stdout:\n{out}\nstderr:\n{err}");
    assert!(err.contains("error: ") && err.contains("/no/such/dir/model.osim"), "{err}");
}

#[test]
fn strict_turns_unsupported_into_an_error() {
    let data = data_or_skip!();
    let full = std::fs::read_to_string(data.join("opensim-models/arm26.osim")).unwrap();
    let at = full.find("<Model").expect("<Model>");
    let close = at + full[at..].find('>').unwrap() + 1;
    let text_with_unknown = format!("{}\n<FancyNewSet name=\"fancy\"/>{}", &full[..close], &full[close..]);
    let p = temp_file("unknown_element.osim", &text_with_unknown);

    let o = cadence(&["inspect", p.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "stdout:\n{out}\nstderr:\n{err}");
    assert!(out.contains("WARNING"), "{out}");
    assert!(out.contains("FancyNewSet") && out.contains("fancy"), "{out}");

    let o = cadence(&["inspect", p.to_str().unwrap(), "--strict"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "stdout:\n{out}\nstderr:\n{err}");
    assert!(err.starts_with("error: ") && err.contains(&p.display().to_string()) && err.contains("FancyNewSet"), "{err}");

    // Every unsupported item, grouped by element type with counts.
    let two_more = format!("{}\n<FancyNewSet name=\"fancy2\"/>\n<OtherSet name=\"o\"/>{}", &full[..close], &full[close..]);
    let text_with_three = two_more.replacen("<FancyNewSet name=\"fancy2\"/>", "<FancyNewSet name=\"fancy\"/>\n<FancyNewSet name=\"fancy2\"/>", 1);
    let p = temp_file("three_unknown.osim", &text_with_three);
    let o = cadence(&["inspect", p.to_str().unwrap(), "--strict"]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("3 unsupported items of 2 element types:\n  FancyNewSet (2):\n    line "), "{err}");
    assert!(err.contains("'fancy2'") && err.contains("\n  OtherSet (1):\n    line "), "{err}");
}

#[test]
fn needs_a_model_file() {
    let o = cadence(&["inspect"]);
    assert_eq!(o.status.code(), Some(2));
    let o = cadence(&["--help"]);
    assert!(text(&o).0.contains("cadence inspect <model.osim> [--strict]"));
}

#[test]
fn bench_model_times_park() {
    let Some(data) = shared_data() else {
        println!("skipped: ../shared/data not found");
        return;
    };
    let park = data.join("park2020/Pedaling_Model.osim");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cadence")).args(["bench", "model"]).arg(&park).args(["--repeat", "3"]).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("parse .osim into the multibody tree") && stdout.contains("(Model)"), "{stdout}");
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_cadence")).args(["bench", "model", "/nonexistent.osim"]).output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
}
