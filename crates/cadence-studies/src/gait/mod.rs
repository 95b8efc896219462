//! The gait task (`[task] kind = "gait"`): walking on an OpenSim model with foot-ground
//! contact (`SmoothSphereHalfSpaceForce`), the problems Moco's example2DWalking solves.
//!
//! A half stride with right-left symmetry (every right state at the end equals the left one at
//! the start, and the reverse; the forward coordinate excluded), or a full stride with
//! periodicity; a prescribed average speed (the centre of mass's forward velocity averaged over
//! the motion); effort of every control (excitations and actuators), optionally per distance
//! travelled; free or fixed final time; tracking of coordinates and speeds and of each foot's
//! contact force against an ExternalLoads file.
//!
//! - [`blocks`]: centre-of-mass velocity, contact-force tracking, squared deviations;
//! - [`outputs`]: ground reaction forces per foot, joint moments, stride numbers, the full stride.

pub mod blocks;
pub mod outputs;

use crate::cycling::{apply_bounds, apply_defect_scale, BoundSpec, DefectScale};
use crate::formulation::{self, ImplicitOptions, TaskActuator, VariableLayout};
use crate::goals::metabolics::{MetabolicGoal, MetabolicsSpec, ResolvedMetabolics};
use crate::inverse::prescribed::PrescribedMotion;
use crate::source::LoadedModel;
use blocks::{ComVelocityBlock, ContactTrackingBlock, PassiveTorqueBlock, Projection, SquaredDeviation};
use cadence_model::function::CubicSpline;
use cadence_model::force::ForceElement;
use cadence_model::model::Model;
use cadence_ocp::blocks::PowerSum;
use cadence_ocp::{AverageConstraint, Cost, CostKind, Duration, Endpoint, EndpointConstraint, Problem, Term, Trajectory, VarRef};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::Arc;

/// `task.stride`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stride {
    /// Half a gait cycle; at the end every right state equals the left one at the start and the
    /// reverse (Moco's symmetry goal); mirrored into a full stride on output.
    #[default]
    Half,
    /// A whole gait cycle; every state returns to its start.
    Full,
}

/// `[task.effort]`: Moco's MocoControlGoal, `weight * integral sum |u|^exponent dt` over every
/// control (muscle excitations and actuator controls).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitEffort {
    pub weight: f64,
    pub exponent: f64,
    /// Divided by the distance travelled (Moco's `divide_by_displacement`). Needs
    /// `task.average_speed_m_s`: the distance is then `speed * duration`, so the goal is
    /// `weight / speed` times the time average of the integrand (equal at every point that meets
    /// the speed constraint, and smooth where the displacement would divide).
    pub divide_by_displacement: bool,
}

impl Default for GaitEffort {
    fn default() -> Self {
        GaitEffort { weight: 1.0, exponent: 2.0, divide_by_displacement: false }
    }
}

/// `[task.state_tracking]`: MocoTrack's state tracking, `weight * integral sum (x - x_ref)^2 dt`
/// over every coordinate the reference names (and its speed, the derivative of the reference's
/// spline, with `speeds = true`: MocoTrack's `track_reference_position_derivatives`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateTracking {
    /// `.sto`/`.mot` with coordinate columns (OpenSim names or `/jointset/<joint>/<name>/value`).
    pub reference: PathBuf,
    #[serde(default = "one")]
    pub weight: f64,
    #[serde(default = "yes")]
    pub speeds: bool,
}

/// One foot's contact forces against one ExternalForce of the loads file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactGroup {
    /// The ExternalForce's name in the ExternalLoads file.
    pub external_force: String,
    /// `SmoothSphereHalfSpaceForce` names whose forces on their spheres are summed.
    pub forces: Vec<String>,
}

/// `task.contact_tracking.projection`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ProjectionChoice {
    #[default]
    None,
    Vector,
    Plane,
}

/// `[task.contact_tracking]`: Moco's MocoContactTrackingGoal, `weight * integral sum over groups
/// |P (F - F_ref)|^2 dt / (m g)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactTracking {
    pub external_loads: PathBuf,
    #[serde(default = "one")]
    pub weight: f64,
    #[serde(default)]
    pub projection: ProjectionChoice,
    #[serde(default)]
    pub projection_vector: Option<[f64; 3]>,
    pub groups: Vec<ContactGroup>,
}

/// `[task.metabolic]` of a gait task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitMetabolic {
    pub weight: f64,
    /// Divided by the distance travelled: `weight / speed` times the time average (needs
    /// `task.average_speed_m_s`, as the effort's).
    pub divide_by_displacement: bool,
}

impl Default for GaitMetabolic {
    fn default() -> Self {
        GaitMetabolic { weight: 1.0, divide_by_displacement: false }
    }
}

fn one() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}

