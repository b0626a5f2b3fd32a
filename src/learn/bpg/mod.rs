//! Behavior policy search (Chapter 3): behavior policy gradient (BPG, Algorithm 2) adapts the
//! behavior policy π_θ, starting at θ_e, by stochastic gradient descent on the mean squared
//! error of an unbiased off-policy estimate of v(π_e), and estimates v(π_e) from every episode
//! collected on the way.
//!
//! # Formula
//! Iteration i samples k episodes H_j ~ π_{θ_i}, adds them to D, and steps
//! θ_{i+1} = θ_i − (α/k) Σ_j Σ_t (κ_t^j − b_i) ∂ ln π_{θ_i}(A_t^j|S_t^j) / ∂θ
//! ([`gradient`]: κ_t = −IS² for IS, Algorithm 2 line 6; PDIS, Appendix C.1.4; DR,
//! Corollary 3.1), with b_i the mean κ_0 of the previous batch (the current one at the first
//! step; Appendix F.1.3). The estimate after iteration n is the mean of the per-episode
//! estimates over D_n, each weighted by the π_θ that sampled it:
//! IS(π_e, D_n) = (1 / nk) Σ_{(H, π_θ) ∈ D_n} IS(π_e, H, π_θ) (Section 3.4), and likewise PDIS
//! and DR.
//!
//! DR's tabular model (Section 3.5.3; [`crate::models::tabular`]) is either built once from the
//! first [`MODEL_ITERATIONS`] iterations and then fixed, the search starting only then, with
//! the estimate PDIS (DR with a zero model) until the model exists ("Fixed"); or rebuilt from
//! all of D every iteration, the running estimate recomputed over D with it ("Update").
//!
//! With α = 0 the behavior policy stays π_e: BPG with IS is then on-policy Monte Carlo, and
//! DR the advantage-sum estimator (ASE), the baselines of Figs. 3.1 and 3.5a.
//!
//! - [`gradient`]: one episode's estimate and the coefficients of its score terms.
//! - [`collect`]: a batch as log rows with the sampling policy's probabilities, and the log
//!   writer.
//! - [`dr_sums`]: DR over all of D as sums linear in the model's values, so rebuilding the
//!   model does not re-read D.
//! - [`variance`]: the exact variance of IS in a tabular MDP.
//! - [`output`]: `ripe learn bpg`: a run in a domain, written as a log, a CSV and policy files.

pub mod collect;
pub mod dr_sums;
pub mod gradient;
pub mod output;
pub mod variance;

use rayon::prelude::*;

use crate::domains::env::{Environment, Space};
use crate::error::{Error, Result};
use crate::estimators::ModelTerms;
use crate::estimators::dr::Dr;
use crate::estimators::is::Is;
use crate::io::{Episodes, Values};
use crate::learn::rollout::rollouts;
use crate::models::{LastStep, ModelValues, TabularCounts};
use crate::policies::Policy;
use crate::policies::softmax::SoftmaxPolicy;
use crate::policy::{PolicySpec, TabularPolicy};
use collect::Collected;
use dr_sums::DrSums;
use gradient::{EpisodeTerms, add_score_terms};

/// Iterations whose data build DR-BPG's fixed model (Section 3.5.3).
pub const MODEL_ITERATIONS: usize = 10;

/// The estimator whose MSE BPG lowers, and which it reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Objective {
    /// Importance sampling (Algorithm 2).
    Is,
    /// Per-decision importance sampling (Appendix C.1.4).
    Pdis,
    /// DR with a tabular model built once from the first iterations (DR-BPG "Fixed").
    DrFixed,
    /// DR with a tabular model rebuilt from all data every iteration (DR-BPG "Update").
    DrUpdate,
}

impl Objective {
    /// The name on the command line and in results.
    pub fn name(self) -> &'static str {
        match self {
            Objective::Is => "is",
            Objective::Pdis => "pdis",
            Objective::DrFixed => "dr-fixed",
            Objective::DrUpdate => "dr-update",
        }
    }
}

