//! `ripe experiment`: Chapter 5's empirical study of regression importance sampling
//! (Section 5.5) rerun on ripe's domains, each experiment one figure family:
//!
//! - [`gridworld`]: `ris-gridworld`, Fig. 5.4a–d (IS, WIS, PDIS, DR, WDR with OIS and RIS(0)
//!   weights; the independent and extra-data π_D; off- and on-policy).
//! - [`singlepath`]: `ris-singlepath`, Fig. 5.5 (IS with OIS, RIS(0), RIS(3), RIS(4)).
//! - [`lds`]: `ris-lds`, Fig. 5.6 (IS, WIS, PDIS with OIS and linear-Gaussian RIS(0) weights;
//!   the independent and extra-data π_D).
//! - [`bounds`]: `bounds-mountain-car` and `bounds-cliff-world`, Figs. 8.2a/b and 8.3a/b
//!   (Chapter 8's bootstrap lower bounds, their mean valid value and error rate).
//! - [`pps`]: `off-policy-pg` (Table 4.1, Fig. 4.1) and `pps` (Fig. 4.2), Chapter 4's
//!   off-policy policy gradient and parallel policy search on Cart Pole.
//! - [`bpg`], [`bpg_control`]: `bpg-gridworld`, `bpg-step-size`, `bpg-continuous`, `dr-bpg`
//!   and `rare-event`, Figs. 3.1–3.5 (Chapter 3's behavior policy gradient against MC and ASE).
//! - [`nn`]: `ris-nn`, Figs. 5.7–5.8 (IS and PDIS with MLP π_D of 0–3 hidden layers; the
//!   estimate along the gradient steps of the fit).
//! - [`gat`]: `gat-arm`, Fig. 7.5, and `gat-walk-linear`, Section 7.4.2.2 (Chapter 7's
//!   grounded action transformation against No Ground and NOISE-ENVELOPE on the NAO's Arm
//!   Control and Linear Walk tasks, sim → real).
//! - [`step_response`]: Fig. 7.6, the arm's response to a constant command in real, the
//!   simulator and the grounded simulator (part of `gat-arm`).
//! - [`constant_commands`]: each world's best constant Arm Control target, real, simulator
//!   and grounded simulator (part of `gat-arm`).
//! - [`gat_engine`]: `gat-walk-engine`, Tables 7.2 and 7.3 (the same comparison on the walk
//!   engine's 15 parameters).
//! - [`diagnose`]: `diagnose-arm` (issue 9): the `sim` world diagnosed from measured `real`
//!   arm episodes, and policies learned in the original and the corrected simulator compared
//!   in `real`.
//! - [`sec`]: `sec-gridworld`, `sec-mountain-car`, `sec-lds`, `sec-cartpole`, Figs. 6.4–6.6 (Chapter 6's
//!   learning curves, Monte Carlo against sampling error corrected policy gradients).
//!
//! The shared pieces: [`plan`] (an experiment run inside its domain), [`trials`] (the trial loop),
//! [`crate::progress`] (the progress bar), [`table`] (MSE, its 95% half-width,
//! `results.csv`, Welch's and Fisher's tests), [`versus`] (GAT against each baseline, the
//! verdict of those tests), [`svg`] (log–log figures), [`summary`] (`summary.md`).

pub mod bounds;
pub mod bpg;
pub mod bpg_control;
pub mod constant_commands;
pub mod diagnose;
pub mod gat;
pub mod gat_engine;
pub mod gridworld;
pub mod lds;
pub mod nn;
pub mod plan;
pub mod pps;
pub mod sec;
pub mod singlepath;
pub mod step_response;
pub mod summary;
pub mod svg;
pub mod table;
pub mod trials;
pub mod versus;

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use crate::error::{Error, Result};
use crate::estimators::EstimatorKind;
use crate::grounding::gsl::RealData;
use crate::grounding::regressor::ModelSpec;
use crate::io::write::write_text_atomic;
use crate::sim::world::World;
use table::Row;
use trials::{Estimates, Scale, Weights};

