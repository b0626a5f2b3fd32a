//! The doubly robust estimator (Jiang & Li, 2016; Thomas & Brunskill, 2016a).
//!
//! # Formula
//! DR(π_e, D) = (1/m) Σ_i [ v̂(S_0^i, 0) + Σ_{t=0}^{L−1} ρ_t^i γ^t δ_t^i ],
//! δ_t = R_t − q̂(S_t, A_t, t) + γ v̂(S_{t+1}, t+1) (Section 2.2.3.3), with q̂ and v̂ the
//! tabular model's values under π_e ([`crate::models::tabular`]) and δ_t = 0 after an
//! episode ends. On-policy it is the advantage-sum estimator (ASE).
//!
//! # Example
//! One episode, v̂(S_0) = 1, ρ = [2, 1], δ = [.5, −1], γ = 1: DR = 1 + 1 − 1 = 1.
//! ```
//! use ripe::estimators::dr::Dr;
//! let mut dr = Dr::default();
//! dr.add_episode(1.0, &[0.5, -1.0], &[2.0, 1.0], 1.0);
//! assert_eq!(dr.finish().unwrap().value, 1.0);
//! ```

use super::accumulate::MeanVar;
use super::{Batch, Estimate, discounted_weighted_sum};

/// Running state of the DR estimator.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Dr {
    terms: MeanVar,
}

impl Dr {
    /// Folds in complete episodes.
    pub fn update(&mut self, batch: &Batch<'_>) {
        let model = batch.model();
        let rho = &batch.weights().rho;
        for (i, r) in batch.episodes.ranges().enumerate() {
            self.add_episode(model.v0[i], &model.delta[r.clone()], &rho[r], batch.gamma);
        }
    }

    /// Adds one episode: v̂(S_0, 0), its δ_t and its ρ_t.
    pub fn add_episode(&mut self, v0: f64, delta: &[f64], rho: &[f64], gamma: f64) {
        self.terms
            .add(v0 + discounted_weighted_sum(delta, rho, gamma));
    }

    /// Folds in `other`.
    pub fn merge(&mut self, other: &Dr) {
        self.terms.merge(&other.terms);
    }

    /// The estimate and its standard error.
    pub fn finish(&self) -> Option<Estimate> {
        Some(Estimate {
            value: self.terms.mean()?,
            std_error: self.terms.std_error(),
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::super::EstimatorKind;
    use super::super::testing::Fixture;

    pub(crate) fn fixture() -> Fixture {
        // The fixture of is.rs with model terms δ = [.5, −1 | 1 | 0, 2, −1], v̂(S_0) = [1, 2, 3].
        Fixture::new(&[
            &[(1.0, 0.5, 0.25), (2.0, 0.5, 0.5)],
            &[(4.0, 0.25, 0.5)],
            &[(0.0, 0.5, 0.5), (1.0, 1.0, 0.5), (-2.0, 0.2, 0.4)],
        ])
        .with_model(vec![0.5, -1.0, 1.0, 0.0, 2.0, -1.0], vec![1.0, 2.0, 3.0])
    }

    #[test]
    fn hand_computed() {
        // ρ = [2, 2 | .5 | 1, 2, 1]. Episode terms: 1 + 2·.5 − 2·1 = 0; 2 + .5·1 = 2.5;
        // 3 + 0 + 2·2 − 1·1 = 6. DR = 8.5 / 3 = 17/6.
        assert!((fixture().run(EstimatorKind::Dr, 1.0).unwrap().value - 17.0 / 6.0).abs() < 1e-12);
    }
}
