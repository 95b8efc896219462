//! The equilibrium of one independent coordinate with the motion prescribed:
//! `sum_actuators F_opt u + sum_muscles F_t r - Q_required = 0`.
//!
//! Lengths, speeds, moment arms and `Q_required` are the point's constants (the block's
//! parameters); the muscle force is the muscle model itself, generic over the scalar. Most
//! muscles' tension is affine in the variable the block reads, computed once per point by the
//! muscle model (`MusclePoint::tension`):
//! - a DeGrooteFregly2016 muscle with a rigid tendon reads its activation:
//!   `F = F_max (a f_L f_V + f_PE + damping v) cos(alpha)` (De Groote et al. 2016);
//! - a compliant tendon reads its normalised tendon force `f_t`: `F = F_max f_t` (its
//!   fibre-tendon equilibrium is a separate constraint, [`TendonEquilibrium`]).
//!
//! A block whose inputs are all affine is linear, and the solver's Hessian has nothing from it.
//! Other rigid tendons (Millard, Thelen) are evaluated in full.

use super::prescribed::Prescribed;
use cadence_model::ad::VectorFn;
use cadence_model::model::Model;
use cadence_model::Real;
use std::sync::Arc;

/// One input of a [`Balance`] block.
#[derive(Clone, Debug, PartialEq)]
pub enum BalanceInput {
    /// A control with this optimal force.
    Actuator { optimal_force: f64 },
    /// A muscle's tension variable (activation for a rigid tendon, normalised tendon force for
    /// a compliant one); `affine` when its tension is affine in it.
    Muscle { muscle: usize, affine: bool },
}

pub struct Balance {
    pub model: Arc<Model>,
    /// The coordinate's row.
    pub row: usize,
    pub inputs: Vec<BalanceInput>,
}

impl Balance {
    /// True when `muscle`'s tension is affine in its tension variable.
    pub fn is_affine(model: &Model, muscle: usize) -> bool {
        let m = &model.muscles[muscle];
        m.compliant() || matches!(m.model, cadence_model::model::MuscleModel::DeGrooteFregly2016(_))
    }

    /// The block's parameters at problem time `t`: `Q_required`, then per muscle input its
    /// generalised force at 0 and its slope (affine), or its length, lengthening speed and
    /// moment arm. An instant that cannot be evaluated (outside the data) gives NaN, which the
    /// solver reports as an evaluation error.
    pub fn params(&self, pre: &Prescribed, t: f64) -> Vec<f64> {
        let n = 1 + 3 * self.inputs.len();
        let Ok(p) = pre.at(t) else { return vec![f64::NAN; n] };
        let mut out = vec![p.required[self.row]];
        for input in &self.inputs {
            let BalanceInput::Muscle { muscle, affine } = *input else { continue };
            let mp = &p.muscles[muscle];
            let r = mp.moment_arms[self.row];
            if affine {
                out.extend([mp.tension[0] * r, mp.tension[1] * r]);
            } else {
                out.extend([mp.length, mp.lengthening_speed, r]);
            }
        }
        out
    }
}

impl VectorFn for Balance {
    fn n_in(&self) -> usize {
        self.inputs.len()
    }
    fn n_out(&self) -> usize {
        1
    }
    fn is_linear(&self) -> bool {
        self.inputs.iter().all(|i| !matches!(i, BalanceInput::Muscle { affine: false, .. }))
    }
    /// `p` is `[t, Q_required, then per muscle input (Q at 0, its slope) or (l, v, r)]`.
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let mut sum = T::cst(-p[1]);
        let mut k = 2;
        for (input, &xi) in self.inputs.iter().zip(x) {
            match *input {
                BalanceInput::Actuator { optimal_force } => sum += xi * optimal_force,
                BalanceInput::Muscle { affine: true, .. } => {
                    sum += xi * p[k + 1] + p[k];
                    k += 2;
                }
                BalanceInput::Muscle { muscle, affine: false } => {
                    let (l, v, r) = (p[k], p[k + 1], p[k + 2]);
                    k += 3;
                    let f = self.model.muscles[muscle].rigid(xi, T::cst(l), T::cst(v)).tendon_force;
                    sum += f * r;
                }
            }
        }
        out[0] = sum;
    }
}

/// A compliant tendon's fibre-tendon force equilibrium (De Groote et al. 2016's implicit form,
/// Moco's `implicit` tendon compliance dynamics): inputs `a, f_t, df_t/dt`, parameters
/// `[t, l_MT, v_MT]`; output the muscle model's residual, driven to 0.
pub struct TendonEquilibrium {
    pub model: Arc<Model>,
    pub muscle: usize,
}

impl TendonEquilibrium {
    /// `[l_MT, v_MT]` at problem time `t` (NaN where it cannot be evaluated).
    pub fn params(&self, pre: &Prescribed, t: f64) -> Vec<f64> {
        match pre.at(t) {
            Ok(p) => vec![p.muscles[self.muscle].length, p.muscles[self.muscle].lengthening_speed],
            Err(_) => vec![f64::NAN; 2],
        }
    }
}

impl VectorFn for TendonEquilibrium {
    fn n_in(&self) -> usize {
        3
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let m = &self.model.muscles[self.muscle];
        out[0] = m.compliant_implicit(x[0], T::cst(p[1]), T::cst(p[2]), x[1], x[2]).equilibrium_residual;
    }
}
