//! Batch policy gradient learning (Section 2.3, Algorithm 1) with the Monte Carlo or the
//! sampling error corrected gradient (Chapter 6, Algorithm 4) and the ablations of
//! [`super::sec`].
//!
//! # Formula
//! Iteration i: draw a batch 𝒯_i of m steps with π_θi, weight its steps (w_j = 1 for Monte
//! Carlo, π_θ(A_j|S_j)/π_φ(A_j|S_j) for SEC) and step
//! g = (1/m) Σ_j w_j q̂_j ∂/∂θ ln π_θi(A_j|S_j) (eqs. 6.2 and 6.4; q̂_j the observed return
//! from step j, [`super::batch`]),
//! θ_{i+1} = θ_i + α g (Algorithm 1 step 4), or θ_i + α g/‖g‖ with normalised gradients (the
//! grid world's and Mountain Car's REINFORCE, Sections 6.4.1.1–6.4.1.2; no step when g = 0),
//! or by the trust-region step of TRPO with KL bound ε (the LDS and Cart Pole, Sections
//! 6.4.1.3–6.4.1.4, which run OpenAI Baselines' TRPO): [`super::trust_region`] on the surrogate
//! (1/m) Σ_j π_θ'(A_j|S_j)/π_θ(A_j|S_j) · w_j Â_j, whose gradient at θ' = θ is g with q̂
//! replaced by Â. For SEC the ratio times w_j is π_θ'/π_φ, the surrogate with π_φ in place of
//! the sampling policy. As in Baselines (GAE with γ = λ = 1), Â_j is q̂_j − v̂(S_j, t_j),
//! standardised over the batch; v̂ is [`super::value_baseline`]'s linear fit on the batches
//! before (Baselines fits a value network); without the baseline, Â_j is q̂_j standardised.
//!
//! Streams: batch i's episodes are numbered on from batch i − 1's under the run's seed, so
//! estimators started from the same θ_0 with the same seed see the same first batch; the
//! independent batches come from a second seed and the RANDOM weights from a third, one
//! stream per iteration.

use serde::Serialize;

use super::batch::{Batch, BatchSize};
use super::fisher::TrustRegionPolicy;
use super::sampling_error::{SamplingError, sampling_error};
use super::sec::{Estimator, weights};
use super::trust_region::{SurrogateBatch, TrustRegionOptions, trust_region_step};
use super::value_baseline::LinearValueBaseline;
use crate::domains::env::{Environment, Point, Space};
use crate::domains::sample::episode_rng;
use crate::error::{Error, Result};
use crate::policies::Policy;

/// The step θ ← θ + Δ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepRule {
    /// Δ = α g.
    Plain(f64),
    /// Δ = α g / ‖g‖.
    Normalized(f64),
    /// TRPO's step with KL bound ε and OpenAI Baselines' other settings
    /// ([`TrustRegionOptions::with_max_kl`]), on the module's surrogate.
    TrustRegion {
        /// ε.
        max_kl: f64,
        /// Whether Â subtracts the value baseline (else Â_j = q̂_j before standardising).
        baseline: bool,
    },
}

impl std::fmt::Display for StepRule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepRule::Plain(alpha) => write!(f, "plain gradient steps, α = {alpha}"),
            StepRule::Normalized(alpha) => write!(f, "normalised gradient steps, α = {alpha}"),
            StepRule::TrustRegion { max_kl, baseline } => write!(
                f,
                "TRPO steps, ε = {max_kl} (OpenAI Baselines' settings; {})",
                if *baseline {
                    "standardised advantages over a linear value baseline"
                } else {
                    "standardised returns-to-go, no value baseline"
                }
            ),
        }
    }
}

/// Settings of one learning run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchPgOptions {
    /// n, the iterations.
    pub iterations: usize,
    /// m.
    pub batch: BatchSize,
    /// L.
    pub horizon: usize,
    /// α and the step rule.
    pub step: StepRule,
    /// The seed of every stream of the run.
    pub seed: u64,
}

