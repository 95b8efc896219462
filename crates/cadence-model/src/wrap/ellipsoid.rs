//! Ellipsoid wrapping (OpenSim's `WrapEllipsoid`), in coordinates scaled by `factor` so that the
//! radii are about 1: the wrap decision, the wrapping plane (Frans, fan and midpoint methods),
//! the tangent points in it, and which arc of the plane section is taken.

use super::ellipsoid_opensim::opensim_ellipsoid_polyline;
use super::ellipsoid_section::Section;
use super::math::{dsign, safe_norm, unit};
use super::{Quadrant, WrapAlgorithm, WrapContext, WrapMethod, WrapStatus, Wrapping};
use crate::scalar::Real;
use crate::spatial::Vec3;
use std::f64::consts::PI;

const MU_BLEND_MIN: f64 = 0.7073;
const MU_BLEND_MAX: f64 = 0.9;
const NUM_FAN_SAMPLES: usize = 300;
const SV_BOUNDARY_BLEND: f64 = 0.3;

pub(super) struct Ellipsoid {
    /// Scaled semi-axes.
    pub(super) a: [f64; 3],
    /// Unscaled semi-axes (OpenSim compares these when it picks a special-case plane).
    pub(super) dims: [f64; 3],
}

pub(super) fn ellipsoid<T: Real>(radii: [f64; 3], quadrant: Quadrant, p1_in: &Vec3<T>, p2_in: &Vec3<T>, ctx: &WrapContext) -> (WrapStatus, Option<Wrapping<T>>) {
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
