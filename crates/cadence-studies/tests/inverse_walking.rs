//! Moco 4.6's exampleMocoInverse on the shared 3-D walking model (80 muscles, GRFs), read from
//! `examples/inverse3d/walking.toml`: the inverse task converges on the default build, the
//! residuals and reserves stay small, and the equilibrium holds at every mesh point.

use cadence_nlp::Status;
use cadence_studies::study::{self, run};
use std::path::PathBuf;

fn data() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/moco-examples/example3DWalking");
    if d.join("subject_walk_scaled.osim").is_file() {
        Some(d)
    } else {
        println!("skipped: {} is missing", d.display());
        None
    }
}

#[test]
fn moco_inverse_walking_converges() {
    let Some(d) = data() else { return };
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/inverse3d/walking.toml");
    let loaded = study::load(&file, Some(&d)).unwrap();
    let r = run::run_inverse(&loaded, &mut run::Quiet).unwrap();
    let sol = &r.solution;
    println!("{:?} {} it, objective {:.6}, {:.2} s, {:?}", sol.status, sol.iterations, sol.objective, sol.timing.total_s, sol.size);
    for a in &r.outputs.actuators {
        println!("{:32} peak {:9.4} rms {:9.4}", a.name, a.peak, a.rms);
    }
    assert!(matches!(sol.status, Status::Optimal), "{:?}", sol.status);
    // Moco's problem, variable for variable except its two coupler multipliers per point (the
    // couplers are projected out here): 115 points x (80 activations + 80 excitations + 29
    // actuator controls).
    assert_eq!(sol.size.variables, 115 * (80 + 80 + 29));
    // Equilibrium at every mesh point, to the solver's tolerance on the defects' scale.
    assert!(r.outputs.max_equilibrium_error < 1e-6, "{}", r.outputs.max_equilibrium_error);
    // The pelvis residuals stay inside their bounds (|u| <= 1 with 250 N m / 50 N) and the
    // reserves small: the muscles make the motion.
    for a in &r.outputs.actuators {
        if a.name.starts_with("reserve_") {
            assert!(a.peak < 1.0, "{} peaks at {}", a.name, a.peak);
        }
    }
    // At MocoInverse's tolerance 1e-3 the solvers stop at different distances from the optimum;
    // solved to 1e-6 the objective is within 1 % of Moco 4.6's 1.59918 on the same problem and
    // geometry paths (tools/bench; measured 1.60644, the rest OpenSim's knee velocity terms in the
    // pelvis residuals, docs/inverse.md).
    let mut tight = loaded.clone();
    tight.study.solver.tol = 1e-6;
    tight.study.solver.constr_viol_tol = 1e-6;
    let r = run::run_inverse(&tight, &mut run::Quiet).unwrap();
    assert!(matches!(r.solution.status, Status::Optimal), "{:?}", r.solution.status);
    assert!((r.solution.objective - 1.59918).abs() < 0.01 * 1.59918, "objective {}", r.solution.objective);
    assert!(r.solution.objective < sol.objective);
}

