//! `ripe generate nao-walk`: rollouts of the walk engine in one world written as a ripe log,
//! with the names of the state and action components and every episode's velocity and fall in
//! the metadata.
//!
//! One row per 10 ms control cycle t: the state S_t is what the robot senses before the
//! command (15 joint positions, 15 joint velocities, the gyroscope's pitch and roll rates, the
//! torso's pitch and roll: 34 numbers), the action A_t is the 15 joint targets the engine sends,
//! and R_t = x_{t+1} − x_t is the pelvis' forward travel over the cycle, so an episode's return
//! is its distance. The walk engine is deterministic given the sensors, so the log has no
//! `behavior_prob` column. `terminal` marks the cycle that ends an episode by a fall or by
//! reaching the goal distance; an episode cut at the time limit (the horizon L) is not
//! terminal.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::joints::{Joint, NUM_JOINTS};
use super::nao_walk_engine::{GOAL_DISTANCE, NaoWalkEngine, Outcome};
use super::walk_params::WalkParams;
use super::world::World;
use crate::domains::sample::episode_rng;
use crate::error::{Error, Result};
use crate::io::metadata;
use crate::io::write::{ParquetSink, WriteOptions, steps_to_batch, trajectory_schema};
use crate::io::{Steps, Values};

/// The log's domain name.
pub const DOMAIN: &str = "nao-walk-engine";

/// Metadata key of the state components' names (a JSON array).
pub const STATE_NAMES: &str = "ripe.state_names";
/// Metadata key of the action components' names (a JSON array).
pub const ACTION_NAMES: &str = "ripe.action_names";
/// Metadata key of the episodes' outcomes (a JSON array of [`EpisodeRecord`]).
pub const EPISODES: &str = "ripe.nao.episodes";

/// Length of the logged state vector.
pub const STATE_DIM: usize = 2 * NUM_JOINTS + 4;

/// Episodes simulated per parallel chunk (each chunk is written before the next is run).
const CHUNK_EPISODES: usize = 64;

/// The names of the state components, in the log's order: `JOINT.position` × 15,
/// `JOINT.velocity` × 15, `gyro.pitch_rate`, `gyro.roll_rate`, `torso.pitch`, `torso.roll`.
pub fn state_names() -> Vec<String> {
    let joints = |suffix: &str| Joint::ALL.map(|j| format!("{}.{suffix}", j.name()));
    let mut names: Vec<String> = joints("position").into();
    names.extend(joints("velocity"));
    names.extend(
        [
            "gyro.pitch_rate",
            "gyro.roll_rate",
            "torso.pitch",
            "torso.roll",
        ]
        .map(String::from),
    );
    names
}

/// The names of the action components: `JOINT.command` × 15.
pub fn action_names() -> Vec<String> {
    Joint::ALL.map(|j| format!("{}.command", j.name())).into()
}

/// One episode's outcome as the metadata records it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// The episode id.
    pub episode: u64,
    /// v: its average forward velocity (m/s).
    pub velocity: f64,
    /// Whether the robot fell.
    pub fell: bool,
    /// Its forward travel (m).
    pub distance: f64,
    /// Its length (s).
    pub time: f64,
}

/// What `ripe generate nao-walk` wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WalkLogSummary {
    /// The log.
    pub log: PathBuf,
    /// Steps written.
    pub steps: u64,
    /// Every episode's outcome.
    pub episodes: Vec<EpisodeRecord>,
    /// The mean of v over the episodes (m/s).
    pub mean_velocity: f64,
    /// Episodes in which the robot fell.
    pub falls: u64,
}

