//! Model sources: where a study's [`Model`] comes from (the built-in bicycle rider, or an OpenSim
//! `.osim` file), and the edits that apply to a model from either source.

use crate::bike_rider::{self, BikeRiderLayout, BikeRiderParams};
use cadence_model::crank::CrankLoad;
use cadence_model::force::ForceElement;
use cadence_model::model::Model;
use cadence_model::multibody::PointConstraint;
use cadence_model::wrap::WrapAlgorithm;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Where the model comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelSource {
    /// The built-in planar bicycle rider (`[model] kind = "bicycle-rider"`, the default).
    BicycleRider(BikeRiderParams),
    /// An OpenSim model file (`[model] kind = "osim"`).
    Osim(OsimFile),
}

impl Default for ModelSource {
    fn default() -> Self {
        ModelSource::BicycleRider(BikeRiderParams::default())
    }
}

/// The keys of an OpenSim model source.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OsimFile {
    /// The `.osim` file.
    pub file: PathBuf,
    /// Wrapping: `geodesic` (exact geometry, smooth) or `opensim` (OpenSim 4.6's algorithms,
    /// including its multi-wrap caching).
    #[serde(default)]
    pub wrap: WrapChoice,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WrapChoice {
    #[default]
    Geodesic,
    Opensim,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MuscleChoice {
    #[default]
    AsFile,
    Degroote,
}

/// Edits applied to the model after it is built, whatever its source.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelEdits {
    /// `as-file`, or `degroote` to convert every muscle to DeGrooteFregly2016 (as Moco's
    /// `replaceMuscles`).
    pub muscles: MuscleChoice,
    /// Point-to-point springs (by name) to replace by point constraints between the same two
    /// points (ground x and y directions): the pedal as a closed loop instead of a stiff spring.
    pub springs_to_constraints: Vec<String>,
    /// Which tendons to make rigid (OpenSim's `ignore_tendon_compliance`): `true` every one
    /// (Moco's `ModOpIgnoreTendonCompliance`), a list of muscles, or a rule ([`RigidTendons`]).
    pub rigid_tendons: RigidTendons,
    /// Move one joint's location in its parent (`[model.move_joint]`): on Park's model, moving
    /// the `ground_pelvis` weld moves the saddle relative to the bottom bracket.
    pub move_joint: Option<JointMove>,
    /// Drop every DeGrooteFregly2016 muscle's passive fibre force (Moco's
    /// `ModOpIgnorePassiveFiberForcesDGF`).
    pub ignore_passive_fiber_forces: bool,
    /// Widen every DeGrooteFregly2016 muscle's active force-length curve by this factor (>= 1;
    /// Moco's `ModOpScaleActiveFiberForceCurveWidthDGF`).
    pub active_force_width_scale: Option<f64>,
    /// Joints whose coordinates are locked at their default values (Moco's
    /// `ModOpReplaceJointsWithWelds`: for a task that holds locked coordinates fixed, a locked
    /// joint and a weld give the same motion and the same loads on every other coordinate).
    pub weld_joints: Vec<String>,
    /// A FunctionBasedPathSet file: the named muscles' paths replaced by its polynomial
    /// lengths (Moco's `ModOpReplacePathsWithFunctionBasedPaths`).
    pub function_based_paths: Option<std::path::PathBuf>,
    /// `[[model.knee_cuff]]`: contact forces that limit a joint's flexion ([`crate::knee_cuff`]).
    pub knee_cuff: Vec<crate::knee_cuff::KneeCuff>,
    /// Round the kink of every contact's friction law at its transition velocity (the width
    /// `e` of [`cadence_model::force::ContactFriction::kink_smoothing`]): OpenSim's law has a
    /// corner there that exact-Hessian solvers step across without converging.
    pub contact_friction_smoothing: Option<f64>,
    /// Remove every muscle (Moco's `ModOpRemoveMuscles`), for a torque-driven model.
    pub remove_muscles: bool,
    /// `[[model.coordinate_actuators]]`: torque actuators added on named coordinates
    /// ([`crate::model_additions`]).
    pub coordinate_actuators: Vec<crate::model_additions::AddedActuators>,
    /// `[[model.coordinate_forces]]`: ExpressionBasedCoordinateForces added (passive joint torques).
    pub coordinate_forces: Vec<crate::model_additions::AddedCoordinateForce>,
}

