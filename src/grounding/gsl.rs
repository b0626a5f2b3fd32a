//! The grounded simulator learning loop: GAT's Algorithm 5 (Section 7.3, within the GSL
//! framework of Section 7.2) and its two baselines of Section 7.4.2.3, No Ground and
//! NOISE-ENVELOPE, as modes of one loop over a real and a simulated [`JointEnvironment`] and
//! a [`PolicyFamily`].
//!
//! # Algorithm
//! From θ₀, with v̂(π₀) measured in real on `eval_episodes` trajectories, iteration i:
//! 1. (GAT only) roll out π_i for `real_episodes` trajectories in real and `sim_episodes` in
//!    the simulator (lines 3–4; with [`SimData::Grounded`], from the second iteration on, in
//!    the simulator grounded by the previous g), fit f and f_sim⁻¹ ([`Grounding::fit`],
//!    lines 5–6; with [`RealData::All`], f on every real trajectory so far) and wrap the
//!    simulator in g with smoothing α ([`Grounded`], line 7). No Ground trains in the plain
//!    simulator, NOISE-ENVELOPE in [`NoiseEnvelope`] (σ = `noise_std`); neither collects data.
//! 2. optimise (line 8): CMA-ES from θ_i for `generations` generations (within the family's
//!    bounds, if it has them), each candidate's
//!    objective −(mean return over `rollouts` episodes of the training simulator, on the
//!    streams of its [`crate::learn::cma_es::Evaluation::seed`]).
//! 3. after every generation, its best candidate π_c is evaluated in real on
//!    `eval_episodes` trajectories (the set Π of line 8, Section 7.4.2.1); θ_{i+1} is the
//!    best of them in real (line 10).
//! 4. stop when v̂(π_{i+1}) ≤ v̂(π_i) (line 11, "does not improve") or after `iterations`;
//!    return the best policy found in real (line 13).
//!
//! Every real trajectory, for data and for evaluation, is counted and handed to the caller's
//! `on_batch` with the simulator's grounding data (not CMA-ES's rollouts).
//!
//! # Reproducibility
//! Each random draw comes from a stream of (seed, purpose, iteration, generation), CMA-ES's
//! own streams included, and every mean is summed in a fixed order: the same seed gives the
//! same result on any number of threads.

use std::ops::ControlFlow;
use std::str::FromStr;

use serde::Serialize;

use super::family::PolicyFamily;
use super::history::JointLog;
use super::regressor::CandidateScore;
use super::transform::{
    Grounded, Grounding, GroundingOptions, JointEnvironment, NoiseEnvelope, record_log,
};
use crate::domains::env::Environment;
use crate::domains::truth::monte_carlo_value;
use crate::error::{Error, Result};
use crate::experiments::trials::trial_seed;
use crate::learn::cma_es::{CmaEsOptions, Generation, minimize_with};
use crate::learn::sampled::SampledBatch;
use crate::policies::Policy;

/// Salts of the loop's streams, one per purpose.
const REAL_DATA: u64 = 0x6A7_0001;
const SIM_DATA: u64 = 0x6A7_0002;
const REAL_EVAL: u64 = 0x6A7_0003;
const SIM_EVAL: u64 = 0x6A7_0004;
const SEARCH: u64 = 0x6A7_0005;
const FIT: u64 = 0x6A7_0006;

/// How the simulator is changed before policy search.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Grounded action transformation (Algorithm 5).
    Gat,
    /// The plain simulator ("No Ground", "No Modification").
    NoGround,
    /// Gaussian noise on the simulator's actions (NOISE-ENVELOPE).
    NoiseEnvelope,
}

impl Method {
    /// Every method.
    pub const ALL: [Method; 3] = [Method::Gat, Method::NoGround, Method::NoiseEnvelope];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Gat => "gat",
            Method::NoGround => "no-ground",
            Method::NoiseEnvelope => "noise-envelope",
        }
    }
}

