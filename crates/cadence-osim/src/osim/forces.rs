//! The `ForceSet`: muscles with their paths, springs, prescribed forces, coordinate limit
//! forces, actuators and smooth contact; and the `ProbeSet`'s metabolics probes.
//!
//! - `DeGrooteFregly2016Muscle` becomes [`DeGrooteFregly2016`] directly.
//! - `Millard2012EquilibriumMuscle` and `Thelen2003Muscle` are kept as their file properties
//!   ([`MillardParams`], [`ThelenParams`]; `None` = absent, i.e. OpenSim's default) until the
//!   muscle models of `cadence-model` take them.
//! - Other forces become [`ForceElement`]s. OpenSim 3.x names bodies (`body1`, `body`,
//!   `bodyA`); 4.x uses sockets (`socket_body1`, `socket_frame`, `socket_bodyA`), which may name
//!   offset frames.
//! - A force that is disabled (3.x `isDisabled`, 4.x `appliesForce` false) is read and marked.
//! - Any other force type changes the dynamics and is listed in [`Report::unsupported`] (an error
//!   with `ReadOptions::strict`).

use super::functions::parse_function;
use super::joints::MotionType;
use super::paths::{read_path, PathContext};
use super::report::{Note, Report};
use super::xml::{set_objects, Names, Xml, N};
use super::Dialect;
use crate::error::Error;
use cadence_model::force::{
    ActuatorActivation, BushingForce, ContactFriction, ContactPair, CoordinateActuator, CoordinateLimitForce, ExpressionCoordinateForce, HuntCrossleyContact, HuntCrossleyForce,
    PathActuator, PathSpring, SphereOnHalfSpace, SphereOnSphere, ForceElement, PointActuator, PointToPointSpring, PrescribedForce,
    SmoothSphereHalfSpaceForce, TorqueActuator,
};
use cadence_model::expression::Expression;
use cadence_model::activation::{ActivationDynamics, DEFAULT_ACTIVATION_TIME_CONSTANT, DEFAULT_DEACTIVATION_TIME_CONSTANT, DEFAULT_TANH_SMOOTHING};
use cadence_model::function::Function1;
use cadence_model::metabolics::Metabolics;
use cadence_model::model::{Muscle, MuscleModel};
use cadence_model::muscle::curves::{ActiveForceLengthCurve, FiberForceLengthCurve, ForceVelocityCurve, TendonForceLengthCurve};
use cadence_model::muscle::millard::{Millard2012Equilibrium, Millard2012EquilibriumParams};
use cadence_model::muscle::schutte::Schutte1993;
use cadence_model::muscle::thelen::Thelen2003;
use cadence_model::muscle::DeGrooteFregly2016;
use cadence_model::path::GeometryPath;
use cadence_model::spatial::{Transform, Vec3};

/// A muscle as read: its path and its force model's parameters.
#[derive(Clone, Debug)]
pub struct OsimMuscle {
    pub name: String,
    /// OpenSim's type (`Millard2012EquilibriumMuscle`, ...).
    pub opensim_type: String,
    pub line: usize,
    pub path: GeometryPath,
    pub params: MuscleParams,
    /// False when the file disables the force.
    pub applies_force: bool,
    /// `min_control`, `max_control` (OpenSim defaults 0 and 1 for muscles).
    pub control_range: [f64; 2],
    /// DeGrooteFregly2016Muscle's activation and deactivation time constants (s).
    pub degroote_time_constants: [f64; 2],
}

impl OsimMuscle {
    /// The muscle with the force model of `cadence_model` that OpenSim's type names, its
    /// properties (OpenSim 4.6 defaults where the file has none) and its activation dynamics.
    pub fn to_muscle(&self) -> Result<Muscle, String> {
        let (model, activation) = match &self.params {
            MuscleParams::DeGrooteFregly2016(m) => {
                let [ta, td] = self.degroote_time_constants;
                (MuscleModel::DeGrooteFregly2016(m.clone()), ActivationDynamics::DeGroote2016 { tau_act: ta, tau_deact: td, smoothing: DEFAULT_TANH_SMOOTHING })
            }
            MuscleParams::Millard2012(p) => {
                let m = Millard2012Equilibrium::from_params(p.to_params())?;
                let act = m.activation_dynamics();
                (MuscleModel::Millard2012(Box::new(m)), act)
            }
            MuscleParams::Thelen2003(p) => {
                let m = p.to_thelen();
                m.validate()?;
                let act = m.activation_dynamics();
                (MuscleModel::Thelen2003(m), act)
            }
            MuscleParams::Schutte1993(m) => (MuscleModel::Schutte1993(m.clone()), m.activation_dynamics()),
        };
        Ok(Muscle { name: self.name.clone(), path: self.path.clone(), model, activation })
    }

    pub fn max_isometric_force(&self) -> f64 {
        match &self.params {
            MuscleParams::DeGrooteFregly2016(m) => m.max_isometric_force,
            MuscleParams::Millard2012(m) => m.max_isometric_force,
            MuscleParams::Thelen2003(m) => m.max_isometric_force,
            MuscleParams::Schutte1993(m) => m.max_isometric_force,
        }
    }
    pub fn optimal_fiber_length(&self) -> f64 {
        match &self.params {
            MuscleParams::DeGrooteFregly2016(m) => m.optimal_fiber_length,
            MuscleParams::Millard2012(m) => m.optimal_fiber_length,
            MuscleParams::Thelen2003(m) => m.optimal_fiber_length,
            MuscleParams::Schutte1993(m) => m.optimal_fiber_length,
        }
    }
    pub fn tendon_slack_length(&self) -> f64 {
        match &self.params {
            MuscleParams::DeGrooteFregly2016(m) => m.tendon_slack_length,
            MuscleParams::Millard2012(m) => m.tendon_slack_length,
            MuscleParams::Thelen2003(m) => m.tendon_slack_length,
            MuscleParams::Schutte1993(m) => m.tendon_slack_length,
        }
    }
}

#[derive(Clone, Debug)]
pub enum MuscleParams {
    DeGrooteFregly2016(DeGrooteFregly2016),
    Millard2012(MillardParams),
    Thelen2003(ThelenParams),
    Schutte1993(Schutte1993),
}

/// The properties of an OpenSim `Millard2012EquilibriumMuscle` as written in the file; `None`
/// where the file leaves OpenSim's default.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MillardParams {
    pub name: String,
    pub max_isometric_force: f64,
    pub optimal_fiber_length: f64,
    pub tendon_slack_length: f64,
    pub pennation_angle_at_optimal: f64,
    pub max_contraction_velocity: Option<f64>,
    pub fiber_damping: Option<f64>,
    pub ignore_tendon_compliance: Option<bool>,
    pub ignore_activation_dynamics: Option<bool>,
    pub activation_time_constant: Option<f64>,
    pub deactivation_time_constant: Option<f64>,
    pub minimum_activation: Option<f64>,
    pub maximum_pennation_angle: Option<f64>,
    pub default_activation: Option<f64>,
    pub default_fiber_length: Option<f64>,
    /// min_norm_active_fiber_length, transition_norm_fiber_length, max_norm_active_fiber_length,
    /// shallow_ascending_slope, minimum_value.
    pub active_force_length: [Option<f64>; 5],
    /// concentric_slope_at_vmax, concentric_slope_near_vmax, isometric_slope,
    /// eccentric_slope_at_vmax, eccentric_slope_near_vmax,
    /// max_eccentric_velocity_force_multiplier, concentric_curviness, eccentric_curviness.
    pub force_velocity: [Option<f64>; 8],
    /// strain_at_zero_force, strain_at_one_norm_force, stiffness_at_low_force,
    /// stiffness_at_one_norm_force, curviness.
    pub fiber_force_length: [Option<f64>; 5],
    /// strain_at_one_norm_force, stiffness_at_one_norm_force, norm_force_at_toe_end, curviness.
    pub tendon_force_length: [Option<f64>; 4],
}

pub const ACTIVE_FORCE_LENGTH_PROPS: [&str; 5] =
    ["min_norm_active_fiber_length", "transition_norm_fiber_length", "max_norm_active_fiber_length", "shallow_ascending_slope", "minimum_value"];
