//! Muscle paths read from .osim files, with wrapping, against OpenSim 4.6: path lengths and
//! moment arms (tools/reference/osim_paths_reference.py), and the spring and prescribed forces.
//!
//! Errors are relative: lengths to the reference length, moment arms to max(|r|, 1 cm), spring
//! and prescribed forces to max(|f|, 1 N). Samples are split by whether OpenSim's path is wrapped.

mod common;

use cadence_model::force::ForceElement;
use cadence_model::wrap::WrapAlgorithm;
use cadence_osim::{read_osim, OsimModel, ReadOptions};
use std::collections::BTreeMap;
use std::path::PathBuf;

use common::read_fixture;

/// Largest error per (quantity, class), with where it occurred, and all errors for quantiles.
#[derive(Default)]
struct Errors(BTreeMap<String, (f64, String, Vec<f64>)>);

impl Errors {
    fn add(&mut self, key: &str, e: f64, at: impl FnOnce() -> String) {
        let m = self.0.entry(key.to_string()).or_insert((0.0, String::new(), vec![]));
        m.2.push(e);
        if e > m.0 || e.is_nan() {
            m.0 = e;
            m.1 = at();
        }
    }
    fn get(&self, key: &str) -> f64 {
        self.0.get(key).map_or(0.0, |m| m.0)
    }
    fn print(&self, model: &str) {
        for (k, (e, at, all)) in &self.0 {
            let mut v = all.clone();
            v.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
            let p95 = v[(v.len() * 95 / 100).min(v.len() - 1)];
            println!("{model}: {k:<28} n {:>5}  p95 {p95:.1e}  max {e:.2e}  ({at})", v.len());
        }
    }
}

struct Outcome {
    errors: Errors,
    /// Samples x muscles where our wrapped/unwrapped status differs from OpenSim's.
    status_mismatch: usize,
    wrapped: usize,
}

