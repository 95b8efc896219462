//! OpenSim's smooth segmented quintic Bezier muscle curves (Millard 2012), exactly differentiable.
//!
//! Sources (equations and published default values; the code here is written from them):
//! - Millard M, Uchida T, Seth A, Delp SL (2013). "Flexing computational muscle: modeling and
//!   simulation of musculotendon dynamics." J Biomech Eng 135(2):021005, doi:10.1115/1.4023390.
//! - opensim-core 4.x, `OpenSim/Common/SegmentedQuinticBezierToolkit.cpp` (corner control points,
//!   Bezier derivatives, `calcU`), `OpenSim/Common/SmoothSegmentedFunction.cpp` (evaluation and
//!   linear extrapolation outside the curve's domain), `OpenSim/Common/SmoothSegmentedFunctionFactory.cpp`
//!   (`createFiberActiveForceLengthCurve`, `createFiberForceVelocityCurve`,
//!   `createFiberForceVelocityInverseCurve`, `createFiberForceLengthCurve`,
//!   `createTendonForceLengthCurve`), and the property defaults of `OpenSim/Actuators/
//!   {ActiveForceLengthCurve, ForceVelocityCurve, FiberForceLengthCurve, TendonForceLengthCurve}.cpp`.
//!
//! A curve is a chain of quintic Bezier segments `(X(u), Y(u))`, `u` in [0, 1], each built from two
//! "corner" points with slopes and a curviness, and extended linearly outside its domain. Evaluating
//! `y(x)` needs `u` with `X(u) = x`: OpenSim Newton-iterates from a spline guess to
//! `|X(u) - x| <= 100 eps`. Here `u` is found in `f64` (safeguarded Newton with bisection, to machine
//! precision), then the derivatives of `y(x)` follow from the implicit function theorem,
//! `dy/dx = Y'/X'`, `d2y/dx2 = (Y''X' - Y'X'')/X'^3`, `d3y/dx3 = ((Y'''X' - Y'X''')X' - 3(Y''X' - Y'X'')X'')/X'^5`
//! (primes: d/du), and a generic scalar gets the third-order Taylor polynomial
//! `y0 + y1 d + y2 d^2/2 + y3 d^3/6` in its infinitesimal part `d = x - x.re()`. For `Dual` and
//! `Dual<Dual<f64>>` (and one more level of nesting) `d^4 = 0`, so value, first and second derivatives are
//! exact, not approximations; only branches (which segment, inside or outside the domain) look at
//! `.re()`.

use crate::scalar::Real;

/// `SimTK::SignificantReal` (= eps^(7/8) for `double`), used by OpenSim's muscle code as "zero".
pub const SIGNIFICANT_REAL: f64 = 2.0097183471152322e-14;
/// `SimTK::SqrtEps`.
pub const SQRT_EPS: f64 = 1.4901161193847656e-8;

/// Control points of one quintic Bezier segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuinticBezier {
    pub x: [f64; 6],
    pub y: [f64; 6],
}

/// de Casteljau evaluation of a Bernstein polynomial with coefficients `c` at `u`.
fn bernstein(c: &[f64], u: f64) -> f64 {
    let mut b = [0.0; 6];
    let n = c.len();
    b[..n].copy_from_slice(c);
    for k in 1..n {
        for i in 0..n - k {
            b[i] = b[i] + u * (b[i + 1] - b[i]);
        }
    }
    b[0]
}

/// Value and the first three `u`-derivatives of a quintic Bezier coordinate: the k-th
/// derivative is `5!/(5-k)!` times the Bernstein polynomial of the k-th forward differences.
fn bezier_derivatives(p: &[f64; 6], u: f64) -> [f64; 4] {
    let d1: [f64; 5] = std::array::from_fn(|i| p[i + 1] - p[i]);
    let d2: [f64; 4] = std::array::from_fn(|i| d1[i + 1] - d1[i]);
    let d3: [f64; 3] = std::array::from_fn(|i| d2[i + 1] - d2[i]);
    [bernstein(p, u), 5.0 * bernstein(&d1, u), 20.0 * bernstein(&d2, u), 60.0 * bernstein(&d3, u)]
}

/// Value and first `u`-derivative of a quintic Bezier coordinate (the Newton step's needs).
fn bezier_value_slope(p: &[f64; 6], u: f64) -> [f64; 2] {
    let d1: [f64; 5] = std::array::from_fn(|i| p[i + 1] - p[i]);
    [bernstein(p, u), 5.0 * bernstein(&d1, u)]
}

impl QuinticBezier {
    /// `u` in [0, 1] with `X(u) = x` (X increasing on the segment). Newton steps kept inside a
    /// shrinking bracket, falling back to bisection; converges to the last bit.
    pub fn solve_u(&self, x: f64) -> f64 {
        let p = &self.x;
        if x <= p[0] {
            return 0.0;
        }
        if x >= p[5] {
            return 1.0;
        }
        let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
        let mut u = (x - p[0]) / (p[5] - p[0]);
        for _ in 0..200 {
            let [xv, dx] = bezier_value_slope(p, u);
            let f = xv - x;
            if f == 0.0 {
                return u;
            }
            if f < 0.0 {
                lo = u;
            } else {
                hi = u;
            }
            let mut next = u - f / dx;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            let step = (next - u).abs();
            u = next;
            if step <= 1e-16 || hi - lo <= 1e-16 {
                break;
            }
        }
        u
    }

