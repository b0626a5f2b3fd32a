//! `sec-gridworld`, `sec-mountain-car`, `sec-lds`, `sec-cartpole`: Chapter 6's learning curves (Section 6.4),
//! batch policy gradient with the Monte Carlo gradient against the sampling error corrected
//! one, K trials each.
//!
//! - `sec-gridworld` (Fig. 6.6, Section 6.4.1.1): the 4×4 `gridworld-pg`, a tabular softmax
//!   from θ = 0, 10 trajectories a batch, normalised steps of α = 1; MC, SEC (counts),
//!   INDEPENDENT and RANDOM; v(π_θi) exactly by dynamic programming, the EMD between π_𝒯 and
//!   π_θ and the entropy of π_θ per iteration.
//! - `sec-mountain-car` (Fig. 6.5, Section 6.4.1.2): the 6×8-cell `mountain-car`, a tabular
//!   softmax from θ = 0, batches of 100, 200, 600 and 800 trajectories, normalised steps of
//!   α = 1; MC and SEC (counts); the batches' mean return.
//! - `sec-lds` (Fig. 6.4a, Section 6.4.1.3): the `lds`, a linear-Gaussian π_θ on (1, s) from
//!   W = 0, σ = 1, batches of 1000 steps; MC and SEC (least squares on the same features, a
//!   state-independent σ); TRPO steps with ε = [`LDS_MAX_KL`] as in the dissertation
//!   ([`StepRule::TrustRegion`]: Baselines' settings, standardised advantages over a linear
//!   value baseline in place of Baselines' value network).
//! - `sec-cartpole` (Fig. 6.4b, Section 6.4.1.4): `cartpole` with L = [`CARTPOLE_HORIZON`], a
//!   softmax network of 2 × 32 tanh units (Glorot-initialised from the trial's seed, the same
//!   for every estimator), batches of 200 steps; MC, SEC Neural Network and SEC Linear
//!   ([`crate::learn::sec_network`]); TRPO steps with ε = [`CARTPOLE_MAX_KL`], as for the LDS.
//!
//! [`SecOptions`] can replace an experiment's step: normalised gradient steps of a given α
//! (`step_size`) or trust-region steps of a given ε (`max_kl`).
//!
//! Trial k of a batch size draws from a seed derived from (seed, experiment, m, k) alone,
//! the same for every estimator (so their first batches coincide and differences are
//! paired), and trials are collected in order: results do not depend on the thread count.

use std::fmt::Write as _;

use rayon::prelude::*;

use super::svg;
use super::table::mean_and_ci;
use super::trials::{Scale, trial_seed};
use super::{Experiment, ExperimentResult};
use crate::domains::cartpole::CartPole;
use crate::domains::env::{Environment, exact_value};
use crate::domains::gridworld::{self, Gridworld};
use crate::domains::lds::{self, Lds};
use crate::domains::mountain_car::{self, MountainCar};
use crate::domains::sample::episode_rng;
use crate::error::{Error, Result};
use crate::learn::batch::BatchSize;
use crate::learn::batch_pg::{BatchPgOptions, Iteration, StepRule, run as learn};
use crate::learn::fisher::TrustRegionPolicy;
use crate::learn::sec::{Estimator, PhiModel};
use crate::learn::sec_network::NetworkFit;
use crate::policies::Policy;
use crate::policies::features::{FeatureMap, FeatureSpec};
use crate::policies::gaussian::GaussianLinearPolicy;
use crate::policies::mlp::{Activation, Mlp};
use crate::policies::softmax::SoftmaxPolicy;
use crate::policies::softmax_mlp::SoftmaxMlpPolicy;
use crate::progress::Progress;

