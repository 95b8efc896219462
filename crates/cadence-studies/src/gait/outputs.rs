//! What a gait solution means: per time, each foot's ground reaction force, the centre of mass,
//! the joint moments (the generalised force muscles and actuators supply); over the motion, the
//! average speed, stride length and time, step asymmetries, the symmetry error; and the half
//! stride mirrored into a full one.

use super::blocks::{body_weight, center_of_mass, foot_force};
use super::{mirror_name, GaitProblem, Stride};
use crate::goals::metabolics::{body_mass, muscle_output, MetabolicSeries, MetabolicsSummary};
use cadence_ocp::Trajectory;
use serde::Serialize;

/// One foot's ground reaction force over the full stride (a half stride mirrored).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FootSummary {
    pub foot: String,
    pub peak_vertical_force_n: f64,
    pub peak_vertical_force_bw: f64,
    /// Fraction of the full stride's points with a vertical force above 5 % of body weight.
    pub contact_fraction: f64,
}

/// Numbers of a gait solution.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GaitNumbers {
    pub duration_s: f64,
    /// Centre-of-mass displacement along ground x over the duration.
    pub average_speed_m_s: f64,
    /// Forward coordinate's displacement over the duration.
    pub forward_coordinate_speed_m_s: f64,
    pub stride_length_m: f64,
    pub stride_time_s: f64,
    /// Largest `|end - start|` of the symmetry (or periodicity) rows.
    pub max_symmetry_error: f64,
    pub worst_symmetry_row: String,
    pub feet: Vec<FootSummary>,
    /// Over the full stride (mirrored for a half stride): step time and length of each foot
    /// (from the other foot's strike to its own, strike = vertical force rising through 5 %
    /// body weight), and `(right - left) / mean` of each; `None` without a strike of each foot.
    pub steps: Option<Steps>,
    /// With `[task.metabolics]`: the rate's averages over the motion (the scheme's quadrature).
    pub metabolics: Option<MetabolicsSummary>,
    /// Mean metabolic rate per kg over the centre of mass's average speed: J/(kg m).
    pub cost_of_transport_j_per_kg_m: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Steps {
    pub step_time_s: [f64; 2],
    pub step_length_m: [f64; 2],
    pub step_width_m: [f64; 2],
    pub step_time_asymmetry: f64,
    pub step_length_asymmetry: f64,
    pub step_width_asymmetry: f64,
}

/// The outputs table and the numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct GaitOutputs {
    pub labels: Vec<String>,
    /// Per mesh point: time, each foot's force (x, y, z), centre of mass x and its velocity,
    /// each coordinate's joint moment.
    pub rows: Vec<Vec<f64>>,
    pub numbers: GaitNumbers,
    /// The full stride (a half stride mirrored, or the full stride itself).
    pub full_stride: Trajectory,
    /// Per full-stride point: each foot's force (x, y, z), feet in [`GaitProblem::feet`] order.
    pub full_stride_grf: Vec<Vec<f64>>,
}

impl GaitProblem {
    /// q, qd at one row of `traj`.
    fn q_qd(&self, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
        (self.vars.q.iter().map(|&i| x[i]).collect(), self.vars.qd.iter().map(|&i| x[i]).collect())
    }

    /// Each foot's force (feet in order, 3 values each) at a kinematics with velocities.
    fn grf(&self, kin: &cadence_model::multibody::Kinematics<f64>) -> Vec<f64> {
        self.feet.iter().flat_map(|f| foot_force(&self.model, kin, &f.contacts).values()).collect()
    }

    /// [`Self::grf`] at one row of a trajectory.
    fn grf_at(&self, x: &[f64]) -> Vec<f64> {
        let (q, qd) = self.q_qd(x);
        self.grf(&self.model.multibody.kinematics(&q, &qd, &vec![0.0; q.len()]))
    }

