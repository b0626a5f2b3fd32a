//! The grounded simulator of GAT (Section 7.3, Algorithm 5 lines 5–7): the forward model f of
//! the real world, the inverse model f_sim⁻¹ of the simulator, the action transformation
//! g(s, a) = α f_sim⁻¹(s, f(s, a)) + (1 − α) a as a wrapper over any environment whose joint
//! positions can be read ([`JointEnvironment`]), and the NOISE-ENVELOPE baseline (Section
//! 7.4.1.5: Gaussian noise on the simulator's actions).
//!
//! # Formula
//! With the windows of [`super::history`]: f(w_t, a_t) predicts the real Δx_t; f_sim⁻¹(w_t, Δx)
//! the simulator command that makes Δx. In the grounded simulator at step t, with x_t its own
//! joint positions, f reads the window of the agent's commands a_{t−1}, … (what the real robot
//! would have received) and f_sim⁻¹ the window of the commands actually applied, g_{t−1}, …
//! (what the simulator received, as in its training data); the simulator then applies
//! g_t = α f_sim⁻¹(w_t^sim, f(w_t^agent, a_t)) + (1 − α) a_t (Section 7.4.1.1). α = 0 applies
//! a_t itself, the plain simulator.

use serde::Serialize;

use super::history::{Direction, History, JointLog, input_width, samples};
use super::open_loop::{self, ForwardFit, OpenLoopScore};
use super::regressor::{CandidateScore, Encoding, ModelSpec, Regressor, RegressorFile, select};
use crate::domains::env::{EnvInfo, EnvRng, Environment, Point, Transition};
use crate::domains::noise::fill_normal;
use crate::domains::sample::episode_rng;
use crate::error::{Error, Result};
use crate::learn::train::{MlpTraining, split_rows};
use crate::policies::Policy;

/// An environment whose actions are commands for J joints whose positions can be read.
pub trait JointEnvironment: Environment {
    /// J, the length of an action.
    fn joints(&self) -> usize;
    /// x_t of `state` into `out` (J long).
    fn positions(&self, state: &Self::State, out: &mut [f64]);
    /// The J commands the joints received on the step into `state`, where the agent chose
    /// `action`: g(s, a) in a [`Grounded`] simulator, `action` itself by default.
    fn applied<'a>(&self, _state: &'a Self::State, action: &'a [f64]) -> &'a [f64] {
        action
    }
}

/// How to fit the grounding models.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroundingOptions {
    /// k, the steps of history in a model's input.
    pub history: usize,
    /// How targets are represented (sine and cosine for angles, Section 7.4.1.1).
    pub encoding: Encoding,
    /// The model classes to choose from on held-out episodes.
    pub candidates: Vec<ModelSpec>,
    /// How f is fitted: one step at a time, or refined open loop ([`open_loop`]; a linear f
    /// only: an MLP that wins model selection is kept as trained).
    pub forward_fit: ForwardFit,
    /// The split and the MLPs' training.
    pub training: MlpTraining,
}

impl Default for GroundingOptions {
    /// Two steps of history, raw targets, linear models only (Section 7.4.1.2), fitted one
    /// step at a time.
    fn default() -> Self {
        GroundingOptions {
            history: 2,
            encoding: Encoding::Raw,
            candidates: vec![ModelSpec::Linear],
            forward_fit: ForwardFit::OneStep,
            training: MlpTraining::default(),
        }
    }
}

impl GroundingOptions {
    /// Checks, before any data is collected, that an open-loop fit can take f on `joints`
    /// joints: where every candidate is linear, f has (2kJ + 1)·(encoded J) coefficients, or
    /// (encoded J)·(2k + 1) free ones for a per-joint map
    /// ([`ModelSpec::free_coefficient_count`]).
    ///
    /// # Errors
    /// A usage error where an all-linear f could have more than
    /// [`open_loop::MAX_COEFFICIENTS`] (an MLP candidate may win and be kept as trained),
    /// naming the largest candidate and suggesting a per-joint map where that would fit.
    pub fn check(&self, joints: usize) -> Result<()> {
        let p = input_width(joints, self.history);
        let count = |c: &ModelSpec| c.free_coefficient_count(p, joints, self.encoding);
        // None where a candidate is an MLP.
        let counts: Option<Vec<(usize, ModelSpec)>> = self
            .candidates
            .iter()
            .map(|c| Some((count(c)?, *c)))
            .collect();
        let largest = counts.and_then(|c| c.into_iter().max_by_key(|&(n, _)| n));
        if let Some((n, model)) = largest.filter(|&(n, _)| {
            self.forward_fit == ForwardFit::OpenLoop && n > open_loop::MAX_COEFFICIENTS
        }) {
            let per_joint = ModelSpec::PerJointLinear;
            let fits = count(&per_joint).is_some_and(|m| m <= open_loop::MAX_COEFFICIENTS);
            let suggestion = if fits && model != per_joint {
                format!("--models {per_joint}, ")
            } else {
                String::new()
            };
            return Err(Error::usage(format!(
                "an open-loop fit takes a forward model of at most {} coefficients; a {model} one on {joints} joints with {} steps of history has {n}: use --forward-fit one-step, {suggestion}fewer joints or a shorter history",
                open_loop::MAX_COEFFICIENTS,
                self.history,
            )));
        }
        Ok(())
    }
}