/// `task.guess` of a gait task.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitGuess {
    /// `reference` (the default): coordinates and speeds from the state-tracking reference
    /// (MocoTrack's `apply_tracked_states_to_guess`), activations and excitations 0.1; `file`: a
    /// previous gait solution's states.sto and controls.sto (columns by the problem's variable
    /// names), stretched to the duration.
    pub kind: GaitGuessKind,
    pub states: Option<PathBuf>,
    pub controls: Option<PathBuf>,
    /// With `kind = "file"`: variables the files have no column for start where a reference
    /// guess starts them (muscle activations and excitations 0.1, everything else 0), and the
    /// run lists them; without it a missing column is an error. For a guess from another model's
    /// solution: a torque-driven model started from a muscle-driven gait's kinematics.
    pub fill_missing: bool,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GaitGuessKind {
    #[default]
    Reference,
    File,
}

/// `[task]` of `kind = "gait"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitTask {
    pub stride: Stride,
    /// The coordinate along which the model walks: excluded from symmetry and periodicity.
    pub forward_coordinate: String,
    /// Where the forward coordinate starts (m). A gait that nothing ties to a place along the
    /// walkway can start anywhere: that free direction makes Newton's KKT matrix singular, so
    /// unless a tracking goal places the motion the start is pinned, here or by default at 0
    /// (clamped to the coordinate's bounds). The optimum is the same, moved to start there.
    pub forward_coordinate_start: Option<f64>,
    /// Time of the first point (s): references are read from here.
    pub initial_time: f64,
    /// Fixed final time (s); give this or `final_time_range`.
    pub final_time: Option<f64>,
    /// Free final time within `[lo, hi]` (s).
    pub final_time_range: Option<[f64; 2]>,
    /// The centre of mass's forward velocity averaged over the motion (m/s).
    pub average_speed_m_s: Option<f64>,
    pub effort: GaitEffort,
    /// `[task.acceleration_effort]`: the same form over the coordinates' accelerations (the
    /// implicit formulation's controls), `weight * integral sum |qddot|^exponent dt`, optionally
    /// per distance: the joint-acceleration term of Falisse et al. 2019's and Chen et al.'s gait
    /// costs, which keeps a torque-driven gait from exploiting jerky motion.
    pub acceleration_effort: Option<GaitEffort>,
    /// `[task.passive_torque_effort]`: the same form over the model's passive joint torques
    /// (every ExpressionBasedCoordinateForce and CoordinateLimitForce), `weight * integral sum
    /// |T|^exponent dt`: the passive-torque term of Chen et al.'s and Falisse et al.'s costs.
    pub passive_torque_effort: Option<GaitEffort>,
    /// `[task.metabolics]`: report a metabolic energy model's rate per point and its averages,
    /// with the cost of transport (as for cycling).
    pub metabolics: Option<MetabolicsSpec>,
    /// `[task.metabolic]`: minimise the smoothed Bhargava 2004 rate (W/kg), optionally per
    /// distance (J/(kg m)), the metabolic term of Falisse et al.'s and Chen et al.'s gait costs.
    pub metabolic: Option<GaitMetabolic>,
    pub state_tracking: Option<StateTracking>,
    pub contact_tracking: Option<ContactTracking>,
    pub bounds: Vec<BoundSpec>,
    /// Scale factors of the defect and equation-of-motion rows (as a cycling task's).
    pub defect_scale: DefectScale,
    pub guess: GaitGuess,
}

impl Default for GaitTask {
    fn default() -> Self {
        GaitTask {
            stride: Stride::Half,
            forward_coordinate: "pelvis_tx".into(),
            forward_coordinate_start: None,
            initial_time: 0.0,
            final_time: None,
            final_time_range: None,
            average_speed_m_s: None,
            effort: GaitEffort::default(),
            acceleration_effort: None,
            passive_torque_effort: None,
            metabolics: None,
            metabolic: None,
            state_tracking: None,
            contact_tracking: None,
            bounds: vec![],
            defect_scale: DefectScale::default(),
            guess: GaitGuess::default(),
        }
    }
}

