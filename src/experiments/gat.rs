//! `ripe experiment gat-arm` (Figs. 7.5 and 7.6, Section 7.4.2.1) and `gat-walk-linear`
//! (Section 7.4.2.2): a NAO task learned in the `sim` world and transferred to `real` (the
//! arm: to `real-arm`, [`ARM_REAL_WORLD`]), with GAT, No Ground ("No Modification") and
//! NOISE-ENVELOPE, K trials each ([`crate::grounding::gsl`]). `--real` puts another world,
//! bundled or a file, in `real`'s place. `gat-arm` also draws Fig. 7.6 and measures each
//! world's best constant target ([`super::constant_commands`]).
//!
//! Per trial and method: the GSL loop at [`GslOptions::default`]'s reduced scale (the
//! dissertation: 50 CMA-ES generations of 150 candidates, 20 rollouts each, 10 trials), from
//! the trial's seed, the same for every method; then the best policy's real return and one
//! more measure on [`FINAL_EPISODES`] real trajectories of streams no run uses: on the arm the
//! mean distance to the target ‖x_t − p*‖ (Fig. 7.5's y axis), on the walk the falls (its
//! return is the forward distance, 0 for a fall). `--iterations` sets the GSL iterations,
//! `--alpha` g's smoothing α, `--models` the grounding models' classes and `--grounding-std`
//! the σ of their data ([`GatSettings`]), the dataset size m the real trajectories per
//! grounding; the other settings are [`Task::default_options`] (on the walk: 50 simulator
//! trajectories for f_sim⁻¹, α = 0.5, NOISE-ENVELOPE's σ = 0.005 rad).

use std::fmt::Write as _;

use super::constant_commands::Sweep;
use super::step_response;
use super::svg::{Bar, bars};
use super::table::mean_and_ci;
use super::trials::{Scale, parallel_trials};
use super::versus::{self, Better, Quantity};
use super::{Experiment, ExperimentResult};
use crate::domains::truth::monte_carlo_value;
use crate::error::Result;
use crate::grounding::family;
use crate::grounding::gsl::{GslOptions, GslResult, Method, RealData, Source};
use crate::grounding::record_log;
use crate::grounding::regressor::ModelSpec;
use crate::grounding::task::{self, Task, generations_csv, real_curve_svg, trial_seed};
use crate::grounding::transform::{GroundingOptions, JointEnvironment};
use crate::sim::nao_arm::{GOAL, HORIZON, NaoArm};
use crate::sim::nao_walk_linear::{self, NaoWalkLinear};
use crate::sim::world::World;

/// The world `gat-arm` evaluates in: Section 7.4.1.2's premise is that the simulator's
/// policies fall short in M, and `real`'s shoulders reach 0.97 of a command, so that `sim`'s
/// best constant target (0.80 rad) is within 0.01 rad of `real`'s (0.81); `real-arm`'s fall
/// 10% short (README, `ripe gat`).
pub const ARM_REAL_WORLD: &str = "real-arm";

/// Real trajectories of each final evaluation.
pub const FINAL_EPISODES: u64 = 20;
/// The seed of the final evaluations' streams.
pub(crate) const FINAL_SEED: u64 = 0x6A7_F1AA;

/// What the command line may change in a GAT experiment (`None`: the experiment's default).
#[derive(Debug, Clone, Copy, Default)]
pub struct GatSettings<'a> {
    /// The world playing the real robot (`--real`).
    pub real: Option<&'a World>,
    /// The most GSL iterations (`--iterations`).
    pub iterations: Option<usize>,
    /// α, the smoothing of g (`--alpha`; Algorithm 5, line 7).
    pub alpha: Option<f64>,
    /// Which real trajectories f is fitted on (`--real-data`).
    pub real_data: Option<RealData>,
    /// The grounding models' candidate classes (`--models`).
    pub models: Option<&'a [ModelSpec]>,
    /// σ of the current policy's actions while it collects the grounding data
    /// (`--grounding-std`).
    pub grounding_std: Option<f64>,
}

