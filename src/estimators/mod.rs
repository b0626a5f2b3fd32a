//! Estimators of v(π_e) (Section 2.2.3), one per file, each a mergeable state with
//! `update`, `merge` and `finish`.
//!
//! Conventions every estimator holds:
//! - ρ_t^i = Π_{j≤t} π_e(A_j|S_j)/π_b(A_j|S_j), from [`crate::weights`], kept in log scale
//!   by the normalised estimators.
//! - An episode that ends at step T < L is absorbing: its weight stays ρ_T and its rewards are
//!   0 afterwards, so the per-step normalisers of PDWIS and WDR sum over all m episodes.
//! - Discount γ^t from t = 0.
//! - `finish` returns `None` when the estimate is undefined (no episodes, or every weight 0).

pub mod accumulate;
pub mod dr;
pub mod is;
pub mod mb;
pub mod on_policy_mc;
pub mod pdis;
pub mod pdwis;
pub mod wdr;
pub mod wis;

use std::fmt;
use std::str::FromStr;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::io::Episodes;
use crate::models::ModelValues;
use crate::weights::StepWeights;

/// The estimators of `ripe estimate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    /// Trajectory-wise importance sampling (the dissertation's IS / OIS).
    Is,
    /// Weighted importance sampling.
    Wis,
    /// Per-decision importance sampling.
    Pdis,
    /// Per-decision weighted importance sampling.
    Pdwis,
    /// Doubly robust.
    Dr,
    /// Weighted doubly robust.
    Wdr,
    /// Model-based: v̂(S_0, 0) under the tabular model.
    Mb,
    /// On-policy Monte Carlo: the average return, unweighted.
    OnPolicyMc,
}

impl EstimatorKind {
    /// Every estimator, in report order.
    pub const ALL: [EstimatorKind; 8] = [
        EstimatorKind::Is,
        EstimatorKind::Wis,
        EstimatorKind::Pdis,
        EstimatorKind::Pdwis,
        EstimatorKind::Dr,
        EstimatorKind::Wdr,
        EstimatorKind::Mb,
        EstimatorKind::OnPolicyMc,
    ];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            EstimatorKind::Is => "is",
            EstimatorKind::Wis => "wis",
            EstimatorKind::Pdis => "pdis",
            EstimatorKind::Pdwis => "pdwis",
            EstimatorKind::Dr => "dr",
            EstimatorKind::Wdr => "wdr",
            EstimatorKind::Mb => "mb",
            EstimatorKind::OnPolicyMc => "on_policy_mc",
        }
    }

    /// True for DR, WDR and MB, which need the tabular model and a policy file.
    pub fn needs_model(self) -> bool {
        matches!(
            self,
            EstimatorKind::Dr | EstimatorKind::Wdr | EstimatorKind::Mb
        )
    }

    /// True for every estimator that weights by π_e / π_b.
    pub fn needs_weights(self) -> bool {
        !matches!(self, EstimatorKind::Mb | EstimatorKind::OnPolicyMc)
    }

    /// Parses `all` or a comma-separated list such as `is,wis,dr`.
    ///
    /// # Errors
    /// A usage error for an unknown name or an empty list.
    pub fn parse_list(list: &str) -> Result<Vec<EstimatorKind>> {
        if list.trim() == "all" {
            return Ok(EstimatorKind::ALL.to_vec());
        }
        let mut out: Vec<EstimatorKind> = parse_comma_list(list, "--estimators")?;
        out.sort();
        out.dedup();
        Ok(out)
    }
}

impl fmt::Display for EstimatorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for EstimatorKind {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        let s = s.to_ascii_lowercase().replace('-', "_");
        let alias = match s.as_str() {
            "ois" => "is",
            "mc" => "on_policy_mc",
            other => other,
        };
        EstimatorKind::ALL
            .into_iter()
            .find(|k| k.name() == alias)
            .ok_or_else(|| {
                let names: Vec<_> = EstimatorKind::ALL.iter().map(|k| k.name()).collect();
                Error::usage(format!(
                    "unknown estimator {s:?}: expected all or a list of {}",
                    names.join(", ")
                ))
            })
    }
}

