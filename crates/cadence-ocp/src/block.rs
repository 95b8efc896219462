//! Blocks: the small functions an NLP is assembled from.
//!
//! A block is a function of a few declared variables (one muscle's activation dynamics, one
//! leg's inverse dynamics, one cost integrand at one node). Its dense derivatives are exact and
//! cheap because it is small; the assembler scatters them into the sparse whole.

use cadence_ad::ad::{self, VectorFn};

/// Object-safe view of a [`VectorFn`], so that blocks of different types share one list.
pub trait Block: Send + Sync {
    fn n_in(&self) -> usize;
    fn n_out(&self) -> usize;
    fn values(&self, x: &[f64], p: &[f64], out: &mut [f64]);
    /// Row-major `n_out x n_in`.
    fn jacobian(&self, x: &[f64], p: &[f64], jac: &mut [f64]);
    /// Packed lower triangle of the Hessian of `w . f(x)`.
    fn hessian(&self, x: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]);
    fn is_linear(&self) -> bool;
    /// [`Block::jacobian`] and [`Block::hessian`] with dual numbers whatever the number of
    /// inputs: the reference the tape's derivatives are checked against.
    fn jacobian_dual(&self, x: &[f64], p: &[f64], jac: &mut [f64]);
    fn hessian_dual(&self, x: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]);
}

impl<F: VectorFn> Block for F {
    fn n_in(&self) -> usize {
        VectorFn::n_in(self)
    }
    fn n_out(&self) -> usize {
        VectorFn::n_out(self)
    }
    fn values(&self, x: &[f64], p: &[f64], out: &mut [f64]) {
        ad::values(self, x, p, out)
    }
    fn jacobian(&self, x: &[f64], p: &[f64], jac: &mut [f64]) {
        ad::jacobian(self, x, p, jac)
    }
    fn hessian(&self, x: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
        if VectorFn::is_linear(self) {
            hess.iter_mut().for_each(|h| *h = 0.0);
        } else {
            ad::weighted_hessian(self, x, p, w, hess)
        }
    }
    fn is_linear(&self) -> bool {
        VectorFn::is_linear(self)
    }
    fn jacobian_dual(&self, x: &[f64], p: &[f64], jac: &mut [f64]) {
        ad::jacobian_dual(self, x, p, jac)
    }
    fn hessian_dual(&self, x: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
        ad::weighted_hessian_hyperdual(self, x, p, w, hess)
    }
}
