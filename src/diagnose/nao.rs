//! The bundled NAO simulator's joints as a [`Replay`]: each joint's actuator chain (Section
//! 7.4.1.1's position-controlled joints; `sim::actuator`) replayed from measured commands and
//! angles, with one candidate per actuator effect per joint.
//!
//! A joint's angle depends only on its own commands and actuator (the body does not push back
//! on the servos), so a joint replays alone: open loop from the logged start at rest, or one
//! step from each logged angle with the actuator's hidden state (motor velocity, backlash
//! side, rate-limited target, heat; the delay line holds the logged commands) carried by the
//! replay. On a walk log the body's variables follow the joints' ([`super::nao_body`]: the
//! gyroscope, the torso's tilt and the pelvis' travel replayed from the measured angles), with
//! the world-level effects — gyroscope bias and noise, ground friction, the torso's mass
//! placement.
//!
//! Logs: `nao-arm` (Section 7.4.1.2: the two shoulder pitches, observation (x_t, x_{t−1}),
//! action their targets) and `nao-walk-engine` (`ripe generate nao-walk`: the first 15 state
//! components are the joint angles, the action the 15 targets). An episode of T rows gives
//! T − 1 transitions: the angles after the last command are not logged.

use std::collections::BTreeMap;

use rayon::prelude::*;

use super::effect::{Candidate, Param, Scale};
use super::nao_body;
use super::replay::{Mode, Replay, Trace};
use super::steps_log::{JOINTS_DOMAIN, JOINTS_KEY, parse_joint_names};
use crate::domains::env::EnvRng;
use crate::domains::noise::standard_normal;
use crate::domains::sample::episode_rng;
use crate::error::{Error, Location, Result};
use crate::io::{Episodes, LogSet, Needs, ScanOptions, ValuesRef, Visitor, scan};
use crate::sim::actuator::{Actuator, ActuatorParams, ActuatorState, MAX_DELAY_STEPS};
use crate::sim::nao_arm::{ARM_JOINTS, GOAL, MIN_SQUARED_ERROR};
use crate::sim::robot::{Robot, STAND};
use crate::sim::walk_engine::CYCLE;
use crate::sim::world::World;
use crate::sim::{Joint, NUM_JOINTS};
use rand::RngExt;

/// A rate limit at or above this (rad/s) is written as off.
pub const RATE_OFF: f64 = 1e3;

/// One measured episode of some joints.
#[derive(Debug, Clone, PartialEq)]
pub struct JointEpisode {
    /// Each joint's angle at the start, the joint at rest (rad).
    pub start: Vec<f64>,
    /// T × J commands (rad).
    pub commands: Trace,
    /// T × J measured angles after each command (rad).
    pub angles: Trace,
    /// T × 7 measured values of the body's variables after each command, on a walk log
    /// ([`nao_body::VARIABLES`]; the torso's rates are its logged tilt differenced over the
    /// control cycle).
    pub body: Option<Trace>,
}

/// How much more bent (rad) a knee's command must be than the other's for its leg to count as
/// swinging.
pub const SWING_MARGIN: f64 = 0.05;

/// The joints diagnosed, and the body with them on a walk log.
#[derive(Debug, Clone, PartialEq)]
pub struct NaoJoints {
    /// The joints, in trace order.
    pub joints: Vec<Joint>,
    /// Whether the body's variables follow the joints' (all 15 joints, in [`Joint::ALL`]
    /// order, drive the body).
    pub body: bool,
}

impl NaoJoints {
    /// Diagnoses `joints`.
    pub fn new(joints: Vec<Joint>) -> Self {
        NaoJoints {
            joints,
            body: false,
        }
    }

    /// Diagnoses all 15 joints and the body they drive (a walk log).
    pub fn walk() -> Self {
        NaoJoints {
            joints: Joint::ALL.to_vec(),
            body: true,
        }
    }

    /// The trace's width: the joints, and the body's variables after them.
    fn width(&self) -> usize {
        self.joints.len()
            + if self.body {
                nao_body::VARIABLES.len()
            } else {
                0
            }
    }

