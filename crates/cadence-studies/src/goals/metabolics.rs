//! Metabolic rate: which model a study reports (`[task.metabolics]`), the probe it resolves to
//! on the study's model, and the per-point rates that `outputs.csv` and `summary.json` carry;
//! and the goal `[task.metabolic]`, which minimises the smoothed Bhargava 2004 rate.
//!
//! The probe is the model file's own (`probe = "<name>"`), or one of Cadence's models
//! (Umberger 2010, Bhargava 2004, smoothed Bhargava 2004) over every muscle with OpenSim's
//! defaults, slow-twitch fractions taken from the file's first probe where it names the muscle
//! and otherwise from [`SLOW_TWITCH`] by muscle name.

use crate::formulation::blocks::muscle::{path_length_and_speed, TendonState};
use crate::formulation::VariableLayout;
use cadence_model::ad::VectorFn;
use cadence_model::Real;
use cadence_ocp::{Cost, Problem, Term, VarRef};
use std::sync::Arc;
use cadence_model::metabolics::{
    Bhargava2004, Bhargava2004Smoothed, EnergyRate, MetabolicInput, MetabolicModel, MetabolicMuscle, Metabolics, Umberger2010,
};
use cadence_model::model::Model;
use cadence_model::muscle::MuscleOutput;
use cadence_model::path::ResolvedPath;
use serde::{Deserialize, Serialize};

/// Slow-twitch fibre fractions by muscle group, from Umberger, Gerritsen & Martin 2003 (Table
/// 1; human data of Johnson et al. 1973), as OpenSim's gait10dof18musc metabolics model
/// (subject01_metabolics.osim) has them. Matched by the start of the muscle's name: the
/// built-in rider's names and Park's (semimem, bfsh, glmax, psoas, recfem, vaslat, gasmed,
/// soleus, tibant).
pub const SLOW_TWITCH: [(&[&str], f64); 9] = [
    (&["hamstrings", "semimem", "semiten", "bflh", "bifemlh"], 0.49),
    (&["bifemsh", "bfsh"], 0.53),
    (&["glut_max", "glmax"], 0.55),
    (&["iliopsoas", "psoas", "iliacus"], 0.50),
    (&["rect_fem", "recfem"], 0.39),
    (&["vasti", "vaslat", "vasmed", "vasint"], 0.50),
    (&["gastroc", "gasmed", "gaslat"], 0.54),
    (&["soleus"], 0.80),
    (&["tib_ant", "tibant"], 0.70),
];

/// Which model `[task.metabolics]` computes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MetabolicsKind {
    /// OpenSim's `Umberger2010MuscleMetabolicsProbe` with its defaults.
    #[default]
    Umberger2010,
    /// OpenSim's `Bhargava2004MuscleMetabolicsProbe` with its defaults.
    Bhargava2004,
    /// OpenSim's `Bhargava2004SmoothedMuscleMetabolics`, tanh smoothing on.
    Bhargava2004Smoothed,
}

/// `[task.metabolics]`: report metabolic rate per muscle and in total.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetabolicsSpec {
    /// The model file's probe of this name (its model, settings and muscles); `model` must
    /// then be left out.
    pub probe: Option<String>,
    pub model: Option<MetabolicsKind>,
    /// Add the whole-body basal rate (1.2 W/kg * body mass for OpenSim's defaults). Unset: the
    /// probe's own setting (OpenSim's default, on, for `model`).
    pub basal_rate: Option<bool>,
}

/// A probe as `[task.metabolics]` resolved it, with where its parameters came from.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedMetabolics {
    pub probe: Metabolics,
    /// Where the per-muscle parameters came from, for summary.json.
    pub parameters: String,
    /// Muscles given OpenSim's default slow-twitch fraction, as a warning (empty if none).
    pub warnings: Vec<String>,
}

impl MetabolicsSpec {
    /// A task's optional `[task.metabolics]` resolved on `model`, its warnings added to
    /// `warnings`.
    pub fn resolve_task(spec: Option<&MetabolicsSpec>, model: &Model, warnings: &mut Vec<String>) -> Result<Option<ResolvedMetabolics>, String> {
        let Some(spec) = spec else { return Ok(None) };
        let r = spec.resolve(model)?;
        warnings.extend(r.warnings.iter().cloned());
        Ok(Some(r))
    }