pub const FORCE_VELOCITY_PROPS: [&str; 8] = [
    "concentric_slope_at_vmax",
    "concentric_slope_near_vmax",
    "isometric_slope",
    "eccentric_slope_at_vmax",
    "eccentric_slope_near_vmax",
    "max_eccentric_velocity_force_multiplier",
    "concentric_curviness",
    "eccentric_curviness",
];
pub const FIBER_FORCE_LENGTH_PROPS: [&str; 5] =
    ["strain_at_zero_force", "strain_at_one_norm_force", "stiffness_at_low_force", "stiffness_at_one_norm_force", "curviness"];
pub const TENDON_FORCE_LENGTH_PROPS: [&str; 4] = ["strain_at_one_norm_force", "stiffness_at_one_norm_force", "norm_force_at_toe_end", "curviness"];

/// The properties of an OpenSim `Thelen2003Muscle` as written in the file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ThelenParams {
    pub name: String,
    pub max_isometric_force: f64,
    pub optimal_fiber_length: f64,
    pub tendon_slack_length: f64,
    pub pennation_angle_at_optimal: f64,
    pub max_contraction_velocity: Option<f64>,
    pub fmax_tendon_strain: Option<f64>,
    pub fmax_muscle_strain: Option<f64>,
    pub kshape_active: Option<f64>,
    pub kshape_passive: Option<f64>,
    pub af: Option<f64>,
    pub flen: Option<f64>,
    pub fv_linear_extrap_threshold: Option<f64>,
    pub maximum_pennation_angle: Option<f64>,
    pub activation_time_constant: Option<f64>,
    pub deactivation_time_constant: Option<f64>,
    pub minimum_activation: Option<f64>,
    pub ignore_tendon_compliance: Option<bool>,
    pub ignore_activation_dynamics: Option<bool>,
    pub default_activation: Option<f64>,
    pub default_fiber_length: Option<f64>,
}

/// Overwrite `dst` with the file's value when the file gives one (OpenSim's default otherwise).
fn set_given(dst: &mut f64, v: Option<f64>) {
    if let Some(v) = v {
        *dst = v;
    }
}

impl MillardParams {
    /// `cadence_model`'s properties, with OpenSim 4.6's defaults for what the file leaves out.
    pub fn to_params(&self) -> Millard2012EquilibriumParams {
        let mut p = Millard2012EquilibriumParams::new(&self.name, self.max_isometric_force, self.optimal_fiber_length, self.tendon_slack_length, self.pennation_angle_at_optimal);
        set_given(&mut p.max_contraction_velocity, self.max_contraction_velocity);
        set_given(&mut p.fiber_damping, self.fiber_damping);
        if let Some(v) = self.ignore_tendon_compliance {
            p.ignore_tendon_compliance = v;
        }
        set_given(&mut p.activation_time_constant, self.activation_time_constant);
        set_given(&mut p.deactivation_time_constant, self.deactivation_time_constant);
        set_given(&mut p.minimum_activation, self.minimum_activation);
        set_given(&mut p.maximum_pennation_angle, self.maximum_pennation_angle);
        set_given(&mut p.default_activation, self.default_activation);
        set_given(&mut p.default_fiber_length, self.default_fiber_length);
        let a = &self.active_force_length;
        let c: &mut ActiveForceLengthCurve = &mut p.active_force_length_curve;
        set_given(&mut c.min_norm_active_fiber_length, a[0]);
        set_given(&mut c.transition_norm_fiber_length, a[1]);
        set_given(&mut c.max_norm_active_fiber_length, a[2]);
        set_given(&mut c.shallow_ascending_slope, a[3]);
        set_given(&mut c.minimum_value, a[4]);
        let f = &self.force_velocity;
        let c: &mut ForceVelocityCurve = &mut p.force_velocity_curve;
        set_given(&mut c.concentric_slope_at_vmax, f[0]);
        set_given(&mut c.concentric_slope_near_vmax, f[1]);
        set_given(&mut c.isometric_slope, f[2]);
        set_given(&mut c.eccentric_slope_at_vmax, f[3]);
        set_given(&mut c.eccentric_slope_near_vmax, f[4]);
        set_given(&mut c.max_eccentric_velocity_force_multiplier, f[5]);
        set_given(&mut c.concentric_curviness, f[6]);
        set_given(&mut c.eccentric_curviness, f[7]);
        let g = &self.fiber_force_length;
        let c: &mut FiberForceLengthCurve = &mut p.fiber_force_length_curve;
        set_given(&mut c.strain_at_zero_force, g[0]);
        set_given(&mut c.strain_at_one_norm_force, g[1]);
        c.stiffness_at_low_force = g[2].or(c.stiffness_at_low_force);
        c.stiffness_at_one_norm_force = g[3].or(c.stiffness_at_one_norm_force);
        c.curviness = g[4].or(c.curviness);
        let t = &self.tendon_force_length;
        let c: &mut TendonForceLengthCurve = &mut p.tendon_force_length_curve;
        set_given(&mut c.strain_at_one_norm_force, t[0]);
        c.stiffness_at_one_norm_force = t[1].or(c.stiffness_at_one_norm_force);
        c.norm_force_at_toe_end = t[2].or(c.norm_force_at_toe_end);
        c.curviness = t[3].or(c.curviness);
        p
    }
}

impl ThelenParams {
    /// `cadence_model`'s Thelen2003, with OpenSim 4.6's defaults for what the file leaves out.
    pub fn to_thelen(&self) -> Thelen2003 {
        let mut m = Thelen2003::new(&self.name, self.max_isometric_force, self.optimal_fiber_length, self.tendon_slack_length, self.pennation_angle_at_optimal);
        set_given(&mut m.max_contraction_velocity, self.max_contraction_velocity);
        set_given(&mut m.fmax_tendon_strain, self.fmax_tendon_strain);
        set_given(&mut m.fmax_muscle_strain, self.fmax_muscle_strain);
        set_given(&mut m.kshape_active, self.kshape_active);
        set_given(&mut m.kshape_passive, self.kshape_passive);
        set_given(&mut m.af, self.af);
        set_given(&mut m.flen, self.flen);
        set_given(&mut m.fv_linear_extrap_threshold, self.fv_linear_extrap_threshold);
        set_given(&mut m.maximum_pennation_angle, self.maximum_pennation_angle);
        set_given(&mut m.activation_time_constant, self.activation_time_constant);
        set_given(&mut m.deactivation_time_constant, self.deactivation_time_constant);
        set_given(&mut m.minimum_activation, self.minimum_activation);
        if let Some(v) = self.ignore_tendon_compliance {
            m.ignore_tendon_compliance = v;
        }
        m
    }
}

/// A force element with where it came from.
#[derive(Clone, Debug)]
pub struct OsimForce {
    pub element: ForceElement,
    pub opensim_type: String,
    pub line: usize,
    pub applies_force: bool,
}