    /// `[y, dy/dx, d2y/dx2, d3y/dx3]` at parameter `u`.
    pub fn derivatives_at(&self, u: f64) -> [f64; 4] {
        let [_, x1, x2, x3] = bezier_derivatives(&self.x, u);
        let [y, y1, y2, y3] = bezier_derivatives(&self.y, u);
        let n = y2 * x1 - y1 * x2;
        let dn = y3 * x1 - y1 * x3;
        [y, y1 / x1, n / (x1 * x1 * x1), (dn * x1 - 3.0 * n * x2) / x1.powi(5)]
    }

    fn swapped(&self) -> QuinticBezier {
        QuinticBezier { x: self.y, y: self.x }
    }
}

/// Corner segment between `(x0, y0)` with slope `dydx0` and `(x1, y1)` with slope `dydx1`
/// (SegmentedQuinticBezierToolkit::calcQuinticBezierCornerControlPoints): with `(xC, yC)` the
/// intersection of the two tangent lines (their midpoint in x when the slopes are within sqrt(eps)),
/// the interior control points are `P0 + c (C - P0)` (twice) and `P1 + c (C - P1)` (twice), `c` the
/// (already scaled) curviness. The tangents must form a "C" corner, not an "S".
pub fn corner_control_points(
    x0: f64,
    y0: f64,
    dydx0: f64,
    x1: f64,
    y1: f64,
    dydx1: f64,
    curviness: f64,
) -> Result<QuinticBezier, String> {
    if !(0.0..=1.0).contains(&curviness) {
        return Err(format!("corner curviness must be in [0, 1], found {curviness}"));
    }
    let xc = if (dydx0 - dydx1).abs() > SQRT_EPS {
        (y1 - y0 - x1 * dydx1 + x0 * dydx0) / (dydx0 - dydx1)
    } else {
        (x1 + x0) / 2.0
    };
    let yc = (xc - x1) * dydx1 + y1;
    let a = (xc - x0).powi(2) + (yc - y0).powi(2);
    let b = (xc - x1).powi(2) + (yc - y1).powi(2);
    let c = (x1 - x0).powi(2) + (y1 - y0).powi(2);
    if !(c > a && c > b) {
        return Err(format!(
            "the tangents at ({x0}, {y0}) slope {dydx0} and ({x1}, {y1}) slope {dydx1} do not form a \
             C-shaped corner"
        ));
    }
    let x0m = x0 + curviness * (xc - x0);
    let y0m = y0 + curviness * (yc - y0);
    let x1m = x1 + curviness * (xc - x1);
    let y1m = y1 + curviness * (yc - y1);
    Ok(QuinticBezier { x: [x0, x0m, x0m, x1m, x1m, x1], y: [y0, y0m, y0m, y1m, y1m, y1] })
}

/// OpenSim's mapping of a user curviness in [0, 1] to the corner parameter (`0.1 + 0.8 c`).
pub fn scale_curviness(curviness: f64) -> f64 {
    0.1 + 0.8 * curviness
}

/// A C2-continuous chain of quintic Bezier segments on `[x0, x1]`, linear outside
/// (OpenSim `SmoothSegmentedFunction`).
#[derive(Clone, Debug)]
pub struct SmoothSegmentedFunction {
    /// Key of this curve in the evaluation memo (see [`SmoothSegmentedFunction::taylor`]);
    /// clones share it, which is right because they hold the same numbers.
    memo_id: u64,
    segments: Vec<QuinticBezier>,
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    dydx0: f64,
    dydx1: f64,
}

impl SmoothSegmentedFunction {
    /// Segments must join end to end with increasing x; outside `[x0, x1]` the curve is
    /// `y0 + dydx0 (x - x0)` and `y1 + dydx1 (x - x1)`.
    pub fn new(segments: Vec<QuinticBezier>, x0: f64, x1: f64, y0: f64, y1: f64, dydx0: f64, dydx1: f64) -> Self {
        SmoothSegmentedFunction { memo_id: next_memo_id(), segments, x0, x1, y0, y1, dydx0, dydx1 }
    }

    pub fn segments(&self) -> &[QuinticBezier] {
        &self.segments
    }

    /// `[x0, x1]`, where the Bezier segments are used.
    pub fn domain(&self) -> (f64, f64) {
        (self.x0, self.x1)
    }

    /// The curve with x and y exchanged (OpenSim builds `ForceVelocityInverseCurve` this way):
    /// end slopes become reciprocals. Where the forward end slope is 0 the inverse would be
    /// vertical; the inverse is then held constant at the end value instead (slope 0 reported).
    pub fn inverse(&self) -> SmoothSegmentedFunction {
        let recip = |s: f64| if s == 0.0 { 0.0 } else { 1.0 / s };
        SmoothSegmentedFunction {
            memo_id: next_memo_id(),
            segments: self.segments.iter().map(QuinticBezier::swapped).collect(),
            x0: self.y0,
            x1: self.y1,
            y0: self.x0,
            y1: self.x1,
            dydx0: recip(self.dydx0),
            dydx1: recip(self.dydx1),
        }
    }

