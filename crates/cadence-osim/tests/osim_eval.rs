//! `cadence_osim::eval::evaluate_osim` at the default pose against OpenSim 4.6
//! (tools/reference/osim_eval_reference.py, fixtures `<model>_eval.csv`): body origins, muscle
//! path lengths and moment arms, muscle forces at equilibrium, inverse dynamics at zero
//! acceleration and each force element's generalised force.
//!
//! Tolerances (issue 11): lengths within 1e-6 m and moment arms within 1e-4 m where OpenSim's
//! path does not wrap; body origins within 1e-10 m; muscle forces within 1e-5 relative to
//! max(|F|, 1 N), as in osim_muscles.rs; inverse dynamics within 1e-8 relative to max(|tau|, 1).
//! Wrapped paths are evaluated in OpenSim wrap mode and held to the bounds measured for them
//! (`WrapBounds`), as are paths where OpenSim's moment arm, `computeMomentArm`, is not the
//! derivative of its own length (see osim_muscles.rs); Cadence's moment arm is.

mod common;

use cadence_model::wrap::WrapAlgorithm;
use cadence_osim::eval::{evaluate_osim, Element, EvalOptions, ModelEvaluation, Pose};
use cadence_osim::ReadOptions;
use common::{read_fixture, Sample};
use std::collections::BTreeSet;

/// Largest errors found, per quantity.
#[derive(Default, Debug)]
struct Errors {
    length: f64,
    /// Path lengthening speeds (m/s), wrapped or not.
    speed: f64,
    moment_arm: f64,
    wrapped_length: f64,
    wrapped_moment_arm: f64,
    muscle_force: f64,
    wrapped_muscle_force: f64,
    wrapped_force_element: f64,
    body: f64,
    inverse_dynamics: f64,
    force_element: f64,
}

/// Bounds for the muscles whose OpenSim path wraps at the pose, or whose OpenSim moment arm
/// (`computeMomentArm`) differs from -dL/dq of OpenSim's own length by more than 1e-6 m (Park's
/// `*_NoPatella` muscles, whose MovingPathPoints `computeMomentArm` does not differentiate):
/// lengths, moment arms against -dL/dq of OpenSim's length (central differences in the
/// fixture), muscle forces, and generalised forces (relative; OpenSim applies the tension
/// through `computeMomentArm`, Cadence through -dL/dq).
struct WrapBounds {
    length: f64,
    moment_arm: f64,
    force: f64,
    generalized: f64,
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1.0)
}

fn get(s: &Sample, q: &str, n: &str) -> f64 {
    *s.scalar.get(&(q.to_string(), n.to_string())).unwrap_or_else(|| panic!("fixture: no {q} for '{n}'"))
}

/// Which sample of the fixture, and the pose that gives it: `None` for the default pose (sample
/// 0), else (sample, motion file under shared/data or, as `fixtures/<name>`, in this crate's
/// fixtures, time).
type PoseSample<'a> = Option<(usize, &'a str, f64)>;

/// What is compared.
#[derive(Clone, Copy, PartialEq)]
enum Scope {
    /// Everything in the fixture.
    All,
    /// Coordinates, body origins, inverse dynamics and muscle paths (a sample whose forces
    /// OpenSim's dynamic equilibrium splits differently: with speeds).
    Paths,
    /// Coordinates, body origins and inverse dynamics (a model whose forces the reader does not
    /// read yet).
    Bodies,
}

