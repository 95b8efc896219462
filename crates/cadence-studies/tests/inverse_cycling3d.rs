//! 3-D cycling on Moco's 80-muscle walking model (issue 14, deliverable 4), with synthetic
//! kinematics (`inverse::cycling3d`: pelvis on a saddle, feet on the pedals at 90 rpm, the
//! built-in rider's foot-angle law) and Park 2022's measured mean pedal forces: Clancy et al.'s
//! J1 (effort, weight 2, and 1e-6 on the compliant tendons' force rates, with their tendons:
//! rigid where the slack length is below the optimal fibre length, and the tensor fasciae
//! latae) against J2 (J1 plus 1e-3 x integral of the squared knee reaction force, both knees). The kinematics and pedal loads are the same data in both, so power and motion
//! are equal by construction; J2 must lower the peak tibiofemoral force.

use cadence_nlp::Status;
use cadence_studies::inverse::cycling3d::{self, CyclingSpec};
use cadence_studies::inverse::joint_load::JointLoadGoal;
use cadence_studies::inverse::{InverseTask, Residuals};
use cadence_studies::source::RigidTendons;
use cadence_studies::study::{self, run, Task};
use std::path::PathBuf;

fn shared() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/moco-examples/example3DWalking");
    if d.join("subject_walk_scaled.osim").is_file() {
        Some(d)
    } else {
        println!("skipped: {} is missing", d.display());
        None
    }
}

#[test]
fn knee_penalty_lowers_the_tibiofemoral_force_in_3d_cycling() {
    let Some(d) = shared() else { return };
    let examples = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let park = d.join("../../park2020/tracking_data.csv");
    if !park.is_file() {
        println!("skipped: {} is missing", park.display());
        return;
    }
    // The walking example's model, as its study file edits it.
    let walking = study::load(&examples.join("inverse3d/walking.toml"), Some(&d)).unwrap();
    let loaded = cadence_studies::source::load(&walking.study.model).unwrap();
    let spec = CyclingSpec::default();
    let dir = std::env::var("CYC3D_DIR").map(PathBuf::from).unwrap_or_else(|_| std::env::temp_dir().join(format!("cadence-cycling3d-{}", std::process::id())));
    cycling3d::write_park_cycling(&loaded.model, &spec, &park, &dir).unwrap();
    if std::env::var("GEN_ONLY").is_ok() {
        return;
    }
    let period = 60.0 / spec.cadence_rpm;
    let j1 = InverseTask {
        kinematics: dir.join("coordinates.sto"),
        external_loads: Some(dir.join("pedal_loads.xml")),
        initial_time: Some(0.0),
        final_time: Some(period),
        // The saddle holds the pelvis: residuals up to about one body weight.
        residuals: Some(Residuals { rotational_optimal_force: 250.0, translational_optimal_force: 850.0, max_control: 1.0 }),
        reserves_optimal_force: Some(1.0),
        control_effort_weight: 2.0,
        tendon_force_rate_weight: Some(1e-6),
        joint_reactions: vec!["walker_knee_r".into(), "walker_knee_l".into()],
        ..Default::default()
    };
    // J2 with the seed's weight (1e-3 on N^2), and with 1e-5, where the muscles rather than the
    // knees' reserves take the change.
    let penalised = |w: f64| {
        let mut t = j1.clone();
        for joint in ["walker_knee_r", "walker_knee_l"] {
            t.joint_load.push(JointLoadGoal { joint: joint.into(), weight: w });
        }
        t
    };
    let mut results = vec![];
    for task in [j1.clone(), penalised(1e-3), penalised(1e-5)] {
        let mut s = walking.clone();
        s.study.task = Task::Inverse(task);
        s.study.model.edits.rigid_tendons = RigidTendons::Chosen { slack_below_optimal_fiber_length: true, muscles: vec!["tfl_r".into(), "tfl_l".into()] };
        s.study.mesh.nodes = 31;
        let r = run::run_inverse(&s, &mut run::Quiet).unwrap();
        assert!(matches!(r.solution.status, Status::Optimal), "{:?}", r.solution.status);
        assert_eq!(r.problem.tendon_vars.iter().flatten().count(), 44, "46 long tendons less the two tensor fasciae latae");
        assert!(r.outputs.max_equilibrium_error < 1e-6);
        results.push(r);
    }
    let peak = |r: &run::InverseRunResult, j: &str| r.outputs.reactions.iter().find(|x| x.joint == j).unwrap().peak_force_n;
    let reserve = |r: &run::InverseRunResult| r.outputs.actuators.iter().filter(|a| a.name.starts_with("reserve_")).map(|a| a.peak).fold(0.0, f64::max);
    for j in ["walker_knee_r", "walker_knee_l"] {
        println!("{j}: peak tibiofemoral force J1 {:.0} N, J2 (1e-3) {:.0} N, J2 (1e-5) {:.0} N", peak(&results[0], j), peak(&results[1], j), peak(&results[2], j));
        assert!(peak(&results[1], j) < peak(&results[0], j));
        assert!(peak(&results[2], j) < 0.8 * peak(&results[0], j));
    }
    for r in &results {
        println!("objective {:.4}, {} iterations, {:.2} s, largest reserve {:.2} N m", r.solution.objective, r.solution.iterations, r.solution.timing.total_s, reserve(r));
    }
    // J1 and the 1e-5 J2 leave the knees to the muscles (reserves of a few N m at most).
    assert!(reserve(&results[0]) < 1.0 && reserve(&results[2]) < 5.0);
    // The muscles that change most (mean tendon force over the mesh points), J1 -> J2 (1e-5).
    let mean_force = |r: &run::InverseRunResult, m: usize| r.outputs.rows.iter().map(|row| row[1 + m]).sum::<f64>() / r.outputs.rows.len() as f64;
    let model = &results[0].problem.model;
    let mut change: Vec<(f64, &str, f64, f64)> = (0..model.muscles.len()).map(|m| (mean_force(&results[2], m) - mean_force(&results[0], m), model.muscles[m].name.as_str(), mean_force(&results[0], m), mean_force(&results[2], m))).collect();
    change.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (d, name, a, b) in change.iter().take(5).chain(change.iter().rev().take(5)) {
        println!("{name:12} mean force {a:7.1} -> {b:7.1} N ({d:+.1})");
    }
    std::fs::remove_dir_all(&dir).ok();
}
