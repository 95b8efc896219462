//! Files OpenSim 4.6 reads that are not plain 4.x: a 2.x file it upgrades, element names with
//! `::`, empty property elements, CustomJoint axes with LinearFunctions of slope -1; and the
//! files it refuses (too old, a 4.x layout labelled 3.x), which are refused here with a located
//! error. Reference values from tools/reference/osim_reader_reference.py (OpenSim 4.6).

mod common;

use cadence_osim::osim::{MotionType, MuscleParams};
use cadence_osim::storage::Table;
use cadence_osim::{parse_osim, read_osim, Error, OsimModel, ReadOptions};
use common::{fixture_text as fixture, line_of};
use std::path::Path;

fn parse(text: &str, strict: bool) -> Result<OsimModel, Error> {
    parse_osim(text, Path::new("test.osim"), &ReadOptions { strict, ..Default::default() })
}

fn motion_code(m: MotionType) -> f64 {
    match m {
        MotionType::Rotational => 1.0,
        MotionType::Translational => 2.0,
        MotionType::Coupled => 3.0,
    }
}

#[test]
fn opensim_2x_file_reads_as_opensim_upgrades_it() {
    let model = read_osim(common::fixtures().join("upgrade2x.osim"), &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let refs = common::read_fixture(&common::fixtures().join("upgrade2x_reader.csv"));
    let r0 = &refs[0];
    let get = |s: &common::Sample, q: &str, n: &str| *s.scalar.get(&(q.to_string(), n.to_string())).unwrap_or_else(|| panic!("no {q} for {n}"));
    let mb = &model.multibody;
    assert_eq!(model.version, 20301);
    assert_eq!(mb.bodies.len() - 1, 3);
    for b in mb.bodies.iter().skip(1) {
        assert_eq!(b.mass, get(r0, "mass", &b.name), "{}", b.name);
    }
    // Motion types as OpenSim 4.6 classes them: slope -1 (with or without intercept) on a
    // rotation axis is Rotational, slope 2 on a translation is Coupled.
    for (c, info) in mb.coordinates.iter().zip(&model.coordinates) {
        assert_eq!(motion_code(info.motion_type), get(r0, "motion_type", &c.name), "{}", c.name);
        assert_eq!(c.locked as u8 as f64, get(r0, "locked", &c.name), "{}", c.name);
        assert_eq!(c.default_value, get(r0, "default_value", &c.name), "{}", c.name);
        assert_eq!(c.default_speed, 0.0, "{}: an empty default_speed_value keeps the default", c.name);
        let range = |i: &str| r0.indexed[&("range".to_string(), c.name.clone(), i.to_string())];
        assert_eq!(c.range, [range("0"), range("1")], "{}", c.name);
    }
    assert_eq!(model.muscles.len(), 2);
    for m in &model.muscles {
        let MuscleParams::Thelen2003(p) = &m.params else { panic!("{} is not a Thelen muscle", m.name) };
        assert_eq!(p.max_isometric_force, get(r0, "max_isometric_force", &m.name));
        assert_eq!(p.optimal_fiber_length, get(r0, "optimal_fiber_length", &m.name));
        assert_eq!(p.tendon_slack_length, get(r0, "tendon_slack_length", &m.name));
        // 2.x `pennation_angle`.
        assert_eq!(p.pennation_angle_at_optimal, get(r0, "pennation_angle_at_optimal", &m.name), "{}", m.name);
        // An empty <FmaxTendonStrain></FmaxTendonStrain> is OpenSim's default.
        assert_eq!(p.to_thelen().fmax_tendon_strain, get(r0, "FmaxTendonStrain", &m.name), "{}", m.name);
        assert_eq!(m.path.points.len(), 3, "{}", m.name);
    }
    // Path lengths (2.x MusclePointSet with and without a GeometryPath, a ConditionalPathPoint,
    // a MovingPathPoint's XAttachment) and the CoordinateLimitForce on the slope -1 coordinate
    // (limits in degrees) at the default pose and four more.
    let limit = model.forces.iter().find(|f| f.element.name() == "knee_limit").expect("knee_limit");
    let mut worst = [0.0f64; 2];
    for (k, s) in refs.iter().enumerate() {
        let mut q: Vec<f64> = mb.coordinates.iter().map(|c| c.default_value).collect();
        let mut qd = vec![0.0; mb.nq()];
        if k > 0 {
            for (i, c) in mb.coordinates.iter().enumerate() {
                if let Some(v) = s.scalar.get(&("q".to_string(), c.name.clone())) {
                    q[i] = *v;
                    qd[i] = get(s, "qd", &c.name);
                }
            }
        }
        let kin = mb.kinematics(&q, &qd, &vec![0.0; mb.nq()]);
        for m in &model.muscles {
            let err = (m.path.length(mb, &kin, &q) - get(s, "length", &m.name)).abs();
            worst[0] = worst[0].max(err);
        }
        if k > 0 {
            let applied = limit.element.apply(mb, &kin, &q, &qd, 0.0, 0.0);
            let knee = mb.coordinate_index("knee_neg").unwrap();
            let tau: f64 = applied.generalized.iter().filter(|(c, _)| *c == knee).map(|(_, t)| t).sum();
            let want = get(s, "limit_force", "knee_limit");
            assert!(want.abs() > 1.0, "pose {k}: the reference should be past a limit");
            worst[1] = worst[1].max((tau - want).abs() / want.abs());
        }
    }
    println!("upgrade2x: path lengths within {:.1e} m, limit force within {:.1e} (relative) of OpenSim 4.6", worst[0], worst[1]);
    assert!(worst[0] < 1e-12, "path length error {}", worst[0]);
    assert!(worst[1] < 1e-10, "limit force error {}", worst[1]);
    // The HuntCrossleyForce (its '::' parameter set, 2.x body_name geometry) is read.
    let hc = model.forces.iter().find(|f| f.opensim_type == "HuntCrossleyForce").expect("read");
    assert_eq!(hc.line, line_of(&fixture("upgrade2x.osim"), "<HuntCrossleyForce name"));
    assert!(model.report.unsupported.is_empty(), "{}", model.report);
}

#[test]
fn slope_minus_one_coordinates_of_subject_walk_are_rotations() {
    let Some(d) = common::shared_data() else { return };
    let model = read_osim(d.join("moco-examples/example3DWalking/subject_walk_scaled.osim"), &ReadOptions::default()).unwrap();
    let refs = common::read_fixture(&common::fixtures().join("subject_walk_scaled_motion.csv"));
    assert_eq!(refs[0].scalar.len(), model.coordinates.len());
    for c in &model.coordinates {
        assert_eq!(motion_code(c.motion_type), refs[0].scalar[&("motion_type".to_string(), c.name.clone())], "{}", c.name);
    }
    // A motion file in degrees converts them, as every other rotation.
    let mut table = Table::new("walk.mot", std::iter::once("time".to_string()).chain(model.coordinate_names.iter().cloned()).skip(1).collect());
    table.in_degrees = true;
    table.push_row(0.0, &vec![30.0; model.coordinates.len()]).unwrap();
    let tr = model.coordinate_trajectories(&table).unwrap();
    for name in ["hip_adduction_l", "hip_rotation_l", "hip_adduction_r"] {
        let i = model.coordinate_names.iter().position(|n| n == name).unwrap();
        assert!((tr.q[i][0] - 30f64.to_radians()).abs() < 1e-15, "{name}: {}", tr.q[i][0]);
    }
    // The kinematics keep the slope: hip_adduction_l at +0.3 turns the left femur as
    // hip_adduction_r at -0.3 would in the mirror image (same angle about the mirrored axis).
    let mb = &model.multibody;
    let add_l = mb.coordinate_index("hip_adduction_l").unwrap();
    let joint = &mb.joints[mb.coordinates[add_l].joint];
    let axis = joint.axes.iter().find(|a| a.coordinate == Some(add_l)).unwrap();
    assert_eq!(axis.function.value(0.3), -0.3);
}

#[test]
fn element_names_with_colons_are_names() {
    let text = fixture("joints4.osim").replacen(
        "<JointSet name=\"jointset\">",
        "<Foo::BarSet name=\"x\">\n<objects><Foo::Bar name=\"y\"/></objects>\n</Foo::BarSet>\n<a:b/>\n<JointSet name=\"jointset\">",
        1,
    );
    let m = parse(&text, false).unwrap_or_else(|e| panic!("{e}"));
    let line = line_of(&text, "<Foo::BarSet");
    let n = m.report.unsupported.iter().find(|n| n.line == line).expect("the unknown element is reported");
    assert_eq!((n.element.as_str(), n.name.as_str()), ("Foo::BarSet", "x"));
    assert!(m.report.unsupported.iter().any(|n| n.element == "a:b" && n.line == line + 3), "{}", m.report);
    // Messages name the element as written.
    let e = parse(&text, true).unwrap_err();
    assert!(e.message.contains("Foo::BarSet (1):") && e.message.contains("a:b (1):"), "{e}");
    // XML errors name them as written too.
    let bad = fixture("joints4.osim").replacen("<JointSet name=\"jointset\">", "<Foo::Bar>\n</Foo::Baz>\n<JointSet name=\"jointset\">", 1);
    let e = parse(&bad, false).unwrap_err();
    assert_eq!(e.line, Some(line_of(&bad, "</Foo::Baz>")), "{e}");
    assert!(e.message.contains("'Foo::Bar'") && e.message.contains("'Foo::Baz'"), "{e}");
    // Colons in text, attribute values and comments are left alone.
    let text = fixture("joints4.osim").replacen("<JointSet name=\"jointset\">", "<!-- a::b --><Thing name=\"p::q\">x::y</Thing><JointSet name=\"jointset\">", 1);
    let m = parse(&text, false).unwrap();
    assert!(m.report.unsupported.iter().any(|n| n.element == "Thing" && n.name == "p::q"), "{}", m.report);
}

#[test]
fn empty_property_elements_keep_their_default() {
    let text = fixture("joints4.osim");
    let base = parse(&text, false).unwrap();
    // A property with a value that is not its default, emptied or self-closed, reads as if absent.
    for (tag, value, empty) in [
        ("default_speed_value", "0.5", "<default_speed_value></default_speed_value>"),
        ("clamped", "true", "<clamped/>"),
        ("range", "-1.5 1.5", "<range>  </range>"),
    ] {
        let start = text.find(&format!("<{tag}>{value}<")).unwrap_or_else(|| panic!("{tag}"));
        let end = start + text[start..].find(&format!("</{tag}>")).unwrap() + tag.len() + 3;
        let emptied = format!("{}{empty}{}", &text[..start], &text[end..]);
        let absent = format!("{}{}", &text[..start], &text[end..]);
        let (a, b) = (parse(&emptied, false).unwrap_or_else(|e| panic!("{tag}: {e}")), parse(&absent, false).unwrap());
        let c = |m: &OsimModel| m.multibody.coordinates.iter().map(|c| format!("{c:?}")).collect::<Vec<_>>();
        assert_eq!(c(&a), c(&b), "{tag}");
        assert_ne!(c(&a), c(&base), "{tag}: the test should change something");
    }
    // A required property left empty is an error that says so.
    let start = text.find("<mass>").unwrap();
    let end = start + text[start..].find("</mass>").unwrap() + 7;
    let bad = format!("{}<mass/>{}", &text[..start], &text[end..]);
    let e = parse(&bad, false).unwrap_err();
    assert_eq!(e.line, Some(line_of(&bad, "<mass/>")));
    assert!(e.message.contains("<mass> is empty"), "{e}");
    // In a pre-4.0 file OpenSim's upgrade reads inertias and joint placements as numbers and
    // refuses empty ones (checked with OpenSim 4.6); so does the reader, at the element.
    let v3 = fixture("joints3.osim");
    for (from, to) in [("<inertia_xy>0.004</inertia_xy>", "<inertia_xy></inertia_xy>"), ("<location_in_parent>0.1 0.9 -0.05</location_in_parent>", "<location_in_parent/>")] {
        let bad = v3.replacen(from, to, 1);
        let e = parse(&bad, false).unwrap_err();
        assert_eq!(e.line, Some(line_of(&bad, to)), "{e}");
        assert!(e.message.contains("is empty") && e.message.contains("OpenSim 4.6"), "{e}");
    }
}

#[test]
fn files_opensim_refuses_are_refused_with_the_reason() {
    // Older than OpenSim 1.9.1.
    let old = fixture("upgrade2x.osim").replacen("Version=\"20301\"", "Version=\"10600\"", 1);
    let e = parse(&old, false).unwrap_err();
    assert_eq!(e.line, Some(line_of(&old, "<OpenSimDocument")));
    assert!(e.message.contains("Version=\"10600\"") && e.message.contains("OpenSim 3.3"), "{e}");
    // A 4.x layout (model-level JointSet, no <Joint> in the bodies) labelled 3.x: OpenSim 4.6
    // fails on it; it used to load here as a model with no bodies.
    let v4 = fixture("joints4.osim");
    for version in ["30000", "20303"] {
        let labelled = v4.replacen("Version=\"40000\"", &format!("Version=\"{version}\""), 1);
        let e = parse(&labelled, false).unwrap_err();
        assert_eq!(e.line, Some(line_of(&labelled, "<JointSet")), "{e}");
        assert!(e.message.contains("model-level <JointSet>") && e.message.contains(version), "{e}");
    }
    // Bodies but no joint at all: an error, not an empty model.
    let v3 = fixture("joints3.osim");
    let mut no_joints = v3.clone();
    while let Some(a) = no_joints.find("<Joint>") {
        let b = a + no_joints[a..].find("</Joint>").unwrap() + "</Joint>".len();
        no_joints.replace_range(a..b, "<Joint />");
    }
    let e = parse(&no_joints, false).unwrap_err();
    assert_eq!(e.line, Some(line_of(&no_joints, "<Body name=\"thigh\"")), "{e}");
    assert!(e.message.contains("none of the") && e.message.contains("connected to ground"), "{e}");
    // A pre-4.0 file labelled 4.x: the message says what the bodies hold.
    let e = parse(&v3.replacen("Version=\"30000\"", "Version=\"40000\"", 1), false).unwrap_err();
    assert!(e.message.contains("the bodies hold <Joint> elements") && e.message.contains("Version=\"40000\""), "{e}");
    // A file of 2.3.1 or before that already uses the later names is read under those names,
    // as OpenSim's renames then find nothing to rename.
    let later_names = fixture("joints3.osim").replacen("Version=\"30000\"", "Version=\"20301\"", 1);
    assert_eq!(parse(&later_names, false).unwrap().multibody.nq(), parse(&fixture("joints3.osim"), false).unwrap().multibody.nq());
    // (In a GeometryPath only: a PathPointSet held by the muscle itself is not moved into one, by
    // OpenSim either.)
    let text = fixture("upgrade2x.osim");
    let at = text.find("<Thelen2003Muscle name=\"extensor\">").unwrap();
    let renamed = text[at..].replace("MusclePointSet", "PathPointSet").replace("<pennation_angle>", "<pennation_angle_at_optimal>");
    let m = parse(&format!("{}{}", &text[..at], renamed.replace("</pennation_angle>", "</pennation_angle_at_optimal>")), false).unwrap_or_else(|e| panic!("{e}"));
    let MuscleParams::Thelen2003(p) = &m.muscles[1].params else { panic!() };
    assert_eq!((p.pennation_angle_at_optimal, m.muscles[1].path.points.len()), (0.05, 3));
    let flexor = text.find("<Thelen2003Muscle name=\"flexor\">").unwrap();
    let held = format!("{}{}{}", &text[..flexor], text[flexor..at].replace("MusclePointSet", "PathPointSet"), &text[at..]);
    let e = parse(&held, false).unwrap_err();
    assert_eq!(e.line, Some(line_of(&held, "<Thelen2003Muscle name=\"flexor\"")), "{e}");
    // An empty model (no bodies at all) is still a model.
    let empty = "<OpenSimDocument Version=\"40000\"><Model name=\"e\"><BodySet><objects/></BodySet></Model></OpenSimDocument>";
    assert_eq!(parse(empty, false).unwrap().multibody.bodies.len(), 1);
}

#[test]
fn strict_lists_every_unsupported_item_grouped() {
    let text = fixture("upgrade2x.osim").replacen(
        "<HuntCrossleyForce name=\"heel_contact\">",
        "<ElasticFoundationForce name=\"b1\"/>\n\t\t\t\t<ElasticFoundationForce name=\"b2\"/>\n\t\t\t\t<HuntCrossleyForce name=\"heel_contact\">",
        1,
    );
    // A contact with an ellipsoid is not represented: one more unsupported type.
    let text = text.replacen("<geometry>heel floor</geometry>", "<geometry>heel sole</geometry>", 1).replacen(
        "<ContactSphere name=\"heel\">",
        "<ContactEllipsoid name=\"sole\">\n\t\t\t\t\t<body_name>shank</body_name>\n\t\t\t\t\t<radii>0.05 0.02 0.03</radii>\n\t\t\t\t</ContactEllipsoid>\n\t\t\t\t<ContactSphere name=\"heel\">",
        1,
    );
    let lenient = parse(&text, false).unwrap();
    let e = parse(&text, true).unwrap_err();
    assert_eq!(e.line, Some(lenient.report.unsupported[0].line));
    let n = lenient.report.unsupported.len();
    assert!(n >= 3, "{}", lenient.report);
    assert!(e.message.starts_with(&format!("unsupported (strict mode): {n} unsupported items of ")), "{e}");
    assert!(e.message.contains("\n  ElasticFoundationForce (2):\n    line "), "{e}");
    assert!(e.message.contains(&format!("line {} 'b2'", line_of(&text, "\"b2\""))), "{e}");
    assert!(e.message.contains("\n  HuntCrossleyForce (1):") && e.message.contains("geometry 'sole' is a ContactEllipsoid"), "{e}");
    for note in &lenient.report.unsupported {
        assert!(e.message.contains(&format!("line {}", note.line)), "{note} missing from {e}");
    }
}

#[test]
fn activation_coordinate_actuators_match_opensim() {
    let Some(d) = common::shared_data() else { return };
    let model = read_osim(d.join("predsim/Falisse_et_al_2022/Falisse_et_al_2022.osim"), &ReadOptions::default()).unwrap();
    let refs = common::read_fixture(&common::fixtures().join("Falisse_et_al_2022_actuators.csv"));
    let get = |q: &str, n: &str| refs[0].scalar[&(q.to_string(), n.to_string())];
    let mb = &model.multibody;
    let q: Vec<f64> = mb.coordinates.iter().map(|c| c.default_value).collect();
    let zero = vec![0.0; mb.nq()];
    let kin = mb.kinematics(&q, &zero, &zero);
    let mut n = 0;
    for f in model.forces.iter().filter(|f| f.opensim_type == "ActivationCoordinateActuator") {
        let cadence_model::force::ForceElement::CoordinateActuator(a) = &f.element else { panic!("{}", f.element.name()) };
        let act = a.activation.as_ref().expect("an activation");
        assert_eq!(a.optimal_force, get("optimal_force", &a.name));
        assert_eq!(act.time_constant, get("activation_time_constant", &a.name));
        assert_eq!(act.default_activation, get("default_activation", &a.name));
        assert_eq!(a.control_range, [get("min_control", &a.name), get("max_control", &a.name)]);
        // The force at activation 0.37 and the activation rate at control 0.8.
        let applied = f.element.apply(mb, &kin, &q, &zero, 0.0, 0.37);
        assert_eq!(applied.generalized.len(), 1);
        assert!((applied.generalized[0].1 - get("actuation", &a.name)).abs() < 1e-12, "{}", a.name);
        assert!((act.rate(0.8, 0.37) - get("activation_rate", &a.name)).abs() < 1e-12, "{}", a.name);
        n += 1;
    }
    assert_eq!(n, refs[0].scalar.len() / 7);
    assert_eq!(n, 8);
}

/// The check: every shared `.osim` reads with nothing unsupported.
#[test]
fn every_shared_model_reads_with_nothing_unsupported() {
    let Some(d) = common::shared_data() else { return };
    let mut files = vec![];
    let mut dirs = vec![d.clone()];
    while let Some(dir) = dirs.pop() {
        for e in std::fs::read_dir(&dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "osim") {
                files.push(p);
            }
        }
    }
    assert!(files.len() >= 8, "{files:?}");
    for f in &files {
        let m = read_osim(f, &ReadOptions { strict: true, ..Default::default() }).unwrap_or_else(|e| panic!("{e}"));
        assert!(m.multibody.bodies.len() > 1, "{}", f.display());
    }
}

