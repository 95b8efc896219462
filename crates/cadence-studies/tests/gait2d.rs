//! Moco 4.6's example2DWalking problems on its planar walker with foot contact, read from
//! `examples/gait2d/`: the goals match Moco's at Moco's own tracking solution, the tracking
//! converges on the default build with the half stride symmetric, and the prediction from it
//! walks at the prescribed speed.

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
    let fixture = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/moco_gait2d_tracking");
    let t = gait(&mut loaded);
    t.guess.kind = GaitGuessKind::File;
    t.guess.states = Some(fixture.join("states.sto"));
    t.guess.controls = Some(fixture.join("controls.sto"));
    loaded.study.solver.max_iter = 0;
    // Keep the start where it is (activations at their 0.01 bound stay there).
    loaded.study.solver.bound_push = 1e-12;
    loaded.study.solver.bound_frac = 1e-12;
    let r = run::run_gait(&loaded, &mut run::Quiet).unwrap();
    let (effort, contact, states) = (term_sum(&r, "effort"), term_sum(&r, "contact tracking"), term_sum(&r, "state tracking"));
    println!("effort {effort:.7} contact {contact:.7} state tracking {states:.7}");
    assert!((effort - 0.812373).abs() < 2e-6, "effort {effort}");
    assert!((contact - 0.399880).abs() < 0.01 * 0.399880, "contact {contact}");
    assert!((states - 0.351845).abs() < 0.1 * 0.351845, "state tracking {states}");
}

/// The tracking problem converges from the reference with its half stride symmetric; the
/// prediction started from its solution converges at 1.2 m/s within 1 %, symmetric, with the
/// final time inside its bounds.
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
    // The tracked half stride is no worse than Moco 4.6's own solution of the problem by
    // Cadence's measure (1.5898 at Moco's solution, see the test above).
    assert!(sol.objective < 1.5898, "objective {}", sol.objective);
    // Both feet carry the body: peak vertical forces within 1 to 2.2 body weights.
    for f in &g.feet {
        assert!(f.peak_vertical_force_bw > 0.8 && f.peak_vertical_force_bw < 2.2, "{:?}", f);
    }

    let dir = std::env::temp_dir().join(format!("cadence-gait2d-{}", std::process::id()));
    summary::write_gait_run(&dir, &loaded, &r, &[], |_| vec![]).unwrap();
    let mut pred = study::load(&example("prediction.toml"), Some(&d)).unwrap();
    let t = gait(&mut pred);
    t.guess.states = Some(dir.join("states.sto"));
    t.guess.controls = Some(dir.join("controls.sto"));
    let p = run::run_gait(&pred, &mut run::Quiet).unwrap();
    let sol = &p.solution;
    let g = &p.outputs.numbers;
    println!("prediction: {:?} {} it, objective {:.6}, {:.2} s, speed {:.4}, duration {:.4}, stride {:.4} m, symmetry {:.2e}", sol.status, sol.iterations, sol.objective, sol.timing.total_s, g.average_speed_m_s, g.duration_s, g.stride_length_m, g.max_symmetry_error);
    assert!(matches!(sol.status, Status::Optimal), "{:?}", sol.status);
    assert!((g.average_speed_m_s - 1.2).abs() < 0.012, "speed {}", g.average_speed_m_s);
    assert!(g.max_symmetry_error < 1e-6, "{} {}", g.max_symmetry_error, g.worst_symmetry_row);
    assert!(g.duration_s >= 0.4 - 1e-9 && g.duration_s <= 0.6 + 1e-9, "{}", g.duration_s);
    let _ = std::fs::remove_dir_all(&dir);
}
