//! Initial guesses: the kinematic guess of the built-in rider (feet on the pedals, crank at
//! constant speed), or a trajectory from OpenSim states and controls files (interpolated in time,
//! or their first row everywhere: Park 2022's "dynamic" and "static" guesses).

use super::outputs::tendon_force;
use super::CyclingProblem;
use crate::bike_rider::BikeRiderLayout;
use crate::formulation::{self, VariableLayout};
use crate::rider_pose::{guess_foot_angle, LegPose};
use cadence_model::ad;
use cadence_model::model::Model;
use cadence_ocp::{Problem, Trajectory};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::PathBuf;
use std::sync::Arc;

/// `[task.guess]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GuessSpec {
    pub kind: GuessKind,
    /// OpenSim states file (columns by name: `<coordinate>`, `<coordinate>_u` or `_speed`,
    /// `<muscle>.activation`, `<muscle>.fiber_length`, or 4.x state paths).
    pub states: Option<PathBuf>,
    /// Controls file (one column per muscle, by name).
    pub controls: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GuessKind {
    /// Built-in rider only: feet on the pedals at every crank angle, low activations.
    #[default]
    Kinematic,
    /// The states and controls files, interpolated in time.
    File,
    /// The files' first row at every node.
    Static,
}

impl GuessSpec {
    pub fn validate(&self) -> Result<(), String> {
        match (self.kind, &self.states, &self.controls) {
            (GuessKind::Kinematic, None, None) | (GuessKind::File | GuessKind::Static, Some(_), Some(_)) => Ok(()),
            (GuessKind::Kinematic, _, _) => Err("task.guess.states: a kinematic guess reads no files: set task.guess.kind = \"file\" (or \"static\") to start from them".into()),
            (_, None, _) => Err("task.guess.states: a guess from files needs task.guess.states and task.guess.controls".into()),
            (_, _, None) => Err("task.guess.controls: a guess from files needs task.guess.states and task.guess.controls".into()),
        }
    }
}

/// The guess `cp.task.guess` asks for.
pub fn initial_guess(cp: &CyclingProblem) -> Result<Trajectory, String> {
    let spec = &cp.task.guess;
    match (spec.kind, &spec.states, &spec.controls) {
        (GuessKind::Kinematic, _, _) => match &cp.rider {
            Some(layout) => {
                let guess = kinematic_guess(&cp.model, layout, &cp.vars, &cp.problem, cp.task.duration(), cp.task.revolutions, cp.task.crank_start_rad)?;
                check_joint_ranges(cp, &guess)?;
                Ok(guess)
            }
            None => Err("task.guess.kind = \"kinematic\" (the default) is built for the built-in bicycle rider: for this model give task.guess.kind = \"file\" with states and controls files".into()),
        },
        (kind, Some(states), Some(controls)) => {
            trajectory_from_files(cp.osim.as_ref(), &cp.model, &cp.vars, &cp.problem, kind == GuessKind::Static, states, controls, cp.task.duration())
        }
        _ => Err("task.guess: a guess from files needs task.guess.states and task.guess.controls".into()),
    }
}

/// How an error that names a saddle position the rider cannot pedal from begins (the leg cannot
/// reach the pedal, or a joint would leave its range): a sweep reports such a case as
/// `Infeasible`, found before solving.
pub const INFEASIBLE: &str = "infeasible rider position: ";

/// The feet on the pedals must not need a joint far beyond its range anywhere around the crank
/// (a saddle far too low or too far forward): refused before solving, naming the joint and
/// where. The guess prescribes the pedal angle, so a few degrees past a limit are the guess's,
/// not the geometry's (the default set-up's ankle reaches 0.3 deg past its range), and pass.
fn check_joint_ranges(cp: &CyclingProblem, guess: &Trajectory) -> Result<(), String> {
    const SLACK: f64 = 10.0 * std::f64::consts::PI / 180.0;
    let mb = &cp.model.multibody;
    for (c, coord) in mb.coordinates.iter().enumerate().filter(|(c, _)| *c != cp.crank) {
        let state = &cp.problem.states[cp.vars.q[c]];
        for (k, s) in guess.states.iter().enumerate() {
            let v = s[cp.vars.q[c]];
            if v < state.lower - SLACK || v > state.upper + SLACK {
                let crank_deg = s[cp.vars.q[cp.crank]].to_degrees();
                return Err(format!(
                    "{INFEASIBLE}with the feet on the pedals, {} would reach {:.1} deg at crank angle {:.0} deg (guess point {k}), more than 10 deg outside its range [{:.1}, {:.1}] deg: check model.saddle_height_m, model.saddle_setback_m and model.crank_length_m",
                    coord.name,
                    v.to_degrees(),
                    crank_deg,
                    state.lower.to_degrees(),
                    state.upper.to_degrees()
                ));
            }
        }
    }
    Ok(())
}

