//! The multibody built from each .osim file reproduces OpenSim 4.6: body poses, mass matrix,
//! inverse and forward dynamics (gravity only). Reference values come from
//! tools/reference/osim_reference.py, keyed by coordinate and body names.

mod common;

use cadence_osim::{read_osim, OsimModel, ReadOptions};
use std::collections::HashMap;
use std::path::PathBuf;

use common::read_fixture;

/// Largest error relative to (1 + |reference|), tracked per quantity.
#[derive(Default)]
struct MaxErr(HashMap<&'static str, f64>);

impl MaxErr {
    fn add(&mut self, what: &'static str, ours: f64, theirs: f64) {
        let e = (ours - theirs).abs() / (1.0 + theirs.abs());
        let m = self.0.entry(what).or_insert(0.0);
        *m = m.max(e);
    }
    fn check(&self, model: &str, tol: &[(&str, f64)]) {
        let mut keys: Vec<_> = self.0.keys().collect();
        keys.sort();
        let line: Vec<String> = keys.iter().map(|k| format!("{k} {:.1e}", self.0[*k])).collect();
        println!("{model}: max error {}", line.join(", "));
        for (k, t) in tol {
            let e = self.0.get(k).copied().unwrap_or(f64::NAN);
            assert!(e <= *t, "{model}: {k} error {e:e} exceeds {t:e}");
        }
    }
}

/// OpenSim 4 rounds the joint placements of 3.x files when it upgrades them; the reference came
/// from OpenSim 4.6, so the comparison asks the reader to do the same.
fn compare(stem: &str, model_path: PathBuf) {
    compare_with(stem, model_path, true, &[("pos", 1e-9), ("rot", 1e-9), ("M", 1e-8), ("tau", 1e-8), ("fd_qdd", 1e-8)]);
}

fn compare_with(stem: &str, model_path: PathBuf, round: bool, tol: &[(&str, f64)]) {
    let options = ReadOptions { round_like_opensim4_upgrade: round, ..Default::default() };
    let model: OsimModel = read_osim(&model_path, &options).unwrap_or_else(|e| panic!("{e}"));
    let mb = &model.multibody;
    let samples = read_fixture(&common::fixtures().join(format!("{stem}_reference.csv")));
    assert!(samples.len() >= 2, "{stem}: fixture has no samples");
    let mut err = MaxErr::default();
    for (k, s) in samples.iter().enumerate() {
        let get = |q: &str, name: &str| {
            *s.scalar.get(&(q.to_string(), name.to_string())).unwrap_or_else(|| panic!("{stem} sample {k}: no {q} for '{name}'"))
        };
        let by_name = |q: &str| model.coordinate_names.iter().map(|n| get(q, n)).collect::<Vec<f64>>();
        let (q, qd, qdd) = (by_name("q"), by_name("qd"), by_name("qdd"));
        let n_fixture = s.scalar.keys().filter(|(q, _)| q == "q").count();
        assert_eq!(n_fixture, mb.nq(), "{stem}: OpenSim has {n_fixture} coordinates, we have {}", mb.nq());

        let kin = mb.kinematics(&q, &qd, &qdd);
        for (b, body) in mb.bodies.iter().enumerate() {
            let pose = &kin.pose[b];
            for i in 0..3 {
                let r = s.indexed[&("pos".into(), body.name.clone(), i.to_string())];
                err.add("pos", pose.pos.0[i], r);
                for j in 0..3 {
                    let r = s.indexed[&("rot".into(), body.name.clone(), format!("{i}{j}"))];
                    err.add("rot", pose.rot.0[i][j], r);
                }
            }
        }
        let m = mb.mass_matrix(&q);
        for (i, a) in model.coordinate_names.iter().enumerate() {
            for (j, b) in model.coordinate_names.iter().enumerate() {
                err.add("M", m[i][j], s.indexed[&("M".into(), a.clone(), b.clone())]);
            }
        }
        let tau = mb.inverse_dynamics(&q, &qd, &qdd, &[]);
        let fd = mb.forward_dynamics(&q, &qd, &vec![0.0; mb.nq()], &[]);
        for (i, n) in model.coordinate_names.iter().enumerate() {
            err.add("tau", tau[i], get("tau", n));
            err.add("fd_qdd", fd[i], get("fd_qdd", n));
        }
    }
    err.check(stem, tol);
}

#[test]
fn pedaling_model_matches_opensim() {
    let Some(d) = common::shared_data() else { return };
    compare("Pedaling_Model", d.join("park2020/Pedaling_Model.osim"));
}

/// Without the upgrade's rounding (the default), the 3.x model keeps its file values and differs
/// from OpenSim 4.6 only by that rounding: below a micrometre and a microradian.
#[test]
fn pedaling_model_at_file_precision_is_close_to_opensim() {
    let Some(d) = common::shared_data() else { return };
    compare_with(
        "Pedaling_Model",
        d.join("park2020/Pedaling_Model.osim"),
        false,
        &[("pos", 1e-6), ("rot", 1e-6), ("M", 1e-6), ("tau", 1e-5), ("fd_qdd", 1e-4)],
    );
}

#[test]
fn arm26_matches_opensim() {
    let Some(d) = common::shared_data() else { return };
    compare("arm26", d.join("opensim-models/arm26.osim"));
}

#[test]
fn leg6dof9musc_matches_opensim() {
    let Some(d) = common::shared_data() else { return };
    compare("leg6dof9musc", d.join("opensim-models/leg6dof9musc.osim"));
}

#[test]
fn gait10dof18musc_matches_opensim() {
    let Some(d) = common::shared_data() else { return };
    compare("gait10dof18musc", d.join("opensim-models/gait10dof18musc.osim"));
}

#[test]
fn subject01_metabolics_matches_opensim() {
    let Some(d) = common::shared_data() else { return };
    compare("subject01_metabolics", d.join("opensim-models/subject01_metabolics.osim"));
}

#[test]
fn every_joint_type_matches_opensim_4x() {
    compare("joints4", common::fixtures().join("joints4.osim"));
}

#[test]
fn opensim_3x_joints_match_opensim() {
    compare("joints3", common::fixtures().join("joints3.osim"));
}

/// An OpenSim 2.x file (Version 20301), with coordinates driving rotations through
/// LinearFunctions of slope -1, as OpenSim 4.6 upgrades and reads it.
#[test]
fn opensim_2x_upgrade_matches_opensim() {
    compare("upgrade2x", common::fixtures().join("upgrade2x.osim"));
}
