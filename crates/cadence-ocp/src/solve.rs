//! Solving a transcribed problem and reading the answer back as trajectories.

use crate::transcription::Transcription;
use crate::trajectory::Trajectory;
use cadence_nlp::{Iteration, Nlp, SolverOptions, Solution, Status, Timing};

/// The result of an optimal control solve. On failure `trajectory` holds the last iterate.
#[derive(Clone, Debug)]
pub struct OcpSolution {
    pub status: Status,
    pub iterations: usize,
    pub objective: f64,
    /// Objective terms by name, in the order the problem declared them.
    pub terms: Vec<(String, f64)>,
    pub trajectory: Trajectory,
    /// Largest bound violation of any constraint row at the returned point, and that row's name.
    pub max_violation: f64,
    pub worst_constraint: String,
    pub timing: Timing,
    pub x: Vec<f64>,
    pub size: ProblemSize,
    pub nlp: Solution,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ProblemSize {
    pub variables: usize,
    pub constraints: usize,
    pub jacobian_nonzeros: usize,
    pub hessian_nonzeros: usize,
    pub block_instances: usize,
}

impl Transcription {
    pub fn size(&self) -> ProblemSize {
        ProblemSize {
            variables: self.nlp.n_vars(),
            constraints: self.nlp.n_cons(),
            jacobian_nonzeros: self.nlp.jacobian_sparsity().nnz(),
            hessian_nonzeros: self.nlp.hessian_sparsity().nnz(),
            block_instances: self.nlp.n_instances(),
        }
    }

    /// Largest violation of the constraint bounds at `x`, with the row's name.
    pub fn max_violation(&self, x: &[f64]) -> (f64, String) {
        let g = self.nlp.constraint_values(x);
        let mut worst = (0.0, String::new());
        for (i, v) in g.iter().enumerate() {
            let viol = (self.nlp.row_lower[i] - v).max(v - self.nlp.row_upper[i]).max(0.0);
            let viol = if v.is_finite() { viol } else { f64::INFINITY };
            if viol > worst.0 {
                worst = (viol, self.nlp.row_names[i].clone());
            }
        }
        worst
    }

    pub fn solve(&self, options: &SolverOptions, on_iteration: &mut dyn FnMut(&Iteration) -> bool) -> OcpSolution {
        let sol = cadence_nlp::solve(&self.nlp, options, on_iteration);
        let terms = self.nlp.objective_terms(&sol.x);
        let (max_violation, worst_constraint) = self.max_violation(&sol.x);
        OcpSolution {
            status: sol.status.clone(),
            iterations: sol.iterations,
            objective: terms.iter().sum(),
            terms: self.nlp.term_names.iter().cloned().zip(terms).collect(),
            trajectory: self.trajectory(&sol.x),
            max_violation,
            worst_constraint,
            timing: sol.timing.clone(),
            x: sol.x.clone(),
            size: self.size(),
            nlp: sol,
        }
    }
}
