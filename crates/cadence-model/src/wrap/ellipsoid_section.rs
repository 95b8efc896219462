//! The ellipse where the wrapping plane cuts the ellipsoid: tangent points from a point in the
//! plane, the arc between two tangent points, and its length by Gauss-Legendre quadrature.

use super::ellipsoid_opensim::{ray_hit, ray_origin};
use super::math::{angle_between, norm2, safe_norm, unit};
use crate::scalar::Real;
use crate::spatial::Vec3;
use std::f64::consts::PI;

/// The ellipse where a plane cuts the ellipsoid, as the image of a circle: in `y = x / a` the
/// ellipsoid is the unit sphere and the plane cuts it in a circle (centre `cy`, radius `rho`,
/// in-plane unit normal `nh`). Tangency is preserved by the scaling, so tangent points are
/// found on the circle in closed form.
pub(super) struct Section<T> {
    a: [f64; 3],
    nh: Vec3<T>,
    cy: Vec3<T>,
    rho: T,
}

impl<T: Real> Section<T> {
    pub(super) fn new(a: &[f64; 3], vs: &Vec3<T>, vs4: T) -> Self {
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
    pub(super) fn tangent_point(&self, p: &Vec3<T>, guess: &Vec3<T>) -> Vec3<T> {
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
    pub(super) fn arc_between(&self, r1: &Vec3<T>, r2: &Vec3<T>, a: &[f64; 3], vs: &Vec3<T>, vs4: T) -> (T, Vec3<T>, Vec3<T>) {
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
    pub(super) fn arc_length(&self, r1: &Vec3<T>, angle: T) -> T {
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