/// The joint-load goal on both knees (Clancy et al.'s tibiofemoral penalty) lowers the peak knee
/// force against the effort-only solution, at a higher effort, with the equilibrium kept; and
/// the reaction the goal sees (affine in the activations, computed once per point) is the
/// reaction computed from the solution's tensions (outputs.csv) at every mesh point.
#[test]
fn knee_load_goal_lowers_the_knee_force() {
    let Some(d) = data() else { return };
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/inverse3d/walking.toml");
    let base = study::load(&file, Some(&d)).unwrap();
    let mut penalised = base.clone();
    let study::Task::Inverse(task) = &mut penalised.study.task else { unreachable!("an inverse study") };
    for joint in ["walker_knee_r", "walker_knee_l"] {
        task.joint_load.push(cadence_studies::inverse::joint_load::JointLoadGoal { joint: joint.into(), weight: 1e-6 });
    }
    let j1 = run::run_inverse(&base, &mut run::Quiet).unwrap();
    let j2 = run::run_inverse(&penalised, &mut run::Quiet).unwrap();
    assert!(matches!(j2.solution.status, Status::Optimal), "{:?}", j2.solution.status);
    let peak = |r: &run::InverseRunResult, j: &str| r.outputs.reactions.iter().find(|x| x.joint == j).unwrap().peak_force_n;
    for j in ["walker_knee_r", "walker_knee_l"] {
        println!("{j}: peak knee force {:.0} N -> {:.0} N", peak(&j1, j), peak(&j2, j));
        assert!(peak(&j2, j) < 0.85 * peak(&j1, j), "{j}: {} -> {}", peak(&j1, j), peak(&j2, j));
    }
    let effort = |r: &run::InverseRunResult| r.solution.terms.iter().filter(|(n, _)| n.starts_with("effort")).map(|(_, v)| v).sum::<f64>();
    assert!(effort(&j2) > effort(&j1));
    assert!(j2.outputs.max_equilibrium_error < 1e-6);
    // The goal's reaction force against the outputs' (child frame; magnitudes compared).
    let p = &j2.problem;
    let traj = &j2.solution.trajectory;
    let col = |name: &str| j2.outputs.labels.iter().position(|l| l == name).unwrap();
    let mut row = 0;
    for (i, &t) in traj.time.iter().enumerate() {
        if !j2.outputs.rows.get(row).is_some_and(|r| (r[0] - p.initial_time - t).abs() < 1e-12) {
            continue;
        }
        let data = p.prescribed.at(t).unwrap();
        for (k, (_, muscles)) in p.prescribed.load_joints.iter().enumerate() {
            let r = &data.reactions[k];
            let mut f = r.c;
            for (g, &m) in r.g.iter().zip(muscles) {
                let a = traj.states[i][p.muscle_vars[m].1];
                (0..3).for_each(|c| f[c] += g[c] * a);
            }
            let name = &p.model.multibody.joints[p.prescribed.load_joints[k].0].name;
            let out: Vec<f64> = ["x", "y", "z"].iter().map(|a| j2.outputs.rows[row][col(&format!("{name}_reaction_force_{a}"))]).collect();
            let (m1, m2) = (f.iter().map(|v| v * v).sum::<f64>().sqrt(), out.iter().map(|v| v * v).sum::<f64>().sqrt());
            assert!((m1 - m2).abs() <= 1e-9 * (1.0 + m2), "{name} at {t}: goal {m1}, outputs {m2}");
        }
        row += 1;
    }
    assert_eq!(row, j2.outputs.rows.len(), "every mesh point compared");
}

