//! The cycling task on any model with a crank: one or more crank revolutions at a fixed
//! duration (from the cadence or given directly), against the model's own crank load or the one
//! `[task.load]` attaches, with goals (effort, tracking, average power, periodicity), bounds and
//! defect scales by variable name, and an initial guess.
//!
//! - [`load`]: crank loads as a study file gives them;
//! - [`guess`]: the kinematic guess (built-in rider) and guesses from OpenSim files;
//! - [`outputs`]: the per-point outputs table and its averages;
//! - [`muscle_quantities`]: Neptune & Hull 1999's activation, force, stress and endurance measures.

pub mod guess;
pub mod load;
pub mod muscle_quantities;
pub mod outputs;

use crate::bike_rider::BikeRiderLayout;
use crate::formulation::{self, TaskActuator, ExplicitOptions, ImplicitOptions, VariableLayout};
use crate::goals::average_power::add_average_power;
use crate::goals::effort::EffortGoal;
use crate::goals::metabolics::{MetabolicGoal, MetabolicsSpec};
use crate::goals::muscle_criterion::MuscleCriterionGoal;
use crate::goals::block_excitation::{BlockExcitations, BlockLayout};
use crate::goals::shared_excitation::{add_shared_excitations, resolve_groups};
use crate::goals::outputs::{angle_unit, resolve};
use crate::goals::periodic::add_periodic;
use crate::goals::tracking::{tracking_cost, TrackingBlock, TrackingGoal};
use crate::source::LoadedModel;
use cadence_model::model::{Crank, Model};
use cadence_ocp::{Duration, Problem, Trajectory, VarRef};
pub use guess::{GuessKind, GuessSpec};
pub use load::{LoadSpec, TableOf};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::sync::Arc;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FormulationChoice {
    /// Accelerations as controls, inverse-dynamics residuals, tendon-force states with an
    /// implicit equilibrium residual (De Groote et al. 2016). The default.
    #[default]
    Implicit,
    /// OpenSim's states and state derivatives: fibre-length states whose rate is the fibre
    /// velocity from the muscle's force equilibrium, activation rates, and the accelerations of
    /// forward dynamics (see [`Accelerations`] for how they are computed).
    Explicit,
}

/// How the explicit formulation obtains `qddot = FD(q, qdot, forces)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Accelerations {
    /// As auxiliary variables tied by `M(q) qddot + C - G - Q = 0` at every node: the same
    /// defects of the same states (M is positive definite, so `qddot` is FD's), with sparse,
    /// cheap derivatives. The default.
    #[default]
    Solved,
    /// One forward-dynamics block per node (every coordinate and force coupled); the literal
    /// form, whose exact Hessian costs about 18 ms per node on Park's model.
    ForwardDynamics,
}

/// Bounds for every variable whose name matches `variables` (`*` matches any run of characters,
/// `?` one; names as in states.sto / controls.sto). Later entries override earlier ones.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundSpec {
    pub variables: String,
    pub lower: f64,
    pub upper: f64,
}

/// Scale factors of the defect rows, by kind of state (1 = unscaled).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DefectScale {
    pub coordinates: f64,
    pub speeds: f64,
    pub activations: f64,
    pub fiber_lengths: f64,
    pub tendon_forces: f64,
    /// Scale of the equations-of-motion rows `M qddot + C - G - Q = 0` (N m), where the
    /// accelerations are solved for (explicit form with `accelerations = "solved"`, implicit
    /// form).
    pub equations_of_motion: f64,
}

impl DefectScale {
    /// Every factor positive and finite.
    pub fn validate(&self) -> Result<(), String> {
        let ds = self;
        for (key, v) in [
            ("coordinates", ds.coordinates),
            ("speeds", ds.speeds),
            ("activations", ds.activations),
            ("fiber_lengths", ds.fiber_lengths),
            ("tendon_forces", ds.tendon_forces),
            ("equations_of_motion", ds.equations_of_motion),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("task.defect_scale.{key} = {v} must be a positive number"));
            }
        }
        Ok(())
    }
}

impl Default for DefectScale {
    fn default() -> Self {
        DefectScale { coordinates: 1.0, speeds: 1.0, activations: 1.0, fiber_lengths: 1.0, tendon_forces: 1.0, equations_of_motion: 1.0 }
    }
}

