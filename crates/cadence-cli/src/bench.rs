//! `cadence bench`: solve the built-in demo (the settings of examples/cycling.toml) at the
//! requested mesh and at a baseline mesh in the same run, and report where the time goes.

use crate::run;
use cadence_studies::study::run::{build, status_name};
use cadence_studies::study::summary::{cores, TimingJson};
use cadence_studies::study::{self, LoadedStudy};
use cadence_nlp::Iteration;
use cadence_ocp::{ProblemSize, Scheme};
use serde::Serialize;
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

/// The demo study, compiled in so that `cadence bench` needs no file.
pub const DEMO: &str = include_str!("../../../examples/cycling.toml");
pub const DEMO_NAME: &str = "examples/cycling.toml (built in)";

pub fn demo_study() -> Result<LoadedStudy, String> {
    study::parse(DEMO, Path::new(DEMO_NAME), None).map_err(|e| e.to_string())
}

pub struct BenchArgs {
    pub nodes: Option<usize>,
    pub baseline_nodes: usize,
    pub scheme: Option<Scheme>,
    pub repeat: usize,
    pub max_iter: Option<usize>,
    pub json: bool,
}

#[derive(Serialize, Clone)]
struct RunResult {
    status: String,
    success: bool,
    iterations: usize,
    build_s: f64,
    timing: TimingJson,
    per_iteration_s: f64,
    objective: f64,
    max_violation: f64,
}

#[derive(Serialize)]
struct Case {
    label: String,
    nodes: usize,
    scheme: String,
    size: ProblemSize,
    runs: Vec<RunResult>,
    /// The run with the smallest solve time.
    best: RunResult,
    median_solve_s: f64,
}

#[derive(Serialize)]
struct Ratios {
    nodes: f64,
    variables: f64,
    solve_time: f64,
    iterations: f64,
    time_per_iteration: f64,
    /// Time per iteration ratio divided by the nodes ratio: 1 means linear scaling.
    time_per_iteration_per_node: f64,
}

#[derive(Serialize)]
struct Report {
    cadence_version: &'static str,
    study: &'static str,
    cores: usize,
    solver_backend: String,
    repeat: usize,
    max_iter: usize,
    cases: Vec<Case>,
    /// demo / baseline.
    ratios: Option<Ratios>,
}

fn solve_case(study: &LoadedStudy, label: &str, repeat: usize, quiet_progress: bool) -> Result<Case, String> {
    let mut runs = vec![];
    let mut size = ProblemSize::default();
    for k in 0..repeat {
        let t0 = Instant::now();
        let (_cp, tr) = build(study)?;
        let build_s = t0.elapsed().as_secs_f64();
        size = tr.size();
        if !quiet_progress {
            eprint!("  {label}: {} nodes, {}, run {}/{} ... ", study.study.mesh.nodes, study.study.mesh.scheme.name(), k + 1, repeat);
            let _ = std::io::stderr().flush();
        }
        let sol = tr.solve(&study.study.solver, &mut |_: &Iteration| true);
        let r = RunResult {
            status: status_name(&sol.status),
            success: sol.status.is_success(),
            iterations: sol.iterations,
            build_s,
            timing: (&sol.timing).into(),
            per_iteration_s: sol.timing.total_s / sol.iterations.max(1) as f64,
            objective: sol.objective,
            max_violation: sol.max_violation,
        };
        if !quiet_progress {
            eprintln!("{}, {} iterations, {:.2} s", r.status, r.iterations, r.timing.total_s);
        }
        runs.push(r);
    }
    let best = runs.iter().min_by(|a, b| a.timing.total_s.total_cmp(&b.timing.total_s)).cloned().ok_or("no run")?;
    let mut times: Vec<f64> = runs.iter().map(|r| r.timing.total_s).collect();
    times.sort_by(f64::total_cmp);
    let median_solve_s = times[times.len() / 2];
    Ok(Case {
        label: label.into(),
        nodes: study.study.mesh.nodes,
        scheme: study.study.mesh.scheme.name().into(),
        size,
        runs,
        best,
        median_solve_s,
    })
}