/// The experiments, by their `ripe experiment` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Experiment {
    /// Fig. 5.4: the grid world.
    RisGridworld,
    /// Fig. 5.5: the single-path MDP.
    RisSinglepath,
    /// Fig. 5.6: the linear dynamical system.
    RisLds,
    /// Figs. 5.7–5.8: MLP π_D on a continuous-control domain.
    RisNn,
    /// Figs. 8.2a, 8.3a: bootstrap lower bounds in Mountain Car.
    BoundsMountainCar,
    /// Figs. 8.2b, 8.3b: bootstrap lower bounds in Cliff World, `lr` and `pr` models.
    BoundsCliffWorld,
    /// Fig. 6.6: SEC and its ablations in the grid world.
    SecGridworld,
    /// Fig. 6.5: SEC in Mountain Car at four batch sizes.
    SecMountainCar,
    /// Fig. 6.4a: SEC in the linear dynamical system.
    SecLds,
    /// Fig. 6.4b: SEC with network π_φ in Cart Pole.
    SecCartpole,
    /// Table 4.1, Fig. 4.1: off-policy REINFORCE with an optimised behavior policy.
    OffPolicyPg,
    /// Fig. 4.2: parallel policy search against TRPO on Cart Pole, L = 25.
    Pps,
    /// Figs. 3.1, 3.2a: BPG against MC in the grid world, π1 and π2.
    BpgGridworld,
    /// Fig. 3.3: BPG's step-size sensitivity.
    BpgStepSize,
    /// Fig. 3.4: BPG against MC in Cart Pole Swing Up and Acrobot.
    BpgContinuous,
    /// Fig. 3.5a: DR-BPG against ASE in the stochastic grid world.
    DrBpg,
    /// Fig. 3.5b: BPG's relative variance decrease against the rare event's probability.
    RareEvent,
    /// Fig. 7.5: GAT against No Ground and NOISE-ENVELOPE on the NAO's Arm Control task.
    GatArm,
    /// Section 7.4.2.2: GAT against No Ground and NOISE-ENVELOPE on the NAO's Linear Walk task.
    GatWalkLinear,
    /// Tables 7.2 and 7.3: GAT against No Ground and NOISE-ENVELOPE on the NAO's walk engine.
    GatWalkEngine,
    /// Issue 9: transfer from the original and the diagnosed simulator on Arm Control.
    DiagnoseArm,
}

