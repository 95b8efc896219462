//! The joint-space mass matrix.

use super::tree::Multibody;
use crate::scalar::Real;

impl Multibody {
    /// Mass matrix, row-major `nq x nq`, from inverse dynamics with unit accelerations.
    pub fn mass_matrix<T: Real>(&self, q: &[T]) -> Vec<Vec<T>> {
        let n = self.nq();
        let zero = vec![T::zero(); n];
        let mut m = vec![vec![T::zero(); n]; n];
        let mut e = vec![T::zero(); n];
        for c in 0..n {
            e[c] = T::one();
            let k = self.kinematics(q, &zero, &e);
            let col = self.inverse_dynamics_with(&k, &[], false);
            for r in 0..n {
                m[r][c] = col[r];
            }
            e[c] = T::zero();
        }
        m
    }
}
