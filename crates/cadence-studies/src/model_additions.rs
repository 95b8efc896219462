//! Model edits that make a torque-driven (skeletal) model from a muscle-driven one, as Moco's
//! ModelProcessor and a few lines of OpenSim's API would: `model.remove_muscles` (Moco's
//! `ModOpRemoveMuscles`), `[[model.coordinate_actuators]]` (a `CoordinateActuator`, or with
//! `activation_time_constant_s` an `ActivationCoordinateActuator`, per named coordinate) and
//! `[[model.coordinate_forces]]` (an `ExpressionBasedCoordinateForce`: passive joint torques).

use cadence_model::expression::Expression;
use cadence_model::force::{ActuatorActivation, CoordinateActuator, ExpressionCoordinateForce, ForceElement};
use cadence_model::model::Model;
use serde::{Deserialize, Serialize};

/// One `[[model.coordinate_actuators]]`: an actuator named `tau_<coordinate>` on each coordinate,
/// generalised force `optimal_force * u` (or `optimal_force * a` with first-order activation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AddedActuators {
    pub coordinates: Vec<String>,
    /// N m per unit control (N for a translation).
    pub optimal_force: f64,
    #[serde(default = "unit_range")]
    pub control_range: [f64; 2],
    /// First-order activation `da/dt = (u - a) / tau` (OpenSim's
    /// `ActivationCoordinateActuator`); absent: the force follows the control at once.
    pub activation_time_constant_s: Option<f64>,
}

fn unit_range() -> [f64; 2] {
    [-1.0, 1.0]
}

/// One `[[model.coordinate_forces]]`: OpenSim's `ExpressionBasedCoordinateForce`, a generalised
/// force on one coordinate given by an expression of `q` and `qdot`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AddedCoordinateForce {
    pub coordinate: String,
    /// OpenSim's expression syntax, in the coordinate's units (rad, rad/s; N m).
    pub expression: String,
    /// Default `passive_<coordinate>`.
    pub name: Option<String>,
}

fn coordinate(model: &Model, key: &str, name: &str) -> Result<usize, String> {
    let mb = &model.multibody;
    mb.coordinate_index(name).ok_or_else(|| {
        let names: Vec<&str> = mb.coordinates.iter().map(|c| c.name.as_str()).collect();
        format!("{key}: the model has no coordinate '{name}' (it has {})", names.join(", "))
    })
}

fn check_unique(model: &Model, key: &str, name: &str) -> Result<(), String> {
    if model.forces.iter().any(|f| f.name() == name) || model.muscles.iter().any(|m| m.name == name) {
        return Err(format!("{key}: the model already has a force named '{name}'"));
    }
    Ok(())
}

/// Remove every muscle, and the metabolics probes over them. A model with no muscles is an
/// error: the option would do nothing.
pub fn remove_muscles(model: &mut Model) -> Result<(), String> {
    if model.muscles.is_empty() {
        return Err("model.remove_muscles: the model has no muscles to remove".into());
    }
    model.muscles.clear();
    model.metabolics.clear();
    Ok(())
}

/// Add the actuators of one `[[model.coordinate_actuators]]` entry (`index` for messages).
pub fn add_coordinate_actuators(model: &mut Model, spec: &AddedActuators, index: usize) -> Result<(), String> {
    let key = format!("model.coordinate_actuators[{index}]");
    if spec.coordinates.is_empty() {
        return Err(format!("{key}.coordinates: empty; name the coordinates to actuate"));
    }
    if !(spec.optimal_force.is_finite() && spec.optimal_force > 0.0 && spec.optimal_force <= 1e6) {
        return Err(format!("{key}.optimal_force = {} is out of range: expected a number in (0, 1e6]", spec.optimal_force));
    }
    let [lo, hi] = spec.control_range;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(format!("{key}.control_range = [{lo}, {hi}]: expected two finite numbers, lower below upper"));
    }
    let activation = match spec.activation_time_constant_s {
        Some(t) if !(t.is_finite() && t > 0.0 && t <= 10.0) => {
            return Err(format!("{key}.activation_time_constant_s = {t} is out of range: expected a number in (0, 10] (s)"));
        }
        Some(t) => Some(ActuatorActivation { time_constant: t, default_activation: 0.0f64.clamp(lo, hi) }),
        None => None,
    };
    for name in &spec.coordinates {
        let c = coordinate(model, &format!("{key}.coordinates"), name)?;
        let actuator = format!("tau_{name}");
        check_unique(model, &format!("{key}.coordinates"), &actuator)?;
        model.forces.push(ForceElement::CoordinateActuator(CoordinateActuator { name: actuator, coordinate: c, optimal_force: spec.optimal_force, control_range: spec.control_range, activation: activation.clone() }));
    }
    Ok(())
}

