//! `ripe experiment bounds-mountain-car`: Figs. 8.2a and 8.3a (Section 8.4.2.1). For each
//! dataset size m, K logs of the uniform π_b in the discretized Mountain Car (Appendix F.4.1),
//! and on each the 95% lower bound (δ = 0.05, b resamples) of every method: the percentile
//! bootstraps of IS, WIS, PDIS and PDWIS, MB-BOOTSTRAP (Algorithm 7) and WDR-BOOTSTRAP
//! (Algorithm 8), and the same IS bootstraps with RIS(0) weights, which the dissertation
//! leaves as future work (Section 10.2.2.2). Reported per method and m: the mean of the
//! *valid* bounds (those at or below v(π_e), Fig. 8.2) and the empirical error rate, the share
//! of trials whose bound exceeds v(π_e) (Fig. 8.3).

use std::fmt::Write as _;

use crate::bound::{BoundOptions, Method, bound};
use crate::domains::catalog::{Domain, DomainOptions, DomainTask, PolicyPair, truth, with_domain};
use crate::domains::env::{Environment, TabularMdp};
use crate::error::{Error, Result};
use crate::estimate::Behavior;
use crate::ris::{BehaviorClass, Window};

use super::svg::{Plot, Series, render};
use super::table::mean_and_ci;
use super::trials::{Scale, domain_notes, draw_log, parallel_trials, trial_seed};
use super::{Experiment, ExperimentResult};

/// δ of Chapter 8's experiments.
pub const DELTA: f64 = 0.05;

/// b, the bootstrap resamples (Section 8.4.2: 2000).
pub const RESAMPLES: usize = 2000;

/// The methods with OIS weights.
const OIS_METHODS: &str =
    "bootstrap:is,bootstrap:wis,bootstrap:pdis,bootstrap:pdwis,mb-bootstrap,wdr-bootstrap";

/// The methods with RIS(0) weights.
const RIS_METHODS: &str = "bootstrap:is,bootstrap:wis,bootstrap:pdis,bootstrap:pdwis";

/// Every series label, in the order of a trial's bounds.
fn labels() -> Vec<String> {
    OIS_METHODS
        .split(',')
        .map(str::to_string)
        .chain(RIS_METHODS.split(',').map(|m| format!("{m} (RIS(0))")))
        .collect()
}

/// The lower bounds of one trial, in the order of [`labels`].
fn trial<E: Environment>(
    env: &E,
    pair: &PolicyPair,
    eval: &crate::policy::TabularPolicy,
    m: u64,
    seed: u64,
) -> Result<Vec<f64>> {
    let log = draw_log(env, pair, m, seed)?;
    let mut out = Vec::new();
    for (list, behavior) in [
        (OIS_METHODS, Behavior::Logged),
        (
            RIS_METHODS,
            Behavior::Ris {
                window: Window::Steps(0),
                class: BehaviorClass::Counts,
            },
        ),
    ] {
        let mut options = BoundOptions::new(Method::parse_list(list)?);
        options.delta = DELTA;
        options.resamples = RESAMPLES;
        options.seed = seed;
        options.estimate.eval_policy = Some(eval.clone());
        options.estimate.behavior = behavior;
        // A log whose every weight is zero has no bound: NaN, neither valid nor an error.
        match bound(&log, &options) {
            Ok(report) => out.extend(report.bounds.iter().map(|b| b.bound)),
            Err(e) if e.is_usage() => out.extend(list.split(',').map(|_| f64::NAN)),
            Err(e) => return Err(e),
        }
    }
    Ok(out)
}

/// The experiment inside its domain: `[size][trial][method]` and the truth.
struct Task<'a> {
    scale: &'a Scale,
    truth_episodes: u64,
    progress: &'a mut dyn FnMut(&str),
}

impl DomainTask for Task<'_> {
    type Output = (Vec<Vec<Vec<f64>>>, f64, Vec<String>);

    fn run<E: Environment>(
        self,
        env: &E,
        mdp: Option<&dyn TabularMdp>,
        defaults: &dyn Fn() -> Result<PolicyPair>,
    ) -> Result<Self::Output> {
        let pair = defaults()?;
        let eval = pair.eval.to_spec().to_table().map_err(Error::Internal)?;
        let t = truth(env, mdp, pair.eval.as_ref(), self.truth_episodes, 0x5EED)?;
        let mut notes = domain_notes(Domain::MountainCar, &pair, &t, "");
        notes.push(format!("δ = {DELTA}, b = {RESAMPLES} resamples per bound"));
        let mut per_size = Vec::new();
        for &m in &self.scale.sizes {
            let trials = parallel_trials(self.scale, &format!("m = {m}"), self.progress, |k| {
                trial(
                    env,
                    &pair,
                    &eval,
                    m,
                    trial_seed(self.scale.seed, 8, m, k, 0),
                )
            })?;
            per_size.push(trials);
        }
        Ok((per_size, t.value, notes))
    }
}

