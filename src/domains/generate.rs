//! `ripe generate` as a library call: a log from a domain, the behavior and evaluation policies
//! beside it as policy files, and the ground truth v(π_e) with its provenance in the log's
//! metadata.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Serialize;

use super::env::{Environment, exact_value};
use super::gridworld::{self, Gridworld};
use super::sample::{SampleOptions, sample};
use crate::error::{Error, Result};
use crate::io::metadata;
use crate::io::write::{ParquetSink, WriteOptions, steps_to_batch, trajectory_schema};
use crate::policies::Policy;
use crate::policies::softmax::SoftmaxPolicy;
use crate::policy::PolicySpec;

/// The exact or estimated v(π_e) written into a generated log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Truth {
    /// v(π_e).
    pub value: f64,
    /// Its standard error (absent when exact).
    pub std_error: Option<f64>,
    /// How it was obtained, e.g. `dynamic programming` or `monte carlo, 1000000 rollouts`.
    pub method: String,
}

/// Options shared by every domain's `ripe generate`.
#[derive(Debug, Clone, PartialEq)]
pub struct GenerateOptions {
    /// Episodes m.
    pub episodes: u64,
    /// The seed (one stream per episode derives from it).
    pub seed: u64,
    /// L, when it overrides the domain's.
    pub horizon: Option<usize>,
    /// Whether to write the `eval_prob` column.
    pub eval_prob_column: bool,
    /// Parquet settings (metadata is added).
    pub write: WriteOptions,
}

