//! Gaussian policy whose mean is a neural network of the observation, with a state-independent
//! diagonal standard deviation (the Cart Pole Swing Up, Acrobot, Hopper and HalfCheetah policies
//! of Sections 4.5 and 5.5.2.4, Appendices A and D: two hidden layers of 32 or 64 tanh units).
//!
//! # Formula
//! A ~ N(μ_θ(s), diag(σ²)) with μ_θ = an [`Mlp`] of the observation vector s and σ_j = exp(λ_j):
//! ln π(a|s) = Σ_j [ −(a_j − μ_j(s))² / (2σ_j²) − λ_j − ½ ln 2π ];
//! ∂ ln π / ∂θ_net is the backpropagation of g = (a − μ(s)) / σ² through the network, and
//! ∂ ln π / ∂λ_j = (a_j − μ_j(s))² / σ_j² − 1.
//! θ = (network parameters in [`Mlp`]'s layout, λ) when the standard deviation is learned, the
//! network parameters alone when it is fixed (`learn_std = false`).
//!
//! # Example
//! ```
//! use rand::SeedableRng;
//! use ripe::domains::env::{EnvRng, Point};
//! use ripe::policies::Policy;
//! use ripe::policies::gaussian_mlp::GaussianMlpPolicy;
//! use ripe::policies::mlp::{Activation, Mlp};
//!
//! // 4-D observations, 2 × 32 tanh units, 1-D actions with σ = 1.
//! let mut rng = EnvRng::seed_from_u64(0);
//! let net = Mlp::glorot(&[4, 32, 32, 1], Activation::Tanh, &mut rng)?;
//! let p = GaussianMlpPolicy::new(net, &[0.0], true)?;
//! assert_eq!(p.num_params(), (4 * 32 + 32) + (32 * 32 + 32) + (32 + 1) + 1);
//! let s = Point::Vector(vec![0.1, -0.2, 0.3, 0.0]);
//! let mut a = Point::Vector(vec![0.0]);
//! p.sample(&s, &mut rng, &mut a);
//! assert!(p.prob(&s, &a) > 0.0);
//! # Ok::<(), String>(())
//! ```

use super::gaussian::{DiagNormal, check_box, same_bits, sample_gaussian, shared_mean_sampler};
use super::mlp::Mlp;
use super::scratch::with_scratch;
use super::{PairedSampler, Policy, separate_sampler};
use crate::domains::env::{EnvRng, Point, Space};
use crate::policy::PolicySpec;

/// A ~ N(net(s), diag(exp(2λ))).
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianMlpPolicy {
    net: Mlp,
    noise: DiagNormal,
    learn_std: bool,
}

impl GaussianMlpPolicy {
    /// The policy of mean network `net` and λ = `log_std` (one per network output);
    /// `learn_std` makes λ part of θ.
    ///
    /// # Errors
    /// A description of a `log_std` whose length is not the network's output size, or of a
    /// non-finite `log_std`.
    pub fn new(net: Mlp, log_std: &[f64], learn_std: bool) -> Result<Self, String> {
        let noise = DiagNormal::new(log_std)?;
        if noise.dim() != net.output_dim() {
            return Err(format!(
                "log_std has {} entries, the network has {} outputs",
                noise.dim(),
                net.output_dim()
            ));
        }
        Ok(GaussianMlpPolicy {
            net,
            noise,
            learn_std,
        })
    }

    /// The mean network.
    pub fn net(&self) -> &Mlp {
        &self.net
    }

    /// D, the length of an action.
    pub fn action_dim(&self) -> usize {
        self.noise.dim()
    }

    /// λ = ln σ.
    pub fn log_std(&self) -> &[f64] {
        self.noise.log_std()
    }

    /// Whether λ is part of θ.
    pub fn learns_std(&self) -> bool {
        self.learn_std
    }

    /// Writes μ(s) into `out` (`out.len() == action_dim()`); false, with NaN written, when the
    /// observation is not a vector of the network's input size (or, for input size 1, a
    /// discrete id, read as that number).
    pub fn mean(&self, observation: &Point, out: &mut [f64]) -> bool {
        let mut scalar = [0.0];
        let Some(x) = self.input(observation, &mut scalar) else {
            out.fill(f64::NAN);
            return false;
        };
        self.net.forward(x, out);
        true
    }

