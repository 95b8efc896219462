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

use crate::scalar::Real;
use crate::spatial::{Transform, Vec3};
use std::f64::consts::PI;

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
            WrapShape::Cylinder { radius, length } => cylinder(*radius, *length, self.quadrant, p1, p2, ctx),
            WrapShape::Sphere { radius } => sphere(*radius, self.quadrant, p1, p2),
            WrapShape::Ellipsoid { radii } => ellipsoid(*radii, self.quadrant, p1, p2, ctx),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Small vector helpers (OpenSim's WrapMath, generic over the scalar).

const ROUNDOFF_ERROR: f64 = 0.000_000_000_000_2;
const LINE_EPSILON: f64 = 0.00001;

fn c3<T: Real>(x: f64, y: f64, z: f64) -> Vec3<T> {
    Vec3::cst([x, y, z])
}

fn norm2<T: Real>(v: &Vec3<T>) -> T {
    v.dot(v)
}

/// Norm that is zero (with zero derivative) for the zero vector.
fn safe_norm<T: Real>(v: &Vec3<T>) -> T {
    let n2 = norm2(v);
    if n2.re() == 0.0 {
        T::zero()
    } else {
        n2.sqrt()
    }
}

/// Unit vector and length; the zero vector stays zero.
fn normalize<T: Real>(v: &Vec3<T>) -> (Vec3<T>, T) {
    let n = safe_norm(v);
    if n.re() == 0.0 {
        (Vec3::zero(), n)
    } else {
        (v.scale(n.recip()), n)
    }
}

fn unit<T: Real>(v: &Vec3<T>) -> Vec3<T> {
    normalize(v).0
}

fn dsign(v: f64) -> i32 {
    if v >= 0.0 {
        1
    } else {
        -1
    }
}

/// Angle between two vectors in [0, pi], as `atan2(|u x v|, u . v)`: the same value as
/// OpenSim's `acos` of the normalised dot product, without its loss of precision (and infinite
/// derivative) near 0 and pi.
fn angle_between<T: Real>(u: &Vec3<T>, v: &Vec3<T>) -> T {
    let c = u.dot(v);
    let s = safe_norm(&u.cross(v));
    if s.re() == 0.0 {
        T::cst(if c.re() >= 0.0 { 0.0 } else { PI })
    } else {
        s.atan2(c)
    }
}

/// Closest point on the line through `line_pt` along `line` (not necessarily unit) to `pt`, and
/// its parameter in units of `line` (WrapMath::GetClosestPointOnLineToPoint).
fn closest_on_line<T: Real>(pt: &Vec3<T>, line_pt: &Vec3<T>, line: &Vec3<T>) -> (Vec3<T>, T) {
    let l2 = norm2(line);
    if l2.re() == 0.0 {
        return (*line_pt, T::zero());
    }
    let t = (*pt - *line_pt).dot(line) / l2;
    (*line_pt + line.scale(t), t)
}

fn det3<T: Real>(a: &Vec3<T>, b: &Vec3<T>, c: &Vec3<T>) -> T {
    a.dot(&b.cross(c))
}

struct LineIntersection<T> {
    /// Point on the first line closest to the second, and its parameter (0 at p1, 1 at p2).
    near1: Vec3<T>,
    s: T,
    /// Point on the second line closest to the first.
    near2: Vec3<T>,
}

/// WrapMath::IntersectLines: `None` when the lines are parallel.
fn intersect_lines<T: Real>(p1: &Vec3<T>, p2: &Vec3<T>, p3: &Vec3<T>, p4: &Vec3<T>) -> Option<LineIntersection<T>> {
    let (v1, mag1) = normalize(&(*p2 - *p1));
    let (v2, _mag2) = normalize(&(*p4 - *p3));
    let cross = v1.cross(&v2);
    let denom = norm2(&cross);
    if denom.re().abs() <= ROUNDOFF_ERROR || mag1.re() == 0.0 {
        return None;
    }
    let d = *p3 - *p1;
    let t = det3(&d, &v1, &cross) / denom;
    let near2 = *p3 + v2.scale(t);
    let s = det3(&d, &v2, &cross) / denom;
    let near1 = *p1 + v1.scale(s);
    Some(LineIntersection { near1, s: s / mag1, near2 })
}

/// WrapMath::IntersectLineSegPlane: the plane is `plane . x + d = 0`.
fn intersect_seg_plane<T: Real>(pt1: &Vec3<T>, pt2: &Vec3<T>, plane: &Vec3<T>, d: T) -> Option<Vec3<T>> {
    let vec = *pt2 - *pt1;
    let dot = vec.dot(plane);
    if dot.re().abs() < LINE_EPSILON {
        return None;
    }
    let t = (-d - plane.dot(pt1)) / dot;
    if t.re() < -LINE_EPSILON || t.re() > 1.0 + LINE_EPSILON {
        return None;
    }
    Some(*pt1 + vec.scale(t))
}

/// Rotation of `v` by `angle` about the unit `axis` (Rodrigues).
fn rotate<T: Real>(v: &Vec3<T>, axis: &Vec3<T>, angle: T) -> Vec3<T> {
    let (s, c) = (angle.sin(), angle.cos());
    v.scale(c) + axis.cross(v).scale(s) + axis.scale(axis.dot(v) * (T::one() - c))
}

// ---------------------------------------------------------------------------------------------
// Cylinder.

fn cylinder<T: Real>(
    radius: f64,
    length: f64,
    quadrant: Quadrant,
    p1: &Vec3<T>,
    p2: &Vec3<T>,
    ctx: &WrapContext,
) -> (WrapStatus, Option<Wrapping<T>>) {
    let r = radius;
    let r_sq = r * r;
    let dn: Vec3<T> = c3(0.0, 0.0, 1.0);
    let axial_dist2 = |p: &Vec3<T>| p.0[0] * p.0[0] + p.0[1] * p.0[1];
    if axial_dist2(p1).re() < r_sq || axial_dist2(p2).re() < r_sq {
        return (WrapStatus::InsideRadius, None);
    }
    let half = 0.5 * length;
    let near = intersect_lines(p1, p2, &c3(0.0, 0.0, -half), &c3(0.0, 0.0, half));
    // The line passes within the radius of the axis, between p1 and p2.
    let crosses = near
        .as_ref()
        .is_some_and(|n| norm2(&(n.near1 - n.near2)).re() < r_sq && n.s.re() > 0.0 && n.s.re() < 1.0);
    let constraint = quadrant.axis_sign();
    let mut status = WrapStatus::Wrapped;
    if constraint.is_none() {
        if crosses {
            status = WrapStatus::Mandatory;
        } else {
            return (WrapStatus::NoWrap, None);
        }
    }
    // Points on the axis closest to p1 and p2, and the two tangent-point candidates of each in
    // the cross-section through it.
    let p11 = Vec3::new(T::zero(), T::zero(), p1.0[2]);
    let p22 = Vec3::new(T::zero(), T::zero(), p2.0[2]);
    let candidates = |p: &Vec3<T>, pa: &Vec3<T>| -> (Vec3<T>, Vec3<T>, T) {
        let (vv, dist) = normalize(&(*p - *pa));
        let d = (dist.recip() * r) * r; // r sin(theta), sin(theta) = r / dist
        let pp = *pa + vv.scale(d);
        let h = (T::cst(r_sq) - d * d).sqrt();
        let uu = dn.cross(&vv);
        (pp + uu.scale(h), pp - uu.scale(h), dist)
    };
    let (r1a, r1b, p11_dist) = candidates(p1, &p11);
    let (r2a, r2b, p22_dist) = candidates(p2, &p22);

    let (mut r1, mut r2);
    let mut far_side_wrap = false;
    let mut long_wrap = false;
    if let Some((ax, sign)) = constraint {
        let s1 = dsign(p1.0[ax].re());
        let s2 = dsign(p2.0[ax].re());
        if s1 == sign || s2 == sign {
            if crosses {
                status = WrapStatus::Mandatory;
            } else {
                match &near {
                    Some(n) if s1 != s2 && dsign(n.near1.0[ax].re()) != sign => status = WrapStatus::Wrapped,
                    _ => return (WrapStatus::NoWrap, None),
                }
            }
        }
        let (r1am, r1bm, r2am, r2bm) = (r1a - p11, r1b - p11, r2a - p22, r2b - p22);
        let alpha = angle_between(&r1am, &r2bm).re();
        let beta = angle_between(&r1bm, &r2am).re();
        let on = |v: &Vec3<T>| dsign(v.0[ax].re()) == sign;
        let pick_b_a = |far: bool| (r1b, r2a, far);
        let pick_a_b = |far: bool| (r1a, r2b, far);
        let (x1, x2, far) = if on(&r1a) && on(&r1b) {
            if on(&r2a) {
                pick_b_a(alpha <= beta)
            } else {
                pick_a_b(alpha > beta)
            }
        } else if on(&r1a) {
            pick_a_b(alpha > beta)
        } else if on(&r1b) {
            pick_b_a(alpha <= beta)
        } else if on(&r2a) {
            pick_b_a(alpha <= beta)
        } else if on(&r2b) {
            pick_a_b(alpha > beta)
        } else if alpha > beta {
            pick_a_b(true)
        } else {
            pick_b_a(true)
        };
        r1 = x1;
        r2 = x2;
        far_side_wrap = far;
        // A wrap over more than half the cylinder.
        let sum_musc = (r1 - *p1) + (r2 - *p2);
        let sum_r = (r1 - p11) + (r2 - p22);
        long_wrap = sum_r.dot(&sum_musc).re() < 0.0;
    } else {
        let (r1am, r1bm, r2am, r2bm) = (unit(&(r1a - p11)), unit(&(r1b - p11)), unit(&(r2a - p22)), unit(&(r2b - p22)));
        let d1 = r1am.dot(&r2am).re();
        let d2 = r1am.dot(&r2bm).re();
        let d3 = r1bm.dot(&r2am).re();
        let d4 = r1bm.dot(&r2bm).re();
        (r1, r2) = if d1 > d2 && d1 > d3 && d1 > d4 {
            (r1a, r2a)
        } else if d2 > d3 && d2 > d4 {
            (r1a, r2b)
        } else if d3 > d4 {
            (r1b, r2a)
        } else {
            (r1b, r2b)
        };
    }

    match ctx.algorithm {
        WrapAlgorithm::Geodesic => {
            // Unrolled, the geodesic with its two tangent lines is one straight line: the axial
            // positions of r1 and r2 divide the height difference in proportion to the
            // cross-section lengths before them.
            let uu = unit(&(r1 - p11));
            let vv = unit(&(r2 - p22));
            let mut theta = angle_between(&uu, &vv);
            if long_wrap {
                theta = T::cst(2.0 * PI) - theta;
            }
            let l1 = (p11_dist * p11_dist - r_sq).sqrt();
            let l2 = (p22_dist * p22_dist - r_sq).sqrt();
            let arc_xy = theta * r;
            let h = l1 + arc_xy + l2;
            let dz = p2.0[2] - p1.0[2];
            let slope = dz / h;
            r1.0[2] = p1.0[2] + slope * l1;
            r2.0[2] = p1.0[2] + slope * (l1 + arc_xy);
            if beyond_ends(&r1, &r2, half) {
                return (WrapStatus::NoWrap, None);
            }
            let arc = arc_xy * (slope * slope + 1.0).sqrt();
            (status, Some(Wrapping { r1, r2, arc }))
        }
        WrapAlgorithm::OpenSim => {
            opensim_axial_slide(p1, p2, &mut r1, &mut r2, &p11, &p22, p11_dist, p22_dist, r, far_side_wrap);
            if beyond_ends(&r1, &r2, half) {
                return (WrapStatus::NoWrap, None);
            }
            let arc = opensim_spiral(p1, p2, &mut r1, &mut r2, r, long_wrap, ctx.single_wrap);
            (status, Some(Wrapping { r1, r2, arc }))
        }
    }
}

fn beyond_ends<T: Real>(r1: &Vec3<T>, r2: &Vec3<T>, half: f64) -> bool {
    let out = |z: f64| z < -half || z > half;
    out(r1.0[2].re()) && out(r2.0[2].re())
}

/// OpenSim's axial placement of the preliminary tangent points: intersect the lines through
/// them parallel to the axis with the plane through p1, p2 and an apex point on the surface.
#[allow(clippy::too_many_arguments)]
fn opensim_axial_slide<T: Real>(
    p1: &Vec3<T>,
    p2: &Vec3<T>,
    r1: &mut Vec3<T>,
    r2: &mut Vec3<T>,
    p11: &Vec3<T>,
    p22: &Vec3<T>,
    p11_dist: T,
    p22_dist: T,
    r: f64,
    far_side_wrap: bool,
) {
    let dn: Vec3<T> = c3(0.0, 0.0, 1.0);
    let t = p11_dist / (p11_dist + p22_dist);
    let mpt = *p1 + (*p2 - *p1).scale(t);
    let axispt = Vec3::new(T::zero(), T::zero(), mpt.0[2]);
    let l1 = unit(&(*p1 - axispt));
    let l2 = unit(&(*p2 - axispt));
    let pn = unit(&l1.cross(&l2));
    let vert1 = unit(&dn.cross(&pn));
    let vert2 = unit(&pn.cross(&dn));
    let apex1 = axispt + vert1.scale(T::cst(r));
    let apex2 = axispt + vert2.scale(T::cst(r));
    let dist1 = norm2(&(mpt - apex1)).re();
    let dist2 = norm2(&(mpt - apex2)).re();
    let apex = if far_side_wrap == (dist1 < dist2) { apex2 } else { apex1 };
    let uu = unit(&(*p1 - apex));
    let vv = unit(&(*p2 - apex));
    let plane = unit(&uu.cross(&vv));
    let d = -p1.dot(&plane);
    let ten = dn.scale(T::cst(10.0));
    // OpenSim passes p22 (r1) and p11 (r2), points of the axis, as the direction of a line
    // through p11 (p22): that is the axis itself unless the point is exactly the origin, which
    // round-off in OpenSim's frame changes makes it practically never; the axis is used here.
    if let Some(r1p) = intersect_seg_plane(&(*r1 - ten), &(*r1 + ten), &plane, d) {
        let (r1a, _) = closest_on_line(&r1p, p11, &dn);
        if norm2(&(r1a - *p22)).re() < norm2(&(*p11 - *p22)).re() {
            *r1 = r1p;
        }
    }
    if let Some(r2p) = intersect_seg_plane(&(*r2 - ten), &(*r2 + ten), &plane, d) {
        let (r2a, _) = closest_on_line(&r2p, p22, &dn);
        if norm2(&(r2a - *p11)).re() < norm2(&(*p22 - *p11)).re() {
            *r2 = r2p;
        }
    }
}

/// OpenSim's `_make_spiral_path`: the helix length between r1 and r2, after sliding them
/// axially toward tangency (to 0.1 degree, at most 100 passes) unless the path has a single
/// wrap object.
fn opensim_spiral<T: Real>(p1: &Vec3<T>, p2: &Vec3<T>, r1: &mut Vec3<T>, r2: &mut Vec3<T>, r: f64, long_wrap: bool, single_wrap: bool) -> T {
    let dn: Vec3<T> = c3(0.0, 0.0, 1.0);
    let sense = if long_wrap { -1.0 } else { 1.0 };
    let mut iterations = 0;
    loop {
        let r1a = Vec3::new(T::zero(), T::zero(), r1.0[2]);
        let r2a = Vec3::new(T::zero(), T::zero(), r2.0[2]);
        let axial_vec = r2a - r1a;
        let axial_dist = safe_norm(&axial_vec);
        let uu = (*r1 - r1a).scale(T::cst(1.0 / r));
        let vv = (*r2 - r2a).scale(T::cst(1.0 / r));
        let mut theta = angle_between(&uu, &vv);
        if long_wrap {
            theta = T::cst(2.0 * PI) - theta;
        }
        let x = theta * r;
        let len = (x * x + axial_dist * axial_dist).sqrt();
        if single_wrap {
            return len;
        }
        let n_seg = ((len.re() / 0.002) as i64).max(1);
        if n_seg < 2 || iterations >= 100 {
            return len;
        }
        let ax = unit(&uu.cross(&vv));
        let spiral = |t: f64| -> Vec3<T> {
            let radial = rotate(&uu, &ax, theta * (sense * t)).scale(T::cst(r));
            r1a + radial + axial_vec.scale(T::cst(t))
        };
        let t = 1.0 / n_seg as f64;
        let w1 = spiral(t);
        let adjusted1 = adjust_tangent_point(p1, &dn, r1, &w1);
        let w2 = spiral(1.0 - t);
        let adjusted2 = adjust_tangent_point(p2, &dn, r2, &w2);
        if adjusted1 || adjusted2 {
            iterations += 1;
            continue;
        }
        return len;
    }
}

/// OpenSim's `_adjust_tangent_point`: slide `r1` along the axis (over-relaxed by 1.5) when the
/// line from `pt1` and the first helix step differ in angle to the axis by more than 0.1 deg.
fn adjust_tangent_point<T: Real>(pt1: &Vec3<T>, dn: &Vec3<T>, r1: &mut Vec3<T>, w1: &Vec3<T>) -> bool {
    let pr = unit(&(*r1 - *pt1));
    let rw = unit(&(*w1 - *r1));
    let alpha = angle_between(&pr, dn).re();
    let omega = angle_between(&rw, dn).re();
    if (alpha - omega).abs() <= 0.1_f64.to_radians() {
        return false;
    }
    let (p1a, _) = closest_on_line(pt1, r1, dn);
    let (w1a, _) = closest_on_line(w1, r1, dn);
    if let Some(n) = intersect_lines(pt1, w1, &p1a, &w1a) {
        *r1 = *r1 + (n.near2 - *r1).scale(T::cst(1.5));
    }
    true
}

// ---------------------------------------------------------------------------------------------
// Sphere.

fn sphere<T: Real>(radius: f64, quadrant: Quadrant, p1: &Vec3<T>, p2: &Vec3<T>) -> (WrapStatus, Option<Wrapping<T>>) {
    let r = radius;
    let (n1, n2) = (safe_norm(p1), safe_norm(p2));
    if n1.re() < r || n2.re() < r {
        return (WrapStatus::InsideRadius, None);
    }
    // Intersections of the line p2 + l (p1 - p2) with the sphere.
    let ri = *p1 - *p2;
    let mp = -*p2;
    let a = ri.dot(&ri);
    let b = mp.dot(&ri) * -2.0;
    let c = mp.dot(&mp) - r * r;
    let disc = b * b - a * c * 4.0;
    if disc.re() < 0.0 {
        return (WrapStatus::NoWrap, None);
    }
    let l1 = ((-b + disc.sqrt()) / (a * 2.0)).re();
    let l2 = ((-b - disc.sqrt()) / (a * 2.0)).re();
    if !(0.0 < l1 && l1 < 1.0) || !(0.0 < l2 && l2 < 1.0) || l1 < l2 {
        return (WrapStatus::NoWrap, None);
    }
    let mut status = WrapStatus::Wrapped;
    let p1p2 = unit(&ri);
    let np2 = unit(p2);
    let hp2 = p1p2.cross(&np2);
    // OpenSim reuses the previous call's tangent points when the line passes within 1e-5 of the
    // centre (any great circle then fits); Cadence keeps no history, so the segment stays
    // straight in that case.
    if safe_norm(&hp2).re() < 0.00001 {
        return (WrapStatus::NoWrap, None);
    }
    let n = unit(&hp2);
    // Tangent candidates of a point p: in the plane with normal n, at angle +-asin(r/|p|) from
    // the direction to the centre, at the tangent distance |p| cos(a).
    let cands = |p: &Vec3<T>, np: T| -> (Vec3<T>, Vec3<T>) {
        let y = unit(&(-*p));
        let z = n.cross(&y);
        let a1 = (np.recip() * r).asin();
        let (c, s) = (a1.cos(), a1.sin());
        let d = np * c;
        (*p + (y.scale(c) - z.scale(s)).scale(d), *p + (y.scale(c) + z.scale(s)).scale(d))
    };
    let (r1a, r1b) = cands(p1, n1);
    let (r2a, r2b) = cands(p2, n2);
    let (r1am, r1bm, r2am, r2bm) = (unit(&r1a), unit(&r1b), unit(&r2a), unit(&r2b));
    let j1 = r1am.dot(&r2am).re();
    let j2 = r1am.dot(&r2bm).re();
    let j3 = r1bm.dot(&r2am).re();
    let j4 = r1bm.dot(&r2bm).re();
    let (mut r1, mut r2, mut r11, mut r22) = if j1 > j2 && j1 > j3 && j1 > j4 {
        (r1a, r2a, r1b, r2b)
    } else if j2 > j3 && j2 > j4 {
        (r1a, r2b, r1b, r2a)
    } else if j3 > j4 {
        (r1b, r2a, r1a, r2b)
    } else {
        (r1b, r2b, r1a, r2a)
    };
    let mut far_side_wrap = false;
    if let Some((ax, sign)) = quadrant.axis_sign() {
        let s1 = dsign(p1.0[ax].re());
        let s2 = dsign(p2.0[ax].re());
        if s1 == sign || s2 == sign {
            // Closest point of the line to the centre, parameter from p1 toward p2.
            // OpenSim's parameter is a distance (p1p2 is a unit vector) compared with 0..1.
            let (mm, tt) = closest_on_line(&Vec3::zero(), p1, &p1p2);
            let tt = -tt.re();
            if norm2(&mm).re() < r * r && tt > 0.0 && tt < 1.0 {
                status = WrapStatus::Mandatory;
            } else if s1 != s2 && dsign(mm.0[ax].re()) != sign {
                status = WrapStatus::Wrapped;
            } else {
                return (WrapStatus::NoWrap, None);
            }
        }
        if s1 != sign || s2 != sign {
            let mut wrapaxis = [0.0; 3];
            wrapaxis[ax] = sign as f64;
            let wrapaxis: Vec3<T> = Vec3::cst(wrapaxis);
            let sum_musc = unit(&(-*p1 - *p2));
            if r1am.dot(&sum_musc).re() > r1bm.dot(&sum_musc).re() {
                r1 = r1a;
                r11 = r1b;
            } else {
                r1 = r1b;
                r11 = r1a;
            }
            if r2am.dot(&sum_musc).re() > r2bm.dot(&sum_musc).re() {
                r2 = r2a;
                r22 = r2b;
            } else {
                r2 = r2b;
                r22 = r2a;
            }
            let sum_musc = unit(&((r1 - *p1) + (r2 - *p2)));
            if sum_musc.dot(&wrapaxis).re() < 0.0 {
                r1 = r11;
                r2 = r22;
            }
            let sum_musc = (r1 - *p1) + (r2 - *p2);
            let sum_r = r1 + r2;
            if sum_r.dot(&sum_musc).re() < 0.0 {
                far_side_wrap = true;
            }
        }
    }
    let _ = (&mut r11, &mut r22);
    let mut angle = angle_between(&r1, &r2);
    if far_side_wrap {
        // OpenSim 4.6 stores -(2 pi - angle) here, a negative length; the surface path is the
        // positive one.
        angle = T::cst(2.0 * PI) - angle;
    }
    (status, Some(Wrapping { r1, r2, arc: angle * r }))
}

// ---------------------------------------------------------------------------------------------
// Ellipsoid (OpenSim's WrapEllipsoid), in coordinates scaled by `factor` so that the radii are
// about 1.

const MU_BLEND_MIN: f64 = 0.7073;
const MU_BLEND_MAX: f64 = 0.9;
const NUM_FAN_SAMPLES: usize = 300;
const SV_BOUNDARY_BLEND: f64 = 0.3;

struct Ellipsoid {
    /// Scaled semi-axes.
    a: [f64; 3],
    /// Unscaled semi-axes (OpenSim compares these when it picks a special-case plane).
    dims: [f64; 3],
}

fn ellipsoid<T: Real>(radii: [f64; 3], quadrant: Quadrant, p1_in: &Vec3<T>, p2_in: &Vec3<T>, ctx: &WrapContext) -> (WrapStatus, Option<Wrapping<T>>) {
    let factor = 3.0 / (radii[0] + radii[1] + radii[2]);
    let e = Ellipsoid { a: [radii[0] * factor, radii[1] * factor, radii[2] * factor], dims: radii };
    let a = e.a;
    let p1 = p1_in.scale(T::cst(factor));
    let p2 = p2_in.scale(T::cst(factor));
    let level = |p: &Vec3<T>| (0..3).fold(T::cst(-1.0), |acc, i| acc + (p.0[i] / a[i]) * (p.0[i] / a[i]));
    let p1e = level(&p1);
    let p2e = level(&p2);
    if p1e.re() < -0.0001 || p2e.re() < -0.0001 {
        return (WrapStatus::InsideRadius, None);
    }
    let p1p2 = p1 - p2;
    let ppm = unit(&p1).dot(&unit(&p2)).re() - 1.0;
    if ppm.abs() < 0.0001 {
        return (WrapStatus::NoWrap, None);
    }
    let f1 = Vec3::new(p1p2.0[0] / a[0], p1p2.0[1] / a[1], p1p2.0[2] / a[2]);
    let f2 = Vec3::new(p2.0[0] / a[0], p2.0[1] / a[1], p2.0[2] / a[2]);
    let aa = f1.dot(&f1);
    let bb = f1.dot(&f2) * 2.0;
    let cc = f2.dot(&f2) - 1.0;
    let disc = bb * bb - aa * cc * 4.0;
    if disc.re() < 0.0 {
        return (WrapStatus::NoWrap, None);
    }
    let l1 = (-bb + disc.sqrt()) / (aa * 2.0);
    let l2 = (-bb - disc.sqrt()) / (aa * 2.0);
    if !(0.0 < l1.re() && l1.re() < 1.0) || !(0.0 < l2.re() && l2.re() < 1.0) {
        return (WrapStatus::NoWrap, None);
    }
    // Where the line enters and leaves the ellipsoid.
    let x1 = p2 + p1p2.scale(l1);
    let x2 = p2 + p1p2.scale(l2);
    let r1r2 = x2 - x1;

    // ---- the wrapping plane: a surface point c1 on the side the path goes round.
    // mu and the weights derived from it blend the Frans and fan solutions continuously, so
    // they are kept in the generic scalar.
    let dir = unit(&p1p2);
    let mut mu = [dir.0[0].abs(), dir.0[1].abs(), dir.0[2].abs()];
    let mut best = 0;
    for i in 1..3 {
        if mu[i].re() > mu[best].re() {
            best = i;
        }
    }
    // Frans' technique: sv where the line crosses the plane of the most parallel axis.
    let t_best = -x1.0[best] / r1r2.0[best];
    let frans_sv = x1 + r1r2.scale(t_best);
    let method = ctx.method;
    let mut fan_weight: Option<T> = None;
    let mut c1: Vec3<T>;
    let _sv: Vec3<T>;
    if method == WrapMethod::Hybrid || method == WrapMethod::Axial {
        let tb = t_best.re();
        if method == WrapMethod::Hybrid && mu[best].re() > MU_BLEND_MIN {
            // Fade the Frans solution out when its sv nears the ends of the chord.
            let s = if !(0.0..=1.0).contains(&tb) {
                T::zero()
            } else if tb < SV_BOUNDARY_BLEND {
                t_best / SV_BOUNDARY_BLEND
            } else if tb > 1.0 - SV_BOUNDARY_BLEND {
                (-t_best + 1.0) / SV_BOUNDARY_BLEND
            } else {
                T::one()
            };
            if s.re() < 1.0 {
                mu[best] = s * (mu[best] - MU_BLEND_MIN) + MU_BLEND_MIN;
            }
        }
        let frans_c1 = e.closest_point(&frans_sv, Some(best));
        c1 = frans_c1;
        let mut sv = frans_sv;
        if method == WrapMethod::Hybrid && mu[best].re() < MU_BLEND_MAX {
            // The fan: average the directions from chord points to their closest surface points.
            let mid = x1 + r1r2.scale(T::cst(0.5));
            let mut v_sum = Vec3::zero();
            for i in 1..NUM_FAN_SAMPLES - 1 {
                let tt = i as f64 / NUM_FAN_SAMPLES as f64;
                let s = x1 + r1r2.scale(T::cst(tt));
                let c = e.closest_point(&s, None);
                v_sum = v_sum + unit(&(c - s));
            }
            let v_sum = unit(&v_sum);
            let fan_c1 = mid + v_sum;
            if mu[best].re() <= MU_BLEND_MIN {
                c1 = e.closest_point(&fan_c1, None);
                sv = mid;
                fan_weight = Some(T::one());
            } else {
                let tt = (mu[best] - MU_BLEND_MIN) / (MU_BLEND_MAX - MU_BLEND_MIN);
                let fc = e.closest_point(&fan_c1, None);
                let blend = c1.scale(tt) + fc.scale(-tt + 1.0);
                sv = sv.scale(tt) + mid.scale(-tt + 1.0);
                c1 = e.closest_point(&blend, None);
                fan_weight = Some(-tt + 1.0);
            }
        }
        _sv = sv;
    } else {
        let sv = x1 + (x2 - x1).scale(T::cst(0.5));
        c1 = e.closest_point(&sv, None);
        _sv = sv;
    }
    // Starting guesses for the tangent points (OpenSim starts its iteration at c1).
    let use_c1 = method != WrapMethod::Axial || (t_best.re() > 0.0 && t_best.re() < 1.0);
    let (mut g1, mut g2) = if use_c1 { (c1, c1) } else { (x1, x2) };
    if let Some((ax, sign)) = quadrant.axis_sign() {
        if dsign(c1.0[ax].re()) != sign {
            // Flip c1 to the active half, then pull it toward the boundary by the fan weight.
            c1.0[ax] = -c1.0[ax];
            g1 = c1;
            g2 = c1;
            let mut fw = fan_weight.unwrap_or_else(|| -(mu[best] - MU_BLEND_MIN) / (MU_BLEND_MAX - MU_BLEND_MIN) + 1.0);
            if fw.re() > 1.0 {
                fw = T::one();
            }
            if fw.re() > 0.0 {
                c1.0[ax] = c1.0[ax] * (-fw + 1.0);
                c1 = e.closest_point(&c1, None);
            }
        }
    }
    let vs = unit(&p1p2.cross(&(p1 - c1)));
    let vs4 = -vs.dot(&c1);
    let section = Section::new(&a, &vs, vs4);
    let r1 = if p1e.re().abs() < 0.0001 { p1 } else { section.tangent_point(&p1, &g1) };
    let r2 = if p2e.re().abs() < 0.0001 { p2 } else { section.tangent_point(&p2, &g2) };

    // ---- the path on the surface between r1 and r2.
    let constrained = quadrant.axis_sign().is_some();
    let arc = match ctx.algorithm {
        WrapAlgorithm::OpenSim => {
            let mut far = false;
            loop {
                let pts = opensim_ellipsoid_polyline(&r1, &r2, &a, &vs, vs4, far, factor);
                if constrained && pts.len() > 2 && !far && wrong_way(&p1, &p2, &r1, &r2, &(pts[1] - r1), &(pts[pts.len() - 2] - r2)) {
                    far = true;
                    continue;
                }
                let mut len = T::zero();
                for w in pts.windows(2) {
                    len += safe_norm(&(w[1] - w[0]));
                }
                break len;
            }
        }
        WrapAlgorithm::Geodesic => {
            let (mut angle, d1, d2) = section.arc_between(&r1, &r2, &a, &vs, vs4);
            if constrained && wrong_way(&p1, &p2, &r1, &r2, &d1, &d2) {
                angle = if angle.re() > 0.0 { angle - 2.0 * PI } else { angle + 2.0 * PI };
            }
            section.arc_length(&r1, angle)
        }
    };
    let inv = T::cst(1.0 / factor);
    (WrapStatus::Mandatory, Some(Wrapping { r1: r1.scale(inv), r2: r2.scale(inv), arc: arc * inv }))
}

/// OpenSim's wrong-way test: the first (last) step along the surface heads back toward p1 (p2).
fn wrong_way<T: Real>(p1: &Vec3<T>, p2: &Vec3<T>, r1: &Vec3<T>, r2: &Vec3<T>, step1: &Vec3<T>, step2: &Vec3<T>) -> bool {
    unit(&(*p1 - *r1)).dot(&unit(step1)).re() > 0.0 || unit(&(*p2 - *r2)).dot(&unit(step2)).re() > 0.0
}

/// OpenSim's `CalcDistanceOnEllipsoid`: rays from a point `a0` of the plane, at equal angles from
/// r1 to r2 (the far way round if `far`), each cut with the surface; one ray per millimetre of
/// the r1-r2 chord, at most 499 segments. Returns the points (scaled coordinates), r1 and r2
/// included.
fn opensim_ellipsoid_polyline<T: Real>(r1: &Vec3<T>, r2: &Vec3<T>, a: &[f64; 3], vs: &Vec3<T>, vs4: T, far: bool, factor: f64) -> Vec<Vec3<T>> {
    let len = safe_norm(&(*r1 - *r2)).re() / factor;
    if len < 0.001 {
        return vec![*r1, *r2];
    }
    let n_seg = ((len / 0.001) as usize).clamp(1, 499);
    let a0 = ray_origin(vs, vs4);
    let ar1 = unit(&(*r1 - a0));
    let ar2 = unit(&(*r2 - a0));
    let phi0 = angle_between(&ar1, &ar2);
    let dphi = if far { (phi0 - 2.0 * PI) / n_seg as f64 } else { phi0 / n_seg as f64 };
    let vsz = unit(&ar1.cross(&ar2));
    let vsy = vsz.cross(&ar1);
    let mut pts = Vec::with_capacity(n_seg + 1);
    pts.push(*r1);
    for i in 0..n_seg - 1 {
        let phi = dphi * (i + 1) as f64;
        let dir = ar1.scale(phi.cos()) + vsy.scale(phi.sin());
        pts.push(ray_hit(&a0, &dir, a));
    }
    pts.push(*r2);
    pts
}

/// Where the plane `vs . x + vs4 = 0` crosses the coordinate axis most aligned with its normal.
fn ray_origin<T: Real>(vs: &Vec3<T>, vs4: T) -> Vec3<T> {
    let mut imax = 0;
    for i in 1..3 {
        if vs.0[i].re().abs() > vs.0[imax].re().abs() {
            imax = i;
        }
    }
    let mut a0 = Vec3::zero();
    a0.0[imax] = -vs4 / vs.0[imax];
    a0
}

/// The far intersection of the ray `a0 + mu dir` (mu > 0) with the ellipsoid.
fn ray_hit<T: Real>(a0: &Vec3<T>, dir: &Vec3<T>, a: &[f64; 3]) -> Vec3<T> {
    let f1 = Vec3::new(dir.0[0] / a[0], dir.0[1] / a[1], dir.0[2] / a[2]);
    let f2 = Vec3::new(a0.0[0] / a[0], a0.0[1] / a[1], a0.0[2] / a[2]);
    let aa = f1.dot(&f1);
    let bb = f1.dot(&f2) * 2.0;
    let cc = f2.dot(&f2) - 1.0;
    let mu = (-bb + (bb * bb - aa * cc * 4.0).sqrt()) / (aa * 2.0);
    *a0 + dir.scale(mu)
}

/// The ellipse where a plane cuts the ellipsoid, as the image of a circle: in `y = x / a` the
/// ellipsoid is the unit sphere and the plane cuts it in a circle (centre `cy`, radius `rho`,
/// in-plane unit normal `nh`). Tangency is preserved by the scaling, so tangent points are
/// found on the circle in closed form.
struct Section<T> {
    a: [f64; 3],
    nh: Vec3<T>,
    cy: Vec3<T>,
    rho: T,
}

impl<T: Real> Section<T> {
    fn new(a: &[f64; 3], vs: &Vec3<T>, vs4: T) -> Self {
        let n = Vec3::new(vs.0[0] * a[0], vs.0[1] * a[1], vs.0[2] * a[2]);
        let k = safe_norm(&n);
        let nh = n.scale(k.recip());
        let d = -vs4 / k;
        let rho2 = T::one() - d * d;
        let rho = if rho2.re() > 0.0 { rho2.sqrt() } else { T::zero() };
        Section { a: *a, nh, cy: nh.scale(d), rho }
    }
    fn to_y(&self, x: &Vec3<T>) -> Vec3<T> {
        Vec3::new(x.0[0] / self.a[0], x.0[1] / self.a[1], x.0[2] / self.a[2])
    }
    fn to_x(&self, y: &Vec3<T>) -> Vec3<T> {
        Vec3::new(y.0[0] * self.a[0], y.0[1] * self.a[1], y.0[2] * self.a[2])
    }
    /// The tangent point from `p` (in the plane, outside) nearer to `guess`.
    fn tangent_point(&self, p: &Vec3<T>, guess: &Vec3<T>) -> Vec3<T> {
        let py = self.to_y(p);
        let d = py - self.cy;
        // Remove any out-of-plane part left by round-off.
        let d = d - self.nh.scale(self.nh.dot(&d));
        let dd = norm2(&d);
        let rho2 = self.rho * self.rho;
        let along = d.scale(rho2 / dd);
        let h2 = dd - rho2;
        let h = if h2.re() > 0.0 { h2.sqrt() } else { T::zero() };
        let w = self.nh.cross(&d).scale(self.rho * h / dd);
        let ta = self.to_x(&(self.cy + along + w));
        let tb = self.to_x(&(self.cy + along - w));
        if norm2(&(ta - *guess)).re() <= norm2(&(tb - *guess)).re() {
            ta
        } else {
            tb
        }
    }
    /// Unit vectors of the circle's plane: `e1` toward `y`, `e2 = nh x e1`.
    fn basis(&self, y: &Vec3<T>) -> (Vec3<T>, Vec3<T>) {
        let e1 = unit(&(*y - self.cy));
        (e1, self.nh.cross(&e1))
    }
    /// Signed circle angle from r1 to r2 along the arc OpenSim's rays sweep (the short way as
    /// seen from its ray origin), and the directions of the first and last steps of that arc
    /// (from r1 onward, and from r2 back), in scaled coordinates.
    fn arc_between(&self, r1: &Vec3<T>, r2: &Vec3<T>, a: &[f64; 3], vs: &Vec3<T>, vs4: T) -> (T, Vec3<T>, Vec3<T>) {
        let y1 = self.to_y(r1);
        let (e1, e2) = self.basis(&y1);
        let y2 = self.to_y(r2) - self.cy;
        let theta2 = y2.dot(&e2).atan2(y2.dot(&e1));
        // A point halfway along OpenSim's sweep decides which of the two arcs it is.
        let a0 = ray_origin(vs, vs4);
        let ar1 = unit(&(*r1 - a0));
        let ar2 = unit(&(*r2 - a0));
        let phi0 = angle_between(&ar1, &ar2).re();
        let vsz = unit(&ar1.cross(&ar2));
        let vsy = vsz.cross(&ar1);
        let h = 0.5 * phi0;
        let mid = ray_hit(&a0, &(ar1.scale(T::cst(h.cos())) + vsy.scale(T::cst(h.sin()))), a);
        let ym = self.to_y(&mid) - self.cy;
        let theta_m = ym.dot(&e2).re().atan2(ym.dot(&e1).re());
        let t2 = theta2.re();
        // The arc from 0 to theta2 (through zero) that contains theta_m.
        let contains = |lo: f64, hi: f64, t: f64| {
            let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
            (lo..=hi).contains(&t) || (lo..=hi).contains(&(t + 2.0 * PI)) || (lo..=hi).contains(&(t - 2.0 * PI))
        };
        let angle = if contains(0.0, t2, theta_m) {
            theta2
        } else if t2 >= 0.0 {
            theta2 - 2.0 * PI
        } else {
            theta2 + 2.0 * PI
        };
        let s = if angle.re() >= 0.0 { 1.0 } else { -1.0 };
        let d1 = self.to_x(&e2.scale(T::cst(s)));
        let (c, sn) = (angle.cos(), angle.sin());
        let tangent2 = e2.scale(c) - e1.scale(sn);
        let d2 = self.to_x(&tangent2.scale(T::cst(-s)));
        (angle, d1, d2)
    }
    /// Length of the section ellipse from r1 through circle angle `angle` (composite
    /// Gauss-Legendre, 8 nodes per eighth of a turn).
    fn arc_length(&self, r1: &Vec3<T>, angle: T) -> T {
        let (e1, e2) = self.basis(&self.to_y(r1));
        let panels = ((angle.re().abs() / (PI / 4.0)).ceil() as usize).max(1);
        let mut total = T::zero();
        for p in 0..panels {
            for (x, w) in GL8 {
                let s = (p as f64 + 0.5 + 0.5 * x) / panels as f64;
                let th = angle * s;
                let dy = (e2.scale(th.cos()) - e1.scale(th.sin())).scale(self.rho);
                total += safe_norm(&self.to_x(&dy)) * (0.5 * w / panels as f64);
            }
        }
        total * angle.abs()
    }
}

/// Gauss-Legendre nodes and weights on [-1, 1].
const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329_0, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362_0),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362_0),
    (0.525_532_409_916_329_0, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

impl Ellipsoid {
    /// OpenSim's `findClosestPoint` (Eberly, Graphics Gems IV): the surface point closest to
    /// `p`, reduced to a 2-D ellipse when `p` lies on a coordinate plane (`special`, or
    /// detected when a coordinate is within 2e-13 of zero). The Newton iteration for the
    /// Lagrange parameter runs on the values; two more Newton steps in the generic scalar give
    /// the result its exact derivatives.
    fn closest_point<T: Real>(&self, p: &Vec3<T>, special: Option<usize>) -> Vec3<T> {
        let [a, b, c] = self.a;
        let special = special.or_else(|| {
            let mut best: Option<(usize, f64)> = None;
            for i in 0..3 {
                if p.0[i].re().abs() <= ROUNDOFF_ERROR {
                    let sum: f64 = (0..3).filter(|&j| j != i).map(|j| self.dims[j]).sum();
                    if best.is_none_or(|(_, s)| s > sum) {
                        best = Some((i, sum));
                    }
                }
            }
            best.map(|(i, _)| i)
        });
        let [u, v, w] = p.0;
        match special {
            Some(0) => {
                let (y, z) = closest_on_ellipse(b, c, v, w);
                Vec3::new(u, y, z)
            }
            Some(1) => {
                let (z, x) = closest_on_ellipse(c, a, w, u);
                Vec3::new(x, v, z)
            }
            Some(2) => {
                let (x, y) = closest_on_ellipse(a, b, u, v);
                Vec3::new(x, y, w)
            }
            _ => {
                let (a2, b2, c2) = (a * a, b * b, c * c);
                let f = |t: T| {
                    let (pp, qq, rr) = (t + a2, t + b2, t + c2);
                    let (p2, q2, r2) = (pp * pp, qq * qq, rr * rr);
                    let fv = p2 * q2 * r2 - u * u * a2 * q2 * r2 - v * v * b2 * p2 * r2 - w * w * c2 * p2 * q2;
                    let (pq, pr, qr) = (pp * qq, pp * rr, qq * rr);
                    let pqr = pq * rr;
                    let fp = (pqr * (qr + pr + pq) - u * u * a2 * qr * (qq + rr) - v * v * b2 * pr * (pp + rr) - w * w * c2 * pq * (pp + qq)) * 2.0;
                    (fv, fp)
                };
                let (ur, vr, wr) = (u.re(), v.re(), w.re());
                let t = if (ur / a).powi(2) + (vr / b).powi(2) + (wr / c).powi(2) < 1.0 {
                    0.0
                } else {
                    a.max(b).max(c) * (ur * ur + vr * vr + wr * wr).sqrt()
                };
                let ts = solve_root(t, f);
                Vec3::new(u * a2 / (ts + a2), v * b2 / (ts + b2), w * c2 / (ts + c2))
            }
        }
    }
}

/// Root of `f` (value, slope) from `t`: OpenSim's Newton iteration in f64 (to |f| < 1e-9),
/// continued to the root itself ([`newton_finish`]), then two Newton steps in `T` so the root
/// carries the derivatives of `f`'s parameters.
fn solve_root<T: Real>(mut t: f64, f: impl Fn(T) -> (T, T)) -> T {
    for _ in 0..64 {
        let (fv, fp) = f(T::cst(t));
        if fv.re().abs() < 1e-9 {
            break;
        }
        t -= fv.re() / fp.re();
    }
    t = newton_finish(t, |t| {
        let (fv, fp) = f(T::cst(t));
        (fv.re(), fp.re())
    });
    let mut ts = T::cst(t);
    for _ in 0..2 {
        let (fv, fp) = f(ts);
        if fp.re() != 0.0 {
            ts -= fv / fp;
        }
    }
    ts
}

/// Continue OpenSim's Newton iteration (which stops at |f| < 1e-9) to the root itself: near
/// the ellipsoid's medial axis two roots merge, f' is tiny, and OpenSim's stopping point is far
/// enough from the root that derivatives taken there would be wrong (the value changes by less
/// than 1e-9 of the radii).
fn newton_finish(mut t: f64, f: impl Fn(f64) -> (f64, f64)) -> f64 {
    for _ in 0..200 {
        let (fv, fp) = f(t);
        if fv == 0.0 || fp == 0.0 || !fp.is_finite() {
            break;
        }
        let step = fv / fp;
        t -= step;
        if step.abs() <= 1e-15 * (1.0 + t.abs()) {
            break;
        }
    }
    t
}

/// OpenSim's `closestPointToEllipse` for `(x/a)^2 + (y/b)^2 = 1` and the point `(u, v)`.
fn closest_on_ellipse<T: Real>(a: f64, b: f64, u: T, v: T) -> (T, T) {
    let (a2, b2) = (a * a, b * b);
    let near_x = u.re().abs() <= ROUNDOFF_ERROR;
    let near_y = v.re().abs() <= ROUNDOFF_ERROR;
    if near_x && near_y {
        return if a < b { (T::cst(if u.re() < 0.0 { -a } else { a }), v) } else { (u, T::cst(if v.re() < 0.0 { -b } else { b })) };
    }
    if near_x {
        if a >= b || v.re().abs() >= b - a2 / b {
            return (u, T::cst(if v.re() >= 0.0 { b } else { -b }));
        }
        let y = v * (b2 / (b2 - a2));
        let ydb = y / b;
        return ((T::one() - ydb * ydb).abs().sqrt() * a, y);
    }
    if near_y {
        if b >= a || u.re().abs() >= a - b2 / a {
            return (T::cst(if u.re() >= 0.0 { a } else { -a }), v);
        }
        let x = u * (a2 / (a2 - b2));
        let xda = x / a;
        return (x, (T::one() - xda * xda).abs().sqrt() * b);
    }
    let f = |t: T| {
        let (pp, qq) = (t + a2, t + b2);
        let fv = pp * pp * qq * qq - u * u * a2 * qq * qq - v * v * b2 * pp * pp;
        let fp = (pp * qq * (pp + qq) - u * u * a2 * qq - v * v * b2 * pp) * 2.0;
        (fv, fp)
    };
    let (ur, vr) = (u.re(), v.re());
    let t = if (ur / a).powi(2) + (vr / b).powi(2) < 1.0 { 0.0 } else { a.max(b) * (ur * ur + vr * vr).sqrt() };
    let ts = solve_root(t, f);
    (u * a2 / (ts + a2), v * b2 / (ts + b2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::Dual;

    fn ctx(algorithm: WrapAlgorithm) -> WrapContext {
        WrapContext { algorithm, method: WrapMethod::Hybrid, single_wrap: true }
    }

    fn obj(shape: WrapShape, quadrant: Quadrant) -> WrapObject {
        WrapObject { name: "w".into(), body: 0, frame: Transform::identity(), shape, quadrant, active: true }
    }

    fn total<T: Real>(p1: &Vec3<T>, p2: &Vec3<T>, w: &Wrapping<T>) -> T {
        (w.r1 - *p1).norm() + w.arc + (*p2 - w.r2).norm()
    }

    /// The geodesic over a cylinder, by brute force: minimise over the two axial tangent
    /// positions with the cross-section tangent points fixed.
    #[test]
    fn cylinder_geodesic_is_the_shortest_helical_path() {
        let o = obj(WrapShape::Cylinder { radius: 0.05, length: 1.0 }, Quadrant::All);
        let p1: Vec3<f64> = Vec3::new(-0.2, 0.03, -0.1);
        let p2: Vec3<f64> = Vec3::new(0.25, 0.01, 0.15);
        let (s, w) = o.wrap_line(&p1, &p2, &ctx(WrapAlgorithm::Geodesic));
        assert_eq!(s, WrapStatus::Mandatory);
        let w = w.unwrap();
        let l = total(&p1, &p2, &w);
        // Perturb the axial positions: every perturbation is longer.
        for (dz1, dz2) in [(1e-3, 0.0), (-1e-3, 0.0), (0.0, 1e-3), (0.0, -1e-3), (1e-3, 1e-3)] {
            let (mut r1, mut r2) = (w.r1, w.r2);
            r1.0[2] += dz1;
            r2.0[2] += dz2;
            let th = angle_between(&Vec3::new(r1.0[0], r1.0[1], 0.0), &Vec3::new(r2.0[0], r2.0[1], 0.0));
            let arc = ((0.05 * th).powi(2) + (r2.0[2] - r1.0[2]).powi(2)).sqrt();
            assert!((r1 - p1).norm() + arc + (p2 - r2).norm() > l);
        }
        // Tangency: the straight parts continue the helix direction.
        let d_in = unit(&(w.r1 - p1));
        assert!((d_in.0[2] - (w.r2.0[2] - w.r1.0[2]) / w.arc).abs() < 1e-12);
        // Tangent points on the surface.
        for r in [w.r1, w.r2] {
            assert!((r.0[0].hypot(r.0[1]) - 0.05).abs() < 1e-14);
        }
    }

    #[test]
    fn cylinder_length_is_c1_at_contact() {
        // A line passing at distance d from the axis: wrapped length minus straight length
        // goes to zero faster than (0.05 - d).
        let o = obj(WrapShape::Cylinder { radius: 0.05, length: 1.0 }, Quadrant::All);
        let f = |d: f64| {
            let p1 = Vec3::new(-0.2, d, 0.0);
            let p2 = Vec3::new(0.2, d, 0.05);
            match o.wrap_line(&p1, &p2, &ctx(WrapAlgorithm::Geodesic)) {
                (_, Some(w)) => total(&p1, &p2, &w) - (p2 - p1).norm(),
                _ => 0.0,
            }
        };
        let e1 = f(0.05 - 1e-4);
        let e2 = f(0.05 - 1e-6);
        assert!(e1 > 0.0 && e2 > 0.0);
        assert!(e2 / 1e-6 < 1e-2 * (e1 / 1e-4) * 10.0, "{e1} {e2}");
        assert_eq!(f(0.0500001), 0.0);
    }

    #[test]
    fn sphere_great_circle() {
        let o = obj(WrapShape::Sphere { radius: 0.1 }, Quadrant::All);
        let p1 = Vec3::new(-0.3, 0.02, 0.0);
        let p2 = Vec3::new(0.3, 0.02, 0.0);
        let (s, w) = o.wrap_line(&p1, &p2, &ctx(WrapAlgorithm::Geodesic));
        // OpenSim's unconstrained sphere reports an intersection as "wrapped", not "mandatory".
        assert_eq!(s, WrapStatus::Wrapped);
        let w = w.unwrap();
        // Symmetric: tangent length sqrt(0.3^2 + 0.02^2 - 0.01) each side.
        let d = (0.09f64 + 0.0004).sqrt();
        let tl = (d * d - 0.01).sqrt();
        let half = (0.1 / d).acos();
        let phi = (0.02f64).atan2(0.3);
        let arc = 0.1 * (PI - 2.0 * (half + phi));
        assert!((total(&p1, &p2, &w) - (2.0 * tl + arc)).abs() < 1e-12, "{} vs {}", total(&p1, &p2, &w), 2.0 * tl + arc);
    }

    /// Derivatives through the wrap (dual numbers) match central differences.
    #[test]
    fn derivatives_match_finite_differences() {
        let shapes = [
            (WrapShape::Cylinder { radius: 0.04, length: 0.3 }, Quadrant::All),
            (WrapShape::Cylinder { radius: 0.04, length: 0.3 }, Quadrant::Half { axis: 1, positive: true }),
            (WrapShape::Sphere { radius: 0.05 }, Quadrant::All),
            (WrapShape::Ellipsoid { radii: [0.05, 0.03, 0.04] }, Quadrant::All),
            (WrapShape::Ellipsoid { radii: [0.05, 0.03, 0.04] }, Quadrant::Half { axis: 2, positive: false }),
        ];
        let base1 = [-0.15, 0.015, -0.03];
        let base2 = [0.12, 0.01, 0.06];
        for alg in [WrapAlgorithm::Geodesic, WrapAlgorithm::OpenSim] {
            for (shape, q) in &shapes {
                let o = obj(shape.clone(), *q);
                let c = ctx(alg);
                let len = |x: [f64; 6]| {
                    let p1 = Vec3::new(x[0], x[1], x[2]);
                    let p2 = Vec3::new(x[3], x[4], x[5]);
                    o.wrap_line(&p1, &p2, &c).1.map(|w| total(&p1, &p2, &w))
                };
                let x0 = [base1[0], base1[1], base1[2], base2[0], base2[1], base2[2]];
                let Some(_) = len(x0) else { panic!("{shape:?} {q:?}: expected a wrap") };
                for k in 0..6 {
                    let xs: Vec<Dual<f64>> = (0..6).map(|i| Dual::new(x0[i], if i == k { 1.0 } else { 0.0 })).collect();
                    let p1 = Vec3::new(xs[0], xs[1], xs[2]);
                    let p2 = Vec3::new(xs[3], xs[4], xs[5]);
                    let w = o.wrap_line(&p1, &p2, &c).1.unwrap();
                    let d = total(&p1, &p2, &w).du;
                    let h = 1e-6;
                    let (mut xp, mut xm) = (x0, x0);
                    xp[k] += h;
                    xm[k] -= h;
                    let fd = (len(xp).unwrap() - len(xm).unwrap()) / (2.0 * h);
                    // The OpenSim ellipsoid polyline and cylinder loop are only piecewise smooth.
                    let tol = if alg == WrapAlgorithm::OpenSim { 1e-4 } else { 1e-6 };
                    assert!((d - fd).abs() < tol, "{alg:?} {shape:?} {q:?} d/dx{k}: dual {d} fd {fd}");
                }
            }
        }
    }

    #[test]
    fn ellipsoid_geodesic_and_opensim_polyline_agree() {
        let o = obj(WrapShape::Ellipsoid { radii: [0.035, 0.02, 0.02] }, Quadrant::All);
        let p1 = Vec3::new(-0.1, 0.01, 0.005);
        let p2 = Vec3::new(0.08, 0.012, -0.004);
        let g = o.wrap_line(&p1, &p2, &ctx(WrapAlgorithm::Geodesic)).1.unwrap();
        let s = o.wrap_line(&p1, &p2, &ctx(WrapAlgorithm::OpenSim)).1.unwrap();
        // The polyline of 1 mm chords is a little shorter than the arc.
        assert!(s.arc <= g.arc && (g.arc - s.arc) / g.arc < 1e-3, "{} {}", g.arc, s.arc);
        // Tangent points lie on the surface.
        for r in [g.r1, g.r2] {
            let lv: f64 = (0..3).map(|i| (r.0[i] / [0.035, 0.02, 0.02][i]).powi(2)).sum();
            assert!((lv - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn quadrant_parsing() {
        assert_eq!(Quadrant::parse("-x"), Some(Quadrant::Half { axis: 0, positive: false }));
        assert_eq!(Quadrant::parse("y"), Some(Quadrant::Half { axis: 1, positive: true }));
        assert_eq!(Quadrant::parse("+Z"), Some(Quadrant::Half { axis: 2, positive: true }));
        assert_eq!(Quadrant::parse("all"), Some(Quadrant::All));
        assert_eq!(Quadrant::parse("w"), None);
    }
}

#[cfg(test)]
mod random_tests {
    use super::*;
    use crate::scalar::Dual;

    /// Dual-number derivatives against central differences over random segments, for every
    /// shape and quadrant; skips samples where the finite difference straddles a switch.
    #[test]
    fn random_segments_derivatives() {
        let mut seed: u64 = 12345;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
        };
        let shapes = [
            WrapShape::Cylinder { radius: 0.03, length: 0.1 },
            WrapShape::Sphere { radius: 0.03 },
            WrapShape::Ellipsoid { radii: [0.035, 0.03, 0.02] },
        ];
        let quads = [Quadrant::All, Quadrant::Half { axis: 0, positive: true }, Quadrant::Half { axis: 1, positive: false }, Quadrant::Half { axis: 2, positive: true }];
        let mut worst = (0.0, String::new());
        let mut checked = 0;
        for alg in [WrapAlgorithm::Geodesic, WrapAlgorithm::OpenSim] {
            for shape in &shapes {
                for q in &quads {
                    let o = WrapObject { name: "w".into(), body: 0, frame: Transform::identity(), shape: shape.clone(), quadrant: *q, active: true };
                    let ctx = WrapContext { algorithm: alg, method: WrapMethod::Hybrid, single_wrap: true };
                    for _ in 0..150 {
                        let x0: [f64; 6] = [rnd() * 0.1, rnd() * 0.1, rnd() * 0.06, rnd() * 0.1, rnd() * 0.1, rnd() * 0.06];
                        let len = |x: [f64; 6]| {
                            let p1 = Vec3::new(x[0], x[1], x[2]);
                            let p2 = Vec3::new(x[3], x[4], x[5]);
                            o.wrap_line(&p1, &p2, &ctx).1.map(|w| (w.r1 - p1).norm() + w.arc + (p2 - w.r2).norm())
                        };
                        let Some(_) = len(x0) else { continue };
                        for k in 0..6 {
                            let xs: Vec<Dual<f64>> = (0..6).map(|i| Dual::new(x0[i], if i == k { 1.0 } else { 0.0 })).collect();
                            let p1 = Vec3::new(xs[0], xs[1], xs[2]);
                            let p2 = Vec3::new(xs[3], xs[4], xs[5]);
                            let w = o.wrap_line(&p1, &p2, &ctx).1.unwrap();
                            let d = ((w.r1 - p1).norm() + w.arc + (p2 - w.r2).norm()).du;
                            let fd = |h: f64| {
                                let (mut a, mut b) = (x0, x0);
                                a[k] += h;
                                b[k] -= h;
                                Some((len(a)? - len(b)?) / (2.0 * h))
                            };
                            let (Some(f1), Some(f2)) = (fd(1e-6), fd(1e-7)) else { continue };
                            if (f1 - f2).abs() > 1e-4 {
                                continue; // a switch between the two steps
                            }
                            checked += 1;
                            let e = (d - f1).abs();
                            if e > worst.0 {
                                worst = (e, format!("{alg:?} {shape:?} {q:?} x {x0:?} d/dx{k}: dual {d} fd {f1}"));
                            }
                        }
                    }
                }
            }
        }
        assert!(checked > 1000, "{checked}");
        assert!(worst.0 < 1e-5, "{}", worst.1);
    }
}
