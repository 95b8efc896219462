//! Park, Caldwell & Umberger 2022 on their own files (../shared/data/park2020): their published
//! N31 optimum against their objective and against our dynamics, and a solve from it. The task
//! here is the one examples/park2022/tracking.toml states (the CLI tests run that file).

use cadence_nlp::SolverOptions;
use cadence_ocp::{transcribe, Scheme};
use cadence_studies::cycling::EffortOf;
use cadence_studies::osim_pedaling::*;
use cadence_studies::tracking::{Abscissa, TrackingAverage, TrackingGoal};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

fn park_data() -> Option<PathBuf> {
    let mut dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    loop {
        let d = dir.join("../shared/data/park2020");
        if d.join("Pedaling_Model.osim").is_file() {
            return Some(d);
        }
        if !dir.pop() {
            eprintln!("../shared/data/park2020 not found: skipping this test");
            return None;
        }
    }
}

/// Park's task: his bounds, defect scales, objective (W1 = W2 = 1) and guess files.
fn park_task(d: &Path, guess_states: &str, guess_controls: &str) -> OsimPedalingTask {
    let b = |v: &str, lower: f64, upper: f64| BoundSpec { variables: v.into(), lower, upper };
    let goal = |output: String, mean: &str, sd: &str, scale: f64, offset: f64, shift: f64| TrackingGoal {
        output,
        reference: d.join("tracking_data.csv"),
        x_column: "crank_angle_deg".into(),
        mean_column: mean.into(),
        sd_column: Some(sd.into()),
        sd: None,
        x: Abscissa::CrankAngleDeg,
        scale,
        offset,
        shift,
        weight: 1.0 / 6.0,
        average: TrackingAverage::MeshPoints,
    };
    let mut tracking = vec![];
    for (side, shift) in [("l", 0.0), ("r", 180.0)] {
        tracking.push(goal(format!("spring_force_x:Spring_{side}"), "AP_force_mean_N", "AP_force_sd_N", 1.0, 0.0, shift));
        tracking.push(goal(format!("spring_force_y:Spring_{side}"), "vertical_force_mean_N", "vertical_force_sd_N", 1.0, 0.0, shift));
        tracking.push(goal(format!("segment_angle_deg:calcn_{side}:toes_{side}"), "pedal_angle_mean_deg", "pedal_angle_sd_deg", -1.0, -13.0, shift));
    }
    OsimPedalingTask {
        formulation: FormulationChoice::Explicit,
        accelerations: Accelerations::Solved,
        activation_switch_smoothing: Some(100.0),
        duration_s: 1.914,
        crank_coordinate: "crank_angle".into(),
        revolutions: 1.0,
        crank_start_rad: 0.0,
        periodic: true,
        periodic_controls: true,
        bounds: vec![
            b("hip_flexion_?", -2.0944, 2.0944),
            b("knee_angle_?", 0.0, 2.0944),
            b("ankle_angle_?", -PI / 2.0, PI / 2.0),
            b("crank_angle", 0.0, 6.0 * PI),
            b("*_speed", -10.0 * PI, 10.0 * PI),
            b("crank_angle_speed", 0.0, 10.0 * PI),
            b("*_activation", 0.011, 0.99),
            b("*_excitation", 0.011, 0.99),
            b("*_fiber_length", 0.011, 0.99),
        ],
        defect_scale: DefectScale { coordinates: 1.0, speeds: 0.01, activations: 0.1, fiber_lengths: 0.1, tendon_forces: 1.0, equations_of_motion: 0.01 },
        effort: OsimEffort { of: EffortOf::Activation, exponent: 3.0, weight: 1.0, integral: EffortIntegral::MeshTrapezoid },
        tracking,
        guess: GuessSpec { kind: GuessKind::File, states: d.join(guess_states), controls: d.join(guess_controls) },
    }
}

fn park_problem(d: &Path, wrap: WrapChoice, exact_activation: bool, accelerations: Accelerations) -> OsimPedalingProblem {
    let spec = OsimModelSpec { file: d.join("Pedaling_Model.osim"), wrap, muscles: MuscleChoice::AsFile, springs_to_constraints: vec![], rigid_tendons: false };
    let (osim, model) = load_model(&spec).unwrap();
    let mut task = park_task(d, "N31_Equal_Optimal_States.sto", "N31_Equal_Optimal_Controls.sto");
    if exact_activation {
        task.activation_switch_smoothing = None;
    }
    task.accelerations = accelerations;
    build(osim, model, &task).unwrap()
}

