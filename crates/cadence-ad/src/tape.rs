//! Reverse-mode derivatives from a recorded tape: the Jacobian and the weighted Hessian of a
//! [`VectorFn`] with many inputs, from one evaluation instead of one pass per input pair.
//!
//! [`Taped`] is a [`Real`] that records every operation on a thread-local tape together with its
//! first and second partial derivatives, evaluated as it goes. Operations on constants are folded
//! and leave no record: a planar model's joint rotations written as 3-D matrices carry zeros and
//! ones, and their products vanish from the tape. From the tape:
//! - a forward sweep carries the tangents of every input at once (one dense row of `n` per
//!   record); the outputs' rows are the Jacobian;
//! - a reverse sweep carries the adjoint of `sum_i w_i f_i` and its tangents (the
//!   second-order adjoint, forward over reverse); the inputs' rows are the Hessian.
//!
//! Each record costs O(n) in each sweep, against O(n^2) hyper-dual passes over the whole
//! function, so [`crate::ad`] uses the tape for functions of [`TAPE_MIN_INPUTS`] or more inputs.

use crate::ad::VectorFn;
use crate::scalar::Real;
use std::cell::RefCell;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// Functions with at least this many inputs are differentiated on the tape.
pub const TAPE_MIN_INPUTS: usize = 8;

const NONE: u32 = u32::MAX;

/// One operation `k = f(a, b)` (or `f(a)` with `b = NONE`; an input with both `NONE`): the
/// operands' records and the partial derivatives at the recorded values.
#[derive(Clone, Copy, Debug)]
struct Record {
    a: u32,
    b: u32,
    da: f64,
    db: f64,
    daa: f64,
    dab: f64,
    dbb: f64,
}

