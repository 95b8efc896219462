//! The cycling task on the built-in bicycle-rider: one or more periodic crank revolutions at a
//! given cadence against a crank load, minimising muscle effort, optionally constraining the
//! average crank power. Also the kinematic initial guess and the derived outputs (pedal forces,
//! crank power, joint angles, muscle forces).

use crate::bike_rider::{self, BikeRiderLayout, BikeRiderParams};
use crate::formulation::{self, CoordinateActuator, ImplicitOptions, VariableLayout};
use crate::tracking::{coordinate_or_state_output, tracking_cost, OutputKind, TrackingGoal};
use cadence_model::ad::{self, VectorFn};
use cadence_model::crank::CrankLoad;
use cadence_model::model::Model;
use cadence_model::spatial::Vec3;
use cadence_model::Real;
use cadence_ocp::blocks::PowerSum;
use cadence_ocp::{
    AverageConstraint, Cost, CostKind, Duration, Endpoint, EndpointConstraint, Problem, Term, Trajectory, VarRef,
};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::sync::Arc;

/// Which variables the effort goal penalises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EffortOf {
    Activation,
    Excitation,
}

/// `weight * integral sum_m |x_m|^exponent dt` over the muscles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EffortGoal {
    pub weight: f64,
    pub exponent: f64,
    pub of: EffortOf,
}

impl Default for EffortGoal {
    fn default() -> Self {
        EffortGoal { weight: 1.0, exponent: 3.0, of: EffortOf::Activation }
    }
}

/// The crank load as a study file gives it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum LoadSpec {
    /// Ergometer in constant-power mode: `T = P / omega`.
    ConstantPower {
        power_w: f64,
        #[serde(default)]
        inertia_kg_m2: f64,
    },
    /// Riding on a road (equivalent inertia of rider and bike, rolling resistance, drag, grade).
    Road {
        total_mass_kg: f64,
        gear_ratio: f64,
        #[serde(default = "default_wheel_radius")]
        wheel_radius_m: f64,
        #[serde(default = "default_crr")]
        crr: f64,
        #[serde(default = "default_cda")]
        cda_m2: f64,
        #[serde(default)]
        grade: f64,
    },
    /// Isokinetic ergometer: a motor holds the crank at the task's cadence and absorbs whatever
    /// torque the rider applies; the work is set by `task.average_power_w`.
    Isokinetic,
    /// Torque table versus crank angle (degrees) or time (s).
    Table {
        variable: TableOf,
        x: Vec<f64>,
        torque_nm: Vec<f64>,
        #[serde(default)]
        inertia_kg_m2: f64,
    },
}

fn default_wheel_radius() -> f64 {
    0.335
}
fn default_crr() -> f64 {
    0.004
}
fn default_cda() -> f64 {
    0.32
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TableOf {
    CrankAngleDeg,
    TimeS,
}

impl LoadSpec {
    pub fn build(&self) -> Result<CrankLoad, String> {
        let load = match self {
            LoadSpec::ConstantPower { power_w, inertia_kg_m2 } => {
                CrankLoad::ConstantPower { power_w: *power_w, omega_min: 1.0, inertia_kg_m2: *inertia_kg_m2 }
            }
            // The motor's torque is a control of the problem, not a load model.
            LoadSpec::Isokinetic => CrankLoad::constant_power(0.0),
            LoadSpec::Road { total_mass_kg, gear_ratio, wheel_radius_m, crr, cda_m2, grade } => {
                let mut r = cadence_model::crank::RoadLoad::new(*total_mass_kg, *gear_ratio, *wheel_radius_m, *crr, *cda_m2);
                r.grade = *grade;
                CrankLoad::RoadLoad(r)
            }
            LoadSpec::Table { variable, x, torque_nm, inertia_kg_m2 } => {
                let mut l = match variable {
                    TableOf::CrankAngleDeg => {
                        let rad: Vec<f64> = x.iter().map(|d| d.to_radians()).collect();
                        CrankLoad::tabulated_angle(&rad, torque_nm)?
                    }
                    TableOf::TimeS => CrankLoad::tabulated_time(x, torque_nm)?,
                };
                if let CrankLoad::Tabulated { inertia_kg_m2: i, .. } = &mut l {
                    *i = *inertia_kg_m2;
                }
                l
            }
        };
        load.validate().map_err(|e| format!("task.load: {e}"))?;
        Ok(load)
    }
}

/// The cycling task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CyclingTask {
    pub cadence_rpm: f64,
    pub revolutions: f64,
    pub load: LoadSpec,
    pub effort: EffortGoal,
    /// When set, the average power delivered to the crank by the pedals is constrained to this
    /// value (W), within `average_power_tolerance_w`.
    pub average_power_w: Option<f64>,
    pub average_power_tolerance_w: f64,
    /// Make excitations periodic as well as the states.
    pub periodic_controls: bool,
    /// Outputs that follow reference series (`[[task.tracking]]`).
    pub tracking: Vec<TrackingGoal>,
}

