//! The DeGroote-Fregly 2016 Hill-type muscle.
//!
//! Source: De Groote F, Kinney AL, Rao AV, Fregly BJ (2016). "Evaluation of direct collocation
//! optimal control problem formulations for solving the muscle redundancy problem." Annals of
//! Biomedical Engineering 44(10):2922-2936, doi:10.1007/s10439-016-1591-9, and its
//! supplementary material ("the supplement" below). OpenSim 4.x implements the same
//! model as `DeGrooteFregly2016Muscle` (Dembia, Bianco; OpenSim/Actuators/
//! DeGrooteFregly2016Muscle.h), with a few constants re-solved so that the curves pass through
//! their key points; [`CurveSet`] selects either set of constants.
//!
//! All curves are smooth, so the optimiser sees exact, continuous derivatives; every function
//! here is generic over [`Real`].
//!
//! Tendon compliance uses the normalized tendon force `f_t` as the state (De Groote 2016,
//! formulations 1 and 3): [`DeGrooteFregly2016::compliant_explicit`] returns `d f_t / dt`
//! (forward simulation, explicit collocation), [`DeGrooteFregly2016::compliant_implicit`] takes
//! `d f_t / dt` as an input and returns the equilibrium residual the OCP drives to zero.

use super::MuscleOutput;
use crate::scalar::Real;

/// Lower end of the fibre-length domain of the curves (OpenSim `getMinNormalizedFiberLength`);
/// the OpenSim passive curve is zero here.
pub const MIN_NORMALIZED_FIBER_LENGTH: f64 = 0.2;
/// Upper end of the fibre-length domain (OpenSim `getMaxNormalizedFiberLength`).
pub const MAX_NORMALIZED_FIBER_LENGTH: f64 = 1.8;
/// Bounds OpenSim/Moco put on the normalized tendon force state.
pub const MIN_NORMALIZED_TENDON_FORCE: f64 = 0.0;
pub const MAX_NORMALIZED_TENDON_FORCE: f64 = 5.0;

/// Which constants the curves use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CurveSet {
    /// OpenSim 4.6 `DeGrooteFregly2016Muscle` (Moco): b11, d1, d4 re-solved so that
    /// fL(1) = 1, fV(-1) = 0 and fV(0) = 1 exactly; tendon c2 = 1.0, c3 = 0.2 so that
    /// f_T(1) = 0 and f_T -> -0.2 as the tendon shortens; passive curve shifted to be zero at
    /// l = 0.2 instead of 1 so it is never negative in the domain. The default, because every
    /// component is checked against OpenSim 4.6.
    #[default]
    OpenSim,
    /// As published: supplement of De Groote et al. 2016 and the authors' code
    /// (simtk.org/projects/optcntrlmuscle, unrounded b and d values); tendon c2 = 0.995,
    /// c3 = 0.250 (f_T(1) = -0.0118); passive curve of Thelen 2003, zero at l = 1.
    DeGroote2016,
}

/// The shape constants of the four curves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurveConstants {
    /// Active force-length: three Gaussian-like terms, `b[k] = [b1k, b2k, b3k, b4k]`
    /// (De Groote 2016 supplement, active force-length).
    pub b: [[f64; 4]; 3],
    /// Force-velocity `[d1, d2, d3, d4]` (supplement, force-velocity).
    pub d: [f64; 4],
    /// Tendon force-length `[c1, c2, c3]` (supplement, tendon force-length).
    pub c: [f64; 3],
    /// Passive force-length exponential shape factor kPE (supplement, passive force-length).
    pub kpe: f64,
    /// Normalized fibre length at which the passive curve is zero.
    pub passive_zero_length: f64,
}

/// OpenSim 4.6 constants (DeGrooteFregly2016Muscle.h, private constexpr members).
const OPENSIM_CONSTANTS: CurveConstants = CurveConstants {
    b: [
        // b11 re-solved by OpenSim so that fL(1) = 1; the rest from the authors' code.
        [0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465],
        [0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188],
        // b33 = 0.5 * sqrt(0.5)
        [0.1, 1.0, 0.353553390593274, 0.0],
    ],
    // d2, d3 as in the supplement; d1, d4 re-solved so fV(-1) = 0, fV(0) = 1.
    d: [-0.3211346127989808, -8.149, -0.374, 0.8825327733249912],
    c: [0.200, 1.0, 0.200],
    kpe: 4.0,
    passive_zero_length: MIN_NORMALIZED_FIBER_LENGTH,
};

