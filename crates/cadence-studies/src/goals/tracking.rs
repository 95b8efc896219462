//! Tracking goals: a model output follows a reference series (mean and standard deviation per
//! point), penalised as `((y - mean) / sd)^2`.
//!
//! References are general tables: a CSV file with a header row, or an OpenSim `.sto`/`.mot`
//! file, with one column for the abscissa (time in seconds or crank angle in degrees) and one
//! each for the mean and the SD. Crank-angle references are placed in time through the task's
//! cadence (angle = 360 * revolutions * t / duration), which is exact for an isokinetic crank.

use cadence_model::ad::VectorFn;
use cadence_model::model::Model;
use cadence_model::spatial::Vec3;
use cadence_model::Real;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What the reference's first column measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Abscissa {
    TimeS,
    CrankAngleDeg,
}

/// One tracking goal as a study file gives it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackingGoal {
    /// `pedal_force_x_r`, `pedal_force_y_r`, `pedal_angle_r` (and `_l`), or any state name
    /// (for example `knee_angle_r`, in radians).
    pub output: String,
    /// CSV or .sto file (relative paths: from the study file's folder).
    pub reference: PathBuf,
    pub x_column: String,
    pub mean_column: String,
    /// Column of standard deviations; without one, `sd` is used at every point.
    #[serde(default)]
    pub sd_column: Option<String>,
    /// Constant standard deviation (the error's unit) when there is no `sd_column`.
    #[serde(default)]
    pub sd: Option<f64>,
    #[serde(default = "default_abscissa")]
    pub x: Abscissa,
    /// The reference value used is `scale * mean + offset` (units, sign conventions, offsets).
    #[serde(default = "one")]
    pub scale: f64,
    #[serde(default)]
    pub offset: f64,
    /// Shift of the reference along its abscissa (for example half a cycle for the other leg).
    #[serde(default)]
    pub shift: f64,
    #[serde(default = "one")]
    pub weight: f64,
    /// How the squared errors are averaged: over time with the scheme's quadrature (`time`), or
    /// as a plain mean over the mesh points (`mesh-points`, as Park et al. 2022 do).
    #[serde(default)]
    pub average: TrackingAverage,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TrackingAverage {
    #[default]
    Time,
    MeshPoints,
    /// The time integral (no division by the duration), as Moco's tracking goals.
    Integral,
}

fn one() -> f64 {
    1.0
}
fn default_abscissa() -> Abscissa {
    Abscissa::TimeS
}

/// Where a reference's standard deviations come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sd<'a> {
    Column(&'a str),
    /// The same SD at every point (for example 1, to track in the output's own units).
    Constant(f64),
}

/// A loaded reference: abscissa, mean and SD, sorted by abscissa.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSeries {
    pub x: Vec<f64>,
    pub mean: Vec<f64>,
    pub sd: Vec<f64>,
    /// An OpenSim storage file's `inDegrees` (its angles in degrees or radians); `None` for CSV,
    /// whose values are taken in the output's own units.
    pub in_degrees: Option<bool>,
}

/// The angle unit of a tracked output, to read references whose header says theirs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AngleUnit {
    Degrees,
    Radians,
}