/// The items of a comma-separated `list` given to `flag`, each parsed; blanks are skipped.
///
/// # Errors
/// The first item's parse error, or a usage error for an empty list.
pub fn parse_comma_list<T: std::str::FromStr<Err = Error>>(
    list: &str,
    flag: &str,
) -> Result<Vec<T>> {
    let out: Vec<T> = list
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(str::parse)
        .collect::<Result<_>>()?;
    if out.is_empty() {
        return Err(Error::usage(format!("{flag} is empty")));
    }
    Ok(out)
}

/// A point estimate with, for the estimators that are means of independent per-episode
/// terms (IS, PDIS, DR, MC), its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// The estimate of v(π_e).
    pub value: f64,
    /// sqrt(s² / m) of the per-episode terms, when the estimate is such a mean.
    pub std_error: Option<f64>,
}

/// The model's contribution per step and per episode: the control-variate terms of DR/WDR.
///
/// # Formula
/// δ_t = R_t − q̂(S_t, A_t, t) + γ v̂(S_{t+1}, t+1), with v̂(S_{t+1}, ·) = 0 after an episode's
/// last step (Section 2.2.3.3); `v0[i]` = v̂(S_0^i, 0).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelTerms {
    /// δ_t per step.
    pub delta: Vec<f64>,
    /// v̂(S_0, 0) per episode.
    pub v0: Vec<f64>,
}

impl ModelTerms {
    /// δ and v̂(S_0) for `episodes`, whose states and actions are in the model's range.
    pub fn compute(
        episodes: &Episodes<'_>,
        states: &[i64],
        actions: &[i64],
        values: &ModelValues,
        gamma: f64,
    ) -> Self {
        let mut delta = vec![0.0; states.len()];
        let mut v0 = Vec::with_capacity(episodes.count());
        let rewards = episodes.steps.reward;
        for r in episodes.ranges() {
            v0.push(values.v(states[r.start] as usize, 0));
            for i in r.clone() {
                let t = i - r.start;
                let (s, a) = (states[i] as usize, actions[i] as usize);
                let next = if i + 1 < r.end {
                    values.v(states[i + 1] as usize, t + 1)
                } else {
                    0.0
                };
                delta[i] = rewards[i] - values.q(s, a, t) + gamma * next;
            }
        }
        ModelTerms { delta, v0 }
    }
}

/// What an estimator's `update` sees: complete episodes with their weights and, for the
/// model-based estimators, the model terms.
#[derive(Debug, Clone, Copy)]
pub struct Batch<'a> {
    /// The episodes.
    pub episodes: &'a Episodes<'a>,
    /// Their weights (absent when no estimator needs them).
    pub weights: Option<&'a StepWeights>,
    /// The model terms (absent without a model).
    pub model: Option<&'a ModelTerms>,
    /// γ.
    pub gamma: f64,
}

impl<'a> Batch<'a> {
    pub(crate) fn weights(&self) -> &'a StepWeights {
        self.weights
            .expect("weights are computed whenever a weighted estimator runs")
    }

    pub(crate) fn model(&self) -> &'a ModelTerms {
        self.model
            .expect("model terms are computed whenever a model estimator runs")
    }
}

/// Σ_t γ^t x_t.
#[inline]
pub fn discounted_sum(x: &[f64], gamma: f64) -> f64 {
    let mut d = 1.0;
    let mut acc = 0.0;
    for &v in x {
        acc += d * v;
        d *= gamma;
    }
    acc
}

/// Σ_t w_t γ^t x_t.
#[inline]
pub fn discounted_weighted_sum(x: &[f64], w: &[f64], gamma: f64) -> f64 {
    let mut d = 1.0;
    let mut acc = 0.0;
    for (&v, &wt) in x.iter().zip(w) {
        acc += wt * d * v;
        d *= gamma;
    }
    acc
}

/// γ^t x_t for t = 0, 1, ….
pub fn discounted(x: &[f64], gamma: f64) -> impl Iterator<Item = f64> + '_ {
    x.iter().scan(1.0, move |d, &v| {
        let out = *d * v;
        *d *= gamma;
        Some(out)
    })
}

