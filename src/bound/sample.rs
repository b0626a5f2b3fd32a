//! Per-episode statistics, computed once from the log, from which any resample's estimate
//! follows without touching the log again (the bootstrap datasets of Algorithm 6, line 2).
//!
//! # Formula
//! A resample is a list of n episode indices j_1..j_n (repeats allowed). With ρ_t^i the
//! per-decision weights and g_i = Σ_t γ^t R_t^i (Section 2.2.3):
//! - IS, PDIS, DR are means of per-episode terms X_i: ρ_{L−1}^i g_i, Σ_t ρ_t^i γ^t R_t^i and
//!   v̂(S_0^i) + Σ_t ρ_t^i γ^t δ_t^i; a resample's estimate is (1/n) Σ_k X_{j_k}.
//! - WIS is Σ_k w_{j_k} g_{j_k} / Σ_k w_{j_k}, w_i = ρ_{L−1}^i / max_j ρ_{L−1}^j (a common
//!   scale, which leaves every ratio unchanged).
//! - PDWIS and WDR keep every step's ρ_t and x_t (γ^t R_t, or γ^t δ_t plus v̂(S_0)), and
//!   recompute the per-step normalisers Σ_k ρ_t^{j_k} on every resample, through the same
//!   accumulator as the estimators ([`PerDecisionWeighted`]).
//! - MB keeps every episode's states, actions and rewards: a resample rebuilds the tabular
//!   model from its episodes (each counted as often as it was drawn) and solves it for
//!   v̂(π_e, M̂) by dynamic programming — MB-BOOTSTRAP, Algorithm 7.

use super::matrix::StepMatrix;
use crate::estimate::BatchVisitor;
use crate::estimators::accumulate::PerDecisionWeighted;
use crate::estimators::{
    Batch, EstimatorKind, discounted, discounted_sum, discounted_weighted_sum,
};
use crate::models::{LastStep, TabularCounts};
use crate::policy::TabularPolicy;

use super::regression::{RegressionEpisodes, RegressionSetup};

/// The per-episode statistics of one estimator.
#[derive(Debug, Clone, PartialEq)]
pub enum Statistic {
    /// IS, PDIS, DR: the estimate is the mean of these terms.
    Mean(Vec<f64>),
    /// WIS: w_i and g_i per episode.
    Ratio {
        /// The full-trajectory weight: ln ρ_{L−1}^i while collecting, rescaled to
        /// ρ_{L−1}^i / max_j ρ_{L−1}^j once the sample is complete.
        w: Vec<f64>,
        /// The discounted return.
        g: Vec<f64>,
    },
    /// PDWIS and WDR: per-step weights and terms.
    PerDecision(PerDecisionTerms),
    /// MB: the episodes themselves, for a model per resample (Algorithm 7).
    Model(ModelEpisodes),
    /// MB with a regression model: per-episode sums, for a model per resample (Algorithm 7).
    Regression(RegressionEpisodes),
}

/// What MB-BOOTSTRAP needs beside the episodes: π_e as a table, L if known, and whether the
/// log flags terminal steps (how a last step ends, as the model pass of `ripe estimate`).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSetup {
    /// π_e.
    pub policy: TabularPolicy,
    /// L, from the options or the log's metadata; else the longest episode.
    pub horizon: Option<usize>,
    /// Whether every file has a `terminal` column.
    pub has_terminal: bool,
}

/// The episodes of MB-BOOTSTRAP, episode i at `offsets[i]..offsets[i + 1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelEpisodes {
    setup: ModelSetup,
    offsets: Vec<usize>,
    states: Vec<i64>,
    actions: Vec<i64>,
    rewards: Vec<f64>,
    last: Vec<LastStep>,
    gamma: f64,
    longest: usize,
}

impl ModelEpisodes {
    fn new(setup: ModelSetup) -> Self {
        ModelEpisodes {
            setup,
            offsets: vec![0],
            states: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            last: Vec::new(),
            gamma: 1.0,
            longest: 0,
        }
    }

