//! The inverse task (`[task] kind = "inverse"`, the problem Moco's `MocoInverse` solves): the
//! motion is given, and the muscle excitations and activations and the actuator controls that
//! produce it with least effort are found.
//!
//! - [`prescribed`]: the coordinates splined from a table, external loads, and what follows at
//!   each instant (inverse dynamics, muscle lengths, speeds and moment arms), computed once;
//! - [`balance`]: the equilibrium of one coordinate, the only block that couples muscles;
//! - [`outputs`]: muscle forces and actuator loads of a solution, and its summary.
//!
//! With the kinematics prescribed every collocation point is independent of the others except
//! through activation dynamics (and a compliant tendon's force state), and the equilibrium is
//! linear in the unknowns (a rigid DeGroote tendon's force is affine in activation, a compliant
//! tendon's is `F_max` times its state, whose fibre-tendon equilibrium is a constraint of its
//! own), so the NLP is a smooth, nearly quadratic problem.

pub mod balance;
pub mod control_tracking;
pub mod cycling3d;
pub mod guess;
pub mod joint_load;
pub mod outputs;
pub mod prescribed;

use crate::formulation::blocks::activation::ActivationBlock;
use crate::source::LoadedModel;
use balance::{Balance, BalanceInput};
use cadence_model::force::ForceElement;
use cadence_model::model::Model;
use cadence_ocp::blocks::PowerSum;
use cadence_ocp::{Cost, CostKind, Duration, Dynamics, PathConstraint, PathPart, Points, Problem, Term, Trajectory, VarRef, VarSpec};
use prescribed::{AppliedLoads, Prescribed, PrescribedMotion};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::Arc;

/// `[task]` of `kind = "inverse"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InverseTask {
    /// Coordinate values over time (`.sto`/`.mot`, OpenSim names or `/jointset/<joint>/<name>/value`
    /// columns; degrees converted when `inDegrees=yes`). Other columns are ignored (Moco's
    /// `kinematics_allow_extra_columns`).
    pub kinematics: PathBuf,
    /// Low-pass the kinematics at this cutoff (Hz) before splining them, as Moco's
    /// `TabOpLowPassFilter` on the kinematics' `TableProcessor` does (third-order Butterworth,
    /// forward and backward, on the table padded with its reflection; [`cadence_osim::filter`]).
    /// Unset: the table as it is.
    pub kinematics_lowpass_hz: Option<f64>,
    /// An OpenSim ExternalLoads `.xml` (its data file beside it), applied to the bodies it names.
    pub external_loads: Option<PathBuf>,
    /// Solve over `[initial_time, final_time]` (s) of the kinematics; unset: the whole table.
    pub initial_time: Option<f64>,
    pub final_time: Option<f64>,
    /// Residual actuators on the coordinates of the joints to ground (`[task.residuals]`, Moco's
    /// `ModOpAddResiduals`); they come before the reserves, which then skip those coordinates.
    pub residuals: Option<Residuals>,
    /// Add a coordinate actuator with this optimal force (N m or N) to every independent
    /// coordinate that has none (Moco's `ModOpAddReserves`); unset: no reserves.
    pub reserves_optimal_force: Option<f64>,
    /// Bound on the reserves' controls (`[-b, b]`; unset: unbounded, as Moco's default).
    pub reserves_max_control: Option<f64>,
    /// Weight of `integral of sum of squared controls` (excitations and actuator controls; Moco's
    /// `MocoControlGoal` with exponent 2).
    pub control_effort_weight: f64,
    /// Weight of `integral of sum of squared tendon force rates` (`d f_t/dt` of each compliant
    /// tendon's normalised force, Clancy et al.'s `zdot` term): the rates are free controls that
    /// need a small cost to be determined. Unset: 0.01, MocoInverse's
    /// `implicit_auxiliary_derivatives_weight`. Refused when every tendon is rigid.
    pub tendon_force_rate_weight: Option<f64>,
    /// Excitation and activation bounds of every muscle (Moco: `[0.01, 1]`, activations bounded
    /// as the excitations).
    pub excitation_bounds: [f64; 2],
    pub activation_bounds: [f64; 2],
    /// Constrain each muscle's initial activation to its initial excitation (MocoInverse's
    /// `MocoInitialActivationGoal`, an endpoint constraint), so the solve does not start from an
    /// arbitrary activation.
    pub initial_activation_from_excitation: bool,
    /// `[[task.control_tracking]]`: track controls against references (EMG).
    pub control_tracking: Vec<control_tracking::ControlTracking>,
    /// `[[task.joint_load]]`: minimise `weight * integral |F|^2 dt` of a joint's reaction force
    /// on its child (Clancy et al.'s tibiofemoral penalty on the knee).
    pub joint_load: Vec<joint_load::JointLoadGoal>,
    /// Joints whose reaction loads (force and moment on the child, at the child's joint frame
    /// origin, as OpenSim's JointReaction analysis reports them) go into outputs.csv and
    /// summary.json; `["all"]` for every joint.
    pub joint_reactions: Vec<String>,
    /// The frame the reaction outputs are expressed in: `child` (OpenSim's default), `parent`,
    /// `ground`.
    pub joint_reaction_frame: ReactionFrameChoice,
    /// Where the solver starts: `static-optimization` (each instant's least-squares muscle
    /// solution, [`guess`]) or `flat` (every activation and excitation 0.1, actuators 0).
    pub guess: InverseGuess,
}

