//! `ripe experiment gat-walk-engine` (Tables 7.2 and 7.3, Sections 7.4.2.3–7.4.2.4): the walk
//! engine's 15 parameters learned in the `sim` world and transferred to `real`, with GAT, No
//! Ground and NOISE-ENVELOPE, K trials each ([`crate::grounding::gsl`]); `--real` puts another
//! world, bundled or a file, in `real`'s place.
//!
//! Per trial and method: the GSL loop at [`Task::default_options`] for `nao-walk-engine` (two
//! iterations of 10 CMA-ES generations of 150 candidates, each generation's best evaluated on 5
//! real trajectories; GAT grounds with m real and 50 simulator trajectories of the current
//! policy), from the trial's seed, the same for every method. π₁ is the best policy in real
//! after the first iteration (π₀ if none beat it), π₂ after the second. Each is then measured on
//! [`FINAL_EPISODES`] real trajectories of streams no run uses: its average forward velocity
//! (0 for a fall, the task's return) and its falls. A trial *fails* where its π₁ is no stable
//! improvement: not faster than π₀ on those trajectories, or fallen on any (Section 7.4.1.4: "if
//! the robot falls in any trajectory the policy is considered unstable").
//!
//! Table 7.3's columns: the mean % improvement of π₁ over π₀ (failed trials included, at their
//! measured velocity), the failures, and the CMA-ES generation (counted from 1) whose best
//! became π₁, averaged over the trials that improved. Table 7.2's: GAT's π₁ and π₂ velocities.

use std::fmt::Write as _;

use super::gat::{
    FINAL_SEED, GatSettings, generation_files, grounding_note, real_or_bundled, worlds_note,
};
use super::svg::{Bar, bars};
use super::table::mean_and_ci;
use super::trials::{Scale, parallel_trials};
use super::versus::{self, Better, Quantity};
use super::{Experiment, ExperimentResult};
use crate::domains::env::{Environment, Point};
use crate::domains::sample::episode_rng;
use crate::error::Result;
use crate::grounding::family;
use crate::grounding::gsl::{GslOptions, GslResult, Method, Source};
use crate::grounding::task::{self, Task, trial_seed};
use crate::policies::Policy;
use crate::sim::nao_walk_engine::NaoWalkEngine;
use crate::sim::world::World;

/// Real trajectories of each final measurement.
pub const FINAL_EPISODES: u64 = 20;

/// The dissertation's Table 7.3 (SimSpark → Gazebo, 10 trials): % improvement, failures, best
/// CMA-ES iteration.
const TABLE_7_3: [(Method, f64, u32, f64); 3] = [
    (Method::NoGround, 11.094, 7, 1.33),
    (Method::NoiseEnvelope, 18.93, 5, 6.6),
    (Method::Gat, 22.48, 1, 2.67),
];

/// A policy measured in real.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Measured {
    /// Mean return: average forward velocity, 0 for a fall (m/s).
    velocity: f64,
    /// Episodes that fell.
    falls: u64,
}

/// One trial's outcome for one method.
struct Outcome {
    result: GslResult,
    pi1: Measured,
    pi2: Measured,
    /// The generation (from 1) of π₁ when it beat π₀ in the loop's own evaluations.
    pi1_generation: Option<u64>,
}

/// `theta`'s policy on [`FINAL_EPISODES`] real trajectories of the final streams.
fn measure(real: &NaoWalkEngine, theta: &[f64]) -> Measured {
    let policy = family::nao_walk_engine().policy(theta);
    let (mut total, mut falls) = (0.0, 0);
    let (mut obs, mut action) = (Point::Vector(vec![]), Point::Vector(vec![]));
    for e in 0..FINAL_EPISODES {
        let mut rng = episode_rng(FINAL_SEED, e);
        let mut state = real.reset(&mut rng);
        for _ in 0..real.info().horizon {
            real.observe(&state, &mut obs);
            policy.sample(&obs, &mut rng, &mut action);
            let t = real.step(&mut state, &action, &mut rng);
            total += t.reward;
            if t.terminal {
                break;
            }
        }
        falls += u64::from(real.outcome(&state).fell);
    }
    Measured {
        velocity: total / FINAL_EPISODES as f64,
        falls,
    }
}

