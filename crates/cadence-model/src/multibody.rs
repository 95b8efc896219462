//! Tree of rigid bodies connected by joints: kinematics, inverse dynamics (recursive
//! Newton-Euler), mass matrix, forward dynamics with or without holonomic point constraints.
//!
//! One code path serves every joint type, planar or 3-D: a joint is a chain of elementary
//! motions (a rotation about an axis or a translation along an axis), each driven by a function
//! of one coordinate. A pin joint is one rotation `theta = q`; a planar joint is rotation-z then
//! translations x and y; a custom joint (OpenSim's SpatialTransform) is up to six such axes with
//! spline functions, which is how a knee with coupled translations is expressed. Generalised
//! forces follow from virtual work: the force on an elementary axis `tau_i` maps to coordinate
//! `k` as `tau_i * d theta_i / d q_k`.

use crate::function::Function1;
use crate::scalar::Real;
use crate::spatial::{Mat3, Transform, Vec3};

/// Index of the ground body.
pub const GROUND: usize = 0;

#[derive(Clone, Debug)]
pub struct Body {
    pub name: String,
    pub mass: f64,
    /// Centre of mass in the body frame.
    pub com: [f64; 3],
    /// Inertia about the centre of mass in the body frame: xx, yy, zz, xy, xz, yz.
    pub inertia: [f64; 6],
}

impl Body {
    pub fn new(name: &str, mass: f64, com: [f64; 3], inertia: [f64; 6]) -> Self {
        Body { name: name.to_string(), mass, com, inertia }
    }
    fn inertia_matrix(&self) -> [[f64; 3]; 3] {
        let i = self.inertia;
        [[i[0], i[3], i[4]], [i[3], i[1], i[5]], [i[4], i[5], i[2]]]
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    Rotation,
    Translation,
}

/// One elementary motion of a joint: rotation about, or translation along, a unit axis given in
/// the frame reached by the axes before it. Its amount is `function(q[coordinate])`.
#[derive(Clone, Debug)]
pub struct JointAxis {
    pub motion: Motion,
    pub axis: [f64; 3],
    /// Global coordinate index driving this axis; `None` for a constant offset.
    pub coordinate: Option<usize>,
    pub function: Function1,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Pin,
    Slider,
    Planar,
    Weld,
    Free,
    Ball,
    Universal,
    Custom,
}

#[derive(Clone, Debug)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: usize,
    pub child: usize,
    /// Joint frame on the parent, in parent-body coordinates.
    pub parent_offset: Transform<f64>,
    /// Joint frame on the child, in child-body coordinates.
    pub child_offset: Transform<f64>,
    pub axes: Vec<JointAxis>,
    /// The child body frame seen from the joint frame (`child_offset` inverted; set by
    /// [`Multibody::add_body`]).
    pub child_in_frame: Transform<f64>,
}

#[derive(Clone, Debug)]
pub struct Coordinate {
    pub name: String,
    pub motion: Motion,
    pub range: [f64; 2],
    pub default_value: f64,
    pub default_speed: f64,
    pub locked: bool,
    pub clamped: bool,
    pub joint: usize,
}

/// A force and torque applied to a body, both in ground coordinates; the force acts at `point`
/// (a ground-frame position on the body).
#[derive(Clone, Copy, Debug)]
pub struct BodyLoad<T> {
    pub body: usize,
    pub point: Vec3<T>,
    pub force: Vec3<T>,
    pub torque: Vec3<T>,
}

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
    axis_dir: Vec<Vec3<T>>,
    axis_origin: Vec<Vec3<T>>,
    /// Per joint axis: d theta / d q of its coordinate.
    axis_slope: Vec<T>,
    /// Bodies whose kinematics were computed (the others are left at zero).
    pub active: Vec<bool>,
}

/// Error building a multibody tree.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeError(pub String);

impl std::fmt::Display for TreeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for TreeError {}

