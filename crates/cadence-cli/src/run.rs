//! `cadence run <study.toml>` and `cadence sweep <study.toml>`: the library runs the study;
//! this module prints its progress and results and writes the report.

use crate::report;
use cadence_nlp::Iteration;
use cadence_studies::study::run::{self, Observer, RunResult, Setup, StageSummary};
use cadence_studies::study::summary::{self, cores, group_terms, OutputLock, Summary};
use cadence_studies::study::{self, sweep, LoadedStudy};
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

/// Prints the run's header and one line per iteration (`quiet`: one line per stage only).
struct Printer {
    quiet: bool,
}

impl Observer for Printer {
    fn setup(&mut self, s: &Setup) {
        if self.quiet {
            return;
        }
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
        if self.quiet {
            return;
        }
        println!();
        println!("{label}");
        println!("{}", progress_header());
    }
    fn iteration(&mut self, it: &Iteration) {
        if !self.quiet {
            println!("{}", progress_line(it));
            let _ = std::io::stdout().flush();
        }
    }
    fn stage_end(&mut self, st: &StageSummary) {
        let indent = if self.quiet { "    " } else { "  " };
        println!("{indent}{} ({} nodes): {} after {} iterations, {:.2} s, objective {:.6e}", st.mesh, st.nodes, st.status, st.iterations, st.solve_time_s, st.objective);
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
fn write_case(dir: &Path, study: &LoadedStudy, r: &RunResult, case: Option<&str>) -> Result<Summary, String> {
    let overlay = report::overlay(study, r);
    let title = format!("Cadence: {}", case.map(str::to_string).unwrap_or_else(|| study.path.display().to_string()));
    // The summary's own numbers go into the report.
    summary::write_run(dir, study, r, case, &["report.html"], |s| {
        vec![report::page(&title, &(report::summary_html(s) + &report::plots_html(&r.problem, &[(String::from("Cadence"), r)], overlay.as_ref())))]
    })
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
        row("gross efficiency", format!("{:.1} % (mean crank power / mean metabolic rate)", 100.0 * m.gross_efficiency));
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
    let r = match run::run(&loaded, &mut Printer { quiet: false }) {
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
    println!();
    println!("Files written");
    for p in s.files.values() {
        println!("  {p}");
    }
    if s.success {
        ExitCode::SUCCESS
    } else {
        eprintln!("cadence: the solve did not converge ({}); the files hold the last iterate", s.status);
        ExitCode::from(EXIT_SOLVE_FAILED)
    }
}

/// `cadence sweep`: every case of `[sweep]`, each into `<out>/<case>/`, then results.csv and
/// report.html in `<out>`. Exit 0 only when every case converged.
pub fn sweep(study_path: &Path, out: Option<&Path>, data: Option<&Path>, only: Option<&[String]>, resume: bool) -> ExitCode {
    let base = match load(study_path, data) {
        Ok(l) => l,
        Err(code) => return code,
    };
    // Every case must parse before anything is solved.
    let cases = match sweep::cases(&base, only) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let root = base.output_dir(out);
    if let Err(e) = writable(&root) {
        eprintln!("error: {e}");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    // A finished case's summary.json, if its inputs are those of this run.
    let finished = |name: &str, l: &LoadedStudy| -> Option<serde_json::Value> {
        let text = std::fs::read_to_string(root.join(name).join("summary.json")).ok()?;
        let v: serde_json::Value = serde_json::from_str(&text).ok()?;
        (v["inputs_hash"].as_str() == Some(summary::inputs_hash(l).as_str())).then_some(v)
    };
    let (cases, skipped): (Vec<_>, Vec<_>) = cases.into_iter().partition(|(name, l)| !(resume && finished(name, l).is_some()));
    for (name, _) in &skipped {
        println!("case {name}: finished earlier with the same inputs (--resume): kept");
    }
    let _lock = match OutputLock::acquire(&root) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    println!("cadence {} sweep {}: {} cases, {} cores", env!("CARGO_PKG_VERSION"), study_path.display(), cases.len(), cores());
    let mut summaries: Vec<Result<Summary, String>> = vec![];
    let results = sweep::run_cases(&cases, &mut Printer { quiet: true }, |name, l, r| {
        let s = match r {
            Ok(r) => write_case(&root.join(name), l, r, Some(name)),
            Err(e) => Err(e.clone()),
        };
        match &s {
            Ok(s) => println!("case {name}: {} after {} iterations, {:.2} s: objective {:.6}, within 1 SD everywhere: {}", s.status, s.iterations, s.solve_time_s, s.objective, s.all_within_one_sd),
            Err(e) => println!("case {name}: error: {e}"),
        }
        summaries.push(s);
    });
    // results.csv covers every finished case: those run now, and (with --cases) the others' summary.json
    // from an earlier run into the same folder.
    let mut done: Vec<(String, Result<serde_json::Value, String>)> = vec![];
    for c in &base.study.sweep.cases {
        if let Some(k) = cases.iter().position(|(n, _)| n == &c.name) {
            let v = summaries[k].as_ref().map_err(|e| e.clone()).and_then(|s| serde_json::to_value(s).map_err(|e| e.to_string()));
            done.push((c.name.clone(), v));
        } else if let Some((_, l)) = skipped.iter().find(|(n, _)| n == &c.name) {
            if let Some(v) = finished(&c.name, l) {
                done.push((c.name.clone(), Ok(v)));
            }
        } else if let Ok(text) = std::fs::read_to_string(root.join(&c.name).join("summary.json")) {
            if let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) {
                done.push((c.name.clone(), Ok(v)));
            }
        }
    }
    let table = results_table(&base, &done);
    let mut text = table.0.join(",") + "\n";
    for r in &table.1 {
        text.push_str(&(r.join(",") + "\n"));
    }
    if let Err(e) = summary::write(&root.join("results.csv"), &text) {
        eprintln!("error: {e}");
        return ExitCode::from(EXIT_SOLVE_FAILED);
    }
    // The report: the table, then every case's curves together.
    let mut body = report::table(&table.0, &table.1);
    let ok: Vec<(String, &RunResult)> = cases.iter().zip(&results).filter_map(|((n, _), r)| r.as_ref().ok().map(|r| (n.clone(), r))).collect();
    if let Some((_, first)) = ok.first() {
        let overlay = report::overlay(&base, first);
        body.push_str(&report::plots_html(&first.problem, &ok, overlay.as_ref()));
    }
    body.push_str("<p>Each case's own report.html, summary.json and trajectories are in its folder.</p>");
    if let Err(e) = summary::write(&root.join("report.html"), &report::page(&format!("Cadence sweep: {}", study_path.display()), &body)) {
        eprintln!("error: {e}");
        return ExitCode::from(EXIT_SOLVE_FAILED);
    }
    println!();
    println!("{}", table.0.join("  "));
    for r in &table.1 {
        println!("{}", r.join("  "));
    }
    println!();
    println!("Files written: {} and {}", root.join("results.csv").display(), root.join("report.html").display());
    if summaries.iter().all(|s| s.as_ref().is_ok_and(|s| s.success)) && skipped.iter().all(|(n, l)| finished(n, l).is_some_and(|v| v["success"] == true)) {
        ExitCode::SUCCESS
    } else {
        eprintln!("cadence: not every case converged (see results.csv)");
        ExitCode::from(EXIT_SOLVE_FAILED)
    }
}

/// `results.csv`: one row per case (its summary.json as written): its name, nodes, the keys it
/// sets, then what it gave.
fn results_table(base: &LoadedStudy, rows_in: &[(String, Result<serde_json::Value, String>)]) -> (Vec<String>, Vec<Vec<String>>) {
    // The swept keys (other than mesh.nodes, which has its own column), in order of first use.
    let mut keys: Vec<String> = vec![];
    for c in &base.study.sweep.cases {
        for (k, _) in sweep::case_settings(c) {
            if k != "mesh.nodes" && !keys.contains(&k) {
                keys.push(k);
            }
        }
    }
    // Term groups over every case, in order of first appearance.
    let mut groups: Vec<String> = vec![];
    for (_, s) in rows_in {
        if let Ok(s) = s {
            for g in s["term_groups"].as_object().into_iter().flat_map(|m| m.keys()) {
                if !groups.contains(g) {
                    groups.push(g.clone());
                }
            }
        }
    }
    let mut header: Vec<String> = vec!["case".into(), "nodes".into()];
    header.extend(keys.iter().cloned());
    header.extend(["status", "iterations", "objective"].map(String::from));
    header.extend(groups.iter().map(|g| format!("{g}_term")));
    header.extend(["within_1sd", "average_power_w", "average_cadence_rpm", "solve_time_s", "max_violation"].map(String::from));
    let num = |v: &serde_json::Value, digits: usize| v.as_f64().map(|x| format!("{x:.digits$}")).unwrap_or_default();
    let mut rows = vec![];
    for (name, s) in rows_in {
        let set = base.study.sweep.cases.iter().find(|c| &c.name == name).map(sweep::case_settings).unwrap_or_default();
        let nodes = set.iter().find(|(k, _)| k == "mesh.nodes").map(|(_, v)| v.clone()).unwrap_or_else(|| base.study.mesh.nodes.to_string());
        let mut row = vec![name.clone(), nodes];
        for k in &keys {
            row.push(set.iter().find(|(kk, _)| kk == k).map(|(_, v)| v.clone()).unwrap_or_default());
        }
        match s {
            Ok(s) => {
                row.extend([s["status"].as_str().unwrap_or("").to_string(), s["iterations"].to_string(), num(&s["objective"], 6)]);
                row.extend(groups.iter().map(|g| num(&s["term_groups"][g], 6)));
                // Empty when the case tracks nothing.
                let tracks = s["tracking"].as_array().is_some_and(|t| !t.is_empty());
                row.push(if tracks { s["all_within_one_sd"].to_string() } else { String::new() });
                row.extend([num(&s["average_power_w"], 3), num(&s["average_cadence_rpm"], 3), num(&s["solve_time_s"], 3)]);
                row.push(s["max_violation"].as_f64().map(|x| format!("{x:.2e}")).unwrap_or_default());
            }
            Err(e) => {
                // A CSV cell: no commas or line breaks.
                row.push(format!("error: {}", e.replace([',', '\n'], ";")));
                row.resize(header.len(), String::new());
            }
        }
        rows.push(row);
    }
    (header, rows)
}
