//! Off-policy REINFORCE (eq. 4.2, Section 4.1) and the step-size line search of Section 4.4.1.1.
//!
//! # Formula
//! From m trajectories H_j ~ π_b with returns g(H_j) and ρ_j = IS(π_θ, H_j, π_b) (the logged
//! behavior probabilities, [`super::batch`]):
//! ĝ = (1/m) Σ_j ρ_j g(H_j) Σ_{t=0}^{L−1} ∇θ ln π_θ(A_t^j | S_t^j),
//! eq. 4.2 with the return g(H) of eq. 4.1 (the printed eq. 4.2 and Algorithm 3, line 4, drop
//! it; without it the expectation is ∇ of Σ_H π_θ(H) = 1, i.e. zero). With π_b = π_θ, ρ_j = 1
//! and ĝ is on-policy REINFORCE without a baseline.
//!
//! The line search: α = 10⁻⁴, then doubled until v(π_{θ + α ĝ}) decreases; the step taken is
//! the largest α of the highest value tried. A tie continues the search: on fixed evaluation
//! streams a tiny step often changes no action and so leaves v exactly unchanged. v is a Monte Carlo estimate on fixed evaluation streams (common
//! random numbers), not learning data.

use super::pps::evaluate;
use super::sampled::{SampledBatch, iteration_seed};
use crate::domains::env::Environment;
use crate::error::{Error, Result};
use crate::policies::Policy;

/// The first step size the line search tries (Section 4.4.1.1).
pub const FIRST_STEP_SIZE: f64 = 1e-4;
/// The most doublings the line search tries.
pub const MAX_DOUBLINGS: usize = 40;

/// ĝ of the module's formula.
pub fn off_policy_gradient(target: &dyn Policy, batch: &SampledBatch) -> Vec<f64> {
    let n = target.num_params();
    let weights = batch.weights(target);
    let returns = batch.returns();
    let mut grad = vec![0.0; n];
    let mut score = vec![0.0; n];
    let mut sum = vec![0.0; n];
    for (j, (w, g)) in weights.iter().zip(&returns).enumerate() {
        sum.fill(0.0);
        for t in batch.offsets[j]..batch.offsets[j + 1] {
            target.grad_log_prob(&batch.observations[t], &batch.actions[t], &mut score);
            sum.iter_mut().zip(&score).for_each(|(s, x)| *s += x);
        }
        let c = w * g;
        grad.iter_mut().zip(&sum).for_each(|(gr, s)| *gr += c * s);
    }
    let inv = 1.0 / batch.episodes().max(1) as f64;
    grad.iter_mut().for_each(|g| *g *= inv);
    grad
}

/// How v(π) is estimated during a line search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// L.
    pub horizon: usize,
    /// Monte Carlo episodes per value.
    pub episodes: u64,
    /// The seed of the evaluation streams.
    pub seed: u64,
}

/// The result of a line search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineSearch {
    /// The α taken.
    pub step_size: f64,
    /// v(π_{θ + α ĝ}) at it.
    pub value: f64,
    /// Values computed.
    pub evaluations: usize,
}

/// θ + α ĝ.
fn stepped<P: Policy + Clone>(policy: &P, grad: &[f64], alpha: f64) -> P {
    let theta: Vec<f64> = policy
        .params()
        .iter()
        .zip(grad)
        .map(|(t, g)| t + alpha * g)
        .collect();
    let mut p = policy.clone();
    p.set_params(&theta);
    p
}

