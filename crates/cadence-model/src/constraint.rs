//! Holonomic constraints other than [`crate::multibody::PointConstraint`]: OpenSim's
//! `WeldConstraint` (two frames held together), `CoordinateCouplerConstraint` (one coordinate
//! a function of another) and `PointOnLineConstraint`. Each gives its position error, generic
//! over [`Real`]; [`Holonomic`] derives their rates and Jacobians from it with dual numbers.

use crate::function::Function1;
use crate::multibody::{Kinematics, Multibody};
use crate::scalar::{Dual, Real};
use crate::spatial::{Transform, Vec3};

/// OpenSim `WeldConstraint`: frame 1 (on body 1) coincides with frame 2 (on body 2).
#[derive(Clone, Debug, PartialEq)]
pub struct WeldConstraint {
    pub name: String,
    pub body1: usize,
    pub frame1: Transform<f64>,
    pub body2: usize,
    pub frame2: Transform<f64>,
}

impl WeldConstraint {
    /// Six errors, in ground: the position of frame 1's origin minus frame 2's, then the
    /// rotation error `vee(R1 R2^T - R2 R1^T) / 2` (zero when the frames are aligned; equal to
    /// the small rotation angle vector near alignment).
    pub fn position_error<T: Real>(&self, kin: &Kinematics<T>) -> [T; 6] {
        let f1 = kin.pose[self.body1].compose(&Transform::lift(&self.frame1));
        let f2 = kin.pose[self.body2].compose(&Transform::lift(&self.frame2));
        let dp = f1.pos - f2.pos;
        let m = f1.rot.mul_mat(&f2.rot.transpose());
        let half = T::cst(0.5);
        [
            dp.0[0],
            dp.0[1],
            dp.0[2],
            (m.0[2][1] - m.0[1][2]) * half,
            (m.0[0][2] - m.0[2][0]) * half,
            (m.0[1][0] - m.0[0][1]) * half,
        ]
    }
    pub fn validate(&self, mb: &Multibody) -> Result<(), String> {
        let nb = mb.bodies.len();
        if self.body1 >= nb || self.body2 >= nb {
            return Err(format!("weld constraint '{}' refers to a body that does not exist", self.name));
        }
        Ok(())
    }
}

/// OpenSim `CoordinateCouplerConstraint`: `q[dependent] = scale_factor * f(q[independent])`.
/// Only functions of one independent coordinate are represented.
#[derive(Clone, Debug, PartialEq)]
pub struct CoordinateCoupler {
    pub name: String,
    pub dependent: usize,
    pub independent: usize,
    pub function: Function1,
    pub scale_factor: f64,
}

impl CoordinateCoupler {
    /// `q_dep - scale * f(q_indep)`.
    pub fn position_error<T: Real>(&self, q: &[T]) -> T {
        q[self.dependent] - self.function.value(q[self.independent]) * self.scale_factor
    }
    /// The dependent coordinate that satisfies the constraint.
    pub fn dependent_value<T: Real>(&self, q: &[T]) -> T {
        self.function.value(q[self.independent]) * self.scale_factor
    }
    pub fn validate(&self, mb: &Multibody) -> Result<(), String> {
        let nq = mb.nq();
        if self.dependent >= nq || self.independent >= nq {
            return Err(format!("coordinate coupler '{}' refers to a coordinate that does not exist", self.name));
        }
        if self.dependent == self.independent {
            return Err(format!("coordinate coupler '{}' couples a coordinate to itself", self.name));
        }
        Ok(())
    }
}

/// OpenSim `PointOnLineConstraint`: a point fixed on the follower body stays on a line fixed in
/// the line body (two scalar constraints, across the line).
#[derive(Clone, Debug, PartialEq)]
pub struct PointOnLineConstraint {
    pub name: String,
    pub line_body: usize,
    /// A point of the line, in the line body's frame.
    pub line_point: [f64; 3],
    /// The line's direction in the line body's frame (unit length).
    pub line_direction: [f64; 3],
    pub follower_body: usize,
    /// The point held on the line, in the follower body's frame.
    pub follower_point: [f64; 3],
}