/// `[task.residuals]`: Moco's `ModOpAddResiduals(rotational, translational, bound)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Residuals {
    /// N m.
    pub rotational_optimal_force: f64,
    /// N.
    pub translational_optimal_force: f64,
    /// Bound on their controls, `[-b, b]`.
    pub max_control: f64,
}

/// `task.joint_reaction_frame`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ReactionFrameChoice {
    #[default]
    Child,
    Parent,
    Ground,
}

impl ReactionFrameChoice {
    pub fn frame(self) -> cadence_model::multibody::ReactionFrame {
        use cadence_model::multibody::ReactionFrame;
        match self {
            ReactionFrameChoice::Child => ReactionFrame::Child,
            ReactionFrameChoice::Parent => ReactionFrame::Parent,
            ReactionFrameChoice::Ground => ReactionFrame::Ground,
        }
    }
}

/// `task.guess` of an inverse task.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InverseGuess {
    #[default]
    StaticOptimization,
    Flat,
}

impl Default for InverseTask {
    fn default() -> Self {
        InverseTask {
            kinematics: PathBuf::new(),
            kinematics_lowpass_hz: None,
            external_loads: None,
            initial_time: None,
            final_time: None,
            residuals: None,
            reserves_optimal_force: None,
            reserves_max_control: None,
            control_effort_weight: 1.0,
            tendon_force_rate_weight: None,
            excitation_bounds: [0.01, 1.0],
            activation_bounds: [0.01, 1.0],
            initial_activation_from_excitation: true,
            control_tracking: vec![],
            joint_load: vec![],
            joint_reactions: vec![],
            joint_reaction_frame: ReactionFrameChoice::default(),
            guess: InverseGuess::default(),
        }
    }
}

