//! A linear state-value baseline for batch policy gradient: the value function that TRPO's
//! advantages subtract (GAE with γ = λ = 1, Sections 6.4.1.3–6.4.1.4), as a least-squares fit
//! on fixed features instead of OpenAI Baselines' value network.
//!
//! # Formula
//! v̂(s, t) = wᵀφ(s, t) with rllab's linear-feature baseline features (Duan et al., 2016):
//! φ(s, t) = (s, s ⊙ s, u, u², u³, 1), u = t/100, for an observation vector s; for a discrete
//! state only the time features (u, u², u³, 1). w minimises Σ_j (q̂_j − wᵀφ_j)² + 10⁻⁵‖w‖²
//! over the steps j of the last batch (q̂_j its return-to-go from step j). Before the first fit
//! v̂ = 0. As in Baselines, batch i's advantages Â_j = q̂_j − v̂(S_j, t_j) use the fit of the
//! batches before it, and the baseline is refitted on batch i after the step.

use super::batch::Batch;
use crate::domains::env::Point;
use crate::ris::linear::{cholesky_solve, cholesky_with_ridge};

/// The ridge added to φᵀφ (rllab's first regularisation coefficient).
const RIDGE: f64 = 1e-5;
/// u = t / TIME_SCALE.
const TIME_SCALE: f64 = 100.0;

/// v̂(s, t) = wᵀφ(s, t), refitted batch by batch.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LinearValueBaseline {
    weights: Option<Vec<f64>>,
}

/// Writes φ(s, t) into `out`.
fn features(observation: &Point, t: usize, out: &mut Vec<f64>) {
    out.clear();
    if let Some(s) = observation.as_vector() {
        out.extend_from_slice(s);
        out.extend(s.iter().map(|x| x * x));
    }
    let u = t as f64 / TIME_SCALE;
    out.extend([u, u * u, u * u * u, 1.0]);
}

/// (S_j, t_j) for every step j of `batch`, in step order.
fn steps(batch: &Batch) -> impl Iterator<Item = (&Point, usize)> {
    batch
        .episodes()
        .iter()
        .flat_map(|e| e.observations.iter().take(e.actions.len()).zip(0..))
}

impl LinearValueBaseline {
    /// v̂ = 0, no fit yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// v̂(s, t).
    pub fn predict(&self, observation: &Point, t: usize) -> f64 {
        let Some(w) = &self.weights else {
            return 0.0;
        };
        let mut phi = Vec::with_capacity(w.len());
        features(observation, t, &mut phi);
        if phi.len() != w.len() {
            return 0.0;
        }
        phi.iter().zip(w).map(|(x, y)| x * y).sum()
    }

    /// Â_j = q̂_j − v̂(S_j, t_j) for every step of `batch`.
    pub fn advantages(&self, batch: &Batch) -> Vec<f64> {
        steps(batch)
            .zip(batch.returns_to_go())
            .map(|((s, t), q)| q - self.predict(s, t))
            .collect()
    }

