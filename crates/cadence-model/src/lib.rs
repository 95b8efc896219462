//! Cadence's physics: multibody dynamics, muscle-tendon units and loads, written once and generic
//! over the scalar type ([`scalar::Real`]) so that every derivative the optimiser sees is exact.

pub mod activation;
pub mod constraint;
pub mod crank;
pub mod evaluate;
pub mod expression;
pub mod force;
pub mod function;
pub mod integrate;
pub mod metabolics;
pub mod model;
pub mod multibody;
pub mod muscle;
pub mod path;
pub mod path_function;
pub mod spatial;
pub mod workspace;
pub mod wrap;

pub use cadence_ad::{ad, scalar};
pub use cadence_ad::{Dual, HyperDual, Real};
