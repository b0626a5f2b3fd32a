//! The weighted doubly robust estimator (Thomas & Brunskill, 2016a).
//!
//! # Formula
//! WDR(π_e, D) = Σ_{t=0}^{L−1} Σ_i (ρ_t^i / Σ_j ρ_t^j) γ^t δ_t^i + (1/m) Σ_i v̂(S_0^i, 0)
//! (Section 2.2.3.3), with δ as in [`super::dr`] and the normalisers of PDWIS (an ended
//! episode keeps its last weight and adds δ = 0).
//!
//! # Example
//! Two one-step episodes, v̂(S_0) = 1 and 3, ρ = 1 and 3, δ = 2 and −2:
//! (1·2 + 3·(−2)) / 4 + 2 = 1.
//! ```
//! use ripe::estimators::wdr::Wdr;
//! let mut wdr = Wdr::default();
//! wdr.add_episode(1.0, &[2.0], &[1.0], None, 1.0);
//! wdr.add_episode(3.0, &[-2.0], &[3.0], None, 1.0);
//! assert!((wdr.finish().unwrap().value - 1.0).abs() < 1e-12);
//! ```

use super::accumulate::{MeanVar, PerDecisionWeighted};
use super::{Batch, Estimate, discounted};

/// Running state of the WDR estimator.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Wdr {
    corrections: PerDecisionWeighted,
    baseline: MeanVar,
}

impl Wdr {
    /// Folds in complete episodes.
    pub fn update(&mut self, batch: &Batch<'_>) {
        let model = batch.model();
        let weights = batch.weights();
        for (i, r) in batch.episodes.ranges().enumerate() {
            let log_rho = weights.log_rho.as_ref().map(|l| &l[r.clone()]);
            self.add_episode(
                model.v0[i],
                &model.delta[r.clone()],
                &weights.rho[r],
                log_rho,
                batch.gamma,
            );
        }
    }

    /// Adds one episode: v̂(S_0, 0), its δ_t and its ρ_t (with ln ρ_t where ρ left f64's
    /// safe range).
    pub fn add_episode(
        &mut self,
        v0: f64,
        delta: &[f64],
        rho: &[f64],
        log_rho: Option<&[f64]>,
        gamma: f64,
    ) {
        self.baseline.add(v0);
        self.corrections
            .add_episode(rho, log_rho, discounted(delta, gamma));
    }

    /// Folds in `other`.
    pub fn merge(&mut self, other: &Wdr) {
        self.corrections.merge(&other.corrections);
        self.baseline.merge(&other.baseline);
    }

    /// The estimate, or `None` when every weight at t = 0 is zero.
    pub fn finish(&self) -> Option<Estimate> {
        Some(Estimate {
            value: self.corrections.finish()? + self.baseline.mean()?,
            std_error: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::EstimatorKind;
    use super::super::dr::tests::fixture;

    #[test]
    fn hand_computed() {
        // ρ = [2, 2 | .5 | 1, 2, 1], δ = [.5, −1 | 1 | 0, 2, −1], v̂(S_0) = [1, 2, 3].
        // t = 0: (2·.5 + .5·1 + 1·0) / 3.5 = 3/7; t = 1: (2·(−1) + 2·2) / 4.5 = 4/9;
        // t = 2: (1·(−1)) / 3.5 = −2/7. Sum 37/63; plus mean v̂ = 2: WDR = 163/63.
        assert!(
            (fixture().run(EstimatorKind::Wdr, 1.0).unwrap().value - 163.0 / 63.0).abs() < 1e-12
        );
    }
}
