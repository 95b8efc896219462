//! `cadence`: run a study file or its sweep (`cadence run`, `cadence sweep`), benchmark the
//! built-in demo (`cadence bench`), summarise an OpenSim model (`cadence inspect`) or evaluate
//! it at a pose (`cadence eval`). The studies themselves are `cadence_studies::study`; this
//! binary parses, prints and writes.

mod bench;
mod eval;
mod inspect;
mod gait_report;
mod inverse_report;
mod grid_map;
mod report;
mod run;

use cadence_ocp::Scheme;
use std::path::PathBuf;
use std::process::ExitCode;

// Derivative passes allocate many small vectors; mimalloc serves them faster than glibc's malloc.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

const USAGE: &str = "\
cadence - musculoskeletal optimal control by direct collocation

Usage:
  cadence run <study.toml> [--out DIR] [--data DIR]
  cadence sweep <study.toml> [--out DIR] [--data DIR] [--jobs N] [--shard I/N]
                [--cases A,B,...] [--resume]
  cadence sweep --merge <study.toml> [--out DIR] [--data DIR]
  cadence bench [--nodes N] [--baseline-nodes N] [--scheme S] [--repeat K] [--max-iter N] [--json]
  cadence bench study <study.toml> [--data DIR] [--nodes N,N,...] [--json]
  cadence inspect <model.osim> [--strict]
  cadence eval <model.osim> [--pose FILE.sto|default] [--time T] [--activation A]
               [--wrap geodesic|opensim] [--round-like-opensim4] [--out FILE.csv]
  cadence help | --help | -h
  cadence --version

Commands:
  run     Solve the study file and write states.sto, controls.sto, outputs.csv,
          iterations.csv, report.html and summary.json into its output folder: --out
          DIR (relative to the working directory) if given, else [output] dir or
          out/<study file stem>, relative to the study file's folder. The study file
          format is described in docs/study-file.md; examples/cycling.toml is the demo
          (the built-in bicycle rider). A study's paths that start with $data/ are read
          from --data DIR (examples/park2022/tracking.toml: --data
          ../shared/data/park2020).
  sweep   Run every case of a study's [[sweep.cases]] and [sweep.grid] (each the study
          with some keys changed) into <out>/<case>/, then write results.csv and
          report.html (table of all cases, their curves overlaid) into <out>. One line
          per finished case: [k/n] case NAME: status, time, ..., ETA mm:ss.
          --jobs N (default 1) runs N cases at a time. Each case starts from the
          solution of its nearest earlier case (fixed from the case list, so results
          do not depend on --jobs; [sweep] warm_start = \"none\" starts every case from
          the study's guess); a case waits for that case to finish.
          --resume skips the cases already finished in <out> with the same inputs (a
          case is finished when its summary.json is written, last; its solution is
          read back to start the cases that follow from it). --cases runs only the
          named cases. --shard I/N runs only case k (counted from 0) with
          k mod N = I - 1, warm starts chosen within the shard, and writes no
          results.csv: `sweep --merge` writes results.csv and report.html from the
          case folders present (nothing solved) and names the missing cases. Slurm
          job arrays: docs/sweeps.md.
  bench study <study.toml> [--data DIR] [--nodes N,N,...] [--json]
          Run a study file's solver schedule at each mesh size of --nodes (default:
          the study's) and print, per stage, iterations, time, the split between
          evaluation (Hessian, Jacobian) and the solver, and the time per iteration.
          Any task kind: cycling, inverse or gait.
  bench model <file.osim> [--repeat K]
          Time loading an OpenSim model (best and median of K runs, default 20).
  bench   Solve the built-in demo (the settings of examples/cycling.toml) at --nodes
          (default: the demo's 25) and at --baseline-nodes (default 13; 0 skips it), and
          print solve time, iterations, the split between function/derivative evaluation
          and the solver's linear algebra, per-iteration times and the ratios between
          the two mesh sizes. --scheme backward-euler | trapezoidal | hermite-simpson,
          --repeat K solves each case K times (best time reported), --max-iter N caps
          the iterations, --json prints the report as JSON.
  inspect Read an OpenSim model (.osim, 3.x or 4.x) and print what Cadence makes of it:
          bodies, joints, coordinates, muscles, other forces, constraints, probes, and
          what is unsupported, ignored or warned about, with line numbers. --strict
          makes any unsupported element an error (exit 2).
  eval    Evaluate an OpenSim model at one pose and print a CSV table (or write it to
          --out): per muscle its length, lengthening speed, moment arms, tendon, fibre,
          active and passive fibre force at --activation (default 0.5, tendon at
          equilibrium); per coordinate the inverse-dynamics force and the force of each
          force element; per body its origin in ground. --pose default (the default):
          default coordinate values, zero speeds; --pose FILE: a .sto/.mot of
          coordinates (degrees converted), read at --time (default: its first row;
          linear between rows). --wrap opensim: OpenSim 4.6's wrapping approximations
          instead of the geodesic. --round-like-opensim4: a 3.x file's joint frames and
          inertias rounded to 6 digits, as OpenSim 4.x reads them. Columns: docs/eval.md.

Exit codes:
  0  success (the solve converged)
  1  the solve did not converge (files are written from the last iterate)
  2  bad input: command line, study file, or a problem that cannot be set up
  3  internal error
";

fn usage_error(msg: &str) -> ExitCode {
    eprintln!("error: {msg}\n\nRun `cadence --help` for usage.");
    ExitCode::from(run::EXIT_BAD_INPUT)
}

/// The value following a flag.
fn value<'a>(it: &mut impl Iterator<Item = &'a String>, flag: &str) -> Result<&'a String, String> {
    it.next().ok_or_else(|| format!("{flag} needs a value"))
}

