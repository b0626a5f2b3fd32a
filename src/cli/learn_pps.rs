//! `ripe learn pps|trpo|off-policy-pg`: Chapter 4's learners on Cart Pole, writing the learning
//! curve (`learning.csv`), the learned policies and every sampled trajectory (`log.parquet`).

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;

use super::output::{create_dir, finish_log, put};
use ripe::domains::cartpole::CartPole;
use ripe::domains::env::Environment;
use ripe::io::write::LogWriter;
use ripe::learn::off_policy_pg::{self, Evaluation, Source};
use ripe::learn::pps::{self, Learner, PpsOptions};
use ripe::learn::sampled::{SampledBatch, iteration_seed};
use ripe::learn::trust_region::TrustRegionOptions;
use ripe::policies::Policy;
use ripe::policies::linear_softmax::LinearSoftmaxPolicy;
use ripe::policy::PolicySpec;

/// Arguments of `ripe learn pps` and `ripe learn trpo`.
#[derive(Debug, Args)]
pub struct PpsArgs {
    /// The folder for learning.csv, target.json (and behavior.json for pps) and log.parquet.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,

    /// The initial target policy, a linear_softmax file (default: the uniform linear softmax).
    #[arg(long, value_name = "FILE")]
    pub policy: Option<PathBuf>,

    /// L, Cart Pole's horizon (Section 4.4.1.3: 25).
    #[arg(long, default_value_t = 25, value_name = "L")]
    pub horizon: usize,

    /// Iterations (Fig. 4.2: 350).
    #[arg(long, default_value_t = 350, value_name = "N")]
    pub iterations: usize,

    /// m, trajectories per iteration.
    #[arg(long, default_value_t = 50, value_name = "M")]
    pub episodes: u64,

    /// ε, the KL bound of the target step.
    #[arg(long, default_value_t = 0.01, value_name = "EPS")]
    pub max_kl: f64,

    /// ε_b, the KL bound of the behavior step (pps only).
    #[arg(long, default_value_t = 0.01, value_name = "EPS")]
    pub behavior_max_kl: f64,

    /// Monte Carlo episodes of the target per iteration for the learning curve (not logged).
    #[arg(long, default_value_t = 100, value_name = "N")]
    pub eval_episodes: u64,

    /// The seed of every stream.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,
}

/// Arguments of `ripe learn off-policy-pg`.
#[derive(Debug, Args)]
pub struct OffPolicyPgArgs {
    /// The folder for learning.csv, target.json and log.parquet.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,

    /// The initial target policy, a linear_softmax file (default: the uniform linear softmax).
    #[arg(long, value_name = "FILE")]
    pub policy: Option<PathBuf>,

    /// The behavior policy that collects one batch for every iteration, a linear_softmax file;
    /// without it, on-policy REINFORCE samples a fresh batch of the target each iteration.
    #[arg(long, value_name = "FILE")]
    pub behavior: Option<PathBuf>,

    /// L, Cart Pole's horizon.
    #[arg(long, default_value_t = 200, value_name = "L")]
    pub horizon: usize,

    /// Iterations (Fig. 4.1: 10).
    #[arg(long, default_value_t = 10, value_name = "N")]
    pub iterations: usize,

    /// m, trajectories per batch (Fig. 4.1: 100).
    #[arg(long, default_value_t = 100, value_name = "M")]
    pub episodes: u64,

    /// Monte Carlo episodes per value of the step-size line search.
    #[arg(long, default_value_t = 500, value_name = "N")]
    pub eval_episodes: u64,

    /// The seed of every stream.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,
}

/// The linear softmax policy of `path`, or the uniform one.
fn load(path: Option<&Path>, env: &CartPole) -> anyhow::Result<LinearSoftmaxPolicy> {
    match path {
        None => Ok(pps::initial_policy(&env.info())?),
        Some(p) => {
            let spec = PolicySpec::read(p).with_context(|| format!("reading {}", p.display()))?;
            Ok(pps::linear_softmax(&spec).with_context(|| format!("reading {}", p.display()))?)
        }
    }
}

/// Runs `ripe learn pps` or `ripe learn trpo`.
pub fn run_pps(learner: Learner, args: PpsArgs) -> anyhow::Result<()> {
    let env = CartPole::with_horizon(args.horizon).map_err(ripe::Error::usage)?;
    let mut target = load(args.policy.as_deref(), &env)?;
    let options = PpsOptions {
        iterations: args.iterations,
        episodes: args.episodes,
        horizon: args.horizon,
        target: TrustRegionOptions::with_max_kl(args.max_kl),
        behavior: TrustRegionOptions::with_max_kl(args.behavior_max_kl),
        eval_episodes: args.eval_episodes,
        seed: args.seed,
    };
    options.validate()?;
    create_dir(&args.out)?;
    let log_path = args.out.join("log.parquet");
    let extra = [("ripe.learner".to_string(), learner.name().to_string())];
    let mut log = LogWriter::new(&log_path, &env.info(), args.horizon, &extra);
    let records = pps::learn(&env, learner, &mut target, &options, |b| log.write(&b.log))?;
    finish_log(log, &log_path)?;
    put(
        &args.out,
        "learning.csv",
        &pps::records_csv(&[(learner, 0, &records)]),
    )?;
    put(&args.out, "target.json", &target.to_spec().to_json()?)?;
    if let (Learner::Pps, Some(last)) = (learner, records.last()) {
        let mut behavior = target.clone();
        behavior.set_params(&last.behavior_params);
        put(
            &args.out,
            "behavior_last_sampler.json",
            &behavior.to_spec().to_json()?,
        )?;
    }
    if let Some(last) = records.last() {
        eprintln!(
            "{}: v(π_θ) {:.3} at iteration {}",
            learner.name(),
            last.value,
            last.iteration
        );
    }
    Ok(())
}

/// Runs `ripe learn off-policy-pg`.
pub fn run_off_policy_pg(args: OffPolicyPgArgs) -> anyhow::Result<()> {
    let env = CartPole::with_horizon(args.horizon).map_err(ripe::Error::usage)?;
    let mut target = load(args.policy.as_deref(), &env)?;
    let eval = Evaluation {
        horizon: args.horizon,
        episodes: args.eval_episodes,
        seed: iteration_seed(args.seed, u64::MAX >> 1),
    };
    create_dir(&args.out)?;
    let log_path = args.out.join("log.parquet");
    let extra = [("ripe.learner".to_string(), "off-policy-pg".to_string())];
    let mut log = LogWriter::new(&log_path, &env.info(), args.horizon, &extra);
    let fixed = match &args.behavior {
        None => None,
        Some(p) => {
            let behavior = load(Some(p), &env)?;
            let seed = iteration_seed(args.seed, 0);
            let batch = SampledBatch::sample(
                &env,
                (&behavior, &target),
                args.horizon,
                seed,
                (0, args.episodes),
            )?;
            log.write(&batch.log)?;
            Some(batch)
        }
    };
    let source = match &fixed {
        Some(b) => Source::Fixed(b),
        None => Source::OnPolicy {
            episodes: args.episodes,
            seed: args.seed,
        },
    };
    let records = off_policy_pg::reinforce_with_line_search(
        &env,
        &mut target,
        source,
        (args.iterations, &eval),
        |b| log.write(&b.log),
    )?;
    finish_log(log, &log_path)?;
    put(
        &args.out,
        "learning.csv",
        &off_policy_pg::records_csv(&records),
    )?;
    put(&args.out, "target.json", &target.to_spec().to_json()?)?;
    Ok(())
}
