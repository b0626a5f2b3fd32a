//! Cliff World, the continuous 2-D domain of Appendix F.4.2 and Section 8.4.1: a point mass
//! that must pass between and around cliffs to reach a goal g.
//!
//! What the text fixes: the state is (x, y, vx, vy), actions are x and y accelerations, the
//! dynamics are linear with additive Gaussian noise, the reward is minus the agent's distance
//! to the goal and the size of its action, r(s, a) = −(‖s − g‖₁ + ‖a‖₁), and falling off a
//! cliff costs a large penalty. π_e and π_b are N(π_d(s), Σ) around a hand-coded
//! deterministic π_d, with Σ = 0.5²I and Σ = I; π_d is [`CliffWorld::default_action`].
//!
//! What it leaves open, chosen here (all listed in [`EnvInfo::constants`]):
//! - dynamics: the [`PointMass`] of [`super::continuous`] with Δt = [`DT`] = 0.25 s and
//!   σ = [`NOISE_STD`] = 0.05 on each state coordinate; actions unbounded (clipping would
//!   make the dynamics nonlinear and the linear-regression model of Section 8.4.1 wrong);
//! - reward: R_t = −(‖p_t − g‖₁ + ‖a_t‖₁) with p_t the position *before* the step (the
//!   "distance to the goal" of the text: velocity is not penalised), and, when the step's
//!   path from p_t to p_{t+1} touches a cliff, a further −[`CLIFF_PENALTY`] = −1000 and
//!   the episode ends;
//! - layout (units are metres; cliffs are closed axis-aligned rectangles [`CLIFFS`]):
//!
//! ```text
//!    y
//!    5 ┤      ┌─┐
//!      │      │A│               A: x ∈ [3, 4],     y ∈ [0.75, 5]
//! 0.75 ┤      └─┘    ┌─┐        B: x ∈ [3, 4],     y ∈ [−5, −0.75]
//!    0 ┤ S           │C│    G   C: x ∈ [6.5, 7.5], y ∈ [−1, 1]
//!−0.75 ┤      ┌─┐    └─┘        S: start (0, 0)    G: goal (10, 0)
//!      │      │B│
//!   −5 ┤      └─┘
//!      └──────┴─┴────┴─┴────┴── x
//!      0      3 4  6.5 7.5  10
//! ```
//!
//!   the agent goes *between* A and B (the gap |y| < 0.75) and *around* C, as in
//!   Figure F.2;
//! - start: position (0, 0) plus U[−0.25, 0.25]² jitter, velocity 0;
//! - L = [`HORIZON`] = 40 (10 s), γ = 1.
//!
//! With these, over 20 000 episodes each (the ignored test `fall_rates`), π_d alone falls
//! in none, π_e = N(π_d, 0.5²I) in 0.06% and π_b = N(π_d, I) in 2.9%, with mean returns
//! −244, −265 and −323: rare, large penalties give the heavy-tailed returns that Chapter 8's
//! confidence bounds must handle.

use rand::RngExt;

use super::continuous::{PointMass, real_action};
use super::env::{EnvInfo, EnvRng, Environment, Point, Space, Transition};

/// L (chosen: 10 s at Δt = 0.25 s).
pub const HORIZON: usize = 40;
/// Δt in seconds (chosen).
pub const DT: f64 = 0.25;
/// σ of the additive noise on each state coordinate (chosen).
pub const NOISE_STD: f64 = 0.05;
/// The goal g (chosen).
pub const GOAL: [f64; 2] = [10.0, 0.0];
/// The centre of the start region (chosen).
pub const START: [f64; 2] = [0.0, 0.0];
/// The start position is START + U[−START_JITTER, START_JITTER]² (chosen).
pub const START_JITTER: f64 = 0.25;
/// The penalty for falling off a cliff, subtracted from that step's reward (chosen).
pub const CLIFF_PENALTY: f64 = 1000.0;

/// A closed axis-aligned rectangle [x0, x1] × [y0, y1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// x0, x1.
    pub x: [f64; 2],
    /// y0, y1.
    pub y: [f64; 2],
}

impl Rect {
    /// True when the segment from `p` to `q` touches the rectangle (Liang–Barsky clipping:
    /// the segment p + t(q − p), t ∈ [0, 1], meets each slab on an interval of t; it touches
    /// the rectangle when the two intervals overlap).
    pub fn touches(&self, p: [f64; 2], q: [f64; 2]) -> bool {
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (k, [lo, hi]) in [self.x, self.y].into_iter().enumerate() {
            let d = q[k] - p[k];
            if d == 0.0 {
                if p[k] < lo || p[k] > hi {
                    return false;
                }
                continue;
            }
            let (a, b) = ((lo - p[k]) / d, (hi - p[k]) / d);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
            if t0 > t1 {
                return false;
            }
        }
        true
    }
}