impl Default for CyclingTask {
    fn default() -> Self {
        CyclingTask {
            cadence_rpm: 90.0,
            revolutions: 1.0,
            load: LoadSpec::ConstantPower { power_w: 150.0, inertia_kg_m2: 0.0 },
            effort: EffortGoal::default(),
            average_power_w: None,
            average_power_tolerance_w: 0.0,
            periodic_controls: true,
            tracking: vec![],
        }
    }
}

impl CyclingTask {
    pub fn validate(&self) -> Result<(), String> {
        let checks = [
            ("task.cadence_rpm", self.cadence_rpm, 10.0, 250.0),
            ("task.revolutions", self.revolutions, 0.25, 20.0),
            ("task.effort.exponent", self.effort.exponent, 2.0, 10.0),
            ("task.effort.weight", self.effort.weight, 0.0, 1e6),
            ("task.average_power_tolerance_w", self.average_power_tolerance_w, 0.0, 1e4),
        ];
        for (key, v, lo, hi) in checks {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(format!("{key} = {v} is out of range: expected a number in [{lo}, {hi}]"));
            }
        }
        for (i, g) in self.tracking.iter().enumerate() {
            for (what, v) in [("weight", g.weight), ("scale", g.scale), ("offset", g.offset), ("shift", g.shift)] {
                if !v.is_finite() || (what == "weight" && v < 0.0) || (what == "scale" && v == 0.0) {
                    return Err(format!("task.tracking[{i}].{what} = {v} is out of range: expected a finite number{}", match what {
                        "weight" => " >= 0",
                        "scale" => " other than 0",
                        _ => "",
                    }));
                }
            }
        }
        if let Some(p) = self.average_power_w {
            if !(p.is_finite() && (0.0..=3000.0).contains(&p)) {
                return Err(format!("task.average_power_w = {p} is out of range: expected a number in [0, 3000]"));
            }
        }
        Ok(())
    }

    pub fn duration(&self) -> f64 {
        self.revolutions * 60.0 / self.cadence_rpm
    }
}

/// Everything built for one cycling solve.
pub struct CyclingProblem {
    pub model: Arc<Model>,
    pub layout: BikeRiderLayout,
    pub vars: VariableLayout,
    pub problem: Problem,
    pub guess: Trajectory,
    pub task: CyclingTask,
}

/// Power delivered to the crank by the pedal constraint forces: `omega * [J^T lambda]_crank`.
/// Inputs: q of `coords` (legs and crank), crank speed, then every multiplier of the pedals.
pub struct CrankPowerBlock {
    pub model: Arc<Model>,
    pub coords: Vec<usize>,
    pub crank: usize,
    /// Newtons per unit of a multiplier variable.
    pub lambda_scale: f64,
}

