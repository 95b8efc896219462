//! `bench-gait2d`: Moco 4.6's example2DWalking solved by Cadence (`examples/gait2d/tracking.toml`,
//! then `prediction.toml` from its solution) and by Moco (`moco_gait2d.py`, the same two problems
//! in the same order) in the same run: per problem times, iterations, objectives, the time ratio
//! and the core count, and the prediction's speed, duration and stride length. Not part of the
//! installed binary.

use cadence_studies::gait::GaitTask;
use cadence_studies::study::run::{self, Quiet};
use cadence_studies::study::summary::{self, cores};
use cadence_studies::study::Task;
use std::path::PathBuf;
use std::process::{Command, ExitCode};
use std::time::Instant;

// Derivative passes allocate many small vectors; mimalloc serves them faster (as in `cadence`).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

const USAGE: &str = "usage: bench-gait2d [--data DIR] [--no-moco] [--tracking-only]

  --data DIR        the example2DWalking folder (default ../shared/data/moco-examples/example2DWalking)
  --no-moco         Cadence only
  --tracking-only   the tracking problem only (Moco's prediction takes about half an hour on 2 cores)";

struct Side {
    wall_s: f64,
    iterations: usize,
    objective: f64,
    status: String,
    duration_s: f64,
}

fn gait(task: &mut Task) -> &mut GaitTask {
    match task {
        Task::Gait(t) => t,
        _ => unreachable!("examples/gait2d are gait studies"),
    }
}

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut data = root.join("../shared/data/moco-examples/example2DWalking");
    let (mut moco, mut prediction) = (true, true);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--data" => data = PathBuf::from(args.next().unwrap_or_default()),
            "--no-moco" => moco = false,
            "--tracking-only" => prediction = false,
            _ => {
                eprintln!("{USAGE}");
                return ExitCode::from(2);
            }
        }
    }
    if !data.join("2D_gait.osim").is_file() {
        eprintln!("error: {}: no 2D_gait.osim there; pass --data DIR", data.display());
        return ExitCode::from(2);
    }
    let out = std::env::temp_dir().join(format!("cadence-bench-gait2d-{}", std::process::id()));
    let load = |name: &str| cadence_studies::study::load(&root.join("examples/gait2d").join(name), Some(&data)).map_err(|e| e.to_string());
    let mut cadence: Vec<(&str, Side)> = vec![];
    let result = (|| -> Result<(), String> {
        let tracking = load("tracking.toml")?;
        let t0 = Instant::now();
        let r = run::run_gait(&tracking, &mut Quiet)?;
        let wall_s = t0.elapsed().as_secs_f64();
        summary::write_gait_run(&out.join("tracking"), &tracking, &r, &[], |_| vec![])?;
        cadence.push(("tracking", Side { wall_s, iterations: r.solution.iterations, objective: r.solution.objective, status: run::status_name(&r.solution.status), duration_s: r.outputs.numbers.duration_s }));
        if prediction {
            let mut pred = load("prediction.toml")?;
            let t = gait(&mut pred.study.task);
            t.guess.states = Some(out.join("tracking/states.sto"));
            t.guess.controls = Some(out.join("tracking/controls.sto"));
            let t0 = Instant::now();
            let p = run::run_gait(&pred, &mut Quiet)?;
            let wall_s = t0.elapsed().as_secs_f64();
            let g = &p.outputs.numbers;
            println!("cadence prediction: speed {:.4} m/s, duration {:.4} s, stride {:.4} m, symmetry error {:.1e}", g.average_speed_m_s, g.duration_s, g.stride_length_m, g.max_symmetry_error);
            cadence.push(("prediction", Side { wall_s, iterations: p.solution.iterations, objective: p.solution.objective, status: run::status_name(&p.solution.status), duration_s: g.duration_s }));
        }
        Ok(())
    })();
    if let Err(e) = result {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    println!("# Moco 4.6 example2DWalking ({} cores)", cores());
    for (name, c) in &cadence {
        println!("cadence {name}: {}, {} iterations, objective {:.6}, {:.2} s wall (build and solve), final time {:.4} s", c.status, c.iterations, c.objective, c.wall_s, c.duration_s);
    }
    if !moco {
        return ExitCode::SUCCESS;
    }
    let script = root.join("tools/bench/moco_gait2d.py");
    let mut cmd = Command::new("python3");
    cmd.arg(&script).arg("--data").arg(&data).arg("--out").arg(out.join("moco")).arg("--problem").arg(if prediction { "both" } else { "tracking" });
    let output = match cmd.output() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("moco: python3 cannot be run: {e}");
            return ExitCode::from(1);
        }
    };
    let text = String::from_utf8_lossy(&output.stdout);
    let Some(v) = text.lines().rev().find_map(|l| serde_json::from_str::<serde_json::Value>(l).ok().filter(|v| v.is_array())) else {
        eprintln!("moco: {} printed no result: {}", script.display(), String::from_utf8_lossy(&output.stderr).lines().last().unwrap_or(""));
        return ExitCode::from(1);
    };
    for (m, (name, c)) in v.as_array().unwrap().iter().zip(&cadence) {
        let wall = m["wall_time_s"].as_f64().unwrap_or(f64::NAN);
        println!(
            "moco {name}: {}, {} iterations, objective {:.6}, {:.2} s in study.solve(), final time {:.4} s",
            m["status"].as_str().unwrap_or("?"),
            m["iterations"].as_u64().unwrap_or(0),
            m["objective"].as_f64().unwrap_or(f64::NAN),
            wall,
            m["final_time_s"].as_f64().unwrap_or(f64::NAN)
        );
        println!("ratio {name}: Moco / Cadence wall time {:.1}x", wall / c.wall_s);
    }
    let _ = std::fs::remove_dir_all(&out);
    ExitCode::SUCCESS
}
