//! Crank loads: constant power, road load against hand computation, tabulated torques.

use cadence_model::crank::{periodic_spline, CrankLoad, RoadLoad, TableVariable};
use cadence_model::{Dual, HyperDual, Real};
use std::f64::consts::{PI, TAU};

#[test]
fn constant_power_gives_torque_times_speed_equal_power() {
    let load = CrankLoad::constant_power(250.0);
    load.validate().unwrap();
    for omega in [1.0, 3.0, 9.42, 12.5, 20.0] {
        let t = load.resistive_torque(0.0, 0.0, omega);
        assert!((t * omega - 250.0).abs() < 1e-12, "omega {omega}: {}", t * omega);
        assert!((load.power(0.0, 0.0, omega) - 250.0).abs() < 1e-12);
    }
    // Finite and C2 below the floor.
    assert!((load.resistive_torque(0.0, 0.0, 0.0) - 750.0).abs() < 1e-12);
    let f = |w: f64| load.resistive_torque(0.0, 0.0, w);
    let fd = |w: f64| load.resistive_torque(Dual::cst(0.0), Dual::cst(0.0), Dual::new(w, 1.0)).du;
    let fh =
        |w: f64| load.resistive_torque(HyperDual::cst(0.0), HyperDual::cst(0.0), HyperDual::seed(w, 1.0, 1.0)).d12();
    let e = 1e-9;
    assert!((f(1.0 - e) - f(1.0 + e)).abs() < 1e-6);
    // Slope and curvature continuous (the curvature 2P/omega_min^3 = 500 moves the slope by ~1e-6).
    assert!((fd(1.0 - e) - fd(1.0 + e)).abs() < 1e-5);
    assert!((fh(1.0 - e) - fh(1.0 + e)).abs() < 1e-5);
    assert!((fd(9.0) + 250.0 / 81.0).abs() < 1e-12);
    assert!((fh(9.0) - 500.0 / 729.0).abs() < 1e-12);
    assert_eq!(load.equivalent_inertia(), 0.0);
    assert!(CrankLoad::ConstantPower { power_w: 200.0, omega_min: 0.0, inertia_kg_m2: 0.0 }.validate().is_err());
}

#[test]
fn road_load_matches_hand_computation() {
    // 80 kg, 53x15 gear, 0.335 m wheel, Crr 0.004, CdA 0.3 m^2, 3 % climb, 97.5 % drivetrain.
    let mut r = RoadLoad::new(80.0, 53.0 / 15.0, 0.335, 0.004, 0.3);
    r.grade = 0.03;
    r.drivetrain_efficiency = 0.975;
    r.air_density = 1.2;
    r.gravity = 9.81;
    let load = CrankLoad::RoadLoad(r.clone());
    load.validate().unwrap();
    let cadence_rpm = 90.0;
    let omega = cadence_rpm * TAU / 60.0;
    let g_r = 53.0 / 15.0 * 0.335;
    let v = omega * g_r; // about 11.15 m/s
    assert!((r.speed(omega) - v).abs() < 1e-12);
    let theta = 0.03f64.atan();
    let f_roll = 80.0 * 9.81 * 0.004 * theta.cos();
    let f_grade = 80.0 * 9.81 * theta.sin();
    let f_aero = 0.5 * 1.2 * 0.3 * v * v;
    let f = f_roll + f_grade + f_aero;
    assert!((r.resisting_force(v) - f).abs() < 1e-10);
    let torque = f * g_r / 0.975;
    assert!((load.resistive_torque(0.0, 0.0, omega) - torque).abs() < 1e-10);
    // Power at the crank = power at the wheel / efficiency.
    assert!((load.power(0.0, 0.0, omega) - f * v / 0.975).abs() < 1e-9);
    // Equivalent inertia: 0.5 I omega^2 = 0.5 m v^2 / eta.
    let inertia = load.equivalent_inertia();
    assert!((inertia - 80.0 * g_r * g_r / 0.975).abs() < 1e-12);
    assert!((0.5 * inertia * omega * omega - 0.5 * 80.0 * v * v / 0.975).abs() < 1e-9);
    // Generalised force includes the inertia.
    let gf = load.generalized_force(0.0, 0.0, omega, 2.0);
    assert!((gf + torque + 2.0 * inertia).abs() < 1e-9);
    // Exact derivative: dT/domega = rho CdA v G r / eta * G r.
    let d = load.resistive_torque(Dual::cst(0.0), Dual::cst(0.0), Dual::new(omega, 1.0)).du;
    assert!((d - 1.2 * 0.3 * v * g_r * g_r / 0.975).abs() < 1e-10);
    // Validation names the parameter.
    r.drivetrain_efficiency = 1.2;
    assert!(r.validate().unwrap_err().contains("drivetrain_efficiency"));
}