fn number(v: &str, flag: &str, min: usize) -> Result<usize, String> {
    match v.parse::<usize>() {
        Ok(n) if n >= min => Ok(n),
        _ => Err(format!("{flag} expects an integer >= {min}, got `{v}`")),
    }
}

/// `run` and `sweep`: a study file, `--out DIR`, `--data DIR`.
fn cmd_run(args: &[String], sweep: bool) -> ExitCode {
    let cmd = if sweep { "sweep" } else { "run" };
    let mut study: Option<PathBuf> = None;
    let mut out: Option<PathBuf> = None;
    let mut data: Option<PathBuf> = None;
    let mut only: Option<Vec<String>> = None;
    let mut resume = false;
    let mut merge = false;
    let mut jobs = 1;
    let mut shard: Option<run::Shard> = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "-h" | "--help" => {
                print!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            "--out" | "-o" => match value(&mut it, "--out") {
                Ok(v) => out = Some(PathBuf::from(v)),
                Err(e) => return usage_error(&e),
            },
            "--data" => match value(&mut it, "--data") {
                Ok(v) => data = Some(PathBuf::from(v)),
                Err(e) => return usage_error(&e),
            },
            "--resume" if sweep => resume = true,
            "--merge" if sweep => merge = true,
            "--jobs" | "-j" if sweep => match value(&mut it, "--jobs").and_then(|v| number(v, "--jobs", 1)) {
                Ok(n) => jobs = n,
                Err(e) => return usage_error(&e),
            },
            "--shard" if sweep => match value(&mut it, "--shard").and_then(|v| run::Shard::parse(v)) {
                Ok(s) => shard = Some(s),
                Err(e) => return usage_error(&e),
            },
            "--cases" if sweep => match value(&mut it, "--cases") {
                Ok(v) => only = Some(v.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect()),
                Err(e) => return usage_error(&e),
            },
            s if s.starts_with("--out=") => out = Some(PathBuf::from(&s["--out=".len()..])),
            s if s.starts_with("--data=") => data = Some(PathBuf::from(&s["--data=".len()..])),
            s if s.starts_with('-') && s.len() > 1 => return usage_error(&format!("unknown option `{s}` for `cadence {cmd}`")),
            s => {
                if study.is_some() {
                    return usage_error(&format!("unexpected argument `{s}`: `cadence {cmd}` takes one study file"));
                }
                study = Some(PathBuf::from(s));
            }
        }
    }
    let Some(p) = study else {
        return usage_error(&format!("`cadence {cmd}` needs a study file: cadence {cmd} <study.toml> [--out DIR] [--data DIR]"));
    };
    if let Some(d) = &data {
        if !d.is_dir() {
            eprintln!("error: --data {}: no such folder", d.display());
            return ExitCode::from(run::EXIT_BAD_INPUT);
        }
    }
    if merge && (shard.is_some() || only.is_some() || resume || jobs != 1) {
        return usage_error("--merge solves nothing: it takes only the study file, --out and --data");
    }
    if sweep {
        run::sweep(&run::SweepArgs { study: &p, out: out.as_deref(), data: data.as_deref(), only: only.as_deref(), resume, jobs, shard, merge })
    } else {
        run::run(&p, out.as_deref(), data.as_deref())
    }
}