impl PointOnLineConstraint {
    /// Two unit vectors across the line (in the line body's frame): the first is the line
    /// direction crossed with the body axis least aligned with it, the second completes the
    /// right-handed set. The constraint is the same whichever pair is taken; the pair only
    /// decides what each multiplier measures.
    pub fn across(&self) -> [[f64; 3]; 2] {
        let n: Vec3<f64> = Vec3::cst(self.line_direction);
        let k = (0..3).min_by(|&a, &b| self.line_direction[a].abs().total_cmp(&self.line_direction[b].abs())).unwrap_or(0);
        let mut e = [0.0; 3];
        e[k] = 1.0;
        let d1 = n.cross(&Vec3::cst(e));
        let d1 = d1.scale(1.0 / d1.norm());
        [d1.0, n.cross(&d1).0]
    }
    /// The follower point's offset from the line's point, along the two directions across the
    /// line, in ground.
    pub fn position_error<T: Real>(&self, kin: &Kinematics<T>) -> [T; 2] {
        let line = &kin.pose[self.line_body];
        let e = kin.pose[self.follower_body].apply(&Vec3::cst(self.follower_point)) - line.apply(&Vec3::cst(self.line_point));
        self.across().map(|d| line.rot.mul_vec(&Vec3::cst(d)).dot(&e))
    }
    pub fn validate(&self, mb: &Multibody) -> Result<(), String> {
        let nb = mb.bodies.len();
        if self.line_body >= nb || self.follower_body >= nb {
            return Err(format!("point-on-line constraint '{}' refers to a body that does not exist", self.name));
        }
        let n: f64 = Vec3::cst(self.line_direction).norm();
        if !((n - 1.0).abs() < 1e-9) {
            return Err(format!("point-on-line constraint '{}': the line direction must have unit length, found length {n}", self.name));
        }
        if self.line_body == self.follower_body {
            return Err(format!("point-on-line constraint '{}' holds a body's point on a line of the same body", self.name));
        }
        Ok(())
    }
}