    /// The probe this spec names on `model`, where its parameters came from, and the warnings
    /// (muscles given the default slow-twitch fraction).
    pub fn resolve(&self, model: &Model) -> Result<ResolvedMetabolics, String> {
        let mut warnings = vec![];
        let parameters;
        let mut probe = match (&self.probe, self.model) {
            (Some(_), Some(_)) => return Err("task.metabolics: give probe (the model file's) or model (Cadence's), not both".into()),
            (Some(name), None) => {
                parameters = format!("the model file's probe '{name}'");
                model.metabolics.iter().find(|p| &p.name == name).cloned().ok_or_else(|| {
                let names: Vec<&str> = model.metabolics.iter().map(|p| p.name.as_str()).collect();
                if names.is_empty() {
                    format!("task.metabolics.probe = \"{name}\": the model has no metabolics probe (use task.metabolics.model)")
                } else {
                    format!("task.metabolics.probe = \"{name}\": the model has no probe of that name (it has {})", names.join(", "))
                }
                })?
            }
            (None, kind) => {
                let kind = kind.unwrap_or_default();
                let (mut defaulted, mut n_file, mut n_table) = (vec![], 0, 0);
                let muscles = (0..model.muscles.len())
                    .map(|m| {
                        let name = &model.muscles[m].name;
                        let from_file =
                            model.metabolics.first().and_then(|p| p.muscles.iter().find(|e| e.muscle == m)).map(|e| e.ratio_slow_twitch_fibers);
                        let from_table = SLOW_TWITCH.iter().find(|(prefixes, _)| prefixes.iter().any(|p| name.starts_with(p))).map(|(_, r)| *r);
                        let ratio = match (from_file, from_table) {
                            (Some(r), _) => {
                                n_file += 1;
                                r
                            }
                            (None, Some(r)) => {
                                n_table += 1;
                                r
                            }
                            (None, None) => {
                                defaulted.push(name.clone());
                                0.5
                            }
                        };
                        MetabolicMuscle::new(m, ratio)
                    })
                    .collect();
                parameters = format!(
                    "slow-twitch fractions: {n_file} from the model file's probe, {n_table} from Umberger et al. 2003 by muscle name, {} OpenSim's default 0.5; muscle masses from max isometric force and optimal fibre length with specific tension 0.25 MPa and density 1059.7 kg/m^3",
                    defaulted.len()
                );
                if !defaulted.is_empty() {
                    warnings.push(format!(
                        "task.metabolics: no slow-twitch fraction known for {}: OpenSim's default 0.5 is used",
                        defaulted.join(", ")
                    ));
                }
                let model = match kind {
                    MetabolicsKind::Umberger2010 => MetabolicModel::Umberger2010(Umberger2010::default()),
                    MetabolicsKind::Bhargava2004 => MetabolicModel::Bhargava2004(Bhargava2004::default()),
                    MetabolicsKind::Bhargava2004Smoothed => MetabolicModel::Bhargava2004Smoothed(Bhargava2004Smoothed::smoothed()),
                };
                Metabolics { name: kind_name(kind).into(), model, muscles }
            }
        };
        if let Some(on) = self.basal_rate {
            set_basal_rate(&mut probe.model, on);
        }
        if probe.muscles.is_empty() {
            return Err(format!("task.metabolics: probe '{}' has no muscle of the model", probe.name));
        }
        probe.validate(&model.muscles)?;
        Ok(ResolvedMetabolics { probe, parameters, warnings })
    }
}

fn kind_name(kind: MetabolicsKind) -> &'static str {
    match kind {
        MetabolicsKind::Umberger2010 => "umberger2010",
        MetabolicsKind::Bhargava2004 => "bhargava2004",
        MetabolicsKind::Bhargava2004Smoothed => "bhargava2004-smoothed",
    }
}

/// Switch the basal rate on or off (the smoothed model's is always on in OpenSim; off here
/// means a zero basal coefficient).
fn set_basal_rate(model: &mut MetabolicModel, on: bool) {
    match model {
        MetabolicModel::Umberger2010(u) => u.basal_rate_on = on,
        MetabolicModel::Bhargava2004(b) => b.basal_rate_on = on,
        MetabolicModel::Bhargava2004Smoothed(b) => {
            if !on {
                b.basal_coefficient = 0.0;
            }
        }
    }
}