impl InverseTask {
    /// Range checks (messages start with the key).
    pub fn validate(&self) -> Result<(), String> {
        if self.kinematics.as_os_str().is_empty() {
            return Err("task.kinematics is missing: an inverse task needs the coordinates over time (a .sto or .mot file)".into());
        }
        if let (Some(a), Some(b)) = (self.initial_time, self.final_time) {
            if !(a.is_finite() && b.is_finite() && b > a) {
                return Err(format!("task.final_time = {b} must be after task.initial_time = {a}"));
            }
        }
        if let Some(f) = self.reserves_optimal_force.filter(|f| !(f.is_finite() && *f > 0.0)) {
            return Err(format!("task.reserves_optimal_force = {f} is out of range: expected a positive number"));
        }
        if let Some(b) = self.reserves_max_control.filter(|b| !(*b > 0.0)) {
            return Err(format!("task.reserves_max_control = {b} is out of range: expected a positive number"));
        }
        if self.reserves_max_control.is_some() && self.reserves_optimal_force.is_none() {
            return Err("task.reserves_max_control bounds the reserves: set task.reserves_optimal_force to add them".into());
        }
        if let Some(r) = &self.residuals {
            for (key, v) in [("rotational_optimal_force", r.rotational_optimal_force), ("translational_optimal_force", r.translational_optimal_force), ("max_control", r.max_control)] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(format!("task.residuals.{key} = {v} is out of range: expected a positive number"));
                }
            }
        }
        for g in &self.control_tracking {
            if !(g.weight.is_finite() && g.weight > 0.0) || !g.scale.is_finite() {
                return Err(format!("task.control_tracking.weight = {} / scale = {} (control '{}') are out of range: expected a positive weight and a finite scale", g.weight, g.scale, g.control));
            }
        }
        for g in &self.joint_load {
            if !(g.weight.is_finite() && g.weight > 0.0) {
                return Err(format!("task.joint_load.weight = {} (joint '{}') is out of range: expected a positive number", g.weight, g.joint));
            }
        }
        if let Some(w) = self.tendon_force_rate_weight.filter(|w| !(w.is_finite() && *w > 0.0)) {
            return Err(format!("task.tendon_force_rate_weight = {w} is out of range: expected a positive number"));
        }
        if !(self.control_effort_weight.is_finite() && self.control_effort_weight > 0.0) {
            return Err(format!("task.control_effort_weight = {} is out of range: expected a positive number", self.control_effort_weight));
        }
        for (key, [lo, hi]) in [("task.excitation_bounds", self.excitation_bounds), ("task.activation_bounds", self.activation_bounds)] {
            if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi && hi <= 1.0) {
                return Err(format!("{key} = [{lo}, {hi}] is out of range: expected 0 <= lower < upper <= 1"));
            }
        }
        Ok(())
    }
}

/// An actuator the inverse problem drives: a coordinate actuator of the model or a reserve.
#[derive(Clone, Debug, PartialEq)]
pub struct InverseActuator {
    pub name: String,
    pub coordinate: usize,
    pub optimal_force: f64,
    pub control_bounds: [f64; 2],
    /// Added by `task.reserves_optimal_force` or `[task.residuals]`, not in the model.
    pub reserve: bool,
}

/// The inverse problem built for a model.
pub struct InverseProblem {
    pub model: Arc<Model>,
    pub osim: Option<cadence_osim::OsimModel>,
    pub task: InverseTask,
    pub prescribed: Arc<Prescribed>,
    pub actuators: Vec<InverseActuator>,
    pub problem: Problem,
    pub guess: Trajectory,
    /// Data time of the problem's time 0.
    pub initial_time: f64,
    pub warnings: Vec<String>,
    /// Per muscle: (excitation control, activation state).
    pub muscle_vars: Vec<(usize, usize)>,
    /// Per muscle with a compliant tendon: (normalised tendon force state, its rate control).
    pub tendon_vars: Vec<Option<(usize, usize)>>,
    /// Per actuator, its control.
    pub actuator_controls: Vec<usize>,
}

impl InverseProblem {
    /// The variable muscle `m`'s tension is affine in ([`prescribed::MusclePoint::tension`]).
    pub fn tension_var(&self, m: usize) -> VarRef {
        tension_var(&self.muscle_vars, &self.tendon_vars, m)
    }

    /// Data time of the problem's end.
    pub fn final_time(&self) -> f64 {
        match self.problem.duration {
            Duration::Fixed(d) => self.initial_time + d,
            Duration::Free { guess, .. } => self.initial_time + guess,
        }
    }
}

/// The activation of a rigid tendon, the normalised tendon force of a compliant one.
fn tension_var(muscle_vars: &[(usize, usize)], tendon_vars: &[Option<(usize, usize)>], m: usize) -> VarRef {
    match tendon_vars[m] {
        Some((f, _)) => VarRef::State(f),
        None => VarRef::State(muscle_vars[m].1),
    }
}