/// Runs `episodes` episodes of the walk engine with `params` in `world` from `seed` (one RNG
/// stream per episode) and writes them to `out` as a ripe log. Each episode ends at
/// `time_limit` seconds at most ([`super::nao_walk_engine::SIM_TIME_LIMIT`] in the
/// simulator, [`super::nao_walk_engine::REAL_TIME_LIMIT`] on the robot).
///
/// The episodes run twice: once for their outcomes, which go into the metadata the file opens
/// with, then again, chunk by chunk, for their rows. Each episode's stream makes both runs the
/// same, whatever the thread count.
///
/// # Errors
/// A usage error for zero episodes or a time limit that is not positive; an I/O error when
/// writing fails (nothing is left half-written).
pub fn generate_walk_log(
    world: &World,
    params: &WalkParams,
    episodes: u64,
    seed: u64,
    time_limit: f64,
    write: &WriteOptions,
    out: &Path,
) -> Result<WalkLogSummary> {
    if episodes == 0 {
        return Err(Error::usage("--episodes must be at least 1"));
    }
    if !(time_limit.is_finite() && time_limit > 0.0) {
        return Err(Error::usage(format!(
            "--time-limit must be a positive number of seconds, got {time_limit}"
        )));
    }
    let task = NaoWalkEngine::new(world, time_limit);
    let records: Vec<EpisodeRecord> = (0..episodes)
        .into_par_iter()
        .map(|e| {
            let o = task.run(params, &mut episode_rng(seed, e), |_, _| {});
            EpisodeRecord {
                episode: e,
                velocity: o.velocity,
                fell: o.fell,
                distance: o.distance,
                time: o.time,
            }
        })
        .collect();
    let mut write = write.clone();
    write
        .metadata
        .extend(log_metadata(&task, world, params, seed, &records)?);
    let mut sink: Option<ParquetSink> = None;
    let mut steps = 0u64;
    let ids: Vec<u64> = (0..episodes).collect();
    for chunk in ids.chunks(CHUNK_EPISODES) {
        let parts: Vec<(Steps, Outcome)> = chunk
            .par_iter()
            .map(|&e| rollout(&task, params, seed, e))
            .collect();
        for (part, outcome) in parts {
            let e = part.episode.first().copied().unwrap_or(0) as usize;
            if (outcome.velocity, outcome.fell) != (records[e].velocity, records[e].fell) {
                return Err(Error::Internal(format!(
                    "episode {e} of the walk log did not replay the same"
                )));
            }
            steps += part.len() as u64;
            if sink.is_none() {
                sink = Some(ParquetSink::create(
                    out,
                    Arc::new(trajectory_schema(&part)),
                    &write,
                )?);
            }
            if let Some(s) = sink.as_mut() {
                s.write(&steps_to_batch(part)?)?;
            }
        }
    }
    sink.ok_or_else(|| Error::Internal("no episodes were run".into()))?
        .finish()?;
    let falls = records.iter().filter(|r| r.fell).count() as u64;
    let mean_velocity = records.iter().map(|r| r.velocity).sum::<f64>() / records.len() as f64;
    Ok(WalkLogSummary {
        log: out.to_path_buf(),
        steps,
        episodes: records,
        mean_velocity,
        falls,
    })
}

/// A walk log's policy and episodes as its metadata records them, to run them again in another
/// world: the closed-loop v(π, world) − v(π, real) of the policy that wrote the log.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggedWalk {
    /// θ of the walk engine.
    pub params: WalkParams,
    /// The seed the episodes were drawn from (one stream per episode).
    pub seed: u64,
    /// The episodes logged.
    pub episodes: u64,
    /// The episodes' time limit (s): the log's horizon of control cycles.
    pub time_limit: f64,
    /// The mean velocity v of the logged episodes (m/s).
    pub velocity: f64,
}

impl LoggedWalk {
    /// The walk of a log `ripe generate nao-walk` wrote, from its metadata pairs; `None` when
    /// a key is missing or does not parse (a walk log from elsewhere).
    pub fn from_metadata(pairs: &[(String, String)]) -> Option<LoggedWalk> {
        let get = |key: &str| {
            pairs
                .iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v.as_str())
        };
        let theta: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(get("ripe.nao.theta")?).ok()?;
        let vector: Option<Vec<f64>> = WalkParams::keys()
            .iter()
            .map(|k| theta.get(*k)?.as_f64())
            .collect();
        let records: Vec<EpisodeRecord> = serde_json::from_str(get(EPISODES)?).ok()?;
        let velocities: Vec<f64> = records.iter().map(|r| r.velocity).collect();
        if velocities.is_empty() {
            return None;
        }
        let horizon: f64 = get(metadata::HORIZON)?.parse().ok()?;
        Some(LoggedWalk {
            params: WalkParams::from_vector(&vector?).ok()?,
            seed: get("ripe.seed")?.parse().ok()?,
            episodes: velocities.len() as u64,
            time_limit: horizon * super::walk_engine::CYCLE,
            velocity: velocities.iter().sum::<f64>() / velocities.len() as f64,
        })
    }

    /// The mean velocity of the same episodes (the same streams) run in `world`.
    pub fn velocity_in(&self, world: &World) -> f64 {
        let task = NaoWalkEngine::new(world, self.time_limit);
        let velocities: Vec<f64> = (0..self.episodes)
            .into_par_iter()
            .map(|e| {
                task.run(&self.params, &mut episode_rng(self.seed, e), |_, _| {})
                    .velocity
            })
            .collect();
        velocities.iter().sum::<f64>() / velocities.len().max(1) as f64
    }
}

