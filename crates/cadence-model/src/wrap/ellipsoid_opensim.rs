//! [`WrapAlgorithm::OpenSim`](super::WrapAlgorithm::OpenSim) for the ellipsoid: OpenSim 4.6's
//! arc as the polyline of its 1 mm rays, and the rays themselves (whose sweep also tells the
//! geodesic algorithm which arc OpenSim takes).

use super::math::{angle_between, safe_norm, unit};
use crate::scalar::Real;
use crate::spatial::Vec3;
use std::f64::consts::PI;

/// OpenSim's `CalcDistanceOnEllipsoid`: rays from a point `a0` of the plane, at equal angles from
/// r1 to r2 (the far way round if `far`), each cut with the surface; one ray per millimetre of
/// the r1-r2 chord, at most 499 segments. Returns the points (scaled coordinates), r1 and r2
/// included.
pub(super) fn opensim_ellipsoid_polyline<T: Real>(r1: &Vec3<T>, r2: &Vec3<T>, a: &[f64; 3], vs: &Vec3<T>, vs4: T, far: bool, factor: f64) -> Vec<Vec3<T>> {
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
pub(super) fn ray_origin<T: Real>(vs: &Vec3<T>, vs4: T) -> Vec3<T> {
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
pub(super) fn ray_hit<T: Real>(a0: &Vec3<T>, dir: &Vec3<T>, a: &[f64; 3]) -> Vec3<T> {
    let f1 = Vec3::new(dir.0[0] / a[0], dir.0[1] / a[1], dir.0[2] / a[2]);
    let f2 = Vec3::new(a0.0[0] / a[0], a0.0[1] / a[1], a0.0[2] / a[2]);
    let aa = f1.dot(&f1);
    let bb = f1.dot(&f2) * 2.0;
    let cc = f2.dot(&f2) - 1.0;
    let mu = (-bb + (bb * bb - aa * cc * 4.0).sqrt()) / (aa * 2.0);
    *a0 + dir.scale(mu)
}
