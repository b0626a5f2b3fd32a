//! Parallel policy search (Algorithm 3, Section 4.3) with the trust-region steps of
//! Appendix F.2 for both policies, and the same on-policy trust-region learner (TRPO) as its
//! baseline (Section 4.4.1.3, Fig. 4.2).
//!
//! # Formula
//! Each iteration samples m trajectories H_j ~ π_θb (Algorithm 3, line 3; θ_b = θ at the start,
//! line 1), computes ρ_j = IS(π_θ, H_j, π_θb) from the logged behavior probabilities, and takes
//! - the target step (line 4, eq. F.1): maximise (1/N) Σ_t π_θ'(a_t|s_t)/π_θ(a_t|s_t) · ρ_j q̂_t
//!   subject to KL̄(θ, θ') ≤ ε, q̂_t the reward to go;
//! - the behavior step (line 5, eq. F.2): with ρ'_j the weights of the *updated* θ (the order of
//!   Algorithm 3's lines), maximise (1/N) Σ_t π_θb'(a_t|s_t)/π_θb(a_t|s_t) · (ρ'_j g(H_j))²
//!   subject to KL̄(θ_b, θ_b') ≤ ε_b — its gradient at θ_b' = θ_b is the behavior policy gradient
//!   (Theorem 3.1), the direction that lowers the variance of IS(π_θ, H, π_θb) g(H).
//!
//! TRPO is the same loop with θ_b = θ throughout: ρ_j = 1 and only the target step.
//! Both use [`super::trust_region::trust_region_step`] (N = all steps of the batch).

use super::fisher::TrustRegionPolicy;
use super::rollout::rollouts;
use super::sampled::{SampledBatch, iteration_seed};
use super::trust_region::{StepReport, SurrogateBatch, TrustRegionOptions, trust_region_step};
use std::fmt::Write as _;

use crate::domains::env::{EnvInfo, Environment, Space};
use crate::error::{Error, Result};
use crate::policies::Policy;
use crate::policies::features::FeatureMap;
use crate::policies::linear_softmax::LinearSoftmaxPolicy;
use crate::policy::PolicySpec;

/// Which learner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Learner {
    /// Parallel policy search: off-policy target steps from an adapted behavior policy.
    Pps,
    /// On-policy trust-region policy optimisation.
    Trpo,
}

impl Learner {
    /// The name in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Learner::Pps => "pps",
            Learner::Trpo => "trpo",
        }
    }
}

/// Settings of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PpsOptions {
    /// Iterations.
    pub iterations: usize,
    /// m, trajectories per iteration.
    pub episodes: u64,
    /// L.
    pub horizon: usize,
    /// The target step (ε).
    pub target: TrustRegionOptions,
    /// The behavior step (ε_b); unused by TRPO.
    pub behavior: TrustRegionOptions,
    /// Monte Carlo episodes of π_θ for the value recorded each iteration (not learning data).
    pub eval_episodes: u64,
    /// The seed of every stream of the run.
    pub seed: u64,
}

impl PpsOptions {
    /// Checks the settings.
    ///
    /// # Errors
    /// A usage error for zero iterations, trajectories or horizon, or invalid step options.
    pub fn validate(&self) -> Result<()> {
        if self.iterations == 0 || self.episodes == 0 || self.horizon == 0 {
            return Err(Error::usage(
                "iterations, trajectories per iteration and the horizon must be at least 1",
            ));
        }
        self.target.validate()?;
        self.behavior.validate()
    }
}

/// One iteration of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct IterationRecord {
    /// 1, 2, …
    pub iteration: usize,
    /// v(π_θ) of the target that the batch was collected for, by Monte Carlo (NaN without
    /// evaluation episodes).
    pub value: f64,
    /// The mean return of the sampled batch (of π_θb).
    pub batch_return: f64,
    /// The mean ρ_j of the target step.
    pub mean_weight: f64,
    /// The target step.
    pub target_step: StepReport,
    /// The behavior step (TRPO: none).
    pub behavior_step: StepReport,
    /// θ when the batch was sampled.
    pub target_params: Vec<f64>,
    /// θ_b, which sampled the batch.
    pub behavior_params: Vec<f64>,
}