    /// Refits w on `batch`'s steps and returns-to-go.
    pub fn fit(&mut self, batch: &Batch) {
        let mut phi = Vec::new();
        let (mut gram, mut moment) = (Vec::new(), Vec::new());
        for ((s, t), q) in steps(batch).zip(batch.returns_to_go()) {
            features(s, t, &mut phi);
            let n = phi.len();
            if gram.is_empty() {
                gram = vec![0.0; n * n];
                moment = vec![0.0; n];
            }
            for (i, xi) in phi.iter().enumerate() {
                moment[i] += xi * q;
                for (g, xj) in gram[i * n..(i + 1) * n].iter_mut().zip(&phi) {
                    *g += xi * xj;
                }
            }
        }
        let n = moment.len();
        if n == 0 {
            return;
        }
        (0..n).for_each(|i| gram[i * n + i] += RIDGE);
        let l = cholesky_with_ridge(&gram, n);
        let w = cholesky_solve(&l, n, &moment);
        if w.iter().all(|x| x.is_finite()) {
            self.weights = Some(w);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::rollout::Episode;

    fn vector_episode(states: &[f64], rewards: &[f64]) -> Episode {
        Episode {
            observations: states.iter().map(|&x| Point::Vector(vec![x])).collect(),
            actions: rewards.iter().map(|_| Point::Vector(vec![0.0])).collect(),
            rewards: rewards.to_vec(),
            terminal: false,
        }
    }

    #[test]
    fn the_fit_recovers_values_that_its_features_span() {
        // Rewards 2 at every step of 3-step episodes: q̂ = 6, 4, 2 at t = 0, 1, 2, which
        // (u, u², u³, 1) fit exactly (q̂ = 6 − 200u), whatever the states; the ridge shrinks
        // the large coefficient of u = t/100 by under 1% on these few steps.
        let batch = Batch::new(
            vec![
                vector_episode(&[0.5, -1.0, 2.0], &[2.0, 2.0, 2.0]),
                vector_episode(&[1.5, 0.3, -0.7], &[2.0, 2.0, 2.0]),
                vector_episode(&[-0.2, 0.9, 0.1], &[2.0, 2.0, 2.0]),
            ],
            1.0,
        )
        .unwrap();
        let mut baseline = LinearValueBaseline::new();
        assert_eq!(baseline.advantages(&batch), batch.returns_to_go());
        baseline.fit(&batch);
        for a in baseline.advantages(&batch) {
            assert!(a.abs() < 0.05, "{a}");
        }
        assert!((baseline.predict(&Point::Vector(vec![0.0]), 1) - 4.0).abs() < 0.05);
    }

    #[test]
    fn on_the_lds_the_fit_explains_most_of_the_returns_to_go() {
        use crate::domains::lds::{self, Lds};
        use crate::learn::batch::BatchSize;
        use crate::policies::features::{FeatureMap, FeatureSpec};
        use crate::policies::gaussian::GaussianLinearPolicy;
        // π_θ0 of `sec-lds`: the returns-to-go depend on the distance from the origin and on
        // the steps left, which (s, s², u, u², u³, 1) capture.
        let features = FeatureMap::new(&FeatureSpec::Identity { dim: 4 }).unwrap();
        let policy = GaussianLinearPolicy::zeros(features, &[0.0, 0.0], true).unwrap();
        let env = Lds::default();
        let collect = |first| {
            Batch::collect(
                &env,
                &policy,
                BatchSize::Steps(2000),
                lds::HORIZON,
                4,
                first,
            )
            .unwrap()
        };
        let (fit_on, next) = collect(0);
        let (held_out, _) = collect(next);
        let mut baseline = LinearValueBaseline::new();
        baseline.fit(&fit_on);
        let q = held_out.returns_to_go();
        let mean = q.iter().sum::<f64>() / q.len() as f64;
        let total: f64 = q.iter().map(|x| (x - mean).powi(2)).sum();
        let left: f64 = baseline.advantages(&held_out).iter().map(|a| a * a).sum();
        assert!(left < 0.5 * total, "R² = {}", 1.0 - left / total);
    }

    #[test]
    fn discrete_states_use_the_time_features_only() {
        let batch = Batch::new(
            vec![
                Episode::discrete(&[0, 1], &[0, 1], &[1.0, 3.0]),
                Episode::discrete(&[1, 0], &[1, 0], &[1.0, 3.0]),
            ],
            1.0,
        )
        .unwrap();
        let mut baseline = LinearValueBaseline::new();
        baseline.fit(&batch);
        // q̂ = 4 at t = 0 and 3 at t = 1 in both episodes, whatever the state.
        assert!((baseline.predict(&Point::Discrete(7), 0) - 4.0).abs() < 0.05);
        assert!((baseline.predict(&Point::Discrete(0), 1) - 3.0).abs() < 0.05);
    }
}
