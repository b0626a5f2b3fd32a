//! Softmax over discrete actions with logits from a neural network of the observation: the
//! Cart Pole policy of Section 6.4.1.4 ("a two layer neural network with 32 hidden units in
//! each layer … the parameters of a softmax distribution over the two actions").
//!
//! # Formula
//! With z = net_θ(s) ∈ ℝ^|A| an [`Mlp`] of the observation vector s:
//! π(a|s) = exp(z_a) / Σ_b exp(z_b), and ∂ ln π(a|s) / ∂θ is the backpropagation of
//! g = e_a − π(·|s) (∂ ln π(a|s) / ∂z_b = 1[b = a] − π(b|s)) through the network.
//!
//! # Example
//! ```
//! use ripe::domains::env::Point;
//! use ripe::policies::Policy;
//! use ripe::policies::mlp::{Activation, Mlp};
//! use ripe::policies::softmax_mlp::SoftmaxMlpPolicy;
//!
//! // No hidden layer: z = (0, s) at s = ln 3 gives π = (1, 3) / 4.
//! let net = Mlp::new(&[1, 2], Activation::Tanh, vec![0.0, 1.0, 0.0, 0.0])?;
//! let p = SoftmaxMlpPolicy::new(net)?;
//! let s = Point::Vector(vec![3f64.ln()]);
//! assert!((p.prob(&s, &Point::Discrete(1)) - 0.75).abs() < 1e-15);
//! # Ok::<(), String>(())
//! ```

use rand::RngExt;

use super::Policy;
use super::mlp::Mlp;
use super::scratch::with_scratch;
use crate::domains::env::{EnvRng, Point, Space};
use crate::domains::sample::draw;
use crate::policy::PolicySpec;

/// π(·|s) = softmax(net(s)).
#[derive(Debug, Clone, PartialEq)]
pub struct SoftmaxMlpPolicy {
    net: Mlp,
}

impl SoftmaxMlpPolicy {
    /// The policy of logit network `net` (one output per action).
    ///
    /// # Errors
    /// A description of a network with fewer than two outputs.
    pub fn new(net: Mlp) -> Result<Self, String> {
        if net.output_dim() < 2 {
            return Err(format!(
                "a softmax network needs at least 2 outputs (actions), this one has {}",
                net.output_dim()
            ));
        }
        Ok(SoftmaxMlpPolicy { net })
    }

    /// The logit network.
    pub fn net(&self) -> &Mlp {
        &self.net
    }

    /// |A|.
    pub fn num_actions(&self) -> usize {
        self.net.output_dim()
    }

    /// Runs `f` on the forward pass's activations and π(·|s), or returns `None` when the
    /// observation is not a vector of the network's input size.
    fn with_probs<R>(&self, observation: &Point, f: impl FnOnce(&[f64], &[f64]) -> R) -> Option<R> {
        let x = observation
            .as_vector()
            .filter(|v| v.len() == self.net.input_dim())?;
        let (na, k) = (self.net.activations_len(), self.num_actions());
        Some(with_scratch(na + k, |buf| {
            let (acts, probs) = buf.split_at_mut(na);
            probs.copy_from_slice(self.net.forward_into(x, acts));
            let max = probs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let mut sum = 0.0;
            for p in probs.iter_mut() {
                *p = (*p - max).exp();
                sum += *p;
            }
            probs.iter_mut().for_each(|p| *p /= sum);
            f(acts, probs)
        }))
    }

    fn action(&self, action: &Point) -> Option<usize> {
        action.as_discrete().filter(|&a| a < self.num_actions())
    }
}

impl Policy for SoftmaxMlpPolicy {
    fn num_params(&self) -> usize {
        self.net.params().len()
    }

    fn params(&self) -> Vec<f64> {
        self.net.params().to_vec()
    }

    fn set_params(&mut self, params: &[f64]) {
        self.net.set_params(params);
    }

    fn prob(&self, observation: &Point, action: &Point) -> f64 {
        let Some(a) = self.action(action) else {
            return 0.0;
        };
        self.with_probs(observation, |_, probs| probs[a])
            .unwrap_or(f64::NAN)
    }