/// `[task]` of a cycling study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CyclingTask {
    pub formulation: FormulationChoice,
    /// Explicit formulation only.
    pub accelerations: Option<Accelerations>,
    /// OpenSim's first-order activation dynamics switches time constants at `e = a`, where
    /// its derivative jumps. A value `b` replaces the switch by De Groote 2016's
    /// `0.5 + 0.5 tanh(b (e - a))` blend; unset keeps the exact switch.
    pub activation_switch_smoothing: Option<f64>,
    /// Crank speed (rpm): the duration is `revolutions * 60 / cadence_rpm`. Default 90 when
    /// `duration_s` is not given; give one of the two.
    pub cadence_rpm: Option<f64>,
    /// Duration of the motion (s), fixed.
    pub duration_s: Option<f64>,
    /// `[lo, hi]` (rpm): the cadence is free, a variable of the problem between these (the
    /// duration of the revolutions is), starting from `cadence_rpm` (default 90).
    pub cadence_rpm_range: Option<[f64; 2]>,
    pub revolutions: f64,
    /// The crank's coordinate (the built-in rider's is `crank_angle`).
    pub crank_coordinate: String,
    /// Crank angle at the first node (rad).
    pub crank_start_rad: f64,
    /// The crank load; unset keeps the model's own (the built-in rider's: constant power 150 W;
    /// an OpenSim model's: whatever forces it has).
    pub load: Option<LoadSpec>,
    pub effort: EffortGoal,
    /// When set, the average power delivered to the crank by the pedals is constrained to this
    /// value (W), within `average_power_tolerance_w`.
    pub average_power_w: Option<f64>,
    pub average_power_tolerance_w: Option<f64>,
    /// Every state equal at the first and last node (the crank `revolutions` turns further).
    pub periodic: bool,
    /// Excitations equal at the first and last node.
    pub periodic_controls: bool,
    pub bounds: Vec<BoundSpec>,
    pub defect_scale: DefectScale,
    /// Outputs that follow reference series (`[[task.tracking]]`).
    pub tracking: Vec<TrackingGoal>,
    pub guess: GuessSpec,
    /// Report the metabolic rate (`[task.metabolics]`).
    pub metabolics: Option<MetabolicsSpec>,
    /// Minimise the smoothed metabolic rate (`[task.metabolic]`).
    pub metabolic: Option<MetabolicGoal>,
    /// Minimise one of Neptune & Hull's summed muscle quantities (`[task.muscle_criterion]`).
    pub muscle_criterion: Option<MuscleCriterionGoal>,
    /// Muscles driven by one excitation (`[["glut_max_r", "adductor_magnus_r"], ...]`): each
    /// group's first muscle's.
    pub excitation_groups: Vec<Vec<String>>,
    /// Each excitation (each group's, with `excitation_groups`) one smoothed block per
    /// revolution: onset, offset and magnitude as parameters (`[task.block_excitations]`).
    pub block_excitations: Option<BlockExcitations>,
}

impl Default for CyclingTask {
    fn default() -> Self {
        CyclingTask {
            formulation: FormulationChoice::Implicit,
            accelerations: None,
            activation_switch_smoothing: None,
            cadence_rpm: None,
            duration_s: None,
            cadence_rpm_range: None,
            revolutions: 1.0,
            crank_coordinate: "crank_angle".into(),
            crank_start_rad: 0.0,
            load: None,
            effort: EffortGoal::default(),
            average_power_w: None,
            average_power_tolerance_w: None,
            periodic: true,
            periodic_controls: true,
            bounds: vec![],
            defect_scale: DefectScale::default(),
            tracking: vec![],
            guess: GuessSpec::default(),
            metabolics: None,
            metabolic: None,
            muscle_criterion: None,
            excitation_groups: vec![],
            block_excitations: None,
        }
    }
}

/// `key = v` within `[lo, hi]`, or the message that says so.
pub(crate) fn check_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), String> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(format!("{key} = {v} is out of range: expected a number in [{lo}, {hi}]"))
    }
}