pub fn bench(args: &BenchArgs) -> ExitCode {
    let mut demo = match demo_study() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: the built-in demo study is invalid: {e}");
            return ExitCode::from(3);
        }
    };
    if let Some(n) = args.nodes {
        demo.study.mesh.nodes = n;
    }
    if let Some(s) = args.scheme {
        demo.study.mesh.scheme = s;
    }
    if let Some(m) = args.max_iter {
        demo.study.solver.max_iter = m;
    }
    let mut baseline = demo.clone();
    baseline.study.mesh.nodes = args.baseline_nodes;
    for (what, n) in [("--nodes", demo.study.mesh.nodes), ("--baseline-nodes", baseline.study.mesh.nodes)] {
        if !(study::NODES_MIN..=study::NODES_MAX).contains(&n) && !(what == "--baseline-nodes" && n == 0) {
            eprintln!("error: {what} {n} is out of range: expected an integer in [{}, {}]", study::NODES_MIN, study::NODES_MAX);
            return ExitCode::from(run::EXIT_BAD_INPUT);
        }
    }
    if !args.json {
        println!(
            "cadence {} bench: {} on {} cores, solver {}, best of {} run(s)",
            env!("CARGO_PKG_VERSION"),
            DEMO_NAME,
            cores(),
            format!("{:?}", demo.study.solver.backend).to_lowercase(),
            args.repeat
        );
    }
    let mut cases = vec![];
    if args.baseline_nodes > 0 {
        match solve_case(&baseline, "baseline", args.repeat, false) {
            Ok(c) => cases.push(c),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(run::EXIT_BAD_INPUT);
            }
        }
    }
    match solve_case(&demo, "demo", args.repeat, false) {
        Ok(c) => cases.push(c),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(run::EXIT_BAD_INPUT);
        }
    }
    let ratios = if cases.len() == 2 {
        let (b, d) = (&cases[0], &cases[1]);
        let r = |x: f64, y: f64| if y > 0.0 { x / y } else { f64::NAN };
        let nodes = r(d.nodes as f64, b.nodes as f64);
        let tpi = r(d.best.per_iteration_s, b.best.per_iteration_s);
        Some(Ratios {
            nodes,
            variables: r(d.size.variables as f64, b.size.variables as f64),
            solve_time: r(d.best.timing.total_s, b.best.timing.total_s),
            iterations: r(d.best.iterations as f64, b.best.iterations as f64),
            time_per_iteration: tpi,
            time_per_iteration_per_node: tpi / nodes,
        })
    } else {
        None
    };
    let report = Report {
        cadence_version: env!("CARGO_PKG_VERSION"),
        study: DEMO_NAME,
        cores: cores(),
        solver_backend: format!("{:?}", demo.study.solver.backend).to_lowercase(),
        repeat: args.repeat,
        max_iter: demo.study.solver.max_iter,
        cases,
        ratios,
    };
    if args.json {
        match serde_json::to_string_pretty(&report) {
            Ok(s) => println!("{s}"),
            Err(e) => {
                eprintln!("error: cannot encode the report: {e}");
                return ExitCode::from(3);
            }
        }
    } else {
        print_table(&report);
    }
    ExitCode::SUCCESS
}

