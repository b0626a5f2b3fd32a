//! The Fisher information of a policy's action distribution and the KL divergence between two
//! policies at one state: what a trust-region step ([`super::trust_region`]) needs.
//!
//! # Formula
//! F_s = E_{a ~ π_θ(·|s)} \[∇θ ln π_θ(a|s) ∇θ ln π_θ(a|s)ᵀ\], the Hessian at θ' = θ of
//! KL(π_θ(·|s) ‖ π_θ'(·|s)) (Schulman et al., 2015, Appendix C). Each policy writes F_s exactly
//! as a sum of outer products, F_s = Σ_k u_k u_kᵀ, so that a Fisher-vector product over a batch
//! costs one pass over the factors:
//! - discrete actions (softmax: tabular, linear or a network): u_a = √π(a|s) ∇θ ln π(a|s), one
//!   per action;
//! - Gaussians N(μ_θ(s), diag σ²) with σ_j = exp(λ_j) (linear or MLP mean): u_j = ∂μ_j/∂θ / σ_j
//!   for each action coordinate j, and √2 e_{λ_j} when λ is learned (E\[(ε² − 1)²\] = 2 for
//!   ε ~ N(0, 1); the cross terms vanish). ∂μ_j/∂θ / σ_j is read off the score itself:
//!   ½ (∇ ln π(μ + σ_j e_j | s) − ∇ ln π(μ − σ_j e_j | s)), in which the λ parts cancel, so the
//!   MLP's backpropagation gives the exact Fisher with no finite differences.
//!
//! KL(π(·|s) ‖ π'(·|s)): Σ_a π(a|s) ln(π(a|s)/π'(a|s)) for discrete actions;
//! Σ_j \[λ'_j − λ_j + (σ_j² + (μ_j − μ'_j)²) / (2σ'_j²) − ½\] for diagonal Gaussians. It is
//! computed from each policy's [`ActionDistribution`] at s, so a step can snapshot π_θ's
//! distributions and compare candidates θ' against them without a second policy object.

use crate::domains::env::Point;
use crate::policies::Policy;
use crate::policies::gaussian::GaussianLinearPolicy;
use crate::policies::gaussian_mlp::GaussianMlpPolicy;
use crate::policies::linear_softmax::LinearSoftmaxPolicy;
use crate::policies::softmax::SoftmaxPolicy;
use crate::policies::softmax_mlp::SoftmaxMlpPolicy;

/// π_θ(·|s), in the form the KL divergence is computed from.
#[derive(Debug, Clone, PartialEq)]
pub enum ActionDistribution {
    /// π(a|s) for the actions a = 0, 1, ….
    Discrete(Vec<f64>),
    /// N(mean, diag e^{2 log_std}).
    Gaussian {
        /// μ(s).
        mean: Vec<f64>,
        /// λ, with σ_j = e^{λ_j}.
        log_std: Vec<f64>,
    },
}

impl ActionDistribution {
    /// KL(self ‖ other) by the module's formula; NaN when the two differ in kind or size.
    pub fn kl(&self, other: &Self) -> f64 {
        match (self, other) {
            (ActionDistribution::Discrete(p), ActionDistribution::Discrete(q))
                if p.len() == q.len() =>
            {
                p.iter()
                    .zip(q)
                    .filter(|(p, _)| **p > 0.0)
                    .map(|(p, q)| p * (p / q).ln())
                    .sum()
            }
            (
                ActionDistribution::Gaussian { mean, log_std },
                ActionDistribution::Gaussian {
                    mean: other_mean,
                    log_std: other_log_std,
                },
            ) if mean.len() == other_mean.len() && log_std.len() == other_log_std.len() => mean
                .iter()
                .zip(log_std)
                .zip(other_mean.iter().zip(other_log_std))
                .map(|((m, l), (m2, l2))| {
                    let (v, v2) = ((2.0 * l).exp(), (2.0 * l2).exp());
                    l2 - l + (v + (m - m2).powi(2)) / (2.0 * v2) - 0.5
                })
                .sum(),
            _ => f64::NAN,
        }
    }
}

/// A policy whose Fisher information and KL divergence are known in closed form.
pub trait TrustRegionPolicy: Policy {
    /// Appends the factors u_k of F_s = Σ_k u_k u_kᵀ to `out`, each [`Policy::num_params`] long.
    fn fisher_factors(&self, observation: &Point, out: &mut Vec<f64>);
    /// π(·|s).
    fn distribution(&self, observation: &Point) -> ActionDistribution;
    /// KL(π_self(·|s) ‖ π_other(·|s)); `other` has the same shape as `self`.
    fn kl(&self, other: &dyn TrustRegionPolicy, observation: &Point) -> f64 {
        self.distribution(observation)
            .kl(&other.distribution(observation))
    }
}

