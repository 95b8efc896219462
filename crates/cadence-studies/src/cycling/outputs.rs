//! The outputs of a cycling solve, per point (`outputs.csv`) and averaged: crank angle,
//! cadence, crank power, the built-in rider's pedal forces and angles, every tracked output with
//! its reference mean and SD, every coordinate, every muscle's tendon force; with
//! `[task.metabolics]` the metabolic rate in total (W, W/kg) and per muscle, and its averages
//! with the gross efficiency.

use super::CyclingProblem;
use crate::formulation::VariableLayout;
use super::muscle_quantities::MuscleQuantities;
use crate::goals::average_power::CrankPowerBlock;
use crate::goals::metabolics::{body_mass, muscle_output, MetabolicSeries, MetabolicsSummary};
use cadence_model::ad;
use cadence_model::force::ForceElement;
use cadence_model::model::Model;
use cadence_model::multibody::Motion;
use cadence_model::path::ResolvedPath;
use cadence_ocp::{Scheme, Trajectory, VarRef};
use serde::Serialize;
use std::f64::consts::PI;

/// Values along a trajectory, one row per point (first column time), and their averages.
#[derive(Clone, Debug, Default)]
pub struct CyclingOutputs {
    pub labels: Vec<String>,
    pub rows: Vec<Vec<f64>>,
    /// Per tracking goal, its fit over the mesh points.
    pub fits: Vec<TrackingFit>,
    /// Time averages with the scheme's quadrature.
    pub average_power_w: f64,
    pub average_cadence_rpm: f64,
    /// What the solution does that deserves a look (passive structures far beyond their range).
    pub warnings: Vec<String>,
    /// Averages of the metabolic rate, with `[task.metabolics]`.
    pub metabolics: Option<MetabolicsSummary>,
    /// Neptune & Hull's activation, force, stress and endurance measures per muscle and summed.
    pub muscle_quantities: MuscleQuantities,
    /// Each block-driven muscle's onset, offset and magnitude (empty without
    /// `[task.block_excitations]`).
    pub block_excitations: std::collections::BTreeMap<String, crate::goals::block_excitation::BlockSummary>,
}

/// Passive fibre force above this many times the maximal isometric force is warned about: the
/// solution then leans on passive structures beyond any physiological range.
pub const PASSIVE_FORCE_WARNING: f64 = 1.0;

/// How well one tracked output follows its reference over the mesh points.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct TrackingFit {
    pub output: String,
    /// Sum of `((y - mean) / sd)^2`.
    pub sum_of_squares: f64,
    pub points: usize,
    /// Points where `|y - mean| > sd`.
    pub points_outside_one_sd: usize,
}

/// Tendon force (N) of muscle `m` at one point's states, from whichever tendon state the layout
/// gives it (fibre length, normalised tendon force, or none for a rigid tendon).
pub(crate) fn tendon_force(model: &Model, vars: &VariableLayout, m: usize, s: &[f64], path: &ResolvedPath<f64>, qd: &[f64]) -> f64 {
    let muscle = &model.muscles[m];
    let (l, v) = (path.length(), path.lengthening_speed(qd));
    let a = s[vars.a[m]];
    if let Some(lm) = vars.fiber_length.get(m).copied().flatten() {
        muscle.fiber_length_explicit(a, l, v, s[lm]).tendon_force
    } else if let Some(ft) = vars.ft.get(m).copied().flatten() {
        s[ft] * muscle.max_isometric_force()
    } else {
        muscle.rigid(a, l, v).tendon_force
    }
}

