//! `ripe experiment NAME --out DIR [--trials K] [--seed S]`: reruns one of Chapter 5's
//! experiments (Figs. 5.4–5.8, 8.2–8.3) and writes `results.csv`, one SVG per figure and `summary.md`.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use ripe::experiments::{self, Experiment};
use ripe::grounding::gsl::RealData;
use ripe::grounding::regressor::ModelSpec;
use ripe::sim::world::World;

/// Arguments of `ripe experiment`.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// The experiment: ris-gridworld (Fig. 5.4), ris-singlepath (Fig. 5.5), ris-lds
    /// (Fig. 5.6), ris-nn (Figs. 5.7–5.8), bounds-mountain-car (Figs. 8.2a, 8.3a),
    /// bounds-cliff-world (Figs. 8.2b, 8.3b), sec-gridworld (Fig. 6.6), sec-mountain-car
    /// (Fig. 6.5), sec-lds (Fig. 6.4a), sec-cartpole (Fig. 6.4b), off-policy-pg (Table 4.1,
    /// Fig. 4.1), pps (Fig. 4.2), bpg-gridworld (Figs. 3.1, 3.2a), bpg-step-size (Fig. 3.3),
    /// bpg-continuous (Fig. 3.4), dr-bpg (Fig. 3.5a), rare-event (Fig. 3.5b), gat-arm
    /// (Fig. 7.5), gat-walk-linear (Section 7.4.2.2), gat-walk-engine (Tables 7.2, 7.3) or
    /// diagnose-arm (issue 9: learning in the diagnosed simulator).
    #[arg(value_name = "NAME")]
    pub name: Experiment,

    /// The folder for results.csv, the figures and summary.md (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,

    /// Trials K per dataset size (default: 100 for ris-gridworld and bounds-mountain-car, 20 for
    /// ris-nn and bounds-cliff-world, 200 otherwise; the dissertation's Cliff World: 100).
    #[arg(long, value_name = "K")]
    pub trials: Option<usize>,

    /// The seed every trial's datasets derive from.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,

    /// Dataset sizes m, comma-separated (default: 10,20,50,100,200,500,1000,2000; ris-singlepath
    /// adds 5000,10000,20000); in sec-*, the batch sizes. Some take one m: the trajectories per
    /// iteration in bpg-*, dr-bpg, rare-event, off-policy-pg and pps; in gat-arm,
    /// gat-walk-linear and gat-walk-engine n, the real trajectories of the current policy per
    /// grounding (default 50, 10 and 15); in diagnose-arm the measured episodes (16).
    #[arg(long, value_delimiter = ',', value_name = "M,...")]
    pub sizes: Option<Vec<u64>>,

    /// Monte Carlo rollouts for a truth that is not exact (ris-lds, ris-nn, bpg-continuous).
    #[arg(long, value_name = "N", hide = true)]
    pub truth_episodes: Option<u64>,

    /// Learning iterations of the learners' experiments (default: bpg-* and rare-event the
    /// dissertation's, sec-gridworld 100, sec-mountain-car 1000, sec-lds 200, sec-cartpole 250,
    /// pps 350; gat-arm and gat-walk-linear: GSL iterations, 3; gat-walk-engine: 2;
    /// diagnose-arm: CMA-ES generations, 100).
    #[arg(long, value_name = "N")]
    pub iterations: Option<usize>,

    /// BPG's step size α in bpg-gridworld (default 5e-6, the dissertation's), bpg-continuous
    /// (default per domain, chosen by a sweep as in Appendix F.1.3), dr-bpg (1e-6) and
    /// rare-event (1e-5).
    #[arg(long, value_name = "ALPHA")]
    pub step_size: Option<f64>,

    /// The world playing the real robot in gat-arm, gat-walk-linear and gat-walk-engine: a
    /// bundled name (sim, real, real-arm, real-loaded) or a world file (default: real-arm for gat-arm, real
    /// for the walks). The simulator stays `sim`.
    #[arg(long, value_name = "WORLD")]
    pub real: Option<String>,

    /// α, the smoothing of GAT's action transformation g in gat-arm, gat-walk-linear and
    /// gat-walk-engine, in [0, 1] (default: 1 on gat-arm, 0.5 on the walks). The baselines do
    /// not use it.
    #[arg(long, value_name = "ALPHA")]
    pub alpha: Option<f64>,

    /// Which real trajectories GAT's forward model f is fitted on in gat-arm, gat-walk-linear
    /// and gat-walk-engine: current (the current policy's, Algorithm 5; the default) or all
    /// (every real trajectory the run has used so far).
    #[arg(long, value_name = "DATA")]
    pub real_data: Option<RealData>,

    /// GAT's grounding models' candidate classes in gat-arm, gat-walk-linear and
    /// gat-walk-engine, chosen on held-out episodes: linear, per-joint-linear and
    /// mlp:LAYERSxWIDTH, comma-separated, as in `ripe gat` (default: linear; per-joint-linear
    /// on gat-walk-engine).
    #[arg(long, value_delimiter = ',', value_name = "MODEL,...")]
    pub models: Option<Vec<ModelSpec>>,

    /// σ (rad) of the current policy's actions while GAT collects its grounding data in
    /// gat-arm, gat-walk-linear and gat-walk-engine, where larger than its own (default: 0.05
    /// on gat-arm, 0.02 on gat-walk-engine; on gat-walk-linear the policy's own σ).
    #[arg(long, value_name = "SIGMA")]
    pub grounding_std: Option<f64>,
}

/// Runs `ripe experiment`.
pub fn run(args: ExperimentArgs) -> anyhow::Result<()> {
    let mut config = args.name.default_config();
    config.seed = args.seed;
    if let Some(k) = args.trials {
        config.trials = k;
    }
    if let Some(sizes) = args.sizes {
        config.sizes = sizes;
    }
    if let Some(n) = args.truth_episodes {
        config.truth_episodes = n;
    }
    config.iterations = args.iterations.or(config.iterations);
    config.step_size = args.step_size.or(config.step_size);
    config.alpha = args.alpha;
    config.real_data = args.real_data;
    config.models = args.models;
    config.grounding_std = args.grounding_std;
    if let Some(world) = &args.real {
        config.real = Some(World::named_or_read(world)?);
    }
    let start = std::time::Instant::now();
    let result = experiments::run(args.name, &config, &mut |line| eprintln!("{line}"))?;
    let written = experiments::write(&result, &args.out)
        .with_context(|| format!("writing the results to {}", args.out.display()))?;
    for path in written {
        super::say(path.display())?;
    }
    eprintln!(
        "{} done in {:.1} s",
        args.name,
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