impl CyclingTask {
    /// Checks that need no model. Messages start with the dotted key.
    pub fn validate(&self) -> Result<(), String> {
        match (self.cadence_rpm, self.duration_s) {
            (Some(_), Some(_)) => return Err("task.duration_s: give task.cadence_rpm or task.duration_s, not both (duration = revolutions * 60 / cadence)".into()),
            (Some(c), None) => check_range("task.cadence_rpm", c, 10.0, 250.0)?,
            (None, Some(d)) => check_range("task.duration_s", d, 0.01, 100.0)?,
            (None, None) => {}
        }
        check_range("task.revolutions", self.revolutions, 0.25, 20.0)?;
        if let Some([lo, hi]) = self.cadence_rpm_range {
            check_range("task.cadence_rpm_range[0]", lo, 10.0, 250.0)?;
            check_range("task.cadence_rpm_range[1]", hi, 10.0, 250.0)?;
            let start = self.cadence_rpm.unwrap_or(90.0);
            if !(lo < hi && lo <= start && start <= hi) {
                return Err(format!("task.cadence_rpm_range = [{lo}, {hi}]: expected lower < upper with the starting cadence (task.cadence_rpm, default 90) {start} between them"));
            }
            if self.duration_s.is_some() {
                return Err("task.cadence_rpm_range: a free cadence sets the duration; give task.cadence_rpm (the start) instead of task.duration_s".into());
            }
            if matches!(self.load, Some(LoadSpec::Isokinetic {})) {
                return Err("task.cadence_rpm_range: an isokinetic ergometer holds the cadence; use a load the rider can speed up (constant-power, road, table)".into());
            }
            if !self.tracking.is_empty() {
                return Err("task.cadence_rpm_range: tracking goals follow references in time, which a free duration would stretch; not supported".into());
            }
        }
        check_range("task.crank_start_rad", self.crank_start_rad, -100.0, 100.0)?;
        self.effort.validate()?;
        if let Some(g) = &self.metabolic {
            g.validate()?;
        }
        if let Some(g) = &self.muscle_criterion {
            g.validate()?;
        }
        if let Some(b) = &self.block_excitations {
            b.validate()?;
            if self.revolutions.fract() != 0.0 {
                return Err(format!("task.block_excitations: a block repeats every revolution, so task.revolutions must be a whole number (got {})", self.revolutions));
            }
        }
        if self.accelerations.is_some() && self.formulation != FormulationChoice::Explicit {
            return Err("task.accelerations applies to task.formulation = \"explicit\" only".into());
        }
        if let Some(b) = self.activation_switch_smoothing {
            if !(b > 0.0 && b.is_finite()) {
                return Err(format!("task.activation_switch_smoothing = {b} must be a positive number"));
            }
        }
        if let Some(p) = self.average_power_w {
            check_range("task.average_power_w", p, 0.0, 3000.0)?;
        }
        if let Some(t) = self.average_power_tolerance_w {
            if self.average_power_w.is_none() {
                return Err("task.average_power_tolerance_w needs task.average_power_w".into());
            }
            check_range("task.average_power_tolerance_w", t, 0.0, 1e4)?;
        }
        if let Some(load) = &self.load {
            load.validate()?;
            if matches!(load, LoadSpec::Isokinetic {}) && self.average_power_w.is_none() {
                return Err("task.load.kind = \"isokinetic\" needs task.average_power_w: the motor holds the cadence, the power target sets the work".into());
            }
        }
        for (i, b) in self.bounds.iter().enumerate() {
            if !(b.lower <= b.upper) {
                return Err(format!("task.bounds[{i}]: lower {} is above upper {}", b.lower, b.upper));
            }
        }
        self.defect_scale.validate()?;
        for (i, g) in self.tracking.iter().enumerate() {
            g.validate(&format!("task.tracking[{i}]"))?;
        }
        self.guess.validate()
    }

    /// Duration of the motion (s).
    pub fn duration(&self) -> f64 {
        match self.duration_s {
            Some(d) => d,
            None => self.revolutions * 60.0 / self.cadence_rpm.unwrap_or(90.0),
        }
    }

    fn isokinetic(&self) -> bool {
        matches!(self.load, Some(LoadSpec::Isokinetic {}))
    }
}

/// One tracking goal as built: the block computing its output, the variables it reads and the
/// reference (`[mean, sd]` at a time) its cost uses.
pub struct Tracked {
    pub goal: TrackingGoal,
    pub block: Arc<TrackingBlock>,
    pub inputs: Vec<VarRef>,
    pub reference: cadence_ocp::ParamFn,
}