fn print_table(r: &Report) {
    let cols: Vec<&Case> = r.cases.iter().collect();
    println!();
    let line = |name: &str, vals: Vec<String>| {
        let mut s = format!("  {name:<34}");
        for v in vals {
            s.push_str(&format!("{v:>16}"));
        }
        println!("{s}");
    };
    line("", cols.iter().map(|c| c.label.clone()).collect());
    line("nodes", cols.iter().map(|c| c.nodes.to_string()).collect());
    line("scheme", cols.iter().map(|c| c.scheme.clone()).collect());
    line("variables", cols.iter().map(|c| c.size.variables.to_string()).collect());
    line("constraints", cols.iter().map(|c| c.size.constraints.to_string()).collect());
    line("Jacobian nonzeros", cols.iter().map(|c| c.size.jacobian_nonzeros.to_string()).collect());
    line("Hessian nonzeros", cols.iter().map(|c| c.size.hessian_nonzeros.to_string()).collect());
    line("status", cols.iter().map(|c| c.best.status.clone()).collect());
    line("iterations", cols.iter().map(|c| c.best.iterations.to_string()).collect());
    line("build + transcription (s)", cols.iter().map(|c| format!("{:.3}", c.best.build_s)).collect());
    line("solve time, best (s)", cols.iter().map(|c| format!("{:.3}", c.best.timing.total_s)).collect());
    if r.repeat > 1 {
        line("solve time, median (s)", cols.iter().map(|c| format!("{:.3}", c.median_solve_s)).collect());
    }
    line("time per iteration (ms)", cols.iter().map(|c| format!("{:.2}", 1e3 * c.best.per_iteration_s)).collect());
    line("function + derivative evaluation (s)", cols.iter().map(|c| format!("{:.3}", c.best.timing.evaluation_s)).collect());
    let t = |f: fn(&TimingJson) -> f64| cols.iter().map(|c| format!("{:.3}", f(&c.best.timing))).collect::<Vec<_>>();
    line("  objective", t(|t| t.objective_s));
    line("  gradient", t(|t| t.gradient_s));
    line("  constraints", t(|t| t.constraints_s));
    line("  Jacobian", t(|t| t.jacobian_s));
    line("  Hessian", t(|t| t.hessian_s));
    line("  setup (bounds, sparsity)", t(|t| t.setup_s));
    line("solver: linear algebra and rest (s)", t(|t| t.solver_s));
    line(
        "evaluation share of solve time",
        cols.iter()
            .map(|c| format!("{:.1} %", 100.0 * c.best.timing.evaluation_s / c.best.timing.total_s.max(1e-12)))
            .collect(),
    );
    line(
        "per iteration: evaluation (ms)",
        cols.iter().map(|c| format!("{:.2}", 1e3 * c.best.timing.evaluation_s / c.best.iterations.max(1) as f64)).collect(),
    );
    line(
        "per iteration: solver (ms)",
        cols.iter().map(|c| format!("{:.2}", 1e3 * c.best.timing.solver_s / c.best.iterations.max(1) as f64)).collect(),
    );
    if let Some(q) = &r.ratios {
        println!();
        println!("  demo / baseline, measured in this run:");
        println!("    nodes {:.2}x, variables {:.2}x", q.nodes, q.variables);
        println!(
            "    solve time {:.2}x, iterations {:.2}x, time per iteration {:.2}x ({:.2}x per node ratio; 1 = linear in nodes)",
            q.solve_time, q.iterations, q.time_per_iteration, q.time_per_iteration_per_node
        );
    }
    let failed: Vec<&str> = r.cases.iter().filter(|c| !c.best.success).map(|c| c.label.as_str()).collect();
    if !failed.is_empty() {
        println!();
        println!("  note: not converged: {} (times are for the iterations that ran)", failed.join(", "));
    }
}

/// `cadence bench model <file.osim> [--repeat K]`: time reading an OpenSim model (XML parse to
/// `Multibody`, then to the full `Model` with muscles, paths and forces), best and median of K
/// runs, next to the time to read the file's bytes measured in the same run.
pub fn bench_model(path: &std::path::Path, repeat: usize) -> std::process::ExitCode {
    use std::time::Instant;
    let repeat = repeat.max(1);
    let (mut io, mut read, mut full) = (vec![], vec![], vec![]);
    for _ in 0..repeat {
        let t = Instant::now();
        if let Err(e) = std::fs::read(path) {
            eprintln!("error: {}: {e}", path.display());
            return std::process::ExitCode::from(2);
        }
        io.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let m = match cadence_osim::read_osim(path, &cadence_osim::ReadOptions::default()) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("error: {e}");
                return std::process::ExitCode::from(2);
            }
        };
        read.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        if let Err(e) = m.to_model() {
            eprintln!("error: {e}");
            return std::process::ExitCode::from(2);
        }
        full.push(read.last().unwrap() + t.elapsed().as_secs_f64());
    }
    let stats = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        (v[0] * 1e3, v[v.len() / 2] * 1e3)
    };
    let (io_b, io_m) = stats(&mut io);
    let (r_b, r_m) = stats(&mut read);
    let (f_b, f_m) = stats(&mut full);
    println!("cadence {} bench model {} ({} runs, {} cores)", env!("CARGO_PKG_VERSION"), path.display(), repeat, cores());
    println!("  {:<40} {:>10} {:>10}", "", "best (ms)", "median (ms)");
    println!("  {:<40} {:>10.3} {:>10.3}", "read the file's bytes (baseline)", io_b, io_m);
    println!("  {:<40} {:>10.3} {:>10.3}", "parse .osim into the multibody tree", r_b, r_m);
    println!("  {:<40} {:>10.3} {:>10.3}", "... plus muscles, paths, forces (Model)", f_b, f_m);
    println!("  full load / file read: {:.1}x", f_m / io_m.max(1e-9));
    std::process::ExitCode::SUCCESS
}

