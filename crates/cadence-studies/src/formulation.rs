//! From a [`Model`] to the dynamics of an optimal control [`Problem`].
//!
//! Implicit formulation (the default; cheaper and sparser than forward dynamics):
//! - states `q`, `qdot`, activations `a` (and normalised tendon forces `f_t` for compliant
//!   tendons); controls `qddot`, excitations `e` (and `df_t/dt`), constraint multipliers;
//! - at every collocation point the equations of motion as residuals
//!   `ID(q, qdot, qddot) - sum muscle moments - J^T lambda + crank load = 0`, split into blocks:
//!   one inverse-dynamics block per subtree of ground, one block per muscle (reading only the
//!   coordinates it spans), one per constraint, one for the crank load;
//! - holonomic constraints `phi(q) = 0` with the projection of Bordalba et al. 2023 (as Moco
//!   does for trapezoidal transcription): `phi`, `phi_dot`, `phi_ddot` at mesh points, `phi_ddot`
//!   at midpoints, and slack variables `mu`, `nu` that add `J^T mu` / `J^T nu` to the position and
//!   velocity defects so the discrete trajectory can stay on the constraint manifold.

use cadence_model::ad::VectorFn;
use cadence_model::model::Model;
use cadence_model::multibody::Multibody;
use cadence_model::spatial::Vec3;
use cadence_model::Real;
use cadence_ocp::blocks::{Identity, Scale};
use cadence_ocp::{Duration, DefectCorrection, Dynamics, PathConstraint, PathPart, Points, Problem, Term, VarRef, VarSpec};
use std::sync::Arc;

/// Full-length vector with `vals` at `idx` and zero elsewhere.
fn scatter<T: Real>(n: usize, idx: &[usize], vals: &[T]) -> Vec<T> {
    let mut v = vec![T::zero(); n];
    for (&i, &x) in idx.iter().zip(vals) {
        v[i] = x;
    }
    v
}

/// Inverse dynamics of one subtree of ground, plus the crank load on its crank coordinate.
/// Inputs: q, qdot, qddot of `coords`; outputs: one residual per coordinate. Params: `[t]`.
pub struct InverseDynamicsBlock {
    pub model: Arc<Model>,
    /// Bodies this block needs (see `Multibody::kinematics_masked`).
    pub mask: Vec<bool>,
    pub coords: Vec<usize>,
}

impl VectorFn for InverseDynamicsBlock {
    fn n_in(&self) -> usize {
        3 * self.coords.len()
    }
    /// Inverse dynamics is linear in the accelerations (`M(q) qddot + ...`).
    fn zero_second_derivative(&self, r: usize, c: usize) -> bool {
        let n = self.coords.len();
        r >= 2 * n && c >= n
    }
    fn n_out(&self) -> usize {
        self.coords.len()
    }
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let n = self.coords.len();
        let mb = &self.model.multibody;
        let nq = mb.nq();
        let q = scatter(nq, &self.coords, &x[..n]);
        let qd = scatter(nq, &self.coords, &x[n..2 * n]);
        let qdd = scatter(nq, &self.coords, &x[2 * n..]);
        let kin = mb.kinematics_masked(&q, &qd, &qdd, Some(&self.mask));
        let tau = mb.inverse_dynamics_with(&kin, &[], true);
        for (j, &c) in self.coords.iter().enumerate() {
            out[j] = tau[c];
        }
        if let Some(crank) = &self.model.crank {
            if let Some(j) = self.coords.iter().position(|&c| c == crank.coordinate) {
                let c = crank.coordinate;
                // Residual = ID - applied force; the load's generalised force is negative.
                out[j] -= crank.load.generalized_force(T::cst(p[0]), q[c], qd[c], qdd[c]);
            }
        }
    }
}

