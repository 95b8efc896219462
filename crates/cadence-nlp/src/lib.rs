//! The NLP interface and its solver backends.
//!
//! A transcribed optimal-control problem implements [`Nlp`] (sizes, bounds, values, sparse
//! exact derivatives); [`solve`] runs an interior-point method on it and returns a [`Solution`]
//! that always carries the last iterate, a [`Status`] that says why the solve ended, and a
//! [`Timing`] breakdown.
//!
//! # Backends
//!
//! - [`Backend::Ripopt`] (default): the pure-Rust `ripopt` crate (EPL-2.0), an IPOPT-style
//!   filter line-search interior-point method with a sparse multifrontal LDLᵀ (`feral`).
//!   Nothing to install, no C toolchain, and no global state apart from a thread-local
//!   iteration hook that [`solve`] installs and removes.
//! - [`Backend::Ipopt`]: COIN-OR IPOPT through a small hand-written binding to its C interface
//!   (`IpStdCInterface.h`), behind the cargo feature `ipopt` (links `libipopt`; on Debian
//!   `apt-get install coinor-libipopt-dev`, which brings IPOPT 3.11 with MUMPS). Useful as a
//!   reference and for comparing solvers on the same Nlp.
//! - [`Backend::Pounce`]: the pure-Rust `pounce` crate (EPL-2.0), a port of IPOPT itself (same
//!   options, limited-memory Hessian, restoration phase, return codes) on feral's LDLᵀ. Slower
//!   per iteration than ripopt, but it has IPOPT's robustness where ripopt's limited-memory
//!   mode stalls (Park's tracking study, see docs/solver-robustness.md). Always built.
//!
//! All see the Nlp through the same instrumented layer, so counts, timing, error messages and
//! panics are handled identically: an `Err` from the Nlp (or a NaN/Inf value, or a panic)
//! makes the solver shorten its step; if it cannot, the status is
//! [`Status::EvaluationError`] with the message, and [`Solution::last_eval_error`] keeps the
//! last message in any case.
//!
//! # Where the time goes
//!
//! [`Timing`] measures each call into the Nlp with `Instant` (objective, gradient, constraints,
//! Jacobian, Hessian, plus the one-off setup queries of bounds and sparsity). `solver_s` is the
//! rest of the wall time: mostly the factorization of the KKT matrix (whose size is
//! n + m and whose fill depends on the sparsity the transcription produces), then the line
//! search and bookkeeping. For direct collocation with exact block derivatives, expect the
//! factorization to dominate; if `hessian_s` dominates, the Hessian assembly is the place to
//! optimize, and [`HessianMode::LimitedMemory`] trades it for (many) more iterations.
//!
//! # Iterations
//!
//! The callback of [`solve`] is called once per iteration including iteration 0 (the initial
//! point). Without restoration phases the number of calls is [`Solution::iterations`]` + 1` for
//! both backends. Restoration iterations are reported too, with [`Iteration::restoration`] set:
//! ripopt runs restoration as a nested solve that is not part of its iteration count (regular
//! calls stay `iterations + 1`), IPOPT counts them in its single global count. Returning
//! `false` stops the solve with [`Status::UserStop`]; `Solution::iterations` is then the
//! number of the last reported iteration.
//!
//! # Threads
//!
//! [`solve`] may run on several threads at once. ripopt solves are independent (its iteration
//! hook is thread-local); so are pounce solves (each owns its state). IPOPT solves are serialized by a process-wide lock because the
//! sequential MUMPS it uses is not thread-safe.

mod eval;
pub mod faer_ldlt;
mod monitor;
pub mod options;
pub mod problem;
mod ripopt_backend;
pub mod solution;

#[cfg(feature = "ipopt")]
mod ipopt_backend;
mod ipopt_style;
mod pounce_backend;

use std::time::Instant;

pub use options::{Backend, HessianMode, LinearSolver, MuStrategy, PounceLinearSolver, SolverOptions};
pub use problem::{constraint_stages, EvalResult, Nlp, Sparsity};
pub use solution::{EvalCounts, Iteration, Solution, Status, Timing};

use eval::{Evaluator, ProblemInfo};
use monitor::Monitor;