impl GaitTask {
    /// Checks that need no model. Messages start with the dotted key.
    pub fn validate(&self) -> Result<(), String> {
        use crate::cycling::check_range;
        check_range("task.initial_time", self.initial_time, -1e4, 1e4)?;
        match (self.final_time, self.final_time_range) {
            (Some(_), Some(_)) => return Err("task.final_time_range: give task.final_time (fixed) or task.final_time_range (free), not both".into()),
            (None, None) => return Err("task.final_time: missing; give task.final_time (s) or task.final_time_range = [lo, hi] (s)".into()),
            (Some(t), None) => {
                if !(t > self.initial_time && t - self.initial_time <= 100.0) {
                    return Err(format!("task.final_time = {t} must be after task.initial_time = {} (and within 100 s of it)", self.initial_time));
                }
            }
            (None, Some([lo, hi])) => {
                if !(lo > self.initial_time && hi > lo && hi - self.initial_time <= 100.0) {
                    return Err(format!("task.final_time_range = [{lo}, {hi}]: expected initial_time < lower < upper (within 100 s)"));
                }
                if self.state_tracking.is_some() || self.contact_tracking.is_some() {
                    return Err("task.final_time_range: tracking goals follow references in time, which a free final time would stretch; give task.final_time".into());
                }
            }
        }
        if let Some(v) = self.average_speed_m_s {
            check_range("task.average_speed_m_s", v, -20.0, 20.0)?;
        }
        for (key, e) in [("task.effort", Some(&self.effort)), ("task.acceleration_effort", self.acceleration_effort.as_ref()), ("task.passive_torque_effort", self.passive_torque_effort.as_ref())] {
            let Some(e) = e else { continue };
            check_range(&format!("{key}.weight"), e.weight, 0.0, 1e6)?;
            check_range(&format!("{key}.exponent"), e.exponent, 2.0, 10.0)?;
            if e.divide_by_displacement && self.average_speed_m_s.is_none() {
                return Err(format!("{key}.divide_by_displacement needs task.average_speed_m_s (the distance is speed times duration)"));
            }
            if e.divide_by_displacement && self.average_speed_m_s == Some(0.0) {
                return Err(format!("{key}.divide_by_displacement with task.average_speed_m_s = 0: no distance to divide by"));
            }
        }
        if let Some(m) = &self.metabolic {
            check_range("task.metabolic.weight", m.weight, 0.0, 1e6)?;
            if m.divide_by_displacement && !matches!(self.average_speed_m_s, Some(v) if v != 0.0) {
                return Err("task.metabolic.divide_by_displacement needs a nonzero task.average_speed_m_s (the distance is speed times duration)".into());
            }
        }
        if let Some(s) = &self.state_tracking {
            check_range("task.state_tracking.weight", s.weight, 0.0, 1e6)?;
        }
        if let Some(c) = &self.contact_tracking {
            check_range("task.contact_tracking.weight", c.weight, 0.0, 1e6)?;
            if c.groups.is_empty() {
                return Err("task.contact_tracking.groups: empty; give one [[task.contact_tracking.groups]] per foot".into());
            }
            match (c.projection, c.projection_vector) {
                (ProjectionChoice::None, Some(_)) => return Err("task.contact_tracking.projection_vector needs projection = \"vector\" or \"plane\"".into()),
                (ProjectionChoice::Vector | ProjectionChoice::Plane, None) => return Err("task.contact_tracking.projection_vector: missing; the vector (or the plane's normal) to project onto".into()),
                (_, Some(v)) if !(v.iter().map(|x| x * x).sum::<f64>() > 1e-24) => return Err("task.contact_tracking.projection_vector must not be zero".into()),
                _ => {}
            }
        }
        for (i, b) in self.bounds.iter().enumerate() {
            if !(b.lower <= b.upper) {
                return Err(format!("task.bounds[{i}]: lower {} is above upper {}", b.lower, b.upper));
            }
        }
        self.defect_scale.validate()?;
        match (self.guess.kind, &self.guess.states, &self.guess.controls) {
            (GaitGuessKind::Reference, None, None) => {
                if self.guess.fill_missing {
                    return Err("task.guess.fill_missing applies to a guess from files (task.guess.kind = \"file\")".into());
                }
                if self.state_tracking.is_none() {
                    return Err("task.guess.kind = \"reference\" (the default) takes the coordinates of task.state_tracking, which this task has not: give task.guess.kind = \"file\" with states and controls files".into());
                }
            }
            (GaitGuessKind::Reference, _, _) => return Err("task.guess.states: a reference guess reads no files; set task.guess.kind = \"file\"".into()),
            (GaitGuessKind::File, Some(_), Some(_)) => {}
            (GaitGuessKind::File, _, _) => return Err("task.guess: a guess from files needs task.guess.states and task.guess.controls".into()),
        }
        Ok(())
    }
}

/// One foot's contact forces as built.
#[derive(Clone, Debug)]
pub struct Foot {
    /// `r`, `l` or the group's name.
    pub name: String,
    /// Indices of its `SmoothSphereHalfSpaceForce` elements in the model's forces.
    pub contacts: Vec<usize>,
}

/// Everything built for one gait solve, and what is needed to read its solution.
pub struct GaitProblem {
    pub model: Arc<Model>,
    pub osim: Option<cadence_osim::OsimModel>,
    pub vars: VariableLayout,
    pub problem: Problem,
    pub guess: Trajectory,
    pub task: GaitTask,
    pub actuators: Vec<TaskActuator>,
    /// Feet: contact forces grouped by the side their sphere's body is on (`_r`, `_l`).
    pub feet: Vec<Foot>,
    pub forward: usize,
    /// Names of the symmetry (or periodicity) endpoint rows.
    pub symmetry_rows: Vec<String>,
    /// The probe `[task.metabolics]` resolved to.
    pub metabolics: Option<ResolvedMetabolics>,
    pub warnings: Vec<String>,
}

