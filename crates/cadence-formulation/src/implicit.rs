//! The implicit formulation: inverse dynamics as path constraints, accelerations as controls,
//! and holonomic constraints with the defect projection.

use crate::actuator::TaskActuator;
use crate::blocks::activation::{ActivationBlock, ActuatorActivationBlock};
use crate::blocks::constraint::{ConstraintBlock, ConstraintJacobianTransposeBlock, ConstraintRef};
use crate::blocks::inverse_dynamics::InverseDynamicsBlock;
use crate::blocks::muscle::{muscle_moment_term, path_mask, CompliantMuscleBlock, CompliantMuscleOutput};
use crate::blocks::passive::PassiveForceBlock;
use crate::layout::{subtree_groups, VariableLayout};
use crate::prescribed_controls::prescribe_controls;
use cadence_model::model::Model;
use cadence_ocp::blocks::{Identity, Scale};
use cadence_ocp::{DefectCorrection, Duration, Dynamics, PathConstraint, PathPart, Points, Problem, Term, VarRef, VarSpec};
use std::sync::Arc;

/// Bounds of the implicit formulation's auxiliary variables.
#[derive(Clone, Debug, PartialEq)]
pub struct ImplicitOptions {
    /// Coordinates left out of the constraint projection: those the task prescribes, and any
    /// whose speed a correction would change without a force (a cycling task's crank).
    pub unprojected: Vec<usize>,
    /// Coordinate actuators (a motor on the crank, joint torques): a control each, adding
    /// `optimal_force * control` to its coordinate's generalised force (or `optimal_force * a`,
    /// with an activation state `a` that follows the control, for one with activation).
    pub actuators: Vec<TaskActuator>,
    /// Units of the multiplier variables, in newtons: the NLP variable is `lambda / scale`, so
    /// pedal forces of hundreds of newtons are numbers of order one for the solver.
    pub multiplier_scale: f64,
    /// The task makes q and qdot periodic: position and velocity constraints are then implied
    /// at the last mesh point and are not imposed there again (that would make rows dependent).
    pub periodic: bool,
    pub speed: f64,
    pub acceleration: f64,
    pub multiplier: f64,
    pub slack: f64,
    pub activation: [f64; 2],
    pub tendon_force: [f64; 2],
    pub tendon_force_rate: f64,
    /// Compliant muscles keep OpenSim's state, the fibre length, with its explicit derivative
    /// (the fibre velocity from the force equilibrium) instead of a normalised tendon-force state
    /// with an implicit equilibrium residual. Set by [`implicit_problem`] (false) and
    /// [`explicit_solved_problem`] (true).
    pub fiber_length_states: bool,
    pub fiber_length: [f64; 2],
}

impl Default for ImplicitOptions {
    fn default() -> Self {
        ImplicitOptions {
            unprojected: vec![],
            actuators: vec![],
            multiplier_scale: 100.0,
            periodic: false,
            speed: 50.0,
            acceleration: 2000.0,
            multiplier: 1e4,
            slack: 1.0,
            activation: [0.01, 1.0],
            tendon_force: [0.0, 5.0],
            tendon_force_rate: 100.0,
            fiber_length_states: false,
            fiber_length: [0.001, 1.0],
        }
    }
}

/// The implicit dynamics of `model` as a [`Problem`] with no goals yet: accelerations as
/// controls with inverse-dynamics residuals, and compliant tendons as normalised tendon-force
/// states with an implicit equilibrium residual (De Groote et al. 2016).
pub fn implicit_problem(model: Arc<Model>, duration: Duration, bounds: &ImplicitOptions) -> Result<(Problem, VariableLayout), String> {
    acceleration_variables_problem(model, duration, &ImplicitOptions { fiber_length_states: false, ..bounds.clone() })
}

/// The explicit dynamics of `model` with solved accelerations: OpenSim's states (compliant
/// tendons as fibre lengths with their explicit rate, the fibre velocity from the force
/// equilibrium), and `qddot` as auxiliary variables tied by `M qddot + C - G - Q = 0` at every
/// node, so each defect's rate is forward dynamics' without a forward-dynamics block.
pub fn explicit_solved_problem(model: Arc<Model>, duration: Duration, bounds: &ImplicitOptions) -> Result<(Problem, VariableLayout), String> {
    acceleration_variables_problem(model, duration, &ImplicitOptions { fiber_length_states: true, ..bounds.clone() })
}

