//! Holonomic constraints other than [`crate::multibody::PointConstraint`]: OpenSim's
//! `WeldConstraint` (two frames held together) and `CoordinateCouplerConstraint` (one coordinate
//! a function of others). Each gives its position error, generic over [`Real`], so that its
//! Jacobian and bias come from dual numbers like every other block.

use crate::function::Function1;
use crate::multibody::{Kinematics, Multibody};
use crate::scalar::Real;
use crate::spatial::Transform;

/// OpenSim `WeldConstraint`: frame 1 (on body 1) coincides with frame 2 (on body 2).
#[derive(Clone, Debug, PartialEq)]
pub struct WeldConstraint {
    pub name: String,
    pub body1: usize,
    pub frame1: Transform<f64>,
    pub body2: usize,
    pub frame2: Transform<f64>,
}

impl WeldConstraint {
    /// Six errors, in ground: the position of frame 1's origin minus frame 2's, then the
    /// rotation error `vee(R1 R2^T - R2 R1^T) / 2` (zero when the frames are aligned; equal to
    /// the small rotation angle vector near alignment).
    pub fn position_error<T: Real>(&self, kin: &Kinematics<T>) -> [T; 6] {
        let f1 = kin.pose[self.body1].compose(&Transform::lift(&self.frame1));
        let f2 = kin.pose[self.body2].compose(&Transform::lift(&self.frame2));
        let dp = f1.pos - f2.pos;
        let m = f1.rot.mul_mat(&f2.rot.transpose());
        let half = T::cst(0.5);
        [
            dp.0[0],
            dp.0[1],
            dp.0[2],
            (m.0[2][1] - m.0[1][2]) * half,
            (m.0[0][2] - m.0[2][0]) * half,
            (m.0[1][0] - m.0[0][1]) * half,
        ]
    }
    pub fn validate(&self, mb: &Multibody) -> Result<(), String> {
        let nb = mb.bodies.len();
        if self.body1 >= nb || self.body2 >= nb {
            return Err(format!("weld constraint '{}' refers to a body that does not exist", self.name));
        }
        Ok(())
    }
}

/// OpenSim `CoordinateCouplerConstraint`: `q[dependent] = scale_factor * f(q[independent])`.
/// Only functions of one independent coordinate are represented.
#[derive(Clone, Debug, PartialEq)]
pub struct CoordinateCoupler {
    pub name: String,
    pub dependent: usize,
    pub independent: usize,
    pub function: Function1,
    pub scale_factor: f64,
}

impl CoordinateCoupler {
    /// `q_dep - scale * f(q_indep)`.
    pub fn position_error<T: Real>(&self, q: &[T]) -> T {
        q[self.dependent] - self.function.value(q[self.independent]) * self.scale_factor
    }
    /// The dependent coordinate that satisfies the constraint.
    pub fn dependent_value<T: Real>(&self, q: &[T]) -> T {
        self.function.value(q[self.independent]) * self.scale_factor
    }
    pub fn validate(&self, mb: &Multibody) -> Result<(), String> {
        let nq = mb.nq();
        if self.dependent >= nq || self.independent >= nq {
            return Err(format!("coordinate coupler '{}' refers to a coordinate that does not exist", self.name));
        }
        if self.dependent == self.independent {
            return Err(format!("coordinate coupler '{}' couples a coordinate to itself", self.name));
        }
        Ok(())
    }
}
