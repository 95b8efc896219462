//! Muscle-tendon paths: straight segments through points fixed on (or moving with) bodies.
//!
//! Everything works on the *resolved* path: the list of points that are active at the current
//! configuration, each with its ground position and its body-frame location. Length, speed,
//! moment arms and loads are computed from that list only, so new kinds of points (the
//! [`PointKind`] enum) and, later, wrapping surfaces (which insert tangent points into the
//! list) do not change any caller.
//!
//! Conventions follow OpenSim's GeometryPath: the length is the sum of the segment lengths,
//! the moment arm about coordinate `q_k` is `r_k = -dL/dq_k` (OpenSim MomentArmSolver), and a
//! tension `F` produces the generalised force `F r_k`.
//!
//! All functions take the [`Kinematics`] computed by [`Multibody::kinematics`] at the same
//! `q` (and at `qd` for [`GeometryPath::lengthening_speed`]), plus `q` itself, which moving
//! and conditional points need.

use crate::function::Function1;
use crate::multibody::{BodyLoad, Kinematics, Multibody, GROUND};
use crate::scalar::Real;
use crate::spatial::Vec3;

/// How a path point's body-frame location is determined.
#[derive(Clone, Debug, PartialEq)]
pub enum PointKind {
    /// Fixed at `location` (OpenSim PathPoint).
    Fixed,
    /// At `location`, but part of the path only while `q[coordinate]` lies in `range`
    /// (inclusive; OpenSim ConditionalPathPoint). The length is then only piecewise smooth.
    Conditional { coordinate: usize, range: [f64; 2] },
    /// Each location component is a function of one coordinate (OpenSim MovingPathPoint
    /// x/y/z_location with x/y/z_coordinate); a `None` component stays at `location`.
    /// Boxed so fixed points stay small.
    Moving { functions: Box<[Option<(usize, Function1)>; 3]> },
}

/// One point of a path: a body, a location in that body's frame, and how it behaves.
#[derive(Clone, Debug, PartialEq)]
pub struct PathPoint {
    pub body: usize,
    pub location: [f64; 3],
    pub kind: PointKind,
}

impl PathPoint {
    pub fn fixed(body: usize, location: [f64; 3]) -> Self {
        PathPoint { body, location, kind: PointKind::Fixed }
    }
    pub fn conditional(body: usize, location: [f64; 3], coordinate: usize, range: [f64; 2]) -> Self {
        PathPoint { body, location, kind: PointKind::Conditional { coordinate, range } }
    }
    pub fn moving(body: usize, location: [f64; 3], functions: [Option<(usize, Function1)>; 3]) -> Self {
        PathPoint { body, location, kind: PointKind::Moving { functions: Box::new(functions) } }
    }

    /// Whether the point is part of the path at `q` (decided on the values only).
    pub fn is_active<T: Real>(&self, q: &[T]) -> bool {
        match &self.kind {
            PointKind::Conditional { coordinate, range } => {
                let v = q[*coordinate].re();
                v >= range[0] && v <= range[1]
            }
            _ => true,
        }
    }

    /// Coordinates that move the point relative to its body.
    fn own_coordinates(&self) -> Vec<usize> {
        match &self.kind {
            PointKind::Fixed => vec![],
            // Switching changes the path, so the coordinate is spanned.
            PointKind::Conditional { coordinate, .. } => vec![*coordinate],
            PointKind::Moving { functions } => functions.iter().flatten().map(|(c, _)| *c).collect(),
        }
    }
}

/// A path point at the current configuration.
#[derive(Clone, Debug)]
pub struct ResolvedPoint<T> {
    /// Index into [`GeometryPath::points`].
    pub index: usize,
    pub body: usize,
    /// Location in the body frame.
    pub local: Vec3<T>,
    /// Ground-frame position.
    pub position: Vec3<T>,
    /// `d local / d q_c` in the body frame, per coordinate `c` (moving points only).
    pub local_partials: Vec<(usize, Vec3<T>)>,
}

/// Loads a path tension puts on the model: forces on bodies, and (for moving points) the
/// generalised forces from the points sliding on their bodies, which no body load can express.
/// The total applied generalised force is `J^T loads + coordinate_forces = -tension * dL/dq`.
#[derive(Clone, Debug)]
pub struct PathForces<T> {
    pub loads: Vec<BodyLoad<T>>,
    /// One entry per coordinate.
    pub coordinate_forces: Vec<T>,
}

