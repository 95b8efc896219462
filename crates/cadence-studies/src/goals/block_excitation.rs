//! `[task.block_excitations]`: each muscle's excitation as one block per revolution, on from
//! an onset to an offset crank angle at a magnitude, as Neptune & Hull 1999 parameterised theirs
//! (onset, offset, magnitude per excitation group), smoothed so the problem stays
//! differentiable. The block is written by its centre `c` and half-width `w` on the crank circle:
//!
//! `e(theta) = e_min + (m - e_min) B(theta)`, `B = (1 + tanh(k (cos(theta - c) - cos w) / sin w)) / 2`,
//!
//! `B` is 1 within `w` of `c` and 0 elsewhere, with edges a few degrees wide (`k` the
//! steepness, per rad: near an edge the argument is `-k` times the angle past it, so an edge
//! spans about `2 / k` rad). It is periodic in the crank angle, so a
//! whole number of revolutions repeats it; onset `c - w` and offset `c + w` are reported in
//! degrees. The three numbers per muscle are parameters of the problem; the excitation stays a
//! control, held to its block by a penalty, `weight * mean over the motion of (e - e_block)^2`
//! per muscle (the excitation then follows its block to about 1e-3; summary.json gives each
//! muscle's largest deviation). Tying it by an equality at every point instead did not converge
//! (docs/cadence-study.md says what was tried).

use cadence_ocp::{Cost, CostKind};

use crate::formulation::VariableLayout;
use cadence_model::ad::VectorFn;
use cadence_model::model::Model;
use cadence_model::Real;
use cadence_ocp::{Problem, Term, Trajectory, VarRef, VarSpec};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::sync::Arc;

/// `[task.block_excitations]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BlockExcitations {
    /// Steepness `k` of the block's edges (1/rad; an edge spans about `2 / k` rad).
    pub steepness: f64,
    /// The narrowest and widest block (degrees of crank angle, onset to offset).
    pub duration_range_deg: [f64; 2],
    /// The least and greatest magnitude. A block at the excitations' own lower bound would have
    /// no onset or offset to speak of (they would not change the excitation), which leaves the
    /// problem singular in those directions.
    pub magnitude_range: [f64; 2],
    /// Weight of the penalty that holds each excitation to its block.
    pub weight: f64,
}

impl Default for BlockExcitations {
    fn default() -> Self {
        BlockExcitations { steepness: 10.0, duration_range_deg: [20.0, 340.0], magnitude_range: [0.05, 1.0], weight: 100.0 }
    }
}

/// One muscle's deviation from its block: `e - (e_min + (m - e_min) B(theta; c, w))`. Inputs
/// `e, theta, c, w, m`.
pub struct BlockExcitationBlock {
    pub steepness: f64,
    pub e_min: f64,
}

impl BlockExcitationBlock {
    fn window<T: Real>(&self, theta: T, c: T, w: T) -> T {
        // Divided by sin w, so an edge spans about 2 / k rad whatever the block's width.
        let z = ((theta - c).cos() - w.cos()) / w.sin() * T::cst(self.steepness);
        (T::cst(1.0) + z.tanh()) * T::cst(0.5)
    }

    /// The excitation the block gives at `theta`.
    pub fn excitation(&self, theta: f64, c: f64, w: f64, m: f64) -> f64 {
        self.e_min + (m - self.e_min) * self.window(theta, c, w)
    }
}

impl VectorFn for BlockExcitationBlock {
    fn n_in(&self) -> usize {
        5
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let (e, theta, c, w, m) = (x[0], x[1], x[2], x[3], x[4]);
        out[0] = e - (T::cst(self.e_min) + (m - T::cst(self.e_min)) * self.window(theta, c, w));
    }
}

/// The deviation squared: the penalty's integrand.
pub struct Squared(pub Arc<BlockExcitationBlock>);

impl VectorFn for Squared {
    fn n_in(&self) -> usize {
        5
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let mut r = [T::zero()];
        self.0.eval(x, p, &mut r);
        out[0] = r[0] * r[0];
    }
}

