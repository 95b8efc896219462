//! Forward dynamics under holonomic constraints: accelerations and Lagrange multipliers from one
//! dense KKT solve.

use super::point_constraint::PointConstraint;
use crate::constraint::Holonomic;
use super::rnea::BodyLoad;
use super::solve_dense::solve_dense;
use super::tree::Multibody;
use crate::scalar::Real;

impl Multibody {
    /// Forward dynamics with holonomic constraints (Lagrange multipliers): returns
    /// `(qdd, lambda)`. `lambda` holds the point constraints' forces on body A along their
    /// directions, then the multipliers of the welds, couplers and points on lines in the order
    /// given, each pushing along its position error's gradient (`M qdd = tau - bias + J^T lambda`).
    pub fn forward_dynamics_constrained<T: Real>(
        &self,
        q: &[T],
        qd: &[T],
        tau: &[T],
        loads: &[BodyLoad<T>],
        constraints: &[PointConstraint],
        holonomic: &[Holonomic],
    ) -> (Vec<T>, Vec<T>) {
        let n = self.nq();
        let zero = vec![T::zero(); n];
        let k0 = self.kinematics(q, qd, &zero);
        let bias = self.inverse_dynamics_with(&k0, loads, true);
        let mass = self.mass_matrix(q);
        // Rows of the constraint Jacobian and the velocity-product terms.
        let mut jrows: Vec<Vec<T>> = vec![];
        let mut jdot_qd: Vec<T> = vec![];
        for c in constraints {
            let (rows, acc) = c.jacobian_and_bias(self, &k0);
            jrows.extend(rows);
            jdot_qd.extend(acc);
        }
        for h in holonomic {
            jrows.extend(h.jacobian(self, q));
            jdot_qd.extend(h.acceleration_error(self, q, qd, &zero));
        }
        let m = jrows.len();
        let dim = n + m;
        let mut kkt = vec![vec![T::zero(); dim]; dim];
        let mut rhs = vec![T::zero(); dim];
        for i in 0..n {
            kkt[i][..n].copy_from_slice(&mass[i]);
            rhs[i] = tau[i] - bias[i];
        }
        for (r, row) in jrows.iter().enumerate() {
            for i in 0..n {
                // M qdd - J^T lambda = tau - bias, J qdd = -Jdot qd
                kkt[i][n + r] = -row[i];
                kkt[n + r][i] = row[i];
            }
            rhs[n + r] = -jdot_qd[r];
        }
        solve_dense(&mut kkt, &mut rhs);
        let lambda = rhs.split_off(n);
        (rhs, lambda)
    }
}
