//! Models of the environment and their value functions.

pub mod counts;
pub mod model_error;
pub mod options;
pub mod regression;
pub mod rollout;
pub mod tabular;

pub use options::{ModelClass, ModelOptions};
pub use regression::{Basis, RegressionModel, RegressionSums, RewardKind};
pub use rollout::Simulator;
pub use tabular::{LastStep, ModelValues, TabularCounts};