fn compare(stem: &str, rel_path: &str, scope: Scope, pose: PoseSample) -> Option<(ModelEvaluation, Errors)> {
    let forces = scope == Scope::All;
    let data = common::shared_data()?;
    let path = data.join(rel_path);
    let mut fixture = read_fixture(&common::fixtures().join(format!("{stem}_eval.csv")));
    // The 3-D models keep their forces (sample 0) in a second file, each under 50 KB.
    let forces_file = common::fixtures().join(format!("{stem}_eval_forces.csv"));
    if forces_file.exists() {
        for (k, extra) in read_fixture(&forces_file).into_iter().enumerate() {
            fixture[k].scalar.extend(extra.scalar);
            fixture[k].indexed.extend(extra.indexed);
        }
    }
    let (k, pose, time) = match pose {
        None => (0, Pose::Default, None),
        Some((k, motion, t)) => {
            let file = match motion.strip_prefix("fixtures/") {
                Some(name) => common::fixtures().join(name),
                None => data.join(motion),
            };
            (k, Pose::File(file), Some(t))
        }
    };
    let s = &fixture[k];
    let options = EvalOptions {
        pose,
        time,
        activation: get(s, "activation", ""),
        read: ReadOptions { round_like_opensim4_upgrade: true, wrap_algorithm: WrapAlgorithm::OpenSim, ..Default::default() },
        function_based_paths: None,
    };
    let ev = evaluate_osim(&path, &options).unwrap_or_else(|e| panic!("{stem}: {e}"));
    assert_eq!(ev.evaluation.time, get(s, "time", ""), "{stem} sample {k}: time");
    let names = &ev.model.coordinate_names;
    let mut err = Errors::default();
    let v = |element, name: &str, quantity, about: &str| {
        ev.value(element, name, quantity, about).unwrap_or_else(|| panic!("{stem}: no {quantity} of {name} {about} in the evaluation"))
    };
    let fixture_coords: BTreeSet<&String> = s.scalar.keys().filter(|(q, _)| q == "q").map(|(_, n)| n).collect();
    assert_eq!(fixture_coords, names.iter().collect(), "{stem}: coordinates differ from OpenSim's");
    for n in names {
        assert!((v(Element::Coordinate, n, "value", "") - get(s, "q", n)).abs() < 1e-15, "{stem} sample {k}: value of {n}");
        assert!((v(Element::Coordinate, n, "speed", "") - get(s, "qd", n)).abs() < 1e-15, "{stem} sample {k}: speed of {n}");
    }
    let fixture_muscles: BTreeSet<&String> = s.scalar.keys().filter(|(q, _)| q == "length").map(|(_, n)| n).collect();
    let our_muscles: BTreeSet<&String> = ev.evaluation.muscles.iter().map(|m| &m.name).collect();
    if scope != Scope::Bodies {
        assert_eq!(our_muscles, fixture_muscles, "{stem}: muscles differ from OpenSim's");
    }
    // Muscles whose OpenSim path wraps, or whose computeMomentArm is not -dL/dq of its length.
    let mut inconsistent = BTreeSet::new();
    for m in &ev.evaluation.muscles {
        let n = m.name.as_str();
        let w = get(s, "wrapped", n) != 0.0;
        let e_len = (m.length - get(s, "length", n)).abs();
        let e_speed = (m.lengthening_speed - get(s, "speed", n)).abs();
        err.speed = err.speed.max(e_speed);
        // Moment arms about every coordinate either side reports, against OpenSim's
        // computeMomentArm (ma) and against -dL/dq of OpenSim's length (ma_fd).
        let (mut e_ma, mut e_fd, mut opensim_consistent): (f64, f64, bool) = (0.0, 0.0, !w);
        for c in names {
            let ma = s.indexed.get(&("ma".into(), n.into(), c.clone())).copied().unwrap_or(0.0);
            // The fixture has ma_fd only where it differs from ma by more than 1e-8.
            let fd = s.indexed.get(&("ma_fd".into(), n.into(), c.clone())).copied().unwrap_or(ma);
            let ours = ev.value(Element::Muscle, n, "moment_arm", c).unwrap_or(0.0);
            opensim_consistent &= (ma - fd).abs() <= 1e-6;
            // OpenSim's computeMomentArm gives round-off (1e-18) about coordinates a path does
            // not span.
            if fd.abs() > 1e-6 {
                assert!(ev.value(Element::Muscle, n, "moment_arm", c).is_some(), "{stem}: {n} spans {c} in OpenSim, not in Cadence");
            }
            e_ma = e_ma.max((ours - ma).abs());
            e_fd = e_fd.max((ours - fd).abs());
        }
        let mut e_f: f64 = 0.0;
        for q in ["tendon_force", "fiber_force", "active_fiber_force", "passive_fiber_force"].iter().filter(|_| forces) {
            e_f = e_f.max(rel(v(Element::Muscle, n, q, ""), get(s, q, n)));
        }
        println!(
            "{stem}: {n:<12} wrapped {} length {:.2e} m  moment arm {e_ma:.2e} (vs -dL/dq {e_fd:.2e})  forces {e_f:.2e} (tendon force {:.6} N, OpenSim {:?} N)",
            w as u8,
            e_len,
            m.output.tendon_force,
            s.scalar.get(&("tendon_force".to_string(), n.to_string()))
        );
        if opensim_consistent {
            err.length = err.length.max(e_len);
            err.moment_arm = err.moment_arm.max(e_ma);
            err.muscle_force = err.muscle_force.max(e_f);
        } else {
            inconsistent.insert(n.to_string());
            err.wrapped_length = err.wrapped_length.max(e_len);
            err.wrapped_moment_arm = err.wrapped_moment_arm.max(e_fd);
            err.wrapped_muscle_force = err.wrapped_muscle_force.max(e_f);
        }
    }
    for (b, body) in ev.model.multibody.bodies.iter().enumerate() {
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            let theirs = *s.indexed.get(&("pos".into(), body.name.clone(), i.to_string())).unwrap_or_else(|| panic!("{stem}: no body {} in the fixture", body.name));
            let ours = v(Element::Body, &body.name, "position", axis);
            assert_eq!(ours, ev.evaluation.body_positions[b][i]);
            err.body = err.body.max((ours - theirs).abs());
        }
    }
    // Force elements: every one OpenSim reports must be ours too, and the same on every coordinate.
    let fixture_forces: BTreeSet<&String> = s.indexed.keys().filter(|(q, _, _)| q == "tau_force").map(|(_, n, _)| n).collect();
    for f in fixture_forces.iter().filter(|_| forces) {
        assert!(ev.evaluation.forces.iter().any(|g| &&g.name == f), "{stem}: force '{f}' has a generalised force in OpenSim, not in Cadence");
    }
    for c in names {
        err.inverse_dynamics = err.inverse_dynamics.max(rel(v(Element::Coordinate, c, "inverse_dynamics", ""), get(s, "tau_id", c)));
        for f in ev.evaluation.forces.iter().filter(|_| forces) {
            // A muscle's generalised force in OpenSim is F_t * computeMomentArm (not in the
            // fixture; osim_muscle_reference.py checks the relation to 5e-14).
            let theirs = if our_muscles.contains(&f.name) {
                let ma = s.indexed.get(&("ma".into(), f.name.clone(), c.clone())).copied().unwrap_or(0.0);
                get(s, "tendon_force", &f.name) * ma
            } else {
                s.indexed.get(&("tau_force".into(), f.name.clone(), c.clone())).copied().unwrap_or(0.0)
            };
            let e = rel(v(Element::Coordinate, c, "force", &f.name), theirs);
            if inconsistent.contains(&f.name) {
                err.wrapped_force_element = err.wrapped_force_element.max(e);
            } else {
                err.force_element = err.force_element.max(e);
            }
        }
    }
    println!("{stem}: {err:?}");
    Some((ev, err))
}