/// f and f_sim⁻¹ fitted from logs (Algorithm 5, lines 5–6).
#[derive(Debug, Clone, PartialEq)]
pub struct Grounding {
    forward: Regressor,
    inverse: Regressor,
    history: usize,
    /// The candidates' errors for f (on the real log's held-out episodes).
    pub forward_scores: Vec<CandidateScore>,
    /// The candidates' errors for f_sim⁻¹ (on the simulator log's held-out episodes).
    pub inverse_scores: Vec<CandidateScore>,
    /// The open-loop refinement of f, where asked for ([`ForwardFit::OpenLoop`]) and f is
    /// linear.
    pub forward_open_loop: Option<OpenLoopScore>,
}

impl Grounding {
    /// Fits f on `real` and f_sim⁻¹ on `sim` under `options`.
    ///
    /// # Errors
    /// A usage error for logs of different joint counts, an empty log, or bad options.
    pub fn fit(real: &JointLog, sim: &JointLog, options: &GroundingOptions) -> Result<Self> {
        if real.joints() != sim.joints() {
            return Err(Error::usage(format!(
                "the real log has {} joints, the simulator's {}",
                real.joints(),
                sim.joints()
            )));
        }
        let k = options.history;
        let forward = select(
            &samples(real, k, Direction::Forward)?,
            &options.candidates,
            options.encoding,
            &options.training,
        )?;
        let (forward_model, forward_open_loop) = match options.forward_fit {
            ForwardFit::OneStep => (forward.model, None),
            // An MLP that won model selection is kept as trained.
            ForwardFit::OpenLoop if forward.model.coefficients().is_none() => (forward.model, None),
            ForwardFit::OpenLoop => {
                // The episodes of model selection's split: one row per episode splits them
                // as the rows of their steps were.
                let ids: Vec<u64> = (0..real.episodes() as u64).collect();
                let (train, validation) =
                    split_rows(options.training.seed, &ids, options.training.validation);
                let (model, score) =
                    open_loop::refine(&forward.model, real, (&train, &validation), k)?;
                (model, Some(score))
            }
        };
        let inverse = select(
            &samples(sim, k, Direction::Inverse)?,
            &options.candidates,
            options.encoding,
            &options.training,
        )?;
        Ok(Grounding {
            forward: forward_model,
            inverse: inverse.model,
            history: k,
            forward_scores: forward.scores,
            inverse_scores: inverse.scores,
            forward_open_loop,
        })
    }

    /// k.
    pub fn history(&self) -> usize {
        self.history
    }

    /// J.
    pub fn joints(&self) -> usize {
        self.forward.targets()
    }

    /// f and f_sim⁻¹ as a file, with k and their model-selection scores.
    pub fn to_file(&self) -> GroundingFile {
        GroundingFile {
            history: self.history,
            inputs: "forward: (w_t, a_t); inverse: (w_t, Δx_t); w_t = (x_t, …, x_{t−k+1}, a_{t−1}, …, a_{t−k+1}), each J joints",
            forward: self.forward.to_file(),
            inverse: self.inverse.to_file(),
            forward_scores: self.forward_scores.clone(),
            inverse_scores: self.inverse_scores.clone(),
            forward_open_loop: self.forward_open_loop,
        }
    }

    /// f(w, a): the predicted real Δx into `out`.
    pub fn predict_change(&self, window: &History, command: &[f64], out: &mut [f64]) {
        let input = [window.window(), command].concat();
        self.forward.predict(&input, out);
    }

