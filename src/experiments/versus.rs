//! GAT against each baseline: the difference of the methods' mean final values over the
//! trials, with Welch's 95% interval and p-value ([`welch`]), or their counts of failed
//! trials by Fisher's exact test ([`fisher_exact`]), and a verdict that says whether the
//! trials can tell the methods apart. Chapter 7's claims are orderings (GAT ahead of No
//! Ground and NOISE-ENVELOPE, Fig. 7.5, Section 7.4.2.2, Table 7.3); with 5 or 10 trials an
//! ordering of means can be noise, and this table says which.

use std::fmt::Write as _;

use super::table::{fisher_exact, welch};
use crate::grounding::gsl::Method;

/// Which way the compared value is better.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Better {
    /// Larger is better (a return, a distance walked, a velocity).
    Higher,
    /// Smaller is better (a distance to a target).
    Lower,
}

/// The compared value: what it is, how it is printed and which way is better.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quantity<'a> {
    /// Its label and unit, e.g. "forward distance in real, cm".
    pub label: &'a str,
    /// The factor from the trials' values to the printed unit (100 for m → cm).
    pub scale: f64,
    /// Decimals printed.
    pub digits: usize,
    /// Which way is better.
    pub better: Better,
}

/// The markdown table of GAT against each other method in `trials` (each method's final
/// values, one per trial): "GAT − method" with Welch's 95% interval, ν, p and the verdict
/// "GAT ahead" or "GAT behind" when the interval excludes 0, "within noise" when it does not.
/// `None` when GAT or every baseline has fewer than two trials.
pub fn table(quantity: &Quantity, trials: &[(Method, Vec<f64>)]) -> Option<String> {
    let (_, gat) = trials.iter().find(|(m, _)| *m == Method::Gat)?;
    let digits = quantity.digits;
    let mut rows = String::new();
    for (method, values) in trials.iter().filter(|(m, _)| *m != Method::Gat) {
        let Some(d) = welch(gat, values) else {
            continue;
        };
        let ahead = match quantity.better {
            Better::Higher => d.mean > 0.0,
            Better::Lower => d.mean < 0.0,
        };
        let verdict = if d.mean.abs() <= d.half_width {
            "within noise"
        } else if ahead {
            "GAT ahead"
        } else {
            "GAT behind"
        };
        let p = if d.p_value < 0.001 {
            "< 0.001".to_string()
        } else {
            format!("{:.3}", d.p_value)
        };
        let _ = writeln!(
            rows,
            "| GAT − {method} | {:+.digits$} ± {:.digits$} | {:.1} | {p} | {verdict} |",
            d.mean * quantity.scale,
            d.half_width * quantity.scale,
            d.df,
        );
    }
    if rows.is_empty() {
        return None;
    }
    let better = match quantity.better {
        Better::Higher => "higher",
        Better::Lower => "lower",
    };
    Some(format!(
        "| comparison ({}; {better} is better) | difference of means ± 95% (Welch) | ν | p | verdict |\n|---|---|---|---|---|\n{rows}",
        quantity.label
    ))
}