impl VectorFn for CrankPowerBlock {
    fn n_in(&self) -> usize {
        self.coords.len() + 1 + self.model.constraints.iter().map(|c| c.len()).sum::<usize>()
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let mb = &self.model.multibody;
        let nq = mb.nq();
        let mut q = vec![T::zero(); nq];
        for (j, &c) in self.coords.iter().enumerate() {
            q[c] = x[j];
        }
        let omega = x[self.coords.len()];
        let zero = vec![T::zero(); nq];
        let kin = mb.kinematics(&q, &zero, &zero);
        let mut k = self.coords.len() + 1;
        let mut torque = T::zero();
        // Pedal springs (model.pedal = "spring"): their generalised force on the crank.
        for f in &self.model.forces {
            if let cadence_model::force::ForceElement::PointToPointSpring(sp) = f {
                let loads = sp.apply(mb, &kin).loads;
                torque -= mb.inverse_dynamics_with(&kin, &loads, false)[self.crank];
            }
        }
        for c in &self.model.constraints {
            let ja = mb.point_jacobian(&kin, c.body_a, &Vec3::cst(c.point_a));
            let jb = mb.point_jacobian(&kin, c.body_b, &Vec3::cst(c.point_b));
            let col = ja[self.crank] - jb[self.crank];
            for dir in &c.directions {
                torque += Vec3::cst(*dir).dot(&col) * x[k];
                k += 1;
            }
        }
        out[0] = torque * omega * self.lambda_scale;
    }
}

/// Build the cycling problem on the built-in model.
pub fn build(params: &BikeRiderParams, task: &CyclingTask) -> Result<CyclingProblem, String> {
    task.validate()?;
    let load = task.load.build()?;
    let (model, layout) = bike_rider::build(params, load)?;
    let model = Arc::new(model);
    let t_end = task.duration();
    let isokinetic = task.load == LoadSpec::Isokinetic;
    if isokinetic && task.average_power_w.is_none() {
        return Err("task.load.kind = \"isokinetic\" needs task.average_power_w: the motor holds the cadence, the power target sets the work".into());
    }
    let mut opts = ImplicitOptions { periodic: true, ..Default::default() };
    if isokinetic {
        opts.unprojected.push(layout.crank_coordinate);
    }
    if isokinetic {
        opts.actuators.push(CoordinateActuator {
            name: "ergometer_torque".into(),
            coordinate: layout.crank_coordinate,
            optimal_force: 100.0,
            control_bounds: [-10.0, 10.0],
        });
    }
    let (mut problem, vars) = formulation::implicit_problem(model.clone(), Duration::Fixed(t_end), &opts)?;
    let crank = layout.crank_coordinate;
    let sweep = 2.0 * PI * task.revolutions;
    // Crank starts at top dead centre and turns forward at all times.
    problem.states[vars.q[crank]].initial = Some([0.0, 0.0]);
    let omega_mean = sweep / t_end;
    if isokinetic {
        problem.states[vars.qd[crank]].lower = omega_mean;
        problem.states[vars.qd[crank]].upper = omega_mean;
        problem.controls[vars.qdd[crank]].lower = 0.0;
        problem.controls[vars.qdd[crank]].upper = 0.0;
    } else {
        problem.states[vars.qd[crank]].lower = 0.2 * omega_mean;
        problem.states[vars.qd[crank]].upper = 3.0 * omega_mean;
    }

    // Effort.
    let source = match task.effort.of {
        EffortOf::Activation => vars.a.iter().map(|&i| VarRef::State(i)).collect::<Vec<_>>(),
        EffortOf::Excitation => vars.e.iter().map(|&i| VarRef::Control(i)).collect(),
    };
    let block = Arc::new(PowerSum { n: 1, exponent: task.effort.exponent });
    for (m, var) in model.muscles.iter().zip(source) {
        problem.costs.push(Cost {
            term: Term::new(format!("effort {}", m.name), block.clone(), vec![var]),
            weight: task.effort.weight,
            kind: CostKind::Integral,
        });
    }

    // Periodicity: every state returns to its start, the crank one revolution further.
    let mut periodic: Vec<(VarRef, f64)> = vec![];
    for i in 0..problem.states.len() {
        // A motor-held crank is periodic through its bounds already; repeating that as rows
        // would make them linearly dependent.
        if isokinetic && (i == vars.q[crank] || i == vars.qd[crank]) {
            continue;
        }
        let offset = if i == vars.q[crank] { sweep } else { 0.0 };
        periodic.push((VarRef::State(i), offset));
    }
    if task.periodic_controls {
        periodic.extend(vars.e.iter().map(|&c| (VarRef::Control(c), 0.0)));
    }
    for (var, offset) in periodic {
        let name = match var {
            VarRef::State(i) => problem.states[i].name.clone(),
            VarRef::Control(i) => problem.controls[i].name.clone(),
            _ => unreachable!(),
        };
        problem.endpoints.push(EndpointConstraint {
            name: format!("periodic {name}"),
            terms: vec![(Endpoint::Last, var, 1.0), (Endpoint::First, var, -1.0)],
            lower: offset,
            upper: offset,
        });
    }

    if let Some(p) = task.average_power_w {
        let mut coords: Vec<usize> = (0..model.multibody.nq()).collect();
        coords.sort_unstable();
        let mut inputs: Vec<VarRef> = coords.iter().map(|&c| VarRef::State(vars.q[c])).collect();
        inputs.push(VarRef::State(vars.qd[crank]));
        inputs.extend(vars.lambda.iter().flatten().map(|&l| VarRef::Control(l)));
        let block = Arc::new(CrankPowerBlock { model: model.clone(), coords, crank, lambda_scale: vars.lambda_scale });
        problem.averages.push(AverageConstraint {
            term: Term::new("crank power", block, inputs),
            lower: p - task.average_power_tolerance_w,
            upper: p + task.average_power_tolerance_w,
        });
    }

    for (i, g) in task.tracking.iter().enumerate() {
        let key = format!("task.tracking[{i}]");
        let (kind, inputs) = tracked_output(&model, &layout, &vars, &problem, &g.output).map_err(|e| format!("{key}.output: {e}"))?;
        problem.costs.push(tracking_cost(g, &key, &model, kind, inputs, t_end, task.revolutions)?);
    }

    let guess = initial_guess(&model, &layout, &vars, &problem, task)?;
    Ok(CyclingProblem { model, layout, vars, problem, guess, task: task.clone() })
}