/// Everything built for one cycling solve, and what is needed to read its solution.
pub struct CyclingProblem {
    pub model: Arc<Model>,
    pub osim: Option<cadence_osim::OsimModel>,
    pub rider: Option<BikeRiderLayout>,
    pub vars: VariableLayout,
    pub problem: Problem,
    pub guess: Trajectory,
    pub task: CyclingTask,
    /// Index of the crank coordinate.
    pub crank: usize,
    pub tracked: Vec<Tracked>,
    /// What the model source warned about (for example an OpenSim element read only in part),
    /// for the run's output and summary.json.
    pub warnings: Vec<String>,
    /// The metabolics probe `[task.metabolics]` resolved to.
    pub metabolics: Option<crate::goals::metabolics::ResolvedMetabolics>,
    /// The block excitations' parameters, with `[task.block_excitations]`.
    pub blocks: Option<BlockLayout>,
}

/// Glob match: `*` any run of characters, `?` exactly one.
fn glob(pattern: &str, name: &str) -> bool {
    fn m(p: &[u8], n: &[u8]) -> bool {
        match p.first() {
            None => n.is_empty(),
            Some(b'*') => (0..=n.len()).any(|k| m(&p[1..], &n[k..])),
            Some(b'?') => !n.is_empty() && m(&p[1..], &n[1..]),
            Some(c) => n.first() == Some(c) && m(&p[1..], &n[1..]),
        }
    }
    m(pattern.as_bytes(), name.as_bytes())
}