    /// v̂(π_e, M̂) of the model built from episode i counted `times[i]` times.
    fn value(&self, times: impl Iterator<Item = (usize, u64)>) -> Option<f64> {
        let policy = &self.setup.policy;
        let mut counts = TabularCounts::new(policy.num_states(), policy.num_actions());
        for (i, k) in times.filter(|&(_, k)| k > 0) {
            let r = self.offsets[i]..self.offsets[i + 1];
            counts.add_episode_times(
                &self.states[r.clone()],
                &self.actions[r.clone()],
                &self.rewards[r],
                self.last[i],
                k,
            );
        }
        let horizon = self.setup.horizon.unwrap_or(self.longest);
        counts.solve(policy, self.gamma, horizon).initial_value()
    }
}

/// The per-step data of PDWIS and WDR, episode i at steps `offsets[i]..offsets[i + 1]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PerDecisionTerms {
    /// Where each episode starts, and the end.
    pub offsets: Vec<usize>,
    /// ρ_t.
    pub rho: Vec<f64>,
    /// ln ρ_t, kept once any batch's weights left f64's safe range.
    pub log_rho: Option<Vec<f64>>,
    /// γ^t R_t (PDWIS) or γ^t δ_t (WDR).
    pub x: Vec<f64>,
    /// v̂(S_0^i) per episode (WDR).
    pub base: Option<Vec<f64>>,
}

impl Statistic {
    fn empty(
        kind: EstimatorKind,
        model: Option<&ModelSetup>,
        regression: Option<&RegressionSetup>,
    ) -> Self {
        match kind {
            EstimatorKind::Mb if regression.is_some() => Statistic::Regression(
                RegressionEpisodes::new(regression.cloned().expect("checked")),
            ),
            EstimatorKind::Mb => Statistic::Model(ModelEpisodes::new(
                model
                    .cloned()
                    .expect("MB-BOOTSTRAP runs only with π_e as a table"),
            )),
            EstimatorKind::Wis => Statistic::Ratio {
                w: Vec::new(),
                g: Vec::new(),
            },
            EstimatorKind::Pdwis | EstimatorKind::Wdr => Statistic::PerDecision(PerDecisionTerms {
                offsets: vec![0],
                base: (kind == EstimatorKind::Wdr).then(Vec::new),
                ..PerDecisionTerms::default()
            }),
            _ => Statistic::Mean(Vec::new()),
        }
    }

    /// Number of episodes.
    pub fn len(&self) -> usize {
        match self {
            Statistic::Mean(x) => x.len(),
            Statistic::Ratio { g, .. } => g.len(),
            Statistic::PerDecision(p) => p.offsets.len() - 1,
            Statistic::Model(e) => e.offsets.len() - 1,
            Statistic::Regression(e) => e.len(),
        }
    }