impl GatSettings<'_> {
    /// `task`'s default GSL options with these iterations, α, real data, model classes and
    /// grounding σ, checked for GAT in the `sim` world.
    ///
    /// # Errors
    /// A usage error where [`GslOptions::check`] refuses them (every task's default method
    /// is GAT, so the grounding options are checked too).
    pub(crate) fn options(&self, task: Task, sim: &World) -> Result<GslOptions> {
        let defaults = task.default_options();
        let grounding = GroundingOptions {
            candidates: self
                .models
                .map_or_else(|| defaults.grounding.candidates.clone(), <[_]>::to_vec),
            ..defaults.grounding.clone()
        };
        let options = GslOptions {
            iterations: self.iterations.unwrap_or(defaults.iterations),
            alpha: self.alpha.unwrap_or(defaults.alpha),
            real_data: self.real_data.unwrap_or(defaults.real_data),
            grounding_std: self.grounding_std.or(defaults.grounding_std),
            grounding,
            ..defaults
        };
        options.check(task.info(sim, Source::Sim).action.dim())?;
        Ok(options)
    }
}

/// One trial's outcome for one method.
struct Outcome {
    result: GslResult,
    real_return: f64,
    measure: f64,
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

/// The mean over real trajectories of `theta`'s walk policy of (forward distance, 0 for a
/// fall; the number of falls): an episode falls where it ends before the horizon.
fn walk_evaluation(real: &NaoWalkLinear, theta: &[f64]) -> Result<(f64, f64)> {
    let policy = family::nao_walk_linear().policy(theta);
    let value = monte_carlo_value(real, &policy, FINAL_EPISODES, FINAL_SEED).0;
    let horizon = nao_walk_linear::HORIZON;
    let log = record_log(real, &policy, horizon, FINAL_SEED, (0, FINAL_EPISODES))?;
    let falls = (0..log.episodes())
        .filter(|&e| log.episode(e).1.len() < horizon * real.joints())
        .count();
    Ok((value, falls as f64))
}

/// `generations.csv` and `real_return.svg` of the GSL results `rows` on `task`.
pub(crate) fn generation_files(task: Task, rows: &[(usize, &GslResult)]) -> [(String, String); 2] {
    [
        ("generations.csv".to_string(), generations_csv(rows)),
        (
            "real_return.svg".to_string(),
            real_curve_svg(&format!("{task}: real return per CMA-ES generation"), rows),
        ),
    ]
}

/// How one task's comparison is run and reported.
struct Study {
    experiment: Experiment,
    task: Task,
    /// The return's header and (scale, decimals) in the table.
    return_label: &'static str,
    return_format: (f64, usize),
    /// The second measure's header, CSV column and decimals.
    measure: (&'static str, &'static str, usize),
    /// The figure's file, title and y label; its bars show the measure, or the return.
    figure: (&'static str, &'static str, &'static str),
    figure_of_return: bool,
    /// The figure's value as GAT is compared with each baseline ([`versus::table`]).
    compared: Quantity<'static>,
    /// The other column, compared the same way after it: the arm's return, the walk's falls
    /// (the policies that exploit the simulator fall in real).
    also_compared: Quantity<'static>,
    /// Whether to draw Fig. 7.6 ([`super::step_response`]) and measure the constant targets
    /// ([`super::constant_commands`]) with trial 0's first GAT grounding (the arm's).
    arm_grounding: bool,
    /// The first note: the task and how it is scored.
    setting: &'static str,
}

/// `real`, or the bundled world `name` where the caller gave none.
pub(crate) fn real_or_bundled(real: Option<&World>, name: &str) -> Result<World> {
    real.map_or_else(|| World::bundled(name), |w| Ok(w.clone()))
}

/// Runs `gat-arm`.
///
/// # Errors
/// Any error of the GSL loop.
pub fn run(
    scale: &Scale,
    settings: &GatSettings,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let real = real_or_bundled(settings.real, ARM_REAL_WORLD)?;
    let real_arm = NaoArm::new(&real);
    let study = Study {
        experiment: Experiment::GatArm,
        task: Task::NaoArm,
        return_label: "real return (mean ± 95%)",
        return_format: (1.0, 0),
        measure: ("distance to target, rad (mean ± 95%)", "distance", 4),
        figure: (
            "fig7_5.svg",
            "Arm Control, sim → real: mean distance to the target of the best policy",
            "mean distance to target (rad)",
        ),
        figure_of_return: false,
        compared: Quantity {
            label: "distance to target, rad",
            scale: 1.0,
            digits: 4,
            better: Better::Lower,
        },
        also_compared: Quantity {
            label: "real return",
            scale: 1.0,
            digits: 0,
            better: Better::Higher,
        },
        arm_grounding: true,
        setting: "task `nao-arm` (Section 7.4.1.2); lower distance is better (Fig. 7.5)",
    };
    compare(&study, &real, scale, settings, progress, |theta| {
        final_evaluation(&real_arm, theta)
    })
}

/// Runs `gat-walk-linear`.
///
/// # Errors
/// Any error of the GSL loop.
pub fn run_walk(
    scale: &Scale,
    settings: &GatSettings,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let real = real_or_bundled(settings.real, "real")?;
    let real_walk = task::walk(&real, Source::Real);
    let study = Study {
        experiment: Experiment::GatWalkLinear,
        task: Task::NaoWalkLinear,
        return_label: "forward distance in real, cm (mean ± 95%; 0 for a fall)",
        return_format: (100.0, 2),
        measure: ("falls of the final episodes (mean ± 95%)", "falls", 1),
        figure: (
            "walk_linear.svg",
            "Linear Walk, sim → real: forward distance of the best policy",
            "forward distance in real (m; 0 for a fall)",
        ),
        figure_of_return: true,
        compared: Quantity {
            label: "forward distance in real, cm",
            scale: 100.0,
            digits: 1,
            better: Better::Higher,
        },
        also_compared: Quantity {
            label: "falls of the final episodes",
            scale: 1.0,
            digits: 1,
            better: Better::Lower,
        },
        arm_grounding: false,
        setting: "task `nao-walk-linear` (Section 7.4.1.3): a fall costs 25 in the simulator and scores 0 in the real world",
    };
    compare(&study, &real, scale, settings, progress, |theta| {
        walk_evaluation(&real_walk, theta)
    })
}

/// Runs the GSL loop for every method on K trials from `sim` to `real` and reports the final
/// evaluations.
fn compare(
    study: &Study,
    real: &World,
    scale: &Scale,
    settings: &GatSettings,
    progress: &mut dyn FnMut(&str),
    evaluate: impl Fn(&[f64]) -> Result<(f64, f64)> + Sync,
) -> Result<ExperimentResult> {
    let sim = World::bundled("sim")?;
    let n = scale.sizes[0];
    let task = study.task;
    let defaults = settings.options(task, &sim)?;
    let mut outcomes = Vec::new();
    for method in Method::ALL {
        let label = format!("{} {method}", study.experiment);
        let runs = parallel_trials(scale, &label, progress, |k| {
            let options = GslOptions {
                method,
                real_episodes: n,
                seed: trial_seed(scale.seed, k),
                ..defaults.clone()
            };
            let (result, _) = task.run((real, &sim), &options, &mut |_, _| Ok(()))?;
            let (real_return, measure) = evaluate(&result.best)?;
            Ok(Outcome {
                result,
                real_return,
                measure,
            })
        })?;
        outcomes.push((method, runs));
    }
    let (start_return, start_measure) = evaluate(&task.initial())?;
    let (measure_label, measure_column, md) = study.measure;
    let (rs, rd) = study.return_format;
    let mut table = format!(
        "| method | {} | {measure_label} | real trajectories per trial |\n|---|---|---|---|\n",
        study.return_label
    );
    let _ = writeln!(
        table,
        "| π₀ | {:.rd$} | {start_measure:.md$} | {FINAL_EPISODES} |",
        start_return * rs
    );
    let mut csv =
        format!("method,trial,real_return,{measure_column},real_trajectories,iterations\n");
    let mut figure = Vec::new();
    let (mut compared, mut also_compared) = (Vec::new(), Vec::new());
    let mut rows = Vec::new();
    for (method, runs) in &outcomes {
        let returns: Vec<f64> = runs.iter().map(|o| o.real_return).collect();
        let measures: Vec<f64> = runs.iter().map(|o| o.measure).collect();
        let used =
            runs.iter().map(|o| o.result.real_trajectories).sum::<u64>() as f64 / runs.len() as f64;
        let (r, r_ci) = mean_and_ci(&returns);
        let (m, m_ci) = mean_and_ci(&measures);
        let _ = writeln!(
            table,
            "| {method} | {:.rd$} ± {:.rd$} | {m:.md$} ± {m_ci:.md$} | {used:.0} |",
            r * rs,
            r_ci * rs
        );
        for (k, o) in runs.iter().enumerate() {
            let _ = writeln!(
                csv,
                "{method},{k},{},{},{},{}",
                o.real_return,
                o.measure,
                o.result.real_trajectories,
                o.result.iterations.len()
            );
            rows.push((k, &o.result));
        }
        let (value, ci95) = if study.figure_of_return {
            compared.push((*method, returns));
            also_compared.push((*method, measures));
            (r, r_ci)
        } else {
            compared.push((*method, measures));
            also_compared.push((*method, returns));
            (m, m_ci)
        };
        figure.push(Bar {
            label: method.to_string(),
            value,
            ci95,
            highlight: *method == Method::Gat,
        });
    }
    let (figure_file, figure_title, y_label) = study.figure;
    let name = study.experiment.name();
    let mut files = vec![
        (format!("{}.csv", name.replace('-', "_")), csv),
        (
            figure_file.to_string(),
            bars(figure_title, y_label, &figure),
        ),
    ];
    files.extend(generation_files(task, &rows));
    let first_grounding = outcomes
        .iter()
        .find(|(m, _)| *m == Method::Gat)
        .and_then(|(_, runs)| runs.first())
        .and_then(|o| o.result.iterations.first())
        .and_then(|it| it.grounding.as_ref());
    let mut tables = vec![table];
    if let (true, Some(grounding)) = (study.arm_grounding, first_grounding) {
        files.push((
            "fig7_6.svg".to_string(),
            step_response::figure((real, &sim), grounding, defaults.alpha, FINAL_SEED)?,
        ));
        let sweep = Sweep::measure(
            (real, &sim),
            (grounding, defaults.alpha),
            (FINAL_EPISODES, FINAL_SEED),
        )?;
        files.push(("constant_commands.csv".to_string(), sweep.csv()));
        tables.push(sweep.summary());
    }
    tables.extend(versus::table(&study.compared, &compared));
    tables.extend(versus::table(&study.also_compared, &also_compared));
    let notes = vec![
        study.setting.into(),
        worlds_note(real, &sim),
        format!(
            "per trial: {} GSL iterations at most, {} generations of {} candidates, {} rollout(s) each; {}; NOISE-ENVELOPE σ = {} rad",
            defaults.iterations,
            defaults.generations,
            defaults.population.unwrap_or(0),
            defaults.rollouts,
            grounding_note(&defaults, n),
            defaults.noise_std
        ),
        format!("final values: {FINAL_EPISODES} real trajectories on streams no run uses"),
    ];
    Ok(ExperimentResult::of_files(
        study.experiment,
        scale,
        notes,
        tables,
        files,
    ))
}

/// How GAT grounds under `o` with `n` real trajectories per grounding: its data, α, k, the
/// model classes and f's fit, for an experiment's notes.
pub(crate) fn grounding_note(o: &GslOptions, n: u64) -> String {
    let models: Vec<String> = o
        .grounding
        .candidates
        .iter()
        .map(|c| c.to_string())
        .collect();
    format!(
        "{n} real + {} sim trajectories per grounding, {}, the simulator's from the {} simulator after the first; α = {}, k = {}, {} models, f fitted {} on {}",
        o.sim_episodes,
        o.grounding_std.map_or_else(
            || "the policy's own σ".to_string(),
            |s| format!("σ = {s} rad")
        ),
        o.sim_data,
        o.alpha,
        o.grounding.history,
        models.join(" or "),
        o.grounding.forward_fit,
        o.real_data.description(),
    )
}

/// The note naming the worlds: learned in `sim`, evaluated in `real`, with what each stands for.
pub(crate) fn worlds_note(real: &World, sim: &World) -> String {
    let mut note = format!(
        "learned in world `{}`, evaluated in world `{}`.",
        sim.name, real.name
    );
    for world in [sim, real] {
        if !world.description.is_empty() {
            let _ = write!(note, " `{}`: {}", world.name, world.description);
        }
    }
    note
}
