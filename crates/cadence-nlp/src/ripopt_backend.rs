//! The default backend: the pure-Rust `ripopt` crate (0.8).
//!
//! Findings from reading ripopt 0.8.2 that shape this adapter:
//! - Output: everything goes through its `rip_log!` (stderr) gated by `print_level`, or through
//!   `eprintln!` traces gated by `RIPOPT_TRACE_*`/`*_PROBE` environment variables; its `log::`
//!   calls print nothing unless the application installs a logger (ripopt only calls
//!   `env_logger::init` in its own AMPL binary). So `print_level = 0` is silent; a test checks it.
//! - Triplets: the KKT matrix is assembled with `add` and converted to CSC by summing, so
//!   duplicate Jacobian/Hessian entries are summed as in IPOPT (also tested). Our assembler
//!   avoids duplicates anyway.
//! - The iteration hook is a thread-local C-style `(fn, *mut c_void)`. ripopt's restoration
//!   phase is a nested IPM solve on a larger problem (x plus two slacks per constraint) that
//!   calls the same hook with its own iteration numbers and `alg_mod = 0`; we tell it apart by
//!   the length of the iterate snapshot.
//! - `acceptable_tol` is a constant (1e-6) in ripopt 0.8, not an option.
//! - At `max_iter`, ripopt re-tests the last iterate and may return `Acceptable`, `Optimal` or an
//!   infeasibility status instead of `MaxIterations` (IPOPT would say `MaxIterations`).
//! - `new_x` flags are ignored: our Nlp has no per-point cache to invalidate.

use std::cell::RefCell;
use std::os::raw::{c_int, c_void};

use ripopt::{NlpProblem, SolveStatus};

use crate::eval::{guarded, Evaluator};
use crate::monitor::Monitor;
use crate::options::{HessianMode, LinearSolver, MuStrategy, SolverOptions};
use crate::solution::{Iteration, Status};
use crate::Outcome;

/// ripopt's fixed acceptable level (`convergence::ACCEPTABLE_TOL`).
const RIPOPT_ACCEPTABLE_TOL: f64 = 1e-6;

struct Adapter<'e, 'a> {
    ev: &'e Evaluator<'a>,
}

impl NlpProblem for Adapter<'_, '_> {
    fn num_variables(&self) -> usize {
        self.ev.info.n
    }
    fn num_constraints(&self) -> usize {
        self.ev.info.m
    }
    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64]) {
        x_l.copy_from_slice(&self.ev.info.x_lower);
        x_u.copy_from_slice(&self.ev.info.x_upper);
    }
    fn constraint_bounds(&self, g_l: &mut [f64], g_u: &mut [f64]) {
        g_l.copy_from_slice(&self.ev.info.g_lower);
        g_u.copy_from_slice(&self.ev.info.g_upper);
    }
    fn initial_point(&self, x0: &mut [f64]) {
        x0.copy_from_slice(&self.ev.info.x0);
    }
    fn initial_multipliers(&self, lam_g: &mut [f64], z_l: &mut [f64], z_u: &mut [f64]) -> bool {
        match &self.ev.info.warm {
            Some(w) => {
                lam_g.copy_from_slice(&w.lambda);
                z_l.copy_from_slice(&w.z_lower);
                z_u.copy_from_slice(&w.z_upper);
                true
            }
            None => false,
        }
    }
    fn objective(&self, x: &[f64], _new_x: bool, obj: &mut f64) -> bool {
        self.ev.objective(x).map(|f| *obj = f).is_some()
    }
    fn gradient(&self, x: &[f64], _new_x: bool, grad: &mut [f64]) -> bool {
        self.ev.gradient(x, grad)
    }
    fn constraints(&self, x: &[f64], _new_x: bool, g: &mut [f64]) -> bool {
        self.ev.constraints(x, g)
    }
    fn jacobian_structure(&self) -> (Vec<usize>, Vec<usize>) {
        let s = &self.ev.info.jacobian;
        (s.rows.clone(), s.cols.clone())
    }
    fn jacobian_values(&self, x: &[f64], _new_x: bool, vals: &mut [f64]) -> bool {
        self.ev.jacobian(x, vals)
    }
    fn hessian_structure(&self) -> (Vec<usize>, Vec<usize>) {
        match &self.ev.info.hessian {
            Some(s) => (s.rows.clone(), s.cols.clone()),
            None => (Vec::new(), Vec::new()),
        }
    }
    fn hessian_values(&self, x: &[f64], _new_x: bool, obj_factor: f64, lambda: &[f64], vals: &mut [f64]) -> bool {
        self.ev.hessian(x, obj_factor, lambda, vals)
    }
}

