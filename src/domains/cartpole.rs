//! Cart Pole, the classic balancing task (Barto, Sutton & Anderson, 1983) as OpenAI Gym's
//! CartPole-v1 implements it, used in Section 4.4.1 (Chapter 4) and Section 6.4.1.4.
//!
//! A pole hinged on a cart must be kept upright by pushing the cart left or right with a
//! fixed force. State and observation (x, ẋ, θ, θ̇): cart position and velocity, pole angle
//! from upright (positive leaning toward +x) and its rate. Actions: 0 pushes with −10 N, 1
//! with +10 N (any other action counts as 0). Gym's constants: g = 9.8, cart mass 1.0, pole
//! mass 0.1, pole half-length 0.5 (a thin rod), τ = 0.02 s, explicit Euler. Start: each
//! coordinate uniform on [−0.05, 0.05]. R = +1 for every step, the terminating one
//! included, and the episode ends once |x| > 2.4 or |θ| > 12°. γ = 1.
//!
//! # Formula
//! With F the force, M = 1.1 the total mass, m_p l = 0.05 (pole mass × half-length) and
//! κ = 4/3 (the thin rod's (I + m_p l²)/(m_p l²)):
//!
//! ```text
//! temp = (F + m_p l θ̇² sin θ) / M
//! θ̈    = (g sin θ − cos θ · temp) / (l (κ − m_p cos² θ / M))
//! ẍ    = temp − m_p l θ̈ cos θ / M
//! x' = x + τ ẋ,  ẋ' = ẋ + τ ẍ,  θ' = θ + τ θ̇,  θ̇' = θ̇ + τ θ̈
//! ```
//!
//! L: Section 4.4.1.3 limits episodes to 25 steps, the default here ([`HORIZON`]); Sections
//! 4.4.1.1–4.4.1.2 and 6.4.1.4 do not state L (Gym's CartPole-v0 stops at 200 and v1 at
//! 500): pick one with [`CartPole::with_horizon`].

use rand::RngExt;

use super::env::{EnvInfo, EnvRng, Environment, Point, Space, Transition};

/// The default L: Section 4.4.1.3's 25 steps.
pub const HORIZON: usize = 25;
/// Gravity g (m/s²).
pub const GRAVITY: f64 = 9.8;
/// Cart mass (kg).
pub const CART_MASS: f64 = 1.0;
/// Pole mass (kg).
pub const POLE_MASS: f64 = 0.1;
/// Half the pole's length, its pivot-to-centre-of-mass distance (m).
pub const HALF_LENGTH: f64 = 0.5;
/// The force magnitude of both actions (N).
pub const FORCE: f64 = 10.0;
/// τ, the Euler step (s).
pub const TAU: f64 = 0.02;
/// The episode ends once |x| exceeds this (m).
pub const X_THRESHOLD: f64 = 2.4;
/// The episode ends once |θ| exceeds this: 12° in radians.
pub const THETA_THRESHOLD: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
/// Each start coordinate is uniform on [−START_HALF_WIDTH, START_HALF_WIDTH].
pub const START_HALF_WIDTH: f64 = 0.05;

/// The physical constants of a cart with a pole hinged on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPoleDynamics {
    /// g.
    pub gravity: f64,
    /// Cart mass.
    pub cart_mass: f64,
    /// Pole mass m_p.
    pub pole_mass: f64,
    /// Pivot to the pole's centre of mass, l.
    pub half_length: f64,
    /// κ = (I + m_p l²)/(m_p l²), I the pole's moment of inertia about its centre: 4/3 for a
    /// thin rod of length 2l.
    pub inertia_factor: f64,
}

/// Gym's cart-pole: g 9.8, masses 1.0 and 0.1, half-length 0.5, thin rod.
pub const GYM_DYNAMICS: CartPoleDynamics = CartPoleDynamics {
    gravity: GRAVITY,
    cart_mass: CART_MASS,
    pole_mass: POLE_MASS,
    half_length: HALF_LENGTH,
    inertia_factor: 4.0 / 3.0,
};

impl CartPoleDynamics {
    /// (ẍ, θ̈) at pole angle `theta` (from upright), rate `theta_dot` and force `force` (the
    /// module's formula with κ = `inertia_factor`).
    pub fn accelerations(&self, theta: f64, theta_dot: f64, force: f64) -> (f64, f64) {
        let total = self.cart_mass + self.pole_mass;
        let ml = self.pole_mass * self.half_length;
        let (sin, cos) = theta.sin_cos();
        let temp = (force + ml * theta_dot * theta_dot * sin) / total;
        let theta_acc = (self.gravity * sin - cos * temp)
            / (self.half_length * (self.inertia_factor - self.pole_mass * cos * cos / total));
        let x_acc = temp - ml * theta_acc * cos / total;
        (x_acc, theta_acc)
    }
}