/// Published constants: b and d from the authors' MATLAB code (simtk.org/projects/optcntrlmuscle,
/// `Faparam`, `Fvparam`), which the supplement prints rounded (b11 = 0.815, d1 = -0.318,
/// d2 = -8.149, d3 = -0.374, d4 = 0.886); c and kPE from the supplement.
const DEGROOTE_2016_CONSTANTS: CurveConstants = CurveConstants {
    b: [
        [0.814483478343008, 1.055033428970575, 0.162384573599574, 0.063303448465465],
        [0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188],
        [0.1, 1.0, 0.353553390593274, 0.0],
    ],
    d: [-0.318323436899127, -8.14915604347525, -0.374121508647863, 0.885644059915004],
    c: [0.200, 0.995, 0.250],
    kpe: 4.0,
    passive_zero_length: 1.0,
};

impl CurveSet {
    pub fn constants(self) -> &'static CurveConstants {
        match self {
            CurveSet::OpenSim => &OPENSIM_CONSTANTS,
            CurveSet::DeGroote2016 => &DEGROOTE_2016_CONSTANTS,
        }
    }
}

/// `asinh(x)`, written so that it keeps its precision for large negative `x`.
fn asinh<T: Real>(x: T) -> T {
    if x.re() >= 0.0 {
        (x + (x * x + 1.0).sqrt()).ln()
    } else {
        -((-x) + (x * x + 1.0).sqrt()).ln()
    }
}

fn sinh<T: Real>(x: T) -> T {
    (x.exp() - (-x).exp()) * 0.5
}

impl CurveConstants {
    /// Active force-length multiplier (De Groote 2016 supplement, with the denominator squared as
    /// OpenSim notes the supplement omits):
    /// `fL = sum_k b1k exp(-0.5 (x - b2k)^2 / (b3k + b4k x)^2)`.
    /// `width_scale` stretches the curve about its peak, `x = (l - 1) / width_scale + 1`
    /// (OpenSim property `active_force_width_scale`).
    pub fn active_force_length<T: Real>(&self, l: T, width_scale: f64) -> T {
        let x = (l - 1.0) / width_scale + 1.0;
        let mut f = T::zero();
        for [b1, b2, b3, b4] in self.b {
            let num = x - b2;
            let den = x * b4 + b3;
            f += ((num * num) / (den * den) * -0.5).exp() * b1;
        }
        f
    }

    /// Passive force-length multiplier (De Groote 2016 supplement, the Thelen 2003 exponential):
    /// `fPE = (exp(kPE (l - 1) / e0) - s) / (exp(kPE) - s)`, `s = exp(kPE (l0 - 1) / e0)`, where
    /// `l0` is [`CurveConstants::passive_zero_length`] (1 as published; 0.2 in OpenSim, which
    /// keeps the force non-negative on the whole domain).
    pub fn passive_force_length<T: Real>(&self, l: T, e0: f64) -> T {
        let offset = (self.kpe * (self.passive_zero_length - 1.0) / e0).exp();
        let denom = self.kpe.exp() - offset;
        (((l - 1.0) * (self.kpe / e0)).exp() - offset) / denom
    }

    /// Force-velocity multiplier (De Groote 2016 supplement):
    /// `fV = d1 ln(d2 v + d3 + sqrt((d2 v + d3)^2 + 1)) + d4 = d1 asinh(d2 v + d3) + d4`,
    /// `v` the fibre velocity in maximum contraction velocities (-1 = fastest shortening).
    pub fn force_velocity<T: Real>(&self, v: T) -> T {
        let [d1, d2, d3, d4] = self.d;
        asinh(v * d2 + d3) * d1 + d4
    }

    /// `d fV / d v = d1 d2 / sqrt((d2 v + d3)^2 + 1)`, positive: fV increases with velocity.
    pub fn force_velocity_slope<T: Real>(&self, v: T) -> T {
        let [d1, d2, d3, _] = self.d;
        let x = v * d2 + d3;
        (x * x + 1.0).sqrt().recip() * (d1 * d2)
    }

