//! `nao-walk-linear`, the Linear Walk Policy task of Section 7.4.1.3: walk forward with a
//! linear policy on the gyroscope and an open-loop sine wave.
//!
//! Observation (x, y, t): the side-to-side gyroscope x, the forward–backward gyroscope y
//! (rad/s) and the time since reset t (s). Action: all 15 joint targets (rad). The
//! dissertation's policy, [`LinearWalkPolicy`], computes the 8 left-side targets (the shared
//! LHipYawPitch included) as w·⟨x, y, sin(c·t)⟩ + b and reflects each around ψ = b for the
//! right side.
//!
//! # Formula
//! g(h) = Δ(h) − 25·𝕀(h) in simulation and g(h) = Δ(h)·(1 − 𝕀(h)) in the real world
//! (Section 7.4.1.3), Δ(h) the pelvis' forward travel and 𝕀(h) = 1 if the robot fell. As
//! per-step rewards: R_t = x_{t+1} − x_t (pelvis x), plus, on the step the robot falls, −25
//! ([`FallPenalty::Minus25`]) or −(x_{t+1} − x_0), cancelling the travel so far
//! ([`FallPenalty::ZeroDistance`]); a fall ends the episode. γ = 1, L = [`HORIZON`].

use super::joints::{Joint, NUM_JOINTS};
use super::robot::Robot;
use super::world::World;
use crate::domains::continuous::real_action;
use crate::domains::env::{EnvInfo, EnvRng, Environment, Point, Space, Transition};
use crate::grounding::JointEnvironment;

/// L: 1000 control cycles, 10 s.
pub const HORIZON: usize = 1000;

/// The left-side joints the linear walk policy drives, in its output order.
pub const LEFT_JOINTS: [Joint; 8] = [
    Joint::LHipYawPitch,
    Joint::LHipRoll,
    Joint::LHipPitch,
    Joint::LKneePitch,
    Joint::LAnklePitch,
    Joint::LAnkleRoll,
    Joint::LShoulderPitch,
    Joint::LShoulderRoll,
];

/// How a fall is charged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FallPenalty {
    /// g(h) = Δ(h) − 25·𝕀(h), the simulator's return.
    Minus25,
    /// g(h) = Δ(h)·(1 − 𝕀(h)), the physical robot's return.
    ZeroDistance,
}

/// The Linear Walk task in one world.
#[derive(Debug, Clone)]
pub struct NaoWalkLinear {
    robot: Robot,
    world: String,
    penalty: FallPenalty,
}

/// An episode's state: the robot and where the pelvis started.
#[derive(Debug, Clone)]
pub struct WalkState {
    /// The robot.
    pub robot: Robot,
    /// The pelvis' x at reset (m).
    pub start_x: f64,
}

impl NaoWalkLinear {
    /// The task in `world`, charging falls as `penalty`.
    pub fn new(world: &World, penalty: FallPenalty) -> Self {
        NaoWalkLinear {
            robot: Robot::new(world),
            world: world.name.clone(),
            penalty,
        }
    }
}

impl Environment for NaoWalkLinear {
    type State = WalkState;

    fn info(&self) -> EnvInfo {
        EnvInfo {
            name: "nao-walk-linear".into(),
            observation: Space::unbounded(3),
            action: Space::Box {
                low: Joint::ALL.iter().map(|j| j.limits().0).collect(),
                high: Joint::ALL.iter().map(|j| j.limits().1).collect(),
            },
            horizon: HORIZON,
            gamma: 1.0,
            constants: vec![
                ("world".into(), self.world.clone()),
                (
                    "observation".into(),
                    "(gyro side-to-side, gyro forward-backward, t seconds)".into(),
                ),
                ("action".into(), "15 joint targets, rad".into()),
                (
                    "return".into(),
                    match self.penalty {
                        FallPenalty::Minus25 => "forward travel - 25 * fell".into(),
                        FallPenalty::ZeroDistance => "forward travel * (1 - fell)".into(),
                    },
                ),
            ],
        }
    }

    fn reset(&self, rng: &mut EnvRng) -> WalkState {
        let mut robot = self.robot.clone();
        robot.reset(rng);
        let start_x = robot.sensors().pelvis[0];
        WalkState { robot, start_x }
    }

    fn observe(&self, state: &WalkState, out: &mut Point) {
        let s = state.robot.sensors();
        out.vector_mut(3)
            .copy_from_slice(&[s.gyro[1], s.gyro[0], s.time]);
    }

    fn step(&self, state: &mut WalkState, action: &Point, rng: &mut EnvRng) -> Transition {
        let command = real_action::<NUM_JOINTS>(action);
        let before = state.robot.sensors().pelvis[0];
        state.robot.step(&command, rng);
        let s = state.robot.sensors();
        let mut reward = s.pelvis[0] - before;
        if s.fell {
            reward -= match self.penalty {
                FallPenalty::Minus25 => 25.0,
                FallPenalty::ZeroDistance => s.pelvis[0] - state.start_x,
            };
        }
        Transition {
            reward,
            terminal: s.fell,
        }
    }
}

/// GAT's state variables of interest x (Section 7.4.1.1): all 15 commanded joints, as the
/// robot's sensors read them, in [`Joint::ALL`] order (the action's).
impl JointEnvironment for NaoWalkLinear {
    fn joints(&self) -> usize {
        NUM_JOINTS
    }