/// Compliant tendons (`examples/inverse3d/walking-compliant.toml`): the 46 muscles whose tendon
/// slack length is at least their optimal fibre length get a normalised tendon force state and
/// its rate; the solve converges, the coordinate equilibrium and each compliant tendon's
/// fibre-tendon equilibrium hold at the mesh points, the tendon forces reported are `F_max f_t`,
/// and with the knee-load goal the reaction the goal sees (affine in the tendon forces) is the
/// one computed from the solution's tensions.
#[test]
fn compliant_tendons_in_the_inverse_task() {
    let Some(d) = data() else { return };
    // The rate weight is refused where every tendon is rigid.
    let rigid = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/inverse3d/walking.toml");
    let mut weighted = study::load(&rigid, Some(&d)).unwrap();
    let study::Task::Inverse(task) = &mut weighted.study.task else { unreachable!("an inverse study") };
    task.tendon_force_rate_weight = Some(1e-6);
    let e = run::run_inverse(&weighted, &mut run::Quiet).err().unwrap();
    assert!(e.contains("task.tendon_force_rate_weight") && e.contains("rigid"), "{e}");
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/inverse3d/walking-compliant.toml");
    let mut loaded = study::load(&file, Some(&d)).unwrap();
    let study::Task::Inverse(task) = &mut loaded.study.task else { unreachable!("an inverse study") };
    task.joint_load.push(cadence_studies::inverse::joint_load::JointLoadGoal { joint: "walker_knee_r".into(), weight: 1e-7 });
    let r = run::run_inverse(&loaded, &mut run::Quiet).unwrap();
    let sol = &r.solution;
    let p = &r.problem;
    println!("{:?} {} it, objective {:.6}, {:.2} s, {:?}", sol.status, sol.iterations, sol.objective, sol.timing.total_s, sol.size);
    assert!(matches!(sol.status, Status::Optimal), "{:?}", sol.status);
    let compliant: Vec<usize> = (0..p.model.muscles.len()).filter(|&m| p.tendon_vars[m].is_some()).collect();
    assert_eq!(compliant.len(), 46);
    for (k, m) in p.model.muscles.iter().enumerate() {
        assert_eq!(p.tendon_vars[k].is_some(), m.tendon_slack_length() >= m.optimal_fiber_length(), "{}", m.name);
        assert_eq!(m.compliant(), p.tendon_vars[k].is_some(), "{}", m.name);
    }
    // Per point: 80 activations and excitations, 29 actuator controls, 46 tendon forces and rates.
    assert_eq!(sol.size.variables, 115 * (80 + 80 + 29 + 46 + 46));
    assert!(r.outputs.max_equilibrium_error < 1e-6, "{}", r.outputs.max_equilibrium_error);
    let traj = &sol.trajectory;
    let col = |name: &str| r.outputs.labels.iter().position(|l| l == name).unwrap();
    let state = |v: cadence_ocp::VarRef, i: usize| match v {
        cadence_ocp::VarRef::State(k) => traj.states[i][k],
        other => unreachable!("{other:?}"),
    };
    let mut row = 0;
    let mut worst_residual: f64 = 0.0;
    for (i, &t) in traj.time.iter().enumerate() {
        if !r.outputs.rows.get(row).is_some_and(|x| (x[0] - p.initial_time - t).abs() < 1e-12) {
            continue;
        }
        let data = p.prescribed.at(t).unwrap();
        for &m in &compliant {
            let (f, df) = p.tendon_vars[m].unwrap();
            let (a, ft, rate) = (traj.states[i][p.muscle_vars[m].1], traj.states[i][f], traj.controls[i][df]);
            let mp = &data.muscles[m];
            let res = p.model.muscles[m].compliant_implicit(a, mp.length, mp.lengthening_speed, ft, rate).equilibrium_residual;
            worst_residual = worst_residual.max(res.abs());
            let name = &p.model.muscles[m].name;
            let reported = r.outputs.rows[row][col(&format!("{name}_tendon_force"))];
            assert!((reported - ft * p.model.muscles[m].max_isometric_force()).abs() < 1e-9 * (1.0 + reported), "{name}");
        }
        // The goal's knee reaction against the outputs'.
        let (j, muscles) = &p.prescribed.load_joints[0];
        let rc = &data.reactions[0];
        let mut f = rc.c;
        for (g, &m) in rc.g.iter().zip(muscles) {
            let x = state(p.tension_var(m), i);
            (0..3).for_each(|c| f[c] += g[c] * x);
        }
        let name = &p.model.multibody.joints[*j].name;
        let out: Vec<f64> = ["x", "y", "z"].iter().map(|a| r.outputs.rows[row][col(&format!("{name}_reaction_force_{a}"))]).collect();
        let (m1, m2) = (f.iter().map(|v| v * v).sum::<f64>().sqrt(), out.iter().map(|v| v * v).sum::<f64>().sqrt());
        assert!((m1 - m2).abs() <= 1e-9 * (1.0 + m2), "{name} at {t}: goal {m1}, outputs {m2}");
        row += 1;
    }
    assert_eq!(row, r.outputs.rows.len(), "every mesh point compared");
    // The fibre-tendon equilibrium at the solver's constraint tolerance (1e-3).
    println!("largest tendon equilibrium residual at the mesh points {worst_residual:.2e}");
    assert!(worst_residual < 1e-3, "{worst_residual}");
    let rate_terms = sol.terms.iter().filter(|(n, _)| n.starts_with("tendon_force_rate ")).count();
    assert_eq!(rate_terms, 46);
}

