//! The one place where backends call into the [`Nlp`]: problem data gathered and checked once,
//! and every evaluation timed, counted, checked for non-finite values and shielded from panics
//! (a panic must not unwind through a C solver, and is a reason to report, not to crash).

use std::any::Any;
use std::cell::RefCell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

use crate::options::{HessianMode, SolverOptions};
use crate::problem::{EvalResult, Nlp, Sparsity};
use crate::solution::{EvalCounts, Timing};

/// Text of a panic payload (what `panic!` was given, when it is a string).
pub(crate) fn panic_message(payload: Box<dyn Any + Send>) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-string panic payload".to_string()
    }
}

/// Runs `f`, turning a panic into an `Err` with its message.
pub(crate) fn guarded<R>(what: &str, f: impl FnOnce() -> Result<R, String>) -> Result<R, String> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => Err(format!("{what} panicked: {}", panic_message(p))),
    }
}

fn var_label(nlp: &dyn Nlp, i: usize) -> String {
    match nlp.variable_name(i) {
        Some(name) => format!("x[{i}] ({name})"),
        None => format!("x[{i}]"),
    }
}

fn con_label(nlp: &dyn Nlp, i: usize) -> String {
    match nlp.constraint_name(i) {
        Some(name) => format!("g[{i}] ({name})"),
        None => format!("g[{i}]"),
    }
}

/// First non-finite entry of `values` as an error naming it.
fn check_finite(values: &[f64], label: impl Fn(usize) -> String) -> EvalResult {
    match values.iter().position(|v| !v.is_finite()) {
        Some(k) => Err(format!("{} is {}", label(k), values[k])),
        None => Ok(()),
    }
}

/// Multipliers the Nlp supplied for a warm start.
pub(crate) struct WarmStart {
    pub lambda: Vec<f64>,
    pub z_lower: Vec<f64>,
    pub z_upper: Vec<f64>,
}

/// Everything about the problem that is fixed before the first iteration.
pub(crate) struct ProblemInfo {
    pub n: usize,
    pub m: usize,
    pub x_lower: Vec<f64>,
    pub x_upper: Vec<f64>,
    pub g_lower: Vec<f64>,
    pub g_upper: Vec<f64>,
    pub x0: Vec<f64>,
    pub jacobian: Sparsity,
    /// `None` with a limited-memory Hessian: the Nlp's Hessian is then never queried.
    pub hessian: Option<Sparsity>,
    pub warm: Option<WarmStart>,
    /// [`Nlp::variable_stages`], checked for length.
    pub stages: Option<Vec<Option<usize>>>,
    /// Time spent in the Nlp while gathering this.
    pub setup_s: f64,
}

/// Collects up to a few problems into one message (the first ones are the useful ones).
#[derive(Default)]
struct Complaints(Vec<String>);

impl Complaints {
    const SHOWN: usize = 5;
    fn push(&mut self, s: String) {
        self.0.push(s);
    }
    fn into_result(self) -> Result<(), String> {
        if self.0.is_empty() {
            return Ok(());
        }
        let more = self.0.len().saturating_sub(Self::SHOWN);
        let mut text = self.0.into_iter().take(Self::SHOWN).collect::<Vec<_>>().join("; ");
        if more > 0 {
            text.push_str(&format!("; and {more} more"));
        }
        Err(text)
    }
}

/// The initial guess alone, for results of solves that never started. Empty if the Nlp
/// cannot even provide that.
pub(crate) fn initial_guess(nlp: &dyn Nlp) -> Vec<f64> {
    guarded("initial_point", || {
        let mut x = vec![0.0; nlp.n_vars()];
        nlp.initial_point(&mut x);
        Ok(x)
    })
    .unwrap_or_default()
}

impl ProblemInfo {
    /// Queries sizes, bounds, initial point and sparsity, and checks them for consistency.
    pub fn gather(nlp: &dyn Nlp, options: &SolverOptions) -> Result<ProblemInfo, String> {
        let start = Instant::now();
        let info = guarded("the problem setup", || Self::query(nlp, options))?;
        let setup_s = start.elapsed().as_secs_f64();
        info.check(nlp)?;
        Ok(ProblemInfo { setup_s, ..info })
    }

