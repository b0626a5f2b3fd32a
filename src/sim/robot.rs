//! The simulated NAO: 15 actuated joints and the body they move, one 10 ms control cycle at a
//! time.
//!
//! # Example
//! ```
//! use rand::SeedableRng;
//! use ripe::domains::env::EnvRng;
//! use ripe::sim::robot::{Robot, STAND};
//! use ripe::sim::world::World;
//!
//! let world = World::bundled("sim")?;
//! let mut robot = Robot::new(&world);
//! let mut rng = EnvRng::seed_from_u64(1);
//! robot.reset(&mut rng);
//! for _ in 0..100 {
//!     robot.step(&STAND, &mut rng);
//! }
//! let s = robot.sensors();
//! assert!(!s.fell && (s.time - 1.0).abs() < 1e-9);
//! # Ok::<(), ripe::Error>(())
//! ```

use super::actuator::{Actuator, ActuatorState};
use super::body::{BodyParams, BodyState, Support};
use super::gravity_load::torques;
use super::joints::{Joint, NUM_JOINTS};
use super::kinematics::{TorsoMass, pose};
use super::world::{GyroParams, World};
use crate::domains::env::EnvRng;
use crate::domains::noise::standard_normal;

/// The standing pose every episode starts from: knees bent (hip −0.4, knee 0.8, ankle
/// −0.4 rad), arms hanging at the sides (shoulder pitch π/2, roll ±0.1 rad outwards).
pub const STAND: [f64; NUM_JOINTS] = [
    0.0,
    0.0,
    -0.4,
    0.8,
    -0.4,
    0.0,
    0.0,
    -0.4,
    0.8,
    -0.4,
    0.0,
    std::f64::consts::FRAC_PI_2,
    0.1,
    std::f64::consts::FRAC_PI_2,
    -0.1,
];

/// What the robot's sensors read after a cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensors {
    /// Joint angles (rad), in [`Joint::ALL`] order.
    pub joint_positions: [f64; NUM_JOINTS],
    /// Joint angular velocities over the last cycle (rad/s).
    pub joint_velocities: [f64; NUM_JOINTS],
    /// Gyroscope (forward–backward = pitch rate, side-to-side = roll rate) (rad/s), with the
    /// world's bias and noise.
    pub gyro: [f64; 2],
    /// Torso pitch (rad, + leaning forward).
    pub torso_pitch: f64,
    /// Torso roll (rad, + leaning right).
    pub torso_roll: f64,
    /// The pelvis' (x, y) in the world (m); x is forward.
    pub pelvis: [f64; 2],
    /// Which feet carry the robot.
    pub support: Support,
    /// The robot has fallen.
    pub fell: bool,
    /// Simulated time since reset (s).
    pub time: f64,
}

/// The whole state of the robot, enough to replay it exactly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    /// Each joint's actuator.
    pub joints: [ActuatorState; NUM_JOINTS],
    /// The body.
    pub body: BodyState,
    /// The last gyroscope reading (rad/s).
    pub gyro: [f64; 2],
    /// Control cycles since reset.
    pub cycles: u64,
}

/// The simulated NAO in one world.
#[derive(Debug, Clone)]
pub struct Robot {
    actuators: [Actuator; NUM_JOINTS],
    torso: TorsoMass,
    gravity: f64,
    body: BodyParams,
    gyro: GyroParams,
    dt: f64,
    reset_noise: f64,
    state: RobotState,
}

impl Robot {
    /// A robot in `world`, standing still in [`STAND`].
    pub fn new(world: &World) -> Robot {
        let actuators = std::array::from_fn(|i| {
            Actuator::new(
                world.joints[i],
                Joint::ALL[i].limits(),
                world.control_dt,
                world.substeps,
            )
        });
        let torso = torso_mass(world);
        Robot {
            actuators,
            torso,
            gravity: world.load.gravity,
            body: body_params(world),
            gyro: world.gyro,
            dt: world.control_dt,
            reset_noise: world.reset_noise,
            state: standing_state(&STAND, &torso),
        }
    }