/// The whole-body mass the basal rate and rates per kg use: the built-in rider's `mass_kg`
/// (its model's bodies carry only part of it), else the model's bodies (OpenSim's
/// `calcSystemMass`, as its probes use).
pub fn body_mass(model: &Model, rider: Option<&crate::bike_rider::BikeRiderLayout>) -> f64 {
    rider.map_or_else(|| model.total_mass(), |r| r.body_mass_kg)
}

/// The muscle state at one point from whichever tendon state the layout gives the muscle (fibre
/// length, normalised tendon force with its rate, or none for a rigid tendon).
pub(crate) fn muscle_output(model: &Model, vars: &VariableLayout, m: usize, s: &[f64], u: &[f64], path: &ResolvedPath<f64>, qd: &[f64]) -> MuscleOutput<f64> {
    let muscle = &model.muscles[m];
    let (l, v) = (path.length(), path.lengthening_speed(qd));
    let a = s[vars.a[m]];
    if let Some(lm) = vars.fiber_length.get(m).copied().flatten() {
        muscle.fiber_length_explicit(a, l, v, s[lm])
    } else if let Some(ft) = vars.ft.get(m).copied().flatten() {
        let dft = vars.dft.get(m).copied().flatten().map_or(0.0, |i| u[i]);
        muscle.compliant_implicit(a, l, v, s[ft], dft)
    } else {
        muscle.rigid(a, l, v)
    }
}

/// The rates of `probe` at one point, given every muscle's state (model order) and the
/// excitation controls.
pub(crate) fn point_rates(probe: &Metabolics, model: &Model, vars: &VariableLayout, states: &[MuscleOutput<f64>], u: &[f64]) -> Vec<EnergyRate<f64>> {
    probe
        .muscles
        .iter()
        .enumerate()
        .map(|(k, p)| probe.muscle_rate(k, &model.muscles[p.muscle], &MetabolicInput::new(u[vars.e[p.muscle]], &states[p.muscle])))
        .collect()
}

/// Time averages of the metabolic rate over the trajectory, for `summary.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct MetabolicsSummary {
    /// The probe's name (`umberger2010`, ... or the model file's).
    pub probe: String,
    pub model: String,
    /// Where the per-muscle parameters came from.
    pub parameters: String,
    /// Mean total metabolic rate, basal rate included when on (W and W per kg of body mass).
    pub average_total_w: f64,
    pub average_total_w_per_kg: f64,
    pub basal_w: f64,
    /// The body mass the basal rate and W/kg use: the built-in rider's `mass_kg`, or the
    /// OpenSim model's total mass.
    pub body_mass_kg: f64,
    /// Mean of each part over the muscles and the trajectory (W).
    pub average_activation_w: f64,
    pub average_maintenance_w: f64,
    pub average_shortening_w: f64,
    pub average_work_w: f64,
    /// Mean crank power / mean total metabolic rate (cycling).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gross_efficiency: Option<f64>,
    /// For the smoothed Bhargava model: the mean total rate of its exact form (no smoothing) on
    /// the same trajectory, and the relative difference `(smoothed - exact) / exact`.
    pub exact_average_total_w: Option<f64>,
    pub smoothing_relative_difference: Option<f64>,
    /// Mean rate of each muscle (W).
    pub muscles: std::collections::BTreeMap<String, f64>,
}

/// A probe's rates point by point over a trajectory: the outputs.csv columns, and the averages
/// summary.json gives.
pub(crate) struct MetabolicSeries<'a> {
    resolved: &'a ResolvedMetabolics,
    /// The smoothed model's exact form, for the difference the smoothing makes.
    exact: Option<Metabolics>,
    body_mass: f64,
    /// Per point: the total (basal rate included) and the four parts summed over the muscles.
    sums: Vec<[f64; 5]>,
    muscles: Vec<Vec<f64>>,
    exact_totals: Vec<f64>,
}

impl<'a> MetabolicSeries<'a> {
    pub fn new(resolved: &'a ResolvedMetabolics, body_mass: f64) -> Self {
        MetabolicSeries { resolved, exact: exact_form(&resolved.probe), body_mass, sums: vec![], muscles: vec![], exact_totals: vec![] }
    }

    /// The outputs.csv columns [`MetabolicSeries::push`] returns values for.
    pub fn labels(&self, model: &Model) -> Vec<String> {
        let mut l = vec!["metabolic_rate_W".to_string(), "metabolic_rate_W_per_kg".to_string()];
        l.extend(self.resolved.probe.muscles.iter().map(|p| format!("{}_metabolic_rate_W", model.muscles[p.muscle].name)));
        l
    }