/// `task.kinematics_lowpass_hz` (Moco's `TabOpLowPassFilter` on the kinematics): the prescribed
/// coordinates pass through the filtered table's samples (the spline interpolates them), not the
/// raw ones, and a cutoff above the table's Nyquist frequency is refused with the file named.
#[test]
fn kinematics_lowpass_filter_reaches_the_prescribed_motion() {
    let Some(d) = data() else { return };
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/inverse3d/walking.toml");
    let base = study::load(&file, Some(&d)).unwrap();
    let study::Task::Inverse(task) = &base.study.task else { unreachable!("an inverse study") };
    let raw = cadence_osim::read_storage(&task.kinematics).unwrap();
    let mut filtered = raw.clone();
    cadence_osim::filter::lowpass_table(&mut filtered, 6.0, "coordinates.sto").unwrap();
    let build = |hz: Option<f64>| {
        let mut t = task.clone();
        t.kinematics_lowpass_hz = hz;
        cadence_studies::inverse::build(cadence_studies::source::load(&base.study.model).unwrap(), &t)
    };
    let p = build(Some(6.0)).unwrap();
    let model = &p.model;
    let knee = model.multibody.coordinates.iter().position(|c| c.name == "knee_angle_r").unwrap();
    let col = raw.column_index("/jointset/walker_knee_r/knee_angle_r/value").unwrap();
    assert!(!raw.in_degrees);
    let (mut off_raw, mut off_filtered): (f64, f64) = (0.0, 0.0);
    for (i, &t) in raw.time.iter().enumerate().filter(|(_, t)| **t >= 0.5 && **t <= 1.6) {
        let q = p.prescribed.motion.at(model, t).0[knee];
        off_filtered = off_filtered.max((q - filtered.columns[col][i]).abs());
        off_raw = off_raw.max((q - raw.columns[col][i]).abs());
    }
    println!("knee angle against the filtered samples {off_filtered:.2e}, against the raw ones {off_raw:.2e} rad");
    assert!(off_filtered < 1e-12, "{off_filtered}");
    assert!(off_raw > 1e-5, "{off_raw}");
    // Sampled at 1 kHz: 600 Hz is above its Nyquist frequency.
    let e = build(Some(600.0)).err().unwrap();
    assert!(e.contains("task.kinematics_lowpass_hz") && e.contains("coordinates.sto") && e.contains("half the sampling rate"), "{e}");
}

