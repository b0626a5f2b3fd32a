//! `ripe experiment pps` (Fig. 4.2) and `ripe experiment off-policy-pg` (Table 4.1, Fig. 4.1):
//! Chapter 4's study on Cart Pole with linear softmax policies (Section 4.4.1).
//!
//! - `pps`: K trials of parallel policy search and of the on-policy trust-region learner from
//!   the uniform policy with L = 25 (Section 4.4.1.3), m trajectories per iteration; v(π_θ) per
//!   iteration by Monte Carlo on fixed evaluation streams. Fig. 4.2a: the mean with its 95%
//!   interval; 4.2b/c: every trial.
//! - `off-policy-pg`: per trial, from the uniform target π_θ0 (L = 200): one on-policy batch,
//!   one of a random π_b (weights uniform on ±[`RANDOM_WEIGHT`]) and one of a π_b optimised for
//!   IS evaluation of π_θ0 by [`BEHAVIOR_ITERATIONS`] KL-constrained behavior steps (eq. F.2;
//!   the dissertation uses BPG, Algorithm 2, whose direction this is), m trajectories each;
//!   the gradient of eq. 4.2 from each, and the line-searched step (Table 4.1). Fig. 4.1: 10
//!   iterations of off-policy REINFORCE on one batch of 100 trajectories of the optimised π_b
//!   against on-policy REINFORCE with 100 fresh trajectories per iteration.

use std::fmt::Write as _;

use rand::RngExt;

use super::svg::{Plot, Series, render};
use super::table::mean_and_ci;
use super::trials::{Scale, parallel_trials, trial_seed};
use super::{Experiment, ExperimentResult};
use crate::domains::cartpole::CartPole;
use crate::domains::env::Environment;
use crate::domains::sample::episode_rng;
use crate::error::{Error, Result};
use crate::learn::off_policy_pg::{
    Evaluation, Source, line_search, off_policy_gradient, reinforce_with_line_search,
};
use crate::learn::pps::{
    Learner, PpsOptions, evaluate, initial_policy, learn, optimize_behavior, records_csv,
};
use crate::learn::sampled::SampledBatch;
use crate::learn::trust_region::TrustRegionOptions;
use crate::policies::Policy;
use crate::policies::linear_softmax::LinearSoftmaxPolicy;

/// Iterations of Fig. 4.2.
pub const PPS_ITERATIONS: usize = 350;
/// The trust-region bound ε = ε_b of both steps (not stated in the dissertation).
pub const MAX_KL: f64 = 0.01;
/// Monte Carlo episodes per value of π_θ.
pub const EVAL_EPISODES: u64 = 100;
/// L of Table 4.1 and Fig. 4.1 (not stated; Gym's CartPole-v0 stops at 200).
pub const OFF_POLICY_HORIZON: usize = 200;
/// The random π_b's weights are uniform on ±this.
pub const RANDOM_WEIGHT: f64 = 0.1;
/// Behavior steps that optimise π_b for π_θ0.
pub const BEHAVIOR_ITERATIONS: usize = 20;
/// Trajectories per behavior step.
pub const BEHAVIOR_EPISODES: u64 = 100;
/// Iterations of Fig. 4.1.
pub const MULTI_STEP_ITERATIONS: usize = 10;
/// Trajectories of Fig. 4.1's batches.
pub const MULTI_STEP_EPISODES: u64 = 100;
/// Monte Carlo episodes per value of the line search.
pub const LINE_SEARCH_EPISODES: u64 = 300;

/// A figure's series from per-trial curves: the mean and its 95% interval at each iteration.
fn mean_series(label: &str, curves: &[Vec<f64>], dashed: bool) -> Series {
    let len = curves.iter().map(Vec::len).min().unwrap_or(0);
    let points = (0..len)
        .map(|i| {
            let column: Vec<f64> = curves.iter().map(|c| c[i]).collect();
            let (m, ci) = mean_and_ci(&column);
            ((i + 1) as f64, m, m - ci, m + ci)
        })
        .collect();
    Series {
        label: label.into(),
        points,
        dashed,
    }
}

fn plot(title: &str, series: Vec<Series>) -> String {
    render(&Plot {
        title: title.into(),
        x_label: "iteration".into(),
        y_label: "v(π_θ), average return".into(),
        series,
        linear_y: true,
    })
}