impl CyclingProblem {
    /// Outputs at the trajectory's points. Averages use `scheme`'s quadrature (the one the solve
    /// used, so a constrained average reads back as its target); the tracking fits count the
    /// points `is_mesh` accepts (Hermite-Simpson midpoints carry no tracking term).
    pub fn outputs(&self, traj: &Trajectory, scheme: Scheme, is_mesh: impl Fn(usize) -> bool) -> CyclingOutputs {
        let model = &self.model;
        let mb = &model.multibody;
        let nq = mb.nq();
        let crank = self.crank;
        let mut labels: Vec<String> = ["time", "crank_angle_deg", "cadence_rpm", "crank_power_w"].iter().map(|s| s.to_string()).collect();
        if self.rider.is_some() {
            for s in ["r", "l"] {
                labels.extend([format!("pedal_force_x_{s}_N"), format!("pedal_force_y_{s}_N"), format!("pedal_angle_{s}_deg")]);
            }
        }
        for t in &self.tracked {
            let o = &t.goal.output;
            labels.extend([o.clone(), format!("{o}:reference_mean"), format!("{o}:reference_sd")]);
        }
        for (_, coord) in mb.coordinates.iter().enumerate().filter(|(c, _)| *c != crank) {
            labels.push(match coord.motion {
                Motion::Rotation => format!("{}_deg", coord.name),
                Motion::Translation => format!("{}_m", coord.name),
            });
        }
        for m in &model.muscles {
            labels.push(format!("{}_tendon_force_N", m.name));
        }
        let body_mass = body_mass(model, self.rider.as_ref());
        let mut metabolic = self.metabolics.as_ref().map(|r| MetabolicSeries::new(r, body_mass));
        if let Some(m) = &metabolic {
            labels.extend(m.labels(model));
        }
        let (power_block, power_inputs) = CrankPowerBlock::new(model, &self.vars, crank);
        let mut fits: Vec<TrackingFit> = self.tracked.iter().map(|t| TrackingFit { output: t.goal.output.clone(), ..Default::default() }).collect();
        let mut rows = vec![];
        let mut power = vec![];
        // Per muscle: the largest passive fibre force and the crank angle where it occurs.
        let mut passive_peak: Vec<(f64, f64)> = vec![(0.0, 0.0); model.muscles.len()];
        // Per muscle: activation and muscle force at every point.
        let mut activation: Vec<Vec<f64>> = vec![vec![]; model.muscles.len()];
        let mut muscle_force: Vec<Vec<f64>> = vec![vec![]; model.muscles.len()];
        for (k, &time) in traj.time.iter().enumerate() {
            let s = &traj.states[k];
            let u = &traj.controls[k];
            let read = |r: &VarRef| match *r {
                VarRef::State(i) => s[i],
                VarRef::Control(i) => u[i],
                _ => f64::NAN,
            };
            let q: Vec<f64> = self.vars.q.iter().map(|&i| s[i]).collect();
            let qd: Vec<f64> = self.vars.qd.iter().map(|&i| s[i]).collect();
            let x: Vec<f64> = power_inputs.iter().map(read).collect();
            let mut p = [0.0];
            ad::values(&power_block, &x, &[], &mut p);
            power.push(p[0]);
            let kin = mb.kinematics(&q, &qd, &vec![0.0; nq]);
            let mut row = vec![time, q[crank].to_degrees(), qd[crank] * 60.0 / (2.0 * PI), p[0]];
            if let Some(layout) = &self.rider {
                for side in 0..2 {
                    // Force of the foot on the pedal: opposite to the constraint (or spring)
                    // force on the foot.
                    let on_foot: [f64; 2] = match self.vars.lambda.get(side) {
                        Some(v) => [u[v[0]] * self.vars.lambda_scale, u[v[1]] * self.vars.lambda_scale],
                        None => model
                            .forces
                            .iter()
                            .find_map(|f| match f {
                                ForceElement::PointToPointSpring(sp) if sp.body1 == layout.calcn[side] => {
                                    let (f, _, _) = sp.force_on_body1(mb, &kin);
                                    Some([f.x(), f.y()])
                                }
                                _ => None,
                            })
                            .unwrap_or([0.0, 0.0]),
                    };
                    let rot = kin.pose[layout.calcn[side]].rot;
                    row.extend([-on_foot[0], -on_foot[1], rot.0[1][0].atan2(rot.0[0][0]).to_degrees()]);
                }
            }
            for (t, fit) in self.tracked.iter().zip(&mut fits) {
                let x: Vec<f64> = t.inputs.iter().map(read).collect();
                let y = t.block.value(&x);
                let reference = (t.reference)(time);
                let (mean, sd) = (reference[0], reference[1]);
                row.extend([y, mean, sd]);
                if is_mesh(k) {
                    fit.sum_of_squares += ((y - mean) / sd).powi(2);
                    fit.points += 1;
                    if (y - mean).abs() > sd {
                        fit.points_outside_one_sd += 1;
                    }
                }
            }
            for (c, coord) in mb.coordinates.iter().enumerate().filter(|(c, _)| *c != crank) {
                row.push(match coord.motion {
                    Motion::Rotation => q[c].to_degrees(),
                    Motion::Translation => q[c],
                });
            }
            let mut states = vec![];
            for (m, muscle) in model.muscles.iter().enumerate() {
                let path = muscle.path.at(mb, &kin, &q);
                let force = tendon_force(model, &self.vars, m, s, &path, &qd);
                row.push(force);
                muscle_force[m].push(force);
                activation[m].push(s[self.vars.a[m]]);
                let out = muscle_output(model, &self.vars, m, s, u, &path, &qd);
                if out.passive_fiber_force > passive_peak[m].0 {
                    passive_peak[m] = (out.passive_fiber_force, q[crank].to_degrees());
                }
                states.push(out);
            }
            if let Some(m) = &mut metabolic {
                row.extend(m.push(model, &self.vars, &states, u));
            }
            rows.push(row);
        }
        let average_power_w = scheme.time_average(&power);
        // Cadence as a crank sensor averages it: the time average of the crank speed.
        let speed: Vec<f64> = traj.states.iter().map(|s| s[self.vars.qd[crank]]).collect();
        let average_cadence_rpm = scheme.time_average(&speed) * 60.0 / (2.0 * PI);
        let mut warnings = vec![];
        for (muscle, &(peak, angle)) in model.muscles.iter().zip(&passive_peak) {
            let f0 = muscle.max_isometric_force();
            if peak > PASSIVE_FORCE_WARNING * f0 {
                warnings.push(format!(
                    "{}: passive fibre force reaches {peak:.0} N ({:.1} x its maximal isometric force {f0:.0} N) at crank angle {angle:.0} deg: the solution leans on passive structures beyond their physiological range",
                    muscle.name,
                    peak / f0
                ));
            }
        }
        let metabolics = metabolic.map(|m| m.summary(model, scheme, Some(average_power_w)));
        let duration = match (traj.time.first(), traj.time.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        };
        let per_muscle: Vec<(String, Vec<f64>, Vec<f64>, f64)> = model
            .muscles
            .iter()
            .enumerate()
            .map(|(m, muscle)| (muscle.name.clone(), std::mem::take(&mut activation[m]), std::mem::take(&mut muscle_force[m]), muscle.max_isometric_force()))
            .collect();
        let muscle_quantities = MuscleQuantities::new(&per_muscle, scheme, duration);
        let block_excitations = self.blocks.as_ref().map(|b| b.summary(model, &self.vars, traj)).unwrap_or_default();
        CyclingOutputs { labels, rows, fits, average_power_w, average_cadence_rpm, warnings, metabolics, muscle_quantities, block_excitations }
    }
}
