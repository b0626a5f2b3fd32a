//! The `ripe` command line: one file per subcommand, each parsing its arguments, calling the
//! library and printing. No logic lives here.

pub mod estimate;
pub mod generate;
pub mod inspect;
pub mod policies;
pub mod truth;
pub mod weights;

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Parser, Subcommand, ValueEnum};
use ripe::io::{ColumnMap, LogSet, Needs};
use ripe::policy::{PolicySpec, TabularPolicy};

/// ripe: how good would this untested policy be, and how sure are we?
#[derive(Debug, Parser)]
#[command(name = "ripe", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// Worker threads (default: one per core). Results do not depend on it.
    #[arg(long, global = true, value_name = "N")]
    pub threads: Option<usize>,

    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Estimate v(π_e) from logged trajectories with IS, WIS, PDIS, PDWIS, DR, WDR, MB, MC.
    Estimate(estimate::EstimateArgs),
    /// Add importance weights (ratio, rho, log_rho) to a log, as Parquet or Arrow IPC.
    Weights(weights::WeightsArgs),
    /// Summarise a log: schema, episodes, lengths, rewards, states, actions, probabilities.
    Inspect(inspect::InspectArgs),
    /// Generate a log from one of the dissertation's domains, with the truth of v(π_e).
    Generate(generate::GenerateArgs),
    /// The true v(π) of a policy in a domain: exact, or Monte Carlo with its standard error.
    Truth(truth::TruthArgs),
    /// Write every domain's default policies, and the grid world's π1 and π2, with recipes.
    Policies(policies::PoliciesArgs),
}

/// Arguments every command that reads a log takes.
#[derive(Debug, Args)]
pub struct LogArgs {
    /// Parquet files, folders of them, or glob patterns, one row per step.
    #[arg(required = true, value_name = "LOG")]
    pub logs: Vec<PathBuf>,

    /// Read canonical column NAME from the file's column SOURCE (repeatable),
    /// e.g. --column behavior_prob=pscore --column episode=mdp_id.
    #[arg(long = "column", value_name = "NAME=SOURCE")]
    pub columns: Vec<String>,

    /// Rows per decoded batch.
    #[arg(long, default_value_t = ripe::io::scan::DEFAULT_BATCH_SIZE, value_name = "ROWS", hide = true)]
    pub batch_size: usize,
}

impl LogArgs {
    /// Opens the log, checking the columns `needs` asks for.
    pub fn open(&self, needs: Needs) -> anyhow::Result<LogSet> {
        let map = ColumnMap::parse(&self.columns)?;
        Ok(LogSet::open(&self.logs, map, needs)?)
    }
}

/// Output formats of the reporting commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// A readable table.
    Table,
    /// One JSON object.
    Json,
    /// Comma-separated values.
    Csv,
}

/// Loads `--eval-policy`.
pub fn load_policy(path: Option<&PathBuf>) -> anyhow::Result<Option<TabularPolicy>> {
    path.map(|p| {
        PolicySpec::load(p)
            .map(|(_, table)| table)
            .with_context(|| format!("reading --eval-policy {}", p.display()))
    })
    .transpose()
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    if let Some(n) = cli.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .context("starting the thread pool")?;
    }
    match cli.command {
        Command::Estimate(args) => estimate::run(args),
        Command::Weights(args) => weights::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Generate(args) => generate::run(args),
        Command::Truth(args) => truth::run(args),
        Command::Policies(args) => policies::run(args),
    }
}

/// Formats a number for a table: up to 6 significant digits, plain notation where readable.
pub fn num(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else if (1e-4..1e7).contains(&x.abs()) {
        let digits = (6 - (x.abs().log10().floor() as i32 + 1)).clamp(0, 10) as usize;
        format!("{x:.digits$}")
    } else {
        format!("{x:.4e}")
    }
}