    /// Index of the segment holding `x` (SegmentedQuinticBezierToolkit::calcIndex: the segment with
    /// `x0 <= x < x5`, or the last one at its right end). `None` outside the domain.
    fn segment(&self, x: f64) -> Option<usize> {
        if !(x >= self.x0 && x <= self.x1) {
            return None;
        }
        let n = self.segments.len();
        (0..n).find(|&i| x >= self.segments[i].x[0] && x < self.segments[i].x[5]).or(Some(n - 1))
    }

    /// `[y, dy/dx, d2y/dx2, d3y/dx3]` at `x`. Memoised per thread: a block's derivative passes
    /// evaluate the same curve at the same real part dozens of times (one pass per Jacobian
    /// column or Hessian entry), and each miss costs a Newton solve for `u`. The memo returns
    /// exactly what [`Self::taylor_uncached`] would, so results do not depend on it.
    pub fn taylor(&self, x: f64) -> [f64; 4] {
        let key = (self.memo_id, x.to_bits());
        let slot = memo_slot(key);
        if let Some(hit) = TAYLOR_MEMO.with(|m| {
            let m = m.borrow();
            let (k, v) = &m[slot];
            (*k == key).then_some(*v)
        }) {
            return hit;
        }
        let value = self.taylor_uncached(x);
        TAYLOR_MEMO.with(|m| m.borrow_mut()[slot] = (key, value));
        value
    }

    /// [`Self::taylor`] without the memo.
    pub fn taylor_uncached(&self, x: f64) -> [f64; 4] {
        match self.segment(x) {
            Some(i) => {
                let s = &self.segments[i];
                s.derivatives_at(s.solve_u(x))
            }
            None if x < self.x0 => [self.y0 + self.dydx0 * (x - self.x0), self.dydx0, 0.0, 0.0],
            None if x > self.x1 => [self.y1 + self.dydx1 * (x - self.x1), self.dydx1, 0.0, 0.0],
            None => [f64::NAN; 4],
        }
    }

    pub fn value(&self, x: f64) -> f64 {
        self.taylor(x)[0]
    }

    /// `order` = 0..=3.
    pub fn derivative(&self, x: f64, order: usize) -> f64 {
        self.taylor(x)[order]
    }

    /// `y(x)` for any scalar, exact through third order (see the module notes).
    pub fn eval<T: Real>(&self, x: T) -> T {
        taylor_eval(&self.taylor(x.re()), x)
    }

    /// `(y(x), dy/dx(x))`; the slope is exact through second order.
    pub fn eval_with_slope<T: Real>(&self, x: T) -> (T, T) {
        let c = self.taylor(x.re());
        let d = x - x.re();
        (taylor_eval(&c, x), (d * (c[3] * 0.5) + c[2]) * d + c[1])
    }
}

impl PartialEq for SmoothSegmentedFunction {
    /// Same curve numbers (the memo key is not part of a curve's value).
    fn eq(&self, other: &Self) -> bool {
        self.segments == other.segments
            && self.x0 == other.x0
            && self.x1 == other.x1
            && self.y0 == other.y0
            && self.y1 == other.y1
            && self.dydx0 == other.dydx0
            && self.dydx1 == other.dydx1
    }
}

/// Memo of curve evaluations: direct-mapped, keyed by (curve id, bits of x). Id 0 is never
/// issued, so the empty slots never match.
const TAYLOR_MEMO_SLOTS: usize = 1024;
type TaylorMemo = Vec<((u64, u64), [f64; 4])>;

thread_local! {
    static TAYLOR_MEMO: std::cell::RefCell<TaylorMemo> =
        std::cell::RefCell::new(vec![((0, 0), [0.0; 4]); TAYLOR_MEMO_SLOTS]);
}

fn next_memo_id() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