/// One driven muscle's parameters (indices into `problem.parameters`).
#[derive(Clone, Debug)]
pub struct DrivenMuscle {
    pub muscle: usize,
    pub centre: usize,
    pub half_width: usize,
    pub magnitude: usize,
}

/// What [`BlockExcitations::add_to`] added: the muscles driven and the block they share.
#[derive(Clone)]
pub struct BlockLayout {
    pub driven: Vec<DrivenMuscle>,
    pub block: Arc<BlockExcitationBlock>,
    /// The crank angle state.
    pub crank_state: usize,
}

/// A muscle's block as summary.json reports it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BlockSummary {
    /// Crank angle (deg) where the block turns on and off (the right pedal at top dead centre is 0),
    /// the onset within [0, 360).
    pub onset_deg: f64,
    pub offset_deg: f64,
    pub duration_deg: f64,
    pub magnitude: f64,
    /// The largest `|e - e_block|` over the solution's points.
    pub largest_deviation: f64,
}

impl BlockExcitations {
    pub fn validate(&self) -> Result<(), String> {
        crate::cycling::check_range("task.block_excitations.steepness", self.steepness, 1.0, 1000.0)?;
        crate::cycling::check_range("task.block_excitations.weight", self.weight, 1e-3, 1e8)?;
        let [a, b] = self.magnitude_range;
        if !(a > 0.0 && a < b && b <= 1.0) {
            return Err(format!("task.block_excitations.magnitude_range = [{a}, {b}]: expected 0 < least < greatest <= 1"));
        }
        let [lo, hi] = self.duration_range_deg;
        if !(lo > 0.0 && lo < hi && hi < 360.0) {
            return Err(format!("task.block_excitations.duration_range_deg = [{lo}, {hi}]: expected 0 < narrowest < widest < 360"));
        }
        Ok(())
    }

    /// Hold the excitation of every muscle in `driven` (model indices) to its block; returns what
    /// was added. `crank_state` is the crank angle's state.
    pub fn add_to(&self, problem: &mut Problem, model: &Model, vars: &VariableLayout, driven: &[usize], crank_state: usize) -> BlockLayout {
        let e_min = driven.iter().map(|&m| problem.controls[vars.e[m]].lower).fold(0.0, f64::max);
        let block = Arc::new(BlockExcitationBlock { steepness: self.steepness, e_min });
        let [lo, hi] = self.duration_range_deg.map(|d| d.to_radians() / 2.0);
        let mut out = vec![];
        for &m in driven {
            let name = &model.muscles[m].name;
            let e = &problem.controls[vars.e[m]];
            let (e_lo, e_hi) = (e.lower, e.upper);
            // The centre may go a revolution either way, so a block can move across 0 freely.
            let centre = problem.add_parameter(VarSpec::new(format!("{name}_block_centre"), -3.0 * PI, 5.0 * PI));
            let half_width = problem.add_parameter(VarSpec::new(format!("{name}_block_half_width"), lo, hi));
            let magnitude = problem.add_parameter(VarSpec::new(format!("{name}_block_magnitude"), self.magnitude_range[0].max(e_lo), self.magnitude_range[1].min(e_hi)));
            let inputs = vec![
                VarRef::Control(vars.e[m]),
                VarRef::State(crank_state),
                VarRef::Parameter(centre),
                VarRef::Parameter(half_width),
                VarRef::Parameter(magnitude),
            ];
            // The block brings the excitation down to e_min outside it, and the activation
            // follows exponentially: at a bound of e_min the activation would sit a hair above
            // it everywhere outside the block, where the barrier's gradient is huge. Activation
            // dynamics keep it above e_min anyway.
            let act = &mut problem.states[vars.a[m]];
            act.lower = act.lower.min(0.5 * e_min);
            problem.costs.push(Cost {
                term: Term::new(format!("block excitation {name}"), Arc::new(Squared(block.clone())), inputs),
                weight: self.weight,
                kind: CostKind::Mean,
            });
            out.push(DrivenMuscle { muscle: m, centre, half_width, magnitude });
        }
        BlockLayout { driven: out, block, crank_state }
    }
}