    fn positions(&self, state: &WalkState, out: &mut [f64]) {
        out.copy_from_slice(&state.robot.sensors().joint_positions);
    }
}

/// The dissertation's linear walk policy: left targets w·⟨x, y, sin(c·t)⟩ + b, right targets
/// reflected around ψ = b.
///
/// # Formula
/// π_l = w·⟨x, y, sin(c·t)⟩ + b for the 8 [`LEFT_JOINTS`]; π_r = ψ − (π_l − ψ) = 2b − π_l
/// for the mirrored joint with ψ = b (Section 7.4.1.3). Aldebaran's roll angles change sign
/// between the sides, so a mirrored roll target is negated: the right roll is π_l − 2b, which
/// sways both legs the same way.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearWalkPolicy {
    /// w, one row ⟨w_x, w_y, w_sin⟩ per left joint.
    pub w: [[f64; 3]; 8],
    /// b per left joint (rad).
    pub b: [f64; 8],
    /// c, the sine's angular frequency (rad/s).
    pub c: f64,
}

impl LinearWalkPolicy {
    /// The 15 joint targets for the observation (x, y, t).
    pub fn act(&self, obs: &[f64]) -> [f64; NUM_JOINTS] {
        let (x, y, t) = (obs[0], obs[1], obs[2]);
        let input = [x, y, (self.c * t).sin()];
        let mut out = super::robot::STAND;
        for (i, j) in LEFT_JOINTS.iter().enumerate() {
            let left = self.b[i] + (0..3).map(|k| self.w[i][k] * input[k]).sum::<f64>();
            out[j.index()] = left;
            let m = j.mirror();
            if m != *j {
                let reflected = 2.0 * self.b[i] - left;
                out[m.index()] = if j.is_roll() { -reflected } else { reflected };
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_right_side_is_reflected_around_b() {
        // Knee: b = 0.8, w_sin = 0.2, t with sin(c·t) = 1: left 1.0, right 2·0.8 − 1.0 = 0.6.
        // Hip roll: b = 0.05, w_sin = 0.1: left 0.15, right −(0.1 − 0.15) = 0.05.
        let mut p = LinearWalkPolicy {
            w: [[0.0; 3]; 8],
            b: [0.0; 8],
            c: 1.0,
        };
        p.b[3] = 0.8;
        p.w[3][2] = 0.2;
        p.b[1] = 0.05;
        p.w[1][2] = 0.1;
        let a = p.act(&[0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        assert!((a[Joint::LKneePitch.index()] - 1.0).abs() < 1e-12);
        assert!((a[Joint::RKneePitch.index()] - 0.6).abs() < 1e-12);
        assert!((a[Joint::LHipRoll.index()] - 0.15).abs() < 1e-12);
        assert!((a[Joint::RHipRoll.index()] - 0.05).abs() < 1e-12);
    }

    #[test]
    fn a_fall_costs_25_in_sim_and_the_distance_in_real() {
        let mut lean = super::super::robot::STAND;
        for j in [Joint::LHipPitch, Joint::RHipPitch] {
            lean[j.index()] = -1.2;
        }
        for j in [Joint::LAnklePitch, Joint::RAnklePitch] {
            lean[j.index()] = -0.9;
        }
        for (world, penalty) in [
            ("sim", FallPenalty::Minus25),
            ("real", FallPenalty::ZeroDistance),
        ] {
            let w = World::bundled(world).unwrap();
            let env = NaoWalkLinear::new(&w, penalty);
            let mut rng = EnvRng::seed_from_u64(2);
            let mut s = env.reset(&mut rng);
            let action = Point::Vector(lean.to_vec());
            let mut total = 0.0;
            let mut fell = false;
            for _ in 0..HORIZON {
                let t = env.step(&mut s, &action, &mut rng);
                total += t.reward;
                if t.terminal {
                    fell = true;
                    break;
                }
            }
            assert!(fell, "{world}");
            let travel = s.robot.sensors().pelvis[0] - s.start_x;
            match penalty {
                FallPenalty::Minus25 => assert!((total - (travel - 25.0)).abs() < 1e-9),
                FallPenalty::ZeroDistance => assert!(total.abs() < 1e-9, "{total}"),
            }
        }
    }

    #[test]
    fn the_joint_positions_follow_the_commands() {
        let w = World::bundled("sim").unwrap();
        let env = NaoWalkLinear::new(&w, FallPenalty::Minus25);
        let mut rng = EnvRng::seed_from_u64(4);
        let mut s = env.reset(&mut rng);
        let mut before = [0.0; NUM_JOINTS];
        env.positions(&s, &mut before);
        let mut command = super::super::robot::STAND;
        command[Joint::LShoulderPitch.index()] -= 0.3;
        for _ in 0..30 {
            env.step(&mut s, &Point::Vector(command.to_vec()), &mut rng);
        }
        let mut after = [0.0; NUM_JOINTS];
        env.positions(&s, &mut after);
        let i = Joint::LShoulderPitch.index();
        assert_eq!(env.joints(), NUM_JOINTS);
        assert!(after[i] < before[i] - 0.1, "{} → {}", before[i], after[i]);
    }
}
