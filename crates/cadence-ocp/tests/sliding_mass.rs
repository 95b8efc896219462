//! Minimum-effort sliding mass against its analytic solution: x(0)=0, v(0)=0, x(1)=1, v(1)=0,
//! m = 1, minimise integral u^2: u = 6 - 12 t, x = 3t^2 - 2t^3, objective 12.
use cadence_ocp::assembly::derivative_errors;
use cadence_ocp::blocks::{Identity, PowerSum, Scale};
use cadence_ocp::*;
use cadence_nlp::SolverOptions;
use std::sync::Arc;

fn problem(duration: Duration) -> Problem {
    let mut p = Problem::new(duration);
    let x = p.add_state(VarSpec::new("x", -10.0, 10.0).initial(0.0, 0.0).final_(1.0, 1.0));
    let v = p.add_state(VarSpec::new("v", -10.0, 10.0).initial(0.0, 0.0).final_(0.0, 0.0));
    let u = p.add_control(VarSpec::new("u", -50.0, 50.0));
    p.dynamics.push(Dynamics { term: Term::new("dx", Arc::new(Identity(1)), vec![VarRef::State(v)]), states: vec![x] });
    p.dynamics.push(Dynamics { term: Term::new("dv", Arc::new(Scale(vec![1.0])), vec![VarRef::Control(u)]), states: vec![v] });
    p.costs.push(Cost {
        term: Term::new("effort", Arc::new(PowerSum { n: 1, exponent: 2.0 }), vec![VarRef::Control(u)]),
        weight: 1.0,
        kind: CostKind::Integral,
    });
    p
}

fn guess() -> Trajectory {
    Trajectory {
        time: vec![0.0, 1.0],
        states: vec![vec![0.0, 0.0], vec![1.0, 0.0]],
        controls: vec![vec![0.0], vec![0.0]],
        parameters: vec![],
        state_names: vec!["x".into(), "v".into()],
        control_names: vec!["u".into()],
        parameter_names: vec![],
    }
}

#[test]
fn sliding_mass_matches_analytic_solution() {
    for scheme in [Scheme::Trapezoidal, Scheme::HermiteSimpson] {
        let tr = transcribe(&problem(Duration::Fixed(1.0)), scheme, 51, &guess()).unwrap();
        let opts = SolverOptions { tol: 1e-10, ..Default::default() };
        let sol = tr.solve(&opts, &mut |_| true);
        assert!(sol.status.is_success(), "{:?}", sol.status);
        // Hermite-Simpson is exact here to solver tolerance; trapezoidal carries its O(h^2) error.
        let tol = if scheme == Scheme::HermiteSimpson { 1e-4 } else { 2e-3 };
        assert!((sol.objective - 12.0).abs() < tol * 12.0, "{scheme:?}: {}", sol.objective);
        let u = sol.trajectory.control("u").unwrap();
        let x = sol.trajectory.state("x").unwrap();
        for (i, t) in sol.trajectory.time.iter().enumerate() {
            assert!((x[i] - (3.0 * t * t - 2.0 * t * t * t)).abs() < tol, "{scheme:?} x at {t}");
            if scheme == Scheme::HermiteSimpson {
                assert!((u[i] - (6.0 - 12.0 * t)).abs() < 1e-4, "{scheme:?} u at {t}: {}", u[i]);
            }
        }
    }
}

#[test]
fn free_final_time_derivatives_are_exact() {
    // With a free duration, the defects and the integral carry the duration variable.
    let p = problem(Duration::Free { lower: 0.5, upper: 2.0, guess: 1.2 });
    for scheme in [Scheme::BackwardEuler, Scheme::Trapezoidal, Scheme::HermiteSimpson] {
        let tr = transcribe(&p, scheme, 6, &guess()).unwrap();
        let n = tr.nlp.var_names.len();
        let x: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * ((i * 7 % 11) as f64)).collect();
        let lambda: Vec<f64> = (0..tr.nlp.row_names.len()).map(|i| 0.5 - 0.1 * ((i * 3 % 7) as f64)).collect();
        let (ej, eh) = derivative_errors(&tr.nlp, &x, 1.3, &lambda);
        assert!(ej < 1e-6 && eh < 1e-6, "{scheme:?}: jacobian {ej:e}, hessian {eh:e}");
    }
}
