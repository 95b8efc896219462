//! `print_level = 0` must leave stdout and stderr to the application. Solver output cannot be
//! captured in-process (IPOPT writes with C stdio), so the test re-runs itself as a child
//! process and inspects what the child wrote.

mod common;

use std::process::Command;

use cadence_nlp::{backend_available, solve, Backend, HessianMode, Nlp, SolverOptions};
use common::*;

const CHILD: &str = "CADENCE_NLP_QUIET_CHILD";

fn solve_everything(print_level: u8) {
    let problems: [&dyn Nlp; 4] = [&Hs071::default(), &Infeasible, &LogBarrier(Fault::OutsideDomain), &Rosenbrock::default()];
    for backend in [Backend::Ripopt, Backend::Ipopt].into_iter().filter(|b| backend_available(*b)) {
        for hessian in [HessianMode::Exact, HessianMode::LimitedMemory] {
            for nlp in problems {
                let opts = SolverOptions { backend, hessian, print_level, ..SolverOptions::default() };
                solve(nlp, &opts, &mut |_| true);
            }
        }
    }
}

/// What the child printed besides libtest's own lines.
fn child_output(test: &str, mode: &str) -> (String, String) {
    let out = Command::new(std::env::current_exe().unwrap())
        .args([test, "--exact", "--nocapture", "--test-threads=1"])
        .env(CHILD, mode)
        .env_remove("RUST_LOG")
        .output()
        .expect("re-run the test binary");
    assert!(out.status.success(), "child failed: {}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| {
            let l = l.trim();
            !(l.is_empty() || l.starts_with("running ") || l.starts_with("test result:") || l == format!("test {test} ... ok"))
        })
        .collect::<Vec<_>>()
        .join("\n");
    (stdout, String::from_utf8_lossy(&out.stderr).trim().to_string())
}

#[test]
fn print_level_0_is_silent() {
    match std::env::var(CHILD).as_deref() {
        Ok("quiet") => return solve_everything(0),
        Ok(_) => return solve_everything(5),
        Err(_) => {}
    }
    let (stdout, stderr) = child_output("print_level_0_is_silent", "quiet");
    assert!(stdout.is_empty(), "solver wrote to stdout:\n{stdout}");
    assert!(stderr.is_empty(), "solver wrote to stderr:\n{stderr}");
    // The check can see solver output at all: a verbose run is not silent.
    let (stdout, stderr) = child_output("print_level_0_is_silent", "loud");
    assert!(!(stdout.is_empty() && stderr.is_empty()), "print_level 5 produced no output");
}
