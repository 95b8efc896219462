//! Metabolic energy rate of muscles: heat and mechanical work, as OpenSim 4.6 computes them.
//!
//! One model per file, each written once and generic over the scalar:
//! - [`umberger2010`]: OpenSim's `Umberger2010MuscleMetabolicsProbe` (Umberger, Gerritsen &
//!   Martin 2003; Umberger 2010), with every switch of the probe;
//! - [`bhargava2004`]: OpenSim's `Bhargava2004MuscleMetabolicsProbe` (Bhargava, Pandy & Anderson
//!   2004), and its smoothed form, OpenSim's `Bhargava2004SmoothedMuscleMetabolics`, whose
//!   conditionals are tanh (or Huber) blends so that an optimiser can use it.
//!
//! A model sees a muscle only through [`MetabolicInput`] (built from the excitation and a
//! [`MuscleOutput`], whatever the muscle model) and the muscle's constants (maximal isometric
//! force, optimal fibre length, maximal contraction velocity), so every muscle model has every
//! metabolic model. Rates are in W (positive: energy spent); fibre velocity is positive when
//! the fibre lengthens, as in OpenSim.

pub mod bhargava2004;
pub mod umberger2010;

pub use bhargava2004::{Bhargava2004, Bhargava2004Smoothed, Smoothing};
pub use umberger2010::Umberger2010;

use crate::model::Muscle;
use crate::muscle::MuscleOutput;
use crate::scalar::Real;

/// What a metabolic model needs of a muscle at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetabolicInput<T> {
    /// Muscle excitation (OpenSim's `getControl`).
    pub excitation: T,
    pub activation: T,
    /// Fibre length over optimal fibre length.
    pub normalized_fiber_length: T,
    /// Fibre lengthening speed (m/s), negative when shortening.
    pub fiber_velocity: T,
    /// `F_max a fL fV` along the fibre (N).
    pub active_fiber_force: T,
    /// Passive fibre force along the fibre (N), damping included (OpenSim's
    /// `getPassiveFiberForce`).
    pub passive_fiber_force: T,
    /// Active force-length multiplier fL.
    pub active_force_length_multiplier: T,
}

impl<T: Real> MetabolicInput<T> {
    /// From the muscle model's output and the excitation.
    pub fn new(excitation: T, o: &MuscleOutput<T>) -> Self {
        MetabolicInput {
            excitation,
            activation: o.activation,
            normalized_fiber_length: o.normalized_fiber_length,
            fiber_velocity: o.fiber_velocity,
            active_fiber_force: o.active_fiber_force,
            passive_fiber_force: o.passive_fiber_force + o.damping_fiber_force,
            active_force_length_multiplier: o.active_force_length_multiplier,
        }
    }
}

/// One muscle's metabolic rate and its parts (W).
///
/// The parts a model's switches leave out of `total` are 0. `total` is the sum of the parts,
/// except where the model raises the total heat rate to its minimum of 1 W per kg of muscle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnergyRate<T> {
    /// Activation heat rate; for Umberger 2010, activation and maintenance heat together.
    pub activation: T,
    /// Maintenance heat rate; 0 for Umberger 2010 (its activation term holds it).
    pub maintenance: T,
    /// Shortening (and lengthening) heat rate, after any raise that keeps the total
    /// non-negative.
    pub shortening: T,
    /// Mechanical work rate of the contractile element.
    pub work: T,
    pub total: T,
}

impl<T: Real> EnergyRate<T> {
    pub fn zero() -> Self {
        EnergyRate { activation: T::zero(), maintenance: T::zero(), shortening: T::zero(), work: T::zero(), total: T::zero() }
    }
    /// Column names in the order of [`EnergyRate::values`].
    pub const COLUMNS: [&'static str; 5] = ["activation", "maintenance", "shortening", "work", "total"];
    pub fn values(&self) -> [f64; 5] {
        [self.activation.re(), self.maintenance.re(), self.shortening.re(), self.work.re(), self.total.re()]
    }
}

/// How a muscle's mass is found (OpenSim's `use_provided_muscle_mass`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MuscleMass {
    /// Given, kg.
    Provided(f64),
    /// `F_max / specific_tension * density * l_opt` (physiological cross-section times optimal
    /// fibre length). OpenSim's defaults: 0.25e6 N/m^2 and 1059.7 kg/m^3 (mammalian muscle).
    FromForce { specific_tension: f64, density: f64 },
}

/// OpenSim's default specific tension (N/m^2) and muscle density (kg/m^3).
pub const DEFAULT_SPECIFIC_TENSION: f64 = 0.25e6;
pub const DEFAULT_DENSITY: f64 = 1059.7;

