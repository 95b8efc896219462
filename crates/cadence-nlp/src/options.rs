//! Solver options shared by all backends.
//!
//! Defaults are IPOPT's own (3.11–3.14), so a study file that sets nothing behaves like plain
//! IPOPT, except `print_level = 0`: Cadence prints its own progress line from the iteration
//! callback, and a second table from the solver would only be noise.

use serde::{Deserialize, Serialize};

/// Which interior-point implementation solves the NLP.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The pure-Rust `ripopt` crate (always available).
    #[default]
    Ripopt,
    /// COIN-OR IPOPT through its C interface; needs the `ipopt` cargo feature.
    Ipopt,
    /// The pure-Rust IPOPT port `pounce` (always built).
    Pounce,
}

/// Second derivatives: the exact Hessian of the Lagrangian from [`crate::Nlp::hessian_values`],
/// or a limited-memory quasi-Newton approximation (the Nlp's Hessian is then never called).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HessianMode {
    #[default]
    Exact,
    LimitedMemory,
}

/// Barrier parameter update (IPOPT's `mu_strategy`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MuStrategy {
    /// Fiacco–McCormick: decrease mu once the barrier problem is solved well enough.
    #[default]
    Monotone,
    /// Choose mu each iteration from the complementarity (often fewer iterations on OCPs).
    Adaptive,
}

/// The sparse LDLᵀ pounce factors its KKT systems with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PounceLinearSolver {
    /// feral 0.22's multifrontal LDLᵀ (pounce's own default).
    #[default]
    Feral,
    /// faer 0.24's supernodal LDLᵀ with Bunch-Kaufman pivoting inside supernodes (`faer_ldlt.rs`).
    Faer,
}

/// How ripopt solves the KKT system. IPOPT chooses its own through `ipopt_linear_solver`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LinearSolver {
    /// Sparse multifrontal LDLᵀ with inertia (dense Bunch–Kaufman for tiny systems).
    #[default]
    Direct,
    /// MINRES with an incomplete LDLᵀ preconditioner.
    Iterative,
    /// Direct first, switching to iterative when factorizations fail or get slow.
    Hybrid,
}

/// Options of [`crate::solve`]. Unknown keys are rejected when deserializing, so a typo in a
/// study file is an error instead of a silently ignored setting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverOptions {
    pub backend: Backend,
    /// Desired (scaled) overall NLP error.
    pub tol: f64,
    /// "Acceptable" level: the solve stops as `Acceptable` after `acceptable_iter` consecutive
    /// iterates below it. ripopt 0.8 fixes this at 1e-6 (a warning says so if you change it).
    pub acceptable_tol: f64,
    /// Consecutive acceptable iterates needed for the `Acceptable` exit; 0 disables it.
    pub acceptable_iter: usize,
    /// Absolute (unscaled) tolerances that must also hold at `Optimal`.
    pub constr_viol_tol: f64,
    pub dual_inf_tol: f64,
    pub compl_inf_tol: f64,
    pub max_iter: usize,
    /// Wall-clock limit in seconds; `None` for no limit.
    pub max_wall_time_s: Option<f64>,
    pub hessian: HessianMode,
    pub mu_strategy: MuStrategy,
    /// Initial barrier parameter; `None` keeps the backend default (0.1).
    pub mu_init: Option<f64>,
    /// Minimum absolute / relative distance of the initial point from its bounds.
    pub bound_push: f64,
    pub bound_frac: f64,
    /// Start from the multipliers of [`crate::Nlp::initial_multipliers`] (when it supplies them)
    /// with the smaller warm-start bound push, instead of the cold-start estimate.
    pub warm_start: bool,
    /// Solver log verbosity, passed through to the backend (0 = silent ... 5 = IPOPT's usual
    /// table, up to 12 for IPOPT).
    pub print_level: u8,
    /// ripopt only: KKT solver.
    pub linear_solver: LinearSolver,
    /// IPOPT only: its `linear_solver` option (Debian's build has "mumps").
    pub ipopt_linear_solver: String,
    /// pounce only: iterative refinement inside every back-solve of its sparse LDLᵀ (feral's
    /// `feral_refine`). Off by default: pounce refines the unreduced Newton system itself, as
    /// IPOPT does, and the nested loop cost a third of each iteration on the gait predictions
    /// (docs/gait.md).
    pub feral_refine: bool,
    /// pounce only: the sparse LDLᵀ of its KKT systems.
    pub pounce_linear_solver: PounceLinearSolver,
    /// pounce only: its `neg_curv_escapes`, how many times a converged point whose reduced
    /// Hessian is indefinite may be left along a direction of negative curvature (pounce's
    /// default 1; 0 reports the first-order point as IPOPT does). The test costs a factorisation
    /// at every converged point, and an escape attempt up to 30 more iterations.
    pub pounce_neg_curv_escapes: u32,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            backend: Backend::Ripopt,
            tol: 1e-8,
            acceptable_tol: 1e-6,
            acceptable_iter: 15,
            constr_viol_tol: 1e-4,
            dual_inf_tol: 1.0,
            compl_inf_tol: 1e-4,
            max_iter: 1000,
            max_wall_time_s: None,
            hessian: HessianMode::Exact,
            mu_strategy: MuStrategy::Monotone,
            mu_init: None,
            bound_push: 1e-2,
            bound_frac: 1e-2,
            warm_start: false,
            print_level: 0,
            linear_solver: LinearSolver::Direct,
            ipopt_linear_solver: "mumps".to_string(),
            feral_refine: false,
            pounce_linear_solver: PounceLinearSolver::Feral,
            pounce_neg_curv_escapes: 1,
        }
    }
}

impl SolverOptions {
    /// Reasons these options cannot be used, or an empty list. Checked by [`crate::solve`]
    /// before anything runs, so bad values become `Status::InvalidOption` instead of a panic
    /// or an undefined backend behaviour.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        let positive = [
            ("tol", self.tol),
            ("acceptable_tol", self.acceptable_tol),
            ("constr_viol_tol", self.constr_viol_tol),
            ("dual_inf_tol", self.dual_inf_tol),
            ("compl_inf_tol", self.compl_inf_tol),
            ("bound_push", self.bound_push),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                out.push(format!("{name} must be a positive finite number, found {value}"));
            }
        }
        if !(self.bound_frac.is_finite() && self.bound_frac > 0.0 && self.bound_frac <= 0.5) {
            out.push(format!("bound_frac must be in (0, 0.5], found {}", self.bound_frac));
        }
        if let Some(mu) = self.mu_init {
            if !(mu.is_finite() && mu > 0.0) {
                out.push(format!("mu_init must be a positive finite number, found {mu}"));
            }
        }
        if let Some(t) = self.max_wall_time_s {
            if t.is_nan() || t <= 0.0 {
                out.push(format!("max_wall_time_s must be positive, found {t}"));
            }
        }
        if self.max_iter > i32::MAX as usize {
            out.push(format!("max_iter must be at most {}, found {}", i32::MAX, self.max_iter));
        }
        if self.ipopt_linear_solver.is_empty() || self.ipopt_linear_solver.contains('\0') {
            out.push(format!("ipopt_linear_solver is not a valid name: {:?}", self.ipopt_linear_solver));
        }
        out
    }
}