/// True when this build can use `backend`.
pub fn backend_available(backend: Backend) -> bool {
    match backend {
        Backend::Ripopt => true,
        Backend::Ipopt => cfg!(feature = "ipopt"),
        Backend::Pounce => true,
    }
}

const NO_IPOPT: &str = "this build has no IPOPT backend (rebuild cadence-nlp with the `ipopt` feature)";

/// What a backend hands back; [`solve`] adds the parts that are the same for all backends.
pub(crate) struct Outcome {
    pub status: Status,
    pub x: Vec<f64>,
    pub objective: f64,
    pub constraints: Vec<f64>,
    pub constraint_multipliers: Vec<f64>,
    pub bound_multipliers_lower: Vec<f64>,
    pub bound_multipliers_upper: Vec<f64>,
    pub iterations: usize,
}

/// Solves `nlp` with the backend chosen in `options`, calling `on_iteration` once per iteration
/// (return `false` to stop). Never panics on bad input: an inconsistent problem or option is a
/// [`Status::InvalidProblem`] / [`Status::InvalidOption`] result with the reason, and `x` is then
/// the initial guess.
pub fn solve(nlp: &dyn Nlp, options: &SolverOptions, on_iteration: &mut dyn FnMut(&Iteration) -> bool) -> Solution {
    let start = Instant::now();
    let problems = options.problems();
    if !problems.is_empty() {
        return not_run(nlp, options, Status::InvalidOption(problems.join("; ")), start);
    }
    if !backend_available(options.backend) {
        return not_run(nlp, options, Status::InvalidOption(NO_IPOPT.into()), start);
    }
    let info = match ProblemInfo::gather(nlp, options) {
        Ok(info) => info,
        Err(why) => return not_run(nlp, options, Status::InvalidProblem(why), start),
    };
    let ev = Evaluator::new(nlp, &info);
    let mut warnings = Vec::new();
    if options.feral_refine && options.backend != Backend::Pounce {
        warnings.push("feral_refine applies to pounce only; this backend does not read it".into());
    }
    if options.pounce_linear_solver != PounceLinearSolver::default() && options.backend != Backend::Pounce {
        warnings.push("pounce_linear_solver applies to pounce only; this backend does not read it".into());
    }
    if options.pounce_neg_curv_escapes != SolverOptions::default().pounce_neg_curv_escapes && options.backend != Backend::Pounce {
        warnings.push("pounce_neg_curv_escapes applies to pounce only; this backend does not read it".into());
    }
    // ripopt enforces the wall-time limit itself (also inside restoration); IPOPT 3.11 only
    // knows CPU time, so for IPOPT the limit is checked in the iteration callback.
    let deadline = match options.backend {
        Backend::Ripopt => None,
        Backend::Ipopt | Backend::Pounce => options.max_wall_time_s,
    };
    let mut monitor = Monitor::new(on_iteration, start, deadline);
    let out = match options.backend {
        Backend::Ripopt => ripopt_backend::run(&ev, options, &mut monitor, &mut warnings),
        #[cfg(feature = "ipopt")]
        Backend::Ipopt => ipopt_backend::run(&ev, options, &mut monitor, &mut warnings),
        Backend::Pounce => pounce_backend::run(&ev, options, &mut monitor, &mut warnings),
        #[cfg(not(feature = "ipopt"))]
        Backend::Ipopt => return not_run(nlp, options, Status::InvalidOption(NO_IPOPT.into()), start),
    };
    let outcome = Outcome { status: monitor.final_status(out.status.clone()), ..out };
    let reported = monitor.max_iter_seen;
    let solution = finish(outcome, &ev, options.backend, warnings, start);
    // A backend stopped by its iteration limit took its last step without reporting it (ripopt
    // reports before each step): report the returned iterate, so that the log and the progress
    // lines end where the solution does. What only the backend knows (dual infeasibility,
    // barrier parameter, step sizes) is NaN there.
    if monitor.stop.is_none() && reported.is_some_and(|r| r < solution.iterations) {
        monitor.report(Iteration {
            iter: solution.iterations,
            restoration: false,
            objective: solution.objective,
            inf_pr: primal_infeasibility(&info, &solution.x, &solution.constraints),
            inf_du: f64::NAN,
            mu: f64::NAN,
            d_norm: f64::NAN,
            regularization: f64::NAN,
            alpha_pr: f64::NAN,
            alpha_du: f64::NAN,
            ls_trials: 0,
            elapsed_s: 0.0,
        });
    }
    solution
}

