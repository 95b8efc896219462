//! Metabolic energy models: one state worked by hand, the smoothed Bhargava form's exact
//! derivatives, its distance from the exact form, and the checks on bad parameters. (Agreement
//! with OpenSim 4.6's probes is in crates/cadence-osim/tests/osim_metabolics.rs.)

use cadence_model::activation::ActivationDynamics;
use cadence_model::metabolics::{
    Bhargava2004, Bhargava2004Smoothed, MetabolicInput, MetabolicModel, MetabolicMuscle, Metabolics, MuscleConstants, MuscleMass,
    Umberger2010,
};
use cadence_model::model::{Muscle, MuscleModel};
use cadence_model::muscle::DeGrooteFregly2016;
use cadence_model::path::GeometryPath;
use cadence_model::{HyperDual, Real};

const C: MuscleConstants = MuscleConstants { max_isometric_force: 1000.0, optimal_fiber_length: 0.1, max_contraction_velocity: 10.0, mass: 0.5 };

fn input<T: Real>(x: [T; 7]) -> MetabolicInput<T> {
    MetabolicInput {
        excitation: x[0],
        activation: x[1],
        normalized_fiber_length: x[2],
        fiber_velocity: x[3],
        active_fiber_force: x[4],
        passive_fiber_force: x[5],
        active_force_length_multiplier: x[6],
    }
}

/// Umberger 2010 at one shortening state, every term worked out from the published equations
/// (Umberger 2003 / 2010 as OpenSim documents them) rather than from the implementation.
#[test]
fn umberger_shortening_state_by_hand() {
    let u = Umberger2010 { use_bhargava_recruitment_model: false, ..Default::default() };
    let p = MetabolicMuscle::new(0, 0.5);
    // u = 0.6 > a = 0.4: A = 0.6. l = 0.9 <= 1. v = -0.2 m/s: v_n = -2 l_opt/s.
    let x = input([0.6, 0.4, 0.9, -0.2, 300.0, 10.0, 0.95]);
    let r = u.rate(&p, &C, &x);
    let s = 1.5;
    let am = s * 0.6f64.powf(0.6) * (128.0 * 0.5 + 25.0); // W/kg
    let alpha_slow = 100.0 / (10.0 / 2.5);
    let alpha_fast = 153.0 / 10.0;
    let sh = s * 0.36 * (alpha_slow * 2.0 * 0.5 + alpha_fast * 2.0 * 0.5);
    let w = 300.0 * 0.2 / 0.5;
    let close = |a: f64, b: f64| assert!((a - b).abs() <= 1e-12 * b.abs(), "{a} vs {b}");
    close(r.activation, am * 0.5);
    close(r.shortening, sh * 0.5);
    close(r.work, w * 0.5);
    close(r.total, (am + sh + w) * 0.5);
    assert_eq!(r.maintenance, 0.0);
    // With the shortening heat switched off, it is 0 in the parts and the total.
    let off = Umberger2010 { shortening_rate_on: false, ..u.clone() }.rate(&p, &C, &x);
    close(off.total, (am + w) * 0.5);
    assert_eq!(off.shortening, 0.0);
}