/// One episode as log rows.
fn rollout(task: &NaoWalkEngine, params: &WalkParams, seed: u64, episode: u64) -> (Steps, Outcome) {
    let mut state = Vec::with_capacity(task.max_cycles() * STATE_DIM);
    let mut action = Vec::with_capacity(task.max_cycles() * NUM_JOINTS);
    let mut pelvis = Vec::with_capacity(task.max_cycles() + 1);
    let mut rng = episode_rng(seed, episode);
    let outcome = task.run(params, &mut rng, |s, command| {
        state.extend_from_slice(&s.joint_positions);
        state.extend_from_slice(&s.joint_velocities);
        state.extend_from_slice(&s.gyro);
        state.extend_from_slice(&[s.torso_pitch, s.torso_roll]);
        action.extend_from_slice(command);
        pelvis.push(s.pelvis[0]);
    });
    let n = pelvis.len();
    pelvis.push(pelvis.first().copied().unwrap_or(0.0) + outcome.distance);
    let reward = pelvis.windows(2).map(|w| w[1] - w[0]).collect();
    let ended = outcome.fell || outcome.distance >= GOAL_DISTANCE;
    let mut terminal = vec![false; n];
    if let Some(last) = terminal.last_mut() {
        *last = ended;
    }
    let steps = Steps {
        file: 0,
        first_row: 0,
        episode: vec![episode as i64; n],
        step: (0..n as i64).collect(),
        reward,
        state: Some(Values::Vector {
            dim: STATE_DIM,
            data: state,
        }),
        action: Some(Values::Vector {
            dim: NUM_JOINTS,
            data: action,
        }),
        behavior_prob: None,
        eval_prob: None,
        terminal: Some(terminal),
    };
    (steps, outcome)
}