impl FromStr for Method {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                Error::usage(format!(
                    "unknown method {s:?}: expected gat, no-ground or noise-envelope"
                ))
            })
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Where the simulator's grounding data of π_i comes from, for i ≥ 1 (iteration 0 has no
/// grounding yet and uses the plain simulator).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SimData {
    /// π_i in the plain simulator (Algorithm 5, line 4).
    #[default]
    Plain,
    /// π_i in the simulator grounded by the previous iteration's g, recorded with the
    /// commands g applied: still the simulator's own transitions, but in the states where the
    /// grounded simulator runs π_i. In the plain simulator a policy that suits real may leave
    /// those states at once (on `nao-arm`, `sim`'s quicker shoulders lift π₁'s arms past 45°,
    /// ending the episode, within 4–6 steps), which leaves f_sim⁻¹ no data where it is used.
    Grounded,
}

impl std::fmt::Display for SimData {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SimData::Plain => "plain",
            SimData::Grounded => "grounded",
        })
    }
}

impl FromStr for SimData {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s {
            "plain" => Ok(SimData::Plain),
            "grounded" => Ok(SimData::Grounded),
            _ => Err(Error::usage(format!(
                "unknown simulator data {s:?}: expected plain or grounded"
            ))),
        }
    }
}

/// Which real trajectories f is fitted on (GAT).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RealData {
    /// π_i's n trajectories of this grounding (Algorithm 5, lines 3 and 5).
    #[default]
    Current,
    /// Every real trajectory the run has used so far, in the order it used them: π₀'s first
    /// evaluation, each grounding's n, and every generation's best's evaluations, each with
    /// the commands its policy sent. It costs no further real trajectory, and from the second
    /// grounding on f has seen the gaits CMA-ES proposed as well as π_i's, where a policy that
    /// barely moves shows f little of what the candidates then do.
    All,
}

impl RealData {
    /// What f is fitted on, in words.
    pub fn description(self) -> &'static str {
        match self {
            RealData::Current => "the current policy's real trajectories",
            RealData::All => "every real trajectory so far",
        }
    }
}

impl std::fmt::Display for RealData {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RealData::Current => "current",
            RealData::All => "all",
        })
    }
}

impl FromStr for RealData {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s {
            "current" => Ok(RealData::Current),
            "all" => Ok(RealData::All),
            _ => Err(Error::usage(format!(
                "unknown real data {s:?}: expected current or all"
            ))),
        }
    }
}

/// Settings of a GSL run (module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GslOptions {
    /// The method.
    pub method: Method,
    /// α of g (GAT).
    pub alpha: f64,
    /// σ of NOISE-ENVELOPE's action noise (rad).
    pub noise_std: f64,
    /// The grounding models (GAT); their split's and MLPs' seed is drawn from `seed`.
    pub grounding: GroundingOptions,
    /// The most GSL iterations.
    pub iterations: usize,
    /// n: real trajectories of π_i per grounding (GAT).
    pub real_episodes: u64,
    /// Simulator trajectories of π_i per grounding (GAT).
    pub sim_episodes: u64,
    /// σ of π_i's actions while it collects the grounding data, where larger than its own
    /// ([`crate::policy::PolicySpec::with_min_std`]); `None` for π_i as it is (Algorithm 5). A wider σ shows
    /// f and f_sim⁻¹ commands farther from π_i's mean.
    pub grounding_std: Option<f64>,
    /// Where the simulator's grounding data comes from after the first grounding (GAT).
    pub sim_data: SimData,
    /// Which real trajectories f is fitted on (GAT).
    pub real_data: RealData,
    /// Real trajectories per evaluated policy.
    pub eval_episodes: u64,
    /// m: simulator episodes per CMA-ES candidate.
    pub rollouts: u64,
    /// CMA-ES generations per iteration.
    pub generations: u64,
    /// λ; `None` for CMA-ES's default.
    pub population: Option<usize>,
    /// The seed of every stream.
    pub seed: u64,
}