impl Experiment {
    /// Every experiment.
    pub const ALL: [Experiment; 21] = [
        Experiment::RisGridworld,
        Experiment::RisSinglepath,
        Experiment::RisLds,
        Experiment::RisNn,
        Experiment::BoundsMountainCar,
        Experiment::BoundsCliffWorld,
        Experiment::SecGridworld,
        Experiment::SecMountainCar,
        Experiment::SecLds,
        Experiment::SecCartpole,
        Experiment::OffPolicyPg,
        Experiment::Pps,
        Experiment::BpgGridworld,
        Experiment::BpgStepSize,
        Experiment::BpgContinuous,
        Experiment::DrBpg,
        Experiment::RareEvent,
        Experiment::GatArm,
        Experiment::GatWalkLinear,
        Experiment::GatWalkEngine,
        Experiment::DiagnoseArm,
    ];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Experiment::RisGridworld => "ris-gridworld",
            Experiment::RisSinglepath => "ris-singlepath",
            Experiment::RisLds => "ris-lds",
            Experiment::RisNn => "ris-nn",
            Experiment::BoundsMountainCar => "bounds-mountain-car",
            Experiment::BoundsCliffWorld => "bounds-cliff-world",
            Experiment::SecGridworld => "sec-gridworld",
            Experiment::SecMountainCar => "sec-mountain-car",
            Experiment::SecLds => "sec-lds",
            Experiment::SecCartpole => "sec-cartpole",
            Experiment::OffPolicyPg => "off-policy-pg",
            Experiment::Pps => "pps",
            Experiment::BpgGridworld => "bpg-gridworld",
            Experiment::BpgStepSize => "bpg-step-size",
            Experiment::BpgContinuous => "bpg-continuous",
            Experiment::DrBpg => "dr-bpg",
            Experiment::RareEvent => "rare-event",
            Experiment::GatArm => "gat-arm",
            Experiment::GatWalkLinear => "gat-walk-linear",
            Experiment::GatWalkEngine => "gat-walk-engine",
            Experiment::DiagnoseArm => "diagnose-arm",
        }
    }

    /// Whether it transfers to a world playing the real robot that `--real` can replace: the
    /// GAT experiments of Chapter 7.
    pub fn has_real_world(self) -> bool {
        matches!(
            self,
            Experiment::GatArm | Experiment::GatWalkLinear | Experiment::GatWalkEngine
        )
    }

    /// What the one dataset size m of an experiment that takes one is: the trajectories per
    /// iteration of Chapters 3 and 4's learners, GAT's n (real trajectories of the current
    /// policy per grounding) or `diagnose-arm`'s measured episodes; `None` for an experiment
    /// that runs at every size it is given.
    pub fn single_size(self) -> Option<&'static str> {
        match self {
            Experiment::OffPolicyPg
            | Experiment::Pps
            | Experiment::BpgGridworld
            | Experiment::BpgStepSize
            | Experiment::BpgContinuous
            | Experiment::DrBpg
            | Experiment::RareEvent => Some("the trajectories per iteration"),
            Experiment::GatArm | Experiment::GatWalkLinear | Experiment::GatWalkEngine => {
                Some("the real trajectories of the current policy per grounding")
            }
            Experiment::DiagnoseArm => Some("the measured episodes"),
            _ => None,
        }
    }

    /// The default configuration: the dissertation's trial counts (100 for the grid world,
    /// 200 otherwise) over log-spaced dataset sizes; `ris-nn` one batch size, m = 100, over
    /// 20 trials (the dissertation: 400 trajectories; each trial here fits 12 networks);
    /// `bounds-mountain-car` 100 trials (the dissertation: 400) over m = 10 … 500;
    /// `bounds-cliff-world` 20 trials (the dissertation: 100, `--trials 100`) over m = 10 … 100,
    /// a few minutes on 2 cores (each trial runs 4 model-based bootstraps of 2000 resamples);
    /// `off-policy-pg` 50 runs of m = 200 (Table 4.1); `pps` 25 trials of m = 50 trajectories
    /// per iteration (Fig. 4.2; the dissertation does not state m).
    /// Chapter 3's experiments take one size, the trajectories per iteration (100; 500 for
    /// `bpg-continuous`), and the dissertation's trials: 100, 5 for `bpg-step-size`, 300 for
    /// `dr-bpg`; their iterations default to the dissertation's (1000, 250, 200, 500, 500).
    /// `gat-arm`: 10 trials (Fig. 7.5), m = 50 real trajectories per grounding;
    /// `gat-walk-linear`: 5 trials (Section 7.4.2.2), m = 10 as on the robot;
    /// `gat-walk-engine`: 10 trials (Table 7.3), m = 15 as on the robot (Section 7.4.1.4);
    /// `diagnose-arm`: 10 trials, m = 16 measured episodes.
    pub fn default_config(self) -> ExperimentConfig {
        let mut sizes = vec![10, 20, 50, 100, 200, 500, 1000, 2000];
        if self == Experiment::RisSinglepath {
            // RIS(4) and REG become exact only once D holds (nearly) every trajectory.
            sizes.extend([5000, 10_000, 20_000]);
        }
        match self {
            Experiment::RisNn => sizes = vec![100],
            Experiment::BoundsMountainCar => sizes = vec![10, 20, 50, 100, 200, 500],
            Experiment::BoundsCliffWorld => sizes = vec![10, 20, 50, 100],
            Experiment::SecGridworld => sizes = vec![10],
            Experiment::SecMountainCar => sizes = vec![100, 200, 600, 800],
            Experiment::SecLds => sizes = vec![1000],
            Experiment::SecCartpole => sizes = vec![200],
            Experiment::OffPolicyPg => sizes = vec![200],
            Experiment::Pps => sizes = vec![50],
            Experiment::BpgContinuous => sizes = vec![500],
            Experiment::GatArm => sizes = vec![50],
            Experiment::GatWalkLinear => sizes = vec![10],
            Experiment::GatWalkEngine => sizes = vec![15],
            Experiment::DiagnoseArm => sizes = vec![16],
            Experiment::BpgGridworld
            | Experiment::BpgStepSize
            | Experiment::DrBpg
            | Experiment::RareEvent => sizes = vec![100],
            _ => {}
        }
        let trials = match self {
            Experiment::RisGridworld => 100,
            Experiment::RisSinglepath | Experiment::RisLds => 200,
            Experiment::RisNn => 20,
            Experiment::BoundsMountainCar => 100,
            Experiment::BoundsCliffWorld => 20,
            Experiment::SecGridworld
            | Experiment::SecMountainCar
            | Experiment::SecLds
            | Experiment::SecCartpole => 25,
            Experiment::OffPolicyPg => 50,
            Experiment::Pps => 25,
            Experiment::BpgGridworld | Experiment::BpgContinuous | Experiment::RareEvent => 100,
            Experiment::BpgStepSize | Experiment::GatWalkLinear => 5,
            Experiment::DrBpg => 300,
            Experiment::GatArm | Experiment::GatWalkEngine | Experiment::DiagnoseArm => 10,
        };
        ExperimentConfig {
            sizes,
            trials,
            seed: 0,
            truth_episodes: 1_000_000,
            iterations: None,
            step_size: None,
            real: None,
            alpha: None,
            real_data: None,
            models: None,
            grounding_std: None,
        }
    }
}

