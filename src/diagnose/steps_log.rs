//! `ripe generate nao-arm-steps` and `nao-joint-steps`: exciting measurements of NAO joints
//! ([`excite`]: random step commands, encoders read with noise) written as a log that
//! `ripe diagnose` reads. Policy rollouts are poor excitation (smooth, small commands that
//! leave delays and rate limits confounded, and a walk moves a leg's joints together); steps
//! of every size in both directions, on each joint independently, are what tell the effects
//! apart. The joints' actuators do not feel the body, so these are the measurements of a
//! robot hung in a harness, its legs free.
//!
//! # Rows
//! For joints x = (x¹ … x^J), row t of an episode is S_t = (x_t, x_{t−1}) as read (x_{−1} =
//! x_0, the joints at rest) and A_t the J targets. An episode of T commands has T rows, so its
//! last command's outcome is only in the next reading, which no row holds: the diagnosis
//! replays T − 1 transitions. Nothing is terminal: the excitation ignores the tasks' ends.
//! - `nao-arm` logs (the two shoulder pitches): R_t is the Arm Control reward
//!   1/max(‖x_{t+1} − p*‖², 10⁻⁴) of the reading that followed (Section 7.4.1.2).
//! - `nao-joints` logs (any joints, named in order by the metadata key
//!   [`JOINTS_KEY`]): R_t = 0.

use std::path::Path;

use super::nao::{Excitation, JointEpisode, excite};
use crate::domains::env::{EnvInfo, Environment, Space};
use crate::error::{Error, Result};
use crate::io::write::LogWriter;
use crate::io::{Steps, Values};
use crate::sim::joints::Joint;
use crate::sim::nao_arm::{ARM_JOINTS, GOAL, MIN_SQUARED_ERROR, NaoArm};
use crate::sim::world::World;

/// The metadata key of a `nao-joints` log that names its joints, comma-separated, in the
/// order of the state's and the action's components.
pub const JOINTS_KEY: &str = "ripe.nao.joints";

/// The domain name of a log of any joints' step responses.
pub const JOINTS_DOMAIN: &str = "nao-joints";

/// Writes `plan.episodes` exciting episodes of the two shoulder pitches measured in `world`
/// (episode i from its own stream of `seed`) to `dest` as a `nao-arm` log; returns the rows
/// written.
///
/// # Errors
/// As [`write_joint_steps_log`].
pub fn write_arm_steps_log(
    world: &World,
    plan: &Excitation,
    seed: u64,
    dest: &Path,
) -> Result<u64> {
    let info = NaoArm::new(world).info();
    let reward = |x: &[f64]| {
        let err = (x[0] - GOAL[0]).powi(2) + (x[1] - GOAL[1]).powi(2);
        1.0 / err.max(MIN_SQUARED_ERROR)
    };
    write_steps_log(world, &ARM_JOINTS, info, reward, plan, seed, dest)
}

/// Writes `plan.episodes` exciting episodes of `joints` measured in `world` (the other
/// joints holding the standing pose; episode i from its own stream of `seed`) to `dest` as a
/// `nao-joints` log; returns the rows written.
///
/// # Errors
/// A usage error for no joints, a joint named twice, zero episodes, fewer than two steps or
/// a negative noise; an I/O error when writing fails (nothing is left half-written).
pub fn write_joint_steps_log(
    world: &World,
    joints: &[Joint],
    plan: &Excitation,
    seed: u64,
    dest: &Path,
) -> Result<u64> {
    let info = EnvInfo {
        name: JOINTS_DOMAIN.into(),
        observation: Space::unbounded(2 * joints.len()),
        action: Space::Box {
            low: joints.iter().map(|j| j.limits().0).collect(),
            high: joints.iter().map(|j| j.limits().1).collect(),
        },
        horizon: plan.steps,
        gamma: 1.0,
        constants: vec![
            ("world".into(), world.name.clone()),
            ("joints".into(), joint_names(joints)),
            (
                "observation".into(),
                "(every joint's angle now, then every joint's angle a cycle before), rad".into(),
            ),
            ("action".into(), "every joint's target, rad".into()),
            ("reward".into(), "0".into()),
        ],
    };
    write_steps_log(world, joints, info, |_| 0.0, plan, seed, dest)
}

/// The joints' names as [`JOINTS_KEY`] holds them.
pub fn joint_names(joints: &[Joint]) -> String {
    joints
        .iter()
        .map(|j| j.name())
        .collect::<Vec<_>>()
        .join(",")
}

/// The joints [`JOINTS_KEY`]'s value `names` lists, `None` for an empty list or an unknown
/// name.
pub fn parse_joint_names(names: &str) -> Option<Vec<Joint>> {
    let joints: Option<Vec<Joint>> = names
        .split(',')
        .map(|n| Joint::from_name(n.trim()))
        .collect();
    joints.filter(|j| !j.is_empty())
}

