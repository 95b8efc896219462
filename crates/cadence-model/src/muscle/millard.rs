//! The Millard 2012 equilibrium muscle, as OpenSim 4.6 computes it.
//!
//! Sources: Millard M, Uchida T, Seth A, Delp SL (2013). "Flexing computational muscle: modeling and
//! simulation of musculotendon dynamics." J Biomech Eng 135(2):021005, doi:10.1115/1.4023390
//! (equations 6 and 8 below), and opensim-core 4.x `OpenSim/Actuators/Millard2012EquilibriumMuscle.cpp`
//! (property defaults, the parameter updates made in `extendFinalizeFromProperties`, the state
//! derivative in `calcFiberVelocityInfo`, forces in `calcMuscleDynamicsInfo`, clamps,
//! `estimateMuscleFiberState`). The curves are the smooth segmented quintic Bezier curves of
//! [`super::curves`].
//!
//! State variables in OpenSim: `activation` and (compliant tendon) `fiber_length`. With a compliant
//! tendon the fibre velocity, the `fiber_length` state derivative, follows from the equilibrium
//! `(a fL fV(v) + fPE + beta v) cos(alpha) = fT`:
//! - classic Hill model (`fiber_damping` < 0.001): `v = fV^-1((fT / cos(alpha) - fPE) / (a fL))`
//!   (Millard 2013 eq. 6), with OpenSim's inverse force-velocity curve;
//! - damped model (the OpenSim default, `fiber_damping` = 0.1): the root of the equilibrium in `v`
//!   (Millard 2013 eq. 8), found in `f64` by safeguarded Newton and carried to generic scalars by
//!   three Newton steps in `T` from the root, which make first, second and third derivatives exact.
//!
//! [`Millard2012Equilibrium`] is built from [`Millard2012EquilibriumParams`] once, like OpenSim's
//! `finalizeFromProperties`, including OpenSim's silent parameter updates: the damped and the
//! rigid-tendon models set the active force-length `minimum_value` to 0 and both force-velocity
//! slopes at vmax to 0; the classic compliant model raises `minimum_value` to at least 0.1 and the
//! slopes at vmax to at least half the slopes near vmax (so the force-velocity curve is invertible).

use super::curves::{
    ActiveForceLengthCurve, FiberForceLengthCurve, ForceVelocityCurve, SmoothSegmentedFunction, TendonForceLengthCurve,
    SIGNIFICANT_REAL, SQRT_EPS,
};
use super::pennation::{default_maximum_pennation_angle, FixedWidthPennation, Pennation};
use super::{DeGrooteFregly2016, MuscleOutput};
use crate::activation::{ActivationDynamics, DEFAULT_TANH_SMOOTHING};
use crate::scalar::{Dual, Real};

/// Below this `fiber_damping` OpenSim switches to the undamped (classic Hill) model.
pub const MIN_NONZERO_DAMPING_COEFFICIENT: f64 = 0.001;

/// The properties of an OpenSim `Millard2012EquilibriumMuscle`, with OpenSim 4.6 defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct Millard2012EquilibriumParams {
    pub name: String,
    /// N.
    pub max_isometric_force: f64,
    /// m.
    pub optimal_fiber_length: f64,
    /// m.
    pub tendon_slack_length: f64,
    /// rad.
    pub pennation_angle_at_optimal: f64,
    /// Optimal fibre lengths per second (default 10).
    pub max_contraction_velocity: f64,
    /// Damping of the fibre in units of max isometric force per normalized velocity (default 0.1;
    /// below 0.001 the undamped model is used).
    pub fiber_damping: f64,
    pub ignore_tendon_compliance: bool,
    /// s (default 0.010).
    pub activation_time_constant: f64,
    /// s (default 0.040).
    pub deactivation_time_constant: f64,
    /// Activation is clamped to `[minimum_activation, 1]` (default 0.01).
    pub minimum_activation: f64,
    /// rad (default `acos(0.1)`, 84.26 deg).
    pub maximum_pennation_angle: f64,
    /// Default 0.05.
    pub default_activation: f64,
    /// m. OpenSim 4.6 constructs this property from the optimal fibre length in effect at
    /// construction, which is the base-class default 0.1 m; kept as such.
    pub default_fiber_length: f64,
    pub active_force_length_curve: ActiveForceLengthCurve,
    pub force_velocity_curve: ForceVelocityCurve,
    pub fiber_force_length_curve: FiberForceLengthCurve,
    pub tendon_force_length_curve: TendonForceLengthCurve,
}