/// MocoInverse's cost weight on the tendon force rates (`implicit_auxiliary_derivatives_weight`,
/// read from OpenSim 4.6's `MocoInverse::initialize`).
const DEFAULT_TENDON_FORCE_RATE_WEIGHT: f64 = 0.01;
/// Bounds of the normalised tendon force and of its rate (1/s): Moco's for DeGrooteFregly2016
/// (`[0, 5]`) and for implicit auxiliary derivatives (`[-1000, 1000]`).
const TENDON_FORCE_BOUNDS: [f64; 2] = [0.0, 5.0];
const TENDON_FORCE_RATE_BOUND: f64 = 1000.0;

/// The actuators: the model's coordinate actuators, then one reserve per independent coordinate
/// without one (with `task.reserves_optimal_force`).
fn actuators(model: &Model, rows: &prescribed::Rows, task: &InverseTask) -> Result<Vec<InverseActuator>, String> {
    let mb = &model.multibody;
    let mut out = vec![];
    for f in &model.forces {
        match f {
            ForceElement::CoordinateActuator(a) if a.activation.is_none() => {
                if rows.row_of[a.coordinate].is_none() {
                    return Err(format!("actuator '{}' drives '{}', a coordinate set by a coupler constraint", a.name, mb.coordinates[a.coordinate].name));
                }
                out.push(InverseActuator { name: a.name.clone(), coordinate: a.coordinate, optimal_force: a.optimal_force, control_bounds: a.control_range, reserve: false });
            }
            f if f.is_actuator() => {
                return Err(format!("the inverse task drives coordinate actuators only; '{}' is another kind of actuator", f.name()));
            }
            _ => {}
        }
    }
    if let Some(res) = &task.residuals {
        let roots: Vec<usize> = (0..mb.joints.len()).filter(|&j| mb.joints[j].parent == cadence_model::multibody::GROUND).collect();
        for &c in &rows.coordinates {
            let coord = &mb.coordinates[c];
            if !roots.contains(&coord.joint) || out.iter().any(|a| a.coordinate == c) {
                continue;
            }
            let force = match coord.motion {
                cadence_model::multibody::Motion::Rotation => res.rotational_optimal_force,
                cadence_model::multibody::Motion::Translation => res.translational_optimal_force,
            };
            let b = res.max_control;
            out.push(InverseActuator { name: format!("residual_{}", coord.name), coordinate: c, optimal_force: force, control_bounds: [-b, b], reserve: true });
        }
    }
    if let Some(force) = task.reserves_optimal_force {
        let b = task.reserves_max_control.unwrap_or(f64::INFINITY);
        for &c in &rows.coordinates {
            if out.iter().any(|a| a.coordinate == c) {
                continue;
            }
            let name = format!("reserve_{}", mb.coordinates[c].name);
            out.push(InverseActuator { name, coordinate: c, optimal_force: force, control_bounds: [-b, b], reserve: true });
        }
    }
    Ok(out)
}

/// The kinematics table's columns in model coordinate order (`None` for a coordinate it lacks).
pub(crate) fn kinematics_columns(osim: Option<&cadence_osim::OsimModel>, table: &cadence_osim::Table, model: &Model) -> Vec<Option<Vec<f64>>> {
    let mb = &model.multibody;
    let mut cols = vec![];
    for (c, coord) in mb.coordinates.iter().enumerate() {
        let mut names = vec![coord.name.clone()];
        if let Some(o) = osim {
            names.push(format!("/jointset/{}/{}/value", o.coordinates[c].joint, coord.name));
        }
        let col = names.iter().find_map(|n| table.column(n)).map(|v| {
            let rotational = matches!(coord.motion, cadence_model::multibody::Motion::Rotation);
            v.iter().map(|x| if table.in_degrees && rotational { x.to_radians() } else { *x }).collect::<Vec<f64>>()
        });
        cols.push(col);
    }
    cols
}