    /// Inverse of [`CurveConstants::force_velocity`]: `v = (sinh((fV - d4) / d1) - d3) / d2`
    /// (De Groote 2016 supplement; OpenSim notes the printed version lacks the `- d3`).
    pub fn force_velocity_inverse<T: Real>(&self, fv: T) -> T {
        let [d1, d2, d3, d4] = self.d;
        (sinh((fv - d4) / d1) - d3) / d2
    }

    /// Tendon force-length (De Groote 2016 supplement): `f_T = c1 exp(kT (l_T - c2)) - c3`,
    /// `l_T` normalized by the slack length.
    pub fn tendon_force_length<T: Real>(&self, lt: T, kt: f64) -> T {
        let [c1, c2, c3] = self.c;
        ((lt - c2) * kt).exp() * c1 - c3
    }

    /// Inverse of the tendon curve: `l_T = ln((f_T + c3) / c1) / kT + c2`; defined for
    /// `f_T > -c3`.
    pub fn tendon_force_length_inverse<T: Real>(&self, ft: T, kt: f64) -> T {
        let [c1, c2, c3] = self.c;
        ((ft + c3) / c1).ln() / kt + c2
    }

    /// `d f_T / d l_T = kT c1 exp(kT (l_T - c2))`.
    pub fn tendon_force_length_slope<T: Real>(&self, lt: T, kt: f64) -> T {
        let [c1, c2, _] = self.c;
        ((lt - c2) * kt).exp() * (c1 * kt)
    }

    /// Tendon stiffness parameter from the strain at which the tendon force is 1:
    /// `f_T(1 + e) = 1  =>  kT = ln((1 + c3) / c1) / (1 + e - c2)` (OpenSim
    /// DeGrooteFregly2016Muscle, property `tendon_strain_at_one_norm_force`).
    pub fn kt_from_strain(&self, strain_at_one_norm_force: f64) -> f64 {
        let [c1, c2, c3] = self.c;
        ((1.0 + c3) / c1).ln() / (1.0 + strain_at_one_norm_force - c2)
    }

    /// Inverse of [`CurveConstants::kt_from_strain`]: the published kT = 35 with the published
    /// constants is a strain of 0.0474 at one normalized force.
    pub fn strain_from_kt(&self, kt: f64) -> f64 {
        let [c1, c2, c3] = self.c;
        ((1.0 + c3) / c1).ln() / kt + c2 - 1.0
    }
}

/// A DeGroote-Fregly 2016 muscle-tendon unit. Parameter names and defaults follow OpenSim 4.6
/// `DeGrooteFregly2016Muscle`, so a model read from an .osim file maps onto it one to one.
#[derive(Clone, Debug, PartialEq)]
pub struct DeGrooteFregly2016 {
    pub name: String,
    /// N.
    pub max_isometric_force: f64,
    /// m.
    pub optimal_fiber_length: f64,
    /// m.
    pub tendon_slack_length: f64,
    /// rad, in [0, pi/2).
    pub pennation_angle_at_optimal: f64,
    /// Optimal fibre lengths per second (OpenSim default 10).
    pub max_contraction_velocity: f64,
    /// Tendon strain at which the tendon force equals `max_isometric_force` (OpenSim default
    /// 0.049; the published kT = 35 corresponds to 0.0474 with the published constants).
    pub tendon_strain_at_one_norm_force: f64,
    /// e0 of the passive curve (De Groote 2016 / OpenSim default 0.6).
    pub passive_fiber_strain_at_one_norm_force: f64,
    /// Stretches the active force-length curve about its peak (OpenSim default 1, must be >= 1).
    pub active_force_width_scale: f64,
    /// Damping force `fiber_damping * normalized fibre velocity * max_isometric_force` along the
    /// fibre (OpenSim property `fiber_damping`, default 0; the authors' code used 0.01, and
    /// OpenSim recommends a small value for optimisation because it improves convergence).
    pub fiber_damping: f64,
    /// Rigid tendon: the OCP uses [`DeGrooteFregly2016::tendon_force_rigid`] and no tendon state.
    pub ignore_tendon_compliance: bool,
    /// Drop the passive fibre force (OpenSim `ignore_passive_fiber_force`).
    pub ignore_passive_fiber_force: bool,
    /// Which published constants the curves use.
    pub curves: CurveSet,
}

