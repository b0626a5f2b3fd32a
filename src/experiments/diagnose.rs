//! `ripe experiment diagnose-arm` (issue 9, step 6): does fixing the simulator's model help
//! transfer? Measure the `real` arm with exciting step commands, diagnose the `sim` world
//! against the measurements ([`crate::diagnose`]), then learn the Arm Control task (Section
//! 7.4.1.2) in the original and in the corrected simulator without grounding (the GSL loop's
//! No Ground method, the same budget and seeds) and evaluate both in `real`.
//!
//! The measurements: m episodes (`--sizes`, default 16) of 200 cycles on both shoulder
//! pitches with encoder noise 2·10⁻⁴ rad, from the experiment's seed; a quarter held out.

use std::fmt::Write as _;

use super::gat::{FINAL_EPISODES, final_evaluation};
use super::table::mean_and_ci;
use super::trials::{Scale, parallel_trials};
use super::{Experiment, ExperimentResult};
use crate::diagnose::nao::{Excitation, NaoJoints, excite};
use crate::diagnose::{DiagnoseOptions, diagnose, report};
use crate::error::Result;
use crate::grounding::family;
use crate::grounding::gsl::{GslOptions, Method};
use crate::grounding::task::{Task, trial_seed};
use crate::sim::nao_arm::{ARM_JOINTS, NaoArm};
use crate::sim::world::World;

/// The encoders' noise in the measurements (rad).
pub const MEASUREMENT_NOISE: f64 = 2e-4;

/// Runs `diagnose-arm`.
///
/// # Errors
/// Any error of the diagnosis or of the GSL loop.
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
    let defaults = GslOptions::default();
    let mut rows = Vec::new();
    for (label, world) in [("original sim", &sim), ("corrected sim", &corrected)] {
        let runs = parallel_trials(scale, &format!("diagnose-arm {label}"), progress, |k| {
            let options = GslOptions {
                method: Method::NoGround,
                iterations: iterations.unwrap_or(defaults.iterations),
                seed: trial_seed(scale.seed, k),
                ..GslOptions::default()
            };
            let (result, _) = Task::NaoArm.run((&real, world), &options, &mut |_, _| Ok(()))?;
            final_evaluation(&real_arm, &result.best)
        })?;
        rows.push((label, runs));
    }
    let (start_return, start_distance) = final_evaluation(&real_arm, family::nao_arm().initial())?;
    let mut table = String::from(
        "| policy learned in | real return (mean ± 95%) | distance to target, rad (mean ± 95%) |\n|---|---|---|\n",
    );
    let _ = writeln!(
        table,
        "| π₀ (not learned) | {start_return:.0} | {start_distance:.4} |"
    );
    let mut csv = String::from("simulator,trial,real_return,distance\n");
    for (label, runs) in &rows {
        let returns: Vec<f64> = runs.iter().map(|r| r.0).collect();
        let distances: Vec<f64> = runs.iter().map(|r| r.1).collect();
        let (r, r_ci) = mean_and_ci(&returns);
        let (dist, d_ci) = mean_and_ci(&distances);
        let _ = writeln!(
            table,
            "| {label} | {r:.0} ± {r_ci:.0} | {dist:.4} ± {d_ci:.4} |"
        );
        for (k, (ret, dis)) in runs.iter().enumerate() {
            let _ = writeln!(csv, "{label},{k},{ret},{dis}");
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
    for (name, text) in report::render(&joints, &sim, &d, held_out, "Diagnosis of sim (arm)")? {
        files.push((format!("diagnosis_{name}"), text));
    }
    let notes = vec![
        "learned without grounding (No Ground) in `sim` and in the diagnosed `sim`, evaluated in `real`; the same seeds and budgets".into(),
        format!(
            "per trial: {} GSL iterations at most, {} generations of {} candidates; final values on {FINAL_EPISODES} real trajectories",
            iterations.unwrap_or(defaults.iterations),
            defaults.generations,
            defaults.population.unwrap_or(0),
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
