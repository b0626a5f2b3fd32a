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
//! [`NaoWalkEngine::run`] runs the engine itself. As an [`Environment`] the task leaves the
//! engine to the policy ([`crate::policies::walk_engine`], which tabulates its open-loop
//! [`Plan`]) and returns v·(1 − fell) on the last step, for GAT and the learners.
//!
//! # Formula
//! v(θ) = (x_end − x_0) / (t_end − t_0): the pelvis' forward travel from the end of the blend
//! (t_0, x_0) to the end of the episode, over the time it took (Section 7.4.1.4).

use super::joints::{Joint, NUM_JOINTS};
use super::robot::{Robot, STAND, Sensors};
use super::walk_command::WalkCommand;
use super::walk_engine::{Pose, WalkEngine, filter_gyro};
use super::walk_params::WalkParams;
use super::world::World;
use crate::domains::continuous::real_action;
use crate::domains::env::{EnvInfo, EnvRng, Environment, Point, Space, Transition};
use crate::grounding::JointEnvironment;

/// An episode ends once the pelvis is this far (m) ahead of where it started.
pub const GOAL_DISTANCE: f64 = 4.0;

/// Time limit (s) in the `sim` world (SimSpark in Section 7.4.1.4).
pub const SIM_TIME_LIMIT: f64 = 7.5;

/// Time limit (s) in every other world: well past the 20.5 s π_0 needs for 4 m on the NAO.
pub const REAL_TIME_LIMIT: f64 = 30.0;

/// The time limit of the world named `world` where nothing else says which part it plays (as
/// in `ripe generate nao-walk`): [`SIM_TIME_LIMIT`] for `sim`, [`REAL_TIME_LIMIT`] for any
/// other name.
pub fn time_limit_by_name(world: &str) -> f64 {
    if world == "sim" {
        SIM_TIME_LIMIT
    } else {
        REAL_TIME_LIMIT
    }
}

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
    /// The task in `world` with the [`FULL_SPEED`] command, each episode ending at
    /// `time_limit` seconds at most. Section 7.4.1.4's are [`SIM_TIME_LIMIT`] in the
    /// simulator and [`REAL_TIME_LIMIT`] on the robot: which a world gets is the part it
    /// plays, not its name ([`crate::grounding::task::engine`] picks by role).
    pub fn new(world: &World, time_limit: f64) -> NaoWalkEngine {
        NaoWalkEngine {
            robot: Robot::new(world),
            world: world.name.clone(),
            command: FULL_SPEED,
            time_limit,
        }
    }

    /// The same task walking with `command` instead (a zero command stands still).
    pub fn with_command(mut self, command: WalkCommand) -> NaoWalkEngine {
        self.command = command;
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
        let mut state = self.start(rng);
        let mut engine = WalkEngine::new(*params);
        while !self.is_over(&state) {
            let pose = engine.plan(command_at(state.cycle, self.command));
            let command = send(state.cycle, &pose, state.gyro);
            visit(&state.robot.sensors(), &command);
            self.advance(&mut state, &command, rng);
        }
        self.outcome(&state)
    }

    /// S_0: the robot reset from `rng`, its first gyro reading filtered.
    fn start(&self, rng: &mut EnvRng) -> EngineState {
        let mut robot = self.robot.clone();
        robot.reset(rng);
        let s = robot.sensors();
        let mut gyro = [0.0; 2];
        filter_gyro(&mut gyro, s.gyro);
        EngineState {
            robot,
            cycle: 0,
            gyro,
            start: (s.time, s.pelvis[0]),
            walk_start: (s.time, s.pelvis[0]),
        }
    }

    /// Sends `command` for one control cycle.
    fn advance(&self, state: &mut EngineState, command: &[f64; NUM_JOINTS], rng: &mut EnvRng) {
        state.robot.step(command, rng);
        state.cycle += 1;
        let s = state.robot.sensors();
        filter_gyro(&mut state.gyro, s.gyro);
        if state.cycle == BLEND_CYCLES {
            state.walk_start = (s.time, s.pelvis[0]);
        }
    }

    /// Whether the episode has ended: a fall, the goal distance or the time limit.
    fn is_over(&self, state: &EngineState) -> bool {
        let s = state.robot.sensors();
        state.cycle >= self.max_cycles() || s.fell || s.pelvis[0] - state.start.1 >= GOAL_DISTANCE
    }

    /// How the episode in `state` has gone so far.
    pub fn outcome(&self, state: &EngineState) -> Outcome {
        let s = state.robot.sensors();
        let (t0, x0) = state.walk_start;
        let walked = s.time - t0;
        Outcome {
            velocity: if walked > 0.0 {
                (s.pelvis[0] - x0) / walked
            } else {
                0.0
            },
            distance: s.pelvis[0] - state.start.1,
            time: s.time,
            cycles: state.cycle,
            fell: s.fell,
        }
    }
}