    fn query(nlp: &dyn Nlp, options: &SolverOptions) -> Result<ProblemInfo, String> {
        let (n, m) = (nlp.n_vars(), nlp.n_cons());
        if n == 0 {
            return Err("the problem has no variables".into());
        }
        // Untouched entries mean "no bound", which is the safe reading.
        let mut x_lower = vec![f64::NEG_INFINITY; n];
        let mut x_upper = vec![f64::INFINITY; n];
        nlp.var_bounds(&mut x_lower, &mut x_upper);
        let mut g_lower = vec![f64::NEG_INFINITY; m];
        let mut g_upper = vec![f64::INFINITY; m];
        nlp.con_bounds(&mut g_lower, &mut g_upper);
        let mut x0 = vec![0.0; n];
        nlp.initial_point(&mut x0);
        let jacobian = nlp.jacobian_sparsity();
        let hessian = match options.hessian {
            HessianMode::Exact => Some(nlp.hessian_sparsity()),
            HessianMode::LimitedMemory => None,
        };
        let warm = if options.warm_start {
            let mut w = WarmStart { lambda: vec![0.0; m], z_lower: vec![0.0; n], z_upper: vec![0.0; n] };
            nlp.initial_multipliers(&mut w.lambda, &mut w.z_lower, &mut w.z_upper).then_some(w)
        } else {
            None
        };
        let stages = nlp.variable_stages().filter(|s| s.len() == n);
        Ok(ProblemInfo { n, m, x_lower, x_upper, g_lower, g_upper, x0, jacobian, hessian, warm, stages, setup_s: 0.0 })
    }

    fn check(&self, nlp: &dyn Nlp) -> Result<(), String> {
        let mut bad = Complaints::default();
        check_bounds(&self.x_lower, &self.x_upper, |i| var_label(nlp, i), &mut bad);
        check_bounds(&self.g_lower, &self.g_upper, |i| con_label(nlp, i), &mut bad);
        for (i, v) in self.x0.iter().enumerate() {
            if !v.is_finite() {
                bad.push(format!("initial value of {} is {v}", var_label(nlp, i)));
            }
        }
        check_sparsity("Jacobian", &self.jacobian, self.m, self.n, false, &mut bad);
        if let Some(h) = &self.hessian {
            check_sparsity("Hessian", h, self.n, self.n, true, &mut bad);
        }
        if let Some(w) = &self.warm {
            if w.lambda.iter().chain(&w.z_lower).chain(&w.z_upper).any(|v| !v.is_finite()) {
                bad.push("warm-start multipliers contain non-finite values".into());
            }
            if w.z_lower.iter().chain(&w.z_upper).any(|&v| v < 0.0) {
                bad.push("warm-start bound multipliers must be non-negative".into());
            }
        }
        bad.into_result()
    }
}

fn check_bounds(lower: &[f64], upper: &[f64], label: impl Fn(usize) -> String, bad: &mut Complaints) {
    for (i, (&l, &u)) in lower.iter().zip(upper).enumerate() {
        if l.is_nan() || u.is_nan() || l > u || l == f64::INFINITY || u == f64::NEG_INFINITY {
            bad.push(format!("{} has bounds [{l}, {u}]", label(i)));
        }
    }
}

fn check_sparsity(what: &str, s: &Sparsity, rows: usize, cols: usize, lower: bool, bad: &mut Complaints) {
    if s.rows.len() != s.cols.len() {
        bad.push(format!("{what} sparsity has {} rows but {} columns", s.rows.len(), s.cols.len()));
        return;
    }
    for (k, (&r, &c)) in s.rows.iter().zip(&s.cols).enumerate() {
        if r >= rows || c >= cols {
            bad.push(format!("{what} entry {k} at ({r}, {c}) is outside the {rows}x{cols} matrix"));
        } else if lower && r < c {
            bad.push(format!("{what} entry {k} at ({r}, {c}) is above the diagonal (give the lower triangle)"));
        }
    }
}

#[derive(Clone, Copy)]
enum Kind {
    Objective = 0,
    Gradient,
    Constraints,
    Jacobian,
    Hessian,
}

