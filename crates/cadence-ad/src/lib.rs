//! Dual numbers and the scalar trait, below physics and the OCP: [`scalar::Real`] is what every
//! computation is generic over, and [`ad`] turns a function written once into exact Jacobians and
//! Hessians.

pub mod ad;
pub mod scalar;

pub use scalar::{Dual, HyperDual, Real};
