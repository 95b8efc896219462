//! `cadence eval`: an OpenSim model evaluated at one pose, as rows of a CSV table
//! (docs/eval.md). The physics is [`cadence_model::model::Model::evaluate`]; this module reads
//! the model and the pose, and names every value.

use crate::error::{Error, Result};
use crate::osim::{read_osim, MotionType, OsimModel, ReadOptions};
use crate::storage::{read_storage, Table};
use cadence_model::evaluate::Evaluation;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub use cadence_model::wrap::WrapAlgorithm;

/// Where the state comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum Pose {
    /// Every coordinate at its default value, speeds and accelerations 0, time 0.
    Default,
    /// A storage file (`.sto`/`.mot`) with a column per coordinate (see
    /// [`OsimModel::coordinate_trajectories`]), read at a time.
    File(PathBuf),
}

#[derive(Clone, Debug)]
pub struct EvalOptions {
    pub pose: Pose,
    /// Time at which to read the pose file (linear interpolation between its rows); `None`: its
    /// first row. Ignored with [`Pose::Default`] unless given, when it is the state's time.
    pub time: Option<f64>,
    /// Activation of every muscle.
    pub activation: f64,
    pub read: ReadOptions,
    /// A FunctionBasedPathSet file whose polynomial paths replace the named muscles' paths.
    pub function_based_paths: Option<std::path::PathBuf>,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions { pose: Pose::Default, time: None, activation: 0.5, read: ReadOptions::default(), function_based_paths: None }
    }
}

/// What a row is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Element {
    State,
    Muscle,
    Coordinate,
    Body,
}

impl Element {
    pub fn as_str(self) -> &'static str {
        match self {
            Element::State => "state",
            Element::Muscle => "muscle",
            Element::Coordinate => "coordinate",
            Element::Body => "body",
        }
    }
}

/// One value: `element,name,quantity,about,value` in the CSV.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalRow {
    pub element: Element,
    pub name: String,
    pub quantity: &'static str,
    /// The coordinate of a moment arm, the force element of a coordinate force, the axis (x, y,
    /// z) of a body position; empty otherwise.
    pub about: String,
    pub value: f64,
}

/// A model evaluated at a pose: the model as read, the evaluation, and its rows.
#[derive(Clone, Debug)]
pub struct ModelEvaluation {
    pub model: OsimModel,
    pub evaluation: Evaluation,
    pub rows: Vec<EvalRow>,
}

impl ModelEvaluation {
    /// The first row with this element, name, quantity and `about`.
    pub fn value(&self, element: Element, name: &str, quantity: &str, about: &str) -> Option<f64> {
        self.rows.iter().find(|r| r.element == element && r.name == name && r.quantity == quantity && r.about == about).map(|r| r.value)
    }
}

/// Read the model at `path` and evaluate it at the pose of `options`. Errors name the model or
/// pose file and the item (coordinate column, time, muscle).
pub fn evaluate_osim(path: &Path, options: &EvalOptions) -> Result<ModelEvaluation> {
    let model = read_osim(path, &options.read)?;
    let mut cadence = model.to_model()?;
    if let Some(f) = &options.function_based_paths {
        crate::function_paths::apply_function_based_paths(&mut cadence, f)?;
    }
    if !options.activation.is_finite() || !(0.0..=1.0).contains(&options.activation) {
        return Err(Error::file(path, format!("activation {} is outside [0, 1]", options.activation)));
    }
    let n = model.multibody.nq();
    let (t, q, qd, qdd) = match &options.pose {
        Pose::Default => {
            let q = model.multibody.coordinates.iter().map(|c| c.default_value).collect();
            let t = options.time.unwrap_or(0.0);
            if !t.is_finite() {
                return Err(Error::file(path, format!("time {t} is not finite")));
            }
            (t, q, vec![0.0; n], vec![0.0; n])
        }
        Pose::File(file) => {
            let table = read_storage(file)?;
            pose_from_table(&model, &table, file, options.time)?
        }
    };
    let evaluation = cadence.evaluate(t, &q, &qd, &qdd, options.activation).map_err(|e| Error::file(path, e))?;
    let rows = rows(&model, &evaluation);
    Ok(ModelEvaluation { model, evaluation, rows })
}