impl FromStr for Experiment {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Experiment::ALL
            .into_iter()
            .find(|e| e.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Experiment::ALL.iter().map(|e| e.name()).collect();
                Error::usage(format!(
                    "unknown experiment {s:?}: expected one of {}",
                    names.join(", ")
                ))
            })
    }
}

impl fmt::Display for Experiment {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// How big an experiment is.
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentConfig {
    /// The dataset sizes m (episodes per dataset).
    pub sizes: Vec<u64>,
    /// K, trials per size.
    pub trials: usize,
    /// The seed every trial's datasets derive from.
    pub seed: u64,
    /// Monte Carlo rollouts for the truth where it is not exact (the LDS).
    pub truth_episodes: u64,
    /// Learning iterations of the learners' experiments (`None`: each one's default).
    pub iterations: Option<usize>,
    /// BPG's step size α in `bpg-gridworld`, `bpg-continuous`, `dr-bpg` and `rare-event`
    /// (`None`: each one's default).
    pub step_size: Option<f64>,
    /// The world playing the real robot in the GAT experiments
    /// ([`Experiment::has_real_world`]; `None`: `real-arm` for `gat-arm`, else `real`).
    pub real: Option<World>,
    /// α, the smoothing of GAT's g in the GAT experiments (`None`: each task's default, 1 on
    /// the arm and 0.5 on the walks).
    pub alpha: Option<f64>,
    /// Which real trajectories GAT's f is fitted on in the GAT experiments (`None`: the
    /// current policy's, Algorithm 5).
    pub real_data: Option<RealData>,
    /// GAT's grounding models' candidate classes in the GAT experiments (`None`: each task's,
    /// [`crate::grounding::task::Task::default_options`]).
    pub models: Option<Vec<ModelSpec>>,
    /// σ of the current policy's actions while GAT collects its grounding data in the GAT
    /// experiments (`None`: each task's).
    pub grounding_std: Option<f64>,
}

impl ExperimentConfig {
    /// Checks the configuration.
    ///
    /// # Errors
    /// A usage error for no sizes, a zero size or fewer than 2 trials.
    pub fn validate(&self) -> Result<Scale> {
        if self.sizes.is_empty() || self.sizes.contains(&0) {
            return Err(Error::usage(
                "dataset sizes must be a non-empty list of m ≥ 1",
            ));
        }
        if self.trials < 2 {
            return Err(Error::usage("--trials must be at least 2"));
        }
        let mut sizes = self.sizes.clone();
        sizes.sort_unstable();
        sizes.dedup();
        Ok(Scale {
            sizes,
            trials: self.trials,
            seed: self.seed,
        })
    }
}

/// One figure: its file, title and series.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// The SVG's file name, e.g. `fig5_4a.svg`.
    pub file: String,
    /// Its title.
    pub title: String,
    /// The setting its series come from.
    pub setting: &'static str,
    /// The series, (estimator, weights).
    pub series: Vec<(EstimatorKind, Weights)>,
}

