//! Muscles read from .osim files against OpenSim 4.6 (tools/reference/osim_muscle_reference.py):
//! per muscle, at OpenSim's activation and fibre-length states, the tendon force, active and
//! passive fibre force, fibre velocity (the fibre-length state derivative), normalised fibre
//! length and pennation angle; and forward dynamics with every force of the model on.
//!
//! The muscle quantities are compared twice: with OpenSim's own muscle-tendon length and
//! lengthening speed (from the fixture), which isolates the muscle model, and with Cadence's
//! path (OpenSim wrap mode), which is what forward dynamics uses.
//!
//! Forward dynamics is compared twice as well: with Cadence's paths (-F_t dL/dq), and with the
//! tendon forces applied through OpenSim's `computeMomentArm` (in the fixture), which isolates
//! the muscle model, the multibody and the other forces (Park: springs, crank torque at the
//! sample's time) from the wrapping. As in the fixture script, constraints are left out
//! (leg6dof9musc's patella coupler): the dynamics is unconstrained on both sides.
//!
//! Errors: forces relative to max(|F|, 1 N); fibre velocity relative to max(|v|, 1 mm/s), because
//! at equilibrium OpenSim's |v| is 1e-9 m/s or less, the residual of its equilibrium solve,
//! whose digits follow from differences at round-off level in the force balance (measured worst:
//! Park gasmed_l, a weak muscle (3.8 N active) where the balance's slope is small: 2.203e-7 vs
//! 2.221e-7 m/s, which a normalised force difference of about 5e-11 explains); normalised fibre
//! length, pennation angle, muscle-
//! tendon length and speed, generalised forces (N m) and accelerations relative to max(|x|, 1).

mod common;

use cadence_model::model::Model;
use cadence_model::muscle::MuscleOutput;
use cadence_model::wrap::WrapAlgorithm;
use cadence_osim::{read_osim, OsimModel, ReadOptions};
use std::collections::BTreeMap;

use common::read_fixture;

/// Largest error per quantity, with where it occurred.
#[derive(Default)]
struct Worst(BTreeMap<String, (f64, String)>);

impl Worst {
    fn add(&mut self, what: &str, ours: f64, theirs: f64, floor: f64, at: impl FnOnce() -> String) {
        let e = (ours - theirs).abs() / theirs.abs().max(floor);
        let m = self.0.entry(what.to_string()).or_insert((0.0, String::new()));
        if e > m.0 || e.is_nan() {
            *m = (e, format!("{}: ours {ours:e}, OpenSim {theirs:e}", at()));
        }
    }
    fn print(&self, stem: &str) {
        for (k, (e, at)) in &self.0 {
            println!("{stem}: {k:<40} max {e:.2e}  ({at})");
        }
    }
    /// Every quantity whose name starts with one of `prefixes` within `tol`.
    fn check(&self, stem: &str, prefixes: &[&str], tol: f64) {
        for (k, (e, at)) in &self.0 {
            if prefixes.iter().any(|p| k.starts_with(p)) {
                assert!(*e <= tol, "{stem}: {k} error {e:e} exceeds {tol:e} ({at})");
            }
        }
    }
}

/// The fixture's muscle quantities and what Cadence gives for them.
const QUANTITIES: [(&str, f64); 6] = [
    ("tendon_force", 1.0),
    ("active_fiber_force", 1.0),
    ("passive_fiber_force", 1.0),
    ("fiber_velocity", 1e-3),
    ("normalized_fiber_length", 1.0),
    ("pennation_angle", 1.0),
];

fn ours(o: &MuscleOutput<f64>, quantity: &str) -> f64 {
    match quantity {
        "tendon_force" => o.tendon_force,
        "active_fiber_force" => o.active_fiber_force,
        // OpenSim's passive fibre force includes Millard's damping force.
        "passive_fiber_force" => o.passive_fiber_force + o.damping_fiber_force,
        "fiber_velocity" => o.fiber_velocity,
        "normalized_fiber_length" => o.normalized_fiber_length,
        "pennation_angle" => o.pennation_angle,
        _ => unreachable!(),
    }
}

