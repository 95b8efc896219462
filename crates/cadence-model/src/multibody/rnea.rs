//! Inverse dynamics by the recursive Newton-Euler algorithm: the generalised forces that produce
//! given accelerations under gravity and applied body loads.

use super::kinematics::Kinematics;
use super::tree::{Motion, Multibody, GROUND};
use crate::scalar::Real;
use crate::spatial::{Mat3, Vec3};

/// A force and torque applied to a body, both in ground coordinates; the force acts at `point`
/// (a ground-frame position on the body).
#[derive(Clone, Copy, Debug)]
pub struct BodyLoad<T> {
    pub body: usize,
    pub point: Vec3<T>,
    pub force: Vec3<T>,
    pub torque: Vec3<T>,
}

impl Multibody {
    /// Inverse dynamics: the generalised forces needed to produce `qdd`, given the loads applied
    /// to the bodies (gravity is included here; do not pass it as a load).
    /// `tau = M(q) qdd + C(q, qd) - G(q) - J^T loads`.
    pub fn inverse_dynamics<T: Real>(
        &self,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        loads: &[BodyLoad<T>],
    ) -> Vec<T> {
        let k = self.kinematics(q, qd, qdd);
        self.inverse_dynamics_with(&k, loads, true)
    }

    /// Inverse dynamics from precomputed kinematics; `with_gravity` false gives pure inertia.
    pub fn inverse_dynamics_with<T: Real>(&self, k: &Kinematics<T>, loads: &[BodyLoad<T>], with_gravity: bool) -> Vec<T> {
        let wrenches = self.joint_wrenches(k, loads, with_gravity);
        let mut tau = vec![T::zero(); self.nq()];
        for (j, joint) in self.joints.iter().enumerate() {
            let Some((f, n)) = wrenches[j] else { continue };
            let oc = k.pose[joint.child].pos;
            for (i, ax) in joint.axes.iter().enumerate() {
                let Some(coord) = ax.coordinate else { continue };
                let a = self.axis_start[j] + i;
                let u = k.axis_dir[a];
                let t_axis = match ax.motion {
                    Motion::Rotation => u.dot(&(n + (oc - k.axis_origin[a]).cross(&f))),
                    Motion::Translation => u.dot(&f),
                };
                tau[coord] += t_axis * k.axis_slope[a];
            }
        }
        tau
    }

    /// Per joint, the wrench it must transmit to its child's subtree for the accelerations of
    /// `k` under gravity (if `with_gravity`) and `loads`: (force, moment about the child body's
    /// origin), ground axes; `None` for a joint whose child was not computed. The backward pass
    /// of the recursive Newton-Euler algorithm, from the leaves to the root.
    pub fn joint_wrenches<T: Real>(&self, k: &Kinematics<T>, loads: &[BodyLoad<T>], with_gravity: bool) -> Vec<Option<(Vec3<T>, Vec3<T>)>> {
        self.transmitted(k, loads, true, with_gravity)
    }

    /// The part of [`Multibody::joint_wrenches`] that `loads` alone make (no inertia, no
    /// gravity): per joint, minus the loads on its child's subtree. Wrenches are linear in the
    /// loads, so a reaction is the motion's part plus each load's.
    pub fn load_wrenches<T: Real>(&self, k: &Kinematics<T>, loads: &[BodyLoad<T>]) -> Vec<Option<(Vec3<T>, Vec3<T>)>> {
        self.transmitted(k, loads, false, false)
    }

    fn transmitted<T: Real>(&self, k: &Kinematics<T>, loads: &[BodyLoad<T>], inertia: bool, with_gravity: bool) -> Vec<Option<(Vec3<T>, Vec3<T>)>> {
        let nb = self.bodies.len();
        let g = if with_gravity { Vec3::cst(self.gravity) } else { Vec3::zero() };
        // Wrench each body's joint must carry, as (force, moment about the body origin), ground frame.
        let mut force = vec![Vec3::<T>::zero(); nb];
        let mut moment = vec![Vec3::<T>::zero(); nb];
        for b in 1..nb {
            let body = &self.bodies[b];
            if !inertia || !k.active[b] || body.mass == 0.0 && body.inertia.iter().all(|v| *v == 0.0) {
                continue;
            }
            let rot = k.pose[b].rot;
            let r = rot.mul_vec(&Vec3::cst(body.com));
            let w = k.omega[b];
            let a_com = k.acc[b] + k.alpha[b].cross(&r) + w.cross(&w.cross(&r));
            let f = (a_com - g).scale(T::cst(body.mass));
            // World inertia: R I R^T.
            let ib = Mat3::cst(body.inertia_matrix());
            let iw = rot.mul_mat(&ib).mul_mat(&rot.transpose());
            let n_com = iw.mul_vec(&k.alpha[b]) + w.cross(&iw.mul_vec(&w));
            force[b] = f;
            moment[b] = n_com + r.cross(&f);
        }
        for l in loads {
            if l.body == GROUND || !k.active[l.body] {
                continue;
            }
            let r = l.point - k.pose[l.body].pos;
            force[l.body] = force[l.body] - l.force;
            moment[l.body] = moment[l.body] - l.torque - r.cross(&l.force);
        }
        let mut out = vec![None; self.joints.len()];
        for (j, joint) in self.joints.iter().enumerate().rev() {
            let c = joint.child;
            if !k.active[c] {
                continue;
            }
            let (f, n) = (force[c], moment[c]);
            out[j] = Some((f, n));
            let p = joint.parent;
            if p != GROUND {
                let d = k.pose[c].pos - k.pose[p].pos;
                force[p] = force[p] + f;
                moment[p] = moment[p] + n + d.cross(&f);
            }
        }
        out
    }
}