/// Lengthening against a large force: the work rate is negative and forbid_negative_total_power
/// raises the shortening heat until the total is zero; at a tiny excitation the heat rate is
/// raised to its minimum of 1 W/kg.
#[test]
fn umberger_total_is_kept_non_negative_and_heat_at_its_minimum() {
    let p = MetabolicMuscle::new(0, 0.5);
    let x = input([0.05, 0.05, 0.95, 0.5, 900.0, 0.0, 1.0]);
    let free = Umberger2010 { forbid_negative_total_power: false, enforce_minimum_heat_rate_per_muscle: false, ..Default::default() };
    assert!(free.rate(&p, &C, &x).total < -100.0);
    for u in [Umberger2010::default(), Umberger2010 { enforce_minimum_heat_rate_per_muscle: false, ..Default::default() }] {
        let kept = u.rate(&p, &C, &x);
        assert!(kept.total.abs() < 1e-9, "{}", kept.total);
    }
    // u = a = 0.001, v = 0.01 m/s: heat about 0.6 W/kg, raised to 1; work -900 * 0.01 / 0.5 W/kg.
    let tiny = input([0.001, 0.001, 0.95, 0.01, 900.0, 0.0, 1.0]);
    let heat_floor = Umberger2010 { forbid_negative_total_power: false, ..Default::default() };
    let r = heat_floor.rate(&p, &C, &tiny);
    assert!(r.activation + r.shortening < 0.5 * 1.0, "heat {} W is not below the minimum", r.activation + r.shortening);
    assert!((r.total - (1.0 - 18.0) * 0.5).abs() < 1e-12, "{}", r.total);
}

/// The smoothed Bhargava form: exact first and second derivatives (hyper-dual against central
/// differences of the plain form) at states on both sides of every switch.
#[test]
fn smoothed_bhargava_derivatives_are_exact() {
    let b = Bhargava2004Smoothed::smoothed();
    let p = MetabolicMuscle::new(0, 0.6);
    let states = [
        [0.5, 0.4, 0.8, -0.05, 200.0, 5.0, 0.9],
        [0.2, 0.3, 1.2, 0.03, 150.0, 40.0, 0.7],
        [0.05, 0.02, 1.05, 0.2, 10.0, 300.0, 0.95],
        [0.9, 0.9, 0.6, -0.001, 800.0, 0.0, 0.5],
    ];
    let f = |x: [f64; 7]| b.rate(&p, &C, &input(x)).total;
    for x0 in states {
        for i in 0..7 {
            for j in 0..7 {
                let mut x = [HyperDual::cst(0.0); 7];
                for k in 0..7 {
                    x[k] = HyperDual::seed(x0[k], if k == i { 1.0 } else { 0.0 }, if k == j { 1.0 } else { 0.0 });
                }
                let r = b.rate(&p, &C, &input(x)).total;
                assert!((r.re() - f(x0)).abs() <= 1e-12 * f(x0).abs().max(1.0));
                let h = 1e-6 * x0[i].abs().max(1e-3);
                let (mut xp, mut xm) = (x0, x0);
                xp[i] += h;
                xm[i] -= h;
                let d1 = (f(xp) - f(xm)) / (2.0 * h);
                assert!((r.d1() - d1).abs() <= 1e-5 * d1.abs().max(1.0), "state {x0:?} d/dx{i}: {} vs {d1}", r.d1());
                // Second derivative: central difference of the exact first derivative.
                let g = |x: [f64; 7]| {
                    let mut y = [HyperDual::cst(0.0); 7];
                    for k in 0..7 {
                        y[k] = HyperDual::seed(x[k], if k == j { 1.0 } else { 0.0 }, 0.0);
                    }
                    b.rate(&p, &C, &input(y)).total.d1()
                };
                let d2 = (g(xp) - g(xm)) / (2.0 * h);
                assert!((r.d12() - d2).abs() <= 1e-4 * d2.abs().max(1.0), "state {x0:?} d2/dx{i}dx{j}: {} vs {d2}", r.d12());
            }
        }
    }
}