/// What one iteration saw, before its update.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Iteration {
    /// i, from 0.
    pub iteration: usize,
    /// Environment steps of the gradient batches drawn before this one (the x-axis of
    /// Fig. 6.4); an independent batch is not counted.
    pub steps_before: u64,
    /// The mean return of batch i's episodes, an unbiased estimate of v(π_θi).
    pub mean_return: f64,
    /// v(π_θi) from the caller's evaluator (exact in the grid world), if any.
    pub value: Option<f64>,
    /// Sampling error and entropy of batch i (discrete spaces only).
    pub sampling_error: Option<SamplingError>,
    /// The mean weight of batch i's steps (1 for Monte Carlo).
    pub mean_weight: f64,
    /// KL̄(θ_i, θ_{i+1}) over batch i's states, measured, for trust-region steps (0 when the
    /// line search took no step); `None` for the other rules.
    pub step_kl: Option<f64>,
}

/// g = (1/m) Σ_j w_j q̂_j ∂/∂θ ln π_θ(A_j|S_j) over `batch` (w_j = 1 without `weights`).
///
/// For discrete states and actions the coefficients w_j q̂_j / m are summed per distinct
/// (s, a) first, so ∂ ln π is computed once per pair instead of once per step.
pub fn gradient(policy: &dyn Policy, batch: &Batch, weights: Option<&[f64]>) -> Vec<f64> {
    let m = batch.len().max(1) as f64;
    let q = batch.returns_to_go();
    let coef = |j: usize| weights.map_or(1.0, |w| w[j]) * q[j] / m;
    let mut grad = vec![0.0; policy.num_params()];
    let mut step = vec![0.0; policy.num_params()];
    let mut add = |c: f64, s: &Point, a: &Point| {
        if c != 0.0 {
            policy.grad_log_prob(s, a, &mut step);
            grad.iter_mut().zip(&step).for_each(|(g, d)| *g += c * d);
        }
    };
    let discrete = batch
        .pairs()
        .all(|(s, a)| s.as_discrete().is_some() && a.as_discrete().is_some());
    if discrete {
        let mut per_pair: std::collections::BTreeMap<(usize, usize), f64> = Default::default();
        for (j, (s, a)) in batch.pairs().enumerate() {
            if let (Some(s), Some(a)) = (s.as_discrete(), a.as_discrete()) {
                *per_pair.entry((s, a)).or_default() += coef(j);
            }
        }
        for ((s, a), c) in per_pair {
            add(c, &Point::Discrete(s), &Point::Discrete(a));
        }
    } else {
        for (j, (s, a)) in batch.pairs().enumerate() {
            add(coef(j), s, a);
        }
    }
    grad
}

/// θ ← θ + Δ of `rule` for gradient `grad`.
pub fn ascend(policy: &mut dyn Policy, grad: &[f64], rule: StepRule) {
    let scale = match rule {
        StepRule::Plain(alpha) => alpha,
        StepRule::Normalized(alpha) => {
            let norm = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
            if norm > 0.0 { alpha / norm } else { 0.0 }
        }
        StepRule::TrustRegion { .. } => 0.0,
    };
    if scale == 0.0 {
        return;
    }
    let theta: Vec<f64> = policy
        .params()
        .iter()
        .zip(grad)
        .map(|(p, g)| p + scale * g)
        .collect();
    policy.set_params(&theta);
}

