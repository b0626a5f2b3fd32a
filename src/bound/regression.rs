//! MB-BOOTSTRAP with a regression model (Algorithm 7 on a continuous log): per-episode
//! sufficient statistics, from which every resample's model follows without a refit from the
//! data.
//!
//! # Formula
//! With Stats_i the sums of episode i ([`RegressionSums`]: Σφφᵀ, Σφ S'ᵀ, Σ S'², n and the
//! reward's sums) and c_i the number of times a resample drew episode i, the resample's model
//! is the least-squares fit of Σ_i c_i·Stats_i, and its estimate is v̂(π_e, M̂) from R model
//! episodes ([`Simulator::value`]) whose initial states are drawn from the logged S_0^i with
//! probabilities c_i / n.
//!
//! # Monte Carlo noise
//! v̂(π_e, M̂) is the mean return of R model episodes: the estimate depends on the data and
//! on the R Monte Carlo draws, and the bootstrap resamples both. Resample k's model rolls
//! out on the estimate's R streams (common random numbers, so the replicates differ by their
//! models, not by fresh noise) and its value is the mean of R of those returns drawn with
//! replacement from its own stream. The rollouts' error is then in the bootstrap's spread,
//! around the estimate's own: drawing no returns (plain common streams) leaves it out and
//! the bound exceeds v(π_e) more often than δ; fresh streams per resample put it in, but
//! around the model's noiseless value rather than the estimate, and the bound is looser than
//! it needs to be (both measured on Cliff World: README, `bounds-cliff-world`). The
//! jackknife ([`RegressionEpisodes::leave_one_out`], for BCa's acceleration) keeps the
//! estimate's returns: it measures the episodes' influence.

use std::fmt;
use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::estimators::Batch;
use crate::models::options::vector_pairs;
use crate::models::regression::{Basis, RegressionSums, RewardKind, Shape};
use crate::models::rollout::Simulator;
use crate::policies::Policy;
use crate::policy::PolicySpec;

/// Mixed into the seed for the streams that draw resamples' returns, which are then apart
/// from the rollouts' streams and the episode draws' even when the seeds are equal.
const RETURN_DRAWS: u64 = 0x5245_5455_524E_5321;

/// What MB-BOOTSTRAP with a regression model needs beside the episodes.
#[derive(Clone)]
pub struct RegressionSetup {
    /// φ.
    pub basis: Basis,
    /// π_e's file, for comparisons and reports.
    pub spec: PolicySpec,
    /// π_e.
    pub policy: Arc<dyn Policy>,
    /// L, from the options or the log's metadata; else the longest episode.
    pub horizon: Option<usize>,
    /// R, model episodes per resample.
    pub rollouts: usize,
    /// The seed of the model episodes.
    pub seed: u64,
    /// The log's `ripe.domain`, for a known reward ([`RewardKind::for_domain`]).
    pub domain: Option<String>,
}

impl fmt::Debug for RegressionSetup {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RegressionSetup")
            .field("basis", &self.basis)
            .field("spec", &self.spec.kind())
            .field("horizon", &self.horizon)
            .field("rollouts", &self.rollouts)
            .field("seed", &self.seed)
            .field("domain", &self.domain)
            .finish()
    }
}

impl PartialEq for RegressionSetup {
    fn eq(&self, other: &Self) -> bool {
        self.basis == other.basis
            && self.spec == other.spec
            && self.horizon == other.horizon
            && self.rollouts == other.rollouts
            && self.seed == other.seed
            && self.domain == other.domain
    }
}

/// The per-episode statistics of MB-BOOTSTRAP with a regression model.
#[derive(Debug, Clone, PartialEq)]
pub struct RegressionEpisodes {
    setup: RegressionSetup,
    shape: Option<Shape>,
    /// Episode i's sums at `sums[i·P..(i+1)·P]`, P = [`Shape::sums_len`].
    sums: Vec<f64>,
    /// S_0^i, ds each.
    initial: Vec<f64>,
    /// The box of every logged state.
    lo: Vec<f64>,
    hi: Vec<f64>,
    episodes: usize,
    gamma: f64,
    longest: usize,
}

impl RegressionEpisodes {
    /// No episodes yet.
    pub fn new(setup: RegressionSetup) -> Self {
        RegressionEpisodes {
            setup,
            shape: None,
            sums: Vec::new(),
            initial: Vec::new(),
            lo: Vec::new(),
            hi: Vec::new(),
            episodes: 0,
            gamma: 1.0,
            longest: 0,
        }
    }

