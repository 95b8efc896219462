//! Every block type of the cycling problem (inverse dynamics with a custom knee, rigid and
//! compliant muscles, activation dynamics, constraints at three levels, constraint forces and
//! projections, crank load and power, effort) against finite differences.
use cadence_ocp::assembly::derivative_errors;
use cadence_ocp::{transcribe, Scheme};
use cadence_studies::bike_rider::BikeRiderParams;
use cadence_studies::cycling::{self, CyclingTask};

fn check(params: BikeRiderParams, task: CyclingTask, scheme: Scheme) {
    let cp = cycling::build_rider(&params, &task).unwrap();
    let tr = transcribe(&cp.problem, scheme, 3, &cp.guess).unwrap();
    // Perturb the guess so no derivative is accidentally zero.
    let x: Vec<f64> = tr.nlp.x0.iter().enumerate().map(|(i, v)| v + 0.01 * (((i * 37) % 13) as f64 - 6.0) / 6.0).collect();
    let lambda: Vec<f64> = (0..tr.nlp.row_names.len()).map(|i| 0.5 - 0.1 * ((i * 3 % 11) as f64)).collect();
    let (ej, eh) = derivative_errors(&tr.nlp, &x, 0.7, &lambda);
    println!("{scheme:?}: max relative error Jacobian {ej:.2e}, Hessian {eh:.2e}");
    assert!(ej < 1e-6, "Jacobian relative error {ej:e}");
    assert!(eh < 1e-6, "Hessian relative error {eh:e}");
}

#[test]
fn rigid_tendon_blocks_match_finite_differences() {
    let task = CyclingTask { average_power_w: Some(150.0), ..Default::default() };
    check(BikeRiderParams::default(), task, Scheme::Trapezoidal);
}

#[test]
fn compliant_tendon_blocks_match_finite_differences() {
    let params = BikeRiderParams { compliant_tendons: true, ..Default::default() };
    check(params, CyclingTask::default(), Scheme::HermiteSimpson);
}

#[test]
fn pedal_spring_blocks_match_finite_differences() {
    use cadence_studies::bike_rider::PedalConnection;
    use cadence_studies::cycling::LoadSpec;
    // A softer spring than the default: the finite-difference reference loses digits in
    // proportion to the stiffness (the analytic derivatives do not).
    let params = BikeRiderParams { pedal: PedalConnection::Spring, pedal_spring_stiffness: 2e2, ..Default::default() };
    let task = CyclingTask { load: Some(LoadSpec::Isokinetic {}), average_power_w: Some(150.0), ..Default::default() };
    check(params, task, Scheme::Trapezoidal);
}
