//! Grid worlds: one configurable type ([`GridConfig`] → [`Gridworld`]) behind the four grid
//! domains of the dissertation.
//!
//! A grid has `rows × cols` cells (row, col), id = cols·row + col. Actions 0 = up, 1 = right,
//! 2 = down, 3 = left; a move into a wall leaves the agent in place. The reward of a step is
//! that of the cell entered (a default, overridden per cell); entering a terminal cell ends the
//! episode. With slip P, a move goes to one of the two perpendicular directions with
//! probability P/2 each, and in the intended direction with probability 1 − P. An optional
//! [`Shortcut`] replaces one (cell, action)'s intended move by a jump that ends the episode
//! with its own reward.
//!
//! The presets, all with γ = 1 and L = 100:
//!
//! | name | section | size | start | rewards | terminal | slip | shortcut |
//! | --- | --- | --- | --- | --- | --- | --- | --- |
//! | `gridworld` | F.1.1, 3.5.1 | 4×4 | (0,0) | +10 (3,3), −10 (1,1), +1 (1,3), −1 else | (3,3) | any | — |
//! | `gridworld-pg` | 6.4.1.1 | 4×4 | (0,0) | +100 (3,3), −10 (1,1), −1 else | (3,3) | 0 | — |
//! | `gridworld-stochastic` | 3.5.3 | 10×10 | (0,0) | +10 (9,9), −10 (1,1), +1 (1,9), −1 else | (9,9) | 0.1 | — |
//! | `gridworld-rare` | 3.5.4 | 4×4 | (0,0) | as `gridworld` | (3,3) | 0 | UP at (0,0) → (3,3), +50 |
//!
//! Constants the text leaves open, and what we chose:
//! - Every step pays the reward of the cell it ends in, also when a wall bump leaves the agent
//!   where it was. That is the literal reading of F.1.1, and it has a consequence: with
//!   L = 100 and γ = 1, bumping the wall at (1,3) pays +1 a step, more than the +10 terminal,
//!   so REINFORCE converges to staying there (π2 of `ripe policies`, v ≈ 92.3 by dynamic
//!   programming). The dissertation's π2 is only called "converged"; we keep the world as
//!   written rather than invent a rule that the +1 is paid once.
//! - `gridworld-pg`: L = 100 and γ = 1 (Section 6.4.1.1 states neither; we take Appendix
//!   F.1.1's), deterministic moves, and the +100 "at termination" is the reward for entering
//!   (3,3), as the +10 of F.1.1 is.
//! - `gridworld-stochastic`: "identical to the deterministic Grid World except the terminal state
//!   is at (9,9) and the +1 reward state is at (1,9)", so the −10 stays at (1,1), the terminal
//!   pays +10, the start is (0,0), and L = 100, γ = 1 are F.1.1's. "Left or right" of the
//!   intended direction is the perpendicular slip with P = 0.1.
//! - `gridworld-rare`: the jump lands on the terminal cell (3,3) and pays +50 instead of the
//!   cell's +10. The probability p of UP in the start belongs to π_e, not to the world:
//!   [`Gridworld::with_start_action`] and [`rare_event_eval`].
//!
//! Policies are softmax over θ_sa (temperature 1). The default π_e prefers the moves toward
//! the goal (down, right) with θ = 1, and π_b is the same preference at half strength, θ = 0.5:
//! an improved policy and an earlier, more exploratory one, as in Section 3.5.1.

use rand::RngExt;

use super::env::{EnvInfo, EnvRng, Environment, Outcome, Point, Space, TabularMdp, Transition};
use crate::policy::{PolicySpec, TabularPolicy};

/// Cells per side of the 4×4 grids.
pub const SIDE: usize = 4;
/// Number of states of the 4×4 grids.
pub const NUM_STATES: usize = SIDE * SIDE;
/// Number of actions.
pub const NUM_ACTIONS: usize = 4;
/// The horizon L of Appendix F.1.1 (every preset uses it).
pub const HORIZON: usize = 100;
/// The goal cell (3, 3) of the 4×4 grids.
pub const GOAL: usize = NUM_STATES - 1;
/// The action UP.
pub const UP: usize = 0;
/// The probability of slipping in `gridworld-stochastic` (Section 3.5.3: the intended move
/// with probability 0.9).
pub const STOCHASTIC_SLIP: f64 = 0.1;
/// The reward of the rare event in `gridworld-rare` (Section 3.5.4).
pub const RARE_REWARD: f64 = 50.0;

