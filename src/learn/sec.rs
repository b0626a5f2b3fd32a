//! The sampling error corrected (SEC) policy gradient weights (Chapter 6, Algorithm 4) and the
//! ablations of Section 6.4.2.3.
//!
//! # Formula
//! Eq. (6.3): φ = argmax_φ Σ_{j=1}^m ln π_φ(A_j|S_j), fitted on the very batch 𝒯 that the
//! gradient is estimated from; eq. (6.4): each step of the Monte Carlo gradient (6.2) is
//! weighted by w_j = π_θ(A_j|S_j) / π_φ(A_j|S_j). The classes of π_φ ([`PhiModel`]):
//! - counts: π_φ(a|s) = m(s, a) / m(s) = π_𝒯(a|s) (Sections 6.4.1.1–6.4.1.2), by
//!   [`crate::ris::counts::HistoryCounts`];
//! - least squares: A ~ N(W φ(s), diag σ²) on π_θ's features, σ state-independent
//!   (Section 6.4.1.3), by [`crate::ris::linear::LinearGaussianSums`];
//! - a network of π_θ's architecture, or a linear softmax on π_θ's last hidden layer
//!   (Section 6.4.1.4, Fig. 6.3), by [`super::sec_network`].
//!
//! The ablations (Section 6.4.2.3): INDEPENDENT fits π_φ on a second batch of m fresh steps
//! of π_θ and weights the first with it (a pair the second batch never saw keeps w = 1, the
//! Monte Carlo weight: the counts give it π_φ = 0); RANDOM replaces the SEC weights by draws
//! from N(μ_w, s_w²), μ_w and s_w the mean and standard deviation of the SEC weights of the
//! same batch (the dissertation says only "a normal distribution"; matching the weights'
//! scale makes RANDOM differ from SEC in nothing but the information the weights carry).

use std::fmt;

use crate::domains::env::{EnvRng, Point};
use crate::domains::noise::standard_normal;
use crate::error::{Error, Result};
use crate::policies::Policy;
use crate::policies::features::FeatureMap;
use crate::ris::counts::HistoryCounts;
use crate::ris::linear::LinearGaussianSums;

use super::batch::Batch;
use super::sec_network::{NetworkFit, fit_network};

/// The class of π_φ.
#[derive(Debug, Clone, PartialEq)]
pub enum PhiModel {
    /// π_φ = π_𝒯, by counts (discrete states and actions).
    Counts,
    /// A linear-Gaussian π_φ on these features (π_θ's), by ordinary least squares.
    LeastSquares(FeatureMap),
    /// A softmax network of π_θ's architecture (SEC Neural Network), by gradient descent.
    Network(NetworkFit),
    /// A linear softmax on the activations of π_θ's last hidden layer (SEC Linear, Fig. 6.3).
    LastLayer(NetworkFit),
}

impl PhiModel {
    /// A short name: `counts`, `least-squares`, `network`, `last-layer`.
    pub fn name(&self) -> &'static str {
        match self {
            PhiModel::Counts => "counts",
            PhiModel::LeastSquares(_) => "least-squares",
            PhiModel::Network(_) => "network",
            PhiModel::LastLayer(_) => "last-layer",
        }
    }
}

/// How a batch's gradient weights its steps.
#[derive(Debug, Clone, PartialEq)]
pub enum Estimator {
    /// g_mc, eq. (6.2): every weight 1 (Algorithm 1).
    MonteCarlo,
    /// g_sec, eq. (6.4) (Algorithm 4).
    Sec(PhiModel),
    /// π_φ fitted on an independent batch (Section 6.4.2.3).
    Independent(PhiModel),
    /// Normal draws of the SEC weights' mean and spread (Section 6.4.2.3).
    Random(PhiModel),
}

impl Estimator {
    /// Whether the estimator needs a second, independent batch.
    pub fn needs_second_batch(&self) -> bool {
        matches!(self, Estimator::Independent(_))
    }