/// Build the cycling problem for `task` on a loaded model.
pub fn build(loaded: LoadedModel, task: &CyclingTask) -> Result<CyclingProblem, String> {
    task.validate()?;
    let LoadedModel { mut model, osim, rider } = loaded;
    let mut warnings: Vec<String> = match &osim {
        Some(o) => o.report.unsupported.iter().map(|n| format!("unsupported: {n}")).chain(o.report.warnings.iter().map(|n| n.to_string())).collect(),
        None => vec![],
    };
    let crank = model.multibody.coordinate_index(&task.crank_coordinate).ok_or_else(|| {
        let names: Vec<&str> = model.multibody.coordinates.iter().map(|c| c.name.as_str()).collect();
        format!("task.crank_coordinate: the model has no coordinate '{}' (it has {})", task.crank_coordinate, names.join(", "))
    })?;
    if let Some(load) = &task.load {
        model.crank = Some(Crank { coordinate: crank, load: load.build()? });
    }
    if let Some(b) = task.activation_switch_smoothing {
        let mut smoothed = 0;
        for m in &mut model.muscles {
            if let cadence_model::activation::ActivationDynamics::FirstOrder { tau_act, tau_deact } = m.activation {
                m.activation = cadence_model::activation::ActivationDynamics::DeGroote2016 { tau_act, tau_deact, smoothing: b };
                smoothed += 1;
            }
        }
        if smoothed == 0 {
            return Err("task.activation_switch_smoothing: no muscle of this model has OpenSim's first-order activation dynamics (Millard2012, Thelen2003) to smooth".into());
        }
    }
    let metabolics = MetabolicsSpec::resolve_task(task.metabolics.as_ref(), &model, &mut warnings)?;
    let model = Arc::new(model);
    let t_end = task.duration();
    let isokinetic = task.isokinetic();
    let mut actuators = vec![];
    if isokinetic {
        // A motor holds the crank speed; its torque is a control.
        actuators.push(TaskActuator::direct("ergometer_torque", crank, 100.0, [-10.0, 10.0]));
    }
    let sweep = 2.0 * PI * task.revolutions;
    // A free cadence: the duration of the revolutions is a variable, starting from `t_end`.
    let duration = match task.cadence_rpm_range {
        Some([lo, hi]) => Duration::Free { lower: task.revolutions * 60.0 / hi, upper: task.revolutions * 60.0 / lo, guess: t_end },
        None => Duration::Fixed(t_end),
    };
    let with_accelerations = ImplicitOptions {
        periodic: task.periodic,
        // The crank takes no part in the constraint projection: a projection correction is no
        // force, and on the crank, which carries the load's resistive torque and inertia, it
        // would feed the load for free (measured before: a constant-power optimum with 4 W at
        // the pedals for the load's 150 W). The legs' coordinates restore consistency alone.
        unprojected: vec![crank],
        actuators: actuators.clone(),
        ..Default::default()
    };
    let (mut problem, vars) = match (task.formulation, task.accelerations.unwrap_or_default()) {
        (FormulationChoice::Explicit, _) if !model.constraints.is_empty() => {
            return Err("task.formulation = \"explicit\" with point constraints is not supported: use \"implicit\" (built-in rider: or model.pedal = \"spring\")".into());
        }
        (FormulationChoice::Explicit, Accelerations::ForwardDynamics) => {
            formulation::explicit_problem(model.clone(), duration, &ExplicitOptions { actuators: actuators.clone(), ..Default::default() })?
        }
        (FormulationChoice::Explicit, Accelerations::Solved) => formulation::explicit_solved_problem(model.clone(), duration, &with_accelerations)?,
        (FormulationChoice::Implicit, _) => formulation::implicit_problem(model.clone(), duration, &with_accelerations)?,
    };

    // The crank starts at crank_start_rad and, unless bounds say otherwise, turns forward at
    // 0.2 to 3 times its mean speed; a motor-held crank turns at exactly its mean speed.
    let c0 = task.crank_start_rad;
    problem.states[vars.q[crank]].initial = Some([c0, c0]);
    let omega_mean = sweep / t_end;
    // With a free cadence the bounds span the range's mean speeds.
    let (omega_low, omega_high) = match task.cadence_rpm_range {
        Some([lo, hi]) => (lo * 2.0 * PI / 60.0, hi * 2.0 * PI / 60.0),
        None => (omega_mean, omega_mean),
    };
    if isokinetic {
        problem.states[vars.qd[crank]].lower = omega_mean;
        problem.states[vars.qd[crank]].upper = omega_mean;
        if let Some(&acc) = vars.qdd.get(crank) {
            problem.controls[acc].lower = 0.0;
            problem.controls[acc].upper = 0.0;
        }
    } else {
        problem.states[vars.qd[crank]].lower = 0.2 * omega_low;
        problem.states[vars.qd[crank]].upper = 3.0 * omega_high;
    }
    apply_bounds(&mut problem, &task.bounds)?;
    // The crank must be able to turn as far as the task asks within its bounds.
    let crank_state = &problem.states[vars.q[crank]];
    if c0 < crank_state.lower || c0 + sweep > crank_state.upper {
        return Err(format!(
            "task.revolutions = {}: the crank turns from {c0} to {:.4} rad, outside its range [{:.4}, {:.4}] rad ({}): fewer revolutions, another task.crank_start_rad, or [[task.bounds]] for '{}'",
            task.revolutions,
            c0 + sweep,
            crank_state.lower,
            crank_state.upper,
            if task.bounds.iter().any(|b| glob(&b.variables, &crank_state.name)) { "task.bounds" } else { "the coordinate's range in the model" },
            crank_state.name
        ));
    }
    apply_defect_scale(&mut problem, &vars, &task.defect_scale);

    task.effort.add_to(&mut problem, &model, &vars);
    if let Some(goal) = &task.metabolic {
        let mass = crate::goals::metabolics::body_mass(&model, rider.as_ref());
        warnings.extend(goal.add_to(&mut problem, &model, &vars, mass)?);
    }
    if let Some(goal) = &task.muscle_criterion {
        goal.add_to(&mut problem, &model, &vars)?;
    }
    let groups = resolve_groups(&model, &task.excitation_groups)?;
    let followers = add_shared_excitations(&mut problem, &model, &vars, &groups);
    if task.block_excitations.is_some() && model.muscles.is_empty() {
        return Err("task.block_excitations: the model has no muscles".into());
    }
    // Blocks drive every excitation that is not a follower's.
    let blocks = task.block_excitations.as_ref().map(|b| {
        let driven: Vec<usize> = (0..model.muscles.len()).filter(|&m| !followers.contains(&vars.e[m])).collect();
        b.add_to(&mut problem, &model, &vars, &driven, vars.q[crank])
    });

    // Periodicity: states return to their start, the crank `revolutions` turns further. A
    // motor-held crank and a locked coordinate are periodic through their bounds already (rows
    // for them would be dependent).
    let mut periodic: Vec<(VarRef, f64)> = vec![];
    if task.periodic {
        let locked: Vec<usize> = model.multibody.coordinates.iter().enumerate().filter(|(_, c)| c.locked).flat_map(|(k, _)| [vars.q[k], vars.qd[k]]).collect();
        for i in 0..problem.states.len() {
            if (isokinetic && (i == vars.q[crank] || i == vars.qd[crank])) || locked.contains(&i) {
                continue;
            }
            periodic.push((VarRef::State(i), if i == vars.q[crank] { sweep } else { 0.0 }));
        }
    }
    // Block excitations repeat with the crank angle, which is periodic, and the excitations
    // follow their blocks: no periodicity rows of their own.
    if task.periodic_controls && blocks.is_none() {
        // Only the excitations: every other control (accelerations, muscle generalised forces,
        // multipliers, tendon-force rates) is fixed by the states and excitations at a node.
        // A follower's excitation is periodic through its leader's.
        periodic.extend(vars.e.iter().filter(|c| !followers.contains(c)).map(|&c| (VarRef::Control(c), 0.0)));
    }
    add_periodic(&mut problem, &periodic);

    if let Some(p) = task.average_power_w {
        add_average_power(&mut problem, &model, &vars, crank, p, task.average_power_tolerance_w.unwrap_or(0.0));
    }

    let mut tracked = vec![];
    for (i, g) in task.tracking.iter().enumerate() {
        let key = format!("task.tracking[{i}]");
        let (kind, inputs) = resolve(&model, &vars, &problem, rider.as_ref(), &g.output).map_err(|e| format!("{key}.output: {e}"))?;
        let unit = angle_unit(&model, &vars, &problem, &g.output);
        let cost = tracking_cost(g, &key, &model, kind.clone(), inputs.clone(), unit, t_end, task.revolutions)?;
        let reference = cost.term.params.clone().ok_or("internal: a tracking cost without its reference")?;
        problem.costs.push(cost);
        tracked.push(Tracked { goal: g.clone(), block: Arc::new(TrackingBlock { model: model.clone(), kind }), inputs, reference });
    }
    let mut cp = CyclingProblem { model, osim, rider, vars, problem, guess: Trajectory::default(), task: task.clone(), crank, tracked, warnings, metabolics, blocks };
    cp.guess = guess::initial_guess(&cp)?;
    if let Some(b) = &cp.blocks {
        b.fit_guess(&cp.problem, &cp.vars, &mut cp.guess);
    }
    Ok(cp)
}