fn ripopt_options(options: &SolverOptions, warnings: &mut Vec<String>) -> ripopt::SolverOptions {
    let mut o = ripopt::SolverOptions {
        tol: options.tol,
        max_iter: options.max_iter,
        constr_viol_tol: options.constr_viol_tol,
        dual_inf_tol: options.dual_inf_tol,
        compl_inf_tol: options.compl_inf_tol,
        acceptable_iter: options.acceptable_iter,
        print_level: options.print_level,
        bound_push: options.bound_push,
        bound_frac: options.bound_frac,
        // ripopt reads 0 as "no limit"; it also passes the remaining budget to restoration.
        max_wall_time: options.max_wall_time_s.unwrap_or(0.0),
        hessian_approximation_lbfgs: options.hessian == HessianMode::LimitedMemory,
        mu_strategy_adaptive: options.mu_strategy == MuStrategy::Adaptive,
        warm_start: options.warm_start,
        linear_solver: match options.linear_solver {
            LinearSolver::Direct => ripopt::LinearSolverChoice::Direct,
            LinearSolver::Iterative => ripopt::LinearSolverChoice::Iterative,
            LinearSolver::Hybrid => ripopt::LinearSolverChoice::Hybrid,
        },
        ..ripopt::SolverOptions::default()
    };
    if let Some(mu) = options.mu_init {
        o.mu_init = mu;
    }
    if options.acceptable_tol != RIPOPT_ACCEPTABLE_TOL {
        warnings.push(format!(
            "acceptable_tol = {} is not applied: ripopt 0.8 uses a fixed {RIPOPT_ACCEPTABLE_TOL}",
            options.acceptable_tol
        ));
    }
    o
}

fn map_status(status: SolveStatus, ev: &Evaluator) -> Status {
    match status {
        SolveStatus::Optimal => Status::Optimal,
        SolveStatus::Acceptable => Status::Acceptable,
        SolveStatus::Infeasible | SolveStatus::LocalInfeasibility => Status::Infeasible,
        SolveStatus::MaxIterations => Status::MaxIterations,
        SolveStatus::MaxTimeExceeded => Status::MaxTime,
        SolveStatus::NumericalError => Status::NumericalError,
        SolveStatus::DivergingIterates => Status::Diverging,
        SolveStatus::RestorationFailed => Status::RestorationFailed,
        SolveStatus::EvaluationError => {
            Status::EvaluationError(ev.last_error().unwrap_or_else(|| "no reason given".into()))
        }
        SolveStatus::UserRequestedStop => Status::UserStop,
        SolveStatus::StopAtTinyStep => Status::TinyStep,
        SolveStatus::InternalError => Status::Other("ripopt reported an internal error".into()),
    }
}

/// State behind the `*mut c_void` of ripopt's iteration hook.
struct HookState<'m, 'c> {
    monitor: &'m mut Monitor<'c>,
    /// Length of the main solve's iterate (its first report), to recognize restoration.
    main_len: Option<usize>,
    /// Last iterate of the main solve, in case ripopt itself panics.
    last_x: Option<Vec<f64>>,
    n: usize,
}

