//! Values of π_e in a [`RegressionModel`] by Monte Carlo: v̂(π_e, M̂) from simulated episodes
//! (the MB estimator of Sections 2.2.3.2 and 8.2.1 when v(π_e, M̂) has no closed form), and
//! q̂(s, a, t), v̂(s, t) for DR and WDR, the integral over π_e's real actions replaced by an
//! average over draws (Section 8.4.2.2).
//!
//! # Formula
//! A model episode from state s at time t: A_t = a (given) or A_t ~ π_e(·|s), then for
//! k = t..L−1: S_{k+1} ~ N(Ŵᵀφ(S_k, A_k), diag σ̂²), R_k = r̂(S_k, A_k, S_{k+1}), stop after a
//! terminal step, A_{k+1} ~ π_e(·|S_{k+1}); its return is G = Σ_k γ^{k−t} R_k.
//! - v̂(π_e, M̂) ≈ (1/R) Σ_{j<R} G_j, episode j from S_0 drawn from the logged initial states
//!   (each counted with its episode's multiplicity) at t = 0;
//! - q̂(s, a, t) ≈ (1/K) Σ_{j<K} G_j with A_t = a; v̂(s, t) ≈ (1/K) Σ_{j<K} G_j with A_t ~ π_e;
//!   both 0 for t ≥ L.
//!
//! Randomness: model episode j of v̂(π_e, M̂) uses the ChaCha8 stream j of the seed; the K
//! episodes of q̂(s, a, t) or v̂(s, t) share one stream chosen by hashing (s, a, t), so q̂ and
//! v̂ are fixed functions of their arguments, whatever the batch, thread or resample. Because
//! A_t ~ π_e in v̂, E[v̂(s, t)] = E_{a~π_e}[q̂(s, a, t)] over the Monte Carlo draws: DR stays
//! unbiased on average over them.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::regression::RegressionModel;
use crate::domains::env::{EnvRng, Point};
use crate::domains::noise::normal_pair;
use crate::estimators::ModelTerms;
use crate::io::Episodes;
use crate::policies::Policy;

/// π_e in a regression model over horizon L with discount γ.
pub struct Simulator<'a> {
    model: &'a RegressionModel,
    policy: &'a dyn Policy,
    gamma: f64,
    horizon: usize,
}

/// Buffers of one model episode.
struct Scratch {
    obs: Point,
    action: Point,
    state: Vec<f64>,
    next: Vec<f64>,
    phi: Vec<f64>,
}

/// The stream of rollout `k` of `seed`.
fn stream(seed: u64, k: u64) -> EnvRng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(k);
    rng
}