/// HuntCrossleyForce and SmoothSphereHalfSpaceForce (sphere on a tilted half-space, sliding) and
/// a BushingForce between offset frames, against OpenSim 4.6's record values: the force and the
/// torque about the body origin on the ball, in ground.
#[test]
fn contact_forces_match_opensim() {
    let model = read_osim(common::fixtures().join("forces4.osim"), &ReadOptions { strict: true, ..Default::default() }).unwrap_or_else(|e| panic!("{e}"));
    let mb = &model.multibody;
    let ball = mb.bodies.iter().position(|b| b.name == "ball").unwrap();
    let refs = common::read_fixture(&common::fixtures().join("forces4_forces.csv"));
    for (kind, record) in [("HuntCrossleyForce", "ball_contact.ball"), ("SmoothSphereHalfSpaceForce", "ball_smooth.Sphere"), ("BushingForce", "ball_bushing.ball_bush")] {
        let f = &model.forces.iter().find(|f| f.opensim_type == kind).expect("read").element;
        let (mut worst, mut in_contact) = (0.0f64, 0);
        for (k, s) in refs.iter().enumerate() {
            let by_name = |q: &str| model.coordinate_names.iter().map(|n| s.scalar[&(q.to_string(), n.clone())]).collect::<Vec<f64>>();
            let (q, qd) = (by_name("q"), by_name("qd"));
            let kin = mb.kinematics(&q, &qd, &vec![0.0; mb.nq()]);
            let applied = f.apply(mb, &kin, &q, &qd, 0.0, 0.0);
            let (force, torque) = common::load_on_body(&applied, ball, kin.pose[ball].pos);
            let rec = |what: &str, i: usize| s.scalar[&("record".to_string(), format!("{record}.{what}.{}", ["X", "Y", "Z"][i]))];
            let scale = 1.0 + rec("force", 1).abs();
            for i in 0..3 {
                worst = worst.max((force[i] - rec("force", i)).abs() / scale).max((torque[i] - rec("torque", i)).abs() / scale);
            }
            if rec("force", 1).abs() > 1.0 || kind == "BushingForce" {
                in_contact += 1;
            } else if kind == "HuntCrossleyForce" {
                assert!(applied.loads.is_empty(), "sample {k}: no contact in OpenSim");
            }
        }
        println!("{kind}: {in_contact} of {} samples loaded (in contact), force and torque within {worst:.1e} (relative to 1 + |F_y|)", refs.len());
        assert!(in_contact >= 7, "{kind}");
        assert!(worst < 1e-12, "{kind}: {worst}");
    }
}