    /// Add one point (every muscle's state, model order, and the controls); returns its
    /// outputs.csv values.
    pub fn push(&mut self, model: &Model, vars: &VariableLayout, states: &[MuscleOutput<f64>], u: &[f64]) -> Vec<f64> {
        let probe = &self.resolved.probe;
        let rates = point_rates(probe, model, vars, states, u);
        let basal = probe.basal_rate(self.body_mass);
        let mut sums = [basal, 0.0, 0.0, 0.0, 0.0];
        for r in &rates {
            for (acc, x) in sums.iter_mut().zip([r.total, r.activation, r.maintenance, r.shortening, r.work]) {
                *acc += x;
            }
        }
        let mut row = vec![sums[0], sums[0] / self.body_mass];
        row.extend(rates.iter().map(|r| r.total));
        self.sums.push(sums);
        self.muscles.push(rates.iter().map(|r| r.total).collect());
        if let Some(e) = &self.exact {
            self.exact_totals.push(basal + point_rates(e, model, vars, states, u).iter().map(|r| r.total).sum::<f64>());
        }
        row
    }

    /// Time averages over the points pushed (every point of the trajectory, in order) with
    /// `scheme`'s quadrature; `power_w`, the mean mechanical power a cycling task delivers, gives
    /// the gross efficiency.
    pub fn summary(&self, model: &Model, scheme: cadence_ocp::Scheme, power_w: Option<f64>) -> MetabolicsSummary {
        let probe = &self.resolved.probe;
        let mean = |f: &dyn Fn(usize) -> f64| scheme.time_average(&(0..self.sums.len()).map(f).collect::<Vec<f64>>());
        let total = mean(&|k| self.sums[k][0]);
        let exact_average_total_w = self.exact.as_ref().map(|_| scheme.time_average(&self.exact_totals));
        MetabolicsSummary {
            probe: probe.name.clone(),
            model: model_name(&probe.model).into(),
            parameters: self.resolved.parameters.clone(),
            average_total_w: total,
            average_total_w_per_kg: total / self.body_mass,
            basal_w: probe.basal_rate(self.body_mass),
            body_mass_kg: self.body_mass,
            average_activation_w: mean(&|k| self.sums[k][1]),
            average_maintenance_w: mean(&|k| self.sums[k][2]),
            average_shortening_w: mean(&|k| self.sums[k][3]),
            average_work_w: mean(&|k| self.sums[k][4]),
            gross_efficiency: power_w.map(|p| p / total),
            exact_average_total_w,
            smoothing_relative_difference: exact_average_total_w.map(|e| (total - e) / e),
            muscles: probe.muscles.iter().enumerate().map(|(i, p)| (model.muscles[p.muscle].name.clone(), mean(&|k| self.muscles[k][i]))).collect(),
        }
    }
}

/// The exact form of a smoothed model (`None` for a model without smoothing).
pub(crate) fn exact_form(probe: &Metabolics) -> Option<Metabolics> {
    match &probe.model {
        MetabolicModel::Bhargava2004Smoothed(b) if b.use_smoothing => Some(Metabolics {
            model: MetabolicModel::Bhargava2004Smoothed(Bhargava2004Smoothed { use_smoothing: false, ..b.clone() }),
            ..probe.clone()
        }),
        _ => None,
    }
}

/// The model's name in summaries.
pub(crate) fn model_name(m: &MetabolicModel) -> &'static str {
    match m {
        MetabolicModel::Umberger2010(_) => "Umberger2010",
        MetabolicModel::Bhargava2004(_) => "Bhargava2004",
        MetabolicModel::Bhargava2004Smoothed(b) if b.use_smoothing => "Bhargava2004Smoothed (tanh)",
        MetabolicModel::Bhargava2004Smoothed(_) => "Bhargava2004Smoothed (exact)",
    }
}

/// `[task.metabolic]`, the goal: minimise `weight * integral of the metabolic rate per kg of
/// body mass` (J/kg over the motion), with the smoothed Bhargava 2004 model (tanh, OpenSim's
/// `Bhargava2004SmoothedMuscleMetabolics` defaults; slow-twitch fractions as for
/// `[task.metabolics]`). The basal rate is a constant and is left out.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetabolicGoal {
    pub weight: f64,
    /// `"scheme"` (the integral, J/kg) or `"mean"` (the time average, W/kg; for a free
    /// cadence). `"mesh-trapezoid"` as for the effort goal.
    pub integral: crate::goals::effort::EffortIntegral,
}