/// The walk command the engine is given at control cycle `cycle` of a task commanding
/// `command`: none during the blend, then `command`.
fn command_at(cycle: usize, command: WalkCommand) -> WalkCommand {
    if cycle < BLEND_CYCLES {
        WalkCommand::default()
    } else {
        command
    }
}

/// The 15 joint targets sent at control cycle `cycle` for the engine's `pose` and the
/// low-passed gyro rates `gyro`: during the first [`BLEND_CYCLES`] cycles a blend from the
/// robot's standing pose, weight (cycle + 1)/[`BLEND_CYCLES`] on the engine's targets.
fn send(cycle: usize, pose: &Pose, gyro: [f64; 2]) -> [f64; NUM_JOINTS] {
    let target = pose.targets(gyro);
    if cycle < BLEND_CYCLES {
        let a = (cycle + 1) as f64 / BLEND_CYCLES as f64;
        std::array::from_fn(|i| (1.0 - a) * STAND[i] + a * target[i])
    } else {
        target
    }
}

/// An episode's state as the task's [`Environment`] steps it.
#[derive(Debug, Clone)]
pub struct EngineState {
    /// The robot.
    pub robot: Robot,
    /// Control cycles sent so far.
    pub cycle: usize,
    /// The gyroscope's rates (pitch, roll; rad/s) through the engine's low-pass filter
    /// ([`filter_gyro`]), the current reading included.
    pub gyro: [f64; 2],
    /// Time (s) and pelvis x (m) at reset.
    start: (f64, f64),
    /// Time and pelvis x at the end of the blend (at reset until then).
    walk_start: (f64, f64),
}

/// The task as an [`Environment`] for the learners and GAT: the walk engine is then the
/// policy ([`crate::policies::walk_engine`]), which sees the cycle and the low-passed gyro.
///
/// Observation (n, ḡ_pitch, ḡ_roll): the control cycle n since reset and the gyroscope's
/// rates through the engine's filter. Action: the 15 joint targets (rad). Every reward is 0
/// but the last: v·(1 − fell), so that the return is v of a walk that stays up and 0 of a
/// fall. γ = 1 and the horizon is the time limit's cycles ([`NaoWalkEngine::max_cycles`]).
impl Environment for NaoWalkEngine {
    type State = EngineState;

    fn info(&self) -> EnvInfo {
        EnvInfo {
            name: "nao-walk-engine".into(),
            observation: Space::unbounded(3),
            action: Space::Box {
                low: Joint::ALL.iter().map(|j| j.limits().0).collect(),
                high: Joint::ALL.iter().map(|j| j.limits().1).collect(),
            },
            horizon: self.max_cycles(),
            gamma: 1.0,
            constants: vec![
                ("world".into(), self.world.clone()),
                (
                    "observation".into(),
                    "(control cycle, low-passed gyro forward-backward, low-passed gyro side-to-side)"
                        .into(),
                ),
                ("action".into(), "15 joint targets, rad".into()),
                (
                    "command".into(),
                    format!(
                        "forward {} m/s, left {} m/s, turn {} rad/s after {BLEND_CYCLES} cycles of blend",
                        self.command.forward, self.command.left, self.command.turn
                    ),
                ),
                (
                    "return".into(),
                    "average forward velocity after the blend (m/s) * (1 - fell)".into(),
                ),
                (
                    "ends".into(),
                    format!(
                        "after {GOAL_DISTANCE} m, a fall or {} s",
                        self.time_limit
                    ),
                ),
            ],
        }
    }