    /// True with no episodes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Appends `batch`'s episodes for estimator `kind`.
    fn add(&mut self, kind: EstimatorKind, batch: &Batch<'_>) {
        let rewards = batch.episodes.steps.reward;
        let gamma = batch.gamma;
        let ranges = batch.episodes.ranges();
        match self {
            Statistic::Mean(terms) => {
                let w = batch.weights();
                for (i, r) in ranges.enumerate() {
                    terms.push(match kind {
                        EstimatorKind::Is => w.rho[r.end - 1] * discounted_sum(&rewards[r], gamma),
                        EstimatorKind::Pdis => {
                            discounted_weighted_sum(&rewards[r.clone()], &w.rho[r], gamma)
                        }
                        _ => {
                            let m = batch.model();
                            m.v0[i] + discounted_weighted_sum(&m.delta[r.clone()], &w.rho[r], gamma)
                        }
                    });
                }
            }
            Statistic::Ratio { w: log_w, g } => {
                let w = batch.weights();
                for r in ranges {
                    log_w.push(w.log_rho_at(r.end - 1));
                    g.push(discounted_sum(&rewards[r], gamma));
                }
            }
            Statistic::Model(e) => {
                let steps = batch.episodes.steps;
                let (Some(states), Some(actions)) = (
                    steps.state.and_then(|v| v.as_discrete()),
                    steps.action.and_then(|v| v.as_discrete()),
                ) else {
                    unreachable!("the model pass decoded integer states and actions");
                };
                e.gamma = gamma;
                for (i, r) in ranges.enumerate() {
                    e.longest = e.longest.max(r.len());
                    e.last.push(LastStep::of(
                        e.setup.has_terminal,
                        batch.episodes.ends_terminal(i),
                        r.len(),
                        e.setup.horizon,
                    ));
                    e.states.extend_from_slice(&states[r.clone()]);
                    e.actions.extend_from_slice(&actions[r.clone()]);
                    e.rewards.extend_from_slice(&rewards[r]);
                    e.offsets.push(e.states.len());
                }
            }
            Statistic::Regression(e) => e.add(batch),
            Statistic::PerDecision(p) => {
                let w = batch.weights();
                let start = p.rho.len();
                let steps = batch.episodes.steps.len();
                p.rho.extend_from_slice(&w.rho);
                match (&mut p.log_rho, &w.log_rho) {
                    (Some(l), Some(b)) => l.extend_from_slice(b),
                    (Some(l), None) => l.extend(w.rho.iter().map(|r| r.ln())),
                    (None, Some(b)) => {
                        let mut l: Vec<f64> = p.rho[..start].iter().map(|r| r.ln()).collect();
                        l.extend_from_slice(b);
                        p.log_rho = Some(l);
                    }
                    (None, None) => {}
                }
                let source: &[f64] = match &p.base {
                    Some(_) => &batch.model().delta,
                    None => rewards,
                };
                for (i, r) in ranges.enumerate() {
                    p.x.extend(discounted(&source[r.clone()], gamma));
                    p.offsets.push(start + r.end);
                    if let Some(base) = &mut p.base {
                        base.push(batch.model().v0[i]);
                    }
                }
                debug_assert_eq!(p.rho.len(), start + steps);
            }
        }
    }

    /// Appends `other`'s episodes, which come after these.
    fn append(&mut self, other: Statistic) {
        match (self, other) {
            (Statistic::Mean(a), Statistic::Mean(b)) => a.extend(b),
            (Statistic::Ratio { w, g }, Statistic::Ratio { w: w2, g: g2 }) => {
                w.extend(w2);
                g.extend(g2);
            }
            (Statistic::PerDecision(a), Statistic::PerDecision(b)) => {
                let shift = a.rho.len();
                match (&mut a.log_rho, b.log_rho) {
                    (Some(l), Some(b2)) => l.extend(b2),
                    (Some(l), None) => l.extend(b.rho.iter().map(|r| r.ln())),
                    (None, Some(b2)) => {
                        let mut l: Vec<f64> = a.rho.iter().map(|r| r.ln()).collect();
                        l.extend(b2);
                        a.log_rho = Some(l);
                    }
                    (None, None) => {}
                }
                a.rho.extend(b.rho);
                a.x.extend(b.x);
                a.offsets.extend(b.offsets[1..].iter().map(|o| o + shift));
                if let (Some(x), Some(y)) = (&mut a.base, b.base) {
                    x.extend(y);
                }
            }
            (Statistic::Model(a), Statistic::Model(b)) => {
                let shift = a.states.len();
                a.offsets.extend(b.offsets[1..].iter().map(|o| o + shift));
                a.states.extend(b.states);
                a.actions.extend(b.actions);
                a.rewards.extend(b.rewards);
                a.last.extend(b.last);
                a.longest = a.longest.max(b.longest);
                a.gamma = b.gamma;
            }
            (Statistic::Regression(a), Statistic::Regression(b)) => a.append(b),
            // Both sides come from the same `Statistic::empty`.
            _ => unreachable!("statistics of different estimators"),
        }
    }

    /// The ready-to-resample form: WIS weights rescaled to max 1.
    fn finish(self) -> Statistic {
        match self {
            Statistic::Ratio { w: log_w, g } => {
                let shift = finite_max(&log_w);
                Statistic::Ratio {
                    w: log_w.iter().map(|l| (l - shift).exp()).collect(),
                    g,
                }
            }
            other => other,
        }
    }

