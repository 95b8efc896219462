//! Options: defaults, study-file names, and rejection of unusable values before any work.

mod common;

use cadence_nlp::{solve, Backend, HessianMode, LinearSolver, MuStrategy, SolverOptions, Status};
use common::*;

#[test]
fn defaults_are_ipopt_like_and_silent() {
    let o = SolverOptions::default();
    assert_eq!(o.backend, Backend::Ripopt);
    assert_eq!((o.tol, o.acceptable_tol, o.acceptable_iter), (1e-8, 1e-6, 15));
    assert_eq!((o.constr_viol_tol, o.dual_inf_tol, o.compl_inf_tol), (1e-4, 1.0, 1e-4));
    assert_eq!((o.max_iter, o.print_level), (1000, 0));
    assert_eq!((o.bound_push, o.bound_frac), (1e-2, 1e-2));
    assert_eq!((o.hessian, o.mu_strategy, o.mu_init, o.max_wall_time_s), (HessianMode::Exact, MuStrategy::Monotone, None, None));
    assert!(o.problems().is_empty());
}

#[test]
fn reads_study_file_names() {
    let o: SolverOptions = toml::from_str(
        r#"
        backend = "ipopt"
        hessian = "limited-memory"
        mu_strategy = "adaptive"
        linear_solver = "hybrid"
        tol = 1e-6
        max_wall_time_s = 30.0
        mu_init = 1e-3
        "#,
    )
    .unwrap();
    assert_eq!(o.backend, Backend::Ipopt);
    assert_eq!(o.hessian, HessianMode::LimitedMemory);
    assert_eq!(o.mu_strategy, MuStrategy::Adaptive);
    assert_eq!(o.linear_solver, LinearSolver::Hybrid);
    assert_eq!((o.tol, o.max_wall_time_s, o.mu_init), (1e-6, Some(30.0), Some(1e-3)));
    assert_eq!(o.max_iter, 1000, "unset keys keep their defaults");

    let back: SolverOptions = serde_json::from_str(&serde_json::to_string(&o).unwrap()).unwrap();
    assert_eq!(back, o);
}

#[test]
fn rejects_unknown_keys_and_names() {
    let typo = toml::from_str::<SolverOptions>("max_iters = 10").unwrap_err().to_string();
    assert!(typo.contains("max_iters"), "{typo}");
    assert!(toml::from_str::<SolverOptions>("hessian = \"lbfgs\"").is_err());
    assert!(toml::from_str::<SolverOptions>("backend = \"knitro\"").is_err());
}

#[test]
fn unusable_values_become_invalid_option() {
    let opts = SolverOptions { tol: -1.0, bound_frac: 0.9, max_wall_time_s: Some(0.0), ..SolverOptions::default() };
    let sol = solve(&Hs071::default(), &opts, &mut |_| panic!("must not iterate"));
    match &sol.status {
        Status::InvalidOption(why) => {
            assert!(why.contains("tol") && why.contains("bound_frac") && why.contains("max_wall_time_s"), "{why}");
        }
        other => panic!("expected InvalidOption, got {other:?}"),
    }
    assert_eq!(sol.x, vec![1.0, 5.0, 5.0, 1.0], "the initial guess is returned");
    assert_eq!(sol.iterations, 0);
}

#[test]
fn acceptable_tol_ripopt_cannot_apply_is_a_warning() {
    let opts = SolverOptions { acceptable_tol: 1e-4, ..SolverOptions::default() };
    let sol = solve(&Hs071::default(), &opts, &mut |_| true);
    assert!(sol.status.is_success());
    assert!(sol.warnings.iter().any(|w| w.contains("acceptable_tol")), "{:?}", sol.warnings);
}

/// `pounce_neg_curv_escapes` reaches pounce (HS071 solves the same with the check off, from the
/// same start) and is a warning for another backend.
#[test]
fn pounce_neg_curv_escapes_reaches_pounce_only() {
    let on = SolverOptions { backend: Backend::Pounce, ..SolverOptions::default() };
    let off = SolverOptions { pounce_neg_curv_escapes: 0, ..on.clone() };
    let (a, b) = (solve(&Hs071::default(), &on, &mut |_| true), solve(&Hs071::default(), &off, &mut |_| true));
    assert!(a.status.is_success() && b.status.is_success(), "{:?} {:?}", a.status, b.status);
    assert!((a.objective - b.objective).abs() < 1e-8 * a.objective.abs(), "{} {}", a.objective, b.objective);
    assert!(!b.warnings.iter().any(|w| w.contains("neg_curv")), "{:?}", b.warnings);
    let ripopt = SolverOptions { pounce_neg_curv_escapes: 0, ..SolverOptions::default() };
    let r = solve(&Hs071::default(), &ripopt, &mut |_| true);
    assert!(r.warnings.iter().any(|w| w.contains("pounce_neg_curv_escapes applies to pounce only")), "{:?}", r.warnings);
    let read: SolverOptions = toml::from_str("pounce_neg_curv_escapes = 0").unwrap();
    assert_eq!(read.pounce_neg_curv_escapes, 0);
}

#[cfg(not(feature = "ipopt"))]
#[test]
fn ipopt_without_the_feature_says_how_to_get_it() {
    let opts = SolverOptions { backend: Backend::Ipopt, ..SolverOptions::default() };
    let sol = solve(&Hs071::default(), &opts, &mut |_| true);
    match &sol.status {
        Status::InvalidOption(why) => assert!(why.contains("`ipopt` feature"), "{why}"),
        other => panic!("expected InvalidOption, got {other:?}"),
    }
}

#[test]
fn status_texts() {
    assert!(Status::Optimal.is_success() && Status::Acceptable.is_success());
    for s in [
        Status::MaxIterations,
        Status::MaxTime,
        Status::Infeasible,
        Status::RestorationFailed,
        Status::EvaluationError("x".into()),
        Status::NumericalError,
        Status::UserStop,
        Status::Diverging,
        Status::TinyStep,
        Status::InvalidProblem("x".into()),
        Status::InvalidOption("x".into()),
        Status::Other("x".into()),
    ] {
        assert!(!s.is_success(), "{s:?}");
        assert!(s.describe().len() > 10, "{s:?}");
    }
}