thread_local! {
    static TAPE: RefCell<Vec<Record>> = const { RefCell::new(Vec::new()) };
    /// Set while a function is recorded and swept: a function that differentiates another one
    /// inside its own evaluation must not reuse the tape (see [`in_use`]).
    static IN_USE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// True while this thread's tape records or sweeps a function; [`crate::ad`] then takes the
/// dual numbers for any function differentiated inside it.
pub fn in_use() -> bool {
    IN_USE.with(|u| u.get())
}

fn push(r: Record) -> u32 {
    TAPE.with(|t| {
        let mut t = t.borrow_mut();
        t.push(r);
        (t.len() - 1) as u32
    })
}

/// A value on the tape: its number and its record (`NONE` for a constant). Values that differ
/// from a record by an added constant share its record: their derivatives are the same.
#[derive(Clone, Copy, Debug)]
pub struct Taped {
    v: f64,
    i: u32,
}

impl Taped {
    fn unary(self, v: f64, d1: f64, d2: f64) -> Taped {
        if self.i == NONE {
            return Taped { v, i: NONE };
        }
        Taped { v, i: push(Record { a: self.i, b: NONE, da: d1, db: 0.0, daa: d2, dab: 0.0, dbb: 0.0 }) }
    }
    fn scaled(self, c: f64, v: f64) -> Taped {
        if self.i == NONE || c == 0.0 {
            return Taped { v, i: NONE };
        }
        if c == 1.0 {
            return Taped { v, i: self.i };
        }
        self.unary(v, c, 0.0)
    }
    fn binary(a: Taped, b: Taped, v: f64, d: [f64; 5]) -> Taped {
        Taped { v, i: push(Record { a: a.i, b: b.i, da: d[0], db: d[1], daa: d[2], dab: d[3], dbb: d[4] }) }
    }
}

impl Add for Taped {
    type Output = Taped;
    #[inline]
    fn add(self, o: Taped) -> Taped {
        let v = self.v + o.v;
        match (self.i, o.i) {
            (NONE, i) | (i, NONE) => Taped { v, i },
            _ => Taped::binary(self, o, v, [1.0, 1.0, 0.0, 0.0, 0.0]),
        }
    }
}
impl Sub for Taped {
    type Output = Taped;
    #[inline]
    fn sub(self, o: Taped) -> Taped {
        let v = self.v - o.v;
        match (self.i, o.i) {
            (i, NONE) => Taped { v, i },
            (NONE, _) => o.scaled(-1.0, v),
            _ => Taped::binary(self, o, v, [1.0, -1.0, 0.0, 0.0, 0.0]),
        }
    }
}
impl Mul for Taped {
    type Output = Taped;
    #[inline]
    fn mul(self, o: Taped) -> Taped {
        let v = self.v * o.v;
        match (self.i, o.i) {
            (NONE, _) => o.scaled(self.v, v),
            (_, NONE) => self.scaled(o.v, v),
            _ => Taped::binary(self, o, v, [o.v, self.v, 0.0, 1.0, 0.0]),
        }
    }
}
impl Div for Taped {
    type Output = Taped;
    #[inline]
    fn div(self, o: Taped) -> Taped {
        let v = self.v / o.v;
        let inv = 1.0 / o.v;
        match (self.i, o.i) {
            (_, NONE) => self.scaled(inv, v),
            // c / b: -c / b^2, 2 c / b^3.
            (NONE, _) => o.unary(v, -v * inv, 2.0 * v * inv * inv),
            _ => Taped::binary(self, o, v, [inv, -v * inv, 0.0, -inv * inv, 2.0 * v * inv * inv]),
        }
    }
}
impl Neg for Taped {
    type Output = Taped;
    #[inline]
    fn neg(self) -> Taped {
        self.scaled(-1.0, -self.v)
    }
}
impl Add<f64> for Taped {
    type Output = Taped;
    #[inline]
    fn add(self, o: f64) -> Taped {
        Taped { v: self.v + o, i: self.i }
    }
}
impl Sub<f64> for Taped {
    type Output = Taped;
    #[inline]
    fn sub(self, o: f64) -> Taped {
        Taped { v: self.v - o, i: self.i }
    }
}
impl Mul<f64> for Taped {
    type Output = Taped;
    #[inline]
    fn mul(self, o: f64) -> Taped {
        self.scaled(o, self.v * o)
    }
}
impl Div<f64> for Taped {
    type Output = Taped;
    #[inline]
    fn div(self, o: f64) -> Taped {
        self.scaled(1.0 / o, self.v / o)
    }
}
/// `a op= b` as `a = a op b`.
macro_rules! assign_ops {
    ($($trait:ident $method:ident $op:tt),*) => {
        $(impl $trait for Taped {
            #[inline]
            fn $method(&mut self, o: Taped) {
                *self = *self $op o;
            }
        })*
    };
}
assign_ops!(AddAssign add_assign +, SubAssign sub_assign -, MulAssign mul_assign *, DivAssign div_assign /);

impl Real for Taped {
    #[inline]
    fn cst(v: f64) -> Self {
        Taped { v, i: NONE }
    }
    #[inline]
    fn re(&self) -> f64 {
        self.v
    }
    fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.unary(s, c, -s)
    }
    fn cos(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.unary(c, -s, -c)
    }
    fn exp(self) -> Self {
        let e = self.v.exp();
        self.unary(e, e, e)
    }
    fn ln(self) -> Self {
        let r = 1.0 / self.v;
        self.unary(self.v.ln(), r, -r * r)
    }
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.unary(s, 0.5 / s, -0.25 / (s * self.v))
    }
    fn tanh(self) -> Self {
        let t = self.v.tanh();
        let d = 1.0 - t * t;
        self.unary(t, d, -2.0 * t * d)
    }
    fn atan(self) -> Self {
        let r = 1.0 / (1.0 + self.v * self.v);
        self.unary(self.v.atan(), r, -2.0 * self.v * r * r)
    }
    fn powi(self, n: i32) -> Self {
        if n == 0 {
            return Self::one();
        }
        let x = self.v;
        let nf = n as f64;
        let d2 = if n == 1 { 0.0 } else { nf * (nf - 1.0) * x.powi(n - 2) };
        self.unary(x.powi(n), nf * x.powi(n - 1), d2)
    }
    fn powf(self, p: f64) -> Self {
        let x = self.v;
        self.unary(x.powf(p), p * x.powf(p - 1.0), p * (p - 1.0) * x.powf(p - 2.0))
    }
    fn atan2(self, x: Self) -> Self {
        // atan2(y, x): d/dy = x / r2, d/dx = -y / r2; second partials from those.
        let (y, xv) = (self.v, x.v);
        let r2 = y * y + xv * xv;
        let v = y.atan2(xv);
        let (dy, dx) = (xv / r2, -y / r2);
        let (dyy, dxy, dxx) = (-2.0 * y * xv / (r2 * r2), (y * y - xv * xv) / (r2 * r2), 2.0 * y * xv / (r2 * r2));
        match (self.i, x.i) {
            (NONE, NONE) => Taped { v, i: NONE },
            (_, NONE) => self.unary(v, dy, dyy),
            (NONE, _) => x.unary(v, dx, dxx),
            _ => Taped::binary(self, x, v, [dy, dx, dyy, dxy, dxx]),
        }
    }
}

