//! What a solve returns: status, last iterate, multipliers, per-iteration data and timing.

use serde::Serialize;

use crate::options::Backend;

/// One solver iteration, as IPOPT's intermediate callback reports it.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Iteration {
    /// Iteration number; 0 is the initial point. In the restoration phase ripopt counts the
    /// restoration iterations from 0 again, IPOPT continues its global count.
    pub iter: usize,
    /// True while the solver is in its feasibility restoration phase (then `objective` is the
    /// restoration objective, not the NLP's).
    pub restoration: bool,
    /// Unscaled objective of the current iterate.
    pub objective: f64,
    /// Primal infeasibility (max constraint violation).
    pub inf_pr: f64,
    /// Dual infeasibility (scaled, as in IPOPT's table).
    pub inf_du: f64,
    /// Barrier parameter.
    pub mu: f64,
    /// Infinity norm of the primal step.
    pub d_norm: f64,
    /// Hessian regularization added to make the KKT inertia right (0 when none).
    pub regularization: f64,
    pub alpha_pr: f64,
    pub alpha_du: f64,
    /// Backtracking line-search trials for the accepted step.
    pub ls_trials: usize,
    /// Wall time since [`crate::solve`] was called.
    pub elapsed_s: f64,
}

/// Why a solve ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Status {
    /// Converged to `tol` and the absolute tolerances.
    Optimal,
    /// Converged only to the acceptable level for `acceptable_iter` consecutive iterations.
    Acceptable,
    MaxIterations,
    MaxTime,
    /// The solver converged to a point of local infeasibility.
    Infeasible,
    RestorationFailed,
    /// The NLP could not be evaluated at an iterate; the text says which function and why.
    EvaluationError(String),
    /// Factorization or step computation failed.
    NumericalError,
    /// The iteration callback returned `false`.
    UserStop,
    /// The iterates grew without bound (the problem may be unbounded).
    Diverging,
    /// The search direction became too small to make progress.
    TinyStep,
    /// The Nlp is inconsistent (sizes, sparsity indices, bounds, initial point); nothing ran.
    InvalidProblem(String),
    /// The options are unusable with the chosen backend; nothing ran.
    InvalidOption(String),
    Other(String),
}

impl Status {
    /// True for `Optimal` and `Acceptable`.
    pub fn is_success(&self) -> bool {
        matches!(self, Status::Optimal | Status::Acceptable)
    }

    /// One sentence for a user: what happened, and for failures what usually helps.
    pub fn describe(&self) -> String {
        match self {
            Status::Optimal => "Optimal solution found: all convergence tolerances are met.".into(),
            Status::Acceptable => "Solved to the acceptable level only: the tolerance `tol` was not \
                reached but the iterates stayed below `acceptable_tol`; check the result, or tighten \
                scaling and retry."
                .into(),
            Status::MaxIterations => "Iteration limit reached before convergence; the last iterate is \
                kept. Increase max_iter, improve the initial guess, or warm start from this result."
                .into(),
            Status::MaxTime => "Wall-time limit reached before convergence; the last iterate is kept."
                .into(),
            Status::Infeasible => "Converged to a point of local infeasibility: the constraints could \
                not be satisfied from this start. Check bounds and constraints for conflicts, or try \
                another initial guess."
                .into(),
            Status::RestorationFailed => "Restoration phase failed: the solver could not find a less \
                infeasible point to continue from. Often a sign of inconsistent constraints, bad \
                scaling or an initial guess far from feasible."
                .into(),
            Status::EvaluationError(why) => format!(
                "The problem could not be evaluated at an iterate ({why}); the solver cannot continue \
                 from there."
            ),
            Status::NumericalError => "Numerical difficulties in the step computation (the KKT system \
                could not be factorized reliably). Check for redundant constraints or poor scaling."
                .into(),
            Status::UserStop => "Stopped by the iteration callback.".into(),
            Status::Diverging => "Iterates diverged (grew beyond 1e20): the problem may be unbounded; \
                add bounds on the variables."
                .into(),
            Status::TinyStep => "The search direction became too small to make progress; the last \
                iterate may be close to a solution but did not meet the tolerances."
                .into(),
            Status::InvalidProblem(why) => format!("The problem definition is invalid: {why}"),
            Status::InvalidOption(why) => format!("Invalid solver option: {why}"),
            Status::Other(why) => format!("The solver stopped: {why}"),
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.describe())
    }
}

/// Where the wall time of a solve went. Evaluation times are measured around each call into
/// the [`crate::Nlp`]; `solver_s` is the remainder: linear algebra, line search and the rest of
/// the interior-point bookkeeping.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Timing {
    pub total_s: f64,
    pub objective_s: f64,
    pub gradient_s: f64,
    pub constraints_s: f64,
    pub jacobian_s: f64,
    pub hessian_s: f64,
    /// Bounds, initial point and the two sparsity structures (queried once per solve).
    pub setup_s: f64,
    /// `total_s` minus all of the above.
    pub solver_s: f64,
}

impl Timing {
    /// Time spent inside the Nlp.
    pub fn evaluation_s(&self) -> f64 {
        self.objective_s + self.gradient_s + self.constraints_s + self.jacobian_s + self.hessian_s + self.setup_s
    }
}

/// Number of calls into the Nlp, by function; `failed` counts calls that returned `Err`
/// (including non-finite values and panics).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct EvalCounts {
    pub objective: usize,
    pub gradient: usize,
    pub constraints: usize,
    pub jacobian: usize,
    pub hessian: usize,
    pub failed: usize,
}

/// Result of [`crate::solve`]. `x` is always the last iterate, also when the solve failed, so a
/// failed run can be inspected or used as the next initial guess.
#[derive(Clone, Debug, Serialize)]
pub struct Solution {
    pub status: Status,
    pub backend: Backend,
    pub x: Vec<f64>,
    /// Objective at `x` (NaN when it could not be evaluated). After a failure it is evaluated
    /// again at `x` by us, as are the constraints, so both always belong to `x`.
    pub objective: f64,
    /// Constraint values g(x) (NaN when they could not be evaluated).
    pub constraints: Vec<f64>,
    /// Multipliers of g, with the sign convention L = f + λᵀg.
    pub constraint_multipliers: Vec<f64>,
    /// Multipliers of the lower / upper variable bounds (non-negative).
    pub bound_multipliers_lower: Vec<f64>,
    pub bound_multipliers_upper: Vec<f64>,
    /// Iterations of the main algorithm as the backend counts them (see [`crate::solve`]).
    pub iterations: usize,
    pub timing: Timing,
    pub evaluations: EvalCounts,
    /// The last evaluation error, also when the solver recovered from it (line-search trials
    /// are allowed to fail).
    pub last_eval_error: Option<String>,
    /// Options that the backend could not honour, and similar notes.
    pub warnings: Vec<String>,
}