    /// The name in results: `mc`, `sec` (`sec-network` and `sec-linear` for the network
    /// classes), `independent`, `random`.
    pub fn name(&self) -> &'static str {
        match self {
            Estimator::MonteCarlo => "mc",
            Estimator::Sec(PhiModel::Network(_)) => "sec-network",
            Estimator::Sec(PhiModel::LastLayer(_)) => "sec-linear",
            Estimator::Sec(_) => "sec",
            Estimator::Independent(_) => "independent",
            Estimator::Random(_) => "random",
        }
    }
}

impl fmt::Display for Estimator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Estimator::MonteCarlo => f.write_str("mc"),
            Estimator::Sec(m) | Estimator::Independent(m) | Estimator::Random(m) => {
                write!(f, "{} ({})", self.name(), m.name())
            }
        }
    }
}

/// A fitted π_φ.
pub enum Phi {
    /// Counts m(s, a), m(s).
    Counts(HistoryCounts),
    /// A parametric policy.
    Policy(Box<dyn Policy>),
}

impl Phi {
    /// π_φ(a|s); `None` for a discrete state the counts never saw.
    pub fn prob(&self, s: &Point, a: &Point) -> Option<f64> {
        match self {
            Phi::Counts(c) => {
                let (s, a) = (s.as_discrete()?, a.as_discrete()?);
                c.markov_prob(i64::try_from(s).ok()?, i64::try_from(a).ok()?)
            }
            Phi::Policy(p) => Some(p.prob(s, a)),
        }
    }
}

/// π_φ of class `model` fitted on `batch` by maximum likelihood, eq. (6.3); `policy` is π_θ
/// (the network classes start from it and the last-layer class keeps its hidden layers).
///
/// # Errors
/// A usage error when the model does not fit the batch's spaces (counts on vector states,
/// least squares on discrete actions or on fewer steps than features, a network class for a
/// π_θ that is not a softmax network).
pub fn fit_phi(model: &PhiModel, policy: &dyn Policy, batch: &Batch) -> Result<Phi> {
    let view = batch.view();
    match model {
        PhiModel::Counts => {
            if view.steps.state.and_then(|s| s.as_discrete()).is_none()
                || view.steps.action.and_then(|a| a.as_discrete()).is_none()
            {
                return Err(Error::usage(
                    "a count π_φ needs discrete states and actions",
                ));
            }
            let mut counts = HistoryCounts::new(0);
            counts.add_episodes(&view)?;
            Ok(Phi::Counts(counts))
        }
        PhiModel::LeastSquares(features) => {
            let dim = match view.steps.action {
                Some(crate::io::ValuesRef::Vector { dim, .. }) => dim,
                _ => {
                    return Err(Error::usage(
                        "a least-squares π_φ needs real (vector) actions",
                    ));
                }
            };
            let mut sums = LinearGaussianSums::new(features.clone(), dim);
            sums.add_episodes(&view)?;
            let fit = sums.fit()?;
            Ok(Phi::Policy(
                fit.policy.to_policy().map_err(Error::Internal)?,
            ))
        }
        PhiModel::Network(fit) => Ok(Phi::Policy(fit_network(policy, batch, fit, false)?)),
        PhiModel::LastLayer(fit) => Ok(Phi::Policy(fit_network(policy, batch, fit, true)?)),
    }
}

/// w_j = π_θ(A_j|S_j) / π_φ(A_j|S_j) for every step of `batch`; 1 where π_φ gives no positive
/// finite probability (a pair an independent π_φ never saw).
pub fn ratios(policy: &dyn Policy, phi: &Phi, batch: &Batch) -> Vec<f64> {
    batch
        .pairs()
        .map(|(s, a)| match phi.prob(s, a) {
            Some(q) if q > 0.0 && q.is_finite() => policy.prob(s, a) / q,
            _ => 1.0,
        })
        .collect()
}

