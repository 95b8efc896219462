//! `bench-inverse-walking`: Moco 4.6's exampleMocoInverse solved by Cadence
//! (`examples/inverse3d/walking.toml`) and by Moco (`moco_inverse_walking.py`) in the same run:
//! times, iterations, objectives, the time ratio and the core count, and how far apart the two
//! solutions' excitations and activations are (Moco's solution interpolated onto Cadence's
//! collocation points). Not part of the installed binary.

use cadence_studies::study::run::{self, Quiet};
use cadence_studies::study::summary::cores;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::Instant;

// Derivative passes allocate many small vectors; mimalloc serves them faster (as in `cadence`).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

const USAGE: &str = "usage: bench-inverse-walking [--data DIR] [--reps N] [--no-moco] [--moco-function-based-paths] [--compliant-tendons] [--tolerance T]

  --data DIR                    the example3DWalking folder (default ../shared/data/moco-examples/example3DWalking)
  --reps N                      Cadence solves, best time kept (default 3)
  --no-moco                     Cadence only
  --moco-function-based-paths   both tools with the example's polynomial paths (Moco's example as
                                published; default: the model's geometry paths)
  --compliant-tendons           both tools with compliant tendons where the tendon slack length is at least
                                the optimal fibre length (walking-compliant.toml; Moco's implicit mode)
  --tolerance T                 both tools' convergence and constraint tolerance (default MocoInverse's
                                1e-3; at 1e-3 the two solvers stop at different distances from the optimum)";

fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

struct Side {
    wall_s: f64,
    iterations: usize,
    objective: f64,
    status: String,
}

/// Linear interpolation of `(t, y)` at `x` (clamped to the ends).
fn interp(t: &[f64], y: &[f64], x: f64) -> f64 {
    let i = t.partition_point(|&v| v <= x).clamp(1, t.len() - 1);
    let w = ((x - t[i - 1]) / (t[i] - t[i - 1])).clamp(0.0, 1.0);
    y[i - 1] * (1.0 - w) + y[i] * w
}

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let root = repo_root();
    let mut data = root.join("../shared/data/moco-examples/example3DWalking");
    let (mut reps, mut moco, mut fbp, mut compliant) = (3usize, true, false, false);
    let mut tolerance: Option<f64> = None;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--data" => data = PathBuf::from(args.next().unwrap_or_default()),
            "--reps" => reps = args.next().and_then(|v| v.parse().ok()).filter(|&n| n > 0).unwrap_or(3),
            "--no-moco" => moco = false,
            "--moco-function-based-paths" => fbp = true,
            "--compliant-tendons" => compliant = true,
            "--tolerance" => match args.next().and_then(|v| v.parse::<f64>().ok()).filter(|t| *t > 0.0 && *t < 1.0) {
                Some(t) => tolerance = Some(t),
                None => {
                    eprintln!("--tolerance needs a number in (0, 1)\n{USAGE}");
                    return ExitCode::from(2);
                }
            },
            _ => {
                eprintln!("{USAGE}");
                return ExitCode::from(2);
            }
        }
    }
    if !data.join("subject_walk_scaled.osim").is_file() {
        eprintln!("error: {}: no subject_walk_scaled.osim there; pass --data DIR", data.display());
        return ExitCode::from(2);
    }
    // Both tools solve the same problem: with --moco-function-based-paths, Moco's example as
    // published and Cadence's walking-function-paths.toml.
    // With --compliant-tendons, walking-compliant.toml and the same tendons in Moco.
    let study = root.join(match (fbp, compliant) {
        (true, true) => {
            eprintln!("--moco-function-based-paths and --compliant-tendons: give one or the other (no study has both)\n{USAGE}");
            return ExitCode::from(2);
        }
        (true, false) => "examples/inverse3d/walking-function-paths.toml",
        (false, true) => "examples/inverse3d/walking-compliant.toml",
        (false, false) => "examples/inverse3d/walking.toml",
    });
    let mut loaded = match cadence_studies::study::load(&study, Some(&data)) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(t) = tolerance {
        loaded.study.solver.tol = t;
        loaded.study.solver.constr_viol_tol = t;
    }
    // Cadence: best of `reps` whole runs (model load, build, solve).
    let mut best: Option<(Side, run::InverseRunResult)> = None;
    for _ in 0..reps {
        let t0 = Instant::now();
        let r = match run::run_inverse(&loaded, &mut Quiet) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        };
        let side = Side { wall_s: t0.elapsed().as_secs_f64(), iterations: r.solution.iterations, objective: r.solution.objective, status: run::status_name(&r.solution.status) };
        if best.as_ref().is_none_or(|(b, _)| side.wall_s < b.wall_s) {
            best = Some((side, r));
        }
    }
    let (cad, r) = best.expect("at least one run");
    let t = &r.solution.timing;
    println!("# Moco 4.6 exampleMocoInverse ({} cores, tolerance {:e})", cores(), tolerance.unwrap_or(1e-3));
    println!("cadence: {}, {} iterations, objective {:.6}, {:.2} s wall (best of {reps}; build {:.2} s, evaluation {:.2} s, solver {:.2} s)", cad.status, cad.iterations, cad.objective, cad.wall_s, r.build_time_s, t.evaluation_s(), t.solver_s);
    if !moco {
        return ExitCode::SUCCESS;
    }
    let out = std::env::temp_dir().join(format!("cadence-bench-moco-inverse-{}", std::process::id()));
    let script = root.join("tools/bench/moco_inverse_walking.py");
    let mut cmd = Command::new("python3");
    cmd.arg(&script).arg("--data").arg(&data).arg("--out").arg(&out);
    if !fbp {
        cmd.arg("--no-function-based-paths");
    }
    if let Some(t) = tolerance {
        cmd.arg("--tolerance").arg(t.to_string());
    }
    if compliant {
        cmd.arg("--compliant-tendons");
    }
    let output = match cmd.output() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("moco: python3 cannot be run: {e}");
            return ExitCode::from(1);
        }
    };
    let text = String::from_utf8_lossy(&output.stdout);
    let Some(v) = text.lines().rev().find_map(|l| serde_json::from_str::<serde_json::Value>(l).ok()) else {
        eprintln!("moco: {} printed no result: {}", script.display(), String::from_utf8_lossy(&output.stderr).lines().last().unwrap_or(""));
        return ExitCode::from(1);
    };
    let m = Side {
        wall_s: v["wall_time_s"].as_f64().unwrap_or(f64::NAN),
        iterations: v["iterations"].as_u64().unwrap_or(0) as usize,
        objective: v["objective"].as_f64().unwrap_or(f64::NAN),
        status: v["status"].as_str().unwrap_or("?").to_string(),
    };
    println!(
        "moco:    {}, {} iterations, objective {:.6}, {:.2} s in study.solve() (model processing {:.1} s more), {} paths",
        m.status,
        m.iterations,
        m.objective,
        m.wall_s,
        v["setup_time_s"].as_f64().unwrap_or(f64::NAN),
        if fbp { "function-based" } else { "geometry" }
    );
    println!("ratio:   Moco / Cadence wall time {:.1}x; objectives differ by {:.2e} (relative)", m.wall_s / cad.wall_s, (cad.objective - m.objective).abs() / m.objective.abs());
    if let Err(e) = compare(&r, &out.join("moco_solution.sto")) {
        eprintln!("moco: {e}");
    }
    let _ = std::fs::remove_dir_all(&out);
    ExitCode::SUCCESS
}

