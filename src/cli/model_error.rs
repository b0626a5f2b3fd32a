//! `ripe model-error LOG... --model lr|pr [--eval-policy FILE]`: the importance-weighted
//! cross-entropy of a regression model on the logged transitions and the model-error bound of
//! Theorem 8.1 (Section 8.3), a diagnostic of when MB-BOOTSTRAP should not be trusted.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use ripe::models::Basis;
use ripe::models::model_error::{ModelErrorOptions, ModelErrorReport, model_error};
use ripe::policy::PolicySpec;

use super::{Format, LogArgs, num};

/// Arguments of `ripe model-error`.
#[derive(Debug, Args)]
#[command(
    after_help = "Estimated: Ĉ = (1/m) Σ_j Σ_t ρ_t·(−ln P̂(s_{t+1}|s_t, a_t)), the \
per-decision importance-weighted negative log-likelihood of the model (ρ_t = Π_{k≤t} π_e/π_b), \
and Ŵ = (1/m) Σ_j Σ_t ρ_t. Theorem 8.1 / Corollary 8.1 of Hanna (2019): |v(π_e, M̂) − v(π_e, M)| \
≤ 2√2·L·r_max·√KL with KL = Ĉ − (the ρ-weighted entropy of the true transitions) + ε_0. The \
true entropy is unknown: --entropy h (per transition, the same at every (s, a)) gives KL̂ = Ĉ − \
h·Ŵ and the bound; without it the cross-entropy bound 2√2·L·r_max·√Ĉ is printed, an upper bound \
only for discrete states. ε_0 (initial states) is not estimated."
)]
pub struct ModelErrorArgs {
    #[command(flatten)]
    pub log: LogArgs,

    /// The regression model: lr (linear-Gaussian on [1, s, a]) or pr (1, x², x³ of each state
    /// feature x, and the actions).
    #[arg(long, value_name = "MODEL")]
    pub model: String,

    /// π_e as a policy file of any kind, for the weights' π_e(a|s) (default: the eval_prob
    /// column).
    #[arg(long, value_name = "FILE")]
    pub eval_policy: Option<PathBuf>,

    /// r_max, a bound on |reward| (default: the largest |reward| in the log).
    #[arg(long, value_name = "R")]
    pub r_max: Option<f64>,

    /// h, the differential entropy (nats) of the true transition density, the same at every
    /// (s, a), per transition; e.g. Σ_j ½ ln(2πe σ_j²) for additive Gaussian noise.
    #[arg(long, value_name = "H", allow_hyphen_values = true)]
    pub entropy: Option<f64>,

    /// Horizon L (default: the log's ripe.horizon, else the longest episode).
    #[arg(long, value_name = "L")]
    pub horizon: Option<usize>,

    /// Output format (table or json).
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// Runs `ripe model-error`.
pub fn run(args: ModelErrorArgs) -> anyhow::Result<()> {
    if args.format == Format::Csv {
        return Err(ripe::Error::usage("ripe model-error prints --format table or json").into());
    }
    let basis: Basis = args.model.parse()?;
    let policy = args
        .eval_policy
        .as_ref()
        .map(|p| {
            let spec = PolicySpec::read(p)
                .with_context(|| format!("reading --eval-policy {}", p.display()))?;
            spec.to_policy()
                .map_err(|m| ripe::Error::usage(format!("invalid evaluation policy: {m}")))
                .with_context(|| format!("reading --eval-policy {}", p.display()))
        })
        .transpose()?;
    let mut options = ModelErrorOptions::new(basis);
    options.r_max = args.r_max;
    options.entropy = args.entropy;
    options.horizon = args.horizon;
    options.batch_size = args.log.batch_size;
    let needs = ripe::io::Needs {
        state: true,
        action: true,
        behavior_prob: true,
        ..ripe::io::Needs::default()
    };
    let log = args.log.open(needs)?;
    let report = model_error(&log, policy.as_deref(), &options)?;
    let text = match args.format {
        Format::Json => serde_json::to_string_pretty(&report)? + "\n",
        _ => table(&report),
    };
    std::io::stdout().lock().write_all(text.as_bytes())?;
    Ok(())
}

fn table(r: &ModelErrorReport) -> String {
    let mut out = format!(
        "{} episodes, {} transitions, L = {}\nmodel: {}\n\n",
        r.episodes, r.transitions, r.horizon, r.model
    );
    let mut line = |name: &str, value: String| out += &format!("{name:<58}{value:>14}\n");
    line(
        "C: rho_t-weighted cross-entropy (estimated)",
        num(r.cross_entropy),
    );
    line("   its standard error", num(r.cross_entropy_se));
    line(
        "W: rho_t-weighted transitions per episode (estimated)",
        num(r.weighted_transitions),
    );
    line(
        "C_L: trajectory-weighted cross-entropy (Cor. 8.2 form)",
        num(r.cross_entropy_trajectory),
    );
    line("mean -ln P per transition (unweighted)", num(r.mean_nll));
    line("largest rho_t", num(r.max_rho));
    line("r_max", num(r.r_max));
    line(
        "cross-entropy bound 2*sqrt(2)*L*r_max*sqrt(max(C, 0))",
        num(r.bound_cross_entropy),
    );
    if let (Some(h), Some(kl), Some(b)) = (r.entropy, r.kl, r.bound) {
        line("h: entropy of the true transitions (given)", num(h));
        line("KL = max(C - h*W, 0) (plug-in estimate)", num(kl));
        line(
            "bound 2*sqrt(2)*L*r_max*sqrt(KL) (plug-in estimate)",
            num(b),
        );
    }
    out += &format!("\nr_max: {}\n", r.r_max_source);
    for n in &r.notes {
        out += &format!("{n}\n");
    }
    out
}
