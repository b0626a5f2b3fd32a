//! `summary.md`: the headline comparisons of an experiment computed from its numbers, each
//! beside what the dissertation reports (Section 5.5).

use std::fmt::Write as _;

use super::table::mean_and_ci;
use super::{Comparison, ExperimentResult, series_label};

/// What the numbers say about one comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// Sizes at which the candidate's MSE is below the baseline's.
    pub below: usize,
    /// Sizes at which the paired 95% interval of the difference in squared errors lies
    /// below 0 (candidate significantly better).
    pub significantly_below: usize,
    /// … lies above 0 (candidate significantly worse).
    pub significantly_above: usize,
    /// Sizes compared.
    pub sizes: usize,
    /// MSE(candidate) / MSE(baseline) at the largest m.
    pub ratio_at_largest: f64,
    /// … and at the smallest m.
    pub ratio_at_smallest: f64,
}

/// Compares the candidate with the baseline at every size of `result`, paired by trial
/// (both weightings are computed on the same datasets).
pub fn verdict(result: &ExperimentResult, c: &Comparison) -> Option<Verdict> {
    let setting = result.settings.get(c.setting)?;
    let index = |w| {
        setting
            .series
            .iter()
            .position(|&(k, x)| k == c.estimator && x == w)
    };
    let (b, a) = (index(c.baseline)?, index(c.candidate)?);
    let mut v = Verdict {
        below: 0,
        significantly_below: 0,
        significantly_above: 0,
        sizes: 0,
        ratio_at_largest: f64::NAN,
        ratio_at_smallest: f64::NAN,
    };
    let truth = setting.truth;
    for (size, (base, cand)) in setting.estimates[b]
        .iter()
        .zip(&setting.estimates[a])
        .enumerate()
    {
        let pairs: Vec<(f64, f64)> = base
            .iter()
            .zip(cand)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(x, y)| ((x - truth).powi(2), (y - truth).powi(2)))
            .collect();
        if pairs.is_empty() {
            continue;
        }
        let n = pairs.len() as f64;
        let mse_b = pairs.iter().map(|p| p.0).sum::<f64>() / n;
        let mse_a = pairs.iter().map(|p| p.1).sum::<f64>() / n;
        let diff: Vec<f64> = pairs.iter().map(|p| p.1 - p.0).collect();
        let (d, ci) = mean_and_ci(&diff);
        v.sizes += 1;
        v.below += usize::from(mse_a < mse_b);
        v.significantly_below += usize::from(d + ci < 0.0);
        v.significantly_above += usize::from(d - ci > 0.0);
        let ratio = mse_a / mse_b;
        if size == 0 {
            v.ratio_at_smallest = ratio;
        }
        v.ratio_at_largest = ratio;
    }
    (v.sizes > 0).then_some(v)
}

/// A ratio of MSEs, in scientific notation when far from 1.
fn ratio(x: f64) -> String {
    if x != 0.0 && !(1e-3..1e4).contains(&x.abs()) {
        format!("{x:.3e}")
    } else {
        format!("{x:.3}")
    }
}

/// The markdown summary of `result`.
pub fn render(result: &ExperimentResult) -> String {
    let scale = &result.scale;
    let sizes: Vec<String> = scale.sizes.iter().map(|m| m.to_string()).collect();
    let mut s = String::new();
    let _ = writeln!(s, "# `ripe experiment {}`\n", result.experiment.name());
    let _ = write!(
        s,
        "K = {} trials per size, m ∈ {{{}}}, seed {}.",
        scale.trials,
        sizes.join(", "),
        scale.seed
    );
    if !result.rows.is_empty() {
        let _ = write!(
            s,
            " MSE against the truth; 95% half-widths are 1.96 · sd(squared errors) / √K. \
             \"Significantly\" means the paired 95% interval of the per-trial difference in \
             squared errors (both weightings on the same datasets) excludes 0."
        );
    }
    let _ = writeln!(s, "\n");
    for note in &result.notes {
        let _ = writeln!(s, "- {note}");
    }
    if !result.rows.is_empty() {
        let _ = writeln!(s, "\n## Headline comparisons\n");
        let _ = writeln!(
            s,
            "| setting | series vs baseline | lower MSE at | significantly lower / higher | MSE ratio at smallest m | at largest m | dissertation |"
        );
        let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- |");
        for c in &result.comparisons {
            let Some(v) = verdict(result, c) else {
                continue;
            };
            let _ = writeln!(
                s,
                "| {} | {} vs {} | {} of {} sizes | {} / {} | {} | {} | {} |",
                c.setting,
                series_label(c.estimator, c.candidate),
                series_label(c.estimator, c.baseline),
                v.below,
                v.sizes,
                v.significantly_below,
                v.significantly_above,
                ratio(v.ratio_at_smallest),
                ratio(v.ratio_at_largest),
                c.claim
            );
        }
        let _ = writeln!(s, "\n## Every series\n");
        let _ = writeln!(s, "MSE per size (m = {}):\n", sizes.join(", "));
        // One line per series, its MSEs in the order of the sizes (rows come size by size).
        let mut lines: Vec<((&str, &str, &str), String)> = Vec::new();
        for r in &result.rows {
            let key = (r.setting.as_str(), r.estimator.as_str(), r.weights.as_str());
            let at = match lines.iter().position(|(k, _)| *k == key) {
                Some(i) => i,
                None => {
                    let label = format!("- {} {} ({}):", key.0, key.1.to_ascii_uppercase(), key.2);
                    lines.push((key, label));
                    lines.len() - 1
                }
            };
            let _ = write!(lines[at].1, " {:.4e}", r.stats.mse);
        }
        for (_, line) in &lines {
            let _ = writeln!(s, "{line}");
        }
    }
    // One blank line before each section, whether or not it ends in a newline.
    for section in &result.sections {
        let _ = writeln!(s, "\n{}", section.trim_end_matches('\n'));
    }
    // The figures of the per-size experiments, then any other SVG among the files (the
    // learners' experiments render their own).
    let listed: Vec<String> = result
        .figures
        .iter()
        .map(|f| format!("- `{}`: {}", f.file, f.title))
        .chain(
            result
                .files
                .iter()
                .filter(|(name, _)| {
                    name.ends_with(".svg") && !result.figures.iter().any(|f| &f.file == name)
                })
                .map(|(name, _)| format!("- `{name}`")),
        )
        .collect();
    if !listed.is_empty() {
        let _ = writeln!(s, "\nFigures:");
        for line in &listed {
            let _ = writeln!(s, "{line}");
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::Experiment;
    use crate::experiments::trials::Scale;

    fn result_with(files: &[&str]) -> ExperimentResult {
        let scale = Scale {
            sizes: vec![100],
            trials: 2,
            seed: 1,
        };
        let files = files
            .iter()
            .map(|f| (f.to_string(), String::new()))
            .collect();
        ExperimentResult::of_files(
            Experiment::BpgGridworld,
            &scale,
            Vec::new(),
            Vec::new(),
            files,
        )
    }

    #[test]
    fn the_learners_figures_are_listed_and_an_empty_list_is_left_out() {
        let text = render(&result_with(&["bpg.csv", "fig3_1a.svg", "fig3_2a.svg"]));
        let list = text.split("\nFigures:\n").nth(1).expect("a figure list");
        assert_eq!(list, "- `fig3_1a.svg`\n- `fig3_2a.svg`\n");
        assert!(!render(&result_with(&["bpg.csv"])).contains("Figures:"));
    }
}
