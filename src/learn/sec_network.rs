//! π_φ for a softmax-network π_θ (Section 6.4.1.4, Fig. 6.3): a network of π_θ's
//! architecture ("SEC Neural Network"), or a linear softmax on the activations of π_θ's last
//! hidden layer ("SEC Linear": only the last layer's weights change), fitted by gradient
//! descent on the batch it will weight.
//!
//! # Formula
//! φ = argmax_φ (1/m) Σ_j ln π_φ(A_j|S_j) (eq. 6.3), approached by `steps` full-batch Adam
//! steps on the mean negative log-likelihood, whose gradient is −(1/m) Σ_j ∂ ln π_φ(A_j|S_j)/∂φ,
//! starting from φ = θ (so π_φ moves from π_θ toward the batch's empirical frequencies π_𝒯).
//! For SEC Linear the steps change only the parameters of the output layer: π_φ(a|s) =
//! softmax(W h_θ(s) + b)_a with h_θ(s) π_θ's last hidden layer.
//!
//! What the text leaves open, chosen here: the start (θ), the optimiser (Adam), its step
//! size and the number of steps ([`NetworkFit::default`]): with every state seen once in a
//! continuous space, the maximum-likelihood π_φ would put probability 1 on every observed
//! action, so a short fit from θ is what keeps π_φ between π_θ and π_𝒯.

use super::adam::Adam;
use super::batch::Batch;
use crate::error::{Error, Result};
use crate::policies::Policy;
use crate::policy::PolicySpec;

/// How π_φ is fitted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NetworkFit {
    /// Full-batch Adam steps.
    pub steps: usize,
    /// Adam's step size.
    pub learning_rate: f64,
}

impl Default for NetworkFit {
    /// 25 steps of Adam at 0.01 (chosen).
    fn default() -> Self {
        NetworkFit {
            steps: 25,
            learning_rate: 0.01,
        }
    }
}

/// π_φ fitted on `batch` from π_θ = `policy`, all of its parameters or (`last_layer_only`)
/// those of its output layer.
///
/// # Errors
/// A usage error when π_θ is not a softmax network or the batch is empty.
pub fn fit_network(
    policy: &dyn Policy,
    batch: &Batch,
    fit: &NetworkFit,
    last_layer_only: bool,
) -> Result<Box<dyn Policy>> {
    let spec = policy.to_spec();
    let PolicySpec::SoftmaxMlp { layers, .. } = &spec else {
        return Err(Error::usage(format!(
            "a network π_φ needs a softmax_mlp π_θ, not {}",
            spec.kind()
        )));
    };
    if batch.is_empty() {
        return Err(Error::usage("a network π_φ needs a batch with steps"));
    }
    let mut phi = spec.to_policy().map_err(Error::Internal)?;
    let n = phi.num_params();
    let first = if last_layer_only {
        let last = layers
            .last()
            .map_or(0, |l| l.bias.len() * (l.weights[0].len() + 1));
        n - last
    } else {
        0
    };
    let mut adam = Adam::new(n - first, fit.learning_rate);
    let (mut grad, mut step) = (vec![0.0; n], vec![0.0; n]);
    let mut params = phi.params();
    let m = batch.len() as f64;
    for _ in 0..fit.steps {
        grad.fill(0.0);
        for (s, a) in batch.pairs() {
            phi.grad_log_prob(s, a, &mut step);
            grad.iter_mut().zip(&step).for_each(|(g, d)| *g -= d / m);
        }
        adam.step(&mut params[first..], &grad[first..]);
        phi.set_params(&params);
    }
    Ok(phi)
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::domains::env::{EnvRng, Point};
    use crate::learn::rollout::Episode;
    use crate::policies::mlp::{Activation, Mlp};
    use crate::policies::softmax_mlp::SoftmaxMlpPolicy;

    fn policy() -> SoftmaxMlpPolicy {
        let net = Mlp::glorot(
            &[2, 4, 4, 2],
            Activation::Tanh,
            &mut EnvRng::seed_from_u64(3),
        );
        SoftmaxMlpPolicy::new(net.unwrap()).unwrap()
    }

    /// One state, action 1 every time.
    fn batch() -> Batch {
        let s = Point::Vector(vec![0.3, -0.2]);
        let e = Episode {
            observations: vec![s; 8],
            actions: vec![Point::Discrete(1); 8],
            rewards: vec![1.0; 8],
            terminal: false,
        };
        Batch::new(vec![e], 1.0).unwrap()
    }

    #[test]
    fn the_fit_moves_toward_the_observed_actions() {
        let theta = policy();
        let s = Point::Vector(vec![0.3, -0.2]);
        let before = theta.prob(&s, &Point::Discrete(1));
        let fit = NetworkFit::default();
        for last in [false, true] {
            let phi = fit_network(&theta, &batch(), &fit, last).unwrap();
            let after = phi.prob(&s, &Point::Discrete(1));
            assert!(after > before + 0.05, "{before} → {after}");
            let (p, q) = (theta.params(), phi.params());
            let changed = p.iter().zip(&q).position(|(a, b)| a != b).unwrap();
            if last {
                // Only the output layer's 4 · 2 + 2 parameters move.
                assert_eq!(changed, p.len() - 10);
            } else {
                assert_eq!(changed, 0);
            }
        }
        let none = NetworkFit { steps: 0, ..fit };
        assert_eq!(
            fit_network(&theta, &batch(), &none, false)
                .unwrap()
                .params(),
            theta.params()
        );
    }
}
