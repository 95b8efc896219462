//! What the .osim reader builds, what it reports, and how it fails on broken files.

mod common;

use cadence_model::multibody::{JointKind, Motion};
use cadence_osim::osim::{Dialect, MotionType};
use cadence_osim::{parse_osim, read_osim, Error, OsimModel, ReadOptions};
use std::path::Path;

fn fixture(name: &str) -> (std::path::PathBuf, String) {
    let p = common::fixtures().join(name);
    let text = std::fs::read_to_string(&p).unwrap();
    (p, text)
}

fn parse(text: &str, strict: bool) -> Result<OsimModel, Error> {
    parse_osim(text, Path::new("broken.osim"), &ReadOptions { strict, ..Default::default() })
}

/// Line of the first occurrence of `needle` in `text` (1-based).
fn line_of(text: &str, needle: &str) -> usize {
    text[..text.find(needle).unwrap_or_else(|| panic!("{needle} not in text"))].matches('\n').count() + 1
}

#[test]
fn shared_models_structure() {
    let Some(d) = common::shared_data() else { return };
    let opts = ReadOptions::default();
    let park = read_osim(d.join("park2020/Pedaling_Model.osim"), &opts).unwrap();
    assert_eq!((park.version, park.dialect), (30000, Dialect::V3));
    assert_eq!(park.multibody.bodies.len(), 13); // ground + 12
    assert_eq!(
        park.coordinate_names,
        ["hip_flexion_r", "knee_angle_r", "ankle_angle_r", "hip_flexion_l", "knee_angle_l", "ankle_angle_l", "crank_angle"]
    );
    assert_eq!(park.multibody.gravity, [0.0, -9.80665, 0.0]);
    let crank = park.multibody.coordinate_index("crank_angle").unwrap();
    assert_eq!(park.multibody.coordinates[crank].default_speed, 3.2812);
    assert!(park.multibody.coordinates[crank].clamped);
    // Muscles (with their paths and wraps), springs and the crank torque are read.
    assert_eq!(park.muscles.len(), 18);
    assert!(park.muscles.iter().all(|m| m.opensim_type == "Millard2012EquilibriumMuscle"));
    assert_eq!(park.muscles.iter().map(|m| m.path.wraps.len()).sum::<usize>(), 16);
    let crank_torque = park.forces.iter().find(|f| f.element.name() == "CrankTorque").unwrap();
    assert_eq!((crank_torque.opensim_type.as_str(), crank_torque.line), ("PrescribedForce", 2488));
    assert_eq!(park.forces.iter().filter(|f| f.opensim_type == "PointToPointSpring").count(), 2);
    assert!(park.report.unsupported.is_empty() && park.report.warnings.is_empty(), "{}", park.report);
    let knee = &park.multibody.joints[park.multibody.body_joint[park.multibody.body_index("tibia_r").unwrap()].unwrap()];
    assert_eq!(knee.kind, JointKind::Custom);
    // Rotation about x plus two spline translations; zero-constant axes are left out.
    assert_eq!(knee.axes.len(), 3);

    let leg = read_osim(d.join("opensim-models/leg6dof9musc.osim"), &opts).unwrap();
    let types: Vec<MotionType> = leg.coordinates.iter().map(|c| c.motion_type).collect();
    use MotionType::*;
    // As OpenSim 4.6 reports them (Coordinate::getMotionType).
    assert_eq!(types, [Rotational, Translational, Translational, Rotational, Rotational, Coupled, Rotational]);
    assert!(leg.constraints.iter().any(|c| c.opensim_type == "CoordinateCouplerConstraint" && c.name() == "pat_angle_r"));
    assert_eq!(leg.multibody.coordinates[1].motion, Motion::Translation);

    let arm = read_osim(d.join("opensim-models/arm26.osim"), &opts).unwrap();
    assert_eq!(arm.coordinate_names, ["r_shoulder_elev", "r_elbow_flex"]);
    assert_eq!(arm.multibody.gravity, [0.0, -9.8066, 0.0]);
    let meta = read_osim(d.join("opensim-models/subject01_metabolics.osim"), &opts).unwrap();
    assert_eq!(meta.probes.len(), 1);
    assert_eq!(meta.probes[0].muscles.len(), 18);
}