/// A metabolics probe of the ProbeSet (`Umberger2010MuscleMetabolicsProbe` or
/// `Bhargava2004MuscleMetabolicsProbe`) as the file gives it; `None` = absent, i.e. OpenSim's
/// default. [`MetabolicsProbe::to_metabolics`] makes the `cadence_model` probe.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MetabolicsProbe {
    pub name: String,
    /// `Umberger2010MuscleMetabolicsProbe` or `Bhargava2004MuscleMetabolicsProbe`.
    pub opensim_type: String,
    pub line: usize,
    pub enabled: Option<bool>,
    pub probe_operation: Option<String>,
    /// Scales the probe's output (`Probe::gain`), not the rates.
    pub gain: Option<f64>,
    /// Umberger 2010 only.
    pub activation_maintenance_rate_on: Option<bool>,
    /// Bhargava 2004 only.
    pub activation_rate_on: Option<bool>,
    /// Bhargava 2004 only.
    pub maintenance_rate_on: Option<bool>,
    pub shortening_rate_on: Option<bool>,
    pub basal_rate_on: Option<bool>,
    pub mechanical_work_rate_on: Option<bool>,
    pub enforce_minimum_heat_rate_per_muscle: Option<bool>,
    /// Umberger 2010 only.
    pub aerobic_factor: Option<f64>,
    pub basal_coefficient: Option<f64>,
    pub basal_exponent: Option<f64>,
    pub muscle_effort_scaling_factor: Option<f64>,
    /// Umberger 2010 only.
    pub use_bhargava_recruitment_model: Option<bool>,
    pub include_negative_mechanical_work: Option<bool>,
    pub forbid_negative_total_power: Option<bool>,
    /// Bhargava 2004 only.
    pub use_force_dependent_shortening_prop_constant: Option<bool>,
    /// Bhargava 2004 only: `normalized_fiber_length_dependence_on_maintenance_rate`.
    pub fiber_length_dependence: Option<Function1>,
    pub report_total_metabolics_only: Option<bool>,
    pub muscles: Vec<MetabolicsMuscle>,
    /// Why OpenSim 4.6 would disable the probe when connecting it to the model (a muscle it names
    /// is missing, or a parameter is out of range), if it would.
    pub disabled_by_opensim: Option<String>,
}

/// One muscle's entry of a probe's MetabolicMuscleParameterSet.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MetabolicsMuscle {
    /// The muscle's name.
    pub name: String,
    pub line: usize,
    pub ratio_slow_twitch_fibers: Option<f64>,
    pub use_provided_muscle_mass: Option<bool>,
    pub provided_muscle_mass: Option<f64>,
    pub specific_tension: Option<f64>,
    pub density: Option<f64>,
    /// Bhargava 2004 only (W/kg).
    pub activation_constant_slow_twitch: Option<f64>,
    pub activation_constant_fast_twitch: Option<f64>,
    pub maintenance_constant_slow_twitch: Option<f64>,
    pub maintenance_constant_fast_twitch: Option<f64>,
}

const PROBE_TYPES: [&str; 2] = ["Umberger2010MuscleMetabolicsProbe", "Bhargava2004MuscleMetabolicsProbe"];

impl MetabolicsProbe {
    /// True when OpenSim 4.6 computes this probe: enabled, and not disabled on connection.
    pub fn active(&self) -> bool {
        self.enabled != Some(false) && self.disabled_by_opensim.is_none()
    }

    /// The probe as `cadence_model` computes it, over `muscles` (the model's muscles, found by
    /// name), with OpenSim 4.6's defaults for what the file leaves out. An entry whose muscle
    /// is not in `muscles` (a muscle that applies no force) is left out.
    pub fn to_metabolics(&self, muscles: &[Muscle]) -> Result<Metabolics, String> {
        use cadence_model::metabolics as mb;
        let model = if self.opensim_type == PROBE_TYPES[0] {
            let d = mb::Umberger2010::default();
            mb::MetabolicModel::Umberger2010(mb::Umberger2010 {
                activation_maintenance_rate_on: self.activation_maintenance_rate_on.unwrap_or(d.activation_maintenance_rate_on),
                shortening_rate_on: self.shortening_rate_on.unwrap_or(d.shortening_rate_on),
                basal_rate_on: self.basal_rate_on.unwrap_or(d.basal_rate_on),
                mechanical_work_rate_on: self.mechanical_work_rate_on.unwrap_or(d.mechanical_work_rate_on),
                enforce_minimum_heat_rate_per_muscle: self.enforce_minimum_heat_rate_per_muscle.unwrap_or(d.enforce_minimum_heat_rate_per_muscle),
                aerobic_factor: self.aerobic_factor.unwrap_or(d.aerobic_factor),
                basal_coefficient: self.basal_coefficient.unwrap_or(d.basal_coefficient),
                basal_exponent: self.basal_exponent.unwrap_or(d.basal_exponent),
                muscle_effort_scaling_factor: self.muscle_effort_scaling_factor.unwrap_or(d.muscle_effort_scaling_factor),
                use_bhargava_recruitment_model: self.use_bhargava_recruitment_model.unwrap_or(d.use_bhargava_recruitment_model),
                include_negative_mechanical_work: self.include_negative_mechanical_work.unwrap_or(d.include_negative_mechanical_work),
                forbid_negative_total_power: self.forbid_negative_total_power.unwrap_or(d.forbid_negative_total_power),
            })
        } else {
            let d = mb::Bhargava2004::default();
            let curve = match &self.fiber_length_dependence {
                None => d.fiber_length_dependence.clone(),
                Some(Function1::Spline(s)) if s.c.iter().chain(&s.d).all(|v| *v == 0.0) => s.clone(),
                Some(_) => return Err("normalized_fiber_length_dependence_on_maintenance_rate must be a PiecewiseLinearFunction".into()),
            };
            mb::MetabolicModel::Bhargava2004(mb::Bhargava2004 {
                activation_rate_on: self.activation_rate_on.unwrap_or(d.activation_rate_on),
                maintenance_rate_on: self.maintenance_rate_on.unwrap_or(d.maintenance_rate_on),
                shortening_rate_on: self.shortening_rate_on.unwrap_or(d.shortening_rate_on),
                basal_rate_on: self.basal_rate_on.unwrap_or(d.basal_rate_on),
                mechanical_work_rate_on: self.mechanical_work_rate_on.unwrap_or(d.mechanical_work_rate_on),
                enforce_minimum_heat_rate_per_muscle: self.enforce_minimum_heat_rate_per_muscle.unwrap_or(d.enforce_minimum_heat_rate_per_muscle),
                fiber_length_dependence: curve,
                use_force_dependent_shortening_prop_constant: self
                    .use_force_dependent_shortening_prop_constant
                    .unwrap_or(d.use_force_dependent_shortening_prop_constant),
                basal_coefficient: self.basal_coefficient.unwrap_or(d.basal_coefficient),
                basal_exponent: self.basal_exponent.unwrap_or(d.basal_exponent),
                muscle_effort_scaling_factor: self.muscle_effort_scaling_factor.unwrap_or(d.muscle_effort_scaling_factor),
                include_negative_mechanical_work: self.include_negative_mechanical_work.unwrap_or(d.include_negative_mechanical_work),
                forbid_negative_total_power: self.forbid_negative_total_power.unwrap_or(d.forbid_negative_total_power),
            })
        };
        let mut out = Metabolics { name: self.name.clone(), model, muscles: vec![] };
        for e in &self.muscles {
            let Some(k) = muscles.iter().position(|m| m.name == e.name) else { continue };
            let mut p = mb::MetabolicMuscle::new(k, e.ratio_slow_twitch_fibers.unwrap_or(0.5));
            p.mass = if e.use_provided_muscle_mass == Some(true) {
                mb::MuscleMass::Provided(e.provided_muscle_mass.unwrap_or(f64::NAN))
            } else {
                mb::MuscleMass::FromForce {
                    specific_tension: e.specific_tension.unwrap_or(mb::DEFAULT_SPECIFIC_TENSION),
                    density: e.density.unwrap_or(mb::DEFAULT_DENSITY),
                }
            };
            let set = |v: &mut f64, o: Option<f64>| *v = o.unwrap_or(*v);
            set(&mut p.activation_constant_slow_twitch, e.activation_constant_slow_twitch);
            set(&mut p.activation_constant_fast_twitch, e.activation_constant_fast_twitch);
            set(&mut p.maintenance_constant_slow_twitch, e.maintenance_constant_slow_twitch);
            set(&mut p.maintenance_constant_fast_twitch, e.maintenance_constant_fast_twitch);
            out.muscles.push(p);
        }
        Ok(out)
    }
}

/// What the ForceSet and ProbeSet hold.
#[derive(Clone, Debug, Default)]
pub struct Forces {
    pub muscles: Vec<OsimMuscle>,
    pub forces: Vec<OsimForce>,
    pub probes: Vec<MetabolicsProbe>,
}

/// `Schutte1993Muscle` is OpenSim 3's name for `Schutte1993Muscle_Deprecated`.
const MUSCLE_TYPES: [&str; 5] = ["Millard2012EquilibriumMuscle", "Thelen2003Muscle", "DeGrooteFregly2016Muscle", "Schutte1993Muscle_Deprecated", "Schutte1993Muscle"];

