//! `mountain-car`: the discretized Mountain Car of Section 6.4.1.2 and Appendix F.4.1, on the
//! dynamics of Sutton and Barto (1998).
//!
//! # Formula
//! One simulator update with action a ∈ {0 = push left, 1 = none, 2 = push right}:
//! v ← clip(v + 0.001 (a − 1) − 0.0025 cos(3 x), −0.07, 0.07), x ← clip(x + v, −1.2, 0.5),
//! and v ← 0 when x reaches the left bound −1.2. The goal is x ≥ 0.5. Each decision holds its
//! action for 4 updates (F.4.1, after Jiang and Li 2016 and Thomas 2015), stopping early at
//! the goal; the decision pays −1 and, if the goal was reached, ends the episode. L = 100
//! decisions, γ = 1. S_0 has x uniform in [−0.6, −0.4) and v = 0 (Sutton and Barto).
//!
//! The agent observes only the cell of a grid over position × velocity: position bin
//! ⌊(x + 1.2) / 1.7 · B_x⌋ and velocity bin ⌊(v + 0.07) / 0.14 · B_v⌋ (each clamped to its
//! range), id = B_v · (position bin) + (velocity bin). The observation is not Markov, so there
//! is no [`super::env::TabularMdp`]: the truth is Monte Carlo
//! ([`super::truth::monte_carlo_value`]).
//!
//! Constants the text leaves open, and what we chose:
//! - Bins: B_x = 6 position × B_v = 8 velocity = 48 observations, the counts Section 6.4.1.2
//!   gives (its "4292 discrete states" does not match 6 × 8; we follow the bin counts). Other
//!   counts through [`MountainCar::new`].
//! - Position range [−1.2, 0.5], Sutton and Barto's (Section 6.4.1.2 writes [−1.2, 0.6]; the
//!   goal at 0.5 ends the episode, so positions beyond it are never observed).
//! - Reward −1 for every decision, the one that reaches the goal included; after it the
//!   episode is over (F.4.1: "−1 except in a terminal state, when it is 0"), so v(π) is minus
//!   the expected number of decisions, capped at L.
//! - The dynamics are deterministic: `step` draws nothing from the RNG; `reset` draws one
//!   uniform for x.
//! - π_e ([`MountainCar::eval_policy`]): push in the direction of the velocity (right when
//!   the velocity bin's centre is ≥ 0) with probability 1 − ε, each other action with ε/2,
//!   ε = [`EVAL_EPSILON`] = 0.1. It reaches the goal in 34.4 decisions on average (measured:
//!   34.36 ± 0.05 over 20,000 episodes; with ε = 0 it takes 30.7), F.4.1's "sub-optimal policy
//!   that solves the task in approximately 35 steps", and its every action has probability
//!   ≥ 0.05. π_b is uniform.

use rand::RngExt;

use super::env::{EnvInfo, EnvRng, Environment, Point, Space, Transition};
use crate::policy::TabularPolicy;

/// Left bound of the position.
pub const MIN_POSITION: f64 = -1.2;
/// Right bound of the position, and the goal.
pub const MAX_POSITION: f64 = 0.5;
/// Bound on |velocity|.
pub const MAX_SPEED: f64 = 0.07;
/// The acceleration per unit of (a − 1).
pub const FORCE: f64 = 0.001;
/// The gravity coefficient of −cos(3x).
pub const GRAVITY: f64 = 0.0025;
/// Simulator updates per decision (Appendix F.4.1).
pub const ACTION_REPEAT: usize = 4;
/// L in decisions (Appendix F.4.1).
pub const HORIZON: usize = 100;
/// Number of actions: push left, none, push right.
pub const NUM_ACTIONS: usize = 3;
/// S_0's position is uniform on [START_LOW, START_HIGH) (Sutton and Barto).
pub const START_LOW: f64 = -0.6;
/// See [`START_LOW`].
pub const START_HIGH: f64 = -0.4;
/// Default position bins (Section 6.4.1.2).
pub const POSITION_BINS: usize = 6;
/// Default velocity bins (Section 6.4.1.2).
pub const VELOCITY_BINS: usize = 8;
/// The softness ε of π_e (chosen so that π_e takes about 35 decisions).
pub const EVAL_EPSILON: f64 = 0.1;

