//! Coordinate actuators: the controls a formulation adds as generalised forces.

/// A torque (or force) actuator on one coordinate: generalised force `optimal_force * u`.
#[derive(Clone, Debug, PartialEq)]
pub struct CoordinateActuator {
    pub name: String,
    pub coordinate: usize,
    pub optimal_force: f64,
    pub control_bounds: [f64; 2],
}
