//! Per-decision importance sampling (Precup et al., 2000).
//!
//! # Formula
//! PDIS(π_e, D) = (1/m) Σ_i Σ_{t=0}^{L−1} ρ_t^i γ^t R_t^i (Section 2.2.3.1), with R_t = 0
//! after an episode ends.
//!
//! # Example
//! One episode, ρ = [2, 1], R = [1, 3], γ = 1: PDIS = 2·1 + 1·3 = 5.
//! ```
//! use ripe::estimators::pdis::Pdis;
//! let mut pdis = Pdis::default();
//! pdis.add_episode(&[1.0, 3.0], &[2.0, 1.0], 1.0);
//! assert_eq!(pdis.finish().unwrap().value, 5.0);
//! ```

use super::accumulate::MeanVar;
use super::{Batch, Estimate, discounted_weighted_sum};

/// Running state of the PDIS estimator.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pdis {
    terms: MeanVar,
}

impl Pdis {
    /// Folds in complete episodes.
    pub fn update(&mut self, batch: &Batch<'_>) {
        let rewards = batch.episodes.steps.reward;
        let rho = &batch.weights().rho;
        for r in batch.episodes.ranges() {
            self.add_episode(&rewards[r.clone()], &rho[r], batch.gamma);
        }
    }

    /// Adds one episode's rewards and weights ρ_t.
    pub fn add_episode(&mut self, rewards: &[f64], rho: &[f64], gamma: f64) {
        self.terms.add(discounted_weighted_sum(rewards, rho, gamma));
    }

    /// Folds in `other`.
    pub fn merge(&mut self, other: &Pdis) {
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
mod tests {
    use super::super::EstimatorKind;
    use super::super::testing::Fixture;

    fn fixture() -> Fixture {
        Fixture::new(&[
            &[(1.0, 0.5, 0.25), (2.0, 0.5, 0.5)],
            &[(4.0, 0.25, 0.5)],
            &[(0.0, 0.5, 0.5), (1.0, 1.0, 0.5), (-2.0, 0.2, 0.4)],
        ])
    }

    #[test]
    fn hand_computed() {
        // ρ = [2, 2 | .5 | 1, 2, 1], R = [1, 2 | 4 | 0, 1, −2].
        // γ = 1: terms 2 + 4 = 6, 2, 0 + 2 − 2 = 0 -> 8/3.
        assert!((fixture().run(EstimatorKind::Pdis, 1.0).unwrap().value - 8.0 / 3.0).abs() < 1e-12);
        // γ = .5: 2 + .5·4 = 4, 2, .5·2 − .25·2 = .5 -> 6.5 / 3.
        assert!((fixture().run(EstimatorKind::Pdis, 0.5).unwrap().value - 6.5 / 3.0).abs() < 1e-12);
    }
}