/// The car's full state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarState {
    /// x.
    pub position: f64,
    /// v.
    pub velocity: f64,
}

/// Mountain Car observed through a position × velocity grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MountainCar {
    position_bins: usize,
    velocity_bins: usize,
}

impl Default for MountainCar {
    /// The 6 × 8 grid of Section 6.4.1.2.
    fn default() -> Self {
        MountainCar {
            position_bins: POSITION_BINS,
            velocity_bins: VELOCITY_BINS,
        }
    }
}

impl MountainCar {
    /// Mountain Car observed through `position_bins × velocity_bins` cells.
    ///
    /// # Errors
    /// A message when a bin count is 0.
    pub fn new(position_bins: usize, velocity_bins: usize) -> Result<Self, String> {
        if position_bins == 0 || velocity_bins == 0 {
            return Err(format!(
                "bin counts must be positive, got {position_bins} x {velocity_bins}"
            ));
        }
        Ok(MountainCar {
            position_bins,
            velocity_bins,
        })
    }

    /// Number of observations B_x · B_v.
    pub fn num_observations(&self) -> usize {
        self.position_bins * self.velocity_bins
    }

    /// One simulator update; true when the goal is reached.
    pub fn update(state: &mut CarState, action: usize) -> bool {
        let force = action as f64 - 1.0;
        let v = state.velocity + FORCE * force - GRAVITY * (3.0 * state.position).cos();
        state.velocity = v.clamp(-MAX_SPEED, MAX_SPEED);
        state.position = (state.position + state.velocity).clamp(MIN_POSITION, MAX_POSITION);
        if state.position <= MIN_POSITION {
            state.velocity = 0.0;
        }
        state.position >= MAX_POSITION
    }

    /// One decision: `action` held for up to [`ACTION_REPEAT`] updates; true at the goal.
    pub fn decide(state: &mut CarState, action: usize) -> bool {
        (0..ACTION_REPEAT).any(|_| Self::update(state, action))
    }

    /// The observation id of `state`.
    pub fn cell(&self, state: &CarState) -> usize {
        let bin = |x: f64, low: f64, width: f64, n: usize| {
            let b = ((x - low) / width * n as f64).floor();
            // `as` saturates a negative to 0; the min keeps the right edge in the last bin.
            (b as usize).min(n - 1)
        };
        let p = bin(
            state.position,
            MIN_POSITION,
            MAX_POSITION - MIN_POSITION,
            self.position_bins,
        );
        let v = bin(
            state.velocity,
            -MAX_SPEED,
            2.0 * MAX_SPEED,
            self.velocity_bins,
        );
        p * self.velocity_bins + v
    }

    /// The centre of velocity bin `bin`.
    fn velocity_centre(&self, bin: usize) -> f64 {
        -MAX_SPEED + (bin as f64 + 0.5) * 2.0 * MAX_SPEED / self.velocity_bins as f64
    }

    /// Push in the direction of the velocity (right when the cell's velocity centre is ≥ 0)
    /// with probability 1 − `epsilon`, each other action with `epsilon`/2.
    ///
    /// # Errors
    /// A message when `epsilon` is not in [0, 1].
    pub fn velocity_policy(&self, epsilon: f64) -> Result<TabularPolicy, String> {
        if !(0.0..=1.0).contains(&epsilon) {
            return Err(format!("epsilon {epsilon} is not in [0, 1]"));
        }
        let rows: Vec<Vec<f64>> = (0..self.num_observations())
            .map(|s| {
                let main = if self.velocity_centre(s % self.velocity_bins) >= 0.0 {
                    2
                } else {
                    0
                };
                (0..NUM_ACTIONS)
                    .map(|a| {
                        if a == main {
                            1.0 - epsilon
                        } else {
                            epsilon / 2.0
                        }
                    })
                    .collect()
            })
            .collect();
        TabularPolicy::from_rows(&rows)
    }

