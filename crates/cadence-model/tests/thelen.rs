//! Thelen2003Muscle against OpenSim 4.6 (fixtures from tools/reference/muscle_models.py): whole-muscle
//! outputs with the fibre-length state, static equilibrium fibre lengths and the DeGrooteFregly2016
//! replacement; the closed-form inverse of OpenSim's force-velocity relation; exact derivatives
//! against finite differences; consistency of the explicit, implicit and tendon-force-state forms.

use cadence_model::activation::first_order_activation_derivative;
use cadence_model::muscle::thelen::Thelen2003;
use cadence_model::muscle::MuscleOutput;
use cadence_model::{HyperDual, Real};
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

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / (1.0 + b.abs())
}

fn thelen_configs() -> HashMap<String, Thelen2003> {
    let (h, rows) = read_csv("thelen_configs.csv");
    let mut out = HashMap::new();
    for r in rows {
        let f = |name: &str| num(&r[col(&h, name)]);
        let mut m = Thelen2003::new(
            &r[col(&h, "name")],
            f("max_isometric_force"),
            f("optimal_fiber_length"),
            f("tendon_slack_length"),
            f("pennation_angle_at_optimal"),
        );
        m.max_contraction_velocity = f("max_contraction_velocity");
        m.fmax_tendon_strain = f("FmaxTendonStrain");
        m.fmax_muscle_strain = f("FmaxMuscleStrain");
        m.kshape_active = f("KshapeActive");
        m.kshape_passive = f("KshapePassive");
        m.af = f("Af");
        m.flen = f("Flen");
        m.fv_linear_extrap_threshold = f("fv_linear_extrap_threshold");
        m.maximum_pennation_angle = f("maximum_pennation_angle");
        m.minimum_activation = f("minimum_activation");
        m.activation_time_constant = f("activation_time_constant");
        m.deactivation_time_constant = f("deactivation_time_constant");
        m.validate().unwrap();
        out.insert(m.name.clone(), m);
    }
    out
}

#[test]
fn muscle_states_match_opensim_4_6() {
    let muscles = thelen_configs();
    let (h, rows) = read_csv("thelen_states.csv");
    assert!(rows.len() > 100);
    let mut worst: f64 = 0.0;
    // Which part of the force-velocity relation the states exercise: shortening extrapolated,
    // shortening, lengthening, lengthening extrapolated.
    let mut regions = [0usize; 4];
    for r in &rows {
        let m = &muscles[&r[0]];
        let f = |name: &str| num(&r[col(&h, name)]);
        let (e, a, lmt, vmt, lm) =
            (f("excitation"), f("activation"), f("mt_length"), f("mt_velocity"), f("fiber_length_state"));
        let o = m.fiber_velocity_explicit(a, lmt, vmt, lm);
        let ac = m.clamp_activation(a);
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
            ("passive_fiber_force", o.passive_fiber_force),
            ("fiber_force", o.fiber_force),
            ("fiber_force_along_tendon", o.fiber_force_along_tendon),
            ("fiber_length_derivative", o.fiber_velocity),
            (
                "activation_derivative",
                first_order_activation_derivative(e, ac, m.activation_time_constant, m.deactivation_time_constant),
            ),
        ];
        for (name, v) in ours {
            let reference = f(name);
            let err = rel(v, reference);
            worst = worst.max(err);
            assert!(
                err < 1e-8,
                "{} {name}: ours {v}, OpenSim {reference} (state a={a} lmt={lmt} vmt={vmt} lm={lm})",
                r[0]
            );
        }
        let fv = o.force_velocity_multiplier;
        let thr = m.fv_linear_extrap_threshold * m.flen;
        let k = if o.normalized_fiber_velocity == 0.0 {
            continue;
        } else if fv <= 0.0 {
            0
        } else if fv <= 1.0 {
            1
        } else if fv < thr {
            2
        } else {
            3
        };
        regions[k] += 1;
    }
    assert!(regions.iter().all(|&n| n > 0), "force-velocity regions exercised: {regions:?}");
    eprintln!(
        "worst relative difference to OpenSim over {} Thelen states: {worst:e}; fv regions {regions:?}",
        rows.len()
    );
}

