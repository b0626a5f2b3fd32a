//! `nao-walk-engine`, the walk-engine task of Section 7.4.1.4: the robot walks straight ahead
//! as fast as the walk engine with parameters θ (Table 7.1) lets it; the policy's value is its
//! average forward velocity.
//!
//! An episode starts from the robot's standing pose, blends into the engine's own standing
//! pose over [`BLEND_CYCLES`] cycles, then commands full speed ahead (1 m/s, which the engine's
//! ellipsoid clips to its max forward). It ends when the pelvis has walked [`GOAL_DISTANCE`],
//! when the robot falls, or at the world's time limit: 7.5 s in `sim` (SimSpark's limit in
//! Section 7.4.1.4) and [`REAL_TIME_LIMIT`] elsewhere, where the dissertation stops at 4 m or
//! a fall (about 20.5 s with π_0 on the NAO) and the limit only ends a walk that stalls.
//!
//! # Formula
//! v(θ) = (x_end − x_0) / (t_end − t_0): the pelvis' forward travel from the end of the blend
//! (t_0, x_0) to the end of the episode, over the time it took (Section 7.4.1.4).

use super::joints::NUM_JOINTS;
use super::robot::{Robot, STAND, Sensors};
use super::walk_command::WalkCommand;
use super::walk_engine::WalkEngine;
use super::walk_params::WalkParams;
use super::world::World;
use crate::domains::env::EnvRng;

/// An episode ends once the pelvis is this far (m) ahead of where it started.
pub const GOAL_DISTANCE: f64 = 4.0;

/// Time limit (s) in the `sim` world (SimSpark in Section 7.4.1.4).
pub const SIM_TIME_LIMIT: f64 = 7.5;

/// Time limit (s) in every other world: well past the 20.5 s π_0 needs for 4 m on the NAO.
pub const REAL_TIME_LIMIT: f64 = 30.0;

/// Control cycles over which the commands blend from the robot's standing pose into the
/// engine's (0.2 s).
pub const BLEND_CYCLES: usize = 20;

/// The command of every episode: straight ahead at 1 m/s, clipped by the engine to its max
/// forward speed.
pub const FULL_SPEED: WalkCommand = WalkCommand {
    forward: 1.0,
    left: 0.0,
    turn: 0.0,
};

/// How an episode went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// v: average forward velocity after the blend (m/s).
    pub velocity: f64,
    /// The pelvis' forward travel over the whole episode (m).
    pub distance: f64,
    /// The episode's length (s).
    pub time: f64,
    /// Control cycles run.
    pub cycles: usize,
    /// The robot fell.
    pub fell: bool,
}

/// The walk-engine task in one world.
#[derive(Debug, Clone)]
pub struct NaoWalkEngine {
    robot: Robot,
    world: String,
    command: WalkCommand,
    time_limit: f64,
}

impl NaoWalkEngine {
    /// The task in `world`, with its time limit ([`SIM_TIME_LIMIT`] for `sim`, else
    /// [`REAL_TIME_LIMIT`]) and the [`FULL_SPEED`] command.
    pub fn new(world: &World) -> NaoWalkEngine {
        NaoWalkEngine {
            robot: Robot::new(world),
            world: world.name.clone(),
            command: FULL_SPEED,
            time_limit: if world.name == "sim" {
                SIM_TIME_LIMIT
            } else {
                REAL_TIME_LIMIT
            },
        }
    }

    /// The same task walking with `command` instead (a zero command stands still).
    pub fn with_command(mut self, command: WalkCommand) -> NaoWalkEngine {
        self.command = command;
        self
    }

    /// The same task with time limit `seconds`.
    pub fn with_time_limit(mut self, seconds: f64) -> NaoWalkEngine {
        self.time_limit = seconds;
        self
    }

    /// The world's name.
    pub fn world(&self) -> &str {
        &self.world
    }

    /// The episode's time limit (s).
    pub fn time_limit(&self) -> f64 {
        self.time_limit
    }

    /// The most control cycles an episode can last.
    pub fn max_cycles(&self) -> usize {
        (self.time_limit / self.robot.dt()).round() as usize
    }

