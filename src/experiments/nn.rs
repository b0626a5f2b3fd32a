//! `ripe experiment ris-nn`: Figs. 5.7–5.8 (Sections 5.5.2.4–5.5.2.5) on `cartpole-swingup`,
//! whose π_b and π_e are Gaussians with a 2×32 tanh MLP mean (the dissertation uses Hopper and
//! HalfCheetah, which ripe does not bundle). Each trial draws one batch of m trajectories of
//! π_b and estimates v(π_e) with IS and PDIS, with OIS weights and with RIS(0) weights whose
//! π_D is a Gaussian with an MLP mean of 0 to 3 hidden layers, fitted by Adam with early
//! stopping on held-out episodes (Fig. 5.7: MSE and validation loss per architecture). For
//! one architecture it also follows the IS estimate along the gradient steps of the fit, with
//! the training and validation losses (Fig. 5.8).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::domains::catalog::{Domain, DomainOptions, DomainTask, PolicyPair, truth, with_domain};
use crate::domains::env::{Environment, TabularMdp};
use crate::error::Result;
use crate::estimate::{Behavior, EstimateOptions, estimate};
use crate::estimators::EstimatorKind::{self, Is, Pdis};
use crate::io::LogSet;
use crate::ris::fit::BehaviorSummary;
use crate::ris::mlp::{MlpArchitecture, MlpTraining};
use crate::ris::{BehaviorClass, Window};

use super::svg::{Bar, Plot, Series, bars, render};
use super::table::{Row, error_stats, mean_and_ci};
use super::trials::{Scale, Weights, domain_notes, draw_log, parallel_trials, trial_seed};
use super::{Comparison, Experiment, ExperimentResult, SettingEstimates};

/// The architectures of Fig. 5.7: 0 to 3 hidden layers of 32 tanh units.
pub const ARCHITECTURES: [MlpArchitecture; 4] = [
    MlpArchitecture {
        hidden_layers: 0,
        width: 0,
    },
    MlpArchitecture {
        hidden_layers: 1,
        width: 32,
    },
    MlpArchitecture {
        hidden_layers: 2,
        width: 32,
    },
    MlpArchitecture {
        hidden_layers: 3,
        width: 32,
    },
];

/// The architecture followed along its gradient steps (Fig. 5.8): π_b's own.
pub const TRACKED: MlpArchitecture = ARCHITECTURES[2];

/// The gradient steps at which Fig. 5.8 evaluates the IS estimate.
pub const CHECKPOINTS: [usize; 7] = [1, 3, 10, 30, 100, 300, 1000];

/// The estimators of Fig. 5.7.
const VARIANTS: [EstimatorKind; 2] = [Is, Pdis];

/// What one trial gives.
struct TrialOutput {
    /// `[series]`: IS and PDIS with OIS, then with each architecture's π_D.
    estimates: Vec<f64>,
    /// The validation loss of each architecture's kept network.
    validation: Vec<f64>,
    /// Per checkpoint: (IS estimate, training loss, validation loss).
    along: Vec<(f64, f64, f64)>,
}

/// The series, in the order of [`TrialOutput::estimates`].
fn series() -> Vec<(EstimatorKind, Weights)> {
    std::iter::once(Weights::Ois)
        .chain(ARCHITECTURES.iter().map(|&a| Weights::RisMlp(a)))
        .flat_map(|w| VARIANTS.iter().map(move |&k| (k, w)))
        .collect()
}

/// The IS family on `log` with `behavior`, and the fitted π_D's summary.
fn run_estimate(
    log: &LogSet,
    kinds: &[EstimatorKind],
    behavior: Behavior,
    training: MlpTraining,
) -> Result<(Vec<f64>, Option<BehaviorSummary>)> {
    let options = EstimateOptions {
        estimators: kinds.to_vec(),
        behavior,
        training,
        ..EstimateOptions::default()
    };
    let report = estimate(log, &options)?;
    let values = kinds
        .iter()
        .map(|k| report.estimates.get(k.name()).copied().unwrap_or(f64::NAN))
        .collect();
    Ok((values, report.diagnostics.behavior_fit))
}

/// The losses of a fit: (training at its last point, validation of the kept network).
fn losses(summary: Option<&BehaviorSummary>) -> (f64, f64) {
    match summary {
        Some(BehaviorSummary::Mlp {
            curve,
            best_validation,
            ..
        }) => (curve.last().map_or(f64::NAN, |p| p.train), *best_validation),
        _ => (f64::NAN, f64::NAN),
    }
}

fn ris(arch: MlpArchitecture) -> Behavior {
    Behavior::Ris {
        window: Window::Steps(0),
        class: BehaviorClass::Mlp(arch),
    }
}

