//! Optimal control problems (`problem`), their direct-collocation transcription
//! (`transcription`) into a sparse NLP assembled from small blocks with exact derivatives
//! (`assembly`, `block`), and the solve that ties them to a solver (`solve`).

pub mod assembly;
pub mod block;
pub mod blocks;
pub mod problem;
pub mod solve;
pub mod transcription;
pub mod trajectory;

pub use assembly::{Instance, SparseNlp, Target};
pub use block::Block;
pub use problem::*;
pub use trajectory::Trajectory;
pub use transcription::{transcribe, Scheme, Transcription};
pub use solve::{OcpSolution, ProblemSize};
