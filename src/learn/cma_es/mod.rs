//! CMA-ES, the covariance matrix adaptation evolution strategy (Hansen & Ostermeier, 2001;
//! Hansen, 2016), the policy optimiser of Chapter 7 (Section 7.4.1.1: 150 candidates a
//! generation), minimising f over ℝⁿ or a box, with candidates evaluated in parallel.
//!
//! - [`strategy`]: the algorithm itself, one run as a state with `ask` / `tell`.
//! - [`bounds`]: box bounds by a smooth periodic transformation of the search space.
//!
//! [`minimize`] drives a [`strategy::Strategy`]: per parameter i the search runs in the
//! coordinates u_i = x_i / s_i with s_i the initial standard deviation the caller gives
//! (σ₀ = 1 there, so C₀ = diag(s²) in x: the tutorial's advice for parameters of different
//! scales), maps each candidate into the box, evaluates the λ candidates with rayon, and tells
//! the ranking back. To maximise v, minimise −v.
//!
//! # Reproducibility
//! The candidates of generation g of restart r are drawn from one RNG stream of (seed, r, g),
//! and candidate k is evaluated with [`Evaluation::seed`], a mix of (seed, r, g, k): a noisy
//! objective that draws only from that seed gives the same bits on any number of threads.
//!
//! # Stopping
//! A run stops at the first of: `max_generations` or `max_evaluations` (all restarts
//! together), f ≤ `target`, the hook's `ControlFlow::Break`, or a local criterion of the
//! tutorial's Appendix B.3 — TolFun (the best values of the last 10 + ⌈30n/λ⌉ generations and
//! all of this generation's values within `tol_fun`), TolX (σ · max(|p_c,i|, √C_ii) below
//! `tol_x` for every i, in units of the initial deviations), ConditionCov (cond C > 10¹⁴) and
//! NoEffectCoord (adding 0.2 σ √C_ii leaves some m_i unchanged). After a local stop, IPOP
//! (Auger & Hansen, 2005) restarts from the initial mean with λ doubled, `restarts` times at
//! most (0 by default).

pub mod bounds;
pub mod strategy;

use std::ops::ControlFlow;

use rayon::prelude::*;
use serde::Serialize;

pub use bounds::Bounds;
pub use strategy::{Population, Strategy, StrategyParameters};

use crate::error::{Error, Result};
use crate::experiments::trials::trial_seed;

/// A salt that separates the evaluation seeds from other uses of the same seed.
const EVAL_SALT: u64 = 0xC3A5_E500;

/// Generation streams reserved per restart (stream = restart · this + generation).
const STREAMS_PER_RESTART: u64 = 1 << 40;

/// cond C above which a run stops (ConditionCov).
const MAX_CONDITION: f64 = 1e14;

/// Settings of a CMA-ES run.
#[derive(Debug, Clone, PartialEq)]
pub struct CmaEsOptions {
    /// The initial mean x₀ (n values).
    pub mean: Vec<f64>,
    /// The initial standard deviation of each parameter (n values, or one for all).
    pub sigma: Vec<f64>,
    /// Box bounds, if any.
    pub bounds: Option<Bounds>,
    /// λ; `None` for 4 + ⌊3 ln n⌋.
    pub population: Option<usize>,
    /// The most generations, all restarts together.
    pub max_generations: u64,
    /// The most evaluations of f, all restarts together.
    pub max_evaluations: Option<u64>,
    /// Stop once f ≤ this.
    pub target: Option<f64>,
    /// TolFun.
    pub tol_fun: f64,
    /// TolX, relative to the initial deviations.
    pub tol_x: f64,
    /// IPOP restarts after a local stop (0: none).
    pub restarts: usize,
    /// The seed of every draw.
    pub seed: u64,
}

impl CmaEsOptions {
    /// From `mean` with deviations `sigma`, and the tutorial's defaults: no bounds, default λ,
    /// 1000 generations, TolFun 10⁻¹², TolX 10⁻¹¹, no restarts, seed 0.
    pub fn new(mean: Vec<f64>, sigma: Vec<f64>) -> Self {
        CmaEsOptions {
            mean,
            sigma,
            bounds: None,
            population: None,
            max_generations: 1000,
            max_evaluations: None,
            target: None,
            tol_fun: 1e-12,
            tol_x: 1e-11,
            restarts: 0,
            seed: 0,
        }
    }

