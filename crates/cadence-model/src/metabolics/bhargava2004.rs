//! Bhargava, Pandy & Anderson 2004 (J Biomech 37:81-88) muscle energetics, as OpenSim 4.6's
//! `Bhargava2004MuscleMetabolicsProbe` computes it ([`Bhargava2004`]) and as its
//! `Bhargava2004SmoothedMuscleMetabolics` does ([`Bhargava2004Smoothed`]); one formula serves
//! both, the conditionals being exact or smoothed.
//!
//! Per muscle of mass m (W), with r the slow-twitch fraction, u the excitation and a the
//! activation (both times the effort scaling factor), F_a and F_p the active and passive fibre
//! forces, F = F_a + F_p, F_iso = a fL F_max and v the fibre velocity:
//!
//! - recruitment: u_s = r sin(pi u/2), u_f = (1-r)(1 - cos(pi u/2));
//! - activation: m (A_s u_s + A_f u_f) (the decay function is 1, as in OpenSim);
//! - maintenance: m g(l) (M_s u_s + M_f u_f), g piecewise linear through (0, 0.5), (0.5, 0.5),
//!   (1, 1), (1.5, 0), and 0 beyond (OpenSim's default curve; the probe's is a property);
//! - shortening: -alpha v, alpha = 0.25 F when v <= 0 and 0 when lengthening, or with
//!   `use_force_dependent_shortening_prop_constant` 0.16 F_iso + 0.18 F when shortening and
//!   0.157 F when lengthening;
//! - work: -F_a v (0 while lengthening when negative work is excluded);
//! - `forbid_negative_total_power`: shortening heat raised by the deficit if the sum is < 0;
//! - `enforce_minimum_heat_rate_per_muscle`: heat >= 1 W/kg times m.
//!
//! The smoothed form (`use_smoothing`) replaces each conditional "left if c <= 0 else right"
//! by `left + (right - left) (1 + tanh(k c)) / 2` (k the velocity, power or heat-rate
//! smoothing, default 10) or by OpenSim's Huber-loss blend; its velocity conditionals see
//! v + 1e-16. Without `use_smoothing` it equals the probe's exact form with every rate on
//! (and the basal rate always added to the total).

use super::{EnergyRate, MetabolicInput, MetabolicMuscle, MuscleConstants};
use crate::function::CubicSpline;
use crate::scalar::Real;

/// OpenSim's `Bhargava2004MuscleMetabolicsProbe` settings; defaults are OpenSim 4.6's.
#[derive(Clone, Debug, PartialEq)]
pub struct Bhargava2004 {
    pub activation_rate_on: bool,
    pub maintenance_rate_on: bool,
    pub shortening_rate_on: bool,
    pub basal_rate_on: bool,
    pub mechanical_work_rate_on: bool,
    pub enforce_minimum_heat_rate_per_muscle: bool,
    /// `normalized_fiber_length_dependence_on_maintenance_rate` (piecewise linear).
    pub fiber_length_dependence: CubicSpline,
    pub use_force_dependent_shortening_prop_constant: bool,
    pub basal_coefficient: f64,
    pub basal_exponent: f64,
    pub muscle_effort_scaling_factor: f64,
    pub include_negative_mechanical_work: bool,
    pub forbid_negative_total_power: bool,
}

impl Default for Bhargava2004 {
    fn default() -> Self {
        Bhargava2004 {
            activation_rate_on: true,
            maintenance_rate_on: true,
            shortening_rate_on: true,
            basal_rate_on: true,
            mechanical_work_rate_on: true,
            enforce_minimum_heat_rate_per_muscle: true,
            fiber_length_dependence: CubicSpline::piecewise_linear(&[0.0, 0.5, 1.0, 1.5, 2.0], &[0.5, 0.5, 1.0, 0.0, 0.0])
                .expect("valid knots"),
            use_force_dependent_shortening_prop_constant: false,
            basal_coefficient: 1.2,
            basal_exponent: 1.0,
            muscle_effort_scaling_factor: 1.0,
            include_negative_mechanical_work: true,
            forbid_negative_total_power: true,
        }
    }
}

/// How the smoothed form blends its two sides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Smoothing {
    /// `left + (right - left) (1 + tanh(k c)) / 2`.
    Tanh,
    /// OpenSim's Huber-loss blend (the force-dependent shortening constant stays tanh).
    Huber,
}

/// OpenSim's `Bhargava2004SmoothedMuscleMetabolics` settings; defaults are OpenSim 4.6's
/// (`use_smoothing` is false there; [`Bhargava2004Smoothed::smoothed`] is the form for
/// optimisation).
#[derive(Clone, Debug, PartialEq)]
pub struct Bhargava2004Smoothed {
    pub enforce_minimum_heat_rate_per_muscle: bool,
    pub use_force_dependent_shortening_prop_constant: bool,
    pub basal_coefficient: f64,
    pub basal_exponent: f64,
    pub muscle_effort_scaling_factor: f64,
    pub include_negative_mechanical_work: bool,
    pub forbid_negative_total_power: bool,
    pub use_smoothing: bool,
    pub smoothing_type: Smoothing,
    pub velocity_smoothing: f64,
    pub power_smoothing: f64,
    pub heat_rate_smoothing: f64,
}

