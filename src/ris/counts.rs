//! π_D^(n) by count-based maximum likelihood (eq. 5.1, Section 5.2.1):
//! π_D(a | h) = c(h, a) / c(h), with c counting windows h = H_{t−n:t} over every step of
//! every episode, or with Laplace smoothing α for a π_D fitted on other data (Section
//! 5.5.2.1): (c(h, a) + α) / (c(h) + α·|A|), so no logged action gets probability 0.
//!
//! The counts are group-by tables over the 128-bit keys of [`super::window`], built by a
//! streaming pass and merged across threads; memory grows with the number of distinct windows.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use serde::Serialize;

use super::window::{StepKeys, for_each_key, markov_keys};
use crate::error::Result;
use crate::io::{Episodes, ValuesRef};

/// Hasher for keys that already are uniform hashes: folds the 128 bits to 64.
#[derive(Debug, Default, Clone, Copy)]
pub struct PreHashed(u64);

impl Hasher for PreHashed {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = self.0.rotate_left(8) ^ u64::from(b);
        }
    }

    fn write_u128(&mut self, n: u128) {
        self.0 = (n as u64) ^ ((n >> 64) as u64);
    }
}

type KeyMap = HashMap<u128, u64, BuildHasherDefault<PreHashed>>;

/// Laplace smoothing of a count-based π_D.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Smoothing {
    /// α, added to every (window, action) count.
    pub alpha: f64,
    /// |A|, the number of actions.
    pub num_actions: usize,
}

/// π_D from counts c(h, a) and c(h): their ratio, or smoothed; 0 for a window never seen
/// without smoothing, 1/|A| with it.
#[inline]
pub fn ratio(smoothing: Option<Smoothing>, pair: u64, context: u64) -> f64 {
    let (pair, context) = (pair as f64, context as f64);
    match smoothing {
        Some(s) => (pair + s.alpha) / (context + s.alpha * s.num_actions as f64),
        None if context > 0.0 => pair / context,
        None => 0.0,
    }
}

/// c ln c, 0 for c = 0: the terms of the log-likelihood Σ_{h,a} c(h,a) ln(c(h,a)/c(h)).
pub fn c_ln_c(c: u64) -> f64 {
    let c = c as f64;
    if c > 0.0 { c * c.ln() } else { 0.0 }
}

/// States below this and actions below [`DENSE_ACTIONS`] are counted in arrays when n = 0.
pub const DENSE_STATES: i64 = 1 << 20;
/// See [`DENSE_STATES`].
pub const DENSE_ACTIONS: i64 = 16;

/// c(s) and c(s, a) for n = 0 over small discrete ids: arrays, no hashing (the common case,
/// and twice as fast as the hashed path).
#[derive(Debug, Clone, Default, PartialEq)]
struct DenseCounts {
    /// c(s), indexed by s.
    states: Vec<u64>,
    /// c(s, a), indexed by s·[`DENSE_ACTIONS`] + a.
    pairs: Vec<u64>,
}

impl DenseCounts {
    /// Whether every (state, action) of the columns fits the arrays.
    fn fits(states: &[i64], actions: &[i64]) -> bool {
        states.iter().all(|s| (0..DENSE_STATES).contains(s))
            && actions.iter().all(|a| (0..DENSE_ACTIONS).contains(a))
    }

    fn grow(&mut self, states: usize) {
        if self.states.len() < states {
            self.states.resize(states, 0);
            self.pairs.resize(states * DENSE_ACTIONS as usize, 0);
        }
    }

    fn add(&mut self, states: &[i64], actions: &[i64]) {
        if let Some(&max) = states.iter().max() {
            self.grow(max as usize + 1);
        }
        for (&s, &a) in states.iter().zip(actions) {
            self.states[s as usize] += 1;
            self.pairs[s as usize * DENSE_ACTIONS as usize + a as usize] += 1;
        }
    }

