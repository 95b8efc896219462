//! Task actuators: controls a task adds to the model as generalised forces (an ergometer's motor,
//! joint torques), beside the model's own actuators (`cadence_model::force::CoordinateActuator`,
//! read from the model file).

use cadence_model::force::ActuatorActivation;

/// A torque (or force) actuator on one coordinate: generalised force `optimal_force * u`, or,
/// with [`TaskActuator::activation`] (OpenSim's `ActivationCoordinateActuator`),
/// `optimal_force * a` with the activation state `da/dt = (u - a) / tau`.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskActuator {
    pub name: String,
    pub coordinate: usize,
    pub optimal_force: f64,
    /// Bounds of the control (and of the activation, when there is one).
    pub control_bounds: [f64; 2],
    pub activation: Option<ActuatorActivation>,
}

impl TaskActuator {
    /// An actuator whose force follows its control at once.
    pub fn direct(name: impl Into<String>, coordinate: usize, optimal_force: f64, control_bounds: [f64; 2]) -> TaskActuator {
        TaskActuator { name: name.into(), coordinate, optimal_force, control_bounds, activation: None }
    }
}
