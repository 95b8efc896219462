//! Dual numbers and the scalar trait, below physics and the OCP: [`scalar::Real`] is what every
//! computation is generic over, and [`ad`] turns a function written once into exact Jacobians and
//! Hessians (with dual numbers, or from a recorded [`tape`] for functions of many inputs).

pub mod ad;
pub mod scalar;
pub mod tape;

pub use scalar::{Dual, HyperDual, Real};
