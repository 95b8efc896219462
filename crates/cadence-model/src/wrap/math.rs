//! Shared math of the wrap surfaces: OpenSim's `WrapMath` vector and line helpers, generic over
//! the scalar, and the Newton root solver that gives a root the derivatives of its equation.

use crate::scalar::Real;
use crate::spatial::Vec3;
use std::f64::consts::PI;

pub(super) const ROUNDOFF_ERROR: f64 = 0.000_000_000_000_2;
const LINE_EPSILON: f64 = 0.00001;

pub(super) fn c3<T: Real>(x: f64, y: f64, z: f64) -> Vec3<T> {
    Vec3::cst([x, y, z])
}

pub(super) fn norm2<T: Real>(v: &Vec3<T>) -> T {
    v.dot(v)
}

/// Norm that is zero (with zero derivative) for the zero vector.
pub(super) fn safe_norm<T: Real>(v: &Vec3<T>) -> T {
    let n2 = norm2(v);
    if n2.re() == 0.0 {
        T::zero()
    } else {
        n2.sqrt()
    }
}

/// Unit vector and length; the zero vector stays zero.
pub(super) fn normalize<T: Real>(v: &Vec3<T>) -> (Vec3<T>, T) {
    let n = safe_norm(v);
    if n.re() == 0.0 {
        (Vec3::zero(), n)
    } else {
        (v.scale(n.recip()), n)
    }
}

pub(super) fn unit<T: Real>(v: &Vec3<T>) -> Vec3<T> {
    normalize(v).0
}

pub(super) fn dsign(v: f64) -> i32 {
    if v >= 0.0 {
        1
    } else {
        -1
    }
}

/// Angle between two vectors in [0, pi], as `atan2(|u x v|, u . v)`: the same value as
/// OpenSim's `acos` of the normalised dot product, without its loss of precision (and infinite
/// derivative) near 0 and pi.
pub(super) fn angle_between<T: Real>(u: &Vec3<T>, v: &Vec3<T>) -> T {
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
pub(super) fn closest_on_line<T: Real>(pt: &Vec3<T>, line_pt: &Vec3<T>, line: &Vec3<T>) -> (Vec3<T>, T) {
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

pub(super) struct LineIntersection<T> {
    /// Point on the first line closest to the second, and its parameter (0 at p1, 1 at p2).
    pub(super) near1: Vec3<T>,
    pub(super) s: T,
    /// Point on the second line closest to the first.
    pub(super) near2: Vec3<T>,
}

/// WrapMath::IntersectLines: `None` when the lines are parallel.
pub(super) fn intersect_lines<T: Real>(p1: &Vec3<T>, p2: &Vec3<T>, p3: &Vec3<T>, p4: &Vec3<T>) -> Option<LineIntersection<T>> {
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
pub(super) fn intersect_seg_plane<T: Real>(pt1: &Vec3<T>, pt2: &Vec3<T>, plane: &Vec3<T>, d: T) -> Option<Vec3<T>> {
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
pub(super) fn rotate<T: Real>(v: &Vec3<T>, axis: &Vec3<T>, angle: T) -> Vec3<T> {
    let (s, c) = (angle.sin(), angle.cos());
    v.scale(c) + axis.cross(v).scale(s) + axis.scale(axis.dot(v) * (T::one() - c))
}

/// Root of `f` (value, slope) from `t`: OpenSim's Newton iteration in f64 (to |f| < 1e-9),
/// continued to the root itself ([`newton_finish`]), then two Newton steps in `T` so the root
/// carries the derivatives of `f`'s parameters.
pub(super) fn solve_root<T: Real>(mut t: f64, f: impl Fn(T) -> (T, T)) -> T {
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
