//! OpenSim's constant-height ("fixed width") pennation model, `MuscleFixedWidthPennationModel`
//! (opensim-core `OpenSim/Actuators/MuscleFixedWidthPennationModel.cpp`), used by
//! Millard2012EquilibriumMuscle and Thelen2003Muscle.
//!
//! The fibre and the tendon direction span a parallelogram of constant height
//! `h = l_opt sin(alpha_opt)`: `sin(alpha) = h / l_M`. The pennation angle is capped at
//! `maximum_pennation_angle` (OpenSim default `acos(0.1)` = 1.4706 rad = 84.26 deg), which sets the
//! shortest fibre the model allows, `h / sin(alpha_max)` (1 % of `l_opt` when `alpha_max` is 0).

use super::curves::SIGNIFICANT_REAL;
use crate::scalar::Real;

/// Default `maximum_pennation_angle` of OpenSim 4.6 (`acos(0.1)`).
pub fn default_maximum_pennation_angle() -> f64 {
    0.1_f64.acos()
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedWidthPennation {
    pub optimal_fiber_length: f64,
    pub pennation_angle_at_optimal: f64,
    pub maximum_pennation_angle: f64,
    /// `h = l_opt sin(alpha_opt)`.
    pub height: f64,
    max_sin: f64,
    /// Fibre length at the maximum pennation angle.
    pub minimum_fiber_length: f64,
    /// Its projection on the tendon.
    pub minimum_fiber_length_along_tendon: f64,
}

/// Pennation angle with its sine and cosine.
#[derive(Clone, Copy, Debug)]
pub struct Pennation<T> {
    pub angle: T,
    pub sin: T,
    pub cos: T,
}

impl FixedWidthPennation {
    pub fn new(optimal_fiber_length: f64, pennation_angle_at_optimal: f64, maximum_pennation_angle: f64) -> Self {
        let height = optimal_fiber_length * pennation_angle_at_optimal.sin();
        let max_sin = maximum_pennation_angle.sin();
        let minimum_fiber_length =
            if maximum_pennation_angle > SIGNIFICANT_REAL { height / max_sin } else { optimal_fiber_length * 0.01 };
        FixedWidthPennation {
            optimal_fiber_length,
            pennation_angle_at_optimal,
            maximum_pennation_angle,
            height,
            max_sin,
            minimum_fiber_length,
            minimum_fiber_length_along_tendon: minimum_fiber_length * maximum_pennation_angle.cos(),
        }
    }

    /// Parameter ranges OpenSim enforces (extendFinalizeFromProperties); `owner` names the muscle.
    pub fn validate(&self, owner: &str) -> Result<(), String> {
        let p = self.pennation_angle_at_optimal;
        if !(0.0..=std::f64::consts::FRAC_PI_2 - SIGNIFICANT_REAL).contains(&p) {
            return Err(format!("muscle '{owner}': pennation_angle_at_optimal must be in [0, pi/2), found {p}"));
        }
        let m = self.maximum_pennation_angle;
        if !(m.is_finite() && (0.0..=std::f64::consts::FRAC_PI_2).contains(&m)) {
            return Err(format!("muscle '{owner}': maximum_pennation_angle must be in [0, pi/2], found {m}"));
        }
        Ok(())
    }

    /// calcPennationAngle: `asin(h / l_M)`, capped at the maximum angle; 0 for a muscle whose
    /// optimal pennation is below machine epsilon.
    pub fn pennation<T: Real>(&self, fiber_length: T) -> Pennation<T> {
        if self.pennation_angle_at_optimal > f64::EPSILON {
            if fiber_length.re() > self.minimum_fiber_length {
                let s = fiber_length.recip() * self.height;
                if s.re() < self.max_sin {
                    let c = (-(s * s) + 1.0).sqrt();
                    return Pennation { angle: s.atan2(c), sin: s, cos: c };
                }
            }
            let m = self.maximum_pennation_angle;
            return Pennation { angle: T::cst(m), sin: T::cst(m.sin()), cos: T::cst(m.cos()) };
        }
        Pennation { angle: T::zero(), sin: T::zero(), cos: T::one() }
    }

    /// calcFiberLength: the fibre length for a fibre projection `l_MT - l_T` on the tendon,
    /// `sqrt(h^2 + l_along^2)`, or the minimum fibre length when the projection is shorter than its
    /// minimum.
    pub fn fiber_length<T: Real>(&self, muscle_tendon_length: T, tendon_length: T) -> T {
        let along = muscle_tendon_length - tendon_length;
        if along.re() >= self.minimum_fiber_length_along_tendon {
            (along * along + self.height * self.height).sqrt()
        } else {
            T::cst(self.minimum_fiber_length)
        }
    }
}