/// `ripe experiment pps`: Fig. 4.2 with m = `scale.sizes[0]` trajectories per iteration.
///
/// # Errors
/// Those of [`learn`].
pub fn run_pps(
    scale: &Scale,
    iterations: usize,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let env = CartPole::default();
    let m = scale.sizes[0];
    let options = |seed| PpsOptions {
        iterations,
        episodes: m,
        horizon: env.horizon(),
        target: TrustRegionOptions::with_max_kl(MAX_KL),
        behavior: TrustRegionOptions::with_max_kl(MAX_KL),
        eval_episodes: EVAL_EPISODES,
        seed,
    };
    let mut runs = Vec::new();
    for learner in [Learner::Pps, Learner::Trpo] {
        let label = format!("pps: {}", learner.name());
        let records = parallel_trials(scale, &label, progress, |k| {
            let mut target = initial_policy(&env.info())?;
            // The same seed for both learners: the first batch and every evaluation coincide.
            let seed = trial_seed(scale.seed, 4, m, k, 0);
            learn(&env, learner, &mut target, &options(seed), |_| Ok(()))
        })?;
        runs.push((learner, records));
    }
    let curves = |i: usize| -> Vec<Vec<f64>> {
        runs[i]
            .1
            .iter()
            .map(|r| r.iter().map(|x| x.value).collect())
            .collect()
    };
    let (pps, trpo) = (curves(0), curves(1));
    let csv_runs: Vec<_> = runs
        .iter()
        .flat_map(|(l, rs)| rs.iter().enumerate().map(move |(k, r)| (*l, k, &r[..])))
        .collect();
    let each = |name: &str, c: &[Vec<f64>]| -> Vec<Series> {
        c.iter()
            .enumerate()
            .map(|(k, v)| Series {
                label: format!("{name} trial {k}"),
                points: v
                    .iter()
                    .enumerate()
                    .map(|(i, &y)| ((i + 1) as f64, y, y, y))
                    .collect(),
                dashed: false,
            })
            .collect()
    };
    let files = vec![
        ("learning.csv".to_string(), records_csv(&csv_runs)),
        (
            "fig4_2a.svg".to_string(),
            plot(
                "Fig. 4.2a: PPS vs TRPO, Cart Pole L = 25, mean and 95% interval",
                vec![
                    mean_series("PPS", &pps, false),
                    mean_series("TRPO", &trpo, true),
                ],
            ),
        ),
        (
            "fig4_2b.svg".to_string(),
            plot("Fig. 4.2b: every PPS trial", each("PPS", &pps)),
        ),
        (
            "fig4_2c.svg".to_string(),
            plot("Fig. 4.2c: every TRPO trial", each("TRPO", &trpo)),
        ),
    ];
    let mut table = String::from(
        "## Fig. 4.2: mean v(π_θ) (95% half-width) over the trials\n\n| iteration | PPS | TRPO |\n| --- | --- | --- |\n",
    );
    let marks: Vec<usize> = [1, 10, 25, 50, 100, 150, 200, 250, 300, 350]
        .into_iter()
        .filter(|&i| i <= iterations)
        .chain(std::iter::once(iterations))
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    for i in marks {
        let at = |c: &[Vec<f64>]| mean_and_ci(&c.iter().map(|v| v[i - 1]).collect::<Vec<_>>());
        let ((a, ha), (b, hb)) = (at(&pps), at(&trpo));
        let _ = writeln!(table, "| {i} | {a:.2} ({ha:.2}) | {b:.2} ({hb:.2}) |");
    }
    let stuck = |c: &[Vec<f64>]| {
        c.iter()
            .filter(|v| v.last().is_some_and(|&x| x < v[0] + 2.0))
            .count()
    };
    let _ = writeln!(
        table,
        "\nTrials whose final value is within 2 of their start: PPS {} of {}, TRPO {} of {}. \
         The dissertation (Section 4.4.2.3): PPS learns faster early, then its mean drops below \
         TRPO's; some PPS trials fail to improve at all, TRPO learns slower but stably.",
        stuck(&pps),
        pps.len(),
        stuck(&trpo),
        trpo.len()
    );
    let notes = vec![
        format!(
            "Cart Pole with L = {}, linear softmax policies over (1, x, ẋ, θ, θ̇) from the uniform policy",
            env.horizon()
        ),
        format!(
            "m = {m} trajectories per iteration, {iterations} iterations, ε = ε_b = {MAX_KL}, 10 CG iterations, damping 0.01, 10 backtracks"
        ),
        format!(
            "v(π_θ) per iteration: {EVAL_EPISODES} Monte Carlo episodes on fixed streams (not learning data)"
        ),
    ];
    Ok(ExperimentResult::of_files(
        Experiment::Pps,
        scale,
        notes,
        vec![table],
        files,
    ))
}