/// The running state of one estimator, so a set of them can be updated, merged and finished
/// together.
#[derive(Debug, Clone, PartialEq)]
pub enum EstimatorState {
    /// IS.
    Is(is::Is),
    /// WIS.
    Wis(wis::Wis),
    /// PDIS.
    Pdis(pdis::Pdis),
    /// PDWIS.
    Pdwis(pdwis::Pdwis),
    /// DR.
    Dr(dr::Dr),
    /// WDR.
    Wdr(wdr::Wdr),
    /// MB.
    Mb(mb::Mb),
    /// On-policy MC.
    OnPolicyMc(on_policy_mc::OnPolicyMc),
}

impl EstimatorState {
    /// A fresh state for `kind`.
    pub fn new(kind: EstimatorKind) -> Self {
        match kind {
            EstimatorKind::Is => EstimatorState::Is(Default::default()),
            EstimatorKind::Wis => EstimatorState::Wis(Default::default()),
            EstimatorKind::Pdis => EstimatorState::Pdis(Default::default()),
            EstimatorKind::Pdwis => EstimatorState::Pdwis(Default::default()),
            EstimatorKind::Dr => EstimatorState::Dr(Default::default()),
            EstimatorKind::Wdr => EstimatorState::Wdr(Default::default()),
            EstimatorKind::Mb => EstimatorState::Mb(Default::default()),
            EstimatorKind::OnPolicyMc => EstimatorState::OnPolicyMc(Default::default()),
        }
    }

    /// Which estimator this is.
    pub fn kind(&self) -> EstimatorKind {
        match self {
            EstimatorState::Is(_) => EstimatorKind::Is,
            EstimatorState::Wis(_) => EstimatorKind::Wis,
            EstimatorState::Pdis(_) => EstimatorKind::Pdis,
            EstimatorState::Pdwis(_) => EstimatorKind::Pdwis,
            EstimatorState::Dr(_) => EstimatorKind::Dr,
            EstimatorState::Wdr(_) => EstimatorKind::Wdr,
            EstimatorState::Mb(_) => EstimatorKind::Mb,
            EstimatorState::OnPolicyMc(_) => EstimatorKind::OnPolicyMc,
        }
    }

    /// Folds `batch` in.
    pub fn update(&mut self, batch: &Batch<'_>) {
        match self {
            EstimatorState::Is(s) => s.update(batch),
            EstimatorState::Wis(s) => s.update(batch),
            EstimatorState::Pdis(s) => s.update(batch),
            EstimatorState::Pdwis(s) => s.update(batch),
            EstimatorState::Dr(s) => s.update(batch),
            EstimatorState::Wdr(s) => s.update(batch),
            EstimatorState::Mb(s) => s.update(batch),
            EstimatorState::OnPolicyMc(s) => s.update(batch),
        }
    }

    /// Folds in `other`, a state of the same kind over later rows.
    ///
    /// # Errors
    /// An internal error for states of different kinds.
    pub fn merge(&mut self, other: &EstimatorState) -> Result<()> {
        match (self, other) {
            (EstimatorState::Is(a), EstimatorState::Is(b)) => a.merge(b),
            (EstimatorState::Wis(a), EstimatorState::Wis(b)) => a.merge(b),
            (EstimatorState::Pdis(a), EstimatorState::Pdis(b)) => a.merge(b),
            (EstimatorState::Pdwis(a), EstimatorState::Pdwis(b)) => a.merge(b),
            (EstimatorState::Dr(a), EstimatorState::Dr(b)) => a.merge(b),
            (EstimatorState::Wdr(a), EstimatorState::Wdr(b)) => a.merge(b),
            (EstimatorState::Mb(a), EstimatorState::Mb(b)) => a.merge(b),
            (EstimatorState::OnPolicyMc(a), EstimatorState::OnPolicyMc(b)) => a.merge(b),
            (a, b) => {
                return Err(Error::Internal(format!(
                    "cannot merge a {} state into a {} state",
                    b.kind(),
                    a.kind()
                )));
            }
        }
        Ok(())
    }

    /// The estimate, or `None` when undefined.
    pub fn finish(&self) -> Option<Estimate> {
        match self {
            EstimatorState::Is(s) => s.finish(),
            EstimatorState::Wis(s) => s.finish(),
            EstimatorState::Pdis(s) => s.finish(),
            EstimatorState::Pdwis(s) => s.finish(),
            EstimatorState::Dr(s) => s.finish(),
            EstimatorState::Wdr(s) => s.finish(),
            EstimatorState::Mb(s) => s.finish(),
            EstimatorState::OnPolicyMc(s) => s.finish(),
        }
    }
}