/// The other force types [`read_forces`] turns into model forces.
const FORCE_TYPES: [&str; 13] = [
    "PointToPointSpring",
    "PrescribedForce",
    "CoordinateLimitForce",
    "CoordinateActuator",
    "ActivationCoordinateActuator",
    "PointActuator",
    "TorqueActuator",
    "SmoothSphereHalfSpaceForce",
    "HuntCrossleyForce",
    "PathSpring",
    "PathActuator",
    "ExpressionBasedCoordinateForce",
    "BushingForce",
];

/// A muscle or force type the reader reads, wherever the model holds it: in the ForceSet or in
/// the model's own components.
pub fn is_read_force(tag: &str) -> bool {
    MUSCLE_TYPES.contains(&tag) || FORCE_TYPES.contains(&tag)
}

/// Read the ForceSet (and the ProbeSet).
pub fn read_forces<'b, 'i>(ctx: &PathContext<'_, 'b, 'i>, motion: &[MotionType], report: &mut Report) -> Result<Forces, Error> {
    let x = ctx.x;
    let mut out = Forces::default();
    // Muscles and other forces share one namespace (OpenSim's ForceSet). A 4.x model may also
    // hold forces in its own <components> list (Moco's 2D gait model does): OpenSim applies
    // them as it applies the ForceSet's.
    let mut names = Names::new("force");
    let in_components = Xml::child(ctx.model, "components").into_iter().flat_map(Xml::elements).filter(|c| is_read_force(c.tag_name().name()));
    for node in Xml::child(ctx.model, "ForceSet").into_iter().flat_map(set_objects).chain(in_components) {
        let tag = node.tag_name().name();
        let name = x.name(node)?.to_string();
        names.claim(x, node, &name)?;
        let applies_force = match ctx.dialect {
            Dialect::V3 => !x.boolean(node, "isDisabled", false)?,
            Dialect::V4 => x.boolean(node, "appliesForce", true)? && !x.boolean(node, "isDisabled", false)?,
        };
        if !applies_force {
            report.warnings.push(Note { element: tag.into(), name: name.clone(), line: x.line(node), note: "disabled in the file; read but it applies no force".into() });
        }
        if MUSCLE_TYPES.contains(&tag) {
            out.muscles.push(read_muscle(ctx, node, &name, applies_force, report)?);
            continue;
        }
        let element = match tag {
            "PointToPointSpring" => {
                let (b1, o1) = ctx.frame(node, "body1", "socket_body1", report)?;
                let (b2, o2) = ctx.frame(node, "body2", "socket_body2", report)?;
                ForceElement::PointToPointSpring(PointToPointSpring {
                    name: name.clone(),
                    body1: b1,
                    point1: o1.apply(&Vec3(x.fixed(node, "point1", Some([0.0; 3]))?)).0,
                    body2: b2,
                    point2: o2.apply(&Vec3(x.fixed(node, "point2", Some([0.0; 3]))?)).0,
                    stiffness: finite_non_negative(x, node, "stiffness", Some(1.0))?,
                    rest_length: finite_non_negative(x, node, "rest_length", Some(0.0))?,
                })
            }
            "PrescribedForce" => {
                let (body, frame) = ctx.frame(node, "body", "socket_frame", report)?;
                ForceElement::PrescribedForce(PrescribedForce {
                    name: name.clone(),
                    body,
                    frame,
                    point_is_global: x.boolean(node, "pointIsGlobal", false)?,
                    force_is_global: x.boolean(node, "forceIsGlobal", true)?,
                    force: function_triple(x, node, "forceFunctions")?,
                    point: function_triple(x, node, "pointFunctions")?,
                    torque: function_triple(x, node, "torqueFunctions")?,
                })
            }
            "CoordinateLimitForce" => {
                let c = named_coordinate(ctx, node, "coordinate")?;
                // OpenSim's properties are in degrees for rotational coordinates.
                let w = if motion.get(c) == Some(&MotionType::Rotational) { std::f64::consts::PI / 180.0 } else { 1.0 };
                ForceElement::CoordinateLimitForce(CoordinateLimitForce {
                    name: name.clone(),
                    coordinate: c,
                    upper_limit: x.scalar(node, "upper_limit", Some(0.0))? * w,
                    upper_stiffness: x.scalar(node, "upper_stiffness", Some(1.0))? / w,
                    lower_limit: x.scalar(node, "lower_limit", Some(0.0))? * w,
                    lower_stiffness: x.scalar(node, "lower_stiffness", Some(1.0))? / w,
                    damping: x.scalar(node, "damping", Some(0.001))? / w,
                    transition: finite_positive(x, node, "transition", Some(0.1))? * w,
                })
            }
            "CoordinateActuator" | "ActivationCoordinateActuator" => ForceElement::CoordinateActuator(CoordinateActuator {
                name: name.clone(),
                coordinate: named_coordinate(ctx, node, "coordinate")?,
                optimal_force: x.scalar(node, "optimal_force", Some(1.0))?,
                control_range: control_range(x, node, [f64::NEG_INFINITY, f64::INFINITY])?,
                // OpenSim's defaults: 0.01 s and 0.5.
                activation: match tag {
                    "ActivationCoordinateActuator" => Some(ActuatorActivation {
                        time_constant: finite_positive(x, node, "activation_time_constant", Some(0.01))?,
                        default_activation: x.scalar(node, "default_activation", Some(0.5))?,
                    }),
                    _ => None,
                },
            }),
            "PointActuator" => {
                let body_name = Xml::text(node, "body").filter(|s| !s.is_empty()).ok_or_else(|| x.err(node, "missing <body>"))?;
                let body = ctx.body_index(node, &super::frames::BodyRef::Named(body_name.rsplit('/').next().unwrap_or(body_name).to_string()))?;
                ForceElement::PointActuator(PointActuator {
                    name: name.clone(),
                    body,
                    point: x.fixed(node, "point", Some([0.0; 3]))?,
                    point_is_global: x.boolean(node, "point_is_global", false)?,
                    direction: nonzero_direction(x, node, "direction", [1.0, 0.0, 0.0])?,
                    force_is_global: x.boolean(node, "force_is_global", false)?,
                    optimal_force: x.scalar(node, "optimal_force", Some(1.0))?,
                    control_range: control_range(x, node, [f64::NEG_INFINITY, f64::INFINITY])?,
                })
            }
            "TorqueActuator" => {
                let (a, oa) = ctx.frame(node, "bodyA", "socket_bodyA", report)?;
                let (b, _) = ctx.frame(node, "bodyB", "socket_bodyB", report)?;
                let global = x.boolean(node, "torque_is_global", true)?;
                let mut axis = nonzero_direction(x, node, "axis", [0.0, 0.0, 1.0])?;
                if !global {
                    axis = oa.rot.mul_vec(&Vec3(axis)).0;
                }
                ForceElement::TorqueActuator(TorqueActuator {
                    name: name.clone(),
                    body_a: a,
                    body_b: b,
                    axis,
                    torque_is_global: global,
                    optimal_force: x.scalar(node, "optimal_force", Some(1.0))?,
                    control_range: control_range(x, node, [f64::NEG_INFINITY, f64::INFINITY])?,
                })
            }
            "SmoothSphereHalfSpaceForce" => ForceElement::SmoothSphereHalfSpaceForce(smooth_contact(ctx, node, &name, report)?),
            // OpenSim leaves a PathSpring's resting length, stiffness and dissipation NaN unless
            // the file gives them, so they are required; a PathActuator's optimal force is 1.
            "PathSpring" => ForceElement::PathSpring(PathSpring {
                name: name.clone(),
                path: read_path(ctx, node, report)?,
                resting_length: finite_non_negative(x, node, "resting_length", None)?,
                stiffness: finite_non_negative(x, node, "stiffness", None)?,
                dissipation: finite_non_negative(x, node, "dissipation", None)?,
            }),
            "BushingForce" => {
                // 4.x: sockets to two frames; 3.x: body names with a location and orientation.
                let mut frame = |k: u8| -> Result<(usize, Transform<f64>), Error> {
                    let (b, offset) = ctx.frame(node, &format!("body_{k}"), &format!("socket_frame{k}"), report)?;
                    let local = Transform::from_xyz(
                        x.fixed(node, &format!("location_body_{k}"), Some([0.0; 3]))?,
                        x.fixed(node, &format!("orientation_body_{k}"), Some([0.0; 3]))?,
                    );
                    Ok((b, offset.compose(&local)))
                };
                let frames = [frame(1)?, frame(2)?];
                let vec3 = |tag: &str| x.fixed(node, tag, Some([0.0; 3]));
                ForceElement::BushingForce(BushingForce {
                    name: name.clone(),
                    frames,
                    rotational_stiffness: vec3("rotational_stiffness")?,
                    translational_stiffness: vec3("translational_stiffness")?,
                    rotational_damping: vec3("rotational_damping")?,
                    translational_damping: vec3("translational_damping")?,
                })
            }
            "ExpressionBasedCoordinateForce" => {
                let coordinate = named_coordinate(ctx, node, "coordinate")?;
                let e = x.required(node, "expression")?;
                let text = e.text().unwrap_or("").trim().to_string();
                let expression = Expression::parse(&text, &["q", "qdot"]).map_err(|m| x.err_in(node, e, format!("{m}: '{text}'")))?;
                ForceElement::ExpressionBasedCoordinateForce(ExpressionCoordinateForce { name: name.clone(), coordinate, text, expression })
            }
            "PathActuator" => ForceElement::PathActuator(PathActuator {
                name: name.clone(),
                path: read_path(ctx, node, report)?,
                optimal_force: x.scalar(node, "optimal_force", Some(1.0))?,
                control_range: control_range(x, node, [f64::NEG_INFINITY, f64::INFINITY])?,
            }),
            "HuntCrossleyForce" => match hunt_crossley(ctx, node, &name, report)? {
                Ok(f) => ForceElement::HuntCrossleyForce(f),
                Err(why) => {
                    report.unsupported.push(Note { element: tag.into(), name: name.clone(), line: x.line(node), note: format!("{why}: it is left out of the model") });
                    continue;
                }
            },
            _ => {
                report.unsupported.push(Note {
                    element: tag.into(),
                    name: name.clone(),
                    line: x.line(node),
                    note: "force type not supported: it is left out of the model".into(),
                });
                continue;
            }
        };
        out.forces.push(OsimForce { element, opensim_type: tag.to_string(), line: x.line(node), applies_force });
    }
    for node in Xml::child(ctx.model, "ProbeSet").into_iter().flat_map(set_objects) {
        let tag = node.tag_name().name();
        if PROBE_TYPES.contains(&tag) {
            out.probes.push(read_metabolics(x, node, &out.muscles, report)?);
        } else {
            report.ignored.push(Note {
                element: tag.into(),
                name: node.attribute("name").unwrap_or("").into(),
                line: x.line(node),
                note: "probe type not read (probes do not change the dynamics)".into(),
            });
        }
    }
    Ok(out)
}

