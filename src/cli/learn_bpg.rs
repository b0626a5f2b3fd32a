//! `ripe learn bpg DOMAIN --out DIR`: behavior policy gradient (Algorithm 2) from π_e in one of
//! the domains; writes `log.parquet` (every episode, with the π_b that sampled it),
//! `iterations.csv` (the running estimate and θ after each iteration) and the policies.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use ripe::domains::catalog::{Domain, DomainOptions};
use ripe::learn::bpg::output::{BpgRun, run_bpg};
use ripe::learn::bpg::{BpgOptions, MODEL_ITERATIONS, Objective};
use ripe::policy::load_policy;

/// Arguments of `ripe learn bpg`.
#[derive(Debug, Args)]
pub struct BpgArgs {
    /// The domain.
    #[arg(value_enum)]
    pub domain: Domain,

    /// The folder for log.parquet, iterations.csv, behavior_policy.json and eval_policy.json.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,

    /// π_e's policy file (default: the domain's π_e), e.g. sample_data/policies/gridworld.pi1.json.
    #[arg(long, value_name = "FILE")]
    pub eval: Option<PathBuf>,

    /// The estimator whose MSE is lowered: is, pdis, dr-fixed (model from the first
    /// --model-iterations iterations) or dr-update (model from all data so far).
    #[arg(long, value_enum, default_value = "is")]
    pub objective: Objective,

    /// Iterations n.
    #[arg(long, default_value_t = BpgOptions::gridworld().iterations, value_name = "N")]
    pub iterations: usize,

    /// Episodes per iteration k.
    #[arg(long, default_value_t = BpgOptions::gridworld().batch, value_name = "K")]
    pub batch: u64,

    /// Step size α (0 keeps π_b = π_e: on-policy Monte Carlo, or ASE for dr-*).
    #[arg(long, default_value_t = BpgOptions::gridworld().step_size, value_name = "ALPHA")]
    pub step_size: f64,

    /// Leave out the constant baseline of Appendix F.1.3.
    #[arg(long)]
    pub no_baseline: bool,

    /// Iterations whose data build the fixed model of dr-fixed.
    #[arg(long, default_value_t = MODEL_ITERATIONS, value_name = "N")]
    pub model_iterations: usize,

    /// Seed of the episodes.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,

    /// gridworld-rare: π_e's probability of UP in the initial state.
    #[arg(long, default_value_t = DomainOptions::default().p, value_name = "P")]
    pub p: f64,

    /// Monte Carlo rollouts for v(π_e) where it is not exact.
    #[arg(long, default_value_t = 100_000, value_name = "N")]
    pub truth_episodes: u64,
}

/// Runs `ripe learn bpg`.
pub fn run(args: BpgArgs) -> anyhow::Result<()> {
    let eval = args
        .eval
        .as_ref()
        .map(|p| load_policy(p).with_context(|| format!("reading --eval {}", p.display())))
        .transpose()?;
    let summary = run_bpg(BpgRun {
        domain: args.domain,
        domain_options: DomainOptions {
            p: args.p,
            ..DomainOptions::default()
        },
        eval,
        options: BpgOptions {
            objective: args.objective,
            iterations: args.iterations,
            batch: args.batch,
            step_size: args.step_size,
            baseline: !args.no_baseline,
            model_iterations: args.model_iterations,
            seed: args.seed,
        },
        truth_episodes: args.truth_episodes,
        out: args.out.clone(),
    })
    .with_context(|| format!("running BPG into {}", args.out.display()))?;
    let truth = &summary.truth;
    super::say(format!(
        "{} estimate after {} episodes: {} (v(pi_e) = {}, {})",
        args.objective.name(),
        summary.episodes,
        summary.estimate,
        truth.value,
        truth.method
    ))?;
    for path in [
        &summary.log,
        &summary.iterations,
        &summary.behavior_policy,
        &summary.eval_policy,
    ] {
        super::say(path.display())?;
    }
    Ok(())
}
