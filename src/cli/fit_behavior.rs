//! `ripe fit-behavior LOG... -o FILE`: the empirical behavior policy π_D of eq. (5.1) as a
//! policy file, with its log-likelihood.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use ripe::ris::fit::{FitOptions, fit_behavior, fit_needs};
use ripe::ris::{BehaviorClass, Window};

use super::{LogArgs, num};

/// Arguments of `ripe fit-behavior`.
#[derive(Debug, Args)]
#[command(
    after_help = "Counts (discrete actions) give a tabular policy: pi_D(a|s) = c(s,a)/c(s), a state never \
logged gets the uniform row. Real actions give a gaussian_linear policy by least squares. Fit on a \
separate log with --smoothing 1 for the 'independent estimate' of Section 5.5.2.1, or on both logs \
for the 'extra-data estimate', and pass the file to ripe estimate --behavior-policy."
)]
pub struct FitBehaviorArgs {
    #[command(flatten)]
    pub log: LogArgs,

    /// Where to write the policy file.
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,

    /// History length n; only 0 gives a policy over states.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub n: usize,

    /// π_D's class: auto (counts for discrete actions, linear:2 for real ones), counts,
    /// linear:DEGREE, or mlp:LAYERSxWIDTH (a tanh MLP mean by gradient descent, e.g. mlp:2x64).
    #[arg(long, default_value = "auto", value_name = "CLASS")]
    pub behavior_model: String,

    /// Laplace smoothing α for counts: (c(s,a) + α) / (c(s) + α|A|).
    #[arg(long, value_name = "ALPHA")]
    pub smoothing: Option<f64>,

    /// |A| (default: the largest logged action id + 1).
    #[arg(long, value_name = "N")]
    pub num_actions: Option<usize>,

    /// Print the summary as JSON (with the MLP's loss curves).
    #[arg(long)]
    pub json: bool,

    #[command(flatten)]
    pub training: super::TrainingArgs,
}

/// Runs `ripe fit-behavior`.
pub fn run(args: FitBehaviorArgs) -> anyhow::Result<()> {
    let class: BehaviorClass = args.behavior_model.parse()?;
    let log = args.log.open(fit_needs())?;
    let options = FitOptions {
        window: Window::Steps(args.n),
        class,
        smoothing: args.smoothing,
        num_actions: args.num_actions,
        batch_size: args.log.batch_size,
        training: args.training.training(),
        ..FitOptions::default()
    };
    let file = fit_behavior(&log, &options)?;
    file.policy.save(&args.output)?;
    let text = if args.json {
        serde_json::to_string_pretty(&file.summary)? + "\n"
    } else {
        let (steps, ll, what) = (
            file.summary.steps(),
            file.summary.log_likelihood(),
            file.summary.describe(),
        );
        format!(
            "wrote {} ({})\n{what}; {steps} steps; log-likelihood {} ({} per step)\n",
            args.output.display(),
            file.policy.kind(),
            num(ll),
            num(ll / steps.max(1) as f64)
        )
    };
    std::io::stdout().lock().write_all(text.as_bytes())?;
    Ok(())
}
