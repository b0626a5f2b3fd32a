//! The episodes of one BPG iteration as log rows: each step with π_θ(A_t|S_t) of the behavior
//! policy that sampled it (`behavior_prob`), π_e(A_t|S_t) (`eval_prob`) and the importance
//! weights ρ_t; and the writer of the ripe log that holds every iteration's rows, so that
//! `ripe estimate` on it reproduces BPG's running estimate.

use rayon::prelude::*;

use crate::domains::env::EnvInfo;
use crate::domains::sample::{column_for, push};
use crate::io::Steps;
use crate::learn::rollout::Episode;
use crate::policies::Policy;
use crate::weights::StepWeights;

/// A batch of episodes as rows, with episode boundaries and weights.
#[derive(Debug, Clone, PartialEq)]
pub struct Collected {
    /// The rows, episode ids numbered from the batch's first episode.
    pub steps: Steps,
    /// Episode `i` is rows `offsets[i]..offsets[i + 1]`.
    pub offsets: Vec<usize>,
    /// ρ_t = Π_{j≤t} π_e(A_j|S_j) / π_θ(A_j|S_j) per row.
    pub rho: Vec<f64>,
}

impl Collected {
    /// The rows of `episodes` (ids `first_episode`, `first_episode + 1`, …) sampled by
    /// `behavior`, weighted towards `eval`.
    pub fn new(
        info: &EnvInfo,
        episodes: &[Episode],
        first_episode: u64,
        behavior: &dyn Policy,
        eval: &dyn Policy,
    ) -> Self {
        let probs: Vec<(Vec<f64>, Vec<f64>)> = episodes
            .par_iter()
            .map(|e| {
                let pairs = e.observations.iter().zip(&e.actions);
                pairs
                    .map(|(o, a)| (behavior.prob(o, a), eval.prob(o, a)))
                    .unzip()
            })
            .collect();
        let rows: usize = episodes.iter().map(|e| e.rewards.len()).sum();
        let mut states = column_for(&info.observation, rows);
        let mut actions = column_for(&info.action, rows);
        let mut steps = Steps {
            episode: Vec::with_capacity(rows),
            step: Vec::with_capacity(rows),
            reward: Vec::with_capacity(rows),
            ..Steps::default()
        };
        let (mut behavior_prob, mut eval_prob) = (Vec::with_capacity(rows), Vec::new());
        let mut terminal = Vec::with_capacity(rows);
        let mut offsets = vec![0];
        for (id, (e, (b, p))) in (first_episode..).zip(episodes.iter().zip(probs)) {
            let n = e.rewards.len();
            steps.episode.extend(std::iter::repeat_n(id as i64, n));
            steps.step.extend(0..n as i64);
            steps.reward.extend_from_slice(&e.rewards);
            e.observations.iter().for_each(|o| push(&mut states, o));
            e.actions.iter().for_each(|a| push(&mut actions, a));
            terminal.extend((0..n).map(|t| e.terminal && t + 1 == n));
            behavior_prob.extend(b);
            eval_prob.extend(p);
            offsets.push(steps.episode.len());
        }
        let rho = StepWeights::from_probs(eval_prob.clone(), &behavior_prob, &offsets).rho;
        steps.state = Some(states);
        steps.action = Some(actions);
        steps.behavior_prob = Some(behavior_prob);
        steps.eval_prob = Some(eval_prob);
        steps.terminal = Some(terminal);
        Collected {
            steps,
            offsets,
            rho,
        }
    }

    /// Number of episodes.
    pub fn episodes(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Rows of episode `i`.
    pub fn range(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i]..self.offsets[i + 1]
    }
}