    /// Number of episodes.
    pub fn len(&self) -> usize {
        self.episodes
    }

    /// True with no episodes.
    pub fn is_empty(&self) -> bool {
        self.episodes == 0
    }

    /// Appends `batch`'s episodes.
    pub(crate) fn add(&mut self, batch: &Batch<'_>) {
        let Ok((ds, states, da, actions)) = vector_pairs(batch.episodes) else {
            unreachable!("the regression pass decoded vector states and actions");
        };
        let shape = *self.shape.get_or_insert(Shape {
            basis: self.setup.basis,
            ds,
            da,
        });
        self.gamma = batch.gamma;
        let rewards = batch.episodes.steps.reward;
        for r in batch.episodes.ranges() {
            let mut sums = RegressionSums::new(shape);
            sums.add_episode(
                &states[r.start * ds..r.end * ds],
                &actions[r.start * da..r.end * da],
                &rewards[r.clone()],
                1.0,
            );
            self.sums.extend_from_slice(sums.as_slice());
            widen(&mut self.lo, &mut self.hi, sums.state_box());
            self.initial
                .extend_from_slice(&states[r.start * ds..(r.start + 1) * ds]);
            self.longest = self.longest.max(r.len());
            self.episodes += 1;
        }
    }

    /// Appends `other`'s episodes, which come after these.
    pub(crate) fn append(&mut self, other: RegressionEpisodes) {
        if self.shape.is_none() {
            self.shape = other.shape;
        }
        self.sums.extend(other.sums);
        self.initial.extend(other.initial);
        widen(&mut self.lo, &mut self.hi, (&other.lo, &other.hi));
        self.episodes += other.episodes;
        self.longest = self.longest.max(other.longest);
        if other.episodes > 0 {
            self.gamma = other.gamma;
        }
    }

    /// v̂(π_e, M̂) of the model fitted to episode i counted `times[i]` times: the mean of its
    /// R rollouts' returns, or for bootstrap resample `resample` the mean of R of them drawn
    /// with replacement (module docs); `None` when the fit is impossible (no transition) or
    /// no episode is counted.
    pub fn value(&self, times: &[f64], resample: Option<u64>) -> Option<f64> {
        let shape = self.shape?;
        let p = shape.sums_len();
        let mut sums = RegressionSums::new(shape);
        for (i, &c) in times.iter().enumerate().filter(|(_, c)| **c > 0.0) {
            sums.add_scaled(&self.sums[i * p..(i + 1) * p], c);
        }
        sums.set_box(&self.lo, &self.hi);
        let reward = RewardKind::for_domain(self.setup.domain.as_deref(), shape.ds, shape.da);
        let model = sums.fit(reward).ok()?;
        let horizon = self.setup.horizon.unwrap_or(self.longest);
        let sim = Simulator::new(&model, self.setup.policy.as_ref(), self.gamma, horizon);
        let (r, seed) = (self.setup.rollouts, self.setup.seed);
        let Some(k) = resample else {
            return sim.value(&self.initial, times, r, seed);
        };
        let returns = sim.returns(&self.initial, times, r, seed)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ RETURN_DRAWS);
        rng.set_stream(k);
        let total: f64 = (0..r).map(|_| returns[rng.random_range(0..r)]).sum();
        Some(total / r as f64)
    }

    /// The estimate on the draws `draws` (episode indices) of bootstrap resample `resample`
    /// (`None`: the estimate itself).
    pub fn evaluate(&self, draws: &[u32], resample: Option<u64>) -> Option<f64> {
        let mut times = vec![0.0; self.episodes];
        for &j in draws {
            times[j as usize] += 1.0;
        }
        self.value(&times, resample)
    }

    /// The estimate without episode i, for every i (m fits).
    pub fn leave_one_out(&self) -> Vec<Option<f64>> {
        (0..self.episodes)
            .map(|i| {
                let times: Vec<f64> = (0..self.episodes)
                    .map(|j| f64::from(u8::from(j != i)))
                    .collect();
                self.value(&times, None)
            })
            .collect()
    }
}

/// Widens the box `lo`..`hi` (empty: none yet) to include `other`.
fn widen(lo: &mut Vec<f64>, hi: &mut Vec<f64>, other: (&[f64], &[f64])) {
    if lo.is_empty() {
        lo.extend_from_slice(other.0);
        hi.extend_from_slice(other.1);
        return;
    }
    for (a, &b) in lo.iter_mut().zip(other.0) {
        *a = a.min(b);
    }
    for (a, &b) in hi.iter_mut().zip(other.1) {
        *a = a.max(b);
    }
}