#[test]
fn joint_types_and_frames_4x() {
    let (p, _) = fixture("joints4.osim");
    let m = read_osim(&p, &ReadOptions::default()).unwrap();
    let types: Vec<&str> = m.joints.iter().map(|j| j.opensim_type.as_str()).collect();
    // custom_b is listed before its parent's joint pin_a; the tree puts the parent first.
    assert_eq!(m.joints[0].name, "pin_a");
    assert_eq!(m.joints[1].name, "custom_b");
    assert!(types.contains(&"GimbalJoint") && types.contains(&"FreeJoint") && types.contains(&"PlanarJoint"));
    assert_eq!(m.multibody.nq(), 24);
    assert!(m.report.is_clean(), "{}", m.report);
    let types: Vec<MotionType> = m.coordinates.iter().map(|c| c.motion_type).collect();
    assert_eq!(&types[1..4], &[MotionType::Rotational, MotionType::Coupled, MotionType::Coupled]);
    let c = &m.multibody.coordinates[m.multibody.coordinate_index("a_q").unwrap()];
    assert_eq!((c.default_value, c.default_speed, c.range, c.clamped), (0.3, 0.5, [-2.0, 2.0], true));
}

#[test]
fn opensim3_upgrade_rounding_is_optional() {
    let (p, _) = fixture("joints3.osim");
    let exact = read_osim(&p, &ReadOptions::default()).unwrap();
    let knee = exact.multibody.body_joint[exact.multibody.body_index("shank").unwrap()].unwrap();
    let rounded = read_osim(&p, &ReadOptions { round_like_opensim4_upgrade: true, ..Default::default() }).unwrap();
    // orientation 1.5707963 is kept, or becomes 1.5708 as in OpenSim 4.
    let (a, b) = (exact.multibody.joints[knee].parent_offset.rot.0, rounded.multibody.joints[knee].parent_offset.rot.0);
    let diff = (0..9).map(|k| (a[k / 3][k % 3] - b[k / 3][k % 3]).abs()).fold(0.0, f64::max);
    assert!(diff > 1e-7 && diff < 1e-5, "{diff}");
    // The marker is listed as ignored; the coordinate actuator is read.
    assert_eq!(exact.report.ignored.len(), 1, "{}", exact.report);
    assert_eq!(exact.forces.len(), 1);
}

#[test]
fn truncated_xml_names_file_and_line() {
    let (_, text) = fixture("joints4.osim");
    let cut = &text[..text.len() / 2];
    let e = parse(cut, false).unwrap_err();
    assert_eq!(e.file, Path::new("broken.osim"));
    assert!(e.line.is_some() && e.message.contains("XML"), "{e}");
}

#[test]
fn unknown_joint_type() {
    let (_, text) = fixture("joints4.osim");
    let bad = text.replace("<SliderJoint name=\"slider_c\">", "<EllipsoidJoint name=\"slider_c\">").replace("</SliderJoint>", "</EllipsoidJoint>");
    let e = parse(&bad, false).unwrap_err();
    assert_eq!(e.line, Some(line_of(&bad, "<EllipsoidJoint")));
    assert_eq!(e.element.as_deref(), Some("<EllipsoidJoint name=\"slider_c\">"));
    assert!(e.message.contains("EllipsoidJoint") && e.message.contains("supported"), "{e}");
    assert!(e.to_string().starts_with("broken.osim:"), "{e}");
}

#[test]
fn missing_body_reference() {
    let (_, text) = fixture("joints3.osim");
    let bad = text.replace("<parent_body>thigh</parent_body>\n\t\t\t\t\t\t\t<location_in_parent>0.05", "<parent_body>thighh</parent_body>\n\t\t\t\t\t\t\t<location_in_parent>0.05");
    assert_ne!(bad, text);
    let e = parse(&bad, false).unwrap_err();
    assert_eq!(e.element.as_deref(), Some("<SliderJoint name=\"rail\">"));
    assert_eq!(e.line, Some(line_of(&bad, "<SliderJoint name=\"rail\">")));
    assert!(e.message.contains("'thighh' is not in the BodySet"), "{e}");

    let (_, text) = fixture("joints4.osim");
    let bad = text.replace("<socket_parent>/bodyset/C</socket_parent>", "<socket_parent>/bodyset/Z</socket_parent>");
    let e = parse(&bad, false).unwrap_err();
    assert!(e.message.contains("no frame at path '/bodyset/Z'"), "{e}");
    assert_eq!(e.line, Some(line_of(&bad, "/bodyset/Z")));
}