/// Build the inverse problem for `task` on a loaded model.
pub fn build(loaded: LoadedModel, task: &InverseTask) -> Result<InverseProblem, String> {
    task.validate()?;
    let mut warnings: Vec<String> = match &loaded.osim {
        Some(o) => o.report.unsupported.iter().map(|n| format!("unsupported: {n}")).chain(o.report.warnings.iter().map(|n| n.to_string())).collect(),
        None => vec![],
    };
    let model = &loaded.model;
    if !model.constraints.is_empty() || !model.welds.is_empty() || !model.points_on_lines.is_empty() || model.crank.is_some() {
        return Err("the inverse task takes models whose only constraints are coordinate couplers (this one has point, weld or point-on-line constraints, or a crank)".into());
    }
    if let Some(m) = model.muscles.iter().find(|m| !m.has_tendon_force_form()) {
        return Err(format!("muscle '{}' has a compliant tendon with no tendon-force form (a Schutte 1993 muscle): replace it (model.muscles = \"degroote\")", m.name));
    }
    let any_compliant = model.muscles.iter().any(|m| m.compliant());
    if task.tendon_force_rate_weight.is_some() && !any_compliant {
        return Err("task.tendon_force_rate_weight weighs the compliant tendons' force rates, and every tendon of this model is rigid (model.rigid_tendons)".into());
    }
    let mut table = cadence_osim::read_storage(&task.kinematics).map_err(|e| e.to_string())?;
    if let Some(hz) = task.kinematics_lowpass_hz {
        cadence_osim::filter::lowpass_table(&mut table, hz, &format!("task.kinematics_lowpass_hz: {}", task.kinematics.display()))?;
    }
    let columns = kinematics_columns(loaded.osim.as_ref(), &table, model);
    let motion = PrescribedMotion::new(model, &table.time, columns).map_err(|e| format!("{}: {e}", task.kinematics.display()))?;
    let [t_first, t_last] = motion.time_range;
    let t0 = task.initial_time.unwrap_or(t_first);
    let t1 = task.final_time.unwrap_or(t_last);
    if !(t0 >= t_first && t1 <= t_last && t1 > t0) {
        return Err(format!("task.initial_time / task.final_time = [{t0}, {t1}] s must lie inside the kinematics' time range [{t_first}, {t_last}] s"));
    }
    if !motion.missing.is_empty() {
        warnings.push(format!("the kinematics have no column for {}: held at their default values", motion.missing.join(", ")));
    }
    let loads = match &task.external_loads {
        Some(p) => {
            let l = cadence_osim::read_external_loads(p).map_err(|e| e.to_string())?;
            let [a, b] = l.time_range();
            if !(a <= t0 && b >= t1) {
                return Err(format!("{}: the force data cover [{a}, {b}] s, not the whole solve [{t0}, {t1}] s", l.data_file.display()));
            }
            Some(AppliedLoads::new(model, l)?)
        }
        None => None,
    };
    let joint_index = |name: &str, key: &str| -> Result<usize, String> {
        let mb = &model.multibody;
        mb.joints.iter().position(|j| j.name == name).ok_or_else(|| {
            let names: Vec<&str> = mb.joints.iter().map(|j| j.name.as_str()).collect();
            format!("{key}: the model has no joint '{name}' (it has {})", names.join(", "))
        })
    };
    let mut load_joints = vec![];
    for g in &task.joint_load {
        let j = joint_index(&g.joint, "task.joint_load.joint")?;
        if crate::inverse::joint_load::crossing_muscles(model, j).is_empty() {
            return Err(format!("task.joint_load.joint: no muscle crosses joint '{}', so no control changes its load", g.joint));
        }
        load_joints.push(j);
    }
    for name in &task.joint_reactions {
        if name != "all" {
            joint_index(name, "task.joint_reactions")?;
        }
    }
    // A function-based path loads no body: a reaction would leave its muscle out.
    if !task.joint_reactions.is_empty() || !task.joint_load.is_empty() {
        if let Some(m) = model.muscles.iter().find(|m| m.path.function.is_some()) {
            let key = if task.joint_load.is_empty() { "task.joint_reactions" } else { "task.joint_load" };
            return Err(format!("{key}: muscle '{}' has a function-based path, whose tension acts on coordinates, not on bodies, so joint reactions would leave it out: drop model.function_based_paths or the reactions", m.name));
        }
    }
    let model = Arc::new(loaded.model.clone());
    let prescribed = Arc::new(Prescribed::new(model.clone(), motion, loads, t0, load_joints));
    let acts = actuators(&model, &prescribed.rows, task)?;

    let mut problem = Problem::new(Duration::Fixed(t1 - t0));
    let mut muscle_vars = vec![];
    for m in &model.muscles {
        let e = problem.add_control(VarSpec::new(format!("{}_excitation", m.name), task.excitation_bounds[0], task.excitation_bounds[1]));
        let a = problem.add_state(VarSpec::new(format!("{}_activation", m.name), task.activation_bounds[0], task.activation_bounds[1]));
        muscle_vars.push((e, a));
    }
    let tendon_vars: Vec<Option<(usize, usize)>> = model
        .muscles
        .iter()
        .map(|m| {
            m.compliant().then(|| {
                let f = problem.add_state(VarSpec::new(format!("{}_tendon_force", m.name), TENDON_FORCE_BOUNDS[0], TENDON_FORCE_BOUNDS[1]));
                let df = problem.add_control(VarSpec::new(format!("{}_tendon_force_rate", m.name), -TENDON_FORCE_RATE_BOUND, TENDON_FORCE_RATE_BOUND));
                (f, df)
            })
        })
        .collect();
    let actuator_controls: Vec<usize> = acts.iter().map(|a| problem.add_control(VarSpec::new(a.name.clone(), a.control_bounds[0], a.control_bounds[1]))).collect();
    for (k, &(e, a)) in muscle_vars.iter().enumerate() {
        let block = Arc::new(ActivationBlock { model: model.clone(), muscle: k });
        problem.dynamics.push(Dynamics { term: Term::new(format!("activation {}", model.muscles[k].name), block, vec![VarRef::Control(e), VarRef::State(a)]), states: vec![a] });
    }
    // A compliant tendon: d f_t/dt = its rate control, and the fibre-tendon equilibrium at
    // every point (De Groote et al. 2016's implicit form).
    let mut tendon_parts = vec![];
    for (k, tv) in tendon_vars.iter().enumerate() {
        let Some((f, df)) = *tv else { continue };
        let name = &model.muscles[k].name;
        problem.dynamics.push(Dynamics { term: Term::new(format!("tendon force {name}"), Arc::new(cadence_ocp::blocks::Identity(1)), vec![VarRef::Control(df)]), states: vec![f] });
        let block = Arc::new(balance::TendonEquilibrium { model: model.clone(), muscle: k });
        let (pre, b) = (prescribed.clone(), block.clone());
        let params: cadence_ocp::ParamFn = Arc::new(move |t| b.params(&pre, t));
        let vars = vec![VarRef::State(muscle_vars[k].1), VarRef::State(f), VarRef::Control(df)];
        tendon_parts.push(PathPart { term: Term::new(format!("tendon equilibrium {name}"), block, vars).with_params(params), rows: vec![tendon_parts.len()], coef: 1.0 });
    }
    // One equilibrium row per independent coordinate: what its actuators and the muscles
    // spanning it apply equals what the motion requires.
    let rows = &prescribed.rows;
    let mut parts = vec![];
    for (r, &c) in rows.coordinates.iter().enumerate() {
        let mut inputs = vec![];
        let mut vars = vec![];
        for (k, a) in acts.iter().enumerate().filter(|(_, a)| a.coordinate == c) {
            inputs.push(BalanceInput::Actuator { optimal_force: a.optimal_force });
            vars.push(VarRef::Control(actuator_controls[k]));
        }
        for (m, spanned) in prescribed.spanned_rows.iter().enumerate() {
            if spanned.contains(&r) {
                inputs.push(BalanceInput::Muscle { muscle: m, affine: Balance::is_affine(&model, m) });
                vars.push(tension_var(&muscle_vars, &tendon_vars, m));
            }
        }
        let name = &model.multibody.coordinates[c].name;
        if inputs.is_empty() {
            return Err(format!("coordinate '{name}' has no muscle and no actuator to move it: add reserves (task.reserves_optimal_force)"));
        }
        let block = Arc::new(Balance { model: model.clone(), row: r, inputs });
        let (pre, b) = (prescribed.clone(), block.clone());
        let params: cadence_ocp::ParamFn = Arc::new(move |t| b.params(&pre, t));
        parts.push(PathPart { term: Term::new(format!("equilibrium {name}"), block, vars).with_params(params), rows: vec![r], coef: 1.0 });
    }
    let n = rows.coordinates.len();
    problem.path.push(PathConstraint { name: "equilibrium".into(), parts, lower: vec![0.0; n], upper: vec![0.0; n], points: Points::All, scale: 1.0 });
    if !tendon_parts.is_empty() {
        let n = tendon_parts.len();
        problem.path.push(PathConstraint { name: "tendon equilibrium".into(), parts: tendon_parts, lower: vec![0.0; n], upper: vec![0.0; n], points: Points::All, scale: 1.0 });
    }
    // Effort: every excitation and actuator control squared, one term each (Moco's
    // MocoControlGoal, exponent 2); the tendon force rates have their own weight.
    let square = Arc::new(PowerSum { n: 1, exponent: 2.0 });
    let rates: Vec<usize> = tendon_vars.iter().flatten().map(|v| v.1).collect();
    let rate_weight = task.tendon_force_rate_weight.unwrap_or(DEFAULT_TENDON_FORCE_RATE_WEIGHT);
    for (i, c) in problem.controls.clone().iter().enumerate() {
        let (what, weight) = if rates.contains(&i) { ("tendon_force_rate", rate_weight) } else { ("effort", task.control_effort_weight) };
        problem.costs.push(Cost { term: Term::new(format!("{what} {}", c.name), square.clone(), vec![VarRef::Control(i)]), weight, kind: CostKind::Integral });
    }
    for (k, g) in task.joint_load.iter().enumerate() {
        let muscles = prescribed.load_joints[k].1.clone();
        let inputs: Vec<VarRef> = muscles.iter().map(|&m| tension_var(&muscle_vars, &tendon_vars, m)).collect();
        let pre = prescribed.clone();
        let params: cadence_ocp::ParamFn = Arc::new(move |t| match pre.at(t) {
            Ok(p) => p.reactions[k].params(),
            Err(_) => vec![f64::NAN; 3 + 3 * pre.load_joints[k].1.len()],
        });
        let block = Arc::new(joint_load::JointLoadBlock { n: muscles.len() });
        problem.costs.push(Cost { term: Term::new(format!("joint load {}", g.joint), block, inputs).with_params(params), weight: g.weight, kind: CostKind::Integral });
    }
    for g in &task.control_tracking {
        let reference = control_tracking::Reference::read(g)?;
        let name = if model.muscle_index(&g.control).is_some() { format!("{}_excitation", g.control) } else { g.control.clone() };
        let c = problem.control_index(&name).ok_or_else(|| format!("task.control_tracking.control: '{}' is neither a muscle nor an actuator of this problem", g.control))?;
        if reference.at(t0).is_none() || reference.at(t1).is_none() {
            return Err(format!("task.control_tracking: {} does not cover [{t0}, {t1}] s", g.reference.display()));
        }
        let params: cadence_ocp::ParamFn = Arc::new(move |t| vec![reference.at(t + t0).unwrap_or(f64::NAN)]);
        let term = Term::new(format!("tracking {}", g.control), Arc::new(control_tracking::TrackingSquare), vec![VarRef::Control(c)]).with_params(params);
        problem.costs.push(Cost { term, weight: g.weight, kind: CostKind::Integral });
    }
    if task.initial_activation_from_excitation {
        for (k, &(e, a)) in muscle_vars.iter().enumerate() {
            problem.endpoints.push(cadence_ocp::EndpointConstraint {
                name: format!("initial activation {}", model.muscles[k].name),
                terms: vec![(cadence_ocp::Endpoint::First, VarRef::State(a), 1.0), (cadence_ocp::Endpoint::First, VarRef::Control(e), -1.0)],
                lower: 0.0,
                upper: 0.0,
            });
        }
    }
    // The problem's time starts at the motion's first instant, t0.
    let named: Vec<(&str, usize)> = model.muscles.iter().map(|m| m.name.as_str()).zip(muscle_vars.iter().map(|v| v.0)).chain(acts.iter().map(|a| a.name.as_str()).zip(actuator_controls.iter().copied())).collect();
    crate::formulation::prescribe_controls(&mut problem, &model, &named, t0)?;
    problem.validate()?;
    // Check that every instant can be evaluated before anything is solved (the ends at least;
    // the transcription evaluates every collocation point).
    for t in [0.0, t1 - t0] {
        prescribed.at(t)?;
    }
    if any_compliant {
        compliant_tendons_fit(&prescribed, t1 - t0)?;
    }
    let guess = match task.guess {
        InverseGuess::Flat => flat_guess(&problem, t1 - t0, task),
        InverseGuess::StaticOptimization => {
            // Every 5 ms (the transcription interpolates it onto the mesh).
            let n = ((t1 - t0) / GUESS_STEP_S).ceil() as usize + 1;
            let times: Vec<f64> = (0..n).map(|i| (t1 - t0) * i as f64 / (n - 1) as f64).collect();
            guess::static_optimization(&problem, &prescribed, &acts, &muscle_vars, &tendon_vars, &actuator_controls, task.activation_bounds, &times)
                .ok_or("the static-optimisation guess could not evaluate every instant")?
        }
    };
    let LoadedModel { osim, .. } = loaded;
    Ok(InverseProblem { model, osim, task: task.clone(), prescribed, actuators: acts, problem, guess, initial_time: t0, warnings, muscle_vars, tendon_vars, actuator_controls })
}