fn memo_slot((id, bits): (u64, u64)) -> usize {
    let h = (bits ^ id.wrapping_mul(0x9E37_79B9_7F4A_7C15)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    (h >> 54) as usize % TAYLOR_MEMO_SLOTS
}

/// `c0 + c1 d + c2 d^2 / 2 + c3 d^3 / 6`, `d = x - x.re()` (zero for `f64`).
pub fn taylor_eval<T: Real>(c: &[f64; 4], x: T) -> T {
    let d = x - x.re();
    ((d * (c[3] / 6.0) + c[2] * 0.5) * d + c[1]) * d + c[0]
}

fn check(ok: bool, curve: &str, msg: String) -> Result<(), String> {
    if ok {
        Ok(())
    } else {
        Err(format!("{curve}: {msg}"))
    }
}

/// SmoothSegmentedFunctionFactory::createFiberActiveForceLengthCurve(x0, x1, x2, x3, ylow, dydx,
/// curviness): five corners through the ascending limb (`x0` to `x1`), the shallow plateau (slope
/// `dydx` up to the shoulder at `x2 - 0.05 x2`), the peak at `(x2, 1)` and the descending limb to
/// `x3`; `ylow` outside `[x0, x3]`.
pub fn fiber_active_force_length_curve(
    x0: f64,
    x1: f64,
    x2: f64,
    x3: f64,
    ylow: f64,
    dydx: f64,
    curviness: f64,
) -> Result<SmoothSegmentedFunction, String> {
    let name = "ActiveForceLengthCurve";
    let r = SQRT_EPS;
    check(
        x0 >= 0.0 && x1 > x0 + r && x2 > x1 + r && x3 > x2 + r,
        name,
        format!("must have 0 <= min_norm_active_fiber_length < transition_norm_fiber_length < 1 < max_norm_active_fiber_length, found {x0}, {x1}, {x2}, {x3}"),
    )?;
    check(ylow >= 0.0, name, format!("minimum_value must be >= 0, found {ylow}"))?;
    let upper = (1.0 - ylow) / (x2 - x1);
    check(dydx >= 0.0 && dydx < upper, name, format!("shallow_ascending_slope must be in [0, {upper}), found {dydx}"))?;
    check((0.0..=1.0).contains(&curviness), name, format!("curviness must be in [0, 1], found {curviness}"))?;
    let c = scale_curviness(curviness);
    let x_delta = 0.05 * x2;
    let xs = x2 - x_delta;
    // OpenSim takes y0 = 0 here (not ylow) for the intermediate points.
    let (y0, dydx0) = (0.0, 0.0);
    let y1 = 1.0 - dydx * (xs - x1);
    let dydx01 = 1.25 * (y1 - y0) / (x1 - x0);
    let x01 = x0 + 0.5 * (x1 - x0);
    let y01 = y0 + 0.5 * (y1 - y0);
    let x1s = x1 + 0.5 * (xs - x1);
    let y1s = y1 + 0.5 * (1.0 - y1);
    let dydx1s = dydx;
    let (y2, dydx2) = (1.0, 0.0);
    let (y3, dydx3) = (0.0, 0.0);
    let x23 = (x2 + x_delta) + 0.5 * (x3 - (x2 + x_delta));
    let y23 = y2 + 0.5 * (y3 - y2);
    let dydx23 = (y3 - y2) / ((x3 - x_delta) - (x2 + x_delta));
    let e = |r: Result<QuinticBezier, String>| r.map_err(|m| format!("{name}: {m}"));
    let segments = vec![
        e(corner_control_points(x0, ylow, dydx0, x01, y01, dydx01, c))?,
        e(corner_control_points(x01, y01, dydx01, x1s, y1s, dydx1s, c))?,
        e(corner_control_points(x1s, y1s, dydx1s, x2, y2, dydx2, c))?,
        e(corner_control_points(x2, y2, dydx2, x23, y23, dydx23, c))?,
        e(corner_control_points(x23, y23, dydx23, x3, ylow, dydx3, c))?,
    ];
    Ok(SmoothSegmentedFunction::new(segments, x0, x3, ylow, ylow, 0.0, 0.0))
}

/// The corner points of the force-velocity curve (shared by the curve and its inverse):
/// `(-1, 0)` slope `dydxC`, `(-0.9, .)` slope `dydxNearC`, `(0, 1)` slope `dydxIso`,
/// `(0.9, .)` slope `dydxNearE`, `(1, fmaxE)` slope `dydxE`.
#[allow(clippy::too_many_arguments)]
fn force_velocity_segments(
    name: &str,
    fmax_e: f64,
    dydx_c: f64,
    dydx_near_c: f64,
    dydx_iso: f64,
    dydx_e: f64,
    dydx_near_e: f64,
    conc_curviness: f64,
    ecc_curviness: f64,
) -> Result<Vec<QuinticBezier>, String> {
    check(
        (0.0..=1.0).contains(&conc_curviness),
        name,
        format!("concentric_curviness must be in [0, 1], found {conc_curviness}"),
    )?;
    check(
        (0.0..=1.0).contains(&ecc_curviness),
        name,
        format!("eccentric_curviness must be in [0, 1], found {ecc_curviness}"),
    )?;
    let cc = scale_curviness(conc_curviness);
    let ce = scale_curviness(ecc_curviness);
    let (xc, yc) = (-1.0, 0.0);
    let xnc = -0.9;
    let ync = yc + 0.5 * dydx_near_c * (xnc - xc) + 0.5 * dydx_c * (xnc - xc);
    let (xi, yi) = (0.0, 1.0);
    let (xe, ye) = (1.0, fmax_e);
    let xne = 0.9;
    let yne = ye + 0.5 * dydx_near_e * (xne - xe) + 0.5 * dydx_e * (xne - xe);
    let e = |r: Result<QuinticBezier, String>| r.map_err(|m| format!("{name}: {m}"));
    Ok(vec![
        e(corner_control_points(xc, yc, dydx_c, xnc, ync, dydx_near_c, cc))?,
        e(corner_control_points(xnc, ync, dydx_near_c, xi, yi, dydx_iso, cc))?,
        e(corner_control_points(xi, yi, dydx_iso, xne, yne, dydx_near_e, ce))?,
        e(corner_control_points(xne, yne, dydx_near_e, xe, ye, dydx_e, ce))?,
    ])
}

/// SmoothSegmentedFunctionFactory::createFiberForceVelocityCurve(fmaxE, dydxC, dydxNearC, dydxIso,
/// dydxE, dydxNearE, concCurviness, eccCurviness): x is the normalized fibre velocity in [-1, 1].
#[allow(clippy::too_many_arguments)]
pub fn fiber_force_velocity_curve(
    fmax_e: f64,
    dydx_c: f64,
    dydx_near_c: f64,
    dydx_iso: f64,
    dydx_e: f64,
    dydx_near_e: f64,
    conc_curviness: f64,
    ecc_curviness: f64,
) -> Result<SmoothSegmentedFunction, String> {
    let name = "ForceVelocityCurve";
    check(fmax_e > 1.0, name, format!("max_eccentric_velocity_force_multiplier must be > 1, found {fmax_e}"))?;
    check((0.0..1.0).contains(&dydx_c), name, format!("concentric_slope_at_vmax must be in [0, 1), found {dydx_c}"))?;
    check(
        dydx_near_c > dydx_c && dydx_near_c <= 1.0,
        name,
        format!("concentric_slope_near_vmax must be in (concentric_slope_at_vmax, 1], found {dydx_near_c}"),
    )?;
    check(dydx_iso > 1.0, name, format!("isometric_slope must be > 1, found {dydx_iso}"))?;
    check(
        dydx_e >= 0.0 && dydx_e < fmax_e - 1.0,
        name,
        format!("eccentric_slope_at_vmax must be in [0, {}), found {dydx_e}", fmax_e - 1.0),
    )?;
    check(
        dydx_near_e >= dydx_e && dydx_near_e < fmax_e - 1.0,
        name,
        format!(
            "eccentric_slope_near_vmax must be in [eccentric_slope_at_vmax, {}), found {dydx_near_e}",
            fmax_e - 1.0
        ),
    )?;
    let segs = force_velocity_segments(
        name,
        fmax_e,
        dydx_c,
        dydx_near_c,
        dydx_iso,
        dydx_e,
        dydx_near_e,
        conc_curviness,
        ecc_curviness,
    )?;
    Ok(SmoothSegmentedFunction::new(segs, -1.0, 1.0, 0.0, fmax_e, dydx_c, dydx_e))
}

/// SmoothSegmentedFunctionFactory::createFiberForceVelocityInverseCurve: the force-velocity curve
/// with x and y exchanged, end slopes `1/dydxC` and `1/dydxE` (so both must be > 0).
#[allow(clippy::too_many_arguments)]
pub fn fiber_force_velocity_inverse_curve(
    fmax_e: f64,
    dydx_c: f64,
    dydx_near_c: f64,
    dydx_iso: f64,
    dydx_e: f64,
    dydx_near_e: f64,
    conc_curviness: f64,
    ecc_curviness: f64,
) -> Result<SmoothSegmentedFunction, String> {
    // The inverse needs both end slopes strictly positive and the near-vmax concentric slope
    // below 1; the forward curve checks the rest.
    let name = "ForceVelocityInverseCurve";
    check(
        dydx_c > SIGNIFICANT_REAL && dydx_c < 1.0,
        name,
        format!("concentric_slope_at_vmax must be in (0, 1), found {dydx_c}"),
    )?;
    check(
        dydx_near_c > dydx_c && dydx_near_c < 1.0,
        name,
        format!("concentric_slope_near_vmax must be in (concentric_slope_at_vmax, 1), found {dydx_near_c}"),
    )?;
    check(
        dydx_e > SIGNIFICANT_REAL,
        name,
        format!("eccentric_slope_at_vmax must be in (0, {}), found {dydx_e}", fmax_e - 1.0),
    )?;
    let forward = fiber_force_velocity_curve(fmax_e, dydx_c, dydx_near_c, dydx_iso, dydx_e, dydx_near_e, conc_curviness, ecc_curviness)?;
    Ok(forward.inverse())
}

/// SmoothSegmentedFunctionFactory::createFiberForceLengthCurve(eZero, eIso, kLow, kIso, curviness):
/// zero up to `1 + eZero`, a toe of slope `kLow` near the start and slope `kIso` at `(1 + eIso, 1)`,
/// linear beyond.
pub fn fiber_force_length_curve(
    e_zero: f64,
    e_iso: f64,
    k_low: f64,
    k_iso: f64,
    curviness: f64,
) -> Result<SmoothSegmentedFunction, String> {
    let name = "FiberForceLengthCurve";
    check(
        e_iso > e_zero,
        name,
        format!("strain_at_one_norm_force ({e_iso}) must exceed strain_at_zero_force ({e_zero})"),
    )?;
    check(
        k_iso > 1.0 / (e_iso - e_zero),
        name,
        format!("stiffness_at_one_norm_force must be > 1/(e_iso - e_zero) = {}, found {k_iso}", 1.0 / (e_iso - e_zero)),
    )?;
    check(
        k_low > 0.0 && k_low < 1.0 / (e_iso - e_zero),
        name,
        format!("stiffness_at_low_force must be in (0, {}), found {k_low}", 1.0 / (e_iso - e_zero)),
    )?;
    check((0.0..=1.0).contains(&curviness), name, format!("curviness must be in [0, 1], found {curviness}"))?;
    let c = scale_curviness(curviness);
    let (x_zero, y_zero) = (1.0 + e_zero, 0.0);
    let (x_iso, y_iso) = (1.0 + e_iso, 1.0);
    let delta_x = (0.1 * (1.0 / k_iso)).min(0.1 * (x_iso - x_zero));
    let x_low = x_zero + delta_x;
    let x_foot = x_zero + 0.5 * (x_low - x_zero);
    let y_foot = 0.0;
    let y_low = y_foot + k_low * (x_low - x_foot);
    let e = |r: Result<QuinticBezier, String>| r.map_err(|m| format!("{name}: {m}"));
    let segments = vec![
        e(corner_control_points(x_zero, y_zero, 0.0, x_low, y_low, k_low, c))?,
        e(corner_control_points(x_low, y_low, k_low, x_iso, y_iso, k_iso, c))?,
    ];
    Ok(SmoothSegmentedFunction::new(segments, x_zero, x_iso, y_zero, y_iso, 0.0, k_iso))
}

/// SmoothSegmentedFunctionFactory::createTendonForceLengthCurve(eIso, kIso, fToe, curviness): zero
/// below the slack length (x = 1), a toe up to force `fToe`, then linear with slope `kIso` through
/// `(1 + eIso, 1)`.
pub fn tendon_force_length_curve(
    e_iso: f64,
    k_iso: f64,
    f_toe: f64,
    curviness: f64,
) -> Result<SmoothSegmentedFunction, String> {
    let name = "TendonForceLengthCurve";
    check(e_iso > 0.0, name, format!("strain_at_one_norm_force must be > 0, found {e_iso}"))?;
    check(f_toe > 0.0 && f_toe < 1.0, name, format!("norm_force_at_toe_end must be in (0, 1), found {f_toe}"))?;
    check(
        k_iso > 1.0 / e_iso,
        name,
        format!("stiffness_at_one_norm_force must be > 1/strain_at_one_norm_force = {}, found {k_iso}", 1.0 / e_iso),
    )?;
    check((0.0..=1.0).contains(&curviness), name, format!("curviness must be in [0, 1], found {curviness}"))?;
    let c = scale_curviness(curviness);
    let (x0, y0, dydx0) = (1.0, 0.0, 0.0);
    let (x_iso, y_iso, dydx_iso) = (1.0 + e_iso, 1.0, k_iso);
    let y_toe = f_toe;
    let x_toe = (y_toe - 1.0) / k_iso + x_iso;
    let x_foot = 1.0 + (x_toe - 1.0) / 10.0;
    let y_foot = 0.0;
    let y_toe_mid = y_toe * 0.5;
    let x_toe_mid = (y_toe_mid - y_iso) / k_iso + x_iso;
    let dydx_toe_mid = (y_toe_mid - y_foot) / (x_toe_mid - x_foot);
    let x_toe_ctrl = x_foot + 0.5 * (x_toe_mid - x_foot);
    let y_toe_ctrl = y_foot + dydx_toe_mid * (x_toe_ctrl - x_foot);
    let e = |r: Result<QuinticBezier, String>| r.map_err(|m| format!("{name}: {m}"));
    let segments = vec![
        e(corner_control_points(x0, y0, dydx0, x_toe_ctrl, y_toe_ctrl, dydx_toe_mid, c))?,
        e(corner_control_points(x_toe_ctrl, y_toe_ctrl, dydx_toe_mid, x_toe, y_toe, dydx_iso, c))?,
    ];
    Ok(SmoothSegmentedFunction::new(segments, x0, x_toe, y0, y_toe, dydx0, dydx_iso))
}

// ---------------------------------------------------------------------------------------------
// The OpenSim curve objects: their properties and defaults.

/// OpenSim `ActiveForceLengthCurve` properties (defaults as in OpenSim 4.6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveForceLengthCurve {
    /// Default 0.47 - 0.0259 = 0.4441.
    pub min_norm_active_fiber_length: f64,
    /// Default 0.73.
    pub transition_norm_fiber_length: f64,
    /// Default 1.8123.
    pub max_norm_active_fiber_length: f64,
    /// Default 0.8616.
    pub shallow_ascending_slope: f64,
    /// Default 0.1 (but Millard2012EquilibriumMuscle overrides it, see its docs).
    pub minimum_value: f64,
}

