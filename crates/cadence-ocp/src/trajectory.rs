//! Trajectories: what a solve returns and what seeds the next one.

use serde::{Deserialize, Serialize};

/// States and controls at a sequence of times, plus static parameters.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    pub time: Vec<f64>,
    /// Per time, one value per state.
    pub states: Vec<Vec<f64>>,
    /// Per time, one value per control.
    pub controls: Vec<Vec<f64>>,
    pub parameters: Vec<f64>,
    pub state_names: Vec<String>,
    pub control_names: Vec<String>,
    pub parameter_names: Vec<String>,
}

impl Trajectory {
    /// A trajectory of `problem`'s states and controls (named as the problem names them), with
    /// no parameters.
    pub fn for_problem(problem: &crate::Problem, time: Vec<f64>, states: Vec<Vec<f64>>, controls: Vec<Vec<f64>>) -> Self {
        Trajectory {
            time,
            states,
            controls,
            parameters: vec![],
            state_names: problem.states.iter().map(|s| s.name.clone()).collect(),
            control_names: problem.controls.iter().map(|s| s.name.clone()).collect(),
            parameter_names: vec![],
        }
    }

    /// States and controls at `t`, linearly interpolated; held constant outside the time range.
    pub fn interpolate(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        let n = self.time.len();
        if n == 0 {
            return (vec![f64::NAN; self.state_names.len()], vec![f64::NAN; self.control_names.len()]);
        }
        if n == 1 || t <= self.time[0] {
            return (self.states[0].clone(), self.controls[0].clone());
        }
        if t >= self.time[n - 1] {
            return (self.states[n - 1].clone(), self.controls[n - 1].clone());
        }
        let i = self.time.partition_point(|&v| v <= t) - 1;
        let s = (t - self.time[i]) / (self.time[i + 1] - self.time[i]);
        let lerp = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x + s * (y - x)).collect::<Vec<f64>>();
        (lerp(&self.states[i], &self.states[i + 1]), lerp(&self.controls[i], &self.controls[i + 1]))
    }

    pub fn state(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.state_names.iter().position(|s| s == name)?;
        Some(self.states.iter().map(|row| row[i]).collect())
    }

    pub fn control(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.control_names.iter().position(|s| s == name)?;
        Some(self.controls.iter().map(|row| row[i]).collect())
    }
}
