//! Torque-driven double-pendulum swing-up against Moco 4.6 on the same problem
//! (tools/reference/double_pendulum_moco.py wrote the fixture): hanging to upright in 2 s,
//! minimum integral of tau1^2 + tau2^2, Hermite-Simpson with 50 intervals, midpoint controls
//! interpolated as Moco does, explicit dynamics, linear initial guess.
use cadence_model::model::Model;
use cadence_model::multibody::{joints, Body, Motion, Multibody, GROUND};
use cadence_model::spatial::Transform;
use cadence_nlp::SolverOptions;
use cadence_ocp::blocks::PowerSum;
use cadence_ocp::{transcribe, Cost, CostKind, Duration, Scheme, Term, Trajectory, VarRef};
use cadence_studies::formulation::{explicit_torque_problem, TaskActuator};
use std::f64::consts::PI;
use std::sync::Arc;

fn fixture() -> (Vec<Vec<f64>>, f64) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tools/reference/fixtures/");
    let csv = std::fs::read_to_string(format!("{dir}double_pendulum_swingup.csv")).unwrap();
    let rows = csv.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    let json = std::fs::read_to_string(format!("{dir}double_pendulum_swingup.json")).unwrap();
    // "objective": value (first occurrence is the linear-guess run).
    let at = json.find("\"objective\":").unwrap() + 12;
    let obj: f64 = json[at..].split(|c| c == ',' || c == '\n').next().unwrap().trim().parse().unwrap();
    (rows, obj)
}

#[test]
fn swing_up_matches_moco() {
    let mut mb = Multibody::new([0.0, -9.81, 0.0]);
    let id = Transform::identity();
    let l1 = mb
        .add_body(Body::new("link1", 1.0, [1.0, 0.0, 0.0], [0.0; 6]), joints::pin("j1", GROUND, id, id, 0), vec![joints::coord("q1", Motion::Rotation, [-2.0 * PI, 2.0 * PI], 0.0)])
        .unwrap();
    mb.add_body(
        Body::new("link2", 1.0, [1.0, 0.0, 0.0], [0.0; 6]),
        joints::pin("j2", l1, Transform::from_xyz([1.0, 0.0, 0.0], [0.0; 3]), id, 1),
        vec![joints::coord("q2", Motion::Rotation, [-2.0 * PI, 2.0 * PI], 0.0)],
    )
    .unwrap();
    let model = Arc::new(Model {
        name: "double pendulum".into(),
        multibody: mb,
        muscles: vec![],
        constraints: vec![],
        crank: None,
        forces: vec![],
        coordinate_couplers: vec![],
        welds: vec![], points_on_lines: vec![],
        metabolics: vec![], prescribed_controls: vec![],
    });
    let acts = (0..2)
        .map(|c| TaskActuator::direct(format!("tau{}", c + 1), c, 1.0, [-100.0, 100.0]))
        .collect();
    let (mut p, lay) = explicit_torque_problem(model, Duration::Fixed(2.0), acts, 50.0).unwrap();
    p.states[lay.q[0]].initial = Some([-PI / 2.0; 2]);
    p.states[lay.q[0]].final_ = Some([PI / 2.0; 2]);
    for s in [lay.q[1], lay.qd[0], lay.qd[1]] {
        p.states[s].initial = Some([0.0; 2]);
        p.states[s].final_ = Some([0.0; 2]);
    }
    p.costs.push(Cost {
        term: Term::new("effort", Arc::new(PowerSum { n: 2, exponent: 2.0 }), lay.e.iter().map(|&c| VarRef::Control(c)).collect()),
        weight: 1.0,
        kind: CostKind::Integral,
    });
    p.midpoint_interpolated_controls = lay.e.clone();
    let guess = Trajectory {
        time: vec![0.0, 2.0],
        states: vec![vec![-PI / 2.0, 0.0, 0.0, 0.0], vec![PI / 2.0, 0.0, 0.0, 0.0]],
        controls: vec![vec![0.0, 0.0]; 2],
        parameters: vec![],
        state_names: p.states.iter().map(|s| s.name.clone()).collect(),
        control_names: p.controls.iter().map(|s| s.name.clone()).collect(),
        parameter_names: vec![],
    };
    let tr = transcribe(&p, Scheme::HermiteSimpson, 51, &guess).unwrap();
    let sol = tr.solve(&SolverOptions { tol: 1e-10, ..Default::default() }, &mut |_| true);
    assert!(sol.status.is_success(), "{:?}", sol.status);
    let (rows, moco_obj) = fixture();
    let rel = (sol.objective - moco_obj).abs() / moco_obj;
    println!("objective {} (Moco {moco_obj}), relative difference {rel:.2e}, {} iterations, {:.3} s", sol.objective, sol.iterations, sol.timing.total_s);
    assert!(rel < 1e-4, "objective {} vs Moco {moco_obj}", sol.objective);
    // Same points in time (mesh and midpoints): states and controls agree.
    assert_eq!(rows.len(), sol.trajectory.time.len());
    let mut worst: f64 = 0.0;
    for (i, r) in rows.iter().enumerate() {
        assert!((r[0] - sol.trajectory.time[i]).abs() < 1e-9);
        let s = &sol.trajectory.states[i];
        let u = &sol.trajectory.controls[i];
        for (a, b) in [(r[1], s[0]), (r[2], s[1]), (r[3], s[2]), (r[4], s[3])] {
            worst = worst.max((a - b).abs());
        }
        for (a, b) in [(r[5], u[0]), (r[6], u[1])] {
            worst = worst.max((a - b).abs() / 10.0);
        }
    }
    println!("largest state difference (controls /10 N m): {worst:.2e}");
    assert!(worst < 1e-3, "trajectory differs from Moco by {worst}");
}
