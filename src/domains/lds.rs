//! The linear dynamical system (LDS) of Appendix F.3.3 and Section 6.4.1.3: a point mass in
//! the plane, steered toward a goal by x and y accelerations.
//!
//! What the text fixes: two dimensions, actions are the x and y accelerations, the dynamics
//! are linear with additive Gaussian noise, L = 20, and the reward is proportional to the
//! distance from the goal, which is the origin ("the reward is the agent's distance to the
//! origin", Section 6.4.1.3). γ = 1 (Section 6.4.1.3 sets the advantage estimator's γ to 1).
//!
//! What it leaves open, chosen here (all listed in [`EnvInfo::constants`]):
//! - dynamics: the [`PointMass`] of [`super::continuous`], s' = A s + B a + σ w, with
//!   Δt = [`DT`] = 0.2 s and σ = [`NOISE_STD`] = 0.05 on each of (x, y, vx, vy);
//! - reward: R_t = −‖p_{t+1} − g‖₂, minus the Euclidean distance of the position *after*
//!   the step to the goal g = (0, 0) (coefficient 1, negative so that nearer is better);
//! - start: position uniform on [−1, 1]², velocity 0;
//! - actions are unbounded reals (no clipping keeps the dynamics linear); no terminal state,
//!   every episode lasts L steps.
//!
//! The observation is the full state (x, y, vx, vy).

use rand::RngExt;

use super::continuous::{PointMass, real_action};
use super::env::{EnvInfo, EnvRng, Environment, Point, Space, Transition};

/// L (Appendix F.3.3).
pub const HORIZON: usize = 20;
/// Δt in seconds (chosen).
pub const DT: f64 = 0.2;
/// σ of the additive noise on each state coordinate (chosen).
pub const NOISE_STD: f64 = 0.05;
/// The goal g, the origin (Section 6.4.1.3).
pub const GOAL: [f64; 2] = [0.0, 0.0];
/// The start position is uniform on [−START_HALF_WIDTH, START_HALF_WIDTH]² (chosen).
pub const START_HALF_WIDTH: f64 = 1.0;

/// The linear dynamical system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lds {
    dynamics: PointMass,
}

impl Default for Lds {
    /// The domain with the constants above.
    fn default() -> Self {
        Lds {
            dynamics: PointMass::new(DT, NOISE_STD).expect("constants are valid"),
        }
    }
}

impl Lds {
    /// The domain with noise σ = `noise_std` instead of [`NOISE_STD`] (0 makes it
    /// deterministic after the start).
    ///
    /// # Errors
    /// A message when `noise_std` is not a finite number ≥ 0.
    pub fn with_noise_std(noise_std: f64) -> Result<Self, String> {
        Ok(Lds {
            dynamics: PointMass::new(DT, noise_std)?,
        })
    }

    /// The point-mass dynamics.
    pub fn dynamics(&self) -> &PointMass {
        &self.dynamics
    }

    /// −‖(x, y) − g‖₂ for the state `s` = (x, y, vx, vy).
    pub fn reward(s: &[f64; 4]) -> f64 {
        -(s[0] - GOAL[0]).hypot(s[1] - GOAL[1])
    }
}

impl Environment for Lds {
    type State = [f64; 4];

    fn info(&self) -> EnvInfo {
        EnvInfo {
            name: "lds".into(),
            observation: Space::unbounded(4),
            action: Space::unbounded(2),
            horizon: HORIZON,
            gamma: 1.0,
            constants: vec![
                ("state".into(), "(x, y, vx, vy)".into()),
                ("action".into(), "(ax, ay), unbounded".into()),
                (
                    "dynamics".into(),
                    "p' = p + dt v + sigma w_p, v' = v + dt a + sigma w_v, w ~ N(0, I)".into(),
                ),
                ("dt".into(), DT.to_string()),
                ("noise_std".into(), self.dynamics.noise_std().to_string()),
                ("goal".into(), format!("({}, {})", GOAL[0], GOAL[1])),
                ("reward".into(), "-||p_{t+1} - goal||_2".into()),
                (
                    "start".into(),
                    format!("p ~ U[-{START_HALF_WIDTH}, {START_HALF_WIDTH}]^2, v = 0"),
                ),
                ("terminal".into(), "none".into()),
            ],
        }
    }

    fn reset(&self, rng: &mut EnvRng) -> [f64; 4] {
        let w = START_HALF_WIDTH;
        let x = rng.random_range(-w..w);
        let y = rng.random_range(-w..w);
        [x, y, 0.0, 0.0]
    }

    fn observe(&self, state: &[f64; 4], out: &mut Point) {
        out.vector_mut(4).copy_from_slice(state);
    }