/// The block computing a named output, and the variables it reads. Names are those of
/// `outputs.csv` (`pedal_force_x_r_N`, `pedal_angle_l_deg`, `knee_angle_r_deg`, ...) or a state
/// name (in its own units, radians for angles).
fn tracked_output(model: &Model, layout: &BikeRiderLayout, vars: &VariableLayout, problem: &Problem, name: &str) -> Result<(OutputKind, Vec<VarRef>), String> {
    for (side, s) in ["r", "l"].iter().enumerate() {
        for (component, axis) in ["x", "y"].iter().enumerate() {
            if name == format!("pedal_force_{axis}_{s}_N") {
                let lam = vars.lambda.get(side).ok_or("pedal forces need model.pedal = \"constraint\"")?;
                return Ok((OutputKind::PedalForce { component, lambda_scale: vars.lambda_scale, sign: -1.0 }, vec![VarRef::Control(lam[component])]));
            }
        }
        if name == format!("pedal_angle_{s}_deg") {
            let coords = layout.leg_coordinates[side].to_vec();
            let inputs = coords.iter().map(|&c| VarRef::State(vars.q[c])).collect();
            return Ok((OutputKind::BodyAngle { body: layout.calcn[side], coords, factor: 180.0 / PI }, inputs));
        }
    }
    if let Some(found) = coordinate_or_state_output(model, problem, &vars.q, name) {
        return Ok(found);
    }
    Err(format!(
        "'{name}' is not an output: expected pedal_force_x_r_N, pedal_force_y_r_N, pedal_angle_r_deg (or _l), <coordinate>_deg, or a state name"
    ))
}

