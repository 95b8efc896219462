//! The inverse problem's initial guess: static optimisation at each instant (activation
//! dynamics ignored, excitation = activation). Each instant is a least-norm problem,
//! `min sum a^2 + sum u^2` subject to the equilibrium `A [a; u] = b`, solved in closed form,
//! `x = A^T (A A^T)^-1 b`; activations that leave their bounds are held at the bound and the
//! rest solved again (a few passes). The excitations are then the ones that make those
//! activations under the muscle's activation dynamics (`da/dt` from the activations' central
//! differences, each instant's `da/dt = f(e, a)` solved for `e`), so the guess nearly satisfies
//! the defects too. A compliant tendon's normalised force starts at the tension static
//! optimisation found, its rate from the forces' central differences, and its activation is
//! then the one that holds the fibre-tendon equilibrium at that force and rate (the residual is
//! affine in activation). The solver then starts close to the optimum instead of from a flat
//! guess.

use super::prescribed::Prescribed;
use super::InverseActuator;
use cadence_model::multibody::solve_dense;
use cadence_ocp::{Problem, Trajectory};

/// Rounds of holding activations at their bounds.
const PASSES: usize = 4;

/// Static optimisation at `times` (problem time); `None` where an instant cannot be evaluated.
#[allow(clippy::too_many_arguments)]
pub fn static_optimization(
    problem: &Problem,
    pre: &Prescribed,
    actuators: &[InverseActuator],
    muscle_vars: &[(usize, usize)],
    tendon_vars: &[Option<(usize, usize)>],
    actuator_controls: &[usize],
    activation_bounds: [f64; 2],
    times: &[f64],
) -> Option<Trajectory> {
    let model = &pre.model;
    let rows = &pre.rows;
    let (nm, na, nr) = (model.muscles.len(), actuators.len(), rows.coordinates.len());
    let mut states = vec![];
    let mut controls = vec![];
    for &t in times {
        let p = pre.at(t).ok()?;
        // Equilibrium per row: sum_m (f0_m + s_m a_m) r_m + sum_k F_k u_k = required.
        let mut b = p.required.clone();
        let mut cols: Vec<Vec<f64>> = vec![vec![0.0; nr]; nm + na];
        for (m, mp) in p.muscles.iter().enumerate() {
            for &r in &pre.spanned_rows[m] {
                b[r] -= mp.tension_at_zero * mp.moment_arms[r];
                cols[m][r] = mp.tension_slope * mp.moment_arms[r];
            }
        }
        for (k, a) in actuators.iter().enumerate() {
            if let Some(r) = rows.row_of[a.coordinate] {
                cols[nm + k][r] = a.optimal_force;
            }
        }
        // `held[m]`: activation m held at this value.
        let mut held: Vec<Option<f64>> = vec![None; nm];
        let mut x = vec![0.0; nm + na];
        for _ in 0..PASSES {
            let mut rhs = b.clone();
            for (m, h) in held.iter().enumerate() {
                if let Some(v) = h {
                    rhs.iter_mut().zip(&cols[m]).for_each(|(y, c)| *y -= c * v);
                }
            }
            let free: Vec<usize> = (0..nm + na).filter(|&j| j >= nm || held[j].is_none()).collect();
            // A A^T over the free columns, regularised slightly for rows nothing free spans.
            let mut aat = vec![vec![0.0; nr]; nr];
            for &j in &free {
                let c = &cols[j];
                for (r1, row) in aat.iter_mut().enumerate() {
                    if c[r1] == 0.0 {
                        continue;
                    }
                    for (r2, v) in row.iter_mut().enumerate() {
                        *v += c[r1] * c[r2];
                    }
                }
            }
            for (r, row) in aat.iter_mut().enumerate() {
                row[r] += 1e-9;
            }
            let mut y = rhs;
            solve_dense(&mut aat, &mut y);
            for j in 0..nm + na {
                x[j] = match held.get(j).copied().flatten() {
                    Some(v) => v,
                    None => cols[j].iter().zip(&y).map(|(c, y)| c * y).sum(),
                };
            }
            let mut changed = false;
            for m in 0..nm {
                if held[m].is_none() && !(activation_bounds[0]..=activation_bounds[1]).contains(&x[m]) {
                    held[m] = Some(x[m].clamp(activation_bounds[0], activation_bounds[1]));
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        let mut s = vec![0.0; problem.states.len()];
        let mut u = vec![0.0; problem.controls.len()];
        for (m, &(e, a)) in muscle_vars.iter().enumerate() {
            let v = x[m].clamp(activation_bounds[0], activation_bounds[1]);
            s[a] = v;
            u[e] = v.clamp(problem.controls[e].lower, problem.controls[e].upper);
            if let Some((f, _)) = tendon_vars[m] {
                let mp = &p.muscles[m];
                let spec = &problem.states[f];
                s[f] = ((mp.tension_at_zero + mp.tension_slope * v) / model.muscles[m].max_isometric_force()).clamp(spec.lower, spec.upper);
            }
        }
        for (k, &c) in actuator_controls.iter().enumerate() {
            u[c] = x[nm + k].clamp(problem.controls[c].lower, problem.controls[c].upper);
        }
        states.push(s);
        controls.push(u);
    }
    let n = times.len();
    for (m, tv) in tendon_vars.iter().enumerate() {
        let Some((f, df)) = *tv else { continue };
        let a = muscle_vars[m].1;
        for i in 0..n {
            let rate = central_difference(times, i, |k| states[k][f]).clamp(problem.controls[df].lower, problem.controls[df].upper);
            controls[i][df] = rate;
            let mp = &pre.at(times[i]).ok()?.muscles[m];
            let residual = |act: f64| model.muscles[m].compliant_implicit(act, mp.length, mp.lengthening_speed, states[i][f], rate).equilibrium_residual;
            let (r0, r1) = (residual(0.0), residual(1.0));
            if (r1 - r0).abs() > 0.0 && (r0 / (r0 - r1)).is_finite() {
                states[i][a] = (r0 / (r0 - r1)).clamp(activation_bounds[0], activation_bounds[1]);
            }
        }
    }
    excitations_from_activations(problem, model, muscle_vars, times, &states, &mut controls);
    Some(Trajectory::for_problem(problem, times.to_vec(), states, controls))
}

/// Each muscle's excitation at each instant such that its activation dynamics give the
/// activations' rate of change (central differences; one-sided at the ends), within the
/// excitation bounds: `f(e, a) = da/dt` is increasing in `e`, solved by bisection.
fn excitations_from_activations(problem: &Problem, model: &cadence_model::model::Model, muscle_vars: &[(usize, usize)], times: &[f64], states: &[Vec<f64>], controls: &mut [Vec<f64>]) {
    let n = times.len();
    if n < 2 {
        return;
    }
    for (m, &(e, a)) in muscle_vars.iter().enumerate() {
        let dynamics = &model.muscles[m].activation;
        let [lo, hi] = [problem.controls[e].lower, problem.controls[e].upper];
        for i in 0..n {
            let rate = central_difference(times, i, |k| states[k][a]);
            let act = states[i][a];
            let f = |u: f64| dynamics.derivative(u, act) - rate;
            let (mut l, mut h) = (lo, hi);
            if f(l) >= 0.0 {
                controls[i][e] = l;
                continue;
            }
            if f(h) <= 0.0 {
                controls[i][e] = h;
                continue;
            }
            for _ in 0..60 {
                let mid = 0.5 * (l + h);
                if f(mid) > 0.0 {
                    h = mid;
                } else {
                    l = mid;
                }
            }
            controls[i][e] = 0.5 * (l + h);
        }
    }
}

/// The rate of `value` at instant `i` of `times`: central differences, one-sided at the ends
/// (0 with a single instant).
fn central_difference(times: &[f64], i: usize, value: impl Fn(usize) -> f64) -> f64 {
    let (i0, i1) = (i.saturating_sub(1), (i + 1).min(times.len() - 1));
    if i1 > i0 {
        (value(i1) - value(i0)) / (times[i1] - times[i0])
    } else {
        0.0
    }
}