/// `model.rigid_tendons`: `false` (as the file has them), `true` (every tendon), or a list whose
/// entries are muscle names or the rule `"slack-below-optimal-fiber-length"`: rigid where the
/// tendon slack length is shorter than the optimal fibre length (Clancy et al.'s choice for
/// cycling: a short tendon stretches too little for its compliance to matter). The rule alone
/// may be given as a string.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum RigidTendons {
    All(bool),
    Chosen { slack_below_optimal_fiber_length: bool, muscles: Vec<String> },
}

impl Default for RigidTendons {
    fn default() -> Self {
        RigidTendons::All(false)
    }
}

impl RigidTendons {
    /// The rule's spelling in a study file.
    pub const RULE: &'static str = "slack-below-optimal-fiber-length";

    /// True unless it leaves every tendon as the file has it.
    pub fn is_set(&self) -> bool {
        !matches!(self, RigidTendons::All(false))
    }

    /// Make the chosen tendons rigid.
    pub fn apply(&self, model: &mut Model) -> Result<(), String> {
        let chosen: Vec<bool> = match self {
            RigidTendons::All(all) => vec![*all; model.muscles.len()],
            RigidTendons::Chosen { slack_below_optimal_fiber_length: rule, muscles } => {
                let mut chosen: Vec<bool> = model.muscles.iter().map(|m| *rule && m.tendon_slack_length() < m.optimal_fiber_length()).collect();
                for n in muscles {
                    let k = model.muscle_index(n).ok_or_else(|| {
                        let have: Vec<&str> = model.muscles.iter().map(|m| m.name.as_str()).collect();
                        format!("model.rigid_tendons: the model has no muscle '{n}' (it has {})", have.join(", "))
                    })?;
                    chosen[k] = true;
                }
                chosen
            }
        };
        for (m, _) in model.muscles.iter_mut().zip(chosen).filter(|(_, c)| *c) {
            m.set_rigid_tendon()?;
        }
        Ok(())
    }
}

impl<'de> Deserialize<'de> for RigidTendons {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = RigidTendons;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "true, false, \"{}\" or a list of muscle names (and that rule)", RigidTendons::RULE)
            }
            fn visit_bool<E: serde::de::Error>(self, v: bool) -> Result<RigidTendons, E> {
                Ok(RigidTendons::All(v))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<RigidTendons, E> {
                if v == RigidTendons::RULE {
                    Ok(RigidTendons::Chosen { slack_below_optimal_fiber_length: true, muscles: vec![] })
                } else {
                    Err(E::custom(format!("rigid_tendons = \"{v}\" is not a rule: expected true, false, \"{}\" or a list of muscle names", RigidTendons::RULE)))
                }
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<RigidTendons, A::Error> {
                let (mut rule, mut muscles) = (false, vec![]);
                while let Some(n) = seq.next_element::<String>()? {
                    if n == RigidTendons::RULE {
                        rule = true;
                    } else {
                        muscles.push(n);
                    }
                }
                Ok(RigidTendons::Chosen { slack_below_optimal_fiber_length: rule, muscles })
            }
        }
        d.deserialize_any(V)
    }
}

/// `[model.move_joint]`: a translation added to a joint's location in its parent body's frame
/// (OpenSim's `location_in_parent`, or the translation of `frames[0]` in 4.x), in metres.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointMove {
    pub joint: String,
    #[serde(default)]
    pub dx_m: f64,
    #[serde(default)]
    pub dy_m: f64,
    #[serde(default)]
    pub dz_m: f64,
}

/// `[model]`: the source and the edits.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelSpec {
    pub source: ModelSource,
    pub edits: ModelEdits,
}

