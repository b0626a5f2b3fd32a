//! Chapter 3's experiments (Section 3.5): behavior policy gradient against on-policy Monte
//! Carlo, K trials per series, each trial a BPG run from π_e with its own seed.
//!
//! - `bpg-gridworld` (Figs. 3.1, 3.2a): π1 and π2 of the 4×4 grid world; MSE of the running
//!   estimate and the variance of IS(π_e, H, π_{θ_i}) per iteration, BPG (IS, α = 5·10⁻⁶)
//!   against MC (α = 0); and the final behavior policy's MSE with 100 trajectories against MC's
//!   with 100, from the exact variances ([`crate::learn::bpg::variance`]).
//! - `bpg-step-size` (Fig. 3.3): the variance per iteration for several α (π1).
//! - `rare-event` (Fig. 3.5b): `gridworld-rare` with π_e = π1 taking UP in the start with
//!   probability p; the relative decrease (V_i − V_f)/V_i of the exact variance after BPG.
//! - `bpg-continuous` and `dr-bpg`: [`super::bpg_control`].
//!
//! Trial k of every series draws from the same seed, so BPG and MC share their first batch.

use std::fmt::Write as _;

use crate::domains::catalog::gridworld_pi1_pi2;
use crate::domains::env::{Environment, exact_value};
use crate::domains::gridworld::{Gridworld, UP};
use crate::error::{Error, Result};
use crate::learn::bpg::variance::is_variance;
use crate::learn::bpg::{BpgOptions, Objective, bpg, initial_behavior};
use crate::policies::Policy;
use crate::policy::TabularPolicy;

use super::svg::{Plot, Series, render};
use super::table::mean_and_ci;
use super::trials::{Scale, parallel_trials, trial_seed};
use super::{Experiment, ExperimentConfig, ExperimentResult};

/// One series: its label and BPG settings (the seed is set per trial).
pub struct SeriesSpec {
    /// The legend's text.
    pub label: String,
    /// BPG's settings.
    pub options: BpgOptions,
    /// Drawn dashed (the on-policy baselines).
    pub dashed: bool,
}

/// What one trial of a series gave, per iteration, and its final θ.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// The running estimate after each iteration.
    pub estimates: Vec<f64>,
    /// The batch variance of the per-episode estimates at each iteration.
    pub variances: Vec<f64>,
    /// θ_n.
    pub params: Vec<f64>,
}