/// Iterations of `sec-gridworld` (Fig. 6.6 does not state them; its curves converge well
/// within this).
pub const GRIDWORLD_ITERATIONS: usize = 100;
/// Iterations of `sec-mountain-car` ("final performance after 1000 iterations", Fig. 6.5).
pub const MOUNTAIN_CAR_ITERATIONS: usize = 1000;
/// Iterations of `sec-lds` (chosen: 200 batches of 1000 steps).
pub const LDS_ITERATIONS: usize = 200;
/// ε of the LDS's TRPO steps (Section 6.4.1.3).
pub const LDS_MAX_KL: f64 = 0.01;
/// Iterations of `sec-cartpole` (chosen: 250 batches of 200 steps, 50,000 steps).
pub const CARTPOLE_ITERATIONS: usize = 250;
/// ε of Cart Pole's TRPO steps (Section 6.4.1.4).
pub const CARTPOLE_MAX_KL: f64 = 0.001;
/// L of `sec-cartpole`: Gym's CartPole-v0 limit (Section 6.4.1.4 does not state it).
pub const CARTPOLE_HORIZON: usize = 200;
/// π_θ's hidden layers in Cart Pole (Section 6.4.1.4).
pub const CARTPOLE_HIDDEN: [usize; 2] = [32, 32];

/// The learning curves of one estimator at one batch size: `[trial][iteration]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Curves {
    /// `mc`, `sec`, `independent` or `random`.
    pub estimator: &'static str,
    /// The batch size m (trajectories, or steps for the LDS).
    pub batch: u64,
    /// One run per trial.
    pub runs: Vec<Vec<Iteration>>,
}

/// A per-iteration number of a run.
type Metric = fn(&Iteration) -> Option<f64>;

fn value(it: &Iteration) -> Option<f64> {
    it.value
}

fn mean_return(it: &Iteration) -> Option<f64> {
    Some(it.mean_return)
}

fn emd(it: &Iteration) -> Option<f64> {
    it.sampling_error.map(|e| e.emd)
}

fn entropy(it: &Iteration) -> Option<f64> {
    it.sampling_error.map(|e| e.entropy)
}

/// One domain's experiment: how to make π_θ0, which estimators, at which step.
struct Setup<'a, E> {
    env: &'a E,
    /// π_θ0 from the trial's seed.
    initial: &'a (dyn Fn(u64) -> Box<dyn TrustRegionPolicy> + Sync),
    estimators: Vec<Estimator>,
    batch: fn(u64) -> BatchSize,
    horizon: usize,
    step: StepRule,
    iterations: usize,
    value: &'a (dyn Fn(&dyn Policy) -> Option<f64> + Sync),
}

/// Runs every estimator of `setup` at every batch size of `scale`, trials in parallel.
fn curves<E: Environment>(
    experiment: Experiment,
    setup: &Setup<'_, E>,
    scale: &Scale,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<Curves>> {
    let mut out = Vec::new();
    for &m in &scale.sizes {
        for estimator in &setup.estimators {
            let label = format!("{experiment} m = {m} {estimator}");
            let bar = Progress::new(&label, scale.trials);
            let runs = (0..scale.trials)
                .into_par_iter()
                .map(|k| {
                    let seed = trial_seed(scale.seed, experiment as u64, m, k as u64, 0);
                    let mut policy = (setup.initial)(seed);
                    let options = BatchPgOptions {
                        iterations: setup.iterations,
                        batch: (setup.batch)(m),
                        horizon: setup.horizon,
                        step: setup.step,
                        seed,
                    };
                    let run = learn(setup.env, policy.as_mut(), estimator, &options, setup.value);
                    bar.tick();
                    run
                })
                .collect::<Result<Vec<_>>>()?;
            bar.finish();
            progress(&format!("{label}: {:.1} s", bar.elapsed()));
            out.push(Curves {
                estimator: estimator.name(),
                batch: m,
                runs,
            });
        }
    }
    Ok(out)
}

/// Per iteration, the mean of `metric` over the trials and its 95% half-width.
fn band(c: &Curves, metric: Metric) -> Vec<Option<(f64, f64)>> {
    let n = c.runs.first().map_or(0, Vec::len);
    (0..n)
        .map(|i| {
            let x: Vec<f64> = c.runs.iter().filter_map(|r| metric(&r[i])).collect();
            (!x.is_empty()).then(|| mean_and_ci(&x))
        })
        .collect()
}

/// `learning.csv`: one row per (estimator, batch size, iteration).
fn to_csv(curves: &[Curves]) -> String {
    let mut s = String::from(
        "estimator,batch,iteration,steps_before,trials,mean_return,mean_return_ci95,value,value_ci95,emd,emd_ci95,entropy,entropy_ci95\n",
    );
    let cell = |x: Option<(f64, f64)>| x.map_or(",".to_string(), |(m, h)| format!("{m:?},{h:?}"));
    for c in curves {
        let bands: Vec<_> = [mean_return as Metric, value, emd, entropy]
            .iter()
            .map(|&m| band(c, m))
            .collect();
        for (i, it) in c.runs.first().into_iter().flatten().enumerate() {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{}",
                c.estimator,
                c.batch,
                i,
                it.steps_before,
                c.runs.len(),
                cell(bands[0][i]),
                cell(bands[1][i]),
                cell(bands[2][i]),
                cell(bands[3][i]),
            );
        }
    }
    s
}

