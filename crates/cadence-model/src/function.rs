//! Scalar functions of one variable (joint transform axes, moving path points, tabulated loads).
//!
//! Each function gives its value and first and second derivatives in closed form, because joint
//! kinematics needs `f'(q)` for velocities and `f''(q)` for accelerations.

use crate::scalar::Real;

/// Piecewise cubic: on `[x[i], x[i+1]]`, `y[i] + b[i] dx + c[i] dx^2 + d[i] dx^3`.
/// Outside the knots it continues linearly with the end slope.
#[derive(Clone, Debug, PartialEq)]
pub struct CubicSpline {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub b: Vec<f64>,
    pub c: Vec<f64>,
    pub d: Vec<f64>,
}

impl CubicSpline {
    /// Natural cubic spline (zero second derivative at both ends) through the knots.
    /// `x` must be strictly increasing with at least two knots.
    pub fn natural(x: &[f64], y: &[f64]) -> Result<Self, String> {
        check_knots(x, y)?;
        let n = x.len();
        if n == 2 {
            let s = (y[1] - y[0]) / (x[1] - x[0]);
            return Ok(CubicSpline { x: x.to_vec(), y: y.to_vec(), b: vec![s, s], c: vec![0.0; 2], d: vec![0.0; 2] });
        }
        // Solve the tridiagonal system for the second derivatives m (m[0] = m[n-1] = 0).
        let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
        let mut m = vec![0.0; n];
        let mut diag = vec![0.0; n];
        let mut rhs = vec![0.0; n];
        for i in 1..n - 1 {
            diag[i] = 2.0 * (h[i - 1] + h[i]);
            rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
        }
        // Thomas algorithm on rows 1..n-2 (sub- and super-diagonals are h).
        for i in 2..n - 1 {
            let w = h[i - 1] / diag[i - 1];
            diag[i] -= w * h[i - 1];
            rhs[i] -= w * rhs[i - 1];
        }
        for i in (1..n - 1).rev() {
            let upper = if i + 1 < n - 1 { h[i] * m[i + 1] } else { 0.0 };
            m[i] = (rhs[i] - upper) / diag[i];
        }
        let mut b = vec![0.0; n];
        let mut c = vec![0.0; n];
        let mut d = vec![0.0; n];
        for i in 0..n - 1 {
            b[i] = (y[i + 1] - y[i]) / h[i] - h[i] * (2.0 * m[i] + m[i + 1]) / 6.0;
            c[i] = m[i] / 2.0;
            d[i] = (m[i + 1] - m[i]) / (6.0 * h[i]);
        }
        // Slope at the last knot, for linear extrapolation.
        let i = n - 2;
        b[n - 1] = b[i] + 2.0 * c[i] * h[i] + 3.0 * d[i] * h[i] * h[i];
        Ok(CubicSpline { x: x.to_vec(), y: y.to_vec(), b, c, d })
    }

    /// Straight segments between the knots (OpenSim's `PiecewiseLinearFunction`); outside, the
    /// end segments continue.
    pub fn piecewise_linear(x: &[f64], y: &[f64]) -> Result<Self, String> {
        check_knots(x, y)?;
        let n = x.len();
        let mut b: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / (x[i + 1] - x[i])).collect();
        b.push(b[n - 2]);
        Ok(CubicSpline { x: x.to_vec(), y: y.to_vec(), b, c: vec![0.0; n], d: vec![0.0; n] })
    }

    /// Value, first and second derivative at `t`.
    pub fn eval<T: Real>(&self, t: T) -> (T, T, T) {
        let n = self.x.len();
        let tv = t.re();
        if tv <= self.x[0] {
            let dx = t - self.x[0];
            return (dx * self.b[0] + self.y[0], T::cst(self.b[0]), T::zero());
        }
        if tv >= self.x[n - 1] {
            let dx = t - self.x[n - 1];
            return (dx * self.b[n - 1] + self.y[n - 1], T::cst(self.b[n - 1]), T::zero());
        }
        // Binary search for the interval.
        let i = match self.x.binary_search_by(|v| v.partial_cmp(&tv).unwrap()) {
            Ok(k) => k.min(n - 2),
            Err(k) => k - 1,
        };
        let dx = t - self.x[i];
        let (b, c, d) = (self.b[i], self.c[i], self.d[i]);
        let v = ((dx * d + c) * dx + b) * dx + self.y[i];
        let d1 = (dx * (3.0 * d) + 2.0 * c) * dx + b;
        let d2 = dx * (6.0 * d) + 2.0 * c;
        (v, d1, d2)
    }
}