    /// The matrix form of PDWIS and WDR ([`super::matrix`]), where it fits in memory.
    pub fn step_matrix(&self) -> Option<StepMatrix> {
        match self {
            Statistic::PerDecision(p) => StepMatrix::new(p),
            _ => None,
        }
    }

    /// The estimate of bootstrap resample `k`, whose draws are `draws`: [`Self::evaluate`],
    /// but a regression model's value also resamples its rollouts' returns, so each
    /// replicate carries Monte Carlo noise as the estimate does ([`super::regression`]).
    pub fn replicate(&self, draws: &[u32], k: u64) -> Option<f64> {
        match self {
            Statistic::Regression(e) => e.evaluate(draws, Some(k)),
            other => other.evaluate(draws),
        }
    }

    /// The estimate on the draws `draws` (episode indices), or `None` when undefined (every
    /// weight of the draws zero).
    pub fn evaluate(&self, draws: &[u32]) -> Option<f64> {
        let n = draws.len() as f64;
        match self {
            Statistic::Mean(_) | Statistic::Ratio { .. } => self.sums().and_then(|mut sums| {
                sums.add(draws);
                sums.finish()
            }),
            Statistic::Model(e) => {
                let mut times = vec![0u64; e.offsets.len() - 1];
                for &j in draws {
                    times[j as usize] += 1;
                }
                e.value(times.into_iter().enumerate())
            }
            Statistic::Regression(e) => e.evaluate(draws, None),
            Statistic::PerDecision(p) => {
                let mut acc = PerDecisionWeighted::default();
                for &j in draws {
                    let r = p.offsets[j as usize]..p.offsets[j as usize + 1];
                    let log_rho = p.log_rho.as_ref().map(|l| &l[r.clone()]);
                    acc.add_episode(&p.rho[r.clone()], log_rho, p.x[r].iter().copied());
                }
                let base = match &p.base {
                    Some(v0) => draws.iter().map(|&j| v0[j as usize]).sum::<f64>() / n,
                    None => 0.0,
                };
                Some(acc.finish()? + base)
            }
        }
    }

    /// The running sums of IS, PDIS, DR (a mean) and WIS (a ratio), which take a resample's
    /// draws a block at a time as they are drawn; `None` for the other statistics.
    pub fn sums(&self) -> Option<DrawSums<'_>> {
        let of = match self {
            Statistic::Mean(x) => Additive::Mean(x),
            Statistic::Ratio { w, g } => Additive::Ratio { w, g },
            _ => return None,
        };
        Some(DrawSums {
            of,
            acc: [0.0; 4],
            den: 0.0,
            drawn: 0,
        })
    }

    /// The jackknife: the estimate without episode i, for every i (`None` where undefined).
    ///
    /// # Formula
    /// From the full-sample sums minus episode i's share: (S − X_i)/(m − 1) for the means,
    /// (N − w_i g_i)/(D − w_i) for WIS, and per step (N_t − ρ_t^i x_t^i)/(D_t − ρ̃_t^i) for
    /// PDWIS and WDR, ρ̃_t^i the weight episode i holds at t (frozen after it ends). The
    /// per-step sums are linear in ρ_t / max ρ, so weights more than 10³⁰⁰ times smaller than
    /// the largest count as zero here.
    pub fn leave_one_out(&self) -> Vec<Option<f64>> {
        let m = self.len() as f64;
        match self {
            Statistic::Mean(x) => {
                let total: f64 = x.iter().sum();
                x.iter()
                    .map(|&v| (m > 1.0).then(|| (total - v) / (m - 1.0)))
                    .collect()
            }
            Statistic::Ratio { w, g } => {
                let num: f64 = w.iter().zip(g).map(|(a, b)| a * b).sum();
                let den: f64 = w.iter().sum();
                w.iter()
                    .zip(g)
                    .map(|(&wi, &gi)| {
                        let d = den - wi;
                        (d > 0.0).then(|| (num - wi * gi) / d)
                    })
                    .collect()
            }
            Statistic::PerDecision(p) => p.leave_one_out(),
            // One model per left-out episode: m solves.
            Statistic::Model(e) => (0..e.offsets.len() - 1)
                .map(|i| e.value((0..e.offsets.len() - 1).map(|j| (j, u64::from(j != i)))))
                .collect(),
            Statistic::Regression(e) => e.leave_one_out(),
        }
    }

    /// The per-episode terms of a mean estimator (IS, PDIS, DR).
    pub fn terms(&self) -> Option<&[f64]> {
        match self {
            Statistic::Mean(x) => Some(x),
            _ => None,
        }
    }
}

