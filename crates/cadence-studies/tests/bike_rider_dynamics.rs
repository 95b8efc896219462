//! The built-in model's dynamics: inverse and forward dynamics agree, the mass matrix is
//! symmetric, and a passive forward simulation conserves energy to the integrator tolerance.
use cadence_model::integrate::{dormand_prince, Tolerances};
use cadence_studies::bike_rider::{build, BikeRiderParams};
use cadence_studies::cycling::LoadSpec;

fn model() -> cadence_model::model::Model {
    let load = LoadSpec::ConstantPower { power_w: 0.0, inertia_kg_m2: 0.0 }.build().unwrap();
    build(&BikeRiderParams::default(), load).unwrap().0
}

#[test]
fn inverse_and_forward_dynamics_round_trip() {
    let m = model();
    let mb = &m.multibody;
    let q = [0.4, 0.9, -1.3, 0.1, 0.5, -0.6, -0.2];
    let qd = [9.0, 1.5, -2.0, 3.0, -1.0, 2.5, 0.7];
    let tau = [5.0, -20.0, 15.0, 3.0, 12.0, -8.0, 1.0];
    let qdd = mb.forward_dynamics(&q, &qd, &tau, &[]);
    let back = mb.inverse_dynamics(&q, &qd, &qdd, &[]);
    let mm = mb.mass_matrix(&q);
    for i in 0..7 {
        assert!((back[i] - tau[i]).abs() < 1e-9 * (1.0 + tau[i].abs()), "coordinate {i}: {} vs {}", back[i], tau[i]);
        for j in 0..7 {
            assert!((mm[i][j] - mm[j][i]).abs() < 1e-12, "mass matrix not symmetric at {i},{j}");
        }
    }
    // M qdd + bias = tau
    let bias = mb.inverse_dynamics(&q, &qd, &[0.0; 7], &[]);
    for i in 0..7 {
        let s: f64 = (0..7).map(|j| mm[i][j] * qdd[j]).sum();
        assert!((s + bias[i] - tau[i]).abs() < 1e-9 * (1.0 + tau[i].abs()));
    }
}

#[test]
fn constrained_rider_round_trip() {
    // With the feet on the pedals: forward dynamics with multipliers, then inverse dynamics with
    // the constraint loads returns the applied forces.
    let m = model();
    let mb = &m.multibody;
    let q = [0.4, 0.9, -1.3, 0.1, 0.5, -0.6, -0.2];
    let qd = [9.0, 1.5, -2.0, 3.0, -1.0, 2.5, 0.7];
    let tau = [5.0, -20.0, 15.0, 3.0, 12.0, -8.0, 1.0];
    let (qdd, lambda) = mb.forward_dynamics_constrained(&q, &qd, &tau, &[], &m.constraints, &[]);
    let k = mb.kinematics(&q, &qd, &qdd);
    let mut loads = vec![];
    let mut off = 0;
    for c in &m.constraints {
        assert!(c.acceleration_error(mb, &k).iter().all(|e| e.abs() < 1e-9));
        loads.extend(c.loads(mb, &k, &lambda[off..off + c.len()]));
        off += c.len();
    }
    let back = mb.inverse_dynamics(&q, &qd, &qdd, &loads);
    for i in 0..7 {
        assert!((back[i] - tau[i]).abs() < 1e-9 * (1.0 + tau[i].abs()), "coordinate {i}");
    }
}

#[test]
fn passive_simulation_conserves_energy() {
    // No muscles, no load, feet free: gravity only. Energy drift must stay at integrator level.
    let m = model();
    let mb = &m.multibody;
    let n = mb.nq();
    let y0: Vec<f64> = [0.0, 0.9, -1.2, 0.1, 0.4, -0.8, -0.1].iter().chain([2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0].iter()).copied().collect();
    let mut f = |_t: f64, y: &[f64], d: &mut [f64]| {
        let qdd = mb.forward_dynamics(&y[..n], &y[n..], &vec![0.0; n], &[]);
        d[..n].copy_from_slice(&y[n..]);
        d[n..].copy_from_slice(&qdd);
    };
    let tol = Tolerances { rel: 1e-10, abs: 1e-12, ..Default::default() };
    let (_, hist) = dormand_prince(&mut f, 0.0, 1.0, &y0, tol).unwrap();
    let e0 = mb.energy(&y0[..n], &y0[n..]);
    let drift = hist.iter().map(|(_, y)| (mb.energy(&y[..n], &y[n..]) - e0).abs()).fold(0.0, f64::max);
    let scale = e0.abs().max(1.0);
    println!("energy {e0:.6} J, max drift {drift:.2e} J over {} steps", hist.len());
    assert!(drift / scale < 1e-7, "energy drift {drift:e}");
    // And the motion is not trivial: the legs moved.
    let last = &hist.last().unwrap().1;
    assert!((last[1] - y0[1]).abs() > 0.05);
}