impl Default for ActiveForceLengthCurve {
    fn default() -> Self {
        ActiveForceLengthCurve {
            min_norm_active_fiber_length: 0.47 - 0.0259,
            transition_norm_fiber_length: 0.73,
            max_norm_active_fiber_length: 1.8123,
            shallow_ascending_slope: 0.8616,
            minimum_value: 0.1,
        }
    }
}

impl ActiveForceLengthCurve {
    /// ActiveForceLengthCurve::createSimTKFunction: peak at 1, curviness 1.
    pub fn build(&self) -> Result<SmoothSegmentedFunction, String> {
        fiber_active_force_length_curve(
            self.min_norm_active_fiber_length,
            self.transition_norm_fiber_length,
            1.0,
            self.max_norm_active_fiber_length,
            self.minimum_value,
            self.shallow_ascending_slope,
            1.0,
        )
    }
}

/// OpenSim `ForceVelocityCurve` properties (defaults as in OpenSim 4.6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceVelocityCurve {
    /// Default 0.
    pub concentric_slope_at_vmax: f64,
    /// Default 0.25.
    pub concentric_slope_near_vmax: f64,
    /// Default 5.
    pub isometric_slope: f64,
    /// Default 0.
    pub eccentric_slope_at_vmax: f64,
    /// Default 0.15.
    pub eccentric_slope_near_vmax: f64,
    /// Default 1.4.
    pub max_eccentric_velocity_force_multiplier: f64,
    /// Default 0.6.
    pub concentric_curviness: f64,
    /// Default 0.9.
    pub eccentric_curviness: f64,
}

