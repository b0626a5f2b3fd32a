//! A batch of trajectories sampled online by a behavior policy, kept both as a ripe log (its
//! `behavior_prob` the probability under the policy that sampled each step, its `eval_prob`
//! the target policy's at sampling time, so `ripe estimate` can analyse it) and as the per-step
//! quantities the off-policy learners of Chapter 4 weight.
//!
//! # Formula
//! For episode j of the batch with steps t = 0 … L_j − 1: g(H_j) = Σ_t γ^t R_t;
//! the reward to go q̂_t = Σ_{t' ≥ t} γ^{t'} R_{t'} (Appendix F.2, "the sum of rewards following
//! taking action a in state s", discounted from the episode's start as in [`super::reinforce`]);
//! the importance weight of a target π_θ, IS(π_θ, H_j, π_b) = ρ_j = Π_t π_θ(A_t|S_t) / b_t,
//! with b_t the *logged* `behavior_prob` (Section 2.2.3.1) — never a behavior policy's current
//! probabilities, which change once it is updated.

use rand::Rng;

use crate::domains::env::{Environment, Point};
use crate::domains::sample::{SampleOptions, episode_rng, sample};
use crate::error::{Error, Result};
use crate::io::{Steps, Values};
use crate::policies::Policy;

/// A sampled batch: the log and its steps as points.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledBatch {
    /// The steps as a ripe log chunk, episode ids from the batch's first id.
    pub log: Steps,
    /// S_t.
    pub observations: Vec<Point>,
    /// A_t.
    pub actions: Vec<Point>,
    /// Episode boundaries: episode j is rows `offsets[j]..offsets[j + 1]`.
    pub offsets: Vec<usize>,
    /// γ.
    pub gamma: f64,
}

/// The seed of the episodes of iteration `iteration` of a run seeded `seed`: a draw from a
/// stream of its own, so that iterations do not share episodes.
pub fn iteration_seed(seed: u64, iteration: u64) -> u64 {
    episode_rng(seed, u64::MAX - iteration).next_u64()
}

/// The point of row `i` of a state or action column.
fn point_at(values: &Values, i: usize) -> Point {
    match values {
        Values::Discrete(v) => Point::Discrete(usize::try_from(v[i]).unwrap_or(usize::MAX)),
        Values::Vector { dim, data } => Point::Vector(data[i * dim..(i + 1) * dim].to_vec()),
    }
}

impl SampledBatch {
    /// `episodes` episodes of `behavior` (at most `horizon` steps each) from the streams of
    /// `seed`, with `target`'s probabilities in the log's `eval_prob`; episode ids start at
    /// `first_episode`.
    ///
    /// # Errors
    /// An internal error when the sampler returns no state or action column.
    pub fn sample<E: Environment>(
        env: &E,
        (behavior, target): (&dyn Policy, &dyn Policy),
        horizon: usize,
        seed: u64,
        (first_episode, episodes): (i64, u64),
    ) -> Result<SampledBatch> {
        let options = SampleOptions {
            episodes,
            horizon,
            seed,
        };
        let mut parts: Vec<Steps> = Vec::new();
        sample(env, behavior, Some(target), &options, |part| {
            parts.push(part);
            Ok(())
        })?;
        let mut parts = parts.into_iter();
        let mut log = parts.next().unwrap_or_default();
        for part in parts {
            if !log.append(part.as_view()) {
                return Err(Error::Internal(
                    "sampled chunks with different columns".into(),
                ));
            }
        }
        log.episode.iter_mut().for_each(|e| *e += first_episode);
        let (Some(states), Some(actions)) = (&log.state, &log.action) else {
            return Err(Error::Internal(
                "the sampler wrote no state or action".into(),
            ));
        };
        let observations = (0..log.len()).map(|i| point_at(states, i)).collect();
        let actions = (0..log.len()).map(|i| point_at(actions, i)).collect();
        let mut offsets = vec![0];
        offsets.extend((1..log.len()).filter(|&i| log.episode[i] != log.episode[i - 1]));
        if !log.is_empty() {
            offsets.push(log.len());
        }
        Ok(SampledBatch {
            log,
            observations,
            actions,
            offsets,
            gamma: env.info().gamma,
        })
    }