/// Settings of a BPG run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BpgOptions {
    /// The estimator.
    pub objective: Objective,
    /// Iterations n.
    pub iterations: usize,
    /// Episodes per iteration k.
    pub batch: u64,
    /// Step size α (0: the behavior policy stays π_e).
    pub step_size: f64,
    /// Subtract the constant baseline of Appendix F.1.3.
    pub baseline: bool,
    /// Iterations whose data build the fixed model ([`Objective::DrFixed`]).
    pub model_iterations: usize,
    /// Seed of every episode's stream: episode j of iteration i is stream i·k + j.
    pub seed: u64,
}

impl BpgOptions {
    /// The dissertation's grid-world settings (Section 3.5.2.1): IS, 1000 iterations of 100
    /// episodes, α = 5·10⁻⁶, with the baseline.
    pub fn gridworld() -> Self {
        BpgOptions {
            objective: Objective::Is,
            iterations: 1000,
            batch: 100,
            step_size: 5e-6,
            baseline: true,
            model_iterations: MODEL_ITERATIONS,
            seed: 0,
        }
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// A usage error for no iterations, fewer than 2 episodes per iteration, a negative or
    /// non-finite step size, or a fixed model from no iterations.
    pub fn validate(&self) -> Result<()> {
        if self.iterations == 0 {
            return Err(Error::usage("--iterations must be at least 1"));
        }
        if self.batch < 2 {
            return Err(Error::usage("--batch must be at least 2"));
        }
        if !(self.step_size.is_finite() && self.step_size >= 0.0) {
            return Err(Error::usage(format!(
                "--step-size {} is not a finite number ≥ 0",
                self.step_size
            )));
        }
        if self.model_iterations == 0 {
            return Err(Error::usage("--model-iterations must be at least 1"));
        }
        Ok(())
    }
}

/// What one iteration did.
#[derive(Debug, Clone, PartialEq)]
pub struct Iteration {
    /// i, from 0.
    pub iteration: usize,
    /// |D| after it.
    pub episodes: u64,
    /// The running estimate of v(π_e) over D.
    pub estimate: f64,
    /// Mean of the batch's per-episode estimates.
    pub batch_mean: f64,
    /// Their sample variance: an unbiased estimate of the one-episode variance under π_{θ_i}.
    pub batch_variance: f64,
    /// Whether θ took a gradient step.
    pub adapted: bool,
    /// θ_{i+1}, the behavior policy after the iteration.
    pub params: Vec<f64>,
}

/// DR's tabular model and the sums that give DR over all data with it ([`DrSums`]).
struct Model {
    counts: TabularCounts,
    eval: TabularPolicy,
    values: Option<ModelValues>,
    sums: DrSums,
}

impl Model {
    fn new<E: Environment>(env: &E, eval: &dyn Policy, horizon: usize) -> Result<Self> {
        let info = env.info();
        let (Space::Discrete { n: ns }, Space::Discrete { n: na }) =
            (&info.observation, &info.action)
        else {
            return Err(Error::usage(format!(
                "DR-BPG needs a tabular domain; {} has real observations or actions",
                info.name
            )));
        };
        let eval = eval.to_spec().to_table().map_err(|m| {
            Error::usage(format!("DR-BPG needs π_e as a table of probabilities: {m}"))
        })?;
        Ok(Model {
            counts: TabularCounts::new(*ns, *na),
            eval,
            values: None,
            sums: DrSums::new(*ns, *na, horizon, info.gamma),
        })
    }

    fn add(&mut self, batch: &Collected, horizon: usize) {
        let (Some(Values::Discrete(s)), Some(Values::Discrete(a)), Some(terminal)) = (
            &batch.steps.state,
            &batch.steps.action,
            &batch.steps.terminal,
        ) else {
            return;
        };
        for i in 0..batch.episodes() {
            let r = batch.range(i);
            let last = LastStep::of(true, terminal[r.end - 1], r.len(), Some(horizon));
            let rewards = &batch.steps.reward[r.clone()];
            self.counts
                .add_episode(&s[r.clone()], &a[r.clone()], rewards, last);
            self.sums
                .add_episode(&s[r.clone()], &a[r.clone()], rewards, &batch.rho[r]);
        }
    }