    /// The half stride mirrored: the second half is the first with right and left swapped and
    /// the forward coordinate moved on by the half stride's displacement.
    pub fn full_stride(&self, traj: &Trajectory) -> Trajectory {
        if self.task.stride == Stride::Full || traj.time.is_empty() {
            return traj.clone();
        }
        let n = traj.time.len();
        let d = self.duration(traj);
        let fwd = self.vars.q[self.forward];
        let shift = traj.states[n - 1][fwd] - traj.states[0][fwd];
        let smap: Vec<usize> = traj.state_names.iter().map(|s| traj.state_names.iter().position(|t| *t == mirror_name(s)).unwrap_or(0)).collect();
        let cmap: Vec<usize> = traj.control_names.iter().map(|s| traj.control_names.iter().position(|t| *t == mirror_name(s)).unwrap_or(0)).collect();
        let mut out = traj.clone();
        for k in 1..n {
            out.time.push(d + traj.time[k]);
            let mut x: Vec<f64> = smap.iter().map(|&j| traj.states[k][j]).collect();
            x[fwd] = traj.states[k][fwd] + shift;
            out.states.push(x);
            out.controls.push(cmap.iter().map(|&j| traj.controls[k][j]).collect());
        }
        out
    }

    /// Outputs at the points of `traj` for which `keep(index)` holds (the mesh points); averages
    /// over every point with `scheme`'s quadrature.
    pub fn outputs(&self, traj: &Trajectory, scheme: cadence_ocp::Scheme, keep: impl Fn(usize) -> bool) -> GaitOutputs {
        let model = &self.model;
        let mb = &model.multibody;
        let nq = mb.nq();
        let mut labels = vec!["time".to_string()];
        for f in &self.feet {
            labels.extend(["x", "y", "z"].iter().map(|a| format!("grf_{}_{a}", f.name)));
        }
        labels.extend(["com_x".to_string(), "com_velocity_x".to_string()]);
        labels.extend(mb.coordinates.iter().map(|c| format!("{}_moment", c.name)));
        let mut metabolic = self.metabolics.as_ref().map(|r| MetabolicSeries::new(r, body_mass(model, None)));
        if let Some(m) = &metabolic {
            labels.extend(m.labels(model));
        }
        let t0 = self.task.initial_time;
        let mut rows = vec![];
        for (p, (x, u)) in traj.states.iter().zip(&traj.controls).enumerate() {
            // Every point's metabolic rate (for the averages); the rows only at kept points.
            if !keep(p) && metabolic.is_none() {
                continue;
            }
            let (q, qd) = self.q_qd(x);
            let qdd: Vec<f64> = self.vars.qdd.iter().map(|&i| u[i]).collect();
            let kin = mb.kinematics(&q, &qd, &qdd);
            let metabolic_row = metabolic.as_mut().map(|m| {
                let states: Vec<_> = model.muscles.iter().enumerate().map(|(i, muscle)| muscle_output(model, &self.vars, i, x, u, &muscle.path.at(mb, &kin, &q), &qd)).collect();
                m.push(model, &self.vars, &states, u)
            });
            if !keep(p) {
                continue;
            }
            let mut row = vec![traj.time[p] + t0];
            row.extend(self.grf(&kin));
            let (c, v) = center_of_mass(mb, &kin);
            row.extend([c.x(), v.x()]);
            // Joint moments: what inverse dynamics needs beyond the passive and contact forces.
            let mut tau = mb.inverse_dynamics_with(&kin, &[], true);
            let mut passive = vec![0.0; nq];
            for f in model.forces.iter().filter(|f| !f.is_actuator()) {
                f.apply(mb, &kin, &q, &qd, traj.time[p] + t0, 0.0).add_generalized(mb, &kin, &mut passive);
            }
            for c in 0..nq {
                tau[c] -= passive[c];
            }
            row.extend(tau);
            row.extend(metabolic_row.unwrap_or_default());
            rows.push(row);
        }
        let full_stride = self.full_stride(traj);
        let full_stride_grf: Vec<Vec<f64>> = full_stride.states.iter().map(|x| self.grf_at(x)).collect();
        let mut numbers = self.numbers(traj, &full_stride, &full_stride_grf);
        numbers.metabolics = metabolic.map(|m| m.summary(model, scheme, None));
        numbers.cost_of_transport_j_per_kg_m = numbers.metabolics.as_ref().map(|m| m.average_total_w_per_kg / numbers.average_speed_m_s);
        GaitOutputs { labels, rows, numbers, full_stride, full_stride_grf }
    }