#[test]
fn equilibrium_fiber_length_matches_opensim_4_6() {
    let muscles = thelen_configs();
    let (h, rows) = read_csv("thelen_equilibrium.csv");
    assert!(rows.len() > 30);
    let mut worst: f64 = 0.0;
    for r in &rows {
        let m = &muscles[&r[0]];
        let f = |name: &str| num(&r[col(&h, name)]);
        let (a, lmt) = (f("activation"), f("mt_length"));
        let lm = m.equilibrium_fiber_length(a, lmt).unwrap();
        let err = rel(lm, f("fiber_length"));
        worst = worst.max(err);
        assert!(err < 1e-7, "{}: a={a} lmt={lmt}: ours {lm}, OpenSim {}", r[0], f("fiber_length"));
        let o = m.fiber_velocity_explicit(a, lmt, 0.0, lm);
        assert!((o.tendon_force - f("tendon_force")).abs() < 1e-6 * m.max_isometric_force);
        assert!(o.fiber_velocity.abs() < 1e-9, "{}: {}", r[0], o.fiber_velocity);
    }
    eprintln!("worst relative difference of Thelen equilibrium fibre lengths over {} cases: {worst:e}", rows.len());
}

#[test]
fn degroote_replacement_matches_opensim_4_6() {
    let muscles = thelen_configs();
    let (h, rows) = read_csv("degroote_replacement.csv");
    let mut n = 0;
    for r in rows.iter().filter(|r| r[0] == "thelen") {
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
        assert_eq!(d.fiber_damping, f("fiber_damping"));
        assert_eq!(d.ignore_tendon_compliance, r[col(&h, "ignore_tendon_compliance")] == "true");
        match m.degroote_activation_dynamics() {
            cadence_model::activation::ActivationDynamics::DeGroote2016 { tau_act, tau_deact, .. } => {
                assert_eq!((tau_act, tau_deact), (f("activation_time_constant"), f("deactivation_time_constant")));
            }
            other => panic!("{other:?}"),
        }
        n += 1;
    }
    assert_eq!(n, muscles.len());
}

#[test]
fn force_velocity_inverse_is_exact_in_every_region() {
    for m in thelen_configs().values() {
        for a in [0.01, 0.3, 1.0] {
            for fal in [0.4, 1.0] {
                for f in [
                    -0.3,
                    -0.01,
                    0.0,
                    0.2,
                    0.7,
                    1.0,
                    1.1,
                    0.5 * (1.0 + m.fv_linear_extrap_threshold * m.flen),
                    m.fv_linear_extrap_threshold * m.flen,
                    1.6,
                    2.2,
                ] {
                    let v = m.normalized_fiber_velocity(a, fal, a * fal * f);
                    let back = m.force_velocity(a, v);
                    assert!(
                        (back - f).abs() < 1e-12 * (1.0 + f.abs()),
                        "{}: a={a} fal={fal} f={f} v={v} back={back}",
                        m.name
                    );
                }
            }
        }
        // Tendon curve and its inverse, across the toe and the linear part.
        for ft in [1e-4, 0.1, 0.33, 0.5, 1.0, 2.0] {
            let (lt, dlt) = m.tendon_force_length_inverse(ft);
            let (back, slope) = m.tendon_force_length_and_slope(lt);
            assert!((back - ft).abs() < 1e-12, "{}: {ft} -> {lt} -> {back}", m.name);
            assert!((dlt * slope - 1.0).abs() < 1e-12);
        }
        let (e_toe, _) = m.tendon_toe();
        let below = m.tendon_force_length(1.0 + e_toe * (1.0 - 1e-12));
        let above = m.tendon_force_length(1.0 + e_toe * (1.0 + 1e-12));
        assert!((below - 0.33).abs() < 1e-10 && (above - 0.33).abs() < 1e-10);
        assert!((m.tendon_force_length(1.0 + m.fmax_tendon_strain) - 1.0).abs() < 1e-12);
    }
}

