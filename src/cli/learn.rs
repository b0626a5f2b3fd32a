//! `ripe learn ALGORITHM …`: policy learning online against the dissertation's domains.

use clap::Subcommand;

use super::learn_sec;

/// The learners.
#[derive(Debug, Subcommand)]
pub enum LearnCommand {
    /// Batch policy gradient with the Monte Carlo or the sampling error corrected gradient
    /// (Chapter 6, Algorithms 1 and 4).
    Sec(learn_sec::SecArgs),
}

/// Runs `ripe learn`.
pub fn run(command: LearnCommand) -> anyhow::Result<()> {
    match command {
        LearnCommand::Sec(args) => learn_sec::run(args),
    }
}
