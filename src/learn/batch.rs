//! One batch 𝒯 = {(S_j, A_j)}_{j=1}^m of a batch policy gradient method (Section 2.3,
//! Algorithm 1 step 2): the episodes the current policy ran, their steps as plain columns (so
//! Chapter 5's π_D fitters in [`crate::ris`] read them as they read a log), and the return
//! estimate q̂(S_j, A_j, ·) of every step.
//!
//! # Formula
//! q̂_j = Σ_{t'≥t} γ^{t'} R_{t'} for step j = (episode i, time t): the observed discounted sum
//! of rewards following A_t in S_t (footnote 6 of Section 2.3, eq. 2.1).

use super::rollout::{Episode, rollouts};
use crate::domains::env::{Environment, Point};
use crate::error::{Error, Result};
use crate::io::{Episodes, StepsView, Values, ValuesRef};
use crate::policies::Policy;

/// A borrowed view of an owned column.
fn values(v: &Values) -> ValuesRef<'_> {
    match v {
        Values::Discrete(ids) => ValuesRef::Discrete(ids),
        Values::Vector { dim, data } => ValuesRef::Vector { dim: *dim, data },
    }
}

/// How much one batch holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BatchSize {
    /// This many whole episodes (the grid world's 10 trajectories, Mountain Car's 100–800).
    Episodes(u64),
    /// Whole episodes until at least this many steps (the LDS's 1000 steps, Cart Pole's 200).
    Steps(usize),
}

/// The episodes of one batch, flattened.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    episodes: Vec<Episode>,
    states: Values,
    actions: Values,
    /// The ordinal of each step's episode.
    episode_ids: Vec<i64>,
    offsets: Vec<usize>,
    returns_to_go: Vec<f64>,
    gamma: f64,
}

impl Batch {
    /// The batch of `episodes` under discount γ.
    ///
    /// # Errors
    /// [`Error::Internal`] when the episodes mix discrete and vector points or vector lengths
    /// (an environment gives one kind).
    pub fn new(episodes: Vec<Episode>, gamma: f64) -> Result<Batch> {
        let columns = |pick: fn(&Episode) -> &Vec<Point>| -> Result<Values> {
            let mut points = episodes.iter().flat_map(|e| pick(e).iter());
            let Some(first) = points.clone().next() else {
                return Ok(Values::Discrete(Vec::new()));
            };
            let mixed = || Error::Internal("a batch mixes discrete and vector points".into());
            match first {
                Point::Discrete(_) => points
                    .map(|p| match p {
                        Point::Discrete(i) => i64::try_from(*i).map_err(|_| mixed()),
                        Point::Vector(_) => Err(mixed()),
                    })
                    .collect::<Result<Vec<i64>>>()
                    .map(Values::Discrete),
                Point::Vector(v) => {
                    let dim = v.len();
                    let mut data = Vec::new();
                    for p in points.by_ref() {
                        match p {
                            Point::Vector(v) if v.len() == dim => data.extend_from_slice(v),
                            _ => return Err(mixed()),
                        }
                    }
                    Ok(Values::Vector { dim, data })
                }
            }
        };
        let states = columns(|e| &e.observations)?;
        let actions = columns(|e| &e.actions)?;
        let mut offsets = vec![0];
        let mut episode_ids = Vec::new();
        let mut returns_to_go = Vec::new();
        for (i, e) in episodes.iter().enumerate() {
            episode_ids.extend(std::iter::repeat_n(i as i64, e.rewards.len()));
            returns_to_go.extend(e.returns_to_go(gamma));
            offsets.push(returns_to_go.len());
        }
        Ok(Batch {
            episodes,
            states,
            actions,
            episode_ids,
            offsets,
            returns_to_go,
            gamma,
        })
    }

