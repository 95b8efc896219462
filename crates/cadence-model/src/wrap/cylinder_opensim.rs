//! [`WrapAlgorithm::OpenSim`](super::WrapAlgorithm::OpenSim) for the cylinder: OpenSim 4.6's
//! apex-plane placement of the axial tangent positions and its 0.1-degree tangency loop.

use super::math::{angle_between, c3, closest_on_line, intersect_lines, intersect_seg_plane, norm2, rotate, safe_norm, unit};
use crate::scalar::Real;
use crate::spatial::Vec3;
use std::f64::consts::PI;

/// OpenSim's axial placement of the preliminary tangent points: intersect the lines through
/// them parallel to the axis with the plane through p1, p2 and an apex point on the surface.
#[allow(clippy::too_many_arguments)]
pub(super) fn opensim_axial_slide<T: Real>(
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
pub(super) fn opensim_spiral<T: Real>(p1: &Vec3<T>, p2: &Vec3<T>, r1: &mut Vec3<T>, r2: &mut Vec3<T>, r: f64, long_wrap: bool, single_wrap: bool) -> T {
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