/// A random linear softmax like `like`, weights uniform on ±[`RANDOM_WEIGHT`].
fn random_policy(like: &LinearSoftmaxPolicy, seed: u64) -> LinearSoftmaxPolicy {
    let mut rng = episode_rng(seed, 0);
    let theta: Vec<f64> = (0..like.num_params())
        .map(|_| RANDOM_WEIGHT * (2.0 * rng.random::<f64>() - 1.0))
        .collect();
    let mut p = like.clone();
    p.set_params(&theta);
    p
}

/// What one trial of `off-policy-pg` gives.
struct OffPolicyTrial {
    /// v(π_θ0).
    start: f64,
    /// Table 4.1: the value after the line-searched step, per method.
    one_step: [f64; 3],
    /// Fig. 4.1: values per iteration, (on-policy, off-policy with the optimised π_b).
    multi: (Vec<f64>, Vec<f64>),
}

/// The methods of Table 4.1.
const METHODS: [&str; 3] = ["Random π_b", "On-policy", "Optimized π_b"];

fn off_policy_trial(m: u64, seed: u64) -> Result<OffPolicyTrial> {
    let env = CartPole::with_horizon(OFF_POLICY_HORIZON).map_err(Error::Internal)?;
    let target = initial_policy(&env.info())?;
    let eval = Evaluation {
        horizon: OFF_POLICY_HORIZON,
        episodes: LINE_SEARCH_EPISODES,
        seed: trial_seed(seed, 1, 0, 0, 0),
    };
    let mut optimized = target.clone();
    optimize_behavior(
        &env,
        &target,
        &mut optimized,
        (BEHAVIOR_ITERATIONS, BEHAVIOR_EPISODES, OFF_POLICY_HORIZON),
        &TrustRegionOptions::with_max_kl(MAX_KL),
        trial_seed(seed, 2, 0, 0, 0),
    )?;
    let random = random_policy(&target, trial_seed(seed, 3, 0, 0, 0));
    let behaviors: [&LinearSoftmaxPolicy; 3] = [&random, &target, &optimized];
    let mut one_step = [0.0; 3];
    for (i, b) in behaviors.iter().enumerate() {
        let s = trial_seed(seed, 4, m, i as u64, 0);
        let batch = SampledBatch::sample(&env, (*b, &target), OFF_POLICY_HORIZON, s, (0, m))?;
        let grad = off_policy_gradient(&target, &batch);
        one_step[i] = line_search(&env, &target, &grad, &eval).value;
    }
    let s = trial_seed(seed, 5, 0, 0, 0);
    let fixed = SampledBatch::sample(
        &env,
        (&optimized, &target),
        OFF_POLICY_HORIZON,
        s,
        (0, MULTI_STEP_EPISODES),
    )?;
    let values = |source| -> Result<Vec<f64>> {
        let mut t = target.clone();
        let r = reinforce_with_line_search(
            &env,
            &mut t,
            source,
            (MULTI_STEP_ITERATIONS, &eval),
            |_| Ok(()),
        )?;
        Ok(r.iter().map(|x| x.value).collect())
    };
    let on = values(Source::OnPolicy {
        episodes: MULTI_STEP_EPISODES,
        seed: trial_seed(seed, 6, 0, 0, 0),
    })?;
    let off = values(Source::Fixed(&fixed))?;
    Ok(OffPolicyTrial {
        start: evaluate(&env, &target, OFF_POLICY_HORIZON, eval.episodes, eval.seed),
        one_step,
        multi: (on, off),
    })
}