    fn actuator(&self, world: &World, j: usize) -> Actuator {
        let joint = self.joints[j];
        Actuator::new(
            *world.joint(joint),
            joint.limits(),
            world.control_dt,
            world.substeps,
        )
    }
}

/// The value of an actuator parameter by its name in the world file.
fn field<'a>(p: &'a mut ActuatorParams, name: &str) -> Option<&'a mut f64> {
    Some(match name {
        "gain" => &mut p.gain,
        "offset" => &mut p.offset,
        "lag_time_constant" => &mut p.lag_time_constant,
        "servo.kp" => &mut p.servo.kp,
        "servo.kd" => &mut p.servo.kd,
        "servo.max_torque" => &mut p.servo.max_torque,
        "servo.coulomb" => &mut p.servo.coulomb,
        "servo.viscous" => &mut p.servo.viscous,
        "backlash" => &mut p.backlash,
        "heat_drift" => &mut p.heat_drift,
        "heat_time_constant" => &mut p.heat_time_constant,
        _ => return None,
    })
}

/// The actuator effects of one joint, as candidates against its parameters `p` (a control
/// cycle of `control_dt` s).
fn joint_library(
    p: &ActuatorParams,
    control_dt: f64,
    site: &str,
    variable: usize,
) -> Vec<Candidate> {
    let s = &p.servo;
    let rate = p.max_rate.unwrap_or(RATE_OFF);
    let effects: Vec<(&str, Vec<Param>)> = vec![
        (
            "command delay",
            vec![
                Param::new(
                    "delay_steps",
                    "control cycles",
                    0.0,
                    MAX_DELAY_STEPS as f64,
                    Scale::Integer,
                    p.delay_steps as f64,
                )
                .also(1e3 * control_dt, "ms"),
            ],
        ),
        (
            "first-order lag",
            vec![
                Param::new(
                    "lag_time_constant",
                    "s",
                    0.0,
                    0.2,
                    Scale::Linear,
                    p.lag_time_constant,
                )
                .also(1e3, "ms"),
            ],
        ),
        (
            "gain error",
            vec![Param::new("gain", "", 0.5, 1.5, Scale::Linear, p.gain)],
        ),
        (
            "offset error",
            vec![Param::new(
                "offset",
                "rad",
                -0.2,
                0.2,
                Scale::Linear,
                p.offset,
            )],
        ),
        (
            "rate limit",
            vec![Param::new("max_rate", "rad/s", 0.2, 50.0, Scale::Log, rate)],
        ),
        (
            "PD-gain change",
            vec![
                Param::new(
                    "servo.kp",
                    "N·m/rad",
                    s.kp / 30.0,
                    s.kp * 3.0,
                    Scale::Log,
                    s.kp,
                ),
                Param::new(
                    "servo.kd",
                    "N·m·s/rad",
                    s.kd / 30.0,
                    s.kd * 3.0,
                    Scale::Log,
                    s.kd,
                ),
            ],
        ),
        (
            "torque limit",
            vec![Param::new(
                "servo.max_torque",
                "N·m",
                0.05,
                (2.0 * s.max_torque).max(1.0),
                Scale::Log,
                s.max_torque,
            )],
        ),
        (
            "Coulomb friction",
            vec![Param::new(
                "servo.coulomb",
                "N·m",
                0.0,
                0.5,
                Scale::Linear,
                s.coulomb,
            )],
        ),
        (
            "viscous friction",
            vec![Param::new(
                "servo.viscous",
                "N·m·s/rad",
                0.0,
                2.0,
                Scale::Linear,
                s.viscous,
            )],
        ),
        (
            "backlash",
            vec![Param::new(
                "backlash",
                "rad",
                0.0,
                0.1,
                Scale::Linear,
                p.backlash,
            )],
        ),
        (
            "heating gain drift",
            vec![
                Param::new("heat_drift", "", 0.0, 3.0, Scale::Linear, p.heat_drift),
                Param::new(
                    "heat_time_constant",
                    "s",
                    0.5,
                    600.0,
                    Scale::Log,
                    p.heat_time_constant,
                ),
            ],
        ),
    ];
    effects
        .into_iter()
        .map(|(effect, params)| Candidate {
            effect: effect.into(),
            site: site.into(),
            params,
            variables: vec![variable],
        })
        .collect()
}

