//! `ripe bound LOG...`: a high-confidence lower bound (or two-sided interval) on v(π_e) by the
//! bootstrap, BCa or a concentration inequality, as a table or JSON.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use ripe::bound::{BoundOptions, BoundReport, BoundResult, Method, Range, bound};
use ripe::estimate::EstimateOptions;

use super::{BehaviorArgs, EvalPolicyFile, Format, LogArgs, ModelArgs, num};

/// Arguments of `ripe bound`.
#[derive(Debug, Args)]
#[command(
    after_help = "Methods: bootstrap:EST (the percentile bootstrap, Algorithm 6 of Hanna \
(2019); EST one of is, wis, pdis, pdwis, dr, wdr, mb; dr, wdr and mb need --eval-policy, and use the tabular \
model on discrete states and actions, a regression model (--model lr or pr) on real ones; bootstrap:wdr is WDR-BOOTSTRAP, Algorithm 8, also wdr-bootstrap; bootstrap:mb is \
MB-BOOTSTRAP, Algorithm 7, a model rebuilt on every resample, also mb-bootstrap), bca:EST (bias-corrected and accelerated), student-t:EST, hoeffding:EST and \
bernstein:EST (EST one of is, pdis, dr: bounds on the mean of the per-episode terms; hoeffding and \
bernstein need --range). All bootstrap methods of one call share the same resamples."
)]
pub struct BoundArgs {
    #[command(flatten)]
    pub log: LogArgs,

    /// The method, e.g. bootstrap:pdis.
    #[arg(long, value_name = "METHOD", conflicts_with = "methods")]
    pub method: Option<String>,

    /// Several methods, comma-separated, e.g. bootstrap:wis,bca:is,hoeffding:is.
    #[arg(long, value_name = "LIST")]
    pub methods: Option<String>,

    /// δ: the bound holds with probability at least 1 − δ.
    #[arg(long, default_value_t = 0.05, value_name = "DELTA")]
    pub delta: f64,

    /// b, the bootstrap resamples.
    #[arg(long, default_value_t = 2000, value_name = "B")]
    pub resamples: usize,

    /// π_e as a policy file of any kind (schemas/policy.schema.json), evaluated at every logged
    /// step; without it the log's eval_prob column.
    #[arg(long, value_name = "FILE")]
    pub eval_policy: Option<PathBuf>,

    /// Discount γ (default: the log's ripe.gamma, else 1).
    #[arg(long, value_name = "G")]
    pub gamma: Option<f64>,

    /// Horizon L (default: the log's ripe.horizon, else the longest episode).
    #[arg(long, value_name = "L")]
    pub horizon: Option<usize>,

    /// A two-sided 1 − δ interval [lower, upper] instead of a lower bound.
    #[arg(long)]
    pub two_sided: bool,

    /// The range [A, B] of every per-episode term, for hoeffding and bernstein.
    #[arg(long, value_name = "A,B", allow_hyphen_values = true)]
    pub range: Option<String>,

    /// π_b of the weights; its --seed also seeds the resamples.
    #[command(flatten)]
    pub behavior: BehaviorArgs,

    #[command(flatten)]
    pub model: ModelArgs,

    /// Output format (table or json).
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// Parses `--range A,B`.
fn parse_range(text: &str) -> anyhow::Result<Range> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let bad = || ripe::Error::usage(format!("--range {text:?}: expected A,B such as 0,1"));
    let [a, b] = parts[..] else {
        return Err(bad().into());
    };
    let (a, b) = (a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?);
    Ok(Range::new(a, b)?)
}

/// Runs `ripe bound`.
pub fn run(args: BoundArgs) -> anyhow::Result<()> {
    let methods = match (&args.method, &args.methods) {
        (Some(m), None) => vec![m.parse::<Method>()?],
        (None, Some(list)) => Method::parse_list(list)?,
        _ => return Err(ripe::Error::usage("give --method METHOD or --methods LIST").into()),
    };
    if args.format == Format::Csv {
        return Err(ripe::Error::usage("ripe bound prints --format table or json").into());
    }
    let mut options = BoundOptions::new(methods);
    options.delta = args.delta;
    options.resamples = args.resamples;
    options.seed = args.behavior.training.seed;
    options.two_sided = args.two_sided;
    options.progress = true;
    options.range = args.range.as_deref().map(parse_range).transpose()?;
    let eval = EvalPolicyFile::load(args.eval_policy.as_ref())?;
    options.estimate = EstimateOptions {
        estimators: options.estimate.estimators.clone(),
        eval_policy: eval.table(),
        gamma: args.gamma,
        horizon: args.horizon,
        batch_size: args.log.batch_size,
        behavior: args.behavior.behavior()?,
        training: args.behavior.training.training(),
        model: args.model.options(&eval, args.behavior.training.seed)?,
    };
    let log = args.log.open(options.estimate_options().needs())?;
    let report = bound(&log, &options)?;
    let text = match args.format {
        Format::Json if report.bounds.len() == 1 => {
            serde_json::to_string_pretty(&report.bounds[0])? + "\n"
        }
        Format::Json => serde_json::to_string_pretty(&report)? + "\n",
        _ => table(&report),
    };
    std::io::stdout().lock().write_all(text.as_bytes())?;
    Ok(())
}

fn table(report: &BoundReport) -> String {
    let mut out = format!(
        "{} episodes, {} steps, gamma = {}\n\n",
        report.episodes, report.steps, report.gamma
    );
    let two_sided = report.bounds.iter().any(|b| b.upper.is_some());
    out += &format!(
        "{:<18}{:>8}{:>10}{:>14}{:>14}",
        "method", "delta", "resamples", "estimate", "lower"
    );
    if two_sided {
        out += &format!("{:>14}", "upper");
    }
    out += "\n";
    for b in &report.bounds {
        out += &row(b);
    }
    let boots: Vec<&BoundResult> = report
        .bounds
        .iter()
        .filter(|b| b.distribution.is_some())
        .collect();
    if !boots.is_empty() {
        out += &format!(
            "\n{:<18}{:>14}{:>14}{:>14}{:>14}{:>11}\n",
            "bootstrap", "mean", "std. dev.", "min", "max", "undefined"
        );
        for b in boots {
            if let Some(d) = b.distribution {
                out += &format!(
                    "{:<18}{:>14}{:>14}{:>14}{:>14}{:>11}\n",
                    b.method,
                    num(d.mean),
                    num(d.std),
                    num(d.min),
                    num(d.max),
                    d.undefined
                );
            }
        }
    }
    for b in &report.bounds {
        if let Some(adj) = b.bca {
            out += &format!("{}: z0 = {}, a = {}\n", b.method, num(adj.z0), num(adj.a));
        }
    }
    out
}

fn row(b: &BoundResult) -> String {
    let resamples = b.resamples.map_or("-".to_string(), |r| r.to_string());
    let mut line = format!(
        "{:<18}{:>8}{:>10}{:>14}{:>14}",
        b.method,
        b.delta,
        resamples,
        num(b.estimate),
        num(b.bound)
    );
    if let Some(u) = b.upper {
        line += &format!("{:>14}", num(u));
    }
    line + "\n"
}