/// What a muscle block reads besides the coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TendonState {
    /// Rigid tendon: inputs `q, qdot, a` of the spanned coordinates.
    Rigid,
    /// Compliant tendon: the tension is `f_t F_max`; inputs `q, f_t`.
    Compliant,
    /// Compliant tendon with the fibre length as the state (OpenSim's Millard and Thelen
    /// muscles): the tension follows from the tendon length `l_MT - l_M cos(alpha)`; inputs
    /// `q, l_M`.
    FiberLength,
}

/// `F dL/dq` for each spanned coordinate (the muscle's share of the residual, which has the
/// applied generalised force `-F dL/dq` moved to the left-hand side).
pub struct MuscleMomentBlock {
    pub model: Arc<Model>,
    /// Bodies this block needs (see `Multibody::kinematics_masked`).
    pub mask: Vec<bool>,
    pub muscle: usize,
    pub coords: Vec<usize>,
    pub tendon: TendonState,
}

impl VectorFn for MuscleMomentBlock {
    fn n_in(&self) -> usize {
        match self.tendon {
            TendonState::Rigid => 2 * self.coords.len() + 1,
            TendonState::Compliant | TendonState::FiberLength => self.coords.len() + 1,
        }
    }
    fn n_out(&self) -> usize {
        self.coords.len()
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let n = self.coords.len();
        let mb = &self.model.multibody;
        let m = &self.model.muscles[self.muscle];
        let nq = mb.nq();
        let q = scatter(nq, &self.coords, &x[..n]);
        let zero = vec![T::zero(); nq];
        // Speeds matter only for the rigid tendon's force-velocity relation.
        let qd = match self.tendon {
            TendonState::Rigid => scatter(nq, &self.coords, &x[n..2 * n]),
            TendonState::Compliant | TendonState::FiberLength => zero.clone(),
        };
        let kin = mb.kinematics_masked(&q, &qd, &zero, Some(&self.mask));
        let path = m.path.at(mb, &kin, &q);
        let f = match self.tendon {
            TendonState::Rigid => m.rigid(x[2 * n], path.length(), path.lengthening_speed(&qd)).tendon_force,
            TendonState::Compliant => x[n] * m.max_isometric_force(),
            // The tension depends on the lengths only; activation and speed are placeholders.
            TendonState::FiberLength => m.fiber_length_explicit(T::cst(1.0), path.length(), T::zero(), x[n]).tendon_force,
        };
        let grad = path.length_gradient();
        for (j, &c) in self.coords.iter().enumerate() {
            out[j] = f * grad[c];
        }
    }
}

/// What a compliant muscle's state block computes from `q, qdot` of the spanned coordinates
/// and its activation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CompliantMuscleOutput {
    /// Tendon-force state (implicit, De Groote 2016): further inputs `f_t, df_t`; output the
    /// fibre-tendon force equilibrium residual.
    EquilibriumResidual,
    /// Fibre-length state (OpenSim's Millard / Thelen `fiber_length`): further input `l_M`;
    /// output the fibre velocity `dl_M/dt` from the force equilibrium.
    FiberVelocity,
}

/// One compliant muscle's state equation; inputs `q, qdot` (spanned), `a`, then the state
/// inputs of `output`.
pub struct CompliantMuscleBlock {
    pub model: Arc<Model>,
    /// Bodies this block needs (see `Multibody::kinematics_masked`).
    pub mask: Vec<bool>,
    pub muscle: usize,
    pub coords: Vec<usize>,
    pub output: CompliantMuscleOutput,
}

