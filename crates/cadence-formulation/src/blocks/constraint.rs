//! Holonomic constraint blocks: the constraint at position, velocity or acceleration level, and
//! `J^T lambda` (constraint forces and defect projections). Point constraints use their
//! hand-derived rates; welds, couplers and points on lines ([`Holonomic`]) derive theirs from
//! their position error.

use cadence_model::ad::VectorFn;
use cadence_model::model::Model;
use cadence_model::multibody::Multibody;
use cadence_model::spatial::Vec3;
use cadence_model::workspace::{scatter_into, with_workspace, zeros_into, Workspace};
use cadence_model::Real;
use std::sync::Arc;

/// Which of the model's constraints a block computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConstraintRef {
    /// `model.constraints[k]`.
    Point(usize),
    /// `model.holonomic_at(k)`.
    Holonomic(usize),
}

impl ConstraintRef {
    /// Every constraint of `model`: the point constraints, then [`Model::holonomic`].
    pub fn all(model: &Model) -> Vec<ConstraintRef> {
        let points = (0..model.constraints.len()).map(ConstraintRef::Point);
        points.chain((0..model.holonomic_len()).map(ConstraintRef::Holonomic)).collect()
    }
    pub fn len(&self, model: &Model) -> usize {
        match *self {
            ConstraintRef::Point(k) => model.constraints[k].len(),
            ConstraintRef::Holonomic(k) => model.holonomic_at(k).len(),
        }
    }
    pub fn name<'m>(&self, model: &'m Model) -> &'m str {
        match *self {
            ConstraintRef::Point(k) => &model.constraints[k].name,
            ConstraintRef::Holonomic(k) => model.holonomic_at(k).name(),
        }
    }
    /// The bodies whose kinematics the constraint reads.
    pub fn bodies(&self, model: &Model) -> Vec<usize> {
        match *self {
            ConstraintRef::Point(k) => vec![model.constraints[k].body_a, model.constraints[k].body_b],
            ConstraintRef::Holonomic(k) => model.holonomic_at(k).bodies(),
        }
    }
    /// The coordinates the constraint depends on, ascending.
    pub fn coordinates(&self, model: &Model) -> Vec<usize> {
        let mb = &model.multibody;
        match *self {
            ConstraintRef::Point(_) => {
                let mut v: Vec<usize> = self.bodies(model).into_iter().flat_map(|b| mb.coordinates_moving(b)).collect();
                v.sort_unstable();
                v.dedup();
                v
            }
            ConstraintRef::Holonomic(k) => model.holonomic_at(k).coordinates(mb),
        }
    }
    /// The kinematics mask of [`ConstraintRef::bodies`].
    pub fn mask(&self, model: &Model) -> Vec<bool> {
        model.multibody.body_mask(&self.bodies(model))
    }
}

/// A holonomic constraint at position (0), velocity (1) or acceleration (2) level.
/// Inputs: q (then qdot, qddot) of `coords`; one output per constrained direction.
pub struct ConstraintBlock {
    pub model: Arc<Model>,
    /// Bodies this block needs (see `Multibody::kinematics_masked`).
    pub mask: Vec<bool>,
    pub constraint: ConstraintRef,
    pub coords: Vec<usize>,
    pub level: usize,
}