/// The statistic a [`DrawSums`] adds up.
#[derive(Debug, Clone, Copy)]
enum Additive<'a> {
    Mean(&'a [f64]),
    Ratio { w: &'a [f64], g: &'a [f64] },
}

/// A resample's estimate of a mean or ratio statistic, from its draws in order
/// ([`Statistic::sums`]): one pass, no list of the draws kept.
///
/// # Formula
/// Mean: (1/n) Σ_k X_{j_k}, summed in four interleaved partial sums (draw k into sum
/// k mod 4) so that the gathers overlap. Ratio: Σ_k w_{j_k} g_{j_k} / Σ_k w_{j_k}, in draw
/// order. The order depends only on the draws, so any split into blocks gives the same bits.
#[derive(Debug, Clone)]
pub struct DrawSums<'a> {
    of: Additive<'a>,
    /// The mean's four partial sums, or the ratio's numerator in `acc[0]`.
    acc: [f64; 4],
    den: f64,
    drawn: usize,
}

impl DrawSums<'_> {
    /// Adds the next draws.
    #[inline]
    pub fn add(&mut self, draws: &[u32]) {
        match self.of {
            Additive::Mean(x) => {
                // In locals, so that the sums stay in registers.
                let mut acc = self.acc;
                // Up to the next multiple of four one by one, then four at a time.
                let lead = ((4 - self.drawn % 4) % 4).min(draws.len());
                let (head, body) = draws.split_at(lead);
                for (i, &j) in head.iter().enumerate() {
                    acc[(self.drawn + i) % 4] += x[j as usize];
                }
                let mut quads = body.chunks_exact(4);
                for q in &mut quads {
                    for (a, &j) in acc.iter_mut().zip(q) {
                        *a += x[j as usize];
                    }
                }
                for (a, &j) in acc.iter_mut().zip(quads.remainder()) {
                    *a += x[j as usize];
                }
                self.acc = acc;
            }
            Additive::Ratio { w, g } => {
                let (mut num, mut den) = (self.acc[0], self.den);
                for &j in draws {
                    num += w[j as usize] * g[j as usize];
                    den += w[j as usize];
                }
                (self.acc[0], self.den) = (num, den);
            }
        }
        self.drawn += draws.len();
    }

    /// The estimate, `None` when undefined (no draws, or every weight zero).
    pub fn finish(&self) -> Option<f64> {
        match self.of {
            Additive::Mean(_) => (self.drawn > 0).then(|| {
                let [a, b, c, d] = self.acc;
                (a + b + c + d) / self.drawn as f64
            }),
            Additive::Ratio { .. } => (self.den > 0.0).then(|| self.acc[0] / self.den),
        }
    }
}

impl PerDecisionTerms {
    /// ρ_t / max ρ per step, linear.
    fn scaled_rho(&self) -> Vec<f64> {
        match &self.log_rho {
            Some(l) => {
                let shift = finite_max(l);
                l.iter().map(|v| (v - shift).exp()).collect()
            }
            None => {
                let top = self.rho.iter().copied().fold(0.0, f64::max);
                let top = if top > 0.0 { top } else { 1.0 };
                self.rho.iter().map(|r| r / top).collect()
            }
        }
    }