impl VectorFn for CompliantMuscleBlock {
    fn n_in(&self) -> usize {
        2 * self.coords.len()
            + match self.output {
                CompliantMuscleOutput::EquilibriumResidual => 3,
                CompliantMuscleOutput::FiberVelocity => 2,
            }
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let n = self.coords.len();
        let mb = &self.model.multibody;
        let m = &self.model.muscles[self.muscle];
        let nq = mb.nq();
        let q = scatter(nq, &self.coords, &x[..n]);
        let qd = scatter(nq, &self.coords, &x[n..2 * n]);
        let kin = mb.kinematics_masked(&q, &qd, &vec![T::zero(); nq], Some(&self.mask));
        let path = m.path.at(mb, &kin, &q);
        let (l, v) = (path.length(), path.lengthening_speed(&qd));
        let a = x[2 * n];
        out[0] = match self.output {
            CompliantMuscleOutput::EquilibriumResidual => m.compliant_implicit(a, l, v, x[2 * n + 1], x[2 * n + 2]).equilibrium_residual,
            CompliantMuscleOutput::FiberVelocity => m.fiber_length_explicit(a, l, v, x[2 * n + 1]).fiber_velocity,
        };
    }
}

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

/// A holonomic constraint at position (0), velocity (1) or acceleration (2) level.
/// Inputs: q (then qdot, qddot) of `coords`; one output per constrained direction.
pub struct ConstraintBlock {
    pub model: Arc<Model>,
    /// Bodies this block needs (see `Multibody::kinematics_masked`).
    pub mask: Vec<bool>,
    pub constraint: usize,
    pub coords: Vec<usize>,
    pub level: usize,
}

impl VectorFn for ConstraintBlock {
    fn n_in(&self) -> usize {
        (self.level + 1) * self.coords.len()
    }
    /// `phi_dot = J qdot` is linear in qdot; `phi_ddot = J qddot + Jdot qdot` is linear in
    /// qddot.
    fn zero_second_derivative(&self, r: usize, c: usize) -> bool {
        let n = self.coords.len();
        match self.level {
            1 => r >= n && c >= n,
            2 => r >= 2 * n && c >= n,
            _ => false,
        }
    }
    fn n_out(&self) -> usize {
        self.model.constraints[self.constraint].len()
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let n = self.coords.len();
        let mb = &self.model.multibody;
        let nq = mb.nq();
        let zero = vec![T::zero(); nq];
        let q = scatter(nq, &self.coords, &x[..n]);
        let qd = if self.level >= 1 { scatter(nq, &self.coords, &x[n..2 * n]) } else { zero.clone() };
        let qdd = if self.level >= 2 { scatter(nq, &self.coords, &x[2 * n..]) } else { zero };
        let kin = mb.kinematics_masked(&q, &qd, &qdd, Some(&self.mask));
        let c = &self.model.constraints[self.constraint];
        let v = match self.level {
            0 => c.position_error(mb, &kin),
            1 => c.velocity_error(mb, &kin),
            _ => c.acceleration_error(mb, &kin),
        };
        out.copy_from_slice(&v);
    }
}

/// `J^T lambda` of one constraint for `coords`: inputs q of `coords`, then one multiplier per
/// direction. The same block gives constraint forces (multipliers) and the defect projections
/// (slacks).
pub struct ConstraintJacobianTransposeBlock {
    pub model: Arc<Model>,
    /// Bodies this block needs (see `Multibody::kinematics_masked`).
    pub mask: Vec<bool>,
    pub constraint: usize,
    pub coords: Vec<usize>,
}

impl VectorFn for ConstraintJacobianTransposeBlock {
    fn n_in(&self) -> usize {
        self.coords.len() + self.model.constraints[self.constraint].len()
    }
    /// Linear in the multipliers.
    fn zero_second_derivative(&self, _r: usize, c: usize) -> bool {
        c >= self.coords.len()
    }
    fn n_out(&self) -> usize {
        self.coords.len()
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let n = self.coords.len();
        let mb = &self.model.multibody;
        let nq = mb.nq();
        let q = scatter(nq, &self.coords, &x[..n]);
        let zero = vec![T::zero(); nq];
        let kin = mb.kinematics_masked(&q, &zero, &zero, Some(&self.mask));
        let c = &self.model.constraints[self.constraint];
        let ja = mb.point_jacobian(&kin, c.body_a, &Vec3::cst(c.point_a));
        let jb = mb.point_jacobian(&kin, c.body_b, &Vec3::cst(c.point_b));
        for (j, &coord) in self.coords.iter().enumerate() {
            let col = ja[coord] - jb[coord];
            let mut s = T::zero();
            for (d, dir) in c.directions.iter().enumerate() {
                s += Vec3::cst(*dir).dot(&col) * x[n + d];
            }
            out[j] = s;
        }
    }
}