/// Runs the experiment at `scale`.
///
/// # Errors
/// Any error of generation or of the bounds.
pub fn run(
    scale: &Scale,
    truth_episodes: u64,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let (per_size, truth, notes) = with_domain(
        Domain::MountainCar,
        &DomainOptions::default(),
        Task {
            scale,
            truth_episodes,
            progress,
        },
    )?;
    let labels = labels();
    let mut csv = String::from(
        "method,m,trials,valid,mean_valid_bound,mean_valid_bound_ci95,error_rate,truth\n",
    );
    let mut table = String::from(
        "## Lower bounds (Figs. 8.2a, 8.3a)\n\nMean valid 95% lower bound (trials whose bound is at or below v(π_e)) / empirical error rate (bound above v(π_e); δ = 0.05 is the target).\n\n",
    );
    let _ = write!(table, "| method |");
    for m in &scale.sizes {
        let _ = write!(table, " m = {m} |");
    }
    let _ = writeln!(table, "\n|{}", " --- |".repeat(scale.sizes.len() + 1));
    let mut valid_series = Vec::new();
    let mut error_series = Vec::new();
    for (i, label) in labels.iter().enumerate() {
        let _ = write!(table, "| {label} |");
        let (mut valid_points, mut error_points) = (Vec::new(), Vec::new());
        for (&m, trials) in scale.sizes.iter().zip(&per_size) {
            let bounds: Vec<f64> = trials
                .iter()
                .map(|t| t[i])
                .filter(|b| b.is_finite())
                .collect();
            let valid: Vec<f64> = bounds.iter().copied().filter(|&b| b <= truth).collect();
            let errors = bounds.len() - valid.len();
            let rate = errors as f64 / bounds.len().max(1) as f64;
            let (mean, ci) = if valid.is_empty() {
                (f64::NAN, f64::NAN)
            } else {
                mean_and_ci(&valid)
            };
            let _ = writeln!(
                csv,
                "{label},{m},{},{},{mean},{ci},{rate},{truth}",
                bounds.len(),
                valid.len()
            );
            let _ = write!(table, " {mean:.2} / {rate:.3} |");
            if mean.is_finite() {
                valid_points.push((m as f64, mean, mean - ci, mean + ci));
            }
            let se = (rate * (1.0 - rate) / bounds.len().max(1) as f64).sqrt();
            error_points.push((m as f64, rate, rate - 1.96 * se, rate + 1.96 * se));
        }
        let _ = writeln!(table);
        let dashed = label.contains("RIS");
        valid_series.push(Series {
            label: label.clone(),
            points: valid_points,
            dashed,
        });
        error_series.push(Series {
            label: label.clone(),
            points: error_points,
            dashed,
        });
    }
    let _ = writeln!(
        table,
        "\nv(π_e) = {truth:.4}. The dissertation (Section 8.4.2.1): MB-BOOTSTRAP and WDR-BOOTSTRAP give tighter bounds than every IS bootstrap and about the same as each other; the IS methods' error rates stay near or below δ while the model-based ones can exceed it."
    );
    let fig = |file: &str, title: String, y_label: &str, series: Vec<Series>| {
        (
            file.to_string(),
            render(&Plot {
                title,
                x_label: "trajectories m".into(),
                y_label: y_label.into(),
                series,
                linear_y: true,
            }),
        )
    };
    let files = vec![
        ("bounds.csv".to_string(), csv),
        fig(
            "fig8_2a.svg",
            "Fig. 8.2a: Mountain Car, mean valid 95% lower bound".into(),
            "lower bound on v(π_e)",
            valid_series,
        ),
        fig(
            "fig8_3a.svg",
            "Fig. 8.3a: Mountain Car, empirical error rate".into(),
            "share of bounds above v(π_e)",
            error_series,
        ),
    ];
    Ok(ExperimentResult {
        experiment: Experiment::BoundsMountainCar,
        scale: scale.clone(),
        rows: Vec::new(),
        figures: Vec::new(),
        comparisons: Vec::new(),
        settings: std::collections::BTreeMap::new(),
        notes,
        sections: vec![table],
        files,
    })
}
