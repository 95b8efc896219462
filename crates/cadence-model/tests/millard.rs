//! Millard2012EquilibriumMuscle against OpenSim 4.6 (fixtures from tools/reference/muscle_models.py):
//! the quintic Bezier curves (values, first and second derivatives), whole-muscle outputs for
//! damped, classic and rigid-tendon configurations, static equilibrium fibre lengths and the
//! DeGrooteFregly2016 replacement; exact derivatives against finite differences; consistency of the
//! explicit, implicit and tendon-force-state forms.

use cadence_model::activation::first_order_activation_derivative;
use cadence_model::muscle::convert::replace_with_degroote;
use cadence_model::muscle::curves::{
    ActiveForceLengthCurve, FiberForceLengthCurve, ForceVelocityCurve, SmoothSegmentedFunction, TendonForceLengthCurve,
};
use cadence_model::muscle::millard::{Millard2012Equilibrium, Millard2012EquilibriumParams};
use cadence_model::muscle::MuscleOutput;
use cadence_model::{Dual, HyperDual, Real};
use std::collections::HashMap;

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures");

fn read_csv(name: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(format!("{FIXTURES}/{name}")).unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    let rows = lines.filter(|l| !l.trim().is_empty()).map(|l| l.split(',').map(str::to_string).collect()).collect();
    (header, rows)
}

fn col(h: &[String], name: &str) -> usize {
    h.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name}"))
}

fn num(s: &str) -> f64 {
    s.parse().unwrap_or_else(|_| panic!("not a number: {s}"))
}

fn list(s: &str) -> Vec<f64> {
    s.split(';').map(num).collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / (1.0 + b.abs())
}

fn fal_curve(p: &[f64]) -> ActiveForceLengthCurve {
    ActiveForceLengthCurve {
        min_norm_active_fiber_length: p[0],
        transition_norm_fiber_length: p[1],
        max_norm_active_fiber_length: p[2],
        shallow_ascending_slope: p[3],
        minimum_value: p[4],
    }
}

fn fv_curve(p: &[f64]) -> ForceVelocityCurve {
    ForceVelocityCurve {
        concentric_slope_at_vmax: p[0],
        concentric_slope_near_vmax: p[1],
        isometric_slope: p[2],
        eccentric_slope_at_vmax: p[3],
        eccentric_slope_near_vmax: p[4],
        max_eccentric_velocity_force_multiplier: p[5],
        concentric_curviness: p[6],
        eccentric_curviness: p[7],
    }
}

fn fpe_curve(p: &[f64]) -> FiberForceLengthCurve {
    let mut c =
        FiberForceLengthCurve { strain_at_zero_force: p[0], strain_at_one_norm_force: p[1], ..Default::default() };
    if p.len() == 5 {
        c.stiffness_at_low_force = Some(p[2]);
        c.stiffness_at_one_norm_force = Some(p[3]);
        c.curviness = Some(p[4]);
    }
    c
}

fn fse_curve(p: &[f64]) -> TendonForceLengthCurve {
    let mut c = TendonForceLengthCurve { strain_at_one_norm_force: p[0], ..Default::default() };
    if p.len() == 4 {
        c.stiffness_at_one_norm_force = Some(p[1]);
        c.norm_force_at_toe_end = Some(p[2]);
        c.curviness = Some(p[3]);
    }
    c
}

fn build_curve(kind: &str, p: &[f64]) -> SmoothSegmentedFunction {
    match kind {
        "active_force_length" => fal_curve(p).build(),
        "force_velocity" => fv_curve(p).build(),
        "force_velocity_inverse" => fv_curve(p).build_inverse(),
        "fiber_force_length" => fpe_curve(p).build(),
        "tendon_force_length" => fse_curve(p).build(),
        other => panic!("unknown curve {other}"),
    }
    .unwrap()
}