impl Millard2012EquilibriumParams {
    /// OpenSim's defaults for everything but the four architecture parameters.
    pub fn new(
        name: &str,
        max_isometric_force: f64,
        optimal_fiber_length: f64,
        tendon_slack_length: f64,
        pennation_angle_at_optimal: f64,
    ) -> Self {
        Millard2012EquilibriumParams {
            name: name.to_string(),
            max_isometric_force,
            optimal_fiber_length,
            tendon_slack_length,
            pennation_angle_at_optimal,
            max_contraction_velocity: 10.0,
            fiber_damping: 0.1,
            ignore_tendon_compliance: false,
            activation_time_constant: 0.010,
            deactivation_time_constant: 0.040,
            minimum_activation: 0.01,
            maximum_pennation_angle: default_maximum_pennation_angle(),
            default_activation: 0.05,
            default_fiber_length: 0.1,
            active_force_length_curve: ActiveForceLengthCurve::default(),
            force_velocity_curve: ForceVelocityCurve::default(),
            fiber_force_length_curve: FiberForceLengthCurve::default(),
            tendon_force_length_curve: TendonForceLengthCurve::default(),
        }
    }

    /// Architecture and dynamics parameters (curves are checked when they are built).
    pub fn validate(&self) -> Result<(), String> {
        let n = &self.name;
        for (what, v) in [
            ("max_isometric_force", self.max_isometric_force),
            ("optimal_fiber_length", self.optimal_fiber_length),
            ("tendon_slack_length", self.tendon_slack_length),
            ("max_contraction_velocity", self.max_contraction_velocity),
            ("activation_time_constant", self.activation_time_constant),
            ("deactivation_time_constant", self.deactivation_time_constant),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("muscle '{n}': {what} must be a finite number > 0, found {v}"));
            }
        }
        let d = self.fiber_damping;
        if !(d.is_finite() && d >= 0.0) {
            return Err(format!("muscle '{n}': fiber_damping must be a finite number >= 0, found {d}"));
        }
        let m = self.minimum_activation;
        if !(m.is_finite() && (0.0..1.0).contains(&m)) {
            return Err(format!("muscle '{n}': minimum_activation must be in [0, 1), found {m}"));
        }
        FixedWidthPennation::new(
            self.optimal_fiber_length,
            self.pennation_angle_at_optimal,
            self.maximum_pennation_angle,
        )
        .validate(n)
    }
}

/// A finalized Millard2012EquilibriumMuscle: the properties, the curves in effect and the derived
/// constants. Build with [`Millard2012Equilibrium::new`] or [`Millard2012Equilibrium::from_params`];
/// change with [`Millard2012Equilibrium::modified`] (which rebuilds the curves).
#[derive(Clone, Debug, PartialEq)]
pub struct Millard2012Equilibrium {
    params: Millard2012EquilibriumParams,
    effective_active_force_length: ActiveForceLengthCurve,
    effective_force_velocity: ForceVelocityCurve,
    damping: f64,
    minimum_activation: f64,
    fal: SmoothSegmentedFunction,
    fv: SmoothSegmentedFunction,
    fv_inv: SmoothSegmentedFunction,
    fpe: SmoothSegmentedFunction,
    fse: SmoothSegmentedFunction,
    fse_inv: SmoothSegmentedFunction,
    pennation: FixedWidthPennation,
    min_fiber_length: f64,
    min_fiber_length_along_tendon: f64,
}

/// What the curves and the pennation give at one fibre length.
struct LengthInfo<T> {
    lce: T,
    lce_norm: T,
    pen: Pennation<T>,
    tendon_length: T,
    fal: T,
    fpe: T,
}

impl Millard2012Equilibrium {
    /// A muscle with OpenSim's defaults for everything but the four architecture parameters
    /// (damped model, compliant tendon). Does not validate the arguments; see
    /// [`Millard2012Equilibrium::validate`].
    pub fn new(
        name: &str,
        max_isometric_force: f64,
        optimal_fiber_length: f64,
        tendon_slack_length: f64,
        pennation_angle_at_optimal: f64,
    ) -> Self {
        let p = Millard2012EquilibriumParams::new(
            name,
            max_isometric_force,
            optimal_fiber_length,
            tendon_slack_length,
            pennation_angle_at_optimal,
        );
        Self::build(p).expect("OpenSim's default Millard curves are valid")
    }