impl Default for Bhargava2004Smoothed {
    fn default() -> Self {
        Bhargava2004Smoothed {
            enforce_minimum_heat_rate_per_muscle: true,
            use_force_dependent_shortening_prop_constant: false,
            basal_coefficient: 1.2,
            basal_exponent: 1.0,
            muscle_effort_scaling_factor: 1.0,
            include_negative_mechanical_work: true,
            forbid_negative_total_power: true,
            use_smoothing: false,
            smoothing_type: Smoothing::Tanh,
            velocity_smoothing: 10.0,
            power_smoothing: 10.0,
            heat_rate_smoothing: 10.0,
        }
    }
}

impl Bhargava2004Smoothed {
    /// OpenSim's defaults with tanh smoothing on: the form an optimiser can use.
    pub fn smoothed() -> Self {
        Bhargava2004Smoothed { use_smoothing: true, ..Default::default() }
    }
}

/// Fibre velocity offset of the smoothed form (OpenSim's `eps`, against 0/0 in the Huber blend).
const EPS: f64 = 1e-16;

/// `left` if `c <= 0`, else `right`.
fn exact<T: Real>(c: T, left: T, right: T) -> T {
    if c.re() <= 0.0 {
        left
    } else {
        right
    }
}

fn tanh_blend<T: Real>(c: T, left: T, right: T, k: f64) -> T {
    left + (right - left) * ((c * k).tanh() * 0.5 + 0.5)
}

/// OpenSim 4.6's Huber-loss conditional, transcribed as it is (`direction` +-1 says which side
/// is the offset). It divides by `c`, so it is NaN where `c` is exactly 0 (OpenSim's too: a
/// muscle at zero excitation and zero fibre velocity has a zero total power); the tanh form has
/// no such point.
fn huber_blend<T: Real>(c: T, left: T, right: T, k: f64, direction: f64) -> T {
    let offset = if direction == 1.0 { left } else { right };
    let scale = (right - left) / c;
    let y = (c * direction + 0.5 / k) * k;
    let f = if y.re() < 0.0 {
        offset
    } else if y.re() <= 1.0 {
        y * y * 0.5 + offset
    } else {
        (y - 0.5) + offset
    };
    scale * (f / k + offset * (1.0 - 1.0 / k))
}

/// Switches and constants that both forms share, and the conditional they use.
struct Form<'a> {
    activation_on: bool,
    maintenance_on: bool,
    shortening_on: bool,
    work_on: bool,
    enforce_minimum_heat_rate_per_muscle: bool,
    curve: &'a CubicSpline,
    force_dependent: bool,
    effort: f64,
    include_negative_mechanical_work: bool,
    forbid_negative_total_power: bool,
    /// None: exact; Some((type, velocity, power, heat-rate smoothing)).
    smoothing: Option<(Smoothing, f64, f64, f64)>,
    /// Smoothed form: the velocity conditionals see v + 1e-16.
    eps: f64,
}