    /// (v̂(S_0, 0), δ_t) of each episode of `batch`: (0, R_t) without a model.
    fn terms(&self, batch: &Collected, gamma: f64) -> ModelTerms {
        let (Some(values), Some(Values::Discrete(s)), Some(Values::Discrete(a))) =
            (&self.values, &batch.steps.state, &batch.steps.action)
        else {
            return ModelTerms {
                delta: batch.steps.reward.clone(),
                v0: vec![0.0; batch.episodes()],
            };
        };
        let episodes = Episodes {
            steps: batch.steps.as_view(),
            offsets: batch.offsets.clone(),
        };
        ModelTerms::compute(&episodes, s, a, values, gamma)
    }

    /// DR over every episode so far with the current model (PDIS before it is built).
    fn estimate(&self) -> f64 {
        self.sums.value(self.values.as_ref())
    }
}

/// `terms(i, ρ, rows)` of each episode i of `batch`, with its ρ_t and its rows.
fn per_episode(
    batch: &Collected,
    mut terms: impl FnMut(usize, Vec<f64>, std::ops::Range<usize>) -> EpisodeTerms,
) -> Vec<EpisodeTerms> {
    (0..batch.episodes())
        .map(|i| {
            let r = batch.range(i);
            terms(i, batch.rho[r.clone()].to_vec(), r)
        })
        .collect()
}

/// The running estimate over D: IS, PDIS (DR without a model), or DR with its model, whose
/// sums give it.
enum Running {
    Is(Is),
    Pdis(Dr),
    Dr(Box<Model>),
}

impl Running {
    fn value(&self) -> f64 {
        let e = match self {
            Running::Is(s) => s.finish(),
            Running::Pdis(s) => s.finish(),
            Running::Dr(m) => return m.estimate(),
        };
        e.map_or(f64::NAN, |e| e.value)
    }

