//! First-order muscle activation dynamics: how activation `a` follows excitation `e`.
//!
//! Two published forms, both with activation faster than deactivation and both scaling the
//! time constant with activation (`0.5 + 1.5 a`, Thelen 2003 after Winters 1995):
//! - [`activation_derivative`]: De Groote et al. 2016 (Ann Biomed Eng 44(10):2922-2936, activation
//!   dynamics in the supplement), a smooth (tanh) blend of the two time constants, as in OpenSim 4.6
//!   `DeGrooteFregly2016Muscle::computeStateVariableDerivatives`. Smooth, so it is the default
//!   for optimal control.
//! - [`first_order_activation_derivative`]: OpenSim `FirstOrderMuscleActivationDynamics`
//!   (Millard 2013) / `Thelen2003Muscle`, switching between the time constants at `e = a`; it
//!   is continuous but its derivative jumps there. Used by Park 2020-style explicit
//!   formulations.

use crate::scalar::Real;

/// Default activation time constant (s): De Groote 2016, OpenSim DeGrooteFregly2016Muscle.
pub const DEFAULT_ACTIVATION_TIME_CONSTANT: f64 = 0.015;
/// Default deactivation time constant (s): De Groote 2016, OpenSim DeGrooteFregly2016Muscle.
pub const DEFAULT_DEACTIVATION_TIME_CONSTANT: f64 = 0.060;
/// Default tanh steepness `b` of the De Groote 2016 switch (the paper's b = 0.1; OpenSim 4.6
/// hard-codes the same value as `tanhSteepness`). With b = 0.1 the blend moves only about
/// +-5 % away from an even mix of the two time constants over `e - a` in [-1, 1]; a larger `b`
/// (e.g. 10) gives a sharper activation/deactivation switch.
pub const DEFAULT_TANH_SMOOTHING: f64 = 0.1;

/// De Groote 2016 activation dynamics (supplement; as coded in OpenSim 4.6):
/// ```text
/// f     = 0.5 tanh(b (e - a))
/// z     = 0.5 + 1.5 a
/// da/dt = [ (f + 0.5) / (tau_act z) + (0.5 - f) z / tau_deact ] (e - a)
/// ```
/// `smoothing` is `b`.
pub fn activation_derivative<T: Real>(e: T, a: T, tau_act: f64, tau_deact: f64, smoothing: f64) -> T {
    let z = a * 1.5 + 0.5;
    let f = ((e - a) * smoothing).tanh() * 0.5;
    let rate = (f + 0.5) / (z * tau_act) + (-f + 0.5) * z / tau_deact;
    rate * (e - a)
}

/// OpenSim `FirstOrderMuscleActivationDynamics::calcActivationDerivative` (and
/// `Thelen2003Muscle`): `da/dt = (e - a) / tau` with `tau = tau_act (0.5 + 1.5 a)` when
/// `e > a` and `tau = tau_deact / (0.5 + 1.5 a)` otherwise. OpenSim also clamps `e` and `a` to
/// its valid interval first; that is left to the bounds of the problem here, because clamping
/// would zero the derivatives the optimiser needs.
pub fn first_order_activation_derivative<T: Real>(e: T, a: T, tau_act: f64, tau_deact: f64) -> T {
    let z = a * 1.5 + 0.5;
    if e.re() > a.re() {
        (e - a) / (z * tau_act)
    } else {
        (e - a) * z / tau_deact
    }
}

/// A choice of activation dynamics with its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ActivationDynamics {
    /// [`activation_derivative`].
    DeGroote2016 { tau_act: f64, tau_deact: f64, smoothing: f64 },
    /// [`first_order_activation_derivative`].
    FirstOrder { tau_act: f64, tau_deact: f64 },
    /// OpenSim's Schutte1993Muscle_Deprecated: `(e - a)(activation1 e + activation2) /
    /// time_scale` when `e >= a`, else `(e - a) activation2 / time_scale`.
    Schutte1993 { activation1: f64, activation2: f64, time_scale: f64 },
}

impl Default for ActivationDynamics {
    fn default() -> Self {
        ActivationDynamics::DeGroote2016 {
            tau_act: DEFAULT_ACTIVATION_TIME_CONSTANT,
            tau_deact: DEFAULT_DEACTIVATION_TIME_CONSTANT,
            smoothing: DEFAULT_TANH_SMOOTHING,
        }
    }
}

impl ActivationDynamics {
    /// `da/dt` for excitation `e` and activation `a`.
    pub fn derivative<T: Real>(&self, e: T, a: T) -> T {
        match *self {
            ActivationDynamics::DeGroote2016 { tau_act, tau_deact, smoothing } => {
                activation_derivative(e, a, tau_act, tau_deact, smoothing)
            }
            ActivationDynamics::FirstOrder { tau_act, tau_deact } => {
                first_order_activation_derivative(e, a, tau_act, tau_deact)
            }
            ActivationDynamics::Schutte1993 { activation1, activation2, time_scale } => {
                let rate = if e.re() >= a.re() { e * activation1 + activation2 } else { T::cst(activation2) };
                (e - a) * rate / time_scale
            }
        }
    }

    /// Check the parameters; `owner` (e.g. the muscle name) goes into the message.
    pub fn validate(&self, owner: &str) -> Result<(), String> {
        let (ta, td) = match *self {
            ActivationDynamics::DeGroote2016 { tau_act, tau_deact, smoothing } => {
                if !(smoothing.is_finite() && smoothing > 0.0) {
                    return Err(format!(
                        "'{owner}': activation tanh smoothing must be a finite number > 0, found {smoothing}"
                    ));
                }
                (tau_act, tau_deact)
            }
            ActivationDynamics::FirstOrder { tau_act, tau_deact } => (tau_act, tau_deact),
            ActivationDynamics::Schutte1993 { activation1, activation2, time_scale } => {
                if !(activation1.is_finite() && activation2.is_finite() && activation2 > 0.0 && time_scale.is_finite() && time_scale > 0.0) {
                    return Err(format!("'{owner}': activation1 must be finite, activation2 and time_scale positive, found {activation1}, {activation2}, {time_scale}"));
                }
                return Ok(());
            }
        };
        for (what, v) in [("activation_time_constant", ta), ("deactivation_time_constant", td)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("'{owner}': {what} must be a finite number > 0 s, found {v}"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_forms_rest_at_e_equals_a_and_activate_faster_than_they_deactivate() {
        for a in [0.0, 0.3, 1.0] {
            assert_eq!(activation_derivative(a, a, 0.015, 0.06, 0.1), 0.0);
            assert_eq!(first_order_activation_derivative(a, a, 0.015, 0.06), 0.0);
        }
        let up = first_order_activation_derivative(0.6, 0.5, 0.015, 0.06);
        let down = first_order_activation_derivative(0.4, 0.5, 0.015, 0.06);
        assert!(up > 0.0 && down < 0.0 && up > -down);
        let up = activation_derivative(0.6, 0.5, 0.015, 0.06, 10.0);
        let down = activation_derivative(0.4, 0.5, 0.015, 0.06, 10.0);
        assert!(up > 0.0 && down < 0.0 && up > -down);
    }

    #[test]
    fn validate_rejects_bad_time_constants() {
        let bad = ActivationDynamics::FirstOrder { tau_act: 0.0, tau_deact: 0.04 };
        let e = bad.validate("vasti_r").unwrap_err();
        assert!(e.contains("vasti_r") && e.contains("activation_time_constant"), "{e}");
        assert!(ActivationDynamics::default().validate("x").is_ok());
    }
}
