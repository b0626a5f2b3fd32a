//! `ripe experiment bounds-mountain-car` and `bounds-cliff-world`: Figs. 8.2 and 8.3 (Section
//! 8.4.2). For each dataset size m, K logs of the domain's π_b, and on each the 95% lower bound
//! (δ = 0.05, b resamples) of every method of the domain; reported per method and m: the mean
//! of the *valid* bounds (those at or below v(π_e), Fig. 8.2) and the empirical error rate, the
//! share of trials whose bound exceeds v(π_e) (Fig. 8.3).
//!
//! - Mountain Car (Figs. 8.2a, 8.3a; Section 8.4.2.1, Appendix F.4.1): the uniform π_b in the
//!   discretized domain; the percentile bootstraps of IS, WIS, PDIS and PDWIS, MB-BOOTSTRAP
//!   (Algorithm 7) and WDR-BOOTSTRAP (Algorithm 8) with the tabular model, and the same IS
//!   bootstraps with RIS(0) weights, which the dissertation leaves as future work (Section
//!   10.2.2.2).
//! - Cliff World (Figs. 8.2b, 8.3b; Section 8.4.2.2, Appendix F.4.2): π_b = N(π_d, I); the
//!   same IS bootstraps, MB-BOOTSTRAP and WDR-BOOTSTRAP with the `lr` and with the `pr`
//!   regression model (MB-BOOTSTRAP^LR, ^PR, WDR-BOOTSTRAP^LR, ^PR; the model uses the
//!   domain's known reward and cliff rule, which the in-memory logs name in `ripe.domain`),
//!   and the IS bootstraps with RIS(0) weights.
//!
//! A domain is a `Spec`: its method groups (one `bound` call each, sharing the resamples)
//! and its figures; the trial loop and the report are the same for both.

use std::fmt::Write as _;

use crate::bound::{BoundOptions, Method, bound};
use crate::domains::catalog::{Domain, DomainOptions, DomainTask, PolicyPair, truth, with_domain};
use crate::domains::env::{Environment, TabularMdp};
use crate::error::Result;
use crate::estimate::Behavior;
use crate::models::{Basis, ModelClass};
use crate::ris::{BehaviorClass, Window};

use super::svg::{Plot, Series, render};
use super::table::mean_and_ci;
use super::trials::{Scale, domain_notes, draw_log, parallel_trials, trial_seed};
use super::{Experiment, ExperimentResult};

/// δ of Chapter 8's experiments.
pub const DELTA: f64 = 0.05;

/// b, the bootstrap resamples (Section 8.4.2: 2000).
pub const RESAMPLES: usize = 2000;

/// The IS bootstraps.
const IS_METHODS: &str = "bootstrap:is,bootstrap:wis,bootstrap:pdis,bootstrap:pdwis";

/// The model-based bootstraps.
const MODEL_METHODS: &str = "mb-bootstrap,wdr-bootstrap";

/// The methods of one `bound` call of a trial: they share its weights, model and resamples.
struct Group {
    /// Comma-separated methods.
    methods: &'static str,
    /// π_b of the weights.
    behavior: Behavior,
    /// The model of MB and WDR.
    model: ModelClass,
    /// Appended to each method's name in the series label.
    suffix: &'static str,
    /// Drawn dashed.
    dashed: bool,
    /// Drawn in the figure of valid bounds (all are in the table, the CSV and the error rates).
    plotted: bool,
}

impl Group {
    fn new(methods: &'static str, behavior: Behavior, model: ModelClass) -> Self {
        Group {
            methods,
            behavior,
            model,
            suffix: "",
            dashed: false,
            plotted: true,
        }
    }

    fn labels(&self) -> impl Iterator<Item = (String, &Group)> {
        self.methods
            .split(',')
            .map(move |m| (format!("{m}{}", self.suffix), self))
    }
}

/// RIS(0) weights with π_D of `class`.
fn ris0(class: BehaviorClass) -> Behavior {
    Behavior::Ris {
        window: Window::Steps(0),
        class,
    }
}

/// One bounds experiment: its domain, figures and method groups.
struct Spec {
    experiment: Experiment,
    domain: Domain,
    /// The panel of Figs. 8.2 and 8.3 (`a`, `b`).
    panel: char,
    /// The domain's name in titles.
    title: &'static str,
    groups: Vec<Group>,
    /// Salt of the trial seeds.
    salt: u64,
    /// What the dissertation reports, for `summary.md`.
    claim: &'static str,
}