    /// Whether the search may step: DR's fixed model must exist first.
    fn ready(&self) -> bool {
        match self {
            Running::Dr(m) => m.values.is_some(),
            _ => true,
        }
    }
}

/// θ_0 = θ_e (Algorithm 2, line 1): a copy of π_e, as a softmax with θ_sa = ln π_e(a|s) when
/// π_e is a fixed table (which has no parameters to adapt).
///
/// # Errors
/// A usage error for a table with a zero probability (no finite softmax preference gives it).
pub fn initial_behavior(eval: &dyn Policy) -> Result<Box<dyn Policy>> {
    match eval.to_spec() {
        PolicySpec::Tabular { probs, .. } => {
            if probs.iter().flatten().any(|&p| p <= 0.0) {
                return Err(Error::usage(
                    "π_e is a table with a zero probability: BPG needs π_θ = π_e as a softmax",
                ));
            }
            let theta: Vec<Vec<f64>> = probs
                .iter()
                .map(|row| row.iter().map(|p| p.ln()).collect())
                .collect();
            Ok(Box::new(
                SoftmaxPolicy::new(&theta, 1.0).map_err(Error::usage)?,
            ))
        }
        spec => spec.to_policy().map_err(Error::usage),
    }
}

/// Runs BPG from `behavior`'s parameters (Algorithm 2 starts at θ_e: pass a copy of π_e),
/// calling `visit` after every iteration with what it did and the batch it sampled.
///
/// # Errors
/// A usage error for invalid options, for a DR objective in a domain that is not tabular or
/// with a π_e that is not a table; whatever `visit` returns.
pub fn bpg<E: Environment>(
    env: &E,
    behavior: &mut dyn Policy,
    eval: &dyn Policy,
    options: &BpgOptions,
    mut visit: impl FnMut(&Iteration, &Collected) -> Result<()>,
) -> Result<()> {
    options.validate()?;
    let info = env.info();
    let (gamma, horizon, k) = (info.gamma, info.horizon, options.batch);
    let mut running = match options.objective {
        Objective::Is => Running::Is(Is::default()),
        Objective::Pdis => Running::Pdis(Dr::default()),
        Objective::DrFixed | Objective::DrUpdate => {
            Running::Dr(Box::new(Model::new(env, eval, horizon)?))
        }
    };
    let mut previous_kappa0: Option<f64> = None;
    for it in 0..options.iterations {
        crate::progress::check()?;
        let first = it as u64 * k;
        let episodes = rollouts(env, &*behavior, horizon, options.seed, first, k);
        let batch = Collected::new(&info, &episodes, first, &*behavior, eval);
        let terms: Vec<EpisodeTerms> = match &mut running {
            Running::Dr(m) => {
                m.add(&batch, horizon);
                let build = match options.objective {
                    Objective::DrUpdate => true,
                    _ => m.values.is_none() && it + 1 == options.model_iterations,
                };
                if build {
                    m.values = Some(m.counts.solve(&m.eval, gamma, horizon));
                }
                let model_terms = m.terms(&batch, gamma);
                per_episode(&batch, |i, rho, r| {
                    EpisodeTerms::dr(rho, model_terms.v0[i], &model_terms.delta[r], gamma)
                })
            }
            Running::Is(is) => per_episode(&batch, |_, rho, r| {
                let t = EpisodeTerms::is(rho, &batch.steps.reward[r], gamma);
                is.add(
                    *t.rho.last().unwrap_or(&1.0),
                    t.terms.last().copied().unwrap_or(0.0),
                );
                t
            }),
            Running::Pdis(pdis) => per_episode(&batch, |_, rho, r| {
                let rewards = &batch.steps.reward[r];
                let t = EpisodeTerms::pdis(rho, rewards, gamma);
                pdis.add_episode(0.0, rewards, &t.rho, gamma);
                t
            }),
        };
        let coefficients: Vec<(f64, Vec<f64>)> =
            terms.iter().map(EpisodeTerms::coefficients).collect();
        let n = coefficients.len() as f64;
        let batch_mean = coefficients.iter().map(|c| c.0).sum::<f64>() / n;
        let batch_variance = coefficients
            .iter()
            .map(|c| (c.0 - batch_mean).powi(2))
            .sum::<f64>()
            / (n - 1.0);
        let kappa0 = coefficients
            .iter()
            .map(|c| c.1.first().copied().unwrap_or(0.0))
            .sum::<f64>()
            / n;
        let ready = running.ready();
        let adapted = options.step_size > 0.0 && ready;
        if adapted {
            let baseline = if options.baseline {
                previous_kappa0.unwrap_or(kappa0)
            } else {
                0.0
            };
            let d = behavior.num_params();
            let policy: &dyn Policy = &*behavior;
            let parts: Vec<Vec<f64>> = episodes
                .par_iter()
                .zip(&coefficients)
                .map(|(e, (_, kappa))| {
                    let (mut g, mut scratch) = (vec![0.0; d], vec![0.0; d]);
                    let steps = (&e.observations[..], &e.actions[..]);
                    add_score_terms(policy, steps, kappa, baseline, &mut g, &mut scratch);
                    g
                })
                .collect();
            let mut theta = behavior.params();
            let scale = options.step_size / n;
            for part in &parts {
                for (t, g) in theta.iter_mut().zip(part) {
                    *t -= scale * g;
                }
            }
            behavior.set_params(&theta);
            previous_kappa0 = Some(kappa0);
        }
        let record = Iteration {
            iteration: it,
            episodes: first + k,
            estimate: running.value(),
            batch_mean,
            batch_variance,
            adapted,
            params: behavior.params(),
        };
        visit(&record, &batch)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests;
