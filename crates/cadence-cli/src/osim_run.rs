//! `cadence run` and `cadence sweep` for OpenSim-model studies (`[model] kind = "osim"`).
//!
//! A run writes states.sto, controls.sto, outputs.csv, iterations.csv, summary.json and
//! report.html; a sweep runs every `[[sweep.cases]]` into its own folder and writes
//! results.csv and report.html with the table of all cases.

use crate::osim_study::{self, LoadedOsimStudy};
use crate::output::{iterations_csv, status_name, storage_table, TimingJson};
use crate::report::{self, Band, Series, COLORS};
use crate::run::{cores, progress_header, progress_line, EXIT_BAD_INPUT, EXIT_SOLVE_FAILED};
use cadence_nlp::Iteration;
use cadence_ocp::{transcribe, OcpSolution, ProblemSize};
use cadence_studies::osim_pedaling::{self, ObjectiveForms, OsimOutputs, OsimPedalingProblem, TrackingFit};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Clone, Debug, Serialize)]
pub struct OsimSummary {
    pub cadence_version: &'static str,
    pub study: String,
    pub case: Option<String>,
    pub status: String,
    pub status_message: String,
    pub success: bool,
    /// Iterations and solve time over every stage (one, or two with `[polish]`).
    pub iterations: usize,
    pub stages: Vec<Stage>,
    pub objective: f64,
    /// Park 2022's two normalisations: `code_form` is the objective as his code computes it,
    /// `paper_activation` / `paper_tracking` the terms as the paper reports them.
    pub objective_forms: ObjectiveForms,
    pub terms: BTreeMap<String, f64>,
    pub tracking: Vec<TrackingFit>,
    /// Every tracked output within +-1 SD of the reference mean at every mesh point.
    pub all_within_one_sd: bool,
    pub max_violation: f64,
    pub worst_constraint: String,
    pub solve_time_s: f64,
    pub build_time_s: f64,
    pub timing: TimingJson,
    pub problem_size: ProblemSize,
    pub model_file: String,
    pub formulation: String,
    pub scheme: String,
    pub nodes: usize,
    pub solver_backend: String,
    pub hessian: String,
    pub cores: usize,
    pub warnings: Vec<String>,
    pub files: BTreeMap<String, String>,
}

/// One solver run of a case.
#[derive(Clone, Debug, Serialize)]
pub struct Stage {
    pub backend: String,
    pub hessian: String,
    pub status: String,
    pub iterations: usize,
    pub objective: f64,
    pub solve_time_s: f64,
}

impl Stage {
    fn of(sol: &OcpSolution, opts: &cadence_nlp::SolverOptions) -> Stage {
        Stage {
            backend: format!("{:?}", opts.backend).to_lowercase(),
            hessian: format!("{:?}", opts.hessian).to_lowercase(),
            status: status_name(&sol.status),
            iterations: sol.iterations,
            objective: sol.objective,
            solve_time_s: sol.timing.total_s,
        }
    }
}

/// What one solve produced.
pub struct CaseResult {
    pub summary: OsimSummary,
    pub outputs: OsimOutputs,
    pub problem: OsimPedalingProblem,
    pub solution: OcpSolution,
}

fn load(study_path: &Path, data: Option<&Path>) -> Result<LoadedOsimStudy, String> {
    let text = std::fs::read_to_string(study_path).map_err(|e| format!("{}: cannot read the study file: {e}", study_path.display()))?;
    osim_study::parse(&text, study_path, data).map_err(|e| e.to_string())
}