impl ReferenceSeries {
    /// Read the columns from a CSV (header row, comma-separated) or OpenSim storage file.
    pub fn load(path: &Path, x: &str, mean: &str, sd: Sd) -> Result<Self, String> {
        let (sd, constant) = match sd {
            Sd::Column(c) => (c, None),
            Sd::Constant(v) => (mean, Some(v)),
        };
        let mut r = Self::load_columns(path, x, mean, sd)?;
        if let Some(v) = constant {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("sd = {v} must be a positive number"));
            }
            r.sd.iter_mut().for_each(|s| *s = v);
        }
        Ok(r)
    }

    fn load_columns(path: &Path, x: &str, mean: &str, sd: &str) -> Result<Self, String> {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        let mut in_degrees = None;
        let cols: Vec<Vec<f64>> = if ext == "sto" || ext == "mot" {
            let t = cadence_osim::read_storage(path).map_err(|e| e.to_string())?;
            in_degrees = Some(t.in_degrees);
            [x, mean, sd]
                .iter()
                .map(|c| {
                    if *c == t.time_label {
                        Ok(t.time.clone())
                    } else {
                        t.column(c).map(|v| v.to_vec()).ok_or_else(|| format!("{}: no column '{c}'", path.display()))
                    }
                })
                .collect::<Result<_, String>>()?
        } else {
            let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
            let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
            let (_, header) = lines.next().ok_or_else(|| format!("{}: the file is empty", path.display()))?;
            let labels: Vec<&str> = header.split(',').map(|s| s.trim()).collect();
            for (j, l) in labels.iter().enumerate() {
                if let Some(k) = labels[..j].iter().position(|p| p == l) {
                    return Err(format!("{}, line 1: column name '{l}' appears twice (columns {} and {}): names must be unique", path.display(), k + 1, j + 1));
                }
            }
            let idx: Vec<usize> = [x, mean, sd]
                .iter()
                .map(|c| {
                    labels.iter().position(|l| l == c).ok_or_else(|| {
                        format!("{}: no column '{c}' in the header (found: {})", path.display(), labels.join(", "))
                    })
                })
                .collect::<Result<_, String>>()?;
            let mut cols = vec![vec![]; 3];
            for (n, line) in lines {
                let fields: Vec<&str> = line.split(',').map(|s| s.trim()).collect();
                if fields.len() != labels.len() {
                    return Err(format!("{}, line {}: expected {} fields (one per header column), found {}", path.display(), n + 1, labels.len(), fields.len()));
                }
                for (k, &i) in idx.iter().enumerate() {
                    let f = fields[i];
                    let v: f64 = f.parse().map_err(|_| format!("{}, line {}: '{f}' is not a number", path.display(), n + 1))?;
                    cols[k].push(v);
                }
            }
            cols
        };
        let (xs, m, s) = (cols[0].clone(), cols[1].clone(), cols[2].clone());
        if xs.len() < 2 {
            return Err(format!("{}: a reference needs at least 2 rows, found {}", path.display(), xs.len()));
        }
        if let Some(i) = (1..xs.len()).find(|&i| !(xs[i] > xs[i - 1])) {
            return Err(format!("{}: column '{x}' must increase strictly (row {} is {} after {})", path.display(), i + 1, xs[i], xs[i - 1]));
        }
        if sd != mean {
            if let Some(i) = s.iter().position(|v| !(*v > 0.0 && v.is_finite())) {
                return Err(format!("{}: column '{sd}' must be positive, row {} is {}", path.display(), i + 1, s[i]));
            }
        }
        if let Some(i) = m.iter().position(|v| !v.is_finite()) {
            return Err(format!("{}: column '{mean}' row {} is not finite", path.display(), i + 1));
        }
        Ok(ReferenceSeries { x: xs, mean: m, sd: s, in_degrees })
    }

    /// Mean and SD at `x`, linearly interpolated; `period` wraps the abscissa (crank angle).
    pub fn at(&self, x: f64, period: Option<f64>) -> (f64, f64) {
        let mut x = x;
        if let Some(p) = period {
            let x0 = self.x[0];
            x = x0 + (x - x0).rem_euclid(p);
        }
        let n = self.x.len();
        let x = x.clamp(self.x[0], self.x[n - 1]);
        let i = self.x.partition_point(|&v| v <= x).clamp(1, n - 1) - 1;
        let s = (x - self.x[i]) / (self.x[i + 1] - self.x[i]);
        (self.mean[i] + s * (self.mean[i + 1] - self.mean[i]), self.sd[i] + s * (self.sd[i + 1] - self.sd[i]))
    }
}