/// Every coordinate at `n` crank angles over `sweep` from `crank_start`, both feet on their
/// pedals at [`guess_foot_angle`] with `toes_down` more at the bottom of the stroke.
fn leg_angles(model: &Model, layout: &BikeRiderLayout, n: usize, crank_start: f64, sweep: f64, toes_down: f64) -> Result<Vec<Vec<f64>>, String> {
    let mut q = vec![vec![0.0; model.multibody.nq()]; n];
    for side in 0..2 {
        let mut start = [0.9, -1.2, 0.0];
        for (i, qi) in q.iter_mut().enumerate() {
            let theta = crank_start + sweep * i as f64 / (n - 1) as f64;
            let phase = theta + if side == 1 { PI } else { 0.0 };
            let pose = LegPose { model, layout, side, crank_angle: theta, foot_angle: guess_foot_angle(phase, toes_down) };
            let x = pose.solve(start)?;
            for (j, &c) in layout.leg_coordinates[side].iter().enumerate() {
                qi[c] = x[j];
            }
            qi[layout.crank_coordinate] = theta;
            start = x;
        }
    }
    Ok(q)
}

/// A kinematically consistent first guess: the crank turns at constant speed, each foot stays on
/// its pedal with a pedal angle that varies smoothly around the revolution, speeds and
/// accelerations by differentiating the periodic joint angles. Activations start low.
fn kinematic_guess(model: &Model, layout: &BikeRiderLayout, vars: &VariableLayout, problem: &Problem, t_end: f64, revolutions: f64, crank_start: f64) -> Result<Trajectory, String> {
    if vars.fiber_length.iter().any(|f| f.is_some()) {
        return Err("task.guess.kind = \"kinematic\" cannot start fibre-length states (explicit formulation with compliant tendons): give a guess from files".into());
    }
    let n = 101;
    let sweep = 2.0 * PI * revolutions;
    let omega = sweep / t_end;
    let nq = model.multibody.nq();
    // The feet follow the guess's pedal-angle law; where a leg cannot reach its pedal that way
    // (a high saddle), the toes point further down at the bottom of the stroke, 5 deg at a time
    // up to 40 deg, as a rider's would. Beyond that the position is infeasible.
    let mut legs = Err(String::new());
    for extra in (0..=40).step_by(5) {
        legs = leg_angles(model, layout, n, crank_start, sweep, (extra as f64).to_radians());
        if legs.is_ok() {
            break;
        }
    }
    let q = legs.map_err(|e| format!("{INFEASIBLE}{e}, even with the toes 40 deg further down at the bottom of the stroke"))?;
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
            if let Some(&acc) = vars.qdd.get(c) {
                controls[i][acc] = qdd[i][c];
            }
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

/// One column of an OpenSim states table for a state of the problem, by the names OpenSim 3
/// and 4 give it.
fn state_column<'t>(table: &'t cadence_osim::Table, osim: Option<&cadence_osim::OsimModel>, model: &Model, vars: &VariableLayout, state: usize) -> Option<&'t [f64]> {
    let mb = &model.multibody;
    // OpenSim 4.x names a coordinate's states by its joint; other sources use plain names.
    let coord_path = |c: usize| match osim {
        Some(o) => format!("/jointset/{}/{}", o.coordinates[c].joint, mb.coordinates[c].name),
        None => mb.coordinates[c].name.clone(),
    };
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
#[allow(clippy::too_many_arguments)]
pub fn trajectory_from_files(
    osim: Option<&cadence_osim::OsimModel>,
    model: &Arc<Model>,
    vars: &VariableLayout,
    problem: &Problem,
    first_row_only: bool,
    states_file: &std::path::Path,
    controls_file: &std::path::Path,
    duration: f64,
) -> Result<Trajectory, String> {
    let states_t = cadence_osim::read_storage(states_file).map_err(|e| format!("task.guess.states: {e}"))?;
    let controls_t = cadence_osim::read_storage(controls_file).map_err(|e| format!("task.guess.controls: {e}"))?;
    if states_t.nrows() < 1 || controls_t.nrows() < 1 {
        return Err("task.guess: the states and controls files need at least one row".into());
    }
    if states_t.in_degrees {
        return Err(format!("task.guess.states: {} is in degrees; write it in radians (inDegrees=no)", states_file.display()));
    }
    for (key, file, t) in [("task.guess.states", states_file, &states_t), ("task.guess.controls", controls_file, &controls_t)] {
        let (first, last) = (t.time[0], t.time[t.nrows() - 1]);
        if !first_row_only && (first > duration || last < 0.0) {
            return Err(format!(
                "{key}: {}: its time runs from {first} to {last} s, outside the problem's 0 to {duration} s: expected a file whose rows cover the motion",
                file.display()
            ));
        }
    }
    // A used column must hold numbers: a NaN cell would become a NaN (or silently clamped) guess.
    let finite = |key: &str, file: &std::path::Path, label: &str, col: &[f64], times: &[f64]| -> Result<(), String> {
        match col.iter().position(|v| !v.is_finite()) {
            Some(r) => Err(format!("{key}: {}: column '{label}' is {} at time {} (data row {}): expected a number", file.display(), col[r], times[r], r + 1)),
            None => Ok(()),
        }
    };
    // The file's own rows (so the transcription interpolates the file, not a resampling of
    // it); a static guess is its first row at the start and the end.
    let time: Vec<f64> = match first_row_only {
        true => vec![0.0, duration],
        false => {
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
        if first_row_only || col.len() == 1 || t <= t_col[0] {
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
        if let Some(c) = col {
            finite("task.guess.states", states_file, &spec_i.name, c, &states_t.time)?;
        }
        for (k, &t) in time.iter().enumerate() {
            states[k][i] = match col {
                Some(c) => interp(&states_t.time, c, t),
                None => f64::NAN,
            };
        }
        if col.is_none() && !vars.ft.iter().any(|f| *f == Some(i)) {
            return Err(format!("task.guess.states: {} has no column for state '{}'", states_file.display(), spec_i.name));
        }
    }
    let mut controls = vec![vec![0.0; problem.controls.len()]; n];
    for (m, &i) in vars.e.iter().enumerate() {
        let name = &model.muscles[m].name;
        let col = controls_t
            .column(name)
            .or_else(|| controls_t.column(&format!("/forceset/{name}")))
            .or_else(|| controls_t.column(&format!("{name}_excitation")))
            .ok_or_else(|| format!("task.guess.controls: {} has no column for muscle '{name}' (or '/forceset/{name}', '{name}_excitation')", controls_file.display()))?;
        finite("task.guess.controls", controls_file, name, col, &controls_t.time)?;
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
            let (_, lambda) = mb.forward_dynamics_constrained(&q, &qd, &tau, &loads, &model.constraints, &[]);
            for (j, &l) in vars.lambda.iter().flatten().enumerate() {
                controls[k][l] = lambda[j] / vars.lambda_scale;
            }
        }
    }
    // A file that names a derived variable exactly as the problem does (Cadence's own
    // states.sto and controls.sto: accelerations, multipliers, tendon forces and their rates)
    // gives it directly: the derivation above leaves out the crank load, so a solution read back
    // would start far from its own equations of motion.
    for (table, file, specs, values, key) in
        [(&states_t, states_file, &problem.states, &mut states, "task.guess.states"), (&controls_t, controls_file, &problem.controls, &mut controls, "task.guess.controls")]
    {
        for (i, spec) in specs.iter().enumerate() {
            if let Some(col) = table.column(&spec.name) {
                finite(key, file, &spec.name, col, &table.time)?;
                for (k, &t) in time.iter().enumerate() {
                    values[k][i] = interp(&table.time, col, t);
                }
            }
        }
    }
    Ok(Trajectory::for_problem(problem, time, states, controls))
}