    /// g = α f_sim⁻¹(w_sim, f(w_agent, a)) + (1 − α) a into `out` (module docs).
    pub fn transform(
        &self,
        (agent, applied): (&History, &History),
        command: &[f64],
        alpha: f64,
        out: &mut [f64],
    ) {
        let mut change = vec![0.0; self.joints()];
        self.predict_change(agent, command, &mut change);
        let input = [applied.window(), &change].concat();
        self.inverse.predict(&input, out);
        out.iter_mut()
            .zip(command)
            .for_each(|(g, a)| *g = alpha * *g + (1.0 - alpha) * a);
    }
}

/// A fitted [`Grounding`] as a file (`ripe gat` writes one per GAT iteration).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroundingFile {
    /// k, the steps of history.
    pub history: usize,
    /// How the models' inputs are laid out ([`super::history`]).
    pub inputs: &'static str,
    /// f: the real Δx_t from (w_t, a_t).
    pub forward: RegressorFile,
    /// f_sim⁻¹: the simulator's a_t from (w_t, Δx_t).
    pub inverse: RegressorFile,
    /// The candidates' errors for f.
    pub forward_scores: Vec<CandidateScore>,
    /// The candidates' errors for f_sim⁻¹.
    pub inverse_scores: Vec<CandidateScore>,
    /// The open-loop refinement of f, where it was asked for.
    pub forward_open_loop: Option<OpenLoopScore>,
}

/// The simulator with its actions transformed by g.
#[derive(Debug, Clone)]
pub struct Grounded<E> {
    env: E,
    grounding: Grounding,
    alpha: f64,
}

/// A state of [`Grounded`]: the simulator's, and the two windows of the module docs.
#[derive(Debug, Clone)]
pub struct GroundedState<S> {
    /// The simulator's state.
    pub inner: S,
    agent: History,
    applied: History,
    last_applied: Vec<f64>,
}

impl<S> GroundedState<S> {
    /// g_{t−1}, the command the simulator last received (x_0 before the first step).
    pub fn last_applied(&self) -> &[f64] {
        &self.last_applied
    }
}

impl<E: JointEnvironment> Grounded<E> {
    /// `env` grounded by `grounding` with smoothing α = `alpha`.
    ///
    /// # Errors
    /// A usage error for α outside \[0, 1\] or models of another joint count than `env`'s.
    pub fn new(env: E, grounding: Grounding, alpha: f64) -> Result<Self> {
        if !(0.0..=1.0).contains(&alpha) {
            return Err(Error::usage(format!("α = {alpha} is not in [0, 1]")));
        }
        if grounding.joints() != env.joints() {
            return Err(Error::usage(format!(
                "models of {} joints for an environment of {}",
                grounding.joints(),
                env.joints()
            )));
        }
        Ok(Grounded {
            env,
            grounding,
            alpha,
        })
    }

    /// The simulator.
    pub fn inner(&self) -> &E {
        &self.env
    }

    /// α.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
}

impl<E: JointEnvironment> Environment for Grounded<E> {
    type State = GroundedState<E::State>;

    fn info(&self) -> EnvInfo {
        let mut info = self.env.info();
        info.name = format!("{}+gat", info.name);
        info.constants
            .push(("gat_alpha".into(), self.alpha.to_string()));
        info
    }

    fn reset(&self, rng: &mut EnvRng) -> Self::State {
        let inner = self.env.reset(rng);
        let mut x = vec![0.0; self.env.joints()];
        self.env.positions(&inner, &mut x);
        let history = History::new(&x, self.grounding.history)
            .expect("a grounding has k ≥ 1 and J ≥ 1 (checked when fitted)");
        GroundedState {
            inner,
            agent: history.clone(),
            applied: history,
            last_applied: x,
        }
    }

    fn observe(&self, state: &Self::State, out: &mut Point) {
        self.env.observe(&state.inner, out);
    }

    fn step(&self, state: &mut Self::State, action: &Point, rng: &mut EnvRng) -> Transition {
        let Some(a) = action.as_vector() else {
            return self.env.step(&mut state.inner, action, rng);
        };
        let mut g = vec![0.0; a.len()];
        self.grounding
            .transform((&state.agent, &state.applied), a, self.alpha, &mut g);
        let applied = Point::Vector(g);
        let tr = self.env.step(&mut state.inner, &applied, rng);
        let Point::Vector(g) = applied else {
            unreachable!("built as a vector")
        };
        let mut x = vec![0.0; a.len()];
        self.env.positions(&state.inner, &mut x);
        state.agent.advance(a, &x);
        state.applied.advance(&g, &x);
        state.last_applied = g;
        tr
    }
}

