//! The interface a simulator offers the diagnosis: its measured variables, its effect library,
//! and replays of measured episodes under a model with or without a candidate effect.
//!
//! # Replays
//! An episode is a start, T commands and the T measured values that followed them. Replaying
//! it gives T predictions of the same values:
//! - [`Mode::OneStep`]: before each command the simulator is put in the logged state (every
//!   measured variable set to its logged value; what is not measured, e.g. a motor's hidden
//!   velocity, carried on by the simulator's own replay) and one step is predicted.
//! - [`Mode::OpenLoop`]: the simulator starts in the logged start and runs the logged commands
//!   without ever looking at the measurements again.
//!
//! Residuals are measured − predicted.

use super::effect::Candidate;

/// How an episode is replayed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// One step from each logged state.
    OneStep,
    /// Open loop from the logged start.
    OpenLoop,
}

/// Values of V variables over T steps, step-major.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// V.
    pub variables: usize,
    /// T·V values: step t's variable v at `t·V + v`.
    pub values: Vec<f64>,
}

impl Trace {
    /// An empty trace of `variables` variables with room for `steps` steps.
    pub fn with_capacity(variables: usize, steps: usize) -> Trace {
        Trace {
            variables,
            values: Vec::with_capacity(variables * steps),
        }
    }

    /// T.
    pub fn steps(&self) -> usize {
        self.values.len().checked_div(self.variables).unwrap_or(0)
    }

    /// Step t's variable v.
    pub fn at(&self, t: usize, v: usize) -> f64 {
        self.values[t * self.variables + v]
    }

    /// Variable v over time.
    pub fn column(&self, v: usize) -> Vec<f64> {
        (0..self.steps()).map(|t| self.at(t, v)).collect()
    }
}

/// A simulator whose disagreement with measured data can be diagnosed.
pub trait Replay: Sync {
    /// One measured episode.
    type Episode: Sync;
    /// The simulator's model: what a candidate effect changes and what is written back.
    type Model: Clone + Send + Sync;

    /// The measured variables' names, in trace order.
    fn variables(&self) -> Vec<String>;

    /// Each variable's unit, in trace order: errors are summed only within a unit.
    fn units(&self) -> Vec<&'static str>;

    /// The effect library: every candidate effect at every site, its parameters' ranges, and
    /// their values in `model` (where the effect is off, or as `model` already has it).
    fn library(&self, model: &Self::Model) -> Vec<Candidate>;

    /// Noise effects: candidates whose one parameter is the standard deviation of noise on
    /// their variables, which changes no prediction and is named from the residuals' spread
    /// (a sensor's noise).
    fn noise_library(&self, _model: &Self::Model) -> Vec<Candidate> {
        Vec::new()
    }

    /// `model` with `candidate`'s parameters set to `params`.
    fn apply(&self, model: &Self::Model, candidate: &Candidate, params: &[f64]) -> Self::Model;

    /// The measured values of `episode`, T steps.
    fn measured(&self, episode: &Self::Episode) -> Trace;

    /// `episode` replayed under `model`: T predictions of the measured values.
    fn replay(&self, model: &Self::Model, episode: &Self::Episode, mode: Mode) -> Trace;

    /// [`Replay::replay`] where only `variables` need be right (the others may be anything):
    /// a simulator whose variables replay independently overrides it to skip the rest.
    fn replay_some(
        &self,
        model: &Self::Model,
        episode: &Self::Episode,
        mode: Mode,
        _variables: &[usize],
    ) -> Trace {
        self.replay(model, episode, mode)
    }

    /// The command that drives variable `v` at each of the T steps, where there is one (a
    /// joint's target): the localisation's lag analysis correlates residuals with its changes.
    fn drive(&self, _episode: &Self::Episode, _v: usize) -> Option<Vec<f64>> {
        None
    }

    /// Conditions the simulator knows of at each of the T steps for variable `v`, beyond the
    /// generic ones the localisation derives from the trace (a leg joint's stance and swing):
    /// each a name and whether it holds at each step.
    fn phases(&self, _episode: &Self::Episode, _v: usize) -> Vec<(String, Vec<bool>)> {
        Vec::new()
    }

    /// The episode's return computed from a trace of its measured values (the logged one, or a
    /// replay's), where the task's reward is a function of them: v(π, real) − v(π, sim) of the
    /// logged commands is then the mean of this over measured minus open-loop traces.
    fn value(&self, _episode: &Self::Episode, _trace: &Trace) -> Option<f64> {
        None
    }

    /// What [`Replay::value`] measures, for the report (e.g. "walk velocity (m/s)").
    fn value_name(&self) -> String {
        "value".into()
    }
}

/// Residuals (measured − predicted) of `episodes` replayed under `model`, one trace each.
pub fn residuals<R: Replay>(
    sim: &R,
    model: &R::Model,
    episodes: &[R::Episode],
    mode: Mode,
) -> Vec<Trace> {
    let all: Vec<usize> = (0..sim.variables().len()).collect();
    residuals_of(sim, model, episodes, mode, &all)
}

