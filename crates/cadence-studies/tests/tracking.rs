//! Tracking goals: references from CSV, exact derivatives, and a solve that follows them.
use cadence_nlp::SolverOptions;
use cadence_ocp::assembly::derivative_errors;
use cadence_ocp::{transcribe, Scheme};
use cadence_studies::bike_rider::BikeRiderParams;
use cadence_studies::cycling::{self, CyclingTask, LoadSpec};
use cadence_studies::goals::tracking::{Abscissa, ReferenceSeries, Sd, TrackingGoal};
use std::path::PathBuf;

fn reference_csv(name: &str, mean: impl Fn(f64) -> f64, sd: f64) -> PathBuf {
    let p = std::env::temp_dir().join(format!("cadence-tracking-{}-{name}.csv", std::process::id()));
    let mut s = String::from("crank_angle_deg,mean,sd\n");
    for d in 0..=36 {
        let a = d as f64 * 10.0;
        s.push_str(&format!("{a},{},{sd}\n", mean(a)));
    }
    std::fs::write(&p, s).unwrap();
    p
}

fn goal(output: &str, reference: PathBuf, weight: f64) -> TrackingGoal {
    TrackingGoal {
        output: output.into(),
        reference,
        x_column: "crank_angle_deg".into(),
        mean_column: "mean".into(),
        sd_column: Some("sd".into()),
        sd: None,
        x: Abscissa::CrankAngleDeg,
        scale: 1.0,
        offset: 0.0,
        shift: 0.0,
        weight,
        average: Default::default(),
    }
}

fn task(tracking: Vec<TrackingGoal>) -> CyclingTask {
    CyclingTask { load: Some(LoadSpec::Isokinetic {}), average_power_w: Some(150.0), tracking, ..Default::default() }
}

#[test]
fn reference_interpolates_and_wraps() {
    let p = reference_csv("wrap", |a| a, 2.0);
    let r = ReferenceSeries::load(&p, "crank_angle_deg", "mean", Sd::Column("sd")).unwrap();
    assert_eq!(r.at(15.0, None), (15.0, 2.0));
    let (m, _) = r.at(375.0, Some(360.0));
    assert!((m - 15.0).abs() < 1e-12);
    assert!(ReferenceSeries::load(&p, "crank_angle_deg", "nope", Sd::Column("sd")).unwrap_err().contains("no column 'nope'"));
    let c = ReferenceSeries::load(&p, "crank_angle_deg", "mean", Sd::Constant(2.5)).unwrap();
    assert!(c.sd.iter().all(|&v| v == 2.5) && c.mean == r.mean);
    assert!(ReferenceSeries::load(&p, "crank_angle_deg", "mean", Sd::Constant(0.0)).unwrap_err().contains("positive"));
}

#[test]
fn tracking_blocks_have_exact_derivatives() {
    let f = reference_csv("fy", |a| -200.0 - 100.0 * a.to_radians().sin(), 40.0);
    let ang = reference_csv("ang", |a| 10.0 + 5.0 * a.to_radians().cos(), 5.0);
    let knee = reference_csv("knee", |_| -70.0, 10.0);
    let t = task(vec![goal("pedal_force_y_r_N", f, 1.0), goal("pedal_angle_l_deg", ang, 1.0), goal("knee_angle_r_deg", knee, 0.5)]);
    let cp = cycling::build_rider(&BikeRiderParams::default(), &t).unwrap();
    let tr = transcribe(&cp.problem, Scheme::Trapezoidal, 3, &cp.guess).unwrap();
    let x: Vec<f64> = tr.nlp.x0.iter().enumerate().map(|(i, v)| v + 0.01 * (((i * 37) % 13) as f64 - 6.0) / 6.0).collect();
    let lambda: Vec<f64> = (0..tr.nlp.row_names.len()).map(|i| 0.5 - 0.1 * ((i * 3 % 11) as f64)).collect();
    let (ej, eh) = derivative_errors(&tr.nlp, &x, 0.7, &lambda);
    assert!(ej < 1e-6 && eh < 1e-6, "Jacobian {ej:e}, Hessian {eh:e}");
    let (tj, th) = cadence_ocp::assembly::tape_vs_dual_errors(&tr.nlp, &x);
    assert!(tj < 1e-12 && th < 1e-10, "tape against dual numbers: Jacobian {tj:e}, Hessian {th:e}");
}

