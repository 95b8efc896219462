//! `cadence run <study.toml>` and `cadence sweep <study.toml>`: the library runs the study;
//! this module prints its progress and results and writes the report.

use crate::report;
use cadence_nlp::Iteration;
use cadence_studies::study::run::{self, Observer, RunResult, Setup, StageSummary};
use cadence_studies::study::summary::{self, cores, group_terms, CaseInfo, OutputLock, Summary};
pub use cadence_studies::study::sweep::Shard;
use cadence_studies::study::sweep::Finished;
use cadence_studies::study::{self, sweep, LoadedStudy, WarmStart};
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

/// Exit codes: 0 converged, 1 the solve failed (files are still written), 2 bad input or
/// setup failure (nothing solved), 3 internal error.
pub const EXIT_SOLVE_FAILED: u8 = 1;
pub const EXIT_BAD_INPUT: u8 = 2;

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

/// Prints the run's header and one line per iteration.
struct Printer;

impl Observer for Printer {
    fn setup(&mut self, s: &Setup) {
        let z = &s.size;
        println!("  model      {}", s.model);
        println!("  task       {}", s.task);
        println!("  mesh       {}", s.mesh);
        println!(
            "  NLP        {} variables, {} constraints, {} Jacobian and {} Hessian nonzeros (built in {:.2} s)",
            z.variables, z.constraints, z.jacobian_nonzeros, z.hessian_nonzeros, s.build_time_s
        );
        for (k, line) in s.solver.iter().enumerate() {
            let label = if s.solver.len() == 1 { "solver".to_string() } else { format!("stage {}", k + 1) };
            println!("  {label:<10} {line}, {} cores", cores());
        }
        for w in &s.warnings {
            println!("  warning    {w}");
        }
    }
    fn stage_start(&mut self, label: &str) {
        println!();
        println!("{label}");
        println!("{}", progress_header());
    }
    fn iteration(&mut self, it: &Iteration) {
        println!("{}", progress_line(it));
        let _ = std::io::stdout().flush();
    }
    fn stage_end(&mut self, st: &StageSummary) {
        println!("  {} ({} nodes): {} after {} iterations, {:.2} s, objective {:.6e}", st.mesh, st.nodes, st.status, st.iterations, st.solve_time_s, st.objective);
    }
}

fn load(study_path: &Path, data: Option<&Path>) -> Result<LoadedStudy, ExitCode> {
    study::load(study_path, data).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(EXIT_BAD_INPUT)
    })
}

