//! The gait task's blocks: the centre of mass's forward velocity (the average-speed constraint),
//! a foot's contact force against a reference (Moco's MocoContactTrackingGoal), squared
//! deviations of variables from a reference (MocoStateTrackingGoal), and the magnitude of a
//! passive joint torque (the passive-torque term of Chen et al.'s gait cost).

use cadence_model::ad::VectorFn;
use cadence_model::force::ForceElement;
use cadence_model::model::Model;
use cadence_model::multibody::{Kinematics, Multibody};
use cadence_model::spatial::Vec3;
use cadence_model::workspace::scatter_into;
use cadence_model::Real;
use std::sync::Arc;

/// Position and velocity of the whole model's centre of mass (ground frame).
pub fn center_of_mass<T: Real>(mb: &Multibody, kin: &Kinematics<T>) -> (Vec3<T>, Vec3<T>) {
    let (mut p, mut v, mut m) = (Vec3::zero(), Vec3::zero(), 0.0);
    for (b, body) in mb.bodies.iter().enumerate() {
        if body.mass == 0.0 || b == cadence_model::multibody::GROUND {
            continue;
        }
        let c = Vec3::cst(body.com);
        p = p + mb.point_position(kin, b, &c).scale(T::cst(body.mass));
        v = v + mb.point_velocity(kin, b, &c).scale(T::cst(body.mass));
        m += body.mass;
    }
    (p.scale(T::cst(1.0 / m)), v.scale(T::cst(1.0 / m)))
}

/// The model's weight (N): total mass times |gravity| (the mass alone without gravity, as
/// Moco's contact tracking divides).
pub fn body_weight(model: &Model) -> f64 {
    let g = Vec3::<f64>::cst(model.multibody.gravity).norm();
    model.multibody.bodies.iter().map(|b| b.mass).sum::<f64>() * if g > 1e-12 { g } else { 1.0 }
}

/// `v` scaled to unit length.
pub fn unit(v: [f64; 3]) -> [f64; 3] {
    let v = Vec3::<f64>::cst(v);
    v.scale(1.0 / v.norm()).values()
}

/// The centre of mass's velocity along ground x. Inputs: q, qdot of every coordinate.
pub struct ComVelocityBlock {
    pub model: Arc<Model>,
}

impl VectorFn for ComVelocityBlock {
    fn n_in(&self) -> usize {
        2 * self.model.multibody.nq()
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let mb = &self.model.multibody;
        let n = mb.nq();
        let kin = mb.kinematics(&x[..n], &x[n..], &vec![T::zero(); n]);
        out[0] = center_of_mass(mb, &kin).1.x();
    }
}

/// How a contact-force error is projected before it is squared (MocoContactTrackingGoal's
/// `projection`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    None,
    /// Onto the unit vector.
    Vector([f64; 3]),
    /// Onto the plane with this unit normal.
    Plane([f64; 3]),
}

/// The ground reaction force on a foot: the sum over `contacts` (indices of
/// `SmoothSphereHalfSpaceForce` elements) of the force on the sphere, in ground.
pub fn foot_force<T: Real>(model: &Model, kin: &Kinematics<T>, contacts: &[usize]) -> Vec3<T> {
    let mut f = Vec3::zero();
    for &k in contacts {
        if let ForceElement::SmoothSphereHalfSpaceForce(c) = &model.forces[k] {
            // `contact` gives the force on the half-space; the sphere gets the opposite.
            f = f - c.contact(&model.multibody, kin).0;
        }
    }
    f
}

/// `|P (F - F_ref)|^2 / denominator` for one foot, `F` its contact force ([`foot_force`]) and
/// `F_ref` the params after the time (`[t, fx, fy, fz]`). Inputs: q, qdot of `coords`.
pub struct ContactTrackingBlock {
    pub model: Arc<Model>,
    pub coords: Vec<usize>,
    pub mask: Vec<bool>,
    pub contacts: Vec<usize>,
    pub projection: Projection,
    /// Moco divides by the model's weight (total mass times |gravity|).
    pub denominator: f64,
}

impl VectorFn for ContactTrackingBlock {
    fn n_in(&self) -> usize {
        2 * self.coords.len()
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let mb = &self.model.multibody;
        let (n, nq) = (self.coords.len(), mb.nq());
        let mut q = vec![T::zero(); nq];
        let mut qd = vec![T::zero(); nq];
        scatter_into(&mut q, nq, &self.coords, &x[..n]);
        scatter_into(&mut qd, nq, &self.coords, &x[n..]);
        let kin = mb.kinematics_masked(&q, &qd, &vec![T::zero(); nq], Some(&self.mask));
        let f = foot_force(&self.model, &kin, &self.contacts);
        let e = f - Vec3::cst([p[1], p[2], p[3]]);
        let e = match self.projection {
            Projection::None => e,
            Projection::Vector(u) => {
                let u = Vec3::cst(u);
                u.scale(e.dot(&u))
            }
            Projection::Plane(nrm) => {
                let nrm = Vec3::cst(nrm);
                e - nrm.scale(e.dot(&nrm))
            }
        };
        out[0] = e.dot(&e) / self.denominator;
    }
}

/// `sum_i w_i (x_i - r_i)^2`, the references `r` the params after the time.
pub struct SquaredDeviation {
    pub weights: Vec<f64>,
}

impl VectorFn for SquaredDeviation {
    fn n_in(&self) -> usize {
        self.weights.len()
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let mut s = T::zero();
        for (i, &w) in self.weights.iter().enumerate() {
            let d = x[i] - p[1 + i];
            s += d * d * w;
        }
        out[0] = s;
    }
}

/// `|T|^exponent` of one single-coordinate passive force element (an ExpressionBasedCoordinateForce
/// or a CoordinateLimitForce) at its coordinate's `q, qdot` (the block's two inputs).
pub struct PassiveTorqueBlock {
    pub model: Arc<Model>,
    pub element: usize,
    pub exponent: f64,
}

impl PassiveTorqueBlock {
    /// The coordinate element `k` of `model` acts on, for an element this block takes.
    pub fn coordinate(model: &Model, k: usize) -> Option<usize> {
        match &model.forces[k] {
            ForceElement::ExpressionBasedCoordinateForce(f) => Some(f.coordinate),
            ForceElement::CoordinateLimitForce(l) => Some(l.coordinate),
            _ => None,
        }
    }
}

impl VectorFn for PassiveTorqueBlock {
    fn n_in(&self) -> usize {
        2
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let torque = match &self.model.forces[self.element] {
            ForceElement::ExpressionBasedCoordinateForce(f) => f.expression.eval(&[x[0], x[1]]),
            ForceElement::CoordinateLimitForce(l) => l.force(x[0], x[1]),
            _ => T::zero(),
        };
        // |T|^p as (T^2)^(p/2): smooth at T = 0 for p >= 2.
        out[0] = (torque * torque).powf(0.5 * self.exponent);
    }
}
