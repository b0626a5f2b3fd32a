//! `ripe generate` as a library call: a log from a domain, the behavior and evaluation policies
//! beside it as policy files, and the exact v(π_e) in the log's metadata.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Serialize;

use super::env::exact_value;
use super::gridworld::{self, Gridworld};
use super::sample::{SampleOptions, sample};
use crate::error::{Error, Result};
use crate::io::metadata;
use crate::io::write::{ParquetSink, WriteOptions, steps_to_batch, trajectory_schema};
use crate::policies::Policy;
use crate::policy::PolicySpec;

/// Options of `ripe generate gridworld`.
#[derive(Debug, Clone, PartialEq)]
pub struct GridworldOptions {
    /// Episodes m.
    pub episodes: u64,
    /// Probability that a move slips sideways.
    pub slip: f64,
    /// The seed.
    pub seed: u64,
    /// θ of π_e on the moves toward the goal.
    pub eval_strength: f64,
    /// θ of π_b on the moves toward the goal.
    pub behavior_strength: f64,
    /// Whether to write the `eval_prob` column.
    pub eval_prob_column: bool,
    /// Parquet settings (metadata is added).
    pub write: WriteOptions,
}

impl Default for GridworldOptions {
    fn default() -> Self {
        GridworldOptions {
            episodes: 1000,
            slip: 0.0,
            seed: 0,
            eval_strength: 1.0,
            behavior_strength: 0.5,
            eval_prob_column: true,
            write: WriteOptions::default(),
        }
    }
}

/// What `ripe generate` wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GenerateSummary {
    /// The log.
    pub log: PathBuf,
    /// π_b's policy file.
    pub behavior_policy: PathBuf,
    /// π_e's policy file.
    pub eval_policy: PathBuf,
    /// Episodes written.
    pub episodes: u64,
    /// Steps written.
    pub steps: u64,
    /// The exact v(π_e).
    pub true_value: f64,
    /// The exact v(π_b).
    pub behavior_value: f64,
}

/// The policy files written beside `log`: `NAME.behavior_policy.json`, `NAME.eval_policy.json`.
pub fn policy_paths(log: &Path) -> (PathBuf, PathBuf) {
    let stem = log.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "log".into());
    let dir = log.parent().unwrap_or(Path::new(""));
    (
        dir.join(format!("{stem}.behavior_policy.json")),
        dir.join(format!("{stem}.eval_policy.json")),
    )
}

/// Writes a grid-world log to `out` (Appendix F.1.1), with both policies beside it.
///
/// # Errors
/// A usage error for invalid options; an I/O error when writing fails (nothing is left
/// half-written).
pub fn generate_gridworld(options: &GridworldOptions, out: &Path) -> Result<GenerateSummary> {
    let world = Gridworld::new(options.slip).map_err(Error::usage)?;
    let behavior_spec = gridworld::toward_goal(options.behavior_strength);
    let eval_spec = gridworld::toward_goal(options.eval_strength);
    let table = |spec: &PolicySpec| spec.to_table().map_err(|m| Error::usage(format!("invalid policy strength: {m}")));
    let (behavior, eval) = (table(&behavior_spec)?, table(&eval_spec)?);
    let gamma = 1.0;
    let horizon = gridworld::HORIZON;
    let true_value = exact_value(&world, &eval, gamma, horizon);
    let behavior_value = exact_value(&world, &behavior, gamma, horizon);

    let mut write = options.write.clone();
    write.metadata.extend([
        (metadata::GAMMA.to_string(), gamma.to_string()),
        (metadata::HORIZON.to_string(), horizon.to_string()),
        (metadata::TRUE_VALUE.to_string(), format!("{true_value:?}")),
        (metadata::DOMAIN.to_string(), "gridworld".to_string()),
        ("ripe.behavior_value".to_string(), format!("{behavior_value:?}")),
        ("ripe.slip".to_string(), options.slip.to_string()),
        ("ripe.seed".to_string(), options.seed.to_string()),
    ]);
    let sample_options = SampleOptions { episodes: options.episodes, horizon, seed: options.seed };
    let mut sink: Option<ParquetSink> = None;
    let mut steps = 0u64;
    let eval_policy: Option<&dyn Policy> = if options.eval_prob_column { Some(&eval) } else { None };
    sample(&world, &behavior, eval_policy, &sample_options, |part| {
        if sink.is_none() {
            sink = Some(ParquetSink::create(out, Arc::new(trajectory_schema(&part)), &write)?);
        }
        steps += part.len() as u64;
        match sink.as_mut() {
            Some(s) => s.write(&steps_to_batch(&part)?),
            None => Err(Error::Internal("no sink".into())),
        }
    })?;
    let sink = sink.ok_or_else(|| Error::usage("--episodes must be at least 1"))?;
    let (behavior_path, eval_path) = policy_paths(out);
    behavior_spec.save(&behavior_path)?;
    eval_spec.save(&eval_path)?;
    sink.finish()?;
    Ok(GenerateSummary {
        log: out.to_path_buf(),
        behavior_policy: behavior_path,
        eval_policy: eval_path,
        episodes: options.episodes,
        steps,
        true_value,
        behavior_value,
    })
}