/// Build, solve and write one study into `out_dir`. `Err` is bad input (nothing solved).
pub fn solve_case(loaded: &LoadedOsimStudy, out_dir: &Path, case: Option<&str>, quiet: bool) -> Result<CaseResult, String> {
    let s = &loaded.study;
    std::fs::create_dir_all(out_dir).map_err(|e| format!("cannot create the output folder {}: {e}", out_dir.display()))?;
    let t0 = Instant::now();
    let (osim, model) = osim_pedaling::load_model(&loaded.model_spec())?;
    let problem = osim_pedaling::build(osim, model, &s.task).map_err(|e| format!("{}: the problem cannot be set up: {e}", loaded.path.display()))?;
    let tr = transcribe(&problem.problem, s.mesh.scheme, s.mesh.nodes, &problem.guess)?;
    let build_time_s = t0.elapsed().as_secs_f64();
    let size = tr.size();
    if !quiet {
        println!(
            "  model      {}: {} coordinates, {} muscles, {} forces, {} constraints",
            s.model.spec.file.display(),
            problem.model.multibody.nq(),
            problem.model.muscles.len(),
            problem.model.forces.len(),
            problem.model.constraints.len()
        );
        println!("  task       {:?} formulation, {} s cycle, {} tracking goals, guess {:?}", s.task.formulation, s.task.duration_s, s.task.tracking.len(), s.task.guess.kind);
        println!("  mesh       {} nodes, {}", s.mesh.nodes, s.mesh.scheme.name());
        println!(
            "  NLP        {} variables, {} constraints, {} Jacobian and {} Hessian nonzeros (built in {:.2} s)",
            size.variables, size.constraints, size.jacobian_nonzeros, size.hessian_nonzeros, build_time_s
        );
        println!("  solver     {:?}, {:?} Hessian, tol {:e}, {} cores", s.solver.backend, s.solver.hessian, s.solver.tol, cores());
        println!();
        println!("{}", progress_header());
    }
    let mut log: Vec<Iteration> = vec![];
    let mut progress = |it: &Iteration| {
        if !quiet {
            println!("{}", progress_line(it));
            let _ = std::io::stdout().flush();
        }
        log.push(it.clone());
        true
    };
    let first = tr.solve(&s.solver, &mut progress);
    let mut stages = vec![Stage::of(&first, &s.solver)];
    let sol = match &s.polish {
        None => first,
        Some(opts) => {
            if !quiet {
                println!("  polish: from the first solve's result ({}, {} iterations, {:.2} s)", status_name(&first.status), first.iterations, first.timing.total_s);
            }
            let tr2 = transcribe(&problem.problem, s.mesh.scheme, s.mesh.nodes, &first.trajectory)?;
            let second = tr2.solve(opts, &mut progress);
            stages.push(Stage::of(&second, opts));
            second
        }
    };
    let total_iterations: usize = stages.iter().map(|s| s.iterations).sum();
    let total_time: f64 = stages.iter().map(|s| s.solve_time_s).sum();
    // Fits at the mesh points (Hermite-Simpson midpoints carry no tracking term).
    let outputs = problem.outputs(&sol.trajectory, |p| tr.is_mesh_point(p));
    let forms = problem.objective_forms(&sol.terms, s.mesh.nodes);
    let tracking = outputs.fits.clone();
    let files: Vec<(String, PathBuf)> =
        ["states.sto", "controls.sto", "outputs.csv", "iterations.csv", "summary.json", "report.html"].iter().map(|f| (f.to_string(), out_dir.join(f))).collect();
    let traj = &sol.trajectory;
    cadence_osim::write_storage(&storage_table("states", &traj.time, &traj.state_names, &traj.states), &files[0].1).map_err(|e| e.to_string())?;
    cadence_osim::write_storage(&storage_table("controls", &traj.time, &traj.control_names, &traj.controls), &files[1].1).map_err(|e| e.to_string())?;
    write(&files[2].1, &csv(&outputs.labels, &outputs.rows))?;
    write(&files[3].1, &iterations_csv(&log))?;
    let summary = OsimSummary {
        cadence_version: env!("CARGO_PKG_VERSION"),
        study: std::fs::canonicalize(&loaded.path).unwrap_or_else(|_| loaded.path.clone()).display().to_string(),
        case: case.map(str::to_string),
        status: status_name(&sol.status),
        status_message: sol.status.describe(),
        success: sol.status.is_success(),
        iterations: total_iterations,
        stages,
        objective: sol.objective,
        objective_forms: forms,
        terms: sol.terms.iter().cloned().collect(),
        all_within_one_sd: tracking.iter().all(|t| t.points_outside_one_sd == 0),
        tracking,
        max_violation: sol.max_violation,
        worst_constraint: sol.worst_constraint.clone(),
        solve_time_s: total_time,
        build_time_s,
        timing: (&sol.timing).into(),
        problem_size: sol.size,
        model_file: s.model.spec.file.display().to_string(),
        formulation: format!("{:?}", s.task.formulation).to_lowercase(),
        scheme: s.mesh.scheme.name().to_string(),
        nodes: s.mesh.nodes,
        solver_backend: format!("{:?}", sol.nlp.backend).to_lowercase(),
        hessian: format!("{:?}", s.solver.hessian).to_lowercase(),
        cores: cores(),
        warnings: sol.nlp.warnings.clone(),
        files: files.iter().map(|(k, p)| (k.clone(), p.display().to_string())).collect(),
    };
    let json = serde_json::to_string_pretty(&summary).map_err(|e| format!("cannot encode summary.json: {e}"))?;
    write(&files[4].1, &(json + "\n"))?;
    let overlay = overlay_outputs(loaded, &problem)?;
    let html = report::page(
        &format!("Cadence: {}", case.unwrap_or(&loaded.path.display().to_string())),
        &(summary_html(&summary) + &plots_html(&problem, &[(String::from("Cadence"), &outputs, &sol.trajectory)], overlay.as_ref(), s.task.duration_s)),
    );
    write(&files[5].1, &html)?;
    Ok(CaseResult { summary, outputs, problem, solution: sol })
}

