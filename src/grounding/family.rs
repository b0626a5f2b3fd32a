//! The policy families the GSL loop searches (Algorithm 5's π_θ, optimised by CMA-ES,
//! Section 7.4.1.1): θ ∈ ℝⁿ ↦ a policy, with the start θ₀ and CMA-ES's initial deviation of
//! each parameter.
//!
//! - [`nao_arm`]: the Arm Control task's linear policy (Section 7.4.1.2),
//!   a_t = W (x_t, x_{t−1}) + b, 10 parameters, as a Gaussian of a small fixed deviation
//!   [`ARM_EXPLORATION_STD`] so that the grounding data explore around the mean.

use crate::error::{Error, Result};
use crate::policies::Policy;
use crate::policies::features::FeatureMap;
use crate::policies::gaussian::GaussianLinearPolicy;
use crate::sim::nao_arm::ARM_JOINTS;

/// σ of the Arm Control policy's actions (rad): small against the arm's travel of π/4.
pub const ARM_EXPLORATION_STD: f64 = 0.005;
/// π₀ of the Arm Control task: the constant target (rad) on both shoulder pitches, 57° short
/// of hanging at π/2 and 12° short of the goal π/4 (Section 7.4.1.2 does not give its π₀).
pub const ARM_INITIAL_TARGET: f64 = 1.0;
/// CMA-ES's initial deviation of every Arm Control parameter.
pub const ARM_SIGMA: f64 = 0.1;

/// A family of policies of one class: a template whose parameters θ are replaced.
#[derive(Debug, Clone)]
pub struct PolicyFamily<P> {
    template: P,
    initial: Vec<f64>,
    sigma: Vec<f64>,
}

impl<P: Policy + Clone> PolicyFamily<P> {
    /// The family of `template`'s class, θ₀ its parameters, with CMA-ES deviations `sigma`
    /// (one per parameter).
    ///
    /// # Errors
    /// A usage error for a deviation count other than the parameters', or a deviation that is
    /// not positive and finite.
    pub fn new(template: P, sigma: Vec<f64>) -> Result<Self> {
        let initial = template.params();
        if sigma.len() != initial.len() {
            return Err(Error::usage(format!(
                "{} deviations for {} policy parameters",
                sigma.len(),
                initial.len()
            )));
        }
        if sigma.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(Error::usage(
                "every CMA-ES deviation must be positive and finite",
            ));
        }
        Ok(PolicyFamily {
            template,
            initial,
            sigma,
        })
    }

    /// θ₀.
    pub fn initial(&self) -> &[f64] {
        &self.initial
    }

    /// CMA-ES's initial deviation of each parameter.
    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }

    /// π_θ (`theta.len()` the parameters').
    pub fn policy(&self, theta: &[f64]) -> P {
        let mut p = self.template.clone();
        p.set_params(theta);
        p
    }
}

/// The Arm Control family: A ~ N(W (1, x_t, x_{t−1}), σ² I) on the observation
/// (x_t, x_{t−1}) of [`crate::sim::nao_arm`], θ = W row by row (per shoulder: the intercept
/// b, then the weights of L_t, R_t, L_{t−1}, R_{t−1}); θ₀ the constant target
/// [`ARM_INITIAL_TARGET`], deviations [`ARM_SIGMA`], σ = [`ARM_EXPLORATION_STD`].
pub fn nao_arm() -> PolicyFamily<GaussianLinearPolicy> {
    let joints = ARM_JOINTS.len();
    let rows: Vec<Vec<f64>> = (0..joints)
        .map(|_| {
            let mut row = vec![0.0; 2 * joints + 1];
            row[0] = ARM_INITIAL_TARGET;
            row
        })
        .collect();
    let template = GaussianLinearPolicy::new(
        FeatureMap::identity(2 * joints),
        &rows,
        &vec![ARM_EXPLORATION_STD.ln(); joints],
        false,
    )
    .expect("finite weights, one row and one deviation per shoulder");
    let n = template.num_params();
    PolicyFamily::new(template, vec![ARM_SIGMA; n]).expect("n positive deviations")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::env::Point;

    #[test]
    fn the_arm_family_has_ten_parameters_and_maps_them_to_the_mean() {
        let family = nao_arm();
        assert_eq!(family.initial().len(), 10);
        // θ: left row (0.5, 1, 0, 0, 0), right row (0, 0, 0, 0, 2) on x = (0.1, 0.2, 0.3, 0.4):
        // μ = (0.5 + 0.1, 2 · 0.4) = (0.6, 0.8).
        let mut theta = vec![0.0; 10];
        theta[0] = 0.5;
        theta[1] = 1.0;
        theta[9] = 2.0;
        let p = family.policy(&theta);
        let mut mu = [0.0; 2];
        assert!(p.mean(&Point::Vector(vec![0.1, 0.2, 0.3, 0.4]), &mut mu));
        assert!((mu[0] - 0.6).abs() < 1e-12 && (mu[1] - 0.8).abs() < 1e-12);
        assert_eq!(family.policy(family.initial()).params(), family.initial());
        assert!(PolicyFamily::new(p.clone(), vec![0.1; 3]).is_err());
        assert!(PolicyFamily::new(p, vec![0.0; 10]).is_err());
    }
}
