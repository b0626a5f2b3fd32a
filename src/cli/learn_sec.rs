//! `ripe learn sec --domain D [--estimator mc,sec,…] --out DIR`: batch policy gradient with the
//! Monte Carlo gradient (Algorithm 1) or the sampling error corrected one (Algorithm 4), K
//! trials, writing `learning.csv`, the figures and `summary.md` as `ripe experiment sec-*` does.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use ripe::experiments::sec::{SecOptions, run as learn};
use ripe::experiments::trials::Scale;
use ripe::experiments::{self, Experiment};

/// The domains of Section 6.4.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SecDomain {
    /// The 4×4 `gridworld-pg`, tabular softmax, π_φ by counts (Section 6.4.1.1).
    Gridworld,
    /// The 6×8-cell `mountain-car`, tabular softmax, π_φ by counts (Section 6.4.1.2).
    MountainCar,
    /// The `lds`, linear-Gaussian π_θ, π_φ by least squares (Section 6.4.1.3).
    Lds,
    /// `cartpole`, a 2 × 32 softmax network, π_φ a network or a linear model on its last
    /// hidden layer (Section 6.4.1.4).
    Cartpole,
}

/// Arguments of `ripe learn sec`.
#[derive(Debug, Args)]
pub struct SecArgs {
    /// The domain.
    #[arg(long, value_enum)]
    pub domain: SecDomain,

    /// Estimators, comma-separated: mc (Monte Carlo), sec, independent (π_φ from a second
    /// batch), random (normal weights of SEC's mean and spread), the last two in the grid
    /// world only; in Cart Pole sec-network and sec-linear (default: all the domain's).
    #[arg(long, value_delimiter = ',', value_name = "NAME,...")]
    pub estimator: Option<Vec<String>>,

    /// Batch size m: trajectories (grid world 10, Mountain Car 100), steps for the LDS (1000)
    /// and Cart Pole (200).
    #[arg(long, value_name = "M")]
    pub batch: Option<u64>,

    /// Iterations (default: grid world 100, Mountain Car 1000, LDS 200, Cart Pole 250).
    #[arg(long, value_name = "N")]
    pub iterations: Option<usize>,

    /// Normalised gradient steps of length α in place of the domain's default step (the grid
    /// world and Mountain Car: normalised steps, α = 1; the LDS and Cart Pole: TRPO).
    #[arg(long, value_name = "ALPHA", conflicts_with = "max_kl")]
    pub step_size: Option<f64>,

    /// TRPO steps with KL bound ε in place of the domain's default step (the LDS: 0.01, Cart
    /// Pole: 0.001, as in Sections 6.4.1.3–6.4.1.4).
    #[arg(long, value_name = "EPS")]
    pub max_kl: Option<f64>,

    /// TRPO steps on the standardised returns-to-go, without the linear value baseline.
    #[arg(long)]
    pub no_baseline: bool,

    /// Independent trials, each with its own seed.
    #[arg(long, default_value_t = 1, value_name = "K")]
    pub trials: usize,

    /// The seed every trial derives from.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,

    /// The folder for learning.csv, the figures and summary.md (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// Runs `ripe learn sec`.
pub fn run(args: SecArgs) -> anyhow::Result<()> {
    let experiment = match args.domain {
        SecDomain::Gridworld => Experiment::SecGridworld,
        SecDomain::MountainCar => Experiment::SecMountainCar,
        SecDomain::Lds => Experiment::SecLds,
        SecDomain::Cartpole => Experiment::SecCartpole,
    };
    let default = experiment.default_config();
    let scale = Scale {
        sizes: args.batch.map_or(vec![default.sizes[0]], |m| vec![m]),
        trials: args.trials,
        seed: args.seed,
    };
    if scale.trials == 0 || scale.sizes[0] == 0 {
        return Err(ripe::Error::usage("--trials and --batch must be at least 1").into());
    }
    let options = SecOptions {
        iterations: args.iterations,
        estimators: args.estimator,
        step_size: args.step_size,
        max_kl: args.max_kl,
        no_baseline: args.no_baseline,
    };
    let result = learn(experiment, &scale, &options, &mut |line| {
        eprintln!("{line}")
    })?;
    let written = experiments::write(&result, &args.out)
        .with_context(|| format!("writing the results to {}", args.out.display()))?;
    for path in written {
        super::say(path.display())?;
    }
    Ok(())
}