/// A comparison for `summary.md`: a candidate weighting against a baseline for one
/// estimator, with the dissertation's claim about it.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The setting.
    pub setting: &'static str,
    /// The estimator.
    pub estimator: EstimatorKind,
    /// The baseline weighting (usually OIS).
    pub baseline: Weights,
    /// The weighting compared with it.
    pub candidate: Weights,
    /// What the dissertation reports for it, with the figure.
    pub claim: &'static str,
}

/// The raw estimates of one setting: its series, `[series][size][trial]`, and its truth.
#[derive(Debug, Clone, PartialEq)]
pub struct SettingEstimates {
    /// The series, in the order of `estimates`.
    pub series: Vec<(EstimatorKind, Weights)>,
    /// `[series][size][trial]`; `NaN` where an estimator was undefined.
    pub estimates: Estimates,
    /// v(π_e).
    pub truth: f64,
}

/// Everything an experiment produced.
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentResult {
    /// Which experiment.
    pub experiment: Experiment,
    /// The scale it ran at.
    pub scale: Scale,
    /// One row per (setting, estimator, weights, m).
    pub rows: Vec<Row>,
    /// The figures.
    pub figures: Vec<Figure>,
    /// The comparisons of `summary.md`.
    pub comparisons: Vec<Comparison>,
    /// The raw estimates per setting.
    pub settings: BTreeMap<&'static str, SettingEstimates>,
    /// Notes for `summary.md`: the truth, the policies, the domain's constants.
    pub notes: Vec<String>,
    /// Further markdown sections of `summary.md`.
    pub sections: Vec<String>,
    /// Further files, (name, contents).
    pub files: Vec<(String, String)>,
}

impl ExperimentResult {
    /// A result with no per-size rows, only its notes, markdown sections and files (the
    /// learners' experiments, and the bounds, write their own tables).
    pub fn of_files(
        experiment: Experiment,
        scale: &Scale,
        notes: Vec<String>,
        sections: Vec<String>,
        files: Vec<(String, String)>,
    ) -> ExperimentResult {
        ExperimentResult {
            experiment,
            scale: scale.clone(),
            rows: Vec::new(),
            figures: Vec::new(),
            comparisons: Vec::new(),
            settings: BTreeMap::new(),
            notes,
            sections,
            files,
        }
    }
}