#[test]
fn nan_and_malformed_parameters() {
    let (_, text) = fixture("joints4.osim");
    let bad = text.replacen("<mass>1.7</mass>", "<mass>NaN</mass>", 1);
    let e = parse(&bad, false).unwrap_err();
    assert_eq!(e.element.as_deref(), Some("<Body name=\"B\"> <mass>"));
    assert_eq!(e.line, Some(line_of(&bad, "<mass>NaN")));
    assert!(e.message.contains("not finite"), "{e}");

    let bad = text.replacen("<axis>0.3 0.5 0.8</axis>", "<axis>0.3 0.5</axis>", 1);
    let e = parse(&bad, false).unwrap_err();
    assert!(e.message.contains("expected 3 numbers, found 2"), "{e}");
    assert_eq!(e.element.as_deref(), Some("<TransformAxis name=\"rotation1\"> <axis>"));

    let bad = text.replacen("<x> 0 0.4 1</x>", "<x> 0 0.4 0.4</x>", 1);
    let e = parse(&bad, false).unwrap_err();
    assert!(e.message.contains("increase strictly"), "{e}");
    assert_eq!(e.element.as_deref(), Some("<SimmSpline>"));

    let bad = text.replacen("<PolynomialFunction name=\"function\">", "<GCVSpline name=\"function\">", 1).replacen("</PolynomialFunction>", "</GCVSpline>", 1);
    let e = parse(&bad, false).unwrap_err();
    assert!(e.message.contains("GCVSpline is not supported"), "{e}");

    let bad = text.replacen("<axis>0.9 -0.2 0.1</axis>", "<axis>0.6 1.0 1.6</axis>", 1);
    let e = parse(&bad, false).unwrap_err();
    assert!(e.message.contains("collinear"), "{e}");

    let bad = text.replacen("<OpenSimDocument Version=\"40000\">", "<OpenSimDocument>", 1);
    assert!(parse(&bad, false).unwrap_err().message.contains("Version"));
}

#[test]
fn tree_errors() {
    let (_, text) = fixture("joints4.osim");
    // Two joints with the same child body.
    let bad = text.replacen("<socket_parent>/bodyset/K</socket_parent>", "<socket_parent>/bodyset/J</socket_parent>", 1);
    let bad = bad.replacen("<socket_child_frame>/bodyset/K</socket_child_frame>", "<socket_child_frame>/bodyset/J</socket_child_frame>", 1);
    let e = parse(&bad, false).unwrap_err();
    assert!(e.message.contains("already the child of joint 'custom_j'"), "{e}");
    // A body defined twice.
    let bad = text.replacen("<Body name=\"K\">", "<Body name=\"J\">", 1);
    assert!(parse(&bad, false).unwrap_err().message.contains("defined twice"));
    // A loop that never reaches ground: A's parent becomes B, B's parent is A.
    let bad = text.replacen("<socket_parent>/ground</socket_parent>\n\t\t\t\t\t\t\t<translation>0.1 1.2", "<socket_parent>/bodyset/B</socket_parent>\n\t\t\t\t\t\t\t<translation>0.1 1.2", 1);
    let e = parse(&bad, false).unwrap_err();
    assert!(e.message.contains("not connected to ground"), "{e}");
}