fn check(stem: &str, rel_path: &str, wrap: WrapBounds) {
    check_at(stem, rel_path, wrap, None);
}

fn check_at(stem: &str, rel_path: &str, wrap: WrapBounds, pose: PoseSample) {
    check_scope(stem, rel_path, wrap, pose, Scope::All);
}

fn check_scope(stem: &str, rel_path: &str, wrap: WrapBounds, pose: PoseSample, scope: Scope) {
    let Some((ev, e)) = compare(stem, rel_path, scope, pose) else { return };
    assert!(!ev.evaluation.muscles.is_empty(), "{stem}: no muscles evaluated");
    assert!(e.length <= 1e-6, "{stem}: length error {:e} m", e.length);
    assert!(e.speed <= 1e-10, "{stem}: lengthening speed error {:e} m/s", e.speed);
    assert!(e.moment_arm <= 1e-4, "{stem}: moment arm error {:e} m", e.moment_arm);
    assert!(e.body <= 1e-10, "{stem}: body origin error {:e} m", e.body);
    assert!(e.muscle_force <= 1e-5, "{stem}: muscle force error {:e}", e.muscle_force);
    assert!(e.inverse_dynamics <= 1e-8, "{stem}: inverse dynamics error {:e}", e.inverse_dynamics);
    assert!(e.force_element <= 1e-5, "{stem}: force element error {:e}", e.force_element);
    assert!(e.wrapped_length <= wrap.length, "{stem}: wrapped length error {:e} m", e.wrapped_length);
    assert!(e.wrapped_moment_arm <= wrap.moment_arm, "{stem}: wrapped moment arm error {:e} m", e.wrapped_moment_arm);
    assert!(e.wrapped_muscle_force <= wrap.force, "{stem}: wrapped muscle force error {:e}", e.wrapped_muscle_force);
    assert!(e.wrapped_force_element <= wrap.generalized, "{stem}: wrapped muscle generalised force error {:e}", e.wrapped_force_element);
}