/// `ripe experiment off-policy-pg`: Table 4.1 with m = `scale.sizes[0]` trajectories per
/// behavior policy, and Fig. 4.1.
///
/// # Errors
/// Those of sampling.
pub fn run_off_policy_pg(
    scale: &Scale,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let m = scale.sizes[0];
    let trials = parallel_trials(scale, "off-policy-pg", progress, |k| {
        off_policy_trial(m, trial_seed(scale.seed, 7, m, k, 0))
    })?;
    let mut csv = String::from("trial,method,value\n");
    let mut table = format!(
        "## Table 4.1: one-step improvement, m = {m} trajectories per behavior policy, {} runs\n\n| method | average return (std.) | dissertation |\n| --- | --- | --- |\n",
        trials.len()
    );
    let claims = ["54.92 (8.27)", "55.081 (1.31)", "68.656 (15.7)"];
    for (i, name) in METHODS.iter().enumerate() {
        let v: Vec<f64> = trials.iter().map(|t| t.one_step[i]).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt();
        let _ = writeln!(table, "| {name} | {mean:.2} ({sd:.2}) | {} |", claims[i]);
        for (k, x) in v.iter().enumerate() {
            let _ = writeln!(csv, "{k},{name},{x}");
        }
    }
    let start: Vec<f64> = trials.iter().map(|t| t.start).collect();
    let (s0, _) = mean_and_ci(&start);
    let _ = writeln!(table, "\nv(π_θ0) before the step: {s0:.2}.");
    let on: Vec<Vec<f64>> = trials.iter().map(|t| t.multi.0.clone()).collect();
    let off: Vec<Vec<f64>> = trials.iter().map(|t| t.multi.1.clone()).collect();
    let mut multi =
        String::from("iteration,on_policy_mean,on_policy_ci95,off_policy_mean,off_policy_ci95\n");
    let _ = writeln!(
        table,
        "\n## Fig. 4.1: multi-step improvement (mean, 95% half-width)\n\n| iteration | on-policy | off-policy, optimised π_b, one batch |\n| --- | --- | --- |"
    );
    for i in 0..MULTI_STEP_ITERATIONS {
        let col = |c: &[Vec<f64>]| mean_and_ci(&c.iter().map(|v| v[i]).collect::<Vec<_>>());
        let ((a, ha), (b, hb)) = (col(&on), col(&off));
        let _ = writeln!(multi, "{},{a},{ha},{b},{hb}", i + 1);
        let _ = writeln!(table, "| {} | {a:.2} ({ha:.2}) | {b:.2} ({hb:.2}) |", i + 1);
    }
    let files = vec![
        ("table4_1.csv".to_string(), csv),
        ("fig4_1.csv".to_string(), multi),
        (
            "fig4_1.svg".to_string(),
            plot(
                "Fig. 4.1: multi-step improvement, Cart Pole",
                vec![
                    mean_series("On-policy REINFORCE", &on, true),
                    mean_series("Off-policy REINFORCE, optimised π_b", &off, false),
                ],
            ),
        ),
    ];
    let notes = vec![
        format!(
            "Cart Pole with L = {OFF_POLICY_HORIZON}; π_θ0 the uniform linear softmax over (1, x, ẋ, θ, θ̇)"
        ),
        format!(
            "optimised π_b: {BEHAVIOR_ITERATIONS} behavior steps (eq. F.2, ε_b = {MAX_KL}) of {BEHAVIOR_EPISODES} trajectories each from π_θ0; random π_b: weights uniform on ±{RANDOM_WEIGHT}"
        ),
        format!(
            "line search: α = 1e-4 doubled while v rises, v by {LINE_SEARCH_EPISODES} Monte Carlo episodes on fixed streams"
        ),
    ];
    Ok(ExperimentResult::of_files(
        Experiment::OffPolicyPg,
        scale,
        notes,
        vec![table],
        files,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_pps_run_writes_its_figures_and_table() {
        let scale = Scale {
            sizes: vec![10],
            trials: 2,
            seed: 1,
        };
        let r = run_pps(&scale, 3, &mut |_| {}).unwrap();
        let names: Vec<&str> = r.files.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            ["learning.csv", "fig4_2a.svg", "fig4_2b.svg", "fig4_2c.svg"]
        );
        // A header and 2 learners × 2 trials × 3 iterations.
        assert_eq!(r.files[0].1.lines().count(), 1 + 12);
        assert!(r.sections[0].contains("| 3 |"));
    }
}