    /// Validate the parameters and build the curves (OpenSim `finalizeFromProperties`).
    pub fn from_params(params: Millard2012EquilibriumParams) -> Result<Self, String> {
        params.validate()?;
        Self::build(params)
    }

    /// A copy with changed parameters, e.g. `m.modified(|p| p.fiber_damping = 0.0)?`.
    pub fn modified(&self, change: impl FnOnce(&mut Millard2012EquilibriumParams)) -> Result<Self, String> {
        let mut p = self.params.clone();
        change(&mut p);
        Self::from_params(p)
    }

    fn build(params: Millard2012EquilibriumParams) -> Result<Self, String> {
        let name = params.name.clone();
        let err = |e: String| format!("muscle '{name}': {e}");
        let use_damping = params.fiber_damping >= MIN_NONZERO_DAMPING_COEFFICIENT;
        let damping = if use_damping { params.fiber_damping } else { 0.0 };
        let mut fal = params.active_force_length_curve;
        let mut fv = params.force_velocity_curve;
        let mut minimum_activation = params.minimum_activation;
        if fv.concentric_slope_near_vmax < SQRT_EPS {
            return Err(err("ForceVelocityCurve concentric_slope_near_vmax must be >= sqrt(eps)".into()));
        }
        if fv.eccentric_slope_near_vmax < SQRT_EPS {
            return Err(err("ForceVelocityCurve eccentric_slope_near_vmax must be >= sqrt(eps)".into()));
        }
        if !params.ignore_tendon_compliance && !use_damping {
            // Classic Hill model with an elastic tendon (Millard 2013 eq. 6 has singularities).
            if minimum_activation < 0.01 {
                return Err(err(format!(
                    "minimum_activation must be >= 0.01 for the undamped model with an elastic tendon, found \
                     {minimum_activation}"
                )));
            }
            if fal.minimum_value < 0.1 {
                fal.minimum_value = 0.1;
            }
            if fv.concentric_slope_at_vmax < 0.5 * fv.concentric_slope_near_vmax {
                fv.concentric_slope_at_vmax = 0.5 * fv.concentric_slope_near_vmax;
            }
            if fv.eccentric_slope_at_vmax < 0.5 * fv.eccentric_slope_near_vmax {
                fv.eccentric_slope_at_vmax = 0.5 * fv.eccentric_slope_near_vmax;
            }
        } else {
            if minimum_activation < 0.0 {
                return Err(err(format!("minimum_activation must be >= 0, found {minimum_activation}")));
            }
            minimum_activation = minimum_activation.clamp(0.0, 1.0);
            if fal.minimum_value > 0.0 {
                fal.minimum_value = 0.0;
            }
            if fv.concentric_slope_at_vmax > 0.0 {
                fv.concentric_slope_at_vmax = 0.0;
            }
            if fv.eccentric_slope_at_vmax > 0.0 {
                fv.eccentric_slope_at_vmax = 0.0;
            }
        }
        // The inverse force-velocity curve always has end slopes of half the slopes near vmax.
        let mut fv_inv_params = fv;
        fv_inv_params.concentric_slope_at_vmax = 0.5 * fv.concentric_slope_near_vmax;
        fv_inv_params.eccentric_slope_at_vmax = 0.5 * fv.eccentric_slope_near_vmax;
        let fse = params.tendon_force_length_curve.build().map_err(err)?;
        let pennation = FixedWidthPennation::new(
            params.optimal_fiber_length,
            params.pennation_angle_at_optimal,
            params.maximum_pennation_angle,
        );
        let min_fiber_length = SIGNIFICANT_REAL
            .max((fal.min_norm_active_fiber_length * params.optimal_fiber_length).max(pennation.minimum_fiber_length));
        let min_fiber_length_along_tendon = min_fiber_length * pennation.pennation(min_fiber_length).cos;
        Ok(Millard2012Equilibrium {
            effective_active_force_length: fal,
            effective_force_velocity: fv,
            damping,
            minimum_activation,
            fal: fal.build().map_err(err)?,
            fv: fv.build().map_err(err)?,
            fv_inv: fv_inv_params.build_inverse().map_err(err)?,
            fpe: params.fiber_force_length_curve.build().map_err(err)?,
            fse_inv: fse.inverse(),
            fse,
            pennation,
            min_fiber_length,
            min_fiber_length_along_tendon,
            params,
        })
    }