/// Create the output folder and check that it can be written, before any solving.
fn writable(dir: &Path) -> Result<(), String> {
    if dir.as_os_str().is_empty() {
        return Err("the output folder is empty: give a folder path".into());
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create the output folder {}: {e}", dir.display()))?;
    let probe = dir.join(".cadence-write-check");
    std::fs::write(&probe, b"").map_err(|e| format!("cannot write into the output folder {}: {e}", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Write one run's files (with its report.html) into `dir`.
fn write_case(dir: &Path, study: &LoadedStudy, r: &RunResult, case: Option<&CaseInfo>) -> Result<Summary, String> {
    let overlay = report::overlay(study, &r.problem, r.overlay.as_ref());
    let title = format!("Cadence: {}", case.map(|c| c.name.clone()).unwrap_or_else(|| study.path.display().to_string()));
    let name = String::from("Cadence");
    let curves = [report::Curves::of(&name, &r.outputs, &r.solution.trajectory)];
    let overlay = overlay.as_ref().map(|(n, o, t)| report::Curves::of(n, o, t));
    // The summary's own numbers go into the report.
    summary::write_run(dir, study, r, case, &["report.html"], |s| vec![report::page(&title, &(report::summary_html(s) + &report::plots_html(&r.problem, &curves, overlay.as_ref())))])
}

fn print_result(s: &Summary, r: &RunResult) {
    let row = |k: &str, v: String| println!("  {k:<32} {v}");
    println!();
    println!("Results");
    row("status", format!("{} - {}", s.status, s.status_message));
    row("iterations", s.iterations.to_string());
    row("objective", format!("{:.6e}", s.objective));
    for (name, v, n) in group_terms(&r.solution.terms) {
        let detail = if n > 1 { format!("  (sum of {n} terms, each in summary.json)") } else { String::new() };
        row(&format!("  {name}"), format!("{v:.6e}{detail}"));
    }
    for t in &s.tracking {
        row(&format!("  {}", t.output), format!("sum sq {:.4}, {} of {} nodes outside 1 SD", t.sum_of_squares, t.points_outside_one_sd, t.points));
    }
    row("average crank power", format!("{:.2} W", s.average_power_w));
    row("average cadence", format!("{:.2} rpm", s.average_cadence_rpm));
    if let Some(m) = &s.metabolics {
        row("metabolic rate", format!("{:.1} W ({:.2} W/kg, basal {:.1} W; {})", m.average_total_w, m.average_total_w_per_kg, m.basal_w, m.model));
        if let Some(e) = m.gross_efficiency {
            row("gross efficiency", format!("{:.1} % (mean crank power / mean metabolic rate)", 100.0 * e));
        }
    }
    row("max constraint violation", format!("{:.2e} ({})", s.max_violation, s.worst_constraint));
    let t = &r.solution.timing;
    row("solve time", format!("{:.2} s (last stage: evaluation {:.2} s, solver {:.2} s), {} cores", s.solve_time_s, t.evaluation_s(), t.solver_s, s.cores));
    for w in &s.warnings {
        row("warning", w.clone());
    }
}

/// `cadence run`.
pub fn run(study_path: &Path, out: Option<&Path>, data: Option<&Path>) -> ExitCode {
    let loaded = match load(study_path, data) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let dir = loaded.output_dir(out);
    if let Err(e) = writable(&dir) {
        eprintln!("error: {e}");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let _lock = match OutputLock::acquire(&dir) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    println!("cadence {} run {}", env!("CARGO_PKG_VERSION"), study_path.display());
    if matches!(loaded.study.task, study::Task::Inverse(_)) {
        return run_inverse(&loaded, &dir);
    }
    if matches!(loaded.study.task, study::Task::Gait(_)) {
        return run_gait(&loaded, &dir);
    }
    let r = match run::run(&loaded, &mut Printer) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let s = match write_case(&dir, &loaded, &r, None) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_SOLVE_FAILED);
        }
    };
    print_result(&s, &r);
    finish(&s.files, s.success, &s.status)
}

/// The files written, and the exit code of a run.
fn finish(files: &std::collections::BTreeMap<String, String>, success: bool, status: &str) -> ExitCode {
    println!();
    println!("Files written");
    for p in files.values() {
        println!("  {p}");
    }
    if success {
        ExitCode::SUCCESS
    } else {
        eprintln!("cadence: the solve did not converge ({status}); the files hold the last iterate");
        ExitCode::from(EXIT_SOLVE_FAILED)
    }
}

/// The results table of an inverse or gait run: the shared rows around the task's own (`rows`
/// prints those), then the files and the exit code.
fn print_and_finish(run: &summary::RunFields, rows: impl FnOnce(&dyn Fn(&str, String))) -> ExitCode {
    let row = |k: &str, v: String| println!("  {k:<32} {v}");
    println!();
    println!("Results");
    row("status", format!("{} - {}", run.status, run.status_message));
    row("iterations", run.iterations.to_string());
    row("objective", format!("{:.6e}", run.objective));
    for (name, v) in &run.term_groups {
        row(&format!("  {name}"), format!("{v:.6e}"));
    }
    rows(&row);
    row("max constraint violation", format!("{:.2e} ({})", run.max_violation, run.worst_constraint));
    row("solve time", format!("{:.2} s (evaluation {:.2} s, solver {:.2} s), {} cores", run.solve_time_s, run.timing.evaluation_s, run.timing.solver_s, run.cores));
    for w in &run.warnings {
        row("warning", w.clone());
    }
    finish(&run.files, run.success, &run.status)
}

/// `cadence run` of an inverse study.
fn run_inverse(loaded: &LoadedStudy, dir: &Path) -> ExitCode {
    let r = match run::run_inverse(loaded, &mut Printer) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let title = format!("Cadence: {}", loaded.path.display());
    let s = match summary::write_inverse_run(dir, loaded, &r, None, &["report.html"], |s| vec![crate::inverse_report::html(&title, s, &r)]) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_SOLVE_FAILED);
        }
    };
    print_and_finish(&s.run, |row| {
        let reserves: Vec<_> = s.actuators.iter().filter(|a| a.reserve).collect();
        if let Some(worst) = reserves.iter().max_by(|a, b| a.rms.total_cmp(&b.rms)) {
            row("largest reserve (RMS)", format!("{} {:.3} (peak {:.3}; all in summary.json)", worst.name, worst.rms, worst.peak));
        }
        row("max equilibrium error", format!("{:.2e}", s.max_equilibrium_error));
    })
}

