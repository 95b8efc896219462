//! Holonomic point constraints: a point on one body held to a point on another along given
//! directions; their errors, Jacobian rows and constraint forces.

use super::kinematics::Kinematics;
use super::rnea::BodyLoad;
use super::tree::Multibody;
use crate::scalar::Real;
use crate::spatial::Vec3;

/// A point fixed on body A coincides with a point fixed on body B along the given ground
/// directions (for a planar model, x and y only, so that the constraint set is not redundant).
#[derive(Clone, Debug)]
pub struct PointConstraint {
    pub name: String,
    pub body_a: usize,
    pub point_a: [f64; 3],
    pub body_b: usize,
    pub point_b: [f64; 3],
    pub directions: Vec<[f64; 3]>,
}

impl PointConstraint {
    pub fn len(&self) -> usize {
        self.directions.len()
    }
    pub fn is_empty(&self) -> bool {
        self.directions.is_empty()
    }
    /// Position error `d . (p_A - p_B)` per direction.
    pub fn position_error<T: Real>(&self, mb: &Multibody, k: &Kinematics<T>) -> Vec<T> {
        let e = mb.point_position(k, self.body_a, &Vec3::cst(self.point_a))
            - mb.point_position(k, self.body_b, &Vec3::cst(self.point_b));
        self.directions.iter().map(|d| Vec3::cst(*d).dot(&e)).collect()
    }
    pub fn velocity_error<T: Real>(&self, mb: &Multibody, k: &Kinematics<T>) -> Vec<T> {
        let e = mb.point_velocity(k, self.body_a, &Vec3::cst(self.point_a))
            - mb.point_velocity(k, self.body_b, &Vec3::cst(self.point_b));
        self.directions.iter().map(|d| Vec3::cst(*d).dot(&e)).collect()
    }
    pub fn acceleration_error<T: Real>(&self, mb: &Multibody, k: &Kinematics<T>) -> Vec<T> {
        let e = mb.point_acceleration(k, self.body_a, &Vec3::cst(self.point_a))
            - mb.point_acceleration(k, self.body_b, &Vec3::cst(self.point_b));
        self.directions.iter().map(|d| Vec3::cst(*d).dot(&e)).collect()
    }
    /// Jacobian rows (one per direction) and `Jdot qd` (acceleration error at zero qdd), given
    /// kinematics computed with `qdd = 0`.
    pub fn jacobian_and_bias<T: Real>(&self, mb: &Multibody, k0: &Kinematics<T>) -> (Vec<Vec<T>>, Vec<T>) {
        let ja = mb.point_jacobian(k0, self.body_a, &Vec3::cst(self.point_a));
        let jb = mb.point_jacobian(k0, self.body_b, &Vec3::cst(self.point_b));
        let rows = self
            .directions
            .iter()
            .map(|d| {
                let d = Vec3::cst(*d);
                (0..mb.nq()).map(|c| d.dot(&(ja[c] - jb[c]))).collect()
            })
            .collect();
        (rows, self.acceleration_error(mb, k0))
    }
    /// The constraint's forces as body loads: `lambda` along each direction pushes body A and
    /// pulls body B equally.
    pub fn loads<T: Real>(&self, mb: &Multibody, k: &Kinematics<T>, lambda: &[T]) -> [BodyLoad<T>; 2] {
        let mut f = Vec3::zero();
        for (d, l) in self.directions.iter().zip(lambda) {
            f = f + Vec3::cst(*d).scale(*l);
        }
        let pa = mb.point_position(k, self.body_a, &Vec3::cst(self.point_a));
        let pb = mb.point_position(k, self.body_b, &Vec3::cst(self.point_b));
        [
            BodyLoad { body: self.body_a, point: pa, force: f, torque: Vec3::zero() },
            BodyLoad { body: self.body_b, point: pb, force: -f, torque: Vec3::zero() },
        ]
    }
}
