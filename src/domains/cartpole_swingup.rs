//! Cart Pole Swing Up, the continuous-control task of Section 3.5.1 and Appendix F.1.2, as
//! rllab's `CartpoleSwingupEnv` defines it, with the dissertation's −1000 penalty.
//!
//! The pole starts hanging down and the agent swings it up and balances it with a real force
//! on the cart. From Appendix F.1.2: "when a trajectory terminates due to moving out of
//! bounds we give a penalty of −1000", γ = 1 and L = 50.
//!
//! From rllab (`envs/box2d/cartpole_swingup_env.py` and `models/cartpole.xml.mako`):
//! - the action is a force on the cart, clipped to [−10, 10] N;
//! - the cart is a 4/√12 × 3/√12 box of density 1 (mass 1.0) and the pole a 0.1 × 1.0 box
//!   of density 1 (mass 0.1) hinged at its end (pivot to centre l = 0.5), under Box2D's
//!   default gravity 10 m/s², stepped every 0.05 s;
//! - start: x ~ U[−1, 1], ẋ ~ U[−2, 2], θ ~ U[π − 1, π + 1], θ̇ ~ U[−3, 3];
//! - reward cos θ after the step while |x| ≤ 3; the episode ends once |x| > 3, where rllab
//!   gives −100 and the dissertation −1000 (that step's whole reward).
//!
//! Chosen here, in place of the Box2D simulation: the classic cart-pole equations of motion
//! ([`CartPoleDynamics`], as in [`super::cartpole`]) with the pole's exact box inertia,
//! κ = 1 + (w² + h²)/(12 l²) = 1 + 1.01/3 for w = 0.1, h = 1.0, l = 0.5, no friction, and
//! Box2D's integrator, semi-implicit Euler (velocities first, then positions with the new
//! velocities). θ is measured from upright, positive leaning toward +x (Box2D's angle is the
//! negative of it; cos θ, the reward, is the same), and is not wrapped. The observation is
//! (x, ẋ, θ, θ̇), as in rllab.

use std::f64::consts::PI;

use rand::RngExt;

use super::cartpole::CartPoleDynamics;
use super::continuous::real_action;
use super::env::{EnvInfo, EnvRng, Environment, Point, Space, Transition};

/// L (Appendix F.1.2).
pub const HORIZON: usize = 50;
/// The force bound (N): actions are clipped to [−MAX_FORCE, MAX_FORCE].
pub const MAX_FORCE: f64 = 10.0;
/// The time step (s).
pub const DT: f64 = 0.05;
/// The episode ends once |x| exceeds this (m).
pub const MAX_CART_POS: f64 = 3.0;
/// The reward of the step that leaves the track (Appendix F.1.2).
pub const OUT_OF_BOUNDS_REWARD: f64 = -1000.0;
/// The pole's width and length (m).
pub const POLE_SIZE: [f64; 2] = [0.1, 1.0];

/// rllab's cart and pole.
pub const RLLAB_DYNAMICS: CartPoleDynamics = CartPoleDynamics {
    gravity: 10.0,
    cart_mass: 1.0,
    pole_mass: 0.1,
    half_length: 0.5,
    // 1 + (w² + h²)/(12 l²) with w = 0.1, h = 1.0, l = 0.5.
    inertia_factor: 1.0 + (0.01 + 1.0) / 3.0,
};

/// Cart Pole Swing Up.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CartpoleSwingup;

impl CartpoleSwingup {
    /// The domain.
    pub fn new() -> Self {
        CartpoleSwingup
    }
}

impl Environment for CartpoleSwingup {
    type State = [f64; 4];

    fn info(&self) -> EnvInfo {
        let d = RLLAB_DYNAMICS;
        EnvInfo {
            name: "cartpole-swingup".into(),
            observation: Space::unbounded(4),
            action: Space::Box {
                low: vec![-MAX_FORCE],
                high: vec![MAX_FORCE],
            },
            horizon: HORIZON,
            gamma: 1.0,
            constants: vec![
                ("state".into(), "(x, x_dot, theta, theta_dot), theta from upright, not wrapped".into()),
                ("action".into(), format!("force, clipped to [-{MAX_FORCE}, {MAX_FORCE}]")),
                ("gravity".into(), d.gravity.to_string()),
                ("cart_mass".into(), d.cart_mass.to_string()),
                ("pole_mass".into(), d.pole_mass.to_string()),
                ("half_length".into(), d.half_length.to_string()),
                ("inertia_factor".into(), format!("{} (0.1 x 1.0 box pole)", d.inertia_factor)),
                ("dt".into(), DT.to_string()),
                ("integrator".into(), "semi-implicit Euler, no friction".into()),
                ("start".into(), "x ~ U[-1, 1], x_dot ~ U[-2, 2], theta ~ U[pi - 1, pi + 1], theta_dot ~ U[-3, 3]".into()),
                ("reward".into(), format!("cos(theta_{{t+1}}); {OUT_OF_BOUNDS_REWARD} when |x_{{t+1}}| > {MAX_CART_POS}")),
                ("terminal".into(), format!("|x| > {MAX_CART_POS}")),
            ],
        }
    }

    fn reset(&self, rng: &mut EnvRng) -> [f64; 4] {
        let x = rng.random_range(-1.0..1.0);
        let x_dot = rng.random_range(-2.0..2.0);
        let theta = rng.random_range(PI - 1.0..PI + 1.0);
        let theta_dot = rng.random_range(-3.0..3.0);
        [x, x_dot, theta, theta_dot]
    }

    fn observe(&self, state: &[f64; 4], out: &mut Point) {
        out.vector_mut(4).copy_from_slice(state);
    }