    fn merge(&mut self, other: &DenseCounts) {
        self.grow(other.states.len());
        for (a, b) in self.states.iter_mut().zip(&other.states) {
            *a += b;
        }
        for (a, b) in self.pairs.iter_mut().zip(&other.pairs) {
            *a += b;
        }
    }

    /// (c(s, a), c(s)), 0 outside the arrays.
    #[inline]
    fn get(&self, s: i64, a: i64) -> (u64, u64) {
        if (0..DENSE_ACTIONS).contains(&a) && s >= 0 && (s as usize) < self.states.len() {
            let s = s as usize;
            (
                self.pairs[s * DENSE_ACTIONS as usize + a as usize],
                self.states[s],
            )
        } else {
            (0, 0)
        }
    }

    /// The same counts keyed as the hashed path keys them.
    fn spill(&self, contexts: &mut KeyMap, pairs: &mut KeyMap) {
        for (s, &c) in self.states.iter().enumerate().filter(|(_, c)| **c > 0) {
            let row = &self.pairs[s * DENSE_ACTIONS as usize..(s + 1) * DENSE_ACTIONS as usize];
            // The context key is the state's alone: it is counted once, with c(s).
            let mut context = None;
            for (a, &n) in row.iter().enumerate().filter(|(_, n)| **n > 0) {
                let k = markov_keys(s as i64, a as i64);
                *pairs.entry(k.pair).or_default() += n;
                context.get_or_insert(k.context);
            }
            if let Some(key) = context {
                *contexts.entry(key).or_default() += c;
            }
        }
    }
}

/// Mergeable counts c(h) and c(h, a) of windows of length n.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HistoryCounts {
    n: usize,
    /// The array path, while n = 0 and every id fits.
    dense: Option<DenseCounts>,
    contexts: KeyMap,
    pairs: KeyMap,
    steps: u64,
    smoothing: Option<Smoothing>,
    extent: IdExtent,
}

/// The largest (state, action) ids of the steps seen, while both columns are discrete.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct IdExtent {
    max_ids: Option<(i64, i64)>,
    /// Some step had a vector state or action.
    vectors: bool,
}

impl IdExtent {
    /// Takes in the steps of `episodes`; their discrete (states, actions), if both are.
    pub fn observe<'a>(&mut self, episodes: &Episodes<'a>) -> Option<(&'a [i64], &'a [i64])> {
        match (episodes.steps.state, episodes.steps.action) {
            (Some(ValuesRef::Discrete(s)), Some(ValuesRef::Discrete(a))) => {
                let max = |v: &[i64]| v.iter().copied().max();
                if let (Some(ms), Some(ma)) = (max(s), max(a)) {
                    self.merge(IdExtent {
                        max_ids: Some((ms, ma)),
                        vectors: false,
                    });
                }
                Some((s, a))
            }
            _ => {
                self.vectors = true;
                None
            }
        }
    }

    /// Folds in another extent.
    pub fn merge(&mut self, other: IdExtent) {
        self.vectors |= other.vectors;
        self.max_ids = match (self.max_ids, other.max_ids) {
            (Some((s1, a1)), Some((s2, a2))) => Some((s1.max(s2), a1.max(a2))),
            (a, b) => a.or(b),
        };
    }

    /// (|S|, |A|) as the largest logged ids + 1, for discrete states and actions.
    pub fn discrete_extent(&self) -> Option<(usize, usize)> {
        if self.vectors {
            return None;
        }
        let (s, a) = self.max_ids?;
        Some((usize::try_from(s).ok()? + 1, usize::try_from(a).ok()? + 1))
    }

    /// The number of action ids 0..=max logged id (1 when unknown).
    pub fn action_ids(&self) -> usize {
        self.discrete_extent().map_or(1, |(_, a)| a)
    }
}

