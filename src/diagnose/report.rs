//! The diagnosis as a report: `report.md`, the same as a self-contained `report.html` (plots
//! inline), `findings.json`, and the SVG plots — residuals by variable before and after, the
//! most affected variable's trace on a held-out episode (measured, original and corrected
//! simulator, command; as Fig. 7.6), and the first round's criterion per candidate.
//!
//! Rendering only: the caller writes the files (atomically) where it wants them.

use std::fmt::Write as _;

use super::localise::VariableResiduals;
use super::replay::{Mode, Replay, Trace};
use super::search::{Diagnosis, Finding, Round};
use super::verify::Errors;
use crate::error::{Error, Result};
use crate::experiments::svg::{Bar, Series, bars, time_series};

/// The most candidates drawn in `criterion.svg`.
const CRITERION_BARS: usize = 12;

/// One block of the report.
#[derive(Debug, Clone, PartialEq)]
enum Block {
    Heading(String),
    Text(String),
    Table(Vec<String>, Vec<Vec<String>>),
    /// A plot: file name and SVG text.
    Plot(String, String),
}

/// `x` with 4 significant digits.
fn num(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor() as i32;
    if (-3..5).contains(&magnitude) {
        let decimals = (3 - magnitude).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.3e}")
    }
}

/// The change from `before` to `after` in percent of `before`.
fn change(before: f64, after: f64) -> String {
    if before.abs() > 0.0 {
        format!("{:+.1}%", 100.0 * (after - before) / before.abs())
    } else {
        "—".into()
    }
}

