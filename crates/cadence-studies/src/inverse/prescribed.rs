//! Prescribed motion: the coordinates from a table, splined, and everything that follows from
//! them at one instant without any unknown: inverse dynamics under gravity and the external
//! loads, each muscle's length, lengthening speed and moment arms.
//!
//! With the motion given, the only unknowns of an inverse problem are the muscle and actuator
//! controls and the activations, so all of this is computed once per collocation point, in
//! plain `f64`, before the solver starts.

use cadence_model::model::Model;
use cadence_model::multibody::{BodyLoad, Kinematics};
use cadence_model::spatial::Vec3;
use cadence_model::function::CubicSpline;
use cadence_osim::ExternalLoads;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// The coordinates of a model as functions of time.
pub struct PrescribedMotion {
    /// Per coordinate (model order): a spline of the table's column, or `None` for a coordinate
    /// the table does not have (held at its default value) or a dependent one (from its coupler).
    splines: Vec<Option<CubicSpline>>,
    defaults: Vec<f64>,
    /// Coordinates the table did not name (held at their default value).
    pub missing: Vec<String>,
    pub time_range: [f64; 2],
}

impl PrescribedMotion {
    /// From per-coordinate columns (`None` where the table has none) sampled at `time`.
    pub fn new(model: &Model, time: &[f64], columns: Vec<Option<Vec<f64>>>) -> Result<Self, String> {
        let mb = &model.multibody;
        let dependent: Vec<usize> = model.coordinate_couplers.iter().map(|c| c.dependent).collect();
        let mut splines = vec![];
        let mut missing = vec![];
        for (c, col) in columns.into_iter().enumerate() {
            if dependent.contains(&c) {
                splines.push(None);
                continue;
            }
            if mb.coordinates[c].locked {
                splines.push(None);
                continue;
            }
            match col {
                Some(y) => splines.push(Some(CubicSpline::natural(time, &y).map_err(|e| format!("coordinate '{}': {e}", mb.coordinates[c].name))?)),
                None => {
                    missing.push(mb.coordinates[c].name.clone());
                    splines.push(None);
                }
            }
        }
        let defaults = mb.coordinates.iter().map(|c| c.default_value).collect();
        Ok(PrescribedMotion { splines, defaults, missing, time_range: [time[0], *time.last().ok_or("the kinematics table has no rows")?] })
    }

    /// `(q, qd, qdd)` at `t`, dependent coordinates from their couplers.
    pub fn at(&self, model: &Model, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = self.splines.len();
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for c in 0..n {
            match &self.splines[c] {
                Some(s) => (q[c], qd[c], qdd[c]) = s.eval(t),
                None => q[c] = self.defaults[c],
            }
        }
        for k in &model.coordinate_couplers {
            let i = k.independent;
            let (f, df, ddf) = k.function.eval(q[i]);
            let s = k.scale_factor;
            q[k.dependent] = s * f;
            qd[k.dependent] = s * df * qd[i];
            qdd[k.dependent] = s * (ddf * qd[i] * qd[i] + df * qdd[i]);
        }
        (q, qd, qdd)
    }
}

/// One muscle at one instant.
#[derive(Clone, Debug)]
pub struct MusclePoint {
    pub length: f64,
    pub lengthening_speed: f64,
    /// Moment arm on each independent coordinate (row order of [`PointData::required`]).
    pub moment_arms: Vec<f64>,
    /// Rigid-tendon tension (N) at activation 0, and its increase to activation 1: the tension
    /// itself for DeGroote muscles (affine in activation), its chord otherwise.
    pub tension_at_zero: f64,
    pub tension_slope: f64,
    /// The tension as `tension[0] + tension[1] x` in the muscle's tension variable `x`: the
    /// activation for a rigid tendon (the line above), the normalised tendon force for a
    /// compliant one (`[0, F_max]`, exact).
    pub tension: [f64; 2],
}

/// Everything known at one instant.
#[derive(Clone, Debug)]
pub struct PointData {
    /// Generalised force the actuators and muscles must supply on each independent coordinate:
    /// inverse dynamics under gravity and the external loads, minus the passive force elements.
    pub required: Vec<f64>,
    pub muscles: Vec<MusclePoint>,
    /// Per joint of [`Prescribed::load_joints`], its reaction force as an affine function of
    /// the crossing muscles' activations ([`super::joint_load`]).
    pub reactions: Vec<super::joint_load::AffineReaction>,
}

/// The independent coordinates (the rows of the equilibrium), and the map from a model-order
/// generalised force to them: a dependent coordinate's force adds `df/dq` times itself to its
/// independent coordinate (virtual work through the coupler).
#[derive(Clone, Debug)]
pub struct Rows {
    pub coordinates: Vec<usize>,
    /// Model coordinate -> row, for independent coordinates.
    pub row_of: Vec<Option<usize>>,
}