    fn reset(&self, rng: &mut EnvRng) -> EngineState {
        self.start(rng)
    }

    fn observe(&self, state: &EngineState, out: &mut Point) {
        out.vector_mut(3)
            .copy_from_slice(&[state.cycle as f64, state.gyro[0], state.gyro[1]]);
    }

    fn step(&self, state: &mut EngineState, action: &Point, rng: &mut EnvRng) -> Transition {
        let command = real_action::<NUM_JOINTS>(action);
        self.advance(state, &command, rng);
        if !self.is_over(state) {
            return Transition {
                reward: 0.0,
                terminal: false,
            };
        }
        let o = self.outcome(state);
        Transition {
            reward: if o.fell { 0.0 } else { o.velocity },
            terminal: true,
        }
    }
}

/// GAT's state variables x: the 15 joints as the robot's sensors read them.
impl JointEnvironment for NaoWalkEngine {
    fn joints(&self) -> usize {
        NUM_JOINTS
    }

    fn positions(&self, state: &EngineState, out: &mut [f64]) {
        out.copy_from_slice(&state.robot.sensors().joint_positions);
    }
}

/// The engine's open-loop half for parameters θ and the task's command: the [`Pose`] of every
/// control cycle, which [`Plan::command`] completes with the gyro feedback and the blend. Since
/// the gait never reads the gyroscope ([`WalkEngine::plan`]), this is the engine itself for
/// any robot: [`NaoWalkEngine::run`]'s targets, cycle by cycle.
#[derive(Debug, Clone)]
pub struct Plan {
    command: WalkCommand,
    poses: Vec<Pose>,
    /// The engine after the last tabulated cycle.
    engine: WalkEngine,
}

impl Plan {
    /// The first `cycles` poses of `params` on `task`'s command.
    pub fn new(task_command: WalkCommand, params: &WalkParams, cycles: usize) -> Plan {
        let mut plan = Plan {
            command: task_command,
            poses: Vec::with_capacity(cycles),
            engine: WalkEngine::new(*params),
        };
        for n in 0..cycles {
            let pose = plan.engine.plan(command_at(n, task_command));
            plan.poses.push(pose);
        }
        plan
    }

    /// The engine's parameters.
    pub fn params(&self) -> &WalkParams {
        self.engine.params()
    }

    /// The 15 joint targets at control cycle `cycle` with low-passed gyro rates `gyro`.
    /// Cycles past the tabulated ones are computed from the last (slower, the same numbers).
    pub fn command(&self, cycle: usize, gyro: [f64; 2]) -> [f64; NUM_JOINTS] {
        match self.poses.get(cycle) {
            Some(pose) => send(cycle, pose, gyro),
            None => {
                let mut engine = self.engine.clone();
                let mut pose = engine.plan(command_at(self.poses.len(), self.command));
                for n in self.poses.len() + 1..=cycle {
                    pose = engine.plan(command_at(n, self.command));
                }
                send(cycle, &pose, gyro)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::sample::episode_rng;

    fn outcome(world: &str, params: &WalkParams, command: WalkCommand, seed: u64) -> Outcome {
        let limit = time_limit_by_name(world);
        let task = NaoWalkEngine::new(&World::bundled(world).unwrap(), limit).with_command(command);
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
        let task = NaoWalkEngine::new(&rigid, REAL_TIME_LIMIT);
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
