//! Per-decision weighted importance sampling.
//!
//! # Formula
//! PDWIS(π_e, D) = Σ_{t=0}^{L−1} Σ_i (ρ_t^i / Σ_j ρ_t^j) γ^t R_t^i (Section 2.2.3.1), where
//! an episode that ended at T < t keeps ρ_T^i in the normaliser and contributes R_t = 0.
//! Undefined (`None`) when every weight at t = 0 is zero.
//!
//! # Example
//! Episode 1: ρ = (1, 2), R = (1, 1); episode 2: ρ = (1), R = (3). t = 0: (1 + 3)/2 = 2;
//! t = 1: (2·1)/(2 + 1) = 2/3 (episode 2's frozen weight 1 counts). PDWIS = 8/3.
//! ```
//! use ripe::estimators::pdwis::Pdwis;
//! let mut p = Pdwis::default();
//! p.add_episode(&[1.0, 1.0], &[1.0, 2.0], None, 1.0);
//! p.add_episode(&[3.0], &[1.0], None, 1.0);
//! assert!((p.finish().unwrap().value - 8.0 / 3.0).abs() < 1e-12);
//! ```

use super::accumulate::PerDecisionWeighted;
use super::{Batch, Estimate, discounted};

/// Running state of the PDWIS estimator.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pdwis {
    acc: PerDecisionWeighted,
}

impl Pdwis {
    /// Folds in complete episodes.
    pub fn update(&mut self, batch: &Batch<'_>) {
        let rewards = batch.episodes.steps.reward;
        let weights = batch.weights();
        for r in batch.episodes.ranges() {
            let log_rho = weights.log_rho.as_ref().map(|l| &l[r.clone()]);
            self.add_episode(&rewards[r.clone()], &weights.rho[r], log_rho, batch.gamma);
        }
    }

    /// Adds one episode's rewards and ρ_t (with ln ρ_t where ρ left f64's safe range).
    pub fn add_episode(
        &mut self,
        rewards: &[f64],
        rho: &[f64],
        log_rho: Option<&[f64]>,
        gamma: f64,
    ) {
        self.acc
            .add_episode(rho, log_rho, discounted(rewards, gamma));
    }

    /// Folds in `other`.
    pub fn merge(&mut self, other: &Pdwis) {
        self.acc.merge(&other.acc);
    }

    /// The estimate, or `None` when undefined.
    pub fn finish(&self) -> Option<Estimate> {
        Some(Estimate {
            value: self.acc.finish()?,
            std_error: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::EstimatorKind;
    use super::super::testing::Fixture;

    #[test]
    fn hand_computed() {
        // ρ = [2, 2 | .5 | 1, 2, 1], R = [1, 2 | 4 | 0, 1, −2], γ = 1.
        // t = 0: (2·1 + .5·4 + 1·0) / (2 + .5 + 1) = 4 / 3.5 = 8/7.
        // t = 1: (2·2 + 2·1) / (2 + 2 + .5 frozen) = 6 / 4.5 = 4/3.
        // t = 2: (1·(−2)) / (1 + 2 + .5 frozen) = −4/7.
        // PDWIS = 8/7 + 4/3 − 4/7 = 40/21.
        let f = Fixture::new(&[
            &[(1.0, 0.5, 0.25), (2.0, 0.5, 0.5)],
            &[(4.0, 0.25, 0.5)],
            &[(0.0, 0.5, 0.5), (1.0, 1.0, 0.5), (-2.0, 0.2, 0.4)],
        ]);
        assert!((f.run(EstimatorKind::Pdwis, 1.0).unwrap().value - 40.0 / 21.0).abs() < 1e-12);
    }

    #[test]
    fn all_zero_weights_are_undefined() {
        let f = Fixture::new(&[&[(5.0, 0.0, 0.5), (1.0, 0.5, 0.5)]]);
        assert!(f.run(EstimatorKind::Pdwis, 1.0).is_none());
    }
}