impl Rows {
    pub fn new(model: &Model) -> Self {
        let n = model.multibody.nq();
        let dependent: Vec<usize> = model.coordinate_couplers.iter().map(|c| c.dependent).collect();
        // A locked coordinate's load is carried by the lock (a weld): it has no row.
        let coordinates: Vec<usize> = (0..n).filter(|c| !dependent.contains(c) && !model.multibody.coordinates[*c].locked).collect();
        let mut row_of = vec![None; n];
        for (r, &c) in coordinates.iter().enumerate() {
            row_of[c] = Some(r);
        }
        Rows { coordinates, row_of }
    }

    /// A model-order generalised force on the rows.
    pub fn project(&self, model: &Model, q: &[f64], tau: &[f64]) -> Vec<f64> {
        let mut out: Vec<f64> = self.coordinates.iter().map(|&c| tau[c]).collect();
        for k in &model.coordinate_couplers {
            let (_, df, _) = k.function.eval(q[k.independent]);
            if let Some(r) = self.row_of[k.independent] {
                out[r] += k.scale_factor * df * tau[k.dependent];
            }
        }
        out
    }
}

/// External loads resolved to the model's bodies.
pub struct AppliedLoads {
    pub loads: ExternalLoads,
    /// Per external force: (applied-to body, force frame body, point frame body).
    bodies: Vec<(usize, usize, usize)>,
}

impl AppliedLoads {
    pub fn new(model: &Model, loads: ExternalLoads) -> Result<Self, String> {
        let mb = &model.multibody;
        let body = |name: &str, f: &str, what: &str| -> Result<usize, String> {
            mb.body_index(name).ok_or_else(|| format!("{}: ExternalForce '{f}': {what} '{name}' is not a body of the model", loads.file.display()))
        };
        let mut bodies = vec![];
        for f in &loads.forces {
            bodies.push((
                body(&f.applied_to_body, &f.name, "applied_to_body")?,
                body(&f.force_expressed_in_body, &f.name, "force_expressed_in_body")?,
                body(&f.point_expressed_in_body, &f.name, "point_expressed_in_body")?,
            ));
        }
        Ok(AppliedLoads { loads, bodies })
    }

    /// The loads at `t` in ground, for inverse dynamics (`kin` gives the frames).
    fn body_loads(&self, kin: &cadence_model::multibody::Kinematics<f64>, t: f64) -> Result<Vec<BodyLoad<f64>>, String> {
        let values = self.loads.at(t)?;
        Ok(values
            .iter()
            .zip(&self.bodies)
            .map(|(v, &(body, force_frame, point_frame))| {
                let rot = |b: usize, x: [f64; 3]| kin.pose[b].rot.mul_vec(&Vec3(x));
                let point = match v.point {
                    Some(p) => kin.pose[point_frame].pos + rot(point_frame, p),
                    None => kin.pose[body].pos,
                };
                BodyLoad { body, point, force: rot(force_frame, v.force), torque: rot(force_frame, v.torque) }
            })
            .collect())
    }
}

/// [`PointData`] at any time, computed once per time and kept (every collocation point's terms
/// ask for the same instant).
pub struct Prescribed {
    pub model: Arc<Model>,
    pub motion: PrescribedMotion,
    pub loads: Option<AppliedLoads>,
    pub rows: Rows,
    /// Per muscle, the rows its path spans.
    pub spanned_rows: Vec<Vec<usize>>,
    /// Added to the block's time: the problem's time starts at 0, the data's at `initial_time`.
    pub time_offset: f64,
    /// Joints whose reaction the joint-load goal needs at every point, with their crossing
    /// muscles.
    pub load_joints: Vec<(usize, Vec<usize>)>,
    cache: Mutex<HashMap<u64, Arc<PointData>>>,
}

impl Prescribed {
    pub fn new(model: Arc<Model>, motion: PrescribedMotion, loads: Option<AppliedLoads>, time_offset: f64, load_joints: Vec<usize>) -> Self {
        let rows = Rows::new(&model);
        let mb = &model.multibody;
        let spanned_rows = model
            .muscles
            .iter()
            .map(|m| {
                let mut r: Vec<usize> = m
                    .path
                    .coordinates_spanned(mb)
                    .into_iter()
                    .filter_map(|c| {
                        // A dependent coordinate's moment arm lands on its independent one.
                        let c = model.coordinate_couplers.iter().find(|k| k.dependent == c).map_or(c, |k| k.independent);
                        rows.row_of[c]
                    })
                    .collect();
                r.sort_unstable();
                r.dedup();
                r
            })
            .collect();
        let load_joints = load_joints.into_iter().map(|j| (j, super::joint_load::crossing_muscles(&model, j))).collect();
        Prescribed { model, motion, loads, rows, spanned_rows, time_offset, load_joints, cache: Mutex::new(HashMap::new()) }
    }