/// The line search of the module's formula along `grad` from `policy`.
pub fn line_search<E: Environment, P: Policy + Clone>(
    env: &E,
    policy: &P,
    grad: &[f64],
    eval: &Evaluation,
) -> LineSearch {
    let value = |alpha: f64| {
        let p = stepped(policy, grad, alpha);
        evaluate(env, &p, eval.horizon, eval.episodes, eval.seed)
    };
    let mut best = LineSearch {
        step_size: FIRST_STEP_SIZE,
        value: value(FIRST_STEP_SIZE),
        evaluations: 1,
    };
    for _ in 0..MAX_DOUBLINGS {
        let alpha = 2.0 * best.step_size;
        let v = value(alpha);
        best.evaluations += 1;
        if v.is_nan() || v < best.value {
            break;
        }
        best.step_size = alpha;
        best.value = v;
    }
    best
}

/// Where each iteration's trajectories come from.
#[derive(Debug, Clone, Copy)]
pub enum Source<'a> {
    /// One batch of π_b, reused every iteration (Section 4.4.1.2's off-policy learner).
    Fixed(&'a SampledBatch),
    /// `episodes` fresh trajectories of the current π_θ per iteration, from the streams of
    /// `seed` (on-policy REINFORCE).
    OnPolicy {
        /// m.
        episodes: u64,
        /// The seed.
        seed: u64,
    },
}

/// One iteration of [`reinforce_with_line_search`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// 1, 2, …
    pub iteration: usize,
    /// The α taken.
    pub step_size: f64,
    /// v(π_θ) after the step.
    pub value: f64,
}

/// `iterations` steps of REINFORCE (eq. 4.2) with the line-searched step size, from `target`
/// (updated in place); every fresh on-policy batch goes to `on_batch`.
///
/// # Errors
/// A usage error for a fixed batch with no episodes; [`Error::Interrupted`] after Ctrl-C;
/// whatever sampling or `on_batch` returns.
pub fn reinforce_with_line_search<E: Environment, P: Policy + Clone>(
    env: &E,
    target: &mut P,
    source: Source<'_>,
    (iterations, eval): (usize, &Evaluation),
    mut on_batch: impl FnMut(&SampledBatch) -> Result<()>,
) -> Result<Vec<StepRecord>> {
    if let Source::Fixed(b) = source
        && b.episodes() == 0
    {
        return Err(Error::usage("the off-policy batch holds no episodes"));
    }
    let mut records = Vec::with_capacity(iterations);
    for it in 0..iterations {
        crate::progress::check()?;
        let fresh;
        let batch = match source {
            Source::Fixed(b) => b,
            Source::OnPolicy { episodes, seed } => {
                let first = it as i64 * episodes as i64;
                let s = iteration_seed(seed, it as u64);
                fresh = SampledBatch::sample(
                    env,
                    (&*target, &*target),
                    eval.horizon,
                    s,
                    (first, episodes),
                )?;
                on_batch(&fresh)?;
                &fresh
            }
        };
        let grad = off_policy_gradient(&*target, batch);
        let search = line_search(env, &*target, &grad, eval);
        *target = stepped(&*target, &grad, search.step_size);
        records.push(StepRecord {
            iteration: it + 1,
            step_size: search.step_size,
            value: search.value,
        });
    }
    Ok(records)
}

