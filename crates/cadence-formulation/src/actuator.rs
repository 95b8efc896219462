//! Task actuators: controls a task adds to the model as generalised forces (an ergometer's motor,
//! joint torques), beside the model's own actuators (`cadence_model::force::CoordinateActuator`,
//! read from the model file).

/// A torque (or force) actuator on one coordinate: generalised force `optimal_force * u`.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskActuator {
    pub name: String,
    pub coordinate: usize,
    pub optimal_force: f64,
    pub control_bounds: [f64; 2],
}