fn cmd_bench(args: &[String]) -> ExitCode {
    if args.first().map(String::as_str) == Some("study") {
        // `cadence bench study <study.toml> [--data DIR] [--nodes N,N,...] [--json]`
        let (mut file, mut data, mut nodes, mut json) = (None, None, vec![], false);
        let mut it = args[1..].iter();
        while let Some(a) = it.next() {
            match a.as_str() {
                "--data" => match value(&mut it, "--data") {
                    Ok(v) => data = Some(PathBuf::from(v)),
                    Err(e) => return usage_error(&e),
                },
                "--nodes" => match value(&mut it, "--nodes").and_then(|v| v.split(',').map(|n| number(n.trim(), "--nodes", 3)).collect::<Result<Vec<_>, _>>()) {
                    Ok(v) => nodes = v,
                    Err(e) => return usage_error(&e),
                },
                "--json" => json = true,
                s if file.is_none() && !s.starts_with("--") => file = Some(PathBuf::from(s)),
                s => return usage_error(&format!("unknown argument `{s}` for `cadence bench study`")),
            }
        }
        return match file {
            Some(f) => bench::bench_study(&f, data.as_deref(), &nodes, json),
            None => usage_error("`cadence bench study` needs a study file: cadence bench study <study.toml> [--data DIR] [--nodes N,N,...] [--json]"),
        };
    }
    if args.first().map(String::as_str) == Some("model") {
        // `cadence bench model <file.osim> [--repeat K]`
        let mut file = None;
        let mut repeat = 20;
        let mut it = args[1..].iter();
        while let Some(a) = it.next() {
            match a.as_str() {
                "--repeat" => match it.next().and_then(|v| v.parse::<usize>().ok()).filter(|&k| k >= 1) {
                    Some(k) => repeat = k,
                    None => return usage_error("--repeat expects a whole number >= 1"),
                },
                s if file.is_none() && !s.starts_with("--") => file = Some(PathBuf::from(s)),
                s => return usage_error(&format!("unknown argument `{s}` for `cadence bench model`")),
            }
        }
        return match file {
            Some(f) => bench::bench_model(&f, repeat),
            None => usage_error("`cadence bench model` needs a model file: cadence bench model <file.osim> [--repeat K]"),
        };
    }
    let mut b = bench::BenchArgs { nodes: None, baseline_nodes: 13, scheme: None, repeat: 1, max_iter: None, json: false };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let r: Result<(), String> = (|| {
            match a.as_str() {
                "-h" | "--help" => return Err(String::new()),
                "--json" => b.json = true,
                "--nodes" => b.nodes = Some(number(value(&mut it, a)?, a, 3)?),
                "--baseline-nodes" => b.baseline_nodes = number(value(&mut it, a)?, a, 0)?,
                "--repeat" => b.repeat = number(value(&mut it, a)?, a, 1)?,
                "--max-iter" => b.max_iter = Some(number(value(&mut it, a)?, a, 0)?),
                "--scheme" => {
                    let v = value(&mut it, a)?;
                    b.scheme = Some(match v.as_str() {
                        "backward-euler" => Scheme::BackwardEuler,
                        "trapezoidal" => Scheme::Trapezoidal,
                        "hermite-simpson" => Scheme::HermiteSimpson,
                        _ => {
                            return Err(format!(
                                "--scheme expects backward-euler, trapezoidal or hermite-simpson, got `{v}`"
                            ))
                        }
                    });
                }
                s => return Err(format!("unknown argument `{s}` for `cadence bench`")),
            }
            Ok(())
        })();
        match r {
            Ok(()) => {}
            Err(e) if e.is_empty() => {
                print!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            Err(e) => return usage_error(&e),
        }
    }
    bench::bench(&b)
}

fn cmd_inspect(args: &[String]) -> ExitCode {
    let mut model: Option<PathBuf> = None;
    let mut strict = false;
    for a in args {
        match a.as_str() {
            "-h" | "--help" => {
                print!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            "--strict" => strict = true,
            s if s.starts_with('-') && s.len() > 1 => return usage_error(&format!("unknown option `{s}` for `cadence inspect`")),
            s => {
                if model.is_some() {
                    return usage_error(&format!("unexpected argument `{s}`: `cadence inspect` takes one model file"));
                }
                model = Some(PathBuf::from(s));
            }
        }
    }
    match model {
        Some(p) => inspect::inspect(&p, strict),
        None => usage_error("`cadence inspect` needs a model file: cadence inspect <model.osim> [--strict]"),
    }
}

fn cmd_eval(args: &[String]) -> ExitCode {
    if args.iter().any(|a| a == "-h" || a == "--help") {
        print!("{USAGE}");
        return ExitCode::SUCCESS;
    }
    match eval::parse(args) {
        Ok((model, options, out)) => eval::eval(&model, &options, out.as_ref()),
        Err(e) => usage_error(&e),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = std::panic::catch_unwind(|| match args.first().map(|s| s.as_str()) {
        None => {
            eprint!("{USAGE}");
            ExitCode::from(run::EXIT_BAD_INPUT)
        }
        Some("-h" | "--help" | "help") => {
            print!("{USAGE}");
            ExitCode::SUCCESS
        }
        Some("-V" | "--version") => {
            println!("cadence {}", env!("CARGO_PKG_VERSION"));
            ExitCode::SUCCESS
        }
        Some("run") => cmd_run(&args[1..], false),
        Some("sweep") => cmd_run(&args[1..], true),
        Some("bench") => cmd_bench(&args[1..]),
        Some("inspect") => cmd_inspect(&args[1..]),
        Some("eval") => cmd_eval(&args[1..]),
        Some(other) => usage_error(&format!("unknown command `{other}` (expected `run`, `sweep`, `bench`, `inspect` or `eval`)")),
    });
    match result {
        Ok(code) => code,
        Err(_) => {
            eprintln!("cadence: internal error (this is a bug; the message above says where)");
            ExitCode::from(3)
        }
    }
}