#[derive(Clone, Debug)]
pub struct Multibody {
    pub bodies: Vec<Body>,
    /// Joints in topological order (a parent's joint before its children's).
    pub joints: Vec<Joint>,
    pub coordinates: Vec<Coordinate>,
    pub gravity: [f64; 3],
    /// For each body, the joint whose child it is (`None` for ground).
    pub body_joint: Vec<Option<usize>>,
    axis_start: Vec<usize>,
}

impl Multibody {
    /// A tree holding only ground.
    pub fn new(gravity: [f64; 3]) -> Self {
        Multibody {
            bodies: vec![Body::new("ground", 0.0, [0.0; 3], [0.0; 6])],
            joints: vec![],
            coordinates: vec![],
            gravity,
            body_joint: vec![None],
            axis_start: vec![0],
        }
    }

    pub fn nq(&self) -> usize {
        self.coordinates.len()
    }

    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    pub fn coordinate_index(&self, name: &str) -> Option<usize> {
        self.coordinates.iter().position(|c| c.name == name)
    }

    /// Add a body and the joint that connects it to an existing parent. `coords` are the new
    /// coordinates this joint introduces; its axes refer to them by global index (they get the
    /// indices `nq()..nq()+coords.len()` in order) or to earlier coordinates.
    pub fn add_body(
        &mut self,
        body: Body,
        mut joint: Joint,
        coords: Vec<Coordinate>,
    ) -> Result<usize, TreeError> {
        if joint.parent >= self.bodies.len() {
            return Err(TreeError(format!(
                "joint '{}': parent body index {} does not exist (only {} bodies so far)",
                joint.name,
                joint.parent,
                self.bodies.len()
            )));
        }
        if self.body_index(&body.name).is_some() {
            return Err(TreeError(format!("body '{}' is defined twice", body.name)));
        }
        for v in [body.mass].iter().chain(body.com.iter()).chain(body.inertia.iter()) {
            if !v.is_finite() {
                return Err(TreeError(format!("body '{}': mass properties must be finite, found {v}", body.name)));
            }
        }
        if body.mass < 0.0 {
            return Err(TreeError(format!("body '{}': mass must be >= 0, found {}", body.name, body.mass)));
        }
        let child = self.bodies.len();
        let jidx = self.joints.len();
        joint.child = child;
        joint.child_in_frame = joint.child_offset.inverse();
        let first_new = self.coordinates.len();
        for ax in &joint.axes {
            let n = ax.axis.iter().map(|a| a * a).sum::<f64>().sqrt();
            if !(n > 1e-12) || !n.is_finite() {
                return Err(TreeError(format!("joint '{}': axis {:?} has no direction", joint.name, ax.axis)));
            }
            if let Some(c) = ax.coordinate {
                if c >= first_new + coords.len() {
                    return Err(TreeError(format!(
                        "joint '{}': axis refers to coordinate index {c}, but only {} exist",
                        joint.name,
                        first_new + coords.len()
                    )));
                }
            }
        }
        for ax in &mut joint.axes {
            let n = ax.axis.iter().map(|a| a * a).sum::<f64>().sqrt();
            ax.axis = [ax.axis[0] / n, ax.axis[1] / n, ax.axis[2] / n];
        }
        for mut c in coords {
            if self.coordinate_index(&c.name).is_some() {
                return Err(TreeError(format!("coordinate '{}' is defined twice", c.name)));
            }
            c.joint = jidx;
            self.coordinates.push(c);
        }
        self.bodies.push(body);
        self.body_joint.push(Some(jidx));
        let start = *self.axis_start.last().unwrap();
        self.axis_start.push(start + joint.axes.len());
        self.joints.push(joint);
        Ok(child)
    }

    /// Chain of bodies from `body` up to (not including) ground.
    pub fn ancestors(&self, body: usize) -> Vec<usize> {
        let mut out = vec![];
        let mut b = body;
        while let Some(j) = self.body_joint[b] {
            out.push(b);
            b = self.joints[j].parent;
        }
        out
    }