const NO_WRAP: WrapBounds = WrapBounds { length: 0.0, moment_arm: 0.0, force: 0.0, generalized: 0.0 };

/// BIClong and BRA wrap at the default pose. Measured: lengths within 2.2e-9 m, moment arms
/// within 1.4e-8 m of -dL/dq of OpenSim's length (2.6e-4 m from its computeMomentArm, BIClong),
/// muscle forces within 1.5e-7 relative, generalised forces 1.2e-2.
#[test]
fn arm26_eval_matches_opensim() {
    check("arm26", "opensim-models/arm26.osim", WrapBounds { length: 1e-8, moment_arm: 1e-7, force: 1e-6, generalized: 2e-2 });
}

#[test]
fn leg6dof9musc_eval_matches_opensim() {
    check("leg6dof9musc", "opensim-models/leg6dof9musc.osim", NO_WRAP);
}

#[test]
fn gait10dof18musc_eval_matches_opensim() {
    check("gait10dof18musc", "opensim-models/gait10dof18musc.osim", NO_WRAP);
}

/// A pose read from a motion file in degrees (subject01_walk_IK.mot at its row t = 0.8 s).
#[test]
fn gait10dof18musc_eval_at_a_motion_pose_matches_opensim() {
    check_at("gait10dof18musc", "opensim-models/gait10dof18musc.osim", NO_WRAP, Some((1, "opensim-models/subject01_walk_IK.mot", 0.8)));
}

/// The same pose with speeds, from a states file OpenSim wrote (state paths as column labels):
/// lengthening speeds, paths and inverse dynamics with Coriolis terms (no muscle forces: with
/// speeds OpenSim's equilibrium splits the lengthening between fibre and tendon, Cadence's is
/// the static one).
#[test]
fn gait10dof18musc_eval_with_speeds_matches_opensim() {
    let pose = Some((2, "fixtures/gait10dof18musc_eval_states.sto", 0.8));
    check_scope("gait10dof18musc", "opensim-models/gait10dof18musc.osim", NO_WRAP, pose, Scope::Paths);
}

/// 2D_gait keeps its 18 muscles and 4 contact forces in the model's `<components>`, not in a
/// ForceSet: the whole evaluation, muscles and contacts included.
#[test]
fn gait2d_eval_matches_opensim() {
    check("2D_gait", "moco-examples/example2DWalking/2D_gait.osim", NO_WRAP);
}

/// What the reader does read of 2D_gait: coordinates, body origins and inverse dynamics.
#[test]
fn gait2d_bodies_and_inverse_dynamics_match_opensim() {
    let Some((ev, e)) = compare("2D_gait", "moco-examples/example2DWalking/2D_gait.osim", Scope::Bodies, None) else { return };
    assert_eq!(ev.evaluation.body_positions.len(), 13, "2D_gait: ground and 12 bodies");
    assert!(e.body <= 1e-10, "2D_gait: body origin error {:e} m", e.body);
    assert!(e.inverse_dynamics <= 1e-8, "2D_gait: inverse dynamics error {:e}", e.inverse_dynamics);
}