fn trial<E: Environment>(env: &E, pair: &PolicyPair, m: u64, seed: u64) -> Result<TrialOutput> {
    let log = draw_log(env, pair, m, seed)?;
    let training = MlpTraining {
        seed,
        ..MlpTraining::default()
    };
    let (mut estimates, _) = run_estimate(&log, &VARIANTS, Behavior::Logged, training)?;
    let mut validation = Vec::new();
    for &arch in &ARCHITECTURES {
        let (values, fit) = run_estimate(&log, &VARIANTS, ris(arch), training)?;
        estimates.extend(values);
        validation.push(losses(fit.as_ref()).1);
    }
    let along = CHECKPOINTS
        .iter()
        .map(|&steps| {
            let fixed = MlpTraining {
                max_steps: steps,
                early_stopping: false,
                ..training
            };
            let (values, fit) = run_estimate(&log, &[Is], ris(TRACKED), fixed)?;
            let (train, val) = losses(fit.as_ref());
            Ok((values[0], train, val))
        })
        .collect::<Result<_>>()?;
    Ok(TrialOutput {
        estimates,
        validation,
        along,
    })
}

/// The experiment inside its domain.
struct Task<'a> {
    scale: &'a Scale,
    truth_episodes: u64,
    progress: &'a mut dyn FnMut(&str),
}

/// What the task hands back: the raw outputs per size, the truth and the notes.
struct TaskOutput {
    per_size: Vec<Vec<TrialOutput>>,
    truth: f64,
    notes: Vec<String>,
}

impl DomainTask for Task<'_> {
    type Output = TaskOutput;

    fn run<E: Environment>(
        self,
        env: &E,
        mdp: Option<&dyn TabularMdp>,
        defaults: &dyn Fn() -> Result<PolicyPair>,
    ) -> Result<TaskOutput> {
        let pair = defaults()?;
        let t = truth(env, mdp, pair.eval.as_ref(), self.truth_episodes, 0x5EED)?;
        let mut notes = domain_notes(
            Domain::CartpoleSwingup,
            &pair,
            &t,
            "; the dissertation's Hopper and HalfCheetah are not bundled",
        );
        notes.push(
            format!(
                "π_D: Gaussian with a tanh MLP mean and a state-independent σ, full-batch Adam (step {}, at most {} steps), {:.0}% of the episodes held out, early stopping after {} steps without a lower validation loss",
                MlpTraining::default().learning_rate,
                MlpTraining::default().max_steps,
                MlpTraining::default().validation * 100.0,
                MlpTraining::default().patience
            ),
        );
        let mut per_size = Vec::new();
        for &m in &self.scale.sizes {
            let outputs = parallel_trials(self.scale, &format!("m = {m}"), self.progress, |k| {
                trial(env, &pair, m, trial_seed(self.scale.seed, 0, m, k, 0))
            })?;
            per_size.push(outputs);
        }
        if t.std_error.is_some() {
            notes.push("every MSE includes the Monte Carlo truth's own squared error".to_string());
        }
        Ok(TaskOutput {
            per_size,
            truth: t.value,
            notes,
        })
    }
}

/// Runs the experiment at `scale` with the truth from `truth_episodes` rollouts of π_e.
///
/// # Errors
/// Any error of generation, fitting or estimation.
pub fn run(
    scale: &Scale,
    truth_episodes: u64,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let out = with_domain(
        Domain::CartpoleSwingup,
        &DomainOptions::default(),
        Task {
            scale,
            truth_episodes,
            progress,
        },
    )?;
    let series = series();
    let mut rows = Vec::new();
    let mut estimates = vec![Vec::new(); series.len()];
    for (&m, outputs) in scale.sizes.iter().zip(&out.per_size) {
        for (i, &(kind, weights)) in series.iter().enumerate() {
            let values: Vec<f64> = outputs.iter().map(|o| o.estimates[i]).collect();
            if let Some(stats) = error_stats(&values, out.truth) {
                rows.push(Row {
                    setting: "off-policy".into(),
                    estimator: kind.name().into(),
                    weights: weights.name(),
                    m,
                    stats,
                    truth: out.truth,
                });
            }
            estimates[i].push(values);
        }
    }
    let mut settings = BTreeMap::new();
    settings.insert(
        "off-policy",
        SettingEstimates {
            series: series.clone(),
            estimates,
            truth: out.truth,
        },
    );
    let comparisons = ARCHITECTURES
        .iter()
        .flat_map(|&a| {
            VARIANTS.iter().map(move |&estimator| Comparison {
                setting: "off-policy",
                estimator,
                baseline: Weights::Ois,
                candidate: Weights::RisMlp(a),
                claim: "Fig. 5.7: the architecture of the lowest validation loss (2 hidden layers there) has lower MSE than OIS; the lowest validation loss does not always give the lowest MSE",
            })
        })
        .collect();
    let (sections, files) = training_outputs(scale, &out);
    Ok(ExperimentResult {
        experiment: Experiment::RisNn,
        scale: scale.clone(),
        rows,
        figures: Vec::new(),
        comparisons,
        settings,
        notes: out.notes,
        sections,
        files,
    })
}

