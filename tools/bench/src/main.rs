//! `bench-park2022` (`cargo run --release -p cadence-bench -- [--data DIR] [--no-moco]
//! [--park-study] [--json]`): Park 2022's model in Cadence and, where the `opensim` Python
//! package is installed, in Moco 4.6 on the same problem in the same run. A harness of the
//! source tree, not part of the installed `cadence` binary.
//!
//! The shared problem is examples/park2022/moco_formulation.toml, which states what
//! tools/bench/moco_park2022.py gives Moco (state tracking of Park's N31 optimum plus cubed
//! excitations, Hermite-Simpson, 30 intervals, De Groote muscles with rigid tendons). With
//! `--park-study` the N31 solve of Park's own formulation (examples/park2022/tracking.toml) is
//! timed as well.

use cadence_studies::study::run::{self, Quiet};
use cadence_studies::study::summary::cores;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

// Derivative passes allocate many small vectors; mimalloc serves them faster (as in `cadence`).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

const EXIT_SOLVE_FAILED: u8 = 1;
const EXIT_BAD_INPUT: u8 = 2;

struct ParkBenchArgs {
    pub data: Option<PathBuf>,
    pub moco: bool,
    pub park_study: bool,
    pub json: bool,
}

#[derive(Clone, Debug, Default, Serialize)]
struct Timed {
    tool: String,
    problem: String,
    status: String,
    success: bool,
    iterations: Option<usize>,
    objective: f64,
    solve_time_s: f64,
}

#[derive(Debug, Default, Serialize)]
struct ParkBenchReport {
    cores: usize,
    runs: Vec<Timed>,
    /// Moco solve time / Cadence solve time on the shared problem.
    moco_over_cadence: Option<f64>,
    moco_skipped: Option<String>,
}

/// The repository root: where this harness was built from, else the working directory.
fn repo_root() -> PathBuf {
    let built = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    if built.join("examples/park2022").is_dir() {
        built.canonicalize().unwrap_or(built)
    } else {
        PathBuf::from(".")
    }
}

fn cadence_case(study: &Path, data: &Path, label: &str) -> Result<Timed, String> {
    let loaded = cadence_studies::study::load(study, Some(data)).map_err(|e| e.to_string())?;
    let r = run::run(&loaded, &mut Quiet)?;
    let sol = &r.solution;
    Ok(Timed {
        tool: "cadence".into(),
        problem: label.into(),
        status: run::status_name(&sol.status),
        success: sol.status.is_success(),
        iterations: Some(r.iterations()),
        objective: sol.objective,
        solve_time_s: r.solve_time_s(),
    })
}

fn opensim_available() -> Result<(), String> {
    match Command::new("python3").args(["-c", "import opensim"]).output() {
        Ok(o) if o.status.success() => Ok(()),
        Ok(_) => Err("the opensim Python package is not installed (pip install opensim)".into()),
        Err(e) => Err(format!("python3 cannot be run: {e}")),
    }
}

fn moco_case(root: &Path, data: &Path) -> Result<Timed, String> {
    let json = std::env::temp_dir().join(format!("cadence-bench-moco-{}.json", std::process::id()));
    let script = root.join("tools/bench/moco_park2022.py");
    let out = Command::new("python3").arg(&script).arg(data).arg("--json").arg(&json).output().map_err(|e| format!("{}: {e}", script.display()))?;
    let text = std::fs::read_to_string(&json).map_err(|_| format!("{} wrote no result: {}", script.display(), String::from_utf8_lossy(&out.stderr).lines().last().unwrap_or("")))?;
    let _ = std::fs::remove_file(&json);
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("{}: bad JSON: {e}", script.display()))?;
    Ok(Timed {
        tool: "moco".into(),
        problem: "moco_formulation".into(),
        status: v["status"].as_str().unwrap_or("?").to_string(),
        success: v["success"].as_bool().unwrap_or(false),
        iterations: v["iterations"].as_u64().map(|n| n as usize),
        objective: v["objective"].as_f64().unwrap_or(f64::NAN),
        solve_time_s: v["solve_time_s"].as_f64().unwrap_or(f64::NAN),
    })
}

