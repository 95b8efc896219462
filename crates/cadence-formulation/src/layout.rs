//! Where the formulation's variables are in the problem, and how the model's coordinates group
//! into blocks.

use crate::actuator::TaskActuator;
use cadence_model::model::Model;
use cadence_model::multibody::Multibody;

/// Indices of the formulation's variables in the problem.
#[derive(Clone, Debug, Default)]
pub struct VariableLayout {
    pub q: Vec<usize>,
    pub qd: Vec<usize>,
    pub a: Vec<usize>,
    /// Normalised tendon force state per muscle (compliant muscles only).
    pub ft: Vec<Option<usize>>,
    pub qdd: Vec<usize>,
    pub e: Vec<usize>,
    pub dft: Vec<Option<usize>>,
    /// Per constraint, one multiplier control per direction.
    pub lambda: Vec<Vec<usize>>,
    /// Multipliers of the welds, couplers and points on lines (`Model::holonomic` order).
    pub holonomic_lambda: Vec<Vec<usize>>,
    /// Controls tied to a model controller's function of time (`Model::prescribed_controls`).
    pub prescribed_controls: Vec<usize>,
    /// Constraint force (N) per unit of a multiplier variable.
    pub lambda_scale: f64,
    /// One control per actuator of [`ImplicitOptions::actuators`](crate::ImplicitOptions::actuators).
    pub actuator_controls: Vec<usize>,
    /// Activation state per actuator (those with first-order activation; `None` for the others).
    pub actuator_activations: Vec<Option<usize>>,
    /// Fibre-length state per muscle (explicit formulation, compliant muscles only).
    pub fiber_length: Vec<Option<usize>>,
    /// Auxiliary control per coordinate holding the muscles' generalised force (explicit
    /// formulation; `None` for coordinates no muscle spans).
    pub muscle_generalized_force: Vec<Option<usize>>,
}

impl VariableLayout {
    /// Each muscle's excitation and each task actuator's control, by name (what a model
    /// controller names).
    pub fn named_controls<'a>(&self, model: &'a Model, actuators: &'a [TaskActuator]) -> Vec<(&'a str, usize)> {
        let muscles = model.muscles.iter().map(|m| m.name.as_str()).zip(self.e.iter().copied());
        muscles.chain(actuators.iter().map(|a| a.name.as_str()).zip(self.actuator_controls.iter().copied())).collect()
    }
}

/// Coordinates grouped by the subtree of ground they move: the inverse dynamics of one group does
/// not depend on the others, so each group is its own block.
pub fn subtree_groups(mb: &Multibody) -> Vec<Vec<usize>> {
    let mut groups: Vec<(usize, Vec<usize>)> = vec![];
    for (c, coord) in mb.coordinates.iter().enumerate() {
        let body = mb.joints[coord.joint].child;
        // Topmost ancestor whose joint has coordinates.
        let top = mb
            .ancestors(body)
            .into_iter()
            .rev()
            .find(|&b| mb.joints[mb.body_joint[b].unwrap()].axes.iter().any(|a| a.coordinate.is_some()))
            .unwrap_or(body);
        match groups.iter_mut().find(|(t, _)| *t == top) {
            Some((_, g)) => g.push(c),
            None => groups.push((top, vec![c])),
        }
    }
    groups.into_iter().map(|(_, g)| g).collect()
}