/// How far the tanh form is from the exact one: where no switch is near, the tanh blends are
/// exact to round-off at the default smoothing of 10 (tanh(10 c) = +-1 for |c| >= 2); the
/// velocity switch is blurred over |v| of about 0.1 m/s, where the difference is
/// 0.25 F |v| (1 - tanh(10 |v|)) / 2 at most.
#[test]
fn smoothed_bhargava_against_exact() {
    let exact = Bhargava2004Smoothed::default();
    let smooth = Bhargava2004Smoothed::smoothed();
    let p = MetabolicMuscle::new(0, 0.5);
    // Shortening fast (v = -3 m/s: tanh(-30) = -1): the two agree.
    let fast = input([0.7, 0.6, 0.9, -3.0, 100.0, 20.0, 0.9]);
    let (e, s) = (exact.rate(&p, &C, &fast).total, smooth.rate(&p, &C, &fast).total);
    assert!((e - s).abs() <= 1e-12 * e.abs(), "{e} vs {s}");
    // Slow shortening (v = -0.05 m/s): the shortening heat is blended, 0.25 F |v| (1 + tanh(10 v)) / 2 less.
    let v = -0.05;
    let slow = input([0.7, 0.6, 0.9, v, 100.0, 20.0, 0.9]);
    let (e, s) = (exact.rate(&p, &C, &slow), smooth.rate(&p, &C, &slow));
    let expected = 0.25 * 120.0 * v.abs() * (1.0 + (10.0 * (v + 1e-16_f64)).tanh()) / 2.0;
    assert!(((e.shortening - s.shortening) - expected).abs() < 1e-12, "{} vs {expected}", e.shortening - s.shortening);
}

fn muscle() -> Muscle {
    let m = DeGrooteFregly2016::new("m", 1000.0, 0.1, 0.2, 0.0);
    Muscle {
        name: "m".into(),
        path: GeometryPath::new(vec![]),
        model: MuscleModel::DeGrooteFregly2016(m),
        activation: ActivationDynamics::default(),
    }
}

#[test]
fn muscle_mass_from_force_and_given() {
    let m = muscle();
    let mut p = MetabolicMuscle::new(0, 0.5);
    // 1000 N / 0.25e6 N/m^2 * 1059.7 kg/m^3 * 0.1 m.
    assert!((p.mass_kg(&m) - 1000.0 / 0.25e6 * 1059.7 * 0.1).abs() < 1e-15);
    p.mass = MuscleMass::Provided(0.3);
    assert_eq!(p.mass_kg(&m), 0.3);
}

#[test]
fn bad_parameters_are_errors_that_name_probe_and_muscle() {
    let muscles = [muscle()];
    let probe = |f: &dyn Fn(&mut MetabolicMuscle), model: MetabolicModel| {
        let mut p = MetabolicMuscle::new(0, 0.5);
        f(&mut p);
        Metabolics { name: "probe".into(), model, muscles: vec![p] }.validate(&muscles)
    };
    let u = || MetabolicModel::Umberger2010(Umberger2010::default());
    assert!(probe(&|_| {}, u()).is_ok());
    assert!(probe(&|_| {}, MetabolicModel::Bhargava2004(Bhargava2004::default())).is_ok());
    for (f, want) in [
        (&(|p: &mut MetabolicMuscle| p.ratio_slow_twitch_fibers = 1.5) as &dyn Fn(&mut MetabolicMuscle), "ratio_slow_twitch_fibers must be in [0, 1]"),
        (&|p: &mut MetabolicMuscle| p.mass = MuscleMass::Provided(0.0), "provided_muscle_mass must be a positive number"),
        (&|p: &mut MetabolicMuscle| p.mass = MuscleMass::FromForce { specific_tension: -1.0, density: 1000.0 }, "specific_tension and density"),
        (&|p: &mut MetabolicMuscle| p.muscle = 3, "muscle index 3 does not exist"),
    ] {
        let e = probe(f, u()).unwrap_err();
        assert!(e.contains("metabolics 'probe'") && e.contains(want), "{e}");
    }
    let e = probe(&|_| {}, MetabolicModel::Bhargava2004Smoothed(Bhargava2004Smoothed { power_smoothing: 0.0, ..Bhargava2004Smoothed::smoothed() }))
        .unwrap_err();
    assert!(e.contains("power_smoothing must be a positive number"), "{e}");
    let twice = Metabolics { name: "probe".into(), model: u(), muscles: vec![MetabolicMuscle::new(0, 0.5), MetabolicMuscle::new(0, 0.4)] };
    assert!(twice.validate(&muscles).unwrap_err().contains("listed twice"));
}
