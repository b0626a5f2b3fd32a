//! Acrobot, the continuous-control task of Section 3.5.1 and Appendix F.1.2: a two-link
//! pendulum, actuated only at the elbow, that must swing its tip above a line.
//!
//! Dynamics: Sutton & Barto's acrobot (Sutton, 1996; Sutton & Barto, 1998, the "book"
//! equations, as in OpenAI Gym's Acrobot-v1 and the rllab wrapper of it) with the standard
//! constants: link lengths l₁ = l₂ = 1 m, masses m₁ = m₂ = 1 kg, centres of mass
//! l_c1 = l_c2 = 0.5 m, moments of inertia I₁ = I₂ = 1, g = 9.8, one 4th-order Runge–Kutta
//! step over Δt = 0.2 s per action. After the step the angles are wrapped to [−π, π) and
//! the velocities clipped to |θ̇₁| ≤ 4π, |θ̇₂| ≤ 9π. State (θ₁, θ₂, θ̇₁, θ̇₂), θ₁ = 0
//! hanging down, θ₂ relative to link 1; start: each uniform on [−0.1, 0.1]. The observation
//! is Gym's (cos θ₁, sin θ₁, cos θ₂, sin θ₂, θ̇₁, θ̇₂).
//!
//! From Appendix F.1.2: γ = 1, L = 50, and Gaussian policies, so the action is a real
//! torque τ on the elbow. Chosen here: τ is clipped to [−1, 1]·[`MAX_TORQUE`] with
//! `MAX_TORQUE` = 1 N·m, the magnitude of Gym's discrete torques {−1, 0, +1} (NaN counts as 0).
//! Goal as in Gym: the episode ends when the tip's height above the pivot,
//! h = −l₁ cos θ₁ − l₂ cos(θ₁ + θ₂), exceeds 1 m (one link length). Reward, chosen here:
//! R = h(S_{t+1}) − 1, minus the distance of the tip below the goal line after the step
//! (in [−3, 0)), and 0 on the step that reaches it. Gym's −1 per step cannot be used with
//! L = 50: no torque-limited policy reaches the line within 10 s, so every return would
//! be −50 and v(π_e) would not depend on π_e. The shaped reward keeps the goal and the
//! termination and makes the value reward swinging higher, sooner.
//!
//! # Formula
//! With d₁ = m₁l_c1² + m₂(l₁² + l_c2² + 2l₁l_c2 cos θ₂) + I₁ + I₂,
//! d₂ = m₂(l_c2² + l₁l_c2 cos θ₂) + I₂, φ₂ = m₂l_c2 g cos(θ₁ + θ₂ − π/2),
//! φ₁ = −m₂l₁l_c2 θ̇₂² sin θ₂ − 2m₂l₁l_c2 θ̇₂θ̇₁ sin θ₂ + (m₁l_c1 + m₂l₁) g cos(θ₁ − π/2) + φ₂:
//!
//! ```text
//! θ̈₂ = (τ + d₂/d₁ φ₁ − m₂l₁l_c2 θ̇₁² sin θ₂ − φ₂) / (m₂l_c2² + I₂ − d₂²/d₁)
//! θ̈₁ = −(d₂ θ̈₂ + φ₁) / d₁
//! ```
//!
//! These conserve the energy [`Acrobot::energy`] when τ = 0, and dE/dt = τ θ̇₂ otherwise.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use rand::RngExt;

use super::continuous::real_action;
use super::env::{EnvInfo, EnvRng, Environment, Point, Space, Transition};

/// L (Appendix F.1.2).
pub const HORIZON: usize = 50;
/// Δt, one RK4 step per action (s).
pub const DT: f64 = 0.2;
/// Link 1 length l₁ (m).
pub const LINK_LENGTH_1: f64 = 1.0;
/// Link 2 length l₂ (m).
pub const LINK_LENGTH_2: f64 = 1.0;
/// Link 1 mass m₁ (kg).
pub const LINK_MASS_1: f64 = 1.0;
/// Link 2 mass m₂ (kg).
pub const LINK_MASS_2: f64 = 1.0;
/// Pivot to link 1's centre of mass, l_c1 (m).
pub const LINK_COM_1: f64 = 0.5;
/// Elbow to link 2's centre of mass, l_c2 (m).
pub const LINK_COM_2: f64 = 0.5;
/// Both links' moment of inertia about their centre, I₁ = I₂.
pub const LINK_MOI: f64 = 1.0;
/// g (m/s²).
pub const GRAVITY: f64 = 9.8;
/// |θ̇₁| is clipped to this after each step.
pub const MAX_VEL_1: f64 = 4.0 * PI;
/// |θ̇₂| is clipped to this after each step.
pub const MAX_VEL_2: f64 = 9.0 * PI;
/// The torque bound (chosen: Gym's torque magnitude).
pub const MAX_TORQUE: f64 = 1.0;
/// The goal: the tip's height above the pivot exceeds this (m).
pub const GOAL_HEIGHT: f64 = 1.0;
/// Each start coordinate is uniform on [−START_HALF_WIDTH, START_HALF_WIDTH].
pub const START_HALF_WIDTH: f64 = 0.1;