/// Runs `experiment` at `config`, calling `progress` once per setting and dataset size.
///
/// # Errors
/// A usage error for an invalid configuration; any error of generation or estimation.
pub fn run(
    experiment: Experiment,
    config: &ExperimentConfig,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let scale = config.validate()?;
    let settings = gat::GatSettings {
        real: config.real.as_ref(),
        iterations: config.iterations,
        alpha: config.alpha,
        real_data: config.real_data,
        models: config.models.as_deref(),
        grounding_std: config.grounding_std,
    };
    for (option, given) in [
        ("--real", settings.real.is_some()),
        ("--alpha", settings.alpha.is_some()),
        ("--real-data", settings.real_data.is_some()),
        ("--models", settings.models.is_some()),
        ("--grounding-std", settings.grounding_std.is_some()),
    ] {
        if given && !experiment.has_real_world() {
            return Err(Error::usage(format!(
                "{option} applies to gat-arm, gat-walk-linear and gat-walk-engine, not {experiment}"
            )));
        }
    }
    if let Some(meaning) = experiment.single_size().filter(|_| scale.sizes.len() > 1) {
        return Err(Error::usage(format!(
            "--sizes gives {experiment} one m, {meaning}; got {}",
            scale.sizes.len()
        )));
    }
    if let Some(alpha) = settings.alpha.filter(|a| !(0.0..=1.0).contains(a)) {
        return Err(Error::usage(format!(
            "--alpha must be in [0, 1], got {alpha}"
        )));
    }
    match experiment {
        Experiment::RisGridworld => gridworld::run(&scale, progress),
        Experiment::RisSinglepath => singlepath::run(&scale, progress),
        Experiment::RisLds => lds::run(&scale, config.truth_episodes, progress),
        Experiment::RisNn => nn::run(&scale, config.truth_episodes, progress),
        Experiment::BoundsMountainCar => bounds::run(&scale, config.truth_episodes, progress),
        Experiment::BoundsCliffWorld => {
            bounds::run_cliff_world(&scale, config.truth_episodes, progress)
        }
        Experiment::SecGridworld
        | Experiment::SecMountainCar
        | Experiment::SecLds
        | Experiment::SecCartpole => {
            let options = sec::SecOptions {
                iterations: config.iterations,
                ..sec::SecOptions::default()
            };
            sec::run(experiment, &scale, &options, progress)
        }
        Experiment::OffPolicyPg => pps::run_off_policy_pg(&scale, progress),
        Experiment::Pps => pps::run_pps(
            &scale,
            config.iterations.unwrap_or(pps::PPS_ITERATIONS),
            progress,
        ),
        Experiment::BpgGridworld => bpg::gridworld(config, &scale, progress),
        Experiment::BpgStepSize => bpg::step_size(config, &scale, progress),
        Experiment::BpgContinuous => bpg_control::continuous(config, &scale, progress),
        Experiment::DrBpg => bpg_control::dr_bpg(config, &scale, progress),
        Experiment::RareEvent => bpg::rare_event(config, &scale, progress),
        Experiment::GatArm => gat::run(&scale, &settings, progress),
        Experiment::GatWalkLinear => gat::run_walk(&scale, &settings, progress),
        Experiment::GatWalkEngine => gat_engine::run(&scale, &settings, progress),
        Experiment::DiagnoseArm => diagnose::run(&scale, config.iterations, progress),
    }
}

/// The legend label of a series, e.g. `IS (RIS(0))`.
pub fn series_label(kind: EstimatorKind, weights: Weights) -> String {
    if weights == Weights::Reg {
        return weights.label();
    }
    format!("{} ({})", kind.name().to_ascii_uppercase(), weights.label())
}

/// The SVG of `figure` from `result`'s rows.
pub fn figure_svg(result: &ExperimentResult, figure: &Figure) -> String {
    let series = figure
        .series
        .iter()
        .map(|&(kind, weights)| svg::Series {
            label: series_label(kind, weights),
            points: result
                .rows
                .iter()
                .filter(|r| {
                    r.setting == figure.setting
                        && r.estimator == kind.name()
                        && r.weights == weights.name()
                })
                .map(|r| {
                    (
                        r.m as f64,
                        r.stats.mse,
                        r.stats.mse - r.stats.ci95,
                        r.stats.mse + r.stats.ci95,
                    )
                })
                .collect(),
            dashed: weights == Weights::Ois,
        })
        .collect();
    svg::render(&svg::Plot {
        title: figure.title.clone(),
        x_label: "trajectories m".into(),
        y_label: "mean squared error".into(),
        series,
        linear_y: false,
    })
}

/// Writes `results.csv`, one SVG per figure and `summary.md` into `dir` (created if needed),
/// each file atomically; returns the paths written.
///
/// # Errors
/// An I/O error when the folder cannot be created or a file not written.
pub fn write(result: &ExperimentResult, dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::Io {
        path: dir.to_path_buf(),
        source: e,
    })?;
    let mut written = Vec::new();
    let mut put = |name: &str, text: &str| -> Result<()> {
        let path = dir.join(name);
        write_text_atomic(&path, text)?;
        written.push(path);
        Ok(())
    };
    if !result.rows.is_empty() {
        put("results.csv", &table::to_csv(&result.rows))?;
    }
    for figure in &result.figures {
        put(&figure.file, &figure_svg(result, figure))?;
    }
    for (name, text) in &result.files {
        put(name, text)?;
    }
    put("summary.md", &summary::render(result))?;
    Ok(written)
}
