//! `ripe generate nao-arm-steps`: exciting measurements of the two shoulder pitches
//! ([`excite`]: random step commands, encoders read with noise) written as a `nao-arm` log, the
//! input `ripe diagnose` reads. Policy rollouts are poor excitation (smooth, small commands
//! that leave delays and rate limits confounded); steps of every size in both directions are
//! what tells the effects apart.
//!
//! # Rows
//! Row t of an episode: S_t = (LShoulderPitch_t, RShoulderPitch_t, LShoulderPitch_{t−1},
//! RShoulderPitch_{t−1}) as read (x_{−1} = x_0, the arm at rest), A_t the two targets, R_t the
//! Arm Control reward 1/max(‖x_{t+1} − p*‖², 10⁻⁴) of the reading that followed (Section
//! 7.4.1.2). An episode of T commands has T rows, so its last command's outcome is only in
//! R_{T−1}: the diagnosis replays T − 1 transitions. Nothing is terminal: the excitation
//! ignores the task's end at 45°.

use std::path::Path;

use super::nao::{Excitation, JointEpisode, excite};
use crate::domains::env::Environment;
use crate::error::{Error, Result};
use crate::io::write::LogWriter;
use crate::io::{Steps, Values};
use crate::sim::nao_arm::{ARM_JOINTS, GOAL, MIN_SQUARED_ERROR, NaoArm};
use crate::sim::world::World;

/// Writes `plan.episodes` exciting arm episodes measured in `world` (episode i from its own
/// stream of `seed`) to `dest` as a `nao-arm` log; returns the rows written.
///
/// # Errors
/// A usage error for zero episodes, fewer than two steps or a negative noise; an I/O error when writing fails
/// (nothing is left half-written).
pub fn write_arm_steps_log(
    world: &World,
    plan: &Excitation,
    seed: u64,
    dest: &Path,
) -> Result<u64> {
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
    let info = NaoArm::new(world).info();
    let extra = [
        ("ripe.world".to_string(), world.name.clone()),
        ("ripe.nao.world".to_string(), world.to_json()?),
        ("ripe.seed".to_string(), seed.to_string()),
        (
            "ripe.excitation".to_string(),
            format!(
                "random step commands on both shoulder pitches: targets uniform in each joint's \
                 range less {} of it at both ends, held 5 to {} cycles; encoder noise {} rad",
                plan.margin, plan.max_hold, plan.noise
            ),
        ),
    ];
    let mut log = LogWriter::new(dest, &info, plan.steps, &extra);
    let episodes = excite(world, &ARM_JOINTS, plan, seed);
    for (i, e) in episodes.iter().enumerate() {
        log.write(&rows(i as i64, e))?;
    }
    log.finish()?;
    Ok((plan.episodes * plan.steps) as u64)
}

/// One episode's rows (module docs).
fn rows(id: i64, e: &JointEpisode) -> Steps {
    let steps = e.commands.steps();
    let reading = |t: usize| -> [f64; 2] {
        if t == 0 {
            [e.start[0], e.start[1]]
        } else {
            [e.angles.at(t - 1, 0), e.angles.at(t - 1, 1)]
        }
    };
    let mut state = Vec::with_capacity(4 * steps);
    for t in 0..steps {
        let (now, before) = (reading(t), reading(t.saturating_sub(1)));
        state.extend_from_slice(&[now[0], now[1], before[0], before[1]]);
    }
    let reward = (0..steps)
        .map(|t| {
            let x = reading(t + 1);
            let err = (x[0] - GOAL[0]).powi(2) + (x[1] - GOAL[1]).powi(2);
            1.0 / err.max(MIN_SQUARED_ERROR)
        })
        .collect();
    Steps {
        file: 0,
        first_row: 0,
        episode: vec![id; steps],
        step: (0..steps as i64).collect(),
        reward,
        state: Some(Values::Vector {
            dim: 4,
            data: state,
        }),
        action: Some(Values::Vector {
            dim: 2,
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

    #[test]
    fn the_log_reads_back_as_the_measured_episodes() {
        let world = World::bundled("real").unwrap();
        let plan = Excitation {
            episodes: 3,
            steps: 40,
            noise: 1e-4,
            ..Excitation::default()
        };
        let dir = std::env::temp_dir().join(format!("ripe_arm_log_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("arm.parquet");
        assert_eq!(write_arm_steps_log(&world, &plan, 7, &path).unwrap(), 120);
        let needs = Needs {
            state: true,
            action: true,
            terminal: true,
            ..Needs::default()
        };
        let log = LogSet::open(&[path], ColumnMap::default(), needs).unwrap();
        let (joints, read) = read_log(&log).unwrap();
        assert_eq!(joints.joints, ARM_JOINTS);
        let measured = excite(&world, &ARM_JOINTS, &plan, 7);
        assert_eq!(read.len(), 3);
        for (r, m) in read.iter().zip(&measured) {
            assert_eq!(r.start, m.start);
            // T rows give T − 1 transitions: every command but the last, and what followed.
            assert_eq!(r.commands.values, m.commands.values[..2 * 39]);
            assert_eq!(r.angles.values, m.angles.values[..2 * 39]);
        }
        std::fs::remove_dir_all(&dir).unwrap();
        let bad = Excitation { steps: 1, ..plan };
        assert!(
            write_arm_steps_log(&world, &bad, 7, Path::new("x.parquet"))
                .unwrap_err()
                .is_usage()
        );
    }
}
