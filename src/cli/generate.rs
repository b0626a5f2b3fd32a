//! `ripe generate DOMAIN -o OUT`: a log with its policies and exact v(π_e).

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use ripe::domains::generate::{GridworldOptions, generate_gridworld};
use ripe::io::write::{Codec, WriteOptions};

/// The domains `ripe generate` knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Domain {
    /// The 4×4 grid world of Appendix F.1.1 (L = 100, γ = 1).
    Gridworld,
}

/// Arguments of `ripe generate`.
#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// The domain.
    #[arg(value_enum)]
    pub domain: Domain,

    /// Episodes to sample.
    #[arg(long, default_value_t = 1000, value_name = "N")]
    pub episodes: u64,

    /// Probability that a move slips to a perpendicular direction.
    #[arg(long, default_value_t = 0.0, value_name = "P")]
    pub slip: f64,

    /// Random seed: the same seed gives the same file, whatever the thread count.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,

    /// Softmax preference of π_e for the moves toward the goal.
    #[arg(long, default_value_t = 1.0, value_name = "THETA")]
    pub eval_strength: f64,

    /// Softmax preference of π_b (the logging policy) for the moves toward the goal.
    #[arg(long, default_value_t = 0.5, value_name = "THETA")]
    pub behavior_strength: f64,

    /// Leave out the eval_prob column (π_e is then only in the policy file).
    #[arg(long)]
    pub no_eval_prob: bool,

    /// Parquet compression.
    #[arg(long, value_enum, default_value_t = Codec::Snappy)]
    pub compression: Codec,

    /// Rows per row group.
    #[arg(long, default_value_t = 1 << 20, value_name = "ROWS")]
    pub row_group_size: usize,

    /// Output Parquet file; the policies are written beside it.
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
}

/// Runs `ripe generate`.
pub fn run(args: GenerateArgs) -> anyhow::Result<()> {
    let summary = match args.domain {
        Domain::Gridworld => {
            let options = GridworldOptions {
                episodes: args.episodes,
                slip: args.slip,
                seed: args.seed,
                eval_strength: args.eval_strength,
                behavior_strength: args.behavior_strength,
                eval_prob_column: !args.no_eval_prob,
                write: WriteOptions {
                    codec: args.compression,
                    row_group_size: args.row_group_size,
                    metadata: Vec::new(),
                },
            };
            generate_gridworld(&options, &args.output)?
        }
    };
    println!(
        "wrote {} episodes ({} steps) to {}\npolicies: {} (behavior), {} (evaluation)\nv(pi_e) = {}{}; v(pi_b) = {}",
        summary.episodes,
        summary.steps,
        summary.log.display(),
        summary.behavior_policy.display(),
        summary.eval_policy.display(),
        summary.true_value,
        summary
            .true_value_se
            .map(|se| format!(" ± {se}"))
            .unwrap_or_else(|| " exactly".into()),
        summary
            .behavior_value
            .map(|v| v.to_string())
            .unwrap_or_else(|| "unknown".into())
    );
    Ok(())
}