/// Work arrays of the sweeps, kept per thread between calls.
#[derive(Default)]
struct Sweeps {
    tangents: Vec<f64>,
    adjoint: Vec<f64>,
    adjoint_tangents: Vec<f64>,
    touched: Vec<bool>,
}

thread_local! {
    static SWEEPS: RefCell<Sweeps> = RefCell::new(Sweeps::default());
}

/// Record `f` at `x`: returns the outputs (their records) with the tape holding the operations.
fn record<F: VectorFn + ?Sized>(f: &F, x: &[f64], p: &[f64]) -> Vec<Taped> {
    TAPE.with(|t| {
        let mut t = t.borrow_mut();
        t.clear();
        t.extend(x.iter().map(|_| Record { a: NONE, b: NONE, da: 0.0, db: 0.0, daa: 0.0, dab: 0.0, dbb: 0.0 }));
    });
    let xt: Vec<Taped> = x.iter().enumerate().map(|(j, &v)| Taped { v, i: j as u32 }).collect();
    let mut out = vec![Taped::cst(0.0); f.n_out()];
    f.eval(&xt, p, &mut out);
    out
}

/// Forward sweep: row `k` of `tangents` (length `n` each) is record `k`'s derivative with
/// respect to the inputs.
fn forward(tape: &[Record], n: usize, tangents: &mut Vec<f64>) {
    tangents.resize(tape.len() * n, 0.0);
    for j in 0..n {
        let row = &mut tangents[j * n..(j + 1) * n];
        row.iter_mut().for_each(|v| *v = 0.0);
        row[j] = 1.0;
    }
    for (k, r) in tape.iter().enumerate().skip(n) {
        let (done, rest) = tangents.split_at_mut(k * n);
        let row = &mut rest[..n];
        let ta = &done[r.a as usize * n..(r.a as usize + 1) * n];
        if r.b == NONE {
            for (o, &a) in row.iter_mut().zip(ta) {
                *o = r.da * a;
            }
        } else {
            let tb = &done[r.b as usize * n..(r.b as usize + 1) * n];
            for ((o, &a), &b) in row.iter_mut().zip(ta).zip(tb) {
                *o = r.da * a + r.db * b;
            }
        }
    }
}

/// Record `f` at `x`, run the forward sweep, and hand the outputs, the tape and the sweeps'
/// arrays (tangents filled) to `body`.
fn recorded<F: VectorFn + ?Sized, R>(f: &F, x: &[f64], p: &[f64], body: impl FnOnce(&[Taped], &[Record], &mut Sweeps) -> R) -> R {
    assert!(!in_use(), "cadence_ad::tape: a function differentiated inside a recording (use crate::ad, which falls back to dual numbers)");
    /// Clears the flag however the recording ends (a panicking block included).
    struct Release;
    impl Drop for Release {
        fn drop(&mut self) {
            IN_USE.with(|u| u.set(false));
        }
    }
    IN_USE.with(|u| u.set(true));
    let _release = Release;
    let out = record(f, x, p);
    TAPE.with(|t| {
        SWEEPS.with(|s| {
            let tape = t.borrow();
            let s = &mut *s.borrow_mut();
            forward(&tape, x.len(), &mut s.tangents);
            body(&out, &tape, s)
        })
    })
}