/// What a fitted π_D looks like.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CountsSummary {
    /// n, the number of earlier steps in a window.
    pub n: usize,
    /// Steps counted.
    pub steps: u64,
    /// Distinct windows h.
    pub contexts: usize,
    /// Distinct (h, a).
    pub pairs: usize,
    /// Σ_t ln π_D(A_t | H_{t−n:t}) over the fitting data, unsmoothed: the maximum of (5.1).
    pub log_likelihood: f64,
    /// The smoothing applied when π_D is evaluated.
    pub smoothing: Option<Smoothing>,
}

impl HistoryCounts {
    /// Empty counts for windows of `n` earlier steps.
    pub fn new(n: usize) -> Self {
        HistoryCounts {
            n,
            dense: (n == 0).then(DenseCounts::default),
            ..Self::default()
        }
    }

    /// n.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Evaluates π_D with Laplace smoothing (for a π_D fitted on data other than what it
    /// weights).
    pub fn with_smoothing(mut self, smoothing: Option<Smoothing>) -> Self {
        self.smoothing = smoothing;
        self
    }

    /// Moves the array counts into the hashed maps.
    fn spill(&mut self) {
        if let Some(d) = self.dense.take() {
            d.spill(&mut self.contexts, &mut self.pairs);
        }
    }

    /// Counts every step of `episodes` (states and actions decoded).
    ///
    /// # Errors
    /// Internal, when the columns were not decoded.
    pub fn add_episodes(&mut self, episodes: &Episodes<'_>) -> Result<()> {
        self.steps += episodes.steps.episode.len() as u64;
        let discrete = self.extent.observe(episodes);
        if let (Some(dense), Some((s, a))) = (&mut self.dense, discrete)
            && DenseCounts::fits(s, a)
        {
            dense.add(s, a);
            return Ok(());
        }
        self.spill();
        let (contexts, pairs) = (&mut self.contexts, &mut self.pairs);
        for_each_key(episodes, self.n, |_, k| {
            *contexts.entry(k.context).or_default() += 1;
            *pairs.entry(k.pair).or_default() += 1;
        })
    }

    /// The ids seen.
    pub fn extent(&self) -> IdExtent {
        self.extent
    }

    /// Distinct windows counted so far in the hash maps (0 on the array path).
    pub fn hashed_windows(&self) -> usize {
        self.contexts.len()
    }

    /// Folds in counts of the same n.
    pub fn merge(&mut self, mut other: HistoryCounts) {
        match (&mut self.dense, &other.dense) {
            (Some(a), Some(b)) => a.merge(b),
            _ => {
                self.spill();
                other.spill();
                if other.contexts.len() > self.contexts.len() {
                    std::mem::swap(&mut self.contexts, &mut other.contexts);
                    std::mem::swap(&mut self.pairs, &mut other.pairs);
                }
                for (k, v) in other.contexts {
                    *self.contexts.entry(k).or_default() += v;
                }
                for (k, v) in other.pairs {
                    *self.pairs.entry(k).or_default() += v;
                }
            }
        }
        self.steps += other.steps;
        self.extent.merge(other.extent);
    }

    #[inline]
    fn ratio(&self, pair: u64, context: u64) -> f64 {
        ratio(self.smoothing, pair, context)
    }

    /// π_D(a | h) for the step with `keys` (the hashed path).
    #[inline]
    fn prob(&self, keys: StepKeys) -> f64 {
        self.ratio(
            self.pairs.get(&keys.pair).copied().unwrap_or(0),
            self.contexts.get(&keys.context).copied().unwrap_or(0),
        )
    }

    /// π_D^(0)(a | s) for discrete s and a, `None` for a state never seen when there is no
    /// smoothing (only meaningful for n = 0).
    pub fn markov_prob(&self, s: i64, a: i64) -> Option<f64> {
        let (pair, context) = match &self.dense {
            Some(d) => d.get(s, a),
            None => {
                let k = markov_keys(s, a);
                (
                    self.pairs.get(&k.pair).copied().unwrap_or(0),
                    self.contexts.get(&k.context).copied().unwrap_or(0),
                )
            }
        };
        (context > 0 || self.smoothing.is_some()).then(|| self.ratio(pair, context))
    }

