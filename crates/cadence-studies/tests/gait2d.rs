//! Moco 4.6's example2DWalking problems on its planar walker with foot contact, read from
//! `examples/gait2d/`: the goals match Moco's at Moco's own tracking solution, the tracking
//! converges on the default build with the half stride symmetric, and every block's derivatives
//! match finite differences.

use cadence_nlp::Status;
use cadence_studies::gait::GaitGuessKind;
use cadence_studies::study::{self, run, summary, Task};
use std::path::PathBuf;

fn data() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/moco-examples/example2DWalking");
    if d.join("2D_gait.osim").is_file() {
        Some(d)
    } else {
        println!("skipped: {} is missing", d.display());
        None
    }
}

fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/gait2d").join(name)
}

/// Moco's tracking solution under Cadence's names.
fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/moco_gait2d_tracking")
}

/// Copies of the named examples in a fresh folder (`tag` and the process id) whose guesses name
/// the fixture: the examples name `out/tracking/` and `out/prediction/`, which exist only after
/// those runs.
fn examples_guessing_the_fixture(tag: &str, names: &[&str]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cadence-gait2d-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let to = format!("{}/", fixture().display());
    for name in names {
        let text = std::fs::read_to_string(example(name)).unwrap().replace("out/tracking/", &to).replace("out/prediction/", &to);
        std::fs::write(dir.join(name), text).unwrap();
    }
    dir
}

fn gait(loaded: &mut study::LoadedStudy) -> &mut cadence_studies::gait::GaitTask {
    match &mut loaded.study.task {
        Task::Gait(t) => t,
        _ => panic!("a gait study"),
    }
}

fn term_sum(r: &run::GaitRunResult, prefix: &str) -> f64 {
    r.solution.terms.iter().filter(|(n, _)| n.starts_with(prefix)).map(|(_, v)| v).sum()
}

/// Cadence's goals evaluated at Moco's tracking solution (the fixture; no iteration) against
/// the values Moco reports for it: effort exactly (both integrate the same controls with the
/// same quadrature on the same mesh), contact tracking to the reference splines' difference
/// (Moco: GCV; Cadence: natural cubic), state tracking to the 6 Hz low-pass filter Moco applies
/// to the reference and Cadence does not.
#[test]
fn goals_match_moco_at_its_tracking_solution() {
    let Some(d) = data() else { return };
    let mut loaded = study::load(&example("tracking.toml"), Some(&d)).unwrap();
    let fixture = fixture();
    let t = gait(&mut loaded);
    t.guess.kind = GaitGuessKind::File;
    t.guess.states = Some(fixture.join("states.sto"));
    t.guess.controls = Some(fixture.join("controls.sto"));
    loaded.study.solver.max_iter = 0;
    // Keep the start where it is (activations at their 0.01 bound stay there).
    loaded.study.solver.bound_push = 1e-12;
    loaded.study.solver.bound_frac = 1e-12;
    // The report's overlays: Moco's solution (by Cadence's names) and the measured forces.
    loaded.study.report.overlay_states = Some(fixture.join("states.sto"));
    loaded.study.report.overlay_grf = Some(d.join("referenceGRF.sto"));
    let r = run::run_gait(&loaded, &mut run::Quiet).unwrap();
    let o = r.overlay.as_ref().expect("an overlay");
    assert!(o.coordinates.iter().all(|c| c.as_ref().is_some_and(|v| v.len() == o.states_time.len())));
    assert_eq!(o.grf.len(), 2);
    assert!(o.grf.iter().all(|g| g.as_ref().is_some_and(|g| g[1].len() == o.grf_time.len())));
    // The reference's peak vertical force on the right foot (referenceGRF.sto).
    let peak = o.grf[0].as_ref().unwrap()[1].iter().cloned().fold(0.0, f64::max);
    assert!((peak - 1137.739521).abs() < 1e-6, "{peak}");
    let (effort, contact, states) = (term_sum(&r, "effort"), term_sum(&r, "contact tracking"), term_sum(&r, "state tracking"));
    println!("effort {effort:.7} contact {contact:.7} state tracking {states:.7}");
    assert!((effort - 0.812373).abs() < 2e-6, "effort {effort}");
    assert!((contact - 0.399880).abs() < 0.01 * 0.399880, "contact {contact}");
    assert!((states - 0.351845).abs() < 0.1 * 0.351845, "state tracking {states}");
}