impl Replay for NaoJoints {
    type Episode = JointEpisode;
    type Model = World;

    fn variables(&self) -> Vec<String> {
        let mut names: Vec<String> = self.joints.iter().map(|j| j.name().to_string()).collect();
        if self.body {
            names.extend(nao_body::VARIABLES.map(String::from));
        }
        names
    }

    fn units(&self) -> Vec<&'static str> {
        let mut units = vec!["rad"; self.joints.len()];
        if self.body {
            units.extend(nao_body::UNITS);
        }
        units
    }

    fn library(&self, world: &World) -> Vec<Candidate> {
        let mut library: Vec<Candidate> = self
            .joints
            .iter()
            .enumerate()
            .flat_map(|(v, &j)| joint_library(world.joint(j), world.control_dt, j.name(), v))
            .collect();
        if self.body {
            library.extend(nao_body::library(world, self.joints.len()));
        }
        library
    }

    fn noise_library(&self, world: &World) -> Vec<Candidate> {
        if self.body {
            nao_body::noise_library(world, self.joints.len())
        } else {
            Vec::new()
        }
    }

    fn apply(&self, world: &World, candidate: &Candidate, params: &[f64]) -> World {
        let mut w = world.clone();
        if nao_body::apply(&mut w, candidate, params) {
            return w;
        }
        let Some(joint) = Joint::from_name(&candidate.site) else {
            return w;
        };
        let p = &mut w.joints[joint.index()];
        for (spec, &value) in candidate.params.iter().zip(params) {
            match spec.name.as_str() {
                "delay_steps" => {
                    p.delay_steps = value.round().clamp(0.0, MAX_DELAY_STEPS as f64) as usize
                }
                "max_rate" => p.max_rate = (value < RATE_OFF).then_some(value),
                name => {
                    if let Some(x) = field(p, name) {
                        *x = value;
                    }
                }
            }
        }
        w
    }

    fn measured(&self, episode: &JointEpisode) -> Trace {
        match (&episode.body, self.body) {
            (Some(body), true) => side_by_side(&episode.angles, body),
            _ => episode.angles.clone(),
        }
    }

    fn replay(&self, world: &World, episode: &JointEpisode, mode: Mode) -> Trace {
        let all: Vec<usize> = (0..self.width()).collect();
        self.replay_some(world, episode, mode, &all)
    }

    /// Replays only `variables`' joints, and the body where one of its variables is asked
    /// for (the others read 0): joints do not interact, and the body follows the measured
    /// angles.
    fn replay_some(
        &self,
        world: &World,
        episode: &JointEpisode,
        mode: Mode,
        variables: &[usize],
    ) -> Trace {
        let (joints, width) = (self.joints.len(), self.width());
        let steps = episode.commands.steps();
        let mut out = Trace {
            variables: width,
            values: vec![0.0; steps * width],
        };
        if let Some(body) = episode.body.as_ref().filter(|_| self.body)
            && variables.iter().any(|&v| v >= joints)
        {
            let predicted = nao_body::replay(world, &episode.start, &episode.angles, body, mode);
            for (row, p) in out
                .values
                .chunks_mut(width)
                .zip(predicted.chunks(nao_body::VARIABLES.len()))
            {
                row[joints..].copy_from_slice(p);
            }
        }
        for &j in variables.iter().filter(|&&v| v < joints) {
            let actuator = self.actuator(world, j);
            let mut s = ActuatorState::at_rest(episode.start[j]);
            for t in 0..steps {
                if mode == Mode::OneStep {
                    let logged = if t == 0 {
                        episode.start[j]
                    } else {
                        episode.angles.at(t - 1, j)
                    };
                    let shift = logged - s.link;
                    s.link += shift;
                    s.motor += shift;
                }
                // Replayed alone, the joint carries no body: a world's gravity load, which
                // needs the whole pose, is left out (in the harness the legs bear no weight).
                actuator.step(&mut s, episode.commands.at(t, j), 0.0);
                out.values[t * width + j] = s.link;
            }
        }
        out
    }

    fn drive(&self, episode: &JointEpisode, v: usize) -> Option<Vec<f64>> {
        (v < self.joints.len()).then(|| episode.commands.column(v))
    }

    /// A leg joint's stance and swing, where both knees are diagnosed: its leg swings while
    /// its knee is commanded more than [`SWING_MARGIN`] more bent than the other knee, and
    /// bears weight otherwise (double support included).
    fn phases(&self, episode: &JointEpisode, v: usize) -> Vec<(String, Vec<bool>)> {
        let Some(&joint) = self.joints.get(v) else {
            return Vec::new();
        };
        let name = joint.name();
        let leg = ["Hip", "Knee", "Ankle"].iter().any(|p| name.contains(p));
        let (own, other) = match name.as_bytes().first() {
            Some(b'L') => (Joint::LKneePitch, Joint::RKneePitch),
            Some(b'R') => (Joint::RKneePitch, Joint::LKneePitch),
            _ => return Vec::new(),
        };
        let at = |j: Joint| self.joints.iter().position(|&k| k == j);
        let (Some(a), Some(b)) = (at(own), at(other)) else {
            return Vec::new();
        };
        // LHipYawPitch drives both hips: it is in no one leg's phase.
        if !leg || joint == Joint::LHipYawPitch {
            return Vec::new();
        }
        let c = &episode.commands;
        let swing: Vec<bool> = (0..c.steps())
            .map(|t| c.at(t, a) - c.at(t, b) > SWING_MARGIN)
            .collect();
        let stance = swing.iter().map(|s| !s).collect();
        vec![
            ("stance (its knee the straighter)".to_string(), stance),
            ("swing (its knee bent more)".to_string(), swing),
        ]
    }

    fn value_name(&self) -> String {
        if self.body {
            "walk velocity (m/s)".into()
        } else {
            "Arm Control return".into()
        }
    }

    /// The Arm Control reward (Section 7.4.1.2), when the joints are the two shoulder pitches;
    /// the walk's average forward velocity (Section 7.4.1.4) on a walk log.
    fn value(&self, _episode: &JointEpisode, trace: &Trace) -> Option<f64> {
        if self.body {
            return nao_body::velocity(trace, self.joints.len());
        }
        (self.joints == ARM_JOINTS).then(|| {
            (0..trace.steps())
                .map(|t| {
                    let e = (trace.at(t, 0) - GOAL[0]).powi(2) + (trace.at(t, 1) - GOAL[1]).powi(2);
                    1.0 / e.max(MIN_SQUARED_ERROR)
                })
                .sum()
        })
    }
}