fn finite_non_negative(x: &Xml, node: N, tag: &str, default: Option<f64>) -> Result<f64, Error> {
    let v = x.scalar(node, tag, default)?;
    if v < 0.0 {
        let c = Xml::child(node, tag).expect("a value was read");
        return Err(x.err_in(node, c, format!("must be >= 0, found {v}")));
    }
    Ok(v)
}

fn finite_positive(x: &Xml, node: N, tag: &str, default: Option<f64>) -> Result<f64, Error> {
    let v = x.scalar(node, tag, default)?;
    if v <= 0.0 {
        return Err(match Xml::child(node, tag) {
            Some(c) => x.err_in(node, c, format!("must be > 0, found {v}")),
            None => x.err(node, format!("<{tag}> must be > 0, found {v}")),
        });
    }
    Ok(v)
}

fn nonzero_direction(x: &Xml, node: N, tag: &str, default: [f64; 3]) -> Result<[f64; 3], Error> {
    let v = x.fixed(node, tag, Some(default))?;
    if v.iter().all(|c| *c == 0.0) {
        return Err(match Xml::child(node, tag) {
            Some(c) => x.err_in(node, c, "the direction is the zero vector"),
            None => x.err(node, format!("missing <{tag}>")),
        });
    }
    Ok(v)
}

fn control_range(x: &Xml, node: N, default: [f64; 2]) -> Result<[f64; 2], Error> {
    let lo = match Xml::text(node, "min_control") {
        Some(t) if t.eq_ignore_ascii_case("-inf") || t.eq_ignore_ascii_case("-infinity") => f64::NEG_INFINITY,
        Some(_) => x.scalar(node, "min_control", None)?,
        None => default[0],
    };
    let hi = match Xml::text(node, "max_control") {
        Some(t) if t.eq_ignore_ascii_case("inf") || t.eq_ignore_ascii_case("infinity") => f64::INFINITY,
        Some(_) => x.scalar(node, "max_control", None)?,
        None => default[1],
    };
    if lo > hi {
        return Err(x.err(node, format!("min_control {lo} exceeds max_control {hi}")));
    }
    Ok([lo, hi])
}

/// A coordinate named by a property (both dialects use the plain name here).
fn named_coordinate(ctx: &PathContext, node: N, tag: &str) -> Result<usize, Error> {
    let x = ctx.x;
    let c = x.required(node, tag)?;
    let text = c.text().unwrap_or("").trim();
    let name = text.rsplit('/').next().unwrap_or(text);
    ctx.mb.coordinate_index(name).ok_or_else(|| x.err_in(node, c, format!("no coordinate '{name}' in the model")))
}

/// The three functions of a `<FunctionSet name="...">` (or a `<tag>` property holding one);
/// `None` unless all three are given (OpenSim applies the group only then).
fn function_triple(x: &Xml, node: N, name: &str) -> Result<Option<[Function1; 3]>, Error> {
    let set = Xml::elements(node).find(|c| (c.tag_name().name() == "FunctionSet" && c.attribute("name") == Some(name)) || c.tag_name().name() == name);
    let Some(set) = set else { return Ok(None) };
    let set = if set.tag_name().name() == name { Xml::child(set, "FunctionSet").unwrap_or(set) } else { set };
    let funcs: Vec<N> = set_objects(set).collect();
    match funcs.len() {
        0 => Ok(None),
        3 => Ok(Some([parse_function(x, funcs[0])?, parse_function(x, funcs[1])?, parse_function(x, funcs[2])?])),
        n => Err(x.err_in(node, set, format!("expected 3 functions (x, y, z), found {n}"))),
    }
}

fn opt_f64(x: &Xml, node: N, tag: &str) -> Result<Option<f64>, Error> {
    match x.numbers(node, tag)? {
        None => Ok(None),
        Some(v) if v.len() == 1 => Ok(Some(v[0])),
        Some(v) => {
            let c = Xml::child(node, tag).expect("read above");
            Err(x.err_in(node, c, format!("expected one number, found {}", v.len())))
        }
    }
}

fn opt_bool(x: &Xml, node: N, tag: &str) -> Result<Option<bool>, Error> {
    if Xml::child(node, tag).is_none() {
        return Ok(None);
    }
    x.boolean(node, tag, false).map(Some)
}