/// Largest violation of a constraint or variable bound at `x` (NaN when `g` could not be
/// evaluated).
fn primal_infeasibility(info: &ProblemInfo, x: &[f64], g: &[f64]) -> f64 {
    let over = |v: f64, lo: f64, hi: f64| (lo - v).max(v - hi).max(0.0);
    let rows = g.iter().zip(info.g_lower.iter().zip(&info.g_upper)).map(|(&v, (&lo, &hi))| if v.is_nan() { f64::NAN } else { over(v, lo, hi) });
    let vars = x.iter().zip(info.x_lower.iter().zip(&info.x_upper)).map(|(&v, (&lo, &hi))| over(v, lo, hi));
    rows.chain(vars).fold(0.0, |m: f64, v| if v.is_nan() || m.is_nan() { f64::NAN } else { m.max(v) })
}

/// Assembles the Solution; vectors of unexpected length are fixed (and said so) so that callers
/// can index them by variable and constraint without checks.
fn finish(mut out: Outcome, ev: &Evaluator, backend: Backend, mut warnings: Vec<String>, start: Instant) -> Solution {
    let (n, m) = (ev.info.n, ev.info.m);
    if out.x.len() != n {
        warnings.push(format!("backend returned {} values of x for {n} variables; using the initial guess", out.x.len()));
        out.x = ev.info.x0.clone();
    }
    for (name, v, len) in [
        ("constraint values", &mut out.constraints, m),
        ("constraint multipliers", &mut out.constraint_multipliers, m),
        ("lower bound multipliers", &mut out.bound_multipliers_lower, n),
        ("upper bound multipliers", &mut out.bound_multipliers_upper, n),
    ] {
        if v.len() != len {
            if !v.is_empty() {
                warnings.push(format!("backend returned {} {name}, expected {len}; padded with NaN", v.len()));
            }
            v.resize(len, f64::NAN);
        }
    }
    if !out.status.is_success() {
        // Backends leave placeholders (0, stale values) when they fail early; the values at the
        // returned x are what a user inspecting a failed run needs.
        out.objective = ev.objective(&out.x).unwrap_or(f64::NAN);
        if m > 0 && !ev.constraints(&out.x, &mut out.constraints) {
            out.constraints.fill(f64::NAN);
        }
    }
    let report = ev.report();
    let mut timing = report.timing;
    timing.total_s = start.elapsed().as_secs_f64();
    timing.solver_s = (timing.total_s - timing.evaluation_s()).max(0.0);
    Solution {
        status: out.status,
        backend,
        x: out.x,
        objective: out.objective,
        constraints: out.constraints,
        constraint_multipliers: out.constraint_multipliers,
        bound_multipliers_lower: out.bound_multipliers_lower,
        bound_multipliers_upper: out.bound_multipliers_upper,
        iterations: out.iterations,
        timing,
        evaluations: report.counts,
        last_eval_error: report.last_error,
        warnings,
    }
}

/// The result of a solve that could not start.
fn not_run(nlp: &dyn Nlp, options: &SolverOptions, status: Status, start: Instant) -> Solution {
    let x = eval::initial_guess(nlp);
    let n = x.len();
    let m = eval::guarded("n_cons", || Ok(nlp.n_cons())).unwrap_or(0);
    let total_s = start.elapsed().as_secs_f64();
    Solution {
        status,
        backend: options.backend,
        x,
        objective: f64::NAN,
        constraints: vec![f64::NAN; m],
        constraint_multipliers: vec![0.0; m],
        bound_multipliers_lower: vec![0.0; n],
        bound_multipliers_upper: vec![0.0; n],
        iterations: 0,
        timing: Timing { total_s, setup_s: total_s, ..Timing::default() },
        evaluations: EvalCounts::default(),
        last_eval_error: None,
        warnings: Vec::new(),
    }
}