/// Coordinates, speeds (0 without speed columns) and accelerations (0 without acceleration
/// columns `<name>_acceleration` or `/jointset/<joint>/<name>/acceleration`) at `time`.
fn pose_from_table(model: &OsimModel, table: &Table, file: &Path, time: Option<f64>) -> Result<(f64, Vec<f64>, Vec<f64>, Vec<f64>)> {
    let traj = model.coordinate_trajectories(table).map_err(|e| Error::file(file, e))?;
    let times = &traj.time;
    let (first, last) = match (times.first(), times.last()) {
        (Some(a), Some(b)) => (*a, *b),
        _ => return Err(Error::file(file, "the pose file has no rows")),
    };
    let t = time.unwrap_or(first);
    if !(t >= first && t <= last) {
        return Err(Error::file(file, format!("time {t} is outside the file's time range [{first}, {last}]")));
    }
    // Rows i and i + 1 bracket t, with weight w on row i + 1 (times increase strictly).
    let i = times.partition_point(|&x| x <= t).saturating_sub(1).min(times.len() - 1);
    let (j, w) = if i + 1 < times.len() { (i + 1, (t - times[i]) / (times[i + 1] - times[i])) } else { (i, 0.0) };
    let at = |col: &[f64]| col[i] + w * (col[j] - col[i]);
    let q = traj.q.iter().map(|c| at(c)).collect();
    let qd = match &traj.qd {
        Some(qd) => qd.iter().map(|c| at(c)).collect(),
        None => vec![0.0; traj.q.len()],
    };
    let mut qdd = vec![];
    for c in &model.coordinates {
        let names = [format!("{}_acceleration", c.name), format!("/jointset/{}/{}/acceleration", c.joint, c.name)];
        if let Some(col) = names.iter().find_map(|n| table.column(n)) {
            let v = at(col);
            qdd.push(if table.in_degrees && c.motion_type == MotionType::Rotational { v.to_radians() } else { v });
        }
    }
    let qdd = match qdd.len() {
        0 => vec![0.0; traj.q.len()],
        n if n == traj.q.len() => qdd,
        n => return Err(Error::file(file, format!("acceleration columns for {n} of the {} coordinates", traj.q.len()))),
    };
    Ok((t, q, qd, qdd))
}

fn rows(model: &OsimModel, e: &Evaluation) -> Vec<EvalRow> {
    let coord = |c: usize| model.coordinate_names[c].clone();
    let mut rows = vec![];
    let mut push = |element, name: &str, quantity, about: String, value| rows.push(EvalRow { element, name: name.to_string(), quantity, about, value });
    push(Element::State, "", "time", String::new(), e.time);
    push(Element::State, "", "activation", String::new(), e.activation);
    for m in &e.muscles {
        let n = m.name.as_str();
        push(Element::Muscle, n, "length", String::new(), m.length);
        push(Element::Muscle, n, "lengthening_speed", String::new(), m.lengthening_speed);
        for (c, ma) in &m.moment_arms {
            push(Element::Muscle, n, "moment_arm", coord(*c), *ma);
        }
        let o = &m.output;
        push(Element::Muscle, n, "tendon_force", String::new(), o.tendon_force);
        push(Element::Muscle, n, "fiber_force", String::new(), o.fiber_force);
        push(Element::Muscle, n, "active_fiber_force", String::new(), o.active_fiber_force);
        // As OpenSim reports it: the elastic passive force plus the fibre damping (Millard).
        push(Element::Muscle, n, "passive_fiber_force", String::new(), o.passive_fiber_force + o.damping_fiber_force);
        push(Element::Muscle, n, "fiber_length", String::new(), o.fiber_length);
    }
    for c in 0..e.q.len() {
        let n = model.coordinate_names[c].as_str();
        push(Element::Coordinate, n, "value", String::new(), e.q[c]);
        push(Element::Coordinate, n, "speed", String::new(), e.qd[c]);
        push(Element::Coordinate, n, "acceleration", String::new(), e.qdd[c]);
        push(Element::Coordinate, n, "inverse_dynamics", String::new(), e.inverse_dynamics[c]);
        for f in &e.forces {
            push(Element::Coordinate, n, "force", f.name.clone(), f.generalized[c]);
        }
    }
    for (b, p) in e.body_positions.iter().enumerate() {
        for (axis, v) in ["x", "y", "z"].iter().zip(p) {
            push(Element::Body, &model.multibody.bodies[b].name, "position", axis.to_string(), *v);
        }
    }
    rows
}

/// A CSV field, quoted when it holds a comma, quote or line break.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The header line of the CSV.
pub const CSV_HEADER: &str = "element,name,quantity,about,value";

/// The rows as CSV text: [`CSV_HEADER`], then one line per row; values in the shortest form that
/// reads back to the same `f64` (-0 written as 0).
pub fn format_csv(rows: &[EvalRow]) -> String {
    let mut out = String::with_capacity(64 * rows.len());
    out.push_str(CSV_HEADER);
    out.push('\n');
    for r in rows {
        let _ = writeln!(out, "{},{},{},{},{:?}", r.element.as_str(), field(&r.name), r.quantity, field(&r.about), r.value + 0.0);
    }
    out
}
