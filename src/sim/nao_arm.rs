//! `nao-arm`, the Arm Control task of Section 7.4.1.2: raise both arms from the sides to 45°.
//!
//! The policy controls the two shoulder pitch joints (every other joint holds the standing
//! pose); their angles are the state variables of interest x. Observation (x_t, x_{t−1}) =
//! (LShoulderPitch_t, RShoulderPitch_t, LShoulderPitch_{t−1}, RShoulderPitch_{t−1}); action the
//! two shoulder pitch targets (rad). The arms hang at pitch π/2 and the goal p* is halfway to
//! horizontal, pitch π/4 on both sides.
//!
//! # Formula
//! r(x_t) = 1/‖x_t − p*‖² (Section 7.4.1.2), with ‖x_t − p*‖² floored at [`MIN_SQUARED_ERROR`]
//! so that reaching the goal exactly gives a finite reward. The episode ends after
//! [`HORIZON`] = 200 steps or once either arm rises above 45° (pitch below π/4). γ = 1. The
//! dissertation's policy is linear, π(x_t, x_{t−1}) = w·(x_t, x_{t−1}) + b.

use super::joints::{Joint, NUM_JOINTS};
use super::robot::{Robot, STAND};
use super::world::World;
use crate::domains::continuous::real_action;
use crate::domains::env::{EnvInfo, EnvRng, Environment, Point, Space, Transition};
use crate::grounding::JointEnvironment;

/// L: 200 steps.
pub const HORIZON: usize = 200;
/// p*: shoulder pitch π/4 (45° above hanging) on both sides.
pub const GOAL: [f64; 2] = [std::f64::consts::FRAC_PI_4; 2];
/// The floor of ‖x − p*‖² in the reward (rad²).
pub const MIN_SQUARED_ERROR: f64 = 1e-4;
/// The joints the policy drives, in action order.
pub const ARM_JOINTS: [Joint; 2] = [Joint::LShoulderPitch, Joint::RShoulderPitch];

/// The Arm Control task in one world.
#[derive(Debug, Clone)]
pub struct NaoArm {
    robot: Robot,
    world: String,
}

/// An episode's state: the robot and the previous shoulder angles.
#[derive(Debug, Clone)]
pub struct ArmState {
    /// The robot.
    pub robot: Robot,
    /// x_{t−1}.
    pub previous: [f64; 2],
}

impl NaoArm {
    /// The task in `world`.
    pub fn new(world: &World) -> Self {
        NaoArm {
            robot: Robot::new(world),
            world: world.name.clone(),
        }
    }
}

fn arms(robot: &Robot) -> [f64; 2] {
    let q = robot.sensors().joint_positions;
    ARM_JOINTS.map(|j| q[j.index()])
}

impl Environment for NaoArm {
    type State = ArmState;

    fn info(&self) -> EnvInfo {
        EnvInfo {
            name: "nao-arm".into(),
            observation: Space::unbounded(4),
            action: Space::Box {
                low: ARM_JOINTS.iter().map(|j| j.limits().0).collect(),
                high: ARM_JOINTS.iter().map(|j| j.limits().1).collect(),
            },
            horizon: HORIZON,
            gamma: 1.0,
            constants: vec![
                ("world".into(), self.world.clone()),
                (
                    "observation".into(),
                    "(LShoulderPitch_t, RShoulderPitch_t, LShoulderPitch_t-1, RShoulderPitch_t-1)"
                        .into(),
                ),
                (
                    "action".into(),
                    "(LShoulderPitch, RShoulderPitch) targets, rad".into(),
                ),
                ("goal".into(), "pi/4 on both arms".into()),
                ("reward".into(), "1 / max(|x_t - p*|^2, 1e-4)".into()),
                (
                    "terminal".into(),
                    "200 steps or an arm pitch below pi/4".into(),
                ),
            ],
        }
    }

    fn reset(&self, rng: &mut EnvRng) -> ArmState {
        let mut robot = self.robot.clone();
        robot.reset(rng);
        let previous = arms(&robot);
        ArmState { robot, previous }
    }

    fn observe(&self, state: &ArmState, out: &mut Point) {
        let x = arms(&state.robot);
        out.vector_mut(4)
            .copy_from_slice(&[x[0], x[1], state.previous[0], state.previous[1]]);
    }

    fn step(&self, state: &mut ArmState, action: &Point, rng: &mut EnvRng) -> Transition {
        let a = real_action::<2>(action);
        let mut command: [f64; NUM_JOINTS] = STAND;
        for (j, &u) in ARM_JOINTS.iter().zip(&a) {
            command[j.index()] = u;
        }
        state.previous = arms(&state.robot);
        state.robot.step(&command, rng);
        let x = arms(&state.robot);
        let err = (x[0] - GOAL[0]).powi(2) + (x[1] - GOAL[1]).powi(2);
        Transition {
            reward: 1.0 / err.max(MIN_SQUARED_ERROR),
            terminal: x[0] < GOAL[0] || x[1] < GOAL[1],
        }
    }
}

/// GAT's state variables of interest x (Section 7.4.1.2): the two shoulder pitches, as the
/// robot's sensors read them, in action order.
impl JointEnvironment for NaoArm {
    fn joints(&self) -> usize {
        ARM_JOINTS.len()
    }

    fn positions(&self, state: &ArmState, out: &mut [f64]) {
        out.copy_from_slice(&arms(&state.robot));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn holding_the_arms_down_earns_the_hand_computed_reward() {
        // Arms at π/2: ‖x − p*‖² = 2·(π/4)² = π²/8, r = 8/π² = 0.8106.
        let env = NaoArm::new(&World::bundled("sim").unwrap());
        let mut rng = EnvRng::seed_from_u64(1);
        let mut s = env.reset(&mut rng);
        let hold = Point::Vector(vec![std::f64::consts::FRAC_PI_2; 2]);
        let t = env.step(&mut s, &hold, &mut rng);
        assert!((t.reward - 8.0 / std::f64::consts::PI.powi(2)).abs() < 1e-9);
        assert!(!t.terminal);
        let mut obs = env.info().observation.point();
        env.observe(&s, &mut obs);
        assert_eq!(obs.as_vector().unwrap().len(), 4);
    }

    #[test]
    fn raising_past_45_degrees_ends_the_episode() {
        let env = NaoArm::new(&World::bundled("sim").unwrap());
        let mut rng = EnvRng::seed_from_u64(1);
        let mut s = env.reset(&mut rng);
        let up = Point::Vector(vec![0.0; 2]);
        let ended = (0..HORIZON).position(|_| env.step(&mut s, &up, &mut rng).terminal);
        assert!(matches!(ended, Some(t) if t < 20), "{ended:?}");
    }

    #[test]
    fn the_joint_positions_are_the_observed_shoulder_angles() {
        let env = NaoArm::new(&World::bundled("real").unwrap());
        let mut rng = EnvRng::seed_from_u64(3);
        let mut s = env.reset(&mut rng);
        env.step(&mut s, &Point::Vector(vec![1.0, 1.2]), &mut rng);
        let (mut x, mut obs) = ([0.0; 2], env.info().observation.point());
        env.positions(&s, &mut x);
        env.observe(&s, &mut obs);
        assert_eq!(env.joints(), 2);
        assert_eq!(&obs.as_vector().unwrap()[..2], &x);
    }
}