/// Leg pose residual for the initial guess: cleat on the spindle, foot at a given angle.
struct LegPose<'a> {
    model: &'a Model,
    layout: &'a BikeRiderLayout,
    side: usize,
    crank_angle: f64,
    foot_angle: f64,
}

impl VectorFn for LegPose<'_> {
    fn n_in(&self) -> usize {
        3
    }
    fn n_out(&self) -> usize {
        3
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let mb = &self.model.multibody;
        let mut q = vec![T::zero(); mb.nq()];
        q[self.layout.crank_coordinate] = T::cst(self.crank_angle);
        for (j, &c) in self.layout.leg_coordinates[self.side].iter().enumerate() {
            q[c] = x[j];
        }
        let zero = vec![T::zero(); mb.nq()];
        let k = mb.kinematics(&q, &zero, &zero);
        let cleat = mb.point_position(&k, self.layout.calcn[self.side], &Vec3::cst(self.layout.cleat_in_calcn));
        let spindle = mb.point_position(&k, self.layout.crank_body, &Vec3::cst(self.layout.spindle_in_crank[self.side]));
        let rot = k.pose[self.layout.calcn[self.side]].rot;
        out[0] = cleat.x() - spindle.x();
        out[1] = cleat.y() - spindle.y();
        out[2] = rot.0[1][0].atan2(rot.0[0][0]) - self.foot_angle;
    }
}

/// Solve the leg pose by Newton's method from `start`.
fn solve_leg(pose: &LegPose, start: [f64; 3]) -> Result<[f64; 3], String> {
    let mut x = start;
    for _ in 0..50 {
        let mut r = [0.0; 3];
        ad::values(pose, &x, &[], &mut r);
        if r.iter().map(|v| v.abs()).fold(0.0, f64::max) < 1e-12 {
            return Ok(x);
        }
        let mut j = vec![0.0; 9];
        ad::jacobian(pose, &x, &[], &mut j);
        let mut a: Vec<Vec<f64>> = (0..3).map(|i| j[i * 3..i * 3 + 3].to_vec()).collect();
        let mut b = r.to_vec();
        cadence_model::multibody::solve_dense(&mut a, &mut b);
        // Damped step: joint angles change by at most 0.3 rad per iteration.
        let step = b.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let s = if step > 0.3 { 0.3 / step } else { 1.0 };
        for i in 0..3 {
            x[i] -= s * b[i];
        }
    }
    Err(format!(
        "the rider cannot reach the pedal at crank angle {:.1} deg: check saddle height, setback and crank length",
        pose.crank_angle.to_degrees()
    ))
}