fn compare(stem: &str, model_path: PathBuf, algorithm: WrapAlgorithm) -> Outcome {
    let options = ReadOptions { round_like_opensim4_upgrade: true, wrap_algorithm: algorithm, ..Default::default() };
    let model: OsimModel = read_osim(&model_path, &options).unwrap_or_else(|e| panic!("{e}"));
    let mb = &model.multibody;
    let samples = read_fixture(&common::fixtures().join(format!("{stem}_paths.csv")));
    let mut errors = Errors::default();
    let (mut status_mismatch, mut wrapped_count, mut total) = (0, 0, 0);
    for (k, s) in samples.iter().enumerate() {
        let q: Vec<f64> = model.coordinate_names.iter().map(|n| s.scalar[&("q".to_string(), n.clone())]).collect();
        let t = s.scalar[&("time".to_string(), String::new())];
        let zero = vec![0.0; mb.nq()];
        let kin = mb.kinematics(&q, &zero, &zero);
        for m in &model.muscles {
            let key = |q: &str| (q.to_string(), m.name.clone());
            let l_ref = s.scalar[&key("length")];
            let w_ref = s.scalar[&key("wrapped")] == 1.0;
            let ours_wrapped = m.path.is_wrapped(mb, &kin, &q);
            total += 1;
            if w_ref {
                wrapped_count += 1;
            }
            if ours_wrapped != w_ref {
                status_mismatch += 1;
                println!("{stem} sample {k} {}: OpenSim wrapped {w_ref}, ours {ours_wrapped}", m.name);
            }
            // Straight, or wrapped over one object, or over two or more: then OpenSim 4.6's own
            // length mixes stale tangent points (see cadence_model::path), and the geodesic is
            // compared with OpenSim's fresh geometry instead.
            let multi = m.path.wraps.len() > 1;
            let class = match (w_ref || ours_wrapped, multi) {
                (false, _) => "straight",
                (true, false) => "wrapped single",
                (true, true) => "wrapped multi",
            };
            let fresh = s.scalar.get(&key("length_fresh")).copied();
            let l_cmp = if class == "wrapped multi" && algorithm == WrapAlgorithm::Geodesic { fresh.expect("length_fresh") } else { l_ref };
            let l = m.path.length(mb, &kin, &q);
            errors.add(&format!("length {class}"), (l - l_cmp).abs() / l_cmp, || format!("sample {k} {} {l} vs {l_cmp}", m.name));
            if std::env::var("CADENCE_PATH_DETAIL").is_ok() {
                errors.add(&format!("length {class} {}", m.name), (l - l_cmp).abs() / l_cmp, || format!("sample {k} {l} vs {l_cmp}"));
            }
            let r = m.path.moment_arms(mb, &kin, &q);
            for (c, name) in model.coordinate_names.iter().enumerate() {
                let get = |what: &str| s.indexed.get(&(what.to_string(), m.name.clone(), name.clone())).copied();
                let r_ref = get("ma").unwrap_or(0.0);
                let r_fd = if class == "wrapped multi" && algorithm == WrapAlgorithm::Geodesic { get("ma_fresh") } else { get("ma_fd") };
                let r_fd = r_fd.unwrap_or(0.0);
                let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(0.01);
                errors.add(&format!("ma vs -dL/dq {class}"), rel(r[c], r_fd), || format!("sample {k} {} {name} {} vs {r_fd}", m.name, r[c]));
                errors.add(&format!("ma vs computeMomentArm {class}"), rel(r[c], r_ref), || {
                    format!("sample {k} {} {name} {} vs {r_ref} (OpenSim -dL/dq {r_fd})", m.name, r[c])
                });
            }
        }
        for f in &model.forces {
            match &f.element {
                ForceElement::PointToPointSpring(sp) => {
                    let (force, p1, p2) = sp.force_on_body1(mb, &kin);
                    let ours = [force.0, p1.0, (-force).0, p2.0].concat();
                    for (i, v) in ours.iter().enumerate() {
                        let r = s.indexed[&("spring".to_string(), sp.name.clone(), i.to_string())];
                        errors.add("spring", (v - r).abs() / r.abs().max(1.0), || format!("sample {k} {} [{i}] {v} vs {r}", sp.name));
                    }
                }
                ForceElement::PrescribedForce(pf) => {
                    let (force, point, torque) = pf.values(&kin, t);
                    let mut ours = vec![];
                    if pf.force.is_some() {
                        ours.extend(force.0);
                        if pf.point.is_some() {
                            // OpenSim records the point in the frame's coordinates.
                            let pose = kin.pose[pf.body].compose(&cadence_model::spatial::Transform::lift(&pf.frame));
                            ours.extend(pose.inverse().apply(&point).0);
                        }
                    }
                    if pf.torque.is_some() {
                        ours.extend(torque.0);
                    }
                    for (i, v) in ours.iter().enumerate() {
                        let r = s.indexed[&("prescribed".to_string(), pf.name.clone(), i.to_string())];
                        errors.add("prescribed", (v - r).abs() / r.abs().max(1.0), || format!("sample {k} {} [{i}] {v} vs {r}", pf.name));
                    }
                }
                _ => {}
            }
        }
    }
    println!("{stem} ({algorithm:?}): {wrapped_count} of {total} muscle states wrapped in OpenSim, {status_mismatch} differ in status");
    errors.print(stem);
    Outcome { errors, status_mismatch, wrapped: wrapped_count }
}

fn shared(rel: &str) -> Option<PathBuf> {
    common::shared_data().map(|d| d.join(rel))
}

#[test]
fn straight_paths_match_opensim() {
    for (stem, rel) in [
        ("leg6dof9musc", "opensim-models/leg6dof9musc.osim"),
        ("gait10dof18musc", "opensim-models/gait10dof18musc.osim"),
        ("subject01_metabolics", "opensim-models/subject01_metabolics.osim"),
    ] {
        let Some(p) = shared(rel) else { return };
        let o = compare(stem, p, WrapAlgorithm::Geodesic);
        assert_eq!(o.wrapped, 0);
        assert!(o.errors.get("length straight") < 1e-9, "{stem}");
        assert!(o.errors.get("ma vs -dL/dq straight") < 1e-6, "{stem}");
    }
}

