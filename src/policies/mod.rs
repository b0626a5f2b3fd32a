//! Policies as library types: π(a|s) (a probability, or a density for real actions), sampling,
//! log π and its gradient with respect to the parameters θ (the learners need it), and the
//! policy file each one reads and writes (`schemas/policy.schema.json`).
//!
//! - [`tabular`]: a fixed table π(a|s), no parameters.
//! - [`softmax`]: tabular softmax, π(a|s) ∝ exp(θ_sa / τ) (Appendix F.1.1).
//! - [`linear_softmax`]: π(a|s) ∝ exp(θ_a·φ(s) / τ) over the [`features`] φ of an observation.
//! - [`gaussian`]: A ~ N(W φ(s), diag σ²), σ state-independent (learned or fixed).
//! - [`gaussian_mlp`]: A ~ N(μ_θ(s), diag σ²) with μ_θ an [`mlp`] (tanh hidden layers).
//! - [`linear_walk`]: A ~ N(π(x, y, t), diag σ²) around the linear walk policy of
//!   Section 7.4.1.3 (`nao-walk-linear`).
//! - [`softmax_mlp`]: π(a|s) = softmax(net_θ(s))_a with net_θ an [`mlp`].
//!
//! [`crate::policy::PolicySpec::to_policy`] turns any policy file into a `Box<dyn Policy>`.
//!
//! Shapes: for the parameterised kinds, an observation the policy cannot read (a vector of the
//! wrong length, a vector for one-hot features, a discrete id for a network of input size > 1)
//! gives π = NaN, so it cannot pass for a weight, and so does a vector action of the wrong
//! length; a discrete action outside 0..|A| has probability 0 (the tabular kinds return 0 for
//! anything outside their table). [`Policy::check_spaces`] catches all of these before any data
//! is generated.

pub mod controller;
pub mod features;
pub mod gaussian;
pub mod gaussian_mlp;
pub mod linear_softmax;
pub mod linear_walk;
pub mod mlp;
mod scratch;
pub mod softmax;
pub mod softmax_mlp;
pub mod tabular;
#[cfg(test)]
pub(crate) mod test_support;
pub mod walk_engine;

use crate::domains::env::{EnvRng, Point, Space};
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
    /// π(a_i|s_i) for `rows` real observations and actions, row-major (`observations.len() /
    /// rows` and `actions.len() / rows` numbers a row), appended to `out`: what
    /// [`Policy::prob`] gives row by row, which is what this provided method does. A network
    /// policy evaluates its layers for many rows at once (the same numbers up to rounding).
    fn prob_rows(&self, rows: usize, observations: &[f64], actions: &[f64], out: &mut Vec<f64>) {
        if rows == 0 {
            return;
        }
        let (ds, da) = (observations.len() / rows, actions.len() / rows);
        let (mut s, mut a) = (Point::Vector(vec![0.0; ds]), Point::Vector(vec![0.0; da]));
        out.extend((0..rows).map(|i| {
            s.vector_mut(ds)
                .copy_from_slice(&observations[i * ds..(i + 1) * ds]);
            a.vector_mut(da)
                .copy_from_slice(&actions[i * da..(i + 1) * da]);
            self.prob(&s, &a)
        }));
    }
    /// Draws A ~ π(·|s) into `out`.
    fn sample(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point);
    /// Draws A ~ π(·|s) into `out` and returns π(A|s), the same number [`Policy::prob`] gives,
    /// with the same draws as [`Policy::sample`]; policies whose π needs a network's output
    /// compute it once instead of twice.
    fn sample_with_prob(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point) -> f64 {
        self.sample(observation, rng, out);
        self.prob(observation, out)
    }
    /// A sampler of this policy that also gives `other`'s probability of each action it draws:
    /// each call draws A ~ π(·|s) into its `out` and returns (π(A|s), `other`(A|s)), the numbers
    /// of [`Policy::sample_with_prob`] (with its draws) and of `other`'s [`Policy::prob`].
    /// Made once per run of episodes, so that a pair sharing its mean (π_b a wider copy of π_e,
    /// as in the continuous domains' default pairs) can compute the mean once per step.
    fn paired_sampler<'a>(&'a self, other: &'a dyn Policy) -> PairedSampler<'a> {
        separate_sampler(self, other)
    }
    /// The policy file.
    fn to_spec(&self) -> PolicySpec;
    /// Whether the policy reads observations of `observation` and acts in `action`.
    ///
    /// # Errors
    /// A description of the first mismatch (the provided method accepts everything).
    fn check_spaces(&self, observation: &Space, action: &Space) -> Result<(), String> {
        let _ = (observation, action);
        Ok(())
    }
}

/// A sampler of [`Policy::paired_sampler`]: `(observation, rng, out)` → (π(A|s), π'(A|s)).
pub type PairedSampler<'a> = Box<dyn FnMut(&Point, &mut EnvRng, &mut Point) -> (f64, f64) + 'a>;

/// The sampler of [`Policy::paired_sampler`] that asks each policy separately.
pub(crate) fn separate_sampler<'a, P: Policy + ?Sized>(
    policy: &'a P,
    other: &'a dyn Policy,
) -> PairedSampler<'a> {
    Box::new(move |observation, rng, out| {
        let p = policy.sample_with_prob(observation, rng, out);
        (p, other.prob(observation, out))
    })
}

/// Whether a tabular policy of `num_states` × `num_actions` fits discrete spaces.
pub(crate) fn check_tabular_spaces(
    num_states: usize,
    num_actions: usize,
    observation: &Space,
    action: &Space,
) -> Result<(), String> {
    match observation {
        Space::Discrete { n } if *n <= num_states => {}
        other => {
            return Err(format!(
                "the policy covers {num_states} discrete states, the observation space is {other:?}"
            ));
        }
    }
    match action {
        Space::Discrete { n } if *n == num_actions => Ok(()),
        other => Err(format!(
            "the policy chooses among {num_actions} discrete actions, the action space is {other:?}"
        )),
    }
}