impl ModelSpec {
    /// `bicycle-rider` or `osim`.
    pub fn kind_name(&self) -> &'static str {
        match self.source {
            ModelSource::BicycleRider(_) => "bicycle-rider",
            ModelSource::Osim(_) => "osim",
        }
    }

    /// What the user named: the model file, or `bicycle-rider` (with the de Leva table and sex
    /// when the segments come from it).
    pub fn describe(&self) -> String {
        match &self.source {
            ModelSource::BicycleRider(p) => match (p.segments, p.sex) {
                (bike_rider::SegmentSource::DeLeva1996, Some(sex)) => format!("bicycle-rider (de-leva-1996, {})", sex.name()),
                _ => "bicycle-rider".into(),
            },
            ModelSource::Osim(f) => f.file.display().to_string(),
        }
    }
}

/// A built model with what its source knows about it.
pub struct LoadedModel {
    pub model: Model,
    /// The file as read (OpenSim sources): names and paths for guesses and messages.
    pub osim: Option<cadence_osim::OsimModel>,
    /// Where the built-in rider's builder put things (rider source).
    pub rider: Option<BikeRiderLayout>,
}

/// The built-in rider's own crank load: an ergometer at constant power, 150 W. A task's
/// `[task.load]` replaces it.
pub fn default_rider_load() -> CrankLoad {
    CrankLoad::ConstantPower { power_w: 150.0, omega_min: 1.0, inertia_kg_m2: 0.0 }
}

/// Build the model `spec` describes and apply its edits.
pub fn load(spec: &ModelSpec) -> Result<LoadedModel, String> {
    let mut loaded = match &spec.source {
        ModelSource::BicycleRider(params) => {
            let (model, layout) = bike_rider::build(params, default_rider_load())?;
            LoadedModel { model, osim: None, rider: Some(layout) }
        }
        ModelSource::Osim(f) => {
            let opts = cadence_osim::ReadOptions {
                wrap_algorithm: match f.wrap {
                    WrapChoice::Geodesic => WrapAlgorithm::Geodesic,
                    WrapChoice::Opensim => WrapAlgorithm::OpenSim,
                },
                ..Default::default()
            };
            let osim = cadence_osim::read_osim(&f.file, &opts).map_err(|e| e.to_string())?;
            let model = osim.to_model().map_err(|e| e.to_string())?;
            LoadedModel { model, osim: Some(osim), rider: None }
        }
    };
    apply_edits(&mut loaded.model, &spec.edits)?;
    loaded.model.validate()?;
    Ok(loaded)
}

