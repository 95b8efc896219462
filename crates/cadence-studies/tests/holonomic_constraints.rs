//! Welds, coordinate couplers and points on lines in the implicit formulation: a solved motion
//! keeps every constraint, and its accelerations are the constrained forward dynamics' at its
//! own torques (the multipliers enter the equations of motion with the right sign and scale).
use cadence_model::constraint::{CoordinateCoupler, PointOnLineConstraint, WeldConstraint};
use cadence_model::function::Function1;
use cadence_model::model::Model;
use cadence_model::multibody::{joints, Body, Motion, Multibody, GROUND};
use cadence_model::spatial::Transform;
use cadence_nlp::SolverOptions;
use cadence_ocp::blocks::PowerSum;
use cadence_ocp::{transcribe, Cost, CostKind, Duration, Scheme, Term, Trajectory, VarRef};
use cadence_studies::formulation::{explicit_problem, implicit_problem, ExplicitOptions, ImplicitOptions, TaskActuator};
use std::f64::consts::PI;
use std::sync::Arc;

/// A double pendulum (shoulder q1 driven, elbow q2 = 0.3 + 0.4 q1 + 0.1 q1^2 by a coupler), a
/// bead (three translations) whose point is held on a line of link 1, and a block (free joint)
/// welded to link 2. One degree of freedom besides the shoulder: the bead along its line.
fn model() -> Arc<Model> {
    let mut mb = Multibody::new([0.0, -9.81, 0.0]);
    let id = Transform::identity();
    let c = |n: &str, m: Motion| joints::coord(n, m, [-2.0 * PI, 2.0 * PI], 0.0);
    let l1 = mb.add_body(Body::new("link1", 1.0, [0.5, 0.0, 0.0], [0.1, 0.1, 0.1, 0.0, 0.0, 0.0]), joints::pin("j1", GROUND, id, id, 0), vec![c("q1", Motion::Rotation)]).unwrap();
    let l2 = mb
        .add_body(Body::new("link2", 0.8, [0.4, 0.0, 0.0], [0.05, 0.05, 0.05, 0.0, 0.0, 0.0]), joints::pin("j2", l1, Transform::from_xyz([1.0, 0.0, 0.0], [0.0; 3]), id, 1), vec![c("q2", Motion::Rotation)])
        .unwrap();
    // The bead translates only (a free joint's three translation axes); the block is free.
    let t = |n: &str| c(n, Motion::Translation);
    let mut slide = joints::free("bead", GROUND, id, id, 0);
    slide.axes.retain(|a| a.motion == Motion::Translation);
    for (k, a) in slide.axes.iter_mut().enumerate() {
        a.coordinate = Some(2 + k);
    }
    let bead = mb.add_body(Body::new("bead", 0.3, [0.0; 3], [0.0; 6]), slide, vec![t("bead_tx"), t("bead_ty"), t("bead_tz")]).unwrap();
    let coords = ["rx", "ry", "rz"].iter().map(|a| c(&format!("block_{a}"), Motion::Rotation)).chain(["tx", "ty", "tz"].iter().map(|a| t(&format!("block_{a}")))).collect();
    let block = mb.add_body(Body::new("block", 0.5, [0.0; 3], [0.01, 0.012, 0.009, 0.0, 0.0, 0.0]), joints::free("block", GROUND, id, id, 5), coords).unwrap();
    Arc::new(Model {
        name: "constrained".into(),
        multibody: mb,
        muscles: vec![],
        constraints: vec![],
        crank: None,
        forces: vec![],
        coordinate_couplers: vec![CoordinateCoupler { name: "elbow".into(), dependent: 1, independent: 0, function: Function1::Polynomial(vec![0.1, 0.4, 0.3]), scale_factor: 1.0 }],
        welds: vec![WeldConstraint { name: "weld".into(), body1: l2, frame1: Transform::from_xyz([0.6, 0.1, 0.0], [0.2, 0.0, 0.3]), body2: block, frame2: Transform::from_xyz([0.0, 0.05, 0.02], [0.0; 3]) }],
        points_on_lines: vec![PointOnLineConstraint {
            name: "bead_on_line".into(),
            line_body: l1,
            line_point: [0.3, 0.1, 0.0],
            line_direction: { let d = [1.0f64, 0.5, 0.3]; let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt(); d.map(|v| v / n) },
            follower_body: bead,
            follower_point: [0.01, 0.0, 0.02],
        }],
        metabolics: vec![], prescribed_controls: vec![],
    })
}

