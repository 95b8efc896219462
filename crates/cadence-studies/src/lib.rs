//! Studies: where the model comes from ([`source`]: the built-in bicycle rider or an OpenSim
//! file), what to solve ([`cycling`], built from [`goals`] on a [`formulation`] of the model),
//! and the study file with its runner and sweeps ([`study`]).

pub mod bike_fit;
pub mod bike_rider;
pub mod cycling;
pub use cadence_formulation as formulation;
pub mod goals;
pub mod gait;
pub mod inverse;
pub mod knee_cuff;
pub mod model_additions;
pub mod rider_pose;
pub mod source;
pub mod study;