/// A kinematically consistent first guess: the crank turns at constant speed, each foot stays on
/// its pedal with a pedal angle that varies smoothly around the revolution, speeds and
/// accelerations by differentiating the periodic joint angles. Activations start low.
pub fn initial_guess(model: &Model, layout: &BikeRiderLayout, vars: &VariableLayout, problem: &Problem, task: &CyclingTask) -> Result<Trajectory, String> {
    let n = 101;
    let t_end = task.duration();
    let sweep = 2.0 * PI * task.revolutions;
    let omega = sweep / t_end;
    let nq = model.multibody.nq();
    let mut q = vec![vec![0.0; nq]; n];
    for side in 0..2 {
        let mut start = [0.9, -1.2, 0.0];
        for (i, qi) in q.iter_mut().enumerate() {
            let theta = sweep * i as f64 / (n - 1) as f64;
            // Pedal angle guess: toes 20 deg down at the top, foot level at the bottom. (The reverse,
            // the usual ankling pattern, converged less reliably from this guess in our tests.)
            let phase = theta + if side == 1 { PI } else { 0.0 };
            let foot_angle = (-10.0 - 10.0 * phase.cos()).to_radians();
            let pose = LegPose { model, layout, side, crank_angle: theta, foot_angle };
            let x = solve_leg(&pose, start)?;
            for (j, &c) in layout.leg_coordinates[side].iter().enumerate() {
                qi[c] = x[j];
            }
            qi[layout.crank_coordinate] = theta;
            start = x;
        }
    }
    // Periodic central differences (the crank's offset of one revolution removed).
    let dt = t_end / (n - 1) as f64;
    let wrap = |i: isize| -> usize { ((i + (n as isize - 1)) % (n as isize - 1)) as usize };
    let diff = |v: &Vec<Vec<f64>>, offset: &[f64]| -> Vec<Vec<f64>> {
        (0..n)
            .map(|i| {
                let (a, b) = (wrap(i as isize - 1), wrap(i as isize + 1));
                (0..nq)
                    .map(|c| {
                        let mut d = v[b][c] - v[a][c];
                        // Crossing the wrap: add the per-revolution offset back.
                        if b < a {
                            d += offset[c];
                        }
                        d / (2.0 * dt)
                    })
                    .collect()
            })
            .collect()
    };
    let mut offset = vec![0.0; nq];
    offset[layout.crank_coordinate] = sweep;
    let qd = diff(&q, &offset);
    let qdd = diff(&qd, &vec![0.0; nq]);
    let ns = problem.states.len();
    let nc = problem.controls.len();
    let mut states = vec![vec![0.0; ns]; n];
    let mut controls = vec![vec![0.0; nc]; n];
    for i in 0..n {
        for c in 0..nq {
            states[i][vars.q[c]] = q[i][c];
            states[i][vars.qd[c]] = qd[i][c];
            controls[i][vars.qdd[c]] = qdd[i][c];
        }
        states[i][vars.qd[layout.crank_coordinate]] = omega;
        for m in 0..model.muscles.len() {
            states[i][vars.a[m]] = 0.05;
            controls[i][vars.e[m]] = 0.05;
            if let Some(f) = vars.ft[m] {
                states[i][f] = 0.05;
            }
        }
    }
    Ok(Trajectory::for_problem(problem, (0..n).map(|i| i as f64 * dt).collect(), states, controls))
}

/// Per-point derived quantities for `outputs.csv`.
#[derive(Clone, Debug, Default)]
pub struct CyclingOutputs {
    pub labels: Vec<String>,
    /// One row per time point, first column time.
    pub rows: Vec<Vec<f64>>,
    pub average_power_w: f64,
    pub average_cadence_rpm: f64,
}

