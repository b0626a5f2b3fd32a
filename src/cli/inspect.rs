//! `ripe inspect LOG...`: schema, episodes, lengths, rewards, states, actions, probabilities.

use std::io::Write;

use clap::Args;
use ripe::inspect::{InspectReport, ValueCounts, inspect};
use ripe::io::Needs;

use super::{Format, LogArgs, num};

/// Arguments of `ripe inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    #[command(flatten)]
    pub log: LogArgs,

    /// Output format (table or json).
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// Runs `ripe inspect`.
pub fn run(args: InspectArgs) -> anyhow::Result<()> {
    let log = args.log.open(Needs::default())?;
    let report = inspect(&log)?;
    let text = match args.format {
        Format::Json | Format::Csv => serde_json::to_string_pretty(&report)? + "\n",
        Format::Table => table(&report),
    };
    std::io::stdout().lock().write_all(text.as_bytes())?;
    Ok(())
}

fn range(r: Option<(f64, f64)>) -> String {
    r.map(|(a, b)| format!("{} .. {}", num(a), num(b)))
        .unwrap_or_else(|| "-".into())
}

fn counts(label: &str, c: &Option<ValueCounts>) -> String {
    match c {
        None => String::new(),
        Some(c) => {
            let top: Vec<String> = c
                .top
                .iter()
                .take(8)
                .map(|(v, n)| format!("{v}:{n}"))
                .collect();
            format!(
                "{label:<16}{} distinct in {}..={}; most frequent {}\n",
                c.distinct,
                c.range.0,
                c.range.1,
                top.join(" ")
            )
        }
    }
}

fn table(r: &InspectReport) -> String {
    let mut out = String::new();
    for f in &r.files {
        out += &format!(
            "file            {} ({} rows, {} row groups)\n",
            f.path, f.rows, f.row_groups
        );
    }
    out += "columns\n";
    for (canonical, source, ty) in &r.schema {
        let named = if canonical == source {
            String::new()
        } else {
            format!(" <- {source}")
        };
        out += &format!("  {canonical:<14}{ty}{named}\n");
    }
    out += &format!(
        "episodes        {} ({} terminal)\n",
        r.episodes, r.terminal_episodes
    );
    out += &format!("steps           {}\n", r.steps);
    out += "episode lengths\n";
    let buckets = bucket(&r.length_histogram);
    let max = buckets.iter().map(|b| b.1).max().unwrap_or(1).max(1);
    for (label, n) in buckets {
        let bar = "#".repeat(((n as f64 / max as f64) * 40.0).ceil() as usize);
        out += &format!("  {label:>9} {n:>9} {bar}\n");
    }
    out += &format!(
        "reward          {} (mean {})\n",
        range(r.reward_range),
        r.reward_mean.map(num).unwrap_or_default()
    );
    out += &format!("behavior_prob   {}\n", range(r.behavior_prob_range));
    if r.eval_prob_range.is_some() {
        out += &format!("eval_prob       {}\n", range(r.eval_prob_range));
    }
    out += &counts("states", &r.states);
    out += &counts("actions", &r.actions);
    for (k, v) in &r.metadata {
        out += &format!("{k:<23} {v}\n");
    }
    out
}

/// At most 12 rows: single lengths when few, else equal-width ranges.
fn bucket(h: &std::collections::BTreeMap<usize, u64>) -> Vec<(String, u64)> {
    if h.len() <= 12 {
        return h.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    }
    let (lo, hi) = (
        *h.keys().next().unwrap_or(&0),
        *h.keys().last().unwrap_or(&0),
    );
    let width = (hi - lo + 1).div_ceil(12);
    let mut out: Vec<(String, u64)> = Vec::new();
    for (k, v) in h {
        let b = (k - lo) / width;
        let label = format!("{}-{}", lo + b * width, lo + b * width + width - 1);
        match out.last_mut() {
            Some((l, n)) if *l == label => *n += v,
            _ => out.push((label, *v)),
        }
    }
    out
}