impl Spec {
    /// Figs. 8.2a and 8.3a: the IS bootstraps, MB-BOOTSTRAP and WDR-BOOTSTRAP with the tabular
    /// model, and the IS bootstraps with RIS(0) weights.
    fn mountain_car() -> Self {
        let mut ris = Group::new(IS_METHODS, ris0(BehaviorClass::Counts), ModelClass::Auto);
        ris.suffix = " (RIS(0))";
        ris.dashed = true;
        Spec {
            experiment: Experiment::BoundsMountainCar,
            domain: Domain::MountainCar,
            panel: 'a',
            title: "Mountain Car",
            groups: vec![
                Group::new(
                    "bootstrap:is,bootstrap:wis,bootstrap:pdis,bootstrap:pdwis,mb-bootstrap,wdr-bootstrap",
                    Behavior::Logged,
                    ModelClass::Auto,
                ),
                ris,
            ],
            salt: 8,
            claim: "The dissertation (Section 8.4.2.1): MB-BOOTSTRAP and WDR-BOOTSTRAP give tighter bounds than every IS bootstrap and about the same as each other; the IS methods' error rates stay near or below δ while the model-based ones can exceed it.",
        }
    }

    /// Figs. 8.2b and 8.3b: the IS bootstraps, MB-BOOTSTRAP and WDR-BOOTSTRAP with the `lr` and
    /// the `pr` regression models, and the IS bootstraps with RIS(0) weights (π_D of the
    /// default class for real actions). IS, WIS and PDIS are left out of the figure of valid
    /// bounds, as in Fig. 8.2b.
    fn cliff_world() -> Self {
        let mut is = Group::new(
            "bootstrap:is,bootstrap:wis,bootstrap:pdis",
            Behavior::Logged,
            ModelClass::Auto,
        );
        is.plotted = false;
        let pdwis = Group::new("bootstrap:pdwis", Behavior::Logged, ModelClass::Auto);
        let mut lr = Group::new(
            MODEL_METHODS,
            Behavior::Logged,
            ModelClass::Regression(Basis::Linear),
        );
        lr.suffix = " (LR)";
        let mut pr = Group::new(
            MODEL_METHODS,
            Behavior::Logged,
            ModelClass::Regression(Basis::Polynomial),
        );
        pr.suffix = " (PR)";
        pr.dashed = true;
        let mut ris = Group::new(IS_METHODS, ris0(BehaviorClass::Auto), ModelClass::Auto);
        ris.suffix = " (RIS(0))";
        ris.dashed = true;
        ris.plotted = false;
        Spec {
            experiment: Experiment::BoundsCliffWorld,
            domain: Domain::CliffWorld,
            panel: 'b',
            title: "Cliff World",
            groups: vec![is, pdwis, lr, pr, ris],
            salt: 9,
            claim: "The dissertation (Section 8.4.2.2): MB-BOOTSTRAP^PR converges quickly to a bound that is too loose (negative asymptotic bias) while MB-BOOTSTRAP^LR converges to a tight bound; WDR-BOOTSTRAP^LR starts tight, WDR-BOOTSTRAP^PR is worse than PDWIS until larger m; every method's error rate approximates the allowed 5% (Fig. 8.3b).",
        }
    }

    /// Every series label, in the order of a trial's bounds, with its group.
    fn labels(&self) -> Vec<(String, &Group)> {
        self.groups.iter().flat_map(Group::labels).collect()
    }
}

/// The lower bounds of one trial, in the order of [`Spec::labels`].
fn trial<E: Environment>(
    env: &E,
    spec: &Spec,
    pair: &PolicyPair,
    eval: Option<&crate::policy::TabularPolicy>,
    m: u64,
    seed: u64,
) -> Result<Vec<f64>> {
    let log = draw_log(env, pair, m, seed)?;
    let mut out = Vec::new();
    for group in &spec.groups {
        let mut options = BoundOptions::new(Method::parse_list(group.methods)?);
        options.delta = DELTA;
        options.resamples = RESAMPLES;
        options.seed = seed;
        options.estimate.eval_policy = eval.cloned();
        options.estimate.behavior = group.behavior.clone();
        options.estimate.model.class = group.model;
        options.estimate.model.eval_policy = Some(pair.eval.to_spec());
        options.estimate.model.seed = seed;
        // A log whose every weight is zero has no bound: NaN, neither valid nor an error.
        match bound(&log, &options) {
            Ok(report) => out.extend(report.bounds.iter().map(|b| b.bound)),
            Err(e) if e.is_usage() => out.extend(group.methods.split(',').map(|_| f64::NAN)),
            Err(e) => return Err(e),
        }
    }
    Ok(out)
}