impl Default for MuscleMass {
    fn default() -> Self {
        MuscleMass::FromForce { specific_tension: DEFAULT_SPECIFIC_TENSION, density: DEFAULT_DENSITY }
    }
}

/// A muscle's metabolic parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct MetabolicMuscle {
    /// Index into `Model::muscles`.
    pub muscle: usize,
    /// Fraction of slow-twitch fibres, in [0, 1] (OpenSim default 0.5).
    pub ratio_slow_twitch_fibers: f64,
    pub mass: MuscleMass,
    /// Bhargava 2004 heat constants (W/kg; defaults 40, 133, 74, 111 from Bhargava et al. 2004,
    /// as OpenSim's); Umberger 2010 does not use them.
    pub activation_constant_slow_twitch: f64,
    pub activation_constant_fast_twitch: f64,
    pub maintenance_constant_slow_twitch: f64,
    pub maintenance_constant_fast_twitch: f64,
}

impl MetabolicMuscle {
    /// OpenSim's defaults for muscle `muscle`.
    pub fn new(muscle: usize, ratio_slow_twitch_fibers: f64) -> Self {
        MetabolicMuscle {
            muscle,
            ratio_slow_twitch_fibers,
            mass: MuscleMass::default(),
            activation_constant_slow_twitch: 40.0,
            activation_constant_fast_twitch: 133.0,
            maintenance_constant_slow_twitch: 74.0,
            maintenance_constant_fast_twitch: 111.0,
        }
    }

    /// The muscle's mass (kg), as OpenSim's `setMuscleMass`.
    pub fn mass_kg(&self, m: &Muscle) -> f64 {
        match self.mass {
            MuscleMass::Provided(kg) => kg,
            MuscleMass::FromForce { specific_tension, density } => {
                m.max_isometric_force() / specific_tension * density * m.optimal_fiber_length()
            }
        }
    }

    fn validate(&self, muscles: &[Muscle], probe: &str) -> Result<(), String> {
        let name = muscles.get(self.muscle).map(|m| m.name.as_str()).ok_or_else(|| {
            format!("metabolics '{probe}': muscle index {} does not exist ({} muscles)", self.muscle, muscles.len())
        })?;
        let err = |what: String| Err(format!("metabolics '{probe}', muscle '{name}': {what}"));
        if !(0.0..=1.0).contains(&self.ratio_slow_twitch_fibers) {
            return err(format!("ratio_slow_twitch_fibers must be in [0, 1], found {}", self.ratio_slow_twitch_fibers));
        }
        match self.mass {
            MuscleMass::Provided(kg) if !(kg.is_finite() && kg > 0.0) => {
                return err(format!("provided_muscle_mass must be a positive number (kg), found {kg}"))
            }
            MuscleMass::FromForce { specific_tension, density }
                if !(specific_tension.is_finite() && specific_tension > 0.0 && density.is_finite() && density > 0.0) =>
            {
                return err(format!(
                    "specific_tension and density must be positive numbers (N/m^2, kg/m^3), found {specific_tension} and {density}"
                ))
            }
            _ => {}
        }
        for (k, v) in [
            ("activation_constant_slow_twitch", self.activation_constant_slow_twitch),
            ("activation_constant_fast_twitch", self.activation_constant_fast_twitch),
            ("maintenance_constant_slow_twitch", self.maintenance_constant_slow_twitch),
            ("maintenance_constant_fast_twitch", self.maintenance_constant_fast_twitch),
        ] {
            if !v.is_finite() {
                return err(format!("{k} must be finite, found {v}"));
            }
        }
        Ok(())
    }
}

/// The model that turns a muscle's state into heat and work.
#[derive(Clone, Debug, PartialEq)]
pub enum MetabolicModel {
    Umberger2010(Umberger2010),
    Bhargava2004(Bhargava2004),
    Bhargava2004Smoothed(Bhargava2004Smoothed),
}

impl MetabolicModel {
    /// (basal rate on, basal coefficient, basal exponent, muscle effort scaling factor). The
    /// smoothed Bhargava component always adds its basal rate.
    fn shared_settings(&self) -> (bool, f64, f64, f64) {
        match self {
            MetabolicModel::Umberger2010(u) => (u.basal_rate_on, u.basal_coefficient, u.basal_exponent, u.muscle_effort_scaling_factor),
            MetabolicModel::Bhargava2004(b) => (b.basal_rate_on, b.basal_coefficient, b.basal_exponent, b.muscle_effort_scaling_factor),
            MetabolicModel::Bhargava2004Smoothed(b) => (true, b.basal_coefficient, b.basal_exponent, b.muscle_effort_scaling_factor),
        }
    }
}

