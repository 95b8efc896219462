//! Wrapped muscle paths on a 3-D chain: dL/dq, its derivative (for Hessians), the lengthening
//! speed and the loads, each against finite differences or its definition, for every wrap shape
//! and both algorithms.

mod common;

use cadence_model::multibody::{Multibody, GROUND};
use cadence_model::path::{GeometryPath, PathPoint, PathWrap};
use cadence_model::scalar::{Dual, Real};
use cadence_model::spatial::Transform;
use cadence_model::wrap::{Quadrant, WrapAlgorithm, WrapMethod, WrapObject, WrapShape};

fn chain() -> Multibody {
    common::ball_pin_chain()
}

fn wrap(name: &str, body: usize, at: [f64; 3], rot: [f64; 3], shape: WrapShape, quadrant: Quadrant) -> PathWrap {
    PathWrap {
        object: WrapObject { name: name.into(), body, frame: Transform::from_xyz(at, rot), shape, quadrant, active: true },
        method: WrapMethod::Hybrid,
        range: [None, None],
    }
}

fn paths(alg: WrapAlgorithm) -> Vec<(&'static str, GeometryPath)> {
    let pts = || vec![PathPoint::fixed(GROUND, [0.06, 1.05, 0.02]), PathPoint::fixed(1, [0.05, -0.2, 0.02]), PathPoint::fixed(2, [0.045, -0.15, -0.01])];
    let cyl = wrap("cyl", 1, [0.0, -0.4, 0.0], [0.1, 0.2, 0.0], WrapShape::Cylinder { radius: 0.035, length: 0.2 }, Quadrant::All);
    let cylq = wrap("cylq", 1, [0.0, -0.4, 0.0], [0.1, 0.2, 0.0], WrapShape::Cylinder { radius: 0.03, length: 0.2 }, Quadrant::Half { axis: 0, positive: true });
    let sph = wrap("sph", 2, [0.0, 0.0, 0.0], [0.0; 3], WrapShape::Sphere { radius: 0.04 }, Quadrant::All);
    let ell = wrap("ell", 1, [0.005, -0.4, 0.0], [0.2, -0.3, 0.4], WrapShape::Ellipsoid { radii: [0.045, 0.03, 0.035] }, Quadrant::All);
    let mk = |wraps: Vec<PathWrap>| GeometryPath { points: pts(), wraps, wrap_algorithm: alg, function: None };
    vec![("cylinder", mk(vec![cyl.clone()])), ("cylinder +x", mk(vec![cylq])), ("sphere", mk(vec![sph.clone()])), ("ellipsoid", mk(vec![ell])), ("cylinder and sphere", mk(vec![cyl, sph]))]
}

fn kin<T: Real>(mb: &Multibody, q: &[T]) -> cadence_model::multibody::Kinematics<T> {
    let z = vec![T::zero(); q.len()];
    mb.kinematics(q, &z, &z)
}

#[test]
fn wrapped_path_derivatives() {
    let mb = chain();
    let poses: [[f64; 4]; 6] = [[0.1, 0.2, -0.3, -0.45], [-0.2, 0.1, 0.4, -0.55], [0.3, -0.2, 0.1, -0.65], [0.0, 0.05, -0.1, -0.35], [0.2, 0.3, 0.2, -0.75], [0.1, -0.1, 0.0, -0.5]];
    for alg in [WrapAlgorithm::Geodesic, WrapAlgorithm::OpenSim] {
        for (name, path) in paths(alg) {
            path.validate(&mb, name).unwrap();
            let mut wrapped = 0;
            for q in poses {
                let k = kin(&mb, &q);
                if !path.is_wrapped(&mb, &k, &q) {
                    continue;
                }
                wrapped += 1;
                let g = path.length_gradient(&mb, &k, &q);
                let h = 1e-6;
                let shifted = |c: usize, d: f64| {
                    let mut x = q;
                    x[c] += d;
                    x
                };
                let len = |x: [f64; 4]| path.length(&mb, &kin(&mb, &x), &x);
                for c in 0..4 {
                    let fd = (len(shifted(c, h)) - len(shifted(c, -h))) / (2.0 * h);
                    // OpenSim mode is only piecewise smooth (tangency loop, ray count).
                    let tol = if alg == WrapAlgorithm::OpenSim { 1e-4 } else { 1e-7 };
                    assert!((g[c] - fd).abs() < tol, "{alg:?} {name} q {q:?} dL/dq{c}: {} vs {fd}", g[c]);
                }
                // Second derivatives: dual numbers through the gradient against differences of it.
                if alg == WrapAlgorithm::Geodesic {
                    for c in 0..4 {
                        let qd: Vec<Dual<f64>> = (0..4).map(|i| Dual::new(q[i], if i == c { 1.0 } else { 0.0 })).collect();
                        let gd = path.length_gradient(&mb, &kin(&mb, &qd), &qd);
                        let grad = |x: [f64; 4]| path.length_gradient(&mb, &kin(&mb, &x), &x);
                        let (gp, gm) = (grad(shifted(c, h)), grad(shifted(c, -h)));
                        for r in 0..4 {
                            let fd = (gp[r] - gm[r]) / (2.0 * h);
                            assert!((gd[r].du - fd).abs() < 1e-5 * (1.0 + fd.abs()), "{name} q {q:?} d2L/dq{r}dq{c}: {} vs {fd}", gd[r].du);
                        }
                    }
                }
                // Speed, and the loads' generalised forces.
                let qdot = [0.3, -0.2, 0.5, 1.1];
                let kv = mb.kinematics(&q, &qdot, &[0.0; 4]);
                let s = path.lengthening_speed(&mb, &kv, &q, &qdot);
                let expected: f64 = (0..4).map(|c| g[c] * qdot[c]).sum();
                assert!((s - expected).abs() < 1e-12, "{name}: speed {s} vs {expected}");
                let tension = 250.0;
                let f = path.generalized_forces(&mb, &k, &q, tension);
                let z = [0.0; 4];
                let with = mb.inverse_dynamics(&q, &z, &z, &f.loads);
                let without = mb.inverse_dynamics(&q, &z, &z, &[]);
                for c in 0..4 {
                    let applied = without[c] - with[c] + f.coordinate_forces[c];
                    assert!((applied + tension * g[c]).abs() < 1e-9, "{name}: generalised force {applied} vs {}", -tension * g[c]);
                }
            }
            assert!(wrapped >= 2, "{alg:?} {name}: only {wrapped} of the poses wrap");
        }
    }
}
