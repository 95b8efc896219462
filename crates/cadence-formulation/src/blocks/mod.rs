//! The physics blocks: each one piece of the model's dynamics as a [`VectorFn`] of a few
//! variables, so the problem's derivatives stay sparse and exact.
//!
//! [`VectorFn`]: cadence_model::ad::VectorFn

pub mod activation;
pub mod constraint;
pub mod forward_dynamics;
pub mod inverse_dynamics;
pub mod muscle;
pub mod passive;

use cadence_model::Real;

/// Full-length vector with `vals` at `idx` and zero elsewhere.
pub(crate) fn scatter<T: Real>(n: usize, idx: &[usize], vals: &[T]) -> Vec<T> {
    let mut v = vec![T::zero(); n];
    for (&i, &x) in idx.iter().zip(vals) {
        v[i] = x;
    }
    v
}
