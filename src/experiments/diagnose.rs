//! `ripe experiment diagnose-arm` (issue 9, step 6): does fixing the simulator's model help
//! transfer? Measure the `real` arm with exciting step commands, diagnose the `sim` world
//! against the measurements ([`crate::diagnose`]), then learn the Arm Control task (Section
//! 7.4.1.2) by CMA-ES in the original and in the corrected simulator alone (no real data in
//! the learning, the same seeds and budgets) and evaluate both policies in `real`. Learning in
//! `real` itself with the same budget is the reference.
//!
//! The measurements: m episodes (`--sizes`, default 16) of 200 cycles on both shoulder
//! pitches with encoder noise 2·10⁻⁴ rad, from the experiment's seed; a quarter held out.
//! The learning: [`LEARN_GENERATIONS`] generations (`--iterations`) of [`LEARN_POPULATION`]
//! candidates, one rollout each, from the family's θ₀; the run's best candidate is the policy.

use std::fmt::Write as _;

use super::gat::{FINAL_EPISODES, FINAL_SEED, final_evaluation};
use super::table::mean_and_ci;
use super::trials::{Scale, parallel_trials};
use super::{Experiment, ExperimentResult};
use crate::diagnose::nao::{Excitation, NaoJoints, excite};
use crate::diagnose::{DiagnoseOptions, diagnose, report};
use crate::domains::truth::monte_carlo_value;
use crate::error::Result;
use crate::grounding::family;
use crate::grounding::task::trial_seed;
use crate::learn::cma_es::{CmaEsOptions, minimize};
use crate::sim::nao_arm::{ARM_JOINTS, NaoArm};
use crate::sim::world::World;

/// The encoders' noise in the measurements (rad).
pub const MEASUREMENT_NOISE: f64 = 2e-4;

/// CMA-ES generations of the learning in each simulator.
pub const LEARN_GENERATIONS: usize = 100;
/// CMA-ES candidates per generation.
pub const LEARN_POPULATION: usize = 16;

/// θ learned by CMA-ES in `train` alone from the Arm Control family's θ₀ (one rollout per
/// candidate): the best candidate of the run.
fn learn(train: &NaoArm, generations: usize, seed: u64) -> Result<Vec<f64>> {
    let family = family::nao_arm();
    let options = CmaEsOptions {
        population: Some(LEARN_POPULATION),
        max_generations: generations as u64,
        seed,
        ..CmaEsOptions::new(family.initial().to_vec(), family.sigma().to_vec())
    };
    let result = minimize(&options, |x, e| {
        -monte_carlo_value(train, &family.policy(x), 1, e.seed).0
    })?;
    Ok(result.best)
}

/// Runs `diagnose-arm`.
///
/// # Errors
/// Any error of the diagnosis or of CMA-ES.
pub fn run(
    scale: &Scale,
    iterations: Option<usize>,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let (real, sim) = (World::bundled("real")?, World::bundled("sim")?);
    let plan = Excitation {
        episodes: scale.sizes[0] as usize,
        noise: MEASUREMENT_NOISE,
        ..Excitation::default()
    };
    let measured = excite(&real, &ARM_JOINTS, &plan, scale.seed);
    let joints = NaoJoints::new(ARM_JOINTS.to_vec());
    let d = diagnose(&joints, &sim, &measured, &DiagnoseOptions::default())?;
    let mut corrected = d.model.clone();
    corrected.name = "sim-diagnosed".into();
    let real_arm = NaoArm::new(&real);
    let generations = iterations.unwrap_or(LEARN_GENERATIONS);
    let mut rows = Vec::new();
    for (label, world) in [
        ("original sim", &sim),
        ("corrected sim", &corrected),
        ("real itself (reference)", &real),
    ] {
        let train = NaoArm::new(world);
        let runs = parallel_trials(scale, &format!("diagnose-arm {label}"), progress, |k| {
            let theta = learn(&train, generations, trial_seed(scale.seed, k))?;
            let policy = family::nao_arm().policy(&theta);
            let predicted = monte_carlo_value(&train, &policy, FINAL_EPISODES, FINAL_SEED).0;
            let (ret, dist) = final_evaluation(&real_arm, &theta)?;
            Ok((ret, dist, predicted))
        })?;
        rows.push((label, runs));
    }
    let (start_return, start_distance) = final_evaluation(&real_arm, family::nao_arm().initial())?;
    let mut table = String::from(
        "| policy learned in | its value there | real return (mean ± 95%) | real − there | distance to target, rad (mean ± 95%) |\n|---|---|---|---|---|\n",
    );
    let _ = writeln!(
        table,
        "| π₀ (not learned) | | {start_return:.0} | | {start_distance:.4} |"
    );
    let mut csv = String::from("simulator,trial,predicted_return,real_return,distance\n");
    for (label, runs) in &rows {
        let column = |f: fn(&(f64, f64, f64)) -> f64| -> Vec<f64> { runs.iter().map(f).collect() };
        let (r, r_ci) = mean_and_ci(&column(|r| r.0));
        let (dist, d_ci) = mean_and_ci(&column(|r| r.1));
        let (p, p_ci) = mean_and_ci(&column(|r| r.2));
        let (g, g_ci) = mean_and_ci(&column(|r| r.0 - r.2));
        let _ = writeln!(
            table,
            "| {label} | {p:.0} ± {p_ci:.0} | {r:.0} ± {r_ci:.0} | {g:.0} ± {g_ci:.0} | {dist:.4} ± {d_ci:.4} |"
        );
        for (k, (ret, dis, pred)) in runs.iter().enumerate() {
            let _ = writeln!(csv, "{label},{k},{pred},{ret},{dis}");
        }
    }
    let findings: String = d
        .findings
        .iter()
        .map(|f| format!("- {}\n", report::sentence(f)))
        .collect();
    let (b, a) = (&d.held_out_before, &d.held_out_after);
    let diagnosis = format!(
        "Diagnosis of `sim` from {} measured `real` episodes ({} held out):\n\n{}\nHeld-out \
         one-step RMS error {:.3e} → {:.3e} rad, open-loop {:.3e} → {:.3e} rad; {} joint(s) \
         keep an unexplained residual.\n",
        measured.len(),
        d.episodes.1,
        if findings.is_empty() {
            "- nothing named\n".to_string()
        } else {
            findings
        },
        b.one_step_rms,
        a.one_step_rms,
        b.open_loop_rms,
        a.open_loop_rms,
        d.unexplained.len()
    );
    let mut files = vec![
        ("transfer.csv".to_string(), csv),
        (
            "corrected_world.json".to_string(),
            corrected.to_json()? + "\n",
        ),
    ];
    let held_out = &measured[d.episodes.0..];
    for (name, text) in report::render(&joints, &sim, &d, held_out, "Diagnosis of sim (arm)", &[])?
    {
        files.push((format!("diagnosis_{name}"), text));
    }
    let notes = vec![
        "learned by CMA-ES in each simulator alone (no real evaluations; the same seeds and budgets), evaluated in `real`".into(),
        format!(
            "per trial: {generations} generations of {LEARN_POPULATION} candidates, one rollout each; the run's best candidate; its value in its own simulator and in `real` on {FINAL_EPISODES} trajectories"
        ),
    ];
    Ok(ExperimentResult::of_files(
        Experiment::DiagnoseArm,
        scale,
        notes,
        vec![diagnosis, table],
        files,
    ))
}