/// PathSpring and PathActuator against OpenSim 4.6: the spring's length, lengthening speed and
/// tension, and both generalised forces (tension times OpenSim's moment arms; no wrapping, so
/// those are -dL/dq).
#[test]
fn path_springs_and_actuators_match_opensim() {
    let model = read_osim(common::fixtures().join("forces4.osim"), &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let mb = &model.multibody;
    let refs = common::read_fixture(&common::fixtures().join("forces4_forces.csv"));
    let force = |kind: &str| &model.forces.iter().find(|f| f.opensim_type == kind).unwrap_or_else(|| panic!("{kind}")).element;
    let (spring, pull) = (force("PathSpring"), force("PathActuator"));
    let cadence_model::force::ForceElement::PathSpring(sp) = spring else { panic!() };
    let mut worst = 0.0f64;
    for s in &refs {
        let get = |q: &str, n: &str| s.scalar[&(q.to_string(), n.to_string())];
        let by_name = |q: &str| model.coordinate_names.iter().map(|n| get(q, n)).collect::<Vec<f64>>();
        let (q, qd) = (by_name("q"), by_name("qd"));
        let kin = mb.kinematics(&q, &qd, &vec![0.0; mb.nq()]);
        let tension = sp.tension(mb, &kin, &q, &qd);
        worst = worst.max((sp.path.length(mb, &kin, &q) - get("spring_length", "ball_spring")).abs());
        worst = worst.max((sp.path.lengthening_speed(mb, &kin, &q, &qd) - get("spring_speed", "ball_spring")).abs());
        worst = worst.max((tension - get("spring_tension", "ball_spring")).abs() / tension.abs());
        let control = 0.6;
        for (f, t, arm) in [(spring, tension, "spring_moment_arm"), (pull, control * 50.0, "pull_moment_arm")] {
            let applied = f.apply(mb, &kin, &q, &qd, 0.0, control);
            assert!(applied.loads.is_empty());
            for (i, n) in model.coordinate_names.iter().enumerate() {
                let tau: f64 = applied.generalized.iter().filter(|(c, _)| *c == i).map(|(_, v)| v).sum();
                worst = worst.max((tau - t * get(arm, n)).abs() / t.abs());
            }
        }
    }
    println!("PathSpring, PathActuator: {} samples, within {worst:.1e} of OpenSim 4.6", refs.len());
    assert!(worst < 1e-12, "{worst}");
    assert!(pull.is_actuator() && !spring.is_actuator());
}

/// ExpressionBasedCoordinateForce against OpenSim 4.6 (getForceMagnitude): one of the shared
/// 3-D model's expressions and one using every operator and most functions.
#[test]
fn expression_based_coordinate_forces_match_opensim() {
    let model = read_osim(common::fixtures().join("forces4.osim"), &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let mb = &model.multibody;
    let refs = common::read_fixture(&common::fixtures().join("forces4_forces.csv"));
    let mut worst = 0.0f64;
    for s in &refs {
        let by_name = |q: &str| model.coordinate_names.iter().map(|n| s.scalar[&(q.to_string(), n.clone())]).collect::<Vec<f64>>();
        let (q, qd) = (by_name("q"), by_name("qd"));
        let kin = mb.kinematics(&q, &qd, &vec![0.0; mb.nq()]);
        for name in ["ball_rx_passive", "ball_ty_syntax"] {
            let f = model.forces.iter().find(|f| f.element.name() == name).unwrap();
            let applied = f.element.apply(mb, &kin, &q, &qd, 0.0, 0.0);
            let want = s.scalar[&("expression_force".to_string(), name.to_string())];
            assert_eq!(applied.generalized.len(), 1);
            worst = worst.max((applied.generalized[0].1 - want).abs() / (1.0 + want.abs()));
        }
    }
    println!("ExpressionBasedCoordinateForce: {} samples, within {worst:.1e} of OpenSim 4.6", refs.len());
    assert!(worst < 1e-14, "{worst}");
    // A bad expression is refused at its element, saying where in the expression.
    let text = fixture("forces4.osim");
    let bad = text.replacen("-1.0*qdot</expression>", "-1.0*qdott</expression>", 1);
    let e = parse(&bad, false).unwrap_err();
    assert_eq!(e.line, Some(line_of(&bad, "qdott")), "{e}");
    assert!(e.message.contains("unknown variable 'qdott'") && e.message.contains("(expected one of: q, qdot)"), "{e}");
}

/// Every expression of the shared 3-D model's ExpressionBasedCoordinateForce set parses.
#[test]
fn shared_expression_force_set_parses() {
    let Some(d) = common::shared_data() else { return };
    let text = std::fs::read_to_string(d.join("moco-examples/example3DWalking/subject_walk_scaled_ExpressionBasedCoordinateForceSet.xml")).unwrap();
    let mut n = 0;
    for part in text.split("<expression>").skip(1) {
        let e = part.split("</expression>").next().unwrap().trim();
        let parsed = cadence_model::expression::Expression::parse(e, &["q", "qdot"]).unwrap_or_else(|m| panic!("{e}: {m}"));
        assert!(parsed.eval(&[0.1, 0.2]).is_finite(), "{e}");
        n += 1;
    }
    assert!(n >= 8, "{n}");
}

/// A 3.x BushingForce names its bodies and places its frames with location/orientation pairs.
#[test]
fn opensim_3x_bushing_frames() {
    let text = fixture("joints3.osim");
    let bushing = "<BushingForce name=\"hip_bushing\">\n<body_1>ground</body_1>\n<body_2>thigh</body_2>\n<location_body_1>0.1 0.2 0.3</location_body_1>\n<orientation_body_1>0.3 0 0</orientation_body_1>\n<location_body_2>0 -0.1 0</location_body_2>\n<rotational_stiffness>1 2 3</rotational_stiffness>\n</BushingForce>\n";
    let i = text.find("<ForceSet").expect("joints3.osim has a ForceSet");
    let j = i + text[i..].find("<objects>").unwrap() + "<objects>".len();
    let m = parse(&format!("{}\n{bushing}{}", &text[..j], &text[j..]), false).unwrap_or_else(|e| panic!("{e}"));
    let f = m.forces.iter().find(|f| f.element.name() == "hip_bushing").expect("read");
    let cadence_model::force::ForceElement::BushingForce(b) = &f.element else { panic!("not a bushing") };
    let thigh = m.multibody.bodies.iter().position(|b| b.name == "thigh").unwrap();
    assert_eq!((b.frames[0].0, b.frames[1].0), (0, thigh));
    assert_eq!(b.frames[0].1, cadence_model::spatial::Transform::from_xyz([0.1, 0.2, 0.3], [0.3, 0.0, 0.0]));
    assert_eq!(b.frames[1].1.pos.0, [0.0, -0.1, 0.0]);
    assert_eq!((b.rotational_stiffness, b.translational_stiffness), ([1.0, 2.0, 3.0], [0.0; 3]));
}

/// Forces in the model's own <components> (Moco's 2D gait model keeps its muscles, contacts and
/// actuator there) are read as the ForceSet's, against OpenSim 4.6.
#[test]
fn forces_in_model_components_match_opensim() {
    let Some(d) = common::shared_data() else { return };
    let model = read_osim(d.join("moco-examples/example2DWalking/2D_gait.osim"), &ReadOptions { strict: true, ..Default::default() }).unwrap();
    assert!(model.report.ignored.is_empty(), "{}", model.report);
    let refs = common::read_fixture(&common::fixtures().join("2D_gait_components.csv"));
    let get = |k: usize, q: &str, n: &str| refs[k].scalar[&(q.to_string(), n.to_string())];
    assert_eq!(model.muscles.len() as f64, get(0, "count", "muscles"));
    assert_eq!((model.muscles.len() + model.forces.len()) as f64, get(0, "count", "forces"));
    let mb = &model.multibody;
    let mut worst = 0.0f64;
    for (k, s) in refs.iter().enumerate() {
        let q: Vec<f64> = if k == 0 {
            mb.coordinates.iter().map(|c| c.default_value).collect()
        } else {
            model.coordinate_names.iter().map(|n| s.scalar[&("q".to_string(), n.clone())]).collect()
        };
        let zero = vec![0.0; mb.nq()];
        let kin = mb.kinematics(&q, &zero, &zero);
        for m in &model.muscles {
            if k == 0 {
                assert_eq!(m.max_isometric_force(), get(0, "max_isometric_force", &m.name));
                assert_eq!(m.optimal_fiber_length(), get(0, "optimal_fiber_length", &m.name));
                assert_eq!(m.tendon_slack_length(), get(0, "tendon_slack_length", &m.name));
            }
            worst = worst.max((m.path.length(mb, &kin, &q) - get(k, "length", &m.name)).abs());
        }
    }
    println!("2D_gait: {} muscles and {} other forces from <components>; lengths within {worst:.1e} m of OpenSim 4.6", model.muscles.len(), model.forces.len());
    assert!(worst < 1e-12, "{worst}");
}