/// Two traces of the same steps as one, `a`'s variables first.
fn side_by_side(a: &Trace, b: &Trace) -> Trace {
    Trace {
        variables: a.variables + b.variables,
        values: a
            .values
            .chunks(a.variables.max(1))
            .zip(b.values.chunks(b.variables.max(1)))
            .flat_map(|(x, y)| x.iter().chain(y).copied())
            .collect(),
    }
}

/// How exciting measurements are drawn: each joint's target jumps to a uniform value in its
/// range (shrunk by `margin` at both ends) and holds for a uniform 5 to `max_hold` cycles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Excitation {
    /// Episodes.
    pub episodes: usize,
    /// Control cycles per episode.
    pub steps: usize,
    /// The longest hold (cycles).
    pub max_hold: usize,
    /// The share of each joint's range kept clear at both ends.
    pub margin: f64,
    /// The measurement noise on every logged angle (rad, standard deviation).
    pub noise: f64,
}

impl Default for Excitation {
    fn default() -> Self {
        Excitation {
            episodes: 16,
            steps: 200,
            max_hold: 40,
            margin: 0.2,
            noise: 0.0,
        }
    }
}

/// Measurements of `joints` in `world`: the whole robot stepped with random step commands on
/// `joints` (the others holding [`STAND`]), its encoders read after every cycle with the
/// excitation's noise added; episode i from its own stream of `seed`.
pub fn excite(world: &World, joints: &[Joint], plan: &Excitation, seed: u64) -> Vec<JointEpisode> {
    let robot = Robot::new(world);
    (0..plan.episodes)
        .into_par_iter()
        .map(|i| {
            let mut rng: EnvRng = episode_rng(seed, i as u64);
            let mut robot = robot.clone();
            robot.reset(&mut rng);
            let read = |robot: &Robot, rng: &mut EnvRng| -> Vec<f64> {
                let q = robot.sensors().joint_positions;
                joints
                    .iter()
                    .map(|j| q[j.index()] + plan.noise * standard_normal(rng))
                    .collect()
            };
            let start = read(&robot, &mut rng);
            let mut targets: Vec<f64> = {
                let q = robot.sensors().joint_positions;
                joints.iter().map(|j| q[j.index()]).collect()
            };
            let mut holds = vec![0usize; joints.len()];
            let mut commands = Trace::with_capacity(joints.len(), plan.steps);
            let mut angles = Trace::with_capacity(joints.len(), plan.steps);
            for _ in 0..plan.steps {
                let mut command: [f64; NUM_JOINTS] = STAND;
                for (k, j) in joints.iter().enumerate() {
                    if holds[k] == 0 {
                        let (lo, hi) = j.limits();
                        let m = plan.margin * (hi - lo);
                        targets[k] = rng.random_range((lo + m)..(hi - m));
                        holds[k] = rng.random_range(5..=plan.max_hold.max(5));
                    }
                    holds[k] -= 1;
                    command[j.index()] = targets[k];
                }
                robot.step(&command, &mut rng);
                commands.values.extend_from_slice(&targets);
                angles.values.extend(read(&robot, &mut rng));
            }
            JointEpisode {
                start,
                commands,
                angles,
                body: None,
            }
        })
        .collect()
}

