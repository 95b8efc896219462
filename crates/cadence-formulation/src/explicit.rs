//! The explicit formulation: forward dynamics as the state derivative, as OpenSim computes it.

use crate::actuator::TaskActuator;
use crate::blocks::activation::ActivationBlock;
use crate::blocks::forward_dynamics::ForwardDynamicsBlock;
use crate::blocks::muscle::muscle_moment_term;
use crate::layout::VariableLayout;
use crate::prescribed_controls::prescribe_controls;
use cadence_model::model::Model;
use cadence_ocp::blocks::Identity;
use cadence_ocp::{Duration, Dynamics, PathConstraint, PathPart, Points, Problem, Term, VarRef, VarSpec};
use std::sync::Arc;

/// Bounds of the explicit formulation's variables.
#[derive(Clone, Debug, PartialEq)]
pub struct ExplicitOptions {
    /// Coordinate actuators: a control each.
    pub actuators: Vec<TaskActuator>,
    pub speed: f64,
    pub activation: [f64; 2],
    pub excitation: [f64; 2],
    /// Fibre-length state bounds (m) of compliant muscles.
    pub fiber_length: [f64; 2],
    /// Bound (N or N m) of the auxiliary muscle generalised-force variables.
    pub muscle_generalized_force: f64,
}

impl Default for ExplicitOptions {
    fn default() -> Self {
        ExplicitOptions {
            actuators: vec![],
            speed: 50.0,
            activation: [0.01, 1.0],
            excitation: [0.01, 1.0],
            fiber_length: [0.001, 1.0],
            muscle_generalized_force: 1e5,
        }
    }
}