    pub fn validate(&self) -> Result<(), String> {
        self.params.validate()
    }

    pub fn params(&self) -> &Millard2012EquilibriumParams {
        &self.params
    }
    pub fn name(&self) -> &str {
        &self.params.name
    }
    pub fn max_isometric_force(&self) -> f64 {
        self.params.max_isometric_force
    }
    pub fn optimal_fiber_length(&self) -> f64 {
        self.params.optimal_fiber_length
    }
    pub fn tendon_slack_length(&self) -> f64 {
        self.params.tendon_slack_length
    }
    pub fn ignore_tendon_compliance(&self) -> bool {
        self.params.ignore_tendon_compliance
    }
    /// True for the damped model (`fiber_damping` >= 0.001).
    pub fn uses_fiber_damping(&self) -> bool {
        self.damping > 0.0
    }
    /// The damping in use (0 for the classic model).
    pub fn fiber_damping(&self) -> f64 {
        self.damping
    }
    /// Minimum activation in use.
    pub fn minimum_activation(&self) -> f64 {
        self.minimum_activation
    }
    /// The active force-length properties after OpenSim's updates (see the module docs).
    pub fn effective_active_force_length_curve(&self) -> &ActiveForceLengthCurve {
        &self.effective_active_force_length
    }
    /// The force-velocity properties after OpenSim's updates.
    pub fn effective_force_velocity_curve(&self) -> &ForceVelocityCurve {
        &self.effective_force_velocity
    }
    pub fn active_force_length_curve(&self) -> &SmoothSegmentedFunction {
        &self.fal
    }
    pub fn force_velocity_curve(&self) -> &SmoothSegmentedFunction {
        &self.fv
    }
    pub fn force_velocity_inverse_curve(&self) -> &SmoothSegmentedFunction {
        &self.fv_inv
    }
    pub fn fiber_force_length_curve(&self) -> &SmoothSegmentedFunction {
        &self.fpe
    }
    pub fn tendon_force_length_curve(&self) -> &SmoothSegmentedFunction {
        &self.fse
    }
    pub fn pennation_model(&self) -> &FixedWidthPennation {
        &self.pennation
    }
    /// The shortest fibre OpenSim allows (m): the larger of the shortest active fibre
    /// (`min_norm_active_fiber_length * l_opt`) and the fibre at the maximum pennation angle.
    pub fn minimum_fiber_length(&self) -> f64 {
        self.min_fiber_length
    }
    /// Its projection on the tendon (m).
    pub fn minimum_fiber_length_along_tendon(&self) -> f64 {
        self.min_fiber_length_along_tendon
    }
    fn max_velocity(&self) -> f64 {
        self.params.max_contraction_velocity * self.params.optimal_fiber_length
    }

    /// OpenSim's activation clamp, `[minimum_activation, 1]` (clamped values are constants).
    pub fn clamp_activation<T: Real>(&self, a: T) -> T {
        if a.re() < self.minimum_activation {
            T::cst(self.minimum_activation)
        } else if a.re() > 1.0 {
            T::one()
        } else {
            a
        }
    }

    /// OpenSim's fibre length clamp, `max(l_M, minimum_fiber_length)`.
    pub fn clamp_fiber_length<T: Real>(&self, l: T) -> T {
        if l.re() < self.min_fiber_length {
            T::cst(self.min_fiber_length)
        } else {
            l
        }
    }

    /// First-order activation dynamics of the muscle (OpenSim MuscleFirstOrderActivationDynamicModel,
    /// without its clamps).
    pub fn activation_dynamics(&self) -> ActivationDynamics {
        ActivationDynamics::FirstOrder {
            tau_act: self.params.activation_time_constant,
            tau_deact: self.params.deactivation_time_constant,
        }
    }

    fn length_info<T: Real>(&self, l_mt: T, lce: T) -> LengthInfo<T> {
        let lce_norm = lce / self.params.optimal_fiber_length;
        let pen = self.pennation.pennation(lce);
        LengthInfo {
            tendon_length: l_mt - lce * pen.cos,
            fal: self.fal.eval(lce_norm),
            fpe: self.fpe.eval(lce_norm),
            lce,
            lce_norm,
            pen,
        }
    }