/// A figure of `metric` against the iteration (1-based, on the log axis of [`svg::render`])
/// for the curves of `estimators` at batch size `m`.
fn figure(
    curves: &[Curves],
    m: u64,
    estimators: &[&str],
    metric: Metric,
    text: (&str, &str),
) -> String {
    let series = curves
        .iter()
        .filter(|c| c.batch == m && estimators.contains(&c.estimator))
        .map(|c| svg::Series {
            label: c.estimator.to_ascii_uppercase(),
            points: band(c, metric)
                .into_iter()
                .enumerate()
                .filter_map(|(i, b)| b.map(|(y, h)| ((i + 1) as f64, y, y - h, y + h)))
                .collect(),
            dashed: c.estimator == "mc",
        })
        .collect();
    svg::render(&svg::Plot {
        title: text.0.into(),
        x_label: "iteration".into(),
        y_label: text.1.into(),
        series,
        linear_y: true,
    })
}

/// Per trial, the mean of `metric` over all iterations (the area under the learning curve per
/// iteration) and over the last tenth of them.
fn per_trial(c: &Curves, metric: Metric) -> (Vec<f64>, Vec<f64>) {
    let average = |its: &[Iteration]| {
        let x: Vec<f64> = its.iter().filter_map(metric).collect();
        x.iter().sum::<f64>() / x.len().max(1) as f64
    };
    c.runs
        .iter()
        .map(|r| (average(r), average(&r[r.len() - (r.len() / 10).max(1)..])))
        .unzip()
}

/// The markdown table comparing each estimator with `mc`, paired by trial.
fn headline(curves: &[Curves], metric: Metric, what: &str, claim: &str) -> String {
    let mut s = format!(
        "## Headline: {what}, each estimator against MC\n\nPer trial, the mean over all iterations (area under the learning curve) and over the last tenth of the iterations; differences are paired by trial (same seeds), ± their 95% half-width.\n\n| batch | estimator | mean over iterations | last tenth | Δ vs MC, all | Δ vs MC, last tenth |\n| --- | --- | --- | --- | --- | --- |\n"
    );
    for c in curves {
        let Some(mc) = curves
            .iter()
            .find(|b| b.batch == c.batch && b.estimator == "mc")
        else {
            continue;
        };
        let (all, last) = per_trial(c, metric);
        let (mc_all, mc_last) = per_trial(mc, metric);
        let diff = |a: &[f64], b: &[f64]| {
            let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
            let (m, h) = mean_and_ci(&d);
            format!("{m:+.3} ± {h:.3}")
        };
        let (ma, ha) = mean_and_ci(&all);
        let (ml, hl) = mean_and_ci(&last);
        let _ = writeln!(
            s,
            "| {} | {} | {ma:.3} ± {ha:.3} | {ml:.3} ± {hl:.3} | {} | {} |",
            c.batch,
            c.estimator,
            if c.estimator == "mc" {
                "—".into()
            } else {
                diff(&all, &mc_all)
            },
            if c.estimator == "mc" {
                "—".into()
            } else {
                diff(&last, &mc_last)
            },
        );
    }
    let _ = write!(s, "\nThe dissertation: {claim}");
    s
}