    fn grad_log_prob(&self, observation: &Point, action: &Point, grad: &mut [f64]) {
        let Some(a) = self.action(action) else {
            grad.fill(f64::NAN);
            return;
        };
        let done = self.with_probs(observation, |acts, probs| {
            let mut g_out: Vec<f64> = probs.iter().map(|p| -p).collect();
            g_out[a] += 1.0;
            let mut deltas = vec![0.0; self.net.deltas_len()];
            self.net.backward(acts, &g_out, grad, &mut deltas);
        });
        if done.is_none() {
            grad.fill(f64::NAN);
        }
    }

    fn sample(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point) {
        let u = rng.random::<f64>();
        *out = Point::Discrete(
            self.with_probs(observation, |_, probs| draw(probs, u))
                .unwrap_or(0),
        );
    }

    fn to_spec(&self) -> PolicySpec {
        PolicySpec::SoftmaxMlp {
            observation_dim: self.net.input_dim(),
            hidden: self.net.hidden().to_vec(),
            activation: self.net.activation(),
            layers: self.net.to_layers(),
        }
    }

    fn check_spaces(&self, observation: &Space, action: &Space) -> Result<(), String> {
        match observation {
            Space::Box { low, .. } if low.len() == self.net.input_dim() => {}
            other => {
                return Err(format!(
                    "the network reads observation vectors of length {}, the space is {other:?}",
                    self.net.input_dim()
                ));
            }
        }
        match action {
            Space::Discrete { n } if *n == self.num_actions() => Ok(()),
            other => Err(format!(
                "the network chooses among {} discrete actions, the space is {other:?}",
                self.num_actions()
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::policies::mlp::Activation;
    use crate::policies::test_support::{assert_gradient_matches, random_vec};

    #[test]
    fn gradient_matches_finite_differences() {
        let mut rng = EnvRng::seed_from_u64(41);
        for sizes in [vec![3, 2], vec![4, 8, 8, 2], vec![2, 5, 3]] {
            let net = Mlp::glorot(&sizes, Activation::Tanh, &mut rng).unwrap();
            let mut p = SoftmaxMlpPolicy::new(net).unwrap();
            let theta = random_vec(&mut rng, p.num_params(), 0.7);
            p.set_params(&theta);
            for a in 0..*sizes.last().unwrap() {
                let s = Point::Vector(random_vec(&mut rng, sizes[0], 1.0));
                assert_gradient_matches(&mut p, &s, &Point::Discrete(a), 1e-8);
            }
        }
    }

    #[test]
    fn probabilities_sum_to_one_and_bad_inputs_are_flagged() {
        let net = Mlp::glorot(&[4, 6, 3], Activation::Tanh, &mut EnvRng::seed_from_u64(2)).unwrap();
        let p = SoftmaxMlpPolicy::new(net).unwrap();
        let s = Point::Vector(vec![0.1, -0.5, 2.0, 0.3]);
        let total: f64 = (0..3).map(|a| p.prob(&s, &Point::Discrete(a))).sum();
        assert!((total - 1.0).abs() < 1e-14);
        assert_eq!(p.prob(&s, &Point::Discrete(3)), 0.0);
        assert!(
            p.prob(&Point::Vector(vec![0.0]), &Point::Discrete(0))
                .is_nan()
        );
        assert!(
            p.check_spaces(&Space::unbounded(4), &Space::Discrete { n: 3 })
                .is_ok()
        );
        assert!(
            p.check_spaces(&Space::unbounded(4), &Space::Discrete { n: 2 })
                .is_err()
        );
        let one = Mlp::glorot(&[4, 1], Activation::Tanh, &mut EnvRng::seed_from_u64(2)).unwrap();
        assert!(SoftmaxMlpPolicy::new(one).is_err());
        let back = p.to_spec().to_policy().unwrap();
        assert_eq!(
            back.prob(&s, &Point::Discrete(1)),
            p.prob(&s, &Point::Discrete(1))
        );
    }
}