    /// π_e: [`MountainCar::velocity_policy`] with ε = [`EVAL_EPSILON`].
    pub fn eval_policy(&self) -> TabularPolicy {
        self.velocity_policy(EVAL_EPSILON)
            .expect("EVAL_EPSILON is in [0, 1]")
    }

    /// π_b: uniform over the three actions.
    pub fn behavior_policy(&self) -> TabularPolicy {
        TabularPolicy::from_rows(&vec![vec![1.0 / 3.0; NUM_ACTIONS]; self.num_observations()])
            .expect("a uniform row is a distribution")
    }
}

impl Environment for MountainCar {
    type State = CarState;

    fn info(&self) -> EnvInfo {
        EnvInfo {
            name: "mountain-car".into(),
            observation: Space::Discrete {
                n: self.num_observations(),
            },
            action: Space::Discrete { n: NUM_ACTIONS },
            horizon: HORIZON,
            gamma: 1.0,
            constants: vec![
                ("position_bins".into(), self.position_bins.to_string()),
                ("velocity_bins".into(), self.velocity_bins.to_string()),
                (
                    "position".into(),
                    format!("[{MIN_POSITION}, {MAX_POSITION}], goal >= {MAX_POSITION}"),
                ),
                (
                    "velocity".into(),
                    format!("[-{MAX_SPEED}, {MAX_SPEED}], 0 at the left bound"),
                ),
                (
                    "update".into(),
                    format!("v += {FORCE}*(a-1) - {GRAVITY}*cos(3x); x += v"),
                ),
                ("action_repeat".into(), ACTION_REPEAT.to_string()),
                (
                    "start".into(),
                    format!("x ~ U[{START_LOW}, {START_HIGH}), v = 0"),
                ),
                ("reward".into(), "-1 per decision, the last included".into()),
                ("eval_epsilon".into(), EVAL_EPSILON.to_string()),
            ],
        }
    }

    fn reset(&self, rng: &mut EnvRng) -> CarState {
        let u = rng.random::<f64>();
        CarState {
            position: START_LOW + (START_HIGH - START_LOW) * u,
            velocity: 0.0,
        }
    }

    fn observe(&self, state: &CarState, out: &mut Point) {
        *out = Point::Discrete(self.cell(state));
    }