#[test]
fn curves_match_opensim_4_6() {
    let (h, rows) = read_csv("millard_curves.csv");
    assert!(rows.len() > 700);
    let (ci, pi, xi, vi, d1i, d2i) =
        (col(&h, "curve"), col(&h, "params"), col(&h, "x"), col(&h, "value"), col(&h, "d1"), col(&h, "d2"));
    let mut worst = [0.0_f64; 3];
    for r in &rows {
        let c = build_curve(&r[ci], &list(&r[pi]));
        let x = num(&r[xi]);
        let (v, d1, d2) = (num(&r[vi]), num(&r[d1i]), num(&r[d2i]));
        let t = c.taylor(x);
        let errs = [rel(t[0], v), rel(t[1], d1), rel(t[2], d2)];
        for k in 0..3 {
            worst[k] = worst[k].max(errs[k]);
        }
        assert!(errs[0] < 1e-9 && errs[1] < 1e-9, "{}({x}; {}): ours {:?}, OpenSim {v} {d1}", r[ci], r[pi], t);
        assert!(errs[2] < 1e-9, "{}({x}; {}) d2: ours {}, OpenSim {d2}", r[ci], r[pi], t[2]);
        // The generic path gives the same numbers.
        let d = c.eval(Dual::new(x, 1.0));
        assert_eq!((d.re, d.du), (t[0], t[1]));
        let hd = c.eval(HyperDual::seed(x, 1.0, 1.0));
        assert_eq!(hd.d12(), t[2]);
    }
    eprintln!(
        "worst relative difference to OpenSim over {} curve points: value {:e}, d1 {:e}, d2 {:e}",
        rows.len(),
        worst[0],
        worst[1],
        worst[2]
    );
}

fn millard_configs() -> HashMap<String, Millard2012Equilibrium> {
    let (h, rows) = read_csv("millard_configs.csv");
    let mut out = HashMap::new();
    for r in rows {
        let f = |name: &str| num(&r[col(&h, name)]);
        let mut p = Millard2012EquilibriumParams::new(
            &r[col(&h, "name")],
            f("max_isometric_force"),
            f("optimal_fiber_length"),
            f("tendon_slack_length"),
            f("pennation_angle_at_optimal"),
        );
        p.max_contraction_velocity = f("max_contraction_velocity");
        p.fiber_damping = f("fiber_damping");
        p.ignore_tendon_compliance = r[col(&h, "ignore_tendon_compliance")] == "true";
        p.minimum_activation = f("minimum_activation");
        p.maximum_pennation_angle = f("maximum_pennation_angle");
        p.activation_time_constant = f("activation_time_constant");
        p.deactivation_time_constant = f("deactivation_time_constant");
        p.active_force_length_curve = fal_curve(&list(&r[col(&h, "active_force_length")]));
        p.force_velocity_curve = fv_curve(&list(&r[col(&h, "force_velocity")]));
        p.fiber_force_length_curve = fpe_curve(&list(&r[col(&h, "fiber_force_length")]));
        p.tendon_force_length_curve = fse_curve(&list(&r[col(&h, "tendon_force_length")]));
        out.insert(p.name.clone(), Millard2012Equilibrium::from_params(p).unwrap());
    }
    out
}

fn evaluate<T: Real>(m: &Millard2012Equilibrium, a: T, lmt: T, vmt: T, lm: T) -> MuscleOutput<T> {
    if m.ignore_tendon_compliance() {
        m.tendon_force_rigid(a, lmt, vmt)
    } else {
        m.fiber_velocity_explicit(a, lmt, vmt, lm)
    }
}

