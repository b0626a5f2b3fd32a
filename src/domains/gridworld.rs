//! The 4×4 grid world of Appendix F.1.1 and Section 3.5.1, with an optional slip.
//!
//! States are cells (row, col), id = 4·row + col, start (0, 0). Actions 0 = up, 1 = right,
//! 2 = down, 3 = left; a move into a wall leaves the agent in place. The reward of a step is
//! that of the cell entered: +10 at the terminal cell (3, 3), −10 at (1, 1), +1 at (1, 3),
//! −1 elsewhere. γ = 1 and L = 100. With slip P, the move goes to one of the two
//! perpendicular directions with probability P/2 each.
//!
//! Policies are softmax over θ_sa (temperature 1). The default π_e prefers the moves toward
//! the goal (down, right) with θ = 1, and π_b is the same preference at half strength, θ = 0.5:
//! an improved policy and an earlier, more exploratory one, as in Section 3.5.1.

use rand::RngExt;

use super::env::{EnvInfo, EnvRng, Environment, Outcome, Point, Space, TabularMdp, Transition};
use crate::policy::PolicySpec;

/// Cells per side.
pub const SIDE: usize = 4;
/// Number of states.
pub const NUM_STATES: usize = SIDE * SIDE;
/// Number of actions.
pub const NUM_ACTIONS: usize = 4;
/// The horizon L of Appendix F.1.1.
pub const HORIZON: usize = 100;
/// The goal cell (3, 3).
pub const GOAL: usize = NUM_STATES - 1;

/// The grid world's dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gridworld {
    slip: f64,
}

impl Gridworld {
    /// A grid world where a move slips sideways with probability `slip`.
    ///
    /// # Errors
    /// A message when `slip` is outside [0, 1].
    pub fn new(slip: f64) -> Result<Self, String> {
        if !(0.0..=1.0).contains(&slip) {
            return Err(format!("--slip {slip} is not a probability in [0, 1]"));
        }
        Ok(Gridworld { slip })
    }

    /// The slip probability.
    pub fn slip(&self) -> f64 {
        self.slip
    }

    /// The reward for entering `cell`.
    pub fn reward(cell: usize) -> f64 {
        match cell {
            GOAL => 10.0,
            5 => -10.0,
            7 => 1.0,
            _ => -1.0,
        }
    }

    /// The cell reached by moving `direction` from `cell` (walls stop the move).
    pub fn moved(cell: usize, direction: usize) -> usize {
        let (r, c) = (cell / SIDE, cell % SIDE);
        let (r, c) = match direction {
            0 => (r.saturating_sub(1), c),
            1 => (r, (c + 1).min(SIDE - 1)),
            2 => ((r + 1).min(SIDE - 1), c),
            _ => (r, c.saturating_sub(1)),
        };
        r * SIDE + c
    }

    /// P(s' | s, a) as (s', probability) with up to three entries.
    pub fn transitions(&self, cell: usize, action: usize) -> [(usize, f64); 3] {
        let side = self.slip / 2.0;
        [
            (Self::moved(cell, action), 1.0 - self.slip),
            (Self::moved(cell, (action + 1) % 4), side),
            (Self::moved(cell, (action + 3) % 4), side),
        ]
    }

    /// One step from a uniform draw `u` in [0, 1): (next cell, reward, terminal).
    pub fn step_with(&self, cell: usize, action: usize, u: f64) -> (usize, f64, bool) {
        let mut next = cell;
        let mut acc = 0.0;
        for (s, p) in self.transitions(cell, action) {
            acc += p;
            next = s;
            if u < acc {
                break;
            }
        }
        (next, Self::reward(next), next == GOAL)
    }
}

impl Environment for Gridworld {
    type State = usize;

    fn info(&self) -> EnvInfo {
        EnvInfo {
            name: "gridworld".into(),
            observation: Space::Discrete { n: NUM_STATES },
            action: Space::Discrete { n: NUM_ACTIONS },
            horizon: HORIZON,
            gamma: 1.0,
            constants: vec![
                ("size".into(), format!("{SIDE}x{SIDE}")),
                ("slip".into(), self.slip.to_string()),
                ("rewards".into(), "+10 terminal (3,3), -10 (1,1), +1 (1,3), -1 else".into()),
            ],
        }
    }

    fn reset(&self, _rng: &mut EnvRng) -> usize {
        0
    }

    fn observe(&self, state: &usize, out: &mut Point) {
        *out = Point::Discrete(*state);
    }

    fn step(&self, state: &mut usize, action: &Point, rng: &mut EnvRng) -> Transition {
        let a = action.as_discrete().unwrap_or(0) % NUM_ACTIONS;
        let (next, reward, terminal) = self.step_with(*state, a, rng.random::<f64>());
        *state = next;
        Transition { reward, terminal }
    }
}

impl TabularMdp for Gridworld {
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
        if state == GOAL {
            return vec![Outcome { next: GOAL, prob: 1.0, reward: 0.0, terminal: true }];
        }
        self.transitions(state, action)
            .iter()
            .filter(|(_, p)| *p > 0.0)
            .map(|&(next, prob)| Outcome { next, prob, reward: Self::reward(next), terminal: next == GOAL })
            .collect()
    }
}

/// The softmax preferences θ with `strength` on the moves toward the goal (down, right).
pub fn toward_goal(strength: f64) -> PolicySpec {
    let theta = (0..NUM_STATES)
        .map(|_| vec![0.0, strength, strength, 0.0])
        .collect();
    PolicySpec::Softmax {
        theta,
        temperature: 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::env::exact_value;
    use crate::policy::TabularPolicy;

    #[test]
    fn moves_and_walls() {
        assert_eq!(Gridworld::moved(0, 0), 0);
        assert_eq!(Gridworld::moved(0, 1), 1);
        assert_eq!(Gridworld::moved(0, 2), 4);
        assert_eq!(Gridworld::moved(3, 1), 3);
        assert_eq!(Gridworld::moved(15, 2), 15);
    }

    #[test]
    fn deterministic_shortest_path_value() {
        // A policy that always moves right then down reaches (3,3) in 6 moves from (0,0):
        // cells 1, 2, 3 (−1 each), 7 (+1), 11 (−1), 15 (+10): v = −3 + 1 − 1 + 10 = 7.
        let mut rows = vec![vec![0.0; 4]; NUM_STATES];
        for (s, row) in rows.iter_mut().enumerate() {
            let a = if s % SIDE < SIDE - 1 { 1 } else { 2 };
            row[a] = 1.0;
        }
        let p = TabularPolicy::from_rows(&rows).unwrap();
        let w = Gridworld::new(0.0).unwrap();
        assert!((exact_value(&w, &p, 1.0, HORIZON) - 7.0).abs() < 1e-12);
        // With L = 3 the episode is cut after cells 1, 2, 3: v = −3.
        assert!((exact_value(&w, &p, 1.0, 3) + 3.0).abs() < 1e-12);
    }

    #[test]
    fn transition_rows_sum_to_one() {
        let w = Gridworld::new(0.3).unwrap();
        for s in 0..NUM_STATES {
            for a in 0..NUM_ACTIONS {
                let total: f64 = w.transitions(s, a).iter().map(|t| t.1).sum();
                assert!((total - 1.0).abs() < 1e-12);
            }
        }
        assert!(Gridworld::new(1.5).is_err());
    }
}