fn read_muscle<'b, 'i>(ctx: &PathContext<'_, 'b, 'i>, node: N<'b, 'i>, name: &str, applies_force: bool, report: &mut Report) -> Result<OsimMuscle, Error> {
    let x = ctx.x;
    let tag = node.tag_name().name();
    let path = read_path(ctx, node, report)?;
    // Architecture, with OpenSim's defaults (Muscle base class).
    let fmax = finite_positive(x, node, "max_isometric_force", Some(1000.0))?;
    let lopt = finite_positive(x, node, "optimal_fiber_length", Some(0.1))?;
    let lts = finite_positive(x, node, "tendon_slack_length", Some(0.2))?;
    // Up to Version 20301 (OpenSim 2.3.1) the property was `pennation_angle`.
    let pennation = ctx.property_name(node, "pennation_angle", "pennation_angle_at_optimal", 20301);
    let alpha = x.scalar(node, pennation, Some(0.0))?;
    if !(0.0..std::f64::consts::FRAC_PI_2).contains(&alpha) {
        let c = Xml::child(node, pennation).expect("a value was read");
        return Err(x.err_in(node, c, format!("must be in [0, pi/2), found {alpha}")));
    }
    let params = match tag {
        "DeGrooteFregly2016Muscle" => {
            let mut m = DeGrooteFregly2016::new(name, fmax, lopt, lts, alpha);
            if let Some(v) = opt_f64(x, node, "max_contraction_velocity")? {
                m.max_contraction_velocity = v;
            }
            if let Some(v) = opt_f64(x, node, "tendon_strain_at_one_norm_force")? {
                m.tendon_strain_at_one_norm_force = v;
            }
            if let Some(v) = opt_f64(x, node, "passive_fiber_strain_at_one_norm_force")? {
                m.passive_fiber_strain_at_one_norm_force = v;
            }
            if let Some(v) = opt_f64(x, node, "active_force_width_scale")? {
                m.active_force_width_scale = v;
            }
            if let Some(v) = opt_f64(x, node, "fiber_damping")? {
                m.fiber_damping = v;
            }
            if let Some(v) = opt_bool(x, node, "ignore_tendon_compliance")? {
                m.ignore_tendon_compliance = v;
            }
            if let Some(v) = opt_bool(x, node, "ignore_passive_fiber_force")? {
                m.ignore_passive_fiber_force = v;
            }
            m.validate().map_err(|e| x.err(node, e))?;
            MuscleParams::DeGrooteFregly2016(m)
        }
        "Millard2012EquilibriumMuscle" => {
            let curve = |tag: &str, props: &[&str]| -> Result<Vec<Option<f64>>, Error> {
                match Xml::child(node, tag) {
                    None => Ok(vec![None; props.len()]),
                    Some(c) => props.iter().map(|p| opt_f64(x, c, p)).collect(),
                }
            };
            let afl = curve("ActiveForceLengthCurve", &ACTIVE_FORCE_LENGTH_PROPS)?;
            let fv = curve("ForceVelocityCurve", &FORCE_VELOCITY_PROPS)?;
            let ffl = curve("FiberForceLengthCurve", &FIBER_FORCE_LENGTH_PROPS)?;
            let tfl = curve("TendonForceLengthCurve", &TENDON_FORCE_LENGTH_PROPS)?;
            MuscleParams::Millard2012(MillardParams {
                name: name.to_string(),
                max_isometric_force: fmax,
                optimal_fiber_length: lopt,
                tendon_slack_length: lts,
                pennation_angle_at_optimal: alpha,
                max_contraction_velocity: opt_f64(x, node, "max_contraction_velocity")?,
                fiber_damping: opt_f64(x, node, "fiber_damping")?,
                ignore_tendon_compliance: opt_bool(x, node, "ignore_tendon_compliance")?,
                ignore_activation_dynamics: opt_bool(x, node, "ignore_activation_dynamics")?,
                activation_time_constant: opt_f64(x, node, "activation_time_constant")?,
                deactivation_time_constant: opt_f64(x, node, "deactivation_time_constant")?,
                minimum_activation: opt_f64(x, node, "minimum_activation")?,
                maximum_pennation_angle: opt_f64(x, node, "maximum_pennation_angle")?,
                default_activation: opt_f64(x, node, "default_activation")?,
                default_fiber_length: opt_f64(x, node, "default_fiber_length")?,
                active_force_length: afl.try_into().expect("5 properties"),
                force_velocity: fv.try_into().expect("8 properties"),
                fiber_force_length: ffl.try_into().expect("5 properties"),
                tendon_force_length: tfl.try_into().expect("4 properties"),
            })
        }
        "Schutte1993Muscle_Deprecated" | "Schutte1993Muscle" => {
            let curve = |tag: &str| super::functions::function_property(x, node, tag);
            let m = Schutte1993 {
                name: name.to_string(),
                max_isometric_force: fmax,
                optimal_fiber_length: lopt,
                tendon_slack_length: lts,
                pennation_angle_at_optimal: alpha,
                max_contraction_velocity: finite_positive(x, node, "max_contraction_velocity", Some(10.0))?,
                time_scale: finite_positive(x, node, "time_scale", Some(0.1))?,
                activation1: x.scalar(node, "activation1", Some(7.667))?,
                activation2: finite_positive(x, node, "activation2", Some(1.459854))?,
                damping: finite_positive(x, node, "damping", Some(0.1))?,
                tendon_force_length_curve: curve("tendon_force_length_curve")?.unwrap_or_else(schutte_default_tendon_curve),
                active_force_length_curve: curve("active_force_length_curve")?.unwrap_or_else(schutte_default_active_curve),
                passive_force_length_curve: curve("passive_force_length_curve")?,
            };
            m.validate().map_err(|e| x.err(node, e))?;
            MuscleParams::Schutte1993(m)
        }
        _ => {
            // Thelen2003Muscle; OpenSim 3 spelled the activation time constants activation1/2
            // in older files (still "activation_time_constant" in 3.x and 4.x).
            MuscleParams::Thelen2003(ThelenParams {
                name: name.to_string(),
                max_isometric_force: fmax,
                optimal_fiber_length: lopt,
                tendon_slack_length: lts,
                pennation_angle_at_optimal: alpha,
                max_contraction_velocity: opt_f64(x, node, "max_contraction_velocity")?,
                fmax_tendon_strain: opt_f64(x, node, "FmaxTendonStrain")?,
                fmax_muscle_strain: opt_f64(x, node, "FmaxMuscleStrain")?,
                kshape_active: opt_f64(x, node, "KshapeActive")?,
                kshape_passive: opt_f64(x, node, "KshapePassive")?,
                af: opt_f64(x, node, "Af")?,
                flen: opt_f64(x, node, "Flen")?,
                fv_linear_extrap_threshold: opt_f64(x, node, "fv_linear_extrap_threshold")?,
                maximum_pennation_angle: opt_f64(x, node, "maximum_pennation_angle")?,
                activation_time_constant: opt_f64(x, node, "activation_time_constant")?,
                deactivation_time_constant: opt_f64(x, node, "deactivation_time_constant")?,
                minimum_activation: opt_f64(x, node, "minimum_activation")?,
                ignore_tendon_compliance: opt_bool(x, node, "ignore_tendon_compliance")?,
                ignore_activation_dynamics: opt_bool(x, node, "ignore_activation_dynamics")?,
                default_activation: opt_f64(x, node, "default_activation")?,
                default_fiber_length: opt_f64(x, node, "default_fiber_length")?,
            })
        }
    };
    let degroote_time_constants = [
        finite_positive(x, node, "activation_time_constant", Some(DEFAULT_ACTIVATION_TIME_CONSTANT))?,
        finite_positive(x, node, "deactivation_time_constant", Some(DEFAULT_DEACTIVATION_TIME_CONSTANT))?,
    ];
    Ok(OsimMuscle {
        name: name.to_string(),
        opensim_type: tag.to_string(),
        line: x.line(node),
        path,
        params,
        applies_force,
        control_range: control_range(x, node, [0.0, 1.0])?,
        degroote_time_constants,
    })
}

/// OpenSim 4.6's default Schutte1993Muscle_Deprecated tendon curve (normalised force against
/// strain; SimmSpline knots from Schutte1993Muscle_Deprecated::constructProperties), for files
/// that leave it out.
fn schutte_default_tendon_curve() -> Function1 {
    let x = [-10.0, -0.002, -0.001, 0.0, 0.00131, 0.00281, 0.00431, 0.00581, 0.00731, 0.00881, 0.0103, 0.0118, 0.0123, 9.2, 9.201, 9.202, 20.0];
    let y = [0.0, 0.0, 0.0, 0.0, 0.0108, 0.0257, 0.0435, 0.0652, 0.0915, 0.123, 0.161, 0.208, 0.227, 345.0, 345.0, 345.0, 345.0];
    Function1::Spline(super::functions::simm_spline(&x, &y).expect("OpenSim's knots"))
}

