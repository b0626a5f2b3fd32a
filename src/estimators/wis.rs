//! Weighted importance sampling.
//!
//! # Formula
//! WIS(π_e, D) = Σ_i (ρ_{L−1}^i / Σ_j ρ_{L−1}^j) g(H_i) (Section 2.2.3.1), computed with the
//! weights in log scale so it is unchanged by any common scaling of the weights. Undefined
//! (`None`) when every weight is 0.
//!
//! # Example
//! w = [1, 3], g = [2, 4] → WIS = (1·2 + 3·4)/(1 + 3) = 3.5:
//! ```
//! use ripe::estimators::wis::Wis;
//! let mut wis = Wis::default();
//! wis.add(1f64.ln(), 2.0);
//! wis.add(3f64.ln(), 4.0);
//! assert!((wis.finish().unwrap().value - 3.5).abs() < 1e-12);
//! ```

use super::accumulate::WeightedSum;
use super::{Batch, Estimate, discounted_sum};

/// Running state of the WIS estimator.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Wis {
    sum: WeightedSum,
}

impl Wis {
    /// Folds in complete episodes.
    pub fn update(&mut self, batch: &Batch<'_>) {
        let rewards = batch.episodes.steps.reward;
        let weights = batch.weights();
        for r in batch.episodes.ranges() {
            let g = discounted_sum(&rewards[r.clone()], batch.gamma);
            self.add(weights.log_rho_at(r.end - 1), g);
        }
    }

    /// Adds one episode with full weight exp(`log_w`) and return `g`.
    pub fn add(&mut self, log_w: f64, g: f64) {
        self.sum.add_log(log_w, g);
    }

    /// Folds in `other`.
    pub fn merge(&mut self, other: &Wis) {
        self.sum.merge(&other.sum);
    }

    /// The estimate, or `None` when every weight is zero.
    pub fn finish(&self) -> Option<Estimate> {
        Some(Estimate {
            value: self.sum.ratio()?,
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
        // The fixture of is.rs: weights 2, .5, 1; returns 3, 4, −1.
        // WIS = (6 + 2 − 1) / (2 + .5 + 1) = 7 / 3.5 = 2.
        let f = Fixture::new(&[
            &[(1.0, 0.5, 0.25), (2.0, 0.5, 0.5)],
            &[(4.0, 0.25, 0.5)],
            &[(0.0, 0.5, 0.5), (1.0, 1.0, 0.5), (-2.0, 0.2, 0.4)],
        ]);
        assert!((f.run(EstimatorKind::Wis, 1.0).unwrap().value - 2.0).abs() < 1e-12);
    }

    #[test]
    fn all_zero_weights_are_undefined() {
        let f = Fixture::new(&[&[(5.0, 0.0, 0.5)], &[(1.0, 0.0, 0.5)]]);
        assert!(f.run(EstimatorKind::Wis, 1.0).is_none());
    }

    #[test]
    fn tiny_weights_do_not_underflow() {
        // 1200 steps of ratio 1/2 in one episode and 1200 of ratio 1/4 in another: both
        // weights underflow f64 (2^-1200, 2^-2400), their ratio does not.
        // WIS = (2^-1200·1 + 2^-2400·0) / (2^-1200 + 2^-2400) ≈ 1.
        let a: Vec<(f64, f64, f64)> = (0..1200)
            .map(|t| (if t == 0 { 1.0 } else { 0.0 }, 0.25, 0.5))
            .collect();
        let b: Vec<(f64, f64, f64)> = (0..1200).map(|_| (0.0, 0.125, 0.5)).collect();
        let f = Fixture::new(&[&a, &b]);
        let e = f.run(EstimatorKind::Wis, 1.0).unwrap();
        assert!((e.value - 1.0).abs() < 1e-12, "{e:?}");
    }
}