impl Default for GslOptions {
    /// GAT at a reduced scale of Section 7.4.2.1's (50 + 50 grounding trajectories as there;
    /// 3 iterations of 10 generations of 16 candidates, one rollout each, where the
    /// dissertation runs 50 generations of 150 candidates with 20): α = 1, k = 6 steps of
    /// history (the `real` world's shoulders answer 3 steps late; on nao-arm k = 6 measured
    /// better than k = 2 or 4), linear models; each generation's best evaluated on 5 real
    /// trajectories; NOISE-ENVELOPE's σ = 0.02 rad.
    fn default() -> Self {
        GslOptions {
            method: Method::Gat,
            alpha: 1.0,
            noise_std: 0.02,
            grounding: GroundingOptions {
                history: 6,
                ..GroundingOptions::default()
            },
            iterations: 3,
            real_episodes: 50,
            sim_episodes: 50,
            grounding_std: None,
            sim_data: SimData::Plain,
            real_data: RealData::Current,
            eval_episodes: 5,
            rollouts: 1,
            generations: 10,
            population: Some(16),
            seed: 0,
        }
    }
}

impl GslOptions {
    /// Checks the options.
    ///
    /// # Errors
    /// A usage error for α outside \[0, 1\], a negative or non-finite noise σ, a grounding σ
    /// that is not positive and finite, or a zero count of iterations, generations, rollouts or
    /// evaluation episodes (or, for GAT, of data episodes).
    pub fn validate(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.alpha) {
            return Err(Error::usage(format!("α = {} is not in [0, 1]", self.alpha)));
        }
        if !(self.noise_std >= 0.0 && self.noise_std.is_finite()) {
            return Err(Error::usage("the noise σ must be ≥ 0 and finite"));
        }
        if let Some(std) = self.grounding_std
            && !(std > 0.0 && std.is_finite())
        {
            return Err(Error::usage(
                "the grounding data's σ must be positive and finite",
            ));
        }
        let counts = [
            ("iterations", self.iterations as u64),
            ("generations", self.generations),
            ("rollouts per candidate", self.rollouts),
            ("real evaluation episodes", self.eval_episodes),
        ];
        let data = [
            ("real data episodes", self.real_episodes),
            ("simulator data episodes", self.sim_episodes),
        ];
        let needed = if self.method == Method::Gat {
            &data[..]
        } else {
            &[]
        };
        match counts.iter().chain(needed).find(|(_, n)| *n == 0) {
            Some((what, _)) => Err(Error::usage(format!("{what} must be at least 1"))),
            None => Ok(()),
        }
    }

    /// [`GslOptions::validate`], then, for GAT, [`GroundingOptions::check`] of f on `joints`
    /// joints: everything that can be refused before any data is collected.
    ///
    /// # Errors
    /// A usage error where either refuses the options.
    pub fn check(&self, joints: usize) -> Result<()> {
        self.validate()?;
        if self.method == Method::Gat {
            self.grounding.check(joints)?;
        }
        Ok(())
    }
}

/// Which world a batch of trajectories was sampled in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// The real world: grounding data and evaluations.
    Real,
    /// The simulator: grounding data.
    Sim,
}

/// The caller's view of every batch sampled for data or evaluation.
pub type BatchSink<'a> = dyn FnMut(Source, &SampledBatch) -> Result<()> + 'a;

/// One CMA-ES generation's best candidate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GenerationRecord {
    /// The generation within its iteration.
    pub generation: u64,
    /// Its mean return in the training simulator (CMA-ES's value: grounded, noisy or plain).
    pub grounded_value: f64,
    /// Its mean return in the plain simulator, on fresh streams.
    pub sim_value: f64,
    /// Its mean return in real.
    pub real_value: f64,
    /// Real trajectories used so far, this evaluation's included.
    pub real_trajectories: u64,
}

/// One GSL iteration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IterationRecord {
    /// i.
    pub iteration: usize,
    /// v̂(π_i) in real, the policy this iteration starts from.
    pub start_real: f64,
    /// The forward models' scores (GAT).
    pub forward_scores: Vec<CandidateScore>,
    /// The inverse models' scores (GAT).
    pub inverse_scores: Vec<CandidateScore>,
    /// Real trajectories f was fitted on (GAT; 0 for the baselines): n, or with
    /// [`RealData::All`] every real trajectory so far.
    pub forward_data_episodes: u64,
    /// f and f_sim⁻¹ of this iteration (GAT; not in the JSON of the result, `ripe gat`
    /// writes them to files of their own).
    #[serde(skip)]
    pub grounding: Option<Grounding>,
    /// Per generation.
    pub generations: Vec<GenerationRecord>,
    /// The generation whose best candidate did best in real.
    pub best_generation: u64,
    /// That candidate's θ, the π_{i+1} of this iteration.
    pub best_theta: Vec<f64>,
    /// Its real value, v̂(π_{i+1}).
    pub best_real: f64,
    /// Real trajectories used so far.
    pub real_trajectories: u64,
}