/// The cliffs A, B and C of the module's layout.
pub const CLIFFS: [Rect; 3] = [
    Rect {
        x: [3.0, 4.0],
        y: [0.75, 5.0],
    },
    Rect {
        x: [3.0, 4.0],
        y: [-5.0, -0.75],
    },
    Rect {
        x: [6.5, 7.5],
        y: [-1.0, 1.0],
    },
];

/// The hand-coded π_d's constants (chosen): target forward speed, its gain toward the goal,
/// the speed gain, the lateral PD gains and the bound on each action coordinate.
const PD_MAX_SPEED: f64 = 1.5;
const PD_GOAL_GAIN: f64 = 1.0;
const PD_SPEED_GAIN: f64 = 2.0;
const PD_POSITION_GAIN: f64 = 6.0;
const PD_VELOCITY_GAIN: f64 = 4.0;
const PD_MAX_ACCEL: f64 = 3.0;
/// π_d's reference path y_ref(x) as (x, y) corners, linear between them and flat beyond:
/// on the axis through the A–B gap, over C at y = 2, back to the axis before the goal.
const PD_PATH: [[f64; 2]; 4] = [[4.0, 0.0], [5.5, 2.0], [8.0, 2.0], [9.0, 0.0]];

/// Cliff World.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CliffWorld {
    dynamics: PointMass,
}

impl Default for CliffWorld {
    /// The domain with the constants above.
    fn default() -> Self {
        CliffWorld {
            dynamics: PointMass::new(DT, NOISE_STD).expect("constants are valid"),
        }
    }
}

impl CliffWorld {
    /// The domain with noise σ = `noise_std` instead of [`NOISE_STD`].
    ///
    /// # Errors
    /// A message when `noise_std` is not a finite number ≥ 0.
    pub fn with_noise_std(noise_std: f64) -> Result<Self, String> {
        Ok(CliffWorld {
            dynamics: PointMass::new(DT, noise_std)?,
        })
    }

    /// The point-mass dynamics.
    pub fn dynamics(&self) -> &PointMass {
        &self.dynamics
    }

    /// −(‖p − g‖₁ + ‖a‖₁) for the state `s` = (x, y, vx, vy) and action `a`, before any
    /// cliff penalty.
    pub fn reward(s: &[f64; 4], a: [f64; 2]) -> f64 {
        -((s[0] - GOAL[0]).abs() + (s[1] - GOAL[1]).abs() + a[0].abs() + a[1].abs())
    }

    /// True when the move from position `p` to `q` touches a cliff.
    pub fn falls(p: [f64; 2], q: [f64; 2]) -> bool {
        CLIFFS.iter().any(|c| c.touches(p, q))
    }

    /// π_d(s), the hand-coded deterministic policy whose action is the mean of π_e and π_b
    /// (Appendix F.4.2). A speed controller drives x toward the goal,
    /// a_x = k_v·(v_ref − vx) with v_ref = clamp(k_g·(g_x − x), ±v_max), and a PD controller
    /// holds y on the reference path, a_y = k_p·(y_ref(x) − y) − k_d·vy; each coordinate is
    /// clipped to ±a_max. Constants: v_max = 1.5, k_g = 1, k_v = 2, k_p = 6, k_d = 4,
    /// a_max = 3; y_ref runs along y = 0 through the A–B gap, rises linearly from (4, 0) to
    /// (5.5, 2), stays at 2 over C until x = 8, and returns to 0 at x = 9.
    pub fn default_action(s: &[f64]) -> [f64; 2] {
        let get = |i: usize| s.get(i).copied().unwrap_or(0.0);
        let (x, y, vx, vy) = (get(0), get(1), get(2), get(3));
        let v_ref = (PD_GOAL_GAIN * (GOAL[0] - x)).clamp(-PD_MAX_SPEED, PD_MAX_SPEED);
        let ax = PD_SPEED_GAIN * (v_ref - vx);
        let ay = PD_POSITION_GAIN * (reference_y(x) - y) - PD_VELOCITY_GAIN * vy;
        [
            ax.clamp(-PD_MAX_ACCEL, PD_MAX_ACCEL),
            ay.clamp(-PD_MAX_ACCEL, PD_MAX_ACCEL),
        ]
    }
}

/// y_ref(x): piecewise linear through [`PD_PATH`], flat outside it.
fn reference_y(x: f64) -> f64 {
    let first = PD_PATH[0];
    let last = PD_PATH[PD_PATH.len() - 1];
    if x.is_nan() || x <= first[0] {
        return first[1];
    }
    if x >= last[0] {
        return last[1];
    }
    PD_PATH
        .windows(2)
        .find(|w| x <= w[1][0])
        .map_or(last[1], |w| {
            w[0][1] + (w[1][1] - w[0][1]) * (x - w[0][0]) / (w[1][0] - w[0][0])
        })
}