/// Acrobot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Acrobot;

impl Acrobot {
    /// The domain.
    pub fn new() -> Self {
        Acrobot
    }

    /// d/dt of (θ₁, θ₂, θ̇₁, θ̇₂) under elbow torque `torque` (the module's formula).
    pub fn derivative(s: &[f64; 4], torque: f64) -> [f64; 4] {
        let (m1, m2, l1, lc1, lc2, i1, i2, g) = (
            LINK_MASS_1,
            LINK_MASS_2,
            LINK_LENGTH_1,
            LINK_COM_1,
            LINK_COM_2,
            LINK_MOI,
            LINK_MOI,
            GRAVITY,
        );
        let [theta1, theta2, dtheta1, dtheta2] = *s;
        let (sin2, cos2) = theta2.sin_cos();
        let d1 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * cos2) + i1 + i2;
        let d2 = m2 * (lc2 * lc2 + l1 * lc2 * cos2) + i2;
        let phi2 = m2 * lc2 * g * (theta1 + theta2 - FRAC_PI_2).cos();
        let phi1 = -m2 * l1 * lc2 * dtheta2 * dtheta2 * sin2
            - 2.0 * m2 * l1 * lc2 * dtheta2 * dtheta1 * sin2
            + (m1 * lc1 + m2 * l1) * g * (theta1 - FRAC_PI_2).cos()
            + phi2;
        let ddtheta2 = (torque + d2 / d1 * phi1 - m2 * l1 * lc2 * dtheta1 * dtheta1 * sin2 - phi2)
            / (m2 * lc2 * lc2 + i2 - d2 * d2 / d1);
        let ddtheta1 = -(d2 * ddtheta2 + phi1) / d1;
        [dtheta1, dtheta2, ddtheta1, ddtheta2]
    }

    /// One classic 4th-order Runge–Kutta step of length `dt` with the torque held constant,
    /// before any wrapping or clipping: s + dt/6·(k₁ + 2k₂ + 2k₃ + k₄).
    pub fn rk4(s: &[f64; 4], torque: f64, dt: f64) -> [f64; 4] {
        let along = |k: &[f64; 4], h: f64| std::array::from_fn::<f64, 4, _>(|i| s[i] + h * k[i]);
        let k1 = Self::derivative(s, torque);
        let k2 = Self::derivative(&along(&k1, dt / 2.0), torque);
        let k3 = Self::derivative(&along(&k2, dt / 2.0), torque);
        let k4 = Self::derivative(&along(&k3, dt), torque);
        std::array::from_fn(|i| s[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    }

    /// The mechanical energy E = T + V of (θ₁, θ₂, θ̇₁, θ̇₂):
    /// T = ½(d₁θ̇₁² + 2d₂θ̇₁θ̇₂ + (m₂l_c2² + I₂)θ̇₂²),
    /// V = −(m₁l_c1 + m₂l₁) g cos θ₁ − m₂l_c2 g cos(θ₁ + θ₂).
    pub fn energy(s: &[f64; 4]) -> f64 {
        let (m1, m2, l1, lc1, lc2, i2, g) = (
            LINK_MASS_1,
            LINK_MASS_2,
            LINK_LENGTH_1,
            LINK_COM_1,
            LINK_COM_2,
            LINK_MOI,
            GRAVITY,
        );
        let [theta1, theta2, w1, w2] = *s;
        let cos2 = theta2.cos();
        let d1 =
            m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * cos2) + LINK_MOI + i2;
        let d2 = m2 * (lc2 * lc2 + l1 * lc2 * cos2) + i2;
        let kinetic = 0.5 * (d1 * w1 * w1 + 2.0 * d2 * w1 * w2 + (m2 * lc2 * lc2 + i2) * w2 * w2);
        let potential =
            -(m1 * lc1 + m2 * l1) * g * theta1.cos() - m2 * lc2 * g * (theta1 + theta2).cos();
        kinetic + potential
    }

    /// The tip's height above the pivot, −l₁ cos θ₁ − l₂ cos(θ₁ + θ₂).
    pub fn tip_height(s: &[f64; 4]) -> f64 {
        -LINK_LENGTH_1 * s[0].cos() - LINK_LENGTH_2 * (s[0] + s[1]).cos()
    }
}

