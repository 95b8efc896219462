//! The equilibrium of one independent coordinate with the motion prescribed:
//! `sum_actuators F_opt u + sum_muscles F_t(a; l, v) r - Q_required = 0`.
//!
//! Lengths, speeds, moment arms and `Q_required` are the point's constants (the block's
//! parameters); the muscle force is the muscle model itself, generic over the scalar. A
//! DeGrooteFregly2016 muscle with a rigid tendon is affine in its activation
//! (`F = F_max (a f_L f_V + f_PE + damping v) cos(alpha)`, De Groote et al. 2016), so its
//! force at activation 0 and 1, computed once per point by that same model, is all the block
//! needs: the block is then linear, and the solver's Hessian has nothing from it.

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
    /// The activation of this muscle (rigid tendon).
    Muscle(usize),
}

pub struct Balance {
    pub model: Arc<Model>,
    /// The coordinate's row.
    pub row: usize,
    pub inputs: Vec<BalanceInput>,
    /// Every muscle input is affine in activation (see the module note).
    pub affine: bool,
}

impl Balance {
    /// True when `muscle`'s tendon force is affine in its activation.
    pub fn is_affine(model: &Model, muscle: usize) -> bool {
        let m = &model.muscles[muscle];
        matches!(m.model, cadence_model::model::MuscleModel::DeGrooteFregly2016(_)) && !m.compliant()
    }

    /// The block's parameters at problem time `t`: `Q_required`, then per muscle input its
    /// generalised force at activation 0 and its increase to activation 1 (`affine`), or its
    /// length, lengthening speed and moment arm. An instant that cannot be evaluated (outside
    /// the data) gives NaN, which the solver reports as an evaluation error.
    pub fn params(&self, pre: &Prescribed, t: f64) -> Vec<f64> {
        let n = 1 + 3 * self.inputs.len();
        let Ok(p) = pre.at(t) else { return vec![f64::NAN; n] };
        let mut out = vec![p.required[self.row]];
        for input in &self.inputs {
            let BalanceInput::Muscle(m) = *input else { continue };
            let mp = &p.muscles[m];
            let r = mp.moment_arms[self.row];
            if self.affine {
                out.extend([mp.tension_at_zero * r, mp.tension_slope * r]);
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
        self.affine
    }
    /// `p` is `[t, Q_required, then per muscle input (Q at a = 0, its slope) or (l, v, r)]`.
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let mut sum = T::cst(-p[1]);
        let mut k = 2;
        for (input, &xi) in self.inputs.iter().zip(x) {
            match input {
                BalanceInput::Actuator { optimal_force } => sum += xi * *optimal_force,
                BalanceInput::Muscle(_) if self.affine => {
                    sum += xi * p[k + 1] + p[k];
                    k += 2;
                }
                BalanceInput::Muscle(m) => {
                    let (l, v, r) = (p[k], p[k + 1], p[k + 2]);
                    k += 3;
                    let f = self.model.muscles[*m].rigid(xi, T::cst(l), T::cst(v)).tendon_force;
                    sum += f * r;
                }
            }
        }
        out[0] = sum;
    }
}