/// The generalised forces of one passive force element of the model (a spring, a prescribed
/// force, a coordinate limit force, contact): inputs q and qdot of `coords`, outputs the applied
/// generalised force on each, `Q = J^T loads + direct generalised forces`. Params: `[t]`.
pub struct PassiveForceBlock {
    pub model: Arc<Model>,
    pub mask: Vec<bool>,
    pub element: usize,
    pub coords: Vec<usize>,
}

impl VectorFn for PassiveForceBlock {
    fn n_in(&self) -> usize {
        2 * self.coords.len()
    }
    fn n_out(&self) -> usize {
        self.coords.len()
    }
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let n = self.coords.len();
        let mb = &self.model.multibody;
        let nq = mb.nq();
        let q = scatter(nq, &self.coords, &x[..n]);
        let qd = scatter(nq, &self.coords, &x[n..]);
        let zero = vec![T::zero(); nq];
        let kin = mb.kinematics_masked(&q, &qd, &zero, Some(&self.mask));
        let applied = self.model.forces[self.element].apply(mb, &kin, &q, &qd, T::cst(p[0]), T::zero());
        // With zero speed, acceleration and gravity, inverse dynamics is -J^T loads.
        let kin0 = mb.kinematics_masked(&q, &zero, &zero, Some(&self.mask));
        let tau = mb.inverse_dynamics_with(&kin0, &applied.loads, false);
        for (j, &c) in self.coords.iter().enumerate() {
            out[j] = -tau[c];
        }
        for (c, f) in &applied.generalized {
            if let Some(j) = self.coords.iter().position(|k| k == c) {
                out[j] += *f;
            }
        }
    }
}

/// Bounds of the implicit formulation's auxiliary variables.
#[derive(Clone, Debug, PartialEq)]
pub struct ImplicitOptions {
    /// Coordinates left out of the constraint projection (those the task prescribes).
    pub unprojected: Vec<usize>,
    /// Coordinate actuators (a motor on the crank, joint torques): a control each, adding
    /// `optimal_force * control` to its coordinate's generalised force.
    pub actuators: Vec<CoordinateActuator>,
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
    /// with an implicit equilibrium residual.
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
    /// Constraint force (N) per unit of a multiplier variable.
    pub lambda_scale: f64,
    /// One control per actuator of [`ImplicitOptions::actuators`].
    pub actuator_controls: Vec<usize>,
    /// Fibre-length state per muscle (explicit formulation, compliant muscles only).
    pub fiber_length: Vec<Option<usize>>,
    /// Auxiliary control per coordinate holding the muscles' generalised force (explicit
    /// formulation; `None` for coordinates no muscle spans).
    pub muscle_generalized_force: Vec<Option<usize>>,
}