/// Both forms with accelerations as variables (they share the equations of motion and differ in
/// the muscles' tendon states, `bounds.fiber_length_states`).
fn acceleration_variables_problem(model: Arc<Model>, duration: Duration, bounds: &ImplicitOptions) -> Result<(Problem, VariableLayout), String> {
    model.validate()?;
    let mb = &model.multibody;
    let nq = mb.nq();
    let mut prob = Problem::new(duration);
    let mut lay = VariableLayout { lambda_scale: bounds.multiplier_scale, ..Default::default() };
    if !(bounds.multiplier_scale > 0.0) {
        return Err(format!("multiplier scale must be positive, got {}", bounds.multiplier_scale));
    }
    // A locked coordinate (OpenSim's `locked`) is held at its default value: its value, speed and
    // acceleration are fixed by their bounds, and its equation-of-motion row is left free, the
    // lock's reaction taking whatever generalized force the rest of the model puts on it.
    for c in &mb.coordinates {
        let [lo, hi] = if c.locked { [c.default_value; 2] } else { c.range };
        lay.q.push(prob.add_state(VarSpec::new(c.name.clone(), lo, hi)));
    }
    for c in &mb.coordinates {
        let s = if c.locked { 0.0 } else { bounds.speed };
        lay.qd.push(prob.add_state(VarSpec::new(format!("{}_speed", c.name), -s, s)));
    }
    for m in &model.muscles {
        lay.a.push(prob.add_state(VarSpec::new(format!("{}_activation", m.name), bounds.activation[0], bounds.activation[1])));
    }
    let fiber_states = bounds.fiber_length_states;
    if let Some(m) = model.muscles.iter().find(|m| !fiber_states && !m.has_tendon_force_form()) {
        return Err(format!(
            "muscle '{}' (Schutte1993Muscle_Deprecated) has only OpenSim's fibre-length state, not the implicit formulation's tendon-force state: use task.formulation = \"explicit\", or replace the muscles with DeGrooteFregly2016 ones (model.muscles = \"degroote\")",
            m.name
        ));
    }
    for m in &model.muscles {
        lay.ft.push((m.compliant() && !fiber_states).then(|| {
            prob.add_state(VarSpec::new(format!("{}_tendon_force", m.name), bounds.tendon_force[0], bounds.tendon_force[1]))
        }));
        lay.fiber_length.push((m.compliant() && fiber_states).then(|| {
            prob.add_state(VarSpec::new(format!("{}_fiber_length", m.name), bounds.fiber_length[0], bounds.fiber_length[1]))
        }));
    }
    for a in &bounds.actuators {
        lay.actuator_activations.push(a.activation.as_ref().map(|_| prob.add_state(VarSpec::new(format!("{}_activation", a.name), a.control_bounds[0], a.control_bounds[1]))));
    }
    for c in &mb.coordinates {
        let a = if c.locked { 0.0 } else { bounds.acceleration };
        lay.qdd.push(prob.add_control(VarSpec::new(format!("{}_accel", c.name), -a, a)));
    }
    for m in &model.muscles {
        lay.e.push(prob.add_control(VarSpec::new(format!("{}_excitation", m.name), bounds.activation[0], bounds.activation[1])));
    }
    for m in &model.muscles {
        lay.dft.push((m.compliant() && !fiber_states).then(|| {
            prob.add_control(VarSpec::new(format!("{}_tendon_force_rate", m.name), -bounds.tendon_force_rate, bounds.tendon_force_rate))
        }));
    }
    let constraints = ConstraintRef::all(&model);
    for &r in &constraints {
        let b = bounds.multiplier / bounds.multiplier_scale;
        let name = r.name(&model);
        let lambda = (0..r.len(&model)).map(|d| prob.add_control(VarSpec::new(format!("{name}_lambda{d}"), -b, b))).collect();
        match r {
            ConstraintRef::Point(_) => lay.lambda.push(lambda),
            ConstraintRef::Holonomic(_) => lay.holonomic_lambda.push(lambda),
        }
    }
    let multipliers = |r: ConstraintRef| match r {
        ConstraintRef::Point(k) => lay.lambda[k].clone(),
        ConstraintRef::Holonomic(k) => lay.holonomic_lambda[k].clone(),
    };
    for a in &bounds.actuators {
        if a.coordinate >= nq {
            return Err(format!("actuator '{}' drives coordinate index {} which does not exist", a.name, a.coordinate));
        }
        lay.actuator_controls.push(prob.add_control(VarSpec::new(a.name.clone(), a.control_bounds[0], a.control_bounds[1])));
    }
    let st = |v: &[usize]| v.iter().map(|&i| VarRef::State(i)).collect::<Vec<_>>();
    let ct = |v: &[usize]| v.iter().map(|&i| VarRef::Control(i)).collect::<Vec<_>>();

    // Kinematic rates: dq/dt = qdot, dqdot/dt = qddot; tendon: d f_t/dt = df_t.
    prob.dynamics.push(Dynamics { term: Term::new("dq/dt", Arc::new(Identity(nq)), st(&lay.qd)), states: lay.q.clone() });
    prob.dynamics.push(Dynamics { term: Term::new("dqdot/dt", Arc::new(Identity(nq)), ct(&lay.qdd)), states: lay.qd.clone() });
    for (i, m) in model.muscles.iter().enumerate() {
        let block = Arc::new(ActivationBlock { model: model.clone(), muscle: i });
        prob.dynamics.push(Dynamics {
            term: Term::new(format!("activation {}", m.name), block, vec![VarRef::Control(lay.e[i]), VarRef::State(lay.a[i])]),
            states: vec![lay.a[i]],
        });
        if let (Some(f), Some(df)) = (lay.ft[i], lay.dft[i]) {
            prob.dynamics.push(Dynamics {
                term: Term::new(format!("tendon {}", m.name), Arc::new(Identity(1)), vec![VarRef::Control(df)]),
                states: vec![f],
            });
        }
    }

    for ((a, &u), act) in bounds.actuators.iter().zip(&lay.actuator_controls).zip(&lay.actuator_activations) {
        if let (Some(dynamics), Some(x)) = (&a.activation, *act) {
            prob.dynamics.push(Dynamics {
                term: Term::new(format!("activation {}", a.name), Arc::new(ActuatorActivationBlock(dynamics.clone())), vec![VarRef::Control(u), VarRef::State(x)]),
                states: vec![x],
            });
        }
    }

    // Equations of motion, one row per coordinate.
    let mut parts = vec![];
    let pick = |coords: &[usize], v: &[usize]| coords.iter().map(|&c| v[c]).collect::<Vec<usize>>();
    for group in subtree_groups(mb) {
        let block = Arc::new(InverseDynamicsBlock { model: model.clone(), mask: mb.coordinate_mask(&group), coords: group.clone() });
        let mut inputs = st(&pick(&group, &lay.q));
        inputs.extend(st(&pick(&group, &lay.qd)));
        inputs.extend(ct(&pick(&group, &lay.qdd)));
        parts.push(PathPart { term: Term::new("inverse dynamics", block, inputs), rows: group.clone(), coef: 1.0 });
    }
    for (i, m) in model.muscles.iter().enumerate() {
        let coords = m.path.coordinates_spanned(mb);
        if coords.is_empty() {
            continue;
        }
        let term = muscle_moment_term(&mut prob, &model, &lay, i, &coords);
        parts.push(PathPart { term, rows: coords.clone(), coef: 1.0 });
        if let (Some(f), Some(df)) = (lay.ft[i], lay.dft[i]) {
            let mut inputs = st(&pick(&coords, &lay.q));
            inputs.extend(st(&pick(&coords, &lay.qd)));
            inputs.extend([VarRef::State(lay.a[i]), VarRef::State(f), VarRef::Control(df)]);
            let block = Arc::new(CompliantMuscleBlock { model: model.clone(), mask: path_mask(mb, m), muscle: i, coords, output: CompliantMuscleOutput::EquilibriumResidual });
            prob.path.push(PathConstraint::single(
                Term::new(format!("equilibrium {}", m.name), block, inputs),
                vec![0.0],
                vec![0.0],
                Points::All,
            ));
        }
    }
    for &r in &constraints {
        let coords = r.coordinates(&model);
        let mut inputs = st(&pick(&coords, &lay.q));
        inputs.extend(ct(&multipliers(r)));
        let block = Arc::new(ConstraintJacobianTransposeBlock { model: model.clone(), mask: r.mask(&model), constraint: r, coords: coords.clone() });
        parts.push(PathPart {
            term: Term::new(format!("constraint force {}", r.name(&model)), block, inputs),
            rows: coords,
            coef: -bounds.multiplier_scale,
        });
    }
    for ((a, &u), act) in bounds.actuators.iter().zip(&lay.actuator_controls).zip(&lay.actuator_activations) {
        let input = act.map_or(VarRef::Control(u), VarRef::State);
        parts.push(PathPart {
            term: Term::new(format!("actuator {}", a.name), Arc::new(Scale(vec![a.optimal_force])), vec![input]),
            rows: vec![a.coordinate],
            coef: -1.0,
        });
    }
    for (k, f) in model.forces.iter().enumerate() {
        use cadence_model::force::ForceElement;
        let coords: Vec<usize> = match f {
            ForceElement::PointToPointSpring(s) => {
                let mut v = mb.coordinates_moving(s.body1);
                v.extend(mb.coordinates_moving(s.body2));
                v.sort_unstable();
                v.dedup();
                v
            }
            ForceElement::CoordinateLimitForce(l) => vec![l.coordinate],
            ForceElement::ExpressionBasedCoordinateForce(f) => vec![f.coordinate],
            ForceElement::PathSpring(s) => s.path.coordinates_spanned(mb),
            ForceElement::PrescribedForce(f) => mb.coordinates_moving(f.body),
            // A contact moves only with its sphere's and its half-space's bodies (a foot and
            // the ground): a block over those coordinates, not the whole model.
            ForceElement::SmoothSphereHalfSpaceForce(cadence_model::force::SmoothSphereHalfSpaceForce { geometry: g, .. }) => {
                let mut v = mb.coordinates_moving(g.sphere_body);
                v.extend(mb.coordinates_moving(g.half_space_body));
                v.sort_unstable();
                v.dedup();
                v
            }
            ForceElement::HuntCrossleyForce(h) => {
                let mut v: Vec<usize> = h.bodies().into_iter().flat_map(|b| mb.coordinates_moving(b)).collect();
                v.sort_unstable();
                v.dedup();
                v
            }
            ForceElement::CoordinateActuator(_) | ForceElement::PointActuator(_) | ForceElement::TorqueActuator(_) | ForceElement::PathActuator(_) => {
                return Err(format!(
                    "force '{}' is an actuator; the implicit formulation takes actuators through its options (ImplicitOptions::actuators), not from the model's forces yet",
                    f.name()
                ));
            }
            _ => (0..nq).collect(),
        };
        if coords.is_empty() {
            continue;
        }
        let mut inputs = st(&pick(&coords, &lay.q));
        inputs.extend(st(&pick(&coords, &lay.qd)));
        let block = Arc::new(PassiveForceBlock { model: model.clone(), mask: mb.coordinate_mask(&coords), element: k, coords: coords.clone() });
        parts.push(PathPart { term: Term::new(format!("force {}", f.name()), block, inputs), rows: coords, coef: -1.0 });
    }
    let free = |c: &cadence_model::multibody::Coordinate, v: f64| if c.locked { v } else { 0.0 };
    prob.path.push(PathConstraint {
        name: "equations of motion".into(),
        parts,
        lower: mb.coordinates.iter().map(|c| free(c, f64::NEG_INFINITY)).collect(),
        upper: mb.coordinates.iter().map(|c| free(c, f64::INFINITY)).collect(),
        points: Points::All,
        scale: 1.0,
    });

    // Constraints with the defect projection.
    for &r in &constraints {
        let coords = r.coordinates(&model);
        let (nd, name) = (r.len(&model), r.name(&model));
        for level in 0..3 {
            let mut inputs = st(&pick(&coords, &lay.q));
            if level >= 1 {
                inputs.extend(st(&pick(&coords, &lay.qd)));
            }
            if level >= 2 {
                inputs.extend(ct(&pick(&coords, &lay.qdd)));
            }
            let block = Arc::new(ConstraintBlock { model: model.clone(), mask: r.mask(&model), constraint: r, coords: coords.clone(), level });
            let points = match (level, bounds.periodic) {
                (2, _) => Points::All,
                (_, true) => Points::MeshExceptLast,
                _ => Points::Mesh,
            };
            prob.path.push(PathConstraint::single(
                Term::new(format!("{name} {}", ["position", "velocity", "acceleration"][level]), block, inputs),
                vec![0.0; nd],
                vec![0.0; nd],
                points,
            ));
        }
        // Prescribed coordinates (held by bounds) take no part in the projection: a correction
        // there would let them drift from their prescription.
        let projected: Vec<usize> = coords.iter().copied().filter(|c| !bounds.unprojected.contains(c)).collect();
        for (which, states) in [("mu", &lay.q), ("nu", &lay.qd)] {
            let slacks: Vec<usize> = (0..nd)
                .map(|d| prob.add_slack(VarSpec::new(format!("{name}_{which}{d}"), -bounds.slack, bounds.slack)))
                .collect();
            let mut inputs = st(&pick(&projected, &lay.q));
            inputs.extend(slacks.iter().map(|&s| VarRef::Slack(s)));
            let block = Arc::new(ConstraintJacobianTransposeBlock { model: model.clone(), mask: r.mask(&model), constraint: r, coords: projected.clone() });
            prob.corrections.push(DefectCorrection {
                term: Term::new(format!("{name} projection {which}"), block, inputs),
                states: pick(&projected, states),
            });
        }
    }
    let named = lay.named_controls(&model, &bounds.actuators);
    lay.prescribed_controls = prescribe_controls(&mut prob, &model, &named, 0.0)?;
    Ok((prob, lay))
}
