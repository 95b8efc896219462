//! The Thelen 2003 muscle, as OpenSim 4.6 computes it (`Thelen2003Muscle`).
//!
//! Sources: Thelen DG (2003). "Adjustment of muscle mechanics model parameters to simulate dynamic
//! contractions in older adults." J Biomech Eng 125(1):70-77, doi:10.1115/1.1531112 (eqs. 1-7),
//! and opensim-core 4.x `OpenSim/Actuators/Thelen2003Muscle.cpp` (property defaults, the exact toe
//! constants of the tendon curve, the force-velocity relation with its linear extrapolation
//! `calcdlceN`, `calcFiberVelocityInfo`, `calcMuscleDynamicsInfo`, the fibre clamp).
//!
//! Curves (normalized length `l`, tendon strain `e = l_T / l_s - 1`):
//! - active force-length `fL = exp(-(l - 1)^2 / KshapeActive)`;
//! - passive `fPE = (exp(KshapePassive (l - 1) / FmaxMuscleStrain) - 1) / (exp(KshapePassive) - 1)`
//!   for `l > 1`, else 0;
//! - tendon: 0 for `e <= 0`, `Ftoe / (exp(kToe) - 1) (exp(kToe e / eToe) - 1)` up to
//!   `eToe = 99 e0 exp(3) / (166 exp(3) - 67)`, then linear with `klin = 0.67 / (e0 - eToe)`;
//!   `kToe = 3`, `Ftoe = 0.33`, `e0 = FmaxTendonStrain`;
//! - force-velocity (Thelen 2003 eqs. 6, 7) given as the fibre velocity for an active fibre force
//!   `F = a fL fV`: `v = (0.25 + 0.75 a) (F - a fL) / b` with `b = a fL + F / Af` (shortening) or
//!   `b = (2 + 2/Af) (a fL Flen - F) / (Flen - 1)` (lengthening), extrapolated linearly for `F <= 0`
//!   and for `F >= fv_linear_extrap_threshold * Flen * a fL`. In velocity units of `vmax * l_opt`.
//!
//! With the compliant tendon (the only mode OpenSim 4.6 implements: `ignore_tendon_compliance`
//! throws there) the state is `(activation, fiber_length)` and the fibre velocity follows from the
//! equilibrium without any iteration: `F = fT / cos(alpha) - fPE`, `v = v(F)`. Its inverse `fV(v)`
//! (needed by the implicit and rigid forms) is written here in closed form; OpenSim only inverts it
//! numerically (`calcfvInv`, tolerance 1e-6).

use super::pennation::{default_maximum_pennation_angle, FixedWidthPennation, Pennation};
use super::{DeGrooteFregly2016, MuscleOutput};
use crate::activation::{ActivationDynamics, DEFAULT_TANH_SMOOTHING};
use crate::scalar::{Dual, Real};

/// Thelen 2003 tendon toe: exponential shape factor and force at the end of the toe.
pub const TENDON_K_TOE: f64 = 3.0;
pub const TENDON_F_TOE: f64 = 0.33;

/// An OpenSim `Thelen2003Muscle`. Field names follow the OpenSim properties; defaults are OpenSim
/// 4.6's.
#[derive(Clone, Debug, PartialEq)]
pub struct Thelen2003 {
    pub name: String,
    pub max_isometric_force: f64,
    pub optimal_fiber_length: f64,
    pub tendon_slack_length: f64,
    pub pennation_angle_at_optimal: f64,
    /// Optimal fibre lengths per second (default 10).
    pub max_contraction_velocity: f64,
    /// `FmaxTendonStrain`, tendon strain at one max isometric force (default 0.04).
    pub fmax_tendon_strain: f64,
    /// `FmaxMuscleStrain`, passive fibre strain at one max isometric force (default 0.6).
    pub fmax_muscle_strain: f64,
    /// `KshapeActive` (default 0.45).
    pub kshape_active: f64,
    /// `KshapePassive` (default 5).
    pub kshape_passive: f64,
    /// `Af` (default 0.25).
    pub af: f64,
    /// `Flen` (default 1.4).
    pub flen: f64,
    /// Default 0.95.
    pub fv_linear_extrap_threshold: f64,
    /// rad (default `acos(0.1)`).
    pub maximum_pennation_angle: f64,
    /// s (default 0.015).
    pub activation_time_constant: f64,
    /// s (default 0.050).
    pub deactivation_time_constant: f64,
    /// Activation is clamped to `[minimum_activation, 1]` (default 0.01, OpenSim's minimum).
    pub minimum_activation: f64,
    /// Not implemented by OpenSim 4.6 (initSystem throws); here a rigid tendon
    /// ([`Thelen2003::tendon_force_rigid`]) by the same rules as Millard2012's.
    pub ignore_tendon_compliance: bool,
}