/// w_j Â_j of the module's trust-region surrogate: Â the advantages `q` standardised (all 0
/// when they do not vary).
pub fn trust_region_coefficients(q: &[f64], weights: Option<&[f64]>) -> Vec<f64> {
    let n = q.len().max(1) as f64;
    let mean = q.iter().sum::<f64>() / n;
    let sd = (q.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    let scale = if sd > 0.0 { 1.0 / sd } else { 0.0 };
    q.iter()
        .enumerate()
        .map(|(j, x)| weights.map_or(1.0, |w| w[j]) * (x - mean) * scale)
        .collect()
}

/// θ ← θ_{i+1} by `rule` from batch i with weights `w`, and the baseline refitted where the
/// steps use it; the measured KL̄ of a trust-region step.
fn update(
    policy: &mut dyn TrustRegionPolicy,
    batch: &Batch,
    w: Option<&[f64]>,
    rule: StepRule,
    baseline: &mut LinearValueBaseline,
) -> Result<Option<f64>> {
    let StepRule::TrustRegion {
        max_kl,
        baseline: subtract,
    } = rule
    else {
        let grad = gradient(policy, batch, w);
        ascend(policy, &grad, rule);
        return Ok(None);
    };
    let advantages = if subtract {
        baseline.advantages(batch)
    } else {
        batch.returns_to_go().to_vec()
    };
    let coefficients = trust_region_coefficients(&advantages, w);
    let (observations, actions): (Vec<Point>, Vec<Point>) =
        batch.pairs().map(|(s, a)| (s.clone(), a.clone())).unzip();
    let surrogate = SurrogateBatch {
        observations: &observations,
        actions: &actions,
        coefficients: &coefficients,
    };
    let report = trust_region_step(policy, &surrogate, &TrustRegionOptions::with_max_kl(max_kl))?;
    if subtract {
        baseline.fit(batch);
    }
    Ok(Some(report.kl))
}

/// Salts of the second and third seeds of a run (independent batches, RANDOM weights).
const INDEPENDENT_SALT: u64 = 0x5EC0_1D1E;
const RANDOM_SALT: u64 = 0x5EC0_BA5E;

/// Runs `options.iterations` iterations of batch policy gradient with `estimator` from
/// `policy`'s parameters (updated in place), calling `value(π_θi)` at each iteration; returns
/// one [`Iteration`] per batch.
///
/// # Errors
/// A usage error for zero iterations, a zero batch or step size, or a π_φ class that does not
/// fit the domain; [`Error::Interrupted`] after Ctrl-C.
pub fn run<E: Environment>(
    env: &E,
    policy: &mut dyn TrustRegionPolicy,
    estimator: &Estimator,
    options: &BatchPgOptions,
    value: &dyn Fn(&dyn Policy) -> Option<f64>,
) -> Result<Vec<Iteration>> {
    let empty = matches!(options.batch, BatchSize::Episodes(0) | BatchSize::Steps(0));
    let alpha = match options.step {
        StepRule::Plain(a) | StepRule::Normalized(a) => a,
        StepRule::TrustRegion { max_kl, .. } => {
            TrustRegionOptions::with_max_kl(max_kl).validate()?;
            max_kl
        }
    };
    if options.iterations == 0 || empty || options.horizon == 0 || !alpha.is_finite() {
        return Err(Error::usage(
            "batch policy gradient needs iterations ≥ 1, a batch ≥ 1, L ≥ 1 and a finite step size",
        ));
    }
    let num_actions = match env.info().action {
        Space::Discrete { n } => Some(n),
        Space::Box { .. } => None,
    };
    let second_seed = options.seed ^ INDEPENDENT_SALT;
    let (mut next, mut next_second, mut steps_before) = (0, 0, 0);
    let mut baseline = LinearValueBaseline::new();
    let mut out = Vec::with_capacity(options.iterations);
    for iteration in 0..options.iterations {
        crate::progress::check()?;
        let (batch, after) = Batch::collect(
            env,
            policy,
            options.batch,
            options.horizon,
            options.seed,
            next,
        )?;
        next = after;
        let second = if estimator.needs_second_batch() {
            let (b, after) = Batch::collect(
                env,
                policy,
                options.batch,
                options.horizon,
                second_seed,
                next_second,
            )?;
            next_second = after;
            Some(b)
        } else {
            None
        };
        let mut rng = episode_rng(options.seed ^ RANDOM_SALT, iteration as u64);
        let w = weights(estimator, policy, &batch, second.as_ref(), &mut rng)?;
        let error = match num_actions {
            Some(n) => sampling_error(policy, &batch, n)?,
            None => None,
        };
        let mut record = Iteration {
            iteration,
            steps_before,
            mean_return: batch.mean_return(),
            value: value(policy),
            sampling_error: error,
            mean_weight: w
                .as_ref()
                .map_or(1.0, |w| w.iter().sum::<f64>() / w.len().max(1) as f64),
            step_kl: None,
        };
        steps_before += batch.len() as u64;
        record.step_kl = update(policy, &batch, w.as_deref(), options.step, &mut baseline)?;
        out.push(record);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::env::EnvRng;
    use crate::learn::rollout::Episode;
    use crate::learn::sec::PhiModel;
    use crate::policies::softmax::SoftmaxPolicy;
    use rand::SeedableRng;

    /// The SEC weights with π_φ by counts.
    fn sec_counts(policy: &dyn Policy, batch: &Batch) -> Vec<f64> {
        let mut rng = EnvRng::seed_from_u64(0);
        let sec = Estimator::Sec(PhiModel::Counts);
        weights(&sec, policy, batch, None, &mut rng)
            .unwrap()
            .unwrap()
    }

    /// The gradient step by step, without the per-pair grouping.
    fn per_step(policy: &dyn Policy, batch: &Batch, w: Option<&[f64]>) -> Vec<f64> {
        let m = batch.len() as f64;
        let mut grad = vec![0.0; policy.num_params()];
        let mut d = vec![0.0; policy.num_params()];
        for (j, (s, a)) in batch.pairs().enumerate() {
            policy.grad_log_prob(s, a, &mut d);
            let c = w.map_or(1.0, |w| w[j]) * batch.returns_to_go()[j] / m;
            grad.iter_mut().zip(&d).for_each(|(g, x)| *g += c * x);
        }
        grad
    }

    #[test]
    fn sec_with_counts_is_monte_carlo_when_frequencies_equal_pi_theta() {
        // π_θ(·|0) = (1/4, 3/4), π_θ(·|1) = (1/2, 1/2). The batch takes action 1 in state 0
        // three times out of four and each action once in state 1: π_𝒯 = π_θ exactly, so
        // every SEC weight is 1 and g_sec = g_mc.
        let policy = SoftmaxPolicy::new(&[vec![0.0, 3f64.ln()], vec![0.5, 0.5]], 1.0).unwrap();
        let batch = Batch::new(
            vec![
                Episode::discrete(&[0, 1, 0], &[1, 0, 0], &[1.0, -2.0, 5.0]),
                Episode::discrete(&[0, 1, 0], &[1, 1, 1], &[3.0, 0.5, -1.0]),
            ],
            1.0,
        )
        .unwrap();
        let w = sec_counts(&policy, &batch);
        for x in &w {
            assert!((x - 1.0).abs() < 1e-15, "{w:?}");
        }
        let mc = gradient(&policy, &batch, None);
        let sec = gradient(&policy, &batch, Some(&w));
        assert!(mc.iter().any(|g| g.abs() > 0.1), "{mc:?}");
        for (a, b) in mc.iter().zip(&sec) {
            assert!((a - b).abs() < 1e-15, "{mc:?} vs {sec:?}");
        }
        // And the per-pair grouping is the per-step sum.
        for (a, b) in mc.iter().zip(&per_step(&policy, &batch, None)) {
            assert!((a - b).abs() < 1e-14);
        }
    }

    #[test]
    fn sec_with_counts_takes_the_exact_expectation_over_actions() {
        // Claim 6.1: with all actions seen, g_sec = Σ_s d_𝒯(s) Σ_a π_θ(a|s) q̄(s, a) ∇ ln π(a|s)
        // whatever the frequencies. One state, π_θ = (1/4, 3/4), actions 0, 0, 0, 1 with
        // returns 4, 2, 0 (q̄(0) = 2) and 8 (q̄(1) = 8).
        let policy = SoftmaxPolicy::new(&[vec![0.0, 3f64.ln()]], 1.0).unwrap();
        let batch = Batch::new(
            vec![
                Episode::discrete(&[0], &[0], &[4.0]),
                Episode::discrete(&[0], &[0], &[2.0]),
                Episode::discrete(&[0], &[0], &[0.0]),
                Episode::discrete(&[0], &[1], &[8.0]),
            ],
            1.0,
        )
        .unwrap();
        let w = sec_counts(&policy, &batch);
        let g = gradient(&policy, &batch, Some(&w));
        // ∇ ln π(0) = (3/4, −3/4), ∇ ln π(1) = (−1/4, 1/4):
        // 1/4 · 2 · 3/4 + 3/4 · 8 · (−1/4) = 3/8 − 3/2 = −9/8 on θ_0, +9/8 on θ_1.
        assert!(
            (g[0] + 1.125).abs() < 1e-14 && (g[1] - 1.125).abs() < 1e-14,
            "{g:?}"
        );
        // Monte Carlo weights by π_𝒯 = (3/4, 1/4) instead: 3/4 · 2 · 3/4 − 1/4 · 8 · 1/4 = 5/8.
        let mc = gradient(&policy, &batch, None);
        assert!((mc[0] - 0.625).abs() < 1e-14, "{mc:?}");
    }

    #[test]
    fn trust_region_coefficients_standardise_the_returns_by_hand() {
        // q = (1, 2, 3): q̄ = 2, s_q = √(2/3), Â = (−√1.5, 0, √1.5); times w = (1, 2, ½).
        let c = trust_region_coefficients(&[1.0, 2.0, 3.0], Some(&[1.0, 2.0, 0.5]));
        let r = 1.5f64.sqrt();
        for (got, want) in c.iter().zip([-r, 0.0, 0.5 * r]) {
            assert!((got - want).abs() < 1e-15, "{c:?}");
        }
        assert_eq!(trust_region_coefficients(&[4.0, 4.0], None), vec![0.0, 0.0]);
    }

    #[test]
    fn trust_region_steps_keep_their_kl_bound_and_learn_the_lds() {
        use crate::domains::lds::{self, Lds};
        use crate::learn::sec::PhiModel;
        use crate::policies::features::{FeatureMap, FeatureSpec};
        use crate::policies::gaussian::GaussianLinearPolicy;
        // From W = 0, σ = 1 the batches' mean return is about −29; 20 TRPO steps of ε = 0.01
        // bring it to about −10 without the baseline (measured: −9.5 over 4 trials), further
        // with it.
        let env = Lds::default();
        let features = FeatureMap::new(&FeatureSpec::Identity { dim: 4 }).unwrap();
        let max_kl = 0.01;
        for baseline in [true, false] {
            let options = BatchPgOptions {
                iterations: 20,
                batch: BatchSize::Steps(1000),
                horizon: lds::HORIZON,
                step: StepRule::TrustRegion { max_kl, baseline },
                seed: 3,
            };
            for estimator in [
                Estimator::MonteCarlo,
                Estimator::Sec(PhiModel::LeastSquares(features.clone())),
            ] {
                let mut policy =
                    GaussianLinearPolicy::zeros(features.clone(), &[0.0, 0.0], true).unwrap();
                let runs = run(&env, &mut policy, &estimator, &options, &|_| None).unwrap();
                let kls: Vec<f64> = runs.iter().map(|it| it.step_kl.unwrap()).collect();
                assert!(
                    kls.iter().all(|&kl| (0.0..=max_kl).contains(&kl)),
                    "{kls:?}"
                );
                let taken = kls.iter().filter(|&&kl| kl > 0.0).count();
                assert!(taken >= 15, "{taken} steps of 20 taken: {kls:?}");
                let first = runs[0].mean_return;
                let last = runs[17..].iter().map(|it| it.mean_return).sum::<f64>() / 3.0;
                assert!(
                    last > first + 10.0,
                    "{estimator}, baseline {baseline}: {first} → {last}"
                );
            }
        }
    }

    #[test]
    fn the_value_baseline_is_refitted_and_changes_the_later_steps() {
        use crate::domains::lds::{self, Lds};
        use crate::policies::features::{FeatureMap, FeatureSpec};
        use crate::policies::gaussian::GaussianLinearPolicy;
        // Batch 0's advantages are its returns-to-go either way (v̂ = 0 before any fit); from
        // batch 1 on, a baseline fitted on batch 0 changes them, so θ_2 differs.
        let features = FeatureMap::new(&FeatureSpec::Identity { dim: 4 }).unwrap();
        let theta = |iterations, baseline| {
            let options = BatchPgOptions {
                iterations,
                batch: BatchSize::Steps(1000),
                horizon: lds::HORIZON,
                step: StepRule::TrustRegion {
                    max_kl: 0.01,
                    baseline,
                },
                seed: 8,
            };
            let mut policy =
                GaussianLinearPolicy::zeros(features.clone(), &[0.0, 0.0], true).unwrap();
            run(
                &Lds::default(),
                &mut policy,
                &Estimator::MonteCarlo,
                &options,
                &|_| None,
            )
            .unwrap();
            policy.params()
        };
        assert_eq!(theta(1, true), theta(1, false));
        assert_ne!(theta(2, true), theta(2, false));
    }

    #[test]
    fn trust_region_steps_keep_their_kl_bound_on_the_cartpole_network() {
        use crate::domains::cartpole::CartPole;
        use crate::domains::env::EnvRng;
        use crate::learn::sec::PhiModel;
        use crate::learn::sec_network::NetworkFit;
        use crate::policies::mlp::{Activation, Mlp};
        use crate::policies::softmax_mlp::SoftmaxMlpPolicy;
        let env = CartPole::with_horizon(200).unwrap();
        let max_kl = 0.001;
        let options = BatchPgOptions {
            iterations: 4,
            batch: BatchSize::Steps(200),
            horizon: 200,
            step: StepRule::TrustRegion {
                max_kl,
                baseline: true,
            },
            seed: 5,
        };
        let sec = Estimator::Sec(PhiModel::LastLayer(NetworkFit::default()));
        let mut rng = EnvRng::seed_from_u64(9);
        let net = Mlp::glorot(&[4, 32, 32, 2], Activation::Tanh, &mut rng).unwrap();
        let mut policy = SoftmaxMlpPolicy::new(net).unwrap();
        let before = policy.params();
        let runs = run(&env, &mut policy, &sec, &options, &|_| None).unwrap();
        for it in &runs {
            let kl = it.step_kl.unwrap();
            assert!((0.0..=max_kl).contains(&kl), "{kl}");
        }
        assert!(runs.iter().any(|it| it.step_kl.unwrap() > 0.0));
        assert_ne!(policy.params(), before);
    }

    #[test]
    fn normalised_steps_have_length_alpha() {
        let mut policy = SoftmaxPolicy::new(&[vec![0.0, 0.0]], 1.0).unwrap();
        let close = |p: &SoftmaxPolicy, want: [f64; 2]| {
            let got = p.params();
            assert!(
                (got[0] - want[0]).abs() < 1e-15 && (got[1] - want[1]).abs() < 1e-15,
                "{got:?}"
            );
        };
        // ‖(3, 4)‖ = 5: Δ = 2 · (3, 4) / 5.
        ascend(&mut policy, &[3.0, 4.0], StepRule::Normalized(2.0));
        close(&policy, [1.2, 1.6]);
        ascend(&mut policy, &[0.0, 0.0], StepRule::Normalized(2.0));
        close(&policy, [1.2, 1.6]);
        ascend(&mut policy, &[1.0, -1.0], StepRule::Plain(0.5));
        close(&policy, [1.7, 1.1]);
    }
}
