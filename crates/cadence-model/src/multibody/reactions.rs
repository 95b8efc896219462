//! Joint reaction loads: the force and moment each joint applies to its child body, as OpenSim's
//! `Joint::calcReactionOnChildExpressedInGround` reports them (at the origin of the joint's
//! frame on the child, ground axes).
//!
//! They are the wrenches of the recursive Newton-Euler backward pass
//! ([`Multibody::joint_wrenches`]): what the joint must transmit to make the child's subtree
//! move as it does under gravity and the applied loads. That includes the part along the
//! joint's own axes (what actuators and reserves on its coordinates supply), as OpenSim's does.
//! Muscles must be among the `loads` as forces on their path points
//! ([`crate::path::GeometryPath::generalized_forces`]), not as generalised forces: a muscle
//! that crosses a joint compresses it, which no torque about the joint's axes expresses.

use super::kinematics::Kinematics;
use super::rnea::BodyLoad;
use super::tree::Multibody;
use crate::scalar::Real;
use crate::spatial::Vec3;

/// The load one joint applies to its child body: `force`, and `moment` about `point`, the origin
/// of the joint's frame on the child; all in ground coordinates.
#[derive(Clone, Copy, Debug)]
pub struct JointReaction<T> {
    pub force: Vec3<T>,
    pub moment: Vec3<T>,
    pub point: Vec3<T>,
}

/// The frame a reaction is expressed in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ReactionFrame {
    Ground,
    Parent,
    /// OpenSim's JointReaction default.
    #[default]
    Child,
}

impl<T: Real> JointReaction<T> {
    /// `(force, moment)` with axes of `frame` (the point stays the child's joint frame origin).
    pub fn expressed_in(&self, mb: &Multibody, k: &Kinematics<T>, joint: usize, frame: ReactionFrame) -> (Vec3<T>, Vec3<T>) {
        let body = match frame {
            ReactionFrame::Ground => return (self.force, self.moment),
            ReactionFrame::Parent => mb.joints[joint].parent,
            ReactionFrame::Child => mb.joints[joint].child,
        };
        let rt = k.pose[body].rot.transpose();
        (rt.mul_vec(&self.force), rt.mul_vec(&self.moment))
    }
}

impl Multibody {
    /// Every joint's reaction on its child (joint order; `None` where the child's kinematics
    /// were not computed) for the accelerations of `k`, under gravity and `loads`.
    pub fn joint_reactions<T: Real>(&self, k: &Kinematics<T>, loads: &[BodyLoad<T>]) -> Vec<Option<JointReaction<T>>> {
        self.joint_wrenches(k, loads, true)
            .into_iter()
            .zip(&self.joints)
            .map(|(w, joint)| {
                let (force, n) = w?;
                let c = joint.child;
                let point = k.pose[c].apply(&Vec3::cst(joint.child_offset.pos.0));
                // `n` is about the child body's origin.
                let moment = n + (k.pose[c].pos - point).cross(&force);
                Some(JointReaction { force, moment, point })
            })
            .collect()
    }
}