/// A hash of (s, a, t, tag) for the stream of q̂ / v̂ (FNV-1a over the bit patterns, then a
/// multiplicative finish).
fn key(s: &[f64], a: Option<&[f64]>, t: usize, tag: u64) -> u64 {
    let mut h: u64 = 0xCBF2_9CE4_8422_2325 ^ tag;
    let mut mix = |x: u64| {
        h ^= x;
        h = h.wrapping_mul(0x0100_0000_01B3);
    };
    for &x in s {
        mix(x.to_bits());
    }
    for &x in a.unwrap_or(&[]) {
        mix(x.to_bits());
    }
    mix(t as u64);
    (h ^ (h >> 29)).wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

impl<'a> Simulator<'a> {
    /// π_e = `policy` in `model`.
    pub fn new(
        model: &'a RegressionModel,
        policy: &'a dyn Policy,
        gamma: f64,
        horizon: usize,
    ) -> Self {
        Simulator {
            model,
            policy,
            gamma,
            horizon,
        }
    }

    fn scratch(&self) -> Scratch {
        let shape = self.model.shape();
        Scratch {
            obs: Point::Vector(vec![0.0; shape.ds]),
            action: Point::Vector(vec![0.0; shape.da]),
            state: vec![0.0; shape.ds],
            next: vec![0.0; shape.ds],
            phi: vec![0.0; shape.features()],
        }
    }

    /// The return of one model episode from `s` at time `t`, first action `first` or drawn.
    fn run(
        &self,
        s: &[f64],
        first: Option<&[f64]>,
        t: usize,
        rng: &mut EnvRng,
        w: &mut Scratch,
    ) -> f64 {
        let da = self.model.shape().da;
        let std = self.model.std();
        w.state.copy_from_slice(s);
        let (mut g, mut discount) = (0.0, 1.0);
        for k in t..self.horizon {
            match (k == t).then_some(first).flatten() {
                Some(a) => w.action.vector_mut(da).copy_from_slice(a),
                None => {
                    w.obs.vector_mut(w.state.len()).copy_from_slice(&w.state);
                    self.policy.sample(&w.obs, rng, &mut w.action);
                }
            }
            let a = w.action.as_vector().unwrap_or(&[]);
            if a.len() != da {
                return f64::NAN;
            }
            self.model.mean(&w.state, a, &mut w.phi, &mut w.next);
            let mut j = 0;
            while j < w.next.len() {
                let (z1, z2) = normal_pair(rng);
                w.next[j] += std[j] * z1;
                if j + 1 < w.next.len() {
                    w.next[j + 1] += std[j + 1] * z2;
                }
                j += 2;
            }
            self.model.clip(&mut w.next);
            let (r, terminal) = self.model.reward_of(&w.state, a, &w.next, &w.phi);
            g += discount * r;
            discount *= self.gamma;
            if terminal {
                break;
            }
            std::mem::swap(&mut w.state, &mut w.next);
        }
        g
    }

    /// The mean return of `samples` model episodes from `s` at `t` on one stream.
    fn mean_return(
        &self,
        s: &[f64],
        first: Option<&[f64]>,
        t: usize,
        samples: usize,
        seed: u64,
        w: &mut Scratch,
    ) -> f64 {
        if t >= self.horizon || samples == 0 {
            return 0.0;
        }
        let tag = if first.is_some() { 1 } else { 2 };
        let mut rng = stream(seed, key(s, first, t, tag));
        let total: f64 = (0..samples)
            .map(|_| self.run(s, first, t, &mut rng, w))
            .sum();
        total / samples as f64
    }

    /// q̂(s, a, t) from `samples` model episodes.
    pub fn q(&self, s: &[f64], a: &[f64], t: usize, samples: usize, seed: u64) -> f64 {
        self.mean_return(s, Some(a), t, samples, seed, &mut self.scratch())
    }

    /// v̂(s, t) from `samples` model episodes.
    pub fn v(&self, s: &[f64], t: usize, samples: usize, seed: u64) -> f64 {
        self.mean_return(s, None, t, samples, seed, &mut self.scratch())
    }

    /// v̂(π_e, M̂) from `rollouts` model episodes, each from an initial state drawn from
    /// `initial` (row-major, ds per state) with probabilities ∝ `weights`; `None` when no
    /// weight is positive or no rollout is asked for. Rollouts run in parallel; the sum is
    /// taken in rollout order, so the value does not depend on the thread count.
    pub fn value(
        &self,
        initial: &[f64],
        weights: &[f64],
        rollouts: usize,
        seed: u64,
    ) -> Option<f64> {
        let returns = self.returns(initial, weights, rollouts, seed)?;
        Some(returns.iter().sum::<f64>() / rollouts as f64)
    }

    /// The returns of [`Self::value`]'s model episodes, in stream order.
    pub fn returns(
        &self,
        initial: &[f64],
        weights: &[f64],
        rollouts: usize,
        seed: u64,
    ) -> Option<Vec<f64>> {
        let ds = self.model.shape().ds;
        let mut cumulative = Vec::with_capacity(weights.len());
        let mut total = 0.0;
        for &w in weights {
            total += w.max(0.0);
            cumulative.push(total);
        }
        if total <= 0.0 || rollouts == 0 {
            return None;
        }
        let returns: Vec<f64> = (0..rollouts as u64)
            .into_par_iter()
            .map_init(
                || self.scratch(),
                |w, j| {
                    let mut rng = stream(seed, j);
                    let u = rng.random::<f64>() * total;
                    let i = cumulative
                        .partition_point(|&c| c <= u)
                        .min(weights.len() - 1);
                    self.run(&initial[i * ds..(i + 1) * ds], None, 0, &mut rng, w)
                },
            )
            .collect();
        Some(returns)
    }

    /// δ_t = R_t − q̂(S_t, A_t, t) + γ v̂(S_{t+1}, t+1) and v̂(S_0, 0) for `episodes`, whose
    /// states and actions are the row-major `states` (ds each) and `actions` (da each), with
    /// `samples` model episodes per value; without `deltas` only v̂(S_0, 0) (MB alone), δ = 0.
    pub fn terms(
        &self,
        episodes: &Episodes<'_>,
        states: &[f64],
        actions: &[f64],
        samples: usize,
        seed: u64,
        deltas: bool,
    ) -> ModelTerms {
        let shape = self.model.shape();
        let (ds, da) = (shape.ds, shape.da);
        let rewards = episodes.steps.reward;
        let mut delta = vec![0.0; rewards.len()];
        let mut v0 = Vec::with_capacity(episodes.count());
        let mut w = self.scratch();
        for r in episodes.ranges() {
            let s = |i: usize| &states[i * ds..(i + 1) * ds];
            let mut v_next = self.mean_return(s(r.start), None, 0, samples, seed, &mut w);
            v0.push(v_next);
            if !deltas {
                continue;
            }
            for i in r.clone() {
                let t = i - r.start;
                let q = self.mean_return(
                    s(i),
                    Some(&actions[i * da..(i + 1) * da]),
                    t,
                    samples,
                    seed,
                    &mut w,
                );
                v_next = if i + 1 < r.end {
                    self.mean_return(s(i + 1), None, t + 1, samples, seed, &mut w)
                } else {
                    0.0
                };
                delta[i] = rewards[i] - q + self.gamma * v_next;
            }
        }
        ModelTerms { delta, v0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::regression::{Basis, Reward, Shape};
    use crate::policies::features::FeatureMap;
    use crate::policies::gaussian::GaussianLinearPolicy;

    /// s' = s + a + 0.1 z, r = s, π_e = N(1, 0.5²).
    fn walk() -> (RegressionModel, GaussianLinearPolicy) {
        let shape = Shape {
            basis: Basis::Linear,
            ds: 1,
            da: 1,
        };
        let model = RegressionModel::new(
            shape,
            vec![0.0, 1.0, 1.0],
            vec![0.1],
            Reward::Fitted(vec![0.0, 1.0, 0.0]),
        )
        .unwrap();
        let policy = GaussianLinearPolicy::new(
            FeatureMap::identity(1),
            &[vec![1.0, 0.0]],
            &[0.5f64.ln()],
            false,
        )
        .unwrap();
        (model, policy)
    }

    #[test]
    fn rollout_value_matches_the_closed_form() {
        // E[S_t] = s0 + t·μ, so with γ = 1, L = 5, s0 = 1, μ = 1:
        // v = Σ_{t<5} (1 + t) = 15. Σ_t S_t = 5 s0 + Σ_k (4 − k) ε_k with Var ε = 0.25 + 0.01,
        // so Var G = 0.26·(16 + 9 + 4 + 1) = 7.8; with 4096 rollouts SE = 0.044; 5 SE = 0.22.
        let (model, policy) = walk();
        let sim = Simulator::new(&model, &policy, 1.0, 5);
        let v = sim.value(&[1.0, 7.0], &[1.0, 0.0], 4096, 3).unwrap();
        assert!((v - 15.0).abs() < 0.22, "{v}");
        // q̂(s, a, 3) = s + (s + a) = 2s + a; v̂(s, 3) = 2s + μ; Var of both ≈ 0.01 + 0.25·0:
        // exact but for the noise of one step, SE ≈ 0.1/√K.
        let q = sim.q(&[2.0], &[-1.0], 3, 400, 9);
        assert!((q - 3.0).abs() < 0.03, "{q}");
        // v̂: Var = 0.25 + 0.01 per draw, SE = 0.51/20 = 0.026; 5 SE.
        let v = sim.v(&[2.0], 3, 400, 9);
        assert!((v - 5.0).abs() < 0.13, "{v}");
        assert_eq!(sim.v(&[2.0], 5, 400, 9), 0.0);
        assert_eq!(sim.value(&[1.0], &[0.0], 10, 0), None);
    }

    #[test]
    fn discounting_by_hand() {
        // No noise at all: σ = 0 and π_e = N(1, e^-30²) ≈ 1: S_t = s0 + t, γ = 0.5, L = 3:
        // v = 1 + 0.5·2 + 0.25·3 = 2.75 from s0 = 1.
        let (mut model, _) = walk();
        model = RegressionModel::new(
            model.shape(),
            model.weights().to_vec(),
            vec![0.0],
            model.reward().clone(),
        )
        .unwrap();
        let policy =
            GaussianLinearPolicy::new(FeatureMap::identity(1), &[vec![1.0, 0.0]], &[-30.0], false)
                .unwrap();
        let sim = Simulator::new(&model, &policy, 0.5, 3);
        let v = sim.value(&[1.0], &[1.0], 8, 0).unwrap();
        assert!((v - 2.75).abs() < 1e-9, "{v}");
    }

    #[test]
    fn same_seed_same_bits_on_one_and_two_threads() {
        let (model, policy) = walk();
        let sim = Simulator::new(&model, &policy, 0.9, 10);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    sim.value(&[0.0, 1.0, 2.0], &[1.0, 2.0, 1.0], 300, 42)
                        .unwrap()
                })
        };
        assert_eq!(run(1).to_bits(), run(2).to_bits());
        assert_ne!(
            run(1),
            sim.value(&[0.0, 1.0, 2.0], &[1.0, 2.0, 1.0], 300, 43)
                .unwrap()
        );
    }
}
