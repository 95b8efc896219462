//! OpenSim's `Schutte1993Muscle_Deprecated` (Schutte 1992, Schutte et al. 1993; OpenSim's
//! equations, opensim-core `OpenSim/Actuators/Schutte1993Muscle_Deprecated.cpp`): a compliant
//! tendon with the fibre length as its state, force-length curves given as functions in the
//! file, and the fibre velocity from an inverted force-velocity relation with damping. Time is
//! normalised by `time_scale`, lengths by the optimal fibre length.
//!
//! With `l = l_M / l_opt`, pennation `alpha = asin(sin(alpha_0) / l)` (fixed width),
//! `l_T = l_MT / l_opt - l cos(alpha)`, tendon force `f_T = curve_T((l_T - l_s) / l_s)`
//! (0 below slack), passive `f_P = curve_P(l)` (OpenSim's `exp(8 (l - 1)) / e^4` when the file
//! gives no curve), active `f_A = max(curve_A(l), 0)`, and the force the velocity must carry
//! `F = max(f_T / cos(alpha) - f_P, 0)`, the normalised fibre velocity is (kv = 0.15,
//! slope k = 0.13, f_max = 1.4, damping d):
//! - `F < -d`: `F / d`;
//! - `F < a f_A` (shortening): the root `(-b - sqrt(b^2 - 4 c)) / 2` of
//!   `c = kv (F - a f_A) / d`, `b = -kv (F / kv + a f_A + d) / d`;
//! - else (lengthening): `(-b + sqrt(b^2 - 4 c)) / 2` with
//!   `c = -(k kv / (d (kv + 1))) (F - a f_A)`, `b = -(F / d - f_max a f_A / d - k kv / (kv + 1))`;
//!
//! and `dl_M/dt = v l_opt / time_scale`. Static equilibrium (`F = a f_A`, zero velocity) is
//! `f_T = (a f_A + f_P) cos(alpha)`.

use super::MuscleOutput;
use crate::activation::ActivationDynamics;
use crate::function::Function1;
use crate::scalar::Real;

const KV: f64 = 0.15;
const SLOPE_K: f64 = 0.13;
const FMAX: f64 = 1.4;

#[derive(Clone, Debug, PartialEq)]
pub struct Schutte1993 {
    pub name: String,
    pub max_isometric_force: f64,
    pub optimal_fiber_length: f64,
    pub tendon_slack_length: f64,
    pub pennation_angle_at_optimal: f64,
    /// The Muscle base property (optimal fibre lengths per second, default 10); the model itself
    /// does not use it (its velocity scale is `time_scale`), a DeGroote replacement does.
    pub max_contraction_velocity: f64,
    /// s (default 0.1).
    pub time_scale: f64,
    /// Activation rise rate factor (default 7.667).
    pub activation1: f64,
    /// Activation and deactivation rate (default 1.459854).
    pub activation2: f64,
    /// Normalised damping (default 0.1).
    pub damping: f64,
    /// Normalised tendon force against tendon strain.
    pub tendon_force_length_curve: Function1,
    /// Active force against normalised fibre length.
    pub active_force_length_curve: Function1,
    /// Passive force against normalised fibre length; `None`: OpenSim's exponential.
    pub passive_force_length_curve: Option<Function1>,
}

