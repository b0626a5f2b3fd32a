//! Models of the environment and their value functions.

pub mod counts;
pub mod tabular;

pub use tabular::{LastStep, ModelValues, TabularCounts};