impl Default for ForceVelocityCurve {
    fn default() -> Self {
        ForceVelocityCurve {
            concentric_slope_at_vmax: 0.0,
            concentric_slope_near_vmax: 0.25,
            isometric_slope: 5.0,
            eccentric_slope_at_vmax: 0.0,
            eccentric_slope_near_vmax: 0.15,
            max_eccentric_velocity_force_multiplier: 1.4,
            concentric_curviness: 0.6,
            eccentric_curviness: 0.9,
        }
    }
}

impl ForceVelocityCurve {
    pub fn build(&self) -> Result<SmoothSegmentedFunction, String> {
        fiber_force_velocity_curve(
            self.max_eccentric_velocity_force_multiplier,
            self.concentric_slope_at_vmax,
            self.concentric_slope_near_vmax,
            self.isometric_slope,
            self.eccentric_slope_at_vmax,
            self.eccentric_slope_near_vmax,
            self.concentric_curviness,
            self.eccentric_curviness,
        )
    }

    /// OpenSim `ForceVelocityInverseCurve` with the same properties.
    pub fn build_inverse(&self) -> Result<SmoothSegmentedFunction, String> {
        fiber_force_velocity_inverse_curve(
            self.max_eccentric_velocity_force_multiplier,
            self.concentric_slope_at_vmax,
            self.concentric_slope_near_vmax,
            self.isometric_slope,
            self.eccentric_slope_at_vmax,
            self.eccentric_slope_near_vmax,
            self.concentric_curviness,
            self.eccentric_curviness,
        )
    }
}

