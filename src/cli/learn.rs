//! `ripe learn ALGORITHM …`: the learners of Chapters 3, 4 and 6, one subcommand each.

use clap::Subcommand;

use super::learn_bpg;

/// The learners.
#[derive(Debug, Subcommand)]
pub enum LearnCommand {
    /// Behavior policy gradient (Chapter 3, Algorithm 2): adapt π_b to lower the MSE of IS,
    /// PDIS or DR estimates of v(π_e), writing every sampled episode as a log.
    Bpg(learn_bpg::BpgArgs),
}

/// Runs `ripe learn`.
pub fn run(command: LearnCommand) -> anyhow::Result<()> {
    match command {
        LearnCommand::Bpg(args) => learn_bpg::run(args),
    }
}
