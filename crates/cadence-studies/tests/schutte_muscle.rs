//! A model with Schutte1993Muscle_Deprecated muscles solves in the explicit formulation (their
//! fibre-length state) and is refused, with the way out, by the implicit one.
use cadence_nlp::SolverOptions;
use cadence_ocp::blocks::PowerSum;
use cadence_ocp::{transcribe, Cost, CostKind, Duration, Scheme, Term, Trajectory, VarRef};
use cadence_osim::{read_osim, ReadOptions};
use cadence_studies::formulation::{explicit_solved_problem, implicit_problem, ImplicitOptions};
use std::path::PathBuf;
use std::sync::Arc;

#[test]
fn schutte_muscles_solve_with_fibre_length_states() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cadence-osim/tests/fixtures/schutte4.osim");
    let osim = read_osim(&path, &ReadOptions::default()).unwrap();
    let mut model = osim.to_model().unwrap();
    // Muscles as strong as the 1 kg pendulum is heavy (the fixture's 500 and 800 N would throw
    // it round in 0.3 s).
    for m in &mut model.muscles {
        let cadence_model::model::MuscleModel::Schutte1993(s) = &mut m.model else { unreachable!() };
        s.max_isometric_force = 10.0;
    }
    let model = Arc::new(model);
    let Err(e) = implicit_problem(model.clone(), Duration::Fixed(0.3), &ImplicitOptions::default()) else { panic!("accepted") };
    assert!(e.contains("Schutte1993Muscle_Deprecated") && e.contains("explicit"), "{e}");

    let (mut p, lay) = explicit_solved_problem(model.clone(), Duration::Fixed(0.3), &ImplicitOptions::default()).unwrap();
    let fibres: Vec<usize> = lay.fiber_length.iter().map(|f| f.expect("a fibre-length state per muscle")).collect();
    // Start at rest with the muscles at their static equilibrium at activation 0.2; least
    // squared excitation for 0.3 s of the pendulum's own motion.
    let mb = &model.multibody;
    let (q0, zero) = (vec![0.1], vec![0.0]);
    let kin = mb.kinematics(&q0, &zero, &zero);
    let mut x0 = vec![0.0; p.states.len()];
    x0[lay.q[0]] = q0[0];
    for (i, m) in model.muscles.iter().enumerate() {
        let cadence_model::model::MuscleModel::Schutte1993(s) = &m.model else { unreachable!() };
        let l_eq = s.equilibrium_fiber_length(0.2, m.path.length(mb, &kin, &q0)).unwrap();
        x0[fibres[i]] = l_eq;
        x0[lay.a[i]] = 0.2;
        p.states[fibres[i]].initial = Some([l_eq; 2]);
        p.states[lay.a[i]].initial = Some([0.2; 2]);
    }
    p.states[lay.q[0]].initial = Some([q0[0]; 2]);
    p.states[lay.qd[0]].initial = Some([0.0; 2]);
    p.costs.push(Cost { term: Term::new("effort", Arc::new(PowerSum { n: lay.e.len(), exponent: 2.0 }), lay.e.iter().map(|&e| VarRef::Control(e)).collect()), weight: 1.0, kind: CostKind::Integral });
    let guess = Trajectory::for_problem(&p, vec![0.0, 0.3], vec![x0.clone(), x0], vec![vec![0.2; p.controls.len()]; 2]);
    let tr = transcribe(&p, Scheme::HermiteSimpson, 11, &guess).unwrap();
    let sol = tr.solve(&SolverOptions { tol: 1e-8, ..Default::default() }, &mut |_| true);
    assert!(sol.status.is_success(), "{:?}", sol.status);
    let end = sol.trajectory.states.last().unwrap();
    println!("{} iterations, objective {:.6}; fibre lengths {:.5} -> {:.5} and {:.5} -> {:.5} m", sol.iterations, sol.objective, sol.trajectory.states[0][fibres[0]], end[fibres[0]], sol.trajectory.states[0][fibres[1]], end[fibres[1]]);
    assert!(fibres.iter().all(|&f| (end[f] - sol.trajectory.states[0][f]).abs() > 1e-4), "the fibres follow the motion");
}