impl Form<'_> {
    fn cond<T: Real>(&self, c: T, left: T, right: T, which: usize, direction: f64) -> T {
        match self.smoothing {
            None => exact(c, left, right),
            Some((kind, kv, kp, kh)) => {
                let k = [kv, kp, kh][which];
                match kind {
                    Smoothing::Tanh => tanh_blend(c, left, right, k),
                    Smoothing::Huber => huber_blend(c, left, right, k, direction),
                }
            }
        }
    }
    /// The tanh conditional (the force-dependent shortening constant, also under Huber).
    fn tanh_cond<T: Real>(&self, c: T, left: T, right: T) -> T {
        match self.smoothing {
            None => exact(c, left, right),
            Some((_, kv, _, _)) => tanh_blend(c, left, right, kv),
        }
    }

    fn rate<T: Real>(&self, p: &MetabolicMuscle, c: &MuscleConstants, x: &MetabolicInput<T>) -> EnergyRate<T> {
        const VELOCITY: usize = 0;
        const POWER: usize = 1;
        const HEAT: usize = 2;
        let m = c.mass;
        let activation = x.activation * self.effort;
        let excitation = x.excitation * self.effort;
        let f_active = x.active_fiber_force * self.effort;
        let f_total = f_active + x.passive_fiber_force;
        let v = x.fiber_velocity;
        let r = p.ratio_slow_twitch_fibers;
        let half_pi = std::f64::consts::FRAC_PI_2;
        let u_slow = (excitation * half_pi).sin() * r;
        let u_fast = (T::one() - (excitation * half_pi).cos()) * (1.0 - r);
        let f_iso = activation * x.active_force_length_multiplier * c.max_isometric_force;
        let forbid = self.forbid_negative_total_power;
        let mut adot = T::zero();
        if forbid || self.activation_on {
            adot = (u_slow * p.activation_constant_slow_twitch + u_fast * p.activation_constant_fast_twitch) * m;
        }
        let mut mdot = T::zero();
        if forbid || self.maintenance_on {
            let g = self.curve.eval(x.normalized_fiber_length).0;
            mdot = g * m * (u_slow * p.maintenance_constant_slow_twitch + u_fast * p.maintenance_constant_fast_twitch);
        }
        let mut sdot = T::zero();
        let ve = v + self.eps;
        if forbid || self.shortening_on {
            let alpha = if self.force_dependent {
                self.tanh_cond(ve, f_iso * 0.16 + f_total * 0.18, f_total * 0.157)
            } else {
                self.cond(ve, f_total * 0.25, T::zero(), VELOCITY, -1.0)
            };
            sdot = -alpha * ve;
        }
        let mut wdot = T::zero();
        if forbid || self.work_on {
            wdot = if self.include_negative_mechanical_work {
                -f_active * v
            } else {
                self.cond(ve, -f_active * v, T::zero(), VELOCITY, -1.0)
            };
        }
        if forbid {
            let e = adot + mdot + sdot + wdot;
            match self.smoothing {
                None => {
                    if e.re() < 0.0 {
                        sdot -= e;
                    }
                }
                Some(_) => sdot -= self.cond(-e, T::zero(), e, POWER, 1.0),
            }
        }
        let all = self.activation_on && self.maintenance_on && self.shortening_on;
        let mut heat = adot + mdot + sdot;
        if all && self.enforce_minimum_heat_rate_per_muscle {
            heat = match self.smoothing {
                None if heat.re() < m => T::cst(m),
                None => heat,
                Some(_) => self.cond(-heat + m, heat, T::cst(m), HEAT, 1.0),
            };
        }
        let a_out = if self.activation_on { adot } else { T::zero() };
        let m_out = if self.maintenance_on { mdot } else { T::zero() };
        let s_out = if self.shortening_on { sdot } else { T::zero() };
        let w_out = if self.work_on { wdot } else { T::zero() };
        let total = if all { heat } else { a_out + m_out + s_out } + w_out;
        EnergyRate { activation: a_out, maintenance: m_out, shortening: s_out, work: w_out, total }
    }
}

impl Bhargava2004 {
    /// One muscle's rate (W), exact (piecewise smooth).
    pub fn rate<T: Real>(&self, p: &MetabolicMuscle, c: &MuscleConstants, x: &MetabolicInput<T>) -> EnergyRate<T> {
        Form {
            activation_on: self.activation_rate_on,
            maintenance_on: self.maintenance_rate_on,
            shortening_on: self.shortening_rate_on,
            work_on: self.mechanical_work_rate_on,
            enforce_minimum_heat_rate_per_muscle: self.enforce_minimum_heat_rate_per_muscle,
            curve: &self.fiber_length_dependence,
            force_dependent: self.use_force_dependent_shortening_prop_constant,
            effort: self.muscle_effort_scaling_factor,
            include_negative_mechanical_work: self.include_negative_mechanical_work,
            forbid_negative_total_power: self.forbid_negative_total_power,
            smoothing: None,
            eps: 0.0,
        }
        .rate(p, c, x)
    }
}

/// The smoothed component's fixed fibre-length curve: OpenSim's, with its last knot at 10.
fn smoothed_curve() -> &'static CubicSpline {
    static CURVE: std::sync::OnceLock<CubicSpline> = std::sync::OnceLock::new();
    CURVE.get_or_init(|| {
        CubicSpline::piecewise_linear(&[0.0, 0.5, 1.0, 1.5, 10.0], &[0.5, 0.5, 1.0, 0.0, 0.0]).expect("valid knots")
    })
}

impl Bhargava2004Smoothed {
    pub(super) fn validate(&self, probe: &str) -> Result<(), String> {
        for (k, v) in [
            ("velocity_smoothing", self.velocity_smoothing),
            ("power_smoothing", self.power_smoothing),
            ("heat_rate_smoothing", self.heat_rate_smoothing),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("metabolics '{probe}': {k} must be a positive number, found {v}"));
            }
        }
        Ok(())
    }

    /// One muscle's rate (W): smooth in every input when `use_smoothing` is on (the
    /// fibre-length curve of the maintenance heat stays piecewise linear, as in OpenSim).
    pub fn rate<T: Real>(&self, p: &MetabolicMuscle, c: &MuscleConstants, x: &MetabolicInput<T>) -> EnergyRate<T> {
        Form {
            activation_on: true,
            maintenance_on: true,
            shortening_on: true,
            work_on: true,
            enforce_minimum_heat_rate_per_muscle: self.enforce_minimum_heat_rate_per_muscle,
            curve: smoothed_curve(),
            force_dependent: self.use_force_dependent_shortening_prop_constant,
            effort: self.muscle_effort_scaling_factor,
            include_negative_mechanical_work: self.include_negative_mechanical_work,
            forbid_negative_total_power: self.forbid_negative_total_power,
            smoothing: self
                .use_smoothing
                .then_some((self.smoothing_type, self.velocity_smoothing, self.power_smoothing, self.heat_rate_smoothing)),
            eps: EPS,
        }
        .rate(p, c, x)
    }
}
