//! Models shared by the integration tests.
#![allow(dead_code)]

use cadence_model::multibody::{joints, Body, Motion, Multibody, GROUND};
use cadence_model::spatial::Transform;

/// A 3-D two-body chain: a ball joint (rx, ry, rz) at (0, 1, 0), then an offset, tilted pin
/// (coordinate 3). Bodies: 1 = upper, 2 = lower.
pub fn ball_pin_chain() -> Multibody {
    let mut mb = Multibody::new([0.0, -9.81, 0.0]);
    let id = Transform::identity();
    let b1 = mb
        .add_body(
            Body::new("upper", 3.0, [0.0, -0.2, 0.0], [0.05, 0.01, 0.05, 0.0, 0.0, 0.0]),
            joints::ball("hip", GROUND, Transform::from_xyz([0.0, 1.0, 0.0], [0.0; 3]), id, 0),
            vec![
                joints::coord("rx", Motion::Rotation, [-3.0, 3.0], 0.0),
                joints::coord("ry", Motion::Rotation, [-3.0, 3.0], 0.0),
                joints::coord("rz", Motion::Rotation, [-3.0, 3.0], 0.0),
            ],
        )
        .unwrap();
    mb.add_body(
        Body::new("lower", 2.0, [0.0, -0.2, 0.0], [0.03, 0.01, 0.03, 0.0, 0.0, 0.0]),
        joints::pin("knee", b1, Transform::from_xyz([0.0, -0.4, 0.0], [0.1, 0.2, 0.0]), id, 3),
        vec![joints::coord("knee", Motion::Rotation, [-3.0, 3.0], 0.0)],
    )
    .unwrap();
    mb
}