impl Default for GenerateOptions {
    fn default() -> Self {
        GenerateOptions {
            episodes: 1000,
            seed: 0,
            horizon: None,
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
    /// The exact (or Monte Carlo) v(π_e).
    pub true_value: f64,
    /// Its standard error, when estimated.
    pub true_value_se: Option<f64>,
    /// v(π_b), when known.
    pub behavior_value: Option<f64>,
}

/// The policy files written beside `log`: `NAME.behavior_policy.json`, `NAME.eval_policy.json`.
pub fn policy_paths(log: &Path) -> (PathBuf, PathBuf) {
    let stem = log
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "log".into());
    let dir = log.parent().unwrap_or(Path::new(""));
    (
        dir.join(format!("{stem}.behavior_policy.json")),
        dir.join(format!("{stem}.eval_policy.json")),
    )
}

/// Runs `behavior` in `env` and writes the log to `out` with both policies beside it and
/// `truth` (of `eval`) and the provenance in the metadata: domain, its constants, seed, horizon,
/// γ, policy files and the ripe version.
///
/// # Errors
/// A usage error for zero episodes; an I/O error when writing fails (nothing is left
/// half-written).
pub fn generate<E: Environment>(
    env: &E,
    behavior: &dyn Policy,
    eval: &dyn Policy,
    truth: &Truth,
    behavior_value: Option<f64>,
    options: &GenerateOptions,
    out: &Path,
) -> Result<GenerateSummary> {
    if options.episodes == 0 {
        return Err(Error::usage("--episodes must be at least 1"));
    }
    let info = env.info();
    let horizon = options.horizon.unwrap_or(info.horizon);
    let (behavior_path, eval_path) = policy_paths(out);
    let file_name = |p: &Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let mut write = options.write.clone();
    write.metadata.extend([
        (metadata::GAMMA.to_string(), info.gamma.to_string()),
        (metadata::HORIZON.to_string(), horizon.to_string()),
        (
            metadata::TRUE_VALUE.to_string(),
            format!("{:?}", truth.value),
        ),
        (metadata::DOMAIN.to_string(), info.name.clone()),
        ("ripe.true_value_method".to_string(), truth.method.clone()),
        ("ripe.seed".to_string(), options.seed.to_string()),
        ("ripe.episodes".to_string(), options.episodes.to_string()),
        (
            "ripe.behavior_policy".to_string(),
            file_name(&behavior_path),
        ),
        ("ripe.eval_policy".to_string(), file_name(&eval_path)),
        (
            "ripe.version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
    ]);
    if let Some(se) = truth.std_error {
        write
            .metadata
            .push(("ripe.true_value_se".to_string(), format!("{se:?}")));
    }
    if let Some(v) = behavior_value {
        write
            .metadata
            .push(("ripe.behavior_value".to_string(), format!("{v:?}")));
    }
    for (k, v) in &info.constants {
        write
            .metadata
            .push((format!("ripe.constant.{k}"), v.clone()));
    }
    let sample_options = SampleOptions {
        episodes: options.episodes,
        horizon,
        seed: options.seed,
    };
    let eval_column = options.eval_prob_column.then_some(eval);
    // Encoding runs on its own thread, fed in episode order, while the next chunks are sampled:
    // Parquet encoding is sequential and would otherwise leave a core idle. Up to 8 chunks wait
    // for it, so that sampling does not stop each time a row group is closed.
    let (sender, receiver) = std::sync::mpsc::sync_channel::<crate::io::Steps>(8);
    let (sampled, written) = std::thread::scope(|scope| {
        let writer = scope.spawn(|| -> Result<(Option<ParquetSink>, u64)> {
            let mut sink: Option<ParquetSink> = None;
            let mut steps = 0u64;
            for part in receiver {
                if sink.is_none() {
                    sink = Some(ParquetSink::create(
                        out,
                        Arc::new(trajectory_schema(&part)),
                        &write,
                    )?);
                }
                steps += part.len() as u64;
                if let Some(s) = sink.as_mut() {
                    s.write(&steps_to_batch(part)?)?;
                }
            }
            Ok((sink, steps))
        });
        let sampled = sample(env, behavior, eval_column, &sample_options, |part| {
            sender
                .send(part)
                .map_err(|_| Error::Internal("the Parquet writer stopped".into()))
        });
        drop(sender);
        let written = writer
            .join()
            .unwrap_or_else(|_| Err(Error::Internal("the Parquet writer panicked".into())));
        (sampled, written)
    });
    // A writer error explains a failed send, so it goes first.
    let (sink, steps) = written?;
    sampled?;
    let sink = sink.ok_or_else(|| Error::Internal("no episodes were sampled".into()))?;
    behavior.to_spec().save(&behavior_path)?;
    eval.to_spec().save(&eval_path)?;
    sink.finish()?;
    Ok(GenerateSummary {
        log: out.to_path_buf(),
        behavior_policy: behavior_path,
        eval_policy: eval_path,
        episodes: options.episodes,
        steps,
        true_value: truth.value,
        true_value_se: truth.std_error,
        behavior_value,
    })
}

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

/// Writes a grid-world log to `out` (Appendix F.1.1), with both policies beside it and the
/// exact v(π_e) by dynamic programming.
///
/// # Errors
/// A usage error for invalid options; an I/O error when writing fails.
pub fn generate_gridworld(options: &GridworldOptions, out: &Path) -> Result<GenerateSummary> {
    let world = Gridworld::new(options.slip).map_err(Error::usage)?;
    let behavior_spec = gridworld::toward_goal(options.behavior_strength);
    let eval_spec = gridworld::toward_goal(options.eval_strength);
    let table = |spec: &PolicySpec| {
        spec.to_table()
            .map_err(|m| Error::usage(format!("invalid policy strength: {m}")))
    };
    let (gamma, horizon) = (1.0, gridworld::HORIZON);
    let truth = Truth {
        value: exact_value(&world, &table(&eval_spec)?, gamma, horizon),
        std_error: None,
        method: "dynamic programming".into(),
    };
    let behavior_value = exact_value(&world, &table(&behavior_spec)?, gamma, horizon);
    let generate_options = GenerateOptions {
        episodes: options.episodes,
        seed: options.seed,
        horizon: None,
        eval_prob_column: options.eval_prob_column,
        write: options.write.clone(),
    };
    generate(
        &world,
        &softmax_of(&behavior_spec)?,
        &softmax_of(&eval_spec)?,
        &truth,
        Some(behavior_value),
        &generate_options,
        out,
    )
}

/// The softmax policy of a `softmax` policy file.
fn softmax_of(spec: &PolicySpec) -> Result<SoftmaxPolicy> {
    match spec {
        PolicySpec::Softmax { theta, temperature } => {
            SoftmaxPolicy::new(theta, *temperature).map_err(Error::usage)
        }
        _ => Err(Error::Internal("expected a softmax policy".into())),
    }
}