/// The outcome of [`run`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GslResult {
    /// The method.
    pub method: Method,
    /// v̂(π₀) in real.
    pub initial_real: f64,
    /// Per iteration.
    pub iterations: Vec<IterationRecord>,
    /// θ of the best policy in real (θ₀ when nothing beat π₀).
    pub best: Vec<f64>,
    /// Its real value.
    pub best_real: f64,
    /// Real trajectories used, data and evaluations.
    pub real_trajectories: u64,
    /// Simulator trajectories used, data and CMA-ES's rollouts.
    pub sim_trajectories: u64,
}

/// The count of trajectories, the caller's sink, and (for [`RealData::All`]) every real
/// trajectory so far as a joint log.
struct Ledger<'a, 'b> {
    real: u64,
    sim: u64,
    sink: &'a mut BatchSink<'b>,
    real_log: Option<JointLog>,
}

impl Ledger<'_, '_> {
    /// `count` episodes of `policy` in `env` from `seed`, counted and handed to the sink.
    fn sample<E: Environment>(
        &mut self,
        (env, source): (&E, Source),
        policy: &dyn Policy,
        seed: u64,
        count: u64,
    ) -> Result<SampledBatch> {
        let used = match source {
            Source::Real => &mut self.real,
            Source::Sim => &mut self.sim,
        };
        let first =
            i64::try_from(*used).map_err(|_| Error::Internal("episode id beyond i64".into()))?;
        let batch = SampledBatch::sample(
            env,
            (policy, policy),
            env.info().horizon,
            seed,
            (first, count),
        )?;
        *used += count;
        (self.sink)(source, &batch)?;
        Ok(batch)
    }

    /// v̂(π) in real over `count` fresh trajectories, kept in the real log where there is one.
    fn evaluate<E: JointEnvironment>(
        &mut self,
        real: &E,
        policy: &dyn Policy,
        seed: u64,
        count: u64,
    ) -> Result<f64> {
        let returns = self
            .sample((real, Source::Real), policy, seed, count)?
            .returns();
        if let Some(log) = &mut self.real_log {
            log.extend(&record_log(
                real,
                policy,
                real.info().horizon,
                seed,
                (0, count),
            )?)?;
        }
        Ok(returns.iter().sum::<f64>() / returns.len().max(1) as f64)
    }
}

/// The seed of `purpose` in iteration `i`, generation `g`.
fn stream(options: &GslOptions, purpose: u64, i: usize, g: u64) -> u64 {
    trial_seed(options.seed, purpose, i as u64, g, 0)
}