/// K trials of `spec` in `env`, in trial order.
///
/// # Errors
/// Any error of BPG.
pub fn run_series<E: Environment>(
    env: &E,
    eval: &dyn Policy,
    spec: &SeriesSpec,
    scale: &Scale,
    salt: u64,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<Trace>> {
    parallel_trials(scale, &spec.label, progress, |k| {
        let options = BpgOptions {
            seed: trial_seed(scale.seed, salt, 0, k, 0),
            ..spec.options
        };
        let mut behavior = initial_behavior(eval)?;
        let mut trace = Trace {
            estimates: Vec::with_capacity(options.iterations),
            variances: Vec::with_capacity(options.iterations),
            params: Vec::new(),
        };
        bpg(env, behavior.as_mut(), eval, &options, |it, _| {
            trace.estimates.push(it.estimate);
            trace.variances.push(it.batch_variance);
            Ok(())
        })?;
        trace.params = behavior.params();
        Ok(trace)
    })
}

/// Series results of one panel: (label, dashed, traces) and v(π_e).
pub struct Panel {
    /// The panel's name in the CSV, e.g. `pi1`.
    pub name: String,
    /// v(π_e).
    pub truth: f64,
    /// (spec, its trials).
    pub series: Vec<(SeriesSpec, Vec<Trace>)>,
}

/// Iterations plotted: every one up to 10, then about 20 per decade.
fn plotted(n: usize) -> Vec<usize> {
    let mut out: Vec<usize> = (0..n.min(10)).collect();
    let mut x = 10.0f64;
    while (x as usize) < n {
        if out.last() != Some(&(x as usize)) {
            out.push(x as usize);
        }
        x *= 10f64.powf(0.05);
    }
    if n > 0 && out.last() != Some(&(n - 1)) {
        out.push(n - 1);
    }
    out
}

/// `results.csv` rows of `panels`: MSE of the running estimate and mean batch variance with
/// their 95% half-widths at each plotted iteration.
pub fn csv(panels: &[Panel]) -> String {
    let mut s = String::from(
        "panel,series,iteration,episodes,mse,mse_ci95,variance,variance_ci95,trials,truth\n",
    );
    for p in panels {
        for (spec, traces) in &p.series {
            for i in plotted(spec.options.iterations) {
                let (mse, mci) = at(traces, i, |t| (t.estimates[i] - p.truth).powi(2));
                let (var, vci) = at(traces, i, |t| t.variances[i]);
                let _ = writeln!(
                    s,
                    "{},{},{i},{},{mse:?},{mci:?},{var:?},{vci:?},{},{:?}",
                    p.name,
                    spec.label,
                    (i as u64 + 1) * spec.options.batch,
                    traces.len(),
                    p.truth
                );
            }
        }
    }
    s
}

fn at(traces: &[Trace], i: usize, f: impl Fn(&Trace) -> f64) -> (f64, f64) {
    let x: Vec<f64> = traces
        .iter()
        .filter(|t| i < t.estimates.len())
        .map(f)
        .filter(|v| v.is_finite())
        .collect();
    if x.is_empty() {
        (f64::NAN, f64::NAN)
    } else {
        mean_and_ci(&x)
    }
}

/// A figure of `panel`'s MSE (`variance = false`) or variance per iteration, log–log.
pub fn figure(file: &str, title: &str, panels: &[&Panel], variance: bool) -> (String, String) {
    let mut series = Vec::new();
    for p in panels {
        for (spec, traces) in &p.series {
            let points = plotted(spec.options.iterations)
                .into_iter()
                .map(|i| {
                    let (y, ci) = if variance {
                        at(traces, i, |t| t.variances[i])
                    } else {
                        at(traces, i, |t| (t.estimates[i] - p.truth).powi(2))
                    };
                    ((i + 1) as f64, y, y - ci, y + ci)
                })
                .collect();
            let label = match panels.len() {
                1 => spec.label.clone(),
                _ => format!("{} ({})", spec.label, p.name),
            };
            series.push(Series {
                label,
                points,
                dashed: spec.dashed,
            });
        }
    }
    let y_label = if variance {
        "variance of the one-episode estimate"
    } else {
        "mean squared error"
    };
    let svg = render(&Plot {
        title: title.into(),
        x_label: "iteration".into(),
        y_label: y_label.into(),
        series,
        linear_y: false,
    });
    (file.to_string(), svg)
}

/// The series BPG with `objective` at `alpha` and its α = 0 baseline, `iterations` of `batch`
/// episodes each.
pub fn pair(
    objective: Objective,
    alpha: f64,
    (iterations, batch): (usize, u64),
    labels: (&str, &str),
) -> Vec<SeriesSpec> {
    let options = BpgOptions {
        objective,
        iterations,
        batch,
        step_size: alpha,
        ..BpgOptions::gridworld()
    };
    vec![
        SeriesSpec {
            label: labels.0.into(),
            options,
            dashed: false,
        },
        SeriesSpec {
            label: labels.1.into(),
            options: BpgOptions {
                step_size: 0.0,
                ..options
            },
            dashed: true,
        },
    ]
}

/// (iterations, episodes per iteration) of `config`: `--iterations` (default `iterations`)
/// and its first size.
pub fn shape(config: &ExperimentConfig, iterations: usize) -> (usize, u64) {
    (config.iterations.unwrap_or(iterations), config.sizes[0])
}

/// The exact variance of IS with each trial's final softmax θ, and on-policy.
fn final_variances(
    mdp: &Gridworld,
    eval: &TabularPolicy,
    traces: &[Trace],
    template: &dyn Policy,
) -> Result<(Vec<f64>, f64)> {
    let info = mdp.info();
    let on = is_variance(mdp, eval, eval, info.gamma, info.horizon);
    let finals = traces
        .iter()
        .map(|t| {
            let mut b = initial_behavior(template)?;
            b.set_params(&t.params);
            let table = b.to_spec().to_table().map_err(Error::Internal)?;
            Ok(is_variance(mdp, &table, eval, info.gamma, info.horizon))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((finals, on))
}

fn table_of(policy: &dyn Policy) -> Result<TabularPolicy> {
    policy.to_spec().to_table().map_err(Error::Internal)
}

/// The BPG settings behind a run, for the notes.
fn describe(spec: &SeriesSpec) -> String {
    let o = &spec.options;
    format!(
        "{}: {} iterations of {} episodes, α = {:e}, objective {}, baseline {}",
        spec.label,
        o.iterations,
        o.batch,
        o.step_size,
        o.objective.name(),
        o.baseline
    )
}

/// `bpg-gridworld`: Figs. 3.1a/b and 3.2a.
///
/// # Errors
/// Any error of BPG.
pub fn gridworld(
    config: &ExperimentConfig,
    scale: &Scale,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let world = Gridworld::new(0.0).map_err(Error::Internal)?;
    let info = world.info();
    let (pi1, pi2, recipe) = gridworld_pi1_pi2(7)?;
    let mut panels = Vec::new();
    let mut table = String::from(
        "## Final behavior policy (Section 3.5.2.1)\n\nMSE of IS with 100 trajectories of the final π_θ against on-policy MC with 100, from the exact one-episode variances (MSE = Var / 100 for both, an unbiased estimator), averaged over the trials.\n\n| π_e | Var(MC) | mean Var(final π_θ) ± 95% | MSE lower by | dissertation |\n| --- | --- | --- | --- | --- |\n",
    );
    for (salt, (name, spec, claim)) in
        [("pi1", &pi1, "85.48% lower"), ("pi2", &pi2, "31.02% lower")]
            .into_iter()
            .enumerate()
    {
        let eval = spec.to_policy().map_err(Error::Internal)?;
        let eval_table = table_of(eval.as_ref())?;
        let truth = exact_value(&world, &eval_table, info.gamma, info.horizon);
        let alpha = config.step_size.unwrap_or(GRIDWORLD_STEP);
        let specs = pair(Objective::Is, alpha, shape(config, 1000), ("BPG", "MC"));
        let mut series = Vec::new();
        for s in specs {
            let traces = run_series(&world, eval.as_ref(), &s, scale, salt as u64, progress)?;
            series.push((s, traces));
        }
        let (finals, on) = final_variances(&world, &eval_table, &series[0].1, eval.as_ref())?;
        let (mean, ci) = mean_and_ci(&finals);
        let _ = writeln!(
            table,
            "| {name} (v = {truth:.3}) | {on:.2} | {mean:.2} ± {ci:.2} | {:.2}% | {claim} |",
            100.0 * (1.0 - mean / on)
        );
        panels.push(Panel {
            name: name.into(),
            truth,
            series,
        });
    }
    let mut notes = vec![
        "domain `gridworld` (Appendix F.1.1), L = 100, γ = 1".to_string(),
        format!("π1, π2: {recipe}"),
    ];
    notes.extend(panels[0].series.iter().map(|(s, _)| describe(s)));
    let files = vec![
        ("bpg.csv".into(), csv(&panels)),
        figure(
            "fig3_1a.svg",
            "Fig. 3.1a: Grid World, π_e = π1",
            &[&panels[0]],
            false,
        ),
        figure(
            "fig3_1b.svg",
            "Fig. 3.1b: Grid World, π_e = π2",
            &[&panels[1]],
            false,
        ),
        figure(
            "fig3_2a.svg",
            "Fig. 3.2a: variance of IS(π_e, H, π_θ)",
            &[&panels[0], &panels[1]],
            true,
        ),
    ];
    Ok(ExperimentResult::of_files(
        Experiment::BpgGridworld,
        scale,
        notes,
        vec![table],
        files,
    ))
}

/// BPG's step size in `bpg-gridworld` (Section 3.5.2.1).
pub const GRIDWORLD_STEP: f64 = 5e-6;

/// BPG's step size in `rare-event` (the dissertation does not give it).
pub const RARE_EVENT_STEP: f64 = 1e-5;

/// The step sizes of `bpg-step-size`.
pub const STEP_SIZES: [f64; 5] = [1e-6, 5e-6, 1e-5, 5e-5, 1e-4];

/// `bpg-step-size`: Fig. 3.3.
///
/// # Errors
/// Any error of BPG.
pub fn step_size(
    config: &ExperimentConfig,
    scale: &Scale,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let world = Gridworld::new(0.0).map_err(Error::Internal)?;
    let info = world.info();
    let (pi1, _, recipe) = gridworld_pi1_pi2(7)?;
    let eval = pi1.to_policy().map_err(Error::Internal)?;
    let truth = exact_value(&world, &table_of(eval.as_ref())?, info.gamma, info.horizon);
    let mut series = Vec::new();
    for alpha in STEP_SIZES {
        let mut s = pair(Objective::Is, alpha, shape(config, 250), ("", "")).remove(0);
        s.label = format!("α = {alpha:e}");
        let traces = run_series(&world, eval.as_ref(), &s, scale, 0, progress)?;
        series.push((s, traces));
    }
    let panel = Panel {
        name: "pi1".into(),
        truth,
        series,
    };
    let mut section = String::from(
        "## Variance after the last iteration (Fig. 3.3)\n\n| α | variance at iteration 1 | at the last |\n| --- | --- | --- |\n",
    );
    for (s, traces) in &panel.series {
        let last = s.options.iterations - 1;
        let _ = writeln!(
            section,
            "| {} | {:.2} | {:.2} |",
            s.label,
            at(traces, 0, |t| t.variances[0]).0,
            at(traces, last, |t| t.variances[last]).0
        );
    }
    section.push_str(
        "\nThe dissertation: BPG is robust to the step size, but diverges for the largest ones.\n",
    );
    let notes = vec![
        format!("π_e = π1 of `gridworld`: {recipe}"),
        describe(&panel.series[0].0),
    ];
    let files = vec![
        ("bpg.csv".into(), csv(std::slice::from_ref(&panel))),
        figure(
            "fig3_3.svg",
            "Fig. 3.3: step-size sensitivity (π1)",
            &[&panel],
            true,
        ),
    ];
    Ok(ExperimentResult::of_files(
        Experiment::BpgStepSize,
        scale,
        notes,
        vec![section],
        files,
    ))
}

/// The probabilities p of `rare-event`.
pub const RARE_P: [f64; 9] = [0.001, 0.005, 0.01, 0.05, 0.1, 0.2, 0.4, 0.6, 0.8];

/// `rare-event`: Fig. 3.5b.
///
/// # Errors
/// Any error of BPG.
pub fn rare_event(
    config: &ExperimentConfig,
    scale: &Scale,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let world = Gridworld::rare_event();
    let (pi1, _, recipe) = gridworld_pi1_pi2(7)?;
    let pi1 = pi1.to_table().map_err(Error::Internal)?;
    let mut csv =
        String::from("p,initial_variance,relative_decrease,relative_decrease_ci95,trials\n");
    let mut points = Vec::new();
    let alpha = config.step_size.unwrap_or(RARE_EVENT_STEP);
    for (salt, &p) in RARE_P.iter().enumerate() {
        let eval = world.with_start_action(&pi1, UP, p).map_err(Error::usage)?;
        let mut s = pair(Objective::Is, alpha, shape(config, 500), ("", "")).remove(0);
        s.label = format!("p = {p}");
        let traces = run_series(&world, &eval, &s, scale, salt as u64, progress)?;
        let (finals, on) = final_variances(&world, &eval, &traces, &eval)?;
        let decrease: Vec<f64> = finals.iter().map(|v| (on - v) / on).collect();
        let (mean, ci) = mean_and_ci(&decrease);
        let _ = writeln!(csv, "{p},{on:?},{mean:?},{ci:?},{}", traces.len());
        points.push((p, mean, mean - ci, mean + ci));
    }
    let svg = render(&Plot {
        title: "Fig. 3.5b: relative variance decrease against p".into(),
        x_label: "p, π_e's probability of the rare UP".into(),
        y_label: "(V_i − V_f) / V_i".into(),
        series: vec![Series {
            label: "BPG".into(),
            points: points.clone(),
            dashed: false,
        }],
        linear_y: true,
    });
    let mut section = String::from(
        "## Relative variance decrease (Fig. 3.5b)\n\nV_i: the exact variance of on-policy MC; V_f: of IS with the final π_θ (dynamic programming), mean over the trials.\n\n| p | (V_i − V_f) / V_i |\n| --- | --- |\n",
    );
    for (p, m, lo, _) in &points {
        let _ = writeln!(section, "| {p} | {m:.3} ± {:.1e} |", m - lo);
    }
    section.push_str("\nThe dissertation: the decrease is largest when the rewarding UP is rare (p near 0) and shrinks as p approaches 1.\n");
    let notes = vec![
        "domain `gridworld-rare` (Section 3.5.4): UP in the start jumps to the goal with +50"
            .to_string(),
        format!("π_e: π1 ({recipe}) with UP in the start taken with probability p"),
        format!(
            "BPG: {} iterations of {} episodes, α = {:e}, IS with the baseline",
            config.iterations.unwrap_or(500),
            config.sizes[0],
            alpha
        ),
    ];
    let files = vec![("rare_event.csv".into(), csv), ("fig3_5b.svg".into(), svg)];
    Ok(ExperimentResult::of_files(
        Experiment::RareEvent,
        scale,
        notes,
        vec![section],
        files,
    ))
}
