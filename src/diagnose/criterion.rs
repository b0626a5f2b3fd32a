//! The evidence for an effect: Schwarz's BIC and Akaike's AIC of the fit with the effect
//! against the model without it, under Gaussian residuals of unknown variance.
//!
//! # Formula
//! With n residuals and the variance at its maximum-likelihood value RSS/n,
//! −2 ln L = n·ln(RSS/n) + const, so BIC = n·ln(RSS/n) + k·ln n and AIC = n·ln(RSS/n) + 2k,
//! k the effect's parameter count (the model without it has none of its own). ΔBIC = BIC
//! without − BIC with: positive favours the effect; above 10 is "very strong" evidence on
//! Kass & Raftery's (1995) scale.

use serde::Serialize;

/// The smallest mean square treated as distinct from zero (exact replays give RSS = 0).
const MIN_MEAN_SQUARE: f64 = 1e-30;

/// How much better a model with an effect explains the residuals than one without.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Evidence {
    /// Residuals compared.
    pub n: usize,
    /// The effect's parameter count.
    pub k: usize,
    /// RSS without the effect.
    pub rss_without: f64,
    /// RSS with the fitted effect.
    pub rss_with: f64,
    /// BIC without − BIC with.
    pub delta_bic: f64,
    /// AIC without − AIC with.
    pub delta_aic: f64,
}

impl Evidence {
    /// The evidence of a `k`-parameter effect that takes the RSS of `n` residuals from
    /// `rss_without` to `rss_with`.
    pub fn new(n: usize, k: usize, rss_without: f64, rss_with: f64) -> Evidence {
        let nf = n.max(1) as f64;
        let fit = |rss: f64| nf * (rss / nf).max(MIN_MEAN_SQUARE).ln();
        let gain = fit(rss_without) - fit(rss_with);
        Evidence {
            n,
            k,
            rss_without,
            rss_with,
            delta_bic: gain - k as f64 * nf.ln(),
            delta_aic: gain - 2.0 * k as f64,
        }
    }
}

/// The least noise level (rad/s or the variable's unit) a model is taken to have: a
/// simulator without noise replays exactly, and its likelihood of any spread is zero.
pub const NOISE_FLOOR: f64 = 1e-6;

impl Evidence {
    /// The evidence of a `k`-parameter noise effect that leaves the predictions, and the RSS of
    /// the `n` residuals, as they are but sets their standard deviation from `sigma_without`
    /// (floored at [`NOISE_FLOOR`]) to `sigma_with`.
    ///
    /// # Formula
    /// −2 ln L(σ) = n·ln σ² + RSS/σ² + const for Gaussian residuals of standard deviation σ;
    /// ΔBIC = −2 ln L(σ_without) + 2 ln L(σ_with) − k·ln n, and ΔAIC with 2k.
    pub fn noise(n: usize, k: usize, rss: f64, sigma_without: f64, sigma_with: f64) -> Evidence {
        let nf = n.max(1) as f64;
        let fit = |sigma: f64| {
            let v = sigma.max(NOISE_FLOOR).powi(2);
            nf * v.ln() + rss / v
        };
        let gain = fit(sigma_without) - fit(sigma_with);
        Evidence {
            n,
            k,
            rss_without: rss,
            rss_with: rss,
            delta_bic: gain - k as f64 * nf.ln(),
            delta_aic: gain - 2.0 * k as f64,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_criteria_are_hand_computed() {
        // n = 100, RSS 4 → 1: gain = 100·ln 4 = 138.63; BIC penalty 2·ln 100 = 9.21.
        let e = Evidence::new(100, 2, 4.0, 1.0);
        assert!((e.delta_bic - (100.0 * 4f64.ln() - 2.0 * 100f64.ln())).abs() < 1e-9);
        assert!((e.delta_aic - (100.0 * 4f64.ln() - 4.0)).abs() < 1e-9);
        // No improvement: only the penalty.
        let none = Evidence::new(50, 1, 2.0, 2.0);
        assert!((none.delta_bic + 50f64.ln()).abs() < 1e-12);
        // Exact replays on both sides are no evidence either.
        assert!(Evidence::new(10, 1, 0.0, 0.0).delta_bic < 0.0);
    }

    #[test]
    fn the_noise_criterion_is_hand_computed() {
        // n = 100 residuals of RSS 1 (σ̂ = 0.1) against a model of σ = 0.2:
        // −2 ln L(0.2) = 100·ln 0.04 + 1/0.04, −2 ln L(0.1) = 100·ln 0.01 + 1/0.01.
        let e = Evidence::noise(100, 1, 1.0, 0.2, 0.1);
        let gain = (100.0 * 0.04f64.ln() + 25.0) - (100.0 * 0.01f64.ln() + 100.0);
        assert!((e.delta_bic - (gain - 100f64.ln())).abs() < 1e-9);
        assert!((e.delta_aic - (gain - 2.0)).abs() < 1e-9);
        assert_eq!((e.rss_without, e.rss_with), (1.0, 1.0));
        // The model's own noise level is no evidence; a noiseless model against spread is.
        assert!(Evidence::noise(100, 1, 1.0, 0.1, 0.1).delta_bic < 0.0);
        assert!(Evidence::noise(100, 1, 1.0, 0.0, 0.1).delta_bic > 1e6);
    }
}