/// Moco's EMG-tracking variant (`examples/inverse3d/walking-emg.toml`): the tracked excitations
/// follow their scaled EMG more closely than without the goal, and the solve converges.
#[test]
fn emg_tracking_pulls_the_tracked_excitations_to_the_emg() {
    let Some(d) = data() else { return };
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/inverse3d");
    let plain = run::run_inverse(&study::load(&dir.join("walking.toml"), Some(&d)).unwrap(), &mut run::Quiet).unwrap();
    let emg = run::run_inverse(&study::load(&dir.join("walking-emg.toml"), Some(&d)).unwrap(), &mut run::Quiet).unwrap();
    assert!(matches!(emg.solution.status, Status::Optimal), "{:?}", emg.solution.status);
    let table = cadence_osim::read_storage(d.join("electromyography.sto")).unwrap();
    let rms = |r: &run::InverseRunResult, muscle: &str, column: &str, scale: f64| {
        let m = r.problem.model.muscle_index(muscle).unwrap();
        let e = r.problem.muscle_vars[m].0;
        let traj = &r.solution.trajectory;
        let col = table.column(column).unwrap();
        let sq: f64 = traj
            .time
            .iter()
            .zip(&traj.controls)
            .map(|(&t, u)| {
                let t = t + r.problem.initial_time;
                let i = table.time.partition_point(|&x| x <= t).clamp(1, table.time.len() - 1);
                let w = (t - table.time[i - 1]) / (table.time[i] - table.time[i - 1]);
                let reference = scale * (col[i - 1] * (1.0 - w) + col[i] * w);
                (u[e] - reference).powi(2)
            })
            .sum();
        (sq / traj.time.len() as f64).sqrt()
    };
    for (muscle, column, scale) in [("soleus_r", "soleus", 0.77), ("gasmed_r", "gastrocnemius", 0.87), ("gaslat_r", "gastrocnemius", 0.87), ("tibant_r", "tibialis_anterior", 0.37)] {
        let (a, b) = (rms(&plain, muscle, column, scale), rms(&emg, muscle, column, scale));
        println!("{muscle}: RMS from its EMG {a:.4} -> {b:.4}");
        assert!(b < a, "{muscle}: {a} -> {b}");
    }
}

/// Moco's example as published (`walking-function-paths.toml`: its polynomial path fits): the
/// objective within 2 % of Moco 4.6's 1.66585 on the same problem (tools/bench, docs/inverse.md);
/// and joint reactions are refused with such paths.
#[test]
fn function_based_paths_bring_the_objective_to_mocos() {
    let Some(d) = data() else { return };
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/inverse3d/walking-function-paths.toml");
    let loaded = study::load(&file, Some(&d)).unwrap();
    let r = run::run_inverse(&loaded, &mut run::Quiet).unwrap();
    assert!(matches!(r.solution.status, Status::Optimal), "{:?}", r.solution.status);
    println!("objective {:.6} ({} iterations)", r.solution.objective, r.solution.iterations);
    assert!((r.solution.objective - 1.66585).abs() < 0.02 * 1.66585, "{}", r.solution.objective);
    let mut with_reactions = loaded.clone();
    let study::Task::Inverse(t) = &mut with_reactions.study.task else { unreachable!("an inverse study") };
    t.joint_reactions = vec!["walker_knee_r".into()];
    let e = run::run_inverse(&with_reactions, &mut run::Quiet).err().unwrap();
    assert!(e.contains("function-based path"), "{e}");
}

/// The inverse problems' blocks (the balance with its 80 muscles' tensions, function-based
/// paths, the compliant tendons' equilibrium, the knee-load goal) differentiated on the tape equal their dual-number derivatives,
/// at the static-optimisation guess moved off itself.
#[test]
fn inverse_blocks_tape_matches_dual_numbers() {
    let Some(d) = data() else { return };
    for name in ["walking.toml", "walking-function-paths.toml", "walking-compliant.toml"] {
        let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/inverse3d").join(name);
        let loaded = study::load(&file, Some(&d)).unwrap();
        let study::Task::Inverse(task) = &loaded.study.task else { unreachable!("an inverse study") };
        let model = cadence_studies::source::load(&loaded.study.model).unwrap();
        let p = cadence_studies::inverse::build(model, task).unwrap();
        let tr = cadence_ocp::transcribe(&p.problem, loaded.study.mesh.scheme, 5, &p.guess).unwrap();
        let x: Vec<f64> = tr.nlp.x0.iter().enumerate().map(|(i, v)| v + 0.01 * (((i * 37) % 13) as f64 - 6.5) / 6.5).collect();
        let (tj, th) = cadence_ocp::assembly::tape_vs_dual_errors(&tr.nlp, &x);
        println!("{name}: tape against dual numbers: Jacobian {tj:.2e}, Hessian {th:.2e}");
        assert!(tj < 1e-12 && th < 1e-10, "{name}: Jacobian {tj:e}, Hessian {th:e}");
    }
}
