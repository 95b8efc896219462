//! Loads on the crank: what the rider pedals against.
//!
//! Sign convention: [`CrankLoad::resistive_torque`] is the torque (N m) that opposes forward
//! crank rotation (positive `omega`); the generalised force the load applies to the crank
//! coordinate is `-(resistive_torque + equivalent_inertia * omega_dot)`
//! ([`CrankLoad::generalized_force`]).

use crate::function::CubicSpline;
use crate::multibody::solve_dense;
use crate::scalar::Real;
use std::f64::consts::TAU;

/// Standard gravity (m/s^2), CGPM 1901; the default for [`RoadLoad::gravity`].
pub const STANDARD_GRAVITY: f64 = 9.80665;
/// Air density (kg/m^3) of the ICAO standard atmosphere at sea level, 15 C.
pub const SEA_LEVEL_AIR_DENSITY: f64 = 1.225;

/// A bicycle on the road, seen from the crank (the power model of Martin et al. 1998,
/// "Validation of a mathematical model for road cycling power", J Appl Biomech 14:276-291,
/// without wind, wheel-bearing friction and wheel rotational inertia).
#[derive(Clone, Debug, PartialEq)]
pub struct RoadLoad {
    /// Rider plus bicycle (kg).
    pub total_mass_kg: f64,
    /// Wheel revolutions per crank revolution (chainring teeth / sprocket teeth).
    pub gear_ratio: f64,
    /// Rolling radius of the driven wheel (m).
    pub wheel_radius_m: f64,
    /// Rolling resistance coefficient.
    pub crr: f64,
    /// Drag area Cd*A (m^2).
    pub cda_m2: f64,
    /// kg/m^3.
    pub air_density: f64,
    /// Road grade, rise over run (0.05 = 5 %); negative downhill.
    pub grade: f64,
    /// Fraction of crank power that reaches the wheel, in (0, 1].
    pub drivetrain_efficiency: f64,
    /// m/s^2.
    pub gravity: f64,
}

impl RoadLoad {
    /// Flat road, sea-level air, lossless drivetrain; rolling and drag coefficients must be
    /// given because they vary too much between riders and tyres for a default to mean anything.
    pub fn new(total_mass_kg: f64, gear_ratio: f64, wheel_radius_m: f64, crr: f64, cda_m2: f64) -> Self {
        RoadLoad {
            total_mass_kg,
            gear_ratio,
            wheel_radius_m,
            crr,
            cda_m2,
            air_density: SEA_LEVEL_AIR_DENSITY,
            grade: 0.0,
            drivetrain_efficiency: 1.0,
            gravity: STANDARD_GRAVITY,
        }
    }

    /// Bike speed (m/s) from crank angular velocity: `v = omega G r` (no slip).
    pub fn speed<T: Real>(&self, omega: T) -> T {
        omega * (self.gear_ratio * self.wheel_radius_m)
    }

    /// Force (N) resisting the bike at speed `v`, along the road:
    /// `F = m g Crr cos(theta) + m g sin(theta) + 0.5 rho CdA v |v|`, `theta = atan(grade)`
    /// (Martin et al. 1998 eqs. for rolling, potential-energy and aerodynamic power, divided by
    /// `v`). Rolling resistance is taken as constant, which assumes forward motion.
    pub fn resisting_force<T: Real>(&self, v: T) -> T {
        let theta = self.grade.atan();
        let mg = self.total_mass_kg * self.gravity;
        let static_part = mg * (self.crr * theta.cos() + theta.sin());
        v * v.abs() * (0.5 * self.air_density * self.cda_m2) + static_part
    }

    /// Crank torque needed against [`RoadLoad::resisting_force`]: power balance
    /// `T omega eta = F v` with `v = omega G r` gives `T = F G r / eta`.
    pub fn resistive_torque<T: Real>(&self, omega: T) -> T {
        self.resisting_force(self.speed(omega)) * (self.gear_ratio * self.wheel_radius_m / self.drivetrain_efficiency)
    }

    /// Translational kinetic energy `0.5 m v^2 = 0.5 m (G r)^2 omega^2` seen at the crank, through
    /// the same lossy drivetrain: `I = m (G r)^2 / eta`.
    pub fn equivalent_inertia(&self) -> f64 {
        let gr = self.gear_ratio * self.wheel_radius_m;
        self.total_mass_kg * gr * gr / self.drivetrain_efficiency
    }

    pub fn validate(&self) -> Result<(), String> {
        let checks = [
            ("total_mass_kg", self.total_mass_kg, self.total_mass_kg > 0.0),
            ("gear_ratio", self.gear_ratio, self.gear_ratio > 0.0),
            ("wheel_radius_m", self.wheel_radius_m, self.wheel_radius_m > 0.0),
            ("crr", self.crr, self.crr >= 0.0),
            ("cda_m2", self.cda_m2, self.cda_m2 >= 0.0),
            ("air_density", self.air_density, self.air_density >= 0.0),
            ("grade", self.grade, true),
            (
                "drivetrain_efficiency",
                self.drivetrain_efficiency,
                self.drivetrain_efficiency > 0.0 && self.drivetrain_efficiency <= 1.0,
            ),
            ("gravity", self.gravity, self.gravity >= 0.0),
        ];
        for (what, v, ok) in checks {
            if !(v.is_finite() && ok) {
                let want = match what {
                    "grade" => "finite",
                    "drivetrain_efficiency" => "in (0, 1]",
                    "total_mass_kg" | "gear_ratio" | "wheel_radius_m" => "> 0",
                    _ => ">= 0",
                };
                return Err(format!("crank road load: {what} must be {want}, found {v}"));
            }
        }
        Ok(())
    }
}