    /// Coordinates that move `body` relative to ground.
    pub fn coordinates_moving(&self, body: usize) -> Vec<usize> {
        let mut out = vec![];
        for b in self.ancestors(body) {
            let j = self.body_joint[b].unwrap();
            for ax in &self.joints[j].axes {
                if let Some(c) = ax.coordinate {
                    if !out.contains(&c) {
                        out.push(c);
                    }
                }
            }
        }
        out.sort_unstable();
        out
    }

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
        let nb = self.bodies.len();
        let naxes = *self.axis_start.last().unwrap();
        let mut k = Kinematics {
            pose: vec![Transform::identity(); nb],
            omega: vec![Vec3::zero(); nb],
            vel: vec![Vec3::zero(); nb],
            alpha: vec![Vec3::zero(); nb],
            acc: vec![Vec3::zero(); nb],
            axis_dir: vec![Vec3::zero(); naxes],
            axis_origin: vec![Vec3::zero(); naxes],
            axis_slope: vec![T::zero(); naxes],
            active: mask.map_or_else(|| vec![true; nb], |m| m.to_vec()),
        };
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
        k
    }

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
        for b in self.ancestors(body) {
            let j = self.body_joint[b].unwrap();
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
        let nb = self.bodies.len();
        let g = if with_gravity { Vec3::cst(self.gravity) } else { Vec3::zero() };
        // Wrench each body's joint must carry, as (force, moment about the body origin), ground frame.
        let mut force = vec![Vec3::<T>::zero(); nb];
        let mut moment = vec![Vec3::<T>::zero(); nb];
        for b in 1..nb {
            let body = &self.bodies[b];
            if !k.active[b] || body.mass == 0.0 && body.inertia.iter().all(|v| *v == 0.0) {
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
        let mut tau = vec![T::zero(); self.nq()];
        for (j, joint) in self.joints.iter().enumerate().rev() {
            let c = joint.child;
            if !k.active[c] {
                continue;
            }
            let (f, n) = (force[c], moment[c]);
            let oc = k.pose[c].pos;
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
            let p = joint.parent;
            if p != GROUND {
                let d = oc - k.pose[p].pos;
                force[p] = force[p] + f;
                moment[p] = moment[p] + n + d.cross(&f);
            }
        }
        tau
    }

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

    /// Forward dynamics with holonomic point constraints (Lagrange multipliers): returns
    /// `(qdd, lambda)` where `lambda` are the constraint forces on body A of each constraint
    /// along its directions.
    pub fn forward_dynamics_constrained<T: Real>(
        &self,
        q: &[T],
        qd: &[T],
        tau: &[T],
        loads: &[BodyLoad<T>],
        constraints: &[PointConstraint],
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

/// A point fixed on body A coincides with a point fixed on body B along the given ground
/// directions (for a planar model, x and y only, so that the constraint set is not redundant).
#[derive(Clone, Debug)]
pub struct PointConstraint {
    pub name: String,
    pub body_a: usize,
    pub point_a: [f64; 3],
    pub body_b: usize,
    pub point_b: [f64; 3],
    pub directions: Vec<[f64; 3]>,
}

impl PointConstraint {
    pub fn len(&self) -> usize {
        self.directions.len()
    }
    pub fn is_empty(&self) -> bool {
        self.directions.is_empty()
    }
    /// Position error `d . (p_A - p_B)` per direction.
    pub fn position_error<T: Real>(&self, mb: &Multibody, k: &Kinematics<T>) -> Vec<T> {
        let e = mb.point_position(k, self.body_a, &Vec3::cst(self.point_a))
            - mb.point_position(k, self.body_b, &Vec3::cst(self.point_b));
        self.directions.iter().map(|d| Vec3::cst(*d).dot(&e)).collect()
    }
    pub fn velocity_error<T: Real>(&self, mb: &Multibody, k: &Kinematics<T>) -> Vec<T> {
        let e = mb.point_velocity(k, self.body_a, &Vec3::cst(self.point_a))
            - mb.point_velocity(k, self.body_b, &Vec3::cst(self.point_b));
        self.directions.iter().map(|d| Vec3::cst(*d).dot(&e)).collect()
    }
    pub fn acceleration_error<T: Real>(&self, mb: &Multibody, k: &Kinematics<T>) -> Vec<T> {
        let e = mb.point_acceleration(k, self.body_a, &Vec3::cst(self.point_a))
            - mb.point_acceleration(k, self.body_b, &Vec3::cst(self.point_b));
        self.directions.iter().map(|d| Vec3::cst(*d).dot(&e)).collect()
    }
    /// Jacobian rows (one per direction) and `Jdot qd` (acceleration error at zero qdd), given
    /// kinematics computed with `qdd = 0`.
    pub fn jacobian_and_bias<T: Real>(&self, mb: &Multibody, k0: &Kinematics<T>) -> (Vec<Vec<T>>, Vec<T>) {
        let ja = mb.point_jacobian(k0, self.body_a, &Vec3::cst(self.point_a));
        let jb = mb.point_jacobian(k0, self.body_b, &Vec3::cst(self.point_b));
        let rows = self
            .directions
            .iter()
            .map(|d| {
                let d = Vec3::cst(*d);
                (0..mb.nq()).map(|c| d.dot(&(ja[c] - jb[c]))).collect()
            })
            .collect();
        (rows, self.acceleration_error(mb, k0))
    }
    /// The constraint's forces as body loads: `lambda` along each direction pushes body A and
    /// pulls body B equally.
    pub fn loads<T: Real>(&self, mb: &Multibody, k: &Kinematics<T>, lambda: &[T]) -> [BodyLoad<T>; 2] {
        let mut f = Vec3::zero();
        for (d, l) in self.directions.iter().zip(lambda) {
            f = f + Vec3::cst(*d).scale(*l);
        }
        let pa = mb.point_position(k, self.body_a, &Vec3::cst(self.point_a));
        let pb = mb.point_position(k, self.body_b, &Vec3::cst(self.point_b));
        [
            BodyLoad { body: self.body_a, point: pa, force: f, torque: Vec3::zero() },
            BodyLoad { body: self.body_b, point: pb, force: -f, torque: Vec3::zero() },
        ]
    }
}

/// Solve `a x = b` in place (Gaussian elimination with partial pivoting on the values).
pub fn solve_dense<T: Real>(a: &mut [Vec<T>], b: &mut [T]) {
    let n = b.len();
    for col in 0..n {
        let mut piv = col;
        for r in col + 1..n {
            if a[r][col].re().abs() > a[piv][col].re().abs() {
                piv = r;
            }
        }
        a.swap(col, piv);
        b.swap(col, piv);
        let inv = a[col][col].recip();
        for r in col + 1..n {
            let f = a[r][col] * inv;
            if f.re() == 0.0 {
                continue;
            }
            for c in col..n {
                let v = a[col][c];
                a[r][c] -= f * v;
            }
            let v = b[col];
            b[r] -= f * v;
        }
    }
    for col in (0..n).rev() {
        let mut s = b[col];
        for c in col + 1..n {
            s -= a[col][c] * b[c];
        }
        b[col] = s / a[col][col];
    }
}

/// Convenience constructors for the standard joints.
pub mod joints {
    use super::*;

    pub fn coord(name: &str, motion: Motion, range: [f64; 2], default_value: f64) -> Coordinate {
        Coordinate {
            name: name.to_string(),
            motion,
            range,
            default_value,
            default_speed: 0.0,
            locked: false,
            clamped: false,
            joint: 0,
        }
    }

    fn axis(motion: Motion, axis: [f64; 3], coordinate: usize) -> JointAxis {
        JointAxis { motion, axis, coordinate: Some(coordinate), function: Function1::identity() }
    }

    fn joint(name: &str, kind: JointKind, parent: usize, po: Transform<f64>, co: Transform<f64>, axes: Vec<JointAxis>) -> Joint {
        Joint { name: name.to_string(), kind, parent, child: 0, parent_offset: po, child_offset: co, axes, child_in_frame: Transform::identity() }
    }

    /// Rotation about the joint frame's z axis; `first` is the global index its coordinate gets.
    pub fn pin(name: &str, parent: usize, po: Transform<f64>, co: Transform<f64>, first: usize) -> Joint {
        joint(name, JointKind::Pin, parent, po, co, vec![axis(Motion::Rotation, [0.0, 0.0, 1.0], first)])
    }

    /// Translation along the joint frame's x axis.
    pub fn slider(name: &str, parent: usize, po: Transform<f64>, co: Transform<f64>, first: usize) -> Joint {
        joint(name, JointKind::Slider, parent, po, co, vec![axis(Motion::Translation, [1.0, 0.0, 0.0], first)])
    }

    /// Rotation about z, then translations along x and y (OpenSim PlanarJoint coordinate order).
    pub fn planar(name: &str, parent: usize, po: Transform<f64>, co: Transform<f64>, first: usize) -> Joint {
        // Translations are along the parent joint frame's axes, so they come first in the chain.
        joint(
            name,
            JointKind::Planar,
            parent,
            po,
            co,
            vec![
                axis(Motion::Translation, [1.0, 0.0, 0.0], first + 1),
                axis(Motion::Translation, [0.0, 1.0, 0.0], first + 2),
                axis(Motion::Rotation, [0.0, 0.0, 1.0], first),
            ],
        )
    }

    pub fn weld(name: &str, parent: usize, po: Transform<f64>, co: Transform<f64>) -> Joint {
        joint(name, JointKind::Weld, parent, po, co, vec![])
    }

    /// Body-fixed X-Y-Z rotations (coordinates first..first+2).
    pub fn ball(name: &str, parent: usize, po: Transform<f64>, co: Transform<f64>, first: usize) -> Joint {
        joint(
            name,
            JointKind::Ball,
            parent,
            po,
            co,
            vec![
                axis(Motion::Rotation, [1.0, 0.0, 0.0], first),
                axis(Motion::Rotation, [0.0, 1.0, 0.0], first + 1),
                axis(Motion::Rotation, [0.0, 0.0, 1.0], first + 2),
            ],
        )
    }

    /// Body-fixed X then Y rotation.
    pub fn universal(name: &str, parent: usize, po: Transform<f64>, co: Transform<f64>, first: usize) -> Joint {
        joint(
            name,
            JointKind::Universal,
            parent,
            po,
            co,
            vec![axis(Motion::Rotation, [1.0, 0.0, 0.0], first), axis(Motion::Rotation, [0.0, 1.0, 0.0], first + 1)],
        )
    }

    /// Three translations in the parent joint frame, then body-fixed X-Y-Z rotations; coordinates
    /// are ordered rx, ry, rz, tx, ty, tz as in OpenSim's FreeJoint.
    pub fn free(name: &str, parent: usize, po: Transform<f64>, co: Transform<f64>, first: usize) -> Joint {
        joint(
            name,
            JointKind::Free,
            parent,
            po,
            co,
            vec![
                axis(Motion::Translation, [1.0, 0.0, 0.0], first + 3),
                axis(Motion::Translation, [0.0, 1.0, 0.0], first + 4),
                axis(Motion::Translation, [0.0, 0.0, 1.0], first + 5),
                axis(Motion::Rotation, [1.0, 0.0, 0.0], first),
                axis(Motion::Rotation, [0.0, 1.0, 0.0], first + 1),
                axis(Motion::Rotation, [0.0, 0.0, 1.0], first + 2),
            ],
        )
    }
}
