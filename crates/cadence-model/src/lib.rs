//! Cadence's physics: multibody dynamics, muscle-tendon units and loads, written once and generic
//! over the scalar type ([`scalar::Real`]) so that every derivative the optimiser sees is exact.

pub mod ad;
pub mod function;
pub mod multibody;
pub mod scalar;
pub mod spatial;

pub use scalar::{Dual, HyperDual, Real};