/// Which columns of a NAO log hold the joints' angles and targets.
#[derive(Debug, Clone, PartialEq)]
struct Layout {
    joints: Vec<Joint>,
    /// State components of the angles before each command, in joint order.
    angles: Vec<usize>,
    /// State components of the angles at the start (the first row).
    start: Vec<usize>,
    state_dim: usize,
    action_dim: usize,
    /// State components of the gyroscope's and the torso's pitch and roll, on a walk log
    /// (the body's variables; its forward travel is the reward).
    body: Option<[usize; 4]>,
}

impl Layout {
    /// The joints' step responses of [`super::steps_log`]: S_t = (x_t, x_{t−1}).
    fn steps(joints: Vec<Joint>) -> Layout {
        let n = joints.len();
        Layout {
            joints,
            angles: (0..n).collect(),
            start: (n..2 * n).collect(),
            state_dim: 2 * n,
            action_dim: n,
            body: None,
        }
    }

    fn for_log(log: &LogSet) -> Result<Layout> {
        let domain = log.metadata.domain.as_deref();
        match domain {
            Some("nao-arm") => Ok(Layout::steps(ARM_JOINTS.to_vec())),
            Some(JOINTS_DOMAIN) => {
                let names = log
                    .metadata
                    .all
                    .iter()
                    .find_map(|(k, v)| (k == JOINTS_KEY).then_some(v.as_str()));
                let joints = names.and_then(parse_joint_names).ok_or_else(|| {
                    Error::data(
                        Location::file(&log.files[0].path),
                        format!(
                            "a {JOINTS_DOMAIN} log names its joints in the metadata key \
                             {JOINTS_KEY}, comma-separated NAO joint names; got {}",
                            names.map_or("no such key".to_string(), |n| format!("{n:?}"))
                        ),
                    )
                })?;
                Ok(Layout::steps(joints))
            }
            Some("nao-walk-engine") => Ok(Layout {
                joints: Joint::ALL.to_vec(),
                angles: (0..NUM_JOINTS).collect(),
                start: (0..NUM_JOINTS).collect(),
                state_dim: crate::sim::walk_rollouts::STATE_DIM,
                action_dim: NUM_JOINTS,
                body: Some(std::array::from_fn(|i| 2 * NUM_JOINTS + i)),
            }),
            other => Err(Error::usage(format!(
                "ripe diagnose reads NAO joint logs (ripe.domain nao-arm, nao-joints or \
                 nao-walk-engine), this log's domain is {}",
                other.map_or("not set".to_string(), |d| format!("{d:?}"))
            ))),
        }
    }
}