    /// m episodes' worth of `policy` in `env` (see [`BatchSize`]), episodes numbered from
    /// `first` on the streams of `seed`; returns the batch and the number of the next unused
    /// episode.
    ///
    /// # Errors
    /// As [`Batch::new`].
    pub fn collect<E: Environment>(
        env: &E,
        policy: &dyn Policy,
        size: BatchSize,
        horizon: usize,
        seed: u64,
        first: u64,
    ) -> Result<(Batch, u64)> {
        let gamma = env.info().gamma;
        match size {
            BatchSize::Episodes(n) => {
                let episodes = rollouts(env, policy, horizon, seed, first, n);
                Ok((Batch::new(episodes, gamma)?, first + n))
            }
            BatchSize::Steps(m) => {
                let (mut episodes, mut next, mut steps) = (Vec::new(), first, 0);
                while steps < m {
                    // As many episodes as would fill the rest at full length, at least one.
                    let count = ((m - steps) / horizon.max(1)).max(1) as u64;
                    let more = rollouts(env, policy, horizon, seed, next, count);
                    next += count;
                    let added: usize = more.iter().map(|e| e.rewards.len()).sum();
                    if added == 0 {
                        return Err(Error::Internal(
                            "episodes of length 0 cannot fill a batch of steps".into(),
                        ));
                    }
                    steps += added;
                    episodes.extend(more);
                }
                Ok((Batch::new(episodes, gamma)?, next))
            }
        }
    }

    /// m, the number of steps.
    pub fn len(&self) -> usize {
        self.returns_to_go.len()
    }

    /// Whether the batch has no steps.
    pub fn is_empty(&self) -> bool {
        self.returns_to_go.is_empty()
    }

    /// The episodes.
    pub fn episodes(&self) -> &[Episode] {
        &self.episodes
    }

    /// q̂_j for every step j, in step order.
    pub fn returns_to_go(&self) -> &[f64] {
        &self.returns_to_go
    }

    /// The mean discounted return g(H) of the batch's episodes (NaN for no episodes).
    pub fn mean_return(&self) -> f64 {
        let n = self.episodes.len() as f64;
        self.episodes
            .iter()
            .map(|e| e.discounted_return(self.gamma))
            .sum::<f64>()
            / n
    }

    /// (S_j, A_j) for every step j, in step order.
    pub fn pairs(&self) -> impl Iterator<Item = (&Point, &Point)> {
        self.episodes
            .iter()
            .flat_map(|e| e.observations.iter().zip(&e.actions))
    }

    /// The steps as a log's [`Episodes`] (states, actions and rewards; file 0, row 0 on), for
    /// the fitters of [`crate::ris`].
    pub fn view(&self) -> Episodes<'_> {
        Episodes {
            steps: StepsView {
                file: 0,
                first_row: 0,
                episode: &self.episode_ids,
                step: &[],
                reward: &[],
                state: Some(values(&self.states)),
                action: Some(values(&self.actions)),
                behavior_prob: None,
                eval_prob: None,
                terminal: None,
            },
            offsets: self.offsets.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_and_returns_to_go_by_hand() {
        // γ = 0.5: episode 0 rewards (1, 2, 4) → q̂ = (1 + 1 + 1, 1 + 1, 1) = (3, 2, 1);
        // episode 1 reward (8) → q̂ = 8.
        let batch = Batch::new(
            vec![
                Episode::discrete(&[0, 1, 2], &[1, 0, 1], &[1.0, 2.0, 4.0]),
                Episode::discrete(&[0], &[0], &[8.0]),
            ],
            0.5,
        )
        .unwrap();
        assert_eq!(batch.len(), 4);
        assert_eq!(batch.returns_to_go(), &[3.0, 2.0, 1.0, 8.0]);
        assert_eq!(batch.mean_return(), (3.0 + 8.0) / 2.0);
        let view = batch.view();
        assert_eq!(view.offsets, vec![0, 3, 4]);
        assert_eq!(view.steps.episode, &[0, 0, 0, 1]);
        assert_eq!(
            view.steps.state,
            Some(ValuesRef::Discrete(&[0, 1, 2, 0][..]))
        );
        assert_eq!(
            view.steps.action,
            Some(ValuesRef::Discrete(&[1, 0, 1, 0][..]))
        );
    }

    #[test]
    fn mixed_points_are_refused() {
        let mut e = Episode::discrete(&[0, 1], &[0, 0], &[0.0, 0.0]);
        e.observations[1] = Point::Vector(vec![1.0]);
        assert!(Batch::new(vec![e], 1.0).is_err());
    }
}
