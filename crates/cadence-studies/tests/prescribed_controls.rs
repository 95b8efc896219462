//! Controls a model's PrescribedController sets are tied to its functions of time at every
//! collocation point, and only the others are optimised (as Moco treats controlled actuators).
use cadence_model::force::ForceElement;
use cadence_model::model::Model;
use cadence_nlp::SolverOptions;
use cadence_ocp::blocks::PowerSum;
use cadence_ocp::{transcribe, Cost, CostKind, Duration, Scheme, Term, Trajectory, VarRef};
use cadence_osim::{read_osim, ReadOptions};
use cadence_studies::formulation::{explicit_problem, implicit_problem, ExplicitOptions, ImplicitOptions, TaskActuator};
use std::path::PathBuf;
use std::sync::Arc;

/// tools/reference/osim_controller_reference.py's pendulum: tau_a, tau_b and the muscle
/// controlled, tau_c free; its coordinate actuators become task actuators.
fn pendulum() -> (Arc<Model>, Vec<TaskActuator>) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cadence-osim/tests/fixtures/controller4.osim");
    let mut model = read_osim(&path, &ReadOptions::default()).unwrap().to_model().unwrap();
    let mut actuators = vec![];
    model.forces.retain(|f| match f {
        ForceElement::CoordinateActuator(a) => {
            actuators.push(TaskActuator::direct(a.name.clone(), a.coordinate, a.optimal_force, [-5.0, 5.0]));
            false
        }
        _ => true,
    });
    (Arc::new(model), actuators)
}

#[test]
fn controlled_actuators_follow_their_functions() {
    let (model, actuators) = pendulum();
    let opts = ImplicitOptions { actuators: actuators.clone(), ..Default::default() };
    let (mut p, lay) = implicit_problem(model.clone(), Duration::Fixed(1.0), &opts).unwrap();
    let control = |name: &str| actuators.iter().position(|a| a.name == name).map(|k| lay.actuator_controls[k]).unwrap_or_else(|| lay.e[model.muscle_index(name).unwrap()]);
    let mut tied = lay.prescribed_controls.clone();
    tied.sort_unstable();
    let mut expected = vec![control("tau_a"), control("tau_b"), control("flexor")];
    expected.sort_unstable();
    assert_eq!(tied, expected);
    for s in [lay.q[0], lay.qd[0]] {
        p.states[s].initial = Some([0.0; 2]);
    }
    // Only tau_c is free: least effort leaves it near 0 and the motion is the controllers'.
    p.costs.push(Cost { term: Term::new("effort", Arc::new(PowerSum { n: 1, exponent: 2.0 }), vec![VarRef::Control(control("tau_c"))]), weight: 1.0, kind: CostKind::Integral });
    let guess = Trajectory::for_problem(&p, vec![0.0, 1.0], vec![vec![0.1; p.states.len()]; 2], vec![vec![0.1; p.controls.len()]; 2]);
    let tr = transcribe(&p, Scheme::HermiteSimpson, 11, &guess).unwrap();
    let sol = tr.solve(&SolverOptions { tol: 1e-9, ..Default::default() }, &mut |_| true);
    assert!(sol.status.is_success(), "{:?}", sol.status);
    let traj = &sol.trajectory;
    let mut worst = 0.0f64;
    for (t, u) in traj.time.iter().zip(&traj.controls) {
        for c in &model.prescribed_controls {
            worst = worst.max((u[control(&c.actuator)] - c.function.value(*t)).abs());
        }
    }
    println!("{} iterations; prescribed controls held within {worst:.1e} at {} points", sol.iterations, traj.time.len());
    assert!(worst < 1e-9, "{worst}");
}

#[test]
fn a_control_the_problem_lacks_or_a_free_duration_is_refused() {
    let (model, actuators) = pendulum();
    let without_b: Vec<TaskActuator> = actuators.iter().filter(|a| a.name != "tau_b").cloned().collect();
    let Err(e) = implicit_problem(model.clone(), Duration::Fixed(1.0), &ImplicitOptions { actuators: without_b, ..Default::default() }) else { panic!("accepted") };
    assert!(e.contains("controller 'schedule' sets the control of 'tau_b', which this problem has no control for"), "{e}");
    let free = Duration::Free { lower: 0.5, upper: 2.0, guess: 1.0 };
    let Err(e) = explicit_problem(model, free, &ExplicitOptions { actuators, ..Default::default() }) else { panic!("accepted") };
    assert!(e.contains("needs a fixed duration"), "{e}");
}