impl Environment for CliffWorld {
    type State = [f64; 4];

    fn info(&self) -> EnvInfo {
        let cliffs: Vec<String> = CLIFFS
            .iter()
            .map(|c| format!("[{}, {}]x[{}, {}]", c.x[0], c.x[1], c.y[0], c.y[1]))
            .collect();
        EnvInfo {
            name: "cliff-world".into(),
            observation: Space::unbounded(4),
            action: Space::unbounded(2),
            horizon: HORIZON,
            gamma: 1.0,
            constants: vec![
                ("state".into(), "(x, y, vx, vy)".into()),
                ("action".into(), "(ax, ay), unbounded".into()),
                ("dynamics".into(), "p' = p + dt v + sigma w_p, v' = v + dt a + sigma w_v, w ~ N(0, I)".into()),
                ("dt".into(), DT.to_string()),
                ("noise_std".into(), self.dynamics.noise_std().to_string()),
                ("goal".into(), format!("({}, {})", GOAL[0], GOAL[1])),
                ("reward".into(), "-(||p_t - goal||_1 + ||a_t||_1), minus cliff_penalty on a fall".into()),
                ("cliffs".into(), cliffs.join(" ")),
                ("cliff_penalty".into(), CLIFF_PENALTY.to_string()),
                ("terminal".into(), "the step's segment p_t -> p_{t+1} touches a cliff".into()),
                ("start".into(), format!("p = ({}, {}) + U[-{START_JITTER}, {START_JITTER}]^2, v = 0", START[0], START[1])),
                ("pi_d".into(), "a_x = 2 (clamp(g_x - x, +-1.5) - vx), a_y = 6 (y_ref(x) - y) - 4 vy, clip +-3; y_ref through (4,0) (5.5,2) (8,2) (9,0)".into()),
            ],
        }
    }

    fn reset(&self, rng: &mut EnvRng) -> [f64; 4] {
        let j = START_JITTER;
        let x = START[0] + rng.random_range(-j..j);
        let y = START[1] + rng.random_range(-j..j);
        [x, y, 0.0, 0.0]
    }

    fn observe(&self, state: &[f64; 4], out: &mut Point) {
        out.vector_mut(4).copy_from_slice(state);
    }

