//! Metabolic rate: which model a study reports (`[task.metabolics]`), the probe it resolves to
//! on the study's model, and the per-point rates that `outputs.csv` and `summary.json` carry.
//!
//! The probe is the model file's own (`probe = "<name>"`), or one of Cadence's models
//! (Umberger 2010, Bhargava 2004, smoothed Bhargava 2004) over every muscle with OpenSim's
//! defaults, slow-twitch fractions taken from the file's first probe where it names the muscle
//! and otherwise from [`SLOW_TWITCH`] by muscle name.

use crate::formulation::VariableLayout;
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

impl MetabolicsSpec {
    /// The probe this spec names on `model`; also the warnings (muscles given the default
    /// slow-twitch fraction).
    pub fn resolve(&self, model: &Model) -> Result<(Metabolics, Vec<String>), String> {
        let mut warnings = vec![];
        let mut probe = match (&self.probe, self.model) {
            (Some(_), Some(_)) => return Err("task.metabolics: give probe (the model file's) or model (Cadence's), not both".into()),
            (Some(name), None) => model.metabolics.iter().find(|p| &p.name == name).cloned().ok_or_else(|| {
                let names: Vec<&str> = model.metabolics.iter().map(|p| p.name.as_str()).collect();
                if names.is_empty() {
                    format!("task.metabolics.probe = \"{name}\": the model has no metabolics probe (use task.metabolics.model)")
                } else {
                    format!("task.metabolics.probe = \"{name}\": the model has no probe of that name (it has {})", names.join(", "))
                }
            })?,
            (None, kind) => {
                let kind = kind.unwrap_or_default();
                let mut defaulted = vec![];
                let muscles = (0..model.muscles.len())
                    .map(|m| {
                        let name = &model.muscles[m].name;
                        let from_file =
                            model.metabolics.first().and_then(|p| p.muscles.iter().find(|e| e.muscle == m)).map(|e| e.ratio_slow_twitch_fibers);
                        let from_table = SLOW_TWITCH.iter().find(|(prefixes, _)| prefixes.iter().any(|p| name.starts_with(p))).map(|(_, r)| *r);
                        let ratio = from_file.or(from_table).unwrap_or_else(|| {
                            defaulted.push(name.clone());
                            0.5
                        });
                        MetabolicMuscle::new(m, ratio)
                    })
                    .collect();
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
        Ok((probe, warnings))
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
    /// Mean crank power / mean total metabolic rate.
    pub gross_efficiency: f64,
    /// Mean rate of each muscle (W).
    pub muscles: std::collections::BTreeMap<String, f64>,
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
