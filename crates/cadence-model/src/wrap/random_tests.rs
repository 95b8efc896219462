//! Randomised test of the wrap surfaces: dual-number derivatives against finite differences.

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