/// 100 · (v − v₀) / v₀ to two decimals, or "–" where v₀ is not positive (a π₀ that falls in
/// every real trajectory), which no improvement is relative to.
fn percent_improvement(v: f64, v0: f64) -> String {
    if v0 > 0.0 {
        format!("{:.2}", 100.0 * (v - v0) / v0)
    } else {
        "–".to_string()
    }
}

/// Whether `m` is a stable improvement over π₀'s `start`.
fn improves(m: Measured, start: Measured) -> bool {
    m.falls == 0 && m.velocity > start.velocity
}

/// Runs `gat-walk-engine`.
///
/// # Errors
/// Any error of the GSL loop.
pub fn run(
    scale: &Scale,
    settings: &GatSettings,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let (real, sim) = (
        real_or_bundled(settings.real, "real")?,
        World::bundled("sim")?,
    );
    let real_task = task::engine(&real, Source::Real);
    let task = Task::NaoWalkEngine;
    let defaults = settings.options(task, &sim)?;
    let iterations = defaults.iterations;
    let n = scale.sizes[0];
    let theta0 = task.initial();
    let start = measure(&real_task, &theta0);
    let mut outcomes = Vec::new();
    for method in Method::ALL {
        let label = format!("{} {method}", Experiment::GatWalkEngine);
        let runs = parallel_trials(scale, &label, progress, |k| {
            let options = GslOptions {
                method,
                real_episodes: n,
                seed: trial_seed(scale.seed, k),
                ..defaults.clone()
            };
            let (result, _) = task.run((&real, &sim), &options, &mut |_, _| Ok(()))?;
            let first = &result.iterations[0];
            let improved = first.best_real > result.initial_real;
            let theta1 = if improved { &first.best_theta } else { &theta0 };
            Ok(Outcome {
                pi1: measure(&real_task, theta1),
                pi2: measure(&real_task, &result.best),
                pi1_generation: improved.then_some(first.best_generation + 1),
                result,
            })
        })?;
        outcomes.push((method, runs));
    }
    // A π₀ that falls in every real trajectory has velocity 0: no improvement is relative to it.
    let pct = |v: f64| percent_improvement(v, start.velocity);
    let mut table_7_3 = String::from(
        "| method | π₁ velocity, cm/s (mean ± 95%) | % improve (mean) | failures | best CMA-ES generation | π₂ velocity, cm/s | dissertation: % improve, failures, best iteration |\n|---|---|---|---|---|---|---|\n",
    );
    let _ = writeln!(
        table_7_3,
        "| π₀ | {:.2} ({} falls of {FINAL_EPISODES}) | 0 | | | | |",
        100.0 * start.velocity,
        start.falls
    );
    let mut csv = String::from(
        "method,trial,pi0_velocity,pi1_velocity,pi1_falls,pi1_generation,pi2_velocity,pi2_falls,real_trajectories,iterations\n",
    );
    let mut figure = vec![Bar {
        label: "π₀".into(),
        value: 100.0 * start.velocity,
        ci95: 0.0,
        highlight: false,
    }];
    let mut rows = Vec::new();
    let mut table_7_2 = String::new();
    let mut compared = Vec::new();
    let mut failed = Vec::new();
    for (method, runs) in &outcomes {
        let v1: Vec<f64> = runs.iter().map(|o| o.pi1.velocity).collect();
        let v2: Vec<f64> = runs.iter().map(|o| o.pi2.velocity).collect();
        let failures = runs.iter().filter(|o| !improves(o.pi1, start)).count();
        let generations: Vec<f64> = runs
            .iter()
            .filter(|o| improves(o.pi1, start))
            .filter_map(|o| o.pi1_generation.map(|g| g as f64))
            .collect();
        let (m1, ci1) = mean_and_ci(&v1);
        let (m2, _) = mean_and_ci(&v2);
        let best_generation = if generations.is_empty() {
            "–".to_string()
        } else {
            format!(
                "{:.2}",
                generations.iter().sum::<f64>() / generations.len() as f64
            )
        };
        let (_, paper_pct, paper_failures, paper_iteration) = TABLE_7_3
            .iter()
            .find(|(m, ..)| m == method)
            .expect("every method is in Table 7.3");
        let _ = writeln!(
            table_7_3,
            "| {method} | {:.2} ± {:.2} | {} | {failures} of {} | {best_generation} | {:.2} | {paper_pct}, {paper_failures} of 10, {paper_iteration} |",
            100.0 * m1,
            100.0 * ci1,
            pct(m1),
            runs.len(),
            100.0 * m2,
        );
        if *method == Method::Gat {
            table_7_2 = format!(
                "| policy | velocity in real, cm/s (mean of {} trials) | % improve | dissertation (physical NAO, SimSpark) |\n|---|---|---|---|\n| π₀ | {:.2} | 0.0 | 19.52, 0.0 |\n| GAT π₁ | {:.2} | {} | 26.27, 34.58 |\n| GAT π₂ | {:.2} | {} | 27.97, 43.27 |\n",
                runs.len(),
                100.0 * start.velocity,
                100.0 * m1,
                pct(m1),
                100.0 * m2,
                pct(m2)
            );
        }
        for (k, o) in runs.iter().enumerate() {
            let _ = writeln!(
                csv,
                "{method},{k},{},{},{},{},{},{},{},{}",
                start.velocity,
                o.pi1.velocity,
                o.pi1.falls,
                o.pi1_generation.map_or(String::new(), |g| g.to_string()),
                o.pi2.velocity,
                o.pi2.falls,
                o.result.real_trajectories,
                o.result.iterations.len()
            );
            rows.push((k, &o.result));
        }
        figure.push(Bar {
            label: method.to_string(),
            value: 100.0 * m1,
            ci95: 100.0 * ci1,
            highlight: *method == Method::Gat,
        });
        compared.push((*method, v1));
        failed.push((*method, failures, runs.len()));
    }
    let name = Experiment::GatWalkEngine.name();
    let mut files = vec![
        (format!("{}.csv", name.replace('-', "_")), csv),
        (
            "walk_engine.svg".to_string(),
            bars(
                "Walk engine, sim → real: velocity of π₁ in real",
                "velocity in real (cm/s; 0 for a fall)",
                &figure,
            ),
        ),
    ];
    files.extend(generation_files(task, &rows));
    let notes = vec![
        "task `nao-walk-engine` (Section 7.4.1.4): episodes of 7.5 s in the simulator and of 4 m, a fall or 30 s in the real world; the return is the average forward velocity, 0 for a fall".into(),
        worlds_note(&real, &sim),
        format!(
            "per trial: {iterations} GSL iterations at most, {} generations of {} candidates, {} rollout(s) each; {}; NOISE-ENVELOPE σ = {} rad; the engine's own σ = {} rad",
            defaults.generations,
            defaults.population.unwrap_or(0),
            defaults.rollouts,
            grounding_note(&defaults, n),
            defaults.noise_std,
            family::ENGINE_EXPLORATION_STD,
        ),
        format!(
            "π₁, π₂: measured on {FINAL_EPISODES} real trajectories on streams no run uses; a failure is a π₁ that is not faster than π₀ there or falls in any of them"
        ),
    ];
    let mut tables = vec![table_7_3, table_7_2];
    tables.extend(versus::table(
        &Quantity {
            label: "π₁ velocity in real, cm/s",
            scale: 100.0,
            digits: 2,
            better: Better::Higher,
        },
        &compared,
    ));
    tables.extend(versus::failures_table(
        "a π₁ no faster than π₀ in real, or falling",
        &failed,
    ));
    Ok(ExperimentResult::of_files(
        Experiment::GatWalkEngine,
        scale,
        notes,
        tables,
        files,
    ))
}

#[cfg(test)]
mod tests {
    use super::percent_improvement;

    #[test]
    fn improvement_is_relative_to_a_moving_pi0_only() {
        assert_eq!(percent_improvement(0.2385, 0.2195), "8.66");
        assert_eq!(percent_improvement(0.2, 0.25), "-20.00");
        // π₀ fell in every real trajectory: there is nothing to be relative to.
        assert_eq!(percent_improvement(0.1, 0.0), "–");
        assert_eq!(percent_improvement(0.0, 0.0), "–");
    }
}