    /// The per-parameter deviations, n long.
    ///
    /// # Errors
    /// A usage error for an empty mean, a length mismatch, a deviation that is not positive
    /// and finite, bounds of another length, or λ < 2.
    fn check(&self) -> Result<Vec<f64>> {
        let n = self.mean.len();
        if n == 0 {
            return Err(Error::usage("CMA-ES needs at least one parameter"));
        }
        let scale = match self.sigma.len() {
            1 => vec![self.sigma[0]; n],
            len if len == n => self.sigma.clone(),
            len => {
                return Err(Error::usage(format!("{len} deviations for {n} parameters")));
            }
        };
        if scale.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(Error::usage(
                "every initial deviation must be positive and finite",
            ));
        }
        if self.bounds.as_ref().is_some_and(|b| b.len() != n) {
            return Err(Error::usage(format!(
                "bounds for another number of parameters than {n}"
            )));
        }
        if self.population.is_some_and(|l| l < 2) {
            return Err(Error::usage(
                "CMA-ES needs at least two candidates a generation",
            ));
        }
        Ok(scale)
    }
}

/// What the objective learns about the candidate it evaluates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Evaluation {
    /// The restart (0 for the first run).
    pub restart: usize,
    /// The generation, counted over all restarts.
    pub generation: u64,
    /// The candidate's index k in its generation.
    pub index: usize,
    /// The seed for any randomness of this evaluation: a mix of (seed, restart, generation,
    /// index).
    pub seed: u64,
}

/// The record of one generation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Generation {
    /// The restart.
    pub restart: usize,
    /// The generation, over all restarts.
    pub generation: u64,
    /// λ.
    pub population: usize,
    /// Evaluations so far, this generation's included.
    pub evaluations: u64,
    /// The lowest f of this generation.
    pub best_value: f64,
    /// The mean f of this generation (NaNs left out).
    pub mean_value: f64,
    /// The candidate of `best_value`, in the box.
    pub best: Vec<f64>,
    /// σ after the update, relative to the initial deviations.
    pub sigma: f64,
    /// √(cond C) after the update.
    pub axis_ratio: f64,
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// `max_generations`.
    MaxGenerations,
    /// `max_evaluations`.
    MaxEvaluations,
    /// f ≤ target.
    Target,
    /// The hook asked to stop.
    Hook,
    /// TolFun, in the last run.
    TolFun,
    /// TolX, in the last run.
    TolX,
    /// ConditionCov, in the last run.
    Condition,
    /// NoEffectCoord, in the last run.
    NoEffect,
}

/// The outcome of [`minimize`].
#[derive(Debug, Clone, PartialEq)]
pub struct CmaEsResult {
    /// The best candidate evaluated, in the box.
    pub best: Vec<f64>,
    /// Its f.
    pub best_value: f64,
    /// The last run's mean, in the box.
    pub mean: Vec<f64>,
    /// Evaluations of f.
    pub evaluations: u64,
    /// Restarts made.
    pub restarts: usize,
    /// Why it stopped.
    pub stop: StopReason,
    /// One record per generation.
    pub history: Vec<Generation>,
}

/// Minimises `objective(x, evaluation)` from `options` (module docs).
///
/// # Errors
/// As [`minimize_with`].
///
/// # Example
/// ```
/// use ripe::learn::cma_es::{CmaEsOptions, minimize};
///
/// // min (x − 1)² + (y + 2)² from (0, 0): f ≤ 10⁻¹² puts both within 10⁻⁶ of (1, −2).
/// let options = CmaEsOptions {
///     target: Some(1e-12),
///     ..CmaEsOptions::new(vec![0.0, 0.0], vec![1.0])
/// };
/// let result = minimize(&options, |x, _| (x[0] - 1.0).powi(2) + (x[1] + 2.0).powi(2))?;
/// assert!((result.best[0] - 1.0).abs() < 1e-6 && (result.best[1] + 2.0).abs() < 1e-6);
/// # Ok::<(), ripe::Error>(())
/// ```
pub fn minimize(
    options: &CmaEsOptions,
    objective: impl Fn(&[f64], Evaluation) -> f64 + Sync,
) -> Result<CmaEsResult> {
    minimize_with(options, objective, |_| ControlFlow::Continue(()))
}