/// Dense Jacobian, row-major `m x n`, from the tape.
pub fn jacobian<F: VectorFn + ?Sized>(f: &F, x: &[f64], p: &[f64], jac: &mut [f64]) {
    let n = x.len();
    recorded(f, x, p, |out, _, s| {
        for (i, o) in out.iter().enumerate() {
            let row = &mut jac[i * n..(i + 1) * n];
            if o.i == NONE {
                row.iter_mut().for_each(|v| *v = 0.0);
            } else {
                row.copy_from_slice(&s.tangents[o.i as usize * n..(o.i as usize + 1) * n]);
            }
        }
    });
}

/// Lower triangle of the Hessian of `sum_i w[i] f_i(x)`, packed as [`crate::ad::weighted_hessian`]
/// packs it, from the tape.
pub fn weighted_hessian<F: VectorFn + ?Sized>(f: &F, x: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
    let n = x.len();
    recorded(f, x, p, |out, tape, s| {
        let len = tape.len();
        s.adjoint.clear();
        s.adjoint.resize(len, 0.0);
        s.touched.clear();
        s.touched.resize(len, false);
        s.adjoint_tangents.resize(len * n, 0.0);
        let Sweeps { tangents, adjoint, adjoint_tangents, touched } = s;
        for (o, &wi) in out.iter().zip(w) {
            if o.i != NONE && wi != 0.0 {
                adjoint[o.i as usize] += wi;
                if !touched[o.i as usize] {
                    touched[o.i as usize] = true;
                    adjoint_tangents[o.i as usize * n..(o.i as usize + 1) * n].iter_mut().for_each(|v| *v = 0.0);
                }
            }
        }
        // Reverse: record k passes its adjoint `ak` and adjoint tangents `Ak` to its
        // operands: abar_a += da ak, Abar_a += da Ak + ak (daa T_a + dab T_b), and likewise b.
        for k in (n..len).rev() {
            if !touched[k] {
                continue;
            }
            let r = tape[k];
            let ak = adjoint[k];
            let (lower, upper) = adjoint_tangents.split_at_mut(k * n);
            let row_k = &upper[..n];
            for (operand, d, dself, dother, other) in [(r.a, r.da, r.daa, r.dab, r.b), (r.b, r.db, r.dbb, r.dab, r.a)] {
                if operand == NONE {
                    continue;
                }
                let o = operand as usize;
                adjoint[o] += d * ak;
                let target = &mut lower[o * n..(o + 1) * n];
                let t_self = &tangents[o * n..(o + 1) * n];
                if !touched[o] {
                    touched[o] = true;
                    target.iter_mut().for_each(|v| *v = 0.0);
                }
                let (cs, co) = (ak * dself, ak * dother);
                if other != NONE && co != 0.0 {
                    let t_other = &tangents[other as usize * n..(other as usize + 1) * n];
                    for (((v, &a), &ts), &to) in target.iter_mut().zip(row_k).zip(t_self).zip(t_other) {
                        *v += d * a + cs * ts + co * to;
                    }
                } else if cs != 0.0 {
                    for ((v, &a), &ts) in target.iter_mut().zip(row_k).zip(t_self) {
                        *v += d * a + cs * ts;
                    }
                } else {
                    for (v, &a) in target.iter_mut().zip(row_k) {
                        *v += d * a;
                    }
                }
            }
        }
        for r in 0..n {
            for c in 0..=r {
                hess[r * (r + 1) / 2 + c] = if touched[r] { adjoint_tangents[r * n + c] } else { 0.0 };
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ad;

    /// A function of many inputs touching every operation, with constants mixed in.
    struct Mixed;
    impl VectorFn for Mixed {
        fn n_in(&self) -> usize {
            9
        }
        fn n_out(&self) -> usize {
            3
        }
        fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
            let c = T::cst(0.7);
            let z = T::cst(0.0) * x[0] + T::cst(1.0) * x[1];
            out[0] = (x[0] * x[1]).sin() + x[2].exp() * x[3].powi(3) / (T::one() + x[4] * x[4]).sqrt() + x[5].atan2(x[6]) + (x[7] * 0.3).tanh() + x[8].powf(1.5) + z * c;
            out[1] = (x[0] / x[2]).cos() * x[3].ln() - c / x[4] + (x[5] - x[6]).atan() * x[7] + x[8].atan2(c) + c.atan2(x[1]) - x[3].abs();
            out[2] = -x[0] * 2.0 + x[1] / 3.0 - (x[2] - 1.0) * (x[4] + 2.0) + x[8] * x[8] * x[8];
        }
    }

    /// A function that differentiates another one of many inputs inside its own evaluation (a
    /// Newton solve in a block, say): the inner one takes the dual numbers and the outer
    /// recording stays whole.
    struct Nested;
    impl VectorFn for Nested {
        fn n_in(&self) -> usize {
            9
        }
        fn n_out(&self) -> usize {
            1
        }
        fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
            let mut jac = vec![0.0; 3 * 9];
            ad::jacobian(&Mixed, &[0.3, -0.4, 0.5, 1.7, -0.9, 0.35, -1.2, 0.8, 1.1], &[], &mut jac);
            out[0] = x.iter().zip(&jac).fold(T::zero(), |s, (v, c)| s + *v * *v * *c) + (x[0] * x[8]).sin();
        }
    }

    #[test]
    fn a_recording_survives_a_differentiation_inside_it() {
        let x = [0.1, 0.2, -0.3, 0.4, -0.5, 0.6, -0.7, 0.8, 0.9];
        let n = x.len();
        let (mut h_dual, mut h_tape) = (vec![0.0; n * (n + 1) / 2], vec![0.0; n * (n + 1) / 2]);
        ad::weighted_hessian_hyperdual(&Nested, &x, &[], &[1.0], &mut h_dual);
        ad::weighted_hessian(&Nested, &x, &[], &[1.0], &mut h_tape);
        for (a, b) in h_dual.iter().zip(&h_tape) {
            assert!((a - b).abs() <= 1e-13 * (1.0 + a.abs()), "{a} vs {b}");
        }
        assert!(!in_use());
    }

    /// The tape's Jacobian and Hessian equal the dual and hyper-dual ones to rounding.
    #[test]
    fn tape_matches_hyperdual() {
        let x = [0.3, -0.4, 0.5, 1.7, -0.9, 0.35, -1.2, 0.8, 1.1];
        let w = [1.3, -0.7, 0.4];
        let n = x.len();
        let (mut j_dual, mut j_tape) = (vec![0.0; 3 * n], vec![0.0; 3 * n]);
        ad::jacobian_dual(&Mixed, &x, &[], &mut j_dual);
        jacobian(&Mixed, &x, &[], &mut j_tape);
        let (mut h_dual, mut h_tape) = (vec![0.0; n * (n + 1) / 2], vec![0.0; n * (n + 1) / 2]);
        ad::weighted_hessian_hyperdual(&Mixed, &x, &[], &w, &mut h_dual);
        weighted_hessian(&Mixed, &x, &[], &w, &mut h_tape);
        for (a, b) in j_dual.iter().zip(&j_tape).chain(h_dual.iter().zip(&h_tape)) {
            assert!((a - b).abs() <= 1e-13 * (1.0 + a.abs()), "{a} vs {b}");
        }
        let nonzero = h_tape.iter().filter(|v| **v != 0.0).count();
        assert!(nonzero >= 15, "{nonzero} nonzero entries");
    }
}