    /// See [`Statistic::leave_one_out`].
    fn leave_one_out(&self) -> Vec<Option<f64>> {
        let rho = self.scaled_rho();
        let horizon = self
            .offsets
            .windows(2)
            .map(|w| w[1] - w[0])
            .max()
            .unwrap_or(0);
        let (mut num, mut den) = (vec![0.0; horizon], vec![0.0; horizon]);
        for w in self.offsets.windows(2) {
            let len = w[1] - w[0];
            for t in 0..horizon {
                let i = w[0] + t.min(len - 1);
                den[t] += rho[i];
                if t < len {
                    num[t] += rho[i] * self.x[i];
                }
            }
        }
        let m = (self.offsets.len() - 1) as f64;
        let base_total: f64 = self.base.as_ref().map_or(0.0, |b| b.iter().sum());
        self.offsets
            .windows(2)
            .enumerate()
            .map(|(e, w)| {
                if m < 2.0 {
                    return None;
                }
                let len = w[1] - w[0];
                let mut total = 0.0;
                for t in 0..horizon {
                    let i = w[0] + t.min(len - 1);
                    let d = den[t] - rho[i];
                    let n = if t < len {
                        num[t] - rho[i] * self.x[i]
                    } else {
                        num[t]
                    };
                    if t == 0 && d <= 0.0 {
                        return None;
                    }
                    if d > 0.0 {
                        total += n / d;
                    }
                }
                let base = self
                    .base
                    .as_ref()
                    .map_or(0.0, |b| (base_total - b[e]) / (m - 1.0));
                Some(total + base)
            })
            .collect()
    }
}

/// The largest finite value of `x`, or 0 when there is none.
fn finite_max(x: &[f64]) -> f64 {
    let top = x
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    if top.is_finite() { top } else { 0.0 }
}

/// The statistics of several estimators over the same episodes.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeSample {
    /// The estimators, in order.
    pub kinds: Vec<EstimatorKind>,
    /// Their statistics, one per kind.
    pub stats: Vec<Statistic>,
}

impl EpisodeSample {
    /// Number of episodes m.
    pub fn len(&self) -> usize {
        self.stats.first().map_or(0, Statistic::len)
    }

    /// True with no episodes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The statistic of `kind`.
    pub fn get(&self, kind: EstimatorKind) -> Option<&Statistic> {
        self.kinds
            .iter()
            .position(|&k| k == kind)
            .map(|i| &self.stats[i])
    }

    /// Ready to resample.
    pub(crate) fn finish(self) -> Self {
        EpisodeSample {
            kinds: self.kinds,
            stats: self.stats.into_iter().map(Statistic::finish).collect(),
        }
    }
}

/// Pass 2's visitor that collects an [`EpisodeSample`].
pub(crate) struct Collect<'a> {
    pub kinds: &'a [EstimatorKind],
    /// π_e and the horizon, for MB-BOOTSTRAP.
    pub model: Option<ModelSetup>,
    /// The same for MB-BOOTSTRAP with a regression model (continuous logs).
    pub regression: Option<RegressionSetup>,
}