/// One Euler step of [`TAU`] from (x, ẋ, θ, θ̇) with accelerations (ẍ, θ̈): positions move
/// with the old velocities, as in Gym.
pub fn euler(s: &[f64; 4], x_acc: f64, theta_acc: f64) -> [f64; 4] {
    [
        s[0] + TAU * s[1],
        s[1] + TAU * x_acc,
        s[2] + TAU * s[3],
        s[3] + TAU * theta_acc,
    ]
}

/// Cart Pole with horizon L.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPole {
    horizon: usize,
}

impl Default for CartPole {
    /// L = 25 (Section 4.4.1.3).
    fn default() -> Self {
        CartPole { horizon: HORIZON }
    }
}

impl CartPole {
    /// Cart Pole whose episodes stop after `horizon` steps.
    ///
    /// # Errors
    /// A message when `horizon` is 0.
    pub fn with_horizon(horizon: usize) -> Result<Self, String> {
        if horizon == 0 {
            return Err("the cart-pole horizon must be at least 1 step".into());
        }
        Ok(CartPole { horizon })
    }

    /// L.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// True when the state (x, ẋ, θ, θ̇) is past a threshold.
    pub fn is_terminal(s: &[f64; 4]) -> bool {
        s[0] < -X_THRESHOLD
            || s[0] > X_THRESHOLD
            || s[2] < -THETA_THRESHOLD
            || s[2] > THETA_THRESHOLD
    }
}

impl Environment for CartPole {
    type State = [f64; 4];

    fn info(&self) -> EnvInfo {
        let high = [
            2.0 * X_THRESHOLD,
            f64::INFINITY,
            2.0 * THETA_THRESHOLD,
            f64::INFINITY,
        ];
        EnvInfo {
            name: "cartpole".into(),
            observation: Space::Box {
                low: high.iter().map(|h| -h).collect(),
                high: high.to_vec(),
            },
            action: Space::Discrete { n: 2 },
            horizon: self.horizon,
            gamma: 1.0,
            constants: vec![
                (
                    "state".into(),
                    "(x, x_dot, theta, theta_dot), theta from upright".into(),
                ),
                ("action".into(), "0: force -10, 1: force +10".into()),
                ("gravity".into(), GRAVITY.to_string()),
                ("cart_mass".into(), CART_MASS.to_string()),
                ("pole_mass".into(), POLE_MASS.to_string()),
                ("half_length".into(), HALF_LENGTH.to_string()),
                ("force".into(), FORCE.to_string()),
                ("tau".into(), TAU.to_string()),
                ("integrator".into(), "explicit Euler".into()),
                (
                    "terminal".into(),
                    format!("|x| > {X_THRESHOLD} or |theta| > 12 deg"),
                ),
                (
                    "reward".into(),
                    "+1 per step, the terminating step included".into(),
                ),
                (
                    "start".into(),
                    format!("each coordinate ~ U[-{START_HALF_WIDTH}, {START_HALF_WIDTH}]"),
                ),
            ],
        }
    }

    fn reset(&self, rng: &mut EnvRng) -> [f64; 4] {
        let w = START_HALF_WIDTH;
        std::array::from_fn(|_| rng.random_range(-w..w))
    }

    fn observe(&self, state: &[f64; 4], out: &mut Point) {
        out.vector_mut(4).copy_from_slice(state);
    }