/// x wrapped to [−π, π).
fn wrap_angle(x: f64) -> f64 {
    (x + PI).rem_euclid(TAU) - PI
}

impl Environment for Acrobot {
    type State = [f64; 4];

    fn info(&self) -> EnvInfo {
        EnvInfo {
            name: "acrobot".into(),
            observation: Space::Box {
                low: vec![-1.0, -1.0, -1.0, -1.0, -MAX_VEL_1, -MAX_VEL_2],
                high: vec![1.0, 1.0, 1.0, 1.0, MAX_VEL_1, MAX_VEL_2],
            },
            action: Space::Box {
                low: vec![-MAX_TORQUE],
                high: vec![MAX_TORQUE],
            },
            horizon: HORIZON,
            gamma: 1.0,
            constants: vec![
                (
                    "state".into(),
                    "(theta1, theta2, theta1_dot, theta2_dot), theta1 = 0 hanging down".into(),
                ),
                (
                    "observation".into(),
                    "(cos theta1, sin theta1, cos theta2, sin theta2, theta1_dot, theta2_dot)"
                        .into(),
                ),
                (
                    "action".into(),
                    format!("elbow torque, clipped to [-{MAX_TORQUE}, {MAX_TORQUE}]"),
                ),
                (
                    "link_lengths".into(),
                    format!("{LINK_LENGTH_1}, {LINK_LENGTH_2}"),
                ),
                (
                    "link_masses".into(),
                    format!("{LINK_MASS_1}, {LINK_MASS_2}"),
                ),
                ("link_com".into(), format!("{LINK_COM_1}, {LINK_COM_2}")),
                ("link_moi".into(), LINK_MOI.to_string()),
                ("gravity".into(), GRAVITY.to_string()),
                ("dynamics".into(), "Sutton & Barto (book) equations".into()),
                ("dt".into(), DT.to_string()),
                (
                    "integrator".into(),
                    "one RK4 step per action; angles wrapped to [-pi, pi)".into(),
                ),
                ("max_velocities".into(), "4 pi, 9 pi".into()),
                (
                    "start".into(),
                    format!("each coordinate ~ U[-{START_HALF_WIDTH}, {START_HALF_WIDTH}]"),
                ),
                (
                    "terminal".into(),
                    format!("tip height -cos theta1 - cos(theta1 + theta2) > {GOAL_HEIGHT}"),
                ),
                (
                    "reward".into(),
                    "tip height after the step minus the goal height (<= 0); 0 on the step that reaches the goal".into(),
                ),
            ],
        }
    }

    fn reset(&self, rng: &mut EnvRng) -> [f64; 4] {
        let w = START_HALF_WIDTH;
        std::array::from_fn(|_| rng.random_range(-w..w))
    }

    fn observe(&self, s: &[f64; 4], out: &mut Point) {
        let (sin1, cos1) = s[0].sin_cos();
        let (sin2, cos2) = s[1].sin_cos();
        out.vector_mut(6)
            .copy_from_slice(&[cos1, sin1, cos2, sin2, s[2], s[3]]);
    }

