//! `cadence run <study.toml> [--out DIR]`.

use crate::output::{self, group_terms, status_name, RunInfo};
use crate::study::{self, LoadedStudy, Study};
use cadence_nlp::Iteration;
use cadence_ocp::{transcribe, Transcription};
use cadence_studies::cycling::{self, CyclingProblem, LoadSpec};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Exit codes: 0 converged, 1 the solve failed (files are still written), 2 bad input or
/// setup failure (nothing solved), 3 internal error.
pub const EXIT_SOLVE_FAILED: u8 = 1;
pub const EXIT_BAD_INPUT: u8 = 2;

pub fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// Build the problem and its transcription for a study. Errors are about the study's values.
pub fn build(study: &Study) -> Result<(CyclingProblem, Transcription), String> {
    let cp = cycling::build(&study.model.rider, &study.task)?;
    let tr = transcribe(&cp.problem, study.mesh.scheme, study.mesh.nodes, &cp.guess)?;
    Ok((cp, tr))
}

/// One line describing the task, e.g. "90 rpm, 1 revolution, constant power 150 W, effort: activation^3".
pub fn describe_task(study: &Study) -> String {
    let t = &study.task;
    let load = match &t.load {
        LoadSpec::ConstantPower { power_w, .. } => format!("constant-power load {power_w} W"),
        LoadSpec::Isokinetic => "isokinetic ergometer".to_string(),
        LoadSpec::Road { total_mass_kg, gear_ratio, grade, .. } => {
            format!("road load ({total_mass_kg} kg, gear ratio {gear_ratio}, grade {grade})")
        }
        LoadSpec::Table { variable, x, .. } => format!("tabulated load ({} points vs {variable:?})", x.len()),
    };
    let revs = if t.revolutions == 1.0 { "1 revolution".to_string() } else { format!("{} revolutions", t.revolutions) };
    let of = format!("{:?}", t.effort.of).to_lowercase();
    let mut s = format!(
        "{} rpm, {revs}, {load}, minimise {} x integral of sum {of}^{} over the muscles",
        t.cadence_rpm, t.effort.weight, t.effort.exponent
    );
    if let Some(p) = t.average_power_w {
        s.push_str(&format!(", average crank power {p} W"));
    }
    s
}

pub fn progress_header() -> String {
    format!("{:>5}  {:>13}  {:>9}  {:>9}  {:>6}  {:>8}  {:>9}", "iter", "objective", "inf_pr", "inf_du", "lg(mu)", "alpha_pr", "time")
}

pub fn progress_line(it: &Iteration) -> String {
    let lg = if it.mu > 0.0 { format!("{:6.1}", it.mu.log10()) } else { format!("{:>6}", "-") };
    format!(
        "{:>4}{}  {:13.6e}  {:9.2e}  {:9.2e}  {lg}  {:8.2e}  {:8.2}s",
        it.iter,
        if it.restoration { "r" } else { " " },
        it.objective,
        it.inf_pr,
        it.inf_du,
        it.alpha_pr,
        it.elapsed_s
    )
}