    /// π_D(A_t | H_{t−n:t}) for every step of `episodes`, appended to `out`.
    ///
    /// # Errors
    /// Internal, when states and actions were not decoded.
    pub fn probs(&self, episodes: &Episodes<'_>, out: &mut Vec<f64>) -> Result<()> {
        if let (Some(d), Some(ValuesRef::Discrete(s)), Some(ValuesRef::Discrete(a))) =
            (&self.dense, episodes.steps.state, episodes.steps.action)
        {
            out.extend(s.iter().zip(a).map(|(&s, &a)| {
                let (pair, context) = d.get(s, a);
                self.ratio(pair, context)
            }));
            return Ok(());
        }
        for_each_key(episodes, self.n, |_, k| out.push(self.prob(k)))
    }

    /// The fit's size and log-likelihood.
    pub fn summary(&self) -> CountsSummary {
        let (contexts, pairs, pair_sum, context_sum) = match &self.dense {
            Some(d) => (
                d.states.iter().filter(|c| **c > 0).count(),
                d.pairs.iter().filter(|c| **c > 0).count(),
                d.pairs.iter().map(|&c| c_ln_c(c)).sum::<f64>(),
                d.states.iter().map(|&c| c_ln_c(c)).sum::<f64>(),
            ),
            None => (
                self.contexts.len(),
                self.pairs.len(),
                self.pairs.values().map(|&c| c_ln_c(c)).sum::<f64>(),
                self.contexts.values().map(|&c| c_ln_c(c)).sum::<f64>(),
            ),
        };
        CountsSummary {
            n: self.n,
            steps: self.steps,
            contexts,
            pairs,
            // Σ_{h,a} c(h,a) ln(c(h,a)/c(h)) = Σ c(h,a) ln c(h,a) − Σ_h c(h) ln c(h).
            log_likelihood: pair_sum - context_sum,
            smoothing: self.smoothing,
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::ris::flat::Flat;

    fn counts(flat: &Flat, n: usize) -> HistoryCounts {
        let mut c = HistoryCounts::new(n);
        c.add_episodes(&flat.episodes()).unwrap();
        c
    }

    /// π_D of every step of `episodes`, fitted on them with n.
    fn fitted(episodes: &[(&[i64], &[i64])], n: usize) -> Vec<f64> {
        let flat = Flat::new(episodes);
        let mut out = Vec::new();
        counts(&flat, n).probs(&flat.episodes(), &mut out).unwrap();
        out
    }

    fn close(got: &[f64], want: &[f64]) {
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-15, "{got:?} vs {want:?}");
        }
    }

    /// Three episodes: (s0 a0, s1 a1, s0 a0), (s0 a1, s1 a1), (s0 a0, s1 a0, s0 a1).
    const LOG: [(&[i64], &[i64]); 3] = [
        (&[0, 1, 0], &[0, 1, 0]),
        (&[0, 1], &[1, 1]),
        (&[0, 1, 0], &[0, 0, 1]),
    ];

    #[test]
    fn ris0_by_hand() {
        // c(s0) = 5 with a0 ×3, a1 ×2; c(s1) = 3 with a1 ×2, a0 ×1.
        let (a, b) = (2.0 / 3.0, 1.0 / 3.0);
        close(&fitted(&LOG, 0), &[0.6, a, 0.6, 0.4, a, 0.6, b, 0.4]);
    }

    #[test]
    fn ris1_by_hand_with_truncated_windows() {
        // t = 0: the window is (S_0) alone, a context of its own: s0 at the start three
        // times, a0 twice → 2/3, 1/3, 2/3 (not the 3/5 of s0 anywhere).
        // t = 1: (s0, a0, s1) twice (then a1, a0) → 1/2 each; (s0, a1, s1) once → 1.
        // t = 2: (s1, a1, s0) and (s1, a0, s0) once each → 1.
        let (a, b) = (2.0 / 3.0, 1.0 / 3.0);
        close(&fitted(&LOG, 1), &[a, 0.5, 1.0, b, 1.0, a, 0.5, 1.0]);
    }