#[test]
fn unsupported_elements_are_reported_and_strict_refuses_them() {
    let (_, text) = fixture("joints4.osim");
    let bad = text
        .replacen("<clamped>true</clamped>", "<clamped>true</clamped>\n\t\t\t\t\t\t\t<locked>true</locked>", 1)
        .replacen("<Body name=\"K\">", "<Body name=\"floating\">\n\t\t\t\t\t<mass>1</mass>\n\t\t\t\t</Body>\n\t\t\t\t<Body name=\"K\">", 1)
        .replacen("<JointSet name=\"jointset\">", "<Frobnicator name=\"f\" />\n\t\t<JointSet name=\"jointset\">", 1);
    let m = parse(&bad, false).unwrap();
    let notes: Vec<String> = m.report.unsupported.iter().map(|n| n.to_string()).collect();
    // A locked coordinate is held fixed by the formulations: a warning, not unsupported.
    assert!(!notes.iter().any(|n| n.contains("locked")), "{notes:?}");
    assert!(m.report.warnings.iter().any(|n| n.element == "Coordinate" && n.name == "a_q" && n.note.starts_with("locked: a study holds it")), "{}", m.report);
    assert!(notes.iter().any(|n| n.starts_with("Body 'floating'")), "{notes:?}");
    assert!(notes.iter().any(|n| n.starts_with("Frobnicator 'f'")), "{notes:?}");
    assert!(m.multibody.coordinates[m.multibody.coordinate_index("a_q").unwrap()].locked);
    let e = parse(&bad, true).unwrap_err();
    assert!(e.message.contains("strict"), "{e}");
    assert_eq!(e.line, Some(line_of(&bad, "<Body name=\"floating\"")), "{e}");
}

/// No input makes the reader panic: every prefix of a model, and every model with one line removed.
#[test]
fn never_panics_on_damaged_files() {
    for name in ["joints4.osim", "joints3.osim"] {
        let (_, text) = fixture(name);
        for cut in (0..text.len()).step_by(37) {
            let _ = parse(&text[..cut], false);
        }
        let lines: Vec<&str> = text.lines().collect();
        for skip in 0..lines.len() {
            let damaged: Vec<&str> = lines.iter().enumerate().filter(|(i, _)| *i != skip).map(|(_, l)| *l).collect();
            let _ = parse(&damaged.join("\n"), true);
        }
    }
}

#[test]
fn coordinate_trajectories_by_name() {
    let Some(d) = common::shared_data() else { return };
    let opts = ReadOptions::default();
    // Park's states list coordinates in CoordinateSet order, with `_u` speeds; picked by name.
    let park = read_osim(d.join("park2020/Pedaling_Model.osim"), &opts).unwrap();
    let states = cadence_osim::read_storage(d.join("park2020/N31_Equal_Optimal_States.sto")).unwrap();
    let tr = park.coordinate_trajectories(&states).unwrap();
    let crank = park.multibody.coordinate_index("crank_angle").unwrap();
    assert_eq!(tr.q[crank][1], 0.20582611745727);
    assert_eq!(tr.qd.as_ref().unwrap()[crank][0], states.column("crank_angle_u").unwrap()[0]);
    // A motion file in degrees: rotations are converted, translations are not.
    let gait = read_osim(d.join("opensim-models/gait10dof18musc.osim"), &opts).unwrap();
    let ik = cadence_osim::read_storage(d.join("opensim-models/subject01_walk_IK.mot")).unwrap();
    let tr = gait.coordinate_trajectories(&ik).unwrap();
    let tilt = gait.multibody.coordinate_index("pelvis_tilt").unwrap();
    let tx = gait.multibody.coordinate_index("pelvis_tx").unwrap();
    assert!((tr.q[tilt][0] - 10.32995988f64.to_radians()).abs() < 1e-15);
    assert_eq!(tr.q[tx][0], 0.61213494);
    assert!(tr.qd.is_none());
    // OpenSim 4.6 converts Rotational coordinates only, not Coupled ones (the patella here).
    let leg = read_osim(d.join("opensim-models/leg6dof9musc.osim"), &opts).unwrap();
    let mut t = cadence_osim::Table::new("deg", leg.coordinate_names.clone());
    t.in_degrees = true;
    t.push_row(0.0, &vec![57.29577951308232; leg.coordinate_names.len()]).unwrap();
    let tr = leg.coordinate_trajectories(&t).unwrap();
    let at = |n: &str| tr.q[leg.multibody.coordinate_index(n).unwrap()][0];
    assert!((at("knee_angle_r") - 1.0).abs() < 1e-15);
    assert_eq!((at("knee_angle_pat_r"), at("pelvis_tx")), (57.29577951308232, 57.29577951308232));
    // A table missing a coordinate says which.
    let e = park.coordinate_trajectories(&ik).unwrap_err();
    assert!(e.contains("hip_flexion_r") || e.contains("crank_angle"), "{e}");
}