/// A (cell, action) whose intended move is replaced by a jump to `to` that ends the episode
/// with reward `reward` (the rare event of Section 3.5.4). Slipped moves are unaffected.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shortcut {
    /// The cell (row, col) where the action triggers the jump.
    pub cell: (usize, usize),
    /// The action.
    pub action: usize,
    /// Where the jump lands (row, col).
    pub to: (usize, usize),
    /// The reward of the jump.
    pub reward: f64,
}

/// Everything that fixes a grid world; [`Gridworld::from_config`] checks it.
#[derive(Debug, Clone, PartialEq)]
pub struct GridConfig {
    /// The name `ripe generate` knows it by.
    pub name: String,
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// S_0 (row, col).
    pub start: (usize, usize),
    /// The reward for entering a cell not listed in `rewards`.
    pub default_reward: f64,
    /// The reward for entering each listed cell (row, col).
    pub rewards: Vec<((usize, usize), f64)>,
    /// Cells whose entry ends the episode.
    pub terminals: Vec<(usize, usize)>,
    /// Probability P that a move goes to a perpendicular direction (P/2 each).
    pub slip: f64,
    /// L.
    pub horizon: usize,
    /// γ.
    pub gamma: f64,
    /// An optional jump that ends the episode.
    pub shortcut: Option<Shortcut>,
}

impl GridConfig {
    /// `gridworld`: the 4×4 grid of Appendix F.1.1 with slip `slip`.
    pub fn gridworld(slip: f64) -> GridConfig {
        GridConfig {
            name: "gridworld".into(),
            rows: SIDE,
            cols: SIDE,
            start: (0, 0),
            default_reward: -1.0,
            rewards: vec![((3, 3), 10.0), ((1, 1), -10.0), ((1, 3), 1.0)],
            terminals: vec![(3, 3)],
            slip,
            horizon: HORIZON,
            gamma: 1.0,
            shortcut: None,
        }
    }

    /// `gridworld-pg`: the 4×4 grid of Section 6.4.1.1 (+100 at termination, no +1 cell).
    pub fn policy_gradient() -> GridConfig {
        GridConfig {
            name: "gridworld-pg".into(),
            rewards: vec![((3, 3), 100.0), ((1, 1), -10.0)],
            ..GridConfig::gridworld(0.0)
        }
    }

    /// `gridworld-stochastic`: the 10×10 grid of Section 3.5.3 with slip 0.1.
    pub fn stochastic() -> GridConfig {
        GridConfig {
            name: "gridworld-stochastic".into(),
            rows: 10,
            cols: 10,
            rewards: vec![((9, 9), 10.0), ((1, 1), -10.0), ((1, 9), 1.0)],
            terminals: vec![(9, 9)],
            slip: STOCHASTIC_SLIP,
            ..GridConfig::gridworld(0.0)
        }
    }

    /// `gridworld-rare`: Appendix F.1.1's deterministic grid where UP in the start (0,0) jumps
    /// to the terminal (3,3) with reward +50 (Section 3.5.4).
    pub fn rare_event() -> GridConfig {
        GridConfig {
            name: "gridworld-rare".into(),
            shortcut: Some(Shortcut {
                cell: (0, 0),
                action: UP,
                to: (3, 3),
                reward: RARE_REWARD,
            }),
            ..GridConfig::gridworld(0.0)
        }
    }
}

/// A grid world's dynamics, built from a checked [`GridConfig`].
#[derive(Debug, Clone, PartialEq)]
pub struct Gridworld {
    config: GridConfig,
    start: usize,
    /// Reward for entering each cell.
    rewards: Vec<f64>,
    terminal: Vec<bool>,
    /// (cell, action, landing cell, reward).
    shortcut: Option<(usize, usize, usize, f64)>,
}

