//! General-purpose blocks: identity rates, linear maps, effort integrands.

use cadence_ad::ad::VectorFn;
use cadence_ad::Real;

/// `out = x` (for example `d q / dt = qdot`).
pub struct Identity(pub usize);

impl VectorFn for Identity {
    fn n_in(&self) -> usize {
        self.0
    }
    fn n_out(&self) -> usize {
        self.0
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        out.copy_from_slice(x);
    }
    fn is_linear(&self) -> bool {
        true
    }
}

/// `out[i] = coef[i] * x[i]`.
pub struct Scale(pub Vec<f64>);

impl VectorFn for Scale {
    fn n_in(&self) -> usize {
        self.0.len()
    }
    fn n_out(&self) -> usize {
        self.0.len()
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        for i in 0..self.0.len() {
            out[i] = x[i] * self.0[i];
        }
    }
    fn is_linear(&self) -> bool {
        true
    }
}

/// `out = sum |x_i|^p` over `n` inputs: the effort integrand. For `p` in (1, 2) its second
/// derivative is unbounded at zero; use `p >= 2` with an interior-point solver.
pub struct PowerSum {
    pub n: usize,
    pub exponent: f64,
}

impl VectorFn for PowerSum {
    fn n_in(&self) -> usize {
        self.n
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let mut s = T::zero();
        for &v in x {
            s += if self.exponent == 2.0 { v * v } else { v.abs().powf(self.exponent) };
        }
        out[0] = s;
    }
}