    /// What is known at problem time `t` (data time `t + time_offset`).
    pub fn at(&self, t: f64) -> Result<Arc<PointData>, String> {
        let key = t.to_bits();
        if let Some(p) = self.cache.lock().expect("cache lock").get(&key) {
            return Ok(p.clone());
        }
        let p = Arc::new(self.compute(t + self.time_offset)?);
        self.cache.lock().expect("cache lock").insert(key, p.clone());
        Ok(p)
    }

    fn compute(&self, t: f64) -> Result<PointData, String> {
        let model = &self.model;
        let mb = &model.multibody;
        let (q, qd, qdd) = self.motion.at(model, t);
        let kin = mb.kinematics(&q, &qd, &qdd);
        let loads = match &self.loads {
            Some(l) => l.body_loads(&kin, t)?,
            None => vec![],
        };
        let mut tau = mb.inverse_dynamics_with(&kin, &loads, true);
        // Passive force elements: their generalised forces are part of what the motion needs,
        // their body loads part of what loads the joints.
        let mut passive_loads = loads.clone();
        for f in model.forces.iter().filter(|f| !f.is_actuator()) {
            let applied = f.apply(mb, &kin, &q, &qd, t, 0.0);
            let mut g = vec![0.0; q.len()];
            applied.add_generalized(mb, &kin, &mut g);
            tau.iter_mut().zip(&g).for_each(|(a, b)| *a -= b);
            passive_loads.extend(applied.loads);
        }
        let required = self.rows.project(model, &q, &tau);
        let muscles = model
            .muscles
            .iter()
            .map(|m| {
                // One resolution of the path (its wrapping) for both length and gradient.
                let path = m.path.at(mb, &kin, &q);
                let (l, grad) = (path.length(), path.length_gradient());
                let v: f64 = grad.iter().zip(&qd).map(|(g, v)| g * v).sum();
                let arms: Vec<f64> = grad.iter().map(|g| -g).collect();
                let f0 = m.rigid(0.0, l, v).tendon_force;
                let f1 = m.rigid(1.0, l, v).tendon_force;
                let tension = if m.compliant() { [0.0, m.max_isometric_force()] } else { [f0, f1 - f0] };
                MusclePoint { length: l, lengthening_speed: v, moment_arms: self.rows.project(model, &q, &arms), tension_at_zero: f0, tension_slope: f1 - f0, tension }
            })
            .collect::<Vec<MusclePoint>>();
        let reactions = self.affine_reactions(&kin, &q, &passive_loads, &muscles);
        Ok(PointData { required, muscles, reactions })
    }

    /// Every joint's reaction at problem time `t` with the muscles at `tensions` (N), and the
    /// kinematics (to express the reactions in a body's frame).
    pub fn reactions_at(&self, t: f64, tensions: &[f64]) -> Result<(Vec<Option<cadence_model::multibody::JointReaction<f64>>>, Kinematics<f64>), String> {
        let model = &self.model;
        let mb = &model.multibody;
        let t = t + self.time_offset;
        let (q, qd, qdd) = self.motion.at(model, t);
        let kin = mb.kinematics(&q, &qd, &qdd);
        let mut loads = match &self.loads {
            Some(l) => l.body_loads(&kin, t)?,
            None => vec![],
        };
        for f in model.forces.iter().filter(|f| !f.is_actuator()) {
            loads.extend(f.apply(mb, &kin, &q, &qd, t, 0.0).loads);
        }
        for (m, &tension) in model.muscles.iter().zip(tensions) {
            loads.extend(m.path.generalized_forces(mb, &kin, &q, tension).loads);
        }
        Ok((mb.joint_reactions(&kin, &loads), kin))
    }

    /// The load joints' reaction forces as `c + sum g_m x_m` in the muscles' tension variables
    /// (see [`super::joint_load`]).
    fn affine_reactions(&self, kin: &Kinematics<f64>, q: &[f64], external: &[BodyLoad<f64>], paths: &[MusclePoint]) -> Vec<super::joint_load::AffineReaction> {
        if self.load_joints.is_empty() {
            return vec![];
        }
        let model = &self.model;
        let mb = &model.multibody;
        let motion = mb.joint_wrenches(kin, external, true);
        let v = |x: Vec3<f64>| x.0;
        self.load_joints
            .iter()
            .map(|(j, muscles)| {
                let mut c = motion[*j].map(|(f, _)| v(f)).unwrap_or([0.0; 3]);
                let mut g = vec![];
                for &m in muscles {
                    let [f0, slope] = paths[m].tension;
                    let unit = model.muscles[m].path.generalized_forces(mb, kin, q, 1.0).loads;
                    let d = mb.load_wrenches(kin, &unit)[*j].map(|(f, _)| v(f)).unwrap_or([0.0; 3]);
                    for k in 0..3 {
                        c[k] += f0 * d[k];
                    }
                    g.push([slope * d[0], slope * d[1], slope * d[2]]);
                }
                super::joint_load::AffineReaction { c, g }
            })
            .collect()
    }
}
