//! Wrapping surfaces for muscle-tendon paths: cylinders, spheres and ellipsoids fixed on bodies.
//!
//! A [`WrapObject`] decides, for one straight path segment `p1 -> p2` given in the object's own
//! frame, whether the segment wraps over it and, if so, returns the two tangent points `r1`,
//! `r2` and the length of the path on the surface between them ([`WrapObject::wrap_line`]).
//! Which segment of a path wraps, and how several objects on one path interact, is decided in
//! [`crate::path`].
//!
//! # What is computed, and how it relates to OpenSim
//!
//! The decisions follow OpenSim 4.6 (`WrapCylinder`, `WrapSphere`, `WrapEllipsoid`) exactly:
//! when a point is inside the object, when the straight line must wrap ("mandatory": it passes
//! through the object) or may wrap (a `quadrant` restricts the object to one half and the line
//! crosses to the other side), which pair of tangent points is chosen, when the wrap goes the
//! long way round, and when a cylinder wrap is dropped because both tangent points lie beyond
//! its ends. All of these are made on the values ([`Real::re`]); the geometry in between is
//! computed in the generic scalar, so derivatives are exact within each branch.
//!
//! Two algorithms ([`WrapAlgorithm`]) differ only in the continuous part:
//!
//! - [`WrapAlgorithm::Geodesic`] (the default) returns the shortest path over the surface for
//!   the chosen side. Cylinder: the tangent points in the cross-section are OpenSim's; their
//!   axial positions are those of the helical geodesic (the path unrolled onto a plane is one
//!   straight line), in closed form. This is what OpenSim's 0.1-degree tangency loop converges
//!   to (OpenSim 3.3 ran it for every wrap; 4.6 runs it only on paths with two or more wrap
//!   objects). Sphere: the great circle in the plane of `p1`, `p2` and the centre (OpenSim's
//!   construction, already exact). Ellipsoid: OpenSim's wrapping plane (through `p1`, `p2` and
//!   the point `c1` found by its Frans/fan/midpoint methods) and the tangent points within that
//!   plane, solved in closed form, with the arc length of the plane section integrated by
//!   Gauss-Legendre quadrature. (This is not the ellipsoid geodesic, which OpenSim does not
//!   compute either; it is OpenSim's planar path without its sampling error.)
//! - [`WrapAlgorithm::OpenSim`] reproduces OpenSim 4.6's continuous approximations too: the
//!   cylinder's axial tangent positions from its apex-plane construction, refined by its
//!   0.1-degree tangency loop only when the path has more than one wrap object, the ellipsoid
//!   arc as the polyline of OpenSim's 1 mm rays, and (in [`crate::path`]) the stale tangent
//!   points OpenSim 4.6 uses in the lengths of paths with several wrap objects. Use it to
//!   compare with OpenSim 4.6, not to optimise: its length jumps where the number of rays or
//!   loop passes changes.
//!
//! Measured against OpenSim 4.6 (`crates/cadence-osim/tests/osim_paths.rs`): with `OpenSim`,
//! wrapped lengths agree to 1.6e-5 (Park 2020), 4.2e-5 (arm26; multi-wrap TRIlong 7.4e-6) and
//! 3.3e-6 (a test model with every object type and quadrant). With `Geodesic`, single-wrap
//! lengths differ from 4.6 by up to 7.8e-5 (Park) and 1.6e-4 (arm26's BRA) because 4.6 does not
//! refine single-wrap tangent points: 4.6 is the longer one, and the geodesic equals the
//! shortest path found independently (to 6e-16; `tools/reference/cylinder_shortest_path.py`).
//! Multi-wrap lengths agree with OpenSim's own geometry recomputed from fresh tangent points to
//! 5e-7 (Park) and 3.4e-5 (arm26's TRIlong).
//!
//! # Differentiability
//!
//! For the geodesic algorithm the wrapped length is continuously differentiable (C1) at the
//! contact transition of an unconstrained object: the wrap starts when the straight line
//! touches the surface, where the tangent points coincide, the arc is zero, and the first
//! derivative of the length equals that of the straight line (the extra length grows like
//! depth^(3/2)). The second derivative is unbounded there, which an interior-point solver
//! tolerates in practice because it is met on a set of measure zero. Non-smooth points that
//! remain, as in OpenSim: a constrained quadrant switching the wrap on while the line is clear
//! of the surface (a jump in length), a cylinder wrap dropped at its ends (a jump), and the
//! choice between tangent-point pairs when the line passes near the axis. The ellipsoid's
//! wrapping plane blends two heuristics and can turn quickly: arm26's BIClong has
//! `dL/dq` = 0.26 m about the shoulder at one sampled pose, where OpenSim's force-based moment
//! arm (which holds the tangent points fixed) is 0.018 m. The derivatives here are exact
//! derivatives of the length that is computed (they match OpenSim's finite differences), so an
//! optimiser sees that steepness; the per-muscle errors are printed by the tests.
//!
//! All quantities are in the object's frame: cylinder axis along z, centred at the origin;
//! ellipsoid semi-axes along x, y, z.
//!
//! This file holds the public types and [`WrapObject::wrap_line`]'s dispatch; each surface has
//! its own file (`cylinder`, `sphere`, `ellipsoid` and the ellipsoid's `ellipsoid_section` and
//! `ellipsoid_closest`), OpenSim's algorithm variant is in `cylinder_opensim` and
//! `ellipsoid_opensim`, and the shared vector helpers and root solver in `math`.

mod cylinder;
mod cylinder_opensim;
mod ellipsoid;
mod ellipsoid_closest;
mod ellipsoid_opensim;
mod ellipsoid_section;
mod math;
mod sphere;