impl GaitProblem {
    /// Duration of a trajectory of this problem.
    /// Coordinate `c` is an angle (plotted in degrees).
    pub fn rotational(&self, c: usize) -> bool {
        matches!(self.model.multibody.coordinates[c].motion, cadence_model::multibody::Motion::Rotation)
    }

    pub fn duration(&self, traj: &Trajectory) -> f64 {
        traj.time.last().copied().unwrap_or(0.0) - traj.time.first().copied().unwrap_or(0.0)
    }
}

/// The right-left mirror of a variable name: `_r` and `_l` tokens swapped (`hip_flexion_r` ->
/// `hip_flexion_l`, `soleus_l_activation` -> `soleus_r_activation`).
pub fn mirror_name(name: &str) -> String {
    name.split('_').map(|t| match t {
        "r" => "l",
        "l" => "r",
        other => other,
    }).collect::<Vec<_>>().join("_")
}

/// The model's coordinate actuators (with or without first-order activation) as task controls
/// (the implicit formulation takes actuators through its options), removed from its forces; any
/// other actuator is refused.
fn take_actuators(model: &mut Model) -> Result<Vec<TaskActuator>, String> {
    let mut out = vec![];
    let mut kept = vec![];
    for f in std::mem::take(&mut model.forces) {
        match f {
            ForceElement::CoordinateActuator(a) => {
                out.push(TaskActuator { name: a.name.clone(), coordinate: a.coordinate, optimal_force: a.optimal_force, control_bounds: a.control_range, activation: a.activation.clone() });
            }
            f if f.is_actuator() => return Err(format!("the gait task drives coordinate actuators only; '{}' is another kind of actuator", f.name())),
            f => kept.push(f),
        }
    }
    model.forces = kept;
    Ok(out)
}

/// Contact forces grouped by foot: by the side token (`r`, `l`) of their sphere body's name, or
/// one group per body otherwise.
fn feet(model: &Model) -> Vec<Foot> {
    let mb = &model.multibody;
    let mut feet: Vec<Foot> = vec![];
    for (k, f) in model.forces.iter().enumerate() {
        let ForceElement::SmoothSphereHalfSpaceForce(c) = f else { continue };
        let body = &mb.bodies[c.geometry.sphere_body].name;
        let side = body.split('_').rev().find(|t| *t == "r" || *t == "l").map(str::to_string).unwrap_or_else(|| body.clone());
        match feet.iter_mut().find(|g| g.name == side) {
            Some(g) => g.contacts.push(k),
            None => feet.push(Foot { name: side, contacts: vec![k] }),
        }
    }
    feet.sort_by(|a, b| a.name.cmp(&b.name).reverse());
    feet
}

/// A cost's weight and form: `weight / speed` times the time average per distance (the speed
/// validated to be there), else `weight` times the integral.
fn weight_and_kind(e: &GaitEffort, speed: Option<f64>) -> (f64, CostKind) {
    match (e.divide_by_displacement, speed) {
        (true, Some(v)) => (e.weight / v.abs(), CostKind::Mean),
        _ => (e.weight, CostKind::Integral),
    }
}

/// `e.weight * integral sum |u|^exponent dt` over `controls` (name, control index), per distance
/// with `divide_by_displacement` (validated to come with a speed).
fn add_effort(problem: &mut Problem, label: &str, e: &GaitEffort, speed: Option<f64>, controls: &[(String, usize)]) {
    if e.weight == 0.0 {
        return;
    }
    let (weight, kind) = weight_and_kind(e, speed);
    let block = Arc::new(PowerSum { n: 1, exponent: e.exponent });
    for (name, c) in controls {
        problem.costs.push(Cost { term: Term::new(format!("{label} {name}"), block.clone(), vec![VarRef::Control(*c)]), weight, kind });
    }
}