/// "name = value ± se unit" for each of a finding's parameters.
fn parameters(f: &Finding) -> String {
    f.candidate
        .params
        .iter()
        .zip(&f.fit.params)
        .zip(&f.fit.std_errors)
        .map(|((p, v), se)| {
            let with_se = |factor: f64| {
                let se = se.map_or(String::new(), |s| format!(" ± {}", num(factor * s)));
                format!("{}{se}", num(factor * v))
            };
            let also = p.also.as_ref().map_or(String::new(), |(f, unit)| {
                format!(" = {} {unit}", with_se(*f))
            });
            format!(
                "{} = {} {}{also} (was {})",
                p.name,
                with_se(1.0),
                p.unit,
                num(p.current)
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The finding in one sentence.
pub fn sentence(f: &Finding) -> String {
    let alt = if f.alternatives.is_empty() {
        String::new()
    } else {
        format!(
            "; the data cannot tell it from {}",
            f.alternatives.join(" or ")
        )
    };
    let with = f
        .together
        .as_ref()
        .map_or(String::new(), |t| format!(" together with {t}"));
    format!(
        "{}: {} — {}; ΔBIC = {} (ΔAIC = {}) over no such effect, explaining {:.0}% of the \
         structured residual when named{with}{alt}.",
        f.candidate.site,
        f.candidate.effect,
        parameters(f),
        num(f.evidence.delta_bic),
        num(f.evidence.delta_aic),
        100.0 * f.explained,
    )
}

fn localisation_table(rows: &[VariableResiduals]) -> Block {
    Block::Table(
        [
            "variable",
            "one-step RMS",
            "open-loop RMS",
            "share",
            "worst condition (one-step RMS)",
            "lag peak (corr)",
        ]
        .map(String::from)
        .to_vec(),
        rows.iter()
            .map(|r| {
                let worst = r
                    .conditions
                    .iter()
                    .max_by(|a, b| a.rms.total_cmp(&b.rms))
                    .map_or("—".into(), |c| format!("{} ({})", c.name, num(c.rms)));
                let lag = r.lag.map_or("—".into(), |l| {
                    format!("{} steps ({})", l.lag, num(l.correlation))
                });
                vec![
                    r.variable.clone(),
                    num(r.one_step_rms),
                    num(r.open_loop_rms),
                    format!("{:.1}%", 100.0 * r.share),
                    worst,
                    lag,
                ]
            })
            .collect(),
    )
}

fn round_table(round: &Round) -> Block {
    Block::Table(
        ["candidate", "fitted", "ΔBIC", "ΔAIC", "explained", "named"]
            .map(String::from)
            .to_vec(),
        round
            .scores
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let fitted = s
                    .candidate
                    .params
                    .iter()
                    .zip(&s.fit.params)
                    .map(|(p, v)| format!("{} = {}", p.name, num(*v)))
                    .collect::<Vec<_>>()
                    .join(", ");
                vec![
                    s.candidate.label(),
                    fitted,
                    num(s.evidence.delta_bic),
                    num(s.evidence.delta_aic),
                    format!("{:.0}%", 100.0 * s.explained),
                    if round.named.contains(&i) { "yes" } else { "" }.into(),
                ]
            })
            .collect(),
    )
}

fn verification_table(before: &Errors, after: &Errors, value: &str) -> Block {
    let mut rows: Vec<(String, f64, f64)> = before
        .by_unit
        .iter()
        .zip(&after.by_unit)
        .flat_map(|(b, a)| {
            [
                (
                    format!("one-step RMS error, {}", b.unit),
                    b.one_step_rms,
                    a.one_step_rms,
                ),
                (
                    format!("open-loop RMS error, {}", b.unit),
                    b.open_loop_rms,
                    a.open_loop_rms,
                ),
            ]
        })
        .collect();
    rows.push((
        "distribution distance (mean W₁)".into(),
        before.distribution_distance,
        after.distribution_distance,
    ));
    if let (Some(b), Some(a)) = (before.value_gap, after.value_gap) {
        rows.push((format!("{value} gap v(π, real) − v(π, sim)"), b, a));
    }
    Block::Table(
        [
            "held-out metric",
            "original model",
            "corrected model",
            "change",
        ]
        .map(String::from)
        .to_vec(),
        rows.into_iter()
            .map(|(name, b, a)| vec![name, num(b), num(a), change(b.abs(), a.abs())])
            .collect(),
    )
}

/// The report's blocks.
fn blocks<R: Replay>(
    sim: &R,
    original: &R::Model,
    d: &Diagnosis<R::Model>,
    held_out: &[R::Episode],
    title: &str,
    notes: &[String],
) -> Vec<Block> {
    let names = sim.variables();
    let (b, a) = (&d.held_out_before, &d.held_out_after);
    let mut out = vec![
        Block::Heading(title.into()),
        Block::Text(format!(
            "Fitted on {} episodes, verified on {} held-out ones. Effects are named by ΔBIC > \
             {} against the model without them when they explain at least {:.0}% of the \
             structured residual, one round at a time, then refitted together.",
            d.episodes.0,
            d.episodes.1,
            d.options.min_delta_bic,
            100.0 * d.options.min_explained
        )),
        Block::Heading("Findings".into()),
    ];
    if d.findings.is_empty() {
        out.push(Block::Text(
            "No effect of the library is supported by the data.".into(),
        ));
    }
    for f in &d.findings {
        out.push(Block::Text(sentence(f)));
    }
    for u in &d.unexplained {
        let r = &u.residuals;
        let worst = r
            .conditions
            .iter()
            .max_by(|x, y| x.rms.total_cmp(&y.rms))
            .map_or(String::new(), |c| {
                format!(", largest {} ({})", c.name, num(c.rms))
            });
        out.push(Block::Text(format!(
            "Unexplained residual on {}: open-loop RMS {} against a white-noise level of {}, \
             lag-1 autocorrelation {:.2}{}{}. No effect of the library explains it.",
            r.variable,
            num(r.open_loop_rms),
            num(u.noise),
            u.autocorrelation,
            worst,
            r.lag.map_or(String::new(), |l| format!(
                ", strongest correlation with the command change {} steps earlier ({})",
                l.lag,
                num(l.correlation)
            )),
        )));
    }
    let clauses: Vec<String> = b
        .by_unit
        .iter()
        .zip(&a.by_unit)
        .map(|(b, a)| {
            format!(
                "over the variables in {} the one-step error goes from {} to {} ({}) and the \
                 open-loop error from {} to {} ({})",
                b.unit,
                num(b.one_step_rms),
                num(a.one_step_rms),
                change(b.one_step_rms, a.one_step_rms),
                num(b.open_loop_rms),
                num(a.open_loop_rms),
                change(b.open_loop_rms, a.open_loop_rms)
            )
        })
        .collect();
    out.push(Block::Text(format!(
        "On held-out episodes, {}.",
        clauses.join("; ")
    )));
    out.push(Block::Heading("Verification on held-out episodes".into()));
    out.push(verification_table(b, a, &sim.value_name()));
    out.extend(notes.iter().map(|n| Block::Text(n.clone())));
    let mut residual_bars = Vec::new();
    for (v, name) in names.iter().enumerate() {
        for (errors, label, highlight) in [(b, "original", false), (a, "corrected", true)] {
            residual_bars.push(Bar {
                label: format!("{name} {label}"),
                value: errors.per_variable[v].0,
                ci95: 0.0,
                highlight,
            });
        }
    }
    out.push(Block::Plot(
        "residuals.svg".into(),
        bars(
            "One-step RMS error by variable, held-out episodes",
            "RMS error",
            &residual_bars,
        ),
    ));
    if let Some(e) = held_out.first() {
        let v = d
            .findings
            .first()
            .and_then(|f| f.candidate.variables.first().copied())
            .unwrap_or_else(|| {
                (0..names.len())
                    .max_by(|&x, &y| b.per_variable[x].1.total_cmp(&b.per_variable[y].1))
                    .unwrap_or(0)
            });
        out.push(Block::Plot(
            "trace.svg".into(),
            trace_plot(sim, original, &d.model, e, v, &names[v]),
        ));
    }
    if let Some(first) = d.rounds.first() {
        let candidates: Vec<Bar> = first
            .scores
            .iter()
            .enumerate()
            .filter(|(_, s)| s.evidence.delta_bic > 0.0)
            .take(CRITERION_BARS)
            .map(|(i, s)| Bar {
                label: s.candidate.label(),
                value: s.evidence.delta_bic,
                ci95: 0.0,
                highlight: first.named.contains(&i),
            })
            .collect();
        if !candidates.is_empty() {
            out.push(Block::Plot(
                "criterion.svg".into(),
                bars(
                    "Round 1: ΔBIC of each candidate over no effect (named: dark)",
                    "ΔBIC",
                    &candidates,
                ),
            ));
        }
    }
    out.push(Block::Heading(
        "Where the residuals lived (fitted episodes)".into(),
    ));
    out.push(localisation_table(&d.before));
    for (i, round) in d.rounds.iter().enumerate() {
        out.push(Block::Heading(format!("Round {}: every candidate", i + 1)));
        out.push(round_table(round));
    }
    out
}

/// Variable `v` of episode `e`: measured, the original and corrected models' open-loop
/// replays, and its command where it has one.
fn trace_plot<R: Replay>(
    sim: &R,
    original: &R::Model,
    corrected: &R::Model,
    e: &R::Episode,
    v: usize,
    name: &str,
) -> String {
    let series = |label: &str, ys: Vec<f64>, dashed: bool| Series {
        label: label.into(),
        points: ys
            .into_iter()
            .enumerate()
            .map(|(t, y)| (t as f64, y, y, y))
            .collect(),
        dashed,
    };
    let column = |t: &Trace| t.column(v);
    let mut lines = vec![
        series("measured", column(&sim.measured(e)), false),
        series(
            "original model",
            column(&sim.replay(original, e, Mode::OpenLoop)),
            true,
        ),
        series(
            "corrected model",
            column(&sim.replay(corrected, e, Mode::OpenLoop)),
            false,
        ),
    ];
    if let Some(u) = sim.drive(e, v) {
        lines.insert(0, series("command", u, true));
    }
    time_series(
        &format!("{name} on a held-out episode (open loop)"),
        "step",
        name,
        &lines,
    )
}

fn markdown(blocks: &[Block]) -> String {
    let mut s = String::new();
    let mut first = true;
    for b in blocks {
        match b {
            Block::Heading(h) => {
                let level = if first { "#" } else { "##" };
                first = false;
                let _ = writeln!(s, "{level} {h}\n");
            }
            Block::Text(t) => {
                let _ = writeln!(s, "{t}\n");
            }
            Block::Table(head, rows) => {
                let _ = writeln!(s, "| {} |", head.join(" | "));
                let _ = writeln!(s, "|{}", " --- |".repeat(head.len()));
                for r in rows {
                    let _ = writeln!(s, "| {} |", r.join(" | "));
                }
                s.push('\n');
            }
            Block::Plot(name, _) => {
                let _ = writeln!(s, "![{name}]({name})\n");
            }
        }
    }
    s
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn html(blocks: &[Block], title: &str) -> String {
    let mut s = format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{}</title>\n<style>body\
         {{font-family:sans-serif;max-width:60em;margin:2em auto}}table{{border-collapse:\
         collapse}}td,th{{border:1px solid #ccc;padding:2px 6px;text-align:left}}</style>\
         </head><body>\n",
        escape(title)
    );
    let mut first = true;
    for b in blocks {
        match b {
            Block::Heading(h) => {
                let tag = if first { "h1" } else { "h2" };
                first = false;
                let _ = writeln!(s, "<{tag}>{}</{tag}>", escape(h));
            }
            Block::Text(t) => {
                let _ = writeln!(s, "<p>{}</p>", escape(t));
            }
            Block::Table(head, rows) => {
                s.push_str("<table><tr>");
                for h in head {
                    let _ = write!(s, "<th>{}</th>", escape(h));
                }
                s.push_str("</tr>\n");
                for r in rows {
                    s.push_str("<tr>");
                    for c in r {
                        let _ = write!(s, "<td>{}</td>", escape(c));
                    }
                    s.push_str("</tr>\n");
                }
                s.push_str("</table>\n");
            }
            Block::Plot(_, svg) => {
                let body = svg.find("<svg").map_or(svg.as_str(), |i| &svg[i..]);
                let _ = writeln!(s, "<figure>{body}</figure>");
            }
        }
    }
    s.push_str("</body></html>\n");
    s
}

/// The report's files as (name, contents): `report.md`, `report.html`, `findings.json` and
/// the plots; `held_out` are the episodes the diagnosis verified on, `notes` paragraphs that
/// follow the verification table (a closed-loop check the caller ran).
///
/// # Errors
/// An internal error if the findings cannot be serialised.
pub fn render<R: Replay>(
    sim: &R,
    original: &R::Model,
    d: &Diagnosis<R::Model>,
    held_out: &[R::Episode],
    title: &str,
    notes: &[String],
) -> Result<Vec<(String, String)>> {
    let blocks = blocks(sim, original, d, held_out, title, notes);
    let mut files = vec![
        ("report.md".to_string(), markdown(&blocks)),
        ("report.html".to_string(), html(&blocks, title)),
        (
            "findings.json".to_string(),
            serde_json::to_string_pretty(d).map_err(|e| Error::Internal(e.to_string()))? + "\n",
        ),
    ];
    for b in blocks {
        if let Block::Plot(name, svg) = b {
            files.push((name, svg));
        }
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_keep_four_significant_digits() {
        assert_eq!(num(0.041234), "0.04123");
        assert_eq!(num(412.0), "412.0");
        assert_eq!(num(1.5e-6), "1.500e-6");
        assert_eq!(change(0.041, 0.006), "-85.4%");
    }

    #[test]
    fn markdown_and_html_render_the_same_blocks() {
        let b = vec![
            Block::Heading("T".into()),
            Block::Text("a < b".into()),
            Block::Table(vec!["x".into()], vec![vec!["1".into()]]),
            Block::Plot("p.svg".into(), "<?xml?><svg></svg>".into()),
        ];
        let md = markdown(&b);
        assert!(md.starts_with("# T\n") && md.contains("| x |") && md.contains("](p.svg)"));
        let h = html(&b, "T");
        assert!(h.contains("<h1>T</h1>") && h.contains("a &lt; b") && h.contains("<figure><svg>"));
    }
}