/// Runs the GSL loop of `options.method` (module docs) from `family`'s θ₀, handing every
/// real batch and the simulator's grounding data to `on_batch`.
///
/// # Errors
/// A usage error for bad options or environments of different joints; any error of fitting,
/// CMA-ES or `on_batch`.
pub fn run<R, S, P>(
    (real, sim): (&R, &S),
    family: &PolicyFamily<P>,
    options: &GslOptions,
    on_batch: &mut BatchSink<'_>,
) -> Result<GslResult>
where
    R: JointEnvironment,
    S: JointEnvironment + Clone,
    P: Policy + Clone,
{
    if real.joints() != sim.joints() {
        return Err(Error::usage(format!(
            "the real world has {} joints, the simulator {}",
            real.joints(),
            sim.joints()
        )));
    }
    options.check(real.joints())?;
    let mut ledger = Ledger {
        real: 0,
        sim: 0,
        sink: on_batch,
        real_log: (options.method == Method::Gat && options.real_data == RealData::All)
            .then(|| JointLog::new(real.joints())),
    };
    let mut theta = family.initial().to_vec();
    let initial_real = ledger.evaluate(
        real,
        &family.policy(&theta),
        stream(options, REAL_EVAL, usize::MAX, 0),
        options.eval_episodes,
    )?;
    let (mut best, mut best_real, mut current) = (theta.clone(), initial_real, initial_real);
    let mut iterations = Vec::new();
    for i in 0..options.iterations {
        let search = Search {
            real,
            sim,
            family,
            options,
            iteration: i,
            start: &theta,
        };
        let (grounding, forward_data_episodes, found) = match options.method {
            Method::Gat => {
                let previous = iterations
                    .last()
                    .and_then(|r: &IterationRecord| r.grounding.as_ref());
                let grounding = ground(
                    (real, sim),
                    &family.policy(&theta),
                    (i, previous),
                    options,
                    &mut ledger,
                )?;
                let fitted_on = ledger
                    .real_log
                    .as_ref()
                    .map_or(options.real_episodes, |log| log.episodes() as u64);
                let env = Grounded::new(sim.clone(), grounding.clone(), options.alpha)?;
                (
                    Some(grounding),
                    fitted_on,
                    search.optimise(&env, &mut ledger)?,
                )
            }
            Method::NoGround => (None, 0, search.optimise(sim, &mut ledger)?),
            Method::NoiseEnvelope => {
                let env = NoiseEnvelope::new(sim.clone(), options.noise_std)?;
                (None, 0, search.optimise(&env, &mut ledger)?)
            }
        };
        let top = found.top;
        let top_real = found.records[top].real_value;
        if top_real > best_real {
            best_real = top_real;
            best = found.thetas[top].clone();
        }
        iterations.push(IterationRecord {
            iteration: i,
            start_real: current,
            forward_scores: grounding
                .as_ref()
                .map_or_else(Vec::new, |g| g.forward_scores.clone()),
            inverse_scores: grounding
                .as_ref()
                .map_or_else(Vec::new, |g| g.inverse_scores.clone()),
            forward_data_episodes,
            grounding,
            best_generation: found.records[top].generation,
            best_theta: found.thetas[top].clone(),
            best_real: top_real,
            real_trajectories: ledger.real,
            generations: found.records,
        });
        // NaN (a failed evaluation) counts as no improvement.
        if top_real.partial_cmp(&current) != Some(std::cmp::Ordering::Greater) {
            break;
        }
        current = top_real;
        theta = best.clone();
    }
    Ok(GslResult {
        method: options.method,
        initial_real,
        iterations,
        best,
        best_real,
        real_trajectories: ledger.real,
        sim_trajectories: ledger.sim,
    })
}

/// The generations of one CMA-ES search: their records, their best candidates, and which
/// did best in real.
struct Found {
    records: Vec<GenerationRecord>,
    thetas: Vec<Vec<f64>>,
    top: usize,
}

/// One iteration's policy search (module docs, steps 2–3).
struct Search<'a, R, S, P> {
    real: &'a R,
    sim: &'a S,
    family: &'a PolicyFamily<P>,
    options: &'a GslOptions,
    iteration: usize,
    start: &'a [f64],
}