/// The discrete factors u_a = √π(a|s) ∇θ ln π(a|s) of `policy` over `num_actions` actions.
fn discrete_factors(
    policy: &dyn Policy,
    num_actions: usize,
    observation: &Point,
    out: &mut Vec<f64>,
) {
    let n = policy.num_params();
    for a in 0..num_actions {
        let action = Point::Discrete(a);
        let w = policy.prob(observation, &action).sqrt();
        let start = out.len();
        out.resize(start + n, 0.0);
        let u = &mut out[start..];
        policy.grad_log_prob(observation, &action, u);
        u.iter_mut().for_each(|x| *x *= w);
    }
}

/// Implements [`TrustRegionPolicy`] for a softmax policy type with `num_actions`.
macro_rules! discrete_trust_region {
    ($t:ty) => {
        impl TrustRegionPolicy for $t {
            fn fisher_factors(&self, observation: &Point, out: &mut Vec<f64>) {
                discrete_factors(self, self.num_actions(), observation, out);
            }

            fn distribution(&self, observation: &Point) -> ActionDistribution {
                ActionDistribution::Discrete(
                    (0..self.num_actions())
                        .map(|a| self.prob(observation, &Point::Discrete(a)))
                        .collect(),
                )
            }
        }
    };
}

discrete_trust_region!(LinearSoftmaxPolicy);
discrete_trust_region!(SoftmaxPolicy);
discrete_trust_region!(SoftmaxMlpPolicy);

/// The Gaussian factors of the module's formula for a policy of mean `mean` and λ `log_std`
/// whose last `log_std.len()` parameters are λ when `learn_std`.
fn gaussian_factors(
    policy: &dyn Policy,
    observation: &Point,
    (mean, log_std, learn_std): (&[f64], &[f64], bool),
    out: &mut Vec<f64>,
) {
    let n = policy.num_params();
    let mut plus = vec![0.0; n];
    let mut minus = vec![0.0; n];
    let mut a = mean.to_vec();
    for (j, &l) in log_std.iter().enumerate() {
        let sigma = l.exp();
        a[j] = mean[j] + sigma;
        policy.grad_log_prob(observation, &Point::Vector(a.clone()), &mut plus);
        a[j] = mean[j] - sigma;
        policy.grad_log_prob(observation, &Point::Vector(a.clone()), &mut minus);
        a[j] = mean[j];
        out.extend(plus.iter().zip(&minus).map(|(p, m)| 0.5 * (p - m)));
    }
    if learn_std {
        let d = log_std.len();
        for j in 0..d {
            let start = out.len();
            out.resize(start + n, 0.0);
            out[start + n - d + j] = std::f64::consts::SQRT_2;
        }
    }
}

/// Implements [`TrustRegionPolicy`] for a Gaussian policy type with `mean`, `log_std`,
/// `learns_std` and `action_dim`.
macro_rules! gaussian_trust_region {
    ($t:ty) => {
        impl TrustRegionPolicy for $t {
            fn fisher_factors(&self, observation: &Point, out: &mut Vec<f64>) {
                let mut mean = vec![0.0; self.action_dim()];
                self.mean(observation, &mut mean);
                let shape = (&mean[..], self.log_std(), self.learns_std());
                gaussian_factors(self, observation, shape, out);
            }

            fn distribution(&self, observation: &Point) -> ActionDistribution {
                let mut mean = vec![0.0; self.action_dim()];
                self.mean(observation, &mut mean);
                ActionDistribution::Gaussian {
                    mean,
                    log_std: self.log_std().to_vec(),
                }
            }
        }
    };
}

gaussian_trust_region!(GaussianLinearPolicy);
gaussian_trust_region!(GaussianMlpPolicy);

