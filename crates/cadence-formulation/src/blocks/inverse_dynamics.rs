//! Inverse dynamics of one subtree of ground: the tree's share of the implicit equations of motion.

use cadence_model::ad::VectorFn;
use cadence_model::model::Model;
use cadence_model::workspace::{scatter_into, with_workspace, Workspace};
use cadence_model::Real;
use std::sync::Arc;

/// Inverse dynamics of one subtree of ground, minus the model's coordinate load (see
/// `Model::coordinate_load`) where it acts on one of `coords`.
/// Inputs: q, qdot, qddot of `coords`; outputs: one residual per coordinate. Params: `[t]`.
pub struct InverseDynamicsBlock {
    pub model: Arc<Model>,
    /// Bodies this block needs (see `Multibody::kinematics_masked`).
    pub mask: Vec<bool>,
    pub coords: Vec<usize>,
}

impl VectorFn for InverseDynamicsBlock {
    fn n_in(&self) -> usize {
        3 * self.coords.len()
    }
    /// Inverse dynamics is linear in the accelerations (`M(q) qddot + ...`).
    fn zero_second_derivative(&self, r: usize, c: usize) -> bool {
        let n = self.coords.len();
        r >= 2 * n && c >= n
    }
    fn n_out(&self) -> usize {
        self.coords.len()
    }
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let n = self.coords.len();
        let mb = &self.model.multibody;
        let nq = mb.nq();
        with_workspace(|ws: &mut Workspace<T>| {
            scatter_into(&mut ws.q, nq, &self.coords, &x[..n]);
            scatter_into(&mut ws.qd, nq, &self.coords, &x[n..2 * n]);
            scatter_into(&mut ws.qdd, nq, &self.coords, &x[2 * n..]);
            let (q, qd, qdd) = (&ws.q, &ws.qd, &ws.qdd);
            mb.kinematics_masked_into(q, qd, qdd, Some(&self.mask), &mut ws.kin);
            let tau = mb.inverse_dynamics_with(&ws.kin, &[], true);
            for (j, &c) in self.coords.iter().enumerate() {
                out[j] = tau[c];
            }
            if let Some((c, f)) = self.model.coordinate_load(T::cst(p[0]), q, qd, Some(qdd)) {
                if let Some(j) = self.coords.iter().position(|&k| k == c) {
                    // Residual = ID - applied force; the load's generalised force is negative.
                    out[j] -= f;
                }
            }
        });
    }
}