impl DeGrooteFregly2016 {
    /// A muscle with OpenSim's defaults for everything but the four architecture parameters.
    pub fn new(
        name: &str,
        max_isometric_force: f64,
        optimal_fiber_length: f64,
        tendon_slack_length: f64,
        pennation_angle_at_optimal: f64,
    ) -> Self {
        DeGrooteFregly2016 {
            name: name.to_string(),
            max_isometric_force,
            optimal_fiber_length,
            tendon_slack_length,
            pennation_angle_at_optimal,
            max_contraction_velocity: 10.0,
            tendon_strain_at_one_norm_force: 0.049,
            passive_fiber_strain_at_one_norm_force: 0.6,
            active_force_width_scale: 1.0,
            fiber_damping: 0.0,
            ignore_tendon_compliance: false,
            ignore_passive_fiber_force: false,
            curves: CurveSet::OpenSim,
        }
    }

    /// Check every parameter; the message names the muscle and the parameter.
    pub fn validate(&self) -> Result<(), String> {
        let n = &self.name;
        let positive = [
            ("max_isometric_force", self.max_isometric_force),
            ("optimal_fiber_length", self.optimal_fiber_length),
            ("tendon_slack_length", self.tendon_slack_length),
            ("max_contraction_velocity", self.max_contraction_velocity),
            ("tendon_strain_at_one_norm_force", self.tendon_strain_at_one_norm_force),
            ("passive_fiber_strain_at_one_norm_force", self.passive_fiber_strain_at_one_norm_force),
        ];
        for (what, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("muscle '{n}': {what} must be a finite number > 0, found {v}"));
            }
        }
        let p = self.pennation_angle_at_optimal;
        if !(p.is_finite() && (0.0..std::f64::consts::FRAC_PI_2 - 1e-12).contains(&p)) {
            return Err(format!("muscle '{n}': pennation_angle_at_optimal must be in [0, pi/2) rad, found {p}"));
        }
        let w = self.active_force_width_scale;
        if !(w.is_finite() && w >= 1.0) {
            return Err(format!("muscle '{n}': active_force_width_scale must be >= 1, found {w}"));
        }
        let d = self.fiber_damping;
        if !(d.is_finite() && d >= 0.0) {
            return Err(format!("muscle '{n}': fiber_damping must be a finite number >= 0, found {d}"));
        }
        Ok(())
    }

    pub fn constants(&self) -> &'static CurveConstants {
        self.curves.constants()
    }

    /// Tendon stiffness parameter kT of the tendon curve (see [`CurveConstants::kt_from_strain`]).
    pub fn kt(&self) -> f64 {
        self.constants().kt_from_strain(self.tendon_strain_at_one_norm_force)
    }

    /// Set the tendon stiffness by kT instead of by strain (e.g. the published kT = 35).
    pub fn set_kt(&mut self, kt: f64) {
        self.tendon_strain_at_one_norm_force = self.constants().strain_from_kt(kt);
    }

    /// The constant muscle thickness of the parallelogram pennation model,
    /// `w = l_opt sin(alpha_opt)` (OpenSim MuscleFixedWidthPennationModel; De Groote 2016 supplement).
    pub fn fiber_width(&self) -> f64 {
        self.optimal_fiber_length * self.pennation_angle_at_optimal.sin()
    }

    /// Maximum contraction velocity in m/s.
    pub fn max_contraction_velocity_m_s(&self) -> f64 {
        self.max_contraction_velocity * self.optimal_fiber_length
    }

    pub fn active_force_length<T: Real>(&self, normalized_fiber_length: T) -> T {
        self.constants().active_force_length(normalized_fiber_length, self.active_force_width_scale)
    }

    /// Zero when `ignore_passive_fiber_force` is set.
    pub fn passive_force_length<T: Real>(&self, normalized_fiber_length: T) -> T {
        if self.ignore_passive_fiber_force {
            return T::zero();
        }
        self.constants().passive_force_length(normalized_fiber_length, self.passive_fiber_strain_at_one_norm_force)
    }

    pub fn force_velocity<T: Real>(&self, normalized_fiber_velocity: T) -> T {
        self.constants().force_velocity(normalized_fiber_velocity)
    }

    pub fn force_velocity_inverse<T: Real>(&self, force_velocity_multiplier: T) -> T {
        self.constants().force_velocity_inverse(force_velocity_multiplier)
    }

    pub fn tendon_force_length<T: Real>(&self, normalized_tendon_length: T) -> T {
        self.constants().tendon_force_length(normalized_tendon_length, self.kt())
    }

    pub fn tendon_force_length_inverse<T: Real>(&self, normalized_tendon_force: T) -> T {
        self.constants().tendon_force_length_inverse(normalized_tendon_force, self.kt())
    }

    /// Fibre length and pennation from the fibre length projected on the tendon, for a muscle
    /// of constant thickness: `l_M = sqrt(l_along^2 + w^2)`, `cos(alpha) = l_along / l_M`
    /// (De Groote 2016 supplement; OpenSim calcMuscleLengthInfoHelper).
    fn geometry<T: Real>(&self, length_along_tendon: T) -> Geometry<T> {
        let w = self.fiber_width();
        if w == 0.0 {
            // Parallel fibres: no square root, so no infinite slope if the iterate passes zero.
            return Geometry { length: length_along_tendon, cos: T::one(), angle: T::zero() };
        }
        let length = (length_along_tendon * length_along_tendon + w * w).sqrt();
        Geometry { length, cos: length_along_tendon / length, angle: T::cst(w).atan2(length_along_tendon) }
    }

    /// Assemble the output once fibre length, fibre velocity and the tendon are known.
    #[allow(clippy::too_many_arguments)]
    fn assemble<T: Real>(
        &self,
        a: T,
        g: &Geometry<T>,
        fiber_velocity: T,
        tendon_length: T,
        tendon_velocity: T,
        tendon: Option<(T, T)>,
    ) -> MuscleOutput<T> {
        let fmax = self.max_isometric_force;
        let l_norm = g.length / self.optimal_fiber_length;
        let v_norm = fiber_velocity / self.max_contraction_velocity_m_s();
        let fl = self.active_force_length(l_norm);
        let fpe = self.passive_force_length(l_norm);
        let fv = self.force_velocity(v_norm);
        // Fibre force (De Groote 2016: a fL fV + fPE, plus OpenSim's linear damping).
        let active = a * fl * fv;
        let damping = v_norm * self.fiber_damping;
        let total = active + fpe + damping;
        let along = total * g.cos;
        let (f_t, df_t) = tendon.unwrap_or((along, T::zero()));
        MuscleOutput {
            activation: a,
            tendon_force: f_t * fmax,
            normalized_tendon_force: f_t,
            normalized_tendon_force_derivative: df_t,
            tendon_length,
            normalized_tendon_length: tendon_length / self.tendon_slack_length,
            tendon_velocity,
            fiber_length: g.length,
            normalized_fiber_length: l_norm,
            fiber_velocity,
            normalized_fiber_velocity: v_norm,
            pennation_angle: g.angle,
            cos_pennation_angle: g.cos,
            active_force_length_multiplier: fl,
            passive_force_multiplier: fpe,
            force_velocity_multiplier: fv,
            active_fiber_force: active * fmax,
            passive_fiber_force: fpe * fmax,
            damping_fiber_force: damping * fmax,
            fiber_force: total * fmax,
            fiber_force_along_tendon: along * fmax,
            equilibrium_residual: along - f_t,
        }
    }

    /// Rigid tendon (De Groote 2016, formulation without tendon state): the tendon stays at its
    /// slack length, so the fibre takes up all of the length change,
    /// `l_along = l_MT - l_s`, `v_M = v_MT cos(alpha)`; the tendon force is the fibre force
    /// along the tendon.
    pub fn tendon_force_rigid<T: Real>(&self, activation: T, mt_length: T, mt_velocity: T) -> MuscleOutput<T> {
        let ls = self.tendon_slack_length;
        let g = self.geometry(mt_length - ls);
        let v = mt_velocity * g.cos;
        self.assemble(activation, &g, v, T::cst(ls), T::zero(), None)
    }

    /// Compliant tendon, implicit form (De Groote 2016 formulation 3; OpenSim/Moco
    /// `tendon_compliance_dynamics_mode = implicit`). State `f_t` (normalized tendon force),
    /// control `df_t = d f_t / dt`:
    /// - tendon length from the inverse tendon curve, `l_T = l_s f_T^-1(f_t)`;
    /// - fibre geometry from `l_MT - l_T`;
    /// - tendon velocity from differentiating the tendon curve in time,
    ///   `v_T = l_s df_t / (kT c1 exp(kT (l_T/l_s - c2))) = l_s df_t / (kT (f_t + c3))`;
    /// - fibre velocity `v_M = (v_MT - v_T) cos(alpha)`.
    ///
    /// The returned `equilibrium_residual = (a fL fV + fPE + damping v) cos(alpha) - f_t` must be
    /// constrained to zero. `f_t` must exceed `-c3` (the OCP bounds it to [0, 5]).
    pub fn compliant_implicit<T: Real>(
        &self,
        activation: T,
        mt_length: T,
        mt_velocity: T,
        normalized_tendon_force: T,
        normalized_tendon_force_derivative: T,
    ) -> MuscleOutput<T> {
        let c3 = self.constants().c[2];
        let (ls, kt) = (self.tendon_slack_length, self.kt());
        let lt = self.tendon_force_length_inverse(normalized_tendon_force) * ls;
        let g = self.geometry(mt_length - lt);
        let vt = normalized_tendon_force_derivative * ls / ((normalized_tendon_force + c3) * kt);
        let v = (mt_velocity - vt) * g.cos;
        self.assemble(activation, &g, v, lt, vt, Some((normalized_tendon_force, normalized_tendon_force_derivative)))
    }

    /// Only the implicit equilibrium residual (see [`DeGrooteFregly2016::compliant_implicit`]).
    pub fn equilibrium_residual<T: Real>(
        &self,
        activation: T,
        mt_length: T,
        mt_velocity: T,
        normalized_tendon_force: T,
        normalized_tendon_force_derivative: T,
    ) -> T {
        self.compliant_implicit(
            activation,
            mt_length,
            mt_velocity,
            normalized_tendon_force,
            normalized_tendon_force_derivative,
        )
        .equilibrium_residual
    }

    /// Compliant tendon, explicit form (De Groote 2016 formulation 1; OpenSim explicit mode):
    /// the fibre velocity is whatever makes the fibre force along the tendon equal `f_t`,
    /// `a fL fV(v) + fPE + damping v = f_t / cos(alpha)`. Without damping this is the closed form
    /// `v = fV^-1((f_t / cos(alpha) - fPE) / (a fL))` (needs `a fL > 0`). With damping the
    /// left side is strictly increasing in `v`, so a safeguarded Newton solve in `f64` finds
    /// the root, and two Newton steps in `T` from that root give exact first and second
    /// derivatives (each step in dual arithmetic fixes one more derivative order).
    ///
    /// Unlike OpenSim 4.6's explicit mode, which leaves damping out of this inversion (so its
    /// fibre force along the tendon differs from the tendon force when damping is non-zero),
    /// the balance here includes it; the two agree when `fiber_damping = 0`.
    ///
    /// Returns `normalized_tendon_force_derivative = kT (f_t + c3) v_T / l_s`, with
    /// `v_T = v_MT - v_M / cos(alpha)`.
    pub fn compliant_explicit<T: Real>(
        &self,
        activation: T,
        mt_length: T,
        mt_velocity: T,
        normalized_tendon_force: T,
    ) -> MuscleOutput<T> {
        let c3 = self.constants().c[2];
        let (ls, kt) = (self.tendon_slack_length, self.kt());
        let ft = normalized_tendon_force;
        let lt = self.tendon_force_length_inverse(ft) * ls;
        let g = self.geometry(mt_length - lt);
        let l_norm = g.length / self.optimal_fiber_length;
        let a_fl = activation * self.active_force_length(l_norm);
        let target = ft / g.cos - self.passive_force_length(l_norm);
        let v_norm = self.solve_fiber_velocity(a_fl, target);
        let v = v_norm * self.max_contraction_velocity_m_s();
        let vt = mt_velocity - v / g.cos;
        let dft = (ft + c3) * vt * (kt / ls);
        self.assemble(activation, &g, v, lt, vt, Some((ft, dft)))
    }

    /// Normalized fibre velocity solving `a_fl fV(v) + damping v = target`.
    fn solve_fiber_velocity<T: Real>(&self, a_fl: T, target: T) -> T {
        let beta = self.fiber_damping;
        let c = self.constants();
        if beta == 0.0 {
            return c.force_velocity_inverse(target / a_fl);
        }
        let (af, tg) = (a_fl.re(), target.re());
        let g = |v: f64| af * c.force_velocity(v) + beta * v - tg;
        let dg = |v: f64| af * c.force_velocity_slope(v) + beta;
        // Bracket the root: g is strictly increasing and unbounded both ways (beta > 0).
        let (mut lo, mut hi) = (-1.0, 1.0);
        let mut k = 0;
        while g(lo) > 0.0 && k < 200 {
            lo *= 2.0;
            k += 1;
        }
        while g(hi) < 0.0 && k < 400 {
            hi *= 2.0;
            k += 1;
        }
        if !(g(lo) <= 0.0 && g(hi) >= 0.0) {
            // Non-finite inputs: no root to find; let NaN propagate to the caller.
            return T::cst(f64::NAN);
        }
        // Newton with bisection fallback (keeps the iterate inside the bracket).
        let mut v = if lo < 0.0 && hi > 0.0 { 0.0 } else { 0.5 * (lo + hi) };
        for _ in 0..200 {
            let gv = g(v);
            if gv == 0.0 {
                break;
            }
            if gv < 0.0 {
                lo = v;
            } else {
                hi = v;
            }
            let mut next = v - gv / dg(v);
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            let done = (next - v).abs() <= 1e-15 * (1.0 + v.abs());
            v = next;
            if done {
                break;
            }
        }
        // Two Newton steps in T carry the derivatives through the root exactly (to 2nd order).
        let mut vt = T::cst(v);
        for _ in 0..2 {
            let r = a_fl * c.force_velocity(vt) + vt * beta - target;
            let s = a_fl * c.force_velocity_slope(vt) + beta;
            vt -= r / s;
        }
        vt
    }

    /// Normalized tendon force at which the muscle is in equilibrium with `d f_t / dt = 0`
    /// (the tendon does not stretch, so the fibre moves with the whole unit), for initial
    /// guesses and initial states; OpenSim's computeInitialFiberEquilibrium solves the same
    /// problem by bisection on [0, 5].
    pub fn equilibrium_normalized_tendon_force(
        &self,
        activation: f64,
        mt_length: f64,
        mt_velocity: f64,
    ) -> Result<f64, String> {
        let r = |ft: f64| self.equilibrium_residual(activation, mt_length, mt_velocity, ft, 0.0);
        let (mut lo, mut hi) = (MIN_NORMALIZED_TENDON_FORCE, MAX_NORMALIZED_TENDON_FORCE);
        let (mut rlo, rhi) = (r(lo), r(hi));
        if !(rlo.is_finite() && rhi.is_finite()) || rlo * rhi > 0.0 {
            return Err(format!(
                "muscle '{}': no equilibrium tendon force in [{lo}, {hi}] at activation {activation}, \
                 length {mt_length} m, speed {mt_velocity} m/s (residuals {rlo} and {rhi})",
                self.name
            ));
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            let rm = r(mid);
            if rm == 0.0 {
                return Ok(mid);
            }
            if (rm < 0.0) == (rlo < 0.0) {
                lo = mid;
                rlo = rm;
            } else {
                hi = mid;
            }
            if hi - lo < 1e-15 {
                break;
            }
        }
        Ok(0.5 * (lo + hi))
    }
}

struct Geometry<T> {
    length: T,
    cos: T,
    angle: T,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn published_kt_is_strain_0474() {
        let c = CurveSet::DeGroote2016.constants();
        let e = c.strain_from_kt(35.0);
        assert!((e - 0.04736).abs() < 1e-4, "{e}");
        assert!((c.kt_from_strain(e) - 35.0).abs() < 1e-12);
    }

    #[test]
    fn validate_names_muscle_and_parameter() {
        let mut m = DeGrooteFregly2016::new("soleus_r", 1000.0, 0.05, 0.25, 0.4);
        assert!(m.validate().is_ok());
        m.optimal_fiber_length = -1.0;
        let e = m.validate().unwrap_err();
        assert!(e.contains("soleus_r") && e.contains("optimal_fiber_length"), "{e}");
        m.optimal_fiber_length = 0.05;
        m.pennation_angle_at_optimal = 2.0;
        assert!(m.validate().unwrap_err().contains("pennation_angle_at_optimal"));
    }
}