/// What a tabulated torque is a function of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TableVariable {
    /// Time (s); linear extrapolation outside the table.
    Time,
    /// Crank angle (rad), periodic with period 2 pi.
    CrankAngle,
}

#[derive(Clone, Debug, PartialEq)]
pub enum CrankLoad {
    /// Constant power `P` (W), as on an ergometer in hyperbolic (cadence-independent) mode:
    /// `T = P / omega` for `omega >= omega_min`. Below `omega_min` the torque continues as the
    /// second-order Taylor polynomial of `P / omega` about `omega_min`,
    /// `T = (P / omega_min) (1 - x + x^2)`, `x = (omega - omega_min) / omega_min`, which matches
    /// value, slope and curvature at `omega_min` (so the load is C2) and stays finite at
    /// `omega = 0` (`3 P / omega_min`). Above `omega_min`, `T omega = P` exactly.
    ConstantPower { power_w: f64, omega_min: f64, inertia_kg_m2: f64 },
    /// Riding on the road (see [`RoadLoad`]).
    RoadLoad(RoadLoad),
    /// A torque table (N m) interpolated by a cubic spline; for [`TableVariable::CrankAngle`]
    /// the spline is periodic (built by [`periodic_spline`]). `inertia_kg_m2` is any flywheel
    /// inertia felt at the crank.
    Tabulated { variable: TableVariable, spline: CubicSpline, inertia_kg_m2: f64 },
}

impl CrankLoad {
    /// Constant power with no inertia and `omega_min = 1 rad/s` (about 10 rpm, far below any
    /// pedalling cadence).
    pub fn constant_power(power_w: f64) -> Self {
        CrankLoad::ConstantPower { power_w, omega_min: 1.0, inertia_kg_m2: 0.0 }
    }

    /// Torque as a function of time: natural cubic spline through the points.
    pub fn tabulated_time(time: &[f64], torque: &[f64]) -> Result<Self, String> {
        let spline = CubicSpline::natural(time, torque).map_err(|e| format!("crank torque table: {e}"))?;
        Ok(CrankLoad::Tabulated { variable: TableVariable::Time, spline, inertia_kg_m2: 0.0 })
    }

    /// Torque as a periodic function of crank angle: `angle` strictly increasing, spanning less
    /// than one revolution (the first point is repeated one revolution later).
    pub fn tabulated_angle(angle: &[f64], torque: &[f64]) -> Result<Self, String> {
        let spline = periodic_spline(angle, torque, TAU).map_err(|e| format!("crank torque table: {e}"))?;
        Ok(CrankLoad::Tabulated { variable: TableVariable::CrankAngle, spline, inertia_kg_m2: 0.0 })
    }

    /// Torque (N m) opposing forward rotation at time `t`, crank angle `angle` (rad) and crank
    /// angular velocity `omega` (rad/s).
    pub fn resistive_torque<T: Real>(&self, t: T, angle: T, omega: T) -> T {
        match self {
            CrankLoad::ConstantPower { power_w, omega_min, .. } => {
                if omega.re() >= *omega_min {
                    omega.recip() * *power_w
                } else {
                    let x = (omega - *omega_min) / *omega_min;
                    (x * x - x + 1.0) * (*power_w / *omega_min)
                }
            }
            CrankLoad::RoadLoad(r) => r.resistive_torque(omega),
            CrankLoad::Tabulated { variable, spline, .. } => match variable {
                TableVariable::Time => spline.eval(t).0,
                TableVariable::CrankAngle => {
                    // Wrap into the table's revolution; the shift is a constant, so derivatives
                    // pass through unchanged.
                    let x0 = spline.x[0];
                    let k = ((angle.re() - x0) / TAU).floor();
                    spline.eval(angle - k * TAU).0
                }
            },
        }
    }

    /// Rotational inertia (kg m^2) the load adds to the crank.
    pub fn equivalent_inertia(&self) -> f64 {
        match self {
            CrankLoad::ConstantPower { inertia_kg_m2, .. } | CrankLoad::Tabulated { inertia_kg_m2, .. } => {
                *inertia_kg_m2
            }
            CrankLoad::RoadLoad(r) => r.equivalent_inertia(),
        }
    }

    /// The generalised force on the crank coordinate:
    /// `-(resistive_torque + equivalent_inertia * omega_dot)`.
    pub fn generalized_force<T: Real>(&self, t: T, angle: T, omega: T, omega_dot: T) -> T {
        -(self.resistive_torque(t, angle, omega) + omega_dot * self.equivalent_inertia())
    }

