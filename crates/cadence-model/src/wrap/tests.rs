//! Tests of the wrap surfaces: geodesics, contact smoothness, derivatives, quadrant parsing.

use super::math::{angle_between, unit};
use super::*;
use crate::scalar::Dual;
use std::f64::consts::PI;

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