    /// Puts the robot back in [`STAND`] (each joint perturbed by N(0, reset_noise²) when the
    /// world sets a reset noise), at rest at the origin.
    pub fn reset(&mut self, rng: &mut EnvRng) {
        let mut q = STAND;
        if self.reset_noise > 0.0 {
            for (j, x) in Joint::ALL.iter().zip(q.iter_mut()) {
                *x = j.clamp_angle(*x + self.reset_noise * standard_normal(rng));
            }
        }
        self.state = standing_state(&q, &self.torso);
    }

    /// One control cycle with joint targets `command` (rad, [`Joint::ALL`] order). In a world
    /// with `load.gravity`, each joint carries gravity's torque for the cycle's starting pose,
    /// tilt and support ([`super::gravity_load`]).
    pub fn step(&mut self, command: &[f64; NUM_JOINTS], rng: &mut EnvRng) {
        let s = &mut self.state;
        let loads = if self.gravity > 0.0 {
            let q = std::array::from_fn(|i| s.joints[i].link);
            torques(&q, &self.torso, s.body.tilt, s.body.load_left, self.gravity)
        } else {
            [0.0; NUM_JOINTS]
        };
        Actuator::step_all(&self.actuators, &mut s.joints, command, &loads);
        let q: [f64; NUM_JOINTS] = std::array::from_fn(|i| s.joints[i].link);
        s.body.update(&pose(&q, &self.torso), &self.body, self.dt);
        let mut gyro = self.gyro.mean_reading(s.body.tilt_rate);
        if self.gyro.noise_std > 0.0 {
            for g in &mut gyro {
                *g += self.gyro.noise_std * standard_normal(rng);
            }
        }
        s.gyro = gyro;
        s.cycles += 1;
    }

    /// The sensors' readings now.
    pub fn sensors(&self) -> Sensors {
        let s = &self.state;
        let pelvis = s.body.pelvis();
        Sensors {
            joint_positions: std::array::from_fn(|i| s.joints[i].link),
            joint_velocities: std::array::from_fn(|i| s.joints[i].link_velocity),
            gyro: s.gyro,
            torso_pitch: s.body.tilt[0],
            torso_roll: s.body.tilt[1],
            pelvis: [pelvis[0], pelvis[1]],
            support: s.body.support(),
            fell: s.body.fell,
            time: s.cycles as f64 * self.dt,
        }
    }

    /// The whole state (for logging and replay).
    pub fn state(&self) -> &RobotState {
        &self.state
    }

    /// Replaces the whole state (to replay from a logged one).
    pub fn set_state(&mut self, state: RobotState) {
        self.state = state;
    }

    /// The joints' actuators.
    pub fn actuators(&self) -> &[Actuator; NUM_JOINTS] {
        &self.actuators
    }

    /// The control cycle Δt (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
}

/// The torso's mass placement in `world`.
pub fn torso_mass(world: &World) -> TorsoMass {
    TorsoMass {
        com_x: world.torso.com_x,
        com_z: world.torso.com_z,
        payload: world.torso.payload,
    }
}

/// The ground and fall constants of `world`.
pub fn body_params(world: &World) -> BodyParams {
    BodyParams {
        friction: world.ground.friction,
        contact_height: world.ground.contact_height,
        max_tilt: world.fall.max_tilt,
        max_tip: world.fall.max_tip,
        compliance: std::f64::consts::TAU * world.compliance.natural_frequency,
    }
}

