//! Controls that a model's controllers set (OpenSim PrescribedController): each tied to its
//! function of time at every collocation point. Moco takes the controls of controlled actuators
//! from their controller instead of optimising them; a tie per point gives the same problem.

use cadence_model::ad::VectorFn;
use cadence_model::model::Model;
use cadence_model::Real;
use cadence_ocp::{Duration, PathConstraint, Points, Problem, Term, VarRef};
use std::sync::Arc;

/// `out = u - p[1]`: a control minus its prescribed value at the point's time (`p[0]`).
struct ControlMinusPrescribed;

impl VectorFn for ControlMinusPrescribed {
    fn n_in(&self) -> usize {
        1
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        out[0] = x[0] - p[1];
    }
    fn is_linear(&self) -> bool {
        true
    }
}

/// Tie each of `model.prescribed_controls` to its function of time, the model's time being the
/// problem's plus `time_offset`. `controls` names the problem's controls (muscle excitations,
/// actuator controls) with their indices. Returns the
/// indices tied. A controlled actuator the problem has no control for, and a free duration
/// (whose node times are not known in advance), are errors.
pub fn prescribe_controls(prob: &mut Problem, model: &Model, controls: &[(&str, usize)], time_offset: f64) -> Result<Vec<usize>, String> {
    let mut tied = vec![];
    for c in &model.prescribed_controls {
        if let Duration::Free { .. } = prob.duration {
            return Err(format!(
                "controller '{}' sets the control of '{}' as a function of time, which needs a fixed duration (this problem's duration is free)",
                c.controller, c.actuator
            ));
        }
        let Some(&(_, u)) = controls.iter().find(|(n, _)| *n == c.actuator) else {
            let names: Vec<&str> = controls.iter().map(|(n, _)| *n).collect();
            return Err(format!(
                "controller '{}' sets the control of '{}', which this problem has no control for (its controls: {})",
                c.controller,
                c.actuator,
                names.join(", ")
            ));
        };
        let f = c.function.clone();
        let term = Term::new(format!("prescribed control {}", c.actuator), Arc::new(ControlMinusPrescribed), vec![VarRef::Control(u)])
            .with_params(Arc::new(move |t| vec![f.value(t + time_offset)]));
        prob.path.push(PathConstraint::single(term, vec![0.0], vec![0.0], Points::All));
        tied.push(u);
    }
    Ok(tied)
}