/// The weights `estimator` gives the steps of `batch` (`None`: all 1, the Monte Carlo
/// estimator); `second` is the independent batch of [`Estimator::Independent`], `rng` the
/// stream of [`Estimator::Random`].
///
/// # Errors
/// As [`fit_phi`]; a usage error when INDEPENDENT gets no second batch.
pub fn weights(
    estimator: &Estimator,
    policy: &dyn Policy,
    batch: &Batch,
    second: Option<&Batch>,
    rng: &mut EnvRng,
) -> Result<Option<Vec<f64>>> {
    Ok(match estimator {
        Estimator::MonteCarlo => None,
        Estimator::Sec(model) => Some(ratios(policy, &fit_phi(model, policy, batch)?, batch)),
        Estimator::Independent(model) => {
            let other = second.ok_or_else(|| {
                Error::usage("the independent π_φ needs a second batch of π_θ's steps")
            })?;
            Some(ratios(policy, &fit_phi(model, policy, other)?, batch))
        }
        Estimator::Random(model) => {
            let w = ratios(policy, &fit_phi(model, policy, batch)?, batch);
            let n = w.len() as f64;
            let mean = w.iter().sum::<f64>() / n;
            let sd = (w.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
            Some(w.iter().map(|_| mean + sd * standard_normal(rng)).collect())
        }
    })
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::learn::rollout::Episode;
    use crate::policies::features::FeatureSpec;
    use crate::policies::softmax::SoftmaxPolicy;

    #[test]
    fn count_weights_are_pi_theta_over_pi_t_exactly() {
        // π_θ(·|0) = softmax(0, ln 3) = (1/4, 3/4); π_θ(·|1) = (1/2, 1/2).
        let policy = SoftmaxPolicy::new(&[vec![0.0, 3f64.ln()], vec![0.0, 0.0]], 1.0).unwrap();
        // State 0: actions 0, 0, 1 → π_𝒯(·|0) = (2/3, 1/3); state 1: action 1 once → (0, 1).
        let batch = Batch::new(
            vec![
                Episode::discrete(&[0, 0, 1], &[0, 1, 1], &[1.0, 1.0, 1.0]),
                Episode::discrete(&[0], &[0], &[1.0]),
            ],
            1.0,
        )
        .unwrap();
        let w = weights(
            &Estimator::Sec(PhiModel::Counts),
            &policy,
            &batch,
            None,
            &mut EnvRng::seed_from_u64(0),
        )
        .unwrap()
        .unwrap();
        // Steps (0,0), (0,1), (1,1), (0,0): (1/4)/(2/3), (3/4)/(1/3), (1/2)/1, (1/4)/(2/3).
        let expected = [0.375, 2.25, 0.5, 0.375];
        for (got, want) in w.iter().zip(expected) {
            assert!((got - want).abs() < 1e-15, "{w:?}");
        }
    }

    #[test]
    fn independent_weights_use_the_other_batch_and_one_for_unseen_pairs() {
        let policy = SoftmaxPolicy::new(&[vec![0.0, 0.0], vec![0.0, 0.0]], 1.0).unwrap();
        let batch =
            Batch::new(vec![Episode::discrete(&[0, 1], &[0, 1], &[0.0, 0.0])], 1.0).unwrap();
        // The other batch saw state 0 twice (actions 0, 1), never state 1.
        let other =
            Batch::new(vec![Episode::discrete(&[0, 0], &[0, 1], &[0.0, 0.0])], 1.0).unwrap();
        let mut rng = EnvRng::seed_from_u64(0);
        let estimator = Estimator::Independent(PhiModel::Counts);
        let w = weights(&estimator, &policy, &batch, Some(&other), &mut rng)
            .unwrap()
            .unwrap();
        assert_eq!(w, vec![1.0, 1.0]);
        let other = Batch::new(
            vec![Episode::discrete(&[0, 0, 0, 0], &[0; 4], &[0.0; 4])],
            1.0,
        )
        .unwrap();
        let w = weights(&estimator, &policy, &batch, Some(&other), &mut rng)
            .unwrap()
            .unwrap();
        // π_φ(0|0) = 1: w = 0.5; state 1 unseen: 1.
        assert_eq!(w, vec![0.5, 1.0]);
        assert!(weights(&estimator, &policy, &batch, None, &mut rng).is_err());
    }

    #[test]
    fn random_weights_match_the_sec_weights_scale() {
        let policy = SoftmaxPolicy::new(&[vec![0.0, 3f64.ln()]], 1.0).unwrap();
        let actions: Vec<usize> = (0..400).map(|i| usize::from(i % 2 == 0)).collect();
        let batch = Batch::new(
            vec![Episode::discrete(&[0; 400], &actions, &[0.0; 400])],
            1.0,
        )
        .unwrap();
        // π_𝒯 = (1/2, 1/2): SEC weights 1/2 and 3/2, mean 1, sd 1/2.
        let w = weights(
            &Estimator::Random(PhiModel::Counts),
            &policy,
            &batch,
            None,
            &mut EnvRng::seed_from_u64(3),
        )
        .unwrap()
        .unwrap();
        let mean = w.iter().sum::<f64>() / 400.0;
        let sd = (w.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 400.0).sqrt();
        // Standard errors: 0.5/√400 = 0.025 for the mean, ≈ 0.018 for the sd.
        assert!((mean - 1.0).abs() < 0.1, "{mean}");
        assert!((sd - 0.5).abs() < 0.08, "{sd}");
    }

    #[test]
    fn counts_refuse_vector_states() {
        let e = Episode {
            observations: vec![Point::Vector(vec![0.0])],
            actions: vec![Point::Discrete(0)],
            rewards: vec![0.0],
            terminal: false,
        };
        let batch = Batch::new(vec![e], 1.0).unwrap();
        let policy = SoftmaxPolicy::new(&[vec![0.0, 0.0]], 1.0).unwrap();
        assert!(fit_phi(&PhiModel::Counts, &policy, &batch).is_err());
        let network = PhiModel::Network(NetworkFit::default());
        assert!(fit_phi(&network, &policy, &batch).is_err());
    }

    #[test]
    fn least_squares_phi_recovers_a_known_linear_gaussian_policy() {
        use crate::domains::lds::Lds;
        use crate::policies::gaussian::GaussianLinearPolicy;
        use crate::policy::PolicySpec;
        // π_θ: A ~ N(W (1, s), diag(0.5², 0.8²)) in the LDS; 1000 episodes of 20 steps.
        let features = FeatureMap::new(&FeatureSpec::Identity { dim: 4 }).unwrap();
        let w = vec![
            vec![0.1, -1.0, 0.0, -0.5, 0.0],
            vec![-0.2, 0.0, -1.0, 0.0, -0.5],
        ];
        let log_std = [0.5f64.ln(), 0.8f64.ln()];
        let policy = GaussianLinearPolicy::new(features.clone(), &w, &log_std, true).unwrap();
        let (batch, _) = Batch::collect(
            &Lds::default(),
            &policy,
            crate::learn::batch::BatchSize::Steps(20_000),
            20,
            7,
            0,
        )
        .unwrap();
        let model = PhiModel::LeastSquares(features);
        let Phi::Policy(phi) = fit_phi(&model, &policy, &batch).unwrap() else {
            panic!("least squares gives a policy");
        };
        let PolicySpec::GaussianLinear {
            weights,
            log_std: fitted_log_std,
            ..
        } = phi.to_spec()
        else {
            panic!("not gaussian_linear");
        };
        // Standard errors are about σ/√(m var φ) ≤ 0.8/√(20000 · 0.05) ≈ 0.025.
        for (row, truth) in weights.iter().zip(&w) {
            for (a, b) in row.iter().zip(truth) {
                assert!((a - b).abs() < 0.1, "{weights:?}");
            }
        }
        // se(σ̂)/σ ≈ 1/√(2m) = 0.005.
        for (a, b) in fitted_log_std.iter().zip(log_std) {
            assert!((a - b).abs() < 0.03, "{fitted_log_std:?}");
        }
    }
}