fn standing_state(q: &[f64; NUM_JOINTS], torso: &TorsoMass) -> RobotState {
    RobotState {
        joints: q.map(ActuatorState::at_rest),
        body: BodyState::standing(&pose(q, torso)),
        gyro: [0.0; 2],
        cycles: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn run(
        world: &str,
        steps: usize,
        command: impl Fn(usize) -> [f64; NUM_JOINTS],
    ) -> Vec<Sensors> {
        let mut robot = Robot::new(&World::bundled(world).unwrap());
        let mut rng = EnvRng::seed_from_u64(7);
        robot.reset(&mut rng);
        (0..steps)
            .map(|t| {
                robot.step(&command(t), &mut rng);
                robot.sensors()
            })
            .collect()
    }

    #[test]
    fn standing_still_stays_standing_in_both_worlds() {
        for world in ["sim", "real"] {
            let out = run(world, 300, |_| STAND);
            let last = out.last().unwrap();
            assert!(!last.fell, "{world}");
            assert_eq!(last.support, Support::Double, "{world}");
            assert!(last.pelvis[0].abs() < 0.01, "{world}: {:?}", last.pelvis);
            assert!(last.torso_pitch.abs() < 0.05, "{world}");
        }
    }

    #[test]
    fn leaning_far_forward_falls() {
        // Ankles pitched 0.5 rad forward tilt the whole robot past its toes.
        let mut lean = STAND;
        lean[Joint::LAnklePitch.index()] = -0.9;
        lean[Joint::RAnklePitch.index()] = -0.9;
        lean[Joint::LHipPitch.index()] = -1.2;
        lean[Joint::RHipPitch.index()] = -1.2;
        let out = run("sim", 300, |_| lean);
        assert!(out.last().unwrap().fell);
    }

    /// Stands `world` still for `cycles` cycles from an exact (noise-free) start.
    fn stand(world: &World, cycles: usize) -> Robot {
        let mut robot = Robot::new(&World {
            reset_noise: 0.0,
            ..world.clone()
        });
        let mut rng = EnvRng::seed_from_u64(7);
        robot.reset(&mut rng);
        for _ in 0..cycles {
            robot.step(&STAND, &mut rng);
        }
        robot
    }

    #[test]
    fn reals_servos_cannot_hold_the_bodys_weight_and_real_loadeds_can() {
        // The body over a stance ankle is an inverted pendulum of about M·g·L ≈ 14 N·m/rad
        // (gravity_load's tests), more than `real`'s k_p of 12: under its weight `real` sinks
        // and falls; `real-loaded`'s k_p of 40 stands.
        let mut heavy = World::bundled("real").unwrap();
        heavy.load.gravity = 1.0;
        assert!(stand(&heavy, 300).sensors().fell);
        let loaded = stand(&World::bundled("real-loaded").unwrap(), 300).sensors();
        assert!(!loaded.fell && loaded.support == Support::Double);
    }

    #[test]
    fn the_weight_bends_the_standing_knees_by_their_load_over_kp() {
        // The same world with and without the load: at rest, each knee settles past where the
        // unloaded one does by about τ/k_p, τ gravity's torque on it in that pose (positive:
        // the body above pushes a bent knee to bend further). Heating lowers k_p by a few
        // percent over the 2 s, and the pose the torque is taken in moves with the sag, so
        // the agreement is to 20%.
        let loaded = World::bundled("real-loaded").unwrap();
        let free = World {
            load: Default::default(),
            ..loaded.clone()
        };
        let (with, without) = (stand(&loaded, 200), stand(&free, 200));
        let q = with.sensors().joint_positions;
        let body = &with.state().body;
        let tau = torques(&q, &torso_mass(&loaded), body.tilt, body.load_left, 1.0);
        for knee in [Joint::LKneePitch, Joint::RKneePitch] {
            let i = knee.index();
            let sag = q[i] - without.sensors().joint_positions[i];
            let want = tau[i] / loaded.joint(knee).servo.kp;
            assert!(want > 0.005, "{knee:?}: {want}");
            assert!((sag - want).abs() < 0.2 * want, "{knee:?}: {sag} vs {want}");
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_trajectory() {
        let cmd = |t: usize| {
            let mut c = STAND;
            c[Joint::LHipRoll.index()] = 0.1 * (t as f64 * 0.1).sin();
            c
        };
        assert_eq!(run("real", 200, cmd), run("real", 200, cmd));
    }

    #[test]
    fn replay_from_a_logged_state_is_exact() {
        let mut robot = Robot::new(&World::bundled("real").unwrap());
        let mut rng = EnvRng::seed_from_u64(3);
        robot.reset(&mut rng);
        for _ in 0..50 {
            robot.step(&STAND, &mut rng);
        }
        let mut copy = robot.clone();
        copy.set_state(*robot.state());
        let mut rng2 = rng.clone();
        for _ in 0..50 {
            robot.step(&STAND, &mut rng);
            copy.step(&STAND, &mut rng2);
        }
        assert_eq!(robot.sensors(), copy.sensors());
    }
}