impl Thelen2003 {
    pub fn new(
        name: &str,
        max_isometric_force: f64,
        optimal_fiber_length: f64,
        tendon_slack_length: f64,
        pennation_angle_at_optimal: f64,
    ) -> Self {
        Thelen2003 {
            name: name.to_string(),
            max_isometric_force,
            optimal_fiber_length,
            tendon_slack_length,
            pennation_angle_at_optimal,
            max_contraction_velocity: 10.0,
            fmax_tendon_strain: 0.04,
            fmax_muscle_strain: 0.6,
            kshape_active: 0.45,
            kshape_passive: 5.0,
            af: 0.25,
            flen: 1.4,
            fv_linear_extrap_threshold: 0.95,
            maximum_pennation_angle: default_maximum_pennation_angle(),
            activation_time_constant: 0.015,
            deactivation_time_constant: 0.050,
            minimum_activation: 0.01,
            ignore_tendon_compliance: false,
        }
    }

    /// OpenSim's checks (extendFinalizeFromProperties) plus positivity of the architecture.
    pub fn validate(&self) -> Result<(), String> {
        let n = &self.name;
        for (what, v) in [
            ("max_isometric_force", self.max_isometric_force),
            ("optimal_fiber_length", self.optimal_fiber_length),
            ("tendon_slack_length", self.tendon_slack_length),
            ("max_contraction_velocity", self.max_contraction_velocity),
            ("FmaxTendonStrain", self.fmax_tendon_strain),
            ("FmaxMuscleStrain", self.fmax_muscle_strain),
            ("KshapeActive", self.kshape_active),
            ("KshapePassive", self.kshape_passive),
            ("Af", self.af),
            ("activation_time_constant", self.activation_time_constant),
            ("deactivation_time_constant", self.deactivation_time_constant),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("muscle '{n}': {what} must be a finite number > 0, found {v}"));
            }
        }
        if !(self.flen.is_finite() && self.flen > 1.0) {
            return Err(format!("muscle '{n}': Flen must be > 1, found {}", self.flen));
        }
        let thr = self.fv_linear_extrap_threshold;
        if thr.is_nan() || thr <= 1.0 / self.flen {
            return Err(format!(
                "muscle '{n}': fv_linear_extrap_threshold must be > 1/Flen = {}, found {}",
                1.0 / self.flen,
                self.fv_linear_extrap_threshold
            ));
        }
        // Not checked by OpenSim: at or above 1 the lengthening branch of eq. 7 reaches its
        // asymptote and the velocity becomes infinite.
        if thr >= 1.0 {
            return Err(format!(
                "muscle '{n}': fv_linear_extrap_threshold must be < 1, found {}",
                self.fv_linear_extrap_threshold
            ));
        }
        let m = self.minimum_activation;
        if !(m.is_finite() && (0.01..1.0).contains(&m)) {
            return Err(format!("muscle '{n}': minimum_activation must be in [0.01, 1), found {m}"));
        }
        self.pennation_model().validate(n)
    }

    pub fn pennation_model(&self) -> FixedWidthPennation {
        FixedWidthPennation::new(
            self.optimal_fiber_length,
            self.pennation_angle_at_optimal,
            self.maximum_pennation_angle,
        )
    }

    /// The shortest fibre (m): the fibre at the maximum pennation angle; 0 for a parallel-fibred
    /// muscle (OpenSim's pennation model has no other lower bound).
    pub fn minimum_fiber_length(&self) -> f64 {
        self.pennation_model().minimum_fiber_length
    }

    fn max_velocity(&self) -> f64 {
        self.max_contraction_velocity * self.optimal_fiber_length
    }

    pub fn clamp_activation<T: Real>(&self, a: T) -> T {
        if a.re() < self.minimum_activation {
            T::cst(self.minimum_activation)
        } else if a.re() > 1.0 {
            T::one()
        } else {
            a
        }
    }

    pub fn activation_dynamics(&self) -> ActivationDynamics {
        ActivationDynamics::FirstOrder {
            tau_act: self.activation_time_constant,
            tau_deact: self.deactivation_time_constant,
        }
    }

    /// `(eToe, klin)` of the tendon curve (exact forms from OpenSim, instead of the paper's rounded
    /// `eToe = 0.609 e0`).
    pub fn tendon_toe(&self) -> (f64, f64) {
        let e0 = self.fmax_tendon_strain;
        let t1 = 3.0_f64.exp();
        let e_toe = 99.0 * e0 * t1 / (166.0 * t1 - 67.0);
        (e_toe, 0.67 / (e0 - e_toe))
    }

    /// Active force-length multiplier (calcfal).
    pub fn active_force_length<T: Real>(&self, l: T) -> T {
        let x = l - 1.0;
        (-(x * x) / self.kshape_active).exp()
    }

    /// Passive force-length multiplier (calcfpe).
    pub fn passive_force_length<T: Real>(&self, l: T) -> T {
        if l.re() > 1.0 {
            let k = self.kshape_passive;
            (((l - 1.0) * (k / self.fmax_muscle_strain)).exp() - 1.0) / (k.exp() - 1.0)
        } else {
            T::zero()
        }
    }

    /// Tendon force-length multiplier at normalized tendon length (calcfse).
    pub fn tendon_force_length<T: Real>(&self, lt: T) -> T {
        self.tendon_force_length_and_slope(lt).0
    }

    /// `(fT, d fT / d l_T)` (calcfse, calcDfseDtlN).
    pub fn tendon_force_length_and_slope<T: Real>(&self, lt: T) -> (T, T) {
        let x = lt - 1.0;
        let (e_toe, klin) = self.tendon_toe();
        if x.re() > e_toe {
            ((x - e_toe) * klin + TENDON_F_TOE, T::cst(klin))
        } else if x.re() > 0.0 {
            let c = TENDON_F_TOE / (TENDON_K_TOE.exp() - 1.0);
            let e = (x * (TENDON_K_TOE / e_toe)).exp();
            ((e - 1.0) * c, e * (c * TENDON_K_TOE / e_toe))
        } else {
            (T::zero(), T::zero())
        }
    }

    /// `(l_T, d l_T / d fT)` for a normalized tendon force (the inverse of the tendon curve);
    /// `(1, 0)` for `fT <= 0`, where the curve is flat.
    pub fn tendon_force_length_inverse<T: Real>(&self, ft: T) -> (T, T) {
        let (e_toe, klin) = self.tendon_toe();
        if ft.re() > TENDON_F_TOE {
            ((ft - TENDON_F_TOE) / klin + (1.0 + e_toe), T::cst(1.0 / klin))
        } else if ft.re() > 0.0 {
            let c = (TENDON_K_TOE.exp() - 1.0) / TENDON_F_TOE;
            let arg = ft * c + 1.0;
            (arg.ln() * (e_toe / TENDON_K_TOE) + 1.0, arg.recip() * (c * e_toe / TENDON_K_TOE))
        } else {
            (T::one(), T::zero())
        }
    }

    /// Normalized fibre velocity for activation `a`, active force-length multiplier `fal` and active
    /// fibre force `a fL fV` (calcdlceN; Thelen 2003 eqs. 6, 7 with OpenSim's linear
    /// extrapolation).
    pub fn normalized_fiber_velocity<T: Real>(&self, a: T, fal: T, act_fal_fv: T) -> T {
        let af = self.af;
        let flen = self.flen;
        let afl = a * fal;
        let fm = act_fal_fv;
        let k = a * 0.75 + 0.25;
        let thr = self.fv_linear_extrap_threshold;
        let asy_e = afl * flen;
        let ecc_c = (2.0 + 2.0 / af) / (flen - 1.0);
        if fm.re() > 0.0 && fm.re() < asy_e.re() * thr {
            let b = if fm.re() <= afl.re() { afl + fm / af } else { (afl * flen - fm) * ecc_c };
            k * (fm - afl) / b
        } else {
            let (fm0, b, db) = if fm.re() <= 0.0 {
                (T::zero(), afl, T::cst(1.0 / af))
            } else {
                let fm0 = asy_e * thr;
                (fm0, (afl * flen - fm0) * ecc_c, T::cst(-ecc_c))
            };
            let v0 = k * (fm0 - afl) / b;
            let slope = k / b - k * (fm0 - afl) / (b * b) * db;
            v0 + slope * (fm - fm0)
        }
    }

    /// Force-velocity multiplier at normalized fibre velocity `v` and activation `a`: the exact
    /// inverse of [`Thelen2003::normalized_fiber_velocity`] (which depends on `a` only through
    /// `0.25 + 0.75 a`). Negative beyond the fastest shortening, as the extrapolation is linear.
    pub fn force_velocity<T: Real>(&self, a: T, v: T) -> T {
        let af = self.af;
        let flen = self.flen;
        let k = a * 0.75 + 0.25;
        let c = (2.0 + 2.0 / af) / (flen - 1.0);
        let f_thr = self.fv_linear_extrap_threshold * flen;
        let v_thr = k * ((f_thr - 1.0) / (c * (flen - f_thr)));
        if v.re() <= -k.re() {
            (v + k) / (k * (1.0 + 1.0 / af))
        } else if v.re() <= 0.0 {
            (k + v) / (k - v / af)
        } else if v.re() < v_thr.re() {
            (k + v * (c * flen)) / (k + v * c)
        } else {
            (v - v_thr) * (c * (flen - f_thr) * (flen - f_thr) / (flen - 1.0)) / k + f_thr
        }
    }

    fn tendon_velocity<T: Real>(&self, lce: T, pen: &Pennation<T>, v_mt: T, v: T) -> T {
        let dphidt =
            if self.pennation_angle_at_optimal > f64::EPSILON { -(v / lce) * (pen.sin / pen.cos) } else { T::zero() };
        v_mt - v * pen.cos + lce * pen.sin * dphidt
    }

    #[allow(clippy::too_many_arguments)]
    fn output<T: Real>(
        &self,
        a: T,
        lce: T,
        pen: &Pennation<T>,
        tl: T,
        fal: T,
        fpe: T,
        v: T,
        v_norm: T,
        fv: T,
        ft: T,
        dft: T,
        vt: T,
        active_and_total: Option<(T, T)>,
    ) -> MuscleOutput<T> {
        let fmax = self.max_isometric_force;
        let (active, total) = active_and_total.unwrap_or((T::zero(), T::zero()));
        let along = total * pen.cos;
        MuscleOutput {
            activation: a,
            tendon_force: ft * fmax,
            normalized_tendon_force: ft,
            normalized_tendon_force_derivative: dft,
            tendon_length: tl,
            normalized_tendon_length: tl / self.tendon_slack_length,
            tendon_velocity: vt,
            fiber_length: lce,
            normalized_fiber_length: lce / self.optimal_fiber_length,
            fiber_velocity: v,
            normalized_fiber_velocity: v_norm,
            pennation_angle: pen.angle,
            cos_pennation_angle: pen.cos,
            active_force_length_multiplier: fal,
            passive_force_multiplier: fpe,
            force_velocity_multiplier: fv,
            active_fiber_force: active * fmax,
            // OpenSim reports fPE * Fmax as the passive force even when the fibre is clamped.
            passive_fiber_force: fpe * fmax,
            damping_fiber_force: T::zero(),
            fiber_force: total * fmax,
            fiber_force_along_tendon: along * fmax,
            equilibrium_residual: along - ft,
        }
    }

    /// Compliant tendon, OpenSim's state derivatives: state `(activation, fiber_length)`; the fibre
    /// velocity is `vmax l_opt v(F)` with `F = fT / cos(alpha) - fPE` (calcFiberVelocityInfo).
    /// The fibre length is clamped to [`Thelen2003::minimum_fiber_length`]; when the (unclamped)
    /// fibre length is at or below it and the fibre would shorten, OpenSim zeroes the fibre
    /// velocity and the fibre force. A rigid-tendon muscle gives [`Thelen2003::tendon_force_rigid`].
    pub fn fiber_velocity_explicit<T: Real>(&self, a: T, l_mt: T, v_mt: T, l_m: T) -> MuscleOutput<T> {
        if self.ignore_tendon_compliance {
            return self.tendon_force_rigid(a, l_mt, v_mt);
        }
        let pm = self.pennation_model();
        let a = self.clamp_activation(a);
        let lce = if l_m.re() < pm.minimum_fiber_length { T::cst(pm.minimum_fiber_length) } else { l_m };
        let pen = pm.pennation(lce);
        let ls = self.tendon_slack_length;
        let tl = l_mt - lce * pen.cos;
        let (fse, kse) = self.tendon_force_length_and_slope(tl / ls);
        let ln = lce / self.optimal_fiber_length;
        let fal = self.active_force_length(ln);
        let fpe = self.passive_force_length(ln);
        let afalfv = fse / pen.cos - fpe;
        let mut fv = afalfv / (a * fal);
        let mut v_norm = self.normalized_fiber_velocity(a, fal, afalfv);
        let mut v = v_norm * self.max_velocity();
        let mut vt = self.tendon_velocity(lce, &pen, v_mt, v);
        let clamped = l_m.re() <= pm.minimum_fiber_length && v_norm.re() <= 0.0;
        if clamped {
            v = T::zero();
            v_norm = T::zero();
            vt = v_mt;
            fv = T::one();
        }
        let forces = (!clamped).then(|| (a * fal * fv, a * fal * fv + fpe));
        self.output(a, lce, &pen, tl, fal, fpe, v, v_norm, fv, fse, kse * vt / ls, vt, forces)
    }

    /// Fibre-length state in implicit form: `v_m` (fibre velocity) as a control; the
    /// `equilibrium_residual` `(a fL fV(v) + fPE) cos(alpha) - fT` must be driven to 0, `fV` from
    /// [`Thelen2003::force_velocity`].
    pub fn fiber_length_implicit<T: Real>(&self, a: T, l_mt: T, v_mt: T, l_m: T, v_m: T) -> MuscleOutput<T> {
        if self.ignore_tendon_compliance {
            return self.tendon_force_rigid(a, l_mt, v_mt);
        }
        let pm = self.pennation_model();
        let a = self.clamp_activation(a);
        let lce = if l_m.re() < pm.minimum_fiber_length { T::cst(pm.minimum_fiber_length) } else { l_m };
        let pen = pm.pennation(lce);
        let ls = self.tendon_slack_length;
        let tl = l_mt - lce * pen.cos;
        let (fse, kse) = self.tendon_force_length_and_slope(tl / ls);
        let ln = lce / self.optimal_fiber_length;
        let fal = self.active_force_length(ln);
        let fpe = self.passive_force_length(ln);
        let v_norm = v_m / self.max_velocity();
        let fv = self.force_velocity(a, v_norm);
        let vt = self.tendon_velocity(lce, &pen, v_mt, v_m);
        let active = a * fal * fv;
        self.output(a, lce, &pen, tl, fal, fpe, v_m, v_norm, fv, fse, kse * vt / ls, vt, Some((active, active + fpe)))
    }

    /// Rigid tendon (not available in OpenSim 4.6's Thelen2003Muscle; provided with the rules of
    /// Millard2012's rigid tendon): `l_M = sqrt(h^2 + (l_MT - l_s)^2)` clamped,
    /// `v_M = v_MT cos(alpha)`, fibre force kept non-negative.
    pub fn tendon_force_rigid<T: Real>(&self, a: T, l_mt: T, v_mt: T) -> MuscleOutput<T> {
        let pm = self.pennation_model();
        let a = self.clamp_activation(a);
        let ls = self.tendon_slack_length;
        let lce = pm.fiber_length(l_mt, T::cst(ls));
        let lce = if lce.re() < pm.minimum_fiber_length { T::cst(pm.minimum_fiber_length) } else { lce };
        let pen = pm.pennation(lce);
        let tl = l_mt - lce * pen.cos;
        let ln = lce / self.optimal_fiber_length;
        let fal = self.active_force_length(ln);
        let fpe = self.passive_force_length(ln);
        let buckled = tl.re() < ls - super::curves::SIGNIFICANT_REAL;
        let (mut v, mut v_norm) = if buckled {
            (T::zero(), T::zero())
        } else {
            let v = v_mt * pen.cos;
            (v, v / self.max_velocity())
        };
        let mut vt = T::zero();
        let clamped = lce.re() <= pm.minimum_fiber_length && v.re() <= 0.0;
        if clamped {
            v = T::zero();
            v_norm = T::zero();
            vt = v_mt;
        }
        let fv = if buckled || clamped { T::one() } else { self.force_velocity(a, v_norm) };
        let forces = (!clamped).then(|| {
            let active = a * fal * fv;
            let total = active + fpe;
            (active, if total.re() < 0.0 { T::zero() } else { total })
        });
        let ft = forces.map_or(T::zero(), |f| f.1 * pen.cos);
        let mut out = self.output(a, lce, &pen, tl, fal, fpe, v, v_norm, fv, ft, T::zero(), vt, forces);
        out.equilibrium_residual = T::zero();
        out
    }

    /// Compliant tendon with the normalized tendon force `f_t` as the state and `df_t` as a control
    /// (as [`DeGrooteFregly2016::compliant_implicit`]); needs `f_t > 0` (the tendon curve is flat
    /// at slack length: for `f_t <= 0` the tendon is taken at slack length, not stretching).
    pub fn compliant_implicit<T: Real>(&self, a: T, l_mt: T, v_mt: T, f_t: T, df_t: T) -> MuscleOutput<T> {
        if self.ignore_tendon_compliance {
            return self.tendon_force_rigid(a, l_mt, v_mt);
        }
        let pm = self.pennation_model();
        let a = self.clamp_activation(a);
        let ls = self.tendon_slack_length;
        let (lt_norm, dlt_df) = self.tendon_force_length_inverse(f_t);
        let tl = lt_norm * ls;
        let vt = df_t * dlt_df * ls;
        let lce = pm.fiber_length(l_mt, tl);
        let lce = if lce.re() < pm.minimum_fiber_length { T::cst(pm.minimum_fiber_length) } else { lce };
        let pen = pm.pennation(lce);
        let ln = lce / self.optimal_fiber_length;
        let fal = self.active_force_length(ln);
        let fpe = self.passive_force_length(ln);
        let v = (v_mt - vt) * pen.cos;
        let v_norm = v / self.max_velocity();
        let fv = self.force_velocity(a, v_norm);
        let active = a * fal * fv;
        self.output(a, lce, &pen, tl, fal, fpe, v, v_norm, fv, f_t, df_t, vt, Some((active, active + fpe)))
    }

    /// Static equilibrium fibre length (m): `(a fL + fPE) cos(alpha) = fT` with fibre and tendon at
    /// rest (what OpenSim's `computeInitialFiberEquilibrium` solves when the muscle-tendon unit is not
    /// lengthening; OpenSim's Thelen2003Muscle otherwise splits the lengthening speed between fibre
    /// and tendon by their stiffnesses, which is not reproduced here). Safeguarded Newton from
    /// OpenSim's start (tendon at 1.01 slack lengths), bracketed; the minimum fibre length when no
    /// balance is possible.
    pub fn equilibrium_fiber_length(&self, a: f64, l_mt: f64) -> Result<f64, String> {
        let pm = self.pennation_model();
        let ls = self.tendon_slack_length;
        if self.ignore_tendon_compliance {
            return Ok(pm.fiber_length(l_mt, ls).max(pm.minimum_fiber_length));
        }
        if !(l_mt.is_finite() && a.is_finite()) {
            return Err(format!("muscle '{}': non-finite activation {a} or length {l_mt}", self.name));
        }
        let a = self.clamp_activation(a);
        let h = pm.height;
        let residual = |along: Dual<f64>| {
            let lce = (along * along + h * h).sqrt();
            let pen = pm.pennation(lce);
            let ln = lce / self.optimal_fiber_length;
            let fse = self.tendon_force_length((Dual::cst(l_mt) - along) / ls);
            (self.active_force_length(ln) * a + self.passive_force_length(ln)) * pen.cos - fse
        };
        let (lo, hi) = (pm.minimum_fiber_length_along_tendon, l_mt - ls);
        if hi <= lo || residual(Dual::cst(lo)).re >= 0.0 {
            return Ok(pm.minimum_fiber_length);
        }
        let g = |x: f64| {
            let r = residual(Dual::new(x, 1.0));
            (r.re, r.du)
        };
        let along = super::millard::solve_bracketed(g, lo, hi, (l_mt - 1.01 * ls).clamp(lo, hi));
        let lce = (along * along + h * h).sqrt();
        if !lce.is_finite() {
            return Err(format!(
                "muscle '{}': no equilibrium fibre length at activation {a}, length {l_mt} m",
                self.name
            ));
        }
        Ok(lce)
    }

    /// The DeGrooteFregly2016Muscle of OpenSim 4.6's `replaceMuscles`: max isometric force, optimal
    /// fibre length, tendon slack length, pennation angle at optimal, max contraction velocity,
    /// `ignore_tendon_compliance`; `tendon_strain_at_one_norm_force = FmaxTendonStrain`,
    /// `passive_fiber_strain_at_one_norm_force = FmaxMuscleStrain`, `fiber_damping = 0`.
    pub fn to_degroote(&self) -> DeGrooteFregly2016 {
        let mut d = DeGrooteFregly2016::new(
            &self.name,
            self.max_isometric_force,
            self.optimal_fiber_length,
            self.tendon_slack_length,
            self.pennation_angle_at_optimal,
        );
        d.max_contraction_velocity = self.max_contraction_velocity;
        d.tendon_strain_at_one_norm_force = self.fmax_tendon_strain;
        d.passive_fiber_strain_at_one_norm_force = self.fmax_muscle_strain;
        d.fiber_damping = 0.0;
        d.ignore_tendon_compliance = self.ignore_tendon_compliance;
        d
    }

    /// De Groote 2016 activation dynamics with this muscle's time constants (as replaceMuscles).
    pub fn degroote_activation_dynamics(&self) -> ActivationDynamics {
        ActivationDynamics::DeGroote2016 {
            tau_act: self.activation_time_constant,
            tau_deact: self.deactivation_time_constant,
            smoothing: DEFAULT_TANH_SMOOTHING,
        }
    }
}