/// A muscle-tendon path: straight segments between consecutive active points.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GeometryPath {
    pub points: Vec<PathPoint>,
}

impl GeometryPath {
    pub fn new(points: Vec<PathPoint>) -> Self {
        GeometryPath { points }
    }

    /// Check the path against the model; `owner` (e.g. the muscle name) goes into messages.
    pub fn validate(&self, mb: &Multibody, owner: &str) -> Result<(), String> {
        if self.points.len() < 2 {
            return Err(format!("path of '{owner}': needs at least 2 points, found {}", self.points.len()));
        }
        let (nb, nq) = (mb.bodies.len(), mb.nq());
        for (i, p) in self.points.iter().enumerate() {
            if p.body >= nb {
                return Err(format!(
                    "path of '{owner}', point {i}: body index {} does not exist ({nb} bodies)",
                    p.body
                ));
            }
            if p.location.iter().any(|v| !v.is_finite()) {
                return Err(format!("path of '{owner}', point {i}: location {:?} is not finite", p.location));
            }
            for c in p.own_coordinates() {
                if c >= nq {
                    return Err(format!(
                        "path of '{owner}', point {i}: coordinate index {c} does not exist ({nq} coordinates)"
                    ));
                }
            }
            if let PointKind::Conditional { range, .. } = &p.kind {
                if !(range[0].is_finite() && range[1].is_finite() && range[0] <= range[1]) {
                    return Err(format!(
                        "path of '{owner}', point {i}: conditional range {range:?} must be finite with lower <= upper"
                    ));
                }
            }
        }
        Ok(())
    }