#[test]
fn muscle_states_match_opensim_4_6() {
    let muscles = millard_configs();
    let (h, rows) = read_csv("millard_states.csv");
    assert!(rows.len() > 250);
    let mut worst: f64 = 0.0;
    let mut per_config: HashMap<String, usize> = HashMap::new();
    for r in &rows {
        let m = &muscles[&r[0]];
        let f = |name: &str| num(&r[col(&h, name)]);
        let (e, a, lmt, vmt, lm) =
            (f("excitation"), f("activation"), f("mt_length"), f("mt_velocity"), f("fiber_length_state"));
        let o = evaluate(m, a, lmt, vmt, lm);
        let ac = m.clamp_activation(a);
        let (ta, td) = (m.params().activation_time_constant, m.params().deactivation_time_constant);
        let ours = [
            ("tendon_force", o.tendon_force),
            ("tendon_length", o.tendon_length),
            ("fiber_length", o.fiber_length),
            ("normalized_fiber_length", o.normalized_fiber_length),
            ("fiber_velocity", o.fiber_velocity),
            ("normalized_fiber_velocity", o.normalized_fiber_velocity),
            ("pennation_angle", o.pennation_angle),
            ("tendon_velocity", o.tendon_velocity),
            ("active_force_length_multiplier", o.active_force_length_multiplier),
            ("passive_force_multiplier", o.passive_force_multiplier),
            ("force_velocity_multiplier", o.force_velocity_multiplier),
            ("active_fiber_force", o.active_fiber_force),
            ("passive_fiber_force", o.passive_fiber_force + o.damping_fiber_force),
            ("passive_elastic_force", o.passive_fiber_force),
            ("passive_damping_force", o.damping_fiber_force),
            ("fiber_force", o.fiber_force),
            ("fiber_force_along_tendon", o.fiber_force_along_tendon),
            ("activation_derivative", first_order_activation_derivative(e, ac, ta, td)),
        ];
        for (name, v) in ours {
            let reference = f(name);
            // Forces relative to the larger of themselves and the max isometric force: OpenSim's
            // damped-model Newton stops at a force error of 1e-10 max isometric forces.
            let err = if name.contains("_force") && !name.contains("multiplier") {
                (v - reference).abs() / (reference.abs() + m.max_isometric_force())
            } else {
                rel(v, reference)
            };
            worst = worst.max(err);
            assert!(
                err < 1e-8,
                "{} {name}: ours {v}, OpenSim {reference} (state a={a} lmt={lmt} vmt={vmt} lm={lm})",
                r[0]
            );
        }
        if !m.ignore_tendon_compliance() {
            let d = f("fiber_length_derivative");
            assert!(rel(o.fiber_velocity, d) < 1e-8, "{}: fiber_length derivative {} vs {d}", r[0], o.fiber_velocity);
        }
        *per_config.entry(r[0].clone()).or_default() += 1;
    }
    assert_eq!(per_config.len(), muscles.len(), "{per_config:?}");
    eprintln!("worst relative difference to OpenSim over {} Millard states: {worst:e}", rows.len());
}

#[test]
fn equilibrium_fiber_length_matches_opensim_4_6() {
    let muscles = millard_configs();
    let (h, rows) = read_csv("millard_equilibrium.csv");
    assert!(rows.len() > 50);
    let mut worst: f64 = 0.0;
    for r in &rows {
        let m = &muscles[&r[0]];
        let f = |name: &str| num(&r[col(&h, name)]);
        let (a, lmt) = (f("activation"), f("mt_length"));
        let lm = m.equilibrium_fiber_length(a, lmt).unwrap();
        // OpenSim stops at a force error of 1e-8 max isometric forces.
        let err = rel(lm, f("fiber_length"));
        worst = worst.max(err);
        assert!(err < 1e-7, "{}: a={a} lmt={lmt}: ours {lm}, OpenSim {}", r[0], f("fiber_length"));
        let o = m.fiber_velocity_explicit(a, lmt, 0.0, lm);
        let ft = f("tendon_force");
        assert!((o.tendon_force - ft).abs() < 1e-6 * m.max_isometric_force(), "{}: {} vs {ft}", r[0], o.tendon_force);
        assert!(o.fiber_velocity.abs() < 1e-9, "{}: equilibrium fibre moves at {}", r[0], o.fiber_velocity);
    }
    eprintln!("worst relative difference of equilibrium fibre lengths over {} cases: {worst:e}", rows.len());
}

