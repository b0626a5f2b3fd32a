//! `ripe estimate LOG...`: every estimator of v(π_e), as a table, JSON or CSV.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use ripe::estimate::{EstimateOptions, EstimateReport, estimate};
use ripe::estimators::EstimatorKind;

use super::{BehaviorArgs, EvalPolicyFile, Format, LogArgs, ModelArgs, num};

/// Arguments of `ripe estimate`.
#[derive(Debug, Args)]
#[command(
    after_help = "Estimators: is (ordinary, trajectory-wise importance sampling), wis, pdis, pdwis, dr, wdr, \
mb (model-based), on_policy_mc. DR, WDR and MB need --eval-policy: with discrete states and actions they use the tabular model (a tabular, \
softmax or one-hot linear_softmax file), with real (vector) ones a regression model (--model lr or pr; the \
values come from model episodes); the others need --eval-policy, of any kind (evaluated at every logged step), \
or an eval_prob column. Conventions: Section 2.2.3 of Hanna (2019); \
see schemas/trajectory.md."
)]
pub struct EstimateArgs {
    #[command(flatten)]
    pub log: LogArgs,

    /// π_e as a policy file of any kind (schemas/policy.schema.json), evaluated at every logged
    /// step; without it the log's eval_prob column.
    #[arg(long, value_name = "FILE")]
    pub eval_policy: Option<PathBuf>,

    /// Estimators to run: all, or a comma-separated list (is,wis,pdis,pdwis,dr,wdr,mb,on_policy_mc).
    #[arg(long, default_value = "all", value_name = "LIST")]
    pub estimators: String,

    /// Discount γ (default: the log's ripe.gamma, else 1).
    #[arg(long, value_name = "G")]
    pub gamma: Option<f64>,

    /// Horizon L (default: the log's ripe.horizon, else the longest episode).
    #[arg(long, value_name = "L")]
    pub horizon: Option<usize>,

    #[command(flatten)]
    pub behavior: BehaviorArgs,

    #[command(flatten)]
    pub model: ModelArgs,

    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// Runs `ripe estimate`.
pub fn run(args: EstimateArgs) -> anyhow::Result<()> {
    let estimators = EstimatorKind::parse_list(&args.estimators)?;
    let eval = EvalPolicyFile::load(args.eval_policy.as_ref())?;
    let options = EstimateOptions {
        estimators,
        eval_policy: eval.table(),
        gamma: args.gamma,
        horizon: args.horizon,
        batch_size: args.log.batch_size,
        behavior: args.behavior.behavior()?,
        training: args.behavior.training.training(),
        model: args.model.options(&eval, args.behavior.training.seed)?,
    };
    let log = args.log.open(options.needs())?;
    let report = estimate(&log, &options)?;
    let text = match args.format {
        Format::Json => serde_json::to_string_pretty(&report)? + "\n",
        Format::Csv => csv(&report),
        Format::Table => table(&report),
    };
    std::io::stdout().lock().write_all(text.as_bytes())?;
    Ok(())
}

fn csv(report: &EstimateReport) -> String {
    let mut out = String::from("estimator,estimate,std_error\n");
    for (name, value) in &report.estimates {
        let se = report
            .diagnostics
            .std_errors
            .get(name)
            .map(|s| format!("{s:?}"))
            .unwrap_or_default();
        out += &format!("{name},{value:?},{se}\n");
    }
    out
}

fn table(report: &EstimateReport) -> String {
    let d = &report.diagnostics;
    let mut out = format!(
        "{} episodes, {} steps, L = {} ({}), gamma = {} ({})\n\n",
        d.episodes, d.steps, d.horizon, d.horizon_source, d.gamma, d.gamma_source
    );
    out += &format!(
        "{:<14}{:>14}{:>14}\n",
        "estimator", "estimate", "std. error"
    );
    for kind in EstimatorKind::ALL {
        if let Some(v) = report.estimates.get(kind.name()) {
            let se = d
                .std_errors
                .get(kind.name())
                .map(|s| num(*s))
                .unwrap_or_else(|| "-".into());
            out += &format!("{:<14}{:>14}{:>14}\n", kind.name(), num(*v), se);
        }
    }
    out += "\n";
    if let Some(ess) = d.effective_sample_size {
        out += &format!(
            "effective sample size   {} of {} episodes\n",
            num(ess),
            d.episodes
        );
    }
    if let (Some(w), Some(share)) = (d.max_weight, d.max_weight_share) {
        out += &format!(
            "largest weight          {} ({:.2}% of the total)\n",
            num(w),
            100.0 * share
        );
    }
    if let Some(z) = d.zero_weight_episodes.filter(|&z| z > 0) {
        out += &format!("zero-weight episodes    {z}\n");
    }
    if let Some(m) = &d.model {
        out += &format!("model                   {m}\n");
    }
    if let (Some(pairs), Some(rare)) = (d.model_pairs, d.rare_pair_share) {
        out += &format!(
            "model (s,a) pairs       {pairs}, {:.1}% seen once\n",
            100.0 * rare
        );
    }
    if let Some(v) = d.true_value {
        out += &format!("true value (metadata)   {}\n", num(v));
    }
    if let Some(src) = &report.input.eval_source {
        out += &format!("pi_e from               {src}\n");
    }
    if let Some(src) = &report.input.behavior_source {
        out += &format!("pi_b from               {src}\n");
    }
    if let Some(fit) = &d.behavior_fit {
        out += &format!(
            "pi_D                    {}, log-likelihood {} ({} per step)\n",
            fit.describe(),
            num(fit.log_likelihood()),
            num(fit.log_likelihood() / fit.steps().max(1) as f64)
        );
    }
    for (name, why) in &d.unavailable {
        out += &format!("not run: {name}: {why}\n");
    }
    out
}