unsafe extern "C" fn hook(
    _alg_mod: c_int,
    iter: c_int,
    obj_value: f64,
    inf_pr: f64,
    inf_du: f64,
    mu: f64,
    d_norm: f64,
    regularization_size: f64,
    alpha_du: f64,
    alpha_pr: f64,
    ls_trials: c_int,
    user_data: *mut c_void,
) -> c_int {
    // SAFETY: `user_data` is the `HookState` installed by `run` for the duration of the
    // `ripopt::solve` call on this thread; ripopt calls the hook only from inside that call, and
    // nothing else touches the state meanwhile.
    let state = unsafe { &mut *(user_data as *mut HookState) };
    let go_on = guarded("iteration hook", || {
        let snapshot = ripopt::intermediate::with_current_iterate(|s| (s.x.len(), (s.x.len() == state.n).then(|| s.x.clone())));
        let len = snapshot.as_ref().map(|s| s.0);
        let main_len = *state.main_len.get_or_insert(len.unwrap_or(0));
        let restoration = len.is_some_and(|l| l != main_len);
        if !restoration {
            if let Some((_, Some(x))) = snapshot {
                state.last_x = Some(x);
            }
        }
        Ok(state.monitor.report(Iteration {
            iter: iter.max(0) as usize,
            restoration,
            objective: obj_value,
            inf_pr,
            inf_du,
            mu,
            d_norm,
            regularization: regularization_size,
            alpha_pr,
            alpha_du,
            ls_trials: ls_trials.max(0) as usize,
            elapsed_s: 0.0,
        }))
    });
    c_int::from(go_on.unwrap_or(false))
}

thread_local! {
    /// Hook states installed on this thread, innermost last, so that a solve started from inside
    /// an iteration callback restores the outer hook when it ends (ripopt keeps only one).
    static INSTALLED: RefCell<Vec<*mut c_void>> = const { RefCell::new(Vec::new()) };
}

/// Installs the hook for one solve and restores the previous one when dropped, also on unwind.
struct Installed;

impl Installed {
    fn new(state: *mut c_void) -> Installed {
        INSTALLED.with(|s| s.borrow_mut().push(state));
        ripopt::intermediate::set_intermediate_callback(Some((hook as ripopt::c_api::IntermediateCb, state)));
        Installed
    }
}

impl Drop for Installed {
    fn drop(&mut self) {
        let previous = INSTALLED.with(|s| {
            let mut s = s.borrow_mut();
            s.pop();
            s.last().copied()
        });
        ripopt::intermediate::set_intermediate_callback(previous.map(|p| (hook as ripopt::c_api::IntermediateCb, p)));
    }
}

pub(crate) fn run(ev: &Evaluator, options: &SolverOptions, monitor: &mut Monitor, warnings: &mut Vec<String>) -> Outcome {
    let ropts = ripopt_options(options, warnings);
    let problem = Adapter { ev };
    let mut state = HookState { monitor, main_len: None, last_x: None, n: ev.info.n };
    let result = {
        let _hook = Installed::new(&mut state as *mut HookState as *mut c_void);
        guarded("ripopt", || Ok(ripopt::solve(&problem, &ropts)))
    };
    match result {
        Ok(r) => Outcome {
            status: map_status(r.status, ev),
            x: r.x,
            objective: r.objective,
            constraints: r.constraint_values,
            constraint_multipliers: r.constraint_multipliers,
            bound_multipliers_lower: r.bound_multipliers_lower,
            bound_multipliers_upper: r.bound_multipliers_upper,
            // At the limit ripopt reports the index of its last loop pass (max_iter - 1), although
            // that pass took a step: count steps, as IPOPT does.
            iterations: if r.status == SolveStatus::MaxIterations { options.max_iter } else { r.iterations },
        },
        Err(why) => {
            let x = state.last_x.take().unwrap_or_else(|| ev.info.x0.clone());
            Outcome {
                status: Status::Other(why),
                x,
                objective: f64::NAN,
                constraints: Vec::new(),
                constraint_multipliers: Vec::new(),
                bound_multipliers_lower: Vec::new(),
                bound_multipliers_upper: Vec::new(),
                iterations: state.monitor.max_iter_seen.unwrap_or(0),
            }
        }
    }
}
