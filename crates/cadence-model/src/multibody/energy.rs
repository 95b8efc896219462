//! Mechanical energy of the tree: kinetic plus gravitational potential.

use super::tree::Multibody;
use crate::scalar::Real;
use crate::spatial::{Mat3, Vec3};

impl Multibody {
    /// Kinetic plus gravitational potential energy.
    pub fn energy<T: Real>(&self, q: &[T], qd: &[T]) -> T {
        let zero = vec![T::zero(); self.nq()];
        let k = self.kinematics(q, qd, &zero);
        let g = Vec3::cst(self.gravity);
        let mut e = T::zero();
        for (b, body) in self.bodies.iter().enumerate().skip(1) {
            let rot = k.pose[b].rot;
            let r = rot.mul_vec(&Vec3::cst(body.com));
            let vc = k.vel[b] + k.omega[b].cross(&r);
            let w_body = rot.tmul_vec(&k.omega[b]);
            let ib = Mat3::cst(body.inertia_matrix());
            e += vc.dot(&vc) * (0.5 * body.mass) + w_body.dot(&ib.mul_vec(&w_body)) * 0.5;
            e -= g.dot(&(k.pose[b].pos + r)) * body.mass;
        }
        e
    }
}
