//! `ripe experiment gat-arm` (Fig. 7.5, Section 7.4.2.1): the Arm Control task learned in
//! the `sim` world and transferred to `real`, with GAT, No Ground ("No Modification") and
//! NOISE-ENVELOPE, K trials each ([`crate::grounding::gsl`]).
//!
//! Per trial and method: the GSL loop at [`GslOptions::default`]'s reduced scale (the
//! dissertation: 50 CMA-ES generations of 150 candidates, 20 rollouts each, 10 trials), from
//! the trial's seed, the same for every method; then the best policy's real return and its
//! mean distance to the target ‖x_t − p*‖ (Fig. 7.5's y axis), both on [`FINAL_EPISODES`]
//! real trajectories of streams no run uses. `--iterations` sets the GSL iterations, the
//! dataset size m the real trajectories per grounding.

use std::fmt::Write as _;

use super::svg::{Bar, bars};
use super::table::mean_and_ci;
use super::trials::{Scale, parallel_trials};
use super::{Experiment, ExperimentResult};
use crate::domains::truth::monte_carlo_value;
use crate::error::Result;
use crate::grounding::family;
use crate::grounding::gsl::{GslOptions, Method};
use crate::grounding::record_log;
use crate::grounding::task::{Task, generations_csv, real_curve_svg, trial_seed};
use crate::sim::nao_arm::{GOAL, HORIZON, NaoArm};
use crate::sim::world::World;

/// Real trajectories of each final evaluation.
pub const FINAL_EPISODES: u64 = 20;
/// The seed of the final evaluations' streams.
pub(crate) const FINAL_SEED: u64 = 0x6A7_F1AA;

/// One trial's outcome for one method.
struct Outcome {
    result: crate::grounding::gsl::GslResult,
    real_return: f64,
    distance: f64,
}

/// The mean over real trajectories of `theta`'s policy of (return, mean ‖x_t − p*‖).
pub(crate) fn final_evaluation(real: &NaoArm, theta: &[f64]) -> Result<(f64, f64)> {
    let policy = family::nao_arm().policy(theta);
    let value = monte_carlo_value(real, &policy, FINAL_EPISODES, FINAL_SEED).0;
    let log = record_log(real, &policy, HORIZON, FINAL_SEED, (0, FINAL_EPISODES))?;
    let mut distance = 0.0;
    for e in 0..log.episodes() {
        let (positions, _) = log.episode(e);
        let steps = &positions[2..];
        let total: f64 = steps
            .chunks_exact(2)
            .map(|x| ((x[0] - GOAL[0]).powi(2) + (x[1] - GOAL[1]).powi(2)).sqrt())
            .sum();
        distance += total / (steps.len() / 2) as f64 / log.episodes() as f64;
    }
    Ok((value, distance))
}

/// Runs `gat-arm`.
///
/// # Errors
/// Any error of the GSL loop.
pub fn run(
    scale: &Scale,
    iterations: Option<usize>,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let (real, sim) = (World::bundled("real")?, World::bundled("sim")?);
    let real_arm = NaoArm::new(&real);
    let n = scale.sizes[0];
    let mut outcomes = Vec::new();
    for method in Method::ALL {
        let label = format!("gat-arm {method}");
        let runs = parallel_trials(scale, &label, progress, |k| {
            let options = GslOptions {
                method,
                real_episodes: n,
                iterations: iterations.unwrap_or(GslOptions::default().iterations),
                seed: trial_seed(scale.seed, k),
                ..GslOptions::default()
            };
            let (result, _) = Task::NaoArm.run((&real, &sim), &options, &mut |_, _| Ok(()))?;
            let (real_return, distance) = final_evaluation(&real_arm, &result.best)?;
            Ok(Outcome {
                result,
                real_return,
                distance,
            })
        })?;
        outcomes.push((method, runs));
    }
    let (start_return, start_distance) = final_evaluation(&real_arm, family::nao_arm().initial())?;
    let mut table = String::from(
        "| method | real return (mean ± 95%) | distance to target, rad (mean ± 95%) | real trajectories per trial |\n|---|---|---|---|\n",
    );
    let _ = writeln!(
        table,
        "| π₀ | {start_return:.0} | {start_distance:.4} | {FINAL_EPISODES} |"
    );
    let mut csv = String::from("method,trial,real_return,distance,real_trajectories,iterations\n");
    let mut figure = Vec::new();
    let mut rows = Vec::new();
    for (method, runs) in &outcomes {
        let returns: Vec<f64> = runs.iter().map(|o| o.real_return).collect();
        let distances: Vec<f64> = runs.iter().map(|o| o.distance).collect();
        let used =
            runs.iter().map(|o| o.result.real_trajectories).sum::<u64>() as f64 / runs.len() as f64;
        let (r, r_ci) = mean_and_ci(&returns);
        let (d, d_ci) = mean_and_ci(&distances);
        let _ = writeln!(
            table,
            "| {method} | {r:.0} ± {r_ci:.0} | {d:.4} ± {d_ci:.4} | {used:.0} |"
        );
        for (k, o) in runs.iter().enumerate() {
            let _ = writeln!(
                csv,
                "{method},{k},{},{},{},{}",
                o.real_return,
                o.distance,
                o.result.real_trajectories,
                o.result.iterations.len()
            );
            rows.push((k, &o.result));
        }
        figure.push(Bar {
            label: method.to_string(),
            value: d,
            ci95: d_ci,
            highlight: *method == Method::Gat,
        });
    }
    let files = vec![
        ("gat_arm.csv".to_string(), csv),
        ("generations.csv".to_string(), generations_csv(&rows)),
        (
            "fig7_5.svg".to_string(),
            bars(
                "Arm Control, sim → real: mean distance to the target of the best policy",
                "mean distance to target (rad)",
                &figure,
            ),
        ),
        (
            "real_return.svg".to_string(),
            real_curve_svg("Arm Control: real return per CMA-ES generation", &rows),
        ),
    ];
    let defaults = GslOptions::default();
    let notes = vec![
        "task `nao-arm` (Section 7.4.1.2), learned in world `sim`, evaluated in world `real`"
            .into(),
        format!(
            "per trial: {} GSL iterations at most, {} generations of {} candidates, {} rollout(s) each; {n} real + {} sim trajectories per grounding; α = {}, k = {}, linear models; NOISE-ENVELOPE σ = {} rad",
            iterations.unwrap_or(defaults.iterations),
            defaults.generations,
            defaults.population.unwrap_or(0),
            defaults.rollouts,
            defaults.sim_episodes,
            defaults.alpha,
            defaults.grounding.history,
            defaults.noise_std
        ),
        format!(
            "final values: {FINAL_EPISODES} real trajectories on streams no run uses; lower distance is better (Fig. 7.5)"
        ),
    ];
    Ok(ExperimentResult::of_files(
        Experiment::GatArm,
        scale,
        notes,
        vec![table],
        files,
    ))
}
