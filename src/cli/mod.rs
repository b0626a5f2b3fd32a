//! The `ripe` command line: one file per subcommand, each parsing its arguments, calling the
//! library and printing. No logic lives here.

pub mod bound;
pub mod diagnose;
pub mod estimate;
pub mod experiment;
pub mod fit_behavior;
pub mod gat;
pub mod generate;
pub mod inspect;
pub mod learn;
pub mod learn_bpg;
pub mod learn_pps;
pub mod learn_sec;
pub mod model_error;
pub mod output;
pub mod plot_rollout;
pub mod policies;
pub mod truth;
pub mod weights;

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Parser, Subcommand, ValueEnum};
use ripe::estimate::Behavior;
use ripe::io::{ColumnMap, LogSet, Needs};
use ripe::models::{ModelClass, ModelOptions};
use ripe::policy::{PolicySpec, TabularPolicy};
use ripe::ris::mlp::MlpTraining;
use ripe::ris::{BehaviorClass, Weighting};
use ripe::weights::EvalPolicy;

/// ripe: how good would this untested policy be, and how sure are we?
#[derive(Debug, Parser)]
#[command(name = "ripe", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// Worker threads (default: one per core). Results do not depend on it.
    #[arg(long, global = true, value_name = "N")]
    pub threads: Option<usize>,

    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Estimate v(π_e) from logged trajectories with IS, WIS, PDIS, PDWIS, DR, WDR, MB, MC.
    Estimate(estimate::EstimateArgs),
    /// A high-confidence lower bound on v(π_e): bootstrap, BCa, t, Hoeffding, Bernstein (Ch. 8).
    Bound(bound::BoundArgs),
    /// Fit the empirical behavior policy π_D of a log (Chapter 5) and write it as a policy file.
    FitBehavior(fit_behavior::FitBehaviorArgs),
    /// Add importance weights (ratio, rho, log_rho) to a log, as Parquet or Arrow IPC.
    Weights(weights::WeightsArgs),
    /// Summarise a log: schema, episodes, lengths, rewards, states, actions, probabilities.
    Inspect(inspect::InspectArgs),
    /// Generate a log from one of the dissertation's domains, with the truth of v(π_e).
    Generate(generate::GenerateArgs),
    /// The true v(π) of a policy in a domain: exact, or Monte Carlo with its standard error.
    Truth(truth::TruthArgs),
    /// Write every domain's default policies, and the grid world's π1 and π2, with recipes.
    Policies(policies::PoliciesArgs),
    /// Theorem 8.1's model-error bound: the importance-weighted NLL of a regression model.
    ModelError(model_error::ModelErrorArgs),
    /// Rerun an experiment (Figs. 5.4–5.8, 8.2–8.3): results per dataset size as CSV, SVG, summary.
    Experiment(experiment::ExperimentArgs),
    /// Learn online, writing what was sampled as logs: behavior policy gradient (Ch. 3),
    /// off-policy policy gradient and parallel policy search (Ch. 4), SEC (Ch. 6).
    #[command(subcommand)]
    Learn(learn::LearnCommand),
    /// Draw a NAO joint's command and position over time in sim and real, as SVG (Fig. 7.6).
    PlotRollout(plot_rollout::PlotRolloutArgs),
    /// Grounded simulator learning (Algorithm 5, Ch. 7): GAT, No Ground or NOISE-ENVELOPE
    /// from a simulator world to a real one, evaluated in real.
    Gat(gat::GatArgs),
    /// Where a simulator and measured logs disagree: name the missing effect, add it to the
    /// model, and show the gap shrink on held-out episodes.
    Diagnose(diagnose::DiagnoseArgs),
}

/// Arguments every command that reads a log takes.
#[derive(Debug, Args)]
pub struct LogArgs {
    /// Parquet files, folders of them, or glob patterns, one row per step.
    #[arg(required = true, value_name = "LOG")]
    pub logs: Vec<PathBuf>,

    /// Read canonical column NAME from the file's column SOURCE (repeatable),
    /// e.g. --column behavior_prob=pscore --column episode=mdp_id.
    #[arg(long = "column", value_name = "NAME=SOURCE")]
    pub columns: Vec<String>,