/// Park's model: seven muscles wrap at the default pose and two more (recfem_r_NoPatella,
/// vaslat140_r_NoPatella) have MovingPathPoints. Measured on those: lengths within 2.7e-6 m
/// (gasmed_r, two wrap objects, see osim_paths.rs), moment arms within 6.1e-6 m of -dL/dq of
/// OpenSim's length, muscle forces 2.5e-4 relative (gasmed_r, from its length), generalised
/// forces 0.30 relative.
#[test]
fn pedaling_model_eval_matches_opensim() {
    check("Pedaling_Model", "park2020/Pedaling_Model.osim", WrapBounds { length: 5e-6, moment_arm: 1e-5, force: 1e-3, generalized: 0.5 });
}

#[test]
fn subject01_metabolics_eval_matches_opensim() {
    check("subject01_metabolics", "opensim-models/subject01_metabolics.osim", NO_WRAP);
}

/// The 3-D models, their forces from `<stem>_eval_forces.csv`. subject_walk_scaled: 26 of its
/// 80 muscles wrap at the default pose. Measured on those: lengths within 6.3e-6 m (gaslat_l/r;
/// 3.3e-7 m gasmed), moment arms within 2.2e-6 m of -dL/dq of OpenSim's length (gaslat's
/// computeMomentArm is 1.5e-2 m from both), muscle forces within 5.5e-5 relative, generalised
/// forces within 0.53 relative (OpenSim applies gaslat's tension through that moment arm); on
/// the other muscles forces within 5.7e-8.
#[test]
fn subject_walk_scaled_eval_matches_opensim() {
    let wrap = WrapBounds { length: 1e-5, moment_arm: 5e-6, force: 1e-4, generalized: 0.6 };
    check_scope("subject_walk_scaled", "moco-examples/example3DWalking/subject_walk_scaled.osim", wrap, None, Scope::All);
}

/// Falisse 2022 (92 Thelen muscles, no wrapping): measured muscle forces and the other force
/// elements' generalised forces within 1.9e-8 relative.
#[test]
fn falisse_2022_eval_matches_opensim() {
    check_scope("Falisse_et_al_2022", "predsim/Falisse_et_al_2022/Falisse_et_al_2022.osim", NO_WRAP, None, Scope::All);
}

/// Accelerations given in a pose file (`<coordinate>_acceleration` columns) enter the inverse
/// dynamics: the result is the zero-acceleration one plus M(q) qdd.
#[test]
fn accelerations_from_a_pose_file_enter_inverse_dynamics() {
    let Some(data) = common::shared_data() else { return };
    let path = data.join("opensim-models/gait10dof18musc.osim");
    let base = evaluate_osim(&path, &EvalOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let names = &base.model.coordinate_names;
    let q = base.evaluation.q.clone();
    let qdd: Vec<f64> = (0..names.len()).map(|i| 0.3 * (i as f64 + 1.0) * if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
    let mut labels = vec![];
    let mut row = vec![];
    for (i, n) in names.iter().enumerate() {
        labels.extend([n.clone(), format!("{n}_acceleration")]);
        row.extend([q[i], qdd[i]]);
    }
    let mut table = cadence_osim::Table::new("accelerations", labels);
    table.push_row(0.0, &row).unwrap();
    let dir = std::env::temp_dir().join(format!("cadence-osim-eval-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("accelerations.sto");
    cadence_osim::write_storage(&table, &file).unwrap();
    let ev = evaluate_osim(&path, &EvalOptions { pose: Pose::File(file), ..Default::default() }).unwrap_or_else(|e| panic!("{e}"));
    let m = base.model.multibody.mass_matrix(&q);
    for (i, n) in names.iter().enumerate() {
        assert!((ev.evaluation.qdd[i] - qdd[i]).abs() < 1e-12, "{n}: acceleration {} read as {}", qdd[i], ev.evaluation.qdd[i]);
        let expected = base.evaluation.inverse_dynamics[i] + m[i].iter().zip(&qdd).map(|(a, b)| a * b).sum::<f64>();
        let ours = ev.value(Element::Coordinate, n, "inverse_dynamics", "").unwrap();
        assert!(rel(ours, expected) < 1e-10, "{n}: inverse dynamics {ours}, expected {expected}");
        assert_ne!(ours, base.evaluation.inverse_dynamics[i], "{n}: the accelerations changed nothing");
    }
}