/// The records as CSV: `iteration,step_size,value`.
pub fn records_csv(records: &[StepRecord]) -> String {
    let mut s = String::from("iteration,step_size,value\n");
    for r in records {
        s.push_str(&format!("{},{},{}\n", r.iteration, r.step_size, r.value));
    }
    s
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

    #[test]
    fn on_policy_data_gives_reinforce_and_weights_scale_each_episode() {
        let env = CartPole::default();
        let target = uniform();
        let batch = SampledBatch::sample(&env, (&target, &target), 25, 4, (0, 10)).unwrap();
        // By hand: (1/m) Σ_j g_j Σ_t ∇ ln π(A_t|S_t), ρ = 1.
        let g = batch.returns();
        let mut hand = vec![0.0; target.num_params()];
        let mut score = vec![0.0; target.num_params()];
        assert_eq!(g.len(), batch.episodes());
        for (gj, span) in g.iter().zip(batch.offsets.windows(2)) {
            for t in span[0]..span[1] {
                target.grad_log_prob(&batch.observations[t], &batch.actions[t], &mut score);
                hand.iter_mut()
                    .zip(&score)
                    .for_each(|(h, s)| *h += gj * s / 10.0);
            }
        }
        let grad = off_policy_gradient(&target, &batch);
        for (a, b) in grad.iter().zip(&hand) {
            assert!((a - b).abs() < 1e-12);
        }
        // A different target reweights: the estimate changes.
        let mut other = uniform();
        other.set_params(&[0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, -0.5, 0.0]);
        assert_ne!(off_policy_gradient(&other, &batch), grad);
    }

    /// The expected off-policy gradient is the on-policy one: over 20 000 episodes of a
    /// behavior policy, ĝ at the uniform target is within 4 standard errors of REINFORCE's
    /// estimate on 20 000 on-policy episodes in the direction that matters (the θ̇ weight).
    #[test]
    fn off_policy_gradient_is_unbiased() {
        let env = CartPole::default();
        let target = uniform();
        let mut behavior = uniform();
        behavior.set_params(&[0.0, 0.0, 0.0, 0.3, 0.1, 0.0, 0.0, 0.0, -0.3, -0.1]);
        // ρ_j g_j Σ_t ∂ ln π_θ(A_t|S_t)/∂θ_k per episode: ĝ_k is their mean.
        let per_episode = |b: &SampledBatch, k: usize| -> Vec<f64> {
            let (w, g) = (b.weights(&target), b.returns());
            let mut score = vec![0.0; target.num_params()];
            (0..b.episodes())
                .map(|j| {
                    let sum: f64 = (b.offsets[j]..b.offsets[j + 1])
                        .map(|t| {
                            target.grad_log_prob(&b.observations[t], &b.actions[t], &mut score);
                            score[k]
                        })
                        .sum();
                    w[j] * g[j] * sum
                })
                .collect()
        };
        let stats = |x: &[f64]| {
            let m = x.iter().sum::<f64>() / x.len() as f64;
            let v = x.iter().map(|y| (y - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64;
            (m, (v / x.len() as f64).sqrt())
        };
        let off = SampledBatch::sample(&env, (&behavior, &target), 25, 11, (0, 20_000)).unwrap();
        let on = SampledBatch::sample(&env, (&target, &target), 25, 12, (0, 20_000)).unwrap();
        // θ_{1,θ̇}: the weight of the pole's angular velocity for pushing right.
        let k = 9;
        let (m_off, se_off) = stats(&per_episode(&off, k));
        let (m_on, se_on) = stats(&per_episode(&on, k));
        assert!(
            m_on > 10.0 * se_on,
            "the true gradient is clearly non-zero: {m_on} ± {se_on}"
        );
        let z = (m_off - m_on) / (se_off.powi(2) + se_on.powi(2)).sqrt();
        assert!(z.abs() < 4.0, "off {m_off} ± {se_off}, on {m_on} ± {se_on}");
    }

    #[test]
    fn line_search_doubles_while_the_value_rises() {
        let env = CartPole::default();
        let mut target = uniform();
        let eval = Evaluation {
            horizon: 25,
            episodes: 300,
            seed: 1,
        };
        let start = evaluate(&env, &target, 25, 300, 1);
        let records = reinforce_with_line_search(
            &env,
            &mut target,
            Source::OnPolicy {
                episodes: 50,
                seed: 3,
            },
            (3, &eval),
            |_| Ok(()),
        )
        .unwrap();
        for r in &records {
            // α = 10⁻⁴ · 2^k for some k.
            let k = (r.step_size / FIRST_STEP_SIZE).log2();
            assert!((k - k.round()).abs() < 1e-9);
        }
        let end = evaluate(&env, &target, 25, 300, 1);
        assert!((records[2].value - end).abs() < 1e-12);
        assert!(end > start + 1.0, "{start} -> {end}");
    }
}
