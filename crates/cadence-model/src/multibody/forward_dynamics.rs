//! Forward dynamics of the unconstrained tree: accelerations from generalised forces and loads.

use super::rnea::BodyLoad;
use super::solve_dense::solve_dense;
use super::tree::Multibody;
use crate::scalar::Real;

impl Multibody {
    /// Forward dynamics: `qdd` from applied generalised forces `tau` and body loads.
    pub fn forward_dynamics<T: Real>(&self, q: &[T], qd: &[T], tau: &[T], loads: &[BodyLoad<T>]) -> Vec<T> {
        let n = self.nq();
        let zero = vec![T::zero(); n];
        let bias = self.inverse_dynamics(q, qd, &zero, loads);
        let mut m = self.mass_matrix(q);
        let mut rhs: Vec<T> = (0..n).map(|i| tau[i] - bias[i]).collect();
        solve_dense(&mut m, &mut rhs);
        rhs
    }
}
