//! Forward simulation: an adaptive Dormand-Prince 5(4) integrator for `dy/dt = f(t, y)`.
//! Used for passive and driven forward simulations (initial guesses, energy checks).

/// Integration settings: relative and absolute error tolerances per step, and step limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    pub rel: f64,
    pub abs: f64,
    pub max_steps: usize,
    pub min_step: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances { rel: 1e-8, abs: 1e-10, max_steps: 1_000_000, min_step: 1e-14 }
    }
}

/// Integrate from `t0` to `t1`, returning the state at `t1` and the accepted step times and
/// states (including both ends). Errors say where and why the integration stopped.
pub fn dormand_prince(
    f: &mut dyn FnMut(f64, &[f64], &mut [f64]),
    t0: f64,
    t1: f64,
    y0: &[f64],
    tol: Tolerances,
) -> Result<(Vec<f64>, Vec<(f64, Vec<f64>)>), String> {
    // Butcher tableau of Dormand & Prince (1980), "A family of embedded Runge-Kutta formulae".
    const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
    const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
        [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
        [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
    ];
    const B5: [f64; 7] = [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0];
    const B4: [f64; 7] =
        [5179.0 / 57600.0, 0.0, 7571.0 / 16695.0, 393.0 / 640.0, -92097.0 / 339200.0, 187.0 / 2100.0, 1.0 / 40.0];
    let n = y0.len();
    let mut t = t0;
    let mut y = y0.to_vec();
    let mut h = ((t1 - t0) / 100.0).abs().max(tol.min_step);
    let mut k = vec![vec![0.0; n]; 7];
    let mut ytmp = vec![0.0; n];
    let mut history = vec![(t, y.clone())];
    f(t, &y, &mut k[0]);
    let mut steps = 0;
    while t < t1 {
        if steps >= tol.max_steps {
            return Err(format!("integration stopped at t = {t}: {} steps taken without reaching {t1}", tol.max_steps));
        }
        steps += 1;
        h = h.min(t1 - t);
        for s in 1..7 {
            for i in 0..n {
                let mut acc = y[i];
                for j in 0..s {
                    acc += h * A[s][j] * k[j][i];
                }
                ytmp[i] = acc;
            }
            let (done, rest) = k.split_at_mut(s);
            let _ = done;
            f(t + C[s] * h, &ytmp, &mut rest[0]);
        }
        // ytmp now holds the 5th-order solution (FSAL: A[6] == B5).
        let mut err = 0.0f64;
        for i in 0..n {
            let mut e = 0.0;
            for s in 0..7 {
                e += h * (B5[s] - B4[s]) * k[s][i];
            }
            let sc = tol.abs + tol.rel * y[i].abs().max(ytmp[i].abs());
            err = err.max((e / sc).abs());
        }
        if !err.is_finite() {
            return Err(format!("integration produced a non-finite state at t = {t}"));
        }
        if err <= 1.0 {
            t += h;
            y.copy_from_slice(&ytmp);
            k.swap(0, 6);
            history.push((t, y.clone()));
        }
        let factor = if err == 0.0 { 5.0 } else { (0.9 * err.powf(-0.2)).clamp(0.2, 5.0) };
        h *= factor;
        if h < tol.min_step && t < t1 {
            return Err(format!("integration step fell below {} s at t = {t}", tol.min_step));
        }
    }
    Ok((y, history))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonic_oscillator_is_accurate() {
        let mut f = |_t: f64, y: &[f64], d: &mut [f64]| {
            d[0] = y[1];
            d[1] = -y[0];
        };
        let (y, _) = dormand_prince(&mut f, 0.0, 10.0, &[1.0, 0.0], Tolerances { rel: 1e-11, abs: 1e-12, ..Default::default() }).unwrap();
        assert!((y[0] - 10f64.cos()).abs() < 1e-8 && (y[1] + 10f64.sin()).abs() < 1e-8);
    }
}