/// Add one `[[model.coordinate_forces]]` entry.
pub fn add_coordinate_force(model: &mut Model, spec: &AddedCoordinateForce, index: usize) -> Result<(), String> {
    let key = format!("model.coordinate_forces[{index}]");
    let c = coordinate(model, &format!("{key}.coordinate"), &spec.coordinate)?;
    let expression = Expression::parse(&spec.expression, &["q", "qdot"]).map_err(|e| format!("{key}.expression: {e}: '{}'", spec.expression))?;
    let name = spec.name.clone().unwrap_or_else(|| format!("passive_{}", spec.coordinate));
    check_unique(model, &format!("{key}.name"), &name)?;
    model.forces.push(ForceElement::ExpressionBasedCoordinateForce(ExpressionCoordinateForce { name, coordinate: c, text: spec.expression.clone(), expression }));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::{load, ModelEdits, ModelSource, ModelSpec, OsimFile};
    use std::path::PathBuf;

    fn gait_model() -> Option<PathBuf> {
        let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/moco-examples/example2DWalking/2D_gait.osim");
        if p.exists() {
            Some(p)
        } else {
            eprintln!("skipped: {} is missing", p.display());
            None
        }
    }

    /// The torque-driven edits on Moco's 2-D walking model: no muscles, one actuator per named
    /// coordinate with its activation, a passive torque that evaluates its expression; bad
    /// entries are refused with the key and what was expected.
    #[test]
    fn torque_driven_edits() {
        let Some(file) = gait_model() else { return };
        let actuators = AddedActuators { coordinates: vec!["knee_angle_r".into(), "knee_angle_l".into()], optimal_force: 150.0, control_range: [-1.0, 1.0], activation_time_constant_s: Some(0.035) };
        let passive = AddedCoordinateForce { coordinate: "knee_angle_r".into(), expression: "-6.09*exp(33.94*(q-0.13))+11.03*exp(-11.33*(q+2.4))-0.1*qdot".into(), name: None };
        let spec = |edits: ModelEdits| ModelSpec { source: ModelSource::Osim(OsimFile { file: file.clone(), ..Default::default() }), edits };
        let edits = ModelEdits { remove_muscles: true, coordinate_actuators: vec![actuators.clone()], coordinate_forces: vec![passive.clone()], ..Default::default() };
        let model = load(&spec(edits.clone())).unwrap().model;
        assert!(model.muscles.is_empty());
        let knee = model.multibody.coordinate_index("knee_angle_r").unwrap();
        let tau = model.forces.iter().find_map(|f| match f {
            ForceElement::CoordinateActuator(a) if a.name == "tau_knee_angle_r" => Some(a.clone()),
            _ => None,
        });
        let tau = tau.expect("tau_knee_angle_r");
        assert_eq!((tau.coordinate, tau.optimal_force, tau.activation.as_ref().map(|a| a.time_constant)), (knee, 150.0, Some(0.035)));
        let f = model.forces.iter().find_map(|f| match f {
            ForceElement::ExpressionBasedCoordinateForce(e) if e.name == "passive_knee_angle_r" => Some(e.clone()),
            _ => None,
        });
        let f = f.expect("passive_knee_angle_r");
        let (q, qd) = (-0.5f64, 2.0f64);
        let expected = -6.09 * (33.94 * (q - 0.13)).exp() + 11.03 * (-11.33 * (q + 2.4)).exp() - 0.1 * qd;
        assert_eq!((f.coordinate, f.expression.eval(&[q, qd])), (knee, expected));

        let err = |e: ModelEdits| load(&spec(e)).err().unwrap();
        let twice = ModelEdits { remove_muscles: true, coordinate_actuators: vec![actuators.clone(), actuators.clone()], ..Default::default() };
        assert!(err(twice).contains("model.coordinate_actuators[1].coordinates: the model already has a force named 'tau_knee_angle_r'"));
        let unknown = AddedActuators { coordinates: vec!["knee".into()], ..actuators.clone() };
        let e = err(ModelEdits { coordinate_actuators: vec![unknown], ..Default::default() });
        assert!(e.contains("no coordinate 'knee'") && e.contains("knee_angle_r"), "{e}");
        let slow = AddedActuators { activation_time_constant_s: Some(0.0), ..actuators.clone() };
        assert!(err(ModelEdits { coordinate_actuators: vec![slow], ..Default::default() }).contains("activation_time_constant_s = 0 is out of range"));
        let bad = AddedCoordinateForce { expression: "-6.09*exp(33.94*(x-0.13))".into(), ..passive };
        let e = err(ModelEdits { coordinate_forces: vec![bad], ..Default::default() });
        assert!(e.starts_with("model.coordinate_forces[0].expression: ") && e.contains("x"), "{e}");
        let mut none = model.clone();
        assert!(remove_muscles(&mut none).unwrap_err().contains("no muscles to remove"));
    }
}