    /// The observation as the network's input (a discrete id goes through `scalar`).
    fn input<'a>(&self, observation: &'a Point, scalar: &'a mut [f64; 1]) -> Option<&'a [f64]> {
        match observation {
            Point::Vector(v) if v.len() == self.net.input_dim() => Some(v),
            Point::Discrete(i) if self.net.input_dim() == 1 => {
                scalar[0] = *i as f64;
                Some(&scalar[..])
            }
            _ => None,
        }
    }

    fn action<'a>(&self, action: &'a Point) -> Option<&'a [f64]> {
        action.as_vector().filter(|a| a.len() == self.noise.dim())
    }
}

impl Policy for GaussianMlpPolicy {
    fn num_params(&self) -> usize {
        self.net.params().len() + if self.learn_std { self.noise.dim() } else { 0 }
    }

    fn params(&self) -> Vec<f64> {
        let mut p = self.net.params().to_vec();
        if self.learn_std {
            p.extend_from_slice(self.noise.log_std());
        }
        p
    }

    fn set_params(&mut self, params: &[f64]) {
        let (w, l) = params.split_at(self.net.params().len());
        self.net.set_params(w);
        if self.learn_std {
            self.noise.set_log_std(l);
        }
    }

    fn prob(&self, observation: &Point, action: &Point) -> f64 {
        self.log_prob(observation, action).exp()
    }

    fn log_prob(&self, observation: &Point, action: &Point) -> f64 {
        let mut scalar = [0.0];
        let (Some(a), Some(x)) = (self.action(action), self.input(observation, &mut scalar)) else {
            return f64::NAN;
        };
        with_scratch(self.net.activations_len(), |acts| {
            let mu = self.net.forward_into(x, acts);
            self.noise.log_density(a, mu)
        })
    }

    fn prob_rows(&self, rows: usize, observations: &[f64], actions: &[f64], out: &mut Vec<f64>) {
        let (ds, da) = (self.net.input_dim(), self.noise.dim());
        if observations.len() != rows * ds || actions.len() != rows * da {
            out.extend(std::iter::repeat_n(f64::NAN, rows));
            return;
        }
        // Blocks of rows whose layers stay in cache.
        const BLOCK: usize = 256;
        let mut mu = vec![0.0; BLOCK * da];
        for (x, a) in observations
            .chunks(BLOCK * ds)
            .zip(actions.chunks(BLOCK * da))
        {
            let mu = &mut mu[..a.len()];
            self.net.forward_rows(x, mu);
            out.extend(
                a.chunks_exact(da)
                    .zip(mu.chunks_exact(da))
                    .map(|(a, m)| self.noise.log_density(a, m).exp()),
            );
        }
    }

    fn grad_log_prob(&self, observation: &Point, action: &Point, grad: &mut [f64]) {
        let mut scalar = [0.0];
        let (Some(a), Some(x)) = (self.action(action), self.input(observation, &mut scalar)) else {
            grad.fill(f64::NAN);
            return;
        };
        let (na, nd) = (self.net.activations_len(), self.net.deltas_len());
        with_scratch(na + nd + a.len(), |buf| {
            let (acts, rest) = buf.split_at_mut(na);
            let (deltas, g_out) = rest.split_at_mut(nd);
            g_out.copy_from_slice(self.net.forward_into(x, acts));
            let (g_net, g_std) = grad.split_at_mut(self.net.params().len());
            // g_out: μ(s), then (a − μ(s)) / σ², then backpropagated.
            self.noise.grad(a, g_out, self.learn_std.then_some(g_std));
            self.net.backward(acts, g_out, g_net, deltas);
        });
    }

    fn sample(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point) {
        sample_gaussian(&self.noise, out, rng, |x| self.mean(observation, x));
    }

    fn sample_with_prob(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point) -> f64 {
        sample_gaussian(&self.noise, out, rng, |x| self.mean(observation, x))
    }

