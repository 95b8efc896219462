//! Sphere wrapping (OpenSim's `WrapSphere`): the wrap decision, the tangent points and the
//! great-circle arc between them.

use super::math::{angle_between, closest_on_line, dsign, norm2, safe_norm, unit};
use super::{Quadrant, WrapStatus, Wrapping};
use crate::scalar::Real;
use crate::spatial::Vec3;
use std::f64::consts::PI;

pub(super) fn sphere<T: Real>(radius: f64, quadrant: Quadrant, p1: &Vec3<T>, p2: &Vec3<T>) -> (WrapStatus, Option<Wrapping<T>>) {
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