    fn step(&self, s: &mut [f64; 4], action: &Point, _rng: &mut EnvRng) -> Transition {
        let force = real_action::<1>(action)[0].clamp(-MAX_FORCE, MAX_FORCE);
        let (x_acc, theta_acc) = RLLAB_DYNAMICS.accelerations(s[2], s[3], force);
        let x_dot = s[1] + DT * x_acc;
        let theta_dot = s[3] + DT * theta_acc;
        *s = [s[0] + DT * x_dot, x_dot, s[2] + DT * theta_dot, theta_dot];
        if s[0].abs() > MAX_CART_POS {
            Transition {
                reward: OUT_OF_BOUNDS_REWARD,
                terminal: true,
            }
        } else {
            Transition {
                reward: s[2].cos(),
                terminal: false,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::domains::sample::episode_rng;

    #[test]
    fn leaving_the_track_costs_1000_and_ends() {
        // x = 2.99, ẋ = 1, pole hanging still, no force: ẍ ≈ 0 (sin π ≈ 1e−16), so
        // ẋ' ≈ 1 and x' = 2.99 + 0.05·1 = 3.04 > 3.
        let env = CartpoleSwingup::new();
        let mut rng = EnvRng::seed_from_u64(0);
        let mut s = [2.99, 1.0, PI, 0.0];
        let tr = env.step(&mut s, &Point::Vector(vec![0.0]), &mut rng);
        assert!((s[0] - 3.04).abs() < 1e-12, "{s:?}");
        assert_eq!(
            tr,
            Transition {
                reward: -1000.0,
                terminal: true
            }
        );
        // The left end too; x = −2.9 with ẋ = −1 stays on (x' = −2.95) and earns cos π = −1.
        let mut s = [-2.9, -1.0, PI, 0.0];
        let tr = env.step(&mut s, &Point::Vector(vec![0.0]), &mut rng);
        assert!(!tr.terminal && (tr.reward + 1.0).abs() < 1e-12);
        let mut s = [-2.99, -1.0, PI, 0.0];
        assert!(
            env.step(&mut s, &Point::Vector(vec![0.0]), &mut rng)
                .terminal
        );
    }

    #[test]
    fn one_semi_implicit_step_by_hand() {
        // Hanging still at θ = π, x = 0, push +10 N. sin π ≈ 0, cos π = −1, κ = 1 + 1.01/3:
        // temp = 10/1.1; θ̈ = (0 + temp)/(0.5·(κ − 0.1/1.1)); ẍ = temp − (0.05/1.1)·θ̈·(−1).
        let kappa = 1.0 + 1.01 / 3.0;
        let temp = 10.0 / 1.1;
        let thacc = temp / (0.5 * (kappa - 0.1 / 1.1));
        let xacc = temp + 0.05 / 1.1 * thacc;
        // Semi-implicit: ẋ' = 0.05·ẍ, x' = 0.05·ẋ'; θ̇' = 0.05·θ̈, θ' = π + 0.05·θ̇'.
        let want = [
            0.05 * 0.05 * xacc,
            0.05 * xacc,
            PI + 0.05 * 0.05 * thacc,
            0.05 * thacc,
        ];
        let mut s = [0.0, 0.0, PI, 0.0];
        let tr = CartpoleSwingup::new().step(
            &mut s,
            &Point::Vector(vec![10.0]),
            &mut EnvRng::seed_from_u64(0),
        );
        assert!(
            s.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12),
            "{s:?} vs {want:?}"
        );
        assert!((tr.reward - s[2].cos()).abs() < 1e-15 && tr.reward < -0.99);
        // The thin-rod κ = 4/3 would give θ̈ = temp/(0.5·(4/3 − 1/11)) = 14.634; the box, 14.595.
        assert!((thacc - 14.595).abs() < 5e-4, "{thacc}");
    }

    #[test]
    fn force_is_clipped() {
        let env = CartpoleSwingup::new();
        let step = |u: f64| {
            let mut s = [0.0, 0.0, PI, 0.0];
            env.step(
                &mut s,
                &Point::Vector(vec![u]),
                &mut EnvRng::seed_from_u64(0),
            );
            s
        };
        assert_eq!(step(25.0), step(10.0));
        assert_eq!(step(f64::NEG_INFINITY), step(-10.0));
        assert_eq!(step(f64::NAN), step(0.0));
        assert_ne!(step(5.0), step(10.0));
        assert_eq!(
            env.info().action,
            Space::Box {
                low: vec![-10.0],
                high: vec![10.0]
            }
        );
    }

    #[test]
    fn start_hangs_down_and_runs_are_deterministic() {
        let env = CartpoleSwingup::new();
        for e in 0..200 {
            let s = env.reset(&mut episode_rng(2, e));
            assert!(
                s[0].abs() <= 1.0
                    && s[1].abs() <= 2.0
                    && (s[2] - PI).abs() <= 1.0
                    && s[3].abs() <= 3.0
            );
        }
        let run = |seed| {
            let mut rng = episode_rng(seed, 0);
            let mut s = env.reset(&mut rng);
            let mut out = Vec::new();
            for t in 0..HORIZON {
                let u = if t % 10 < 5 { 7.0 } else { -7.0 };
                let tr = env.step(&mut s, &Point::Vector(vec![u]), &mut rng);
                out.push((s, tr.reward));
                if tr.terminal {
                    break;
                }
            }
            out
        };
        assert_eq!(run(9), run(9));
        assert_ne!(run(9), run(10));
        let info = env.info();
        assert_eq!(
            (info.name.as_str(), info.horizon, info.gamma),
            ("cartpole-swingup", 50, 1.0)
        );
    }
}