    fn step(&self, s: &mut [f64; 4], action: &Point, _rng: &mut EnvRng) -> Transition {
        let force = if action.as_discrete() == Some(1) {
            FORCE
        } else {
            -FORCE
        };
        let (x_acc, theta_acc) = GYM_DYNAMICS.accelerations(s[2], s[3], force);
        *s = euler(s, x_acc, theta_acc);
        Transition {
            reward: 1.0,
            terminal: Self::is_terminal(s),
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::domains::sample::episode_rng;

    fn close(a: &[f64; 4], b: &[f64; 4]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-14)
    }

    #[test]
    fn one_euler_step_from_rest_by_hand() {
        // s = 0, push right (F = 10): temp = 10/1.1 = 100/11;
        // θ̈ = −(100/11) / (0.5·(4/3 − 0.1/1.1)) = −(100/11)/(41/66) = −600/41;
        // ẍ = 100/11 − (0.05/1.1)·(−600/41) = 100/11 + 300/451 = 4400/451.
        // Euler: x' = 0, ẋ' = 0.02·4400/451 = 88/451, θ' = 0, θ̇' = −0.02·600/41 = −12/41.
        let env = CartPole::default();
        let mut s = [0.0; 4];
        let tr = env.step(&mut s, &Point::Discrete(1), &mut EnvRng::seed_from_u64(0));
        assert!(close(&s, &[0.0, 88.0 / 451.0, 0.0, -12.0 / 41.0]), "{s:?}");
        assert_eq!(
            tr,
            Transition {
                reward: 1.0,
                terminal: false
            }
        );
        // Pushing left mirrors it.
        let mut s = [0.0; 4];
        env.step(&mut s, &Point::Discrete(0), &mut EnvRng::seed_from_u64(0));
        assert!(close(&s, &[0.0, -88.0 / 451.0, 0.0, 12.0 / 41.0]), "{s:?}");
    }

    #[test]
    fn one_euler_step_tilted_by_hand() {
        // s = (0.1, 0.2, 0.05, −0.3), push left (F = −10). Written out term by term:
        let (x, xd, th, thd) = (0.1, 0.2, 0.05f64, -0.3);
        let temp = (-10.0 + 0.05 * thd * thd * th.sin()) / 1.1;
        let thacc =
            (9.8 * th.sin() - th.cos() * temp) / (0.5 * (4.0 / 3.0 - 0.1 * th.cos().powi(2) / 1.1));
        let xacc = temp - 0.05 * thacc * th.cos() / 1.1;
        let want = [
            x + 0.02 * xd,
            xd + 0.02 * xacc,
            th + 0.02 * thd,
            thd + 0.02 * thacc,
        ];
        let mut s = [x, xd, th, thd];
        CartPole::default().step(&mut s, &Point::Discrete(0), &mut EnvRng::seed_from_u64(0));
        assert!(close(&s, &want), "{s:?} vs {want:?}");
        // Explicit Euler: positions move with the old velocities, x' = 0.1 + 0.02·0.2 = 0.104.
        assert!((s[0] - 0.104).abs() < 1e-15 && (s[2] - 0.044).abs() < 1e-15);
    }

    #[test]
    fn termination_thresholds() {
        let env = CartPole::default();
        let mut rng = EnvRng::seed_from_u64(0);
        // x' = 2.39 + 0.02·1 = 2.41 > 2.4: terminal, still rewarded +1.
        let mut s = [2.39, 1.0, 0.0, 0.0];
        assert_eq!(
            env.step(&mut s, &Point::Discrete(1), &mut rng),
            Transition {
                reward: 1.0,
                terminal: true
            }
        );
        // x' = 2.39 + 0.02·0.4 = 2.398: not yet.
        let mut s = [2.39, 0.4, 0.0, 0.0];
        assert!(!env.step(&mut s, &Point::Discrete(1), &mut rng).terminal);
        // θ' = −(12° − 0.001) − 0.02·0.1 is 0.001 past −12°.
        let mut s = [0.0, 0.0, -(THETA_THRESHOLD - 0.001), -0.1];
        assert!(env.step(&mut s, &Point::Discrete(1), &mut rng).terminal);
        assert!((THETA_THRESHOLD - 0.209_439_510_239_319_55).abs() < 1e-16);
        assert!(CartPole::is_terminal(&[-2.41, 0.0, 0.0, 0.0]));
        assert!(CartPole::is_terminal(&[0.0, 0.0, 0.21, 0.0]));
        assert!(!CartPole::is_terminal(&[2.4, 0.0, THETA_THRESHOLD, 0.0]));
    }

    #[test]
    fn horizon_spaces_and_start() {
        assert_eq!(CartPole::default().info().horizon, 25);
        assert_eq!(CartPole::with_horizon(200).unwrap().info().horizon, 200);
        assert!(CartPole::with_horizon(0).is_err());
        let info = CartPole::default().info();
        assert_eq!(
            (
                info.name.as_str(),
                info.action.clone(),
                info.observation.dim()
            ),
            ("cartpole", Space::Discrete { n: 2 }, 4)
        );
        for e in 0..100 {
            let s = CartPole::default().reset(&mut episode_rng(1, e));
            assert!(s.iter().all(|v| v.abs() <= START_HALF_WIDTH));
        }
    }

    #[test]
    fn same_seed_same_episode() {
        let run = |seed| {
            let env = CartPole::with_horizon(500).unwrap();
            let mut rng = episode_rng(seed, 0);
            let mut s = env.reset(&mut rng);
            let mut out = vec![s];
            for t in 0..500 {
                // Push toward the pole's lean, a crude balancer, with an alternating twist.
                let a = usize::from(s[2] + 0.1 * s[3] > 0.0) ^ usize::from(t % 7 == 0);
                let tr = env.step(&mut s, &Point::Discrete(a), &mut rng);
                // Observations stay inside the declared box (twice the thresholds).
                let Space::Box { low, high } = env.info().observation else {
                    unreachable!()
                };
                assert!((0..4).all(|i| low[i] <= s[i] && s[i] <= high[i]), "{s:?}");
                out.push(s);
                if tr.terminal {
                    break;
                }
            }
            out
        };
        assert_eq!(run(4), run(4));
        assert_ne!(run(4), run(5));
    }
}