/// Excitation and activation differences per muscle: the largest over the muscles of the RMS
/// and of the peak difference, with the muscle.
fn compare(r: &run::InverseRunResult, moco: &Path) -> Result<(), String> {
    let table = cadence_osim::read_storage(moco).map_err(|e| e.to_string())?;
    let traj = &r.solution.trajectory;
    let time: Vec<f64> = traj.time.iter().map(|t| t + r.problem.initial_time).collect();
    for (what, suffix, pick) in [("excitation", "", 0usize), ("activation", "/activation", 1)] {
        let mut worst_rms = (0.0f64, String::new());
        let mut worst_peak = (0.0f64, String::new());
        let mut sum_rms = 0.0;
        for (m, muscle) in r.problem.model.muscles.iter().enumerate() {
            let label = format!("/forceset/{}{suffix}", muscle.name);
            let col = table.column(&label).ok_or_else(|| format!("{}: no column '{label}'", moco.display()))?;
            let (e, a) = r.problem.muscle_vars[m];
            let ours: Vec<f64> = if pick == 0 { traj.controls.iter().map(|u| u[e]).collect() } else { traj.states.iter().map(|x| x[a]).collect() };
            let d: Vec<f64> = time.iter().zip(&ours).map(|(&t, &y)| y - interp(&table.time, col, t)).collect();
            let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
            let peak = d.iter().fold(0.0f64, |p, x| p.max(x.abs()));
            sum_rms += rms;
            if rms > worst_rms.0 {
                worst_rms = (rms, muscle.name.clone());
            }
            if peak > worst_peak.0 {
                worst_peak = (peak, muscle.name.clone());
            }
        }
        let n = r.problem.model.muscles.len() as f64;
        println!("{what}s: mean RMS difference {:.4}, largest {:.4} ({}), largest peak difference {:.4} ({})", sum_rms / n, worst_rms.0, worst_rms.1, worst_peak.0, worst_peak.1);
    }
    Ok(())
}
