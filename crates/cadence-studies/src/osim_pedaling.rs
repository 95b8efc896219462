//! Pedaling on a model read from an OpenSim `.osim` file (first user: Park, Caldwell & Umberger
//! 2022, whose formulation every default here can express; see examples/park2022).
//!
//! The model brings its own crank load (a prescribed torque, springs to the feet, ...); the task
//! says how to transcribe it (explicit forward dynamics with OpenSim's fibre-length states, or
//! the implicit form), which bounds and defect scales to use, what to track and how to start.
//! Optional model edits give the "modern" variant of the same task: pedal springs replaced by
//! closed-loop constraints, muscles converted to DeGroote-Fregly 2016.

use crate::formulation::{self, ExplicitOptions, ImplicitOptions, VariableLayout};
use cadence_model::path::ResolvedPath;
use crate::tracking::{coordinate_or_state_output, tracking_cost, OutputKind, TrackingBlock, TrackingGoal};
use cadence_model::ad;
use cadence_model::force::ForceElement;
use cadence_model::model::Model;
use cadence_model::multibody::PointConstraint;
use cadence_model::wrap::WrapAlgorithm;
use cadence_ocp::blocks::PowerSum;
use cadence_ocp::{Cost, CostKind, Duration, Endpoint, EndpointConstraint, Problem, Term, Trajectory, VarRef};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// `[model]` of an OpenSim-model study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OsimModelSpec {
    /// The `.osim` file.
    pub file: PathBuf,
    /// Wrapping: `geodesic` (exact geometry, smooth) or `opensim` (OpenSim 4.6's algorithms,
    /// including its multi-wrap caching).
    #[serde(default)]
    pub wrap: WrapChoice,
    /// `as-file`, or `degroote` to convert every muscle to DeGrooteFregly2016 (as Moco's
    /// `replaceMuscles`).
    #[serde(default)]
    pub muscles: MuscleChoice,
    /// Point-to-point springs (by name) to replace by point constraints between the same two
    /// points (ground x and y directions): the pedal as a closed loop instead of a stiff spring.
    #[serde(default)]
    pub springs_to_constraints: Vec<String>,
    /// Make every tendon rigid (OpenSim's `ignore_tendon_compliance`).
    #[serde(default)]
    pub rigid_tendons: bool,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WrapChoice {
    #[default]
    Geodesic,
    Opensim,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MuscleChoice {
    #[default]
    AsFile,
    Degroote,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FormulationChoice {
    /// OpenSim's states and state derivatives: fibre-length states whose rate is the fibre
    /// velocity from the muscle's force equilibrium, activation rates, and the accelerations of
    /// forward dynamics (see [`Accelerations`] for how they are computed).
    #[default]
    Explicit,
    /// Accelerations as controls, inverse-dynamics residuals, tendon-force states with an
    /// implicit equilibrium residual (De Groote et al. 2016).
    Implicit,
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

/// Bounds for every variable whose name matches `variables` (`*` matches any run of characters;
/// names as in states.sto / controls.sto). Later entries override earlier ones.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundSpec {
    pub variables: String,
    pub lower: f64,
    pub upper: f64,
}

/// Scale factors of the defect rows, by kind of state.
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

impl Default for DefectScale {
    fn default() -> Self {
        DefectScale { coordinates: 1.0, speeds: 1.0, activations: 1.0, fiber_lengths: 1.0, tendon_forces: 1.0, equations_of_motion: 1.0 }
    }
}

/// `[task.effort]`: `weight * sum over muscles of integral(x^exponent)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OsimEffort {
    pub of: crate::cycling::EffortOf,
    pub exponent: f64,
    pub weight: f64,
    /// `scheme` (the transcription's own quadrature) or `mesh-trapezoid` (trapezoidal rule on
    /// the mesh points, Park's `h * trapz(a.^3)`).
    pub integral: EffortIntegral,
}

impl Default for OsimEffort {
    fn default() -> Self {
        OsimEffort { of: crate::cycling::EffortOf::Activation, exponent: 3.0, weight: 1.0, integral: EffortIntegral::Scheme }
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EffortIntegral {
    #[default]
    Scheme,
    MeshTrapezoid,
}

/// `[task.guess]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuessSpec {
    /// `file`: the states and controls files interpolated in time ("dynamic" guess); `static`:
    /// their first row at every node.
    pub kind: GuessKind,
    /// OpenSim states file (columns by name: `<coordinate>`, `<coordinate>_u` or `_speed`,
    /// `<muscle>.activation`, `<muscle>.fiber_length`, or 4.x state paths).
    pub states: PathBuf,
    /// Controls file (one column per muscle, by name).
    pub controls: PathBuf,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GuessKind {
    File,
    Static,
}

/// `[task]` of an OpenSim-model pedaling study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OsimPedalingTask {
    #[serde(default)]
    pub formulation: FormulationChoice,
    #[serde(default)]
    pub accelerations: Accelerations,
    /// OpenSim's first-order activation dynamics switches time constants at `e = a`, where
    /// its derivative jumps (and where muscles resting at their lower bound sit). A value `b`
    /// replaces the switch by De Groote 2016's `0.5 + 0.5 tanh(b (e - a))` blend (same rates
    /// once `|e - a|` is a few times `1/b`); unset keeps the exact switch.
    #[serde(default)]
    pub activation_switch_smoothing: Option<f64>,
    /// One cycle's duration (s); fixed.
    pub duration_s: f64,
    pub crank_coordinate: String,
    #[serde(default = "one")]
    pub revolutions: f64,
    /// Crank angle at the first node (rad).
    #[serde(default)]
    pub crank_start_rad: f64,
    /// Every state equal at the first and last node (the crank `revolutions` turns further).
    #[serde(default = "yes")]
    pub periodic: bool,
    /// Excitations equal at the first and last node.
    #[serde(default = "yes")]
    pub periodic_controls: bool,
    #[serde(default)]
    pub bounds: Vec<BoundSpec>,
    #[serde(default)]
    pub defect_scale: DefectScale,
    #[serde(default)]
    pub effort: OsimEffort,
    #[serde(default)]
    pub tracking: Vec<TrackingGoal>,
    pub guess: GuessSpec,
}

fn one() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}

/// The problem with everything needed to read its solution.
pub struct OsimPedalingProblem {
    pub model: Arc<Model>,
    pub osim: cadence_osim::OsimModel,
    pub vars: VariableLayout,
    pub problem: Problem,
    pub guess: Trajectory,
    pub task: OsimPedalingTask,
    /// The tracking goals as built, for outputs and reports.
    pub tracked: Vec<Tracked>,
}

/// One tracking goal as built: the block computing its output, the variables it reads and the
/// reference (`[mean, sd]` at a time) its cost uses.
pub struct Tracked {
    pub goal: TrackingGoal,
    pub block: Arc<TrackingBlock>,
    pub inputs: Vec<VarRef>,
    pub reference: cadence_ocp::ParamFn,
}

/// Read and edit the model as `spec` says.
pub fn load_model(spec: &OsimModelSpec) -> Result<(cadence_osim::OsimModel, Model), String> {
    let opts = cadence_osim::ReadOptions {
        wrap_algorithm: match spec.wrap {
            WrapChoice::Geodesic => WrapAlgorithm::Geodesic,
            WrapChoice::Opensim => WrapAlgorithm::OpenSim,
        },
        ..Default::default()
    };
    let osim = cadence_osim::read_osim(&spec.file, &opts).map_err(|e| e.to_string())?;
    let mut model = osim.to_model().map_err(|e| e.to_string())?;
    if spec.muscles == MuscleChoice::Degroote {
        model.muscles = model.muscles.iter().map(cadence_model::muscle::convert::replace_with_degroote).collect();
    }
    if spec.rigid_tendons {
        for m in &mut model.muscles {
            m.set_rigid_tendon()?;
        }
    }
    for name in &spec.springs_to_constraints {
        let k = model
            .forces
            .iter()
            .position(|f| matches!(f, ForceElement::PointToPointSpring(s) if &s.name == name))
            .ok_or_else(|| format!("model.springs_to_constraints: the model has no PointToPointSpring named '{name}'"))?;
        let ForceElement::PointToPointSpring(s) = model.forces.remove(k) else { unreachable!() };
        model.constraints.push(PointConstraint {
            name: s.name.clone(),
            body_a: s.body1,
            point_a: s.point1,
            body_b: s.body2,
            point_b: s.point2,
            directions: vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        });
    }
    model.validate()?;
    Ok((osim, model))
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

/// Build the problem for `task` on `model`.
pub fn build(osim: cadence_osim::OsimModel, model: Model, task: &OsimPedalingTask) -> Result<OsimPedalingProblem, String> {
    if !(task.duration_s > 0.0 && task.duration_s.is_finite()) {
        return Err(format!("task.duration_s = {} must be a positive number", task.duration_s));
    }
    let mut model = model;
    if let Some(b) = task.activation_switch_smoothing {
        if !(b > 0.0 && b.is_finite()) {
            return Err(format!("task.activation_switch_smoothing = {b} must be a positive number"));
        }
        for m in &mut model.muscles {
            if let cadence_model::activation::ActivationDynamics::FirstOrder { tau_act, tau_deact } = m.activation {
                m.activation = cadence_model::activation::ActivationDynamics::DeGroote2016 { tau_act, tau_deact, smoothing: b };
            }
        }
    }
    let model = Arc::new(model);
    let mb = &model.multibody;
    let crank = mb
        .coordinate_index(&task.crank_coordinate)
        .ok_or_else(|| format!("task.crank_coordinate: the model has no coordinate '{}' (it has {})", task.crank_coordinate, osim.coordinate_names.join(", ")))?;
    let duration = Duration::Fixed(task.duration_s);
    let (mut problem, vars) = match (task.formulation, task.accelerations) {
        (FormulationChoice::Explicit, _) if !model.constraints.is_empty() => {
            return Err("task.formulation = \"explicit\" with point constraints is not supported: use \"implicit\" with model.springs_to_constraints".into());
        }
        (FormulationChoice::Explicit, Accelerations::ForwardDynamics) => formulation::explicit_problem(model.clone(), duration, &ExplicitOptions::default())?,
        (FormulationChoice::Explicit, Accelerations::Solved) => {
            let opts = ImplicitOptions { periodic: true, fiber_length_states: true, ..Default::default() };
            formulation::implicit_problem(model.clone(), duration, &opts)?
        }
        (FormulationChoice::Implicit, _) => {
            let opts = ImplicitOptions { periodic: true, ..Default::default() };
            formulation::implicit_problem(model.clone(), duration, &opts)?
        }
    };
    // Bounds by name.
    for (i, b) in task.bounds.iter().enumerate() {
        if !(b.lower <= b.upper) {
            return Err(format!("task.bounds[{i}]: lower {} is above upper {}", b.lower, b.upper));
        }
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
    let ds = &task.defect_scale;
    for &i in &vars.q {
        problem.defect_scale[i] = ds.coordinates;
    }
    for &i in &vars.qd {
        problem.defect_scale[i] = ds.speeds;
    }
    for &i in &vars.a {
        problem.defect_scale[i] = ds.activations;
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
    let c0 = task.crank_start_rad;
    problem.states[vars.q[crank]].initial = Some([c0, c0]);

    // Effort.
    let source: Vec<VarRef> = match task.effort.of {
        crate::cycling::EffortOf::Activation => vars.a.iter().map(|&i| VarRef::State(i)).collect(),
        crate::cycling::EffortOf::Excitation => vars.e.iter().map(|&i| VarRef::Control(i)).collect(),
    };
    let block = Arc::new(PowerSum { n: 1, exponent: task.effort.exponent });
    if task.effort.weight != 0.0 {
        for (m, var) in model.muscles.iter().zip(source) {
            problem.costs.push(Cost {
                term: Term::new(format!("effort {}", m.name), block.clone(), vec![var]),
                weight: task.effort.weight,
                kind: match task.effort.integral {
                    EffortIntegral::Scheme => CostKind::Integral,
                    EffortIntegral::MeshTrapezoid => CostKind::MeshTrapezoid,
                },
            });
        }
    }

    // Periodicity: states return to their start, the crank `revolutions` turns further.
    let sweep = 2.0 * PI * task.revolutions;
    let mut periodic: Vec<(VarRef, f64, String)> = if task.periodic {
        (0..problem.states.len()).map(|i| (VarRef::State(i), if i == vars.q[crank] { sweep } else { 0.0 }, problem.states[i].name.clone())).collect()
    } else {
        vec![]
    };
    if task.periodic_controls {
        // Only the excitations: every other control (accelerations, muscle generalised forces,
        // multipliers, tendon-force rates) is fixed by the states and excitations at a node, so
        // periodic states and excitations already make them periodic (more rows would be
        // linearly dependent).
        for &i in &vars.e {
            periodic.push((VarRef::Control(i), 0.0, problem.controls[i].name.clone()));
        }
    }
    for (var, offset, name) in periodic {
        problem.endpoints.push(EndpointConstraint {
            name: format!("periodic {name}"),
            terms: vec![(Endpoint::Last, var, 1.0), (Endpoint::First, var, -1.0)],
            lower: offset,
            upper: offset,
        });
    }

    let mut tracked = vec![];
    for (i, g) in task.tracking.iter().enumerate() {
        let key = format!("task.tracking[{i}]");
        let (kind, inputs) = output_kind(&model, &vars, &problem, &g.output).map_err(|e| format!("{key}.output: {e}"))?;
        let cost = tracking_cost(g, &key, &model, kind.clone(), inputs.clone(), task.duration_s, task.revolutions)?;
        let reference = cost.term.params.clone().expect("a tracking cost has its reference as parameters");
        problem.costs.push(cost);
        tracked.push(Tracked { goal: g.clone(), block: Arc::new(TrackingBlock { model: model.clone(), kind }), inputs, reference });
    }
    let guess = trajectory_from_files(&osim, &model, &vars, &problem, &task.guess, task.duration_s)?;
    Ok(OsimPedalingProblem { model, osim, vars, problem, guess, task: task.clone(), tracked })
}

/// The block computing a named output and the variables it reads:
/// `spring_force_x:<spring>` / `spring_force_y:<spring>` (N, the spring's force on its first
/// body, or the multiplier of the constraint that replaced it), `segment_angle_deg:<from>:<to>`
/// (direction of the vector between two body origins, counterclockwise from ground +x),
/// `<coordinate>_deg`, or any state name.
pub fn output_kind(model: &Model, vars: &VariableLayout, problem: &Problem, name: &str) -> Result<(OutputKind, Vec<VarRef>), String> {
    let mb = &model.multibody;
    let coord_inputs = |coords: &[usize]| coords.iter().map(|&c| VarRef::State(vars.q[c])).collect::<Vec<_>>();
    let moving = |bodies: &[usize]| {
        let mut v: Vec<usize> = bodies.iter().flat_map(|&b| mb.coordinates_moving(b)).collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    for (axis, component) in [("x", 0), ("y", 1)] {
        if let Some(spring) = name.strip_prefix(&format!("spring_force_{axis}:")) {
            if let Some(k) = model.forces.iter().position(|f| matches!(f, ForceElement::PointToPointSpring(s) if s.name == spring)) {
                let ForceElement::PointToPointSpring(s) = &model.forces[k] else { unreachable!() };
                let coords = moving(&[s.body1, s.body2]);
                return Ok((OutputKind::SpringForce { element: k, component, coords: coords.clone() }, coord_inputs(&coords)));
            }
            if let Some(k) = model.constraints.iter().position(|c| c.name == spring) {
                // The multiplier is the force on the constraint's first body (the spring's body1).
                let lam = vars.lambda[k][component];
                return Ok((OutputKind::PedalForce { component, lambda_scale: vars.lambda_scale, sign: 1.0 }, vec![VarRef::Control(lam)]));
            }
            return Err(format!("the model has no PointToPointSpring or constraint named '{spring}'"));
        }
    }
    if let Some(rest) = name.strip_prefix("segment_angle_deg:") {
        let (from, to) = rest.split_once(':').ok_or_else(|| format!("'{name}': expected segment_angle_deg:<from body>:<to body>"))?;
        let body = |b: &str| mb.body_index(b).ok_or_else(|| format!("'{name}': the model has no body '{b}'"));
        let (from, to) = (body(from)?, body(to)?);
        let coords = moving(&[from, to]);
        return Ok((OutputKind::SegmentAngle { from, to, coords: coords.clone(), factor: 180.0 / PI }, coord_inputs(&coords)));
    }
    if let Some(found) = coordinate_or_state_output(model, problem, &vars.q, name) {
        return Ok(found);
    }
    Err(format!(
        "'{name}' is not an output: expected spring_force_x:<spring>, spring_force_y:<spring>, segment_angle_deg:<body>:<body>, <coordinate>_deg, or a state name"
    ))
}

/// One column of an OpenSim states table for a state of the problem, by the names OpenSim 3
/// and 4 give it.
fn state_column<'t>(table: &'t cadence_osim::Table, osim: &cadence_osim::OsimModel, model: &Model, vars: &VariableLayout, state: usize) -> Option<&'t [f64]> {
    let mb = &model.multibody;
    let coord_path = |c: usize| format!("/jointset/{}/{}", osim.coordinates[c].joint, mb.coordinates[c].name);
    let candidates: Vec<String> = if let Some(c) = vars.q.iter().position(|&i| i == state) {
        vec![mb.coordinates[c].name.clone(), format!("{}/value", coord_path(c))]
    } else if let Some(c) = vars.qd.iter().position(|&i| i == state) {
        let n = &mb.coordinates[c].name;
        vec![format!("{n}_u"), format!("{n}_speed"), format!("{}/speed", coord_path(c))]
    } else if let Some(m) = vars.a.iter().position(|&i| i == state) {
        let n = &model.muscles[m].name;
        vec![format!("{n}.activation"), format!("/forceset/{n}/activation"), format!("{n}_activation")]
    } else if let Some(m) = vars.fiber_length.iter().position(|&i| i == Some(state)) {
        let n = &model.muscles[m].name;
        vec![format!("{n}.fiber_length"), format!("/forceset/{n}/fiber_length"), format!("{n}_fiber_length")]
    } else {
        vec![]
    };
    candidates.iter().find_map(|c| table.column(c))
}

/// The initial guess from OpenSim states and controls files: every state and excitation by name
/// at the mesh times (linear interpolation), or the first row everywhere (`static`). What the
/// files cannot give is derived so the guess is consistent: muscle generalised forces from the
/// states (explicit form), accelerations by differencing speeds, tendon forces from the fibre
/// lengths, multipliers from the pedal geometry (implicit form).
pub fn trajectory_from_files(
    osim: &cadence_osim::OsimModel,
    model: &Arc<Model>,
    vars: &VariableLayout,
    problem: &Problem,
    spec: &GuessSpec,
    duration: f64,
) -> Result<Trajectory, String> {
    let states_t = cadence_osim::read_storage(&spec.states).map_err(|e| format!("task.guess.states: {e}"))?;
    let controls_t = cadence_osim::read_storage(&spec.controls).map_err(|e| format!("task.guess.controls: {e}"))?;
    if states_t.nrows() < 1 || controls_t.nrows() < 1 {
        return Err("task.guess: the states and controls files need at least one row".into());
    }
    if states_t.in_degrees {
        return Err(format!("task.guess.states: {} is in degrees; write it in radians (inDegrees=no)", spec.states.display()));
    }
    // The file's own rows (so the transcription interpolates the file, not a resampling of
    // it); a static guess is its first row at the start and the end.
    let time: Vec<f64> = match spec.kind {
        GuessKind::Static => vec![0.0, duration],
        GuessKind::File => {
            let mut t: Vec<f64> = states_t.time.iter().copied().filter(|&t| (0.0..=duration).contains(&t)).collect();
            if t.first() != Some(&0.0) {
                t.insert(0, 0.0);
            }
            if t.last() != Some(&duration) {
                t.push(duration);
            }
            t.dedup();
            t
        }
    };
    let n = time.len();
    let interp = |t_col: &[f64], col: &[f64], t: f64| -> f64 {
        if spec.kind == GuessKind::Static || col.len() == 1 || t <= t_col[0] {
            return col[0];
        }
        let last = t_col.len() - 1;
        if t >= t_col[last] {
            return col[last];
        }
        let i = t_col.partition_point(|&v| v <= t) - 1;
        let s = (t - t_col[i]) / (t_col[i + 1] - t_col[i]);
        col[i] + s * (col[i + 1] - col[i])
    };
    let mut states = vec![vec![0.0; problem.states.len()]; n];
    for (i, spec_i) in problem.states.iter().enumerate() {
        let col = state_column(&states_t, osim, model, vars, i);
        for (k, &t) in time.iter().enumerate() {
            states[k][i] = match col {
                Some(c) => interp(&states_t.time, c, t),
                None => f64::NAN,
            };
        }
        if col.is_none() && !vars.ft.iter().any(|f| *f == Some(i)) {
            return Err(format!("task.guess.states: {} has no column for state '{}'", spec.states.display(), spec_i.name));
        }
    }
    let mut controls = vec![vec![0.0; problem.controls.len()]; n];
    for (m, &i) in vars.e.iter().enumerate() {
        let name = &model.muscles[m].name;
        let col = controls_t
            .column(name)
            .or_else(|| controls_t.column(&format!("/forceset/{name}")))
            .ok_or_else(|| format!("task.guess.controls: {} has no column for muscle '{name}'", spec.controls.display()))?;
        for (k, &t) in time.iter().enumerate() {
            controls[k][i] = interp(&controls_t.time, col, t);
        }
    }
    let mb = &model.multibody;
    let nq = mb.nq();
    for k in 0..n {
        let q: Vec<f64> = vars.q.iter().map(|&i| states[k][i]).collect();
        let qd: Vec<f64> = vars.qd.iter().map(|&i| states[k][i]).collect();
        let kin = mb.kinematics(&q, &qd, &vec![0.0; nq]);
        // Tendon-force states (implicit form) from the fibre lengths the file gives.
        for (m, ft) in vars.ft.iter().enumerate() {
            let Some(ft) = *ft else { continue };
            let muscle = &model.muscles[m];
            let name = &muscle.name;
            let lm = states_t.column(&format!("{name}.fiber_length")).or_else(|| states_t.column(&format!("/forceset/{name}/fiber_length")));
            states[k][ft] = match lm {
                Some(c) => {
                    let l = muscle.path.length(mb, &kin, &q);
                    muscle.fiber_length_explicit(states[k][vars.a[m]], l, 0.0, interp(&states_t.time, c, time[k])).normalized_tendon_force
                }
                None => 0.1,
            };
        }
        // The muscles' generalised forces at the guessed states: the explicit form's auxiliary
        // controls, and with the other forces the accelerations (where they are variables) and
        // constraint multipliers, so the equations of motion hold at the guess.
        let mut tau = vec![0.0; nq];
        for (m, muscle) in model.muscles.iter().enumerate() {
            let path = muscle.path.at(mb, &kin, &q);
            let f = tendon_force(model, vars, m, &states[k], &path, &qd);
            let g = path.length_gradient();
            for c in 0..nq {
                tau[c] -= f * g[c];
            }
        }
        for (c, aux) in vars.muscle_generalized_force.iter().enumerate() {
            if let Some(aux) = *aux {
                controls[k][aux] = tau[c];
            }
        }
        if vars.qdd.is_empty() {
            continue;
        }
        let block = formulation::ForwardDynamicsBlock { model: model.clone(), actuators: vec![], force_coords: (0..nq).collect() };
        let x = [q.clone(), qd.clone(), tau.clone()].concat();
        let mut qdd = vec![0.0; nq];
        ad::values(&block, &x, &[time[k]], &mut qdd);
        for (c, &acc) in vars.qdd.iter().enumerate() {
            controls[k][acc] = qdd[c];
        }
        if !model.constraints.is_empty() {
            let mut loads = vec![];
            for f in model.forces.iter().filter(|f| !f.is_actuator()) {
                let applied = f.apply(mb, &kin, &q, &qd, time[k], 0.0);
                for (c, g) in &applied.generalized {
                    tau[*c] += *g;
                }
                loads.extend(applied.loads);
            }
            let (_, lambda) = mb.forward_dynamics_constrained(&q, &qd, &tau, &loads, &model.constraints);
            for (j, &l) in vars.lambda.iter().flatten().enumerate() {
                controls[k][l] = lambda[j] / vars.lambda_scale;
            }
        }
    }
    Ok(Trajectory::for_problem(problem, time, states, controls))
}

/// Tendon force (N) of muscle `m` at one point's states, from whichever tendon state the layout
/// gives it (fibre length, normalised tendon force, or none for a rigid tendon).
fn tendon_force(model: &Model, vars: &VariableLayout, m: usize, s: &[f64], path: &ResolvedPath<f64>, qd: &[f64]) -> f64 {
    let muscle = &model.muscles[m];
    let (l, v) = (path.length(), path.lengthening_speed(qd));
    let a = s[vars.a[m]];
    if let Some(lm) = vars.fiber_length.get(m).copied().flatten() {
        muscle.fiber_length_explicit(a, l, v, s[lm]).tendon_force
    } else if let Some(ft) = vars.ft.get(m).copied().flatten() {
        s[ft] * muscle.max_isometric_force()
    } else {
        muscle.rigid(a, l, v).tendon_force
    }
}

/// Values along a trajectory: each tracked output with its reference mean and SD, and each
/// muscle's tendon force.
#[derive(Clone, Debug, Default)]
pub struct OsimOutputs {
    pub labels: Vec<String>,
    pub rows: Vec<Vec<f64>>,
    /// Per tracking goal, its fit over the mesh points.
    pub fits: Vec<TrackingFit>,
}

/// How well one tracked output follows its reference over the mesh points.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct TrackingFit {
    pub output: String,
    /// Sum of `((y - mean) / sd)^2`.
    pub sum_of_squares: f64,
    pub points: usize,
    /// Points where `|y - mean| > sd`.
    pub points_outside_one_sd: usize,
}

impl OsimPedalingProblem {
    /// A trajectory read from OpenSim states and controls files (a published optimum to
    /// compare with), at the files' own rows.
    pub fn read_trajectory(&self, states: &Path, controls: &Path) -> Result<Trajectory, String> {
        let spec = GuessSpec { kind: GuessKind::File, states: states.to_path_buf(), controls: controls.to_path_buf() };
        trajectory_from_files(&self.osim, &self.model, &self.vars, &self.problem, &spec, self.task.duration_s)
    }

    /// Outputs at the trajectory's points; the fits count the points `is_mesh` accepts (the
    /// tracking costs' points; Hermite-Simpson midpoints carry none).
    pub fn outputs(&self, traj: &Trajectory, is_mesh: impl Fn(usize) -> bool) -> OsimOutputs {
        let mb = &self.model.multibody;
        let mut labels = vec!["time".to_string()];
        for t in &self.tracked {
            labels.push(t.goal.output.clone());
            labels.push(format!("{}:reference_mean", t.goal.output));
            labels.push(format!("{}:reference_sd", t.goal.output));
        }
        for m in &self.model.muscles {
            labels.push(format!("{}_tendon_force_N", m.name));
        }
        let mut rows = vec![];
        let mut fits: Vec<TrackingFit> = self.tracked.iter().map(|t| TrackingFit { output: t.goal.output.clone(), ..Default::default() }).collect();
        for (k, &time) in traj.time.iter().enumerate() {
            let s = &traj.states[k];
            let u = &traj.controls[k];
            let mut row = vec![time];
            for (t, fit) in self.tracked.iter().zip(&mut fits) {
                let x: Vec<f64> = t
                    .inputs
                    .iter()
                    .map(|r| match *r {
                        VarRef::State(i) => s[i],
                        VarRef::Control(i) => u[i],
                        _ => f64::NAN,
                    })
                    .collect();
                let y = t.block.value(&x);
                let reference = (t.reference)(time);
                let (mean, sd) = (reference[0], reference[1]);
                row.extend([y, mean, sd]);
                if is_mesh(k) {
                    fit.sum_of_squares += ((y - mean) / sd).powi(2);
                    fit.points += 1;
                    if (y - mean).abs() > sd {
                        fit.points_outside_one_sd += 1;
                    }
                }
            }
            let q: Vec<f64> = self.vars.q.iter().map(|&i| s[i]).collect();
            let qd: Vec<f64> = self.vars.qd.iter().map(|&i| s[i]).collect();
            let kin = mb.kinematics(&q, &qd, &vec![0.0; mb.nq()]);
            for (m, muscle) in self.model.muscles.iter().enumerate() {
                row.push(tendon_force(&self.model, &self.vars, m, s, &muscle.path.at(mb, &kin, &q), &qd));
            }
            rows.push(row);
        }
        OsimOutputs { labels, rows, fits }
    }

    /// Park's two forms of the objective from a solution's terms: his code's
    /// `W2 * sum_m integral(a^3) + W1 * tracking mean` and the paper's, whose activation term is
    /// further divided by (muscles x nodes).
    pub fn objective_forms(&self, terms: &[(String, f64)], nodes: usize) -> ObjectiveForms {
        // `0.0 +`: an empty float sum is -0.0.
        let effort: f64 = 0.0 + terms.iter().filter(|(n, _)| n.starts_with("effort ")).map(|(_, v)| v).sum::<f64>();
        let tracking: f64 = 0.0 + terms.iter().filter(|(n, _)| n.starts_with("tracking ")).map(|(_, v)| v).sum::<f64>();
        let nm = self.model.muscles.len().max(1) as f64;
        ObjectiveForms { code_form: effort + tracking, effort, tracking, paper_activation: effort / (nm * nodes as f64), paper_tracking: tracking }
    }
}

/// See [`OsimPedalingProblem::objective_forms`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ObjectiveForms {
    pub code_form: f64,
    pub effort: f64,
    pub tracking: f64,
    pub paper_activation: f64,
    pub paper_tracking: f64,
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
