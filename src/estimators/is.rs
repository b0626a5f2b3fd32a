//! Trajectory-wise importance sampling (the dissertation's IS, also called OIS).
//!
//! # Formula
//! IS(π_e, D) = (1/m) Σ_i ρ_{L−1}^i g(H_i), with ρ_{L−1}^i = Π_t π_e(A_t|S_t)/π_b(A_t|S_t)
//! the full-trajectory weight (frozen at the last step of an episode shorter than L) and
//! g(H) = Σ_t γ^t R_t (Section 2.2.3.1).
//!
//! # Example
//! Weights 2, 0.5, 1 and returns 3, 4, −1: IS = (6 + 2 − 1) / 3 = 7/3.
//! ```
//! use ripe::estimators::is::Is;
//! let mut is = Is::default();
//! for (w, g) in [(2.0, 3.0), (0.5, 4.0), (1.0, -1.0)] {
//!     is.add(w, g);
//! }
//! assert!((is.finish().unwrap().value - 7.0 / 3.0).abs() < 1e-12);
//! ```

use super::accumulate::MeanVar;
use super::{Batch, Estimate, discounted_sum};

/// Running state of the IS estimator.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Is {
    terms: MeanVar,
}

impl Is {
    /// Folds in complete episodes.
    pub fn update(&mut self, batch: &Batch<'_>) {
        let rewards = batch.episodes.steps.reward;
        let rho = &batch.weights().rho;
        for r in batch.episodes.ranges() {
            let g = discounted_sum(&rewards[r.clone()], batch.gamma);
            self.add(rho[r.end - 1], g);
        }
    }

    /// Adds one episode with full weight `w` and return `g`.
    pub fn add(&mut self, w: f64, g: f64) {
        self.terms.add(w * g);
    }

    /// Folds in `other`.
    pub fn merge(&mut self, other: &Is) {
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

    #[test]
    fn hand_computed() {
        // Episode 1: (r, π_e, π_b) = (1, .5, .25), (2, .5, .5): ρ = [2, 2], g = 3.
        // Episode 2: (4, .25, .5): ρ = [.5], g = 4.
        // Episode 3: (0, .5, .5), (1, 1, .5), (−2, .2, .4): ρ = [1, 2, 1], g = −1.
        // IS = (2·3 + .5·4 + 1·(−1)) / 3 = 7/3.
        let f = Fixture::new(&[
            &[(1.0, 0.5, 0.25), (2.0, 0.5, 0.5)],
            &[(4.0, 0.25, 0.5)],
            &[(0.0, 0.5, 0.5), (1.0, 1.0, 0.5), (-2.0, 0.2, 0.4)],
        ]);
        let e = f.run(EstimatorKind::Is, 1.0).unwrap();
        assert!((e.value - 7.0 / 3.0).abs() < 1e-12);
        // Terms 6, 2, −1: s² = ((6−7/3)² + (2−7/3)² + (−1−7/3)²) / 2 = 37/3; se = sqrt(37/9).
        assert!((e.std_error.unwrap() - (37.0f64 / 9.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn empty_and_zero_weight() {
        let f = Fixture::new(&[]);
        assert!(f.run(EstimatorKind::Is, 1.0).is_none());
        // A zero weight is a defined IS estimate of 0.
        let f = Fixture::new(&[&[(5.0, 0.0, 0.5)]]);
        assert_eq!(f.run(EstimatorKind::Is, 1.0).unwrap().value, 0.0);
    }
}