/// OpenSim 4.6's default Schutte1993Muscle_Deprecated active force-length curve (same source).
fn schutte_default_active_curve() -> Function1 {
    let x = [
        -5.307692, -4.307692, -1.923077, -0.884615, -0.269231, 0.230769, 0.461538, 0.52725, 0.62875, 0.71875, 0.86125, 1.045, 1.2175, 1.43875, 1.5, 1.615385, 2.0,
        2.961538, 3.692308, 5.461538, 9.901902,
    ];
    let y = [
        0.012188, 0.021899, 0.036466, 0.052493, 0.075312, 0.114158, 0.157859, 0.226667, 0.636667, 0.856667, 0.95, 0.993333, 0.77, 0.246667, 0.193821, 0.133252,
        0.072683, 0.044417, 0.036341, 0.021899, 0.007332,
    ];
    Function1::Spline(super::functions::simm_spline(&x, &y).expect("OpenSim's knots"))
}

/// A `SmoothSphereHalfSpaceForce` and the `ContactSphere` / `ContactHalfSpace` its sockets name.
/// The contact geometry element (ContactSphere, ContactHalfSpace, ...) named `name`.
fn contact_geometry<'b, 'i>(ctx: &PathContext<'_, 'b, 'i>, name: &str) -> Option<N<'b, 'i>> {
    ctx.model.descendants().find(|d| d.is_element() && d.tag_name().name().starts_with("Contact") && d.attribute("name") == Some(name) && d.parent_element().is_some_and(|p| p.tag_name().name() == "objects" || p.tag_name().name() == "components"))
}

fn sphere_and_half_space<'b, 'i>(ctx: &PathContext<'_, 'b, 'i>, sphere: N<'b, 'i>, half: N<'b, 'i>, report: &mut Report) -> Result<SphereOnHalfSpace, Error> {
    let x = ctx.x;
    let (sb, so) = ctx.frame(sphere, "body_name", "socket_frame", report)?;
    let (hb, ho) = ctx.frame(half, "body_name", "socket_frame", report)?;
    let sloc = x.fixed(sphere, "location", Some([0.0; 3]))?;
    let hs = Transform::from_xyz(x.fixed(half, "location", Some([0.0; 3]))?, x.fixed(half, "orientation", Some([0.0; 3]))?);
    Ok(SphereOnHalfSpace {
        sphere_body: sb,
        sphere_location: so.apply(&Vec3(sloc)).0,
        radius: finite_positive(x, sphere, "radius", None)?,
        half_space_body: hb,
        half_space_frame: ho.compose(&hs),
    })
}

fn smooth_contact<'b, 'i>(ctx: &PathContext<'_, 'b, 'i>, node: N<'b, 'i>, name: &str, report: &mut Report) -> Result<SmoothSphereHalfSpaceForce, Error> {
    let x = ctx.x;
    let geometry = |socket: &str, expected: &str| -> Result<N<'b, 'i>, Error> {
        let s = x.required(node, socket)?;
        let path = s.text().unwrap_or("").trim();
        let gname = path.rsplit('/').next().unwrap_or(path);
        let found = contact_geometry(ctx, gname).filter(|g| g.tag_name().name() == expected);
        found.ok_or_else(|| x.err_in(node, s, format!("no {expected} named '{gname}' in the model")))
    };
    let sphere = geometry("socket_sphere", "ContactSphere")?;
    let half = geometry("socket_half_space", "ContactHalfSpace")?;
    let geometry = sphere_and_half_space(ctx, sphere, half, report)?;
    let dissipation = x.scalar(node, "dissipation", Some(0.0))?;
    if dissipation <= 0.0 {
        let note = "dissipation <= 0: the Hunt-Crossley smoothing divides by it (OpenSim gives non-finite forces)";
        report.warnings.push(Note { element: "SmoothSphereHalfSpaceForce".into(), name: name.into(), line: x.line(node), note: note.into() });
    }
    Ok(SmoothSphereHalfSpaceForce {
        name: name.to_string(),
        geometry,
        stiffness: x.scalar(node, "stiffness", Some(1.0))?,
        dissipation,
        friction: friction(x, node, |tag| x.scalar(node, tag, Some(0.0)))?,
        constant_contact_force: finite_positive(x, node, "constant_contact_force", Some(1e-5))?,
        hertz_smoothing: x.scalar(node, "hertz_smoothing", Some(300.0))?,
        hunt_crossley_smoothing: x.scalar(node, "hunt_crossley_smoothing", Some(50.0))?,
    })
}

/// A HuntCrossleyForce: every geometry its parameter sets name, with that set's parameters,
/// and a contact for every pair of them on different bodies that Simbody's HuntCrossleyForce
/// computes (sphere on half-space, sphere on sphere; two half-spaces never meet; a mesh gets no
/// force from it). `Ok(Err)` (with the reason) when it names geometry of another kind, which
/// OpenSim reads but this reader does not represent.
fn hunt_crossley<'b, 'i>(ctx: &PathContext<'_, 'b, 'i>, node: N<'b, 'i>, name: &str, report: &mut Report) -> Result<Result<HuntCrossleyForce, String>, Error> {
    let x = ctx.x;
    let set = Xml::elements(node).find(|c| Xml::tag(*c) == "HuntCrossleyForce::ContactParametersSet");
    let params: Vec<N> = set.into_iter().flat_map(set_objects).collect();
    if params.is_empty() {
        return Ok(Err("no contact parameters (HuntCrossleyForce::ContactParametersSet is empty)".into()));
    }
    struct Surface<'b, 'i> {
        node: N<'b, 'i>,
        stiffness: f64,
        dissipation: f64,
        friction: [f64; 3],
    }
    let mut surfaces = vec![];
    for p in params {
        let non_negative = |tag: &str| -> Result<f64, Error> {
            let v = x.scalar(p, tag, Some(0.0))?;
            match Xml::child(p, tag) {
                Some(c) if v < 0.0 => Err(x.err_in(p, c, format!("must be >= 0, found {v}"))),
                _ => Ok(v),
            }
        };
        let (stiffness, dissipation) = (non_negative("stiffness")?, non_negative("dissipation")?);
        let friction = [non_negative("static_friction")?, non_negative("dynamic_friction")?, non_negative("viscous_friction")?];
        for g in Xml::text(p, "geometry").unwrap_or("").split_whitespace() {
            let gname = g.rsplit('/').next().unwrap_or(g);
            let c = Xml::child(p, "geometry").expect("it has names");
            let found = contact_geometry(ctx, gname).ok_or_else(|| x.err_in(p, c, format!("no contact geometry named '{gname}' in the model")))?;
            let tag = found.tag_name().name();
            if tag == "ContactMesh" {
                // Simbody's HuntCrossleyForce computes point contacts only; a mesh's contacts are
                // of another kind and get no force (checked against OpenSim 4.6).
                let note = format!("geometry '{gname}' is a ContactMesh: OpenSim's HuntCrossleyForce applies no force to mesh contacts (Simbody computes point contacts only), so it is left out, as OpenSim leaves it");
                report.warnings.push(Note { element: "HuntCrossleyForce".into(), name: name.to_string(), line: x.line(p), note });
                continue;
            }
            if tag != "ContactSphere" && tag != "ContactHalfSpace" {
                return Ok(Err(format!("geometry '{gname}' is a {tag}; only ContactSphere and ContactHalfSpace contacts are represented")));
            }
            surfaces.push(Surface { node: found, stiffness, dissipation, friction });
        }
    }
    let transition_velocity = finite_positive(x, node, "transition_velocity", Some(0.01))?;
    let sphere = |g: N<'b, 'i>, report: &mut Report| -> Result<(usize, [f64; 3], f64), Error> {
        let (b, offset) = ctx.frame(g, "body_name", "socket_frame", report)?;
        Ok((b, offset.apply(&Vec3(x.fixed(g, "location", Some([0.0; 3]))?)).0, finite_positive(x, g, "radius", None)?))
    };
    let mut contacts = vec![];
    for i in 0..surfaces.len() {
        for j in i + 1..surfaces.len() {
            let is_sphere = |s: &Surface| s.node.tag_name().name() == "ContactSphere";
            let (a, b) = match (is_sphere(&surfaces[i]), is_sphere(&surfaces[j])) {
                (false, false) => continue,
                (true, false) | (true, true) => (&surfaces[i], &surfaces[j]),
                (false, true) => (&surfaces[j], &surfaces[i]),
            };
            let geometry = if is_sphere(b) {
                let ((b1, c1, r1), (b2, c2, r2)) = (sphere(a.node, report)?, sphere(b.node, report)?);
                ContactPair::SphereSphere(SphereOnSphere { bodies: [b1, b2], centres: [c1, c2], radii: [r1, r2] })
            } else {
                ContactPair::SphereHalfSpace(sphere_and_half_space(ctx, a.node, b.node, report)?)
            };
            // Simbody skips two surfaces on one body.
            let [b1, b2] = geometry.bodies();
            if b1 == b2 {
                continue;
            }
            contacts.push(HuntCrossleyContact {
                geometry,
                stiffness: [a.stiffness, b.stiffness],
                dissipation: [a.dissipation, b.dissipation],
                friction: ContactFriction::combined(a.friction, b.friction, transition_velocity),
            });
        }
    }
    Ok(Ok(HuntCrossleyForce { name: name.to_string(), contacts }))
}