    /// Power (W) absorbed by the load: `resistive_torque * omega`.
    pub fn power<T: Real>(&self, t: T, angle: T, omega: T) -> T {
        self.resistive_torque(t, angle, omega) * omega
    }

    pub fn validate(&self) -> Result<(), String> {
        match self {
            CrankLoad::ConstantPower { power_w, omega_min, inertia_kg_m2 } => {
                if !(power_w.is_finite() && *power_w >= 0.0) {
                    return Err(format!("crank constant-power load: power_w must be finite and >= 0, found {power_w}"));
                }
                if !(omega_min.is_finite() && *omega_min > 0.0) {
                    return Err(format!(
                        "crank constant-power load: omega_min must be finite and > 0 rad/s, found {omega_min}"
                    ));
                }
                check_inertia(*inertia_kg_m2)
            }
            CrankLoad::RoadLoad(r) => r.validate(),
            CrankLoad::Tabulated { variable, spline, inertia_kg_m2 } => {
                let n = spline.x.len();
                if n < 2 || [spline.y.len(), spline.b.len(), spline.c.len(), spline.d.len()].iter().any(|&m| m != n) {
                    return Err(format!(
                        "crank torque table: spline arrays must all have the same length >= 2, found {n} knots"
                    ));
                }
                if *variable == TableVariable::CrankAngle && spline.x[n - 1] - spline.x[0] > TAU + 1e-9 {
                    return Err(format!(
                        "crank torque table: angles span {} rad, more than one revolution",
                        spline.x[n - 1] - spline.x[0]
                    ));
                }
                check_inertia(*inertia_kg_m2)
            }
        }
    }
}

fn check_inertia(i: f64) -> Result<(), String> {
    if i.is_finite() && i >= 0.0 {
        Ok(())
    } else {
        Err(format!("crank load: inertia_kg_m2 must be finite and >= 0, found {i}"))
    }
}

/// Periodic cubic spline through `(x[i], y[i])` with period `period`: the knot
/// `(x[0] + period, y[0])` is appended, and the second derivatives solve the cyclic version of
/// the natural spline's tridiagonal system (continuity of slope and curvature across the
/// wrap), so value, slope and curvature are continuous everywhere. `x` must increase strictly
/// and span less than `period`.
pub fn periodic_spline(x: &[f64], y: &[f64], period: f64) -> Result<CubicSpline, String> {
    if x.len() != y.len() {
        return Err(format!("periodic spline has {} x values but {} y values", x.len(), y.len()));
    }
    let n = x.len();
    if n < 2 {
        return Err(format!("periodic spline needs at least 2 knots per period, found {n}"));
    }
    if !(period.is_finite() && period > 0.0) {
        return Err(format!("periodic spline period must be finite and > 0, found {period}"));
    }
    if let Some(bad) = x.iter().chain(y.iter()).find(|v| !v.is_finite()) {
        return Err(format!("periodic spline knot value {bad} is not finite"));
    }
    for w in x.windows(2) {
        if w[1] <= w[0] {
            return Err(format!("periodic spline x values must increase strictly, found {} then {}", w[0], w[1]));
        }
    }
    if x[n - 1] - x[0] >= period {
        return Err(format!(
            "periodic spline knots span {} but must span less than the period {period}",
            x[n - 1] - x[0]
        ));
    }
    let mut xs = x.to_vec();
    let mut ys = y.to_vec();
    xs.push(x[0] + period);
    ys.push(y[0]);
    // Intervals h[i] = xs[i+1] - xs[i], i = 0..n-1 (interval n-1 wraps to the first knot).
    let h: Vec<f64> = (0..n).map(|i| xs[i + 1] - xs[i]).collect();
    let slope: Vec<f64> = (0..n).map(|i| (ys[i + 1] - ys[i]) / h[i]).collect();
    // Unknown second derivatives m[0..n) with m[n] = m[0]; row i:
    // h[i-1] m[i-1] + 2 (h[i-1] + h[i]) m[i] + h[i] m[i+1] = 6 (slope[i] - slope[i-1]), indices mod n.
    let mut a = vec![vec![0.0; n]; n];
    let mut rhs = vec![0.0; n];
    for i in 0..n {
        let p = (i + n - 1) % n;
        let q = (i + 1) % n;
        a[i][p] += h[p];
        a[i][i] += 2.0 * (h[p] + h[i]);
        a[i][q] += h[i];
        rhs[i] = 6.0 * (slope[i] - slope[p]);
    }
    solve_dense(&mut a, &mut rhs);
    let mut m = rhs;
    m.push(m[0]);
    let mut b = vec![0.0; n + 1];
    let mut c = vec![0.0; n + 1];
    let mut d = vec![0.0; n + 1];
    for i in 0..n {
        b[i] = slope[i] - h[i] * (2.0 * m[i] + m[i + 1]) / 6.0;
        c[i] = m[i] / 2.0;
        d[i] = (m[i + 1] - m[i]) / (6.0 * h[i]);
    }
    // At the wrap knot the spline continues as at the first knot.
    b[n] = b[0];
    c[n] = c[0];
    Ok(CubicSpline { x: xs, y: ys, b, c, d })
}