pub fn run(study_path: &Path, out_override: Option<&Path>) -> ExitCode {
    let loaded: LoadedStudy = match study::load(study_path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let s = &loaded.study;
    let out_dir = loaded.output_dir(out_override);
    // Fail before a long solve if the results cannot be written.
    if let Err(e) = std::fs::create_dir_all(&out_dir) {
        eprintln!("error: cannot create the output folder {}: {e}", out_dir.display());
        return ExitCode::from(EXIT_BAD_INPUT);
    }

    println!("cadence {} run {}", env!("CARGO_PKG_VERSION"), study_path.display());
    let t0 = Instant::now();
    let (cp, tr) = match build(s) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("error: {}: the problem cannot be set up: {e}", study_path.display());
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let build_time_s = t0.elapsed().as_secs_f64();
    let size = tr.size();
    let r = &s.model.rider;
    println!(
        "  model      {}: {} coordinates, {} muscles ({} tendons), height {} m, mass {} kg",
        s.model.kind.name(),
        cp.model.multibody.nq(),
        cp.model.muscles.len(),
        if r.compliant_tendons { "compliant" } else { "rigid" },
        r.height_m,
        r.mass_kg
    );
    println!("  task       {}", describe_task(s));
    println!("  mesh       {} nodes, {}", s.mesh.nodes, s.mesh.scheme.name());
    println!(
        "  NLP        {} variables, {} constraints, {} Jacobian and {} Hessian nonzeros (built in {:.2} s)",
        size.variables, size.constraints, size.jacobian_nonzeros, size.hessian_nonzeros, build_time_s
    );
    println!(
        "  solver     {}, tol {:e}, max_iter {}, {} Hessian, {} cores",
        format!("{:?}", s.solver.backend).to_lowercase(),
        s.solver.tol,
        s.solver.max_iter,
        format!("{:?}", s.solver.hessian).to_lowercase(),
        cores()
    );
    let mut tr = tr;
    let mut warm_start = None;
    if let Some(w) = s.mesh.warm_start_nodes {
        // Mesh continuation: a coarse solve from the built-in guess seeds the full mesh.
        let coarse = match transcribe(&cp.problem, s.mesh.scheme, w, &cp.guess) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("error: {}: the coarse mesh cannot be set up: {e}", study_path.display());
                return ExitCode::from(EXIT_BAD_INPUT);
            }
        };
        println!();
        println!("Warm start: {w} nodes");
        println!("{}", progress_header());
        let csol = coarse.solve(&s.solver, &mut |it: &Iteration| {
            println!("{}", progress_line(it));
            let _ = std::io::stdout().flush();
            true
        });
        println!("  warm start {} after {} iterations, {:.2} s", status_name(&csol.status), csol.iterations, csol.timing.total_s);
        tr = match transcribe(&cp.problem, s.mesh.scheme, s.mesh.nodes, &csol.trajectory) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("error: {}: the problem cannot be set up: {e}", study_path.display());
                return ExitCode::from(EXIT_BAD_INPUT);
            }
        };
        warm_start = Some(output::WarmStartInfo {
            nodes: w,
            status: status_name(&csol.status),
            iterations: csol.iterations,
            solve_time_s: csol.timing.total_s,
        });
        println!();
        println!("Full mesh: {} nodes", s.mesh.nodes);
    }
    println!();
    println!("{}", progress_header());
    let mut log: Vec<Iteration> = vec![];
    let sol = tr.solve(&s.solver, &mut |it: &Iteration| {
        println!("{}", progress_line(it));
        let _ = std::io::stdout().flush();
        log.push(it.clone());
        true
    });
    let outs = cp.outputs(&sol.trajectory, s.mesh.scheme);

    println!();
    println!("Results");
    let row = |k: &str, v: String| println!("  {k:<24} {v}");
    row("status", format!("{} - {}", status_name(&sol.status), sol.status.describe()));
    row("iterations", sol.iterations.to_string());
    row("objective", format!("{:.6e}", sol.objective));
    for (name, v, n) in group_terms(&sol.terms) {
        let detail = if n > 1 { format!("  (sum of {n} terms, each in summary.json)") } else { String::new() };
        row(&format!("  {name}"), format!("{v:.6e}{detail}"));
    }
    row("average crank power", format!("{:.2} W", outs.average_power_w));
    row("average cadence", format!("{:.2} rpm", outs.average_cadence_rpm));
    row("max constraint violation", format!("{:.2e} ({})", sol.max_violation, sol.worst_constraint));
    let t = &sol.timing;
    row(
        "solve time",
        format!("{:.2} s (function and derivative evaluation {:.2} s, solver {:.2} s)", t.total_s, t.evaluation_s(), t.solver_s),
    );
    for w in &sol.nlp.warnings {
        row("warning", w.clone());
    }

    let info = RunInfo {
        study_path,
        model: s.model.kind.name(),
        scheme: s.mesh.scheme.name(),
        nodes: s.mesh.nodes,
        build_time_s,
        cores: cores(),
        warm_start: warm_start.clone(),
    };
    let files: Vec<(String, PathBuf)> = match output::write_all(&out_dir, &sol, &outs, &log, &info) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_SOLVE_FAILED);
        }
    };
    println!();
    println!("Files written");
    for (_, p) in &files {
        println!("  {}", p.display());
    }
    if sol.status.is_success() {
        ExitCode::SUCCESS
    } else {
        eprintln!("cadence: the solve did not converge ({}); the files hold the last iterate", status_name(&sol.status));
        ExitCode::from(EXIT_SOLVE_FAILED)
    }
}