/// The friction coefficients (each read by `coefficient`) and the force's transition
/// velocity (OpenSim's default 0.01 m/s).
fn friction(x: &Xml, force: N, coefficient: impl Fn(&str) -> Result<f64, Error>) -> Result<ContactFriction, Error> {
    Ok(ContactFriction {
        static_friction: coefficient("static_friction")?,
        dynamic_friction: coefficient("dynamic_friction")?,
        viscous_friction: coefficient("viscous_friction")?,
        transition_velocity: finite_positive(x, force, "transition_velocity", Some(0.01))?,
        kink_smoothing: None,
    })
}

fn read_metabolics(x: &Xml, node: N, muscles: &[OsimMuscle], report: &mut Report) -> Result<MetabolicsProbe, Error> {
    let name = node.attribute("name").unwrap_or("").to_string();
    let mut p = MetabolicsProbe {
        name: name.clone(),
        opensim_type: node.tag_name().name().to_string(),
        line: x.line(node),
        enabled: opt_bool(x, node, "enabled")?,
        probe_operation: Xml::text(node, "probe_operation").map(str::to_string),
        gain: opt_f64(x, node, "gain")?,
        activation_maintenance_rate_on: opt_bool(x, node, "activation_maintenance_rate_on")?,
        activation_rate_on: opt_bool(x, node, "activation_rate_on")?,
        maintenance_rate_on: opt_bool(x, node, "maintenance_rate_on")?,
        shortening_rate_on: opt_bool(x, node, "shortening_rate_on")?,
        basal_rate_on: opt_bool(x, node, "basal_rate_on")?,
        mechanical_work_rate_on: opt_bool(x, node, "mechanical_work_rate_on")?,
        enforce_minimum_heat_rate_per_muscle: opt_bool(x, node, "enforce_minimum_heat_rate_per_muscle")?,
        aerobic_factor: opt_f64(x, node, "aerobic_factor")?,
        basal_coefficient: opt_f64(x, node, "basal_coefficient")?,
        basal_exponent: opt_f64(x, node, "basal_exponent")?,
        muscle_effort_scaling_factor: opt_f64(x, node, "muscle_effort_scaling_factor")?,
        use_bhargava_recruitment_model: opt_bool(x, node, "use_Bhargava_recruitment_model")?,
        include_negative_mechanical_work: opt_bool(x, node, "include_negative_mechanical_work")?,
        forbid_negative_total_power: opt_bool(x, node, "forbid_negative_total_power")?,
        use_force_dependent_shortening_prop_constant: opt_bool(x, node, "use_force_dependent_shortening_prop_constant")?,
        fiber_length_dependence: super::functions::function_property(x, node, "normalized_fiber_length_dependence_on_maintenance_rate")?,
        report_total_metabolics_only: opt_bool(x, node, "report_total_metabolics_only")?,
        muscles: vec![],
        disabled_by_opensim: None,
    };
    if let Some(op) = &p.probe_operation {
        const OPS: [&str; 7] = ["value", "integrate", "differentiate", "minimum", "minabs", "maximum", "maxabs"];
        if !OPS.contains(&op.as_str()) {
            let c = Xml::child(node, "probe_operation").expect("read above");
            return Err(x.err_in(node, c, format!("probe_operation must be one of {}, found '{op}'", OPS.join(", "))));
        }
    }
    let set = Xml::elements(node).find(|c| c.tag_name().name().ends_with("MetabolicMuscleParameterSet"));
    for m in set.into_iter().flat_map(set_objects) {
        let e = MetabolicsMuscle {
            name: x.name(m)?.to_string(),
            line: x.line(m),
            ratio_slow_twitch_fibers: opt_f64(x, m, "ratio_slow_twitch_fibers")?,
            use_provided_muscle_mass: opt_bool(x, m, "use_provided_muscle_mass")?,
            provided_muscle_mass: opt_f64(x, m, "provided_muscle_mass")?,
            specific_tension: opt_f64(x, m, "specific_tension")?,
            density: opt_f64(x, m, "density")?,
            activation_constant_slow_twitch: opt_f64(x, m, "activation_constant_slow_twitch")?,
            activation_constant_fast_twitch: opt_f64(x, m, "activation_constant_fast_twitch")?,
            maintenance_constant_slow_twitch: opt_f64(x, m, "maintenance_constant_slow_twitch")?,
            maintenance_constant_fast_twitch: opt_f64(x, m, "maintenance_constant_fast_twitch")?,
        };
        // What OpenSim 4.6 checks when it connects the probe: each failure disables the whole
        // probe (with a warning), so Cadence leaves the probe out of the model and says why.
        let ratio = e.ratio_slow_twitch_fibers.unwrap_or(0.5);
        let problem = match muscles.iter().find(|mu| mu.name == e.name) {
            None => Some("no muscle of this name in the ForceSet".to_string()),
            Some(_) if !(0.0..=1.0).contains(&ratio) => Some(format!("ratio_slow_twitch_fibers must be in [0, 1], found {ratio}")),
            Some(_) if e.use_provided_muscle_mass == Some(true) => match e.provided_muscle_mass {
                Some(kg) if kg > 0.0 => None,
                other => Some(format!("use_provided_muscle_mass is true but provided_muscle_mass is {other:?}, not a positive number (kg)")),
            },
            Some(_) => match (e.specific_tension.unwrap_or(1.0), e.density.unwrap_or(1.0)) {
                (t, d) if t > 0.0 && d > 0.0 => None,
                (t, d) => Some(format!("specific_tension ({t}) and density ({d}) must be positive")),
            },
        };
        if let Some(why) = problem {
            report.warnings.push(Note {
                element: m.tag_name().name().into(),
                name: e.name.clone(),
                line: e.line,
                note: format!("{why}: OpenSim 4.6 disables probe '{name}', so Cadence leaves it out"),
            });
            p.disabled_by_opensim.get_or_insert(format!("muscle '{}': {why}", e.name));
        } else if let Some(mu) = muscles.iter().find(|mu| mu.name == e.name && !mu.applies_force) {
            report.warnings.push(Note {
                element: m.tag_name().name().into(),
                name: mu.name.clone(),
                line: e.line,
                note: format!("the muscle applies no force, so it is not in the model and probe '{name}' leaves it out (OpenSim counts it)"),
            });
        }
        p.muscles.push(e);
    }
    if p.enabled == Some(false) {
        report.ignored.push(Note {
            element: p.opensim_type.clone(),
            name: name.clone(),
            line: p.line,
            note: "disabled probe: not in the model".into(),
        });
    }
    Ok(p)
}
