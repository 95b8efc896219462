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
}

impl InverseProblem {
    /// Outputs at the points of `traj` for which `keep(index)` holds (the mesh points).
    pub fn outputs(&self, traj: &Trajectory, keep: impl Fn(usize) -> bool) -> InverseOutputs {
        let model = &self.model;
        let mb = &model.multibody;
        let mut labels = vec!["time".to_string()];
        labels.extend(model.muscles.iter().map(|m| format!("{}_tendon_force", m.name)));
        labels.extend(self.actuators.iter().map(|a| format!("{}_generalized_force", a.name)));
        let mut rows = vec![];
        let mut max_err: f64 = 0.0;
        let na = self.actuators.len();
        let (mut peak, mut sumsq) = (vec![0.0f64; na], vec![0.0f64; na]);
        let mut n = 0usize;
        for (p, &t) in traj.time.iter().enumerate().filter(|(p, _)| keep(*p)) {
            let Ok(data) = self.prescribed.at(t) else { continue };
            let mut row = vec![t + self.initial_time];
            let mut applied = vec![0.0; data.required.len()];
            for (m, &(_, a)) in self.muscle_vars.iter().enumerate() {
                let mp = &data.muscles[m];
                let f = model.muscles[m].rigid(traj.states[p][a], mp.length, mp.lengthening_speed).tendon_force;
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
        InverseOutputs { labels, rows, actuators, max_equilibrium_error: max_err }
    }
}