fn check_knots(x: &[f64], y: &[f64]) -> Result<(), String> {
    if x.len() != y.len() {
        return Err(format!("spline has {} x values but {} y values", x.len(), y.len()));
    }
    if x.len() < 2 {
        return Err(format!("spline needs at least 2 knots, found {}", x.len()));
    }
    if let Some(bad) = x.iter().chain(y.iter()).find(|v| !v.is_finite()) {
        return Err(format!("spline knot value {bad} is not finite"));
    }
    for w in x.windows(2) {
        if w[1] <= w[0] {
            return Err(format!("spline x values must increase strictly, found {} then {}", w[0], w[1]));
        }
    }
    Ok(())
}

/// A function of one variable with closed-form first and second derivatives.
#[derive(Clone, Debug, PartialEq)]
pub enum Function1 {
    Constant(f64),
    /// `slope * x + intercept`
    Linear { slope: f64, intercept: f64 },
    /// `sum c[k] x^(n-1-k)`: coefficients from the highest power down, as OpenSim writes them.
    Polynomial(Vec<f64>),
    Spline(CubicSpline),
    /// `scale * inner(x)`
    Multiplier { scale: f64, inner: Box<Function1> },
}

impl Function1 {
    /// The identity `f(x) = x`.
    pub fn identity() -> Self {
        Function1::Linear { slope: 1.0, intercept: 0.0 }
    }

    /// Value, first and second derivative.
    pub fn eval<T: Real>(&self, x: T) -> (T, T, T) {
        match self {
            Function1::Constant(c) => (T::cst(*c), T::zero(), T::zero()),
            Function1::Linear { slope, intercept } => (x * *slope + *intercept, T::cst(*slope), T::zero()),
            Function1::Polynomial(c) => {
                // Horner on value and both derivatives.
                let (mut v, mut d1, mut d2) = (T::zero(), T::zero(), T::zero());
                for &ck in c {
                    d2 = d2 * x + d1 * 2.0;
                    d1 = d1 * x + v;
                    v = v * x + ck;
                }
                (v, d1, d2)
            }
            Function1::Spline(s) => s.eval(x),
            Function1::Multiplier { scale, inner } => {
                let (v, d1, d2) = inner.eval(x);
                (v * *scale, d1 * *scale, d2 * *scale)
            }
        }
    }

    pub fn value<T: Real>(&self, x: T) -> T {
        self.eval(x).0
    }

    /// True when the function does not depend on its argument.
    pub fn is_constant(&self) -> bool {
        match self {
            Function1::Constant(_) => true,
            Function1::Polynomial(c) => c.len() <= 1,
            Function1::Multiplier { scale, inner } => *scale == 0.0 || inner.is_constant(),
            Function1::Linear { slope, .. } => *slope == 0.0,
            Function1::Spline(_) => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_spline_interpolates_and_has_zero_end_curvature() {
        let x = [0.0, 0.5, 1.2, 2.0, 3.0];
        let y = [0.0, 0.3, -0.2, 0.8, 1.0];
        let s = CubicSpline::natural(&x, &y).unwrap();
        for i in 0..x.len() {
            assert!((s.eval(x[i]).0 - y[i]).abs() < 1e-12);
        }
        assert!(s.eval(0.0 + 1e-12).2.abs() < 1e-9);
        assert!(s.eval(3.0 - 1e-12).2.abs() < 1e-9);
        // derivatives continuous at an interior knot
        let (a, b) = (s.eval(1.2 - 1e-9), s.eval(1.2 + 1e-9));
        assert!((a.1 - b.1).abs() < 1e-7 && (a.2 - b.2).abs() < 1e-6);
        // first derivative against finite differences
        let h = 1e-6;
        let fd = (s.eval(0.9 + h).0 - s.eval(0.9 - h).0) / (2.0 * h);
        assert!((fd - s.eval(0.9).1).abs() < 1e-7);
    }

    #[test]
    fn polynomial_derivatives() {
        let p = Function1::Polynomial(vec![2.0, -1.0, 3.0, 0.5]); // 2x^3 - x^2 + 3x + 0.5
        let (v, d1, d2) = p.eval(1.5);
        assert!((v - (2.0 * 3.375 - 2.25 + 4.5 + 0.5)).abs() < 1e-12);
        assert!((d1 - (6.0 * 2.25 - 3.0 + 3.0)).abs() < 1e-12);
        assert!((d2 - (12.0 * 1.5 - 2.0)).abs() < 1e-12);
    }

    #[test]
    fn bad_knots_are_errors() {
        assert!(CubicSpline::natural(&[0.0, 0.0], &[1.0, 2.0]).is_err());
        assert!(CubicSpline::natural(&[0.0], &[1.0]).is_err());
        assert!(CubicSpline::natural(&[0.0, f64::NAN], &[1.0, 2.0]).is_err());
    }
}