/// The experiment inside its domain: `[size][trial][method]` and the truth.
struct Task<'a> {
    spec: &'a Spec,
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
        // π_e as a table for the weights and the tabular model; without one (real actions)
        // the weights read the log's eval_prob column and the regression model acts with π_e.
        let eval = pair.eval.to_spec().to_table().ok();
        let t = truth(env, mdp, pair.eval.as_ref(), self.truth_episodes, 0x5EED)?;
        let mut notes = domain_notes(self.spec.domain, &pair, &t, "");
        notes.push(format!("δ = {DELTA}, b = {RESAMPLES} resamples per bound"));
        let mut per_size = Vec::new();
        for &m in &self.scale.sizes {
            let trials = parallel_trials(self.scale, &format!("m = {m}"), self.progress, |k| {
                trial(
                    env,
                    self.spec,
                    &pair,
                    eval.as_ref(),
                    m,
                    trial_seed(self.scale.seed, self.spec.salt, m, k, 0),
                )
            })?;
            per_size.push(trials);
        }
        Ok((per_size, t.value, notes))
    }
}

/// Runs `bounds-mountain-car` at `scale`.
///
/// # Errors
/// Any error of generation or of the bounds.
pub fn run(
    scale: &Scale,
    truth_episodes: u64,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    run_spec(&Spec::mountain_car(), scale, truth_episodes, progress)
}

/// Runs `bounds-cliff-world` at `scale`.
///
/// # Errors
/// Any error of generation or of the bounds.
pub fn run_cliff_world(
    scale: &Scale,
    truth_episodes: u64,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    run_spec(&Spec::cliff_world(), scale, truth_episodes, progress)
}

/// Runs `spec` at `scale`.
fn run_spec(
    spec: &Spec,
    scale: &Scale,
    truth_episodes: u64,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let (per_size, truth, notes) = with_domain(
        spec.domain,
        &DomainOptions::default(),
        Task {
            spec,
            scale,
            truth_episodes,
            progress,
        },
    )?;
    let labels = spec.labels();
    let mut csv = String::from(
        "method,m,trials,valid,mean_valid_bound,mean_valid_bound_ci95,error_rate,truth\n",
    );
    let mut table = format!(
        "## Lower bounds (Figs. 8.2{p}, 8.3{p})\n\nMean valid 95% lower bound (trials whose bound is at or below v(π_e)) / empirical error rate (bound above v(π_e); δ = 0.05 is the target).\n\n",
        p = spec.panel
    );
    let _ = write!(table, "| method |");
    for m in &scale.sizes {
        let _ = write!(table, " m = {m} |");
    }
    let _ = writeln!(table, "\n|{}", " --- |".repeat(scale.sizes.len() + 1));
    let mut valid_series = Vec::new();
    let mut error_series = Vec::new();
    for (i, (label, group)) in labels.iter().enumerate() {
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
        let dashed = group.dashed;
        if group.plotted {
            valid_series.push(Series {
                label: label.clone(),
                points: valid_points,
                dashed,
            });
        }
        error_series.push(Series {
            label: label.clone(),
            points: error_points,
            dashed,
        });
    }
    let _ = writeln!(table, "\nv(π_e) = {truth:.4}. {}", spec.claim);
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
            &format!("fig8_2{}.svg", spec.panel),
            format!(
                "Fig. 8.2{}: {}, mean valid 95% lower bound",
                spec.panel, spec.title
            ),
            "lower bound on v(π_e)",
            valid_series,
        ),
        fig(
            &format!("fig8_3{}.svg", spec.panel),
            format!(
                "Fig. 8.3{}: {}, empirical error rate",
                spec.panel, spec.title
            ),
            "share of bounds above v(π_e)",
            error_series,
        ),
    ];
    Ok(ExperimentResult::of_files(
        spec.experiment,
        scale,
        notes,
        vec![table],
        files,
    ))
}
