//! `[task.muscle_criterion]`: one of Neptune & Hull 1999's neuromuscular quantities, summed over
//! the muscles, as the goal, so a study can be re-optimised with it as its criterion (as their
//! verification did): the integrated activation `sum_m integral a_m dt` (iACT), the mean stress
//! `sum_m mean(F_m / PCSA_m)` or the mean endurance `sum_m mean((F_m / PCSA_m)^2)`, with
//! `PCSA = F_max / 0.8 MPa` and `F` the tendon force, exactly as
//! [`crate::cycling::muscle_quantities`] reports them, so the goal's value is the reported sum
//! times the weight.

use super::effort::EffortIntegral;
use crate::cycling::muscle_quantities::SPECIFIC_TENSION_MPA;
use crate::formulation::blocks::muscle::{path_length_and_speed, TendonState};
use crate::formulation::VariableLayout;
use cadence_model::ad::VectorFn;
use cadence_model::model::Model;
use cadence_model::Real;
use cadence_ocp::blocks::Identity;
use cadence_ocp::{Cost, Problem, Term, VarRef};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Which of the quantities is minimised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MuscleCriterionKind {
    /// `sum_m integral a_m dt` (s): Neptune & Hull's summed iACT over the motion.
    IntegratedActivation,
    /// `sum_m mean(0.8 F_m / F_max,m)` (MPa).
    MeanStress,
    /// `sum_m mean((0.8 F_m / F_max,m)^2)` (MPa^2; Crowninshield & Brand 1981's endurance).
    MeanEndurance,
}

impl MuscleCriterionKind {
    /// The quadrature the quantity is defined with: an integral for iACT, a time average for
    /// the means.
    fn natural_integral(self) -> EffortIntegral {
        match self {
            MuscleCriterionKind::IntegratedActivation => EffortIntegral::Scheme,
            MuscleCriterionKind::MeanStress | MuscleCriterionKind::MeanEndurance => EffortIntegral::Mean,
        }
    }
}

/// `[task.muscle_criterion]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuscleCriterionGoal {
    pub quantity: MuscleCriterionKind,
    #[serde(default = "one")]
    pub weight: f64,
    /// Unset: the quantity's own (`"scheme"`, the integral, for iACT; `"mean"` for the means).
    /// `"mean"` on iACT minimises the summed mean activation instead (the per-second form, for
    /// a free cadence); `"scheme"` on a mean its integral.
    #[serde(default)]
    pub integral: Option<EffortIntegral>,
}

fn one() -> f64 {
    1.0
}

/// One muscle's stress `0.8 F / F_max` (MPa), or its square with `squared`. Inputs by tendon:
/// rigid `q, qdot` of the spanned coordinates and `a`; compliant (normalised tendon-force
/// state) `f_t` alone; fibre-length state `q` and `l_M`.
pub struct MuscleStressBlock {
    pub model: Arc<Model>,
    pub muscle: usize,
    pub mask: Vec<bool>,
    pub coords: Vec<usize>,
    pub tendon: TendonState,
    pub squared: bool,
}

impl VectorFn for MuscleStressBlock {
    fn n_in(&self) -> usize {
        let n = self.coords.len();
        match self.tendon {
            TendonState::Rigid => 2 * n + 1,
            TendonState::Compliant => 1,
            TendonState::FiberLength => n + 1,
        }
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let n = self.coords.len();
        let mb = &self.model.multibody;
        let m = &self.model.muscles[self.muscle];
        let normalised_force = match self.tendon {
            TendonState::Compliant => x[0],
            TendonState::Rigid => {
                let (l, v) = path_length_and_speed(mb, m, &self.mask, &self.coords, &x[..n], &x[n..2 * n]);
                m.rigid(x[2 * n], l, v).tendon_force / T::cst(m.max_isometric_force())
            }
            TendonState::FiberLength => {
                // The tension depends on the lengths only: the speed computed from the
                // coordinates passed as speeds is not used, activation is a placeholder.
                let (l, _) = path_length_and_speed(mb, m, &self.mask, &self.coords, &x[..n], &x[..n]);
                m.fiber_length_explicit(T::cst(1.0), l, T::zero(), x[n]).tendon_force / T::cst(m.max_isometric_force())
            }
        };
        let stress = normalised_force * T::cst(SPECIFIC_TENSION_MPA);
        out[0] = if self.squared { stress * stress } else { stress };
    }
}

impl MuscleCriterionGoal {
    pub fn validate(&self) -> Result<(), String> {
        crate::cycling::check_range("task.muscle_criterion.weight", self.weight, 0.0, 1e6)
    }

    /// What is minimised, for the run's task line.
    pub fn describe(&self) -> String {
        let integral = self.integral.unwrap_or(self.quantity.natural_integral());
        let what = match self.quantity {
            MuscleCriterionKind::IntegratedActivation => "activation",
            MuscleCriterionKind::MeanStress => "stress F / PCSA",
            MuscleCriterionKind::MeanEndurance => "endurance (F / PCSA)^2",
        };
        let how = match integral {
            EffortIntegral::Mean => "time average",
            EffortIntegral::Scheme | EffortIntegral::MeshTrapezoid => "integral",
        };
        format!("{how} of the summed muscle {what}")
    }

    /// One cost term per muscle, named `<quantity> <muscle>`. A zero weight adds nothing.
    pub fn add_to(&self, problem: &mut Problem, model: &Arc<Model>, vars: &VariableLayout) -> Result<(), String> {
        if self.weight == 0.0 {
            return Ok(());
        }
        if model.muscles.is_empty() {
            return Err("task.muscle_criterion: the model has no muscles".into());
        }
        let kind = self.integral.unwrap_or(self.quantity.natural_integral()).cost_kind();
        let mb = &model.multibody;
        for (i, m) in model.muscles.iter().enumerate() {
            let (label, block, inputs): (&str, Arc<dyn cadence_ocp::Block>, Vec<VarRef>) = match self.quantity {
                MuscleCriterionKind::IntegratedActivation => ("iACT", Arc::new(Identity(1)), vec![VarRef::State(vars.a[i])]),
                MuscleCriterionKind::MeanStress | MuscleCriterionKind::MeanEndurance => {
                    let coords = m.path.coordinates_spanned(mb);
                    let q = coords.iter().map(|&c| VarRef::State(vars.q[c]));
                    let (tendon, inputs): (TendonState, Vec<VarRef>) = if let Some(f) = vars.ft.get(i).copied().flatten() {
                        (TendonState::Compliant, vec![VarRef::State(f)])
                    } else if let Some(lm) = vars.fiber_length.get(i).copied().flatten() {
                        (TendonState::FiberLength, q.chain([VarRef::State(lm)]).collect())
                    } else {
                        let qd = coords.iter().map(|&c| VarRef::State(vars.qd[c]));
                        (TendonState::Rigid, q.chain(qd).chain([VarRef::State(vars.a[i])]).collect())
                    };
                    let squared = self.quantity == MuscleCriterionKind::MeanEndurance;
                    let block = MuscleStressBlock { model: model.clone(), muscle: i, mask: mb.body_mask(&m.path.bodies()), coords, tendon, squared };
                    (if squared { "endurance" } else { "stress" }, Arc::new(block), inputs)
                }
            };
            problem.costs.push(Cost { term: Term::new(format!("{label} {}", m.name), block, inputs), weight: self.weight, kind });
        }
        Ok(())
    }
}
