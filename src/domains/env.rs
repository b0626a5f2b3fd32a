//! The environment interface every domain implements, used by the log generator and, later, by
//! the learners and the simulator; and exact finite-horizon values for tabular MDPs.
//!
//! An episode is `reset`, then up to L (`EnvInfo::horizon`) calls of `observe` → policy →
//! `step`, stopping early when `step` reports a terminal transition (Section 2.1: after the
//! terminal state the agent receives zero reward until L).

use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::policy::TabularPolicy;

/// The random number generator every environment and policy draws from (one stream per
/// episode, see [`super::sample::episode_rng`]).
pub type EnvRng = ChaCha8Rng;

/// An observation or an action: a discrete id or a vector of reals.
#[derive(Debug, Clone, PartialEq)]
pub enum Point {
    /// A discrete id.
    Discrete(usize),
    /// A real vector.
    Vector(Vec<f64>),
}

impl Point {
    /// The id, for a discrete point.
    pub fn as_discrete(&self) -> Option<usize> {
        match self {
            Point::Discrete(i) => Some(*i),
            Point::Vector(_) => None,
        }
    }

    /// The vector, for a real point.
    pub fn as_vector(&self) -> Option<&[f64]> {
        match self {
            Point::Discrete(_) => None,
            Point::Vector(v) => Some(v),
        }
    }

    /// The vector for writing, turning the point into a vector of `dim` zeros if it was not
    /// one of that length (a reusable buffer for `observe` and `sample`).
    pub fn vector_mut(&mut self, dim: usize) -> &mut Vec<f64> {
        if !matches!(self, Point::Vector(v) if v.len() == dim) {
            *self = Point::Vector(vec![0.0; dim]);
        }
        match self {
            Point::Vector(v) => v,
            Point::Discrete(_) => unreachable!("just made a vector"),
        }
    }
}

/// A set of observations or actions.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Space {
    /// Ids 0..n.
    Discrete {
        /// Number of ids.
        n: usize,
    },
    /// Real vectors with these bounds per coordinate (±∞ where unbounded).
    Box {
        /// Lower bounds.
        low: Vec<f64>,
        /// Upper bounds.
        high: Vec<f64>,
    },
}

impl Space {
    /// A box of `dim` unbounded coordinates.
    pub fn unbounded(dim: usize) -> Space {
        Space::Box {
            low: vec![f64::NEG_INFINITY; dim],
            high: vec![f64::INFINITY; dim],
        }
    }

    /// Vector length (1 for a discrete space).
    pub fn dim(&self) -> usize {
        match self {
            Space::Discrete { .. } => 1,
            Space::Box { low, .. } => low.len(),
        }
    }

    /// True for a discrete space.
    pub fn is_discrete(&self) -> bool {
        matches!(self, Space::Discrete { .. })
    }

    /// A point of this space to reuse as a buffer.
    pub fn point(&self) -> Point {
        match self {
            Space::Discrete { .. } => Point::Discrete(0),
            Space::Box { low, .. } => Point::Vector(vec![0.0; low.len()]),
        }
    }
}

/// What a domain is: its spaces, horizon, discount and the constants it fixes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnvInfo {
    /// The name `ripe generate` knows it by.
    pub name: String,
    /// Observation space.
    pub observation: Space,
    /// Action space.
    pub action: Space,
    /// L.
    pub horizon: usize,
    /// γ.
    pub gamma: f64,
    /// Every constant the domain fixes, for `ripe generate --list` and the log's provenance.
    pub constants: Vec<(String, String)>,
}

/// What one transition returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// R_t.
    pub reward: f64,
    /// True when the transition ends the episode.
    pub terminal: bool,
}

/// An episodic environment driven with an explicit RNG.
pub trait Environment: Sync {
    /// The full internal state (may hold more than the observation).
    type State: Clone + Send;
    /// Spaces, horizon, discount, constants.
    fn info(&self) -> EnvInfo;
    /// S_0.
    fn reset(&self, rng: &mut EnvRng) -> Self::State;
    /// Writes the observation of `state` into `out`.
    fn observe(&self, state: &Self::State, out: &mut Point);
    /// Applies `action`, moving `state` to S_{t+1}.
    fn step(&self, state: &mut Self::State, action: &Point, rng: &mut EnvRng) -> Transition;
}

/// One outcome of a tabular transition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// S_{t+1}.
    pub next: usize,
    /// Its probability.
    pub prob: f64,
    /// The reward of this outcome.
    pub reward: f64,
    /// True when the outcome ends the episode.
    pub terminal: bool,
}

/// A finite MDP whose dynamics are known exactly, so values can be solved for.
pub trait TabularMdp: Send + Sync {
    /// |S|.
    fn num_states(&self) -> usize;
    /// |A|.
    fn num_actions(&self) -> usize;
    /// d_0 as (state, probability).
    fn initial(&self) -> Vec<(usize, f64)>;
    /// P(·|s, a) with rewards.
    fn outcomes(&self, state: usize, action: usize) -> Vec<Outcome>;
}

/// v(π) = Σ_s d_0(s) v(s, 0) by finite-horizon dynamic programming over t = L−1 … 0, with
/// v(·, L) = 0 and no future after a terminal outcome (Section 2.1).
pub fn exact_value(
    mdp: &(impl TabularMdp + ?Sized),
    policy: &TabularPolicy,
    gamma: f64,
    horizon: usize,
) -> f64 {
    let (ns, na) = (mdp.num_states(), mdp.num_actions());
    let outcomes: Vec<Vec<Outcome>> = (0..ns * na).map(|i| mdp.outcomes(i / na, i % na)).collect();
    let mut v_next = vec![0.0; ns];
    for _ in 0..horizon {
        let v: Vec<f64> = (0..ns)
            .map(|s| {
                policy
                    .row(s)
                    .iter()
                    .enumerate()
                    .filter(|(_, p)| **p > 0.0)
                    .map(|(a, &pa)| {
                        let q: f64 = outcomes[s * na + a]
                            .iter()
                            .map(|o| {
                                o.prob
                                    * (o.reward
                                        + if o.terminal {
                                            0.0
                                        } else {
                                            gamma * v_next[o.next]
                                        })
                            })
                            .sum();
                        pa * q
                    })
                    .sum()
            })
            .collect();
        v_next = v;
    }
    mdp.initial().iter().map(|&(s, p)| p * v_next[s]).sum()
}