/// The coordinates that move any of `bodies`.
fn coordinates_moving(model: &Model, bodies: &[usize]) -> Vec<usize> {
    let mut v: Vec<usize> = bodies.iter().flat_map(|&b| model.multibody.coordinates_moving(b)).collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// Build the gait problem for `task` on a loaded model.
pub fn build(loaded: LoadedModel, task: &GaitTask) -> Result<GaitProblem, String> {
    task.validate()?;
    let LoadedModel { mut model, osim, rider } = loaded;
    if rider.is_some() || model.crank.is_some() {
        return Err("the gait task takes an OpenSim model with foot contact (model.kind = \"osim\"), not a rider on a crank".into());
    }
    let mut warnings: Vec<String> = match &osim {
        Some(o) => o.report.unsupported.iter().map(|n| format!("unsupported: {n}")).chain(o.report.warnings.iter().map(|n| n.to_string())).collect(),
        None => vec![],
    };
    let actuators = take_actuators(&mut model)?;
    let forward = model.multibody.coordinate_index(&task.forward_coordinate).ok_or_else(|| {
        format!("task.forward_coordinate: the model has no coordinate '{}'", task.forward_coordinate)
    })?;
    let metabolics = MetabolicsSpec::resolve_task(task.metabolics.as_ref(), &model, &mut warnings)?;
    let model = Arc::new(model);
    let feet = feet(&model);
    let t0 = task.initial_time;
    let duration = match (task.final_time, task.final_time_range) {
        (Some(t1), _) => Duration::Fixed(t1 - t0),
        (None, Some([lo, hi])) => Duration::Free { lower: lo - t0, upper: hi - t0, guess: 0.5 * (lo + hi) - t0 },
        _ => unreachable!("validated"),
    };
    let options = ImplicitOptions { actuators: actuators.clone(), ..Default::default() };
    let (mut problem, vars) = formulation::implicit_problem(model.clone(), duration, &options)?;
    apply_bounds(&mut problem, &task.bounds)?;
    apply_defect_scale(&mut problem, &vars, &task.defect_scale);
    // Moco's Hermite-Simpson holds controls linear within each interval.
    // A control a model controller prescribes is its function's value at the midpoints too.
    problem.midpoint_interpolated_controls = vars.e.iter().chain(&vars.actuator_controls).copied().filter(|u| !vars.prescribed_controls.contains(u)).collect();

    // Effort of every control.
    let controls: Vec<(String, usize)> = model.muscles.iter().map(|m| m.name.clone()).zip(vars.e.iter().copied()).chain(actuators.iter().map(|a| a.name.clone()).zip(vars.actuator_controls.iter().copied())).collect();
    add_effort(&mut problem, "effort", &task.effort, task.average_speed_m_s, &controls);
    if let Some(e) = &task.acceleration_effort {
        let unlocked = model.multibody.coordinates.iter().zip(&vars.qdd).filter(|(c, _)| !c.locked);
        let accelerations: Vec<(String, usize)> = unlocked.map(|(c, &u)| (c.name.clone(), u)).collect();
        add_effort(&mut problem, "accelerations", e, task.average_speed_m_s, &accelerations);
    }
    if let Some(e) = &task.passive_torque_effort {
        let elements: Vec<(usize, usize)> = (0..model.forces.len()).filter_map(|k| PassiveTorqueBlock::coordinate(&model, k).map(|c| (k, c))).collect();
        if elements.is_empty() {
            return Err("task.passive_torque_effort: the model has no passive joint torque (ExpressionBasedCoordinateForce or CoordinateLimitForce)".into());
        }
        if e.weight > 0.0 {
            let (weight, kind) = weight_and_kind(e, task.average_speed_m_s);
            for (k, c) in elements {
                let block = Arc::new(PassiveTorqueBlock { model: model.clone(), element: k, exponent: e.exponent });
                let inputs = vec![VarRef::State(vars.q[c]), VarRef::State(vars.qd[c])];
                problem.costs.push(Cost { term: Term::new(format!("passive_torque {}", model.forces[k].name()), block, inputs), weight, kind });
            }
        }
    }
    if let Some(m) = &task.metabolic {
        use crate::goals::effort::EffortIntegral;
        let (weight, integral) = match (m.divide_by_displacement, task.average_speed_m_s) {
            (true, Some(v)) => (m.weight / v.abs(), EffortIntegral::Mean),
            _ => (m.weight, EffortIntegral::Scheme),
        };
        let mass = crate::goals::metabolics::body_mass(&model, None);
        warnings.extend(MetabolicGoal { weight, integral }.add_to(&mut problem, &model, &vars, mass)?);
    }

    // Symmetry (half stride) or periodicity (full stride) of every state but the forward
    // coordinate, and of the actuator controls (Moco's example pairs lumbarAct with itself).
    let mut symmetry_rows = vec![];
    let state_names: Vec<String> = problem.states.iter().map(|s| s.name.clone()).collect();
    let forward_states = [vars.q[forward]];
    let locked: Vec<usize> = model.multibody.coordinates.iter().enumerate().filter(|(_, c)| c.locked).flat_map(|(k, _)| [vars.q[k], vars.qd[k]]).collect();
    let mut pairs: Vec<(String, VarRef, VarRef)> = vec![];
    for (i, name) in state_names.iter().enumerate() {
        if forward_states.contains(&i) || locked.contains(&i) {
            continue;
        }
        let partner = match task.stride {
            Stride::Half => {
                let m = mirror_name(name);
                problem.state_index(&m).ok_or_else(|| format!("task.stride = \"half\": state '{name}' has no mirror '{m}' in the model (right and left must match by their _r / _l names)"))?
            }
            Stride::Full => i,
        };
        pairs.push((name.clone(), VarRef::State(i), VarRef::State(partner)));
    }
    // An actuator with activation is paired through its activation state, as a muscle is.
    for (a, &c) in actuators.iter().zip(&vars.actuator_controls).filter(|(a, _)| a.activation.is_none()) {
        let partner = match task.stride {
            Stride::Half => {
                let m = mirror_name(&a.name);
                actuators.iter().position(|b| b.name == m && b.activation.is_none()).map(|j| vars.actuator_controls[j]).ok_or_else(|| format!("task.stride = \"half\": actuator '{}' has no mirror '{m}'", a.name))?
            }
            Stride::Full => c,
        };
        pairs.push((a.name.clone(), VarRef::Control(c), VarRef::Control(partner)));
    }
    let label = match task.stride {
        Stride::Half => "symmetry",
        Stride::Full => "periodic",
    };
    for (name, last, first) in pairs {
        let row = format!("{label} {name}");
        problem.endpoints.push(EndpointConstraint { name: row.clone(), terms: vec![(Endpoint::Last, last, 1.0), (Endpoint::First, first, -1.0)], lower: 0.0, upper: 0.0 });
        symmetry_rows.push(row);
    }

    // Pin the start along the walkway unless the forward coordinate is tracked.
    let tracked_forward = task.state_tracking.is_some();
    let fq = &mut problem.states[vars.q[forward]];
    match (task.forward_coordinate_start, tracked_forward) {
        (Some(x0), _) => {
            if !(x0 >= fq.lower && x0 <= fq.upper) {
                return Err(format!("task.forward_coordinate_start = {x0} is outside '{}''s bounds [{}, {}]", fq.name, fq.lower, fq.upper));
            }
            fq.initial = Some([x0, x0]);
        }
        (None, false) => {
            let x0 = 0.0f64.clamp(fq.lower, fq.upper);
            fq.initial = Some([x0, x0]);
        }
        (None, true) => {}
    }

    // Average speed: the centre of mass's forward velocity averaged over the motion.
    let nq = model.multibody.nq();
    let qqd: Vec<VarRef> = vars.q.iter().chain(&vars.qd).map(|&i| VarRef::State(i)).collect();
    if let Some(v) = task.average_speed_m_s {
        problem.averages.push(AverageConstraint { term: Term::new("average speed", Arc::new(ComVelocityBlock { model: model.clone() }), qqd.clone()), lower: v, upper: v });
    }

    // State tracking.
    let mut reference_motion = None;
    if let Some(st) = &task.state_tracking {
        let table = cadence_osim::read_storage(&st.reference).map_err(|e| format!("task.state_tracking.reference: {e}"))?;
        let columns = crate::inverse::kinematics_columns(osim.as_ref(), &table, &model);
        let tracked: Vec<usize> = (0..nq).filter(|&c| columns[c].is_some()).collect();
        if tracked.is_empty() {
            return Err(format!("task.state_tracking.reference: {} has no column for any coordinate of the model", st.reference.display()));
        }
        let motion = Arc::new(PrescribedMotion::new(&model, &table.time, columns).map_err(|e| format!("task.state_tracking.reference: {}: {e}", st.reference.display()))?);
        let [ta, tb] = motion.time_range;
        let t_end = task.final_time.unwrap_or(t0);
        if t0 < ta - 1e-9 || t_end > tb + 1e-9 {
            return Err(format!("task.state_tracking.reference: {} covers {ta} to {tb} s; the motion runs from {t0} to {t_end} s", st.reference.display()));
        }
        for &c in &tracked {
            let name = &model.multibody.coordinates[c].name;
            let mut inputs = vec![VarRef::State(vars.q[c])];
            if st.speeds {
                inputs.push(VarRef::State(vars.qd[c]));
            }
            let weights = vec![1.0; inputs.len()];
            let m = motion.clone();
            let mdl = model.clone();
            let speeds = st.speeds;
            let params: cadence_ocp::ParamFn = Arc::new(move |t: f64| {
                let (q, qd, _) = m.at(&mdl, t0 + t);
                if speeds {
                    vec![q[c], qd[c]]
                } else {
                    vec![q[c]]
                }
            });
            problem.costs.push(Cost { term: Term::new(format!("state tracking {name}"), Arc::new(SquaredDeviation { weights }), inputs).with_params(params), weight: st.weight, kind: CostKind::Integral });
        }
        reference_motion = Some(motion);
    }

    // Contact tracking.
    if let Some(ct) = &task.contact_tracking {
        let loads = cadence_osim::read_external_loads(&ct.external_loads).map_err(|e| format!("task.contact_tracking.external_loads: {e}"))?;
        let mb = &model.multibody;
        let weight_n = blocks::body_weight(&model);
        let unit = blocks::unit;
        let projection = match (ct.projection, ct.projection_vector) {
            (ProjectionChoice::Vector, Some(v)) => Projection::Vector(unit(v)),
            (ProjectionChoice::Plane, Some(v)) => Projection::Plane(unit(v)),
            _ => Projection::None,
        };
        for (gi, g) in ct.groups.iter().enumerate() {
            let key = format!("task.contact_tracking.groups[{gi}]");
            let ext = loads.forces.iter().find(|f| f.name == g.external_force).ok_or_else(|| {
                let names: Vec<&str> = loads.forces.iter().map(|f| f.name.as_str()).collect();
                format!("{key}.external_force: {} has no ExternalForce '{}' (it has {})", ct.external_loads.display(), g.external_force, names.join(", "))
            })?;
            if ext.force_expressed_in_body != "ground" {
                return Err(format!("{key}: ExternalForce '{}' is expressed in '{}'; contact tracking reads forces in ground only", ext.name, ext.force_expressed_in_body));
            }
            let cols = ext.force_columns.ok_or_else(|| format!("{key}: ExternalForce '{}' has no force columns in its data file", ext.name))?;
            let mut contacts = vec![];
            let mut bodies = vec![];
            for name in &g.forces {
                let k = model.forces.iter().position(|f| f.name() == name).ok_or_else(|| format!("{key}.forces: the model has no force '{name}'"))?;
                let ForceElement::SmoothSphereHalfSpaceForce(c) = &model.forces[k] else {
                    return Err(format!("{key}.forces: '{name}' is not a SmoothSphereHalfSpaceForce"));
                };
                // Moco sums the forces on the body the ExternalForce is applied to.
                let sphere_body = &mb.bodies[c.geometry.sphere_body].name;
                if sphere_body != &ext.applied_to_body {
                    return Err(format!("{key}.forces: '{name}' has its sphere on '{sphere_body}', but ExternalForce '{}' is applied to '{}'", ext.name, ext.applied_to_body));
                }
                contacts.push(k);
                bodies.extend([c.geometry.sphere_body, c.geometry.half_space_body]);
            }
            let coords = coordinates_moving(&model, &bodies);
            let splines: Vec<CubicSpline> = cols.iter().map(|&j| CubicSpline::natural(&loads.table.time, &loads.table.columns[j])).collect::<Result<_, _>>().map_err(|e| format!("{key}: {e}"))?;
            let (ta, tb) = (loads.table.time[0], *loads.table.time.last().unwrap());
            let t_end = task.final_time.unwrap_or(t0);
            if t0 < ta - 1e-9 || t_end > tb + 1e-9 {
                return Err(format!("{key}: {} covers {ta} to {tb} s; the motion runs from {t0} to {t_end} s", loads.data_file.display()));
            }
            let params: cadence_ocp::ParamFn = Arc::new(move |t: f64| splines.iter().map(|s| s.eval(t0 + t).0).collect());
            let mut inputs: Vec<VarRef> = coords.iter().map(|&c| VarRef::State(vars.q[c])).collect();
            inputs.extend(coords.iter().map(|&c| VarRef::State(vars.qd[c])));
            let block = ContactTrackingBlock { model: model.clone(), mask: mb.coordinate_mask(&coords), coords, contacts, projection, denominator: weight_n };
            problem.costs.push(Cost { term: Term::new(format!("contact tracking {}", g.external_force), Arc::new(block), inputs).with_params(params), weight: ct.weight, kind: CostKind::Integral });
        }
    }

    let mut gp = GaitProblem { model, osim, vars, problem, guess: Trajectory::default(), task: task.clone(), actuators, feet, forward, symmetry_rows, metabolics, warnings };
    gp.guess = match task.guess.kind {
        GaitGuessKind::Reference => reference_guess(&gp, reference_motion.as_deref().ok_or("internal: a reference guess without a reference")?),
        GaitGuessKind::File => {
            let (traj, filled) = file_guess(&gp)?;
            if !filled.is_empty() {
                gp.warnings.push(format!("task.guess: {} variables not in the files start at defaults (activations and excitations 0.1, others 0): {}", filled.len(), filled.join(", ")));
            }
            traj
        }
    };
    if let Duration::Free { lower, upper, .. } = gp.problem.duration {
        let d = gp.duration(&gp.guess).clamp(lower, upper);
        gp.problem.duration = Duration::Free { lower, upper, guess: d };
    }
    Ok(gp)
}

/// Coordinates, speeds and accelerations from the reference's splines at its own rows (clipped
/// to the motion), activations and excitations 0.1, actuator controls 0.
fn reference_guess(gp: &GaitProblem, motion: &PrescribedMotion) -> Trajectory {
    let t0 = gp.task.initial_time;
    let t1 = gp.task.final_time.unwrap_or(t0);
    let n = 51;
    let time: Vec<f64> = (0..n).map(|k| (t1 - t0) * k as f64 / (n - 1) as f64).collect();
    let p = &gp.problem;
    let v = &gp.vars;
    let mut states = vec![];
    let mut controls = vec![];
    for &t in &time {
        let (q, qd, qdd) = motion.at(&gp.model, t0 + t);
        let (mut x, mut u) = starting_values(gp);
        for c in 0..q.len() {
            x[v.q[c]] = q[c].clamp(p.states[v.q[c]].lower, p.states[v.q[c]].upper);
            x[v.qd[c]] = qd[c];
            u[v.qdd[c]] = qdd[c];
        }
        states.push(x);
        controls.push(u);
    }
    Trajectory::for_problem(p, time, states, controls)
}

/// Where a guess starts the variables it has no data for: muscle activations and excitations
/// 0.1, everything else 0 (states, controls).
fn starting_values(gp: &GaitProblem) -> (Vec<f64>, Vec<f64>) {
    let p = &gp.problem;
    let mut x = vec![0.0; p.states.len()];
    let mut u = vec![0.0; p.controls.len()];
    for &a in &gp.vars.a {
        x[a] = 0.1;
    }
    for &e in &gp.vars.e {
        u[e] = 0.1;
    }
    (x, u)
}

/// A previous gait solution (states.sto, controls.sto as Cadence writes them): every variable by
/// its name, at the file's rows, time from 0. With `fill_missing`, variables the files lack start
/// at [`starting_values`] and are listed in the second value.
fn file_guess(gp: &GaitProblem) -> Result<(Trajectory, Vec<String>), String> {
    let g = &gp.task.guess;
    let (sf, cf) = (g.states.as_ref().unwrap(), g.controls.as_ref().unwrap());
    let st = cadence_osim::read_storage(sf).map_err(|e| format!("task.guess.states: {e}"))?;
    let ct = cadence_osim::read_storage(cf).map_err(|e| format!("task.guess.controls: {e}"))?;
    if st.nrows() < 2 || st.time != ct.time {
        return Err(format!("task.guess: {} and {} must have the same times (at least two rows), as a Cadence run writes them", sf.display(), cf.display()));
    }
    let p = &gp.problem;
    let (x0, u0) = starting_values(gp);
    let mut filled = vec![];
    let mut column = |t: &cadence_osim::Table, file: &PathBuf, name: &str, key: &str, start: f64| -> Result<Vec<f64>, String> {
        let Some(col) = t.column(name) else {
            if g.fill_missing {
                filled.push(name.to_string());
                return Ok(vec![start; t.nrows()]);
            }
            return Err(format!("{key}: {} has no column '{name}' (task.guess.fill_missing = true starts such variables at defaults)", file.display()));
        };
        match col.iter().position(|v| !v.is_finite()) {
            Some(r) => Err(format!("{key}: {}: column '{name}' is {} at row {}: expected a number", file.display(), col[r], r + 1)),
            None => Ok(col.to_vec()),
        }
    };
    let scols: Vec<Vec<f64>> = p.states.iter().zip(&x0).map(|(s, &v)| column(&st, sf, &s.name, "task.guess.states", v)).collect::<Result<_, _>>()?;
    let ccols: Vec<Vec<f64>> = p.controls.iter().zip(&u0).map(|(c, &v)| column(&ct, cf, &c.name, "task.guess.controls", v)).collect::<Result<_, _>>()?;
    let start = st.time[0];
    let time: Vec<f64> = st.time.iter().map(|t| t - start).collect();
    let states = (0..time.len()).map(|k| scols.iter().map(|c| c[k]).collect()).collect();
    let controls = (0..time.len()).map(|k| ccols.iter().map(|c| c[k]).collect()).collect();
    let mut traj = Trajectory::for_problem(p, time, states, controls);
    // A fixed duration other than the file's: stretch the file's time onto it.
    if let Duration::Fixed(d) = p.duration {
        let own = *traj.time.last().unwrap();
        traj.time.iter_mut().for_each(|t| *t *= d / own);
    }
    Ok((traj, filled))
}

#[cfg(test)]
mod tests {
    use super::mirror_name;

    #[test]
    fn mirror_swaps_side_tokens_only() {
        assert_eq!(mirror_name("hip_flexion_r"), "hip_flexion_l");
        assert_eq!(mirror_name("hip_flexion_l_speed"), "hip_flexion_r_speed");
        assert_eq!(mirror_name("soleus_r_activation"), "soleus_l_activation");
        assert_eq!(mirror_name("pelvis_tilt"), "pelvis_tilt");
        assert_eq!(mirror_name("lumbarAct"), "lumbarAct");
        assert_eq!(mirror_name("glut_max_r"), "glut_max_l");
    }
}