/// Section 4.4.1's policy class at its start: a softmax over the domain's discrete actions with
/// logits linear in (1, observation), every weight zero (the uniform policy).
///
/// # Errors
/// A usage error for a domain whose observations are not vectors or whose actions are not
/// discrete.
pub fn initial_policy(info: &EnvInfo) -> Result<LinearSoftmaxPolicy> {
    let (Space::Box { low, .. }, Space::Discrete { n }) = (&info.observation, &info.action) else {
        return Err(Error::usage(format!(
            "{} does not have vector observations and discrete actions",
            info.name
        )));
    };
    LinearSoftmaxPolicy::uniform(FeatureMap::identity(low.len()), *n, 1.0).map_err(Error::usage)
}

/// The linear softmax policy of a policy file.
///
/// # Errors
/// A usage error for another kind of policy or an invalid one.
pub fn linear_softmax(spec: &PolicySpec) -> Result<LinearSoftmaxPolicy> {
    let PolicySpec::LinearSoftmax {
        features,
        weights,
        temperature,
    } = spec
    else {
        return Err(Error::usage(format!(
            "the learners of Chapter 4 take a linear_softmax policy, not {}",
            spec.kind()
        )));
    };
    LinearSoftmaxPolicy::new(
        FeatureMap::new(features).map_err(Error::usage)?,
        weights,
        *temperature,
    )
    .map_err(Error::usage)
}

/// The records as CSV: `iteration,value,batch_return,mean_weight,target_kl,target_accepted,
/// behavior_kl,behavior_accepted`, one row per iteration, prefixed by `learner` and `trial`.
pub fn records_csv(runs: &[(Learner, usize, &[IterationRecord])]) -> String {
    let mut s = String::from(
        "learner,trial,iteration,value,batch_return,mean_weight,target_kl,target_accepted,behavior_kl,behavior_accepted\n",
    );
    for (learner, trial, records) in runs {
        for r in records.iter() {
            let _ = writeln!(
                s,
                "{},{trial},{},{},{},{},{},{},{},{}",
                learner.name(),
                r.iteration,
                r.value,
                r.batch_return,
                r.mean_weight,
                r.target_step.kl,
                r.target_step.accepted,
                r.behavior_step.kl,
                r.behavior_step.accepted
            );
        }
    }
    s
}

/// The mean of `x` (NaN when empty).
fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// v(π) by `episodes` Monte Carlo episodes of the evaluation streams of `seed` (the same
/// streams every iteration, so successive values differ by the policy, not the draws).
pub fn evaluate<E: Environment>(
    env: &E,
    policy: &dyn Policy,
    horizon: usize,
    episodes: u64,
    seed: u64,
) -> f64 {
    if episodes == 0 {
        return f64::NAN;
    }
    let gamma = env.info().gamma;
    let returns: Vec<f64> = rollouts(env, policy, horizon, seed, 0, episodes)
        .iter()
        .map(|e| e.discounted_return(gamma))
        .collect();
    mean(&returns)
}

/// The behavior step of eq. F.2 on `batch` (sampled by `behavior`) for the target `target`.
///
/// # Errors
/// Those of [`trust_region_step`].
pub fn behavior_step<P: TrustRegionPolicy>(
    behavior: &mut P,
    target: &dyn Policy,
    batch: &SampledBatch,
    options: &TrustRegionOptions,
) -> Result<StepReport> {
    let squared: Vec<f64> = batch
        .weights(target)
        .iter()
        .zip(batch.returns())
        .map(|(w, g)| (w * g).powi(2))
        .collect();
    let coefficients = batch.per_step(&squared);
    let surrogate = SurrogateBatch {
        observations: &batch.observations,
        actions: &batch.actions,
        coefficients: &coefficients,
    };
    trust_region_step(behavior, &surrogate, options)
}