impl BlockLayout {
    /// Start each block where the guess's excitation is: its centre at the excitation-weighted
    /// mean crank angle, its magnitude the largest excitation, its half-width the share of the
    /// revolution above half of that; then the guess's excitations follow the blocks. A guess
    /// that already carries every parameter (a warm start from a block solution) is kept.
    pub fn fit_guess(&self, problem: &Problem, vars: &VariableLayout, guess: &mut Trajectory) {
        if guess.parameters.len() == problem.parameters.len() {
            return;
        }
        let mut params: Vec<f64> = problem.parameters.iter().map(|p| 0.5 * (p.lower + p.upper)).collect();
        for d in &self.driven {
            let e = vars.e[d.muscle];
            let (mut sx, mut sy, mut peak) = (0.0, 0.0, f64::NEG_INFINITY);
            for (s, u) in guess.states.iter().zip(&guess.controls) {
                let theta = s[self.crank_state];
                sx += u[e] * theta.cos();
                sy += u[e] * theta.sin();
                peak = peak.max(u[e]);
            }
            let above = guess.controls.iter().filter(|u| u[e] - self.block.e_min >= 0.5 * (peak - self.block.e_min)).count() as f64;
            let clamp = |i: usize, v: f64| v.clamp(problem.parameters[i].lower, problem.parameters[i].upper);
            params[d.centre] = clamp(d.centre, if sx == 0.0 && sy == 0.0 { PI } else { sy.atan2(sx) });
            params[d.half_width] = clamp(d.half_width, PI * above / guess.controls.len().max(1) as f64);
            params[d.magnitude] = clamp(d.magnitude, peak);
        }
        for (s, u) in guess.states.iter().zip(guess.controls.iter_mut()) {
            for d in &self.driven {
                u[vars.e[d.muscle]] = self.block.excitation(s[self.crank_state], params[d.centre], params[d.half_width], params[d.magnitude]);
            }
        }
        guess.parameters = params;
        guess.parameter_names = problem.parameters.iter().map(|p| p.name.clone()).collect();
    }

    /// Each driven muscle's block in a solution, by muscle name.
    pub fn summary(&self, model: &Model, vars: &VariableLayout, traj: &Trajectory) -> std::collections::BTreeMap<String, BlockSummary> {
        let parameters = &traj.parameters;
        self.driven
            .iter()
            .map(|d| {
                let (c, w) = (parameters[d.centre], parameters[d.half_width]);
                let largest_deviation = traj
                    .states
                    .iter()
                    .zip(&traj.controls)
                    .map(|(s, u)| (u[vars.e[d.muscle]] - self.block.excitation(s[self.crank_state], c, w, parameters[d.magnitude])).abs())
                    .fold(0.0, f64::max);
                let onset = (c - w).to_degrees().rem_euclid(360.0);
                let duration = 2.0 * w.to_degrees();
                let summary = BlockSummary { onset_deg: onset, offset_deg: (onset + duration).rem_euclid(360.0), duration_deg: duration, magnitude: parameters[d.magnitude], largest_deviation };
                (model.muscles[d.muscle].name.clone(), summary)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The window is 1 inside, 0 outside, 1/2 at the onset and offset, and repeats every
    /// revolution; the excitation runs from e_min to the magnitude.
    #[test]
    fn window_is_a_smooth_periodic_block() {
        let b = BlockExcitationBlock { steepness: 50.0, e_min: 0.01 };
        let (c, w, m) = (1.0, 0.5, 0.8);
        assert!((b.excitation(c, c, w, m) - m).abs() < 1e-6);
        assert!((b.excitation(c + PI, c, w, m) - 0.01).abs() < 1e-12);
        for edge in [c - w, c + w] {
            assert!((b.excitation(edge, c, w, m) - (0.01 + 0.79 * 0.5)).abs() < 1e-12);
        }
        for theta in [0.3, 1.2, 4.0] {
            assert!((b.excitation(theta, c, w, m) - b.excitation(theta + 2.0 * PI, c, w, m)).abs() < 1e-12);
        }
    }
}
