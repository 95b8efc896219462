//! The generalised forces of one passive force element of the model.

use super::scatter;
use cadence_model::ad::VectorFn;
use cadence_model::model::Model;
use cadence_model::Real;
use std::sync::Arc;

/// The generalised forces of one passive force element of the model (a spring, a prescribed
/// force, a coordinate limit force, contact): inputs q and qdot of `coords`, outputs the applied
/// generalised force on each, `Q = J^T loads + direct generalised forces`. Params: `[t]`.
pub struct PassiveForceBlock {
    pub model: Arc<Model>,
    pub mask: Vec<bool>,
    pub element: usize,
    pub coords: Vec<usize>,
}

impl VectorFn for PassiveForceBlock {
    fn n_in(&self) -> usize {
        2 * self.coords.len()
    }
    fn n_out(&self) -> usize {
        self.coords.len()
    }
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let n = self.coords.len();
        let mb = &self.model.multibody;
        let nq = mb.nq();
        let q = scatter(nq, &self.coords, &x[..n]);
        let qd = scatter(nq, &self.coords, &x[n..]);
        let zero = vec![T::zero(); nq];
        let kin = mb.kinematics_masked(&q, &qd, &zero, Some(&self.mask));
        let applied = self.model.forces[self.element].apply(mb, &kin, &q, &qd, T::cst(p[0]), T::zero());
        // J^T loads (point Jacobians of this kinematics) plus the direct generalised forces.
        let mut tau = vec![T::zero(); nq];
        applied.add_generalized(mb, &kin, &mut tau);
        for (j, &c) in self.coords.iter().enumerate() {
            out[j] = tau[c];
        }
    }
}
