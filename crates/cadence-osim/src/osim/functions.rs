//! OpenSim `Function` elements (joint transform axes; later moving path points and prescribed
//! forces) as [`Function1`].
//!
//! OpenSim 3.x wraps a function in a property element (`<function><SimmSpline>..</SimmSpline></function>`);
//! 4.x names the function element itself (`<SimmSpline name="function">`). Both are accepted.

use super::xml::{Xml, N};
use crate::error::Error;
use cadence_model::function::{CubicSpline, Function1};

/// The function held by property `prop` of `owner`, or `None` if the property is absent.
pub fn function_property(x: &Xml, owner: N, prop: &str) -> Result<Option<Function1>, Error> {
    for c in Xml::elements(owner) {
        if c.tag_name().name() == prop {
            // 3.x style wrapper: the function is its only element child.
            let inner: Vec<N> = Xml::elements(c).collect();
            return match inner.as_slice() {
                [] => Ok(None),
                [f] => parse_function(x, *f).map(Some),
                _ => Err(x.err_in(owner, c, "expected a single function element")),
            };
        }
        if c.attribute("name") == Some(prop) && c.tag_name().name().starts_with(char::is_uppercase) {
            return parse_function(x, c).map(Some);
        }
    }
    Ok(None)
}

/// A function element, by its tag.
pub fn parse_function(x: &Xml, f: N) -> Result<Function1, Error> {
    let tag = f.tag_name().name();
    match tag {
        "Constant" => Ok(Function1::Constant(x.scalar(f, "value", Some(0.0))?)),
        "LinearFunction" => {
            let [slope, intercept] = x.fixed(f, "coefficients", Some([1.0, 0.0]))?;
            Ok(Function1::Linear { slope, intercept })
        }
        "PolynomialFunction" => match x.numbers(f, "coefficients")? {
            Some(c) if !c.is_empty() => Ok(Function1::Polynomial(c)),
            _ => Err(x.err(f, "expected <coefficients> with at least one value (highest power first)")),
        },
        // OpenSim's NaturalCubicSpline computes its coefficients exactly as SimmSpline does (same
        // end conditions), despite its name.
        "SimmSpline" | "NaturalCubicSpline" => {
            let (xs, ys) = knots(x, f)?;
            Ok(Function1::Spline(simm_spline(&xs, &ys).map_err(|m| x.err(f, m))?))
        }
        "PiecewiseLinearFunction" => {
            let (xs, ys) = knots(x, f)?;
            Ok(Function1::Spline(piecewise_linear(&xs, &ys).map_err(|m| x.err(f, m))?))
        }
        "MultiplierFunction" => {
            let scale = x.scalar(f, "scale", Some(1.0))?;
            let inner = function_property(x, f, "function")?
                .ok_or_else(|| x.err(f, "missing the <function> it multiplies"))?;
            Ok(Function1::Multiplier { scale, inner: Box::new(inner) })
        }
        _ => Err(x.err(
            f,
            format!(
                "function type {tag} is not supported (supported: Constant, LinearFunction, PolynomialFunction, \
                 SimmSpline, NaturalCubicSpline, PiecewiseLinearFunction, MultiplierFunction)"
            ),
        )),
    }
}

fn knots(x: &Xml, f: N) -> Result<(Vec<f64>, Vec<f64>), Error> {
    let xs = x.numbers(f, "x")?.ok_or_else(|| x.err(f, "missing <x> knots"))?;
    let ys = x.numbers(f, "y")?.ok_or_else(|| x.err(f, "missing <y> values"))?;
    Ok((xs, ys))
}

fn check_knots(x: &[f64], y: &[f64]) -> Result<(), String> {
    if x.len() != y.len() {
        return Err(format!("{} x knots but {} y values", x.len(), y.len()));
    }
    if x.len() < 2 {
        return Err(format!("at least 2 knots are needed, found {}", x.len()));
    }
    if let Some(w) = x.windows(2).find(|w| w[1] <= w[0]) {
        return Err(format!("x knots must increase strictly, found {} then {}", w[0], w[1]));
    }
    Ok(())
}

