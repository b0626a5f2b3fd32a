//! `singlepath`: the SinglePath MDP of Figure 5.3 and Appendix F.3.1.
//!
//! Five states 0..4 in a chain, two actions, start 0, L = 5, γ = 1. Action a0 moves from n to
//! n + 1 surely and pays 1; action a1 moves to n + 1 with probability 1/2, otherwise stays in
//! n, and pays 0. π_b takes a0 with probability 0.6 in every state, π_e with 0.4.
//!
//! Constants the text leaves open, and what we chose:
//! - The last state 4 has no successor: both actions keep the agent in 4 (a0 still pays 1).
//!   From 0 the agent needs four moves to reach 4, so only the fifth and last action can be
//!   taken there.
//! - No state is terminal: every episode runs all L = 5 steps.
//! - γ = 1 (the dissertation's default for its finite-horizon domains).
//!
//! Since the reward depends only on the action, v(π) = L · π(a0) = 5 π(a0) for a policy with
//! the same π(a0) in every state: 3 for π_b, 2 for π_e.

use rand::RngExt;

use super::env::{EnvInfo, EnvRng, Environment, Outcome, Point, Space, TabularMdp, Transition};
use crate::policy::TabularPolicy;

/// Number of states.
pub const NUM_STATES: usize = 5;
/// Number of actions.
pub const NUM_ACTIONS: usize = 2;
/// L (Figure 5.3).
pub const HORIZON: usize = 5;
/// π_b(a0) (Appendix F.3.1: p = 0.6).
pub const BEHAVIOR_A0: f64 = 0.6;
/// π_e(a0) (Appendix F.3.1: 1 − p = 0.4).
pub const EVAL_A0: f64 = 0.4;
/// The probability that a1 advances (Appendix F.3.1).
pub const A1_ADVANCE: f64 = 0.5;

/// The SinglePath MDP (no parameters).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SinglePath;

impl SinglePath {
    /// The state after `state` (4 stays 4).
    pub fn next(state: usize) -> usize {
        (state + 1).min(NUM_STATES - 1)
    }

    /// One step from a uniform draw `u` in [0, 1): (next state, reward). a1 advances when
    /// u < 1/2; a0 ignores `u`.
    pub fn step_with(state: usize, action: usize, u: f64) -> (usize, f64) {
        match action {
            0 => (Self::next(state), 1.0),
            _ if u < A1_ADVANCE => (Self::next(state), 0.0),
            _ => (state, 0.0),
        }
    }

    /// The policy taking a0 with probability `p_a0` in every state.
    ///
    /// # Errors
    /// A message when `p_a0` is not in [0, 1].
    pub fn policy(p_a0: f64) -> Result<TabularPolicy, String> {
        if !(0.0..=1.0).contains(&p_a0) {
            return Err(format!("π(a0) = {p_a0} is not a probability in [0, 1]"));
        }
        TabularPolicy::from_rows(&vec![vec![p_a0, 1.0 - p_a0]; NUM_STATES])
    }

    /// π_b: a0 with probability 0.6.
    pub fn behavior_policy() -> TabularPolicy {
        Self::policy(BEHAVIOR_A0).expect("0.6 is a probability")
    }

    /// π_e: a0 with probability 0.4.
    pub fn eval_policy() -> TabularPolicy {
        Self::policy(EVAL_A0).expect("0.4 is a probability")
    }
}

impl Environment for SinglePath {
    type State = usize;

    fn info(&self) -> EnvInfo {
        EnvInfo {
            name: "singlepath".into(),
            observation: Space::Discrete { n: NUM_STATES },
            action: Space::Discrete { n: NUM_ACTIONS },
            horizon: HORIZON,
            gamma: 1.0,
            constants: vec![
                ("states".into(), NUM_STATES.to_string()),
                ("a0".into(), "n -> n+1 surely, reward 1".into()),
                (
                    "a1".into(),
                    format!("n -> n+1 w.p. {A1_ADVANCE}, else stay; reward 0"),
                ),
                ("last_state".into(), "4 stays 4 under both actions".into()),
                ("behavior_a0".into(), BEHAVIOR_A0.to_string()),
                ("eval_a0".into(), EVAL_A0.to_string()),
            ],
        }
    }