/// The `[report]` overlay (a published solution) evaluated with the same output blocks.
fn overlay_outputs(loaded: &LoadedOsimStudy, problem: &OsimPedalingProblem) -> Result<Option<(String, OsimOutputs, cadence_ocp::Trajectory)>, String> {
    let r = &loaded.study.report;
    match (&r.overlay_states, &r.overlay_controls) {
        (Some(st), Some(ct)) => {
            let traj = problem.read_trajectory(st, ct).map_err(|e| format!("report.overlay: {e}"))?;
            // A file's rows are all mesh points.
            let outs = problem.outputs(&traj, |_| true);
            Ok(Some((r.overlay_label.clone().unwrap_or_else(|| "reference".into()), outs, traj)))
        }
        (None, None) => Ok(None),
        _ => Err("report: give both overlay_states and overlay_controls, or neither".into()),
    }
}

fn summary_html(s: &OsimSummary) -> String {
    let f = &s.objective_forms;
    let rows = vec![
        vec!["status".into(), format!("{} ({})", s.status, s.status_message)],
        vec!["iterations".into(), s.iterations.to_string()],
        vec!["objective (code form)".into(), format!("{:.6}", f.code_form)],
        vec!["  activation term, code form".into(), format!("{:.6}", f.effort)],
        vec!["  tracking term".into(), format!("{:.6}", f.tracking)],
        vec!["activation term, paper form (/ muscles / nodes)".into(), format!("{:.6}", f.paper_activation)],
        vec!["all outputs within 1 SD at every node".into(), s.all_within_one_sd.to_string()],
        vec!["max constraint violation".into(), format!("{:.2e} ({})", s.max_violation, s.worst_constraint)],
        vec!["solve time".into(), format!("{:.2} s ({} cores)", s.solve_time_s, s.cores)],
        vec!["mesh".into(), format!("{} nodes, {}", s.nodes, s.scheme)],
    ];
    report::table(&["".into(), "value".into()], &rows)
}

/// Tracked outputs against their references (+- 1 SD) and every excitation, over the cycle
/// (crank angle in degrees through the fixed cycle time).
fn plots_html(problem: &OsimPedalingProblem, runs: &[(String, &OsimOutputs, &cadence_ocp::Trajectory)], overlay: Option<&(String, OsimOutputs, cadence_ocp::Trajectory)>, duration: f64) -> String {
    let angle = |t: &[f64]| t.iter().map(|v| 360.0 * v / duration).collect::<Vec<f64>>();
    let mut s = String::from("<h2>Tracked outputs</h2><div class=\"plots\">");
    for (j, t) in problem.tracked.iter().enumerate() {
        let g = &t.goal;
        let col = 1 + 3 * j;
        let (_, first, _) = &runs[0];
        let x = angle(&first.rows.iter().map(|r| r[0]).collect::<Vec<_>>());
        let band = Band {
            name: "reference mean +- 1 SD".into(),
            x: x.clone(),
            lower: first.rows.iter().map(|r| r[col + 1] - r[col + 2]).collect(),
            upper: first.rows.iter().map(|r| r[col + 1] + r[col + 2]).collect(),
        };
        let mut series = vec![];
        for (k, (name, outs, _)) in runs.iter().enumerate() {
            series.push(Series { name: name.clone(), x: angle(&outs.rows.iter().map(|r| r[0]).collect::<Vec<_>>()), y: outs.rows.iter().map(|r| r[col]).collect(), color: COLORS[k % COLORS.len()], dashed: false });
        }
        if let Some((name, outs, _)) = overlay {
            series.push(Series { name: name.clone(), x: angle(&outs.rows.iter().map(|r| r[0]).collect::<Vec<_>>()), y: outs.rows.iter().map(|r| r[col]).collect(), color: "#000", dashed: true });
        }
        let unit = if g.output.starts_with("spring_force") {
            "N"
        } else if g.output.ends_with("_deg") || g.output.starts_with("segment_angle_deg") {
            "deg"
        } else {
            ""
        };
        s.push_str(&report::line_plot(&g.output, "crank angle (deg)", unit, &series, Some(&band), 460.0, 280.0));
    }
    s.push_str("</div><h2>Excitations</h2><div class=\"plots\">");
    for (m, muscle) in problem.model.muscles.iter().enumerate() {
        let e = problem.vars.e[m];
        let mut series = vec![];
        for (k, (name, _, traj)) in runs.iter().enumerate() {
            series.push(Series { name: name.clone(), x: angle(&traj.time), y: traj.controls.iter().map(|u| u[e]).collect(), color: COLORS[k % COLORS.len()], dashed: false });
        }
        if let Some((name, _, traj)) = overlay {
            series.push(Series { name: name.clone(), x: angle(&traj.time), y: traj.controls.iter().map(|u| u[e]).collect(), color: "#000", dashed: true });
        }
        s.push_str(&report::line_plot(&muscle.name, "crank angle (deg)", "excitation", &series, None, 340.0, 220.0));
    }
    s.push_str("</div>");
    s
}