/// The architecture table and Fig. 5.8's numbers, plot and CSV (at the largest m).
fn training_outputs(scale: &Scale, out: &TaskOutput) -> (Vec<String>, Vec<(String, String)>) {
    let (Some(&m), Some(outputs)) = (scale.sizes.last(), out.per_size.last()) else {
        return (Vec::new(), Vec::new());
    };
    let truth = out.truth;
    let mut table = format!(
        "## Architectures (Fig. 5.7), m = {m}\n\n| π_D | MSE of IS | MSE of PDIS | validation loss (mean NLL per step) |\n| --- | --- | --- | --- |\n"
    );
    let column = |i: usize| -> Vec<f64> { outputs.iter().map(|o| o.estimates[i]).collect() };
    let mse = |i: usize| {
        error_stats(&column(i), truth)
            .map_or("–".into(), |s| format!("{:.4e} ± {:.1e}", s.mse, s.ci95))
    };
    let _ = writeln!(table, "| OIS (true π_b) | {} | {} | – |", mse(0), mse(1));
    let mut best: Option<(f64, usize)> = None;
    for (a, arch) in ARCHITECTURES.iter().enumerate() {
        let val: Vec<f64> = outputs
            .iter()
            .map(|o| o.validation[a])
            .filter(|v| v.is_finite())
            .collect();
        let (v, ci) = mean_and_ci(&val);
        if best.is_none_or(|(b, _)| v < b) {
            best = Some((v, a));
        }
        let _ = writeln!(
            table,
            "| {arch} | {} | {} | {v:.4} ± {ci:.4} |",
            mse(2 + 2 * a),
            mse(3 + 2 * a)
        );
    }
    if let Some((_, a)) = best {
        let _ = writeln!(
            table,
            "\nLowest validation loss: {} (IS MSE {} against OIS's {}).",
            ARCHITECTURES[a],
            mse(2 + 2 * a),
            mse(0)
        );
    }
    let bar = |label: String, i: usize, highlight: bool| {
        let stats = error_stats(&column(i), truth);
        Bar {
            label,
            value: stats.as_ref().map_or(f64::NAN, |s| s.mse),
            ci95: stats.as_ref().map_or(0.0, |s| s.ci95),
            highlight,
        }
    };
    let mut fig5_7 = vec![bar("OIS".into(), 0, true)];
    fig5_7.extend(ARCHITECTURES.iter().enumerate().map(|(a, arch)| {
        bar(
            arch.to_string(),
            2 + 2 * a,
            best.is_some_and(|(_, b)| b == a),
        )
    }));
    // Fig. 5.8: along the gradient steps of the tracked architecture.
    let ois = error_stats(&column(0), truth);
    let mut csv = String::from(
        "step,is_mse,is_mse_ci95,is_mean_estimate,train_nll,validation_nll,ois_is_mse\n",
    );
    let mut md = format!(
        "## Along the gradient steps (Fig. 5.8), {TRACKED}, m = {m}\n\n| step | MSE of IS | mean estimate | training loss | validation loss |\n| --- | --- | --- | --- | --- |\n"
    );
    let mut points = Vec::new();
    for (c, &step) in CHECKPOINTS.iter().enumerate() {
        let est: Vec<f64> = outputs.iter().map(|o| o.along[c].0).collect();
        let train: Vec<f64> = outputs.iter().map(|o| o.along[c].1).collect();
        let val: Vec<f64> = outputs.iter().map(|o| o.along[c].2).collect();
        let (train, val) = (mean_and_ci(&train).0, mean_and_ci(&val).0);
        if let Some(s) = error_stats(&est, truth) {
            let _ = writeln!(
                csv,
                "{step},{},{},{},{train},{val},{}",
                s.mse,
                s.ci95,
                s.mean,
                ois.as_ref().map_or(f64::NAN, |o| o.mse)
            );
            let _ = writeln!(
                md,
                "| {step} | {:.4e} ± {:.1e} | {:.4e} | {train:.4} | {val:.4} |",
                s.mse, s.ci95, s.mean
            );
            points.push((step as f64, s.mse, s.mse - s.ci95, s.mse + s.ci95));
        }
    }
    let _ = writeln!(
        md,
        "\nv(π_e) = {truth:.4}; OIS's IS MSE at this m: {}.",
        ois.as_ref()
            .map_or("–".into(), |o| format!("{:.4e}", o.mse))
    );
    let mut series = vec![Series {
        label: format!("IS (RIS(0), {TRACKED})"),
        points: points.clone(),
        dashed: false,
    }];
    if let Some(o) = &ois {
        series.push(Series {
            label: "IS (OIS)".into(),
            points: points
                .iter()
                .map(|p| (p.0, o.mse, o.mse - o.ci95, o.mse + o.ci95))
                .collect(),
            dashed: true,
        });
    }
    let svg = render(&Plot {
        title: format!("Fig. 5.8: MSE of RIS along the gradient steps of π_D, m = {m}"),
        x_label: "gradient steps".into(),
        y_label: "mean squared error".into(),
        series,
        linear_y: false,
    });
    (
        vec![table, md],
        vec![
            (
                "fig5_7.svg".into(),
                bars(
                    &format!("Fig. 5.7: MSE of IS with OIS and MLP π_D weights, m = {m}"),
                    "mean squared error (dark: OIS and the lowest validation loss)",
                    &fig5_7,
                ),
            ),
            ("training.csv".into(), csv),
            ("fig5_8.svg".into(), svg),
        ],
    )
}