    fn numbers(&self, traj: &Trajectory, full: &Trajectory, full_grf: &[Vec<f64>]) -> GaitNumbers {
        let mb = &self.model.multibody;
        let n = traj.time.len();
        let d = self.duration(traj);
        let com_at = |x: &[f64]| {
            let (q, qd) = self.q_qd(x);
            center_of_mass(mb, &mb.kinematics(&q, &qd, &vec![0.0; q.len()])).0.x()
        };
        let fwd = self.vars.q[self.forward];
        let displacement = traj.states[n - 1][fwd] - traj.states[0][fwd];
        let (mut worst, mut worst_row) = (0.0, self.symmetry_rows.first().cloned().unwrap_or_default());
        for e in self.problem.endpoints.iter().filter(|e| self.symmetry_rows.contains(&e.name)) {
            let mut v = 0.0;
            for &(end, var, coef) in &e.terms {
                let row = match end {
                    cadence_ocp::Endpoint::First => 0,
                    cadence_ocp::Endpoint::Last => n - 1,
                };
                v += coef * match var {
                    cadence_ocp::VarRef::State(i) => traj.states[row][i],
                    cadence_ocp::VarRef::Control(i) => traj.controls[row][i],
                    _ => 0.0,
                };
            }
            if v.abs() > worst {
                worst = v.abs();
                worst_row = e.name.clone();
            }
        }
        let bw = body_weight(&self.model);
        let feet = self
            .feet
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let fy: Vec<f64> = full_grf.iter().map(|r| r[3 * i + 1]).collect();
                let peak = fy.iter().cloned().fold(0.0, f64::max);
                FootSummary {
                    foot: f.name.clone(),
                    peak_vertical_force_n: peak,
                    peak_vertical_force_bw: peak / bw,
                    contact_fraction: fy.iter().filter(|&&v| v > 0.05 * bw).count() as f64 / fy.len().max(1) as f64,
                }
            })
            .collect();
        let (stride_length_m, stride_time_s) = match self.task.stride {
            Stride::Half => (2.0 * displacement, 2.0 * d),
            Stride::Full => (displacement, d),
        };
        GaitNumbers {
            duration_s: d,
            average_speed_m_s: (com_at(&traj.states[n - 1]) - com_at(&traj.states[0])) / d,
            forward_coordinate_speed_m_s: displacement / d,
            stride_length_m,
            stride_time_s,
            max_symmetry_error: worst,
            worst_symmetry_row: worst_row,
            feet,
            steps: self.steps(full, full_grf, bw),
            metabolics: None,
            cost_of_transport_j_per_kg_m: None,
        }
    }

    /// Step times, lengths and widths over the full stride, from each foot's strike.
    fn steps(&self, full: &Trajectory, grf: &[Vec<f64>], bw: f64) -> Option<Steps> {
        if self.feet.len() != 2 || full.time.len() < 3 {
            return None;
        }
        let mb = &self.model.multibody;
        let threshold = 0.05 * bw;
        // First strike of each foot: vertical force rising through the threshold.
        let strike = |i: usize| -> Option<usize> { (1..full.time.len()).find(|&k| grf[k - 1][3 * i + 1] <= threshold && grf[k][3 * i + 1] > threshold) };
        let (a, b) = (strike(0)?, strike(1)?);
        let stride = full.time[full.time.len() - 1] - full.time[0];
        // Foot position at a strike: the mean of its spheres' centres.
        let foot_position = |i: usize, k: usize| -> [f64; 3] {
            let (q, qd) = self.q_qd(&full.states[k]);
            let kin = mb.kinematics(&q, &qd, &vec![0.0; q.len()]);
            let mut p = [0.0; 3];
            let contacts = &self.feet[i].contacts;
            for &c in contacts {
                if let cadence_model::force::ForceElement::SmoothSphereHalfSpaceForce(s) = &self.model.forces[c] {
                    let v = mb.point_position(&kin, s.geometry.sphere_body, &cadence_model::spatial::Vec3::cst(s.geometry.sphere_location)).values();
                    for j in 0..3 {
                        p[j] += v[j] / contacts.len() as f64;
                    }
                }
            }
            p
        };
        // Step of foot i: from the other foot's strike to its own (within the stride).
        let gap = |from: usize, to: usize| (full.time[to] - full.time[from]).rem_euclid(stride);
        let step_time_s = [gap(b, a), gap(a, b)];
        let (pa, pb) = ([foot_position(0, a), foot_position(1, a)], [foot_position(0, b), foot_position(1, b)]);
        let step_length_m = [pa[0][0] - pa[1][0], pb[1][0] - pb[0][0]];
        let step_width_m = [(pa[0][2] - pa[1][2]).abs(), (pb[1][2] - pb[0][2]).abs()];
        let asym = |v: [f64; 2]| {
            let m = 0.5 * (v[0] + v[1]);
            if m.abs() > 1e-12 { (v[0] - v[1]) / m } else { 0.0 }
        };
        Some(Steps {
            step_time_s,
            step_length_m,
            step_width_m,
            step_time_asymmetry: asym(step_time_s),
            step_length_asymmetry: asym(step_length_m),
            step_width_asymmetry: asym(step_width_m),
        })
    }
}

