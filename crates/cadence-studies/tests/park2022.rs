//! Park, Caldwell & Umberger 2022 on their own files (../shared/data/park2020): their published
//! N31 optimum against their objective and against our dynamics, and a solve from it. The task
//! here is the one examples/park2022/tracking.toml states (the CLI tests run that file).

use cadence_nlp::SolverOptions;
use cadence_ocp::{transcribe, Scheme};
use cadence_studies::cycling::{self, Accelerations, CyclingProblem, GuessKind};
use cadence_studies::source::{self, ModelSource, WrapChoice};
use cadence_studies::study::summary::group_terms;
use cadence_studies::study::Task;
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

/// Park's study as examples/park2022/tracking.toml states it (his bounds, defect scales,
/// objective with W1 = W2 = 1), started from his published N31 optimum.
fn park_problem(d: &Path, wrap: WrapChoice, exact_activation: bool, accelerations: Accelerations) -> CyclingProblem {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/park2022/tracking.toml");
    // The study's IPOPT stages are not used here (and need a build with IPOPT).
    let text = std::fs::read_to_string(&file).unwrap().replace("backend = \"ipopt\"", "backend = \"ripopt\"");
    let mut study = cadence_studies::study::parse(&text, &file, Some(d)).unwrap().study;
    let ModelSource::Osim(f) = &mut study.model.source else { panic!("tracking.toml is an OpenSim study") };
    f.wrap = wrap;
    let Task::Cycling(task) = &mut study.task else { unreachable!("a cycling study") };
    task.guess.kind = GuessKind::File;
    task.guess.states = Some(d.join("N31_Equal_Optimal_States.sto"));
    task.guess.controls = Some(d.join("N31_Equal_Optimal_Controls.sto"));
    if exact_activation {
        task.activation_switch_smoothing = None;
    }
    task.accelerations = Some(accelerations);
    cycling::build(source::load(&study.model).unwrap(), task).unwrap()
}

/// Park's code form of the objective (activation + tracking terms), its two terms, and the
/// paper's activation term (further divided by muscles x nodes).
fn park_forms(p: &CyclingProblem, terms: &[(String, f64)], nodes: usize) -> (f64, f64, f64, f64) {
    let g = group_terms(terms);
    let term = |n: &str| g.iter().find(|t| t.0 == n).map_or(0.0, |t| t.1);
    let (effort, tracking) = (term("effort"), term("tracking"));
    (effort + tracking, effort, tracking, effort / (p.model.muscles.len() * nodes) as f64)
}

/// Park's optimum, evaluated with his objective: his log says 0.177931.
#[test]
fn park_optimum_gives_his_objective() {
    let Some(d) = park_data() else { return };
    let p = park_problem(&d, WrapChoice::Geodesic, true, Accelerations::Solved);
    let tr = transcribe(&p.problem, Scheme::BackwardEuler, 31, &p.guess).unwrap();
    let terms: Vec<(String, f64)> = tr.nlp.term_names.iter().cloned().zip(tr.nlp.objective_terms(&tr.nlp.x0)).collect();
    let (code_form, effort, tracking, paper_activation) = park_forms(&p, &terms, 31);
    println!("Park's N31 optimum: code form {code_form:.7} (activation {effort:.7}, tracking {tracking:.7}); paper activation {paper_activation:.6}");
    assert!((code_form - 0.177931).abs() < 2e-6, "{code_form}");
    // The paper: tracking 0.0156, activation term 0.0003 after dividing by muscles x nodes.
    assert!((tracking - 0.0156).abs() < 5e-5, "{tracking}");
    assert!((paper_activation - 0.0003).abs() < 1e-5, "{paper_activation}");
    let outs = p.outputs(&tr.trajectory(&tr.nlp.x0), Scheme::BackwardEuler, |_| true);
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
    let f = park_forms(&p, &sol.terms, 31);
    println!("{:?} after {} iterations, {:.1} s: {f:?}, max violation {:.1e}", sol.status, sol.iterations, sol.timing.total_s, sol.max_violation);
    assert!(sol.status.is_success(), "{:?}", sol.status);
    assert!(f.0 <= 0.1779, "{f:?}");
    let outs = p.outputs(&sol.trajectory, Scheme::BackwardEuler, |_| true);
    for f in &outs.fits {
        assert_eq!(f.points_outside_one_sd, 0, "{}", f.output);
    }
}
