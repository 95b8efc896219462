//! Convenience constructors for the standard joints.

use super::tree::{Coordinate, Joint, JointAxis, JointKind, Motion};
use crate::function::Function1;
use crate::spatial::Transform;

pub fn coord(name: &str, motion: Motion, range: [f64; 2], default_value: f64) -> Coordinate {
    Coordinate {
        name: name.to_string(),
        motion,
        range,
        default_value,
        default_speed: 0.0,
        locked: false,
        clamped: false,
        joint: 0,
    }
}

fn axis(motion: Motion, axis: [f64; 3], coordinate: usize) -> JointAxis {
    JointAxis { motion, axis, coordinate: Some(coordinate), function: Function1::identity() }
}

fn joint(name: &str, kind: JointKind, parent: usize, po: Transform<f64>, co: Transform<f64>, axes: Vec<JointAxis>) -> Joint {
    Joint { name: name.to_string(), kind, parent, child: 0, parent_offset: po, child_offset: co, axes, child_in_frame: Transform::identity() }
}

/// Rotation about the joint frame's z axis; `first` is the global index its coordinate gets.
pub fn pin(name: &str, parent: usize, po: Transform<f64>, co: Transform<f64>, first: usize) -> Joint {
    joint(name, JointKind::Pin, parent, po, co, vec![axis(Motion::Rotation, [0.0, 0.0, 1.0], first)])
}

/// Translation along the joint frame's x axis.
pub fn slider(name: &str, parent: usize, po: Transform<f64>, co: Transform<f64>, first: usize) -> Joint {
    joint(name, JointKind::Slider, parent, po, co, vec![axis(Motion::Translation, [1.0, 0.0, 0.0], first)])
}

/// Rotation about z, then translations along x and y (OpenSim PlanarJoint coordinate order).
pub fn planar(name: &str, parent: usize, po: Transform<f64>, co: Transform<f64>, first: usize) -> Joint {
    // Translations are along the parent joint frame's axes, so they come first in the chain.
    joint(
        name,
        JointKind::Planar,
        parent,
        po,
        co,
        vec![
            axis(Motion::Translation, [1.0, 0.0, 0.0], first + 1),
            axis(Motion::Translation, [0.0, 1.0, 0.0], first + 2),
            axis(Motion::Rotation, [0.0, 0.0, 1.0], first),
        ],
    )
}

pub fn weld(name: &str, parent: usize, po: Transform<f64>, co: Transform<f64>) -> Joint {
    joint(name, JointKind::Weld, parent, po, co, vec![])
}

/// Body-fixed X-Y-Z rotations (coordinates first..first+2).
pub fn ball(name: &str, parent: usize, po: Transform<f64>, co: Transform<f64>, first: usize) -> Joint {
    joint(
        name,
        JointKind::Ball,
        parent,
        po,
        co,
        vec![
            axis(Motion::Rotation, [1.0, 0.0, 0.0], first),
            axis(Motion::Rotation, [0.0, 1.0, 0.0], first + 1),
            axis(Motion::Rotation, [0.0, 0.0, 1.0], first + 2),
        ],
    )
}

/// Body-fixed X then Y rotation.
pub fn universal(name: &str, parent: usize, po: Transform<f64>, co: Transform<f64>, first: usize) -> Joint {
    joint(
        name,
        JointKind::Universal,
        parent,
        po,
        co,
        vec![axis(Motion::Rotation, [1.0, 0.0, 0.0], first), axis(Motion::Rotation, [0.0, 1.0, 0.0], first + 1)],
    )
}

/// Three translations in the parent joint frame, then body-fixed X-Y-Z rotations; coordinates
/// are ordered rx, ry, rz, tx, ty, tz as in OpenSim's FreeJoint.
pub fn free(name: &str, parent: usize, po: Transform<f64>, co: Transform<f64>, first: usize) -> Joint {
    joint(
        name,
        JointKind::Free,
        parent,
        po,
        co,
        vec![
            axis(Motion::Translation, [1.0, 0.0, 0.0], first + 3),
            axis(Motion::Translation, [0.0, 1.0, 0.0], first + 4),
            axis(Motion::Translation, [0.0, 0.0, 1.0], first + 5),
            axis(Motion::Rotation, [1.0, 0.0, 0.0], first),
            axis(Motion::Rotation, [0.0, 1.0, 0.0], first + 1),
            axis(Motion::Rotation, [0.0, 0.0, 1.0], first + 2),
        ],
    )
}
