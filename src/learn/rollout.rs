//! Episodes of a policy in an environment: the unit both policy-search methods consume.

use rayon::prelude::*;

use crate::domains::env::{Environment, Point};
use crate::domains::sample::{episode_rng, run_episode};
use crate::policies::Policy;

/// One episode: observations, actions and rewards of its steps.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Episode {
    /// S_t.
    pub observations: Vec<Point>,
    /// A_t.
    pub actions: Vec<Point>,
    /// R_t.
    pub rewards: Vec<f64>,
    /// True when the last step was a terminal transition (false when it stopped at L).
    pub terminal: bool,
}

impl Episode {
    /// g(H) = Σ_t γ^t R_t.
    pub fn discounted_return(&self, gamma: f64) -> f64 {
        crate::estimators::discounted_sum(&self.rewards, gamma)
    }

    /// An episode of discrete states and actions (for tests).
    #[cfg(test)]
    pub(crate) fn discrete(states: &[usize], actions: &[usize], rewards: &[f64]) -> Episode {
        Episode {
            observations: states.iter().map(|&s| Point::Discrete(s)).collect(),
            actions: actions.iter().map(|&a| Point::Discrete(a)).collect(),
            rewards: rewards.to_vec(),
            terminal: false,
        }
    }

    /// G_t = Σ_{t'≥t} γ^{t'} R_{t'} for every t: the return from t, discounted from the start
    /// of the episode as in eq. (2.1).
    pub fn returns_to_go(&self, gamma: f64) -> Vec<f64> {
        let mut g: Vec<f64> = crate::estimators::discounted(&self.rewards, gamma).collect();
        for t in (0..g.len().saturating_sub(1)).rev() {
            g[t] += g[t + 1];
        }
        g
    }
}

/// Runs `policy` for one episode of at most `horizon` steps on the stream of `episode` under
/// `seed`.
pub fn rollout<E: Environment>(
    env: &E,
    policy: &dyn Policy,
    horizon: usize,
    seed: u64,
    episode: u64,
) -> Episode {
    let info = env.info();
    let mut rng = episode_rng(seed, episode);
    let mut out = Episode::default();
    let (mut obs, mut action) = (info.observation.point(), info.action.point());
    run_episode(
        env,
        policy,
        horizon,
        &mut rng,
        (&mut obs, &mut action),
        |obs, action, _, tr| {
            out.observations.push(obs.clone());
            out.actions.push(action.clone());
            out.rewards.push(tr.reward);
            out.terminal = tr.terminal;
        },
    );
    out
}

/// Episodes `first..first + count` of `policy`, in parallel, in episode order.
pub fn rollouts<E: Environment>(
    env: &E,
    policy: &dyn Policy,
    horizon: usize,
    seed: u64,
    first: u64,
    count: u64,
) -> Vec<Episode> {
    (first..first + count)
        .into_par_iter()
        .map(|e| rollout(env, policy, horizon, seed, e))
        .collect()
}