/// The log's metadata: γ, L, domain, world, θ, component names, outcomes and provenance.
fn log_metadata(
    task: &NaoWalkEngine,
    world: &World,
    params: &WalkParams,
    seed: u64,
    records: &[EpisodeRecord],
) -> Result<Vec<(String, String)>> {
    let encode = |value: serde_json::Result<String>| {
        value.map_err(|e| Error::Internal(format!("cannot encode the log's metadata: {e}")))
    };
    let theta: serde_json::Map<String, serde_json::Value> = WalkParams::keys()
        .iter()
        .zip(params.to_vector())
        .map(|(k, v)| (k.to_string(), v.into()))
        .collect();
    Ok(vec![
        (metadata::GAMMA.into(), "1".into()),
        (metadata::HORIZON.into(), task.max_cycles().to_string()),
        (metadata::DOMAIN.into(), DOMAIN.into()),
        ("ripe.world".into(), world.name.clone()),
        ("ripe.nao.world".into(), world.to_json()?),
        (
            "ripe.nao.theta".into(),
            encode(serde_json::to_string(&theta))?,
        ),
        (
            STATE_NAMES.into(),
            encode(serde_json::to_string(&state_names()))?,
        ),
        (
            ACTION_NAMES.into(),
            encode(serde_json::to_string(&action_names()))?,
        ),
        (EPISODES.into(), encode(serde_json::to_string(records))?),
        ("ripe.seed".into(), seed.to_string()),
        ("ripe.episodes".into(), records.len().to_string()),
        ("ripe.version".into(), env!("CARGO_PKG_VERSION").into()),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{ColumnMap, LogSet, Needs, ScanOptions};
    use arrow_schema::DataType;

    fn write_log(threads: usize, path: &Path) -> WalkLogSummary {
        let world = World::bundled("sim").unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            generate_walk_log(
                &world,
                &WalkParams::default(),
                3,
                11,
                crate::sim::nao_walk_engine::SIM_TIME_LIMIT,
                &WriteOptions::default(),
                path,
            )
        })
        .unwrap()
    }

    #[test]
    fn a_time_limit_ends_every_episode_and_is_logged() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("walk.parquet");
        let real = World::bundled("real").unwrap();
        let write = WriteOptions::default();
        let params = WalkParams::default();
        let s = generate_walk_log(&real, &params, 2, 3, 1.5, &write, &path).unwrap();
        assert_eq!(s.steps, 300);
        for e in &s.episodes {
            assert!((e.time - 1.5).abs() < 1e-9, "{e:?}");
        }
        let log = LogSet::open(&[&path], ColumnMap::new(), Needs::default()).unwrap();
        assert_eq!(log.files[0].metadata.horizon, Some(150));
        let walk = LoggedWalk::from_metadata(&log.metadata.all).unwrap();
        assert!((walk.time_limit - 1.5).abs() < 1e-12);
        assert!((walk.velocity_in(&real) - s.mean_velocity).abs() < 1e-15);
        for bad in [0.0, -1.0, f64::NAN] {
            let err = generate_walk_log(&real, &params, 2, 3, bad, &write, &path);
            assert!(err.unwrap_err().is_usage(), "{bad}");
        }
    }

    /// A log written on 2 threads into a fresh folder (kept while the first value lives),
    /// what was written, and the log opened.
    fn written() -> (tempfile::TempDir, WalkLogSummary, LogSet) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("walk.parquet");
        let summary = write_log(2, &path);
        let log = LogSet::open(&[&path], ColumnMap::new(), Needs::default()).unwrap();
        (dir, summary, log)
    }

    #[test]
    fn a_logged_walk_runs_again_to_its_logged_velocity() {
        let (_dir, summary, log) = written();
        let walk = LoggedWalk::from_metadata(&log.metadata.all).unwrap();
        assert_eq!((walk.seed, walk.episodes), (11, 3));
        assert_eq!(walk.params, WalkParams::default());
        assert!((walk.time_limit - 7.5).abs() < 1e-9);
        assert!((walk.velocity - summary.mean_velocity).abs() < 1e-15);
        // The same streams in the same world walk the same; a slipperier ground slows them.
        let sim = World::bundled("sim").unwrap();
        assert!((walk.velocity_in(&sim) - summary.mean_velocity).abs() < 1e-15);
        let mut slippery = sim.clone();
        slippery.ground.friction = 0.6;
        assert!(walk.velocity_in(&slippery) < walk.velocity - 1e-3);
        assert_eq!(LoggedWalk::from_metadata(&[]), None);
    }

    #[test]
    fn names_match_the_vectors() {
        let s = state_names();
        assert_eq!(s.len(), STATE_DIM);
        assert_eq!(s[0], "LHipYawPitch.position");
        assert_eq!(s[NUM_JOINTS], "LHipYawPitch.velocity");
        assert_eq!(s[STATE_DIM - 1], "torso.roll");
        assert_eq!(action_names()[14], "RShoulderRoll.command");
    }

    #[test]
    fn the_log_holds_fixed_size_vectors_names_and_outcomes() {
        let (_dir, summary, log) = written();
        let file = &log.files[0];
        assert_eq!(file.rows, summary.steps);
        let field = |name: &str| {
            file.arrow_schema
                .field_with_name(name)
                .unwrap()
                .data_type()
                .clone()
        };
        assert!(matches!(field("state"), DataType::FixedSizeList(_, 34)));
        assert!(matches!(field("action"), DataType::FixedSizeList(_, 15)));
        let meta = |key: &str| {
            file.metadata
                .all
                .iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v.clone())
                .unwrap()
        };
        let names: Vec<String> = serde_json::from_str(&meta(STATE_NAMES)).unwrap();
        assert_eq!(names, state_names());
        let episodes: serde_json::Value = serde_json::from_str(&meta(EPISODES)).unwrap();
        assert_eq!(episodes.as_array().unwrap().len(), 3);
        assert_eq!(episodes[1]["fell"], summary.episodes[1].fell);
        assert_eq!(file.metadata.horizon, Some(750));
        assert_eq!(file.metadata.domain.as_deref(), Some(DOMAIN));
        // Rewards are the pelvis' travel: each episode's return is its distance.
        let mut returns = [0.0; 3];
        crate::io::for_each_batch(&log, &ScanOptions::new(Needs::default()), |_, steps, _| {
            for (e, r) in steps.episode.iter().zip(&steps.reward) {
                returns[*e as usize] += r;
            }
            Ok(())
        })
        .unwrap();
        for (g, e) in returns.iter().zip(&summary.episodes) {
            assert!((g - e.distance).abs() < 1e-9, "{g} vs {e:?}");
        }
    }

    #[test]
    fn the_same_seed_writes_the_same_bytes_on_one_and_two_threads() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.parquet"), dir.path().join("b.parquet"));
        assert_eq!(write_log(1, &a), {
            let mut s = write_log(2, &b);
            s.log = a.clone();
            s
        });
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    }
}