/// A compliant tendon is never shorter than its slack length, so where the muscle-tendon unit
/// is shorter than that (sampled every [`GUESS_STEP_S`]) the fibre would need a negative
/// length and no tension satisfies the fibre-tendon equilibrium: refused, naming the muscle.
fn compliant_tendons_fit(pre: &Prescribed, duration: f64) -> Result<(), String> {
    let n = (duration / GUESS_STEP_S).ceil() as usize + 1;
    for i in 0..n {
        let t = duration * i as f64 / (n - 1) as f64;
        let p = pre.at(t)?;
        for (m, mp) in pre.model.muscles.iter().zip(&p.muscles) {
            if m.compliant() && mp.length <= m.tendon_slack_length() {
                return Err(format!(
                    "muscle '{}' is {:.4} m long at t = {:.4} s, shorter than its tendon slack length {:.4} m: a compliant tendon cannot be that short, so the fibre-tendon equilibrium has no solution; make its tendon rigid (model.rigid_tendons = [\"{}\", ...])",
                    m.name,
                    mp.length,
                    t + pre.time_offset,
                    m.tendon_slack_length(),
                    m.name
                ));
            }
        }
    }
    Ok(())
}

/// Spacing of the static-optimisation guess (s).
const GUESS_STEP_S: f64 = 0.005;

/// Every activation and excitation at 0.1 (within bounds), actuator controls at 0.
fn flat_guess(problem: &Problem, duration: f64, task: &InverseTask) -> Trajectory {
    let n = 11;
    let time: Vec<f64> = (0..n).map(|i| duration * i as f64 / (n - 1) as f64).collect();
    let clamp = |v: f64, b: [f64; 2]| v.clamp(b[0], b[1]);
    let states = vec![problem.states.iter().map(|_| clamp(0.1, task.activation_bounds)).collect::<Vec<f64>>(); n];
    let controls = vec![
        problem.controls.iter().map(|c| if c.name.ends_with("_excitation") { clamp(0.1, task.excitation_bounds) } else { 0.0f64.clamp(c.lower, c.upper) }).collect::<Vec<f64>>();
        n
    ];
    Trajectory::for_problem(problem, time, states, controls)
}