    fn paired_sampler<'a>(&'a self, other: &'a dyn Policy) -> PairedSampler<'a> {
        // The same network (π_b a wider copy of π_e): one forward pass for both.
        let same_net = |input_dim, activation, layers: &[_]| {
            Mlp::from_layers(input_dim, activation, layers).is_ok_and(|net| {
                net.sizes() == self.net.sizes()
                    && net.activation() == self.net.activation()
                    && same_bits(net.params(), self.net.params())
            })
        };
        match other.to_spec() {
            PolicySpec::GaussianMlp {
                observation_dim,
                activation,
                layers,
                log_std,
                ..
            } if same_net(observation_dim, activation, &layers) => {
                match DiagNormal::new(&log_std) {
                    Ok(other_noise) => {
                        shared_mean_sampler(&self.noise, other_noise, other, |s, x| self.mean(s, x))
                    }
                    Err(_) => separate_sampler(self, other),
                }
            }
            _ => separate_sampler(self, other),
        }
    }

    fn to_spec(&self) -> PolicySpec {
        PolicySpec::GaussianMlp {
            observation_dim: self.net.input_dim(),
            hidden: self.net.hidden().to_vec(),
            activation: self.net.activation(),
            layers: self.net.to_layers(),
            log_std: self.noise.log_std().to_vec(),
            learn_std: self.learn_std,
        }
    }

