//! The same behaviour tests for every backend this build has (IPOPT with `--features ipopt`).

mod common;

use cadence_nlp::{solve, Backend, HessianMode, Iteration, Nlp, PounceLinearSolver, Solution, SolverOptions, Status};
use common::*;

fn options(backend: Backend) -> SolverOptions {
    SolverOptions { backend, ..SolverOptions::default() }
}

/// Solves and records every iteration report.
fn run(nlp: &dyn Nlp, opts: &SolverOptions) -> (Solution, Vec<Iteration>) {
    let mut seen = Vec::new();
    let sol = solve(nlp, opts, &mut |it| {
        seen.push(it.clone());
        true
    });
    (sol, seen)
}

fn assert_hs071(sol: &Solution) {
    assert!(sol.status.is_success(), "{:?}: {}", sol.status, sol.status.describe());
    assert!((sol.objective - HS071_F).abs() < 1e-6, "f = {}", sol.objective);
    for (x, x_ref) in sol.x.iter().zip(HS071_X) {
        assert!((x - x_ref).abs() < 1e-5, "x = {:?}", sol.x);
    }
}

macro_rules! backend_tests {
    ($module:ident, $backend:expr) => {
        backend_tests!($module, $backend, PounceLinearSolver::Feral);
    };
    ($module:ident, $backend:expr, $pounce_linear_solver:expr) => {
        mod $module {
            use super::*;

            fn options(backend: Backend) -> SolverOptions {
                SolverOptions { pounce_linear_solver: $pounce_linear_solver, ..super::options(backend) }
            }

            #[test]
            fn hs071_exact_hessian() {
                let (sol, seen) = run(&Hs071::default(), &options($backend));
                assert_hs071(&sol);
                assert_eq!(sol.status, Status::Optimal);
                // Lagrange multipliers of HS071 (IPOPT's reference output, L = f + λᵀg).
                assert!((sol.constraint_multipliers[0] + 0.55229366).abs() < 1e-4, "{:?}", sol.constraint_multipliers);
                assert!((sol.constraint_multipliers[1] - 0.16146856).abs() < 1e-4, "{:?}", sol.constraint_multipliers);
                assert!((sol.bound_multipliers_lower[0] - 1.08787121).abs() < 1e-4, "{:?}", sol.bound_multipliers_lower);
                // One report per iteration plus one for the initial point.
                let regular = seen.iter().filter(|it| !it.restoration).count();
                assert_eq!(regular, sol.iterations + 1, "reports {regular}, iterations {}", sol.iterations);
                assert_eq!(seen[0].iter, 0);
                assert!(sol.evaluations.hessian > 0);
                assert!(sol.warnings.is_empty(), "{:?}", sol.warnings);
            }

            #[test]
            fn hs071_limited_memory() {
                let opts = SolverOptions { hessian: HessianMode::LimitedMemory, ..options($backend) };
                let (sol, _) = run(&Hs071::default(), &opts);
                assert_hs071(&sol);
                assert_eq!(sol.evaluations.hessian, 0, "the exact Hessian must not be used");
            }

            #[test]
            fn hs071_adaptive_mu() {
                let opts = SolverOptions { mu_strategy: cadence_nlp::MuStrategy::Adaptive, ..options($backend) };
                let (sol, _) = run(&Hs071::default(), &opts);
                assert_hs071(&sol);
            }

            #[test]
            fn hs071_duplicate_triplets_are_summed() {
                let (plain, _) = run(&Hs071::default(), &options($backend));
                let (dup, _) = run(&Hs071 { duplicates: true, ..Default::default() }, &options($backend));
                assert_hs071(&dup);
                assert_eq!(plain.iterations, dup.iterations);
            }

            #[test]
            fn hs071_is_deterministic() {
                let (a, _) = run(&Hs071::default(), &options($backend));
                let (b, _) = run(&Hs071::default(), &options($backend));
                assert_eq!(a.x, b.x);
                assert_eq!(a.iterations, b.iterations);
                assert_eq!(a.evaluations, b.evaluations);
            }

            #[test]
            fn hs071_warm_start_from_solution() {
                let (cold, _) = run(&Hs071::default(), &options($backend));
                let warm_nlp = Hs071 {
                    start: Some(Start {
                        x: cold.x.clone(),
                        lambda: cold.constraint_multipliers.clone(),
                        z_lower: cold.bound_multipliers_lower.clone(),
                        z_upper: cold.bound_multipliers_upper.clone(),
                    }),
                    ..Default::default()
                };
                let opts = SolverOptions { warm_start: true, bound_push: 1e-6, bound_frac: 1e-6, ..options($backend) };
                let (warm, _) = run(&warm_nlp, &opts);
                assert_hs071(&warm);
                assert!(warm.iterations < cold.iterations, "warm {} vs cold {}", warm.iterations, cold.iterations);
            }

            #[test]
            fn timing_adds_up() {
                let (sol, _) = run(&Hs071::default(), &options($backend));
                let t = &sol.timing;
                for v in [t.objective_s, t.gradient_s, t.constraints_s, t.jacobian_s, t.hessian_s, t.setup_s, t.solver_s] {
                    assert!(v >= 0.0 && v.is_finite(), "{t:?}");
                }
                assert!((t.evaluation_s() + t.solver_s - t.total_s).abs() < 1e-9, "{t:?}");
                let e = &sol.evaluations;
                assert!(e.objective > 0 && e.gradient > 0 && e.constraints > 0 && e.jacobian > 0, "{e:?}");
                assert_eq!(e.failed, 0);
            }

            #[test]
            fn rosenbrock_unconstrained() {
                let (sol, _) = run(&Rosenbrock::default(), &options($backend));
                assert_eq!(sol.status, Status::Optimal, "{}", sol.status);
                assert!(sol.objective < 1e-12, "f = {}", sol.objective);
                assert!((sol.x[0] - 1.0).abs() < 1e-6 && (sol.x[1] - 1.0).abs() < 1e-6, "{:?}", sol.x);
                assert!(sol.constraints.is_empty() && sol.constraint_multipliers.is_empty());
            }

            #[test]
            fn infeasible_problem_fails_and_keeps_last_iterate() {
                let (sol, seen) = run(&Infeasible, &options($backend));
                assert!(!sol.status.is_success(), "{:?}", sol.status);
                assert!(
                    matches!(sol.status, Status::Infeasible | Status::RestorationFailed),
                    "{:?}",
                    sol.status
                );
                assert_eq!(sol.x.len(), 2);
                assert!(sol.x.iter().all(|v| v.is_finite()));
                assert_ne!(sol.x, vec![0.5, -0.5], "the iterate should have moved");
                // The point is a local minimizer of the violation: on the diagonal x0 = x1,
                // between the circle and the line. pounce 0.14 declares the problem infeasible
                // without a restoration phase, 4e-3 off the diagonal ([1.1230, 1.1270]).
                let off_diagonal = if $backend == Backend::Pounce { 1e-2 } else { 1e-3 };
                assert!((sol.x[0] - sol.x[1]).abs() < off_diagonal, "{:?} {:?}", sol.x, sol.status);
                assert!(sol.iterations > 0 && !seen.is_empty());
                // Objective and constraints belong to the returned x.
                assert_eq!(sol.objective, sol.x[0] + sol.x[1]);
                assert_eq!(sol.constraints, vec![sol.x[0] * sol.x[0] + sol.x[1] * sol.x[1], sol.x[0] + sol.x[1]]);
                assert!(!sol.status.describe().is_empty());
            }

            #[test]
            fn max_iterations_keeps_last_iterate() {
                let opts = SolverOptions { max_iter: 3, ..options($backend) };
                let (sol, _) = run(&Hs071::default(), &opts);
                assert_eq!(sol.status, Status::MaxIterations);
                assert_eq!(sol.iterations, 3);
                assert_ne!(sol.x, vec![1.0, 5.0, 5.0, 1.0]);
                assert!(sol.objective.is_finite());
            }

            #[test]
            fn max_wall_time() {
                let opts = SolverOptions { max_wall_time_s: Some(0.05), ..options($backend) };
                let (sol, _) = run(&Rosenbrock { sleep_ms: 10 }, &opts);
                assert_eq!(sol.status, Status::MaxTime, "after {} iterations", sol.iterations);
                assert!(sol.timing.total_s < 1.0, "{:?}", sol.timing);
                assert!(sol.timing.objective_s > 0.04, "the sleep is evaluation time: {:?}", sol.timing);
            }

            #[test]
            fn recovers_from_evaluation_errors_in_line_search() {
                let (sol, _) = run(&LogBarrier(Fault::OutsideDomain), &options($backend));
                assert_eq!(sol.status, Status::Optimal, "{}", sol.status);
                assert!((sol.x[0] - 1.0).abs() < 1e-6, "{:?}", sol.x);
                assert!(sol.evaluations.failed > 0, "the full Newton step should have been rejected");
                let msg = sol.last_eval_error.as_deref().unwrap_or_default();
                assert!(msg.contains("ln of non-positive"), "{msg}");
            }

            #[test]
            fn evaluation_error_at_start_is_reported() {
                let (sol, _) = run(&LogBarrier(Fault::Always), &options($backend));
                match &sol.status {
                    Status::EvaluationError(why) => assert!(why.contains("the model exploded"), "{why}"),
                    other => panic!("expected EvaluationError, got {other:?}"),
                }
                assert!(sol.status.describe().contains("the model exploded"));
                assert_eq!(sol.x, vec![5.0]);
                assert!(sol.objective.is_nan(), "no objective value exists at x: {}", sol.objective);
            }

            #[test]
            fn panic_in_nlp_is_an_evaluation_error() {
                let (sol, _) = run(&LogBarrier(Fault::Panic), &options($backend));
                assert!(!sol.status.is_success());
                let msg = sol.last_eval_error.unwrap_or_default();
                assert!(msg.contains("panicked") && msg.contains("bug in gradient"), "{msg}");
            }

            #[test]
            fn callback_stop_at_iteration_3() {
                let mut calls = 0;
                let sol = solve(&Hs071::default(), &options($backend), &mut |it: &Iteration| {
                    calls += 1;
                    it.iter < 3
                });
                assert_eq!(sol.status, Status::UserStop);
                assert_eq!(calls, 4, "iterations 0..=3 reported");
                assert_eq!(sol.iterations, 3);
                assert_ne!(sol.x, vec![1.0, 5.0, 5.0, 1.0]);
            }

            #[test]
            fn stop_inside_restoration_is_a_user_stop() {
                let mut after_stop = 0;
                let mut stopped = false;
                let sol = solve(&Infeasible, &options($backend), &mut |it: &Iteration| {
                    if stopped {
                        after_stop += 1;
                    }
                    stopped |= it.restoration;
                    !it.restoration
                });
                if $backend == Backend::Pounce {
                    // pounce 0.14 stops this problem as infeasible before any restoration
                    // phase (above), so there is no restoration iteration to refuse.
                    assert!(!stopped && !sol.status.is_success(), "{:?}", sol.status);
                    return;
                }
                assert!(stopped, "the infeasible problem should enter restoration");
                assert_eq!(sol.status, Status::UserStop);
                assert_eq!(after_stop, 0, "no reports after the stop");
            }

            #[test]
            fn panicking_callback_stops_cleanly() {
                let sol = solve(&Hs071::default(), &options($backend), &mut |it: &Iteration| {
                    if it.iter == 2 {
                        panic!("callback bug");
                    }
                    true
                });
                match &sol.status {
                    Status::Other(why) => assert!(why.contains("callback bug"), "{why}"),
                    other => panic!("expected Other, got {other:?}"),
                }
            }

            #[test]
            fn invalid_problem_is_reported_not_panicked() {
                let (sol, seen) = run(&BadSparsity, &options($backend));
                match &sol.status {
                    Status::InvalidProblem(why) => {
                        assert!(why.contains("Jacobian entry 1 at (1, 7)"), "{why}");
                        assert!(why.contains("above the diagonal"), "{why}");
                    }
                    other => panic!("expected InvalidProblem, got {other:?}"),
                }
                assert!(seen.is_empty());
                assert_eq!(sol.x, vec![1.0, 5.0, 5.0, 1.0]);
            }

            #[test]
            fn concurrent_solves_on_threads() {
                std::thread::scope(|scope| {
                    for _ in 0..3 {
                        scope.spawn(|| {
                            let (sol, seen) = run(&Hs071::default(), &options($backend));
                            assert_hs071(&sol);
                            assert_eq!(seen.len(), sol.iterations + 1, "each solve sees only its own iterations");
                        });
                    }
                });
            }

            /// The reports carry the true objective, also where the solver scales it
            /// internally: Rosenbrock's gradient at (-1.2, 1) is 215, so IPOPT-style
            /// gradient-based scaling multiplies its objective by 100 / 215.
            #[test]
            fn reported_objective_is_unscaled() {
                let (sol, seen) = run(&Rosenbrock::default(), &options($backend));
                assert!(sol.status.is_success(), "{:?}", sol.status);
                assert!((seen[0].objective - 24.2).abs() < 1e-9, "iteration 0 reports {}", seen[0].objective);
                let last = seen.iter().filter(|it| !it.restoration).last().unwrap();
                assert!((last.objective - sol.objective).abs() < 1e-9, "last report {} vs final {}", last.objective, sol.objective);
            }

            #[test]
            fn iteration_fields_are_sane() {
                let (_, seen) = run(&Hs071::default(), &options($backend));
                for w in seen.windows(2) {
                    assert!(w[1].elapsed_s >= w[0].elapsed_s);
                    assert_eq!(w[1].iter, w[0].iter + 1);
                }
                let last = seen.last().unwrap();
                assert!(last.inf_pr < 1e-6 && last.inf_du < 1e-6 && last.mu < 1e-6, "{last:?}");
                assert!((last.objective - HS071_F).abs() < 1e-6);
            }
        }
    };
}

backend_tests!(ripopt, Backend::Ripopt);
backend_tests!(pounce, Backend::Pounce);
// The same tests with pounce factoring its KKT systems with faer (src/faer_ldlt.rs).
backend_tests!(pounce_faer, Backend::Pounce, PounceLinearSolver::Faer);
#[cfg(feature = "ipopt")]
backend_tests!(ipopt, Backend::Ipopt);

/// ripopt keeps a single thread-local iteration hook; a solve started from inside a callback must
/// not take it away from the outer solve.
#[test]
fn ripopt_solve_inside_a_callback_restores_the_outer_hook() {
    let opts = options(Backend::Ripopt);
    let mut outer_reports = 0;
    let mut inner_ok = false;
    let sol = solve(&Hs071::default(), &opts, &mut |it: &Iteration| {
        outer_reports += 1;
        if it.iter == 2 {
            let (inner, seen) = run(&Rosenbrock::default(), &opts);
            inner_ok = inner.status == Status::Optimal && seen.len() == inner.iterations + 1;
        }
        true
    });
    assert_hs071(&sol);
    assert!(inner_ok);
    assert_eq!(outer_reports, sol.iterations + 1);
}