/// Explicit dynamics of `model` as OpenSim computes state derivatives: states q, qdot,
/// activations and (compliant muscles) fibre lengths; controls excitations and actuator
/// controls. `dqdot/dt` is forward dynamics with every force of the model.
///
/// One auxiliary control per coordinate a muscle spans, `Q_c`, is tied to the muscles'
/// generalised force by an equality at every point (`Q_c = -sum F_T dL/dq_c`). The solution set
/// is that of the plain explicit form; the gain is that forward dynamics sees 3 nq inputs instead
/// of every muscle state, so its exact second derivatives stay cheap.
pub fn explicit_problem(model: Arc<Model>, duration: Duration, opts: &ExplicitOptions) -> Result<(Problem, VariableLayout), String> {
    model.validate()?;
    if model.coordinate_load_inertia() != 0.0 {
        return Err("the explicit formulation needs the crank load's inertia in the crank body; set it to 0 in the load".into());
    }
    if let Some(f) = model.forces.iter().find(|f| f.is_actuator()) {
        return Err(format!(
            "force '{}' is an actuator; the explicit formulation takes actuators through its options (ExplicitOptions::actuators)",
            f.name()
        ));
    }
    refuse_holonomic(&model)?;
    let mb = &model.multibody;
    if let Some(c) = mb.coordinates.iter().find(|c| c.locked) {
        return Err(format!(
            "coordinate '{}' is locked: the forward-dynamics form cannot hold it fixed; the implicit formulation and the explicit one with solved accelerations (task.accelerations = \"solved\") hold it at its default value",
            c.name
        ));
    }
    let nq = mb.nq();
    let mut prob = Problem::new(duration);
    let mut lay = VariableLayout::default();
    for c in &mb.coordinates {
        lay.q.push(prob.add_state(VarSpec::new(c.name.clone(), c.range[0], c.range[1])));
    }
    for c in &mb.coordinates {
        lay.qd.push(prob.add_state(VarSpec::new(format!("{}_speed", c.name), -opts.speed, opts.speed)));
    }
    for m in &model.muscles {
        lay.a.push(prob.add_state(VarSpec::new(format!("{}_activation", m.name), opts.activation[0], opts.activation[1])));
        lay.fiber_length.push(m.compliant().then(|| {
            prob.add_state(VarSpec::new(format!("{}_fiber_length", m.name), opts.fiber_length[0], opts.fiber_length[1]))
        }));
    }
    for m in &model.muscles {
        lay.e.push(prob.add_control(VarSpec::new(format!("{}_excitation", m.name), opts.excitation[0], opts.excitation[1])));
    }
    for a in &opts.actuators {
        if a.activation.is_some() {
            return Err(format!("actuator '{}' has first-order activation, which the explicit formulation does not take; use the implicit formulation", a.name));
        }
        if a.coordinate >= nq {
            return Err(format!("actuator '{}' drives coordinate index {} which does not exist", a.name, a.coordinate));
        }
        lay.actuator_controls.push(prob.add_control(VarSpec::new(a.name.clone(), a.control_bounds[0], a.control_bounds[1])));
    }
    let spans: Vec<Vec<usize>> = model.muscles.iter().map(|m| m.path.coordinates_spanned(mb)).collect();
    let mut force_coords: Vec<usize> = spans.iter().flatten().copied().collect();
    force_coords.sort_unstable();
    force_coords.dedup();
    lay.muscle_generalized_force = vec![None; nq];
    for &c in &force_coords {
        let b = opts.muscle_generalized_force;
        lay.muscle_generalized_force[c] = Some(prob.add_control(VarSpec::new(format!("{}_muscle_force", mb.coordinates[c].name), -b, b)));
    }
    let st = |v: &[usize]| v.iter().map(|&i| VarRef::State(i)).collect::<Vec<_>>();
    let aux: Vec<usize> = force_coords.iter().map(|&c| lay.muscle_generalized_force[c].unwrap()).collect();

    prob.dynamics.push(Dynamics { term: Term::new("dq/dt", Arc::new(Identity(nq)), st(&lay.qd)), states: lay.q.clone() });
    let mut inputs = st(&lay.q);
    inputs.extend(st(&lay.qd));
    inputs.extend(lay.actuator_controls.iter().map(|&c| VarRef::Control(c)));
    inputs.extend(aux.iter().map(|&c| VarRef::Control(c)));
    let block = Arc::new(ForwardDynamicsBlock { model: model.clone(), actuators: opts.actuators.clone(), force_coords: force_coords.clone() });
    prob.dynamics.push(Dynamics { term: Term::new("forward dynamics", block, inputs), states: lay.qd.clone() });

    // Muscle states, and each muscle's share of the generalised forces.
    let mut parts = vec![PathPart {
        term: Term::new("muscle generalised forces", Arc::new(Identity(aux.len())), aux.iter().map(|&c| VarRef::Control(c)).collect()),
        rows: (0..aux.len()).collect(),
        coef: 1.0,
    }];
    for (i, m) in model.muscles.iter().enumerate() {
        let block = Arc::new(ActivationBlock { model: model.clone(), muscle: i });
        prob.dynamics.push(Dynamics {
            term: Term::new(format!("activation {}", m.name), block, vec![VarRef::Control(lay.e[i]), VarRef::State(lay.a[i])]),
            states: vec![lay.a[i]],
        });
        let coords = &spans[i];
        if coords.is_empty() {
            continue;
        }
        let term = muscle_moment_term(&mut prob, &model, &lay, i, coords);
        let rows = coords.iter().map(|c| force_coords.binary_search(c).unwrap()).collect();
        parts.push(PathPart { term, rows, coef: 1.0 });
    }
    if !aux.is_empty() {
        prob.path.push(PathConstraint {
            name: "muscle generalised forces".into(),
            parts,
            lower: vec![0.0; aux.len()],
            upper: vec![0.0; aux.len()],
            points: Points::All,
            scale: 1.0,
        });
    }
    let named = lay.named_controls(&model, &opts.actuators);
    lay.prescribed_controls = prescribe_controls(&mut prob, &model, &named, 0.0)?;
    Ok((prob, lay))
}

/// Explicit torque-driven dynamics of `model`: states q, qdot; controls one per actuator.
pub fn explicit_torque_problem(
    model: Arc<Model>,
    duration: Duration,
    actuators: Vec<TaskActuator>,
    speed_bound: f64,
) -> Result<(Problem, VariableLayout), String> {
    if !model.muscles.is_empty() {
        return Err("the explicit torque-driven formulation does not include muscles; use explicit_problem".into());
    }
    let (prob, mut lay) = explicit_problem(model, duration, &ExplicitOptions { actuators, speed: speed_bound, ..Default::default() })?;
    lay.e = lay.actuator_controls.clone();
    Ok((prob, lay))
}

/// The forward-dynamics form integrates point constraints only; the others are refused by name.
fn refuse_holonomic(model: &Model) -> Result<(), String> {
    match model.holonomic().first() {
        Some(h) => Err(format!(
            "{} '{}': the forward-dynamics (explicit) form does not take welds, coordinate couplers or points on lines; the implicit formulation and the explicit one with solved accelerations (task.accelerations = \"solved\") do",
            h.kind(),
            h.name()
        )),
        None => Ok(()),
    }
}
