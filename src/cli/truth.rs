//! `ripe truth DOMAIN --policy FILE`: v(π), exactly where the domain is tabular, else by Monte
//! Carlo with its standard error.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use ripe::domains::catalog::{self, Domain, DomainOptions};
use ripe::policy::load_policy;

/// Arguments of `ripe truth`.
#[derive(Debug, Args)]
pub struct TruthArgs {
    /// The domain.
    #[arg(value_enum)]
    pub domain: Domain,

    /// The policy file.
    #[arg(long, value_name = "FILE")]
    pub policy: PathBuf,

    /// Monte Carlo rollouts where the truth is not exact.
    #[arg(long, default_value_t = 1_000_000, value_name = "N")]
    pub episodes: u64,

    /// Seed of the rollouts.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,

    /// gridworld: the slip probability.
    #[arg(long, default_value_t = 0.0, value_name = "P")]
    pub slip: f64,

    /// cartpole: the horizon L.
    #[arg(long, value_name = "L")]
    pub horizon: Option<usize>,

    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Runs `ripe truth`.
pub fn run(args: TruthArgs) -> anyhow::Result<()> {
    let policy = load_policy(&args.policy)
        .with_context(|| format!("reading --policy {}", args.policy.display()))?;
    let options = DomainOptions {
        slip: args.slip,
        horizon: args.horizon,
        ..DomainOptions::default()
    };
    let truth = catalog::domain_truth(
        args.domain,
        &options,
        policy.as_ref(),
        args.episodes,
        args.seed,
    )?;
    let text = if args.json {
        serde_json::to_string_pretty(&truth)? + "\n"
    } else {
        match truth.std_error {
            Some(se) => format!("v(pi) = {} ± {se} ({})\n", truth.value, truth.method),
            None => format!("v(pi) = {} ({})\n", truth.value, truth.method),
        }
    };
    std::io::stdout().lock().write_all(text.as_bytes())?;
    Ok(())
}
