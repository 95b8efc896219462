//! Points fixed on bodies: ground position, velocity, acceleration and Jacobian.

use super::kinematics::Kinematics;
use super::tree::{Motion, Multibody};
use crate::scalar::Real;
use crate::spatial::Vec3;

impl Multibody {
    /// Ground position of a point given in body coordinates.
    pub fn point_position<T: Real>(&self, k: &Kinematics<T>, body: usize, p: &Vec3<T>) -> Vec3<T> {
        k.pose[body].apply(p)
    }

    pub fn point_velocity<T: Real>(&self, k: &Kinematics<T>, body: usize, p: &Vec3<T>) -> Vec3<T> {
        let r = k.pose[body].rot.mul_vec(p);
        k.vel[body] + k.omega[body].cross(&r)
    }

    pub fn point_acceleration<T: Real>(&self, k: &Kinematics<T>, body: usize, p: &Vec3<T>) -> Vec3<T> {
        let r = k.pose[body].rot.mul_vec(p);
        let w = k.omega[body];
        k.acc[body] + k.alpha[body].cross(&r) + w.cross(&w.cross(&r))
    }

    /// d(point position)/dq, as `nq` columns of ground-frame vectors.
    pub fn point_jacobian<T: Real>(&self, k: &Kinematics<T>, body: usize, p: &Vec3<T>) -> Vec<Vec3<T>> {
        let x = self.point_position(k, body, p);
        let mut jac = vec![Vec3::zero(); self.nq()];
        // Walk the ancestors (as `Multibody::ancestors`, without collecting them).
        let mut b = body;
        while let Some(j) = self.body_joint[b] {
            b = self.joints[j].parent;
            for (i, ax) in self.joints[j].axes.iter().enumerate() {
                let Some(c) = ax.coordinate else { continue };
                let a = self.axis_start[j] + i;
                let u = k.axis_dir[a];
                let col = match ax.motion {
                    Motion::Rotation => u.cross(&(x - k.axis_origin[a])),
                    Motion::Translation => u,
                };
                jac[c] = jac[c] + col.scale(k.axis_slope[a]);
            }
        }
        jac
    }
}