impl<E: JointEnvironment> JointEnvironment for Grounded<E> {
    fn joints(&self) -> usize {
        self.env.joints()
    }

    fn positions(&self, state: &Self::State, out: &mut [f64]) {
        self.env.positions(&state.inner, out);
    }

    fn applied<'a>(&self, state: &'a Self::State, _action: &'a [f64]) -> &'a [f64] {
        &state.last_applied
    }
}

/// NOISE-ENVELOPE: the simulator with N(0, σ²) added to every command (Jakobi et al., 1995).
#[derive(Debug, Clone)]
pub struct NoiseEnvelope<E> {
    env: E,
    std: f64,
}

impl<E: JointEnvironment> NoiseEnvelope<E> {
    /// `env` with noise of standard deviation `std` on its actions.
    ///
    /// # Errors
    /// A usage error for σ < 0 or not finite.
    pub fn new(env: E, std: f64) -> Result<Self> {
        if !(std >= 0.0 && std.is_finite()) {
            return Err(Error::usage(format!(
                "noise σ = {std} must be ≥ 0 and finite"
            )));
        }
        Ok(NoiseEnvelope { env, std })
    }
}

impl<E: JointEnvironment> Environment for NoiseEnvelope<E> {
    type State = E::State;

    fn info(&self) -> EnvInfo {
        let mut info = self.env.info();
        info.name = format!("{}+noise", info.name);
        info.constants
            .push(("noise_std".into(), self.std.to_string()));
        info
    }

    fn reset(&self, rng: &mut EnvRng) -> Self::State {
        self.env.reset(rng)
    }

    fn observe(&self, state: &Self::State, out: &mut Point) {
        self.env.observe(state, out);
    }

    fn step(&self, state: &mut Self::State, action: &Point, rng: &mut EnvRng) -> Transition {
        let Some(a) = action.as_vector() else {
            return self.env.step(state, action, rng);
        };
        let mut noisy = vec![0.0; a.len()];
        fill_normal(rng, self.std, &mut noisy);
        noisy.iter_mut().zip(a).for_each(|(n, a)| *n += a);
        self.env.step(state, &Point::Vector(noisy), rng)
    }
}

impl<E: JointEnvironment> JointEnvironment for NoiseEnvelope<E> {
    fn joints(&self) -> usize {
        self.env.joints()
    }

    fn positions(&self, state: &Self::State, out: &mut [f64]) {
        self.env.positions(state, out);
    }
}

/// One episode of `policy` in `env` (at most `horizon` steps, on the stream of `episode` under
/// `seed`) as joint positions x_0 … x_T and the commands a_0 … a_{T−1} the joints received
/// ([`JointEnvironment::applied`]: the policy's, or g's in a grounded simulator), for
/// [`JointLog::push`] (Algorithm 5's rolloutN, one trajectory).
pub fn record<E: JointEnvironment>(
    env: &E,
    policy: &dyn Policy,
    horizon: usize,
    seed: u64,
    episode: u64,
) -> (Vec<f64>, Vec<f64>) {
    let j = env.joints();
    let info = env.info();
    let mut rng = episode_rng(seed, episode);
    let (mut obs, mut action) = (info.observation.point(), info.action.point());
    let mut state = env.reset(&mut rng);
    let mut x = vec![0.0; j];
    env.positions(&state, &mut x);
    let (mut positions, mut commands) = (x.clone(), Vec::new());
    for _ in 0..horizon {
        env.observe(&state, &mut obs);
        policy.sample(&obs, &mut rng, &mut action);
        let tr = env.step(&mut state, &action, &mut rng);
        commands.extend_from_slice(env.applied(&state, action.as_vector().unwrap_or(&[])));
        env.positions(&state, &mut x);
        positions.extend_from_slice(&x);
        if tr.terminal {
            break;
        }
    }
    (positions, commands)
}

/// `count` episodes of `policy` in `env`, episodes `first..first + count`, as a log.
///
/// # Errors
/// A usage error when an action is not J commands.
pub fn record_log<E: JointEnvironment>(
    env: &E,
    policy: &dyn Policy,
    horizon: usize,
    seed: u64,
    (first, count): (u64, u64),
) -> Result<JointLog> {
    use rayon::prelude::*;
    let episodes: Vec<(Vec<f64>, Vec<f64>)> = (first..first + count)
        .into_par_iter()
        .map(|e| record(env, policy, horizon, seed, e))
        .collect();
    let mut log = JointLog::new(env.joints());
    for (positions, commands) in &episodes {
        log.push(positions, commands)?;
    }
    Ok(log)
}