/// [`residuals`] where only those of `variables` need be right.
pub fn residuals_of<R: Replay>(
    sim: &R,
    model: &R::Model,
    episodes: &[R::Episode],
    mode: Mode,
    variables: &[usize],
) -> Vec<Trace> {
    use rayon::prelude::*;
    episodes
        .par_iter()
        .map(|e| {
            difference(
                &sim.measured(e),
                &sim.replay_some(model, e, mode, variables),
            )
        })
        .collect()
}

/// measured − predicted, value by value.
pub fn difference(measured: &Trace, predicted: &Trace) -> Trace {
    Trace {
        variables: measured.variables,
        values: measured
            .values
            .iter()
            .zip(&predicted.values)
            .map(|(m, p)| m - p)
            .collect(),
    }
}

/// Σ r² and the count of residuals of `variables` over `traces`.
pub fn sum_of_squares(traces: &[Trace], variables: &[usize]) -> (f64, usize) {
    let mut rss = 0.0;
    let mut n = 0;
    for r in traces {
        for t in 0..r.steps() {
            for &v in variables {
                rss += r.at(t, v).powi(2);
                n += 1;
            }
        }
    }
    (rss, n)
}

/// The root mean square of the residuals of `variables` over `traces` (0 without any).
pub fn rms(traces: &[Trace], variables: &[usize]) -> f64 {
    let (rss, n) = sum_of_squares(traces, variables);
    if n == 0 { 0.0 } else { (rss / n as f64).sqrt() }
}

/// The white-noise part's standard deviation in residuals of `variables`, from their first
/// differences: a smooth model error barely changes from one step to the next, white
/// measurement noise of variance σ² gives differences of variance 2σ², so
/// σ̂² = Σ (r_t − r_{t−1})² / (2·count).
pub fn noise_std(traces: &[Trace], variables: &[usize]) -> f64 {
    let mut s = 0.0;
    let mut n = 0usize;
    for r in traces {
        for t in 1..r.steps() {
            for &v in variables {
                s += (r.at(t, v) - r.at(t - 1, v)).powi(2);
                n += 1;
            }
        }
    }
    if n == 0 {
        0.0
    } else {
        (s / (2.0 * n as f64)).sqrt()
    }
}

/// The lag-1 autocorrelation Σ r_t·r_{t−1} / Σ r_t² of the residuals of `variables` over
/// `traces` (0 without any): near 0 for white noise, near 1 for a slow, systematic error.
pub fn autocorrelation(traces: &[Trace], variables: &[usize]) -> f64 {
    let (mut lagged, mut total) = (0.0, 0.0);
    for r in traces {
        for t in 0..r.steps() {
            for &v in variables {
                total += r.at(t, v).powi(2);
                if t > 0 {
                    lagged += r.at(t, v) * r.at(t - 1, v);
                }
            }
        }
    }
    if total > 0.0 { lagged / total } else { 0.0 }
}

/// The kurtosis m₄/m₂² of the residuals of `variables` over `traces` about zero (3 for
/// Gaussian noise; 0 without any).
pub fn kurtosis(traces: &[Trace], variables: &[usize]) -> f64 {
    let (mut m2, mut m4, mut n) = (0.0, 0.0, 0usize);
    for r in traces {
        for t in 0..r.steps() {
            for &v in variables {
                let x2 = r.at(t, v).powi(2);
                m2 += x2;
                m4 += x2 * x2;
                n += 1;
            }
        }
    }
    if m2 > 0.0 {
        n as f64 * m4 / (m2 * m2)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sums_rms_and_noise_are_hand_computed() {
        let r = vec![Trace {
            variables: 2,
            values: vec![1.0, 0.0, -1.0, 0.0, 1.0, 3.0],
        }];
        assert_eq!(sum_of_squares(&r, &[0]), (3.0, 3));
        assert_eq!(sum_of_squares(&r, &[0, 1]), (12.0, 6));
        assert!((rms(&r, &[1]) - 3.0f64.sqrt()).abs() < 1e-12);
        // Differences of variable 0: −2, 2 → Σ = 8 over 2 → σ̂² = 8/4 = 2.
        assert!((noise_std(&r, &[0]) - 2.0f64.sqrt()).abs() < 1e-12);
        assert_eq!(r[0].column(1), vec![0.0, 0.0, 3.0]);
        // Variable 0 alternates 1, −1, 1: (−1·1 + 1·(−1)) / 3.
        assert!((autocorrelation(&r, &[0]) + 2.0 / 3.0).abs() < 1e-12);
        let slow = vec![Trace {
            variables: 1,
            values: vec![1.0, 1.0, 1.0, 1.0],
        }];
        // 3 lagged products of 1 over Σ r² = 4.
        assert!((autocorrelation(&slow, &[0]) - 0.75).abs() < 1e-12);
        // Variable 1 (0, 0, 3): 3 · 81 / 9² = 3; a constant has kurtosis 1.
        assert!((kurtosis(&r, &[1]) - 3.0).abs() < 1e-12);
        assert!((kurtosis(&slow, &[0]) - 1.0).abs() < 1e-12);
        assert_eq!(Trace::default().steps(), 0);
    }
}