#[cfg(test)]
pub(crate) mod testing {
    //! Builds [`Batch`]es from literal episodes for the hand-computed tests.

    use super::*;
    use crate::io::{Steps, StepsView};

    /// Owned episodes with weights from literal (reward, π_e, π_b) steps.
    pub struct Fixture {
        pub steps: Steps,
        pub offsets: Vec<usize>,
        pub weights: StepWeights,
        pub model: Option<ModelTerms>,
    }

    impl Fixture {
        /// `episodes[i]` = [(reward, eval_prob, behavior_prob), …].
        pub fn new(episodes: &[&[(f64, f64, f64)]]) -> Self {
            let mut steps = Steps::default();
            let mut offsets = vec![0];
            for (e, ep) in episodes.iter().enumerate() {
                for (t, &(r, _, _)) in ep.iter().enumerate() {
                    steps.episode.push(e as i64);
                    steps.step.push(t as i64);
                    steps.reward.push(r);
                }
                offsets.push(steps.len());
            }
            let eval: Vec<f64> = episodes
                .iter()
                .flat_map(|e| e.iter().map(|s| s.1))
                .collect();
            let behavior: Vec<f64> = episodes
                .iter()
                .flat_map(|e| e.iter().map(|s| s.2))
                .collect();
            let weights = StepWeights::from_probs(eval.clone(), &behavior, &offsets);
            steps.behavior_prob = Some(behavior);
            steps.eval_prob = Some(eval);
            Fixture {
                steps,
                offsets,
                weights,
                model: None,
            }
        }

        /// Sets the model terms δ (per step) and v̂(S_0) (per episode) directly.
        pub fn with_model(mut self, delta: Vec<f64>, v0: Vec<f64>) -> Self {
            self.model = Some(ModelTerms { delta, v0 });
            self
        }

        /// Runs `kind` over the fixture in one update, and again split episode by episode
        /// with merges, checks both agree, and returns the estimate.
        pub fn run(&self, kind: EstimatorKind, gamma: f64) -> Option<Estimate> {
            let whole = Episodes {
                steps: self.steps.as_view(),
                offsets: self.offsets.clone(),
            };
            let mut state = EstimatorState::new(kind);
            state.update(&Batch {
                episodes: &whole,
                weights: Some(&self.weights),
                model: self.model.as_ref(),
                gamma,
            });
            let mut merged = EstimatorState::new(kind);
            for w in self.offsets.windows(2) {
                let view: StepsView<'_> = self.steps.view(w[0]..w[1]);
                let one = Episodes {
                    steps: view,
                    offsets: vec![0, w[1] - w[0]],
                };
                let weights = StepWeights {
                    eval_prob: self.weights.eval_prob[w[0]..w[1]].to_vec(),
                    ratio: self.weights.ratio[w[0]..w[1]].to_vec(),
                    rho: self.weights.rho[w[0]..w[1]].to_vec(),
                    log_rho: self
                        .weights
                        .log_rho
                        .as_ref()
                        .map(|l| l[w[0]..w[1]].to_vec()),
                };
                let model = self.model.as_ref().map(|m| ModelTerms {
                    delta: m.delta[w[0]..w[1]].to_vec(),
                    v0: vec![m.v0[self.offsets.iter().position(|&o| o == w[0]).unwrap_or(0)]],
                });
                let mut part = EstimatorState::new(kind);
                part.update(&Batch {
                    episodes: &one,
                    weights: Some(&weights),
                    model: model.as_ref(),
                    gamma,
                });
                merged.merge(&part).unwrap();
            }
            let (a, b) = (state.finish(), merged.finish());
            match (a, b) {
                (Some(a), Some(b)) => assert!(
                    (a.value - b.value).abs() <= 1e-12 * a.value.abs().max(1.0),
                    "{kind}: one pass {a:?}, merged {b:?}"
                ),
                (a, b) => assert_eq!(a.is_some(), b.is_some(), "{kind}: {a:?} vs {b:?}"),
            }
            a
        }
    }
}