#[test]
fn degroote_replacement_matches_opensim_4_6() {
    let muscles = millard_configs();
    let (h, rows) = read_csv("degroote_replacement.csv");
    let mut n = 0;
    for r in rows.iter().filter(|r| r[0] == "millard") {
        let m = &muscles[&r[1]];
        let d = m.to_degroote();
        let f = |name: &str| num(&r[col(&h, name)]);
        assert_eq!(d.max_isometric_force, f("max_isometric_force"));
        assert_eq!(d.optimal_fiber_length, f("optimal_fiber_length"));
        assert_eq!(d.tendon_slack_length, f("tendon_slack_length"));
        assert_eq!(d.pennation_angle_at_optimal, f("pennation_angle_at_optimal"));
        assert_eq!(d.max_contraction_velocity, f("max_contraction_velocity"));
        assert_eq!(d.tendon_strain_at_one_norm_force, f("tendon_strain_at_one_norm_force"));
        assert_eq!(d.passive_fiber_strain_at_one_norm_force, f("passive_fiber_strain_at_one_norm_force"));
        assert_eq!(d.fiber_damping, f("fiber_damping"), "{}", r[1]);
        assert_eq!(d.ignore_tendon_compliance, r[col(&h, "ignore_tendon_compliance")] == "true");
        match m.degroote_activation_dynamics() {
            cadence_model::activation::ActivationDynamics::DeGroote2016 { tau_act, tau_deact, .. } => {
                assert_eq!((tau_act, tau_deact), (f("activation_time_constant"), f("deactivation_time_constant")));
            }
            other => panic!("{other:?}"),
        }
        assert!(d.validate().is_ok());
        n += 1;
    }
    assert_eq!(n, muscles.len());
}

#[test]
fn opensim_parameter_updates_and_clamps() {
    let damped = Millard2012Equilibrium::new("m", 800.0, 0.09, 0.25, 0.25);
    assert!(damped.uses_fiber_damping());
    assert_eq!(damped.effective_active_force_length_curve().minimum_value, 0.0);
    let classic = damped.modified(|p| p.fiber_damping = 0.0).unwrap();
    assert_eq!(classic.effective_active_force_length_curve().minimum_value, 0.1);
    assert_eq!(classic.effective_force_velocity_curve().concentric_slope_at_vmax, 0.125);
    assert_eq!(classic.effective_force_velocity_curve().eccentric_slope_at_vmax, 0.075);
    // The classic model's force-velocity curve and its inverse are inverses of each other.
    for v in [-1.3, -0.95, -0.4, 0.0, 0.3, 0.92, 1.2] {
        let f = classic.force_velocity_curve().value(v);
        assert!((classic.force_velocity_inverse_curve().value(f) - v).abs() < 1e-12, "{v}");
    }
    assert!(damped
        .modified(|p| {
            p.fiber_damping = 0.0;
            p.minimum_activation = 0.001;
        })
        .unwrap_err()
        .contains("minimum_activation"));
    // Minimum fibre length: the larger of the shortest active fibre and the fibre at 84.26 deg.
    assert!((damped.minimum_fiber_length() - 0.4441 * 0.09).abs() < 1e-15);
    let steep = damped.modified(|p| p.pennation_angle_at_optimal = 1.2).unwrap();
    assert!((steep.minimum_fiber_length() - 0.09 * 1.2_f64.sin() / 0.1_f64.acos().sin()).abs() < 1e-15);
    // Clamped, shortening fibre: no velocity, no fibre force.
    let o = damped.fiber_velocity_explicit(0.5, 0.26, -0.2, 0.01);
    assert_eq!(o.fiber_length, damped.minimum_fiber_length());
    assert_eq!((o.fiber_velocity, o.fiber_force), (0.0, 0.0));
    let e = Millard2012Equilibrium::new("bad", -1.0, 0.09, 0.25, 0.25).validate().unwrap_err();
    assert!(e.contains("'bad'") && e.contains("max_isometric_force"), "{e}");
    let e = damped.modified(|p| p.tendon_force_length_curve.curviness = Some(0.3)).unwrap_err();
    assert!(e.contains("all be set or all be empty"), "{e}");
}

/// d/dx of `f` along input `dir` by central differences with one Richardson extrapolation
/// (error O(h^4)).
fn fd(f: &dyn Fn([f64; 5]) -> f64, x: [f64; 5], dir: usize, h: f64) -> f64 {
    let d = |h: f64| {
        let (mut p, mut m) = (x, x);
        p[dir] += h;
        m[dir] -= h;
        (f(p) - f(m)) / (2.0 * h)
    };
    (4.0 * d(0.5 * h) - d(h)) / 3.0
}

