//! `ripe learn ALGORITHM …`: learners that collect their own data online against the
//! dissertation's domains (Chapters 3, 4 and 6).

use clap::Subcommand;

use super::{learn_bpg, learn_pps, learn_sec};

/// The learners.
#[derive(Debug, Subcommand)]
pub enum LearnCommand {
    /// Batch policy gradient with the Monte Carlo or the sampling error corrected gradient
    /// (Chapter 6, Algorithms 1 and 4).
    Sec(learn_sec::SecArgs),
    /// Behavior policy gradient (Chapter 3, Algorithm 2): adapt π_b to lower the MSE of IS,
    /// PDIS or DR estimates of v(π_e), writing every sampled episode as a log.
    Bpg(learn_bpg::BpgArgs),
    /// Parallel policy search (Algorithm 3, Appendix F.2) on Cart Pole.
    Pps(learn_pps::PpsArgs),
    /// The on-policy trust-region learner (TRPO) PPS is compared with (Fig. 4.2).
    Trpo(learn_pps::PpsArgs),
    /// Off-policy REINFORCE (eq. 4.2) with the line-searched step size (Section 4.4.1).
    OffPolicyPg(learn_pps::OffPolicyPgArgs),
}

/// Runs `ripe learn`.
pub fn run(command: LearnCommand) -> anyhow::Result<()> {
    match command {
        LearnCommand::Sec(args) => learn_sec::run(args),
        LearnCommand::Bpg(args) => learn_bpg::run(args),
        LearnCommand::Pps(a) => learn_pps::run_pps(ripe::learn::pps::Learner::Pps, a),
        LearnCommand::Trpo(a) => learn_pps::run_pps(ripe::learn::pps::Learner::Trpo, a),
        LearnCommand::OffPolicyPg(a) => learn_pps::run_off_policy_pg(a),
    }
}