/// `cadence run` of a gait study.
fn run_gait(loaded: &LoadedStudy, dir: &Path) -> ExitCode {
    let r = match run::run_gait(loaded, &mut Printer) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let title = format!("Cadence: {}", loaded.path.display());
    let s = match summary::write_gait_run(dir, loaded, &r, &["report.html"], |s| vec![crate::gait_report::html(&title, s, &r)]) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_SOLVE_FAILED);
        }
    };
    print_and_finish(&s.run, |row| {
        let g = &s.gait;
        row("duration", format!("{:.4} s", g.duration_s));
        row("average speed", format!("{:.4} m/s (centre of mass)", g.average_speed_m_s));
        row("stride length / time", format!("{:.4} m / {:.4} s", g.stride_length_m, g.stride_time_s));
        row("largest symmetry error", format!("{:.2e} ({})", g.max_symmetry_error, g.worst_symmetry_row));
        for f in &g.feet {
            row(&format!("peak vertical force {}", f.foot), format!("{:.1} N ({:.2} BW)", f.peak_vertical_force_n, f.peak_vertical_force_bw));
        }
        if let Some(st) = &g.steps {
            row("step length asymmetry", format!("{:.4} ({:.4} / {:.4} m)", st.step_length_asymmetry, st.step_length_m[0], st.step_length_m[1]));
            row("step time asymmetry", format!("{:.4} ({:.4} / {:.4} s)", st.step_time_asymmetry, st.step_time_s[0], st.step_time_s[1]));
        }
        if let (Some(m), Some(cot)) = (&g.metabolics, g.cost_of_transport_j_per_kg_m) {
            row("metabolic rate", format!("{:.1} W ({:.3} W/kg, {}, basal {:.1} W)", m.average_total_w, m.average_total_w_per_kg, m.probe, m.basal_w));
            row("cost of transport", format!("{cot:.3} J/(kg m)"));
        }
    })
}

/// What `cadence sweep` was asked to do.
pub struct SweepArgs<'a> {
    pub study: &'a Path,
    pub out: Option<&'a Path>,
    pub data: Option<&'a Path>,
    pub only: Option<&'a [String]>,
    pub resume: bool,
    pub jobs: usize,
    pub shard: Option<Shard>,
    /// `--merge`: results.csv and report.html from the case folders, nothing solved.
    pub merge: bool,
}

/// mm:ss (minutes beyond 59 stay minutes).
fn mm_ss(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    format!("{:02}:{:02}", s / 60, s % 60)
}

/// One line per finished case: `[k/n] case NAME: status, time, ETA mm:ss`, with the
/// iterations, objective and warm start between.
fn progress(f: &Finished) -> String {
    let what = match &f.error {
        Some(e) => format!("error: {e}"),
        None => format!(
            "{}, {:.2} s, {} iterations, objective {:.6e}, from {}",
            f.status,
            f.wall_s,
            f.iterations,
            f.objective,
            f.warm_start_from.as_deref().map(|p| format!("case {p}")).unwrap_or_else(|| "the guess".into())
        ),
    };
    format!("[{}/{}] case {}: {what}, ETA {}", f.done, f.total, f.name, mm_ss(f.eta_s))
}

