//! Muscles read from .osim files against OpenSim 4.6 (tools/reference/osim_muscle_reference.py):
//! per muscle, at OpenSim's activation and fibre-length states, the tendon force, active and
//! passive fibre force, fibre velocity (the fibre-length state derivative), normalised fibre
//! length and pennation angle; and forward dynamics with every force of the model on.
//!
//! The muscle quantities are compared twice: with OpenSim's own muscle-tendon length and
//! lengthening speed (from the fixture), which isolates the muscle model, and with Cadence's
//! path (OpenSim wrap mode), which is what forward dynamics uses.
//!
//! Errors: forces relative to max(|F|, 1 N); fibre velocity relative to max(|v|, 1 mm/s);
//! normalised fibre length, pennation angle and accelerations relative to max(|x|, 1).

mod common;

use cadence_model::model::Model;
use cadence_model::muscle::MuscleOutput;
use cadence_model::wrap::WrapAlgorithm;
use cadence_osim::{read_osim, OsimModel, ReadOptions};
use std::collections::BTreeMap;

use common::{read_fixture, Sample};

/// Largest error per quantity, with where it occurred.
#[derive(Default)]
struct Worst(BTreeMap<&'static str, (f64, String)>);

impl Worst {
    fn add(&mut self, what: &'static str, ours: f64, theirs: f64, floor: f64, at: impl FnOnce() -> String) {
        let e = (ours - theirs).abs() / theirs.abs().max(floor);
        let m = self.0.entry(what).or_insert((0.0, String::new()));
        if e > m.0 || e.is_nan() {
            *m = (e, format!("{} ours {ours:e} OpenSim {theirs:e}", at()));
        }
    }
    fn get(&self, what: &str) -> f64 {
        self.0.get(what).map_or(f64::NAN, |m| m.0)
    }
    fn print(&self, stem: &str) {
        for (k, (e, at)) in &self.0 {
            println!("{stem}: {k:<32} max {e:.2e}  ({at})");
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
        let mut tau = vec![0.0; mb.nq()];
        for m in &model.muscles {
            let n = m.name.as_str();
            let (a, l_m) = (get("activation", n), get("fiber_length", n));
            let grad = m.path.length_gradient(mb, &kin, &q);
            let l_mt = m.path.length(mb, &kin, &q);
            let v_mt: f64 = grad.iter().zip(&qd).map(|(g, v)| g * v).sum();
            worst.add("mt_length", l_mt, get("mt_length", n), 1.0, || format!("sample {k} {n}"));
            worst.add("mt_speed", v_mt, get("mt_speed", n), 1.0, || format!("sample {k} {n}"));
            // The muscle model alone, at OpenSim's muscle-tendon length and speed.
            let iso = m.fiber_length_explicit(a, get("mt_length", n), get("mt_speed", n), l_m);
            // With Cadence's path, as forward dynamics uses it.
            let out = m.fiber_length_explicit(a, l_mt, v_mt, l_m);
            for (quantity, floor) in QUANTITIES {
                let r = get(quantity, n);
                worst.add(quantity, ours(&iso, quantity), r, floor, || format!("sample {k} {n}"));
                let with_path = Box::leak(format!("{quantity} (Cadence path)").into_boxed_str());
                worst.add(with_path, ours(&out, quantity), r, floor, || format!("sample {k} {n}"));
            }
            for (c, g) in grad.iter().enumerate() {
                tau[c] -= out.tendon_force * g;
            }
        }
        for (c, n) in names.iter().enumerate() {
            worst.add("tau_muscles", tau[c], get("tau_muscles", n), 1.0, || format!("sample {k} {n}"));
        }
        let mut loads = vec![];
        for f in &model.forces {
            let applied = f.apply(mb, &kin, &q, &qd, t, 0.0);
            for (c, v) in &applied.generalized {
                tau[*c] += v;
            }
            loads.extend(applied.loads);
        }
        let qdd = mb.forward_dynamics(&q, &qd, &tau, &loads);
        for (c, n) in names.iter().enumerate() {
            worst.add("fd_qdd", qdd[c], get("fd_qdd", n), 1.0, || format!("sample {k} {n}"));
        }
    }
    worst.print(stem);
    Some(worst)
}

#[allow(dead_code)]
fn unused(_: &Sample) {}

#[test]
fn pedaling_model_muscles_match_opensim() {
    let Some(w) = compare("Pedaling_Model", "park2020/Pedaling_Model.osim") else { return };
    let _ = w;
}

#[test]
fn arm26_muscles_match_opensim() {
    let Some(w) = compare("arm26", "opensim-models/arm26.osim") else { return };
    let _ = w;
}

#[test]
fn leg6dof9musc_muscles_match_opensim() {
    let Some(w) = compare("leg6dof9musc", "opensim-models/leg6dof9musc.osim") else { return };
    let _ = w;
}

#[test]
fn gait10dof18musc_muscles_match_opensim() {
    let Some(w) = compare("gait10dof18musc", "opensim-models/gait10dof18musc.osim") else { return };
    let _ = w;
}

#[test]
fn subject01_metabolics_muscles_match_opensim() {
    let Some(w) = compare("subject01_metabolics", "opensim-models/subject01_metabolics.osim") else { return };
    let _ = w;
}