/// F_s as a dense row-major matrix, Σ_k u_k u_kᵀ (for tests and small policies).
pub fn fisher_matrix<P: TrustRegionPolicy + ?Sized>(policy: &P, observation: &Point) -> Vec<f64> {
    let n = policy.num_params();
    let mut factors = Vec::new();
    policy.fisher_factors(observation, &mut factors);
    let mut f = vec![0.0; n * n];
    for u in factors.chunks_exact(n) {
        for (i, ui) in u.iter().enumerate() {
            for (j, uj) in u.iter().enumerate() {
                f[i * n + j] += ui * uj;
            }
        }
    }
    f
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::domains::env::EnvRng;
    use crate::policies::features::FeatureMap;
    use crate::policies::mlp::{Activation, Mlp};

    /// The Hessian of θ' ↦ KL(π_θ ‖ π_θ') at θ' = θ by central differences.
    fn kl_hessian<P: TrustRegionPolicy + Clone>(policy: &P, s: &Point, h: f64) -> Vec<f64> {
        let theta = policy.params();
        let n = theta.len();
        let kl_at = |d: &[(usize, f64)]| {
            let mut t = theta.clone();
            d.iter().for_each(|&(i, x)| t[i] += x);
            let mut q = policy.clone();
            q.set_params(&t);
            policy.kl(&q, s)
        };
        let mut hess = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                hess[i * n + j] = (kl_at(&[(i, h), (j, h)])
                    - kl_at(&[(i, h), (j, -h)])
                    - kl_at(&[(i, -h), (j, h)])
                    + kl_at(&[(i, -h), (j, -h)]))
                    / (4.0 * h * h);
            }
        }
        hess
    }

    fn assert_close(a: &[f64], b: &[f64], tol: f64) {
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() < tol, "entry {i}: {x} vs {y}");
        }
    }

    #[test]
    fn softmax_fisher_is_the_kl_hessian() {
        let p = LinearSoftmaxPolicy::new(
            FeatureMap::identity(2),
            &[
                vec![0.1, -0.3, 0.2],
                vec![0.0, 0.5, -0.1],
                vec![0.2, 0.0, 0.4],
            ],
            1.0,
        )
        .unwrap();
        let s = Point::Vector(vec![0.7, -1.2]);
        assert_close(&fisher_matrix(&p, &s), &kl_hessian(&p, &s, 1e-4), 1e-6);
    }

    #[test]
    fn tabular_and_network_softmax_fishers_are_the_kl_hessian() {
        let tabular =
            SoftmaxPolicy::new(&[vec![0.3, -0.2, 0.1], vec![0.0, 0.4, -0.5]], 1.5).unwrap();
        let s = Point::Discrete(1);
        assert_close(
            &fisher_matrix(&tabular, &s),
            &kl_hessian(&tabular, &s, 1e-4),
            1e-6,
        );
        let mut rng = EnvRng::seed_from_u64(5);
        let net = Mlp::glorot(&[2, 3, 3], Activation::Tanh, &mut rng).unwrap();
        let network = SoftmaxMlpPolicy::new(net).unwrap();
        let s = Point::Vector(vec![0.4, -0.9]);
        assert_close(
            &fisher_matrix(&network, &s),
            &kl_hessian(&network, &s, 1e-4),
            1e-6,
        );
    }

    #[test]
    fn distributions_of_different_kinds_have_no_kl() {
        let d = ActionDistribution::Discrete(vec![0.5, 0.5]);
        let g = ActionDistribution::Gaussian {
            mean: vec![0.0],
            log_std: vec![0.0],
        };
        assert!(d.kl(&g).is_nan());
        assert!(d.kl(&ActionDistribution::Discrete(vec![1.0])).is_nan());
        // ½ ln(½/¼) + ½ ln(½/¾) = ½ ln(4/3).
        let q = ActionDistribution::Discrete(vec![0.25, 0.75]);
        assert!((d.kl(&q) - 0.5 * (4.0f64 / 3.0).ln()).abs() < 1e-15);
    }

    #[test]
    fn softmax_fisher_by_hand() {
        // Two actions, φ = (1): θ = (0, 0) gives π = (½, ½), g_0 = (½, −½), g_1 = (−½, ½);
        // F = ½ g_0 g_0ᵀ + ½ g_1 g_1ᵀ = [[¼, −¼], [−¼, ¼]].
        let p = LinearSoftmaxPolicy::uniform(FeatureMap::identity(0), 2, 1.0).unwrap();
        let f = fisher_matrix(&p, &Point::Vector(vec![]));
        assert_close(&f, &[0.25, -0.25, -0.25, 0.25], 1e-15);
    }

    #[test]
    fn gaussian_linear_fisher_is_the_kl_hessian() {
        let p = GaussianLinearPolicy::new(
            FeatureMap::identity(2),
            &[vec![0.1, -0.3, 0.2], vec![0.0, 0.5, -0.1]],
            &[-0.2, 0.3],
            true,
        )
        .unwrap();
        let s = Point::Vector(vec![0.7, -1.2]);
        assert_close(&fisher_matrix(&p, &s), &kl_hessian(&p, &s, 1e-4), 1e-6);
    }

    #[test]
    fn gaussian_mlp_fisher_is_the_kl_hessian() {
        let mut rng = EnvRng::seed_from_u64(3);
        let net = Mlp::glorot(&[2, 3, 2], Activation::Tanh, &mut rng).unwrap();
        let p = GaussianMlpPolicy::new(net, &[0.1, -0.4], true).unwrap();
        let s = Point::Vector(vec![0.5, -0.8]);
        assert_close(&fisher_matrix(&p, &s), &kl_hessian(&p, &s, 1e-4), 1e-6);
    }

    #[test]
    fn kl_of_a_policy_with_itself_is_zero_and_gaussian_kl_by_hand() {
        // N(0, 1) ‖ N(1, e²): λ' − λ + (1 + 1)/(2e²) − ½ = 1 + e⁻² − ½.
        let a =
            GaussianLinearPolicy::new(FeatureMap::identity(0), &[vec![0.0]], &[0.0], true).unwrap();
        let b =
            GaussianLinearPolicy::new(FeatureMap::identity(0), &[vec![1.0]], &[1.0], true).unwrap();
        let s = Point::Vector(vec![]);
        assert!((a.kl(&b, &s) - (0.5 + (-2.0f64).exp())).abs() < 1e-14);
        assert_eq!(a.kl(&a, &s), 0.0);
    }
}