/// OpenSim `FiberForceLengthCurve` properties. The three optional properties must be all set or all
/// empty; when empty OpenSim 4.6 uses `stiffness_at_one_norm_force = 2 / (e1 - e0)`,
/// `stiffness_at_low_force = 0.2`, `curviness = 0.75`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FiberForceLengthCurve {
    /// Default 0.
    pub strain_at_zero_force: f64,
    /// Default 0.7.
    pub strain_at_one_norm_force: f64,
    pub stiffness_at_low_force: Option<f64>,
    pub stiffness_at_one_norm_force: Option<f64>,
    pub curviness: Option<f64>,
}

impl Default for FiberForceLengthCurve {
    fn default() -> Self {
        FiberForceLengthCurve {
            strain_at_zero_force: 0.0,
            strain_at_one_norm_force: 0.7,
            stiffness_at_low_force: None,
            stiffness_at_one_norm_force: None,
            curviness: None,
        }
    }
}

impl FiberForceLengthCurve {
    /// `(stiffness_at_low_force, stiffness_at_one_norm_force, curviness)` in use
    /// (FiberForceLengthCurve::ensureCurveUpToDate).
    pub fn in_use(&self) -> Result<(f64, f64, f64), String> {
        match (self.stiffness_at_low_force, self.stiffness_at_one_norm_force, self.curviness) {
            (Some(kl), Some(ki), Some(c)) => Ok((kl, ki, c)),
            (None, None, None) => Ok((0.2, 2.0 / (self.strain_at_one_norm_force - self.strain_at_zero_force), 0.75)),
            _ => Err("FiberForceLengthCurve: stiffness_at_low_force, stiffness_at_one_norm_force and \
                      curviness must either all be set or all be empty"
                .to_string()),
        }
    }

    pub fn build(&self) -> Result<SmoothSegmentedFunction, String> {
        let (kl, ki, c) = self.in_use()?;
        fiber_force_length_curve(self.strain_at_zero_force, self.strain_at_one_norm_force, kl, ki, c)
    }
}