/// A metabolics probe: a model, its muscles and their parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Metabolics {
    pub name: String,
    pub model: MetabolicModel,
    pub muscles: Vec<MetabolicMuscle>,
}

/// The rate of every muscle of a probe and the total (W).
#[derive(Clone, Debug, PartialEq)]
pub struct MetabolicRates<T> {
    /// In the order of [`Metabolics::muscles`].
    pub muscles: Vec<EnergyRate<T>>,
    /// Whole-body basal rate (0 when the model's basal rate is off).
    pub basal: f64,
    /// Basal rate plus every muscle's total.
    pub total: T,
}

impl Metabolics {
    /// The rate of the probe's `k`-th muscle, `m` being that muscle of the model.
    pub fn muscle_rate<T: Real>(&self, k: usize, m: &Muscle, input: &MetabolicInput<T>) -> EnergyRate<T> {
        let p = &self.muscles[k];
        let c = MuscleConstants {
            max_isometric_force: m.max_isometric_force(),
            optimal_fiber_length: m.optimal_fiber_length(),
            max_contraction_velocity: m.max_contraction_velocity(),
            mass: p.mass_kg(m),
        };
        match &self.model {
            MetabolicModel::Umberger2010(u) => u.rate(p, &c, input),
            MetabolicModel::Bhargava2004(b) => b.rate(p, &c, input),
            MetabolicModel::Bhargava2004Smoothed(b) => b.rate(p, &c, input),
        }
    }

    /// Whole-body basal rate (W) for a body mass (kg): `basal_coefficient * mass^basal_exponent`
    /// when the model's basal rate is on. (OpenSim's smoothed Bhargava component always adds it
    /// to its total.)
    pub fn basal_rate(&self, body_mass: f64) -> f64 {
        let (on, c, e, _) = self.model.shared_settings();
        if on {
            c * body_mass.powf(e)
        } else {
            0.0
        }
    }

    /// Every muscle's rate and the total, from one input per probe muscle (in the order of
    /// [`Metabolics::muscles`]) and the model's muscles.
    pub fn rates<T: Real>(&self, muscles: &[Muscle], inputs: &[MetabolicInput<T>], body_mass: f64) -> MetabolicRates<T> {
        assert_eq!(inputs.len(), self.muscles.len(), "metabolics '{}': one input per muscle", self.name);
        let rates: Vec<EnergyRate<T>> =
            self.muscles.iter().zip(inputs).enumerate().map(|(k, (p, i))| self.muscle_rate(k, &muscles[p.muscle], i)).collect();
        let basal = self.basal_rate(body_mass);
        let total = rates.iter().fold(T::cst(basal), |s, r| s + r.total);
        MetabolicRates { muscles: rates, basal, total }
    }

    /// Check the parameters against the model's muscles; the message names the probe and muscle.
    pub fn validate(&self, muscles: &[Muscle]) -> Result<(), String> {
        for p in &self.muscles {
            p.validate(muscles, &self.name)?;
        }
        for (i, p) in self.muscles.iter().enumerate() {
            if self.muscles[..i].iter().any(|q| q.muscle == p.muscle) {
                return Err(format!("metabolics '{}': muscle '{}' is listed twice", self.name, muscles[p.muscle].name));
            }
        }
        let (_, c, e, s) = self.model.shared_settings();
        check_finite(&self.name, &[("basal_coefficient", c), ("basal_exponent", e), ("muscle_effort_scaling_factor", s)])?;
        match &self.model {
            MetabolicModel::Umberger2010(u) => check_finite(&self.name, &[("aerobic_factor", u.aerobic_factor)]),
            MetabolicModel::Bhargava2004(_) => Ok(()),
            MetabolicModel::Bhargava2004Smoothed(b) => b.validate(&self.name),
        }
    }
}

/// A muscle's constants as the metabolic models use them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MuscleConstants {
    pub max_isometric_force: f64,
    pub optimal_fiber_length: f64,
    /// Optimal fibre lengths per second.
    pub max_contraction_velocity: f64,
    /// kg.
    pub mass: f64,
}

/// Every value of `pairs` finite, else an error naming the probe and the key.
fn check_finite(probe: &str, pairs: &[(&str, f64)]) -> Result<(), String> {
    match pairs.iter().find(|(_, v)| !v.is_finite()) {
        Some((k, v)) => Err(format!("metabolics '{probe}': {k} must be finite, found {v}")),
        None => Ok(()),
    }
}
