//! The point of the ellipsoid (or of an ellipse, on a coordinate plane) closest to a given point:
//! OpenSim's `findClosestPoint` and `closestPointToEllipse`.

use super::ellipsoid::Ellipsoid;
use super::math::{solve_root, ROUNDOFF_ERROR};
use crate::scalar::Real;
use crate::spatial::Vec3;

impl Ellipsoid {
    /// OpenSim's `findClosestPoint` (Eberly, Graphics Gems IV): the surface point closest to
    /// `p`, reduced to a 2-D ellipse when `p` lies on a coordinate plane (`special`, or
    /// detected when a coordinate is within 2e-13 of zero). The Newton iteration for the
    /// Lagrange parameter runs on the values; two more Newton steps in the generic scalar give
    /// the result its exact derivatives.
    pub(super) fn closest_point<T: Real>(&self, p: &Vec3<T>, special: Option<usize>) -> Vec3<T> {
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