/// `cadence sweep`: the cases of `[sweep]` (those of `--shard`, `--cases`), each into
/// `<out>/<case>/`, on `--jobs` workers, then (unsharded) results.csv and report.html in `<out>`
/// from every finished case folder. `--merge` only does the last part. Exit 0 only when every
/// case converged (with `--merge`: every case of the study is there and converged).
pub fn sweep(a: &SweepArgs) -> ExitCode {
    let base = match load(a.study, a.data) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let root = base.output_dir(a.out);
    let fail = |code: u8, e: String| {
        eprintln!("error: {e}");
        ExitCode::from(code)
    };
    if a.merge {
        if !root.is_dir() {
            return fail(EXIT_BAD_INPUT, format!("--merge: the output folder {} does not exist: run the sweep (or its shards) first", root.display()));
        }
        let _lock = match OutputLock::acquire(&root) {
            Ok(l) => l,
            Err(e) => return fail(EXIT_BAD_INPUT, e),
        };
        // Every case must parse: a bad study is bad input, as for a sweep.
        let merged = match sweep::merge(&base, &root) {
            Ok(m) => m,
            Err(e) => return fail(EXIT_BAD_INPUT, e),
        };
        println!("cadence {} sweep --merge {}: {}", env!("CARGO_PKG_VERSION"), a.study.display(), root.display());
        return match write_results(&base, &root, &merged, true) {
            Ok(true) => ExitCode::SUCCESS,
            Ok(false) => {
                eprintln!("cadence: not every case is there and converged (see results.csv)");
                ExitCode::from(EXIT_SOLVE_FAILED)
            }
            Err(e) => fail(EXIT_SOLVE_FAILED, e),
        };
    }
    // Every case must parse before anything is solved; the plan fixes every case's start.
    let plan = match sweep::plan(&base, a.shard) {
        Ok(p) => p,
        Err(e) => return fail(EXIT_BAD_INPUT, e),
    };
    if let Err(e) = sweep::exec::select(&plan, a.only) {
        return fail(EXIT_BAD_INPUT, e);
    }
    if let Err(e) = writable(&root) {
        return fail(EXIT_BAD_INPUT, e);
    }
    let lock = match a.shard {
        Some(s) => OutputLock::acquire_named(&root, &format!(".cadence.shard-{}-of-{}.lock", s.index, s.count)),
        None => OutputLock::acquire(&root),
    };
    let _lock = match lock {
        Ok(l) => l,
        Err(e) => return fail(EXIT_BAD_INPUT, e),
    };
    let of = match a.shard {
        Some(s) => format!("{} cases of {} (shard {s}: case k, from 0, when k mod {} = {})", plan.cases.len(), plan.study_cases, s.count, s.index - 1),
        None => format!("{} cases", plan.cases.len()),
    };
    let warm = match plan.warm_start {
        WarmStart::Neighbour => "each case from its nearest earlier neighbour's solution",
        WarmStart::None => "every case from the study's guess",
    };
    let jobs = if a.jobs == 1 { "1 job".to_string() } else { format!("{} jobs", a.jobs) };
    println!("cadence {} sweep {}: {of}, {jobs}, {} cores, {warm}", env!("CARGO_PKG_VERSION"), a.study.display(), cores());
    let write = |dir: &Path, l: &LoadedStudy, r: sweep::CaseRun, c: &CaseInfo| -> Result<sweep::Written, String> {
        match r {
            sweep::CaseRun::Cycling(r) => write_case(dir, l, r, Some(c)).map(|s| sweep::Written { status: s.status, success: s.success, iterations: s.iterations, objective: s.objective }),
            sweep::CaseRun::Inverse(r) => {
                let title = format!("Cadence: {}", c.name);
                summary::write_inverse_run(dir, l, r, Some(c), &["report.html"], |s| vec![crate::inverse_report::html(&title, s, r)])
                    .map(|s| sweep::Written { status: s.run.status, success: s.run.success, iterations: s.run.iterations, objective: s.run.objective })
            }
        }
    };
    let opts = sweep::Options { root: &root, jobs: a.jobs, only: a.only, resume: a.resume };
    let mut on_event = |e: sweep::exec::Event| {
        match e {
            sweep::exec::Event::Kept(name) => println!("case {name}: finished earlier with the same inputs (--resume): kept"),
            sweep::exec::Event::Finished(f) => println!("{}", progress(f)),
        }
        let _ = std::io::stdout().flush();
    };
    let outcome = match sweep::execute(&plan, &opts, &write, &mut on_event) {
        Ok(o) => o,
        Err(e) => return fail(EXIT_BAD_INPUT, e),
    };
    if let Some(s) = a.shard {
        println!();
        println!("shard {s} done; when every shard is, `cadence sweep --merge {} --out {}` writes results.csv and report.html", a.study.display(), root.display());
    } else if let Err(e) = sweep::merge(&base, &root).and_then(|m| write_results(&base, &root, &m, false)) {
        return fail(EXIT_SOLVE_FAILED, e);
    }
    if outcome.all_converged() {
        ExitCode::SUCCESS
    } else {
        eprintln!("cadence: not every case converged (see each case's summary.json)");
        ExitCode::from(EXIT_SOLVE_FAILED)
    }
}