impl Schutte1993 {
    pub fn validate(&self) -> Result<(), String> {
        let n = &self.name;
        for (what, v) in [
            ("max_isometric_force", self.max_isometric_force),
            ("optimal_fiber_length", self.optimal_fiber_length),
            ("tendon_slack_length", self.tendon_slack_length),
            ("time_scale", self.time_scale),
            ("damping", self.damping),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("muscle '{n}': {what} must be positive, found {v}"));
            }
        }
        if !(0.0..std::f64::consts::FRAC_PI_2).contains(&self.pennation_angle_at_optimal) {
            return Err(format!("muscle '{n}': pennation_angle_at_optimal must be in [0, pi/2), found {}", self.pennation_angle_at_optimal));
        }
        self.activation_dynamics().validate(n)
    }

    /// Its activation dynamics (see [`ActivationDynamics::Schutte1993`]).
    pub fn activation_dynamics(&self) -> ActivationDynamics {
        ActivationDynamics::Schutte1993 { activation1: self.activation1, activation2: self.activation2, time_scale: self.time_scale }
    }

    /// Fixed-width pennation at normalised fibre length `l` (OpenSim's calcPennation): 0 for a
    /// non-positive width ratio, pi/2 when the fibre is no longer than the muscle is wide.
    pub fn pennation<T: Real>(&self, l: T) -> T {
        let value = T::cst(self.pennation_angle_at_optimal.sin()) / l;
        if l.re() < 1e-13 || value.re() <= 0.0 {
            T::zero()
        } else if value.re() >= 1.0 {
            T::cst(std::f64::consts::FRAC_PI_2)
        } else {
            value.asin()
        }
    }

    /// Normalised tendon force at normalised tendon length `lt` (lengths over `l_opt`).
    pub fn tendon_force<T: Real>(&self, lt: T) -> T {
        let rest = self.tendon_slack_length / self.optimal_fiber_length;
        let strain = (lt - rest) / rest;
        if strain.re() < 0.0 {
            T::zero()
        } else {
            self.tendon_force_length_curve.value(strain)
        }
    }

    pub fn passive_force<T: Real>(&self, l: T) -> T {
        match &self.passive_force_length_curve {
            Some(c) => c.value(l),
            None => ((l - 1.0) * 8.0).exp() / 4.0f64.exp(),
        }
    }

    pub fn active_force<T: Real>(&self, l: T) -> T {
        self.active_force_length_curve.value(l).max_re(T::zero())
    }

    /// Normalised fibre velocity (optimal fibre lengths per `time_scale`) carrying the force `f`
    /// at activation `a` and active force-length multiplier `fa`.
    pub fn fiber_velocity<T: Real>(&self, a: T, fa: T, f: T) -> T {
        let d = self.damping;
        let afa = a * fa;
        if f.re() < -d {
            f / d
        } else if f.re() < afa.re() {
            let c = (f - afa) * (KV / d);
            let b = -(f / KV + afa + d) * (KV / d);
            (-b - (b * b - c * 4.0).sqrt()) * 0.5
        } else {
            let c = -(f - afa) * (SLOPE_K * KV / (d * (KV + 1.0)));
            let b = -(f / d - afa * (FMAX / d) - SLOPE_K * KV / (KV + 1.0));
            (-b + (b * b - c * 4.0).sqrt()) * 0.5
        }
    }

    /// OpenSim's state derivatives at state `(a, l_m)` (computeActuation): the fibre velocity
    /// `dl_m/dt` and every force. `v_mt` enters only at 90 degrees of pennation, where OpenSim
    /// moves the fibre with the whole unit.
    pub fn fiber_velocity_explicit<T: Real>(&self, a: T, l_mt: T, v_mt: T, l_m: T) -> MuscleOutput<T> {
        let lopt = self.optimal_fiber_length;
        let l = l_m / lopt;
        let alpha = self.pennation(l);
        let ca = alpha.cos();
        let lmt = l_mt / lopt;
        let lt = lmt - l * ca;
        let ft = self.tendon_force(lt);
        let fp = self.passive_force(l);
        let fa = self.active_force(l);
        let v = if ca.re().abs() <= 1e-13 {
            if ft.re().abs() <= 1e-13 {
                T::zero()
            } else {
                // OpenSim subtracts the slack length in metres from a normalised length here.
                let h = lmt - self.tendon_slack_length;
                let w = lopt * self.pennation_angle_at_optimal.sin();
                let l_new = (h * h + w * w).sqrt() / lopt;
                v_mt * (self.time_scale / lopt) * self.pennation(l_new).cos()
            }
        } else {
            self.fiber_velocity(a, fa, (ft / ca - fp).max_re(T::zero()))
        };
        self.output(a, l_m, alpha, ca, lt * lopt, ft, fp, fa, v * (lopt / self.time_scale), v_mt, T::zero())
    }

    /// Fibre-length state in implicit form: the fibre velocity `v_m` is a control and the
    /// `equilibrium_residual`, `(v_m - dl_m/dt) time_scale / l_opt` with `dl_m/dt` from
    /// [`Schutte1993::fiber_velocity_explicit`], must be driven to 0.
    pub fn fiber_length_implicit<T: Real>(&self, a: T, l_mt: T, v_mt: T, l_m: T, v_m: T) -> MuscleOutput<T> {
        let explicit = self.fiber_velocity_explicit(a, l_mt, v_mt, l_m);
        let residual = (v_m - explicit.fiber_velocity) * (self.time_scale / self.optimal_fiber_length);
        MuscleOutput { fiber_velocity: v_m, normalized_fiber_velocity: v_m * (self.time_scale / self.optimal_fiber_length), equilibrium_residual: residual, ..explicit }
    }

    /// The fibre length of static equilibrium, `f_T = (a f_A + f_P) cos(alpha)`, by bisection
    /// between the muscle's width and the whole unit's length (the residual falls as the fibre
    /// lengthens and the tendon shortens). A unit shorter than the tendon's slack length carries
    /// no force; its fibre is as short as the muscle is wide, as OpenSim sets it.
    pub fn equilibrium_fiber_length(&self, a: f64, l_mt: f64) -> Result<f64, String> {
        let lopt = self.optimal_fiber_length;
        let width = lopt * self.pennation_angle_at_optimal.sin();
        if l_mt <= self.tendon_slack_length {
            return Ok(width.max(1e-6 * lopt));
        }
        let residual = |l_m: f64| {
            let l = l_m / lopt;
            let ca = self.pennation(l).cos();
            self.tendon_force(l_mt / lopt - l * ca) - (a * self.active_force(l) + self.passive_force(l)) * ca
        };
        let (mut lo, mut hi) = (width.max(1e-6 * lopt), (l_mt * l_mt + width * width).sqrt());
        if residual(lo) < 0.0 || residual(hi) > 0.0 {
            return Err(format!(
                "no static equilibrium of Schutte1993 muscle '{}' at activation {a} and length {l_mt} m (residual {} at the shortest fibre, {} at the longest)",
                self.name,
                residual(lo),
                residual(hi)
            ));
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if residual(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo <= 1e-15 * hi {
                break;
            }
        }
        Ok(0.5 * (lo + hi))
    }

    /// OpenSim reports the active fibre force as `F_T / cos(alpha) - F_P` (the velocity-carrying
    /// part), and no total fibre force (NaN); here the fibre force is `F_T / cos(alpha)`.
    #[allow(clippy::too_many_arguments)]
    fn output<T: Real>(&self, a: T, l_m: T, alpha: T, ca: T, tl: T, ft: T, fp: T, fa: T, v: T, v_mt: T, residual: T) -> MuscleOutput<T> {
        let fmax = self.max_isometric_force;
        let lopt = self.optimal_fiber_length;
        let fiber = if ca.re().abs() > 1e-13 { ft / ca } else { T::zero() };
        MuscleOutput {
            activation: a,
            tendon_force: ft * fmax,
            normalized_tendon_force: ft,
            normalized_tendon_force_derivative: T::zero(),
            tendon_length: tl,
            normalized_tendon_length: tl / self.tendon_slack_length,
            // d(l_M cos(alpha))/dt = v_M / cos(alpha) at fixed width.
            tendon_velocity: if ca.re().abs() > 1e-13 { v_mt - v / ca } else { v_mt },
            fiber_length: l_m,
            normalized_fiber_length: l_m / lopt,
            fiber_velocity: v,
            normalized_fiber_velocity: v * (self.time_scale / lopt),
            pennation_angle: alpha,
            cos_pennation_angle: ca,
            active_force_length_multiplier: fa,
            passive_force_multiplier: fp,
            force_velocity_multiplier: T::cst(f64::NAN),
            active_fiber_force: (fiber - fp) * fmax,
            passive_fiber_force: fp * fmax,
            damping_fiber_force: T::zero(),
            fiber_force: fiber * fmax,
            fiber_force_along_tendon: ft * fmax,
            equilibrium_residual: residual,
        }
    }

    /// A DeGrooteFregly2016 muscle with this one's architecture, as Moco's replaceMuscles makes
    /// it from any muscle (its curves are De Groote's own).
    pub fn to_degroote(&self) -> super::DeGrooteFregly2016 {
        let mut m = super::DeGrooteFregly2016::new(&self.name, self.max_isometric_force, self.optimal_fiber_length, self.tendon_slack_length, self.pennation_angle_at_optimal);
        m.max_contraction_velocity = self.max_contraction_velocity;
        m
    }
}