#[test]
fn solved_motion_keeps_welds_couplers_and_points_on_lines() {
    let model = model();
    let mb = &model.multibody;
    let opts = ImplicitOptions { actuators: vec![TaskActuator::direct("tau1", 0, 1.0, [-200.0, 200.0])], ..Default::default() };
    let (mut p, lay) = implicit_problem(model.clone(), Duration::Fixed(0.6), &opts).unwrap();
    assert_eq!(lay.holonomic_lambda.iter().map(|l| l.len()).collect::<Vec<_>>(), vec![6, 1, 2]);
    p.states[lay.q[0]].initial = Some([-PI / 2.0; 2]);
    p.states[lay.q[0]].final_ = Some([-PI / 2.0 + 0.5; 2]);
    p.states[lay.qd[0]].initial = Some([0.0; 2]);
    p.costs.push(Cost {
        term: Term::new("effort", Arc::new(PowerSum { n: 1, exponent: 2.0 }), vec![VarRef::Control(lay.actuator_controls[0])]),
        weight: 1.0,
        kind: CostKind::Integral,
    });
    // The bead starts at rest 0.2 m along its line (found with link 1 at -pi/2), given by its
    // x alone: the line holds the other two.
    let nq = mb.nq();
    let mut q0 = vec![0.0; nq];
    q0[0] = -PI / 2.0;
    let kin = mb.kinematics(&q0, &vec![0.0; nq], &vec![0.0; nq]);
    let l = &model.points_on_lines[0];
    let on_line = kin.pose[l.line_body].apply(&cadence_model::spatial::Vec3(l.line_point)).0;
    let along = kin.pose[l.line_body].rot.mul_vec(&cadence_model::spatial::Vec3(l.line_direction)).0;
    let bead0: Vec<f64> = (0..3).map(|k| on_line[k] + 0.2 * along[k] - l.follower_point[k]).collect();
    p.states[lay.q[2]].initial = Some([bead0[0]; 2]);
    p.states[lay.qd[2]].initial = Some([0.0; 2]);
    let mut x0 = vec![0.0; p.states.len()];
    x0[lay.q[0]] = -PI / 2.0;
    for k in 0..3 {
        x0[lay.q[2 + k]] = bead0[k];
    }
    let guess = Trajectory::for_problem(&p, vec![0.0, 0.6], vec![x0.clone(), x0], vec![vec![0.0; p.controls.len()]; 2]);
    let tr = transcribe(&p, Scheme::HermiteSimpson, 11, &guess).unwrap();
    let sol = tr.solve(&SolverOptions { tol: 1e-9, ..Default::default() }, &mut |_| true);
    assert!(sol.status.is_success(), "{:?}", sol.status);
    let traj = &sol.trajectory;
    let holonomic = model.holonomic();
    let (mut phi, mut fd) = (0.0f64, 0.0f64);
    // Hermite-Simpson points: the mesh points (even) hold the position and velocity
    // constraints; the midpoints hold the acceleration constraint only.
    assert_eq!(traj.time.len(), 21);
    for (i, (s, u)) in traj.states.iter().zip(&traj.controls).enumerate() {
        let q: Vec<f64> = lay.q.iter().map(|&i| s[i]).collect();
        let qd: Vec<f64> = lay.qd.iter().map(|&i| s[i]).collect();
        let qdd: Vec<f64> = lay.qdd.iter().map(|&i| u[i]).collect();
        let zero = vec![0.0; nq];
        let kin = mb.kinematics(&q, &zero, &zero);
        for h in holonomic.iter().filter(|_| i % 2 == 0) {
            phi = phi.max(h.position_error(&q, &kin).iter().chain(&h.velocity_error(mb, &q, &qd)).fold(0.0, |m, e| m.max(e.abs())));
        }
        let mut tau = vec![0.0; nq];
        tau[0] = u[lay.actuator_controls[0]];
        let (expected, _) = mb.forward_dynamics_constrained(&q, &qd, &tau, &[], &[], &holonomic);
        fd = fd.max(qdd.iter().zip(&expected).fold(0.0, |m, (a, b)| m.max((a - b).abs())));
    }
    println!("{} iterations, objective {:.6}; constraints kept within {phi:.1e}, accelerations within {fd:.1e} rad/s^2 of forward dynamics", sol.iterations, sol.objective);
    assert!(phi < 1e-8, "a constraint was violated by {phi}");
    assert!(fd < 1e-5, "accelerations differ from the constrained forward dynamics by {fd}");
    // The elbow follows its coupler: it moved because the shoulder did.
    let end = traj.states.last().unwrap();
    let q1 = end[lay.q[0]];
    assert!((end[lay.q[1]] - (0.1 * q1 * q1 + 0.4 * q1 + 0.3)).abs() < 1e-8);
}

#[test]
fn forward_dynamics_form_refuses_them_by_name() {
    let Err(e) = explicit_problem(model(), Duration::Fixed(1.0), &ExplicitOptions::default()) else { panic!("a weld was accepted") };
    assert!(e.contains("WeldConstraint 'weld'") && e.contains("implicit"), "{e}");
}