/// The tracking problem converges from the reference with its half stride symmetric, and its
/// optimum is below Moco 4.6's solution of the same problem by Cadence's measure of it; the
/// prediction started from it (Moco's second problem) converges at 1.2 m/s within 1 %, with the
/// half stride symmetric and the final time inside its bounds.
#[test]
fn moco_2d_walking_tracking_then_prediction() {
    let Some(d) = data() else { return };
    let loaded = study::load(&example("tracking.toml"), Some(&d)).unwrap();
    let r = run::run_gait(&loaded, &mut run::Quiet).unwrap();
    let sol = &r.solution;
    let g = &r.outputs.numbers;
    println!("tracking: {:?} {} it, objective {:.6}, {:.2} s, speed {:.4}, symmetry {:.2e}", sol.status, sol.iterations, sol.objective, sol.timing.total_s, g.average_speed_m_s, g.max_symmetry_error);
    assert!(matches!(sol.status, Status::Optimal), "{:?}", sol.status);
    assert!(g.max_symmetry_error < 1e-6, "{} {}", g.max_symmetry_error, g.worst_symmetry_row);
    // 1.5898 is Cadence's objective at Moco's solution (the test above).
    assert!(sol.objective < 1.5898, "objective {}", sol.objective);
    // It walks at the reference's speed: the reference's pelvis moves 0.62347 m in 0.470089 s.
    assert!((g.forward_coordinate_speed_m_s - 0.62347 / 0.470089).abs() < 0.02, "{}", g.forward_coordinate_speed_m_s);
    // Both feet carry the body over the stride: peak vertical forces of 1.5 to 2.2 body weights.
    for f in &g.feet {
        assert!(f.peak_vertical_force_bw > 1.5 && f.peak_vertical_force_bw < 2.2, "{:?}", f);
    }
    // The files a prediction starts from, the full stride among them.
    let dir = std::env::temp_dir().join(format!("cadence-gait2d-{}", std::process::id()));
    let s = summary::write_gait_run(&dir, &loaded, &r, &[], |_| vec![]).unwrap();
    assert!(s.run.success);
    let full = cadence_osim::read_storage(dir.join("states_full_stride.sto")).unwrap();
    assert_eq!(full.nrows(), 2 * sol.trajectory.time.len() - 1);

    let mut pred = study::load(&example("prediction.toml"), Some(&d)).unwrap_or_else(|_| {
        // prediction.toml names out/tracking/, which a clean clone has not: a copy naming `dir`.
        let text = std::fs::read_to_string(example("prediction.toml")).unwrap().replace("out/tracking/", &format!("{}/", dir.display()));
        std::fs::write(dir.join("prediction.toml"), text).unwrap();
        study::load(&dir.join("prediction.toml"), Some(&d)).unwrap()
    });
    let t = gait(&mut pred);
    t.guess.states = Some(dir.join("states.sto"));
    t.guess.controls = Some(dir.join("controls.sto"));
    let p = run::run_gait(&pred, &mut run::Quiet).unwrap();
    let sol = &p.solution;
    let g = &p.outputs.numbers;
    println!("prediction: {:?} {} it, objective {:.7}, {:.2} s, speed {:.4}, duration {:.4}, stride {:.4} m, symmetry {:.2e}", sol.status, sol.iterations, sol.objective, sol.timing.total_s, g.average_speed_m_s, g.duration_s, g.stride_length_m, g.max_symmetry_error);
    assert!(matches!(sol.status, Status::Optimal), "{:?}", sol.status);
    assert!((g.average_speed_m_s - 1.2).abs() < 0.012, "speed {}", g.average_speed_m_s);
    assert!(g.max_symmetry_error < 1e-6, "{} {}", g.max_symmetry_error, g.worst_symmetry_row);
    assert!(g.duration_s >= 0.4 - 1e-9 && g.duration_s <= 0.6 + 1e-9, "{}", g.duration_s);
    // The forward coordinate starts where it is pinned (nothing tracks it).
    assert_eq!(sol.trajectory.states[0][p.problem.vars.q[p.problem.forward]], 0.0);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The torque-driven skeletal variant (prediction-torque.toml: muscles removed, torque actuators
/// with 35 ms activation, passive joint torques, accelerations and passive torques in the cost) predicts the gait
/// from Moco's tracking solution (the fixture's kinematics; the torque activations, absent there,
/// start at 0): it converges at the target speed, symmetric, and the joint moments the outputs
/// report (inverse dynamics less the passive and contact forces) are the actuators' torques,
/// 150 N m times their activations, at every point; the passive-torque term is its definition
/// evaluated on the solution.
#[test]
fn torque_driven_prediction_from_mocos_tracking_solution() {
    let Some(d) = data() else { return };
    let dir = examples_guessing_the_fixture("torque", &["prediction-torque.toml"]);
    let loaded = study::load(&dir.join("prediction-torque.toml"), Some(&d)).unwrap();
    let r = run::run_gait(&loaded, &mut run::Quiet).unwrap();
    let (sol, g, gp) = (&r.solution, &r.outputs.numbers, &r.problem);
    println!("torque-driven prediction: {:?} {} it, objective {:.7}, {:.2} s, speed {:.4}, duration {:.4}, stride {:.4} m, symmetry {:.2e}", sol.status, sol.iterations, sol.objective, sol.timing.total_s, g.average_speed_m_s, g.duration_s, g.stride_length_m, g.max_symmetry_error);
    assert!(gp.model.muscles.is_empty());
    assert!(gp.warnings.iter().any(|w| w.contains("12 variables not in the files") && w.contains("tau_knee_angle_r_activation")), "{:?}", gp.warnings);
    assert!(matches!(sol.status, Status::Optimal), "{:?}", sol.status);
    assert!((g.average_speed_m_s - 1.2).abs() < 0.012, "speed {}", g.average_speed_m_s);
    assert!(g.max_symmetry_error < 1e-6, "{} {}", g.max_symmetry_error, g.worst_symmetry_row);
    let labels = &r.outputs.labels;
    let mut checked = 0;
    for (k, a) in gp.actuators.iter().enumerate().filter(|(_, a)| a.name.starts_with("tau_")) {
        assert_eq!((a.optimal_force, a.activation.as_ref().map(|x| x.time_constant)), (150.0, Some(0.035)));
        let column = labels.iter().position(|l| *l == format!("{}_moment", gp.model.multibody.coordinates[a.coordinate].name)).unwrap();
        let state = gp.vars.actuator_activations[k].unwrap();
        for row in &r.outputs.rows {
            // Rows are at the mesh points (time from task.initial_time = 0).
            let p = sol.trajectory.time.iter().position(|&t| t == row[0]).unwrap();
            let x = &sol.trajectory.states[p];
            let torque = a.optimal_force * x[state];
            assert!((row[column] - torque).abs() < 1e-2, "{}: moment {} vs actuator {torque}", a.name, row[column]);
            checked += 1;
        }
    }
    assert_eq!(checked, 6 * r.outputs.rows.len());
    // The passive-torque term: weight / speed times the time average of the summed squared
    // passive torques, each evaluated from its expression at the solution's points.
    let traj = &sol.trajectory;
    let mut squares = vec![0.0; traj.time.len()];
    let mut elements = 0;
    for f in &gp.model.forces {
        let cadence_model::force::ForceElement::ExpressionBasedCoordinateForce(e) = f else { continue };
        elements += 1;
        for (p, x) in traj.states.iter().enumerate() {
            squares[p] += e.expression.eval(&[x[gp.vars.q[e.coordinate]], x[gp.vars.qd[e.coordinate]]]).powi(2);
        }
    }
    let expected = 0.01 / 1.2 * cadence_ocp::Scheme::HermiteSimpson.time_average(&squares);
    let term = term_sum(&r, "passive_torque ");
    println!("passive torque term {term:.9} against {expected:.9} from {elements} elements");
    assert_eq!(elements, 6);
    assert!((term - expected).abs() < 1e-9 * expected.max(1e-12), "{term} vs {expected}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `[task.metabolic]` per distance is `weight / speed` times the time average of the smoothed
/// Bhargava rate per kg, the same rate `[task.metabolics]` reports (basal rate off): at Moco's
/// tracking solution as the prediction's guess, the goal's terms equal `weight / 1.2` times the
/// reported average to rounding, and the cost of transport is that average over the speed. A
/// torque-driven model has no muscles for the goal: refused.
#[test]
fn metabolic_goal_is_the_reported_rate_per_distance() {
    use cadence_ocp::{transcribe, Scheme};
    use cadence_studies::goals::metabolics::{MetabolicsKind, MetabolicsSpec};
    let Some(d) = data() else { return };
    let dir = examples_guessing_the_fixture("metabolic", &["prediction.toml", "prediction-torque.toml", "prediction-metabolic.toml"]);
    let mut loaded = study::load(&dir.join("prediction.toml"), Some(&d)).unwrap();
    let t = gait(&mut loaded);
    t.metabolic = Some(cadence_studies::gait::GaitMetabolic { weight: 2.0, divide_by_displacement: true });
    t.metabolics = Some(MetabolicsSpec { model: Some(MetabolicsKind::Bhargava2004Smoothed), basal_rate: Some(false), ..Default::default() });
    let task = t.clone();
    let gp = cadence_studies::gait::build(cadence_studies::source::load(&loaded.study.model).unwrap(), &task).unwrap();
    let tr = transcribe(&gp.problem, Scheme::HermiteSimpson, 13, &gp.guess).unwrap();
    let terms = tr.nlp.objective_terms(&tr.nlp.x0);
    let goal: f64 = tr.nlp.term_names.iter().zip(&terms).filter(|(n, _)| n.starts_with("metabolic ")).map(|(_, v)| v).sum();
    let out = gp.outputs(&tr.trajectory(&tr.nlp.x0), Scheme::HermiteSimpson, |p| tr.is_mesh_point(p));
    let m = out.numbers.metabolics.as_ref().unwrap();
    println!("goal {goal:.9}, reported {:.9} W/kg ({:.3} W), cost of transport {:?}", m.average_total_w_per_kg, m.average_total_w, out.numbers.cost_of_transport_j_per_kg_m);
    assert_eq!(m.basal_w, 0.0);
    assert!(m.average_total_w_per_kg > 0.5, "{}", m.average_total_w_per_kg);
    assert!((goal - 2.0 / 1.2 * m.average_total_w_per_kg).abs() < 1e-9 * goal, "{goal} vs {}", 2.0 / 1.2 * m.average_total_w_per_kg);
    assert_eq!(out.numbers.cost_of_transport_j_per_kg_m, Some(m.average_total_w_per_kg / out.numbers.average_speed_m_s));
    assert!(out.labels.iter().any(|l| l == "soleus_r_metabolic_rate_W"));

    // The shipped example with both builds: the goal's terms and the reported Umberger rate.
    let shipped = study::load(&dir.join("prediction-metabolic.toml"), Some(&d)).unwrap();
    let study::Task::Gait(task) = &shipped.study.task else { unreachable!("a gait study") };
    let gp = cadence_studies::gait::build(cadence_studies::source::load(&shipped.study.model).unwrap(), task).unwrap();
    assert!(gp.problem.costs.iter().filter(|c| c.term.name.starts_with("metabolic ")).count() == 18);
    assert_eq!(gp.metabolics.as_ref().map(|m| m.probe.name.as_str()), Some("umberger2010"));

    let mut torque = study::load(&dir.join("prediction-torque.toml"), Some(&d)).unwrap();
    let t = gait(&mut torque);
    t.metabolic = Some(cadence_studies::gait::GaitMetabolic { weight: 1.0, divide_by_displacement: true });
    let task = t.clone();
    let e = cadence_studies::gait::build(cadence_studies::source::load(&torque.study.model).unwrap(), &task).err().unwrap();
    println!("{e}");
    assert!(e.contains("task.metabolic") && e.contains("muscle"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every block of the gait problems (floating-base inverse dynamics, the contacts, contact and
/// state tracking, the centre of mass's speed, effort per distance with a free final time, the
/// knee cuff, the metabolic rate per distance; the torque-driven variant's actuator activations,
/// passive torques and accelerations) against finite differences, on a 3-node mesh off the guess. The friction kink is
/// rounded (`model.contact_friction_smoothing`): across OpenSim's corner no difference quotient
/// converges (measured without it: 1.6e-6 in the Jacobian). The Hessian's bound is 1e-5: the
/// contacts' third derivatives (Hertz `d^1.5` near touch-down) leave the extrapolated difference
/// 2e-6 to 5e-6 from the exact value (measured), while a wrong derivative is off by 1e-3 or more.
#[test]
fn gait_blocks_match_finite_differences() {
    use cadence_ocp::assembly::derivative_errors_with;
    use cadence_ocp::{transcribe, Scheme};
    let Some(d) = data() else { return };
    let fixture = fixture();
    // The third case is prediction-cuff.toml's problem.
    let dir = examples_guessing_the_fixture("derivatives", &["prediction.toml", "prediction-torque.toml"]);
    for (file, cuff) in [("tracking.toml", false), ("prediction.toml", false), ("prediction.toml", true), ("prediction-torque.toml", false)] {
        let path = if file == "tracking.toml" { example(file) } else { dir.join(file) };
        let mut loaded = study::load(&path, Some(&d)).unwrap();
        if cuff {
            loaded.study.model.edits.knee_cuff = vec![cadence_studies::knee_cuff::KneeCuff { joint: "knee_l".into(), limit_deg: -30.0, shank_distance_m: 0.2, radius_m: 0.03, stiffness: 1e6, dissipation: 2.0 }];
        }
        let t = gait(&mut loaded);
        t.guess.kind = GaitGuessKind::File;
        t.guess.states = Some(fixture.join("states.sto"));
        t.guess.controls = Some(fixture.join("controls.sto"));
        if cuff {
            t.stride = cadence_studies::gait::Stride::Full;
        } else if file == "prediction.toml" {
            t.metabolic = Some(cadence_studies::gait::GaitMetabolic { weight: 1.0, divide_by_displacement: true });
        }
        let task = t.clone();
        loaded.study.model.edits.contact_friction_smoothing = Some(0.05);
        let lm = cadence_studies::source::load(&loaded.study.model).unwrap();
        let gp = cadence_studies::gait::build(lm, &task).unwrap();
        let tr = transcribe(&gp.problem, Scheme::HermiteSimpson, 3, &gp.guess).unwrap();
        let x: Vec<f64> = tr.nlp.x0.iter().enumerate().map(|(i, v)| v + 0.01 * (((i * 37) % 13) as f64 - 6.5) / 6.5).collect();
        let lambda: Vec<f64> = (0..tr.nlp.row_names.len()).map(|i| 0.5 - 0.1 * ((i * 3 % 11) as f64)).collect();
        // Stiff contacts: Richardson-extrapolated differences (the plain central difference's
        // truncation error reaches 2e-6 on the contact blocks).
        let (tj, th) = cadence_ocp::assembly::tape_vs_dual_errors(&tr.nlp, &x);
        println!("{file} (cuff {cuff}): tape against dual numbers: Jacobian {tj:.2e}, Hessian {th:.2e}");
        assert!(tj < 1e-12 && th < 1e-10, "{file}: tape against dual numbers: Jacobian {tj:e}, Hessian {th:e}");
        let (ej, eh) = derivative_errors_with(&tr.nlp, &x, 0.7, &lambda, 1e-5);
        println!("{file} (cuff {cuff}): max relative error Jacobian {ej:.2e}, Hessian {eh:.2e}");
        assert!(ej < 1e-6, "{file}: Jacobian relative error {ej:e}");
        assert!(eh < 1e-5, "{file}: Hessian relative error {eh:e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