    /// Tendon lengthening speed from the fibre velocity (MuscleFixedWidthPennationModel
    /// calcPennationAngularVelocity and calcTendonVelocity).
    fn tendon_velocity<T: Real>(&self, li: &LengthInfo<T>, v_mt: T, v: T) -> T {
        let dphidt = if self.params.pennation_angle_at_optimal > f64::EPSILON {
            -(v / li.lce) * (li.pen.sin / li.pen.cos)
        } else {
            T::zero()
        };
        v_mt - v * li.pen.cos + li.lce * li.pen.sin * dphidt
    }

    #[allow(clippy::too_many_arguments)]
    fn output<T: Real>(
        &self,
        a: T,
        li: &LengthInfo<T>,
        v: T,
        v_norm: T,
        fv: T,
        tendon_force: T,
        tendon_force_rate: T,
        tendon_velocity: T,
        forces: Option<(T, T, T, T)>,
    ) -> MuscleOutput<T> {
        let fmax = self.params.max_isometric_force;
        let (active, passive, damping, total) = forces.unwrap_or((T::zero(), T::zero(), T::zero(), T::zero()));
        let along = total * li.pen.cos;
        MuscleOutput {
            activation: a,
            tendon_force: tendon_force * fmax,
            normalized_tendon_force: tendon_force,
            normalized_tendon_force_derivative: tendon_force_rate,
            tendon_length: li.tendon_length,
            normalized_tendon_length: li.tendon_length / self.params.tendon_slack_length,
            tendon_velocity,
            fiber_length: li.lce,
            normalized_fiber_length: li.lce_norm,
            fiber_velocity: v,
            normalized_fiber_velocity: v_norm,
            pennation_angle: li.pen.angle,
            cos_pennation_angle: li.pen.cos,
            active_force_length_multiplier: li.fal,
            passive_force_multiplier: li.fpe,
            force_velocity_multiplier: fv,
            active_fiber_force: active * fmax,
            passive_fiber_force: passive * fmax,
            damping_fiber_force: damping * fmax,
            fiber_force: total * fmax,
            fiber_force_along_tendon: along * fmax,
            equilibrium_residual: along - tendon_force,
        }
    }

    /// Normalized fibre forces `(a fL fV, fPE, beta v, sum)` (calcFiberForce).
    fn fiber_forces<T: Real>(&self, a: T, li: &LengthInfo<T>, fv: T, v_norm: T) -> (T, T, T, T) {
        let active = a * li.fal * fv;
        let damping = v_norm * self.damping;
        (active, li.fpe, damping, active + li.fpe + damping)
    }

    /// Compliant tendon, OpenSim's state derivatives (explicit form, as in Park-style forward
    /// simulation): state `(activation, fiber_length)`; returns the fibre velocity
    /// (`fiber_velocity` = d fiber_length / dt) with everything else OpenSim computes
    /// (calcMuscleLengthInfo, calcFiberVelocityInfo, calcMuscleDynamicsInfo). Activation and fibre
    /// length are clamped as in OpenSim. When the fibre is at its minimum length and would shorten
    /// further, OpenSim's "clamped" state: zero fibre velocity and zero fibre force.
    /// For a rigid-tendon muscle this is [`Millard2012Equilibrium::tendon_force_rigid`].
    pub fn fiber_velocity_explicit<T: Real>(&self, a: T, l_mt: T, v_mt: T, l_m: T) -> MuscleOutput<T> {
        if self.params.ignore_tendon_compliance {
            return self.tendon_force_rigid(a, l_mt, v_mt);
        }
        let a = self.clamp_activation(a);
        let li = self.length_info(l_mt, self.clamp_fiber_length(l_m));
        let ls = self.params.tendon_slack_length;
        let (fse, kse) = self.fse.eval_with_slope(li.tendon_length / ls);
        let (mut v_norm, mut fv) = if self.damping == 0.0 {
            // Millard 2013 eq. 6 (calcFv, then the inverse force-velocity curve).
            let fv = (fse / li.pen.cos - li.fpe) / (a * li.fal);
            (self.fv_inv.eval(fv), fv)
        } else {
            let v = self.damped_normalized_velocity(a * li.fal, li.fpe, fse, li.pen.cos);
            (v, self.fv.eval(v))
        };
        let mut v = v_norm * self.max_velocity();
        let mut vt = self.tendon_velocity(&li, v_mt, v);
        let clamped = li.lce.re() <= self.min_fiber_length && v.re() <= 0.0;
        if clamped {
            v = T::zero();
            v_norm = T::zero();
            vt = v_mt;
            fv = T::one();
        }
        let forces = (!clamped).then(|| self.fiber_forces(a, &li, fv, v_norm));
        self.output(a, &li, v, v_norm, fv, fse, kse * vt / ls, vt, forces)
    }