    fn step(&self, s: &mut [f64; 4], action: &Point, _rng: &mut EnvRng) -> Transition {
        let torque = real_action::<1>(action)[0].clamp(-MAX_TORQUE, MAX_TORQUE);
        let n = Self::rk4(s, torque, DT);
        *s = [
            wrap_angle(n[0]),
            wrap_angle(n[1]),
            n[2].clamp(-MAX_VEL_1, MAX_VEL_1),
            n[3].clamp(-MAX_VEL_2, MAX_VEL_2),
        ];
        let below = Self::tip_height(s) - GOAL_HEIGHT;
        let terminal = below > 0.0;
        Transition {
            reward: if terminal { 0.0 } else { below },
            terminal,
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::domains::sample::episode_rng;

    /// True when `point` lies in the box `space`.
    fn within(space: &Space, point: &Point) -> bool {
        let (Space::Box { low, high }, Some(v)) = (space, point.as_vector()) else {
            return false;
        };
        v.iter()
            .zip(low.iter().zip(high))
            .all(|(x, (lo, hi))| lo <= x && x <= hi)
    }

    /// Integrates `steps` RK4 steps of `dt` under constant `torque`, no wrapping or clipping.
    fn integrate(mut s: [f64; 4], torque: f64, dt: f64, steps: usize) -> [f64; 4] {
        for _ in 0..steps {
            s = Acrobot::rk4(&s, torque, dt);
        }
        s
    }

    #[test]
    fn energy_is_conserved_without_torque() {
        // A large swing, 10 s at dt = 0.01: RK4's error is O(dt⁴), the drift far below 1e−6.
        let s0 = [1.0, -0.5, 0.3, 1.2];
        let e0 = Acrobot::energy(&s0);
        let s = integrate(s0, 0.0, 0.01, 1000);
        assert!(
            (Acrobot::energy(&s) - e0).abs() < 1e-6 * e0.abs(),
            "{} vs {e0}",
            Acrobot::energy(&s)
        );
        // At the domain's own dt = 0.2, ten steps of a smaller swing still hold E to 1e−3.
        let s0 = [0.3, 0.2, 0.0, 0.5];
        let e0 = Acrobot::energy(&s0);
        let s = integrate(s0, 0.0, DT, 10);
        assert!(
            (Acrobot::energy(&s) - e0).abs() < 1e-3 * e0.abs(),
            "{} vs {e0}",
            Acrobot::energy(&s)
        );
    }

    #[test]
    fn torque_does_work_on_the_elbow() {
        // dE/dt = τ θ̇₂, so with τ constant E − τ θ₂ is conserved.
        let s0 = [0.2, 0.4, -0.5, 0.8];
        let tau = 0.7;
        let s = integrate(s0, tau, 0.01, 500);
        let before = Acrobot::energy(&s0) - tau * s0[1];
        let after = Acrobot::energy(&s) - tau * s[1];
        assert!(
            (after - before).abs() < 1e-6 * before.abs(),
            "{after} vs {before}"
        );
        assert!((Acrobot::energy(&s) - Acrobot::energy(&s0)).abs() > 0.01);
    }

    #[test]
    fn derivative_by_hand() {
        // At rest with link 1 horizontal (θ₁ = π/2) and the links aligned (θ₂ = 0), τ = 0:
        // d₁ = 0.25 + (1 + 0.25 + 1) + 2 = 4.5, d₂ = (0.25 + 0.5) + 1 = 1.75,
        // φ₂ = 0.5·9.8·cos(0) = 4.9, φ₁ = (0.5 + 1)·9.8·cos(0) + 4.9 = 19.6,
        // θ̈₂ = (1.75/4.5·19.6 − 4.9)/(0.25 + 1 − 1.75²/4.5) = (7.6222 − 4.9)/0.56944 = 4.7805,
        // θ̈₁ = −(1.75·4.7805 + 19.6)/4.5 = −6.2147.
        let d = Acrobot::derivative(&[FRAC_PI_2, 0.0, 0.0, 0.0], 0.0);
        let dd2 = (1.75 / 4.5 * 19.6 - 4.9) / (1.25 - 1.75 * 1.75 / 4.5);
        let dd1 = -(1.75 * dd2 + 19.6) / 4.5;
        assert_eq!(d[..2], [0.0, 0.0]);
        assert!(
            (d[2] - dd1).abs() < 1e-12 && (d[3] - dd2).abs() < 1e-12,
            "{d:?}"
        );
        assert!((dd2 - 4.7805).abs() < 1e-4 && (dd1 + 6.2147).abs() < 1e-4);
        // Hanging still is an equilibrium (up to cos(−π/2) ≈ 6e−17).
        let d = Acrobot::derivative(&[0.0; 4], 0.0);
        assert!(d.iter().all(|v| v.abs() < 1e-14), "{d:?}");
    }

    #[test]
    fn rk4_step_matches_its_formula() {
        // One step written out: k₁ = f(s), k₂ = f(s + h/2 k₁), k₃ = f(s + h/2 k₂), k₄ = f(s + h k₃).
        let s = [0.4, -0.3, 0.2, 0.1];
        let (tau, h) = (0.5, DT);
        let f = |x: [f64; 4]| Acrobot::derivative(&x, tau);
        let add = |a: [f64; 4], k: [f64; 4], c: f64| {
            [
                a[0] + c * k[0],
                a[1] + c * k[1],
                a[2] + c * k[2],
                a[3] + c * k[3],
            ]
        };
        let k1 = f(s);
        let k2 = f(add(s, k1, h / 2.0));
        let k3 = f(add(s, k2, h / 2.0));
        let k4 = f(add(s, k3, h));
        let want: Vec<f64> = (0..4)
            .map(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
            .collect();
        assert_eq!(Acrobot::rk4(&s, tau, h).to_vec(), want);
    }

    #[test]
    fn torque_clipping_wrapping_and_velocity_bounds() {
        let env = Acrobot::new();
        let step = |s0: [f64; 4], u: f64| {
            let mut s = s0;
            let tr = env.step(
                &mut s,
                &Point::Vector(vec![u]),
                &mut EnvRng::seed_from_u64(0),
            );
            (s, tr)
        };
        let s0 = [0.1, 0.2, 0.0, 0.0];
        assert_eq!(step(s0, 5.0), step(s0, 1.0));
        assert_eq!(step(s0, f64::NEG_INFINITY), step(s0, -1.0));
        assert_eq!(step(s0, f64::NAN), step(s0, 0.0));
        assert_ne!(step(s0, 0.5), step(s0, 1.0));
        // A huge elbow speed is clipped to 9π, and the angles come back inside [−π, π).
        let (s, _) = step([3.0, 3.0, 0.0, 200.0], 0.0);
        assert!(s[3].abs() <= MAX_VEL_2 && s[2].abs() <= MAX_VEL_1, "{s:?}");
        assert!(s[..2].iter().all(|a| (-PI..PI).contains(a)), "{s:?}");
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
    }

    #[test]
    fn goal_and_rewards() {
        let env = Acrobot::new();
        let mut rng = EnvRng::seed_from_u64(0);
        // Hanging at rest stays hanging: tip height −2, 3 m below the line, not terminal.
        let mut s = [0.0; 4];
        assert_eq!(
            env.step(&mut s, &Point::Vector(vec![0.0]), &mut rng),
            Transition {
                reward: -3.0,
                terminal: false
            }
        );
        // Link 1 horizontal at rest, link 2 along it: the height after the step is the reward + 1.
        let mut s = [FRAC_PI_2, 0.0, 0.0, 0.0];
        let t = env.step(&mut s, &Point::Vector(vec![0.0]), &mut rng);
        assert!(!t.terminal && t.reward < -1.0 && t.reward > -3.0);
        assert_eq!(t.reward, Acrobot::tip_height(&s) - 1.0);
        // Link 1 straight up, link 2 along it: tip height 2 > 1, and still above after 0.2 s.
        let mut s = [PI - 0.01, 0.0, 0.0, 0.0];
        assert_eq!(
            env.step(&mut s, &Point::Vector(vec![0.0]), &mut rng),
            Transition {
                reward: 0.0,
                terminal: true
            }
        );
        assert!((Acrobot::tip_height(&[PI, 0.0, 0.0, 0.0]) - 2.0).abs() < 1e-15);
        // Link 1 horizontal (θ₁ = π/2), link 2 bent 0.1 past straight up (θ₂ = π/2 + 0.1):
        // height = −cos(π/2) − cos(π + 0.1) = cos 0.1 ≈ 0.995, just under the line.
        assert!(Acrobot::tip_height(&[FRAC_PI_2, FRAC_PI_2 + 0.1, 0.0, 0.0]) < GOAL_HEIGHT);
    }

    #[test]
    fn observation_start_and_determinism() {
        let env = Acrobot::new();
        let mut obs = env.info().observation.point();
        env.observe(&[0.0, FRAC_PI_2, 1.5, -2.5], &mut obs);
        let v = obs.as_vector().unwrap();
        assert_eq!((v[0], v[1], v[3], v[4], v[5]), (1.0, 0.0, 1.0, 1.5, -2.5));
        assert!(v[2].abs() < 1e-16);
        for e in 0..100 {
            let s = env.reset(&mut episode_rng(3, e));
            assert!(s.iter().all(|x| x.abs() <= START_HALF_WIDTH));
        }
        let run = |seed| {
            let mut rng = episode_rng(seed, 0);
            let mut s = env.reset(&mut rng);
            let mut out = Vec::new();
            for t in 0..HORIZON {
                // Pump energy: torque along the elbow's motion.
                let u = if s[3] >= 0.0 { 1.0 } else { -1.0 } * if t % 2 == 0 { 1.0 } else { 0.8 };
                let tr = env.step(&mut s, &Point::Vector(vec![u]), &mut rng);
                let mut obs = Point::Discrete(0);
                env.observe(&s, &mut obs);
                assert!(within(&env.info().observation, &obs), "{obs:?}");
                out.push((s, tr));
                if tr.terminal {
                    break;
                }
            }
            out
        };
        assert_eq!(run(8), run(8));
        assert_ne!(run(8), run(9));
        let info = env.info();
        assert_eq!(
            (
                info.name.as_str(),
                info.horizon,
                info.gamma,
                info.observation.dim()
            ),
            ("acrobot", 50, 1.0, 6)
        );
    }
}