    fn check_spaces(&self, observation: &Space, action: &Space) -> Result<(), String> {
        let dim = self.net.input_dim();
        let ok = match observation {
            Space::Discrete { .. } => dim == 1,
            Space::Box { low, .. } => low.len() == dim,
        };
        if !ok {
            return Err(format!(
                "the network reads observations of dimension {dim}, the space has dimension {}",
                observation.dim()
            ));
        }
        check_box(action, self.noise.dim())
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::policies::mlp::Activation;
    use crate::policies::test_support::{
        assert_gaussian_samples, assert_gradient_matches, random_vec,
    };

    fn random_policy(
        sizes: &[usize],
        activation: Activation,
        learn_std: bool,
        rng: &mut EnvRng,
    ) -> GaussianMlpPolicy {
        let net = Mlp::glorot(sizes, activation, rng).unwrap();
        let log_std = random_vec(rng, *sizes.last().unwrap(), 0.5);
        let mut p = GaussianMlpPolicy::new(net, &log_std, learn_std).unwrap();
        let theta = random_vec(rng, p.num_params(), 0.7);
        p.set_params(&theta);
        p
    }

    /// The batched densities equal `prob` row by row (up to the rounding of the matrix
    /// products), across a block boundary; observations or actions of the wrong width are NaN.
    #[test]
    fn prob_rows_equals_prob_row_by_row() {
        let mut rng = EnvRng::seed_from_u64(5);
        for (sizes, activation) in [
            (vec![6, 32, 32, 1], Activation::Tanh),
            (vec![3, 7, 2], Activation::Relu),
            (vec![2, 2], Activation::Tanh),
        ] {
            let p = random_policy(&sizes, activation, false, &mut rng);
            let (ds, da, rows) = (sizes[0], *sizes.last().unwrap(), 300);
            let obs = random_vec(&mut rng, rows * ds, 2.0);
            let act = random_vec(&mut rng, rows * da, 1.0);
            let mut batched = Vec::new();
            p.prob_rows(rows, &obs, &act, &mut batched);
            assert_eq!(batched.len(), rows);
            for (i, got) in batched.iter().enumerate() {
                let s = Point::Vector(obs[i * ds..(i + 1) * ds].to_vec());
                let a = Point::Vector(act[i * da..(i + 1) * da].to_vec());
                let want = p.prob(&s, &a);
                assert!(want > 0.0, "{sizes:?} row {i}: {want}");
                assert!(
                    (got - want).abs() <= 1e-12 * want,
                    "{sizes:?} row {i}: {got} vs {want}"
                );
            }
            let mut wrong = Vec::new();
            p.prob_rows(2, &obs[..2 * ds + 2], &act[..2 * da], &mut wrong);
            assert!(
                wrong.len() == 2 && wrong.iter().all(|v| v.is_nan()),
                "{wrong:?}"
            );
        }
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let mut rng = EnvRng::seed_from_u64(31);
        for (sizes, activation) in [
            (vec![3, 2], Activation::Tanh),
            (vec![4, 8, 8, 2], Activation::Tanh),
            (vec![2, 5, 3], Activation::Relu),
        ] {
            for learn_std in [true, false] {
                let mut p = random_policy(&sizes, activation, learn_std, &mut rng);
                for _ in 0..2 {
                    let s = Point::Vector(random_vec(&mut rng, sizes[0], 1.0));
                    let a = Point::Vector(random_vec(&mut rng, *sizes.last().unwrap(), 1.5));
                    assert_gradient_matches(&mut p, &s, &a, 1e-8);
                }
            }
        }
        // A scalar network reads a discrete observation as a number.
        let mut p = random_policy(&[1, 4, 1], Activation::Tanh, true, &mut rng);
        assert_gradient_matches(&mut p, &Point::Discrete(2), &Point::Vector(vec![0.3]), 1e-8);
    }

    #[test]
    fn density_matches_the_closed_form() {
        let mut rng = EnvRng::seed_from_u64(32);
        let p = random_policy(&[3, 6, 6, 2], Activation::Tanh, true, &mut rng);
        let s = Point::Vector(vec![0.2, -0.4, 1.0]);
        let mut mu = [0.0; 2];
        assert!(p.mean(&s, &mut mu));
        let sd: Vec<f64> = p.log_std().iter().map(|l| l.exp()).collect();
        let a = [mu[0] + 0.3, mu[1] - 1.1];
        let normal = |x: f64, m: f64, sd: f64| {
            (-(x - m) * (x - m) / (2.0 * sd * sd)).exp()
                / (sd * (2.0 * std::f64::consts::PI).sqrt())
        };
        let expected = normal(a[0], mu[0], sd[0]) * normal(a[1], mu[1], sd[1]);
        let got = p.prob(&s, &Point::Vector(a.to_vec()));
        assert!(
            (got - expected).abs() < 1e-14 * expected,
            "{got} vs {expected}"
        );
        assert!(
            p.prob(&Point::Vector(vec![0.0]), &Point::Vector(a.to_vec()))
                .is_nan()
        );
        assert!(p.prob(&s, &Point::Discrete(0)).is_nan());
        let mut g = vec![0.0; p.num_params()];
        p.grad_log_prob(&Point::Discrete(0), &Point::Vector(a.to_vec()), &mut g);
        assert!(g.iter().all(|x| x.is_nan()));
    }

    #[test]
    fn samples_have_the_policy_mean_and_std() {
        let mut rng = EnvRng::seed_from_u64(33);
        let p = random_policy(&[4, 16, 16, 3], Activation::Tanh, true, &mut rng);
        let s = Point::Vector(vec![0.5, 0.1, -0.3, 0.9]);
        let mut mu = [0.0; 3];
        p.mean(&s, &mut mu);
        let sd: Vec<f64> = p.log_std().iter().map(|l| l.exp()).collect();
        assert_gaussian_samples(&p, &s, &mu, &sd);
    }

    #[test]
    fn construction_and_spaces_are_checked() {
        let net = Mlp::glorot(&[2, 4, 1], Activation::Tanh, &mut EnvRng::seed_from_u64(1)).unwrap();
        assert!(GaussianMlpPolicy::new(net.clone(), &[0.0, 0.0], true).is_err());
        assert!(GaussianMlpPolicy::new(net.clone(), &[f64::NAN], true).is_err());
        let p = GaussianMlpPolicy::new(net, &[0.0], false).unwrap();
        assert_eq!(p.num_params(), 2 * 4 + 4 + 4 + 1);
        assert!(
            p.check_spaces(&Space::unbounded(2), &Space::unbounded(1))
                .is_ok()
        );
        assert!(
            p.check_spaces(&Space::unbounded(3), &Space::unbounded(1))
                .is_err()
        );
        assert!(
            p.check_spaces(&Space::unbounded(2), &Space::Discrete { n: 2 })
                .is_err()
        );
    }
}