/// Park's optimum, evaluated with his objective: his log says 0.177931.
#[test]
fn park_optimum_gives_his_objective() {
    let Some(d) = park_data() else { return };
    let p = park_problem(&d, WrapChoice::Geodesic, true, Accelerations::Solved);
    let tr = transcribe(&p.problem, Scheme::BackwardEuler, 31, &p.guess).unwrap();
    let terms: Vec<(String, f64)> = tr.nlp.term_names.iter().cloned().zip(tr.nlp.objective_terms(&tr.nlp.x0)).collect();
    let f = p.objective_forms(&terms, 31);
    println!("Park's N31 optimum: code form {:.7} (activation {:.7}, tracking {:.7}); paper activation {:.6}", f.code_form, f.effort, f.tracking, f.paper_activation);
    assert!((f.code_form - 0.177931).abs() < 2e-6, "{f:?}");
    // The paper: tracking 0.0156, activation term 0.0003 after dividing by muscles x nodes.
    assert!((f.tracking - 0.0156).abs() < 5e-5, "{f:?}");
    assert!((f.paper_activation - 0.0003).abs() < 1e-5, "{f:?}");
    let outs = p.outputs(&tr.trajectory(&tr.nlp.x0), |_| true);
    for f in &outs.fits {
        println!("  {}: sum of squares {:.4}, {} nodes outside 1 SD", f.output, f.sum_of_squares, f.points_outside_one_sd);
        assert_eq!(f.points_outside_one_sd, 0, "{}", f.output);
    }
}

/// How well Park's optimum satisfies our explicit backward-Euler dynamics, with exact wrapping
/// and with OpenSim 4.6's wrap algorithms: the rate residual |(x[i+1] - x[i]) / h - f(x[i+1])|
/// of each state kind. (OpenSim 4.6 itself finds gasmed's fibre-length residual large while the
/// other muscles are near zero.)
#[test]
fn park_optimum_satisfies_our_dynamics() {
    let Some(d) = park_data() else { return };
    let mut worst = vec![];
    for wrap in [WrapChoice::Geodesic, WrapChoice::Opensim] {
        let p = park_problem(&d, wrap, true, Accelerations::Solved);
        let tr = transcribe(&p.problem, Scheme::BackwardEuler, 31, &p.guess).unwrap();
        let g = tr.nlp.constraint_values(&tr.nlp.x0);
        let h = 1.914 / 30.0;
        let (mut fiber, mut gasmed, mut speed) = (0.0f64, 0.0f64, 0.0f64);
        for (i, name) in tr.nlp.row_names.iter().enumerate() {
            let Some(rest) = name.strip_prefix("defect ") else { continue };
            let state = rest.split(" interval").next().unwrap();
            let k = p.problem.state_index(state).unwrap();
            let rate = (g[i] / (p.problem.defect_scale[k] * h)).abs();
            if state.ends_with("_fiber_length") {
                if state.starts_with("gasmed") {
                    gasmed = gasmed.max(rate);
                } else {
                    fiber = fiber.max(rate);
                }
            } else if state.ends_with("_speed") {
                speed = speed.max(rate);
            }
        }
        println!("{wrap:?} wrapping: fibre-length rate residual gasmed {gasmed:.4} m/s, other muscles {fiber:.4} m/s; speed rate residual {speed:.3} rad/s^2");
        worst.push((gasmed, fiber));
    }
    // Exact wrapping: Park's optimum satisfies our dynamics closely, gasmed included.
    assert!(worst[0].0 < 0.02 && worst[0].1 < 0.02, "{worst:?}");
    // OpenSim 4.6's wrap algorithms change gasmed's path on this model: its residual grows.
    assert!(worst[1].0 > 2.0 * worst[0].0, "{worst:?}");
}

/// Solving Park's formulation from his optimum with the default solver (ripopt, exact Hessian;
/// literal forward-dynamics form, with which ripopt converges from here; with the `solved`
/// accelerations it needs IPOPT, see examples/park2022/tracking.toml): an objective at least as
/// low as his, every tracked output within 1 SD at every node.
#[test]
fn solve_from_park_optimum_reaches_his_objective() {
    let Some(d) = park_data() else { return };
    let p = park_problem(&d, WrapChoice::Geodesic, false, Accelerations::ForwardDynamics);
    let tr = transcribe(&p.problem, Scheme::BackwardEuler, 31, &p.guess).unwrap();
    let opts = SolverOptions { mu_init: Some(1e-4), bound_push: 1e-3, bound_frac: 1e-3, tol: 1e-6, max_iter: 300, print_level: 0, ..Default::default() };
    let sol = tr.solve(&opts, &mut |_| true);
    let f = p.objective_forms(&sol.terms, 31);
    println!("{:?} after {} iterations, {:.1} s: {f:?}, max violation {:.1e}", sol.status, sol.iterations, sol.timing.total_s, sol.max_violation);
    assert!(sol.status.is_success(), "{:?}", sol.status);
    assert!(f.code_form <= 0.1779, "{f:?}");
    let outs = p.outputs(&sol.trajectory, |_| true);
    for f in &outs.fits {
        assert_eq!(f.points_outside_one_sd, 0, "{}", f.output);
    }
}