use crate::scalar::Real;
use crate::spatial::{Transform, Vec3};

/// The surface of a wrap object, in its own frame.
#[derive(Clone, Debug, PartialEq)]
pub enum WrapShape {
    /// Axis along z, centred at the origin; `length` only limits where tangent points may lie.
    Cylinder { radius: f64, length: f64 },
    Sphere { radius: f64 },
    /// Semi-axes along x, y and z.
    Ellipsoid { radii: [f64; 3] },
}

/// OpenSim's `quadrant`: the whole object, or only the half where one coordinate of the
/// object's frame has the given sign (`"+x"`, `"-y"`, ...).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quadrant {
    All,
    Half { axis: usize, positive: bool },
}

impl Quadrant {
    /// OpenSim's spelling: `all`, `x`, `+x`, `-x`, ... (upper case accepted).
    pub fn parse(s: &str) -> Option<Quadrant> {
        let s = s.trim();
        if s.eq_ignore_ascii_case("all") || s == "Unassigned" || s.is_empty() {
            return Some(Quadrant::All);
        }
        let (positive, rest) = match s.as_bytes()[0] {
            b'-' => (false, &s[1..]),
            b'+' => (true, &s[1..]),
            _ => (true, s),
        };
        let axis = match rest {
            "x" | "X" => 0,
            "y" | "Y" => 1,
            "z" | "Z" => 2,
            _ => return None,
        };
        Some(Quadrant::Half { axis, positive })
    }
    fn axis_sign(&self) -> Option<(usize, i32)> {
        match *self {
            Quadrant::All => None,
            Quadrant::Half { axis, positive } => Some((axis, if positive { 1 } else { -1 })),
        }
    }
}

/// OpenSim's `PathWrap` method: how an ellipsoid chooses its wrapping plane (cylinders and
/// spheres ignore it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WrapMethod {
    #[default]
    Hybrid,
    Midpoint,
    Axial,
}

/// See the module documentation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WrapAlgorithm {
    #[default]
    Geodesic,
    OpenSim,
}

/// A wrapping surface fixed on a body.
#[derive(Clone, Debug, PartialEq)]
pub struct WrapObject {
    pub name: String,
    pub body: usize,
    /// The object's frame in the body frame (OpenSim `translation`, `xyz_body_rotation`, and
    /// the offset of the frame that holds the object, if not the body itself).
    pub frame: Transform<f64>,
    pub shape: WrapShape,
    pub quadrant: Quadrant,
    /// OpenSim's `active`: an inactive object never wraps.
    pub active: bool,
}

/// What happened to a segment (OpenSim's `WrapAction`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WrapStatus {
    NoWrap,
    /// An end point is inside the object; the segment stays straight.
    InsideRadius,
    /// The segment may wrap; among several candidate segments the one whose length grows least
    /// is taken.
    Wrapped,
    /// The straight segment passes through the object: it must wrap.
    Mandatory,
}

/// A wrapped segment: tangent points (object frame) and the length on the surface between them.
#[derive(Clone, Copy, Debug)]
pub struct Wrapping<T> {
    pub r1: Vec3<T>,
    pub r2: Vec3<T>,
    pub arc: T,
}

/// Per-call settings of [`WrapObject::wrap_line`].
#[derive(Clone, Copy, Debug)]
pub struct WrapContext {
    pub algorithm: WrapAlgorithm,
    pub method: WrapMethod,
    /// The path has exactly one wrap object (OpenSim then skips its cylinder tangency loop).
    pub single_wrap: bool,
}

impl WrapObject {
    /// Dimensions must be finite and positive, the frame finite.
    pub fn validate(&self) -> Result<(), String> {
        let bad = |what: &str| Err(format!("wrap object '{}': {what}", self.name));
        match &self.shape {
            WrapShape::Cylinder { radius, length } => {
                if !(radius.is_finite() && *radius > 0.0) {
                    return bad(&format!("radius must be positive, found {radius}"));
                }
                if !(length.is_finite() && *length >= 0.0) {
                    return bad(&format!("length must be >= 0, found {length}"));
                }
            }
            WrapShape::Sphere { radius } => {
                if !(radius.is_finite() && *radius > 0.0) {
                    return bad(&format!("radius must be positive, found {radius}"));
                }
            }
            WrapShape::Ellipsoid { radii } => {
                if radii.iter().any(|r| !(r.is_finite() && *r > 0.0)) {
                    return bad(&format!("dimensions must be positive, found {radii:?}"));
                }
            }
        }
        let t = &self.frame;
        if t.pos.0.iter().chain(t.rot.0.iter().flatten()).any(|v| !v.is_finite()) {
            return bad("frame is not finite");
        }
        Ok(())
    }

    /// Wrap the segment `p1 -> p2` (object frame). `Some` exactly when the status is
    /// [`WrapStatus::Wrapped`] or [`WrapStatus::Mandatory`].
    pub fn wrap_line<T: Real>(&self, p1: &Vec3<T>, p2: &Vec3<T>, ctx: &WrapContext) -> (WrapStatus, Option<Wrapping<T>>) {
        match &self.shape {
            WrapShape::Cylinder { radius, length } => cylinder::cylinder(*radius, *length, self.quadrant, p1, p2, ctx),
            WrapShape::Sphere { radius } => sphere::sphere(*radius, self.quadrant, p1, p2),
            WrapShape::Ellipsoid { radii } => ellipsoid::ellipsoid(*radii, self.quadrant, p1, p2, ctx),
        }
    }
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod random_tests;