impl CyclingProblem {
    /// Crank angle, cadence, crank power, pedal forces, pedal angles, joint angles, muscle forces.
    /// Averages use the quadrature of `scheme` (the one the solve used), so that a constrained
    /// average reads back as the value it was constrained to.
    pub fn outputs(&self, traj: &Trajectory, scheme: cadence_ocp::Scheme) -> CyclingOutputs {
        let mb = &self.model.multibody;
        let nq = mb.nq();
        let crank = self.layout.crank_coordinate;
        let mut labels: Vec<String> = ["time", "crank_angle_deg", "cadence_rpm", "crank_power_w"].iter().map(|s| s.to_string()).collect();
        for s in ["r", "l"] {
            labels.push(format!("pedal_force_x_{s}_N"));
            labels.push(format!("pedal_force_y_{s}_N"));
            labels.push(format!("pedal_angle_{s}_deg"));
        }
        for c in mb.coordinates.iter().skip(1) {
            labels.push(format!("{}_deg", c.name));
        }
        for m in &self.model.muscles {
            labels.push(format!("{}_force_N", m.name));
        }
        let power_block = CrankPowerBlock { model: self.model.clone(), coords: (0..nq).collect(), crank, lambda_scale: self.vars.lambda_scale };
        let mut rows = vec![];
        let mut power = vec![];
        for (i, &t) in traj.time.iter().enumerate() {
            let s = &traj.states[i];
            let u = &traj.controls[i];
            let q: Vec<f64> = self.vars.q.iter().map(|&k| s[k]).collect();
            let qd: Vec<f64> = self.vars.qd.iter().map(|&k| s[k]).collect();
            let lam: Vec<f64> = self.vars.lambda.iter().flatten().map(|&k| u[k]).collect();
            let mut x: Vec<f64> = q.clone();
            x.push(qd[crank]);
            x.extend(&lam);
            let mut p = [0.0];
            ad::values(&power_block, &x, &[], &mut p);
            power.push(p[0]);
            let zero = vec![0.0; nq];
            let kin = mb.kinematics(&q, &qd, &zero);
            let mut row = vec![t, q[crank].to_degrees(), qd[crank] * 60.0 / (2.0 * PI), p[0]];
            for side in 0..2 {
                // Force of the foot on the pedal: opposite to the constraint (or spring) force on
                // the foot.
                let on_foot: [f64; 2] = match self.vars.lambda.get(side) {
                    Some(v) => [u[v[0]] * self.vars.lambda_scale, u[v[1]] * self.vars.lambda_scale],
                    None => self
                        .model
                        .forces
                        .iter()
                        .find_map(|f| match f {
                            cadence_model::force::ForceElement::PointToPointSpring(sp) if sp.body1 == self.layout.calcn[side] => {
                                let (f, _, _) = sp.force_on_body1(mb, &kin);
                                Some([f.x(), f.y()])
                            }
                            _ => None,
                        })
                        .unwrap_or([0.0, 0.0]),
                };
                row.push(-on_foot[0]);
                row.push(-on_foot[1]);
                let rot = kin.pose[self.layout.calcn[side]].rot;
                row.push(rot.0[1][0].atan2(rot.0[0][0]).to_degrees());
            }
            for c in 1..nq {
                row.push(q[c].to_degrees());
            }
            for (m, muscle) in self.model.muscles.iter().enumerate() {
                let l = muscle.path.length(mb, &kin, &q);
                let v = muscle.path.lengthening_speed(mb, &kin, &q, &qd);
                let a = s[self.vars.a[m]];
                let f = match self.vars.ft[m] {
                    Some(k) => s[k] * muscle.max_isometric_force(),
                    None => muscle.rigid(a, l, v).tendon_force,
                };
                row.push(f);
            }
            rows.push(row);
        }
        let average_power_w = scheme_mean(scheme, &power);
        // Cadence as a crank sensor averages it: the time average of the crank speed.
        let speed: Vec<f64> = traj.states.iter().map(|s| s[self.vars.qd[crank]]).collect();
        let average_cadence_rpm = scheme_mean(scheme, &speed) * 60.0 / (2.0 * PI);
        CyclingOutputs { labels, rows, average_power_w, average_cadence_rpm }
    }
}

/// Time average of values at the collocation points of a uniform mesh, with the scheme's
/// quadrature weights (right rectangles, trapezoids, or Simpson over each interval).
pub fn scheme_mean(scheme: cadence_ocp::Scheme, v: &[f64]) -> f64 {
    use cadence_ocp::Scheme;
    let n = v.len();
    if n < 2 {
        return v.first().copied().unwrap_or(0.0);
    }
    let w = |p: usize| -> f64 {
        match scheme {
            Scheme::BackwardEuler => f64::from(u8::from(p > 0)),
            Scheme::Trapezoidal => if p == 0 || p == n - 1 { 0.5 } else { 1.0 },
            Scheme::HermiteSimpson => {
                if p % 2 == 1 {
                    4.0 / 6.0
                } else if p == 0 || p == n - 1 {
                    1.0 / 6.0
                } else {
                    2.0 / 6.0
                }
            }
        }
    };
    let (mut s, mut ws) = (0.0, 0.0);
    for (p, x) in v.iter().enumerate() {
        s += w(p) * x;
        ws += w(p);
    }
    s / ws
}
