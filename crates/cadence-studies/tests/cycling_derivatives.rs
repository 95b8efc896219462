//! Every block type of the cycling problem (inverse dynamics with a custom knee, rigid and
//! compliant muscles, activation dynamics, constraints at three levels, constraint forces and
//! projections, crank load and power, effort, smoothed metabolic rate) against finite differences.
use cadence_ocp::assembly::derivative_errors;
use cadence_ocp::{transcribe, Scheme};
use cadence_studies::bike_rider::BikeRiderParams;
use cadence_studies::cycling::{self, CyclingTask};

fn check(params: BikeRiderParams, task: CyclingTask, scheme: Scheme) {
    let cp = cycling::build_rider(&params, &task).unwrap();
    let tr = transcribe(&cp.problem, scheme, 3, &cp.guess).unwrap();
    // Perturb every variable of the guess (none left where it was: the fitted saddle puts the
    // knee at exactly 30 deg at bottom dead centre, a knot of the knee's translation splines,
    // where their third derivative, in the acceleration-level constraint's Jacobian, jumps), so
    // no derivative is accidentally zero.
    let x: Vec<f64> = tr.nlp.x0.iter().enumerate().map(|(i, v)| v + 0.01 * (((i * 37) % 13) as f64 - 6.5) / 6.5).collect();
    let lambda: Vec<f64> = (0..tr.nlp.row_names.len()).map(|i| 0.5 - 0.1 * ((i * 3 % 11) as f64)).collect();
    let (tj, th) = cadence_ocp::assembly::tape_vs_dual_errors(&tr.nlp, &x);
    assert!(tj < 1e-12 && th < 1e-10, "tape against dual numbers: Jacobian {tj:e}, Hessian {th:e}");
    let (ej, eh) = derivative_errors(&tr.nlp, &x, 0.7, &lambda);
    println!("{scheme:?}: max relative error Jacobian {ej:.2e}, Hessian {eh:.2e}; tape against dual numbers {tj:.1e}, {th:.1e}");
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

/// A de Leva (1996) rider: other segment lengths and inertias, and massless talus and toes.
#[test]
fn de_leva_rider_blocks_match_finite_differences() {
    use cadence_studies::bike_rider::{SegmentSource, Sex};
    let params = BikeRiderParams { segments: SegmentSource::DeLeva1996, sex: Some(Sex::Female), height_m: 1.75, mass_kg: 70.0, ..Default::default() };
    let task = CyclingTask { average_power_w: Some(150.0), ..Default::default() };
    check(params, task, Scheme::Trapezoidal);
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

/// The smoothed Bhargava 2004 metabolic goal alone (effort off), on rigid and compliant tendons:
/// its gradient and Hessian against Richardson-extrapolated central differences. The plain
/// central difference of `check` (h = 1e-6) is not accurate enough here: OpenSim's default
/// power smoothing, tanh(10 E) with E in W, bends a muscle's rate sharply where its total power
/// is near 0, and there the difference's truncation error reaches 2e-6 (measured: it falls as
/// h^2 to the hyper-dual value, -76.627658 at h = 1e-7).
#[test]
fn metabolic_goal_blocks_match_finite_differences() {
    use cadence_nlp::Nlp;
    use cadence_studies::goals::effort::EffortGoal;
    use cadence_studies::goals::metabolics::MetabolicGoal;
    let task = CyclingTask {
        average_power_w: Some(150.0),
        effort: EffortGoal { weight: 0.0, ..Default::default() },
        metabolic: Some(MetabolicGoal { weight: 2.0, ..Default::default() }),
        ..Default::default()
    };
    for (params, scheme) in [
        (BikeRiderParams::default(), Scheme::Trapezoidal),
        (BikeRiderParams { compliant_tendons: true, ..Default::default() }, Scheme::HermiteSimpson),
    ] {
        let cp = cycling::build_rider(&params, &task).unwrap();
        assert!(cp.problem.costs.iter().all(|c| c.term.name.starts_with("metabolic ")), "only the metabolic goal");
        let tr = transcribe(&cp.problem, scheme, 3, &cp.guess).unwrap();
        let nlp = &tr.nlp;
        let n = nlp.n_vars();
        // Every variable moved off the guess (see `check`).
        let x: Vec<f64> = nlp.x0.iter().enumerate().map(|(i, v)| v + 0.01 * (((i * 37) % 13) as f64 - 6.5) / 6.5).collect();
        let lambda = vec![0.0; nlp.n_cons()];
        let hsp = nlp.hessian_sparsity();
        let mut hv = vec![0.0; hsp.nnz()];
        nlp.hessian_values(&x, 1.0, &lambda, &mut hv).unwrap();
        let mut hess = vec![0.0; n * n];
        for (k, (&r, &c)) in hsp.rows.iter().zip(&hsp.cols).enumerate() {
            hess[r * n + c] += hv[k];
            if r != c {
                hess[c * n + r] += hv[k];
            }
        }
        let grad = |x: &[f64]| {
            let mut g = vec![0.0; n];
            nlp.gradient(x, &mut g).unwrap();
            g
        };
        let g0 = grad(&x);
        // Richardson: (4 D(h/2) - D(h)) / 3, fourth order in h.
        let richardson = |f: &dyn Fn(&[f64]) -> Vec<f64>, c: usize| -> Vec<f64> {
            let d = |h: f64| {
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp[c] += h;
                xm[c] -= h;
                let (fp, fm) = (f(&xp), f(&xm));
                fp.iter().zip(&fm).map(|(a, b)| (a - b) / (2.0 * h)).collect::<Vec<f64>>()
            };
            let h = 1e-5 * (1.0 + x[c].abs());
            let (d1, d2) = (d(h), d(h / 2.0));
            d2.iter().zip(&d1).map(|(a, b)| (4.0 * a - b) / 3.0).collect()
        };
        let rel = |a: f64, b: f64| (a - b).abs() / (1.0 + a.abs().max(b.abs()));
        let (mut eg, mut eh) = (0.0f64, 0.0f64);
        for c in 0..n {
            let obj = |x: &[f64]| vec![nlp.objective(x).unwrap()];
            eg = eg.max(rel(richardson(&obj, c)[0], g0[c]));
            for (r, v) in richardson(&grad, c).iter().enumerate() {
                eh = eh.max(rel(*v, hess[r * n + c]));
            }
        }
        println!("{scheme:?}: metabolic goal, max relative error gradient {eg:.2e}, Hessian {eh:.2e}");
        assert!(g0.iter().any(|g| g.abs() > 1e-3), "the goal depends on the variables");
        assert!(eg < 1e-6, "gradient relative error {eg:e}");
        assert!(eh < 1e-6, "Hessian relative error {eh:e}");
    }
}

/// Neptune & Hull's criteria as goals (`[task.muscle_criterion]`, effort off) on rigid and
/// compliant tendons; and the rider with the adductor magnus, its excitation tied to the gluteus
/// maximus's (`task.excitation_groups`).
#[test]
fn muscle_criterion_and_shared_excitation_blocks_match_finite_differences() {
    use cadence_studies::goals::effort::EffortGoal;
    use cadence_studies::goals::muscle_criterion::{MuscleCriterionGoal, MuscleCriterionKind};
    for quantity in [MuscleCriterionKind::IntegratedActivation, MuscleCriterionKind::MeanStress, MuscleCriterionKind::MeanEndurance] {
        let task = CyclingTask {
            average_power_w: Some(150.0),
            effort: EffortGoal { weight: 0.0, ..Default::default() },
            muscle_criterion: Some(MuscleCriterionGoal { quantity, weight: 2.0, integral: None }),
            ..Default::default()
        };
        check(BikeRiderParams::default(), task.clone(), Scheme::Trapezoidal);
        check(BikeRiderParams { compliant_tendons: true, ..Default::default() }, task, Scheme::HermiteSimpson);
    }
    let params = BikeRiderParams { adductor_magnus: true, ..Default::default() };
    let groups = vec![vec!["glut_max_r".to_string(), "adductor_magnus_r".into()], vec!["glut_max_l".into(), "adductor_magnus_l".into()]];
    let task = CyclingTask { average_power_w: Some(150.0), excitation_groups: groups, ..Default::default() };
    check(params, task, Scheme::HermiteSimpson);
}

/// The criterion's value is the summed quantity the outputs report (summary.json's
/// `muscle_quantities.sum`), times its weight, on a trajectory off the guess; iACT is the
/// integral (the mean times the duration), the others the time averages.
#[test]
fn muscle_criterion_is_the_reported_quantity() {
    use cadence_nlp::Nlp;
    use cadence_studies::goals::effort::EffortGoal;
    use cadence_studies::goals::muscle_criterion::{MuscleCriterionGoal, MuscleCriterionKind};
    for params in [BikeRiderParams::default(), BikeRiderParams { compliant_tendons: true, ..Default::default() }] {
        for quantity in [MuscleCriterionKind::IntegratedActivation, MuscleCriterionKind::MeanStress, MuscleCriterionKind::MeanEndurance] {
            let task = CyclingTask {
                effort: EffortGoal { weight: 0.0, ..Default::default() },
                muscle_criterion: Some(MuscleCriterionGoal { quantity, weight: 3.0, integral: None }),
                ..Default::default()
            };
            let cp = cycling::build_rider(&params, &task).unwrap();
            let scheme = Scheme::HermiteSimpson;
            let tr = transcribe(&cp.problem, scheme, 7, &cp.guess).unwrap();
            let x: Vec<f64> = tr.nlp.x0.iter().enumerate().map(|(i, v)| v + 0.003 * (((i * 37) % 13) as f64 - 6.5) / 6.5).collect();
            let objective = tr.nlp.objective(&x).unwrap();
            let traj = tr.trajectory(&x);
            let sum = cp.outputs(&traj, scheme, |p| tr.is_mesh_point(p)).muscle_quantities.sum;
            let reported = match quantity {
                MuscleCriterionKind::IntegratedActivation => sum.integrated_activation_s,
                MuscleCriterionKind::MeanStress => sum.mean_stress_mpa,
                MuscleCriterionKind::MeanEndurance => sum.mean_endurance_mpa2,
            };
            assert!(reported > 0.0);
            assert!((objective - 3.0 * reported).abs() < 1e-12 * objective.abs(), "{quantity:?}: objective {objective} against 3 x {reported}");
        }
    }
}

/// `[task.block_excitations]`: the block penalty (effort on) against finite differences, on
/// both schemes.
#[test]
fn block_excitation_blocks_match_finite_differences() {
    use cadence_studies::goals::block_excitation::BlockExcitations;
    let task = CyclingTask { average_power_w: Some(150.0), block_excitations: Some(BlockExcitations { steepness: 3.0, ..Default::default() }), ..Default::default() };
    check(BikeRiderParams::default(), task.clone(), Scheme::Trapezoidal);
    check(BikeRiderParams::default(), task, Scheme::HermiteSimpson);
}