/// `cadence bench study <study.toml> [--data DIR] [--nodes N,N,...] [--json]`: run a study file's
/// solver schedule (at each mesh size of `--nodes`, default the study's) and print, per stage,
/// iterations, time and where it went.
pub fn bench_study(path: &Path, data: Option<&Path>, nodes: &[usize], json: bool) -> ExitCode {
    let base = match study::load(path, data) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(run::EXIT_BAD_INPUT);
        }
    };
    let sizes: Vec<usize> = if nodes.is_empty() { vec![base.study.mesh.nodes] } else { nodes.to_vec() };
    if let Some(&n) = sizes.iter().find(|&&n| !(study::NODES_MIN..=study::NODES_MAX).contains(&n)) {
        eprintln!("error: --nodes {n} is out of range: expected integers in [{}, {}]", study::NODES_MIN, study::NODES_MAX);
        return ExitCode::from(run::EXIT_BAD_INPUT);
    }
    #[derive(Serialize)]
    struct Row {
        nodes: usize,
        variables: usize,
        stages: Vec<cadence_studies::study::run::StageSummary>,
        success: bool,
    }
    let mut rows = vec![];
    if !json {
        println!("cadence {} bench study {} ({} cores)", env!("CARGO_PKG_VERSION"), path.display(), cores());
        println!(
            "{:>6} {:>9}  {:<26} {:<14} {:>6} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8}",
            "nodes", "variables", "stage", "status", "iter", "time_s", "eval_s", "hessian_s", "jacobian_s", "solver_s", "ms/iter"
        );
    }
    for &n in &sizes {
        let mut l = base.clone();
        l.study.mesh.nodes = n;
        if l.study.mesh.warm_start_nodes.is_some_and(|w| w >= n) {
            l.study.mesh.warm_start_nodes = None;
        }
        // Every task kind's runner; the bench reads only the solve's size, stages and status.
        use cadence_studies::study::{run as runner, Task};
        let quiet = &mut runner::Quiet;
        let solved = match &l.study.task {
            Task::Cycling(_) => runner::run(&l, quiet).map(|r| (r.solution, r.stages)),
            Task::Inverse(_) => runner::run_inverse(&l, quiet).map(|r| (r.solution, r.stages)),
            Task::Gait(_) => runner::run_gait(&l, quiet).map(|r| (r.solution, r.stages)),
        };
        let (solution, stages) = match solved {
            Ok(r) => r,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(run::EXIT_BAD_INPUT);
            }
        };
        let row = Row { nodes: n, variables: solution.size.variables, stages, success: solution.status.is_success() };
        if !json {
            for st in &row.stages {
                let t = &st.timing;
                println!(
                    "{:>6} {:>9}  {:<26} {:<14} {:>6} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>8.1}",
                    n,
                    row.variables,
                    format!("{} ({} nodes), {}", st.mesh, st.nodes, st.hessian),
                    st.status,
                    st.iterations,
                    t.total_s,
                    t.evaluation_s,
                    t.hessian_s,
                    t.jacobian_s,
                    t.solver_s,
                    1e3 * t.total_s / st.iterations.max(1) as f64
                );
            }
            let _ = std::io::stdout().flush();
        }
        rows.push(row);
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&rows).unwrap_or_default());
    }
    if rows.iter().all(|r| r.success) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(run::EXIT_SOLVE_FAILED)
    }
}