/// One of the holonomic constraints that are given only by their position error (welds,
/// coordinate couplers, points on lines): their velocity and acceleration errors and their
/// Jacobian come from dual numbers through that one function, so a new kind needs only its
/// position error. (Point constraints, on every cycling study's hot path, have their own
/// hand-derived rates in [`crate::multibody::PointConstraint`].)
#[derive(Clone, Copy, Debug)]
pub enum Holonomic<'a> {
    Weld(&'a WeldConstraint),
    Coupler(&'a CoordinateCoupler),
    PointOnLine(&'a PointOnLineConstraint),
}

impl<'a> Holonomic<'a> {
    pub fn name(&self) -> &'a str {
        match self {
            Holonomic::Weld(c) => &c.name,
            Holonomic::Coupler(c) => &c.name,
            Holonomic::PointOnLine(c) => &c.name,
        }
    }
    /// OpenSim's name for the kind, for messages.
    pub fn kind(&self) -> &'static str {
        match self {
            Holonomic::Weld(_) => "WeldConstraint",
            Holonomic::Coupler(_) => "CoordinateCouplerConstraint",
            Holonomic::PointOnLine(_) => "PointOnLineConstraint",
        }
    }
    /// Number of scalar constraints.
    pub fn len(&self) -> usize {
        match self {
            Holonomic::Weld(_) => 6,
            Holonomic::Coupler(_) => 1,
            Holonomic::PointOnLine(_) => 2,
        }
    }
    pub fn is_empty(&self) -> bool {
        false
    }
    /// The bodies whose poses the position error reads (none for a coupler).
    pub fn bodies(&self) -> Vec<usize> {
        match self {
            Holonomic::Weld(c) => vec![c.body1, c.body2],
            Holonomic::Coupler(_) => vec![],
            Holonomic::PointOnLine(c) => vec![c.line_body, c.follower_body],
        }
    }
    /// The coordinates the position error depends on, ascending.
    pub fn coordinates(&self, mb: &Multibody) -> Vec<usize> {
        let mut v = match self {
            Holonomic::Coupler(c) => vec![c.independent, c.dependent],
            _ => self.bodies().into_iter().flat_map(|b| mb.coordinates_moving(b)).collect(),
        };
        v.sort_unstable();
        v.dedup();
        v
    }
    /// The position error at full-length coordinates `q`, with `kin` the kinematics at `q`
    /// (at least of [`Holonomic::bodies`]).
    pub fn position_error<T: Real>(&self, q: &[T], kin: &Kinematics<T>) -> Vec<T> {
        match self {
            Holonomic::Weld(c) => c.position_error(kin).to_vec(),
            Holonomic::Coupler(c) => vec![c.position_error(q)],
            Holonomic::PointOnLine(c) => c.position_error(kin).to_vec(),
        }
    }
    /// The position error at `q`, with the kinematics of the bodies `mask` keeps.
    fn error_at<T: Real>(&self, mb: &Multibody, mask: &[bool], q: &[T]) -> Vec<T> {
        let zero = vec![T::zero(); q.len()];
        let kin = mb.kinematics_masked(q, &zero, &zero, Some(mask));
        self.position_error(q, &kin)
    }
    fn mask(&self, mb: &Multibody) -> Vec<bool> {
        mb.body_mask(&self.bodies())
    }
    /// `d phi / dt = J qdot`, from the position error along `q + eps qdot`.
    pub fn velocity_error<T: Real>(&self, mb: &Multibody, q: &[T], qd: &[T]) -> Vec<T> {
        let x: Vec<Dual<T>> = q.iter().zip(qd).map(|(&re, &du)| Dual { re, du }).collect();
        self.error_at(mb, &self.mask(mb), &x).into_iter().map(|e| e.du).collect()
    }
    /// `d^2 phi / dt^2 = J qddot + qdot^T (d^2 phi / dq^2) qdot`: the mixed part of the
    /// position error along `q + (eps1 + eps2) qdot + eps1 eps2 qddot`.
    pub fn acceleration_error<T: Real>(&self, mb: &Multibody, q: &[T], qd: &[T], qdd: &[T]) -> Vec<T> {
        let x: Vec<Dual<Dual<T>>> =
            (0..q.len()).map(|i| Dual { re: Dual { re: q[i], du: qd[i] }, du: Dual { re: qd[i], du: qdd[i] } }).collect();
        self.error_at(mb, &self.mask(mb), &x).into_iter().map(|e| e.du.du).collect()
    }
    /// `J^T lambda` restricted to `coords`: one forward-mode pass per coordinate.
    pub fn jacobian_transpose_product<T: Real>(&self, mb: &Multibody, q: &[T], coords: &[usize], lambda: &[T]) -> Vec<T> {
        let mask = self.mask(mb);
        coords
            .iter()
            .map(|&c| {
                let x: Vec<Dual<T>> = q.iter().enumerate().map(|(i, &re)| Dual { re, du: if i == c { T::one() } else { T::zero() } }).collect();
                self.error_at(mb, &mask, &x).iter().zip(lambda).fold(T::zero(), |s, (e, &l)| s + e.du * l)
            })
            .collect()
    }
    /// The Jacobian's rows over every coordinate.
    pub fn jacobian<T: Real>(&self, mb: &Multibody, q: &[T]) -> Vec<Vec<T>> {
        let mut rows = vec![vec![T::zero(); q.len()]; self.len()];
        let mask = self.mask(mb);
        for c in self.coordinates(mb) {
            let x: Vec<Dual<T>> = q.iter().enumerate().map(|(i, &re)| Dual { re, du: if i == c { T::one() } else { T::zero() } }).collect();
            for (r, e) in self.error_at(mb, &mask, &x).iter().enumerate() {
                rows[r][c] = e.du;
            }
        }
        rows
    }
}