    /// One episode with parameters `params`, drawing from `rng`. `visit` sees every cycle's
    /// sensor readings before the command and the 15 joint targets sent.
    pub fn run(
        &self,
        params: &WalkParams,
        rng: &mut EnvRng,
        mut visit: impl FnMut(&Sensors, &[f64; NUM_JOINTS]),
    ) -> Outcome {
        let mut robot = self.robot.clone();
        robot.reset(rng);
        let mut engine = WalkEngine::new(*params);
        let start = robot.sensors();
        let (mut t0, mut x0) = (start.time, start.pelvis[0]);
        let max_cycles = self.max_cycles();
        let mut cycles = 0;
        let mut s = start;
        while cycles < max_cycles && !s.fell && s.pelvis[0] - start.pelvis[0] < GOAL_DISTANCE {
            let command = if cycles < BLEND_CYCLES {
                let a = (cycles + 1) as f64 / BLEND_CYCLES as f64;
                let target = engine.tick(WalkCommand::default(), s.gyro);
                std::array::from_fn(|i| (1.0 - a) * STAND[i] + a * target[i])
            } else {
                engine.tick(self.command, s.gyro)
            };
            visit(&s, &command);
            robot.step(&command, rng);
            cycles += 1;
            s = robot.sensors();
            if cycles == BLEND_CYCLES {
                (t0, x0) = (s.time, s.pelvis[0]);
            }
        }
        let walked = s.time - t0;
        Outcome {
            velocity: if walked > 0.0 {
                (s.pelvis[0] - x0) / walked
            } else {
                0.0
            },
            distance: s.pelvis[0] - start.pelvis[0],
            time: s.time,
            cycles,
            fell: s.fell,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::sample::episode_rng;

    fn outcome(world: &str, params: &WalkParams, command: WalkCommand, seed: u64) -> Outcome {
        let task = NaoWalkEngine::new(&World::bundled(world).unwrap()).with_command(command);
        task.run(params, &mut episode_rng(seed, 0), |_, _| {})
    }

    /// π_0 walks in `world` on seeds 0..3: no fall, and faster than 5 cm/s.
    fn walks_stably(world: &str) {
        for seed in 0..3 {
            let o = outcome(world, &WalkParams::default(), FULL_SPEED, seed);
            assert!(!o.fell, "{world} seed {seed}: {o:?}");
            assert!(o.velocity > 0.05, "{world} seed {seed}: {o:?}");
        }
    }

    #[test]
    fn initial_parameters_walk_stably_in_sim() {
        walks_stably("sim");
    }

    #[test]
    fn initial_parameters_walk_stably_in_real() {
        walks_stably("real");
    }

    #[test]
    fn a_rigid_body_in_real_falls() {
        // Without the body's give, real's joint jerks (backlash, delays) reach the ZMP as
        // accelerations of tens of m/s² and π_0 tips over within 2 s (README, walk engine).
        let mut rigid = World::bundled("real").unwrap();
        rigid.compliance.natural_frequency = 0.0;
        let task = NaoWalkEngine::new(&rigid);
        for seed in 0..3 {
            let o = task.run(&WalkParams::default(), &mut episode_rng(seed, 0), |_, _| {});
            assert!(o.fell && o.time < 2.0, "seed {seed}: {o:?}");
        }
    }

    #[test]
    fn zero_command_stands_still() {
        for world in ["sim", "real"] {
            let o = outcome(world, &WalkParams::default(), WalkCommand::default(), 1);
            assert!(!o.fell, "{world}: {o:?}");
            // After the blend into the engine's standing pose (which itself moves the pelvis
            // about 1 cm over the feet): under 5 mm over the remaining 29.8 s.
            let walked = o.time - BLEND_CYCLES as f64 * 0.01;
            assert!((o.velocity * walked).abs() < 0.005, "{world}: {o:?}");
            assert!(o.distance.abs() < 0.02, "{world}: {o:?}");
        }
    }

    #[test]
    fn a_much_shorter_period_falls_in_real() {
        let fast = WalkParams {
            base_walk_period: 0.1,
            ..WalkParams::default()
        };
        let o = outcome("real", &fast, FULL_SPEED, 2);
        assert!(o.fell, "{o:?}");
    }

    #[test]
    fn a_faster_gait_found_in_sim_falls_in_real() {
        // Shorter steps (0.18 s) with a longer stride limit (0.45 m/s) exploit sim's stiff,
        // immediate joints: 45% faster than π_0 there, and a fall in real (issue 7's worlds).
        let fast = WalkParams {
            base_walk_period: 0.18,
            max_forward: 0.45,
            ..WalkParams::default()
        };
        let pi0 = outcome("sim", &WalkParams::default(), FULL_SPEED, 0).velocity;
        for seed in 0..3 {
            let sim = outcome("sim", &fast, FULL_SPEED, seed);
            assert!(!sim.fell && sim.velocity > 1.3 * pi0, "{sim:?} vs {pi0}");
            let real = outcome("real", &fast, FULL_SPEED, seed);
            assert!(real.fell, "seed {seed}: {real:?}");
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_episode() {
        let a = outcome("real", &WalkParams::default(), FULL_SPEED, 5);
        let b = outcome("real", &WalkParams::default(), FULL_SPEED, 5);
        assert_eq!(a, b);
    }
}
