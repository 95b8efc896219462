//! Moco 4.6's exampleMocoInverse on the shared 3-D walking model (80 muscles, GRFs), read from
//! `examples/inverse3d/walking.toml`: the inverse task converges on the default build, the
//! residuals and reserves stay small, and the equilibrium holds at every mesh point.

use cadence_nlp::Status;
use cadence_studies::study::{self, run};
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
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/inverse3d/walking.toml");
    let loaded = study::load(&file, Some(&d)).unwrap();
    let r = run::run_inverse(&loaded, &mut run::Quiet).unwrap();
    let sol = &r.solution;
    println!("{:?} {} it, objective {:.6}, {:.2} s, {:?}", sol.status, sol.iterations, sol.objective, sol.timing.total_s, sol.size);
    for a in &r.outputs.actuators {
        println!("{:32} peak {:9.4} rms {:9.4}", a.name, a.peak, a.rms);
    }
    assert!(matches!(sol.status, Status::Optimal), "{:?}", sol.status);
    // Moco's problem, variable for variable except its two coupler multipliers per point (the
    // couplers are projected out here): 115 points x (80 activations + 80 excitations + 29
    // actuator controls).
    assert_eq!(sol.size.variables, 115 * (80 + 80 + 29));
    // Equilibrium at every mesh point, to the solver's tolerance on the defects' scale.
    assert!(r.outputs.max_equilibrium_error < 1e-6, "{}", r.outputs.max_equilibrium_error);
    // The pelvis residuals stay inside their bounds (|u| <= 1 with 250 N m / 50 N) and the
    // reserves small: the muscles make the motion.
    for a in &r.outputs.actuators {
        if a.name.starts_with("reserve_") {
            assert!(a.peak < 1.0, "{} peaks at {}", a.name, a.peak);
        }
    }
    // Moco 4.6 on the same problem with function-based paths: 1.66585 (tools/bench); the
    // geometry paths used here differ from those polynomial fits, so the objective is close,
    // not equal (docs/inverse.md).
    assert!((sol.objective - 1.66585).abs() < 0.1 * 1.66585, "objective {}", sol.objective);
}