impl Kind {
    fn name(self) -> &'static str {
        ["objective", "gradient", "constraints", "jacobian_values", "hessian_values"][self as usize]
    }
}

#[derive(Default)]
struct Stats {
    seconds: [f64; 5],
    calls: [usize; 5],
    failed: usize,
    last_error: Option<String>,
}

/// Evaluation statistics of a finished solve.
pub(crate) struct EvalReport {
    pub timing: Timing,
    pub counts: EvalCounts,
    pub last_error: Option<String>,
}

/// Instrumented access to the Nlp. Methods return `false` / `None` on failure, which is what
/// both solver interfaces expect; the reason is kept for the status message.
pub(crate) struct Evaluator<'a> {
    nlp: &'a dyn Nlp,
    pub info: &'a ProblemInfo,
    stats: RefCell<Stats>,
}

impl<'a> Evaluator<'a> {
    pub fn new(nlp: &'a dyn Nlp, info: &'a ProblemInfo) -> Self {
        Evaluator { nlp, info, stats: RefCell::new(Stats::default()) }
    }

    fn run(&self, kind: Kind, f: impl FnOnce() -> EvalResult) -> bool {
        let start = Instant::now();
        let result = guarded(kind.name(), f);
        let elapsed = start.elapsed().as_secs_f64();
        let mut s = self.stats.borrow_mut();
        s.seconds[kind as usize] += elapsed;
        s.calls[kind as usize] += 1;
        match result {
            Ok(()) => true,
            Err(why) => {
                s.failed += 1;
                s.last_error = Some(format!("{}: {why}", kind.name()));
                false
            }
        }
    }

    pub fn objective(&self, x: &[f64]) -> Option<f64> {
        let mut value = f64::NAN;
        let ok = self.run(Kind::Objective, || {
            let f = self.nlp.objective(x)?;
            if !f.is_finite() {
                return Err(format!("objective is {f}"));
            }
            value = f;
            Ok(())
        });
        ok.then_some(value)
    }

    pub fn gradient(&self, x: &[f64], grad: &mut [f64]) -> bool {
        self.run(Kind::Gradient, || {
            self.nlp.gradient(x, grad)?;
            check_finite(grad, |i| format!("df/d{}", var_label(self.nlp, i)))
        })
    }

    pub fn constraints(&self, x: &[f64], g: &mut [f64]) -> bool {
        self.run(Kind::Constraints, || {
            self.nlp.constraints(x, g)?;
            check_finite(g, |i| con_label(self.nlp, i))
        })
    }

    pub fn jacobian(&self, x: &[f64], values: &mut [f64]) -> bool {
        self.run(Kind::Jacobian, || {
            self.nlp.jacobian_values(x, values)?;
            let s = &self.info.jacobian;
            check_finite(values, |k| {
                format!("d{}/d{}", con_label(self.nlp, s.rows[k]), var_label(self.nlp, s.cols[k]))
            })
        })
    }

    pub fn hessian(&self, x: &[f64], obj_factor: f64, lambda: &[f64], values: &mut [f64]) -> bool {
        self.run(Kind::Hessian, || {
            let Some(s) = &self.info.hessian else {
                return Err("called although the Hessian is approximated".into());
            };
            self.nlp.hessian_values(x, obj_factor, lambda, values)?;
            check_finite(values, |k| {
                format!(
                    "Hessian entry ({}, {})",
                    var_label(self.nlp, s.rows[k]),
                    var_label(self.nlp, s.cols[k])
                )
            })
        })
    }

    pub fn last_error(&self) -> Option<String> {
        self.stats.borrow().last_error.clone()
    }

    pub fn report(&self) -> EvalReport {
        let s = self.stats.borrow();
        let [objective_s, gradient_s, constraints_s, jacobian_s, hessian_s] = s.seconds;
        let [objective, gradient, constraints, jacobian, hessian] = s.calls;
        EvalReport {
            timing: Timing {
                objective_s,
                gradient_s,
                constraints_s,
                jacobian_s,
                hessian_s,
                setup_s: self.info.setup_s,
                ..Timing::default()
            },
            counts: EvalCounts { objective, gradient, constraints, jacobian, hessian, failed: s.failed },
            last_error: s.last_error.clone(),
        }
    }
}
