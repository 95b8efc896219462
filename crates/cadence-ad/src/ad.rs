//! Exact derivatives of small vector functions written once, generic over [`Real`].
//!
//! A function implements [`VectorFn`]; [`jacobian`] and [`weighted_hessian`] give its dense
//! Jacobian and the Hessian of `sum_i w_i f_i(x)` (the block's share of the Lagrangian); the
//! transcription assembles the sparse whole from them. A function of a few inputs is
//! differentiated with dual numbers (one [`Dual`] direction per input, two [`HyperDual`]
//! directions per input pair); one of [`tape::TAPE_MIN_INPUTS`] or more from a recorded tape
//! ([`tape`]: one evaluation, then sweeps that cost O(n) per operation).

use crate::scalar::{Dual, HyperDual, Real};
use crate::tape;

/// A function `R^n -> R^m`, generic over the scalar.
pub trait VectorFn: Send + Sync {
    fn n_in(&self) -> usize;
    fn n_out(&self) -> usize;
    /// Evaluate at `x`; `p` are constant per-instance data (node time, reference values).
    /// `out` arrives zeroed.
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]);
    /// True when every output is linear in `x` (its Hessian is zero and is skipped).
    fn is_linear(&self) -> bool {
        false
    }
    /// True when `d2 f / dx_r dx_c` is zero for every output and every `x` (`r >= c`), for
    /// example between two inputs the function is linear in; those passes are skipped.
    fn zero_second_derivative(&self, _r: usize, _c: usize) -> bool {
        false
    }
}

/// Values at `x`.
pub fn values<F: VectorFn + ?Sized>(f: &F, x: &[f64], p: &[f64], out: &mut [f64]) {
    out.iter_mut().for_each(|v| *v = 0.0);
    f.eval(x, p, out);
}

/// Dense Jacobian, row-major `m x n`, written to `jac`.
pub fn jacobian<F: VectorFn + ?Sized>(f: &F, x: &[f64], p: &[f64], jac: &mut [f64]) {
    if f.n_in() >= tape::TAPE_MIN_INPUTS && !tape::in_use() {
        tape::jacobian(f, x, p, jac)
    } else {
        jacobian_dual(f, x, p, jac)
    }
}

/// [`jacobian`] with one dual-number pass per input.
pub fn jacobian_dual<F: VectorFn + ?Sized>(f: &F, x: &[f64], p: &[f64], jac: &mut [f64]) {
    let (n, m) = (f.n_in(), f.n_out());
    let mut xd: Vec<Dual<f64>> = x.iter().map(|&v| Dual::new(v, 0.0)).collect();
    let mut out = vec![Dual::<f64>::cst(0.0); m];
    for j in 0..n {
        xd[j].du = 1.0;
        out.iter_mut().for_each(|v| *v = Dual::cst(0.0));
        f.eval(&xd, p, &mut out);
        for i in 0..m {
            jac[i * n + j] = out[i].du;
        }
        xd[j].du = 0.0;
    }
}

/// Lower triangle (row >= col) of the Hessian of `sum_i w[i] f_i(x)`, packed row by row:
/// entry (r, c) at `r * (r + 1) / 2 + c`.
pub fn weighted_hessian<F: VectorFn + ?Sized>(f: &F, x: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
    if f.n_in() >= tape::TAPE_MIN_INPUTS && !tape::in_use() {
        tape::weighted_hessian(f, x, p, w, hess)
    } else {
        weighted_hessian_hyperdual(f, x, p, w, hess)
    }
}

/// [`weighted_hessian`] with one hyper-dual pass per input pair (skipping the pairs
/// [`VectorFn::zero_second_derivative`] names).
pub fn weighted_hessian_hyperdual<F: VectorFn + ?Sized>(f: &F, x: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
    let (n, m) = (f.n_in(), f.n_out());
    let mut xh: Vec<HyperDual> = x.iter().map(|&v| HyperDual::seed(v, 0.0, 0.0)).collect();
    let mut out = vec![HyperDual::cst(0.0); m];
    for r in 0..n {
        for c in 0..=r {
            if f.zero_second_derivative(r, c) {
                hess[r * (r + 1) / 2 + c] = 0.0;
                continue;
            }
            xh[r].du.re = 1.0; // direction 1 on input r
            xh[c].re.du = 1.0; // direction 2 on input c
            out.iter_mut().for_each(|v| *v = HyperDual::cst(0.0));
            f.eval(&xh, p, &mut out);
            let mut s = 0.0;
            for i in 0..m {
                s += w[i] * out[i].d12();
            }
            hess[r * (r + 1) / 2 + c] = s;
            xh[r].du.re = 0.0;
            xh[c].re.du = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Rosen;
    impl VectorFn for Rosen {
        fn n_in(&self) -> usize {
            2
        }
        fn n_out(&self) -> usize {
            2
        }
        fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
            out[0] = (T::one() - x[0]).powi(2) + (x[1] - x[0] * x[0]).powi(2) * 100.0;
            out[1] = x[0].sin() * x[1];
        }
    }

    #[test]
    fn rosenbrock_derivatives_are_exact() {
        let x = [0.3, -0.4];
        let mut j = [0.0; 4];
        jacobian(&Rosen, &x, &[], &mut j);
        let (a, b) = (x[0], x[1]);
        assert!((j[0] - (-2.0 * (1.0 - a) - 400.0 * a * (b - a * a))).abs() < 1e-12);
        assert!((j[1] - 200.0 * (b - a * a)).abs() < 1e-12);
        assert!((j[2] - a.cos() * b).abs() < 1e-12);
        let mut h = [0.0; 3];
        weighted_hessian(&Rosen, &x, &[], &[1.0, 2.0], &mut h);
        assert!((h[0] - (2.0 - 400.0 * (b - a * a) + 800.0 * a * a - 2.0 * a.sin() * b)).abs() < 1e-10);
        assert!((h[1] - (-400.0 * a + 2.0 * a.cos())).abs() < 1e-10);
        assert!((h[2] - 200.0).abs() < 1e-10);
    }
}
