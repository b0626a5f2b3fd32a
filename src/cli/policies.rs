//! `ripe policies --out DIR`: every domain's default policy pair and the grid world's π1/π2,
//! with how each was made (this is what `sample_data/policies/` holds).

use std::path::PathBuf;

use clap::Args;
use ripe::domains::catalog::{DomainOptions, write_policy_library};

/// Arguments of `ripe policies`.
#[derive(Debug, Args)]
pub struct PoliciesArgs {
    /// The folder to write into.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,

    /// Seed of the policy searches.
    #[arg(long, default_value_t = DomainOptions::default().policy_seed, value_name = "S")]
    pub seed: u64,
}

/// Runs `ripe policies`.
pub fn run(args: PoliciesArgs) -> anyhow::Result<()> {
    let options = DomainOptions {
        policy_seed: args.seed,
        ..DomainOptions::default()
    };
    let written = write_policy_library(&args.out, &options)?;
    super::say(format!(
        "wrote {} files to {}",
        written.len(),
        args.out.display()
    ))?;
    Ok(())
}