    fn step(&self, state: &mut [f64; 4], action: &Point, rng: &mut EnvRng) -> Transition {
        let a = real_action::<2>(action);
        let mut reward = Self::reward(state, a);
        let from = [state[0], state[1]];
        self.dynamics.step(state, a, rng);
        let fell = Self::falls(from, [state[0], state[1]]);
        if fell {
            reward -= CLIFF_PENALTY;
        }
        Transition {
            reward,
            terminal: fell,
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::domains::noise::normal_pair;
    use crate::domains::sample::episode_rng;

    /// One episode of N(π_d(s), std²I): (return, fell).
    fn episode(env: &CliffWorld, std: f64, seed: u64, e: u64) -> (f64, bool) {
        let mut rng = episode_rng(seed, e);
        let mut s = env.reset(&mut rng);
        let mut g = 0.0;
        for _ in 0..HORIZON {
            let [mx, my] = CliffWorld::default_action(&s);
            let (z1, z2) = normal_pair(&mut rng);
            let tr = env.step(
                &mut s,
                &Point::Vector(vec![mx + std * z1, my + std * z2]),
                &mut rng,
            );
            g += tr.reward;
            if tr.terminal {
                return (g, true);
            }
        }
        (g, false)
    }

    #[test]
    fn segments_and_rectangles() {
        let r = Rect {
            x: [3.0, 4.0],
            y: [1.0, 5.0],
        };
        assert!(r.touches([3.5, 2.0], [3.5, 2.0])); // a point inside
        assert!(r.touches([2.0, 3.0], [5.0, 3.0])); // straight through
        assert!(r.touches([2.0, 0.0], [3.0, 1.0])); // ends on the corner (closed rectangle)
        assert!(!r.touches([2.0, 0.0], [5.0, 0.5])); // passes below
        assert!(!r.touches([0.0, 0.0], [2.9, 3.0])); // stops short
        assert!(r.touches([2.0, 0.0], [5.0, 3.0])); // diagonal, crosses x = 3.5 at y = 1.5
        assert!(!r.touches([2.0, 0.0], [4.5, 0.99])); // diagonal, under the corner (4, 1)
    }

    #[test]
    fn stepping_into_a_cliff_is_penalised_and_terminal() {
        // From (2.9, 2, 1, 0) with a = (0, 0) and no noise: p' = (2.9 + 0.25, 2) = (3.15, 2),
        // inside cliff A. R = −(|2.9 − 10| + |2 − 0| + 0) − 1000 = −9.1 − 1000 = −1009.1.
        let env = CliffWorld::with_noise_std(0.0).unwrap();
        let mut rng = EnvRng::seed_from_u64(0);
        let mut s = [2.9, 2.0, 1.0, 0.0];
        let tr = env.step(&mut s, &Point::Vector(vec![0.0, 0.0]), &mut rng);
        assert!(tr.terminal);
        assert!((tr.reward + 1009.1).abs() < 1e-12, "{}", tr.reward);
        // Jumping clean over cliff C in one step still falls: the path crosses it.
        let mut s = [6.0, 0.0, 8.0, 0.0];
        let tr = env.step(&mut s, &Point::Vector(vec![0.0, 0.0]), &mut rng);
        assert_eq!(s[0], 8.0);
        assert!(tr.terminal && tr.reward < -CLIFF_PENALTY);
    }

    #[test]
    fn safe_step_by_hand() {
        // From (0, 0, 1, 0) with a = (1, −2): R = −(10 + 0 + 1 + 2) = −13;
        // p' = (0.25, 0), v' = (1.25, −0.5).
        let env = CliffWorld::with_noise_std(0.0).unwrap();
        let mut s = [0.0, 0.0, 1.0, 0.0];
        let tr = env.step(
            &mut s,
            &Point::Vector(vec![1.0, -2.0]),
            &mut EnvRng::seed_from_u64(0),
        );
        assert_eq!(s, [0.25, 0.0, 1.25, -0.5]);
        assert_eq!(
            tr,
            Transition {
                reward: -13.0,
                terminal: false
            }
        );
    }

    #[test]
    fn default_action_by_hand() {
        // s = (0, 0.25, 1, −0.25): v_ref = clamp(10, ±1.5) = 1.5, a_x = 2·(1.5 − 1) = 1;
        // y_ref(0) = 0, a_y = 6·(0 − 0.25) − 4·(−0.25) = −0.5.
        assert_eq!(
            CliffWorld::default_action(&[0.0, 0.25, 1.0, -0.25]),
            [1.0, -0.5]
        );
        // s = (6.75, 0, 1.5, 0): y_ref = 2 over C, a_y = 6·2 = 12 → clipped to 3; a_x = 0.
        assert_eq!(
            CliffWorld::default_action(&[6.75, 0.0, 1.5, 0.0]),
            [0.0, 3.0]
        );
        // Halfway up the ramp, x = 4.75: y_ref = 1.
        assert!((reference_y(4.75) - 1.0).abs() < 1e-15);
        assert_eq!(
            (reference_y(-3.0), reference_y(20.0), reference_y(f64::NAN)),
            (0.0, 0.0, 0.0)
        );
    }

    #[test]
    fn noiseless_default_policy_reaches_the_goal_safely() {
        let env = CliffWorld::with_noise_std(0.0).unwrap();
        let (g, fell) = episode(&env, 0.0, 1, 0);
        assert!(!fell, "π_d fell: return {g}");
        let mut rng = EnvRng::seed_from_u64(0);
        let mut s = [0.0, 0.0, 0.0, 0.0];
        for _ in 0..HORIZON {
            let a = CliffWorld::default_action(&s);
            assert!(
                !env.step(&mut s, &Point::Vector(a.to_vec()), &mut rng)
                    .terminal
            );
        }
        assert!(
            (s[0] - GOAL[0]).abs() + (s[1] - GOAL[1]).abs() < 0.5,
            "ended at {s:?}"
        );
    }

    #[test]
    fn same_seed_same_episode() {
        let env = CliffWorld::default();
        assert_eq!(episode(&env, 1.0, 3, 7), episode(&env, 1.0, 3, 7));
        assert_ne!(episode(&env, 1.0, 3, 7), episode(&env, 1.0, 3, 8));
        let info = env.info();
        assert_eq!(
            (
                info.name.as_str(),
                info.horizon,
                info.observation.dim(),
                info.action.dim()
            ),
            ("cliff-world", 40, 4, 2)
        );
    }

    #[test]
    #[ignore = "prints fall rates and mean returns of π_d, π_e, π_b; run with --ignored --nocapture"]
    fn fall_rates() {
        let env = CliffWorld::default();
        for std in [0.0, 0.5, 1.0] {
            let n = 20_000;
            let (mut g, mut falls) = (0.0, 0);
            for e in 0..n {
                let (ret, fell) = episode(&env, std, 42, e);
                g += ret;
                falls += usize::from(fell);
            }
            println!(
                "std {std}: falls {:.4}, mean return {:.2}",
                falls as f64 / n as f64,
                g / n as f64
            );
        }
    }
}
