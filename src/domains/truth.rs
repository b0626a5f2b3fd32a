//! Ground truth by simulation: v(π) as the average discounted return of Monte Carlo rollouts,
//! for domains whose dynamics are not known in closed form (or to check those that are against
//! [`super::env::exact_value`]).
//!
//! # Formula
//! v̂(π) = (1/n) Σ_{i=1..n} g(H_i), with g(H) = Σ_{t=0}^{L−1} γ^t R_t (Section 2.1; the sum
//! stops at a terminal transition) and H_i ~ π run in the environment; its standard error is
//! s/√n, s² = Σ_i (g(H_i) − v̂)² / (n − 1).
//!
//! Episode i draws from its own stream, [`episode_rng`]`(seed, i)`, in the order the log
//! sampler uses (reset, then per step the policy's draws and the environment's), so a log
//! sampled with the same seed holds the same episodes. Episodes are cut into fixed chunks whose
//! moments are merged in chunk order, so the result is bit-identical whatever the thread count.

use rayon::prelude::*;

use super::env::{EnvInfo, Environment};
use super::sample::{episode_rng, run_episode};
use crate::estimators::accumulate::MeanVar;
use crate::policies::Policy;

/// Episodes per parallel chunk; chunks are merged in order.
const CHUNK_EPISODES: u64 = 1024;

/// What one simulated episode gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rollout {
    /// g(H) = Σ_t γ^t R_t.
    pub discounted_return: f64,
    /// Steps taken (≤ L).
    pub steps: usize,
    /// True when a terminal transition ended it before L.
    pub terminated: bool,
}

/// Episode `episode` of `policy` under `seed`, as the log sampler would draw it.
pub fn rollout<E: Environment>(env: &E, policy: &dyn Policy, seed: u64, episode: u64) -> Rollout {
    rollout_with(env, policy, &env.info(), seed, episode)
}

fn rollout_with<E: Environment>(
    env: &E,
    policy: &dyn Policy,
    info: &EnvInfo,
    seed: u64,
    episode: u64,
) -> Rollout {
    let (mut obs, mut action) = (info.observation.point(), info.action.point());
    let mut rng = episode_rng(seed, episode);
    let mut out = Rollout {
        discounted_return: 0.0,
        steps: 0,
        terminated: false,
    };
    let mut discount = 1.0;
    run_episode(
        env,
        policy,
        info.horizon,
        &mut rng,
        (&mut obs, &mut action),
        |_, _, _, tr| {
            out.discounted_return += discount * tr.reward;
            discount *= info.gamma;
            out.steps += 1;
            out.terminated = tr.terminal;
        },
    );
    out
}

/// v̂(π) and its standard error over `episodes` rollouts (episodes 0..n of `seed`), in
/// parallel; bit-identical whatever the thread count.
pub fn monte_carlo_value<E: Environment>(
    env: &E,
    policy: &dyn Policy,
    episodes: u64,
    seed: u64,
) -> (f64, f64) {
    let info = env.info();
    let chunks = episodes.div_ceil(CHUNK_EPISODES);
    let parts: Vec<MeanVar> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            let mut m = MeanVar::default();
            let first = c * CHUNK_EPISODES;
            for e in first..(first + CHUNK_EPISODES).min(episodes) {
                m.add(rollout_with(env, policy, &info, seed, e).discounted_return);
            }
            m
        })
        .collect();
    let mut total = MeanVar::default();
    for p in &parts {
        total.merge(p);
    }
    (
        total.mean().unwrap_or(f64::NAN),
        total.std_error().unwrap_or(f64::NAN),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::gridworld::{Gridworld, toward_goal};
    use crate::domains::sample::{SampleOptions, sample};
    use crate::policy::TabularPolicy;

    #[test]
    fn same_bits_whatever_the_threads() {
        let world = Gridworld::new(0.1).unwrap();
        let pi = toward_goal(0.5).to_table().unwrap();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| monte_carlo_value(&world, &pi, 5_000, 3))
        };
        let (one, two, four) = (run(1), run(2), run(4));
        assert_eq!(one.0.to_bits(), two.0.to_bits());
        assert_eq!(one.1.to_bits(), two.1.to_bits());
        assert_eq!(one.0.to_bits(), four.0.to_bits());
        assert_ne!(one, monte_carlo_value(&world, &pi, 5_000, 4));
    }

    #[test]
    fn rollouts_are_the_sampled_episodes() {
        // The same seed gives the episodes a log holds: their returns agree.
        let world = Gridworld::new(0.2).unwrap();
        let pi = TabularPolicy::from_rows(&vec![vec![0.25; 4]; 16]).unwrap();
        let options = SampleOptions {
            episodes: 300,
            horizon: 100,
            seed: 9,
        };
        let mut returns = vec![0.0; 300];
        let mut steps = vec![0usize; 300];
        sample(&world, &pi, None, &options, |s| {
            for (e, r) in s.episode.iter().zip(&s.reward) {
                returns[*e as usize] += r;
                steps[*e as usize] += 1;
            }
            Ok(())
        })
        .unwrap();
        for e in 0..300 {
            let r = rollout(&world, &pi, 9, e);
            assert_eq!(
                (r.discounted_return, r.steps),
                (returns[e as usize], steps[e as usize])
            );
        }
        let (mean, _) = monte_carlo_value(&world, &pi, 300, 9);
        assert!((mean - returns.iter().sum::<f64>() / 300.0).abs() < 1e-9);
    }

    #[test]
    fn no_episodes_is_undefined() {
        let world = Gridworld::new(0.0).unwrap();
        let pi = toward_goal(0.0).to_table().unwrap();
        assert!(monte_carlo_value(&world, &pi, 0, 0).0.is_nan());
    }
}