#[test]
fn tabulated_loads_reproduce_their_knots() {
    // Torque against time: natural spline.
    let t = [0.0, 0.2, 0.5, 0.7, 1.0];
    let y = [10.0, 14.0, 9.0, 12.0, 11.0];
    let load = CrankLoad::tabulated_time(&t, &y).unwrap();
    load.validate().unwrap();
    for i in 0..t.len() {
        assert!((load.resistive_torque(t[i], 0.0, 5.0) - y[i]).abs() < 1e-12);
    }
    assert!(CrankLoad::tabulated_time(&[0.0, 0.0], &[1.0, 2.0]).is_err());

    // Torque against crank angle: periodic, with continuous slope and curvature at the wrap.
    let ang: Vec<f64> = (0..12).map(|i| i as f64 * TAU / 12.0).collect();
    let tq: Vec<f64> = ang.iter().map(|a| 20.0 + 8.0 * (2.0 * a).sin() + 3.0 * a.cos()).collect();
    let load = CrankLoad::tabulated_angle(&ang, &tq).unwrap();
    load.validate().unwrap();
    for (a, y) in ang.iter().zip(&tq) {
        for rev in [-2.0, 0.0, 1.0, 5.0] {
            let v = load.resistive_torque(0.0, a + rev * TAU, 5.0);
            assert!((v - y).abs() < 1e-9, "angle {a} + {rev} rev: {v} vs {y}");
        }
    }
    let CrankLoad::Tabulated { variable, spline, .. } = &load else { unreachable!() };
    assert_eq!(*variable, TableVariable::CrankAngle);
    let e = 1e-9;
    let (lo, hi) = (spline.eval(TAU - e), spline.eval(e));
    assert!((lo.0 - hi.0).abs() < 1e-6 && (lo.1 - hi.1).abs() < 1e-6 && (lo.2 - hi.2).abs() < 1e-5, "{lo:?} {hi:?}");
    // A smooth periodic function is reproduced between the knots too.
    let mid = load.resistive_torque(0.0, PI / 12.0, 5.0);
    let exact = 20.0 + 8.0 * (PI / 6.0).sin() + 3.0 * (PI / 12.0).cos();
    assert!((mid - exact).abs() < 0.05, "{mid} vs {exact}");
    // Derivative with respect to angle passes through the wrap.
    let d0 = load.resistive_torque(Dual::cst(0.0), Dual::new(0.3, 1.0), Dual::cst(5.0)).du;
    let d1 = load.resistive_torque(Dual::cst(0.0), Dual::new(0.3 + TAU, 1.0), Dual::cst(5.0)).du;
    assert!((d0 - d1).abs() < 1e-9 && d0.re() != 0.0);

    // Bad tables are errors, not panics.
    assert!(periodic_spline(&[0.0, 1.0, 7.0], &[1.0, 2.0, 3.0], TAU).is_err());
    assert!(periodic_spline(&[0.0], &[1.0], TAU).is_err());
    assert!(periodic_spline(&[0.0, 1.0], &[1.0, f64::NAN], TAU).is_err());
}
