//! Task builders: the built-in bicycle-rider model, the model-to-problem formulation, and the
//! cycling task with its goals and initial guess.

pub mod bike_rider;
pub mod cycling;
pub mod formulation;
pub mod osim_pedaling;
pub mod tracking;
