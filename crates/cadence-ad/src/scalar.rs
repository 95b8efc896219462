//! The scalar type all physics is written against.
//!
//! Every model computation is generic over [`Real`], so the same code runs on `f64` (simulation),
//! on [`Dual`] (exact first derivatives) and on `Dual<Dual<f64>>` (exact second derivatives).
//! Nesting the dual number is what gives Hessians: `Dual<Dual<f64>>` carries the value, two
//! directional derivatives and the mixed second derivative.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real number as the physics sees it: arithmetic, elementary functions, and a value to
/// branch on. Branches must only look at [`Real::re`]; they are then piecewise-exact.
pub trait Real:
    Copy
    + Debug
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant (all derivative parts zero).
    fn cst(v: f64) -> Self;
    /// The plain value, for branching and output.
    fn re(&self) -> f64;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn exp(self) -> Self;
    fn ln(self) -> Self;
    fn sqrt(self) -> Self;
    fn tanh(self) -> Self;
    fn atan(self) -> Self;
    fn powi(self, n: i32) -> Self;
    fn powf(self, p: f64) -> Self;
    /// atan2(self, x) with self as y.
    fn atan2(self, x: Self) -> Self;

    fn zero() -> Self {
        Self::cst(0.0)
    }
    fn one() -> Self {
        Self::cst(1.0)
    }
    fn abs(self) -> Self {
        if self.re() < 0.0 {
            -self
        } else {
            self
        }
    }
    fn tan(self) -> Self {
        self.sin() / self.cos()
    }
    fn acos(self) -> Self {
        // acos(x) = atan2(sqrt(1 - x^2), x)
        (Self::one() - self * self).sqrt().atan2(self)
    }
    fn asin(self) -> Self {
        self.atan2((Self::one() - self * self).sqrt())
    }
    fn log10(self) -> Self {
        self.ln() / std::f64::consts::LN_10
    }
    fn max_re(self, other: Self) -> Self {
        if self.re() >= other.re() {
            self
        } else {
            other
        }
    }
    fn min_re(self, other: Self) -> Self {
        if self.re() <= other.re() {
            self
        } else {
            other
        }
    }
    fn recip(self) -> Self {
        Self::one() / self
    }
}