struct JointPass<'a> {
    layout: &'a Layout,
    log: &'a LogSet,
}

impl Visitor for JointPass<'_> {
    type State = BTreeMap<(usize, u64), JointEpisode>;

    fn init(&self) -> Self::State {
        BTreeMap::new()
    }

    fn visit(&self, out: &mut Self::State, episodes: &Episodes<'_>) -> Result<()> {
        let l = self.layout;
        let steps = &episodes.steps;
        let here = |i: usize, column: &str| {
            Location::file(&self.log.files[steps.file].path)
                .row(episodes.first_row_of(i))
                .episode(episodes.episode_id(i))
                .column(column)
        };
        let (
            Some(ValuesRef::Vector { dim: ds, data: s }),
            Some(ValuesRef::Vector { dim: da, data: a }),
        ) = (steps.state, steps.action)
        else {
            return Err(Error::data(
                here(0, "state"),
                "NAO logs have real (vector) states and actions",
            ));
        };
        if ds != l.state_dim || da != l.action_dim {
            return Err(Error::data(
                here(0, if ds != l.state_dim { "state" } else { "action" }),
                format!(
                    "expected {} state and {} action components for this domain, got {ds} and {da}",
                    l.state_dim, l.action_dim
                ),
            ));
        }
        for (i, r) in episodes.ranges().enumerate() {
            let rows = r.len();
            if rows < 2 {
                continue;
            }
            let row = |t: usize| &s[(r.start + t) * ds..(r.start + t + 1) * ds];
            let start: Vec<f64> = l.start.iter().map(|&c| row(0)[c]).collect();
            let mut commands = Trace::with_capacity(l.joints.len(), rows - 1);
            let mut angles = Trace::with_capacity(l.joints.len(), rows - 1);
            let mut body = l
                .body
                .map(|_| Trace::with_capacity(nao_body::VARIABLES.len(), rows - 1));
            let mut forward = 0.0;
            for t in 0..rows - 1 {
                let act = &a[(r.start + t) * da..(r.start + t + 1) * da];
                commands.values.extend_from_slice(&act[..l.joints.len()]);
                angles
                    .values
                    .extend(l.angles.iter().map(|&c| row(t + 1)[c]));
                if let (Some(b), Some(columns)) = (body.as_mut(), l.body) {
                    forward += steps.reward[r.start + t];
                    b.values.extend(columns.iter().map(|&c| row(t + 1)[c]));
                    b.values.extend(
                        columns[2..]
                            .iter()
                            .map(|&c| (row(t + 1)[c] - row(t)[c]) / CYCLE),
                    );
                    b.values.push(forward);
                }
            }
            if commands
                .values
                .iter()
                .chain(&angles.values)
                .chain(body.iter().flat_map(|b| &b.values))
                .any(|x| !x.is_finite())
            {
                return Err(Error::data(
                    here(i, "state"),
                    "a joint angle, target, gyroscope or torso reading or reward is not finite",
                ));
            }
            out.insert(
                (steps.file, episodes.first_row_of(i)),
                JointEpisode {
                    start,
                    commands,
                    angles,
                    body,
                },
            );
        }
        Ok(())
    }

    fn merge(&self, into: &mut Self::State, other: Self::State) {
        into.extend(other);
    }
}