/// First and second derivatives of every output of `eval` against finite differences.
fn check_derivatives(
    label: &str,
    eval: &dyn Fn(&[HyperDual; 5]) -> MuscleOutput<HyperDual>,
    x: [f64; 5],
    dirs: &[usize],
) {
    let value = |x: [f64; 5], k: usize| {
        let xs: [HyperDual; 5] = std::array::from_fn(|i| HyperDual::cst(x[i]));
        output_parts(&eval(&xs))[k].re()
    };
    let first = |x: [f64; 5], k: usize, d: usize| {
        let xs: [HyperDual; 5] = std::array::from_fn(|i| HyperDual::seed(x[i], if i == d { 1.0 } else { 0.0 }, 0.0));
        let o = eval(&xs);
        output_parts(&o)[k].d1()
    };
    for &d1 in dirs {
        for &d2 in dirs {
            let xs: [HyperDual; 5] = std::array::from_fn(|i| {
                HyperDual::seed(x[i], if i == d1 { 1.0 } else { 0.0 }, if i == d2 { 1.0 } else { 0.0 })
            });
            let o = eval(&xs);
            for (k, part) in output_parts(&o).iter().enumerate() {
                let h = 2e-6 * (x[d1].abs() + 1e-2);
                let g = fd(&|p| value(p, k), x, d1, h);
                // (plus the round-off of the values, amplified by the step)
                let tol = 1e-6 * (1.0 + g.abs()) + 1e-14 * (1.0 + part.re().abs()) / h;
                assert!((part.d1() - g).abs() <= tol, "{label} output {k} d/dx{d1}: exact {} vs fd {g}", part.d1());
                let h2 = 2e-6 * (x[d2].abs() + 1e-2);
                let gg = fd(&|p| first(p, k, d1), x, d2, h2);
                // Round-off of the first derivatives, amplified by the step, bounds what differences can see.
                let tol2 = 1e-5 * (1.0 + gg.abs()) + 1e-13 * (1.0 + part.d1().abs() + first(x, k, d2).abs()) / h2;
                assert!(
                    (part.d12() - gg).abs() <= tol2,
                    "{label} output {k} d2/dx{d1}dx{d2}: exact {} vs fd {gg}",
                    part.d12()
                );
            }
        }
    }
}

fn output_parts(o: &MuscleOutput<HyperDual>) -> [HyperDual; 8] {
    [
        o.tendon_force,
        o.fiber_length,
        o.fiber_velocity,
        o.force_velocity_multiplier,
        o.pennation_angle,
        o.fiber_force_along_tendon,
        o.normalized_tendon_force_derivative,
        o.equilibrium_residual,
    ]
}

#[test]
fn exact_derivatives_match_finite_differences() {
    let muscles = millard_configs();
    // (a, l_mt, v_mt, l_m, v_m) away from clamps and curve joins.
    let states = [[0.6, 0.33, 0.1, 0.085, 0.2], [0.3, 0.345, -0.3, 0.095, -0.4], [0.9, 0.32, 0.05, 0.07, 0.05]];
    for name in ["damped_default", "undamped_default", "custom_damped_parallel", "custom_undamped_pennated"] {
        let m = &muscles[name];
        let (lopt, ls) = (m.optimal_fiber_length(), m.tendon_slack_length());
        for s0 in states {
            // Rescale the state to this muscle's architecture; tendon strain 2 %.
            let lm = (s0[3] / 0.09) * lopt;
            let x = [s0[0], ls * 1.02 + lm * m.pennation_model().pennation(lm).cos, s0[2], lm, s0[4]];
            check_derivatives(
                &format!("{name} explicit"),
                &|v| m.fiber_velocity_explicit(v[0], v[1], v[2], v[3]),
                x,
                &[0, 1, 2, 3],
            );
            check_derivatives(
                &format!("{name} implicit"),
                &|v| m.fiber_length_implicit(v[0], v[1], v[2], v[3], v[4]),
                x,
                &[0, 1, 2, 3, 4],
            );
            let ft = m.fiber_velocity_explicit(x[0], x[1], x[2], x[3]).normalized_tendon_force;
            assert!(ft > 0.0);
            let y = [x[0], x[1], x[2], ft, 0.3];
            check_derivatives(
                &format!("{name} tendon-force state"),
                &|v| m.compliant_implicit(v[0], v[1], v[2], v[3], v[4]),
                y,
                &[0, 1, 2, 3, 4],
            );
        }
        let rigid = m.modified(|p| p.ignore_tendon_compliance = true).unwrap();
        for s0 in states {
            let x = [s0[0], ls + (s0[3] / 0.09) * lopt * 0.97, s0[2], 0.0, 0.0];
            check_derivatives(&format!("{name} rigid"), &|v| rigid.tendon_force_rigid(v[0], v[1], v[2]), x, &[0, 1, 2]);
        }
    }
}