/// [`minimize`], calling `hook` with each generation's record; `ControlFlow::Break` stops.
///
/// # Errors
/// A usage error for bad options; [`Error::Interrupted`] after Ctrl-C
/// ([`crate::progress::check`]); an internal error if the covariance matrix breaks down.
pub fn minimize_with(
    options: &CmaEsOptions,
    objective: impl Fn(&[f64], Evaluation) -> f64 + Sync,
    mut hook: impl FnMut(&Generation) -> ControlFlow<()>,
) -> Result<CmaEsResult> {
    let scale = options.check()?;
    let n = scale.len();
    let start: Vec<f64> = options
        .mean
        .iter()
        .zip(&scale)
        .map(|(m, s)| m / s)
        .collect();
    let to_box = |u: &[f64]| -> Vec<f64> {
        let x: Vec<f64> = u.iter().zip(&scale).map(|(v, s)| v * s).collect();
        match &options.bounds {
            Some(b) => {
                let mut out = vec![0.0; n];
                b.transform(&x, &mut out);
                out
            }
            None => x,
        }
    };
    let mut lambda = options
        .population
        .unwrap_or_else(|| StrategyParameters::default_lambda(n));
    let (mut best, mut best_value) = (to_box(&start), f64::INFINITY);
    let (mut evaluations, mut generation) = (0u64, 0u64);
    let mut history = Vec::new();
    let mut restart = 0;
    loop {
        let params = StrategyParameters::new(n, lambda)?;
        let stream = restart as u64 * STREAMS_PER_RESTART;
        let mut run = Strategy::new(params, start.clone(), 1.0, options.seed, stream)?;
        let window = 10 + (30 * n).div_ceil(lambda);
        let mut recent: std::collections::VecDeque<f64> = std::collections::VecDeque::new();
        let stop = loop {
            crate::progress::check()?;
            if generation >= options.max_generations {
                break StopReason::MaxGenerations;
            }
            if options
                .max_evaluations
                .is_some_and(|m| evaluations + lambda as u64 > m)
            {
                break StopReason::MaxEvaluations;
            }
            let population = run.ask();
            let points: Vec<Vec<f64>> = population.points.iter().map(|u| to_box(u)).collect();
            let values: Vec<f64> = points
                .par_iter()
                .enumerate()
                .map(|(index, x)| {
                    let seed = trial_seed(
                        options.seed,
                        EVAL_SALT,
                        restart as u64,
                        generation,
                        index as u64,
                    );
                    objective(
                        x,
                        Evaluation {
                            restart,
                            generation,
                            index,
                            seed,
                        },
                    )
                })
                .collect();
            let order = run.tell(&population, &values)?;
            evaluations += lambda as u64;
            let top = order[0];
            let finite: Vec<f64> = values.iter().copied().filter(|v| !v.is_nan()).collect();
            let record = Generation {
                restart,
                generation,
                population: lambda,
                evaluations,
                best_value: values[top],
                mean_value: finite.iter().sum::<f64>() / finite.len() as f64,
                best: points[top].clone(),
                sigma: run.sigma(),
                axis_ratio: run.axis_ratio(),
            };
            generation += 1;
            if values[top] < best_value {
                best_value = values[top];
                best = points[top].clone();
            }
            let flow = hook(&record);
            history.push(record);
            if flow.is_break() {
                break StopReason::Hook;
            }
            if options.target.is_some_and(|t| best_value <= t) {
                break StopReason::Target;
            }
            recent.push_back(values[top]);
            if recent.len() > window {
                recent.pop_front();
            }
            if let Some(reason) = local_stop(&run, &values, &recent, window, options) {
                break reason;
            }
        };
        let local = matches!(
            stop,
            StopReason::TolFun | StopReason::TolX | StopReason::Condition | StopReason::NoEffect
        );
        if local && restart < options.restarts {
            restart += 1;
            lambda *= 2;
            continue;
        }
        return Ok(CmaEsResult {
            best,
            best_value,
            mean: to_box(run.mean()),
            evaluations,
            restarts: restart,
            stop,
            history,
        });
    }
}