    #[test]
    fn full_history_conditions_on_the_whole_prefix() {
        // n ≥ L − 1: episodes 0 and 2 share (s0 a0 s1) and then differ.
        let (a, b) = (2.0 / 3.0, 1.0 / 3.0);
        close(
            &fitted(&LOG, usize::MAX),
            &[a, 0.5, 1.0, b, 1.0, a, 0.5, 1.0],
        );
        // A window that is full-length at t = n equals the same window later: n = 1, the
        // window (s1, a0, s0) at t = 1 of one episode (then a1) and at t = 2 of another
        // (then a0).
        let p = fitted(&[(&[1, 0], &[0, 1]), (&[2, 1, 0], &[0, 0, 0])], 1);
        assert_eq!((p[1], p[4]), (0.5, 0.5));
    }

    #[test]
    fn summary_log_likelihood_and_smoothing() {
        let flat = Flat::new(&LOG);
        let c = counts(&flat, 0);
        let summary = c.summary();
        let want: f64 = fitted(&LOG, 0).iter().map(|p| p.ln()).sum();
        assert!((summary.log_likelihood - want).abs() < 1e-12);
        assert_eq!((summary.contexts, summary.pairs, summary.steps), (2, 4, 8));
        assert_eq!(c.extent().discrete_extent(), Some((2, 2)));
        assert_eq!(c.markov_prob(7, 0), None);
        assert_eq!(c.markov_prob(1, 0), Some(1.0 / 3.0));
        // Laplace α = 1, |A| = 3: (3 + 1) / (5 + 3) for (s0, a0); an unseen state: 1/3.
        let c = c.with_smoothing(Some(Smoothing {
            alpha: 1.0,
            num_actions: 3,
        }));
        assert_eq!(c.markov_prob(0, 0), Some(0.5));
        assert_eq!(c.markov_prob(7, 0), Some(1.0 / 3.0));
        // The hashed path gives the same numbers.
        let mut hashed = c.clone();
        hashed.spill();
        assert!(hashed.dense.is_none());
        for (s, a) in [(0, 0), (0, 1), (1, 0), (1, 1), (7, 0)] {
            assert_eq!(hashed.markov_prob(s, a), c.markov_prob(s, a));
        }
        assert_eq!(hashed.summary(), c.summary());
    }

    #[test]
    fn merged_counts_equal_one_pass() {
        let parts = [Flat::new(&LOG[..1]), Flat::new(&LOG[1..])];
        for n in [0, 1, 2] {
            let mut merged = HistoryCounts::new(n);
            for p in &parts {
                merged.merge(counts(p, n));
            }
            let mut got = Vec::new();
            for p in &parts {
                merged.probs(&p.episodes(), &mut got).unwrap();
            }
            assert_eq!(got, fitted(&LOG, n), "n = {n}");
        }
    }

    proptest! {
        /// π_D never gives a logged action probability 0 (nor more than 1).
        #[test]
        fn logged_actions_have_positive_probability(
            episodes in proptest::collection::vec(
                proptest::collection::vec((0i64..3, 0i64..3), 1..8), 1..12),
            n in 0usize..4,
        ) {
            let split: Vec<(Vec<i64>, Vec<i64>)> = episodes
                .iter()
                .map(|ep| ep.iter().copied().unzip())
                .collect();
            let refs: Vec<(&[i64], &[i64])> =
                split.iter().map(|(s, a)| (s.as_slice(), a.as_slice())).collect();
            let p = fitted(&refs, n);
            prop_assert!(p.iter().all(|&x| x > 0.0 && x <= 1.0));
        }
    }
}
