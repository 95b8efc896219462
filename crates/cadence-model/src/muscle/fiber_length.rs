//! The fibre-length state (OpenSim's `fiber_length`, the state of Millard2012EquilibriumMuscle and
//! Thelen2003Muscle) for the DeGrooteFregly2016 muscle, so that every model offers the same
//! fibre-length forms through [`crate::model::Muscle`]:
//! - explicit: fibre velocity from the equilibrium `(a fL fV(v) + fPE + beta v) cos(alpha) = fT`;
//! - implicit: the fibre velocity is a control and the equilibrium residual a constraint.
//!
//! Geometry and curves are DeGroote 2016's (see [`super::degroote`]): `l_along = sqrt(l_M^2 - w^2)`,
//! `w = l_opt sin(alpha_opt)`, tendon length `l_MT - l_along`.

use super::degroote::DeGrooteFregly2016;
use super::millard::solve_increasing;
use super::MuscleOutput;
use crate::scalar::Real;

struct Fiber<T> {
    lce: T,
    cos: T,
    angle: T,
    tendon_length: T,
    ft: T,
    dft_dlt: T,
    fal: T,
    fpe: T,
}

fn fiber<T: Real>(m: &DeGrooteFregly2016, l_mt: T, l_m: T) -> Fiber<T> {
    let w = m.fiber_width();
    let along = if w == 0.0 { l_m } else { (l_m * l_m - w * w).sqrt() };
    let tl = l_mt - along;
    let ls = m.tendon_slack_length;
    let ln = l_m / m.optimal_fiber_length;
    Fiber {
        lce: l_m,
        cos: along / l_m,
        angle: T::cst(w).atan2(along),
        tendon_length: tl,
        ft: m.tendon_force_length(tl / ls),
        dft_dlt: m.constants().tendon_force_length_slope(tl / ls, m.kt()),
        fal: m.active_force_length(ln),
        fpe: m.passive_force_length(ln),
    }
}

fn output<T: Real>(m: &DeGrooteFregly2016, a: T, f: &Fiber<T>, v: T, v_mt: T) -> MuscleOutput<T> {
    let fmax = m.max_isometric_force;
    let ls = m.tendon_slack_length;
    let v_norm = v / m.max_contraction_velocity_m_s();
    let fv = m.force_velocity(v_norm);
    let active = a * f.fal * fv;
    let damping = v_norm * m.fiber_damping;
    let total = active + f.fpe + damping;
    let along = total * f.cos;
    let vt = v_mt - v / f.cos;
    MuscleOutput {
        activation: a,
        tendon_force: f.ft * fmax,
        normalized_tendon_force: f.ft,
        normalized_tendon_force_derivative: f.dft_dlt * vt / ls,
        tendon_length: f.tendon_length,
        normalized_tendon_length: f.tendon_length / ls,
        tendon_velocity: vt,
        fiber_length: f.lce,
        normalized_fiber_length: f.lce / m.optimal_fiber_length,
        fiber_velocity: v,
        normalized_fiber_velocity: v_norm,
        pennation_angle: f.angle,
        cos_pennation_angle: f.cos,
        active_force_length_multiplier: f.fal,
        passive_force_multiplier: f.fpe,
        force_velocity_multiplier: fv,
        active_fiber_force: active * fmax,
        passive_fiber_force: f.fpe * fmax,
        damping_fiber_force: damping * fmax,
        fiber_force: total * fmax,
        fiber_force_along_tendon: along * fmax,
        equilibrium_residual: along - f.ft,
    }
}

/// Fibre velocity (the fibre-length state derivative) for the DeGrooteFregly2016 muscle: the `v`
/// with `a fL fV(v) + fPE + beta v = fT / cos(alpha)`, in closed form without damping (needs
/// `a fL > 0`), by a monotone Newton solve in `f64` and three Newton steps in `T` with damping.
/// For a rigid-tendon muscle, [`DeGrooteFregly2016::tendon_force_rigid`].
pub fn degroote_fiber_velocity_explicit<T: Real>(
    m: &DeGrooteFregly2016,
    a: T,
    l_mt: T,
    v_mt: T,
    l_m: T,
) -> MuscleOutput<T> {
    if m.ignore_tendon_compliance {
        return m.tendon_force_rigid(a, l_mt, v_mt);
    }
    let f = fiber(m, l_mt, l_m);
    let a_fl = a * f.fal;
    let target = f.ft / f.cos - f.fpe;
    let c = m.constants();
    let beta = m.fiber_damping;
    let v_norm = if beta == 0.0 {
        c.force_velocity_inverse(target / a_fl)
    } else {
        let (af, tg) = (a_fl.re(), target.re());
        let g = |v: f64| (af * c.force_velocity(v) + beta * v - tg, af * c.force_velocity_slope(v) + beta);
        let v0 = solve_increasing(g, 0.0);
        let slope = g(v0).1;
        let mut v = T::cst(v0);
        for _ in 0..3 {
            v -= (a_fl * c.force_velocity(v) + v * beta - target) / slope;
        }
        v
    };
    output(m, a, &f, v_norm * m.max_contraction_velocity_m_s(), v_mt)
}

/// Implicit fibre-length form for the DeGrooteFregly2016 muscle: `v_m` is given; drive the
/// `equilibrium_residual` to 0.
pub fn degroote_fiber_length_implicit<T: Real>(
    m: &DeGrooteFregly2016,
    a: T,
    l_mt: T,
    v_mt: T,
    l_m: T,
    v_m: T,
) -> MuscleOutput<T> {
    if m.ignore_tendon_compliance {
        return m.tendon_force_rigid(a, l_mt, v_mt);
    }
    output(m, a, &fiber(m, l_mt, l_m), v_m, v_mt)
}