/// The local stopping criteria of the module docs, checked after a generation.
fn local_stop(
    run: &Strategy,
    values: &[f64],
    recent: &std::collections::VecDeque<f64>,
    window: usize,
    options: &CmaEsOptions,
) -> Option<StopReason> {
    let n = run.dim();
    let range = |it: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = it.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        hi - lo
    };
    if recent.len() == window
        && range(&mut recent.iter().copied()) < options.tol_fun
        && range(&mut values.iter().copied()) < options.tol_fun
    {
        return Some(StopReason::TolFun);
    }
    let sigma = run.sigma();
    let path = run.evolution_path();
    if (0..n).all(|i| sigma * path[i].abs().max(run.variance(i).sqrt()) < options.tol_x) {
        return Some(StopReason::TolX);
    }
    if run.axis_ratio().powi(2) > MAX_CONDITION {
        return Some(StopReason::Condition);
    }
    let mean = run.mean();
    if (0..n).any(|i| mean[i] == mean[i] + 0.2 * sigma * run.variance(i).sqrt()) {
        return Some(StopReason::NoEffect);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::noise::standard_normal;
    use crate::domains::sample::episode_rng;

    fn sphere(x: &[f64]) -> f64 {
        x.iter().map(|v| v * v).sum()
    }

    /// Σ 10^{4(i−1)/(n−1)} x_i²: condition number 10⁴.
    fn ellipsoid(x: &[f64]) -> f64 {
        let n = x.len() as f64;
        x.iter()
            .enumerate()
            .map(|(i, v)| 10f64.powf(4.0 * i as f64 / (n - 1.0)) * v * v)
            .sum()
    }

    fn rosenbrock(x: &[f64]) -> f64 {
        x.windows(2)
            .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
            .sum()
    }

    /// Runs to f ≤ 10⁻¹⁰ from x₀ = (3, …, 3), σ₀ = 2; returns the evaluations used.
    fn evaluations_to_target(f: fn(&[f64]) -> f64, n: usize, seed: u64) -> u64 {
        let options = CmaEsOptions {
            target: Some(1e-10),
            max_evaluations: Some(100_000),
            seed,
            ..CmaEsOptions::new(vec![3.0; n], vec![2.0])
        };
        let result = minimize(&options, |x, _| f(x)).unwrap();
        assert_eq!(result.stop, StopReason::Target, "{:?}", result.best);
        assert!(result.best_value <= 1e-10);
        println!("n = {n}, seed {seed}: {} evaluations", result.evaluations);
        result.evaluations
    }

    #[test]
    fn converges_on_sphere_ellipsoid_and_rosenbrock_within_budgets() {
        // Budgets: about twice the evaluations measured at seeds 0–2 (README), so a slower
        // adaptation fails the test. Rosenbrock from (3, …, 3) can end in its local minimum
        // near (−1, 1, …) for n ≥ 4; at these seeds it does not.
        for (name, f, n, budget) in [
            ("sphere", sphere as fn(&[f64]) -> f64, 2, 800),
            ("sphere", sphere, 10, 3_500),
            ("ellipsoid", ellipsoid, 2, 1_200),
            ("ellipsoid", ellipsoid, 10, 9_000),
            ("rosenbrock", rosenbrock, 2, 2_500),
            ("rosenbrock", rosenbrock, 5, 5_000),
        ] {
            for seed in 0..3 {
                print!("{name} ");
                let used = evaluations_to_target(f, n, seed);
                assert!(
                    used <= budget,
                    "{name} n = {n} seed {seed}: {used} evaluations"
                );
            }
        }
    }

    #[test]
    fn respects_bounds_and_finds_an_optimum_on_a_face() {
        // min Σ (x_i − 2)² over [−1, 1]⁴: the optimum is the corner (1, 1, 1, 1), f = 4.
        let bounds = Bounds::new(vec![-1.0; 4], vec![1.0; 4]).unwrap();
        let options = CmaEsOptions {
            bounds: Some(bounds.clone()),
            max_generations: 300,
            ..CmaEsOptions::new(vec![0.0; 4], vec![0.5])
        };
        let seen = std::sync::Mutex::new(0usize);
        let result = minimize(&options, |x, _| {
            assert!(bounds.contains(x), "evaluated outside the box: {x:?}");
            *seen.lock().unwrap() += 1;
            x.iter().map(|v| (v - 2.0).powi(2)).sum()
        })
        .unwrap();
        assert_eq!(*seen.lock().unwrap() as u64, result.evaluations);
        assert!(
            (result.best_value - 4.0).abs() < 1e-8,
            "{}",
            result.best_value
        );
        assert!(result.best.iter().all(|v| (v - 1.0).abs() < 1e-8));
        assert!(bounds.contains(&result.mean));
    }

    /// A noisy sphere: f(x) + 0.1 Z, Z drawn from the evaluation's own seed.
    fn noisy(x: &[f64], e: Evaluation) -> f64 {
        sphere(x) + 0.1 * standard_normal(&mut episode_rng(e.seed, 0))
    }

    #[test]
    fn same_seed_same_bits_on_one_and_two_threads() {
        let options = CmaEsOptions {
            max_generations: 40,
            population: Some(12),
            seed: 9,
            ..CmaEsOptions::new(vec![1.0; 6], vec![0.5])
        };
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| minimize(&options, noisy).unwrap())
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one, two);
        let bits = |r: &CmaEsResult| r.best.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&one), bits(&two));
        // Another seed, another run.
        let other = minimize(
            &CmaEsOptions {
                seed: 10,
                ..options.clone()
            },
            noisy,
        )
        .unwrap();
        assert_ne!(other.best, one.best);
    }

    #[test]
    fn a_noisy_objective_still_improves() {
        // From f = 5 · 3² = 45, noise σ = 0.1: 60 generations bring the true f of the mean
        // below 0.1 (it stalls at the noise level, as CMA-ES does without noise handling).
        let options = CmaEsOptions {
            max_generations: 60,
            seed: 4,
            ..CmaEsOptions::new(vec![3.0; 5], vec![1.0])
        };
        let result = minimize(&options, noisy).unwrap();
        assert!(sphere(&result.mean) < 0.1, "{}", sphere(&result.mean));
        let first = result.history.first().unwrap().mean_value;
        let last = result.history.last().unwrap().mean_value;
        assert!(first > 10.0 && last < 0.5, "{first} → {last}");
    }

    #[test]
    fn per_parameter_deviations_scale_the_search() {
        // f = (x₁/1000)² + x₂²: with deviations (1000, 1) the problem is a sphere in u and
        // the first step moves both coordinates alike.
        let options = CmaEsOptions {
            target: Some(1e-10),
            ..CmaEsOptions::new(vec![3000.0, 3.0], vec![2000.0, 2.0])
        };
        let f = |x: &[f64], _: Evaluation| (x[0] / 1000.0).powi(2) + x[1] * x[1];
        let scaled = minimize(&options, f).unwrap();
        let plain = evaluations_to_target(sphere, 2, 0);
        assert_eq!(scaled.evaluations, plain);
    }

    #[test]
    fn ipop_restarts_double_the_population() {
        // Rastrigin in 3-D has many local minima: TolFun ends runs early, IPOP restarts.
        let rastrigin = |x: &[f64], _: Evaluation| {
            10.0 * x.len() as f64
                + x.iter()
                    .map(|v| v * v - 10.0 * (std::f64::consts::TAU * v).cos())
                    .sum::<f64>()
        };
        let options = CmaEsOptions {
            restarts: 3,
            tol_fun: 1e-9,
            max_generations: 5000,
            seed: 2,
            ..CmaEsOptions::new(vec![2.0; 3], vec![2.0])
        };
        let result = minimize(&options, rastrigin).unwrap();
        let lambdas: Vec<usize> = result.history.iter().map(|g| g.population).collect();
        let first = StrategyParameters::default_lambda(3);
        assert_eq!(lambdas[0], first);
        assert!(result.restarts >= 1, "no restart: {:?}", result.stop);
        let last = result.history.last().unwrap();
        assert_eq!(last.population, first << result.restarts);
        assert_eq!(last.restart, result.restarts);
        // Without restarts the first run's stop is the answer.
        let single = minimize(
            &CmaEsOptions {
                restarts: 0,
                ..options.clone()
            },
            rastrigin,
        )
        .unwrap();
        assert_eq!(single.restarts, 0);
        assert!(result.best_value <= single.best_value);
    }

    #[test]
    fn the_hook_sees_every_generation_and_can_stop() {
        let options = CmaEsOptions::new(vec![1.0; 3], vec![1.0]);
        let mut seen = Vec::new();
        let result = minimize_with(
            &options,
            |x, _| sphere(x),
            |g| {
                seen.push(g.generation);
                if g.generation == 4 {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            },
        )
        .unwrap();
        assert_eq!(seen, vec![0, 1, 2, 3, 4]);
        assert_eq!(result.stop, StopReason::Hook);
        assert_eq!(result.history.len(), 5);
        assert_eq!(
            result.evaluations,
            5 * StrategyParameters::default_lambda(3) as u64
        );
        let h = &result.history[2];
        assert!((sphere(&h.best) - h.best_value).abs() < 1e-15);
        assert!(h.mean_value >= h.best_value);
    }

    #[test]
    fn bad_options_are_usage_errors() {
        let f = |x: &[f64], _: Evaluation| sphere(x);
        for options in [
            CmaEsOptions::new(vec![], vec![1.0]),
            CmaEsOptions::new(vec![0.0; 3], vec![1.0, 2.0]),
            CmaEsOptions::new(vec![0.0; 2], vec![0.0]),
            CmaEsOptions::new(vec![f64::NAN; 2], vec![1.0]),
            CmaEsOptions {
                population: Some(1),
                ..CmaEsOptions::new(vec![0.0; 2], vec![1.0])
            },
            CmaEsOptions {
                bounds: Some(Bounds::new(vec![0.0], vec![1.0]).unwrap()),
                ..CmaEsOptions::new(vec![0.0; 2], vec![1.0])
            },
        ] {
            assert!(minimize(&options, f).unwrap_err().is_usage(), "{options:?}");
        }
    }
}
