//! The NLP interface and its solver backends.
pub mod problem;
pub use problem::{EvalResult, Nlp, Sparsity};