#[test]
fn unknown_output_is_named() {
    let p = reference_csv("unknown", |_| 0.0, 1.0);
    let e = cycling::build_rider(&BikeRiderParams::default(), &task(vec![goal("elbow_deg", p, 1.0)])).err().unwrap();
    assert!(e.contains("task.tracking[0].output") && e.contains("elbow_deg"), "{e}");
}

#[test]
fn solve_follows_a_pedal_angle_reference() {
    // Ask for a constant pedal angle (15 deg toes down, SD 1 deg) with a strong weight; the
    // solution must follow it.
    let p = reference_csv("flat", |_| -15.0, 1.0);
    let cp = cycling::build_rider(&BikeRiderParams::default(), &task(vec![goal("pedal_angle_r_deg", p, 10.0)])).unwrap();
    let tr = transcribe(&cp.problem, Scheme::HermiteSimpson, 13, &cp.guess).unwrap();
    let sol = tr.solve(&SolverOptions::default(), &mut |_| true);
    assert!(sol.status.is_success(), "{:?}", sol.status);
    let out = cp.outputs(&sol.trajectory, Scheme::HermiteSimpson, |p| tr.is_mesh_point(p));
    let col = out.labels.iter().position(|l| l == "pedal_angle_r_deg").unwrap();
    let worst = out.rows.iter().map(|r| (r[col] + 15.0).abs()).fold(0.0, f64::max);
    let tracking = sol.terms.iter().find(|(n, _)| n.starts_with("tracking")).unwrap().1;
    println!("worst pedal-angle error {worst:.2} deg, tracking term {tracking:.4}, {} iterations", sol.iterations);
    assert!(worst < 3.0, "pedal angle strays {worst} deg from the reference");
    println!("average power {:.2} W", out.average_power_w);
    assert!((out.average_power_w - 150.0).abs() < 1e-3);
}

/// Malformed references are refused with the file and line: a row with an extra field, a
/// repeated column name, a crank-angle column longer than one revolution.
#[test]
fn malformed_references_are_refused() {
    let write = |name: &str, text: &str| {
        let p = std::env::temp_dir().join(format!("cadence-tracking-{}-{name}.csv", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p
    };
    let extra = write("extra", "crank_angle_deg,mean,sd\n0,1,1\n180,2,1,7\n360,1,1\n");
    let e = ReferenceSeries::load(&extra, "crank_angle_deg", "mean", Sd::Column("sd")).unwrap_err();
    assert!(e.contains("line 3") && e.contains("expected 3 fields") && e.contains("found 4"), "{e}");
    let twice = write("twice", "crank_angle_deg,mean,mean,sd\n0,1,5,1\n360,1,5,1\n");
    let e = ReferenceSeries::load(&twice, "crank_angle_deg", "mean", Sd::Column("sd")).unwrap_err();
    assert!(e.contains("line 1") && e.contains("'mean' appears twice"), "{e}");
    let long = write("long", "crank_angle_deg,mean,sd\n0,1,1\n3590,1,1\n");
    let e = cycling::build_rider(&BikeRiderParams::default(), &task(vec![goal("knee_angle_r_deg", long, 1.0)])).err().unwrap();
    assert!(e.contains("task.tracking[0].reference") && e.contains("spans 3590 deg"), "{e}");
}

/// An OpenSim storage reference says whether its angles are in degrees: a state in radians
/// tracked against an `inDegrees=yes` file reads the file's degrees as radians' worth.
#[test]
fn storage_references_in_degrees_are_converted_for_radian_outputs() {
    let p = std::env::temp_dir().join(format!("cadence-tracking-{}-deg.sto", std::process::id()));
    std::fs::write(&p, "knee\nversion=1\nnRows=2\nnColumns=3\ninDegrees=yes\nendheader\ntime\tknee_mean\tknee_sd\n0\t-70\t5\n1\t-70\t5\n").unwrap();
    let g = |output: &str| TrackingGoal {
        x_column: "time".into(),
        mean_column: "knee_mean".into(),
        sd_column: Some("knee_sd".into()),
        x: Abscissa::TimeS,
        ..goal(output, p.clone(), 1.0)
    };
    let cp = cycling::build_rider(&BikeRiderParams::default(), &task(vec![g("knee_angle_r"), g("knee_angle_r_deg")])).unwrap();
    let rad = (cp.tracked[0].reference)(0.3);
    assert!((rad[0] - (-70f64).to_radians()).abs() < 1e-12 && (rad[1] - 5f64.to_radians()).abs() < 1e-12, "{rad:?}");
    let deg = (cp.tracked[1].reference)(0.3);
    assert_eq!(deg, vec![-70.0, 5.0]);
}