#[test]
fn explicit_implicit_and_tendon_force_forms_agree() {
    let muscles = millard_configs();
    for (name, m) in &muscles {
        if m.ignore_tendon_compliance() {
            continue;
        }
        let lopt = m.optimal_fiber_length();
        let ls = m.tendon_slack_length();
        for (a, ln, strain, vmt) in [(0.5, 1.0, 0.03, 0.1), (0.2, 0.8, 0.02, -0.3), (0.9, 1.2, 0.04, 0.0)] {
            let lm = ln * lopt;
            let lmt = ls * (1.0 + strain) + lm * m.pennation_model().pennation(lm).cos;
            let ex = m.fiber_velocity_explicit(a, lmt, vmt, lm);
            assert!(ex.equilibrium_residual.abs() < 1e-12, "{name}: explicit residual {}", ex.equilibrium_residual);
            let im = m.fiber_length_implicit(a, lmt, vmt, lm, ex.fiber_velocity);
            assert!(im.equilibrium_residual.abs() < 1e-10, "{name}: implicit residual {}", im.equilibrium_residual);
            assert!((im.normalized_tendon_force_derivative - ex.normalized_tendon_force_derivative).abs() < 1e-9);
            let tf =
                m.compliant_implicit(a, lmt, vmt, ex.normalized_tendon_force, ex.normalized_tendon_force_derivative);
            assert!(
                tf.equilibrium_residual.abs() < 1e-9,
                "{name}: tendon-force form residual {}",
                tf.equilibrium_residual
            );
            assert!((tf.fiber_length - lm).abs() < 1e-12, "{name}: {} vs {lm}", tf.fiber_length);
            assert!((tf.fiber_velocity - ex.fiber_velocity).abs() < 1e-9 * (1.0 + ex.fiber_velocity.abs()));
        }
    }
}

#[test]
fn muscle_wrapper_dispatches_and_converts() {
    use cadence_model::model::{Muscle, MuscleModel};
    use cadence_model::path::{GeometryPath, PathPoint};
    let m = Millard2012Equilibrium::new("vas", 800.0, 0.09, 0.25, 0.25);
    let muscle = Muscle {
        name: "vas".into(),
        path: GeometryPath::new(vec![PathPoint::fixed(0, [0.0; 3]), PathPoint::fixed(0, [0.3, 0.0, 0.0])]),
        model: MuscleModel::Millard2012(Box::new(m.clone())),
        activation: m.activation_dynamics(),
    };
    assert!(muscle.compliant());
    assert_eq!(muscle.max_isometric_force(), 800.0);
    let a = muscle.fiber_length_explicit(0.5, 0.33, 0.1, 0.085);
    let b = m.fiber_velocity_explicit(0.5, 0.33, 0.1, 0.085);
    assert_eq!(a, b);
    let d = replace_with_degroote(&muscle);
    match &d.model {
        MuscleModel::DeGrooteFregly2016(dg) => {
            assert_eq!(dg.tendon_slack_length, 0.25);
            // The DeGroote fibre-length forms agree with each other.
            let ex = d.fiber_length_explicit(0.5, 0.33, 0.1, 0.085);
            let im = d.fiber_length_implicit(0.5, 0.33, 0.1, 0.085, ex.fiber_velocity);
            assert!(ex.equilibrium_residual.abs() < 1e-12 && im.equilibrium_residual.abs() < 1e-10);
            let tf = dg.compliant_implicit(
                0.5,
                0.33,
                0.1,
                ex.normalized_tendon_force,
                ex.normalized_tendon_force_derivative,
            );
            assert!(tf.equilibrium_residual.abs() < 1e-9, "{}", tf.equilibrium_residual);
        }
        other => panic!("{other:?}"),
    }
}