    /// The active points at `q`, in path order.
    pub fn resolve<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, q: &[T]) -> Vec<ResolvedPoint<T>> {
        let mut out = Vec::with_capacity(self.points.len());
        for (index, p) in self.points.iter().enumerate() {
            if !p.is_active(q) {
                continue;
            }
            let mut local = Vec3::cst(p.location);
            let mut local_partials: Vec<(usize, Vec3<T>)> = vec![];
            if let PointKind::Moving { functions } = &p.kind {
                for (axis, f) in functions.iter().enumerate() {
                    let Some((c, f)) = f else { continue };
                    let (v, d1, _) = f.eval(q[*c]);
                    local.0[axis] = v;
                    let mut col = Vec3::zero();
                    col.0[axis] = d1;
                    match local_partials.iter_mut().find(|(k, _)| k == c) {
                        Some((_, acc)) => *acc = *acc + col,
                        None => local_partials.push((*c, col)),
                    }
                }
            }
            let position = mb.point_position(kin, p.body, &local);
            out.push(ResolvedPoint { index, body: p.body, local, position, local_partials });
        }
        out
    }

    /// Path length `L = sum |p_{i+1} - p_i|` over the active points.
    pub fn length<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, q: &[T]) -> T {
        let pts = self.resolve(mb, kin, q);
        let mut l = T::zero();
        for w in pts.windows(2) {
            let d = w[1].position - w[0].position;
            // Skip coincident points: sqrt at 0 has no derivative.
            if d.dot(&d).re() > 0.0 {
                l += d.norm();
            }
        }
        l
    }

    /// Lengthening speed `dL/dt = sum u_i . (v_{i+1} - v_i)`, `u_i` the unit vector of segment
    /// `i` and `v` the ground velocities of the points (including a moving point's motion on
    /// its body). `kin` must be computed at `q` and `qd`.
    pub fn lengthening_speed<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, q: &[T], qd: &[T]) -> T {
        let pts = self.resolve(mb, kin, q);
        let vel: Vec<Vec3<T>> = pts
            .iter()
            .map(|p| {
                let mut rel = Vec3::zero();
                for (c, col) in &p.local_partials {
                    rel = rel + col.scale(qd[*c]);
                }
                mb.point_velocity(kin, p.body, &p.local) + kin.pose[p.body].rot.mul_vec(&rel)
            })
            .collect();
        let mut s = T::zero();
        for (i, w) in pts.windows(2).enumerate() {
            let u = unit(w[1].position - w[0].position);
            s += u.dot(&(vel[i + 1] - vel[i]));
        }
        s
    }

    /// `dL/dq` (one entry per coordinate): `sum_i u_i . (J_{i+1} - J_i)`, `J` the point
    /// Jacobians from [`Multibody::point_jacobian`] plus a moving point's own motion.
    pub fn length_gradient<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, q: &[T]) -> Vec<T> {
        let pts = self.resolve(mb, kin, q);
        let jac: Vec<Vec<Vec3<T>>> = pts.iter().map(|p| point_jacobian(mb, kin, p)).collect();
        let mut g = vec![T::zero(); mb.nq()];
        for (i, w) in pts.windows(2).enumerate() {
            let u = unit(w[1].position - w[0].position);
            for (c, gc) in g.iter_mut().enumerate() {
                *gc += u.dot(&(jac[i + 1][c] - jac[i][c]));
            }
        }
        g
    }

    /// Moment arms `r_k = -dL/dq_k` (OpenSim's convention: positive when a tension produces
    /// a positive generalised force).
    pub fn moment_arms<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, q: &[T]) -> Vec<T> {
        self.length_gradient(mb, kin, q).into_iter().map(|g| -g).collect()
    }

    /// The loads of a path under `tension` (N, pulling): each segment pulls its two end points
    /// toward each other with equal and opposite forces along the segment; the forces are summed
    /// per point and applied there. With [`Multibody::inverse_dynamics`] the loads give
    /// `J^T loads`; adding `coordinate_forces` gives `-tension * dL/dq` (see [`PathForces`]).
    /// Loads on ground are omitted.
    pub fn generalized_forces<T: Real>(
        &self,
        mb: &Multibody,
        kin: &Kinematics<T>,
        q: &[T],
        tension: T,
    ) -> PathForces<T> {
        let pts = self.resolve(mb, kin, q);
        let n = pts.len();
        let units: Vec<Vec3<T>> = pts.windows(2).map(|w| unit(w[1].position - w[0].position)).collect();
        let mut loads = Vec::with_capacity(n);
        let mut coordinate_forces = vec![T::zero(); mb.nq()];
        for (k, p) in pts.iter().enumerate() {
            // Pulled forward along the next segment and back along the previous one.
            let mut dir = Vec3::zero();
            if k + 1 < n {
                dir = dir + units[k];
            }
            if k > 0 {
                dir = dir - units[k - 1];
            }
            let force = dir.scale(tension);
            if !p.local_partials.is_empty() {
                let rot = kin.pose[p.body].rot;
                for (c, col) in &p.local_partials {
                    coordinate_forces[*c] += force.dot(&rot.mul_vec(col));
                }
            }
            if p.body != GROUND {
                loads.push(BodyLoad { body: p.body, point: p.position, force, torque: Vec3::zero() });
            }
        }
        PathForces { loads, coordinate_forces }
    }

    /// Coordinates that can change the length: those driving a joint on some but not all of
    /// the points' chains to ground (a joint shared by every chain moves the whole path
    /// rigidly), plus those that move or switch points on their bodies. Decided per joint, not
    /// per coordinate, so a coordinate that also drives a shared joint is still found.
    pub fn coordinates_spanned(&self, mb: &Multibody) -> Vec<usize> {
        let chains: Vec<Vec<usize>> = self
            .points
            .iter()
            .filter(|p| p.body < mb.bodies.len())
            .map(|p| mb.ancestors(p.body).into_iter().filter_map(|b| mb.body_joint[b]).collect())
            .collect();
        let mut out: Vec<usize> = vec![];
        for chain in &chains {
            for &j in chain {
                if chains.iter().all(|c| c.contains(&j)) {
                    continue;
                }
                for ax in &mb.joints[j].axes {
                    if let Some(c) = ax.coordinate {
                        out.push(c);
                    }
                }
            }
        }
        for p in &self.points {
            out.extend(p.own_coordinates());
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// Unit vector along `d`; zero for a zero-length segment (whose direction is undefined and
/// which contributes nothing).
fn unit<T: Real>(d: Vec3<T>) -> Vec3<T> {
    if d.dot(&d).re() == 0.0 {
        Vec3::zero()
    } else {
        d.scale(d.norm().recip())
    }
}

/// d(point position)/dq of a resolved point, including its motion on the body.
fn point_jacobian<T: Real>(mb: &Multibody, kin: &Kinematics<T>, p: &ResolvedPoint<T>) -> Vec<Vec3<T>> {
    let mut j = mb.point_jacobian(kin, p.body, &p.local);
    if !p.local_partials.is_empty() {
        let rot = kin.pose[p.body].rot;
        for (c, col) in &p.local_partials {
            j[*c] = j[*c] + rot.mul_vec(col);
        }
    }
    j
}
