//! A PrescribedController read from a .osim file: which actuators it sets and their controls
//! as functions of time, against OpenSim 4.6 (tools/reference/osim_controller_reference.py).

mod common;

use cadence_osim::{read_osim, ReadOptions};

#[test]
fn prescribed_controls_match_opensim() {
    let osim = read_osim(common::fixtures().join("controller4.osim"), &ReadOptions { strict: true, ..Default::default() }).unwrap_or_else(|e| panic!("{e}"));
    let model = osim.to_model().unwrap();
    // Listed in the controller's order; tau_c is not controlled.
    let names: Vec<&str> = model.prescribed_controls.iter().map(|c| c.actuator.as_str()).collect();
    assert_eq!(names, ["tau_b", "flexor", "tau_a"]);
    assert!(model.prescribed_controls.iter().all(|c| c.controller == "schedule"));
    let refs = common::read_fixture(&common::fixtures().join("controller4_controls.csv"));
    let mut worst = 0.0f64;
    for s in &refs {
        let t = s.scalar[&("time".to_string(), String::new())];
        for c in &model.prescribed_controls {
            let expected = s.scalar[&("control".to_string(), c.actuator.clone())];
            worst = worst.max((c.function.value(t) - expected).abs());
        }
        assert_eq!(s.scalar[&("control".to_string(), "tau_c".to_string())], 0.0);
    }
    println!("{} times, controls within {worst:.1e}", refs.len());
    assert!(worst < 1e-14, "{worst}");
}

#[test]
fn controller_errors_are_located() {
    let text = common::fixture_text("controller4.osim");
    let parse = |t: &str| cadence_osim::osim::parse_osim(t, std::path::Path::new("c.osim"), &ReadOptions::default());
    // One function short.
    let short = text.replacen("<LinearFunction>\n\t\t\t\t\t\t\t\t<coefficients> 2 0.1</coefficients>\n\t\t\t\t\t\t\t</LinearFunction>", "", 1);
    assert_ne!(short, text);
    let e = parse(&short).unwrap_err();
    assert!(e.message.contains("3 actuators in <socket_actuators> but 2 control functions"), "{e}");
    assert_eq!(e.line, Some(common::line_of(&short, "<FunctionSet name=\"ControlFunctions\">")));
    // A controller of an actuator the model does not have: named when the model is built.
    let unknown = text.replacen("/forceset/tau_a</socket_actuators>", "/forceset/tau_z</socket_actuators>", 1);
    let e = parse(&unknown).unwrap().to_model().unwrap_err();
    assert!(e.to_string().contains("controller 'schedule' sets the control of 'tau_z', which is not a muscle or an actuator"), "{e}");
    // Switched off: read, reported, and it sets nothing.
    let off = text.replacen("<PrescribedController name=\"schedule\">", "<PrescribedController name=\"schedule\">\n<enabled>false</enabled>", 1);
    let m = parse(&off).unwrap();
    assert!(m.report.warnings.iter().any(|n| n.element == "PrescribedController" && n.note.contains("not enabled")));
    assert!(m.to_model().unwrap().prescribed_controls.is_empty());
    // OpenSim 3's spelling of the list reads the same.
    let v3 = text.replacen("<socket_actuators>/forceset/tau_b /forceset/flexor /forceset/tau_a</socket_actuators>", "<actuator_list>tau_b flexor tau_a</actuator_list>", 1);
    assert_ne!(v3, text);
    assert_eq!(parse(&v3).unwrap().to_model().unwrap().prescribed_controls, parse(&text).unwrap().to_model().unwrap().prescribed_controls);
    // A controls file is not read: unsupported, and an error in strict mode.
    let file = text.replacen("<PrescribedController name=\"schedule\">", "<PrescribedController name=\"schedule\">\n<controls_file>c.sto</controls_file>", 1);
    let m = parse(&file).unwrap();
    assert!(m.report.unsupported.iter().any(|n| n.note.contains("controls_file")), "{}", m.report);
}
