//! Multibody checks: analytic double pendulum, ID/FD round trip, constraints, energy.
use cadence_model::multibody::{joints, Body, Motion, Multibody, PointConstraint, GROUND};
use cadence_model::spatial::Transform;

fn double_pendulum(l1: f64, l2: f64, m1: f64, m2: f64) -> Multibody {
    let mut mb = Multibody::new([0.0, -9.81, 0.0]);
    let id = Transform::identity();
    let c0 = joints::coord("q1", Motion::Rotation, [-10.0, 10.0], 0.0);
    // rod mass at the tip (point masses with tiny inertia)
    let b1 = mb
        .add_body(Body::new("link1", m1, [l1, 0.0, 0.0], [0.0; 6]), joints::pin("j1", GROUND, id, id, 0), vec![c0])
        .unwrap();
    let c1 = joints::coord("q2", Motion::Rotation, [-10.0, 10.0], 0.0);
    let po = Transform::from_xyz([l1, 0.0, 0.0], [0.0; 3]);
    mb.add_body(Body::new("link2", m2, [l2, 0.0, 0.0], [0.0; 6]), joints::pin("j2", b1, po, id, 1), vec![c1]).unwrap();
    mb
}

#[test]
fn double_pendulum_mass_matrix_and_gravity_match_analytic() {
    let (l1, l2, m1, m2) = (0.7, 0.5, 1.3, 0.9);
    let mb = double_pendulum(l1, l2, m1, m2);
    let q = [0.4, -0.9];
    let m = mb.mass_matrix(&q);
    let c2 = q[1].cos();
    let m11 = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * m2 * l1 * l2 * c2;
    let m12 = m2 * l2 * l2 + m2 * l1 * l2 * c2;
    let m22 = m2 * l2 * l2;
    assert!((m[0][0] - m11).abs() < 1e-12 && (m[0][1] - m12).abs() < 1e-12 && (m[1][0] - m12).abs() < 1e-12);
    assert!((m[1][1] - m22).abs() < 1e-12);
    // gravity torque: tau = dV/dq with V = g (m1 l1 sin q1 + m2 (l1 sin q1 + l2 sin(q1+q2)))
    let tau = mb.inverse_dynamics(&q, &[0.0, 0.0], &[0.0, 0.0], &[]);
    let g = 9.81;
    let t1 = g * ((m1 + m2) * l1 * q[0].cos() + m2 * l2 * (q[0] + q[1]).cos());
    let t2 = g * m2 * l2 * (q[0] + q[1]).cos();
    assert!((tau[0] - t1).abs() < 1e-12 && (tau[1] - t2).abs() < 1e-12, "{tau:?}");
    // Coriolis: h = -m2 l1 l2 sin q2
    let qd = [1.1, -0.7];
    let tau_v = mb.inverse_dynamics(&q, &qd, &[0.0, 0.0], &[]);
    let h = -m2 * l1 * l2 * q[1].sin();
    let c1 = h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]);
    let c2v = -h * qd[0] * qd[0];
    assert!((tau_v[0] - t1 - c1).abs() < 1e-12 && (tau_v[1] - t2 - c2v).abs() < 1e-12);
}

#[test]
fn planar_slider_chain_round_trip() {
    // planar base, pin, slider: ID(FD(tau)) == tau
    let mut mb = Multibody::new([0.0, -9.81, 0.0]);
    let id = Transform::identity();
    let coords = vec![
        joints::coord("rz", Motion::Rotation, [-5.0, 5.0], 0.0),
        joints::coord("tx", Motion::Translation, [-5.0, 5.0], 0.0),
        joints::coord("ty", Motion::Translation, [-5.0, 5.0], 0.0),
    ];
    let b1 = mb
        .add_body(Body::new("base", 2.0, [0.1, 0.05, 0.0], [0.1, 0.2, 0.3, 0.01, 0.0, 0.0]), joints::planar("p", GROUND, id, id, 0), coords)
        .unwrap();
    let po = Transform::from_xyz([0.3, 0.1, 0.0], [0.0, 0.0, 0.4]);
    let b2 = mb
        .add_body(Body::new("arm", 1.0, [0.2, 0.0, 0.0], [0.01, 0.02, 0.03, 0.0, 0.0, 0.0]), joints::pin("pin", b1, po, id, 3), vec![joints::coord("a", Motion::Rotation, [-5.0, 5.0], 0.0)])
        .unwrap();
    let co = Transform::from_xyz([0.05, 0.0, 0.0], [0.0, 0.3, 0.0]);
    mb.add_body(Body::new("slide", 0.5, [0.0, 0.1, 0.02], [0.01, 0.01, 0.01, 0.0, 0.001, 0.0]), joints::slider("s", b2, id, co, 4), vec![joints::coord("d", Motion::Translation, [-5.0, 5.0], 0.0)])
        .unwrap();
    let q = [0.3, 0.1, -0.2, 0.7, 0.15];
    let qd = [0.5, -0.3, 0.2, 1.5, -0.4];
    let tau = [1.0, -2.0, 3.0, 0.5, -0.2];
    let qdd = mb.forward_dynamics(&q, &qd, &tau, &[]);
    let back = mb.inverse_dynamics(&q, &qd, &qdd, &[]);
    for i in 0..5 {
        assert!((back[i] - tau[i]).abs() < 1e-9, "{back:?} vs {tau:?}");
    }
}

#[test]
fn constrained_four_bar_keeps_constraint_acceleration_zero() {
    // Double pendulum whose tip is pinned to a ground point: a closed chain.
    let mb = double_pendulum(1.0, 1.0, 1.0, 1.0);
    let c = PointConstraint {
        name: "tip".into(),
        body_a: 2,
        point_a: [1.0, 0.0, 0.0],
        body_b: GROUND,
        point_b: [1.2, -1.0, 0.0],
        directions: vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
    };
    // A configuration roughly near the constraint (only accelerations are checked).
    let q = [-0.3, -0.9];
    let qd = [0.2, -0.1];
    let (qdd, lambda) = mb.forward_dynamics_constrained(&q, &qd, &[0.0, 0.0], &[], &[c.clone()], &[]);
    let k = mb.kinematics(&q, &qd, &qdd);
    let acc = c.acceleration_error(&mb, &k);
    assert!(acc[0].abs() < 1e-10 && acc[1].abs() < 1e-10);
    // ID with the constraint loads returns zero applied torque.
    let loads = c.loads(&mb, &k, &lambda);
    let tau = mb.inverse_dynamics(&q, &qd, &qdd, &loads);
    assert!(tau[0].abs() < 1e-9 && tau[1].abs() < 1e-9, "{tau:?}");
}
