//! Cylinder wrapping (OpenSim's `WrapCylinder`): the wrap decision, the choice of tangent points
//! in the cross-section, and their axial positions on the helical geodesic. The
//! [`WrapAlgorithm::OpenSim`] axial positions are in [`super::cylinder_opensim`].

use super::cylinder_opensim::{opensim_axial_slide, opensim_spiral};
use super::math::{angle_between, c3, dsign, intersect_lines, norm2, normalize, unit};
use super::{Quadrant, WrapAlgorithm, WrapContext, WrapStatus, Wrapping};
use crate::scalar::Real;
use crate::spatial::Vec3;
use std::f64::consts::PI;

pub(super) fn cylinder<T: Real>(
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