fn compare(stem: &str, rel: &str) -> Option<Worst> {
    let path = common::shared_data()?.join(rel);
    let options = ReadOptions { round_like_opensim4_upgrade: true, wrap_algorithm: WrapAlgorithm::OpenSim, ..Default::default() };
    let osim: OsimModel = read_osim(&path, &options).unwrap_or_else(|e| panic!("{e}"));
    let model: Model = osim.to_model().unwrap_or_else(|e| panic!("{stem}: {e}"));
    let mb = &model.multibody;
    let names = &osim.coordinate_names;
    let samples = read_fixture(&common::fixtures().join(format!("{stem}_muscles.csv")));
    assert!(!samples.is_empty(), "{stem}: fixture has no samples");
    let mut worst = Worst::default();
    for (k, s) in samples.iter().enumerate() {
        let get = |q: &str, name: &str| -> f64 {
            *s.scalar.get(&(q.to_string(), name.to_string())).unwrap_or_else(|| panic!("{stem} sample {k}: no {q} for '{name}'"))
        };
        let n_fixture = s.scalar.keys().filter(|(q, _)| q == "q").count();
        assert_eq!(n_fixture, mb.nq(), "{stem}: OpenSim has {n_fixture} coordinates, we have {}", mb.nq());
        let n_muscles = s.scalar.keys().filter(|(q, _)| q == "tendon_force").count();
        assert_eq!(n_muscles, model.muscles.len(), "{stem}: OpenSim has {n_muscles} muscles, we have {}", model.muscles.len());
        let by_name = |q: &str| names.iter().map(|n| get(q, n)).collect::<Vec<f64>>();
        let (q, qd) = (by_name("q"), by_name("qd"));
        let t = get("time", "");
        let zero = vec![0.0; mb.nq()];
        let kin = mb.kinematics(&q, &qd, &zero);
        // Generalised forces of the muscles: through Cadence's paths (-F_t dL/dq), and through
        // OpenSim's own (F_t * computeMomentArm at OpenSim's muscle-tendon length and speed).
        let mut tau = vec![0.0; mb.nq()];
        let mut tau_opensim_path = vec![0.0; mb.nq()];
        for m in &model.muscles {
            let n = m.name.as_str();
            let at = || format!("sample {k} {n}");
            let (a, l_m) = (get("activation", n), get("fiber_length", n));
            let grad = m.path.length_gradient(mb, &kin, &q);
            let l_mt = m.path.length(mb, &kin, &q);
            let v_mt: f64 = grad.iter().zip(&qd).map(|(g, v)| g * v).sum();
            worst.add("path: mt_length", l_mt, get("mt_length", n), 1.0, at);
            worst.add("path: mt_speed", v_mt, get("mt_speed", n), 1.0, at);
            // The muscle model alone, at OpenSim's muscle-tendon length and speed.
            let iso = m.fiber_length_explicit(a, get("mt_length", n), get("mt_speed", n), l_m);
            // With Cadence's path, as forward dynamics uses it.
            let out = m.fiber_length_explicit(a, l_mt, v_mt, l_m);
            for (quantity, floor) in QUANTITIES {
                let r = get(quantity, n);
                worst.add(&format!("muscle: {quantity}"), ours(&iso, quantity), r, floor, at);
                worst.add(&format!("Cadence path: {quantity}"), ours(&out, quantity), r, floor, at);
            }
            for (c, g) in grad.iter().enumerate() {
                tau[c] -= out.tendon_force * g;
                let ma = s.indexed.get(&("ma".to_string(), m.name.clone(), names[c].clone())).copied().unwrap_or(0.0);
                tau_opensim_path[c] += iso.tendon_force * ma;
            }
        }
        for (c, n) in names.iter().enumerate() {
            let at = || format!("sample {k} {n}");
            worst.add("Cadence path: tau_muscles", tau[c], get("tau_muscles", n), 1.0, at);
            worst.add("OpenSim path: tau_muscles", tau_opensim_path[c], get("tau_muscles", n), 1.0, at);
        }
        // Every other force of the model (Park: springs and the crank torque at time t).
        let mut loads = vec![];
        for f in &model.forces {
            let applied = f.apply(mb, &kin, &q, &qd, t, 0.0);
            for (c, v) in &applied.generalized {
                tau[*c] += v;
                tau_opensim_path[*c] += v;
            }
            loads.extend(applied.loads);
        }
        for (label, tau) in [("Cadence path: fd_qdd", &tau), ("OpenSim path: fd_qdd", &tau_opensim_path)] {
            let qdd = mb.forward_dynamics(&q, &qd, tau, &loads);
            for (c, n) in names.iter().enumerate() {
                worst.add(label, qdd[c], get("fd_qdd", n), 1.0, || format!("sample {k} {n}"));
            }
        }
    }
    worst.print(stem);
    Some(worst)
}