    /// Normalized fibre velocity solving `(a_fl fV(v) + fpe + beta v) cos = fse` (Millard 2013 eq. 8,
    /// OpenSim calcDampedNormFiberVelocity). The left side increases strictly with `v`.
    fn damped_normalized_velocity<T: Real>(&self, a_fl: T, fpe: T, fse: T, cos: T) -> T {
        let beta = self.damping;
        let (af, fp, fs, c) = (a_fl.re(), fpe.re(), fse.re(), cos.re());
        let g = |v: f64| {
            let t = self.fv.taylor(v);
            ((af * t[0] + fp + beta * v) * c - fs, (af * t[1] + beta) * c)
        };
        // Start where OpenSim starts: the inverse curve at the undamped estimate, within [-1, 1].
        let fv0 = (fs / c.max(0.01) - fp) / (af.max(0.0001));
        let start = self.fv_inv.value(fv0).clamp(-1.0, 1.0);
        let v0 = solve_increasing(g, if start.is_finite() { start } else { 0.0 });
        // Newton steps in T with the f64 slope: each fixes one more derivative order exactly.
        let c = self.fv.taylor(v0);
        let slope = (af * c[1] + beta) * cos.re();
        let mut v = T::cst(v0);
        for _ in 0..3 {
            let fvv = super::curves::taylor_eval(&c, v);
            let r = (a_fl * fvv + fpe + v * beta) * cos - fse;
            v -= r / slope;
        }
        v
    }

    /// Fibre-length state in implicit form: state `fiber_length`, its derivative `v_m` as a control;
    /// the `equilibrium_residual` `(a fL fV + fPE + beta v) cos - fT` (normalized) must be driven to 0.
    /// No velocity clamp (bounds on the fibre length keep it above [`Self::minimum_fiber_length`]).
    /// `normalized_tendon_force_derivative` is the rate implied by `v_m`.
    pub fn fiber_length_implicit<T: Real>(&self, a: T, l_mt: T, v_mt: T, l_m: T, v_m: T) -> MuscleOutput<T> {
        if self.params.ignore_tendon_compliance {
            return self.tendon_force_rigid(a, l_mt, v_mt);
        }
        let a = self.clamp_activation(a);
        let li = self.length_info(l_mt, self.clamp_fiber_length(l_m));
        let ls = self.params.tendon_slack_length;
        let (fse, kse) = self.fse.eval_with_slope(li.tendon_length / ls);
        let v_norm = v_m / self.max_velocity();
        let fv = self.fv.eval(v_norm);
        let vt = self.tendon_velocity(&li, v_mt, v_m);
        let forces = self.fiber_forces(a, &li, fv, v_norm);
        self.output(a, &li, v_m, v_norm, fv, fse, kse * vt / ls, vt, Some(forces))
    }

    /// Rigid tendon (`ignore_tendon_compliance`): the tendon stays at its slack length,
    /// `l_M = sqrt(h^2 + (l_MT - l_s)^2)` clamped to the minimum fibre length,
    /// `v_M = v_MT cos(alpha)`; zero fibre velocity if the tendon would have to buckle or the clamped
    /// fibre would shorten. OpenSim keeps the fibre force non-negative by saturating the damping
    /// force. The tendon force is the fibre force along the tendon.
    pub fn tendon_force_rigid<T: Real>(&self, a: T, l_mt: T, v_mt: T) -> MuscleOutput<T> {
        let a = self.clamp_activation(a);
        let ls = self.params.tendon_slack_length;
        let lce = self.clamp_fiber_length(self.pennation.fiber_length(l_mt, T::cst(ls)));
        let li = self.length_info(l_mt, lce);
        let (mut v, mut v_norm, mut fv) = if li.tendon_length.re() < ls - SIGNIFICANT_REAL {
            (T::zero(), T::zero(), T::one())
        } else {
            let v = v_mt * li.pen.cos;
            let vn = v / self.max_velocity();
            (v, vn, self.fv.eval(vn))
        };
        let mut vt = T::zero();
        let clamped = li.lce.re() <= self.min_fiber_length && v.re() <= 0.0;
        if clamped {
            v = T::zero();
            v_norm = T::zero();
            fv = T::one();
            vt = v_mt;
        }
        let forces = (!clamped).then(|| {
            let (act, pas, mut damp, mut total) = self.fiber_forces(a, &li, fv, v_norm);
            if total.re() < 0.0 {
                total = T::zero();
                damp = -act - pas;
            }
            (act, pas, damp, total)
        });
        let ft = forces.map_or(T::zero(), |f| f.3 * li.pen.cos);
        let mut out = self.output(a, &li, v, v_norm, fv, ft, T::zero(), vt, forces);
        out.equilibrium_residual = T::zero();
        out
    }

