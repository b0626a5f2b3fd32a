//! One episode's share of the behavior policy gradient: its estimate of v(π_e) written as an
//! offset plus importance-weighted terms, and the coefficient of each step's score ψ_i in the
//! gradient of the estimate's mean squared error.
//!
//! # Formula
//! Each estimator BPG adapts π_θ for is, for one episode H of T steps,
//! X = c + Σ_{t<T} ρ_t u_t, with ρ_t = Π_{j≤t} π_e(A_j|S_j) / π_θ(A_j|S_j):
//! - IS (Theorem 3.1): c = 0, u_{T−1} = g(H) = Σ_t γ^t R_t, every other u_t = 0;
//! - PDIS (Corollary C.1, Appendix C.1.4): c = 0, u_t = γ^t R_t;
//! - DR (Corollary 3.1, Section 3.4.1): c = v̂(S_0, 0), u_t = γ^t δ_t with
//!   δ_t = R_t − q̂(S_t, A_t, t) + γ v̂(S_{t+1}, t+1).
//!
//! With ψ_i = ∂ ln π_θ(A_i|S_i) / ∂θ, ∂ρ_t/∂θ = −ρ_t Σ_{i≤t} ψ_i, so Lemma C.1 gives
//! ∂ MSE / ∂θ = E[ X² Σ_i ψ_i − 2X Σ_t ρ_t u_t Σ_{i≤t} ψ_i ] = E[ Σ_i κ_i ψ_i ],
//! κ_i = X² − 2X Σ_{t≥i} ρ_t u_t.
//! For IS every κ_i = −X² = −IS², Theorem 3.1. Since E[Σ_i ψ_i] = 0, a constant b may be
//! subtracted from every κ_i (the baseline of Appendix F.1.3, b ≈ E\[κ_0\], which is E[−IS²]
//! for IS) without changing the expectation.
//!
//! # Example
//! One IS episode with ρ = [2, 1], rewards [1, 2], γ = 1: X = 1 · 3 = 3 and κ = [−9, −9].
//! ```
//! use ripe::learn::bpg::gradient::EpisodeTerms;
//! let terms = EpisodeTerms::is(vec![2.0, 1.0], &[1.0, 2.0], 1.0);
//! let (x, kappa) = terms.coefficients();
//! assert_eq!(x, 3.0);
//! assert_eq!(kappa, vec![-9.0, -9.0]);
//! ```

use crate::domains::env::Point;
use crate::estimators::{discounted, discounted_sum};
use crate::policies::Policy;

/// One episode's estimate X = c + Σ_t ρ_t u_t (see the module's formula).
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeTerms {
    /// c.
    pub offset: f64,
    /// ρ_t per step.
    pub rho: Vec<f64>,
    /// u_t per step.
    pub terms: Vec<f64>,
}

impl EpisodeTerms {
    /// The IS estimate ρ_{T−1} g(H).
    pub fn is(rho: Vec<f64>, rewards: &[f64], gamma: f64) -> Self {
        let mut terms = vec![0.0; rho.len()];
        if let Some(last) = terms.last_mut() {
            *last = discounted_sum(rewards, gamma);
        }
        EpisodeTerms {
            offset: 0.0,
            rho,
            terms,
        }
    }

    /// The PDIS estimate Σ_t ρ_t γ^t R_t.
    pub fn pdis(rho: Vec<f64>, rewards: &[f64], gamma: f64) -> Self {
        Self::dr(rho, 0.0, rewards, gamma)
    }

    /// The DR estimate v̂(S_0, 0) + Σ_t ρ_t γ^t δ_t (PDIS when v̂ = q̂ = 0, so δ_t = R_t).
    pub fn dr(rho: Vec<f64>, v0: f64, delta: &[f64], gamma: f64) -> Self {
        EpisodeTerms {
            offset: v0,
            rho,
            terms: discounted(delta, gamma).collect(),
        }
    }

    /// X.
    pub fn value(&self) -> f64 {
        self.offset
            + self
                .rho
                .iter()
                .zip(&self.terms)
                .map(|(r, u)| r * u)
                .sum::<f64>()
    }

    /// X and κ_i = X² − 2X Σ_{t≥i} ρ_t u_t for every step i.
    pub fn coefficients(&self) -> (f64, Vec<f64>) {
        let x = self.value();
        let mut kappa = vec![0.0; self.rho.len()];
        let mut tail = 0.0;
        for i in (0..kappa.len()).rev() {
            tail += self.rho[i] * self.terms[i];
            kappa[i] = x * x - 2.0 * x * tail;
        }
        (x, kappa)
    }
}

/// Adds Σ_i (κ_i − b) ψ_i of one episode's steps to `grad`, with ψ_i = ∂ ln π(A_i|S_i) / ∂θ of
/// `policy`; `scratch` has `policy.num_params()` entries.
pub fn add_score_terms(
    policy: &dyn Policy,
    steps: (&[Point], &[Point]),
    kappa: &[f64],
    baseline: f64,
    grad: &mut [f64],
    scratch: &mut [f64],
) {
    let (observations, actions) = steps;
    for ((o, a), &k) in observations.iter().zip(actions).zip(kappa) {
        policy.grad_log_prob(o, a, scratch);
        let c = k - baseline;
        for (g, s) in grad.iter_mut().zip(scratch.iter()) {
            *g += c * s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pdis_and_dr_coefficients_by_hand() {
        // PDIS: ρ = [2, 1], R = [1, 2], γ = 0.5: u = [1, 1], X = 2 + 1 = 3;
        // κ_1 = 9 − 6 · 1 = 3, κ_0 = 9 − 6 · 3 = −9.
        let (x, kappa) = EpisodeTerms::pdis(vec![2.0, 1.0], &[1.0, 2.0], 0.5).coefficients();
        assert_eq!((x, kappa), (3.0, vec![-9.0, 3.0]));
        // DR: v̂_0 = 1, δ = [1, 2], γ = 0.5 gives X = 4; κ_1 = 16 − 8 = 8, κ_0 = 16 − 24 = −8.
        let (x, kappa) = EpisodeTerms::dr(vec![2.0, 1.0], 1.0, &[1.0, 2.0], 0.5).coefficients();
        assert_eq!((x, kappa), (4.0, vec![-8.0, 8.0]));
        // An episode whose only reward is at its last step: IS and PDIS agree.
        let is = EpisodeTerms::is(vec![0.5, 4.0], &[0.0, 3.0], 1.0).coefficients();
        let pdis = EpisodeTerms::pdis(vec![0.5, 4.0], &[0.0, 3.0], 1.0).coefficients();
        assert_eq!(is, pdis);
        assert_eq!(is.1, vec![-144.0, -144.0]);
    }
}