    fn step(&self, state: &mut CarState, action: &Point, _rng: &mut EnvRng) -> Transition {
        let a = action.as_discrete().unwrap_or(1).min(NUM_ACTIONS - 1);
        let terminal = Self::decide(state, a);
        Transition {
            reward: -1.0,
            terminal,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::sample::episode_rng;
    use crate::domains::truth::{monte_carlo_value, rollout};

    #[test]
    fn one_update_by_hand() {
        // x = −0.5, v = 0, push right: v = 0.001 − 0.0025 cos(−1.5) = 0.001 − 0.0025 · 0.0707372
        // = 0.000823157, x = −0.499176843.
        let mut s = CarState {
            position: -0.5,
            velocity: 0.0,
        };
        assert!(!MountainCar::update(&mut s, 2));
        let v = 0.001 - 0.0025 * (-1.5f64).cos();
        assert_eq!(s.velocity, v);
        assert_eq!(s.position, -0.5 + v);
        assert!((v - 0.000_823_157).abs() < 1e-9);
    }

    #[test]
    fn bounds_and_the_velocity_reset() {
        // At the left wall moving left fast: x clips to −1.2 and v resets to 0.
        let mut s = CarState {
            position: -1.19,
            velocity: -0.05,
        };
        assert!(!MountainCar::update(&mut s, 0));
        assert_eq!(
            s,
            CarState {
                position: MIN_POSITION,
                velocity: 0.0
            }
        );
        // Speed clips at 0.07.
        let mut s = CarState {
            position: -0.5,
            velocity: 0.0699,
        };
        MountainCar::update(&mut s, 2);
        assert_eq!(s.velocity, MAX_SPEED);
        let mut s = CarState {
            position: -0.5,
            velocity: -0.0699,
        };
        MountainCar::update(&mut s, 0);
        assert_eq!(s.velocity, -MAX_SPEED);
        // Reaching 0.5 is the goal; x clips there.
        let mut s = CarState {
            position: 0.49,
            velocity: 0.05,
        };
        assert!(MountainCar::update(&mut s, 2));
        assert_eq!(s.position, MAX_POSITION);
    }

    #[test]
    fn a_decision_is_four_updates_and_stops_at_the_goal() {
        let start = CarState {
            position: -0.3,
            velocity: 0.01,
        };
        let mut by_hand = start;
        for _ in 0..ACTION_REPEAT {
            MountainCar::update(&mut by_hand, 0);
        }
        let mut held = start;
        assert!(!MountainCar::decide(&mut held, 0));
        assert_eq!(held, by_hand);
        // From x = 0.45, v = 0.04 pushing right the goal comes at the second update
        // (0.45 + ~0.04 < 0.5, then past it): the decision stops there.
        let mut s = CarState {
            position: 0.45,
            velocity: 0.04,
        };
        let mut once = s;
        MountainCar::update(&mut once, 2);
        assert!(once.position < MAX_POSITION);
        assert!(MountainCar::decide(&mut s, 2));
        assert_eq!(s.position, MAX_POSITION);
        // Through the Environment: reward −1 and terminal.
        let car = MountainCar::default();
        let mut rng = episode_rng(0, 0);
        let mut s = CarState {
            position: 0.45,
            velocity: 0.04,
        };
        let t = car.step(&mut s, &Point::Discrete(2), &mut rng);
        assert_eq!((t.reward, t.terminal), (-1.0, true));
    }

    #[test]
    fn cells() {
        let car = MountainCar::default();
        // x = −1.2, v = −0.07 is cell 0; x = 0.5, v = 0.07 the last, 47.
        assert_eq!(
            car.cell(&CarState {
                position: -1.2,
                velocity: -0.07
            }),
            0
        );
        assert_eq!(
            car.cell(&CarState {
                position: 0.5,
                velocity: 0.07
            }),
            47
        );
        // x = −0.5: (0.7 / 1.7) · 6 = 2.47 → bin 2; v = 0: 0.5 · 8 = 4 → bin 4; id 2·8 + 4 = 20.
        assert_eq!(
            car.cell(&CarState {
                position: -0.5,
                velocity: 0.0
            }),
            20
        );
        // Just below 0 is bin 3, pushed left by π_e; bin 4 is pushed right.
        assert_eq!(
            car.cell(&CarState {
                position: -0.5,
                velocity: -1e-6
            }),
            19
        );
        let pi = car.eval_policy();
        assert_eq!(pi.prob(19, 0), 1.0 - EVAL_EPSILON);
        assert_eq!(pi.prob(20, 2), 1.0 - EVAL_EPSILON);
        assert_eq!(pi.prob(20, 1), EVAL_EPSILON / 2.0);
        assert!(MountainCar::new(0, 3).is_err());
        assert_eq!(car.info().observation, Space::Discrete { n: 48 });
    }

    #[test]
    fn reset_is_in_the_start_range() {
        let car = MountainCar::default();
        for e in 0..100 {
            let s = car.reset(&mut episode_rng(1, e));
            assert!((START_LOW..START_HIGH).contains(&s.position) && s.velocity == 0.0);
        }
    }

    #[test]
    fn eval_policy_solves_it_in_about_35_decisions() {
        // Every decision pays −1 and γ = 1, so −v(π) is the mean number of decisions
        // (measured 34.36 ± 0.05).
        let car = MountainCar::default();
        let (v, se) = monte_carlo_value(&car, &car.eval_policy(), 20_000, 2);
        let steps = -v;
        assert!(
            (30.0..40.0).contains(&steps),
            "π_e takes {steps} ± {se} decisions"
        );
        // It reaches the goal (well) within L; uniform π_b mostly does not.
        let solved = (0..1000)
            .filter(|&e| rollout(&car, &car.eval_policy(), 2, e).terminated)
            .count();
        assert!(solved > 990, "{solved}");
        let (vb, _) = monte_carlo_value(&car, &car.behavior_policy(), 2_000, 2);
        assert!(vb < v);
    }
}
