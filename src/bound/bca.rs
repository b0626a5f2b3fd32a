//! The bias-corrected and accelerated (BCa) bootstrap of Efron (1987), which Thomas et al.
//! (2015b) use for their importance-sampling bounds (Section 8.3, footnote 30): the
//! percentile bound of Algorithm 6 read at an adjusted level.
//!
//! # Formula
//! θ̂ the full-sample estimate, θ*_1..θ*_b the resample estimates, θ_(i) the estimate without
//! episode i and θ_(·) their mean (the jackknife):
//! - bias correction z₀ = Φ⁻¹((#{θ*_k < θ̂} + #{θ*_k = θ̂}/2) / b) (ties count half);
//! - acceleration a = Σ_i (θ_(·) − θ_(i))³ / (6 (Σ_i (θ_(·) − θ_(i))²)^{3/2});
//! - level α ↦ α' = Φ(z₀ + (z₀ + z_α) / (1 − a (z₀ + z_α))), z_α = Φ⁻¹(α).
//!
//! The lower bound is the percentile bound at level α' for α = δ (δ/2 two-sided); the upper
//! one mirrors it at α = 1 − δ/2. With z₀ = a = 0 it is Algorithm 6.

use serde::Serialize;

use super::concentration::Interval;
use super::dist::{normal_cdf, normal_quantile};
use super::percentile::rank;
use crate::error::{Error, Result};

/// The BCa adjustments z₀ and a.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Adjustment {
    /// The bias correction z₀.
    pub z0: f64,
    /// The acceleration a.
    pub a: f64,
}

impl Adjustment {
    /// z₀ from the ascending resample estimates and θ̂, a from the jackknife estimates.
    ///
    /// # Errors
    /// A usage error when every resample lies on one side of θ̂ (z₀ = ±∞), or a
    /// leave-one-out estimate is undefined.
    pub fn new(sorted: &[f64], estimate: f64, jackknife: &[Option<f64>]) -> Result<Self> {
        let below = sorted.partition_point(|&v| v < estimate);
        let ties = sorted[below..].partition_point(|&v| v <= estimate);
        let share = (below as f64 + ties as f64 / 2.0) / sorted.len() as f64;
        if share <= 0.0 || share >= 1.0 {
            return Err(Error::usage(
                "BCa is undefined here: every bootstrap estimate lies on one side of the estimate",
            ));
        }
        let loo: Vec<f64> = jackknife
            .iter()
            .copied()
            .collect::<Option<_>>()
            .ok_or_else(|| {
                Error::usage(
                    "BCa is undefined here: leaving out an episode leaves every weight zero",
                )
            })?;
        let mean = loo.iter().sum::<f64>() / loo.len() as f64;
        let (s2, s3) = loo.iter().fold((0.0, 0.0), |(s2, s3), &v| {
            let d = mean - v;
            (s2 + d * d, s3 + d * d * d)
        });
        let a = if s2 > 0.0 {
            s3 / (6.0 * s2.powf(1.5))
        } else {
            0.0
        };
        Ok(Adjustment {
            z0: normal_quantile(share),
            a,
        })
    }

    /// α' for the nominal level α.
    pub fn level(&self, alpha: f64) -> f64 {
        let z = self.z0 + normal_quantile(alpha);
        normal_cdf(self.z0 + z / (1.0 - self.a * z))
    }

    /// The BCa bound from the ascending estimates `sorted`.
    pub fn interval(&self, sorted: &[f64], delta: f64, two_sided: bool) -> Interval {
        let b = sorted.len();
        let low = if two_sided { delta / 2.0 } else { delta };
        let lower = sorted[rank(self.level(low), b) - 1];
        let upper = two_sided.then(|| sorted[b - rank(1.0 - self.level(1.0 - delta / 2.0), b)]);
        Interval { lower, upper }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bound::percentile::percentile;

    #[test]
    fn without_bias_or_skew_it_is_the_percentile_bound() {
        // 0..=100 around θ̂ = 50 (z₀ = Φ⁻¹(0.5) = 0), symmetric jackknife (a = 0).
        let v: Vec<f64> = (0..=100).map(f64::from).collect();
        let adj = Adjustment::new(&v, 50.0, &[Some(1.0), Some(-1.0)]).unwrap();
        assert!(adj.z0.abs() < 1e-6 && adj.a == 0.0, "{adj:?}");
        assert_eq!(adj.interval(&v, 0.1, true), percentile(&v, 0.1, true));
        assert_eq!(adj.interval(&v, 0.05, false), percentile(&v, 0.05, false));
    }

    #[test]
    fn hand_computed_adjustment() {
        // 10 resamples 1..=10, θ̂ = 3: 2 below, 1 tie → share 0.25, z₀ = Φ⁻¹(0.25) = −0.6744898.
        // Jackknife [0, 0, 3]: mean 1, d = [1, 1, −2], Σd² = 6, Σd³ = −6,
        // a = −6 / (6·6^{3/2}) = −0.0680414.
        let v: Vec<f64> = (1..=10).map(f64::from).collect();
        let adj = Adjustment::new(&v, 3.0, &[Some(0.0), Some(0.0), Some(3.0)]).unwrap();
        assert!((adj.z0 + 0.674_489_8).abs() < 1e-6, "{adj:?}");
        assert!((adj.a + 0.068_041_4).abs() < 1e-6, "{adj:?}");
        // α = 0.3: z = z₀ + z_α = −0.6744898 − 0.5244005 = −1.1988903;
        // 1 − a z = 1 − 0.0815742 = 0.9184258; z₀ + z/(1 − a z) = −0.6744898 − 1.3053751
        // = −1.9798649; Φ(−1.9798649) = 0.0238594.
        assert!(
            (adj.level(0.3) - 0.023_859_4).abs() < 1e-6,
            "{}",
            adj.level(0.3)
        );
    }

    #[test]
    fn one_sided_distributions_are_refused() {
        let v = [1.0, 2.0, 3.0];
        assert!(Adjustment::new(&v, 0.5, &[Some(0.0), Some(1.0)]).is_err());
        assert!(Adjustment::new(&v, 2.0, &[None, Some(1.0)]).is_err());
    }
}
