//! What an inverse solution means: per time, each muscle's tendon force and each actuator's
//! generalised force, and per actuator its peak and root-mean-square load (reserves large
//! against the muscles' moments say the muscles cannot produce the motion).

use super::InverseProblem;
use cadence_ocp::Trajectory;
use serde::Serialize;

/// One actuator's load over the solution.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ActuatorLoad {
    pub name: String,
    pub coordinate: String,
    pub reserve: bool,
    /// Largest `|F_opt u|` (N m or N).
    pub peak: f64,
    /// Root mean square of `F_opt u` over the mesh points.
    pub rms: f64,
}

/// One joint's reaction force over the solution (at the mesh points).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReactionSummary {
    pub joint: String,
    /// Largest and mean magnitude of the force on the child (N), and the largest in body
    /// weights.
    pub peak_force_n: f64,
    pub mean_force_n: f64,
    pub peak_force_bw: f64,
}

/// The outputs table and the actuator summary.
#[derive(Clone, Debug, PartialEq)]
pub struct InverseOutputs {
    pub labels: Vec<String>,
    /// Per mesh point: data time, then each muscle's tendon force (N), then each actuator's
    /// generalised force.
    pub rows: Vec<Vec<f64>>,
    pub actuators: Vec<ActuatorLoad>,
    /// Largest equilibrium error over the points of the trajectory (N m or N).
    pub max_equilibrium_error: f64,
    /// Per joint of `task.joint_reactions`.
    pub reactions: Vec<ReactionSummary>,
}

impl InverseProblem {
    /// Outputs at the points of `traj` for which `keep(index)` holds (the mesh points).
    pub fn outputs(&self, traj: &Trajectory, keep: impl Fn(usize) -> bool) -> InverseOutputs {
        let model = &self.model;
        let mb = &model.multibody;
        let mut labels = vec!["time".to_string()];
        labels.extend(model.muscles.iter().map(|m| format!("{}_tendon_force", m.name)));
        labels.extend(self.actuators.iter().map(|a| format!("{}_generalized_force", a.name)));
        let joints = self.reaction_joints();
        let frame = self.task.joint_reaction_frame.frame();
        for &j in &joints {
            let name = &mb.joints[j].name;
            for what in ["force", "moment"] {
                labels.extend(["x", "y", "z"].iter().map(|a| format!("{name}_reaction_{what}_{a}")));
            }
        }
        let mut force_mag: Vec<Vec<f64>> = vec![vec![]; joints.len()];
        let mut rows = vec![];
        let mut max_err: f64 = 0.0;
        let na = self.actuators.len();
        let (mut peak, mut sumsq) = (vec![0.0f64; na], vec![0.0f64; na]);
        let mut n = 0usize;
        for (p, &t) in traj.time.iter().enumerate().filter(|(p, _)| keep(*p)) {
            let Ok(data) = self.prescribed.at(t) else { continue };
            let mut row = vec![t + self.initial_time];
            let mut applied = vec![0.0; data.required.len()];
            let mut tensions = vec![];
            for (m, &(_, a)) in self.muscle_vars.iter().enumerate() {
                let mp = &data.muscles[m];
                let f = match self.tendon_vars[m] {
                    Some((ft, _)) => traj.states[p][ft] * model.muscles[m].max_isometric_force(),
                    None => model.muscles[m].rigid(traj.states[p][a], mp.length, mp.lengthening_speed).tendon_force,
                };
                tensions.push(f);
                row.push(f);
                for (r, arm) in mp.moment_arms.iter().enumerate() {
                    applied[r] += f * arm;
                }
            }
            for (k, a) in self.actuators.iter().enumerate() {
                let g = a.optimal_force * traj.controls[p][self.actuator_controls[k]];
                row.push(g);
                peak[k] = peak[k].max(g.abs());
                sumsq[k] += g * g;
                if let Some(r) = self.prescribed.rows.row_of[a.coordinate] {
                    applied[r] += g;
                }
            }
            for (x, q) in applied.iter().zip(&data.required) {
                max_err = max_err.max((x - q).abs());
            }
            if !joints.is_empty() {
                if let Ok((reactions, kin)) = self.prescribed.reactions_at(t, &tensions) {
                    for (k, &j) in joints.iter().enumerate() {
                        let (f, m) = reactions[j].map(|r| r.expressed_in(mb, &kin, j, frame)).map(|(f, m)| (f.0, m.0)).unwrap_or(([f64::NAN; 3], [f64::NAN; 3]));
                        row.extend(f);
                        row.extend(m);
                        force_mag[k].push((f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt());
                    }
                }
            }
            n += 1;
            rows.push(row);
        }
        let actuators = self
            .actuators
            .iter()
            .enumerate()
            .map(|(k, a)| ActuatorLoad {
                name: a.name.clone(),
                coordinate: mb.coordinates[a.coordinate].name.clone(),
                reserve: a.reserve,
                peak: peak[k],
                rms: (sumsq[k] / n.max(1) as f64).sqrt(),
            })
            .collect();
        let weight = model.total_mass() * model.multibody.gravity.iter().map(|g| g * g).sum::<f64>().sqrt();
        let reactions = joints
            .iter()
            .zip(&force_mag)
            .map(|(&j, f)| {
                let peak = f.iter().fold(0.0f64, |a, &b| a.max(b));
                ReactionSummary { joint: mb.joints[j].name.clone(), peak_force_n: peak, mean_force_n: f.iter().sum::<f64>() / f.len().max(1) as f64, peak_force_bw: peak / weight }
            })
            .collect();
        InverseOutputs { labels, rows, actuators, max_equilibrium_error: max_err, reactions }
    }

    /// The joints of `task.joint_reactions` (`"all"`: every joint), in model order.
    pub fn reaction_joints(&self) -> Vec<usize> {
        let mb = &self.model.multibody;
        let names = &self.task.joint_reactions;
        (0..mb.joints.len()).filter(|&j| names.iter().any(|n| n == "all" || *n == mb.joints[j].name)).collect()
    }
}