    fn step(&self, state: &mut [f64; 4], action: &Point, rng: &mut EnvRng) -> Transition {
        self.dynamics.step(state, real_action::<2>(action), rng);
        Transition {
            reward: Self::reward(state),
            terminal: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::domains::sample::episode_rng;

    fn run(env: &Lds, seed: u64, action: [f64; 2]) -> Vec<([f64; 4], f64)> {
        let mut rng = episode_rng(seed, 0);
        let mut s = env.reset(&mut rng);
        let a = Point::Vector(action.to_vec());
        (0..HORIZON)
            .map(|_| {
                let tr = env.step(&mut s, &a, &mut rng);
                (s, tr.reward)
            })
            .collect()
    }

    #[test]
    fn noiseless_steps_by_hand() {
        // From s = (1, −1, 0, 0) with a = (−1, 2) and Δt = 0.2:
        // step 1: p' = (1, −1) + 0.2·(0, 0) = (1, −1), v' = (0, 0) + 0.2·(−1, 2) = (−0.2, 0.4);
        //         R = −√(1 + 1) = −√2.
        // step 2: p'' = (1 − 0.04, −1 + 0.08) = (0.96, −0.92), v'' = (−0.4, 0.8);
        //         R = −√(0.96² + 0.92²) = −√1.768.
        let env = Lds::with_noise_std(0.0).unwrap();
        let mut rng = EnvRng::seed_from_u64(0);
        let mut s = [1.0, -1.0, 0.0, 0.0];
        let a = Point::Vector(vec![-1.0, 2.0]);
        let tr = env.step(&mut s, &a, &mut rng);
        assert_eq!(s, [1.0, -1.0, -0.2, 0.4]);
        assert!((tr.reward + 2f64.sqrt()).abs() < 1e-15);
        assert!(!tr.terminal);
        let tr = env.step(&mut s, &a, &mut rng);
        let want = [0.96, -0.92, -0.4, 0.8];
        assert!(
            s.iter().zip(want).all(|(x, w)| (x - w).abs() < 1e-15),
            "{s:?}"
        );
        assert!((tr.reward + 1.768f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn noise_has_the_stated_std() {
        // s' − E[s'|s, a] = σ w: over 20 000 steps × 4 coordinates the sample variance of the
        // residual estimates σ² = 0.0025 with SE σ²·√(2/n); the mean is 0 with SE σ/√n.
        let env = Lds::default();
        let mut rng = EnvRng::seed_from_u64(11);
        let mut s = env.reset(&mut rng);
        let (mut sum, mut sq, mut n) = (0.0, 0.0, 0.0);
        for t in 0..20_000 {
            let a = [(t % 7) as f64 - 3.0, 0.5];
            let mean = env.dynamics().mean_next(&s, a);
            env.step(&mut s, &Point::Vector(a.to_vec()), &mut rng);
            for (x, m) in s.iter().zip(mean) {
                sum += x - m;
                sq += (x - m) * (x - m);
                n += 1.0;
            }
            if t % HORIZON == 0 {
                s = env.reset(&mut rng);
            }
        }
        let var = sq / n - (sum / n).powi(2);
        let s2 = NOISE_STD * NOISE_STD;
        assert!(
            (sum / n).abs() < 4.0 * NOISE_STD / n.sqrt(),
            "mean {}",
            sum / n
        );
        assert!(
            (var - s2).abs() < 4.0 * s2 * (2.0 / n).sqrt(),
            "variance {var} vs {s2}"
        );
    }

    #[test]
    fn start_distribution_and_bounds() {
        let env = Lds::default();
        let info = env.info();
        assert_eq!(
            (info.horizon, info.gamma, info.name.as_str()),
            (20, 1.0, "lds")
        );
        assert_eq!((info.observation.dim(), info.action.dim()), (4, 2));
        for seed in 0..200 {
            let s = env.reset(&mut episode_rng(seed, 3));
            assert!(s[0].abs() <= 1.0 && s[1].abs() <= 1.0 && s[2] == 0.0 && s[3] == 0.0);
        }
        let mut obs = info.observation.point();
        env.observe(&[1.0, 2.0, 3.0, 4.0], &mut obs);
        assert_eq!(obs, Point::Vector(vec![1.0, 2.0, 3.0, 4.0]));
        assert!(Lds::with_noise_std(-0.1).is_err());
    }

    #[test]
    fn same_seed_same_episode() {
        let env = Lds::default();
        assert_eq!(run(&env, 5, [0.3, -0.2]), run(&env, 5, [0.3, -0.2]));
        assert_ne!(run(&env, 5, [0.3, -0.2]), run(&env, 6, [0.3, -0.2]));
    }
}