    /// Compliant tendon with the normalized tendon force `f_t` as the state and `df_t = d f_t / dt`
    /// as a control (the form of [`DeGrooteFregly2016::compliant_implicit`]): tendon length from the
    /// inverse of the tendon curve, tendon speed `l_s df_t / fT'(l_T)`, fibre from the rest; the
    /// `equilibrium_residual` must be driven to 0. The tendon curve is flat (zero) below slack
    /// length, so this form needs `f_t > 0`: for `f_t <= 0` the tendon is taken at its slack length
    /// and not stretching.
    pub fn compliant_implicit<T: Real>(&self, a: T, l_mt: T, v_mt: T, f_t: T, df_t: T) -> MuscleOutput<T> {
        if self.params.ignore_tendon_compliance {
            return self.tendon_force_rigid(a, l_mt, v_mt);
        }
        let a = self.clamp_activation(a);
        let ls = self.params.tendon_slack_length;
        let (lt_norm, dlt_df) = self.fse_inv.eval_with_slope(f_t);
        let tl = lt_norm * ls;
        let vt = df_t * dlt_df * ls;
        let lce = self.clamp_fiber_length(self.pennation.fiber_length(l_mt, tl));
        let mut li = self.length_info(l_mt, lce);
        li.tendon_length = tl;
        let v = (v_mt - vt) * li.pen.cos;
        let v_norm = v / self.max_velocity();
        let fv = self.fv.eval(v_norm);
        let forces = self.fiber_forces(a, &li, fv, v_norm);
        self.output(a, &li, v, v_norm, fv, f_t, df_t, vt, Some(forces))
    }

    /// Static equilibrium fibre length (m) at activation `a` and muscle-tendon length `l_mt`, for
    /// initial states: fibre and tendon not moving, `(a fL + fPE) cos(alpha) = fT` (OpenSim
    /// `computeInitialFiberEquilibrium`, which solves the same static problem by Newton from a tendon
    /// at 1.01 slack lengths; here a safeguarded Newton from the same start, bracketed between the
    /// shortest allowed fibre and a slack tendon). Returns the minimum fibre length when the fibre
    /// cannot balance the tendon at any allowed length (OpenSim's "fiber at lower bound"). For a rigid
    /// tendon, the rigid-tendon fibre length.
    pub fn equilibrium_fiber_length(&self, a: f64, l_mt: f64) -> Result<f64, String> {
        let ls = self.params.tendon_slack_length;
        if self.params.ignore_tendon_compliance {
            return Ok(self.clamp_fiber_length(self.pennation.fiber_length(l_mt, ls)));
        }
        let a = self.clamp_activation(a);
        let h = self.pennation.height;
        let residual = |along: Dual<f64>| {
            let lce = (along * along + h * h).sqrt();
            let li = self.length_info(Dual::cst(l_mt), lce);
            let fse = self.fse.eval((Dual::cst(l_mt) - along) / ls);
            (li.fal * a + li.fpe) * li.pen.cos - fse
        };
        let (lo, hi) = (self.min_fiber_length_along_tendon, l_mt - ls);
        if !(l_mt.is_finite() && a.is_finite()) {
            return Err(format!("muscle '{}': non-finite activation {a} or length {l_mt}", self.params.name));
        }
        if hi <= lo || residual(Dual::cst(lo)).re >= 0.0 {
            return Ok(self.min_fiber_length);
        }
        let start = (l_mt - 1.01 * ls).clamp(lo, hi);
        let g = |x: f64| {
            let r = residual(Dual::new(x, 1.0));
            (r.re, r.du)
        };
        let along = solve_bracketed(g, lo, hi, start);
        let lce = (along * along + h * h).sqrt();
        if !lce.is_finite() {
            return Err(format!(
                "muscle '{}': no equilibrium fibre length at activation {a}, length {l_mt} m",
                self.params.name
            ));
        }
        Ok(self.clamp_fiber_length(lce))
    }