/// The implicit dynamics of `model` as a [`Problem`] with no goals yet.
pub fn implicit_problem(model: Arc<Model>, duration: Duration, bounds: &ImplicitOptions) -> Result<(Problem, VariableLayout), String> {
    model.validate()?;
    let mb = &model.multibody;
    let nq = mb.nq();
    let mut prob = Problem::new(duration);
    let mut lay = VariableLayout { lambda_scale: bounds.multiplier_scale, ..Default::default() };
    if !(bounds.multiplier_scale > 0.0) {
        return Err(format!("multiplier scale must be positive, got {}", bounds.multiplier_scale));
    }
    for c in &mb.coordinates {
        lay.q.push(prob.add_state(VarSpec::new(c.name.clone(), c.range[0], c.range[1])));
    }
    for c in &mb.coordinates {
        lay.qd.push(prob.add_state(VarSpec::new(format!("{}_speed", c.name), -bounds.speed, bounds.speed)));
    }
    for m in &model.muscles {
        lay.a.push(prob.add_state(VarSpec::new(format!("{}_activation", m.name), bounds.activation[0], bounds.activation[1])));
    }
    let fiber_states = bounds.fiber_length_states;
    for m in &model.muscles {
        lay.ft.push((m.compliant() && !fiber_states).then(|| {
            prob.add_state(VarSpec::new(format!("{}_tendon_force", m.name), bounds.tendon_force[0], bounds.tendon_force[1]))
        }));
        lay.fiber_length.push((m.compliant() && fiber_states).then(|| {
            prob.add_state(VarSpec::new(format!("{}_fiber_length", m.name), bounds.fiber_length[0], bounds.fiber_length[1]))
        }));
    }
    for c in &mb.coordinates {
        lay.qdd.push(prob.add_control(VarSpec::new(format!("{}_accel", c.name), -bounds.acceleration, bounds.acceleration)));
    }
    for m in &model.muscles {
        lay.e.push(prob.add_control(VarSpec::new(format!("{}_excitation", m.name), bounds.activation[0], bounds.activation[1])));
    }
    for m in &model.muscles {
        lay.dft.push((m.compliant() && !fiber_states).then(|| {
            prob.add_control(VarSpec::new(format!("{}_tendon_force_rate", m.name), -bounds.tendon_force_rate, bounds.tendon_force_rate))
        }));
    }
    for c in &model.constraints {
        lay.lambda.push(
            (0..c.len())
                .map(|d| {
                    let b = bounds.multiplier / bounds.multiplier_scale;
                    prob.add_control(VarSpec::new(format!("{}_lambda{d}", c.name), -b, b))
                })
                .collect(),
        );
    }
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
    for (k, c) in model.constraints.iter().enumerate() {
        let coords = constraint_coordinates(mb, k, &model);
        let mut inputs = st(&pick(&coords, &lay.q));
        inputs.extend(ct(&lay.lambda[k]));
        let block = Arc::new(ConstraintJacobianTransposeBlock { model: model.clone(), mask: mb.body_mask(&[c.body_a, c.body_b]), constraint: k, coords: coords.clone() });
        parts.push(PathPart {
            term: Term::new(format!("constraint force {}", c.name), block, inputs),
            rows: coords,
            coef: -bounds.multiplier_scale,
        });
    }
    for (a, &u) in bounds.actuators.iter().zip(&lay.actuator_controls) {
        parts.push(PathPart {
            term: Term::new(format!("actuator {}", a.name), Arc::new(Scale(vec![a.optimal_force])), vec![VarRef::Control(u)]),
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
            ForceElement::PrescribedForce(f) => mb.coordinates_moving(f.body),
            ForceElement::CoordinateActuator(_) | ForceElement::PointActuator(_) | ForceElement::TorqueActuator(_) => {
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
    prob.path.push(PathConstraint {
        name: "equations of motion".into(),
        parts,
        lower: vec![0.0; nq],
        upper: vec![0.0; nq],
        points: Points::All,
        scale: 1.0,
    });

    // Constraints with the defect projection.
    for (k, c) in model.constraints.iter().enumerate() {
        let coords = constraint_coordinates(mb, k, &model);
        let nd = c.len();
        for level in 0..3 {
            let mut inputs = st(&pick(&coords, &lay.q));
            if level >= 1 {
                inputs.extend(st(&pick(&coords, &lay.qd)));
            }
            if level >= 2 {
                inputs.extend(ct(&pick(&coords, &lay.qdd)));
            }
            let block = Arc::new(ConstraintBlock { model: model.clone(), mask: mb.body_mask(&[c.body_a, c.body_b]), constraint: k, coords: coords.clone(), level });
            let points = match (level, bounds.periodic) {
                (2, _) => Points::All,
                (_, true) => Points::MeshExceptLast,
                _ => Points::Mesh,
            };
            prob.path.push(PathConstraint::single(
                Term::new(format!("{} {}", c.name, ["position", "velocity", "acceleration"][level]), block, inputs),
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
                .map(|d| prob.add_slack(VarSpec::new(format!("{}_{which}{d}", c.name), -bounds.slack, bounds.slack)))
                .collect();
            let mut inputs = st(&pick(&projected, &lay.q));
            inputs.extend(slacks.iter().map(|&s| VarRef::Slack(s)));
            let block = Arc::new(ConstraintJacobianTransposeBlock { model: model.clone(), mask: mb.body_mask(&[c.body_a, c.body_b]), constraint: k, coords: projected.clone() });
            prob.corrections.push(DefectCorrection {
                term: Term::new(format!("{} projection {which}", c.name), block, inputs),
                states: pick(&projected, states),
            });
        }
    }
    Ok((prob, lay))
}

/// The term `F_T dL/dq` of muscle `i` over `coords`, reading the muscle's tendon state as the
/// layout holds it (tendon force, fibre length, or none for a rigid tendon). A fibre-length
/// state gets its rate, the fibre velocity, added to the problem's dynamics here.
fn muscle_moment_term(prob: &mut Problem, model: &Arc<Model>, lay: &VariableLayout, i: usize, coords: &[usize]) -> Term {
    let mb = &model.multibody;
    let m = &model.muscles[i];
    let q: Vec<VarRef> = coords.iter().map(|&c| VarRef::State(lay.q[c])).collect();
    let qd: Vec<VarRef> = coords.iter().map(|&c| VarRef::State(lay.qd[c])).collect();
    let mut inputs = q.clone();
    let tendon = if let Some(f) = lay.ft.get(i).copied().flatten() {
        inputs.push(VarRef::State(f));
        TendonState::Compliant
    } else if let Some(lm) = lay.fiber_length.get(i).copied().flatten() {
        let mut vin = [q, qd].concat();
        vin.extend([VarRef::State(lay.a[i]), VarRef::State(lm)]);
        let block = Arc::new(CompliantMuscleBlock { model: model.clone(), mask: path_mask(mb, m), muscle: i, coords: coords.to_vec(), output: CompliantMuscleOutput::FiberVelocity });
        prob.dynamics.push(Dynamics { term: Term::new(format!("fiber velocity {}", m.name), block, vin), states: vec![lm] });
        inputs.push(VarRef::State(lm));
        TendonState::FiberLength
    } else {
        inputs.extend(qd);
        inputs.push(VarRef::State(lay.a[i]));
        TendonState::Rigid
    };
    let block = Arc::new(MuscleMomentBlock { model: model.clone(), mask: path_mask(mb, m), muscle: i, coords: coords.to_vec(), tendon });
    Term::new(format!("muscle {}", m.name), block, inputs)
}

/// Bodies a muscle's path needs.
fn path_mask(mb: &Multibody, m: &cadence_model::model::Muscle) -> Vec<bool> {
    // Path points and wrap objects both need their bodies' poses.
    mb.body_mask(&m.path.bodies())
}

/// The coordinates that move either body of constraint `k`.
pub fn constraint_coordinates(mb: &Multibody, k: usize, model: &Model) -> Vec<usize> {
    let c = &model.constraints[k];
    let mut v = mb.coordinates_moving(c.body_a);
    v.extend(mb.coordinates_moving(c.body_b));
    v.sort_unstable();
    v.dedup();
    v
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

/// A torque (or force) actuator on one coordinate: generalised force `optimal_force * u`.
#[derive(Clone, Debug, PartialEq)]
pub struct CoordinateActuator {
    pub name: String,
    pub coordinate: usize,
    pub optimal_force: f64,
    pub control_bounds: [f64; 2],
}

/// Explicit dynamics: `qddot = FD(q, qdot, applied forces)`, with constraint multipliers
/// eliminated inside when the model has constraints. Inputs: all q, all qdot, one control per
/// actuator, then one generalised force per coordinate of `force_coords` (the muscles' share,
/// computed by separate blocks); outputs: all qddot. The model's passive force elements (springs,
/// prescribed forces, limit forces, contact) and the crank's resistive torque act inside. One
/// block per point couples every coordinate, which is what an explicit formulation is.
pub struct ForwardDynamicsBlock {
    pub model: Arc<Model>,
    pub actuators: Vec<CoordinateActuator>,
    pub force_coords: Vec<usize>,
}

impl VectorFn for ForwardDynamicsBlock {
    fn n_in(&self) -> usize {
        2 * self.model.multibody.nq() + self.actuators.len() + self.force_coords.len()
    }
    fn n_out(&self) -> usize {
        self.model.multibody.nq()
    }
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let mb = &self.model.multibody;
        let n = mb.nq();
        let (q, qd) = (&x[..n], &x[n..2 * n]);
        let mut tau = vec![T::zero(); n];
        for (i, a) in self.actuators.iter().enumerate() {
            tau[a.coordinate] += x[2 * n + i] * a.optimal_force;
        }
        let k0 = 2 * n + self.actuators.len();
        for (i, &c) in self.force_coords.iter().enumerate() {
            tau[c] += x[k0 + i];
        }
        let t = T::cst(p[0]);
        let mut loads = vec![];
        if !self.model.forces.is_empty() {
            let kin = mb.kinematics(q, qd, &vec![T::zero(); n]);
            for f in self.model.forces.iter().filter(|f| !f.is_actuator()) {
                let applied = f.apply(mb, &kin, q, qd, t, T::zero());
                for (c, g) in &applied.generalized {
                    tau[*c] += *g;
                }
                loads.extend(applied.loads);
            }
        }
        if let Some(crank) = &self.model.crank {
            // Explicit form: the load's inertia is not part of the tree, so only its torque enters.
            let c = crank.coordinate;
            tau[c] -= crank.load.resistive_torque(t, q[c], qd[c]);
        }
        let qdd = if self.model.constraints.is_empty() {
            mb.forward_dynamics(q, qd, &tau, &loads)
        } else {
            mb.forward_dynamics_constrained(q, qd, &tau, &loads, &self.model.constraints).0
        };
        out.copy_from_slice(&qdd);
    }
}

/// Bounds of the explicit formulation's variables.
#[derive(Clone, Debug, PartialEq)]
pub struct ExplicitOptions {
    /// Coordinate actuators: a control each.
    pub actuators: Vec<CoordinateActuator>,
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
    if let Some(crank) = &model.crank {
        if crank.load.equivalent_inertia() != 0.0 {
            return Err("the explicit formulation needs the crank load's inertia in the crank body; set it to 0 in the load".into());
        }
    }
    if let Some(f) = model.forces.iter().find(|f| f.is_actuator()) {
        return Err(format!(
            "force '{}' is an actuator; the explicit formulation takes actuators through its options (ExplicitOptions::actuators)",
            f.name()
        ));
    }
    let mb = &model.multibody;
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
    Ok((prob, lay))
}

/// Explicit torque-driven dynamics of `model`: states q, qdot; controls one per actuator.
pub fn explicit_torque_problem(
    model: Arc<Model>,
    duration: Duration,
    actuators: Vec<CoordinateActuator>,
    speed_bound: f64,
) -> Result<(Problem, VariableLayout), String> {
    if !model.muscles.is_empty() {
        return Err("the explicit torque-driven formulation does not include muscles; use explicit_problem".into());
    }
    let (prob, mut lay) = explicit_problem(model, duration, &ExplicitOptions { actuators, speed: speed_bound, ..Default::default() })?;
    lay.e = lay.actuator_controls.clone();
    Ok((prob, lay))
}