/// results.csv and report.html of `root` from `merged` (every finished case folder of `base`'s
/// sweep), the table printed; `name_missing`: list the cases that are not there. Whether every
/// case is there and converged.
fn write_results(base: &LoadedStudy, root: &Path, merged: &sweep::Merged, name_missing: bool) -> Result<bool, String> {
    summary::write(&root.join("results.csv"), &merged.csv())?;
    // The report: the table, the missing cases, then every converged case's curves together,
    // read back from its folder.
    let mut body = crate::grid_map::maps_html(&merged.header, &merged.rows);
    body.push_str(&crate::grid_map::trends_html(&merged.header, &merged.rows));
    body.push_str(&crate::grid_map::published_html(&base.study.report.published, &merged.header, &merged.rows));
    let summaries: Vec<(String, serde_json::Value)> = merged.present.iter().map(|c| (c.name.clone(), c.summary.clone())).collect();
    let per_muscle = crate::grid_map::muscle_quantities_html(&summaries);
    body.push_str(&report::table(&merged.header, &merged.rows));
    if !merged.missing.is_empty() {
        body.push_str("<h2>Missing cases</h2><ul>");
        for (name, why) in &merged.missing {
            body.push_str(&format!("<li>{}: {}</li>", report::esc(name), report::esc(why)));
        }
        body.push_str("</ul>");
    }
    body.push_str(&per_muscle);
    let ok: Vec<&sweep::results::MergedCase> = merged.present.iter().filter(|c| c.summary["success"] == true).collect();
    // Cycling sweeps plot every case's curves together; an inverse case's are in its own report.
    let cycling = matches!(base.study.task, study::Task::Cycling(_));
    let mut read = vec![];
    for c in ok.iter().filter(|_| cycling) {
        let dir = root.join(&c.name);
        match sweep::read_outputs(&dir).and_then(|o| Ok((o, sweep::read_solution(&dir)?))) {
            Ok(((labels, rows), t)) => read.push((c.name.clone(), labels, rows, t)),
            Err(e) => body.push_str(&format!("<p>{}: not plotted: {}</p>", report::esc(&c.name), report::esc(&e))),
        }
    }
    if let Some(first) = ok.first().filter(|_| cycling) {
        // The plots' axes and names are the first converged case's problem (built, not solved).
        match run::build_problem(&first.study).and_then(|p| Ok((run::read_overlay(&first.study, &p)?, p))) {
            Ok((overlay, problem)) => {
                let curves: Vec<report::Curves> = read.iter().map(|(n, labels, rows, t)| report::Curves { name: n.clone(), labels, rows, trajectory: t }).collect();
                let overlay = report::overlay(base, &problem, overlay.as_ref());
                let overlay = overlay.as_ref().map(|(n, o, t)| report::Curves::of(n, o, t));
                body.push_str(&report::plots_html(&problem, &curves, overlay.as_ref()));
            }
            Err(e) => body.push_str(&format!("<p>no plots: {}</p>", report::esc(&e))),
        }
    }
    body.push_str("<p>Each case's own report.html, summary.json and trajectories are in its folder.</p>");
    summary::write(&root.join("report.html"), &report::page(&format!("Cadence sweep: {}", base.path.display()), &body))?;
    println!();
    println!("{}", merged.header.join("  "));
    for r in &merged.rows {
        println!("{}", r.join("  "));
    }
    println!();
    if name_missing && !merged.missing.is_empty() {
        println!("Missing ({} of {} cases):", merged.missing.len(), merged.missing.len() + merged.present.len());
        for (name, why) in &merged.missing {
            println!("  {name}: {why}");
        }
        println!();
    }
    println!("Files written: {} and {} ({} of {} cases)", root.join("results.csv").display(), root.join("report.html").display(), merged.present.len(), merged.present.len() + merged.missing.len());
    Ok(merged.all_converged())
}