/// How a tracked output is computed from the block's inputs.
#[derive(Clone, Debug)]
pub enum OutputKind {
    /// The input itself (a state), times `factor` (unit conversion).
    Input { factor: f64 },
    /// Pedal force along ground x (`component` 0) or y (1) from a constraint multiplier:
    /// `sign * multiplier * lambda_scale` (the multiplier is the force on the constraint's first
    /// body; `sign = -1` turns it into the force on the second).
    PedalForce { component: usize, lambda_scale: f64, sign: f64 },
    /// Force of a point-to-point spring on its first body (OpenSim's record values 0 and 1),
    /// ground x (`component` 0) or y (1); the inputs are the coordinates in `coords`.
    SpringForce { element: usize, component: usize, coords: Vec<usize> },
    /// Angle of the vector from the origin of body `from` to the origin of body `to`,
    /// counterclockwise from ground +x in the x-y plane, times `factor`.
    SegmentAngle { from: usize, to: usize, coords: Vec<usize>, factor: f64 },
    /// Angle of the body's x axis from ground +x in the sagittal plane, times `factor`; the
    /// inputs are the coordinates in `coords`.
    BodyAngle { body: usize, coords: Vec<usize>, factor: f64 },
}

/// `((y - mean) / sd)^2` with `[t, mean, sd]` as parameters.
pub struct TrackingBlock {
    pub model: Arc<Model>,
    pub kind: OutputKind,
}

impl TrackingBlock {
    fn output<T: Real>(&self, x: &[T]) -> T {
        match &self.kind {
            OutputKind::Input { factor } => x[0] * *factor,
            OutputKind::PedalForce { lambda_scale, sign, .. } => x[0] * (*lambda_scale * *sign),
            OutputKind::SpringForce { element, component, coords } => {
                let mb = &self.model.multibody;
                let q = scatter_coords(mb.nq(), coords, x);
                let zero = vec![T::zero(); mb.nq()];
                let cadence_model::force::ForceElement::PointToPointSpring(sp) = &self.model.forces[*element] else {
                    return T::cst(f64::NAN);
                };
                let mask = mb.body_mask(&[sp.body1, sp.body2]);
                let k = mb.kinematics_masked(&q, &zero, &zero, Some(&mask));
                let f = sp.force_on_body1(mb, &k).0;
                if *component == 0 {
                    f.x()
                } else {
                    f.y()
                }
            }
            OutputKind::SegmentAngle { from, to, coords, factor } => {
                let mb = &self.model.multibody;
                let q = scatter_coords(mb.nq(), coords, x);
                let zero = vec![T::zero(); mb.nq()];
                let mask = mb.body_mask(&[*from, *to]);
                let k = mb.kinematics_masked(&q, &zero, &zero, Some(&mask));
                let v = k.pose[*to].pos - k.pose[*from].pos;
                v.y().atan2(v.x()) * *factor
            }
            OutputKind::BodyAngle { body, coords, factor } => {
                let mb = &self.model.multibody;
                let q = scatter_coords(mb.nq(), coords, x);
                let zero = vec![T::zero(); mb.nq()];
                let mask = mb.body_mask(&[*body]);
                let k = mb.kinematics_masked(&q, &zero, &zero, Some(&mask));
                let ex = k.pose[*body].rot.mul_vec(&Vec3::cst([1.0, 0.0, 0.0]));
                ex.y().atan2(ex.x()) * *factor
            }
        }
    }

    pub fn n_inputs(&self) -> usize {
        match &self.kind {
            OutputKind::BodyAngle { coords, .. } | OutputKind::SpringForce { coords, .. } | OutputKind::SegmentAngle { coords, .. } => coords.len(),
            _ => 1,
        }
    }

    /// The output's value at `x` (the block's inputs), for reports.
    pub fn value(&self, x: &[f64]) -> f64 {
        self.output(x)
    }
}

/// Full coordinate vector with the inputs at `coords` and zero elsewhere.
fn scatter_coords<T: Real>(nq: usize, coords: &[usize], x: &[T]) -> Vec<T> {
    let mut q = vec![T::zero(); nq];
    for (j, &c) in coords.iter().enumerate() {
        q[c] = x[j];
    }
    q
}

impl VectorFn for TrackingBlock {
    fn n_in(&self) -> usize {
        self.n_inputs()
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let e = (self.output(x) - p[1]) / p[2];
        out[0] = e * e;
    }
}