impl Gridworld {
    /// `gridworld` (Appendix F.1.1): the 4×4 grid where a move slips sideways with probability
    /// `slip`.
    ///
    /// # Errors
    /// A message when `slip` is outside [0, 1].
    pub fn new(slip: f64) -> Result<Self, String> {
        if !(0.0..=1.0).contains(&slip) {
            return Err(format!("--slip {slip} is not a probability in [0, 1]"));
        }
        Self::from_config(GridConfig::gridworld(slip))
    }

    /// `gridworld-pg` (Section 6.4.1.1).
    pub fn policy_gradient() -> Self {
        Self::preset(GridConfig::policy_gradient())
    }

    /// `gridworld-stochastic` (Section 3.5.3).
    pub fn stochastic() -> Self {
        Self::preset(GridConfig::stochastic())
    }

    /// `gridworld-rare` (Section 3.5.4).
    pub fn rare_event() -> Self {
        Self::preset(GridConfig::rare_event())
    }

    fn preset(config: GridConfig) -> Self {
        Self::from_config(config).expect("the grid-world presets are valid; this is a bug")
    }

    /// The grid world `config` describes.
    ///
    /// # Errors
    /// A message naming the first problem: an empty grid, a cell off the grid, a slip outside
    /// [0, 1], a non-finite reward, a γ outside [0, 1], a terminal start, or a shortcut action
    /// that is not one of the four moves.
    pub fn from_config(config: GridConfig) -> Result<Self, String> {
        let (rows, cols) = (config.rows, config.cols);
        if rows == 0 || cols == 0 {
            return Err(format!("a {rows}x{cols} grid has no cells"));
        }
        let id = |what: &str, (r, c): (usize, usize)| {
            if r < rows && c < cols {
                Ok(r * cols + c)
            } else {
                Err(format!("{what} ({r},{c}) is off the {rows}x{cols} grid"))
            }
        };
        if !(0.0..=1.0).contains(&config.slip) {
            return Err(format!(
                "slip {} is not a probability in [0, 1]",
                config.slip
            ));
        }
        if !(0.0..=1.0).contains(&config.gamma) {
            return Err(format!("gamma {} is not in [0, 1]", config.gamma));
        }
        let start = id("the start", config.start)?;
        if !config.default_reward.is_finite() {
            return Err(format!(
                "default reward {} is not finite",
                config.default_reward
            ));
        }
        let mut rewards = vec![config.default_reward; rows * cols];
        for &(cell, r) in &config.rewards {
            if !r.is_finite() {
                return Err(format!("reward {r} at {cell:?} is not finite"));
            }
            rewards[id("reward cell", cell)?] = r;
        }
        let mut terminal = vec![false; rows * cols];
        for &cell in &config.terminals {
            terminal[id("terminal cell", cell)?] = true;
        }
        if terminal[start] {
            return Err(format!("the start {:?} is terminal", config.start));
        }
        let shortcut = match config.shortcut {
            None => None,
            Some(s) => {
                if s.action >= NUM_ACTIONS || !s.reward.is_finite() {
                    return Err(format!(
                        "shortcut {s:?} needs an action < 4 and a finite reward"
                    ));
                }
                Some((
                    id("shortcut cell", s.cell)?,
                    s.action,
                    id("shortcut target", s.to)?,
                    s.reward,
                ))
            }
        };
        Ok(Gridworld {
            config,
            start,
            rewards,
            terminal,
            shortcut,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &GridConfig {
        &self.config
    }

    /// The slip probability.
    pub fn slip(&self) -> f64 {
        self.config.slip
    }

    /// The start cell's id.
    pub fn start(&self) -> usize {
        self.start
    }

    /// True when entering `cell` ends the episode.
    pub fn is_terminal(&self, cell: usize) -> bool {
        self.terminal[cell]
    }

    /// The reward for entering `cell`.
    pub fn reward(&self, cell: usize) -> f64 {
        self.rewards[cell]
    }

    /// The cell reached by moving `direction` from `cell` (walls stop the move).
    pub fn moved(&self, cell: usize, direction: usize) -> usize {
        let (rows, cols) = (self.config.rows, self.config.cols);
        let (r, c) = (cell / cols, cell % cols);
        let (r, c) = match direction {
            0 => (r.saturating_sub(1), c),
            1 => (r, (c + 1).min(cols - 1)),
            2 => ((r + 1).min(rows - 1), c),
            _ => (r, c.saturating_sub(1)),
        };
        r * cols + c
    }

    /// The three branches of a move: intended (1 − P), then the two perpendicular directions
    /// (P/2 each), with their rewards and whether they end the episode.
    pub fn branches(&self, cell: usize, action: usize) -> [Outcome; 3] {
        let side = self.config.slip / 2.0;
        let to = |next: usize, prob: f64| Outcome {
            next,
            prob,
            reward: self.rewards[next],
            terminal: self.terminal[next],
        };
        let intended = match self.shortcut {
            Some((c, a, next, reward)) if c == cell && a == action => Outcome {
                next,
                prob: 1.0 - self.config.slip,
                reward,
                terminal: true,
            },
            _ => to(self.moved(cell, action), 1.0 - self.config.slip),
        };
        [
            intended,
            to(self.moved(cell, (action + 1) % 4), side),
            to(self.moved(cell, (action + 3) % 4), side),
        ]
    }

    /// P(s' | s, a) as (s', probability) with up to three entries (the order of
    /// [`Gridworld::branches`]).
    pub fn transitions(&self, cell: usize, action: usize) -> [(usize, f64); 3] {
        self.branches(cell, action).map(|o| (o.next, o.prob))
    }

    /// One step from a uniform draw `u` in [0, 1): (next cell, reward, terminal). The
    /// branches are taken in the order of [`Gridworld::branches`], the first whose cumulative
    /// probability exceeds `u`.
    pub fn step_with(&self, cell: usize, action: usize, u: f64) -> (usize, f64, bool) {
        let branches = self.branches(cell, action);
        let mut chosen = branches[0];
        let mut acc = 0.0;
        for b in branches {
            acc += b.prob;
            chosen = b;
            if u < acc {
                break;
            }
        }
        (chosen.next, chosen.reward, chosen.terminal)
    }

    /// The softmax preferences θ with `strength` on the moves down and right (toward the goal
    /// in every preset, whose goal is the bottom-right cell), one row per cell.
    pub fn toward_goal(&self, strength: f64) -> PolicySpec {
        down_right(self.num_states(), strength)
    }

    /// `policy` with its start-state row replaced: `action` with probability `p`, the other
    /// actions sharing 1 − p in proportion to their probabilities in `policy` (evenly if those
    /// are all 0). This is how π_e takes the rare UP with probability p (Section 3.5.4).
    ///
    /// # Errors
    /// A message when `p` is not in [0, 1], `action` is not a move, or `policy` does not have
    /// one row per cell and one column per action.
    pub fn with_start_action(
        &self,
        policy: &TabularPolicy,
        action: usize,
        p: f64,
    ) -> Result<TabularPolicy, String> {
        if !(0.0..=1.0).contains(&p) {
            return Err(format!("p = {p} is not a probability in [0, 1]"));
        }
        if action >= NUM_ACTIONS
            || policy.num_states() != self.num_states()
            || policy.num_actions() != NUM_ACTIONS
        {
            return Err(format!(
                "need action < 4 and a {}x{NUM_ACTIONS} policy, got action {action} and {}x{}",
                self.num_states(),
                policy.num_states(),
                policy.num_actions()
            ));
        }
        let mut rows: Vec<Vec<f64>> = (0..policy.num_states())
            .map(|s| policy.row(s).to_vec())
            .collect();
        let row = &mut rows[self.start];
        let rest: f64 = (0..NUM_ACTIONS)
            .filter(|&a| a != action)
            .map(|a| row[a])
            .sum();
        for (a, x) in row.iter_mut().enumerate() {
            *x = if a == action {
                p
            } else if rest > 0.0 {
                *x / rest * (1.0 - p)
            } else {
                (1.0 - p) / (NUM_ACTIONS - 1) as f64
            };
        }
        TabularPolicy::from_rows(&rows)
    }

    /// The configured rewards as text, e.g. "+10 terminal (3,3), -10 (1,1), +1 (1,3), -1 else".
    fn rewards_text(&self) -> String {
        let c = &self.config;
        let mut parts: Vec<String> = c
            .rewards
            .iter()
            .map(|&((r, col), x)| {
                let t = if c.terminals.contains(&(r, col)) {
                    "terminal "
                } else {
                    ""
                };
                format!("{x:+} {t}({r},{col})")
            })
            .collect();
        parts.push(format!("{:+} else", c.default_reward));
        parts.join(", ")
    }
}

/// The softmax preferences θ with `strength` on the moves toward the goal (down, right) of
/// the 4×4 grids.
pub fn toward_goal(strength: f64) -> PolicySpec {
    down_right(NUM_STATES, strength)
}

fn down_right(num_states: usize, strength: f64) -> PolicySpec {
    let theta = (0..num_states)
        .map(|_| vec![0.0, strength, strength, 0.0])
        .collect();
    PolicySpec::Softmax {
        theta,
        temperature: 1.0,
    }
}

/// π_e of `gridworld-rare`: the default π_e of `gridworld` ([`toward_goal`] at θ = 1) except
/// that it takes UP in the start with probability `p` (Section 3.5.4; the dissertation uses a
/// partially learned π_1 we do not have, so θ = 1 stands in for it).
///
/// # Errors
/// A message when `p` is not in [0, 1].
pub fn rare_event_eval(p: f64) -> Result<TabularPolicy, String> {
    let world = Gridworld::rare_event();
    world.with_start_action(&toward_goal(1.0).to_table()?, UP, p)
}

impl Environment for Gridworld {
    type State = usize;

    fn info(&self) -> EnvInfo {
        let c = &self.config;
        let cells = |cells: &[(usize, usize)]| {
            cells
                .iter()
                .map(|(r, col)| format!("({r},{col})"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        let mut constants = vec![
            ("size".into(), format!("{}x{}", c.rows, c.cols)),
            ("slip".into(), c.slip.to_string()),
            ("rewards".into(), self.rewards_text()),
            ("start".into(), cells(&[c.start])),
            ("terminal".into(), cells(&c.terminals)),
        ];
        if let Some(s) = &c.shortcut {
            constants.push((
                "shortcut".into(),
                format!(
                    "action {} at ({},{}) -> ({},{}) reward {:+}, terminal",
                    s.action, s.cell.0, s.cell.1, s.to.0, s.to.1, s.reward
                ),
            ));
        }
        EnvInfo {
            name: c.name.clone(),
            observation: Space::Discrete {
                n: self.num_states(),
            },
            action: Space::Discrete { n: NUM_ACTIONS },
            horizon: c.horizon,
            gamma: c.gamma,
            constants,
        }
    }

    fn reset(&self, _rng: &mut EnvRng) -> usize {
        self.start
    }

    fn observe(&self, state: &usize, out: &mut Point) {
        *out = Point::Discrete(*state);
    }

    /// Draws one uniform for the transition (after the policy's one for the action).
    fn step(&self, state: &mut usize, action: &Point, rng: &mut EnvRng) -> Transition {
        let a = action.as_discrete().unwrap_or(0) % NUM_ACTIONS;
        let (next, reward, terminal) = self.step_with(*state, a, rng.random::<f64>());
        *state = next;
        Transition { reward, terminal }
    }
}

impl TabularMdp for Gridworld {
    fn num_states(&self) -> usize {
        self.config.rows * self.config.cols
    }

    fn num_actions(&self) -> usize {
        NUM_ACTIONS
    }

    fn initial(&self) -> Vec<(usize, f64)> {
        vec![(self.start, 1.0)]
    }

    fn outcomes(&self, state: usize, action: usize) -> Vec<Outcome> {
        if self.terminal[state] {
            return vec![Outcome {
                next: state,
                prob: 1.0,
                reward: 0.0,
                terminal: true,
            }];
        }
        self.branches(state, action)
            .into_iter()
            .filter(|o| o.prob > 0.0)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::env::exact_value;
    use crate::domains::truth::monte_carlo_value;

    fn table(spec: &PolicySpec) -> TabularPolicy {
        spec.to_table().unwrap()
    }

    #[test]
    fn moves_and_walls() {
        let w = Gridworld::new(0.0).unwrap();
        assert_eq!(w.moved(0, 0), 0);
        assert_eq!(w.moved(0, 1), 1);
        assert_eq!(w.moved(0, 2), 4);
        assert_eq!(w.moved(3, 1), 3);
        assert_eq!(w.moved(15, 2), 15);
        // 10×10: (0,9) right is a wall; (9,0) down is a wall; (5,5) up is (4,5) = 45.
        let big = Gridworld::stochastic();
        assert_eq!(big.moved(9, 1), 9);
        assert_eq!(big.moved(90, 2), 90);
        assert_eq!(big.moved(55, 0), 45);
        assert_eq!(big.moved(55, 3), 54);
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
        // gridworld-pg has no +1 at (1,3) and pays +100 at (3,3): −3 − 1 − 1 + 100 = 95.
        assert!(
            (exact_value(&Gridworld::policy_gradient(), &p, 1.0, HORIZON) - 95.0).abs() < 1e-12
        );
    }

    #[test]
    fn stochastic_slips_left_or_right() {
        let w = Gridworld::stochastic();
        // From (5,5) = 55 moving down: (6,5) = 65 w.p. 0.9, then the next direction clockwise,
        // left (5,4) = 54, and right (5,6) = 56, w.p. 0.05 each.
        let t = w.transitions(55, 2);
        assert_eq!(t.map(|x| x.0), [65, 54, 56]);
        assert!((t[0].1 - 0.9).abs() < 1e-15 && (t[1].1 - 0.05).abs() < 1e-15 && t[1].1 == t[2].1);
        // A uniform draw picks the branch: u < 0.9 → intended, [0.9, 0.95) → left, else right.
        assert_eq!(w.step_with(55, 2, 0.5).0, 65);
        assert_eq!(w.step_with(55, 2, 0.92).0, 54);
        assert_eq!(w.step_with(55, 2, 0.97).0, 56);
        // From (8,9) = 89 down enters the terminal (9,9) = 99 with +10; a slip left is (8,8)
        // = 88; right hits the wall and stays at 89, −1 both.
        assert_eq!(w.step_with(89, 2, 0.0), (99, 10.0, true));
        assert_eq!(w.step_with(89, 2, 0.91), (88, -1.0, false));
        assert_eq!(w.step_with(89, 2, 0.99), (89, -1.0, false));
        // +1 at (1,9) = 19 and −10 at (1,1) = 11.
        assert_eq!(w.step_with(9, 2, 0.0), (19, 1.0, false));
        assert_eq!(w.step_with(1, 2, 0.0), (11, -10.0, false));
    }

    #[test]
    fn rare_up_in_the_start_ends_the_episode_with_50() {
        let w = Gridworld::rare_event();
        assert_eq!(w.step_with(0, UP, 0.3), (GOAL, 50.0, true));
        // UP elsewhere is an ordinary move: from (1,0) = 4 to (0,0) with −1; from (0,1) into
        // the wall.
        assert_eq!(w.step_with(4, UP, 0.3), (0, -1.0, false));
        assert_eq!(w.step_with(1, UP, 0.3), (1, -1.0, false));
        // Other actions in the start are ordinary.
        assert_eq!(w.step_with(0, 1, 0.3), (1, -1.0, false));
        // π_e with p = 1 takes the jump at once: v = 50. With p = 0 it never does, and is
        // the `gridworld` π_e renormalised on the other three actions.
        let always = rare_event_eval(1.0).unwrap();
        assert!((exact_value(&w, &always, 1.0, HORIZON) - 50.0).abs() < 1e-12);
        let p = rare_event_eval(0.25).unwrap();
        assert!((p.prob(0, UP) - 0.25).abs() < 1e-15);
        // θ = 1 in the start: right and down have e/(2e + 1) of the remaining 0.75 each.
        let e = 1f64.exp();
        assert!((p.prob(0, 1) - 0.75 * e / (2.0 * e + 1.0)).abs() < 1e-12);
        assert_eq!(p.row(5), table(&toward_goal(1.0)).row(5));
        assert!(rare_event_eval(1.5).is_err());
    }

    #[test]
    fn transition_rows_sum_to_one() {
        for w in [
            Gridworld::new(0.3).unwrap(),
            Gridworld::stochastic(),
            Gridworld::rare_event(),
        ] {
            for s in 0..w.num_states() {
                for a in 0..NUM_ACTIONS {
                    let total: f64 = w.transitions(s, a).iter().map(|t| t.1).sum();
                    assert!((total - 1.0).abs() < 1e-12);
                }
            }
        }
        assert!(Gridworld::new(1.5).is_err());
    }

    #[test]
    fn configs_are_checked() {
        let base = GridConfig::gridworld(0.0);
        let bad = [
            GridConfig {
                rows: 0,
                ..base.clone()
            },
            GridConfig {
                start: (4, 0),
                ..base.clone()
            },
            GridConfig {
                terminals: vec![(0, 0)],
                ..base.clone()
            },
            GridConfig {
                rewards: vec![((1, 7), 1.0)],
                ..base.clone()
            },
            GridConfig {
                gamma: 1.1,
                ..base.clone()
            },
            GridConfig {
                default_reward: f64::NAN,
                ..base.clone()
            },
        ];
        for c in bad {
            assert!(Gridworld::from_config(c.clone()).is_err(), "{c:?}");
        }
    }

    #[test]
    fn info_lists_the_constants() {
        let info = Gridworld::new(0.0).unwrap().info();
        assert_eq!(info.name, "gridworld");
        let get = |k: &str| info.constants.iter().find(|c| c.0 == k).unwrap().1.clone();
        assert_eq!(
            get("rewards"),
            "+10 terminal (3,3), -10 (1,1), +1 (1,3), -1 else"
        );
        assert_eq!(get("size"), "4x4");
        let info = Gridworld::stochastic().info();
        assert_eq!(
            (info.name.as_str(), info.observation.clone()),
            ("gridworld-stochastic", Space::Discrete { n: 100 })
        );
        let info = Gridworld::rare_event().info();
        assert!(info.constants.iter().any(|c| c.0 == "shortcut"));
    }

    /// exact_value and monte_carlo_value agree within 4 standard errors.
    fn agree(world: &Gridworld, policy: &TabularPolicy, episodes: u64) {
        let exact = exact_value(world, policy, 1.0, HORIZON);
        let (mean, se) = monte_carlo_value(world, policy, episodes, 11);
        assert!(
            (mean - exact).abs() < 4.0 * se,
            "{}: exact {exact}, MC {mean} ± {se}",
            world.info().name
        );
    }

    #[test]
    fn gridworld_exact_matches_monte_carlo() {
        let w = Gridworld::new(0.2).unwrap();
        agree(&w, &table(&toward_goal(1.0)), 20_000);
        agree(&w, &table(&toward_goal(0.5)), 20_000);
    }

    #[test]
    fn gridworld_pg_exact_matches_monte_carlo() {
        let w = Gridworld::policy_gradient();
        agree(&w, &table(&toward_goal(1.0)), 20_000);
        agree(&w, &table(&toward_goal(0.0)), 20_000);
    }

    #[test]
    fn gridworld_stochastic_exact_matches_monte_carlo() {
        let w = Gridworld::stochastic();
        agree(&w, &table(&w.toward_goal(1.0)), 10_000);
        agree(&w, &table(&w.toward_goal(2.0)), 10_000);
    }

    #[test]
    fn gridworld_rare_exact_matches_monte_carlo() {
        let w = Gridworld::rare_event();
        agree(&w, &rare_event_eval(0.05).unwrap(), 20_000);
        agree(&w, &rare_event_eval(0.5).unwrap(), 20_000);
    }
}
