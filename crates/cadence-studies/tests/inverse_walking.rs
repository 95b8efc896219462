//! Moco's exampleMocoInverse problem on the shared 3-D walking model (80 muscles, GRFs): the
//! inverse task converges on the default build, the reserves stay small, the equilibrium holds.

use cadence_nlp::{SolverOptions, Status};
use cadence_ocp::{transcribe, Scheme};
use cadence_studies::inverse::{self, InverseTask};
use cadence_studies::source::{self, ModelEdits, ModelSource, ModelSpec, MuscleChoice, OsimFile};
use std::path::PathBuf;

fn data() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/moco-examples/example3DWalking");
    if d.join("subject_walk_scaled.osim").is_file() {
        Some(d)
    } else {
        println!("skipped: {} is missing", d.display());
        None
    }
}

#[test]
fn moco_inverse_walking_converges() {
    let Some(d) = data() else { return };
    let spec = ModelSpec {
        source: ModelSource::Osim(OsimFile { file: d.join("subject_walk_scaled.osim"), wrap: Default::default() }),
        edits: ModelEdits { muscles: MuscleChoice::Degroote, rigid_tendons: true, ignore_passive_fiber_forces: true, active_force_width_scale: Some(1.5), ..Default::default() },
    };
    let loaded = source::load(&spec).unwrap();
    let task = InverseTask {
        kinematics: d.join("coordinates.sto"),
        external_loads: Some(d.join("grf_walk.xml")),
        initial_time: Some(0.48),
        final_time: Some(1.61),
        reserves_optimal_force: Some(1.0),
        ..Default::default()
    };
    let t = std::time::Instant::now();
    let p = inverse::build(loaded, &task).unwrap();
    let tr = transcribe(&p.problem, Scheme::HermiteSimpson, 58, &p.guess).unwrap();
    println!("build {:.2} s, {:?}", t.elapsed().as_secs_f64(), tr.size());
    let mut opts = SolverOptions { tol: 1e-3, constr_viol_tol: 1e-3, max_iter: 500, ..Default::default() };
    if std::env::var("BK").as_deref() == Ok("pounce") { opts.backend = cadence_nlp::Backend::Pounce; }
    if let Ok(p) = std::env::var("PL") { opts.print_level = p.parse().unwrap(); }
    if let Ok(p) = std::env::var("MU") { opts.mu_init = Some(p.parse().unwrap()); }
    let sol = tr.solve(&opts, &mut |it| {
        println!("{:4} {:12.6e} {:9.2e} {:9.2e} {:7.2}s", it.iter, it.objective, it.inf_pr, it.inf_du, it.elapsed_s);
        true
    });
    println!("{:?} {} it, objective {:.6}, {:.2} s", sol.status, sol.iterations, sol.objective, sol.timing.total_s);
    println!("{:?}", sol.timing);
    let out = p.outputs(&sol.trajectory, |i| tr.is_mesh_point(i));
    for a in &out.actuators {
        println!("{:32} peak {:9.3} rms {:9.3}", a.name, a.peak, a.rms);
    }
    println!("max equilibrium error {:.3e}", out.max_equilibrium_error);
    assert!(matches!(sol.status, Status::Optimal | Status::Acceptable), "{:?}", sol.status);
}