/// SimmSpline: the cubic spline of Forsythe, Malcolm & Moler. Its end conditions are not
/// "natural": the third derivative in the first and last interval equals that of the cubic through
/// the first (last) four knots. With three knots the result is the parabola through them, with two
/// the straight line. Outside the knots it continues linearly with the end slopes (as OpenSim).
///
/// Unknowns `s[i] = S''(x[i]) / 6`. Interior rows are the usual continuity conditions
/// `h[i-1] s[i-1] + 2 (h[i-1] + h[i]) s[i] + h[i] s[i+1] = D[i] - D[i-1]` with `D[i]` the slope of
/// interval `i`; the end rows are `(s[1] - s[0]) / h[0] = f[x0..x3]` and
/// `(s[n-1] - s[n-2]) / h[n-2] = f[x(n-4)..x(n-1)]` (third divided differences, zero if n < 4).
pub fn simm_spline(x: &[f64], y: &[f64]) -> Result<CubicSpline, String> {
    check_knots(x, y)?;
    let n = x.len();
    if n == 2 {
        let slope = (y[1] - y[0]) / (x[1] - x[0]);
        return Ok(CubicSpline { x: x.to_vec(), y: y.to_vec(), b: vec![slope; 2], c: vec![0.0; 2], d: vec![0.0; 2] });
    }
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let slope: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    // Symmetric tridiagonal system: diagonal `diag`, off-diagonal h[i] between rows i and i+1.
    let mut diag = vec![0.0; n];
    let mut rhs = vec![0.0; n];
    for i in 1..n - 1 {
        diag[i] = 2.0 * (h[i - 1] + h[i]);
        rhs[i] = slope[i] - slope[i - 1];
    }
    diag[0] = -h[0];
    diag[n - 1] = -h[n - 2];
    if n > 3 {
        let third_diff = |i: usize| {
            // f[x_i, .., x_{i+3}]
            let a = (slope[i + 1] - slope[i]) / (x[i + 2] - x[i]);
            let b = (slope[i + 2] - slope[i + 1]) / (x[i + 3] - x[i + 1]);
            (b - a) / (x[i + 3] - x[i])
        };
        rhs[0] = h[0] * h[0] * third_diff(0);
        rhs[n - 1] = -h[n - 2] * h[n - 2] * third_diff(n - 4);
    }
    // Thomas algorithm (forward elimination, back substitution).
    for i in 1..n {
        let w = h[i - 1] / diag[i - 1];
        diag[i] -= w * h[i - 1];
        rhs[i] -= w * rhs[i - 1];
    }
    let mut s = vec![0.0; n];
    s[n - 1] = rhs[n - 1] / diag[n - 1];
    for i in (0..n - 1).rev() {
        s[i] = (rhs[i] - h[i] * s[i + 1]) / diag[i];
    }
    let mut b = vec![0.0; n];
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    for i in 0..n - 1 {
        b[i] = slope[i] - h[i] * (s[i + 1] + 2.0 * s[i]);
        c[i] = 3.0 * s[i];
        d[i] = (s[i + 1] - s[i]) / h[i];
    }
    let m = n - 2;
    b[n - 1] = slope[m] + h[m] * (s[m] + 2.0 * s[n - 1]);
    c[n - 1] = 3.0 * s[n - 1];
    d[n - 1] = d[m];
    Ok(CubicSpline { x: x.to_vec(), y: y.to_vec(), b, c, d })
}

/// Straight segments between the knots; outside, the end segments continue.
pub fn piecewise_linear(x: &[f64], y: &[f64]) -> Result<CubicSpline, String> {
    CubicSpline::piecewise_linear(x, y)
}

#[cfg(test)]
mod tests {
    use super::*;

    // Values printed by OpenSim 4.6 (opensim.SimmSpline / PiecewiseLinearFunction) for these knots.
    const X: [f64; 5] = [0.0, 0.3, 0.7, 1.2, 2.0];
    const Y: [f64; 5] = [0.1, -0.2, 0.5, 0.4, 1.0];

    #[test]
    fn simm_spline_matches_opensim() {
        let s = simm_spline(&X, &Y).unwrap();
        for (t, v) in [
            (-0.5, 1.8242133602860249),
            (0.0, 0.1),
            (0.1, -0.1530697178794065),
            (0.5, 0.13846864660013453),
            (1.9, 0.7080303193798001),
            (2.0, 1.0),
            (2.5, 2.68300170869375),
        ] {
            assert!((s.eval(t).0 - v).abs() < 1e-14, "t={t}: {} vs {v}", s.eval(t).0);
        }
    }

    #[test]
    fn simm_spline_end_conditions() {
        // Reproduces any cubic exactly (the end conditions are exact for cubics).
        let xs = [-1.0, -0.3, 0.2, 0.9, 1.4, 2.2];
        let f = |t: f64| 0.3 * t * t * t - t * t + 0.5 * t - 2.0;
        let ys: Vec<f64> = xs.iter().map(|&t| f(t)).collect();
        let s = simm_spline(&xs, &ys).unwrap();
        for t in [-0.9, 0.0, 0.55, 1.0, 2.1] {
            assert!((s.eval(t).0 - f(t)).abs() < 1e-12);
        }
        // Three knots: the parabola through them.
        let p = |t: f64| 2.0 * t * t - t + 0.5;
        let s = simm_spline(&[0.0, 0.4, 1.0], &[p(0.0), p(0.4), p(1.0)]).unwrap();
        assert!((s.eval(0.7).0 - p(0.7)).abs() < 1e-13);
        assert!((s.eval(0.7).2 - 4.0).abs() < 1e-12);
    }

    #[test]
    fn piecewise_linear_matches_opensim() {
        let s = piecewise_linear(&X, &Y).unwrap();
        for (t, v) in [(-0.5, 0.6), (0.5, 0.15), (1.9, 0.925), (2.5, 1.375)] {
            assert!((s.eval(t).0 - v).abs() < 1e-14, "t={t}");
        }
    }

    #[test]
    fn bad_knots() {
        assert!(simm_spline(&[0.0, 1.0, 1.0], &[0.0; 3]).is_err());
        assert!(simm_spline(&[0.0], &[0.0]).is_err());
        assert!(piecewise_linear(&[0.0, 1.0], &[0.0]).is_err());
    }
}