    /// Rows per decoded batch.
    #[arg(long, default_value_t = ripe::io::scan::DEFAULT_BATCH_SIZE, value_name = "ROWS", hide = true)]
    pub batch_size: usize,
}

impl LogArgs {
    /// Opens the log, checking the columns `needs` asks for.
    pub fn open(&self, needs: Needs) -> anyhow::Result<LogSet> {
        let map = ColumnMap::parse(&self.columns)?;
        Ok(LogSet::open(&self.logs, map, needs)?)
    }
}

/// How the weights get π_b: every command that importance-weights takes these.
#[derive(Debug, Args)]
pub struct BehaviorArgs {
    /// π_b of the weights: ois (the behavior_prob column), ris:N (regression importance
    /// sampling: π_D fitted on this log, each action conditioned on the N previous steps;
    /// ris = ris:0) or ris:full (the whole history).
    #[arg(long, default_value = "ois", value_name = "WEIGHTS")]
    pub weights: String,

    /// π_D's class for ris:N: auto (counts for discrete actions, linear:2 for real ones),
    /// counts, linear:DEGREE (a Gaussian with a mean linear in polynomial features of the
    /// state, by least squares), or mlp:LAYERSxWIDTH (a Gaussian with a tanh MLP mean, by
    /// gradient descent with early stopping on held-out episodes).
    #[arg(long, default_value = "auto", value_name = "CLASS")]
    pub behavior_model: String,

    /// π_b as a policy file instead of the behavior_prob column: a known π_b, or a π_D that
    /// `ripe fit-behavior` fitted on other data.
    #[arg(long, value_name = "FILE")]
    pub behavior_policy: Option<PathBuf>,

    #[command(flatten)]
    pub training: TrainingArgs,
}

/// Gradient descent for `--behavior-model mlp:…`.
#[derive(Debug, Args)]
pub struct TrainingArgs {
    /// The most full-batch Adam steps.
    #[arg(long, default_value_t = MlpTraining::default().max_steps, value_name = "N")]
    pub max_steps: usize,

    /// Adam's step size.
    #[arg(long, default_value_t = MlpTraining::default().learning_rate, value_name = "RATE")]
    pub learning_rate: f64,

    /// Share of the episodes held out for validation and early stopping.
    #[arg(long, default_value_t = MlpTraining::default().validation, value_name = "SHARE")]
    pub validation: f64,

    /// Stop after this many steps without a lower validation loss (the best is kept).
    #[arg(long, default_value_t = MlpTraining::default().patience, value_name = "N")]
    pub patience: usize,

    /// Seeds the initial weights and the split.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,
}

impl TrainingArgs {
    /// The library's training settings.
    pub fn training(&self) -> MlpTraining {
        MlpTraining {
            max_steps: self.max_steps,
            learning_rate: self.learning_rate,
            validation: self.validation,
            patience: self.patience,
            seed: self.seed,
            ..MlpTraining::default()
        }
    }
}

impl BehaviorArgs {
    /// The library's choice of π_b.
    pub fn behavior(&self) -> anyhow::Result<Behavior> {
        let weighting: Weighting = self.weights.parse()?;
        let class: BehaviorClass = self.behavior_model.parse()?;
        match (&self.behavior_policy, weighting) {
            (Some(path), Weighting::Ois) => {
                let spec = PolicySpec::read(path)
                    .with_context(|| format!("reading --behavior-policy {}", path.display()))?;
                Ok(Behavior::Policy(spec))
            }
            (Some(_), Weighting::Ris(_)) => Err(ripe::Error::usage(
                "--behavior-policy and --weights ris:* both choose π_b: give one",
            )
            .into()),
            (None, Weighting::Ois) => Ok(Behavior::Logged),
            (None, Weighting::Ris(window)) => Ok(Behavior::Ris { window, class }),
        }
    }
}

/// Output formats of the reporting commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// A readable table.
    Table,
    /// One JSON object.
    Json,
    /// Comma-separated values.
    Csv,
}

/// Loads `--eval-policy` for the weights.
pub fn load_policy(path: Option<&PathBuf>) -> anyhow::Result<Option<EvalPolicy>> {
    Ok(EvalPolicyFile::load(path)?.policy)
}