fn csv(labels: &[String], rows: &[Vec<f64>]) -> String {
    let mut s = labels.join(",");
    s.push('\n');
    for r in rows {
        s.push_str(&r.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(","));
        s.push('\n');
    }
    s
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

fn print_result(s: &OsimSummary) {
    let row = |k: &str, v: String| println!("  {k:<34} {v}");
    println!();
    println!("Results");
    row("status", format!("{} - {}", s.status, s.status_message));
    row("iterations", s.iterations.to_string());
    if s.stages.len() > 1 {
        for (k, st) in s.stages.iter().enumerate() {
            row(&format!("  stage {}", k + 1), format!("{} {} Hessian: {}, {} iterations, {:.2} s, objective {:.6}", st.backend, st.hessian, st.status, st.iterations, st.solve_time_s, st.objective));
        }
    }
    row("objective (Park's code form)", format!("{:.6}", s.objective_forms.code_form));
    row("  activation term", format!("{:.6}", s.objective_forms.effort));
    row("  tracking term", format!("{:.6}", s.objective_forms.tracking));
    row("activation term, paper form", format!("{:.6}", s.objective_forms.paper_activation));
    for t in &s.tracking {
        row(&format!("  {}", t.output), format!("sum sq {:.4}, {} of {} nodes outside 1 SD", t.sum_of_squares, t.points_outside_one_sd, t.points));
    }
    row("max constraint violation", format!("{:.2e} ({})", s.max_violation, s.worst_constraint));
    row(
        "solve time",
        format!("{:.2} s (evaluation {:.2} s, solver {:.2} s), {} cores", s.solve_time_s, s.timing.evaluation_s, s.timing.solver_s, s.cores),
    );
}

/// `cadence run` for an OpenSim study.
pub fn run(study_path: &Path, out: Option<&Path>, data: Option<&Path>) -> ExitCode {
    let loaded = match load(study_path, data) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    println!("cadence {} run {}", env!("CARGO_PKG_VERSION"), study_path.display());
    let dir = loaded.output_dir(out);
    match solve_case(&loaded, &dir, None, false) {
        Ok(r) => {
            print_result(&r.summary);
            println!();
            println!("Files written");
            for p in r.summary.files.values() {
                println!("  {p}");
            }
            if r.summary.success {
                ExitCode::SUCCESS
            } else {
                eprintln!("cadence: the solve did not converge ({}); the files hold the last iterate", r.summary.status);
                ExitCode::from(EXIT_SOLVE_FAILED)
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

/// `cadence sweep`: every case of `[sweep]`, each into `<out>/<case>/`, then results.csv and
/// report.html in `<out>`. Exit 0 only when every case converged.
pub fn sweep(study_path: &Path, out: Option<&Path>, data: Option<&Path>, only: Option<&[String]>) -> ExitCode {
    let base = match load(study_path, data) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    if base.study.sweep.cases.is_empty() {
        eprintln!("error: {}: no [[sweep.cases]]: `cadence sweep` needs at least one case", study_path.display());
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let root = base.output_dir(out);
    if let Some(names) = only {
        if let Some(n) = names.iter().find(|n| !base.study.sweep.cases.iter().any(|c| &c.name == *n)) {
            eprintln!("error: --cases: the study has no sweep case '{n}'");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    }
    // Every case must parse before anything is solved.
    let mut cases = vec![];
    for c in base.study.sweep.cases.iter().filter(|c| only.is_none_or(|names| names.contains(&c.name))) {
        if c.name.is_empty() || c.name.contains(['/', '\\']) || c.name.starts_with('.') {
            eprintln!("error: {}: sweep case name '{}' must be a plain folder name", study_path.display(), c.name);
            return ExitCode::from(EXIT_BAD_INPUT);
        }
        let loaded = osim_study::case_text(&base.text, c).and_then(|t| osim_study::parse(&t, study_path, data).map_err(|e| e.message));
        match loaded {
            Ok(l) => cases.push((c.name.clone(), l)),
            Err(e) => {
                eprintln!("error: {}: sweep case '{}': {e}", study_path.display(), c.name);
                return ExitCode::from(EXIT_BAD_INPUT);
            }
        }
    }
    println!("cadence {} sweep {}: {} cases, {} cores", env!("CARGO_PKG_VERSION"), study_path.display(), cases.len(), cores());
    let mut results: Vec<(String, Result<CaseResult, String>)> = vec![];
    for (name, l) in &cases {
        println!();
        println!("case {name}: {} nodes, effort weight {}, tracking weights {:?}", l.study.mesh.nodes, l.study.task.effort.weight, l.study.task.tracking.iter().map(|g| g.weight).collect::<Vec<_>>());
        let r = solve_case(l, &root.join(name), Some(name), true);
        match &r {
            Ok(r) => {
                let s = &r.summary;
                println!(
                    "  {} after {} iterations, {:.2} s: objective {:.6} (activation {:.6}, tracking {:.6}), within 1 SD everywhere: {}",
                    s.status, s.iterations, s.solve_time_s, s.objective_forms.code_form, s.objective_forms.effort, s.objective_forms.tracking, s.all_within_one_sd
                );
            }
            Err(e) => println!("  error: {e}"),
        }
        results.push((name.clone(), r));
    }
    let header: Vec<String> = [
        "case", "nodes", "effort_weight", "status", "iterations", "objective_code_form", "activation_term", "tracking_term", "paper_activation", "within_1sd", "solve_time_s", "max_violation",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let mut rows = vec![];
    for ((name, r), (_, l)) in results.iter().zip(&cases) {
        rows.push(match r {
            Ok(r) => {
                let s = &r.summary;
                let f = &s.objective_forms;
                vec![
                    name.clone(),
                    s.nodes.to_string(),
                    l.study.task.effort.weight.to_string(),
                    s.status.clone(),
                    s.iterations.to_string(),
                    format!("{:.6}", f.code_form),
                    format!("{:.6}", f.effort),
                    format!("{:.6}", f.tracking),
                    format!("{:.6}", f.paper_activation),
                    s.all_within_one_sd.to_string(),
                    format!("{:.3}", s.solve_time_s),
                    format!("{:.2e}", s.max_violation),
                ]
            }
            Err(e) => vec![name.clone(), l.study.mesh.nodes.to_string(), l.study.task.effort.weight.to_string(), format!("error: {e}"), String::new(), String::new(), String::new(), String::new(), String::new(), String::new(), String::new(), String::new()],
        });
    }
    let mut text = header.join(",") + "\n";
    for r in &rows {
        text.push_str(&(r.join(",") + "\n"));
    }
    if let Err(e) = write(&root.join("results.csv"), &text) {
        eprintln!("error: {e}");
        return ExitCode::from(EXIT_SOLVE_FAILED);
    }
    // The report: the table, then every converged case's curves together.
    let mut body = report::table(&header, &rows);
    let ok: Vec<&CaseResult> = results.iter().filter_map(|(_, r)| r.as_ref().ok()).collect();
    if let Some(first) = ok.first() {
        let runs: Vec<(String, &OsimOutputs, &cadence_ocp::Trajectory)> =
            ok.iter().map(|r| (r.summary.case.clone().unwrap_or_default(), &r.outputs, &r.solution.trajectory)).collect();
        let overlay = overlay_outputs(&base, &first.problem).ok().flatten();
        body.push_str(&plots_html(&first.problem, &runs, overlay.as_ref(), base.study.task.duration_s));
    }
    body.push_str("<p>Each case's own report.html, summary.json and trajectories are in its folder.</p>");
    if let Err(e) = write(&root.join("report.html"), &report::page(&format!("Cadence sweep: {}", study_path.display()), &body)) {
        eprintln!("error: {e}");
        return ExitCode::from(EXIT_SOLVE_FAILED);
    }
    println!();
    println!("{}", header.join("  "));
    for r in &rows {
        println!("{}", r.join("  "));
    }
    println!();
    println!("Files written: {} and {}", root.join("results.csv").display(), root.join("report.html").display());
    let all_ok = results.iter().all(|(_, r)| r.as_ref().map(|r| r.summary.success).unwrap_or(false));
    if all_ok {
        ExitCode::SUCCESS
    } else {
        eprintln!("cadence: not every case converged (see results.csv)");
        ExitCode::from(EXIT_SOLVE_FAILED)
    }
}