/// What a run may change from an experiment's defaults (`ripe learn sec` and `--iterations`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SecOptions {
    /// Iterations (`None`: the experiment's).
    pub iterations: Option<usize>,
    /// Only the estimators of these names (`mc`, `sec`, `independent`, `random`; `None`: all
    /// the experiment runs).
    pub estimators: Option<Vec<String>>,
    /// α of normalised gradient steps (plain ones where the experiment takes plain steps) in
    /// place of the experiment's step (`None`: the experiment's).
    pub step_size: Option<f64>,
    /// ε of trust-region steps in place of the experiment's step (`None`: the experiment's).
    pub max_kl: Option<f64>,
    /// Trust-region steps without the value baseline ([`crate::learn::value_baseline`]).
    pub no_baseline: bool,
}

impl SecOptions {
    /// `default` with this α or ε, and without the baseline if asked.
    ///
    /// # Errors
    /// A usage error when both α and ε are given, or no baseline for steps that have none.
    fn step(&self, default: StepRule) -> Result<StepRule> {
        let rule = match (default, self.step_size, self.max_kl) {
            (_, Some(_), Some(_)) => {
                return Err(Error::usage(
                    "give a step size α or a KL bound ε for the steps, not both",
                ));
            }
            (_, None, Some(max_kl)) => StepRule::TrustRegion {
                max_kl,
                baseline: true,
            },
            (StepRule::Plain(_), Some(a), None) => StepRule::Plain(a),
            (_, Some(a), None) => StepRule::Normalized(a),
            (rule, None, None) => rule,
        };
        match rule {
            StepRule::TrustRegion { max_kl, .. } if self.no_baseline => Ok(StepRule::TrustRegion {
                max_kl,
                baseline: false,
            }),
            _ if self.no_baseline => Err(Error::usage(
                "only trust-region (TRPO) steps use a value baseline, so there is none to leave out",
            )),
            rule => Ok(rule),
        }
    }

    /// The estimators of `all` that are asked for.
    ///
    /// # Errors
    /// A usage error when a name is not among them.
    fn keep(&self, all: Vec<Estimator>) -> Result<Vec<Estimator>> {
        let Some(names) = &self.estimators else {
            return Ok(all);
        };
        if let Some(bad) = names
            .iter()
            .find(|n| !all.iter().any(|e| e.name() == n.as_str()))
        {
            let known: Vec<&str> = all.iter().map(Estimator::name).collect();
            return Err(Error::usage(format!(
                "unknown estimator {bad:?} here: expected some of {}",
                known.join(", ")
            )));
        }
        Ok(all
            .into_iter()
            .filter(|e| names.iter().any(|n| n == e.name()))
            .collect())
    }
}

/// A tabular softmax with θ = 0 over `states` × `actions`.
fn uniform_softmax(states: usize, actions: usize) -> Box<dyn TrustRegionPolicy> {
    Box::new(
        SoftmaxPolicy::new(&vec![vec![0.0; actions]; states], 1.0)
            .expect("a table of zeros is a valid softmax"),
    )
}