/// The model of DR, WDR and MB: every command that runs them takes these.
#[derive(Debug, Args)]
pub struct ModelArgs {
    /// The model of DR, WDR and MB: auto (tabular for integer states and actions, lr for
    /// vectors), tabular, lr (linear-Gaussian regression on [1, s, a]) or pr (regression on
    /// 1, x², x³ of each state feature x, and the actions).
    #[arg(long, default_value = "auto", value_name = "MODEL")]
    pub model: String,

    /// Model episodes per q̂(s, a, t) and v̂(s, t) of a regression model (DR, WDR, MB).
    #[arg(long, default_value_t = ModelOptions::default().value_samples, value_name = "K")]
    pub value_samples: usize,

    /// Model episodes per v̂(π_e, M̂) of MB-BOOTSTRAP with a regression model. Their Monte
    /// Carlo error is part of the bound's spread (each resample redraws their returns): more
    /// rollouts, a tighter bound, in proportional time.
    #[arg(long, default_value_t = ModelOptions::default().rollouts, value_name = "R")]
    pub rollouts: usize,
}

impl ModelArgs {
    /// The options, with π_e's policy file and the seed of the model episodes.
    pub fn options(&self, eval: &EvalPolicyFile, seed: u64) -> anyhow::Result<ModelOptions> {
        Ok(ModelOptions {
            class: self.model.parse::<ModelClass>()?,
            eval_policy: eval.spec.clone(),
            value_samples: self.value_samples,
            rollouts: self.rollouts,
            seed,
        })
    }
}

/// `--eval-policy FILE`: the file itself (any kind: the weights evaluate it at the logged steps,
/// a regression model acts with it), and its table when it is of a tabular kind (the tabular
/// model needs π_e(a|s) for every state and action).
#[derive(Debug, Default)]
pub struct EvalPolicyFile {
    /// The policy: a table when the file is of a tabular kind.
    pub policy: Option<EvalPolicy>,
    /// The file.
    pub spec: Option<PolicySpec>,
}

impl EvalPolicyFile {
    /// Reads and checks `path` (none: no policy).
    pub fn load(path: Option<&PathBuf>) -> anyhow::Result<Self> {
        let Some(p) = path else {
            return Ok(EvalPolicyFile::default());
        };
        let spec = PolicySpec::read(p)
            .with_context(|| format!("reading --eval-policy {}", p.display()))?;
        let policy = EvalPolicy::from_spec(&spec)
            .map_err(|m| ripe::Error::data(ripe::Location::file(p), format!("invalid policy: {m}")))
            .with_context(|| format!("reading --eval-policy {}", p.display()))?;
        Ok(EvalPolicyFile {
            policy: Some(policy),
            spec: Some(spec),
        })
    }

    /// The table, when the file is of a tabular kind.
    pub fn table(&self) -> Option<TabularPolicy> {
        match &self.policy {
            Some(EvalPolicy::Table(t)) => Some(t.clone()),
            _ => None,
        }
    }
}

/// Writes `text` and a newline to standard output; a closed pipe is an error that `main`
/// turns into exit 0, not a panic.
pub fn say(text: impl std::fmt::Display) -> anyhow::Result<()> {
    use std::io::Write;
    writeln!(std::io::stdout().lock(), "{text}")?;
    Ok(())
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    if let Some(n) = cli.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .context("starting the thread pool")?;
    }
    match cli.command {
        Command::Estimate(args) => estimate::run(args),
        Command::Bound(args) => bound::run(args),
        Command::FitBehavior(args) => fit_behavior::run(args),
        Command::Weights(args) => weights::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Generate(args) => generate::run(args),
        Command::Truth(args) => truth::run(args),
        Command::Policies(args) => policies::run(args),
        Command::ModelError(args) => model_error::run(args),
        Command::Experiment(args) => experiment::run(args),
        Command::Learn(command) => learn::run(command),
        Command::PlotRollout(args) => plot_rollout::run(args),
        Command::Gat(args) => gat::run(args),
        Command::Diagnose(args) => diagnose::run(args),
    }
}

/// Formats a number for a table: up to 6 significant digits, plain notation where readable.
pub fn num(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else if (1e-4..1e7).contains(&x.abs()) {
        let digits = (6 - (x.abs().log10().floor() as i32 + 1)).clamp(0, 10) as usize;
        format!("{x:.digits$}")
    } else {
        format!("{x:.4e}")
    }
}