/// Apply `edits` to `model`.
pub fn apply_edits(model: &mut Model, edits: &ModelEdits) -> Result<(), String> {
    if edits.remove_muscles {
        let other = [
            (edits.muscles != MuscleChoice::AsFile, "model.muscles"),
            (edits.rigid_tendons.is_set(), "model.rigid_tendons"),
            (edits.ignore_passive_fiber_forces, "model.ignore_passive_fiber_forces"),
            (edits.active_force_width_scale.is_some(), "model.active_force_width_scale"),
            (edits.function_based_paths.is_some(), "model.function_based_paths"),
        ];
        if let Some((_, key)) = other.iter().find(|(set, _)| *set) {
            return Err(format!("{key} edits muscles, and model.remove_muscles removes them all: give one or the other"));
        }
        crate::model_additions::remove_muscles(model)?;
    }
    for (i, a) in edits.coordinate_actuators.iter().enumerate() {
        crate::model_additions::add_coordinate_actuators(model, a, i)?;
    }
    for (i, f) in edits.coordinate_forces.iter().enumerate() {
        crate::model_additions::add_coordinate_force(model, f, i)?;
    }
    if edits.muscles == MuscleChoice::Degroote {
        model.muscles = model.muscles.iter().map(cadence_model::muscle::convert::replace_with_degroote).collect();
    }
    edits.rigid_tendons.apply(model)?;
    if edits.ignore_passive_fiber_forces || edits.active_force_width_scale.is_some() {
        let key = if edits.ignore_passive_fiber_forces { "model.ignore_passive_fiber_forces" } else { "model.active_force_width_scale" };
        if let Some(w) = edits.active_force_width_scale.filter(|w| !(w.is_finite() && *w >= 1.0)) {
            return Err(format!("model.active_force_width_scale = {w} is out of range: expected a number >= 1"));
        }
        for m in &mut model.muscles {
            let cadence_model::model::MuscleModel::DeGrooteFregly2016(d) = &mut m.model else {
                return Err(format!("{key} applies to DeGrooteFregly2016 muscles, and muscle '{}' is not one: add model.muscles = \"degroote\"", m.name));
            };
            if edits.ignore_passive_fiber_forces {
                d.ignore_passive_fiber_force = true;
            }
            if let Some(w) = edits.active_force_width_scale {
                d.active_force_width_scale = w;
            }
        }
    }
    if let Some(file) = &edits.function_based_paths {
        cadence_osim::function_paths::apply_function_based_paths(model, file).map_err(|e| format!("model.function_based_paths: {e}"))?;
    }
    for name in &edits.weld_joints {
        let mb = &mut model.multibody;
        let j = mb.joints.iter().position(|j| &j.name == name).ok_or_else(|| {
            let names: Vec<&str> = mb.joints.iter().map(|j| j.name.as_str()).collect();
            format!("model.weld_joints: the model has no joint '{name}' (it has {})", names.join(", "))
        })?;
        for c in mb.coordinates.iter_mut().filter(|c| c.joint == j) {
            c.locked = true;
        }
    }
    if let Some(mv) = &edits.move_joint {
        let d = [mv.dx_m, mv.dy_m, mv.dz_m];
        if let Some((axis, v)) = ["dx_m", "dy_m", "dz_m"].iter().zip(d).find(|(_, v)| !(v.is_finite() && v.abs() <= 1.0)) {
            return Err(format!("model.move_joint.{axis} = {v} is out of range: expected a number in [-1, 1] (m)"));
        }
        let joints = &mut model.multibody.joints;
        let names: Vec<String> = joints.iter().map(|j| j.name.clone()).collect();
        let j = joints
            .iter_mut()
            .find(|j| j.name == mv.joint)
            .ok_or_else(|| format!("model.move_joint.joint: the model has no joint '{}' (it has {})", mv.joint, names.join(", ")))?;
        for (k, v) in d.iter().enumerate() {
            j.parent_offset.pos.0[k] += v;
        }
    }
    if let Some(e) = edits.contact_friction_smoothing {
        if !(e.is_finite() && e > 0.0 && e <= 1.0) {
            return Err(format!("model.contact_friction_smoothing = {e} is out of range: expected a number in (0, 1]"));
        }
        let mut n = 0;
        for f in &mut model.forces {
            if let ForceElement::SmoothSphereHalfSpaceForce(c) = f {
                c.friction.kink_smoothing = Some(e);
                n += 1;
            } else if let ForceElement::HuntCrossleyForce(c) = f {
                for contact in &mut c.contacts {
                    contact.friction.kink_smoothing = Some(e);
                }
                n += 1;
            }
        }
        if n == 0 {
            return Err("model.contact_friction_smoothing: the model has no contact force (SmoothSphereHalfSpaceForce or HuntCrossleyForce) to smooth".into());
        }
    }
    for cuff in &edits.knee_cuff {
        crate::knee_cuff::add_knee_cuff(model, cuff)?;
    }
    for name in &edits.springs_to_constraints {
        let k = model
            .forces
            .iter()
            .position(|f| matches!(f, ForceElement::PointToPointSpring(s) if &s.name == name))
            .ok_or_else(|| format!("model.springs_to_constraints: the model has no PointToPointSpring named '{name}'"))?;
        let ForceElement::PointToPointSpring(s) = model.forces.remove(k) else { unreachable!() };
        model.constraints.push(PointConstraint {
            name: s.name.clone(),
            body_a: s.body1,
            point_a: s.point1,
            body_b: s.body2,
            point_b: s.point2,
            directions: vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `[model.move_joint]` moves the joint's frame on its parent and everything below it; a
    /// joint the model does not have is named with the ones it has; a huge move is refused.
    #[test]
    fn moving_a_joint_moves_its_subtree() {
        let (mut model, _) = bike_rider::build(&BikeRiderParams { saddle_setback_m: Some(0.2), saddle_height_m: Some(0.67), ..Default::default() }, default_rider_load()).unwrap();
        let before = model.clone();
        let edits = ModelEdits { move_joint: Some(JointMove { joint: "saddle".into(), dx_m: 0.01, dy_m: -0.02, dz_m: 0.0 }), ..Default::default() };
        apply_edits(&mut model, &edits).unwrap();
        let z = vec![0.0; model.multibody.nq()];
        let (a, b) = (before.multibody.kinematics(&z, &z, &z), model.multibody.kinematics(&z, &z, &z));
        let pelvis = model.multibody.body_index("pelvis").unwrap();
        let crank = model.multibody.body_index("crank").unwrap();
        for body in [pelvis, model.multibody.body_index("calcn_r").unwrap()] {
            let d = b.pose[body].pos - a.pose[body].pos;
            assert!((d.0[0] - 0.01).abs() < 1e-15 && (d.0[1] + 0.02).abs() < 1e-15 && d.0[2].abs() < 1e-15, "{d:?}");
        }
        assert_eq!(a.pose[crank].pos.0, b.pose[crank].pos.0, "the crank is not below the saddle");
        let bad = ModelEdits { move_joint: Some(JointMove { joint: "seat".into(), ..Default::default() }), ..Default::default() };
        let e = apply_edits(&mut model.clone(), &bad).unwrap_err();
        assert!(e.contains("no joint 'seat'") && e.contains("saddle"), "{e}");
        let far = ModelEdits { move_joint: Some(JointMove { joint: "saddle".into(), dy_m: 2.0, ..Default::default() }), ..Default::default() };
        assert!(apply_edits(&mut model, &far).unwrap_err().contains("model.move_joint.dy_m = 2"));
    }

    /// `model.rigid_tendons` as a list makes exactly those tendons rigid, the rule exactly those
    /// with a slack length below the optimal fibre length, both together their union; an
    /// unknown muscle is named with the model's; the study file's spellings read as these.
    #[test]
    fn rigid_tendons_by_name_and_by_rule() {
        let params = BikeRiderParams { compliant_tendons: true, ..Default::default() };
        let (model, _) = bike_rider::build(&params, default_rider_load()).unwrap();
        assert!(model.muscles.iter().all(|m| m.compliant()));
        let short = |m: &cadence_model::model::Muscle| m.tendon_slack_length() < m.optimal_fiber_length();
        let long = model.muscles.iter().position(|m| !short(m)).expect("a muscle with a long tendon");
        let name = model.muscles[long].name.clone();
        let chosen = |rule: bool, muscles: Vec<String>| RigidTendons::Chosen { slack_below_optimal_fiber_length: rule, muscles };
        let mut named = model.clone();
        chosen(false, vec![name.clone()]).apply(&mut named).unwrap();
        for (k, m) in named.muscles.iter().enumerate() {
            assert_eq!(m.compliant(), k != long, "{}", m.name);
        }
        let n_short = model.muscles.iter().filter(|m| short(m)).count();
        assert!(n_short > 0 && n_short < model.muscles.len(), "the rider has both kinds ({n_short})");
        for with_name in [false, true] {
            let mut ruled = model.clone();
            chosen(true, if with_name { vec![name.clone()] } else { vec![] }).apply(&mut ruled).unwrap();
            for (k, m) in ruled.muscles.iter().enumerate() {
                assert_eq!(m.compliant(), !short(m) && !(with_name && k == long), "{}", m.name);
            }
        }
        let e = chosen(false, vec!["sol".into()]).apply(&mut model.clone()).unwrap_err();
        assert!(e.contains("no muscle 'sol'") && e.contains(&name), "{e}");
        let read = |v: &str| toml::from_str::<ModelEdits>(&format!("rigid_tendons = {v}"));
        assert_eq!(read("true").unwrap().rigid_tendons, RigidTendons::All(true));
        assert_eq!(read("[\"a\", \"b\"]").unwrap().rigid_tendons, chosen(false, vec!["a".into(), "b".into()]));
        assert_eq!(read("\"slack-below-optimal-fiber-length\"").unwrap().rigid_tendons, chosen(true, vec![]));
        assert_eq!(read("[\"slack-below-optimal-fiber-length\", \"a\"]").unwrap().rigid_tendons, chosen(true, vec!["a".into()]));
        let e = read("\"short\"").unwrap_err().to_string();
        assert!(e.contains("\"short\" is not a rule") && e.contains("slack-below-optimal-fiber-length"), "{e}");
    }
}