    fn reset(&self, _rng: &mut EnvRng) -> usize {
        0
    }

    fn observe(&self, state: &usize, out: &mut Point) {
        *out = Point::Discrete(*state);
    }

    /// Draws one uniform for the transition whatever the action, so every step uses the
    /// stream alike.
    fn step(&self, state: &mut usize, action: &Point, rng: &mut EnvRng) -> Transition {
        let a = action.as_discrete().unwrap_or(0) % NUM_ACTIONS;
        let (next, reward) = Self::step_with(*state, a, rng.random::<f64>());
        *state = next;
        Transition {
            reward,
            terminal: false,
        }
    }
}

impl TabularMdp for SinglePath {
    fn num_states(&self) -> usize {
        NUM_STATES
    }

    fn num_actions(&self) -> usize {
        NUM_ACTIONS
    }

    fn initial(&self) -> Vec<(usize, f64)> {
        vec![(0, 1.0)]
    }

    fn outcomes(&self, state: usize, action: usize) -> Vec<Outcome> {
        let next = Self::next(state);
        let o = |next, prob, reward| Outcome {
            next,
            prob,
            reward,
            terminal: false,
        };
        match action {
            0 => vec![o(next, 1.0, 1.0)],
            _ => vec![o(next, A1_ADVANCE, 0.0), o(state, 1.0 - A1_ADVANCE, 0.0)],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::env::exact_value;
    use crate::domains::truth::monte_carlo_value;

    #[test]
    fn the_chain() {
        assert_eq!(SinglePath::step_with(0, 0, 0.99), (1, 1.0));
        assert_eq!(SinglePath::step_with(2, 1, 0.49), (3, 0.0));
        assert_eq!(SinglePath::step_with(2, 1, 0.5), (2, 0.0));
        assert_eq!(SinglePath::step_with(4, 0, 0.0), (4, 1.0));
        assert_eq!(SinglePath::step_with(4, 1, 0.0), (4, 0.0));
        let total: f64 = SinglePath.outcomes(3, 1).iter().map(|o| o.prob).sum();
        assert_eq!(total, 1.0);
    }

    #[test]
    fn values_by_hand() {
        // v = 5 π(a0): π_b 3, π_e 2; a state-dependent policy: a0 surely in 0 and 1, a1
        // surely elsewhere pays 2 (reaching 2 after two steps, then only a1).
        assert!(
            (exact_value(&SinglePath, &SinglePath::behavior_policy(), 1.0, HORIZON) - 3.0).abs()
                < 1e-12
        );
        assert!(
            (exact_value(&SinglePath, &SinglePath::eval_policy(), 1.0, HORIZON) - 2.0).abs()
                < 1e-12
        );
        let rows = vec![
            vec![1.0, 0.0],
            vec![1.0, 0.0],
            vec![0.0, 1.0],
            vec![0.0, 1.0],
            vec![0.0, 1.0],
        ];
        let p = TabularPolicy::from_rows(&rows).unwrap();
        assert!((exact_value(&SinglePath, &p, 1.0, HORIZON) - 2.0).abs() < 1e-12);
        assert!(SinglePath::policy(-0.1).is_err());
    }

    #[test]
    fn exact_values_match_monte_carlo() {
        let rows = vec![
            vec![0.1, 0.9],
            vec![0.9, 0.1],
            vec![0.5, 0.5],
            vec![1.0, 0.0],
            vec![0.0, 1.0],
        ];
        let mixed = TabularPolicy::from_rows(&rows).unwrap();
        for p in [
            SinglePath::behavior_policy(),
            SinglePath::eval_policy(),
            mixed,
        ] {
            let exact = exact_value(&SinglePath, &p, 1.0, HORIZON);
            let (mean, se) = monte_carlo_value(&SinglePath, &p, 20_000, 5);
            assert!(
                (mean - exact).abs() < 4.0 * se,
                "exact {exact}, MC {mean} ± {se}"
            );
        }
    }
}