/// The cost of one tracking goal: `weight * average of ((y - ref) / sd)^2`, the reference
/// placed in time (crank-angle references through `360 * revolutions * t / duration`). `key`
/// names the goal in messages.
pub fn tracking_cost(
    g: &TrackingGoal,
    key: &str,
    model: &Arc<Model>,
    kind: OutputKind,
    inputs: Vec<cadence_ocp::VarRef>,
    angle: Option<AngleUnit>,
    duration: f64,
    revolutions: f64,
) -> Result<cadence_ocp::Cost, String> {
    let sd = match (&g.sd_column, g.sd) {
        (Some(c), None) => Sd::Column(c.as_str()),
        (None, Some(v)) => Sd::Constant(v),
        _ => return Err(format!("{key}: give either sd_column or sd")),
    };
    let mut reference = ReferenceSeries::load(&g.reference, &g.x_column, &g.mean_column, sd).map_err(|e| format!("{key}.reference: {e}"))?;
    // An OpenSim file says whether its angles are in degrees: read them in the output's unit
    // (a constant `sd` is already in it).
    let factor = match (reference.in_degrees, angle) {
        (Some(true), Some(AngleUnit::Radians)) => std::f64::consts::PI / 180.0,
        (Some(false), Some(AngleUnit::Degrees)) => 180.0 / std::f64::consts::PI,
        _ => 1.0,
    };
    if factor != 1.0 {
        reference.mean.iter_mut().for_each(|v| *v *= factor);
        if g.sd.is_none() {
            reference.sd.iter_mut().for_each(|v| *v *= factor);
        }
    }
    if g.x == Abscissa::CrankAngleDeg {
        // A crank-angle reference is one revolution, repeated: a longer span is not that.
        let span = reference.x[reference.x.len() - 1] - reference.x[0];
        if span > 360.0 {
            return Err(format!(
                "{key}.reference: {}: column '{}' spans {span} deg of crank angle: a crank-angle reference covers one revolution (at most 360 deg), which repeats",
                g.reference.display(),
                g.x_column
            ));
        }
    }
    let block = Arc::new(TrackingBlock { model: model.clone(), kind });
    let (scale, offset, shift, abscissa) = (g.scale, g.offset, g.shift, g.x);
    let params: cadence_ocp::ParamFn = Arc::new(move |t: f64| {
        let (x, period) = match abscissa {
            Abscissa::TimeS => (t + shift, None),
            Abscissa::CrankAngleDeg => (360.0 * revolutions * t / duration + shift, Some(360.0)),
        };
        let (m, sd) = reference.at(x, period);
        vec![scale * m + offset, scale.abs() * sd]
    });
    Ok(cadence_ocp::Cost {
        term: cadence_ocp::Term::new(format!("tracking {}", g.output), block, inputs).with_params(params),
        weight: g.weight,
        kind: match g.average {
            TrackingAverage::Time => cadence_ocp::CostKind::Mean,
            TrackingAverage::MeshPoints => cadence_ocp::CostKind::MeshMean,
            TrackingAverage::Integral => cadence_ocp::CostKind::Integral,
        },
    })
}

impl TrackingGoal {
    /// Range checks; `key` (e.g. `task.tracking[0]`) names the goal in messages.
    pub fn validate(&self, key: &str) -> Result<(), String> {
        for (what, v) in [("weight", self.weight), ("scale", self.scale), ("offset", self.offset), ("shift", self.shift)] {
            if !v.is_finite() || (what == "weight" && v < 0.0) || (what == "scale" && v == 0.0) {
                let expected = match what {
                    "weight" => " >= 0",
                    "scale" => " other than 0",
                    _ => "",
                };
                return Err(format!("{key}.{what} = {v} is out of range: expected a finite number{expected}"));
            }
        }
        match (&self.sd_column, self.sd) {
            (Some(_), None) | (None, Some(_)) => Ok(()),
            _ => Err(format!("{key}: give either sd_column or sd")),
        }
    }
}