/// OpenSim `TendonForceLengthCurve` properties. The three optional properties must be all set or all
/// empty; when empty OpenSim 4.6 uses `stiffness_at_one_norm_force = 1.375 / strain_at_one_norm_force`,
/// `norm_force_at_toe_end = 2/3`, `curviness = 0.5`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TendonForceLengthCurve {
    /// Default 0.049.
    pub strain_at_one_norm_force: f64,
    pub stiffness_at_one_norm_force: Option<f64>,
    pub norm_force_at_toe_end: Option<f64>,
    pub curviness: Option<f64>,
}

impl Default for TendonForceLengthCurve {
    fn default() -> Self {
        TendonForceLengthCurve {
            strain_at_one_norm_force: 0.049,
            stiffness_at_one_norm_force: None,
            norm_force_at_toe_end: None,
            curviness: None,
        }
    }
}

impl TendonForceLengthCurve {
    /// `(stiffness_at_one_norm_force, norm_force_at_toe_end, curviness)` in use.
    pub fn in_use(&self) -> Result<(f64, f64, f64), String> {
        match (self.stiffness_at_one_norm_force, self.norm_force_at_toe_end, self.curviness) {
            (Some(k), Some(f), Some(c)) => Ok((k, f, c)),
            (None, None, None) => Ok((1.375 / self.strain_at_one_norm_force, 2.0 / 3.0, 0.5)),
            _ => Err("TendonForceLengthCurve: stiffness_at_one_norm_force, norm_force_at_toe_end and \
                      curviness must either all be set or all be empty"
                .to_string()),
        }
    }

    pub fn build(&self) -> Result<SmoothSegmentedFunction, String> {
        let (k, f, c) = self.in_use()?;
        tendon_force_length_curve(self.strain_at_one_norm_force, k, f, c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::{Dual, HyperDual};

    #[test]
    fn memoised_evaluation_equals_direct_evaluation() {
        // Two curves, interleaved, many points: every memo hit, miss and slot collision must
        // give the direct result bit for bit; a clone shares the entries of its original.
        let fal = ActiveForceLengthCurve::default().build().unwrap();
        let fv = ForceVelocityCurve::default().build().unwrap();
        let fal_clone = fal.clone();
        for pass in 0..3 {
            for i in 0..4000 {
                let x = 0.2 + 1.6 * (i as f64) / 4000.0;
                let v = -1.0 + 2.0 * (i as f64) / 4000.0;
                assert_eq!(fal.taylor(x), fal.taylor_uncached(x), "pass {pass} x {x}");
                assert_eq!(fv.taylor(v), fv.taylor_uncached(v), "pass {pass} v {v}");
                assert_eq!(fal_clone.taylor(x), fal.taylor_uncached(x));
            }
        }
        assert_eq!(fal, fal_clone);
    }

    #[test]
    fn significant_real_is_simtk_value() {
        assert!((SIGNIFICANT_REAL - f64::EPSILON.powf(0.875)).abs() < 1e-28);
    }

    #[test]
    fn default_curves_pass_through_their_key_points() {
        let fal = ActiveForceLengthCurve::default().build().unwrap();
        assert!((fal.value(1.0) - 1.0).abs() < 1e-14);
        assert!((fal.value(0.3) - 0.1).abs() < 1e-15);
        let fv = ForceVelocityCurve::default().build().unwrap();
        assert!((fv.value(0.0) - 1.0).abs() < 1e-14);
        assert!((fv.value(-1.0)).abs() < 1e-15);
        assert!((fv.value(1.0) - 1.4).abs() < 1e-14);
        let fpe = FiberForceLengthCurve::default().build().unwrap();
        assert!((fpe.value(1.7) - 1.0).abs() < 1e-14);
        let fse = TendonForceLengthCurve::default().build().unwrap();
        assert!((fse.value(1.049) - 1.0).abs() < 1e-14);
        assert_eq!(fse.value(0.99), 0.0);
    }

    #[test]
    fn generic_evaluation_is_exact_to_second_order() {
        let fal = ActiveForceLengthCurve::default().build().unwrap();
        for x in [0.5, 0.71, 0.9, 1.0, 1.2, 1.6] {
            let t = fal.taylor(x);
            let d = fal.eval(Dual::new(x, 1.0));
            assert_eq!(d.re, t[0]);
            assert_eq!(d.du, t[1]);
            let h = fal.eval(HyperDual::seed(x, 1.0, 1.0));
            assert_eq!(h.d12(), t[2]);
            let step = 1e-5;
            let fd = (fal.derivative(x + step, 1) - fal.derivative(x - step, 1)) / (2.0 * step);
            assert!((fd - t[2]).abs() < 1e-3 * (1.0 + t[2].abs()), "{x}: {fd} vs {}", t[2]);
            let fd3 = (fal.derivative(x + step, 2) - fal.derivative(x - step, 2)) / (2.0 * step);
            // (x = 1 joins two segments: the curve is C2 there, not C3.)
            assert!(x == 1.0 || (fd3 - t[3]).abs() < 1e-4 * (1.0 + t[3].abs()), "{x}: {fd3} vs {}", t[3]);
        }
    }
}
