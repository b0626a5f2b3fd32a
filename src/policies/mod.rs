//! Policies as library types: π(a|s) (a probability, or a density for real actions), sampling,
//! log π and its gradient with respect to the parameters θ (the learners need it), and the
//! policy file each one reads and writes (`schemas/policy.schema.json`).
//!
//! - [`tabular`]: a fixed table π(a|s), no parameters.
//! - [`softmax`]: tabular softmax, π(a|s) ∝ exp(θ_sa / τ) (Appendix F.1.1).

pub mod softmax;
pub mod tabular;

use crate::domains::env::{EnvRng, Point};
use crate::policy::PolicySpec;

/// A stochastic policy with parameters θ.
pub trait Policy: Send + Sync {
    /// Number of parameters.
    fn num_params(&self) -> usize;
    /// θ, flattened.
    fn params(&self) -> Vec<f64>;
    /// Replaces θ (`params.len() == num_params()`).
    fn set_params(&mut self, params: &[f64]);
    /// π(a|s): a probability for a discrete action, a density for a real one.
    fn prob(&self, observation: &Point, action: &Point) -> f64;
    /// ln π(a|s).
    fn log_prob(&self, observation: &Point, action: &Point) -> f64 {
        self.prob(observation, action).ln()
    }
    /// ∂ ln π(a|s) / ∂θ, written into `grad` (`grad.len() == num_params()`).
    fn grad_log_prob(&self, observation: &Point, action: &Point, grad: &mut [f64]);
    /// Draws A ~ π(·|s) into `out`.
    fn sample(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point);
    /// The policy file.
    fn to_spec(&self) -> PolicySpec;
}
