//! Muscle-tendon units: force from activation, muscle-tendon length and lengthening speed, and
//! (for a compliant tendon) the tendon state.
//!
//! Every model reports the same [`MuscleOutput`], so that `outputs.csv`, metabolic models and
//! plots do not depend on which muscle model produced the numbers.

pub mod convert;
pub mod curves;
pub mod degroote;
pub mod fiber_length;
pub mod millard;
pub mod pennation;
pub mod schutte;
pub mod thelen;

pub use degroote::{CurveConstants, CurveSet, DeGrooteFregly2016};

use crate::scalar::Real;

/// Everything a muscle evaluation knows, in SI units unless the name says "normalized".
///
/// Forces are tensile-positive. "Along tendon" means projected onto the line of action
/// (multiplied by the cosine of the pennation angle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MuscleOutput<T> {
    /// Activation the force was computed with.
    pub activation: T,
    /// Force the muscle-tendon unit applies to its path (N).
    pub tendon_force: T,
    /// `tendon_force / max_isometric_force`.
    pub normalized_tendon_force: T,
    /// Time derivative of the normalized tendon force (1/s); 0 for a rigid tendon.
    pub normalized_tendon_force_derivative: T,
    pub tendon_length: T,
    /// `tendon_length / tendon_slack_length`.
    pub normalized_tendon_length: T,
    /// Tendon lengthening speed (m/s).
    pub tendon_velocity: T,
    pub fiber_length: T,
    /// `fiber_length / optimal_fiber_length`.
    pub normalized_fiber_length: T,
    /// Fibre lengthening speed along the fibre (m/s); negative when shortening.
    pub fiber_velocity: T,
    /// `fiber_velocity / (max_contraction_velocity * optimal_fiber_length)`.
    pub normalized_fiber_velocity: T,
    /// Pennation angle (rad).
    pub pennation_angle: T,
    pub cos_pennation_angle: T,
    pub active_force_length_multiplier: T,
    pub passive_force_multiplier: T,
    pub force_velocity_multiplier: T,
    /// `F_max * a * fL * fV` along the fibre (N).
    pub active_fiber_force: T,
    /// Elastic passive force along the fibre (N).
    pub passive_fiber_force: T,
    /// Damping force along the fibre (N).
    pub damping_fiber_force: T,
    /// Total fibre force along the fibre (N).
    pub fiber_force: T,
    /// Total fibre force projected on the tendon (N).
    pub fiber_force_along_tendon: T,
    /// Normalized muscle-tendon equilibrium residual
    /// `(a fL fV + fPE + damping * v) cos(alpha) - f_t`; 0 for a rigid tendon, and 0 up to
    /// round-off for the explicit compliant form. The implicit form must drive it to 0.
    pub equilibrium_residual: T,
}

impl<T: Real> MuscleOutput<T> {
    /// Column names for tabular output, in the order of [`MuscleOutput::values`].
    pub const COLUMNS: [&'static str; 22] = [
        "activation",
        "tendon_force",
        "normalized_tendon_force",
        "normalized_tendon_force_derivative",
        "tendon_length",
        "normalized_tendon_length",
        "tendon_velocity",
        "fiber_length",
        "normalized_fiber_length",
        "fiber_velocity",
        "normalized_fiber_velocity",
        "pennation_angle",
        "cos_pennation_angle",
        "active_force_length_multiplier",
        "passive_force_multiplier",
        "force_velocity_multiplier",
        "active_fiber_force",
        "passive_fiber_force",
        "damping_fiber_force",
        "fiber_force",
        "fiber_force_along_tendon",
        "equilibrium_residual",
    ];

    /// Plain values, in the order of [`MuscleOutput::COLUMNS`].
    pub fn values(&self) -> [f64; 22] {
        [
            self.activation.re(),
            self.tendon_force.re(),
            self.normalized_tendon_force.re(),
            self.normalized_tendon_force_derivative.re(),
            self.tendon_length.re(),
            self.normalized_tendon_length.re(),
            self.tendon_velocity.re(),
            self.fiber_length.re(),
            self.normalized_fiber_length.re(),
            self.fiber_velocity.re(),
            self.normalized_fiber_velocity.re(),
            self.pennation_angle.re(),
            self.cos_pennation_angle.re(),
            self.active_force_length_multiplier.re(),
            self.passive_force_multiplier.re(),
            self.force_velocity_multiplier.re(),
            self.active_fiber_force.re(),
            self.passive_fiber_force.re(),
            self.damping_fiber_force.re(),
            self.fiber_force.re(),
            self.fiber_force_along_tendon.re(),
            self.equilibrium_residual.re(),
        ]
    }
}
