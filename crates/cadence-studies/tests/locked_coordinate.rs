//! A locked coordinate (OpenSim's `<locked>true</locked>`) is held at its default value by the
//! acceleration-variable formulations, and refused by the forward-dynamics one.
use cadence_model::model::Model;
use cadence_model::multibody::{joints, Body, Motion, Multibody, GROUND};
use cadence_model::spatial::Transform;
use cadence_nlp::SolverOptions;
use cadence_ocp::blocks::PowerSum;
use cadence_ocp::{transcribe, Cost, CostKind, Duration, Scheme, Term, Trajectory, VarRef};
use cadence_studies::formulation::{explicit_problem, implicit_problem, ExplicitOptions, ImplicitOptions, TaskActuator};
use std::f64::consts::PI;
use std::sync::Arc;

/// A double pendulum whose elbow `q2` is locked at 0.3 rad (link 2 not aligned with link 1, so
/// gravity puts a torque on the elbow that nothing but the lock can hold).
fn pendulum(locked: bool) -> Arc<Model> {
    let mut mb = Multibody::new([0.0, -9.81, 0.0]);
    let id = Transform::identity();
    let l1 = mb
        .add_body(Body::new("link1", 1.0, [1.0, 0.0, 0.0], [0.0; 6]), joints::pin("j1", GROUND, id, id, 0), vec![joints::coord("q1", Motion::Rotation, [-2.0 * PI, 2.0 * PI], 0.0)])
        .unwrap();
    let mut elbow = joints::coord("q2", Motion::Rotation, [-2.0, 2.0], 0.3);
    elbow.locked = locked;
    mb.add_body(Body::new("link2", 1.0, [1.0, 0.0, 0.0], [0.0; 6]), joints::pin("j2", l1, Transform::from_xyz([1.0, 0.0, 0.0], [0.0; 3]), id, 1), vec![elbow])
        .unwrap();
    Arc::new(Model { name: "pendulum".into(), multibody: mb, muscles: vec![], constraints: vec![], crank: None, forces: vec![], coordinate_couplers: vec![], welds: vec![], points_on_lines: vec![], metabolics: vec![], prescribed_controls: vec![] })
}

#[test]
fn locked_coordinate_is_held_at_its_default() {
    let shoulder = vec![TaskActuator::direct("tau1", 0, 1.0, [-100.0, 100.0])];
    let opts = ImplicitOptions { actuators: shoulder, ..Default::default() };
    let (mut p, lay) = implicit_problem(pendulum(true), Duration::Fixed(1.0), &opts).unwrap();
    // Bounds: value at the default, speed and acceleration zero; its equation of motion free.
    let (q2, qd2, qdd2) = (&p.states[lay.q[1]], &p.states[lay.qd[1]], &p.controls[lay.qdd[1]]);
    assert_eq!([q2.lower, q2.upper, qd2.lower, qd2.upper, qdd2.lower, qdd2.upper], [0.3, 0.3, 0.0, 0.0, 0.0, 0.0]);
    let eom = p.path.iter().find(|c| c.name == "equations of motion").unwrap();
    assert_eq!((eom.lower.clone(), eom.upper.clone()), (vec![0.0, f64::NEG_INFINITY], vec![0.0, f64::INFINITY]));
    let q1 = &p.states[lay.q[0]];
    assert_eq!([q1.lower, q1.upper], [-2.0 * PI, 2.0 * PI]);

    // Raise link 1 by 0.5 rad in 1 s with the shoulder torque alone: the elbow stays at 0.3.
    p.states[lay.q[0]].initial = Some([-PI / 2.0; 2]);
    p.states[lay.q[0]].final_ = Some([-PI / 2.0 + 0.5; 2]);
    p.states[lay.qd[0]].initial = Some([0.0; 2]);
    p.states[lay.qd[0]].final_ = Some([0.0; 2]);
    p.costs.push(Cost {
        term: Term::new("effort", Arc::new(PowerSum { n: 1, exponent: 2.0 }), vec![VarRef::Control(lay.actuator_controls[0])]),
        weight: 1.0,
        kind: CostKind::Integral,
    });
    let states = vec![vec![-PI / 2.0, 0.3, 0.0, 0.0], vec![-PI / 2.0 + 0.5, 0.3, 0.0, 0.0]];
    let guess = Trajectory::for_problem(&p, vec![0.0, 1.0], states, vec![vec![0.0; p.controls.len()]; 2]);
    let tr = transcribe(&p, Scheme::HermiteSimpson, 11, &guess).unwrap();
    let sol = tr.solve(&SolverOptions { tol: 1e-8, ..Default::default() }, &mut |_| true);
    assert!(sol.status.is_success(), "{:?}", sol.status);
    let traj = &sol.trajectory;
    let worst = traj.states.iter().map(|s| (s[lay.q[1]] - 0.3).abs().max(s[lay.qd[1]].abs())).fold(0.0, f64::max);
    assert!(worst < 1e-9, "the locked elbow moved by {worst}");
    let end = traj.states.last().unwrap();
    assert!((end[lay.q[0]] - (-PI / 2.0 + 0.5)).abs() < 1e-8);
    println!("locked elbow: held within {worst:.1e} rad, objective {:.6}, {} iterations", sol.objective, sol.iterations);

    // Unlocked, the elbow has its range and its equation of motion back.
    let (p_free, _) = implicit_problem(pendulum(false), Duration::Fixed(1.0), &opts).unwrap();
    let eom = p_free.path.iter().find(|c| c.name == "equations of motion").unwrap();
    assert_eq!((eom.lower.clone(), eom.upper.clone()), (vec![0.0; 2], vec![0.0; 2]));
}

#[test]
fn forward_dynamics_refuses_a_locked_coordinate() {
    let Err(e) = explicit_problem(pendulum(true), Duration::Fixed(1.0), &ExplicitOptions::default()) else { panic!("a locked coordinate was accepted") };
    assert!(e.contains("coordinate 'q2' is locked") && e.contains("solved"), "{e}");
    assert!(explicit_problem(pendulum(false), Duration::Fixed(1.0), &ExplicitOptions::default()).is_ok());
}
