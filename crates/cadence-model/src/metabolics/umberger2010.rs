//! Umberger 2010 muscle energetics as OpenSim 4.6's `Umberger2010MuscleMetabolicsProbe`
//! computes it (Umberger, Gerritsen & Martin 2003, Comput Methods Biomech Biomed Engin 6:99-111;
//! Umberger 2010, J R Soc Interface 7:1329-40; with OpenSim's additions: Bhargava's recruitment
//! model for the slow-twitch fraction, negative work and lengthening heat after Uchida et al.
//! 2016, and a total kept non-negative after Constable et al. 1997).
//!
//! Per muscle of mass m (rates below in W/kg, then times m), with S the aerobic factor, r the
//! slow-twitch fraction, u the excitation, a the activation (both times the effort scaling
//! factor), l the normalised fibre length, fL the active force-length multiplier, v the fibre
//! velocity and v_n = v / l_opt (optimal fibre lengths per second):
//!
//! - recruitment (`use_bhargava_recruitment_model`): r := r sin(pi u/2) / (r sin(pi u/2)
//!   + (1-r)(1 - cos(pi u/2))), and 1 at u = 0;
//! - A = u if u > a, else (u + a)/2;
//! - activation and maintenance: h = 128 (1-r) + 25; AM = S A^0.6 h for l <= 1, else
//!   S A^0.6 (0.4 h + 0.6 h fL);
//! - shortening (v_n <= 0): S A^2 (min(-100 / (V/2.5) v_n, 100) r - 153/V v_n (1-r)), with V the
//!   maximal contraction velocity (l_opt/s); lengthening: S A k (100 / (V/2.5)) v_n, with k = 4
//!   (0.3 when negative work is excluded); both times fL when l > 1;
//! - work: -F_active v / m (0 while lengthening when negative work is excluded);
//! - `forbid_negative_total_power`: if AM + S + W < 0, S is raised by the deficit;
//! - `enforce_minimum_heat_rate_per_muscle` (with both heat terms on): AM + S >= 1 W/kg.

use super::{EnergyRate, MetabolicInput, MetabolicMuscle, MuscleConstants};
use crate::scalar::Real;

/// The probe's settings; field names are OpenSim's properties, defaults OpenSim 4.6's.
#[derive(Clone, Debug, PartialEq)]
pub struct Umberger2010 {
    pub activation_maintenance_rate_on: bool,
    pub shortening_rate_on: bool,
    pub basal_rate_on: bool,
    pub mechanical_work_rate_on: bool,
    pub enforce_minimum_heat_rate_per_muscle: bool,
    /// S: 1.0 for mainly anaerobic, 1.5 for mainly aerobic activity (Umberger 2003).
    pub aerobic_factor: f64,
    /// Basal rate `basal_coefficient * body_mass^basal_exponent` (W): 1.2 W/kg for standing
    /// (Umberger 2003, p. 105).
    pub basal_coefficient: f64,
    pub basal_exponent: f64,
    /// Scales activation, excitation and active fibre force.
    pub muscle_effort_scaling_factor: f64,
    pub use_bhargava_recruitment_model: bool,
    pub include_negative_mechanical_work: bool,
    pub forbid_negative_total_power: bool,
}

impl Default for Umberger2010 {
    fn default() -> Self {
        Umberger2010 {
            activation_maintenance_rate_on: true,
            shortening_rate_on: true,
            basal_rate_on: true,
            mechanical_work_rate_on: true,
            enforce_minimum_heat_rate_per_muscle: true,
            aerobic_factor: 1.5,
            basal_coefficient: 1.2,
            basal_exponent: 1.0,
            muscle_effort_scaling_factor: 1.0,
            use_bhargava_recruitment_model: true,
            include_negative_mechanical_work: true,
            forbid_negative_total_power: true,
        }
    }
}

impl Umberger2010 {
    /// One muscle's rate (W). Exact, with OpenSim's branches (piecewise smooth).
    pub fn rate<T: Real>(&self, p: &MetabolicMuscle, c: &MuscleConstants, x: &MetabolicInput<T>) -> EnergyRate<T> {
        let s = self.aerobic_factor;
        let activation = x.activation * self.muscle_effort_scaling_factor;
        let excitation = x.excitation * self.muscle_effort_scaling_factor;
        let mut f_active = x.active_fiber_force * self.muscle_effort_scaling_factor;
        let l = x.normalized_fiber_length;
        let f_iso = x.active_force_length_multiplier;
        let v = x.fiber_velocity;
        let v_n = v / c.optimal_fiber_length;
        let a = if excitation.re() > activation.re() { excitation } else { (excitation + activation) * 0.5 };
        let mut r = T::cst(p.ratio_slow_twitch_fibers);
        if self.use_bhargava_recruitment_model {
            r = if excitation.re() == 0.0 {
                T::one()
            } else {
                let half_pi = std::f64::consts::FRAC_PI_2;
                let slow = (excitation * half_pi).sin() * p.ratio_slow_twitch_fibers;
                let fast = (T::one() - (excitation * half_pi).cos()) * (1.0 - p.ratio_slow_twitch_fibers);
                slow / (slow + fast)
            };
        }
        let mut am = T::zero();
        if self.forbid_negative_total_power || self.activation_maintenance_rate_on {
            let h = (T::one() - r) * 128.0 + 25.0;
            let a06 = a.powf(0.6) * s;
            am = if l.re() <= 1.0 { a06 * h } else { a06 * (h * 0.4 + h * f_iso * 0.6) };
        }
        let mut sh = T::zero();
        if self.forbid_negative_total_power || self.shortening_rate_on {
            let vmax_fast = c.max_contraction_velocity;
            let vmax_slow = c.max_contraction_velocity / 2.5;
            let alpha_fast = 153.0 / vmax_fast;
            let alpha_slow = 100.0 / vmax_slow;
            sh = if v_n.re() <= 0.0 {
                let mut slow = -v_n * alpha_slow;
                if slow.re() > 100.0 {
                    slow = T::cst(100.0);
                }
                let fast = v_n * alpha_fast * (T::one() - r);
                a * a * s * (slow * r - fast)
            } else {
                let k = if self.include_negative_mechanical_work { 4.0 } else { 0.3 };
                a * s * v_n * (k * alpha_slow)
            };
            if l.re() > 1.0 {
                sh *= f_iso;
            }
        }
        if f_active.re() < 0.0 {
            f_active = T::zero();
        }
        let mut w = T::zero();
        if self.forbid_negative_total_power || self.mechanical_work_rate_on {
            if self.include_negative_mechanical_work || v.re() <= 0.0 {
                w = -f_active * v / c.mass;
            }
        }
        if self.forbid_negative_total_power {
            let e = am + sh + w;
            if e.re() < 0.0 {
                sh -= e;
            }
        }
        // Both heat terms on: their sum, raised to 1 W/kg if below (Umberger 2003, p. 104).
        let both = self.activation_maintenance_rate_on && self.shortening_rate_on;
        let mut heat = am + sh;
        if both && self.enforce_minimum_heat_rate_per_muscle && heat.re() < 1.0 {
            heat = T::one();
        }
        let am_out = if self.activation_maintenance_rate_on { am } else { T::zero() };
        let sh_out = if self.shortening_rate_on { sh } else { T::zero() };
        let w_out = if self.mechanical_work_rate_on { w } else { T::zero() };
        let total = if both { heat } else { am_out + sh_out } + w_out;
        EnergyRate {
            activation: am_out * c.mass,
            maintenance: T::zero(),
            shortening: sh_out * c.mass,
            work: w_out * c.mass,
            total: total * c.mass,
        }
    }
}