/// [`build`] on the built-in rider with `params` (no model edits).
pub fn build_rider(params: &crate::bike_rider::BikeRiderParams, task: &CyclingTask) -> Result<CyclingProblem, String> {
    let spec = crate::source::ModelSpec { source: crate::source::ModelSource::BicycleRider(params.clone()), edits: Default::default() };
    build(crate::source::load(&spec)?, task)
}

/// `[[task.bounds]]` by variable name, in order.
pub(crate) fn apply_bounds(problem: &mut Problem, bounds: &[BoundSpec]) -> Result<(), String> {
    for (i, b) in bounds.iter().enumerate() {
        let mut hits = 0;
        for v in problem.states.iter_mut().chain(problem.controls.iter_mut()) {
            if glob(&b.variables, &v.name) {
                v.lower = b.lower;
                v.upper = b.upper;
                hits += 1;
            }
        }
        if hits == 0 {
            return Err(format!("task.bounds[{i}].variables = \"{}\" matches no state or control", b.variables));
        }
    }
    Ok(())
}

pub(crate) fn apply_defect_scale(problem: &mut Problem, vars: &VariableLayout, ds: &DefectScale) {
    for (indices, scale) in [(&vars.q, ds.coordinates), (&vars.qd, ds.speeds), (&vars.a, ds.activations)] {
        for &i in indices {
            problem.defect_scale[i] = scale;
        }
    }
    for &i in vars.fiber_length.iter().flatten() {
        problem.defect_scale[i] = ds.fiber_lengths;
    }
    for &i in vars.ft.iter().flatten() {
        problem.defect_scale[i] = ds.tendon_forces;
    }
    for pc in problem.path.iter_mut().filter(|p| p.name == "equations of motion") {
        pc.scale = ds.equations_of_motion;
    }
}

#[cfg(test)]
mod tests {
    use super::glob;

    #[test]
    fn glob_matches_runs() {
        assert!(glob("hip_flexion_*", "hip_flexion_r"));
        assert!(glob("*_speed", "knee_angle_r_speed"));
        assert!(glob("*_activation", "gasmed_l_activation"));
        assert!(glob("*", "anything"));
        assert!(glob("knee*_r", "knee_angle_r"));
        assert!(!glob("knee*_r", "knee_angle_l"));
        assert!(!glob("hip_flexion_r", "hip_flexion_r_speed"));
        assert!(glob("hip_flexion_?", "hip_flexion_l"));
        assert!(!glob("hip_flexion_?", "hip_flexion_l_speed"));
    }
}