/// The requirements: muscle quantities within 1e-5 and forward dynamics within 1e-6.
const MUSCLE_TOL: f64 = 1e-5;
const FD_TOL: f64 = 1e-6;

/// Models without wrapping: everything, Cadence's own paths included, within the requirements.
fn straight(stem: &str, rel: &str) {
    let Some(w) = compare(stem, rel) else { return };
    w.check(stem, &["muscle: ", "Cadence path: "], MUSCLE_TOL);
    w.check(stem, &["path: "], 1e-12);
    w.check(stem, &["Cadence path: fd_qdd", "OpenSim path: fd_qdd"], FD_TOL);
}

/// Models with wrapped paths. The muscle model (at OpenSim's muscle-tendon length and speed) is
/// within 1e-5, and forward dynamics with OpenSim's moment arms within 1e-6. With Cadence's
/// own paths (OpenSim wrap mode) forward dynamics is not, and cannot be: OpenSim 4.6 applies a
/// wrapped muscle's tension through `computeMomentArm` (the fixture script checks that
/// sum F_t * computeMomentArm reproduces its generalised forces to 5e-14), which for wrapped
/// paths is not -dL/dq of its own `getLength` (the tangent points are not length-stationary,
/// and with two or more wrap objects some are stale; see tests/osim_paths.rs). Cadence applies
/// -F_t dL/dq of the length that reproduces `getLength`. Measured on the fixtures: with
/// Cadence's paths the generalised muscle forces differ by up to 0.12 (Park, knee_angle_l:
/// -39.5 vs -44.9 N m) and 0.062 (arm26, r_shoulder_elev; TRIlong with three wraps), and the
/// accelerations by 1.0e-2 (Park) and 3.6e-2 (arm26) relative to max(1, |qdd|); tendon forces
/// by 1.7e-3 (Park, gasmed_l at 3.5 N; the two-wrap gasmed lengths are up to 1.7e-6 off) and
/// 2.2e-4 (arm26).
/// `bounds` holds those as regression bounds, so a change in the paths shows up here.
fn wrapped(stem: &str, rel: &str, bounds: &[(&str, f64)]) {
    let Some(w) = compare(stem, rel) else { return };
    w.check(stem, &["muscle: "], MUSCLE_TOL);
    w.check(stem, &["OpenSim path: tau_muscles", "OpenSim path: fd_qdd"], FD_TOL);
    for (key, bound) in bounds {
        w.check(stem, &[key], *bound);
    }
}

#[test]
fn pedaling_model_muscles_match_opensim() {
    wrapped(
        "Pedaling_Model",
        "park2020/Pedaling_Model.osim",
        &[("Cadence path: fd_qdd", 2e-2), ("Cadence path: tau_muscles", 0.2), ("Cadence path: tendon_force", 5e-3), ("path: mt_length", 1e-5)],
    );
}

#[test]
fn arm26_muscles_match_opensim() {
    wrapped(
        "arm26",
        "opensim-models/arm26.osim",
        &[("Cadence path: fd_qdd", 5e-2), ("Cadence path: tau_muscles", 0.1), ("Cadence path: tendon_force", 1e-3), ("path: mt_length", 1e-5)],
    );
}

#[test]
fn leg6dof9musc_muscles_match_opensim() {
    straight("leg6dof9musc", "opensim-models/leg6dof9musc.osim");
}

#[test]
fn gait10dof18musc_muscles_match_opensim() {
    straight("gait10dof18musc", "opensim-models/gait10dof18musc.osim");
}

#[test]
fn subject01_metabolics_muscles_match_opensim() {
    straight("subject01_metabolics", "opensim-models/subject01_metabolics.osim");
}