    /// The DeGrooteFregly2016Muscle OpenSim 4.6's `DeGrooteFregly2016Muscle::replaceMuscles` makes
    /// from this muscle: max isometric force, optimal fibre length, tendon slack length, pennation
    /// angle at optimal, max contraction velocity and `ignore_tendon_compliance` carried over;
    /// `tendon_strain_at_one_norm_force` from the TendonForceLengthCurve's
    /// `strain_at_one_norm_force`, `passive_fiber_strain_at_one_norm_force` from the
    /// FiberForceLengthCurve's `strain_at_one_norm_force`, `fiber_damping` copied (0 when below
    /// 0.001, as OpenSim's finalized property is). Curve shapes are otherwise not matched. The
    /// activation time constants go to [`Millard2012Equilibrium::degroote_activation_dynamics`].
    pub fn to_degroote(&self) -> DeGrooteFregly2016 {
        let p = &self.params;
        let mut d = DeGrooteFregly2016::new(
            &p.name,
            p.max_isometric_force,
            p.optimal_fiber_length,
            p.tendon_slack_length,
            p.pennation_angle_at_optimal,
        );
        d.max_contraction_velocity = p.max_contraction_velocity;
        d.tendon_strain_at_one_norm_force = p.tendon_force_length_curve.strain_at_one_norm_force;
        d.passive_fiber_strain_at_one_norm_force = p.fiber_force_length_curve.strain_at_one_norm_force;
        d.fiber_damping = self.damping;
        d.ignore_tendon_compliance = p.ignore_tendon_compliance;
        d
    }

    /// The De Groote 2016 activation dynamics with this muscle's time constants (replaceMuscles
    /// copies `activation_time_constant` and `deactivation_time_constant`).
    pub fn degroote_activation_dynamics(&self) -> ActivationDynamics {
        ActivationDynamics::DeGroote2016 {
            tau_act: self.params.activation_time_constant,
            tau_deact: self.params.deactivation_time_constant,
            smoothing: DEFAULT_TANH_SMOOTHING,
        }
    }
}

/// Root of a strictly increasing function given with its slope, `g(x) -> (value, slope)`: Newton
/// from `start` inside a bracket found by expansion, with bisection when a step leaves it.
/// NaN when there is no bracket (non-finite inputs).
#[allow(clippy::neg_cmp_op_on_partial_ord)] // written so that NaN stops the search
pub(crate) fn solve_increasing(g: impl Fn(f64) -> (f64, f64), start: f64) -> f64 {
    let mut step = 1.0;
    let mut lo = start - step;
    for _ in 0..100 {
        if !(g(lo).0 > 0.0) {
            break;
        }
        step *= 2.0;
        lo = start - step;
    }
    step = 1.0;
    let mut hi = start + step;
    for _ in 0..100 {
        if !(g(hi).0 < 0.0) {
            break;
        }
        step *= 2.0;
        hi = start + step;
    }
    if !(g(lo).0 <= 0.0 && g(hi).0 >= 0.0) {
        return f64::NAN;
    }
    solve_bracketed(g, lo, hi, start)
}

/// Root in `[lo, hi]` with `g(lo) <= 0 <= g(hi)`: safeguarded Newton from `start`.
pub(crate) fn solve_bracketed(g: impl Fn(f64) -> (f64, f64), mut lo: f64, mut hi: f64, start: f64) -> f64 {
    let mut x = start.clamp(lo, hi);
    for _ in 0..200 {
        let (r, s) = g(x);
        if r == 0.0 {
            return x;
        }
        if r < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let mut next = x - r / s;
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        let done = (next - x).abs() <= 1e-16 * (1.0 + x.abs()) || hi - lo <= 1e-16 * (1.0 + x.abs());
        x = next;
        if done {
            break;
        }
    }
    x
}
