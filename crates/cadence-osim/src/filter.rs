//! Low-pass filtering of a table's columns, as OpenSim's `TabOpLowPassFilter` (Moco's
//! `TableProcessor` step, `TableUtilities::filterLowpass`) does it, so that a study that filters
//! its kinematics here gets the values Moco would track or prescribe:
//!
//! - the rows must be uniformly sampled (OpenSim's `isUniform` test);
//! - half the rows are prepended and appended as the signal reflected through its end values
//!   (odd reflection, which keeps the value and the slope at each end);
//! - a third-order Butterworth low-pass (bilinear transform with the cutoff prewarped,
//!   `w = tan(pi fc T)`) runs forward and then backward over each column (zero phase; the
//!   pass starts with its first three outputs equal to its inputs, as OpenSim's does);
//! - the padding is dropped again (`trim_to_original_time_range`, its default).

use crate::storage::Table;

/// The filter's coefficients: `y[i] = sum_k b[k] x[i-k] - sum_{k>=1} a[k] y[i-k]`.
struct Butterworth3 {
    b: [f64; 4],
    a: [f64; 4],
}

impl Butterworth3 {
    /// Third-order Butterworth low-pass at `cutoff_hz` for samples `dt` apart: the analogue
    /// prototype `1 / ((s + 1)(s^2 + s + 1))` at the prewarped frequency, mapped by the bilinear
    /// transform.
    fn new(dt: f64, cutoff_hz: f64) -> Self {
        let w = (std::f64::consts::PI * cutoff_hz * dt).tan();
        let (w2, w3) = (w * w, w * w * w);
        let d = (w + 1.0) * (w2 + w + 1.0);
        Butterworth3 {
            b: [w3 / d, 3.0 * w3 / d, 3.0 * w3 / d, w3 / d],
            a: [1.0, (3.0 * w3 + 2.0 * w2 - 2.0 * w - 3.0) / d, (3.0 * w3 - 2.0 * w2 - 2.0 * w + 3.0) / d, (w - 1.0) * (w2 - w + 1.0) / d],
        }
    }

    /// One causal pass; the first three outputs are the inputs (the filter's start-up).
    fn pass(&self, x: &[f64]) -> Vec<f64> {
        let mut y = x.to_vec();
        for i in 3..x.len() {
            let (b, a) = (&self.b, &self.a);
            y[i] = b[0] * x[i] + b[1] * x[i - 1] + b[2] * x[i - 2] + b[3] * x[i - 3] - a[1] * y[i - 1] - a[2] * y[i - 2] - a[3] * y[i - 3];
        }
        y
    }

    /// Forward, then backward (zero phase).
    fn filtfilt(&self, x: &[f64]) -> Vec<f64> {
        let mut y = self.pass(x);
        y.reverse();
        let mut z = self.pass(&y);
        z.reverse();
        z
    }
}

/// `x` with `n` samples before and after it, each the signal reflected through its end value
/// (`2 x[0] - x[k]`, `2 x[N-1] - x[N-1-k]`).
pub fn pad_reflected(x: &[f64], n: usize) -> Vec<f64> {
    let last = x.len() - 1;
    let mut out: Vec<f64> = (1..=n).rev().map(|k| 2.0 * x[0] - x[k]).collect();
    out.extend_from_slice(x);
    out.extend((1..=n).map(|k| 2.0 * x[last] - x[last - k]));
    out
}

/// The sampling interval when `time` is uniform to OpenSim's tolerance (`isUniform`: every step
/// within `4 eps max(|t_0|, |t_N|)` of the mean step), `None` otherwise.
pub fn uniform_step(time: &[f64]) -> Option<f64> {
    let (first, last) = (*time.first()?, *time.last()?);
    let n = time.len() - 1;
    if n == 0 {
        return None;
    }
    let mean = (last - first) / n as f64;
    let tol = 4.0 * f64::EPSILON * first.abs().max(last.abs());
    (time.len() == 2 || time.windows(2).all(|w| ((w[1] - w[0]) - mean).abs() <= tol)).then_some(mean)
}

/// Low-pass every data column of `table` at `cutoff_hz` (see the module note). Errors say what
/// is wrong with the table or the frequency; `what` names the table in them.
pub fn lowpass_table(table: &mut Table, cutoff_hz: f64, what: &str) -> Result<(), String> {
    let n = table.time.len();
    if n < 4 {
        return Err(format!("{what}: {n} rows; the low-pass filter needs at least 4"));
    }
    let dt = uniform_step(&table.time).ok_or_else(|| {
        let steps: Vec<f64> = table.time.windows(2).map(|w| w[1] - w[0]).collect();
        let (lo, hi) = steps.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &s| (lo.min(s), hi.max(s)));
        format!("{what}: the rows are not uniformly sampled (steps from {lo} to {hi} s); the low-pass filter needs uniform sampling: resample the table first")
    })?;
    if !(dt > 0.0) {
        return Err(format!("{what}: time does not increase (step {dt} s)"));
    }
    let nyquist = 0.5 / dt;
    if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < nyquist) {
        return Err(format!("{what}: low-pass cutoff {cutoff_hz} Hz is out of range: expected a frequency above 0 and below half the sampling rate ({nyquist} Hz)"));
    }
    let filter = Butterworth3::new(dt, cutoff_hz);
    let pad = n / 2;
    for col in &mut table.columns {
        let filtered = filter.filtfilt(&pad_reflected(col, pad));
        col.copy_from_slice(&filtered[pad..pad + n]);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A constant passes unchanged (unit gain at DC), a tone far above the cutoff is removed
    /// and one far below it kept, and the reflection keeps value and slope at the ends.
    #[test]
    fn butterworth_gain_and_padding() {
        let f = Butterworth3::new(0.01, 6.0);
        let gain: f64 = f.b.iter().sum::<f64>() / f.a.iter().sum::<f64>();
        assert!((gain - 1.0).abs() < 1e-12, "{gain}");
        let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.01).collect();
        let slow: Vec<f64> = t.iter().map(|t| (2.0 * std::f64::consts::PI * 0.5 * t).sin()).collect();
        let fast: Vec<f64> = t.iter().map(|t| (2.0 * std::f64::consts::PI * 40.0 * t).sin()).collect();
        let (ys, yf) = (f.filtfilt(&slow), f.filtfilt(&fast));
        let mid = 100..300;
        let worst = |a: &[f64], b: &[f64]| mid.clone().map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max);
        assert!(worst(&ys, &slow) < 1e-3, "{}", worst(&ys, &slow));
        assert!(worst(&yf, &vec![0.0; 400]) < 1e-2, "{}", worst(&yf, &vec![0.0; 400]));
        let p = pad_reflected(&[1.0, 2.0, 4.0], 2);
        assert_eq!(p, vec![-2.0, 0.0, 1.0, 2.0, 4.0, 6.0, 7.0]);
        assert_eq!(uniform_step(&[0.0, 0.5, 1.0]), Some(0.5));
        assert_eq!(uniform_step(&[0.0, 0.5, 1.1]), None);
    }
}