/// The markdown table of GAT's failed trials against each other method's in `failures`
/// ((method, failed trials, trials)): both counts, Fisher's exact two-sided p, and the
/// verdict "GAT fails less" or "GAT fails more" at p < 0.05, "within noise" otherwise.
/// `None` without GAT or a baseline. `what` says what a failure is.
pub fn failures_table(what: &str, failures: &[(Method, usize, usize)]) -> Option<String> {
    let &(_, gat, gat_trials) = failures.iter().find(|(m, ..)| *m == Method::Gat)?;
    let mut rows = String::new();
    for &(method, failed, trials) in failures.iter().filter(|(m, ..)| *m != Method::Gat) {
        let p = fisher_exact(gat, gat_trials, failed, trials);
        let verdict = if p >= 0.05 {
            "within noise"
        } else if gat * trials < failed * gat_trials {
            "GAT fails less"
        } else {
            "GAT fails more"
        };
        let _ = writeln!(
            rows,
            "| GAT vs {method} | {gat} of {gat_trials} | {failed} of {trials} | {p:.3} | {verdict} |"
        );
    }
    (!rows.is_empty()).then(|| {
        format!(
            "| failures ({what}) | GAT | baseline | p (Fisher's exact, two-sided) | verdict |\n|---|---|---|---|---|\n{rows}"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const DISTANCE: Quantity = Quantity {
        label: "distance, cm",
        scale: 100.0,
        digits: 1,
        better: Better::Higher,
    };

    #[test]
    fn the_verdict_follows_the_interval_and_the_better_direction() {
        // GAT 0.50..0.54 against No Ground 0.10..0.14 (far apart) and NOISE-ENVELOPE
        // 0.0..0.9 (overlapping): means 0.52, 0.12, 0.45.
        let trials = vec![
            (Method::Gat, vec![0.50, 0.51, 0.52, 0.53, 0.54]),
            (Method::NoGround, vec![0.10, 0.11, 0.12, 0.13, 0.14]),
            (Method::NoiseEnvelope, vec![0.0, 0.9, 0.0, 0.9, 0.45]),
        ];
        let t = table(&DISTANCE, &trials).unwrap();
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 4, "{t}");
        assert!(lines[0].contains("distance, cm; higher is better"), "{t}");
        assert!(lines[2].starts_with("| GAT − no-ground | +40.0 ± "), "{t}");
        assert!(lines[2].ends_with("| < 0.001 | GAT ahead |"), "{t}");
        assert!(
            lines[3].starts_with("| GAT − noise-envelope | +7.0 ± "),
            "{t}"
        );
        assert!(lines[3].ends_with("| within noise |"), "{t}");
        // The same numbers as distances to a target: lower is better, so GAT is behind.
        let lower = Quantity {
            better: Better::Lower,
            ..DISTANCE
        };
        let t = table(&lower, &trials).unwrap();
        assert!(t.lines().nth(2).unwrap().ends_with("| GAT behind |"), "{t}");
        assert!(
            t.lines().nth(3).unwrap().ends_with("| within noise |"),
            "{t}"
        );
    }

    #[test]
    fn failures_are_compared_by_fishers_exact_test() {
        // 4 of 10 against 6 of 10: p = 0.656 (`fisher_exact`'s test); 0 of 10 against 6 of 10:
        // p = 2·C(10, 6) / C(20, 6) = 420 / 38760 = 0.0108.
        let failures = [
            (Method::Gat, 0, 10),
            (Method::NoGround, 6, 10),
            (Method::NoiseEnvelope, 0, 10),
        ];
        let t = failures_table("π₁ no faster", &failures).unwrap();
        assert!(t.starts_with("| failures (π₁ no faster) |"), "{t}");
        assert!(
            t.contains("| GAT vs no-ground | 0 of 10 | 6 of 10 | 0.011 | GAT fails less |"),
            "{t}"
        );
        assert!(
            t.contains("| GAT vs noise-envelope | 0 of 10 | 0 of 10 | 1.000 | within noise |"),
            "{t}"
        );
        let more = [(Method::Gat, 6, 10), (Method::NoGround, 0, 10)];
        assert!(
            failures_table("x", &more)
                .unwrap()
                .contains("| GAT fails more |")
        );
        let near = [(Method::Gat, 4, 10), (Method::NoGround, 6, 10)];
        assert!(
            failures_table("x", &near)
                .unwrap()
                .contains("| 0.656 | within noise |")
        );
        assert_eq!(failures_table("x", &near[..1]), None);
    }

    #[test]
    fn without_two_trials_a_side_there_is_no_table() {
        let one = vec![(Method::Gat, vec![0.5]), (Method::NoGround, vec![0.1, 0.2])];
        assert_eq!(table(&DISTANCE, &one), None);
        let no_gat = vec![(Method::NoGround, vec![0.1, 0.2])];
        assert_eq!(table(&DISTANCE, &no_gat), None);
    }
}