/// The target step of eq. F.1 with off-policy returns ρ_j q̂_t; returns it and the mean ρ_j.
fn target_step<P: TrustRegionPolicy>(
    target: &mut P,
    batch: &SampledBatch,
    options: &TrustRegionOptions,
) -> Result<(StepReport, f64)> {
    let weights = batch.weights(target);
    let coefficients: Vec<f64> = batch
        .per_step(&weights)
        .iter()
        .zip(batch.reward_to_go())
        .map(|(w, q)| w * q)
        .collect();
    let surrogate = SurrogateBatch {
        observations: &batch.observations,
        actions: &batch.actions,
        coefficients: &coefficients,
    };
    let report = trust_region_step(target, &surrogate, options)?;
    Ok((report, mean(&weights)))
}

/// Runs `learner` from `target`'s parameters (updated in place), handing every sampled batch to
/// `on_batch` (to keep it as a log) and returning one record per iteration.
///
/// # Errors
/// A usage error for invalid options; [`Error::Interrupted`] after Ctrl-C; whatever
/// `on_batch` returns.
pub fn learn<E: Environment, P: TrustRegionPolicy + Clone>(
    env: &E,
    learner: Learner,
    target: &mut P,
    options: &PpsOptions,
    mut on_batch: impl FnMut(&SampledBatch) -> Result<()>,
) -> Result<Vec<IterationRecord>> {
    options.validate()?;
    let eval_seed = iteration_seed(options.seed, u64::MAX >> 1);
    let mut behavior = target.clone();
    let mut records = Vec::with_capacity(options.iterations);
    for it in 0..options.iterations {
        crate::progress::check()?;
        if learner == Learner::Trpo {
            behavior = target.clone();
        }
        let value = evaluate(
            env,
            target,
            options.horizon,
            options.eval_episodes,
            eval_seed,
        );
        let first = it as i64 * options.episodes as i64;
        let batch = SampledBatch::sample(
            env,
            (&behavior, &*target),
            options.horizon,
            iteration_seed(options.seed, it as u64),
            (first, options.episodes),
        )?;
        on_batch(&batch)?;
        let (target_params, behavior_params) = (target.params(), behavior.params());
        let (target_report, mean_weight) = target_step(target, &batch, &options.target)?;
        let behavior_report = match learner {
            Learner::Pps => behavior_step(&mut behavior, &*target, &batch, &options.behavior)?,
            Learner::Trpo => StepReport::default(),
        };
        records.push(IterationRecord {
            iteration: it + 1,
            value,
            batch_return: mean(&batch.returns()),
            mean_weight,
            target_step: target_report,
            behavior_step: behavior_report,
            target_params,
            behavior_params,
        });
    }
    Ok(records)
}

