//! Activation dynamics of one muscle, and of one actuator with first-order activation.

use cadence_model::ad::VectorFn;
use cadence_model::force::ActuatorActivation;
use cadence_model::model::Model;
use cadence_model::Real;
use std::sync::Arc;

/// Activation dynamics of one muscle: inputs `e, a`, output `da/dt`.
pub struct ActivationBlock {
    pub model: Arc<Model>,
    pub muscle: usize,
}

impl VectorFn for ActivationBlock {
    fn n_in(&self) -> usize {
        2
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        out[0] = self.model.muscles[self.muscle].activation.derivative(x[0], x[1]);
    }
}

/// First-order activation of an actuator (OpenSim's `ActivationCoordinateActuator`): inputs
/// `u, a`, output `da/dt = (u - a) / tau`.
pub struct ActuatorActivationBlock(pub ActuatorActivation);

impl VectorFn for ActuatorActivationBlock {
    fn n_in(&self) -> usize {
        2
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        out[0] = self.0.rate(x[0], x[1]);
    }
}