impl<R, S, P> Search<'_, R, S, P>
where
    R: JointEnvironment,
    S: Environment,
    P: Policy + Clone,
{
    /// CMA-ES in `train` from θ_i, each generation's best evaluated in real and in the plain
    /// simulator.
    fn optimise<E: Environment>(&self, train: &E, ledger: &mut Ledger<'_, '_>) -> Result<Found> {
        let (o, i) = (self.options, self.iteration);
        let cma = CmaEsOptions {
            population: o.population,
            max_generations: o.generations,
            seed: stream(o, SEARCH, i, 0),
            bounds: self.family.bounds().cloned(),
            ..CmaEsOptions::new(self.start.to_vec(), self.family.sigma().to_vec())
        };
        let mut found = Found {
            records: Vec::new(),
            thetas: Vec::new(),
            top: 0,
        };
        let mut failure = None;
        let mut hook = |g: &Generation| match self.record(g, ledger) {
            Ok(record) => {
                if record.real_value
                    > found
                        .records
                        .get(found.top)
                        .map_or(f64::NEG_INFINITY, |r| r.real_value)
                {
                    found.top = found.records.len();
                }
                found.records.push(record);
                found.thetas.push(g.best.clone());
                ControlFlow::Continue(())
            }
            Err(e) => {
                failure = Some(e);
                ControlFlow::Break(())
            }
        };
        let result = minimize_with(
            &cma,
            |x, e| -monte_carlo_value(train, &self.family.policy(x), o.rollouts, e.seed).0,
            &mut hook,
        )?;
        if let Some(e) = failure {
            return Err(e);
        }
        ledger.sim += result.evaluations * o.rollouts;
        if found.records.is_empty() {
            return Err(Error::Internal("CMA-ES ran no generation".into()));
        }
        Ok(found)
    }

    /// The record of generation `g`'s best candidate.
    fn record(&self, g: &Generation, ledger: &mut Ledger<'_, '_>) -> Result<GenerationRecord> {
        let (o, i) = (self.options, self.iteration);
        let policy = self.family.policy(&g.best);
        let sim_value = monte_carlo_value(
            self.sim,
            &policy,
            o.rollouts,
            stream(o, SIM_EVAL, i, g.generation),
        )
        .0;
        ledger.sim += o.rollouts;
        let real_value = ledger.evaluate(
            self.real,
            &policy,
            stream(o, REAL_EVAL, i, g.generation),
            o.eval_episodes,
        )?;
        Ok(GenerationRecord {
            generation: g.generation,
            grounded_value: -g.best_value,
            sim_value,
            real_value,
            real_trajectories: ledger.real,
        })
    }
}

/// Algorithm 5, lines 3–6: π_i's trajectories in real and in the simulator, and f and
/// f_sim⁻¹ fitted on them (f on every real trajectory so far, for [`RealData::All`]).
fn ground<R: JointEnvironment, S: JointEnvironment + Clone>(
    (real, sim): (&R, &S),
    policy: &dyn Policy,
    (i, previous): (usize, Option<&Grounding>),
    options: &GslOptions,
    ledger: &mut Ledger<'_, '_>,
) -> Result<Grounding> {
    let widened = match options.grounding_std {
        None => None,
        Some(std) => {
            let spec = policy.to_spec();
            let wide = spec.with_min_std(std).ok_or_else(|| {
                Error::usage(format!(
                    "a grounding σ needs a Gaussian policy, not one of kind {}",
                    spec.kind()
                ))
            })?;
            Some(wide.to_policy().map_err(Error::Internal)?)
        }
    };
    let policy = widened.as_deref().unwrap_or(policy);
    let real_log = collect(
        (real, Source::Real),
        policy,
        (stream(options, REAL_DATA, i, 0), options.real_episodes),
        ledger,
    )?;
    let sim_stream = (stream(options, SIM_DATA, i, 0), options.sim_episodes);
    let sim_log = match (options.sim_data, previous) {
        (SimData::Grounded, Some(g)) => {
            let grounded = Grounded::new(sim.clone(), g.clone(), options.alpha)?;
            collect((&grounded, Source::Sim), policy, sim_stream, ledger)?
        }
        _ => collect((sim, Source::Sim), policy, sim_stream, ledger)?,
    };
    let mut grounding = options.grounding.clone();
    grounding.training.seed = stream(options, FIT, i, 0);
    let real_log = match &mut ledger.real_log {
        Some(all) => {
            all.extend(&real_log)?;
            &*all
        }
        None => &real_log,
    };
    Grounding::fit(real_log, &sim_log, &grounding)
}

/// `count` trajectories of `policy` in `env` from `seed`, handed to the ledger as a batch and
/// returned as a joint log (the same streams: the same trajectories).
fn collect<E: JointEnvironment>(
    (env, source): (&E, Source),
    policy: &dyn Policy,
    (seed, count): (u64, u64),
    ledger: &mut Ledger<'_, '_>,
) -> Result<JointLog> {
    ledger.sample((env, source), policy, seed, count)?;
    record_log(env, policy, env.info().horizon, seed, (0, count))
}