/// Writes the log of either kind: `reward` maps the reading after each command to R_t.
fn write_steps_log(
    world: &World,
    joints: &[Joint],
    info: EnvInfo,
    reward: impl Fn(&[f64]) -> f64,
    plan: &Excitation,
    seed: u64,
    dest: &Path,
) -> Result<u64> {
    if joints.is_empty() || (1..joints.len()).any(|i| joints[..i].contains(&joints[i])) {
        return Err(Error::usage(format!(
            "an excitation log needs distinct joints, got [{}]",
            joint_names(joints)
        )));
    }
    if plan.episodes == 0 || plan.steps < 2 {
        return Err(Error::usage(format!(
            "an excitation log needs at least one episode of two steps, got {} of {}",
            plan.episodes, plan.steps
        )));
    }
    if !(plan.noise.is_finite() && plan.noise >= 0.0) {
        return Err(Error::usage(format!(
            "the encoders' noise must be a standard deviation of at least 0, got {}",
            plan.noise
        )));
    }
    let extra = [
        ("ripe.world".to_string(), world.name.clone()),
        ("ripe.nao.world".to_string(), world.to_json()?),
        (JOINTS_KEY.to_string(), joint_names(joints)),
        ("ripe.seed".to_string(), seed.to_string()),
        (
            "ripe.excitation".to_string(),
            format!(
                "random step commands on {}: targets uniform in each joint's range less {} of \
                 it at both ends, held 5 to {} cycles; encoder noise {} rad",
                joint_names(joints),
                plan.margin,
                plan.max_hold,
                plan.noise
            ),
        ),
    ];
    let mut log = LogWriter::new(dest, &info, plan.steps, &extra);
    let episodes = excite(world, joints, plan, seed);
    for (i, e) in episodes.iter().enumerate() {
        log.write(&rows(i as i64, e, &reward))?;
    }
    log.finish()?;
    Ok((plan.episodes * plan.steps) as u64)
}

/// One episode's rows (module docs).
fn rows(id: i64, e: &JointEpisode, reward: &impl Fn(&[f64]) -> f64) -> Steps {
    let steps = e.commands.steps();
    let joints = e.start.len();
    let reading = |t: usize| -> &[f64] {
        if t == 0 {
            &e.start
        } else {
            &e.angles.values[(t - 1) * joints..t * joints]
        }
    };
    let mut state = Vec::with_capacity(2 * joints * steps);
    for t in 0..steps {
        state.extend_from_slice(reading(t));
        state.extend_from_slice(reading(t.saturating_sub(1)));
    }
    Steps {
        file: 0,
        first_row: 0,
        episode: vec![id; steps],
        step: (0..steps as i64).collect(),
        reward: (0..steps).map(|t| reward(reading(t + 1))).collect(),
        state: Some(Values::Vector {
            dim: 2 * joints,
            data: state,
        }),
        action: Some(Values::Vector {
            dim: joints,
            data: e.commands.values.clone(),
        }),
        behavior_prob: None,
        eval_prob: None,
        terminal: Some(vec![false; steps]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::nao::read_log;
    use crate::io::{ColumnMap, LogSet, Needs};

    /// Writes a log of either kind, reads it back and compares it with the measurements.
    fn reads_back(joints: &[Joint], write: impl Fn(&World, &Excitation, &Path) -> Result<u64>) {
        let world = World::bundled("real").unwrap();
        let plan = Excitation {
            episodes: 3,
            steps: 40,
            noise: 1e-4,
            ..Excitation::default()
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("steps.parquet");
        assert_eq!(write(&world, &plan, &path).unwrap(), 120);
        let needs = Needs {
            state: true,
            action: true,
            terminal: true,
            ..Needs::default()
        };
        let log = LogSet::open(&[path], ColumnMap::default(), needs).unwrap();
        let (read_joints, read) = read_log(&log).unwrap();
        assert_eq!(read_joints.joints, joints);
        let measured = excite(&world, joints, &plan, 7);
        assert_eq!(read.len(), 3);
        let n = joints.len();
        for (r, m) in read.iter().zip(&measured) {
            assert_eq!(r.start, m.start);
            // T rows give T − 1 transitions: every command but the last, and what followed.
            assert_eq!(r.commands.values, m.commands.values[..n * 39]);
            assert_eq!(r.angles.values, m.angles.values[..n * 39]);
        }
        let bad = Excitation { steps: 1, ..plan };
        assert!(
            write(&world, &bad, Path::new("x.parquet"))
                .unwrap_err()
                .is_usage()
        );
    }

    #[test]
    fn an_arm_log_reads_back_as_the_measured_episodes() {
        reads_back(&ARM_JOINTS, |w, p, dest| write_arm_steps_log(w, p, 7, dest));
    }

    #[test]
    fn a_joints_log_reads_back_as_the_measured_episodes_of_its_joints() {
        let joints = [Joint::RKneePitch, Joint::LHipRoll, Joint::LShoulderRoll];
        reads_back(&joints, |w, p, dest| {
            write_joint_steps_log(w, &joints, p, 7, dest)
        });
        let world = World::bundled("sim").unwrap();
        let twice = [Joint::LHipRoll, Joint::RKneePitch, Joint::LHipRoll];
        let plan = Excitation::default();
        for bad in [&twice[..], &[]] {
            let e = write_joint_steps_log(&world, bad, &plan, 7, Path::new("x.parquet"));
            assert!(e.unwrap_err().is_usage());
        }
    }

    #[test]
    fn joint_names_round_trip_and_unknown_names_are_refused() {
        let joints = [Joint::LAnklePitch, Joint::RShoulderRoll];
        assert_eq!(joint_names(&joints), "LAnklePitch,RShoulderRoll");
        assert_eq!(
            parse_joint_names("LAnklePitch, RShoulderRoll").unwrap(),
            joints
        );
        assert_eq!(parse_joint_names("LAnklePitch,Elbow"), None);
        assert_eq!(parse_joint_names(""), None);
    }
}