impl Real for f64 {
    #[inline]
    fn cst(v: f64) -> Self {
        v
    }
    #[inline]
    fn re(&self) -> f64 {
        *self
    }
    #[inline]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline]
    fn exp(self) -> Self {
        f64::exp(self)
    }
    #[inline]
    fn ln(self) -> Self {
        f64::ln(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
    #[inline]
    fn atan(self) -> Self {
        f64::atan(self)
    }
    #[inline]
    fn powi(self, n: i32) -> Self {
        f64::powi(self, n)
    }
    #[inline]
    fn powf(self, p: f64) -> Self {
        f64::powf(self, p)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    #[inline]
    fn abs(self) -> Self {
        f64::abs(self)
    }
}

/// Forward-mode dual number `re + du * eps` with `eps^2 = 0`, generic over its parts so that
/// `Dual<Dual<f64>>` gives second derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dual<T> {
    pub re: T,
    pub du: T,
}

/// Second-order (hyper-dual) number: value, two directional derivatives, mixed second derivative.
pub type HyperDual = Dual<Dual<f64>>;

impl<T: Real> Dual<T> {
    #[inline]
    pub fn new(re: T, du: T) -> Self {
        Dual { re, du }
    }
    /// Apply a function with value `f0` and derivative `f1` at `self.re` (chain rule).
    #[inline]
    fn chain(self, f0: T, f1: T) -> Self {
        Dual { re: f0, du: f1 * self.du }
    }
}

impl HyperDual {
    /// A hyper-dual variable with value `v` and seeds for the two directions.
    #[inline]
    pub fn seed(v: f64, d1: f64, d2: f64) -> Self {
        Dual { re: Dual { re: v, du: d2 }, du: Dual { re: d1, du: 0.0 } }
    }
    /// First-direction derivative.
    #[inline]
    pub fn d1(&self) -> f64 {
        self.du.re
    }
    /// Second-direction derivative.
    #[inline]
    pub fn d2(&self) -> f64 {
        self.re.du
    }
    /// Mixed second derivative.
    #[inline]
    pub fn d12(&self) -> f64 {
        self.du.du
    }
}

impl<T: Real> Add for Dual<T> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Dual { re: self.re + o.re, du: self.du + o.du }
    }
}
impl<T: Real> Sub for Dual<T> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Dual { re: self.re - o.re, du: self.du - o.du }
    }
}
impl<T: Real> Mul for Dual<T> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        Dual { re: self.re * o.re, du: self.du * o.re + self.re * o.du }
    }
}
impl<T: Real> Div for Dual<T> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let inv = T::one() / o.re;
        let re = self.re * inv;
        Dual { re, du: (self.du - re * o.du) * inv }
    }
}
impl<T: Real> Neg for Dual<T> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Dual { re: -self.re, du: -self.du }
    }
}
impl<T: Real> Add<f64> for Dual<T> {
    type Output = Self;
    #[inline]
    fn add(self, o: f64) -> Self {
        Dual { re: self.re + o, du: self.du }
    }
}
impl<T: Real> Sub<f64> for Dual<T> {
    type Output = Self;
    #[inline]
    fn sub(self, o: f64) -> Self {
        Dual { re: self.re - o, du: self.du }
    }
}
impl<T: Real> Mul<f64> for Dual<T> {
    type Output = Self;
    #[inline]
    fn mul(self, o: f64) -> Self {
        Dual { re: self.re * o, du: self.du * o }
    }
}
impl<T: Real> Div<f64> for Dual<T> {
    type Output = Self;
    #[inline]
    fn div(self, o: f64) -> Self {
        Dual { re: self.re / o, du: self.du / o }
    }
}
impl<T: Real> AddAssign for Dual<T> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<T: Real> SubAssign for Dual<T> {
    #[inline]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl<T: Real> MulAssign for Dual<T> {
    #[inline]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}
impl<T: Real> DivAssign for Dual<T> {
    #[inline]
    fn div_assign(&mut self, o: Self) {
        *self = *self / o;
    }
}

impl<T: Real> Real for Dual<T> {
    #[inline]
    fn cst(v: f64) -> Self {
        Dual { re: T::cst(v), du: T::zero() }
    }
    #[inline]
    fn re(&self) -> f64 {
        self.re.re()
    }
    #[inline]
    fn sin(self) -> Self {
        self.chain(self.re.sin(), self.re.cos())
    }
    #[inline]
    fn cos(self) -> Self {
        self.chain(self.re.cos(), -self.re.sin())
    }
    #[inline]
    fn exp(self) -> Self {
        let e = self.re.exp();
        self.chain(e, e)
    }
    #[inline]
    fn ln(self) -> Self {
        self.chain(self.re.ln(), self.re.recip())
    }
    #[inline]
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        self.chain(s, (s * 2.0).recip())
    }
    #[inline]
    fn tanh(self) -> Self {
        let t = self.re.tanh();
        self.chain(t, T::one() - t * t)
    }
    #[inline]
    fn atan(self) -> Self {
        self.chain(self.re.atan(), (T::one() + self.re * self.re).recip())
    }
    #[inline]
    fn powi(self, n: i32) -> Self {
        if n == 0 {
            return Self::one();
        }
        self.chain(self.re.powi(n), self.re.powi(n - 1) * (n as f64))
    }
    #[inline]
    fn powf(self, p: f64) -> Self {
        self.chain(self.re.powf(p), self.re.powf(p - 1.0) * p)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        // d atan2(y, x) = (x dy - y dx) / (x^2 + y^2)
        let y = self;
        let r2 = x.re * x.re + y.re * y.re;
        Dual { re: y.re.atan2(x.re), du: (x.re * y.du - y.re * x.du) / r2 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f<T: Real>(x: T, y: T) -> T {
        (x * y).sin() + x.exp() * y.powi(3) / (T::one() + x * x).sqrt() + y.atan2(x) + (x * 0.3).tanh()
            + x.powf(1.5)
    }

    #[test]
    fn hyperdual_matches_finite_differences() {
        let (x0, y0) = (0.7, 1.3);
        let h = 1e-5;
        let fx = |x: f64, y: f64| f(x, y);
        // mixed second derivative d2f/dxdy
        let x = HyperDual::seed(x0, 1.0, 0.0);
        let y = HyperDual::seed(y0, 0.0, 1.0);
        let v = f(x, y);
        let dfdx = (fx(x0 + h, y0) - fx(x0 - h, y0)) / (2.0 * h);
        let dfdy = (fx(x0, y0 + h) - fx(x0, y0 - h)) / (2.0 * h);
        let dxy = (fx(x0 + h, y0 + h) - fx(x0 + h, y0 - h) - fx(x0 - h, y0 + h) + fx(x0 - h, y0 - h))
            / (4.0 * h * h);
        assert!((v.re() - fx(x0, y0)).abs() < 1e-14);
        assert!((v.d1() - dfdx).abs() < 1e-8, "{} {}", v.d1(), dfdx);
        assert!((v.d2() - dfdy).abs() < 1e-8);
        assert!((v.d12() - dxy).abs() < 1e-5, "{} {}", v.d12(), dxy);
    }
}