    /// Number of episodes m.
    pub fn episodes(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Number of steps N.
    pub fn steps(&self) -> usize {
        self.observations.len()
    }

    /// The logged π_b(A_t|S_t).
    pub fn behavior_prob(&self) -> &[f64] {
        self.log.behavior_prob.as_deref().unwrap_or(&[])
    }

    /// Rows of episode j.
    fn rows(&self) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        self.offsets.windows(2).map(|w| w[0]..w[1])
    }

    /// g(H_j) per episode.
    pub fn returns(&self) -> Vec<f64> {
        self.rows()
            .map(|r| crate::estimators::discounted_sum(&self.log.reward[r], self.gamma))
            .collect()
    }

    /// q̂_t per step.
    pub fn reward_to_go(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.steps());
        for r in self.rows() {
            let start = out.len();
            out.extend(crate::estimators::discounted(
                &self.log.reward[r],
                self.gamma,
            ));
            for t in (start..out.len().saturating_sub(1)).rev() {
                out[t] += out[t + 1];
            }
        }
        out
    }

    /// ln ρ_j per episode for the target `target`, against the logged behavior probabilities.
    pub fn log_weights(&self, target: &dyn Policy) -> Vec<f64> {
        let b = self.behavior_prob();
        self.rows()
            .map(|r| {
                r.map(|t| target.log_prob(&self.observations[t], &self.actions[t]) - b[t].ln())
                    .sum()
            })
            .collect()
    }

    /// ρ_j per episode.
    pub fn weights(&self, target: &dyn Policy) -> Vec<f64> {
        self.log_weights(target).into_iter().map(f64::exp).collect()
    }

    /// Spreads one value per episode over its steps.
    pub fn per_step(&self, per_episode: &[f64]) -> Vec<f64> {
        self.rows()
            .zip(per_episode)
            .flat_map(|(r, &v)| std::iter::repeat_n(v, r.len()))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::cartpole::CartPole;
    use crate::policies::features::FeatureMap;
    use crate::policies::linear_softmax::LinearSoftmaxPolicy;

    fn policy(w: f64) -> LinearSoftmaxPolicy {
        let rows = [vec![0.0, 0.0, 0.0, w, 0.0], vec![0.0, 0.0, 0.0, -w, 0.0]];
        LinearSoftmaxPolicy::new(FeatureMap::identity(4), &rows, 1.0).unwrap()
    }

    #[test]
    fn the_log_holds_the_sampling_probabilities_and_the_weights_use_them() {
        let env = CartPole::default();
        let (b, e) = (policy(2.0), policy(-1.0));
        let batch = SampledBatch::sample(&env, (&b, &e), 25, 3, (100, 20)).unwrap();
        assert_eq!(batch.episodes(), 20);
        assert_eq!(batch.log.episode[0], 100);
        assert_eq!(*batch.log.episode.last().unwrap(), 119);
        for t in 0..batch.steps() {
            let (s, a) = (&batch.observations[t], &batch.actions[t]);
            assert!((batch.behavior_prob()[t] - b.prob(s, a)).abs() < 1e-15);
            assert!((batch.log.eval_prob.as_ref().unwrap()[t] - e.prob(s, a)).abs() < 1e-15);
        }
        let w = batch.weights(&e);
        for (j, r) in batch.rows().enumerate() {
            let hand: f64 = r
                .map(|t| {
                    let (s, a) = (&batch.observations[t], &batch.actions[t]);
                    e.prob(s, a) / b.prob(s, a)
                })
                .product();
            assert!((w[j] / hand - 1.0).abs() < 1e-12, "episode {j}");
        }
        // Cart Pole pays 1 per step: q̂ counts down from the episode's length to 1.
        let q = batch.reward_to_go();
        for r in batch.rows() {
            let len = r.len() as f64;
            for (k, t) in r.enumerate() {
                assert_eq!(q[t], len - k as f64);
            }
        }
    }
}