fn fd(f: &dyn Fn([f64; 5]) -> f64, x: [f64; 5], dir: usize, h: f64) -> f64 {
    let d = |h: f64| {
        let (mut p, mut m) = (x, x);
        p[dir] += h;
        m[dir] -= h;
        (f(p) - f(m)) / (2.0 * h)
    };
    (4.0 * d(0.5 * h) - d(h)) / 3.0
}

fn parts(o: &MuscleOutput<HyperDual>) -> [HyperDual; 7] {
    [
        o.tendon_force,
        o.fiber_length,
        o.fiber_velocity,
        o.force_velocity_multiplier,
        o.fiber_force_along_tendon,
        o.normalized_tendon_force_derivative,
        o.equilibrium_residual,
    ]
}

fn check_derivatives(
    label: &str,
    eval: &dyn Fn(&[HyperDual; 5]) -> MuscleOutput<HyperDual>,
    x: [f64; 5],
    dirs: &[usize],
) {
    let value = |x: [f64; 5], k: usize| parts(&eval(&std::array::from_fn(|i| HyperDual::cst(x[i]))))[k].re();
    let first = |x: [f64; 5], k: usize, d: usize| {
        let xs: [HyperDual; 5] = std::array::from_fn(|i| HyperDual::seed(x[i], if i == d { 1.0 } else { 0.0 }, 0.0));
        parts(&eval(&xs))[k].d1()
    };
    for &d1 in dirs {
        for &d2 in dirs {
            let xs: [HyperDual; 5] = std::array::from_fn(|i| {
                HyperDual::seed(x[i], if i == d1 { 1.0 } else { 0.0 }, if i == d2 { 1.0 } else { 0.0 })
            });
            for (k, part) in parts(&eval(&xs)).iter().enumerate() {
                let h = 2e-6 * (x[d1].abs() + 1e-2);
                let g = fd(&|p| value(p, k), x, d1, h);
                let tol1 = 1e-6 * (1.0 + g.abs()) + 1e-14 * (1.0 + part.re().abs()) / h;
                assert!((part.d1() - g).abs() <= tol1, "{label} output {k} d/dx{d1}: {} vs fd {g}", part.d1());
                let h2 = 5e-5 * (x[d2].abs() + 1e-2);
                let gg = fd(&|p| first(p, k, d1), x, d2, h2);
                let tol = 1e-5 * (1.0 + gg.abs()) + 1e-13 * (1.0 + part.d1().abs() + first(x, k, d2).abs()) / h2;
                assert!(
                    (part.d12() - gg).abs() <= tol,
                    "{label} output {k} d2/dx{d1}dx{d2}: {} vs fd {gg}",
                    part.d12()
                );
            }
        }
    }
}

