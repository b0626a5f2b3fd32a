//! On-policy Monte Carlo: the average return.
//!
//! # Formula
//! MC(D) = (1/m) Σ_i g(H_i), g(H) = Σ_{t=0}^{L−1} γ^t R_t (Section 2.2.3.1). It estimates
//! v(π_e) only when the log was collected with π_e; otherwise it is v(π_b).
//!
//! # Example
//! Returns 3, 4 and −1 average to 2:
//! ```
//! use ripe::estimators::on_policy_mc::OnPolicyMc;
//! let mut mc = OnPolicyMc::default();
//! for g in [3.0, 4.0, -1.0] {
//!     mc.add_return(g);
//! }
//! assert_eq!(mc.finish().unwrap().value, 2.0);
//! ```

use super::accumulate::MeanVar;
use super::{Batch, Estimate, discounted_sum};

/// Running state of the on-policy Monte Carlo estimator.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OnPolicyMc {
    returns: MeanVar,
}

impl OnPolicyMc {
    /// Folds in complete episodes.
    pub fn update(&mut self, batch: &Batch<'_>) {
        let rewards = batch.episodes.steps.reward;
        for r in batch.episodes.ranges() {
            self.add_return(discounted_sum(&rewards[r], batch.gamma));
        }
    }

    /// Adds one episode's return g(H).
    pub fn add_return(&mut self, g: f64) {
        self.returns.add(g);
    }

    /// Folds in `other`.
    pub fn merge(&mut self, other: &OnPolicyMc) {
        self.returns.merge(&other.returns);
    }

    /// The average return and its standard error.
    pub fn finish(&self) -> Option<Estimate> {
        Some(Estimate {
            value: self.returns.mean()?,
            std_error: self.returns.std_error(),
        })
    }
}