/// Another solution to draw beside this one in report.html (`[report] overlay_states`,
/// `overlay_grf`): per model coordinate its values over time, per foot its fore-aft and
/// vertical ground reaction force.
#[derive(Clone, Debug, PartialEq)]
pub struct GaitOverlay {
    pub label: String,
    pub states_time: Vec<f64>,
    /// Per model coordinate (`None` where the file has none).
    pub coordinates: Vec<Option<Vec<f64>>>,
    pub grf_time: Vec<f64>,
    /// Per foot of [`GaitProblem::feet`]: `[x, y]` (`None` where the file has none).
    pub grf: Vec<Option<[Vec<f64>; 2]>>,
}

impl GaitProblem {
    /// Read an overlay: coordinates by name or `/jointset/<joint>/<name>/value` (degrees
    /// converted), forces from `ground_force_<foot>_vx` / `_vy` columns.
    pub fn read_overlay(&self, label: &str, states: Option<&std::path::Path>, grf: Option<&std::path::Path>) -> Result<GaitOverlay, String> {
        let mut o = GaitOverlay { label: label.to_string(), states_time: vec![], coordinates: vec![], grf_time: vec![], grf: vec![] };
        if let Some(p) = states {
            let table = cadence_osim::read_storage(p).map_err(|e| format!("report.overlay_states: {e}"))?;
            o.coordinates = crate::inverse::kinematics_columns(self.osim.as_ref(), &table, &self.model);
            if o.coordinates.iter().all(|c| c.is_none()) {
                return Err(format!("report.overlay_states: {} has no column for any coordinate of the model", p.display()));
            }
            o.states_time = table.time;
        }
        if let Some(p) = grf {
            let table = cadence_osim::read_storage(p).map_err(|e| format!("report.overlay_grf: {e}"))?;
            o.grf = self.feet.iter().map(|f| Some([table.column(&format!("ground_force_{}_vx", f.name))?.to_vec(), table.column(&format!("ground_force_{}_vy", f.name))?.to_vec()])).collect();
            if o.grf.iter().all(|g| g.is_none()) {
                let names: Vec<String> = self.feet.iter().map(|f| format!("ground_force_{}_vx", f.name)).collect();
                return Err(format!("report.overlay_grf: {} has none of the columns {}", p.display(), names.join(", ")));
            }
            o.grf_time = table.time;
        }
        Ok(o)
    }
}