fn bench_park2022(args: &ParkBenchArgs) -> ExitCode {
    let root = repo_root();
    let data = args.data.clone().unwrap_or_else(|| root.join("../shared/data/park2020"));
    if !data.join("Pedaling_Model.osim").is_file() {
        eprintln!("error: {}: no Pedaling_Model.osim there; pass --data DIR (the park2020 data folder)", data.display());
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let mut report = ParkBenchReport { cores: cores(), ..Default::default() };
    let mut cases = vec![("moco_formulation", root.join("examples/park2022/moco_formulation.toml"))];
    if args.park_study {
        cases.push(("park_formulation", root.join("examples/park2022/tracking.toml")));
    }
    for (label, study) in &cases {
        if !args.json {
            println!("cadence: solving {} ...", study.display());
        }
        match cadence_case(study, &data, label) {
            Ok(t) => report.runs.push(t),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
        }
    }
    if args.moco {
        match opensim_available() {
            Ok(()) => {
                if !args.json {
                    println!("moco: solving the same problem with tools/bench/moco_park2022.py (minutes) ...");
                }
                match moco_case(&root, &data) {
                    Ok(t) => report.runs.push(t),
                    Err(e) => report.moco_skipped = Some(e),
                }
            }
            Err(e) => report.moco_skipped = Some(e),
        }
    } else {
        report.moco_skipped = Some("--no-moco".into());
    }
    let find = |tool: &str| report.runs.iter().find(|r| r.tool == tool && r.problem == "moco_formulation").cloned();
    if let (Some(c), Some(m)) = (find("cadence"), find("moco")) {
        report.moco_over_cadence = Some(m.solve_time_s / c.solve_time_s);
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report).unwrap_or_default());
    } else {
        println!();
        println!("Park 2022 pedaling model, {} cores", report.cores);
        println!("{:<8} {:<18} {:<16} {:>6} {:>12} {:>10}", "tool", "problem", "status", "iter", "objective", "time (s)");
        for r in &report.runs {
            let it = r.iterations.map(|n| n.to_string()).unwrap_or_else(|| "-".into());
            println!("{:<8} {:<18} {:<16} {:>6} {:>12.6} {:>10.2}", r.tool, r.problem, r.status, it, r.objective, r.solve_time_s);
        }
        match (report.moco_over_cadence, &report.moco_skipped) {
            (Some(x), _) => println!("Moco / Cadence solve time on the same problem: {x:.1}x (goal: >= 100x)"),
            (None, Some(why)) => println!("Moco not run: {why}"),
            _ => {}
        }
    }
    if report.runs.iter().all(|r| r.success) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_SOLVE_FAILED)
    }
}

fn main() -> ExitCode {
    let mut b = ParkBenchArgs { data: None, moco: true, park_study: false, json: false };
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--data" => match it.next() {
                Some(v) => b.data = Some(PathBuf::from(v)),
                None => {
                    eprintln!("error: --data needs a folder");
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            },
            "--no-moco" => b.moco = false,
            "--park-study" => b.park_study = true,
            "--json" => b.json = true,
            "-h" | "--help" => {
                println!("bench-park2022 [--data DIR] [--no-moco] [--park-study] [--json]\n\nSolves examples/park2022/moco_formulation.toml in Cadence and (with the opensim Python package) the same problem in Moco 4.6 with tools/bench/moco_park2022.py, and prints both times and their ratio. --park-study also times examples/park2022/tracking.toml. --data defaults to ../shared/data/park2020.");
                return ExitCode::SUCCESS;
            }
            s => {
                eprintln!("error: unknown argument `{s}` (bench-park2022 [--data DIR] [--no-moco] [--park-study] [--json])");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
        }
    }
    bench_park2022(&b)
}