/// Wrapped-path tolerances per algorithm: the geodesic differs from OpenSim 4.6 where OpenSim's
/// single-wrap cylinder does not refine its tangent points; OpenSim mode reproduces it.
fn check_wrapped(stem: &str, model: PathBuf, tol: &[(WrapAlgorithm, &str, f64)]) {
    let outcomes: Vec<(WrapAlgorithm, Outcome)> =
        [WrapAlgorithm::Geodesic, WrapAlgorithm::OpenSim].into_iter().map(|a| (a, compare(stem, model.clone(), a))).collect();
    for (alg, o) in &outcomes {
        assert!(o.wrapped > 0 && o.status_mismatch == 0, "{stem} {alg:?}: {} status mismatches", o.status_mismatch);
        for (a, key, t) in tol {
            if a == alg {
                assert!(o.errors.get(key) <= *t, "{stem} {alg:?}: {key} error {:e} exceeds {t:e}", o.errors.get(key));
            }
        }
    }
}

#[test]
fn park_paths_match_opensim() {
    let Some(p) = shared("park2020/Pedaling_Model.osim") else { return };
    use WrapAlgorithm::*;
    check_wrapped(
        "Pedaling_Model",
        p,
        &[
            (Geodesic, "length straight", 1e-9),
            (Geodesic, "ma vs -dL/dq straight", 1e-6),
            (Geodesic, "length wrapped single", 1e-4),
            (Geodesic, "length wrapped multi", 1e-6),
            (Geodesic, "ma vs -dL/dq wrapped multi", 1e-4),
            (OpenSim, "length wrapped single", 1e-6),
            (OpenSim, "length wrapped multi", 1e-4),
            (OpenSim, "ma vs -dL/dq wrapped single", 1e-4),
            (OpenSim, "ma vs -dL/dq wrapped multi", 1e-3),
            (Geodesic, "spring", 1e-9),
            (Geodesic, "prescribed", 1e-12),
        ],
    );
}

#[test]
fn arm26_paths_match_opensim() {
    let Some(p) = shared("opensim-models/arm26.osim") else { return };
    use WrapAlgorithm::*;
    check_wrapped(
        "arm26",
        p,
        &[
            (Geodesic, "length straight", 1e-9),
            // BRA over the TRI cylinder: OpenSim 4.6 is up to 1.61e-4 longer than the shortest
            // path (sample 0: 0.1473527 vs 0.1473290 m), because it does not refine single-wrap
            // tangent points; the geodesic is the shortest path (to 6e-16, found independently
            // by tools/reference/cylinder_shortest_path.py, which also shows that OpenSim's own
            // tangency loop, forced by a second wrap object, gets within 2.2e-7 of it).
            (Geodesic, "length wrapped single", 2e-4),
            (Geodesic, "length wrapped multi", 1e-4),
            (OpenSim, "length wrapped single", 1e-4),
            (OpenSim, "length wrapped multi", 1e-4),
        ],
    );
}

#[test]
fn wrap_test_model_matches_opensim() {
    use WrapAlgorithm::*;
    check_wrapped(
        "wraps4",
        common::fixtures().join("wraps4.osim"),
        &[
            (Geodesic, "length straight", 1e-9),
            (Geodesic, "ma vs -dL/dq straight", 1e-6),
            (Geodesic, "length wrapped multi", 1e-5),
            (Geodesic, "ma vs -dL/dq wrapped multi", 1e-3),
            (OpenSim, "length wrapped single", 1e-5),
            (OpenSim, "length wrapped multi", 1e-5),
            (OpenSim, "ma vs -dL/dq wrapped multi", 1e-3),
        ],
    );
}