impl Default for MetabolicGoal {
    fn default() -> Self {
        MetabolicGoal { weight: 1.0, integral: Default::default() }
    }
}

/// One muscle's smoothed metabolic rate per kg of body mass (W/kg). Inputs: `q, qdot` of the
/// spanned coordinates, activation, excitation, then the tendon state (none for a rigid
/// tendon; `f_t, df_t` for a tendon-force state; `l_M` for a fibre-length state).
pub struct MetabolicBlock {
    pub model: Arc<Model>,
    pub probe: Metabolics,
    /// Index into `probe.muscles`.
    pub k: usize,
    pub mask: Vec<bool>,
    pub coords: Vec<usize>,
    pub tendon: TendonState,
    pub body_mass: f64,
}

impl VectorFn for MetabolicBlock {
    fn n_in(&self) -> usize {
        2 * self.coords.len()
            + 2
            + match self.tendon {
                TendonState::Rigid => 0,
                TendonState::Compliant => 2,
                TendonState::FiberLength => 1,
            }
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let n = self.coords.len();
        let mb = &self.model.multibody;
        let m = &self.model.muscles[self.probe.muscles[self.k].muscle];
        let (l, v) = path_length_and_speed(mb, m, &self.mask, &self.coords, &x[..n], &x[n..2 * n]);
        let (a, e) = (x[2 * n], x[2 * n + 1]);
        let o = match self.tendon {
            TendonState::Rigid => m.rigid(a, l, v),
            TendonState::Compliant => m.compliant_implicit(a, l, v, x[2 * n + 2], x[2 * n + 3]),
            TendonState::FiberLength => m.fiber_length_explicit(a, l, v, x[2 * n + 2]),
        };
        out[0] = self.probe.muscle_rate(self.k, m, &MetabolicInput::new(e, &o)).total / self.body_mass;
    }
}

impl MetabolicGoal {
    pub fn validate(&self) -> Result<(), String> {
        crate::cycling::check_range("task.metabolic.weight", self.weight, 0.0, 1e6)
    }

    /// One integral cost term per muscle, named `metabolic <muscle>`; returns the resolver's
    /// warnings. A zero weight adds nothing.
    pub fn add_to(
        &self,
        problem: &mut Problem,
        model: &Arc<Model>,
        vars: &VariableLayout,
        body_mass: f64,
    ) -> Result<Vec<String>, String> {
        if self.weight == 0.0 {
            return Ok(vec![]);
        }
        let spec = MetabolicsSpec { model: Some(MetabolicsKind::Bhargava2004Smoothed), ..Default::default() };
        let ResolvedMetabolics { probe, warnings, .. } = spec.resolve(model).map_err(|e| e.replace("task.metabolics", "task.metabolic"))?;
        let mb = &model.multibody;
        for (k, p) in probe.muscles.iter().enumerate() {
            let i = p.muscle;
            let m = &model.muscles[i];
            let coords = m.path.coordinates_spanned(mb);
            let mut inputs: Vec<VarRef> = coords.iter().map(|&c| VarRef::State(vars.q[c])).collect();
            inputs.extend(coords.iter().map(|&c| VarRef::State(vars.qd[c])));
            inputs.extend([VarRef::State(vars.a[i]), VarRef::Control(vars.e[i])]);
            let tendon = if let Some(f) = vars.ft.get(i).copied().flatten() {
                let df = vars.dft.get(i).copied().flatten().ok_or("internal: a tendon-force state without its rate control")?;
                inputs.extend([VarRef::State(f), VarRef::Control(df)]);
                TendonState::Compliant
            } else if let Some(lm) = vars.fiber_length.get(i).copied().flatten() {
                inputs.push(VarRef::State(lm));
                TendonState::FiberLength
            } else {
                TendonState::Rigid
            };
            let block = MetabolicBlock {
                model: model.clone(),
                probe: probe.clone(),
                k,
                mask: mb.body_mask(&m.path.bodies()),
                coords,
                tendon,
                body_mass,
            };
            problem.costs.push(Cost {
                term: Term::new(format!("metabolic {}", m.name), Arc::new(block), inputs),
                weight: self.weight,
                kind: self.integral.cost_kind(),
            });
        }
        Ok(warnings)
    }
}
