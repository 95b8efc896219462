//! The nonlinear program as the solver sees it.
//!
//! `min f(x)  s.t.  g_l <= g(x) <= g_u,  x_l <= x <= x_u`, with a sparse constraint Jacobian
//! and a sparse lower-triangle Hessian of the Lagrangian `sigma f + lambda^T g`, both with a
//! structure fixed before the first iteration. Evaluations return `Err` with a reason when the
//! point cannot be evaluated; the solver then shortens the step or stops with that reason.

/// Sparse structure in triplet form (row, column); for the Hessian, only `row >= col`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sparsity {
    pub rows: Vec<usize>,
    pub cols: Vec<usize>,
}

impl Sparsity {
    pub fn nnz(&self) -> usize {
        self.rows.len()
    }
}

pub type EvalResult = Result<(), String>;

/// Each constraint's stage, from its variables' ([`Nlp::variable_stages`]): the latest of them,
/// or `None` (global) when its staged variables span more than two stages (periodicity,
/// integrals) or it has none. `rows`/`cols` are the Jacobian's pattern.
pub fn constraint_stages(var_stage: &[Option<usize>], n_cons: usize, rows: &[usize], cols: &[usize]) -> Vec<Option<usize>> {
    let (mut lo, mut hi) = (vec![usize::MAX; n_cons], vec![0usize; n_cons]);
    for (&row, &col) in rows.iter().zip(cols) {
        if let Some(stage) = var_stage[col] {
            lo[row] = lo[row].min(stage);
            hi[row] = hi[row].max(stage);
        }
    }
    (0..n_cons).map(|j| (lo[j] != usize::MAX && hi[j] - lo[j] <= 2).then_some(hi[j])).collect()
}

/// A nonlinear program. Implementations must be deterministic: the same `x` gives the same values.
pub trait Nlp: Sync {
    fn n_vars(&self) -> usize;
    fn n_cons(&self) -> usize;
    /// Variable bounds; use `f64::INFINITY` / `f64::NEG_INFINITY` for none.
    fn var_bounds(&self, lower: &mut [f64], upper: &mut [f64]);
    /// Constraint bounds; equal bounds make an equality.
    fn con_bounds(&self, lower: &mut [f64], upper: &mut [f64]);
    fn initial_point(&self, x: &mut [f64]);

    fn objective(&self, x: &[f64]) -> Result<f64, String>;
    fn gradient(&self, x: &[f64], grad: &mut [f64]) -> EvalResult;
    fn constraints(&self, x: &[f64], g: &mut [f64]) -> EvalResult;

    fn jacobian_sparsity(&self) -> Sparsity;
    /// Values in the order of [`Nlp::jacobian_sparsity`].
    fn jacobian_values(&self, x: &[f64], values: &mut [f64]) -> EvalResult;

    fn hessian_sparsity(&self) -> Sparsity;
    /// Values of the lower triangle of `obj_factor * H_f + sum lambda_i H_gi`, in the order of
    /// [`Nlp::hessian_sparsity`].
    fn hessian_values(&self, x: &[f64], obj_factor: f64, lambda: &[f64], values: &mut [f64]) -> EvalResult;

    /// Optional multipliers for a warm start (used only with `SolverOptions::warm_start`):
    /// fill `lambda` (one per constraint, sign as in `f + lambda^T g`) and the non-negative
    /// bound multipliers, and return `true`. The default supplies none.
    fn initial_multipliers(&self, _lambda: &mut [f64], _z_lower: &mut [f64], _z_upper: &mut [f64]) -> bool {
        false
    }

    /// Optional stage of each variable: the collocation point it belongs to, `None` for global
    /// variables (parameters, a free duration). A linear solver may order its KKT matrix by
    /// stage (`faer_ldlt`); the default gives none.
    fn variable_stages(&self) -> Option<Vec<Option<usize>>> {
        None
    }

    /// Optional variable names for messages (index -> name).
    fn variable_name(&self, _index: usize) -> Option<String> {
        None
    }
    /// Optional constraint names for messages.
    fn constraint_name(&self, _index: usize) -> Option<String> {
        None
    }
}