/// `CADENCE_PATH_DEBUG=stem,muscle,sample[,opensim]`: print the resolved path at one sample.
#[test]
fn debug_one_path() {
    let Ok(spec) = std::env::var("CADENCE_PATH_DEBUG") else { return };
    let f: Vec<&str> = spec.split(',').collect();
    let (stem, muscle, k) = (f[0], f[1], f[2].parse::<usize>().unwrap());
    let alg = if f.get(3) == Some(&"opensim") { WrapAlgorithm::OpenSim } else { WrapAlgorithm::Geodesic };
    let path = match stem {
        "Pedaling_Model" => shared("park2020/Pedaling_Model.osim").unwrap(),
        "wraps4" => common::fixtures().join("wraps4.osim"),
        s => shared(&format!("opensim-models/{s}.osim")).unwrap(),
    };
    let options = ReadOptions { round_like_opensim4_upgrade: true, wrap_algorithm: alg, ..Default::default() };
    let model = read_osim(&path, &options).unwrap();
    let mb = &model.multibody;
    let samples = read_fixture(&common::fixtures().join(format!("{stem}_paths.csv")));
    let q: Vec<f64> = model.coordinate_names.iter().map(|n| samples[k].scalar[&("q".to_string(), n.clone())]).collect();
    let zero = vec![0.0; mb.nq()];
    let kin = mb.kinematics(&q, &zero, &zero);
    let m = model.muscles.iter().find(|m| m.name == muscle).unwrap();
    println!("length {}", m.path.length(mb, &kin, &q));
    for p in m.path.resolve(mb, &kin, &q) {
        println!("{:?} {:?} body {} {:?} arc {:?}", p.index, p.wrap, mb.bodies[p.body].name, p.position.0, p.arc);
    }
}

/// `CADENCE_PATH_FD=stem,muscle,sample,coordinate[,opensim]`: our length's central differences
/// against our moment arm at one sample.
#[test]
fn debug_one_derivative() {
    let Ok(spec) = std::env::var("CADENCE_PATH_FD") else { return };
    let f: Vec<&str> = spec.split(',').collect();
    let (stem, muscle, k, coord) = (f[0], f[1], f[2].parse::<usize>().unwrap(), f[3]);
    let alg = if f.get(4) == Some(&"opensim") { WrapAlgorithm::OpenSim } else { WrapAlgorithm::Geodesic };
    let path = match stem {
        "Pedaling_Model" => shared("park2020/Pedaling_Model.osim").unwrap(),
        "wraps4" => common::fixtures().join("wraps4.osim"),
        s => shared(&format!("opensim-models/{s}.osim")).unwrap(),
    };
    let options = ReadOptions { round_like_opensim4_upgrade: true, wrap_algorithm: alg, ..Default::default() };
    let model = read_osim(&path, &options).unwrap();
    let mb = &model.multibody;
    let samples = read_fixture(&common::fixtures().join(format!("{stem}_paths.csv")));
    let q0: Vec<f64> = model.coordinate_names.iter().map(|n| samples[k].scalar[&("q".to_string(), n.clone())]).collect();
    let c = model.coordinate_names.iter().position(|n| n == coord).unwrap();
    let m = model.muscles.iter().find(|m| m.name == muscle).unwrap();
    let zero = vec![0.0; mb.nq()];
    let len = |dq: f64| {
        let mut q = q0.clone();
        q[c] += dq;
        m.path.length(mb, &mb.kinematics(&q, &zero, &zero), &q)
    };
    let kin = mb.kinematics(&q0, &zero, &zero);
    println!("moment arm {}", m.path.moment_arms(mb, &kin, &q0)[c]);
    for h in [1e-3, 1e-4, 1e-5, 1e-6, 1e-7] {
        println!("h {h}: -dL/dq {}", -(len(h) - len(-h)) / (2.0 * h));
    }
}