/// The joints and measured episodes of a NAO log (`nao-arm`, `nao-joints` or
/// `nao-walk-engine`), in file and row order.
///
/// # Errors
/// A usage error for another domain; a data error naming the file, row, episode and column
/// when the state or action has the wrong length or a non-finite value; the scan's errors.
pub fn read_log(log: &LogSet) -> Result<(NaoJoints, Vec<JointEpisode>)> {
    let layout = Layout::for_log(log)?;
    let options = ScanOptions::new(Needs {
        state: true,
        action: true,
        terminal: true,
        ..Needs::default()
    });
    let (episodes, _) = scan(
        log,
        &options,
        &JointPass {
            layout: &layout,
            log,
        },
    )?;
    let joints = if layout.body.is_some() {
        NaoJoints::walk()
    } else {
        NaoJoints::new(layout.joints.clone())
    };
    Ok((joints, episodes.into_values().collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaying_in_the_measured_world_is_exact() {
        let world = World::bundled("real").unwrap();
        let plan = Excitation {
            episodes: 2,
            steps: 60,
            ..Excitation::default()
        };
        let eps = excite(&world, &ARM_JOINTS, &plan, 4);
        let sim = NaoJoints::new(ARM_JOINTS.to_vec());
        for mode in [Mode::OneStep, Mode::OpenLoop] {
            let r = super::super::replay::residuals(&sim, &world, &eps, mode);
            assert!(super::super::replay::rms(&r, &[0, 1]) < 1e-12, "{mode:?}");
        }
        let other = World::bundled("sim").unwrap();
        let r = super::super::replay::residuals(&sim, &other, &eps, Mode::OpenLoop);
        assert!(super::super::replay::rms(&r, &[0, 1]) > 1e-3);
    }

    #[test]
    fn a_legs_joints_swing_while_its_knee_is_the_more_bent() {
        use Joint::{LAnklePitch, LKneePitch, LShoulderPitch, RKneePitch};
        let sim = NaoJoints::new(vec![LKneePitch, RKneePitch, LAnklePitch, LShoulderPitch]);
        // Four steps: the left knee bent more, then level, then the right one bent more.
        let rows = [[0.6, 0.2], [0.3, 0.28], [0.2, 0.6], [0.2, 0.6]];
        let commands = Trace {
            variables: 4,
            values: rows.iter().flat_map(|k| [k[0], k[1], 0.0, 0.0]).collect(),
        };
        let episode = JointEpisode {
            start: vec![0.0; 4],
            angles: commands.clone(),
            commands,
            body: None,
        };
        let phases = sim.phases(&episode, 2);
        assert_eq!(phases.len(), 2);
        assert!(phases[0].0.starts_with("stance") && phases[1].0.starts_with("swing"));
        assert_eq!(phases[1].1, vec![true, false, false, false]);
        assert_eq!(phases[0].1, vec![false, true, true, true]);
        assert_eq!(sim.phases(&episode, 1)[1].1, vec![false, false, true, true]);
        assert!(
            sim.phases(&episode, 3).is_empty(),
            "an arm joint has no stance"
        );
        let arm = NaoJoints::new(vec![LAnklePitch]);
        assert!(arm.phases(&episode, 0).is_empty(), "no knees, no phases");
    }

    #[test]
    fn candidates_at_their_current_values_change_nothing() {
        let world = World::bundled("real").unwrap();
        let sim = NaoJoints::new(vec![Joint::LAnklePitch]);
        for c in sim.library(&world) {
            assert_eq!(sim.apply(&world, &c, &c.current()), world, "{}", c.label());
        }
        let c = &sim.library(&world)[0];
        let w = sim.apply(&world, c, &[5.0]);
        assert_eq!(w.joint(Joint::LAnklePitch).delay_steps, 5);
    }
}