impl VectorFn for ConstraintBlock {
    fn n_in(&self) -> usize {
        (self.level + 1) * self.coords.len()
    }
    /// `phi_dot = J qdot` is linear in qdot; `phi_ddot = J qddot + Jdot qdot` is linear in
    /// qddot.
    fn zero_second_derivative(&self, r: usize, c: usize) -> bool {
        let n = self.coords.len();
        match self.level {
            1 => r >= n && c >= n,
            2 => r >= 2 * n && c >= n,
            _ => false,
        }
    }
    fn n_out(&self) -> usize {
        self.constraint.len(&self.model)
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let n = self.coords.len();
        let mb = &self.model.multibody;
        let nq = mb.nq();
        with_workspace(|ws: &mut Workspace<T>| {
            scatter_into(&mut ws.q, nq, &self.coords, &x[..n]);
            let lo = if self.level >= 1 { n..2 * n } else { 0..0 };
            scatter_into(&mut ws.qd, nq, &self.coords, &x[lo]);
            let lo = if self.level >= 2 { 2 * n..3 * n } else { 0..0 };
            scatter_into(&mut ws.qdd, nq, &self.coords, &x[lo]);
            let v = match self.constraint {
                ConstraintRef::Point(k) => {
                    mb.kinematics_masked_into(&ws.q, &ws.qd, &ws.qdd, Some(&self.mask), &mut ws.kin);
                    let (c, kin) = (&self.model.constraints[k], &ws.kin);
                    match self.level {
                        0 => c.position_error(mb, kin),
                        1 => c.velocity_error(mb, kin),
                        _ => c.acceleration_error(mb, kin),
                    }
                }
                ConstraintRef::Holonomic(k) => {
                    let h = self.model.holonomic_at(k);
                    match self.level {
                        0 => {
                            zeros_into(&mut ws.zero, nq);
                            mb.kinematics_masked_into(&ws.q, &ws.zero, &ws.zero, Some(&self.mask), &mut ws.kin);
                            h.position_error(&ws.q, &ws.kin)
                        }
                        1 => h.velocity_error(mb, &ws.q, &ws.qd),
                        _ => h.acceleration_error(mb, &ws.q, &ws.qd, &ws.qdd),
                    }
                }
            };
            out.copy_from_slice(&v);
        });
    }
}

/// `J^T lambda` of one constraint for `coords`: inputs q of `coords`, then one multiplier per
/// direction. The same block gives constraint forces (multipliers) and the defect projections
/// (slacks).
pub struct ConstraintJacobianTransposeBlock {
    pub model: Arc<Model>,
    /// Bodies this block needs (see `Multibody::kinematics_masked`).
    pub mask: Vec<bool>,
    pub constraint: ConstraintRef,
    pub coords: Vec<usize>,
}

impl VectorFn for ConstraintJacobianTransposeBlock {
    fn n_in(&self) -> usize {
        self.coords.len() + self.constraint.len(&self.model)
    }
    /// Linear in the multipliers.
    fn zero_second_derivative(&self, _r: usize, c: usize) -> bool {
        c >= self.coords.len()
    }
    fn n_out(&self) -> usize {
        self.coords.len()
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let n = self.coords.len();
        let mb = &self.model.multibody;
        let lambda = &x[n..];
        match self.constraint {
            ConstraintRef::Point(k) => self.point_forces(mb, k, x, out),
            ConstraintRef::Holonomic(k) => with_workspace(|ws: &mut Workspace<T>| {
                scatter_into(&mut ws.q, mb.nq(), &self.coords, &x[..n]);
                out.copy_from_slice(&self.model.holonomic_at(k).jacobian_transpose_product(mb, &ws.q, &self.coords, lambda));
            }),
        }
    }
}

impl ConstraintJacobianTransposeBlock {
    fn point_forces<T: Real>(&self, mb: &Multibody, k: usize, x: &[T], out: &mut [T]) {
        let n = self.coords.len();
        let nq = mb.nq();
        let c = &self.model.constraints[k];
        let (ja, jb) = with_workspace(|ws: &mut Workspace<T>| {
            scatter_into(&mut ws.q, nq, &self.coords, &x[..n]);
            zeros_into(&mut ws.zero, nq);
            mb.kinematics_masked_into(&ws.q, &ws.zero, &ws.zero, Some(&self.mask), &mut ws.kin);
            (mb.point_jacobian(&ws.kin, c.body_a, &Vec3::cst(c.point_a)), mb.point_jacobian(&ws.kin, c.body_b, &Vec3::cst(c.point_b)))
        });
        for (j, &coord) in self.coords.iter().enumerate() {
            let col = ja[coord] - jb[coord];
            let mut s = T::zero();
            for (d, dir) in c.directions.iter().enumerate() {
                s += Vec3::cst(*dir).dot(&col) * x[n + d];
            }
            out[j] = s;
        }
    }
}