/// Behavior policy search for a fixed target (the "optimized π_b" of Table 4.1): `iterations`
/// behavior steps of eq. F.2 from `behavior`, each on `episodes` fresh trajectories of the
/// current behavior policy; returns the steps.
///
/// # Errors
/// Those of [`behavior_step`]; [`Error::Interrupted`] after Ctrl-C.
pub fn optimize_behavior<E: Environment, P: TrustRegionPolicy>(
    env: &E,
    target: &dyn Policy,
    behavior: &mut P,
    (iterations, episodes, horizon): (usize, u64, usize),
    options: &TrustRegionOptions,
    seed: u64,
) -> Result<Vec<StepReport>> {
    let mut reports = Vec::with_capacity(iterations);
    for it in 0..iterations {
        crate::progress::check()?;
        let batch = SampledBatch::sample(
            env,
            (&*behavior, target),
            horizon,
            iteration_seed(seed, it as u64),
            (it as i64 * episodes as i64, episodes),
        )?;
        reports.push(behavior_step(behavior, target, &batch, options)?);
    }
    Ok(reports)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::cartpole::CartPole;
    use crate::policies::features::FeatureMap;
    use crate::policies::linear_softmax::LinearSoftmaxPolicy;

    fn uniform() -> LinearSoftmaxPolicy {
        LinearSoftmaxPolicy::uniform(FeatureMap::identity(4), 2, 1.0).unwrap()
    }

    fn options(iterations: usize, seed: u64) -> PpsOptions {
        PpsOptions {
            iterations,
            episodes: 40,
            horizon: 25,
            target: TrustRegionOptions::with_max_kl(0.01),
            behavior: TrustRegionOptions::with_max_kl(0.01),
            eval_episodes: 0,
            seed,
        }
    }

    #[test]
    fn pps_weights_use_the_behavior_policy_that_sampled_each_batch() {
        let env = CartPole::default();
        let mut target = uniform();
        let mut batches = Vec::new();
        let records = learn(&env, Learner::Pps, &mut target, &options(4, 5), |b| {
            batches.push(b.clone());
            Ok(())
        })
        .unwrap();
        let with = |params: &[f64]| {
            let mut p = uniform();
            p.set_params(params);
            p
        };
        for (k, (r, batch)) in records.iter().zip(&batches).enumerate().skip(1) {
            let (sampler, theta) = (with(&r.behavior_params), with(&r.target_params));
            // The log's behavior_prob is the sampling policy's.
            for t in 0..batch.steps() {
                let p = sampler.prob(&batch.observations[t], &batch.actions[t]);
                assert!((batch.behavior_prob()[t] - p).abs() < 1e-15);
            }
            // The weights of the target step are π_θ / π_θb of that sampler…
            let mean_weight_under = |b: &LinearSoftmaxPolicy| -> f64 {
                let w: Vec<f64> = (0..batch.episodes())
                    .map(|j| {
                        (batch.offsets[j]..batch.offsets[j + 1])
                            .map(|t| {
                                let (s, a) = (&batch.observations[t], &batch.actions[t]);
                                theta.prob(s, a) / b.prob(s, a)
                            })
                            .product::<f64>()
                    })
                    .collect();
                mean(&w)
            };
            let hand = mean_weight_under(&sampler);
            assert!((r.mean_weight / hand - 1.0).abs() < 1e-12, "iteration {k}");
            // …and not of the behavior policy after its update (the next iteration's sampler).
            if let Some(next) = records.get(k + 1) {
                assert!(r.behavior_step.accepted);
                let wrong = mean_weight_under(&with(&next.behavior_params));
                assert!((r.mean_weight / wrong - 1.0).abs() > 1e-6);
            }
        }
        // PPS moved the behavior policy away from the target.
        let last = records.last().unwrap();
        assert_ne!(last.behavior_params, last.target_params);
    }

    #[test]
    fn trpo_samples_with_the_target_and_its_weights_are_one() {
        let env = CartPole::default();
        let mut target = uniform();
        let records = learn(&env, Learner::Trpo, &mut target, &options(3, 2), |_| Ok(())).unwrap();
        for r in &records {
            assert_eq!(r.behavior_params, r.target_params);
            assert!((r.mean_weight - 1.0).abs() < 1e-12);
            assert!(r.target_step.kl <= 0.01);
        }
    }

    #[test]
    fn same_seed_same_run() {
        let env = CartPole::default();
        let run = || {
            let mut t = uniform();
            let o = PpsOptions {
                eval_episodes: 20,
                ..options(3, 9)
            };
            learn(&env, Learner::Pps, &mut t, &o, |_| Ok(())).unwrap()
        };
        assert_eq!(run(), run());
    }

    /// Over 8 seeds, 30 iterations of either learner raise the mean return of L = 25 Cart Pole
    /// from the uniform policy's (about 19) by more than 1.5 in every run.
    #[test]
    fn both_learners_improve_cart_pole() {
        let env = CartPole::default();
        for learner in [Learner::Trpo, Learner::Pps] {
            for seed in 0..8 {
                let mut t = uniform();
                let start = evaluate(&env, &t, 25, 400, 77);
                learn(&env, learner, &mut t, &options(30, seed), |_| Ok(())).unwrap();
                let end = evaluate(&env, &t, 25, 400, 77);
                assert!(
                    end > start + 1.5,
                    "{} seed {seed}: {start} -> {end}",
                    learner.name()
                );
            }
        }
    }
}
