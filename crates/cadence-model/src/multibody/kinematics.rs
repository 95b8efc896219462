//! Forward kinematics: pose, velocity and acceleration of every body frame (or of the bodies a
//! mask selects), and the world axes of the joints that the other algorithms read.

use super::tree::{Motion, Multibody, GROUND};
use crate::scalar::Real;
use crate::spatial::{Transform, Vec3};

/// Positions, velocities and accelerations of every body frame, in ground coordinates.
#[derive(Clone, Debug)]
pub struct Kinematics<T> {
    pub pose: Vec<Transform<T>>,
    /// Angular velocity.
    pub omega: Vec<Vec3<T>>,
    /// Velocity of the body-frame origin.
    pub vel: Vec<Vec3<T>>,
    pub alpha: Vec<Vec3<T>>,
    pub acc: Vec<Vec3<T>>,
    /// Per joint axis (flattened in joint order): world direction and a point on the axis.
    pub(super) axis_dir: Vec<Vec3<T>>,
    pub(super) axis_origin: Vec<Vec3<T>>,
    /// Per joint axis: d theta / d q of its coordinate.
    pub(super) axis_slope: Vec<T>,
    /// Bodies whose kinematics were computed (the others are left at zero).
    pub active: Vec<bool>,
}

impl Multibody {
    /// Kinematics of all bodies. `qdd` may be all zeros to get velocity-product accelerations.
    pub fn kinematics<T: Real>(&self, q: &[T], qd: &[T], qdd: &[T]) -> Kinematics<T> {
        self.kinematics_masked(q, qd, qdd, None)
    }

    /// Bodies in `bodies` and all their ancestors: the mask to compute only what they need.
    pub fn body_mask(&self, bodies: &[usize]) -> Vec<bool> {
        let mut m = vec![false; self.bodies.len()];
        m[GROUND] = true;
        for &b in bodies {
            for a in self.ancestors(b) {
                m[a] = true;
            }
        }
        m
    }

    /// Bodies moved by any of `coords`, with their ancestors.
    pub fn coordinate_mask(&self, coords: &[usize]) -> Vec<bool> {
        let moved: Vec<usize> = (1..self.bodies.len())
            .filter(|&b| self.coordinates_moving(b).iter().any(|c| coords.contains(c)))
            .collect();
        self.body_mask(&moved)
    }

    /// Kinematics of the bodies where `mask` is true (every body when `None`); the others stay
    /// at zero and are skipped by [`Multibody::inverse_dynamics_with`]. Blocks that only read a
    /// few bodies use this to avoid computing the whole tree.
    pub fn kinematics_masked<T: Real>(&self, q: &[T], qd: &[T], qdd: &[T], mask: Option<&[bool]>) -> Kinematics<T> {
        let mut k = Kinematics::empty();
        self.kinematics_masked_into(q, qd, qdd, mask, &mut k);
        k
    }

    /// [`Multibody::kinematics_masked`] into `k`, reusing its buffers (a workspace, see
    /// [`crate::workspace`]): `k` is reset to the state a fresh computation starts from, so the
    /// result is the same to the bit.
    pub fn kinematics_masked_into<T: Real>(&self, q: &[T], qd: &[T], qdd: &[T], mask: Option<&[bool]>, k: &mut Kinematics<T>) {
        let nb = self.bodies.len();
        let naxes = *self.axis_start.last().unwrap();
        refill(&mut k.pose, nb, Transform::identity());
        for v in [&mut k.omega, &mut k.vel, &mut k.alpha, &mut k.acc] {
            refill(v, nb, Vec3::zero());
        }
        refill(&mut k.axis_dir, naxes, Vec3::zero());
        refill(&mut k.axis_origin, naxes, Vec3::zero());
        refill(&mut k.axis_slope, naxes, T::zero());
        k.active.clear();
        match mask {
            Some(m) => k.active.extend_from_slice(m),
            None => k.active.resize(nb, true),
        }
        for (j, joint) in self.joints.iter().enumerate() {
            if !k.active[joint.child] {
                continue;
            }
            let p = joint.parent;
            // Joint frame on the parent.
            let mut frame = k.pose[p].compose_const(&joint.parent_offset);
            let (mut w, mut al) = (k.omega[p], k.alpha[p]);
            let r0 = frame.pos - k.pose[p].pos;
            let mut v = k.vel[p] + w.cross(&r0);
            let mut a = k.acc[p] + al.cross(&r0) + w.cross(&w.cross(&r0));
            for (i, ax) in joint.axes.iter().enumerate() {
                let (th, th_d, th_dd, slope) = match ax.coordinate {
                    Some(c) => {
                        let (f0, f1, f2) = ax.function.eval(q[c]);
                        (f0, f1 * qd[c], f2 * qd[c] * qd[c] + f1 * qdd[c], f1)
                    }
                    None => (ax.function.value(T::zero()), T::zero(), T::zero(), T::zero()),
                };
                let u = frame.rot.mul_vec(&Vec3::cst(ax.axis));
                let a_idx = self.axis_start[j] + i;
                k.axis_dir[a_idx] = u;
                k.axis_origin[a_idx] = frame.pos;
                k.axis_slope[a_idx] = slope;
                match ax.motion {
                    Motion::Rotation => {
                        frame.rot = frame.rot.rotate_about(ax.axis, th);
                        al = al + u.scale(th_dd) + w.cross(&u.scale(th_d));
                        w = w + u.scale(th_d);
                    }
                    Motion::Translation => {
                        let d = u.scale(th);
                        frame.pos = frame.pos + d;
                        // u rotates with the frame: d/dt (u th) = w x u th + u th_d.
                        let ud = u.scale(th_d);
                        v = v + w.cross(&d) + ud;
                        a = a + al.cross(&d) + w.cross(&w.cross(&d)) + w.cross(&ud).scale(T::cst(2.0)) + u.scale(th_dd);
                    }
                }
            }
            // Child body frame from the joint frame on the child.
            let pose = frame.compose_const(&joint.child_in_frame);
            let r = pose.pos - frame.pos;
            let c = joint.child;
            k.pose[c] = pose;
            k.omega[c] = w;
            k.alpha[c] = al;
            k.vel[c] = v + w.cross(&r);
            k.acc[c] = a + al.cross(&r) + w.cross(&w.cross(&r));
        }
    }
}

/// `v` as `n` copies of `x`, keeping its allocation.
pub(crate) fn refill<X: Clone>(v: &mut Vec<X>, n: usize, x: X) {
    v.clear();
    v.resize(n, x);
}

impl<T> Kinematics<T> {
    /// No bodies: a buffer for [`Multibody::kinematics_masked_into`].
    pub fn empty() -> Self {
        Kinematics {
            pose: vec![],
            omega: vec![],
            vel: vec![],
            alpha: vec![],
            acc: vec![],
            axis_dir: vec![],
            axis_origin: vec![],
            axis_slope: vec![],
            active: vec![],
        }
    }
}