#[test]
fn exact_derivatives_match_finite_differences() {
    for m in thelen_configs().values() {
        let (lopt, ls) = (m.optimal_fiber_length, m.tendon_slack_length);
        let pm = m.pennation_model();
        // (a, normalized fibre length, tendon strain, v_mt, normalized fibre velocity for the
        // implicit form): shortening, lengthening and extrapolated fV, toe and linear tendon.
        for (a, ln, strain, vmt, vn) in [
            // (Not at l = 1 exactly: the passive curve has a kink there.)
            (0.6, 0.97, 0.3, 0.1, -0.3),
            (0.2, 0.85, 0.9, -0.3, 0.05),
            (0.9, 1.15, 1.3, 0.05, 0.5),
            (0.3, 1.2, 0.05, -0.05, -1.2),
            (0.1, 0.9, 1.0, 0.2, 0.9),
        ] {
            let lm = ln * lopt;
            let lmt = ls * (1.0 + strain * m.fmax_tendon_strain) + lm * pm.pennation(lm).cos;
            let x = [a, lmt, vmt, lm, vn * m.max_contraction_velocity * lopt];
            let name = &format!(
                "{} (a={a} ln={ln} strain={strain} vmt={vmt}; fv={})",
                m.name,
                m.fiber_velocity_explicit(a, lmt, vmt, lm).force_velocity_multiplier
            );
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
            let ft = m.fiber_velocity_explicit(a, lmt, vmt, lm).normalized_tendon_force;
            let y = [a, lmt, vmt, ft, 0.4];
            check_derivatives(
                &format!("{name} tendon-force state"),
                &|v| m.compliant_implicit(v[0], v[1], v[2], v[3], v[4]),
                y,
                &[0, 1, 2, 3, 4],
            );
            let mut rigid = m.clone();
            rigid.ignore_tendon_compliance = true;
            let z = [a, ls + lm * pm.pennation(lm).cos, vmt, 0.0, 0.0];
            check_derivatives(&format!("{name} rigid"), &|v| rigid.tendon_force_rigid(v[0], v[1], v[2]), z, &[0, 1, 2]);
        }
    }
}

#[test]
fn explicit_implicit_and_tendon_force_forms_agree() {
    for m in thelen_configs().values() {
        let pm = m.pennation_model();
        for (a, ln, strain, vmt) in [(0.5, 1.0, 0.02, 0.1), (0.2, 0.8, 0.01, -0.3), (0.9, 1.2, 0.05, 0.0)] {
            let lm = ln * m.optimal_fiber_length;
            let lmt = m.tendon_slack_length * (1.0 + strain) + lm * pm.pennation(lm).cos;
            let ex = m.fiber_velocity_explicit(a, lmt, vmt, lm);
            assert!(ex.equilibrium_residual.abs() < 1e-12, "{}: {}", m.name, ex.equilibrium_residual);
            let im = m.fiber_length_implicit(a, lmt, vmt, lm, ex.fiber_velocity);
            assert!(im.equilibrium_residual.abs() < 1e-11, "{}: implicit residual {}", m.name, im.equilibrium_residual);
            let tf =
                m.compliant_implicit(a, lmt, vmt, ex.normalized_tendon_force, ex.normalized_tendon_force_derivative);
            assert!(tf.equilibrium_residual.abs() < 1e-10, "{}: {}", m.name, tf.equilibrium_residual);
            assert!((tf.fiber_length - lm).abs() < 1e-12);
            assert!((tf.fiber_velocity - ex.fiber_velocity).abs() < 1e-9 * (1.0 + ex.fiber_velocity.abs()));
        }
    }
}

#[test]
fn defaults_and_validation_follow_opensim() {
    let m = Thelen2003::new("soleus", 700.0, 0.09, 0.3, 0.2);
    assert_eq!((m.fmax_tendon_strain, m.fmax_muscle_strain, m.kshape_active, m.kshape_passive), (0.04, 0.6, 0.45, 5.0));
    assert_eq!((m.af, m.flen, m.fv_linear_extrap_threshold), (0.25, 1.4, 0.95));
    assert_eq!((m.activation_time_constant, m.deactivation_time_constant, m.minimum_activation), (0.015, 0.05, 0.01));
    assert!((m.maximum_pennation_angle - 0.1_f64.acos()).abs() < 1e-15);
    assert!(m.validate().is_ok());
    let mut bad = m.clone();
    bad.flen = 0.9;
    assert!(bad.validate().unwrap_err().contains("Flen"));
    bad = m.clone();
    bad.minimum_activation = 0.001;
    assert!(bad.validate().unwrap_err().contains("minimum_activation"));
    // Parallel fibres: OpenSim's minimum fibre length is 0 (no clamp).
    let mut parallel = m.clone();
    parallel.pennation_angle_at_optimal = 0.0;
    assert_eq!(parallel.minimum_fiber_length(), 0.0);
}
