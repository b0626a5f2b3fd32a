//! `ripe learn ALGORITHM …`: learners that collect their own data online and keep every
//! trajectory they sample as a ripe log.

use clap::{Args, Subcommand};

use super::learn_pps;

/// Arguments of `ripe learn`.
#[derive(Debug, Args)]
pub struct LearnArgs {
    /// The learner.
    #[command(subcommand)]
    pub command: LearnCommand,
}

/// The learners.
#[derive(Debug, Subcommand)]
pub enum LearnCommand {
    /// Parallel policy search (Algorithm 3, Appendix F.2) on Cart Pole.
    Pps(learn_pps::PpsArgs),
    /// The on-policy trust-region learner (TRPO) PPS is compared with (Fig. 4.2).
    Trpo(learn_pps::PpsArgs),
    /// Off-policy REINFORCE (eq. 4.2) with the line-searched step size (Section 4.4.1).
    OffPolicyPg(learn_pps::OffPolicyPgArgs),
}

/// Runs `ripe learn`.
pub fn run(args: LearnArgs) -> anyhow::Result<()> {
    match args.command {
        LearnCommand::Pps(a) => learn_pps::run_pps(ripe::learn::pps::Learner::Pps, a),
        LearnCommand::Trpo(a) => learn_pps::run_pps(ripe::learn::pps::Learner::Trpo, a),
        LearnCommand::OffPolicyPg(a) => learn_pps::run_off_policy_pg(a),
    }
}
