//! The `cadence` binary as a user runs it: bad study files, a tiny solve that stops at its
//! iteration limit, the usage text and the benchmark's JSON.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cadence");

struct Out {
    code: i32,
    stdout: String,
    stderr: String,
}

fn cadence(args: &[&str]) -> Out {
    let o = Command::new(BIN).args(args).output().expect("cannot start the cadence binary");
    Out {
        code: o.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

/// A fresh folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("cadence-cli-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Write `text` as a study file in a fresh folder and run `cadence run` on it.
fn run_study(name: &str, text: &str) -> (Out, PathBuf) {
    let dir = scratch(name);
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    (cadence(&["run", path.to_str().unwrap()]), path)
}

/// A bad study: exit 2, one message naming the file and `needles`, no panic, nothing solved.
fn assert_rejected(name: &str, text: &str, needles: &[&str]) {
    let (out, path) = run_study(name, text);
    assert_eq!(out.code, 2, "exit code for {name}\nstdout:\n{}\nstderr:\n{}", out.stdout, out.stderr);
    assert!(out.stderr.starts_with("error: "), "{name}: {}", out.stderr);
    assert!(out.stderr.contains(path.to_str().unwrap()), "{name}: message does not name the file: {}", out.stderr);
    for n in needles {
        assert!(out.stderr.contains(n), "{name}: message lacks `{n}`: {}", out.stderr);
    }
    assert!(!out.stderr.contains("panicked"), "{name}: {}", out.stderr);
    assert!(!out.stdout.contains("iter"), "{name}: a solve started: {}", out.stdout);
    assert_eq!(out.stderr.trim().lines().count(), 1, "{name}: expected one line: {}", out.stderr);
}

#[test]
fn malformed_toml_is_rejected_with_its_line() {
    assert_rejected("malformed", "[model]\nheight_m = 1.8\n[task\ncadence_rpm = 90\n", &["line 3", "invalid table header"]);
    assert_rejected("unterminated", "[task]\ncadence_rpm = \"90\n", &["line 2"]);
}

#[test]
fn unknown_keys_are_rejected_with_their_path() {
    assert_rejected(
        "unknown_model_key",
        "[model]\nheight_m = 1.7\nhieght_m = 1.7\n",
        &["line 3", "key `model.hieght_m`", "unknown field `hieght_m`", "expected one of", "`height_m`"],
    );
    assert_rejected("unknown_section", "[mesh]\nnodes = 10\n\n[solvr]\ntol = 1e-6\n", &["line 4", "unknown field `solvr`"]);
    assert_rejected(
        "unknown_solver_key",
        "[solver]\nmax_itr = 3\n",
        &["line 2", "key `solver.max_itr`", "unknown field `max_itr`", "`max_iter`"],
    );
    assert_rejected(
        "unknown_load_key",
        "[task.load]\nkind = \"constant-power\"\npower_w = 150\npower = 2\n",
        &["key `task.load`", "unknown field `power`"],
    );
    assert_rejected("unknown_model_kind", "[model]\nkind = \"opensim\"\n", &["key `model.kind`", "unknown variant `opensim`", "`bicycle-rider`", "`osim`"]);
    assert_rejected("osim_without_file", "[model]\nkind = \"osim\"\n", &["missing field `file`"]);
    assert_rejected(
        "osim_data_without_flag",
        "[model]\nkind = \"osim\"\nfile = \"$data/m.osim\"\n[task]\nduration_s = 1.0\ncrank_coordinate = \"c\"\n[task.guess]\nkind = \"static\"\nstates = \"s.sto\"\ncontrols = \"c.sto\"\n",
        &["key `model.file`", "pass --data DIR"],
    );
}

#[test]
fn wrong_types_are_rejected_with_what_was_expected() {
    assert_rejected(
        "wrong_type_number",
        "[task]\ncadence_rpm = \"fast\"\n",
        &["line 2", "key `task.cadence_rpm`", "invalid type: string \"fast\", expected a number"],
    );
    assert_rejected("wrong_type_integer", "[mesh]\nnodes = 12.5\n", &["key `mesh.nodes`", "expected a non-negative integer"]);
    assert_rejected("wrong_scheme", "[mesh]\nscheme = \"euler\"\n", &["key `mesh.scheme`", "`trapezoidal`"]);
}

#[test]
fn missing_required_fields_are_named() {
    assert_rejected("missing_power", "[task.load]\nkind = \"constant-power\"\n", &["key `task.load`", "missing field `power_w`"]);
}

#[test]
fn out_of_range_values_are_rejected_with_the_range() {
    assert_rejected(
        "cadence_range",
        "[task]\nrevolutions = 1\ncadence_rpm = 500\n",
        &["line 3", "key `task.cadence_rpm`", "task.cadence_rpm = 500 is out of range", "[10, 250]"],
    );
    assert_rejected("nodes_range", "[mesh]\nnodes = 1\n", &["line 2", "key `mesh.nodes`", "[3, 2000]"]);
    assert_rejected("saddle_range", "[model]\n\nsaddle_height_m = 2.0\n", &["line 3", "key `model.saddle_height_m`", "[0.3, 1.2]"]);
    assert_rejected("power_range", "[task.load]\nkind = \"constant-power\"\npower_w = -10\n", &["line 3", "key `task.load.power_w`"]);
    assert_rejected("tol_range", "[solver]\ntol = -1e-8\n", &["line 2", "key `solver.tol`", "positive"]);
}

#[test]
fn missing_study_file_is_rejected() {
    let out = cadence(&["run", "/nonexistent/folder/study.toml"]);
    assert_eq!(out.code, 2);
    assert!(out.stderr.contains("/nonexistent/folder/study.toml"), "{}", out.stderr);
    assert!(out.stderr.contains("no such file"), "{}", out.stderr);
}

#[test]
fn bad_command_lines_exit_2() {
    for args in [&[][..], &["run"][..], &["frobnicate"][..], &["run", "a.toml", "--bogus"][..], &["bench", "--nodes", "x"][..]] {
        let out = cadence(args);
        assert_eq!(out.code, 2, "{args:?}: {}", out.stderr);
        assert!(out.stderr.contains("Usage") || out.stderr.contains("error:"), "{args:?}: {}", out.stderr);
    }
}

#[test]
fn help_prints_usage() {
    for flag in ["--help", "-h", "help"] {
        let out = cadence(&[flag]);
        assert_eq!(out.code, 0);
        assert!(out.stdout.contains("cadence run <study.toml> [--out DIR]"), "{}", out.stdout);
        assert!(out.stdout.contains("cadence bench"), "{}", out.stdout);
    }
}

/// Data lines of a storage file: (column labels, rows).
fn read_sto(path: &Path) -> (String, Vec<String>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.by_ref().take_while(|l| *l != "endheader").collect();
    assert!(header.contains(&"inDegrees=no"), "{header:?}");
    let labels = lines.next().unwrap().to_string();
    (labels, lines.map(str::to_string).collect())
}

#[test]
fn a_run_stopped_by_its_iteration_limit_writes_every_file_and_exits_1() {
    let study = "\
[mesh]
nodes = 6
[solver]
max_iter = 3
[output]
dir = \"results\"   # relative to the study file's folder
";
    let (out, path) = run_study("tiny", study);
    assert_eq!(out.code, 1, "stdout:\n{}\nstderr:\n{}", out.stdout, out.stderr);
    let dir = path.parent().unwrap().join("results");

    // Header, one progress line per iteration 0..=3 (the last one is the iterate the solve
    // returns, reported after the backend stopped), results and paths.
    assert!(out.stdout.contains("6 nodes, trapezoidal"), "{}", out.stdout);
    let progress: Vec<&str> = out.stdout.lines().filter(|l| l.len() > 5 && l[..5].trim().parse::<usize>().is_ok()).collect();
    assert_eq!(progress.len(), 4, "{}", out.stdout);
    for (i, l) in progress.iter().enumerate() {
        assert_eq!(l[..5].trim().parse::<usize>().unwrap(), i, "{l}");
        assert_eq!(l.split_whitespace().count(), 7, "{l}");
    }
    assert!(out.stdout.contains("MaxIterations"), "{}", out.stdout);
    assert!(out.stdout.contains("(sum of 18 terms"), "{}", out.stdout);
    for f in ["states.sto", "controls.sto", "outputs.csv", "iterations.csv", "summary.json"] {
        assert!(out.stdout.contains(dir.join(f).to_str().unwrap()), "{f} not listed:\n{}", out.stdout);
    }

    let (labels, rows) = read_sto(&dir.join("states.sto"));
    let labels: Vec<&str> = labels.split('\t').collect();
    assert_eq!(labels[0], "time");
    for l in ["crank_angle", "crank_angle_speed", "vasti_r_activation", "soleus_l_activation"] {
        assert!(labels.contains(&l), "states.sto lacks {l}: {labels:?}");
    }
    assert_eq!(rows.len(), 6);
    // Crank angle in radians: one revolution from 0 to 2 pi (periodicity is an equality constraint,
    // not yet satisfied after 3 iterations, so only the start is exact).
    let crank = labels.iter().position(|l| *l == "crank_angle").unwrap();
    let first: Vec<f64> = rows[0].split('\t').map(|v| v.parse().unwrap()).collect();
    assert_eq!(first.len(), labels.len());
    assert_eq!(first[0], 0.0);
    assert!(first[crank].abs() < 1e-9, "crank angle starts at {}", first[crank]);
    let last: Vec<f64> = rows[5].split('\t').map(|v| v.parse().unwrap()).collect();
    assert!((last[0] - 60.0 / 90.0).abs() < 1e-12, "final time {}", last[0]);

    let (labels, rows) = read_sto(&dir.join("controls.sto"));
    assert!(labels.starts_with("time\t"));
    assert!(labels.split('\t').any(|l| l == "glut_max_r_excitation"), "{labels}");
    assert_eq!(rows.len(), 6);

    let csv = std::fs::read_to_string(dir.join("outputs.csv")).unwrap();
    let mut lines = csv.lines();
    let head = lines.next().unwrap();
    assert!(head.starts_with("time,crank_angle_deg,cadence_rpm,crank_power_w,pedal_force_x_r_N"), "{head}");
    assert!(head.contains("vasti_r_tendon_force_N"), "{head}");
    let ncol = head.split(',').count();
    let body: Vec<&str> = lines.collect();
    assert_eq!(body.len(), 6);
    assert!(body.iter().all(|l| l.split(',').count() == ncol && l.split(',').all(|v| v.parse::<f64>().is_ok())));

    let iters = std::fs::read_to_string(dir.join("iterations.csv")).unwrap();
    assert!(iters.starts_with("iter,restoration,objective,inf_pr"));
    assert_eq!(iters.lines().count(), 1 + progress.len());

    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "MaxIterations");
    assert_eq!(summary["success"], false);
    assert_eq!(summary["iterations"], 3);
    assert!(summary["status_message"].as_str().unwrap().contains("Iteration limit"));
    assert_eq!(summary["nodes"], 6);
    assert_eq!(summary["scheme"], "trapezoidal");
    assert_eq!(summary["solver_backend"], "ripopt");
    assert_eq!(summary["model"], "bicycle-rider");
    let terms = summary["terms"].as_object().unwrap();
    assert_eq!(terms.len(), 18);
    assert!(terms.keys().all(|k| k.starts_with("effort ")));
    let total: f64 = terms.values().map(|v| v.as_f64().unwrap()).sum();
    let objective = summary["objective"].as_f64().unwrap();
    assert!((total - objective).abs() <= 1e-12 * objective.abs().max(1.0), "{total} vs {objective}");
    assert!((summary["term_groups"]["effort"].as_f64().unwrap() - total).abs() <= 1e-12 * total.abs());
    assert!(summary["solve_time_s"].as_f64().unwrap() > 0.0);
    let t = &summary["timing"];
    let parts: f64 = ["objective_s", "gradient_s", "constraints_s", "jacobian_s", "hessian_s", "setup_s"]
        .iter()
        .map(|k| t[k].as_f64().unwrap())
        .sum();
    assert!((parts - t["evaluation_s"].as_f64().unwrap()).abs() < 1e-9);
    assert!(summary["problem_size"]["variables"].as_u64().unwrap() > 0);
    assert!(summary["average_cadence_rpm"].as_f64().unwrap().is_finite());
    assert!(summary["max_violation"].as_f64().unwrap() > 0.0, "3 iterations cannot be feasible");
    assert!(summary["study"].as_str().unwrap().ends_with("tiny.toml"));
    assert_eq!(summary["cadence_version"], env!("CARGO_PKG_VERSION"));
}

#[test]
fn out_flag_overrides_the_output_folder() {
    let dir = scratch("out_flag");
    let study = dir.join("s.toml");
    std::fs::write(&study, "[mesh]\nnodes = 4\nscheme = \"backward-euler\"\n[solver]\nmax_iter = 0\n").unwrap();
    let target = dir.join("elsewhere");
    let out = cadence(&["run", study.to_str().unwrap(), "--out", target.to_str().unwrap()]);
    assert_eq!(out.code, 1, "{}\n{}", out.stdout, out.stderr);
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(target.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["scheme"], "backward-euler");
    assert_eq!(summary["iterations"], 0);
    assert!(!dir.join("out").exists(), "the default folder was used despite --out");
}

#[test]
fn bench_reports_both_mesh_sizes_as_json() {
    let out = cadence(&["bench", "--nodes", "5", "--baseline-nodes", "4", "--max-iter", "2", "--json"]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let r: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let cases = r["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 2);
    assert_eq!(cases[0]["nodes"], 4);
    assert_eq!(cases[1]["nodes"], 5);
    assert_eq!(cases[1]["best"]["iterations"], 2);
    assert_eq!(cases[1]["best"]["status"], "MaxIterations");
    assert!(cases[1]["size"]["variables"].as_u64().unwrap() > cases[0]["size"]["variables"].as_u64().unwrap());
    assert!((r["ratios"]["nodes"].as_f64().unwrap() - 1.25).abs() < 1e-12);
    assert!(r["cores"].as_u64().unwrap() >= 1);
    let t = &cases[1]["best"]["timing"];
    assert!(t["solver_s"].as_f64().unwrap() >= 0.0 && t["hessian_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn options_that_do_not_apply_to_the_model_source_are_refused() {
    assert_rejected(
        "rider_key_on_osim",
        "[model]\nkind = \"osim\"\nfile = \"m.osim\"\nsaddle_height_m = 0.7\n",
        &["model.saddle_height_m applies to the built-in bicycle rider"],
    );
    assert_rejected("osim_key_on_rider", "[model]\nwrap = \"opensim\"\n", &["model.wrap applies to OpenSim models"]);
    assert_rejected(
        "kinematic_guess_with_files",
        "[task.guess]\nstates = \"s.sto\"\ncontrols = \"c.sto\"\n",
        &["key `task.guess.states`", "a kinematic guess reads no files"],
    );
    assert_rejected("accelerations_without_explicit", "[task]\naccelerations = \"solved\"\n", &["key `task.accelerations`", "explicit"]);
    assert_rejected("cadence_and_duration", "[task]\ncadence_rpm = 90\nduration_s = 0.6\n", &["not both"]);
    assert_rejected("one_overlay_file", "[report]\noverlay_states = \"a.sto\"\n", &["key `report.overlay_controls`"]);
    assert_rejected(
        "repeated_case_name",
        "[[sweep.cases]]\nname = \"a\"\n[[sweep.cases]]\nname = \"a\"\n",
        &["two sweep cases are named 'a'"],
    );
}

/// Writes a small built-in-rider study (100 W, isokinetic crank, 9 nodes, the saddle at 0.20 m
/// behind and 0.67 m above the bottom bracket, where minimum effort rises from 90 to 80 rpm;
/// at the fitted saddle 80 rpm costs less at this power and mesh) with the given
/// `[sweep]` text and runs `cadence sweep` on it, which must succeed: the study file, the output
/// folder and results.csv.
fn sweep_rider_study(name: &str, sweep: &str) -> (PathBuf, PathBuf, String) {
    let dir = scratch(name);
    let study = dir.join("sweep.toml");
    let base = "[model]\nsaddle_setback_m = 0.20\nsaddle_height_m = 0.67\n[task]\naverage_power_w = 100\n[task.load]\nkind = \"isokinetic\"\n[mesh]\nnodes = 9\n[solver]\nmax_iter = 300\n";
    std::fs::write(&study, format!("{base}{sweep}")).unwrap();
    let out_dir = dir.join("out");
    let out = run_sweep(&study, &out_dir, &[]);
    assert_eq!(out.code, 0, "{}\n{}", out.stdout, out.stderr);
    let csv = std::fs::read_to_string(out_dir.join("results.csv")).unwrap();
    (study, out_dir, csv)
}

/// `cadence sweep <study> --out <out> <args>`.
fn run_sweep(study: &Path, out: &Path, args: &[&str]) -> Out {
    let mut all = vec!["sweep", study.to_str().unwrap(), "--out", out.to_str().unwrap()];
    all.extend(args);
    cadence(&all)
}

/// The demo study (examples/cycling.toml) at 11 nodes with `sweep` appended, in a fresh folder.
fn demo_sweep_study(name: &str, sweep: &str) -> PathBuf {
    let demo = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/cycling.toml")).unwrap();
    let small = demo.replacen("\nnodes = 25 ", "\nnodes = 11 ", 1);
    assert_ne!(small, demo, "examples/cycling.toml no longer sets nodes = 25");
    let study = scratch(name).join("sweep.toml");
    std::fs::write(&study, format!("{small}\n{sweep}")).unwrap();
    study
}

/// 2 x 2 grid on the demo: saddle height (slowest) x cadence. With warm starts, case 0 starts
/// from the guess, cases 1 and 2 from case 0 (they can run side by side), case 3 from case 1.
const DEMO_GRID: &str = "[sweep.grid]\n\"model.saddle_height_m\" = [0.66, 0.67]\n\"task.cadence_rpm\" = [80.0, 90.0]\n";
const DEMO_CASES: [&str; 4] = ["saddle_height_m=0.66_cadence_rpm=80.0", "saddle_height_m=0.66_cadence_rpm=90.0", "saddle_height_m=0.67_cadence_rpm=80.0", "saddle_height_m=0.67_cadence_rpm=90.0"];

fn summary_of(out: &Path, case: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join(case).join("summary.json")).unwrap()).unwrap()
}

/// Warm starts from the nearest earlier case: the same results.csv, trajectories and
/// objectives (to the bit) with --jobs 1 and --jobs 2; each child records its parent and takes
/// fewer iterations than the same case from the guess; a run killed after its first case and
/// resumed keeps the finished cases, warm-starts their children from their files, and ends
/// with the same results.csv. Then with warm_start = "none": shards 1/2 and 2/2 merged give the
/// unsharded results.csv, and a case that cannot be set up is a row naming why.
#[test]
fn sweeps_are_parallel_warm_started_resumable_and_shardable() {
    let study = demo_sweep_study("demo_sweep", DEMO_GRID);
    let dir = study.parent().unwrap().to_path_buf();
    let (one, two) = (dir.join("jobs1"), dir.join("jobs2"));
    let out1 = run_sweep(&study, &one, &["--jobs", "1"]);
    assert_eq!(out1.code, 0, "{}\n{}", out1.stdout, out1.stderr);
    let out2 = run_sweep(&study, &two, &["--jobs", "2"]);
    assert_eq!(out2.code, 0, "{}\n{}", out2.stdout, out2.stderr);
    let csv = std::fs::read_to_string(one.join("results.csv")).unwrap();
    assert_eq!(csv, std::fs::read_to_string(two.join("results.csv")).unwrap(), "results.csv depends on --jobs");
    let parents = [None, Some(0), Some(0), Some(1)];
    for (k, case) in DEMO_CASES.iter().enumerate() {
        for f in ["states.sto", "controls.sto", "outputs.csv"] {
            assert_eq!(std::fs::read(one.join(case).join(f)).unwrap(), std::fs::read(two.join(case).join(f)).unwrap(), "{case}/{f} depends on --jobs");
        }
        let (s1, s2) = (summary_of(&one, case), summary_of(&two, case));
        assert_eq!(s1["objective"].as_f64().unwrap().to_bits(), s2["objective"].as_f64().unwrap().to_bits(), "{case}");
        assert_eq!(s1["iterations"], s2["iterations"], "{case}");
        let parent = parents[k].map(|p| DEMO_CASES[p]);
        assert_eq!(s1["warm_start_from"].as_str(), parent, "{case}");
        let why = s1["warm_start"].as_str().unwrap();
        match parent {
            Some(p) => assert!(why.starts_with(&format!("the solution of case {p}")), "{why}"),
            None => assert_eq!(why, "the study's guess: the first case"),
        }
        assert!(csv.lines().nth(k + 1).unwrap().contains(&format!(",{},Optimal,", parent.unwrap_or(""))), "{csv}");
    }
    // One progress line per case: [k/4] case NAME: status, time, ..., ETA mm:ss.
    let lines: Vec<&str> = out2.stdout.lines().filter(|l| l.starts_with('[')).collect();
    assert_eq!(lines.len(), 4, "{}", out2.stdout);
    for (k, l) in lines.iter().enumerate() {
        assert!(l.starts_with(&format!("[{}/4] case ", k + 1)) && l.contains(": Optimal, ") && l.contains(" s, "), "{l}");
        let eta = l.rsplit("ETA ").next().unwrap();
        assert!(eta.len() == 5 && eta.as_bytes()[2] == b':', "{l}");
    }

    // Killed once its first case is written: the case in flight is lost, nothing else.
    let killed = dir.join("killed");
    let mut child = std::process::Command::new(BIN).args(["sweep", study.to_str().unwrap(), "--out", killed.to_str().unwrap()]).stdout(std::process::Stdio::null()).spawn().unwrap();
    let finished = || DEMO_CASES.iter().filter(|c| killed.join(c).join("summary.json").is_file()).count();
    while finished() == 0 {
        assert!(child.try_wait().unwrap().is_none(), "the sweep ended before it could be killed");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let done = finished();
    assert!((1..4).contains(&done), "{done} cases finished before the kill");
    let out = run_sweep(&study, &killed, &["--resume", "--jobs", "2"]);
    assert_eq!(out.code, 0, "{}\n{}", out.stdout, out.stderr);
    assert_eq!(out.stdout.matches("finished earlier with the same inputs (--resume): kept").count(), done, "{}", out.stdout);
    assert_eq!(out.stdout.lines().filter(|l| l.starts_with('[')).count(), 4 - done, "{}", out.stdout);
    assert_eq!(std::fs::read_to_string(killed.join("results.csv")).unwrap(), csv, "a resumed sweep differs from an uninterrupted one");

    // warm_start = "none": two shards into one folder, merged, are the unsharded sweep; a case
    // that cannot be set up (the saddle too low to reach the pedals) is a row that says why.
    let text = format!("[sweep]\nwarm_start = \"none\"\n[[sweep.cases]]\nname = \"low\"\nset = {{ \"model.saddle_height_m\" = 0.3 }}\n{DEMO_GRID}");
    let cold_study = demo_sweep_study("demo_sweep_shards", &text);
    let (whole, shards) = (cold_study.parent().unwrap().join("whole"), cold_study.parent().unwrap().join("shards"));
    let out = run_sweep(&cold_study, &whole, &["--jobs", "2"]);
    assert_eq!(out.code, 1, "the low case cannot be set up\n{}\n{}", out.stdout, out.stderr);
    let whole_csv = std::fs::read_to_string(whole.join("results.csv")).unwrap();
    let low = whole_csv.lines().nth(1).unwrap();
    assert!(low.starts_with("low,") && low.contains("infeasible: ") && low.contains("would reach"), "{whole_csv}");
    // The same cases from the guess: every warm start took fewer iterations.
    let iterations = |out: &Path, case: &str| summary_of(out, case)["iterations"].as_u64().unwrap();
    for case in &DEMO_CASES[1..] {
        let (warm, cold) = (iterations(&one, case), iterations(&whole, case));
        println!("{case}: {warm} iterations warm-started, {cold} from the guess");
        assert!(warm < cold, "{case}: {warm} iterations warm-started, {cold} from the guess");
    }
    assert_eq!(iterations(&one, DEMO_CASES[0]), iterations(&whole, DEMO_CASES[0]), "the first case starts from the guess either way");
    // Shard 1/2: cases 0, 2, 4 (low and two grid points); shard 2/2: cases 1, 3.
    let out = run_sweep(&cold_study, &shards, &["--shard", "1/2"]);
    assert_eq!(out.code, 1, "{}\n{}", out.stdout, out.stderr);
    assert!(out.stdout.contains("3 cases of 5 (shard 1/2"), "{}", out.stdout);
    assert!(!shards.join("results.csv").exists(), "a shard wrote results.csv");
    let merge = cadence(&["sweep", "--merge", cold_study.to_str().unwrap(), "--out", shards.to_str().unwrap()]);
    assert_eq!(merge.code, 1, "{}\n{}", merge.stdout, merge.stderr);
    for missing in [DEMO_CASES[0], DEMO_CASES[2]] {
        assert!(merge.stdout.contains(&format!("  {missing}: no ")), "{}", merge.stdout);
    }
    let out = run_sweep(&cold_study, &shards, &["--shard", "2/2"]);
    assert_eq!(out.code, 0, "{}\n{}", out.stdout, out.stderr);
    let merge = cadence(&["sweep", "--merge", cold_study.to_str().unwrap(), "--out", shards.to_str().unwrap()]);
    assert_eq!(merge.code, 1, "the low case did not converge\n{}\n{}", merge.stdout, merge.stderr);
    assert!(!merge.stdout.contains("Missing"), "{}", merge.stdout);
    assert_eq!(std::fs::read_to_string(shards.join("results.csv")).unwrap(), whole_csv);
    assert!(std::fs::read_to_string(shards.join("report.html")).unwrap().contains("<svg"));
}

/// Bad --jobs and --shard values are usage errors (exit 2) that say what was expected.
#[test]
fn sweep_refuses_bad_jobs_and_shard_values() {
    let dir = scratch("sweep_bad_args");
    let study = dir.join("s.toml");
    std::fs::write(&study, "[[sweep.cases]]\nname = \"a\"\n[[sweep.cases]]\nname = \"b\"\n").unwrap();
    for (args, needle) in [
        (&["--jobs", "0"][..], "--jobs expects an integer >= 1, got `0`"),
        (&["--jobs", "two"][..], "--jobs expects an integer >= 1, got `two`"),
        (&["--shard", "3/2"][..], "got `3/2`: I must be between 1 and 2"),
        (&["--shard", "0/2"][..], "got `0/2`: I must be between 1 and 2"),
        (&["--shard", "1/0"][..], "got `1/0`: N must be at least 1"),
        (&["--shard", "1"][..], "--shard expects I/N"),
        (&["--shard", "3/3"][..], "shard 3/3 has no cases: the study has 2"),
        (&["--shard", "2/2", "--cases", "a"][..], "case 'a' is not in shard 2/2"),
        (&["--merge", "--jobs", "2"][..], "--merge solves nothing"),
    ] {
        let out = run_sweep(&study, &dir.join("out"), args);
        assert_eq!(out.code, 2, "{args:?}: {}\n{}", out.stdout, out.stderr);
        assert!(out.stderr.contains(needle), "{args:?}: {}", out.stderr);
        assert!(!out.stdout.contains("case a:") && !out.stderr.contains("panicked"), "{args:?}: {}", out.stdout);
    }
    let out = cadence(&["sweep", "--merge", study.to_str().unwrap(), "--out", dir.join("nowhere").to_str().unwrap()]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    assert!(out.stderr.contains("does not exist: run the sweep"), "{}", out.stderr);
}

/// The demo study (examples/cycling.toml) for a female rider from de Leva (1996), at 15 nodes:
/// it solves, at 150 W and 90 rpm, and summary.json names the table and the sex. (At 11 nodes
/// it solves too, but in 262 iterations and 24 s; at 15 nodes in 47 iterations and 7 s.)
#[test]
fn demo_solves_for_a_de_leva_female_rider() {
    let demo = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/cycling.toml")).unwrap();
    let text = demo.replacen("[model]\n", "[model]\nsegments = \"de-leva-1996\"\nsex = \"female\"\n", 1).replacen("nodes = 25 ", "nodes = 15 ", 1);
    assert!(text.contains("sex = \"female\"") && text.contains("nodes = 15 "), "the demo's text changed: {text}");
    let (out, path) = run_study("de_leva_female", &text);
    assert_eq!(out.code, 0, "{}\n{}", out.stdout, out.stderr);
    let dir = path.parent().unwrap().join("out/de_leva_female");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "Optimal");
    assert_eq!(summary["model"], "bicycle-rider (de-leva-1996, female)");
    assert_eq!(summary["nodes"], 15);
    let p = summary["average_power_w"].as_f64().unwrap();
    assert!((p - 150.0).abs() < 1.5, "average power {p}");
    assert!((summary["average_cadence_rpm"].as_f64().unwrap() - 90.0).abs() < 0.01);
    let m = &summary["metabolics"];
    println!(
        "de Leva female, 15 nodes: objective {}, {} iterations, average power {p:.3} W, metabolic rate {:.1} W, gross efficiency {:.3}",
        summary["objective"], summary["iterations"], m["average_total_w"].as_f64().unwrap(), m["gross_efficiency"].as_f64().unwrap()
    );
}

/// `[sweep.grid]`: every combination of the arrays is a case, named by its values, in a fixed
/// order, one folder and one results.csv row each, with each case's values as it set them.
#[test]
fn sweep_grid_runs_every_combination() {
    let sweep = "[sweep.grid]\n\"task.cadence_rpm\" = [80.0, 90.0]\n\"model.saddle_height_m\" = [0.66, 0.67]\n";
    let (_, out_dir, csv) = sweep_rider_study("rider_grid", sweep);
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    let col = |name: &str| rows[0].iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}: {csv}"));
    // Sorted keys, the first slowest: model.saddle_height_m, then task.cadence_rpm.
    let cases: Vec<&str> = rows[1..].iter().map(|r| r[col("case")]).collect();
    assert_eq!(
        cases,
        ["saddle_height_m=0.66_cadence_rpm=80.0", "saddle_height_m=0.66_cadence_rpm=90.0", "saddle_height_m=0.67_cadence_rpm=80.0", "saddle_height_m=0.67_cadence_rpm=90.0"],
        "{csv}"
    );
    for (row, (h, rpm)) in rows[1..].iter().zip([(0.66, 80.0), (0.66, 90.0), (0.67, 80.0), (0.67, 90.0)]) {
        assert_eq!(row[col("status")], "Optimal", "{csv}");
        assert_eq!(row[col("model.saddle_height_m")].parse::<f64>().unwrap(), h);
        assert!((row[col("average_cadence_rpm")].parse::<f64>().unwrap() - rpm).abs() < 1e-3, "{csv}");
        assert!(out_dir.join(row[col("case")]).join("summary.json").is_file());
    }
    // The saddle height changes the solution.
    assert_ne!(rows[1][col("objective")], rows[3][col("objective")], "{csv}");
}

/// `cadence sweep` on a built-in-rider study: one folder per case, results.csv with the swept
/// key as a column, and each case's cadence as it set it.
#[test]
fn sweep_runs_the_cases_of_a_built_in_rider_study() {
    let cases = "[[sweep.cases]]\nname = \"c80\"\nset = { \"task.cadence_rpm\" = 80.0 }\n\
                 [[sweep.cases]]\nname = \"c90\"\nset = { \"task.cadence_rpm\" = 90.0 }\n";
    let (study, out_dir, csv) = sweep_rider_study("rider_sweep", cases);
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3, "{csv}");
    let col = |name: &str| rows[0].iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}: {csv}"));
    for (row, rpm) in rows[1..].iter().zip([80.0, 90.0]) {
        assert_eq!(row[col("status")], "Optimal", "{csv}");
        assert_eq!(row[col("task.cadence_rpm")].parse::<f64>().unwrap(), rpm);
        assert!((row[col("average_cadence_rpm")].parse::<f64>().unwrap() - rpm).abs() < 1e-3, "{csv}");
        assert!((row[col("average_power_w")].parse::<f64>().unwrap() - 100.0).abs() < 1e-2, "{csv}");
    }
    // A slower cadence at the same power needs more effort.
    assert!(rows[1][col("effort_term")].parse::<f64>().unwrap() > rows[2][col("effort_term")].parse::<f64>().unwrap(), "{csv}");
    for case in ["c80", "c90"] {
        for f in ["states.sto", "controls.sto", "outputs.csv", "summary.json", "report.html"] {
            assert!(out_dir.join(case).join(f).is_file(), "{case}/{f} missing");
        }
    }
    assert!(std::fs::read_to_string(out_dir.join("report.html")).unwrap().contains("<table>"));
    // Redoing one case keeps the other's row (from its summary.json) in results.csv.
    let out = cadence(&["sweep", study.to_str().unwrap(), "--out", out_dir.to_str().unwrap(), "--cases", "c90"]);
    assert_eq!(out.code, 0, "{}\n{}", out.stdout, out.stderr);
    let again = std::fs::read_to_string(out_dir.join("results.csv")).unwrap();
    assert_eq!(again.lines().count(), 3, "{again}");
    assert_eq!(again.lines().nth(1), csv.lines().nth(1), "the c80 row changed");
    // --resume keeps the finished cases whose inputs are unchanged: nothing is solved again.
    let out = cadence(&["sweep", study.to_str().unwrap(), "--out", out_dir.to_str().unwrap(), "--resume"]);
    assert_eq!(out.code, 0, "{}\n{}", out.stdout, out.stderr);
    assert_eq!(out.stdout.matches("finished earlier with the same inputs").count(), 2, "{}", out.stdout);
    assert_eq!(std::fs::read_to_string(out_dir.join("results.csv")).unwrap(), again);
    // A changed study is solved again.
    let text = std::fs::read_to_string(&study).unwrap();
    std::fs::write(&study, text.replace("average_power_w = 100", "average_power_w = 101")).unwrap();
    let out = cadence(&["sweep", study.to_str().unwrap(), "--out", out_dir.to_str().unwrap(), "--resume", "--cases", "c90"]);
    assert_eq!(out.code, 0, "{}\n{}", out.stdout, out.stderr);
    assert!(!out.stdout.contains("finished earlier"), "{}", out.stdout);
}

/// Set-ups that cannot be solved are refused before the first iteration.
#[test]
fn infeasible_set_ups_are_refused_before_solving() {
    assert_rejected(
        "saddle_too_low",
        "[model]\nsaddle_height_m = 0.3\n[mesh]\nnodes = 9\n",
        &["hip_flexion_r would reach", "outside its range", "model.saddle_height_m"],
    );
    assert_rejected("too_many_revolutions", "[task]\nrevolutions = 5\n[mesh]\nnodes = 9\n", &["task.revolutions = 5", "outside its range"]);
    // A free cadence needs a crank the rider can speed up, and sets the duration itself.
    assert_rejected("free_isokinetic", "[task]\ncadence_rpm_range = [60.0, 120.0]\naverage_power_w = 100\n[task.load]\nkind = \"isokinetic\"\n", &["task.cadence_rpm_range", "isokinetic ergometer holds the cadence"]);
    assert_rejected("free_duration", "[task]\ncadence_rpm_range = [60.0, 120.0]\nduration_s = 0.6\n", &["task.cadence_rpm_range", "instead of task.duration_s"]);
    assert_rejected("free_start_outside", "[task]\ncadence_rpm_range = [100.0, 120.0]\n", &["task.cadence_rpm_range = [100, 120]", "starting cadence"]);
}

/// A run owns its output folder: a live run's lock refuses a second run into it; a killed run's
/// lock is taken over, and the lock is gone when the run ends.
#[test]
fn a_run_owns_its_output_folder() {
    let dir = scratch("lock");
    let study = dir.join("s.toml");
    std::fs::write(&study, "[mesh]\nnodes = 4\nscheme = \"backward-euler\"\n[solver]\nmax_iter = 0\n").unwrap();
    let out_dir = dir.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let lock = out_dir.join(".cadence.lock");
    // This test process stands for a run that is still going.
    std::fs::write(&lock, format!("{}\n", std::process::id())).unwrap();
    let out = cadence(&["run", study.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
    assert_eq!(out.code, 2, "{}\n{}", out.stdout, out.stderr);
    assert!(out.stderr.contains("another cadence run") && out.stderr.contains(&std::process::id().to_string()), "{}", out.stderr);
    assert!(!out_dir.join("summary.json").exists());
    // A process id that is not running: a killed run's lock.
    std::fs::write(&lock, "4000000000\n").unwrap();
    let out = cadence(&["run", study.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
    assert_eq!(out.code, 1, "{}\n{}", out.stdout, out.stderr);
    assert!(out_dir.join("summary.json").is_file());
    assert!(!lock.exists(), "the lock outlived its run");
    let left: Vec<String> = std::fs::read_dir(&out_dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).filter(|n| n.starts_with('.')).collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

/// An output folder that cannot be used is refused before solving: empty, or below a file.
#[test]
fn an_unusable_output_folder_is_refused_before_solving() {
    let dir = scratch("bad_out");
    let study = dir.join("s.toml");
    std::fs::write(&study, "[mesh]\nnodes = 4\n").unwrap();
    let out = cadence(&["run", study.to_str().unwrap(), "--out", ""]);
    assert_eq!(out.code, 2, "{}\n{}", out.stdout, out.stderr);
    assert!(out.stderr.contains("the output folder is empty"), "{}", out.stderr);
    let file = dir.join("a_file");
    std::fs::write(&file, "").unwrap();
    let below = file.join("results");
    let out = cadence(&["run", study.to_str().unwrap(), "--out", below.to_str().unwrap()]);
    assert_eq!(out.code, 2, "{}\n{}", out.stdout, out.stderr);
    assert!(out.stderr.contains("cannot create the output folder"), "{}", out.stderr);
    assert!(!out.stdout.contains("iter"), "a solve started: {}", out.stdout);
}

/// `cadence bench study` runs a study file's schedule at the asked mesh sizes and reports each
/// stage's iterations and time split.
#[test]
fn bench_study_reports_every_stage_at_every_mesh_size() {
    let dir = scratch("bench_study");
    let study = dir.join("s.toml");
    std::fs::write(&study, "[mesh]\nnodes = 4\nscheme = \"backward-euler\"\n[solver]\nmax_iter = 2\n[polish]\nmax_iter = 1\n").unwrap();
    let out = cadence(&["bench", "study", study.to_str().unwrap(), "--nodes", "4,5", "--json"]);
    assert_eq!(out.code, 1, "not converged in 2 + 1 iterations\n{}\n{}", out.stdout, out.stderr);
    let rows: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.iter().map(|r| r["nodes"].as_u64().unwrap()).collect::<Vec<_>>(), vec![4, 5]);
    for r in rows {
        let stages = r["stages"].as_array().unwrap();
        assert_eq!(stages.len(), 2, "{r}");
        assert_eq!(stages[0]["iterations"], 2);
        assert_eq!(stages[1]["iterations"], 1);
        for st in stages {
            let t = &st["timing"];
            assert!(t["total_s"].as_f64().unwrap() >= t["evaluation_s"].as_f64().unwrap(), "{t}");
            assert!(t["hessian_s"].as_f64().unwrap() > 0.0, "{t}");
        }
    }
    let out = cadence(&["bench", "study", study.to_str().unwrap(), "--nodes", "2"]);
    assert_eq!(out.code, 2, "{}", out.stderr);
}

/// `cadence bench study` runs gait (and inverse) studies too, through their own runners: Moco's
/// 2-D walking tracking at 13 nodes converges and reports its stage.
#[test]
fn bench_study_runs_a_gait_study() {
    let repo = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let data = repo.join("../shared/data/moco-examples/example2DWalking");
    if !data.join("2D_gait.osim").is_file() {
        println!("skipped: {} is missing", data.display());
        return;
    }
    let study = repo.join("examples/gait2d/tracking.toml");
    let out = cadence(&["bench", "study", study.to_str().unwrap(), "--data", data.to_str().unwrap(), "--nodes", "13", "--json"]);
    assert_eq!(out.code, 0, "{}\n{}", out.stdout, out.stderr);
    let rows: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let r = &rows.as_array().unwrap()[0];
    assert_eq!((r["nodes"].as_u64(), r["success"].as_bool()), (Some(13), Some(true)), "{r}");
    let st = &r["stages"][0];
    assert!(st["iterations"].as_u64().unwrap() > 0 && st["status"] == "Optimal", "{st}");
    assert!(st["timing"]["hessian_s"].as_f64().unwrap() > 0.0, "{st}");
}