impl BatchVisitor for Collect<'_> {
    type State = EpisodeSample;

    fn init(&self) -> EpisodeSample {
        EpisodeSample {
            kinds: self.kinds.to_vec(),
            stats: self
                .kinds
                .iter()
                .map(|&k| Statistic::empty(k, self.model.as_ref(), self.regression.as_ref()))
                .collect(),
        }
    }

    fn visit(&self, state: &mut EpisodeSample, batch: &Batch<'_>) {
        for (&k, s) in self.kinds.iter().zip(&mut state.stats) {
            s.add(k, batch);
        }
    }

    fn merge(&self, into: &mut EpisodeSample, other: EpisodeSample) {
        for (a, b) in into.stats.iter_mut().zip(other.stats) {
            a.append(b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Episodes of lengths 2, 1, 3 with ρ and x per step, and v̂(S_0) for WDR.
    fn per_decision(base: bool) -> Statistic {
        Statistic::PerDecision(PerDecisionTerms {
            offsets: vec![0, 2, 3, 6],
            rho: vec![2.0, 1.0, 0.5, 1.0, 3.0, 0.0],
            log_rho: None,
            x: vec![1.0, 2.0, 4.0, 0.0, 1.0, -2.0],
            base: base.then(|| vec![1.0, 2.0, 3.0]),
        })
    }

    #[test]
    fn per_decision_by_hand() {
        // All three: t = 0: (2 + 2 + 0)/3.5 = 8/7; t = 1: (2 + 3)/(1 + 3 + 0.5 frozen) = 10/9;
        // t = 2: 0/(0 + 1 + 0.5 frozen) = 0. PDWIS = 8/7 + 10/9 = 142/63.
        let v = per_decision(false).evaluate(&[0, 1, 2]).unwrap();
        assert!((v - 142.0 / 63.0).abs() < 1e-12, "{v}");
        // Episode 0 twice: t = 0: 4/4 = 1; t = 1: 4/2 = 2. Normalisers recomputed.
        let v = per_decision(false).evaluate(&[0, 0]).unwrap();
        assert!((v - 3.0).abs() < 1e-12, "{v}");
        // WDR adds the mean v̂(S_0) of the resample: (1 + 1)/2.
        let v = per_decision(true).evaluate(&[0, 0]).unwrap();
        assert!((v - 4.0).abs() < 1e-12, "{v}");
    }

    #[test]
    fn leave_one_out_equals_evaluating_without_the_episode() {
        let ratio = Statistic::Ratio {
            w: vec![1.0, 0.25, 0.5],
            g: vec![3.0, -1.0, 2.0],
        };
        let mean = Statistic::Mean(vec![3.0, -1.0, 2.0]);
        for s in [per_decision(false), per_decision(true), ratio, mean] {
            let loo = s.leave_one_out();
            for (i, got) in loo.iter().enumerate() {
                let rest: Vec<u32> = (0..3).filter(|&j| j != i as u32).collect();
                let want = s.evaluate(&rest);
                match (got, want) {
                    (Some(a), Some(b)) => assert!((a - b).abs() < 1e-12, "{s:?} {i}: {a} vs {b}"),
                    _ => assert_eq!(got.is_some(), want.is_some(), "{s:?} {i}"),
                }
            }
        }
    }

    #[test]
    fn all_zero_weights_are_undefined() {
        let s = Statistic::Ratio {
            w: vec![0.0, 1.0],
            g: vec![1.0, 2.0],
        };
        assert_eq!(s.evaluate(&[0, 0]), None);
        assert_eq!(s.evaluate(&[1, 0]), Some(2.0));
    }

    #[test]
    fn sums_by_hand_and_in_any_split() {
        let mean = Statistic::Mean(vec![3.0, -1.0, 2.0]);
        // (3 + 3 − 1 + 2 + 2) / 5, and (3·1 + 1·2) / (3 + 1).
        assert_eq!(mean.evaluate(&[0, 0, 1, 2, 2]), Some(9.0 / 5.0));
        let ratio = Statistic::Ratio {
            w: vec![3.0, 1.0, 2.0],
            g: vec![1.0, 2.0, 3.0],
        };
        assert_eq!(ratio.evaluate(&[0, 1]), Some(5.0 / 4.0));
        // Terms whose sum depends on the order of addition: any split of the draws into
        // blocks must still give the bits of the whole list.
        let x: Vec<f64> = (0..50)
            .map(|i| 10f64.powi(i % 17 - 8) * f64::from(i).sin())
            .collect();
        let draws: Vec<u32> = (0..97).map(|i| (i * 31 + 7) % 50).collect();
        for stat in [
            Statistic::Mean(x.clone()),
            Statistic::Ratio {
                w: x.iter().map(|v| v.abs()).collect(),
                g: x.clone(),
            },
        ] {
            let whole = stat.evaluate(&draws);
            for split in [1, 2, 3, 5, 13, 64] {
                let mut sums = stat.sums().unwrap();
                for block in draws.chunks(split) {
                    sums.add(block);
                }
                assert_eq!(sums.finish(), whole, "blocks of {split}");
            }
        }
        assert_eq!(mean.sums().unwrap().finish(), None);
        assert!(per_decision(false).sums().is_none());
    }
}
