//! The model-based estimator.
//!
//! # Formula
//! MB(D) = (1/m) Σ_i v̂(S_0^i, 0): the value of π_e in the tabular model built from the same
//! data, averaged over the logged initial states (Section 2.2.3.2).
//!
//! # Example
//! ```
//! use ripe::estimators::mb::Mb;
//! let mut mb = Mb::default();
//! mb.add_initial_value(1.0);
//! mb.add_initial_value(3.0);
//! assert_eq!(mb.finish().unwrap().value, 2.0);
//! ```

use super::accumulate::MeanVar;
use super::{Batch, Estimate};

/// Running state of the MB estimator.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mb {
    values: MeanVar,
}

impl Mb {
    /// Folds in complete episodes.
    pub fn update(&mut self, batch: &Batch<'_>) {
        for &v in &batch.model().v0 {
            self.add_initial_value(v);
        }
    }

    /// Adds v̂(S_0, 0) of one episode.
    pub fn add_initial_value(&mut self, v0: f64) {
        self.values.add(v0);
    }

    /// Folds in `other`.
    pub fn merge(&mut self, other: &Mb) {
        self.values.merge(&other.values);
    }

    /// The estimate (no standard error: it ignores the model's own uncertainty).
    pub fn finish(&self) -> Option<Estimate> {
        Some(Estimate {
            value: self.values.mean()?,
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
        // v̂(S_0) = [1, 2, 3] -> 2.
        assert!((fixture().run(EstimatorKind::Mb, 1.0).unwrap().value - 2.0).abs() < 1e-12);
    }
}