/// Runs one of the `sec-*` experiments at `scale` (batch sizes in `scale.sizes`), changed by
/// `options`.
///
/// # Errors
/// A usage error for zero iterations or an unknown estimator; any error of learning;
/// [`Error::Interrupted`].
pub fn run(
    experiment: Experiment,
    scale: &Scale,
    options: &SecOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<ExperimentResult> {
    let iterations = options.iterations.unwrap_or(match experiment {
        Experiment::SecGridworld => GRIDWORLD_ITERATIONS,
        Experiment::SecMountainCar => MOUNTAIN_CAR_ITERATIONS,
        Experiment::SecCartpole => CARTPOLE_ITERATIONS,
        _ => LDS_ITERATIONS,
    });
    if iterations == 0 {
        return Err(Error::usage("--iterations must be at least 1"));
    }
    let mut files = Vec::new();
    let mut notes = vec![format!(
        "{iterations} iterations; sizes are the batch sizes m ({}).",
        if matches!(experiment, Experiment::SecLds | Experiment::SecCartpole) {
            "steps per batch"
        } else {
            "trajectories per batch"
        }
    )];
    let sections;
    let curves;
    match experiment {
        Experiment::SecGridworld => {
            let world = Gridworld::policy_gradient();
            let exact = |p: &dyn Policy| {
                let table = p.to_spec().to_table().ok()?;
                Some(exact_value(&world, &table, 1.0, gridworld::HORIZON))
            };
            let initial = |_| uniform_softmax(gridworld::NUM_STATES, gridworld::NUM_ACTIONS);
            let step = options.step(StepRule::Normalized(1.0))?;
            let setup = Setup {
                env: &world,
                initial: &initial,
                estimators: options.keep(vec![
                    Estimator::MonteCarlo,
                    Estimator::Sec(PhiModel::Counts),
                    Estimator::Independent(PhiModel::Counts),
                    Estimator::Random(PhiModel::Counts),
                ])?,
                batch: BatchSize::Episodes,
                horizon: gridworld::HORIZON,
                step,
                iterations,
                value: &exact,
            };
            curves = self::curves(experiment, &setup, scale, progress)?;
            let m = scale.sizes[0];
            for (file, names, metric, text) in [
                (
                    "fig6_6a.svg",
                    &["mc", "sec"][..],
                    value as Metric,
                    ("Fig. 6.6a: grid world, v(π_θ)", "v(π_θ), exact"),
                ),
                (
                    "fig6_6b.svg",
                    &["mc", "sec"][..],
                    emd,
                    ("Fig. 6.6b: EMD(π_𝒯, π_θ)", "earth mover's distance"),
                ),
                (
                    "fig6_6c.svg",
                    &["mc", "sec"][..],
                    entropy,
                    ("Fig. 6.6c: entropy of π_θ", "entropy (nats)"),
                ),
                (
                    "fig6_6d.svg",
                    &["mc", "sec", "independent", "random"][..],
                    value,
                    ("Fig. 6.6d: ablations", "v(π_θ), exact"),
                ),
            ] {
                files.push((file.to_string(), figure(&curves, m, names, metric, text)));
            }
            notes.push(format!("gridworld-pg: 4×4, +100 at (3,3), −10 at (1,1), −1 else, L = 100, γ = 1; π_θ0 uniform (θ = 0); {step} (the dissertation: normalised steps, α = 1, Section 6.4.1.1)."));
            notes.push("EMD: Σ_s d_𝒯(s) · ½ Σ_a |π_𝒯(a|s) − π_θ(a|s)| over the batch's states (ground distance 1 between different actions); entropy Σ_s d_𝒯(s) H(π_θ(·|s)).".into());
            sections = vec![headline(
                &curves,
                value,
                "exact v(π_θi)",
                "SEC converges faster than MC (Fig. 6.6a); INDEPENDENT hurts performance compared to MC and RANDOM is marginally worse than MC (Fig. 6.6d); sampling error rises then falls, peaking where the SEC–MC gap is largest (Fig. 6.6b); the entropy goes to 0 (Fig. 6.6c). 25 trials.",
            )];
        }
        Experiment::SecMountainCar => {
            let car = MountainCar::default();
            let initial = |_| uniform_softmax(car.num_observations(), mountain_car::NUM_ACTIONS);
            let step = options.step(StepRule::Normalized(1.0))?;
            let setup = Setup {
                env: &car,
                initial: &initial,
                estimators: options.keep(vec![
                    Estimator::MonteCarlo,
                    Estimator::Sec(PhiModel::Counts),
                ])?,
                batch: BatchSize::Episodes,
                horizon: mountain_car::HORIZON,
                step,
                iterations,
                value: &|_| None,
            };
            curves = self::curves(experiment, &setup, scale, progress)?;
            for &m in &scale.sizes {
                files.push((
                    format!("fig6_5_m{m}.svg"),
                    figure(
                        &curves,
                        m,
                        &["mc", "sec"],
                        mean_return,
                        (
                            &format!("Fig. 6.5: Mountain Car, batch {m}"),
                            "mean return of the batch",
                        ),
                    ),
                ));
            }
            notes.push(format!("mountain-car: 6 × 8 cells, 3 actions, −1 a decision, L = 100 decisions, γ = 1; π_θ0 uniform; {step} (the dissertation: normalised steps, α = 1, Section 6.4.1.2). Return = the mean return of each iteration's batch."));
            sections = vec![headline(
                &curves,
                mean_return,
                "the batches' mean return",
                "SEC improves on MC at every batch size (100, 200, 600, 800), the gap widest at the intermediate sizes and marginal at 100 and 800 (Fig. 6.5). 25 trials, 1000 iterations.",
            )];
        }
        Experiment::SecLds => {
            let env = Lds::default();
            let features =
                FeatureMap::new(&FeatureSpec::Identity { dim: 4 }).map_err(Error::Internal)?;
            let initial = {
                let features = features.clone();
                move |_| -> Box<dyn TrustRegionPolicy> {
                    Box::new(
                        GaussianLinearPolicy::zeros(features.clone(), &[0.0, 0.0], true)
                            .expect("σ = 1 is valid"),
                    )
                }
            };
            let step = options.step(StepRule::TrustRegion {
                max_kl: LDS_MAX_KL,
                baseline: true,
            })?;
            let setup = Setup {
                env: &env,
                initial: &initial,
                estimators: options.keep(vec![
                    Estimator::MonteCarlo,
                    Estimator::Sec(PhiModel::LeastSquares(features)),
                ])?,
                batch: |m| BatchSize::Steps(m as usize),
                horizon: lds::HORIZON,
                step,
                iterations,
                value: &|_| None,
            };
            curves = self::curves(experiment, &setup, scale, progress)?;
            let m = scale.sizes[0];
            files.push((
                "fig6_4a.svg".into(),
                figure(
                    &curves,
                    m,
                    &["mc", "sec"],
                    mean_return,
                    ("Fig. 6.4a: LDS", "mean return of the batch"),
                ),
            ));
            notes.push(format!("lds: L = 20, γ = 1; π_θ0: A ~ N(W (1, s), diag σ²), W = 0, σ = 1, σ learned; π_φ by least squares on (1, s) with a state-independent σ; {step} (the dissertation: TRPO, ε = {LDS_MAX_KL})."));
            sections = vec![headline(
                &curves,
                mean_return,
                "the batches' mean return",
                "SEC outperforms MC in time to convergence to optimal (Fig. 6.4a, TRPO, 1000 steps a batch, 25 trials).",
            )];
        }
        Experiment::SecCartpole => {
            let env = CartPole::with_horizon(CARTPOLE_HORIZON).map_err(Error::Internal)?;
            let initial = |seed: u64| -> Box<dyn TrustRegionPolicy> {
                // A stream of its own, apart from the episodes' (numbered from 0).
                let mut rng = episode_rng(seed, u64::MAX);
                let mut sizes = vec![4];
                sizes.extend(CARTPOLE_HIDDEN);
                sizes.push(2);
                let net =
                    Mlp::glorot(&sizes, Activation::Tanh, &mut rng).expect("the sizes are valid");
                Box::new(SoftmaxMlpPolicy::new(net).expect("two outputs"))
            };
            let step = options.step(StepRule::TrustRegion {
                max_kl: CARTPOLE_MAX_KL,
                baseline: true,
            })?;
            let setup = Setup {
                env: &env,
                initial: &initial,
                estimators: options.keep(vec![
                    Estimator::MonteCarlo,
                    Estimator::Sec(PhiModel::Network(NetworkFit::default())),
                    Estimator::Sec(PhiModel::LastLayer(NetworkFit::default())),
                ])?,
                batch: |m| BatchSize::Steps(m as usize),
                horizon: CARTPOLE_HORIZON,
                step,
                iterations,
                value: &|_| None,
            };
            curves = self::curves(experiment, &setup, scale, progress)?;
            let m = scale.sizes[0];
            files.push((
                "fig6_4b.svg".into(),
                figure(
                    &curves,
                    m,
                    &["mc", "sec-network", "sec-linear"],
                    mean_return,
                    ("Fig. 6.4b: Cart Pole", "mean return of the batch"),
                ),
            ));
            let fit = NetworkFit::default();
            notes.push(format!("cartpole: L = {CARTPOLE_HORIZON}, γ = 1, +1 a step; π_θ a softmax network 4–32–32–2 (tanh), Glorot-initialised per trial; π_φ from θ by {} full-batch Adam steps at {} on the batch's negative log-likelihood, all parameters (sec-network) or the output layer's (sec-linear); {step} (the dissertation: TRPO, ε = {CARTPOLE_MAX_KL}).", fit.steps, fit.learning_rate));
            sections = vec![headline(
                &curves,
                mean_return,
                "the batches' mean return",
                "both SEC variants learn faster than MC initially; MC catches up with SEC Neural Network, and SEC Linear does best (Fig. 6.4b, TRPO, 200 steps a batch, 25 trials).",
            )];
        }
        other => {
            return Err(Error::Internal(format!(
                "{other} is not a sampling-error-corrected experiment"
            )));
        }
    }
    files.insert(0, ("learning.csv".into(), to_csv(&curves)));
    Ok(ExperimentResult {
        experiment,
        scale: scale.clone(),
        rows: Vec::new(),
        figures: Vec::new(),
        comparisons: Vec::new(),
        settings: Default::default(),
        notes,
        sections,
        files,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_size_or_a_kl_bound_replaces_the_default_step() {
        let with = |step_size, max_kl| SecOptions {
            step_size,
            max_kl,
            ..SecOptions::default()
        };
        let trpo = StepRule::TrustRegion {
            max_kl: LDS_MAX_KL,
            baseline: true,
        };
        assert_eq!(with(None, None).step(trpo).unwrap(), trpo);
        assert_eq!(
            with(Some(0.05), None).step(trpo).unwrap(),
            StepRule::Normalized(0.05)
        );
        assert_eq!(
            with(None, Some(0.02))
                .step(StepRule::Normalized(1.0))
                .unwrap(),
            StepRule::TrustRegion {
                max_kl: 0.02,
                baseline: true
            }
        );
        assert_eq!(
            with(Some(0.5), None).step(StepRule::Plain(1.0)).unwrap(),
            StepRule::Plain(0.5)
        );
        assert!(with(Some(0.05), Some(0.01)).step(trpo).is_err());
        let bare = SecOptions {
            no_baseline: true,
            ..SecOptions::default()
        };
        assert_eq!(
            bare.step(trpo).unwrap(),
            StepRule::TrustRegion {
                max_kl: LDS_MAX_KL,
                baseline: false
            }
        );
        assert!(bare.step(StepRule::Normalized(1.0)).is_err());
    }

    #[test]
    fn sec_learns_faster_than_mc_in_the_grid_world() {
        // 40 paired trials of 30 iterations: SEC's mean exact value over the iterations is
        // above MC's (Fig. 6.6a), and both improve on the uniform policy.
        let scale = Scale {
            sizes: vec![10],
            trials: 40,
            seed: 1,
        };
        let options = SecOptions {
            iterations: Some(30),
            ..SecOptions::default()
        };
        let result = run(Experiment::SecGridworld, &scale, &options, &mut |_| {}).unwrap();
        let csv = &result.files[0].1;
        let mean_value = |estimator: &str| {
            let rows: Vec<f64> = csv
                .lines()
                .skip(1)
                .filter(|l| l.starts_with(&format!("{estimator},")))
                .map(|l| l.split(',').nth(7).unwrap().parse::<f64>().unwrap())
                .collect();
            (
                rows.iter().sum::<f64>() / rows.len() as f64,
                rows[0],
                rows[rows.len() - 1],
            )
        };
        let (mc, mc_first, mc_last) = mean_value("mc");
        let (sec, sec_first, sec_last) = mean_value("sec");
        assert_eq!(mc_first, sec_first, "both start from θ = 0");
        assert!(
            mc_last > mc_first + 20.0 && sec_last > sec_first + 20.0,
            "{mc_last} {sec_last}"
        );
        assert!(sec > mc, "SEC {sec} vs MC {mc}");
        assert!(result.files.iter().any(|(f, _)| f == "fig6_6d.svg"));
    }
}
