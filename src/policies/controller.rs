//! A Gaussian around a hand-coded controller: A ~ N(π_d(s), diag σ²), the policy class of the
//! cliff world's π_e and π_b (Appendix F.4.2: π_e = N(π_d(s), 0.5²I), π_b = N(π_d(s), I)).
//!
//! # Formula
//! π(a|s) = Π_j N(a_j; π_d(s)_j, σ_j²), σ_j = exp(λ_j); θ = λ (the controller has no
//! parameters), ∂ ln π / ∂λ_j = (a_j − π_d(s)_j)² / σ_j² − 1.

use serde::{Deserialize, Serialize};

use super::Policy;
use super::gaussian::{DiagNormal, sample_gaussian};
use crate::domains::cliff_world::CliffWorld;
use crate::domains::env::{EnvRng, Point};
use crate::policy::PolicySpec;

/// The hand-coded controllers a policy file can name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Controller {
    /// [`CliffWorld::default_action`], the cliff world's π_d.
    CliffWorld,
}

impl Controller {
    /// π_d(s) into `out` (two coordinates).
    fn act(self, s: &[f64], out: &mut [f64]) {
        match self {
            Controller::CliffWorld => out.copy_from_slice(&CliffWorld::default_action(s)),
        }
    }

    /// Length of the action vector.
    fn dim(self) -> usize {
        match self {
            Controller::CliffWorld => 2,
        }
    }
}

/// A ~ N(π_d(s), diag exp(2λ)).
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianControllerPolicy {
    controller: Controller,
    noise: DiagNormal,
}

impl GaussianControllerPolicy {
    /// The policy around `controller` with λ = `log_std`.
    ///
    /// # Errors
    /// A description of a `log_std` of the wrong length or with non-finite entries.
    pub fn new(controller: Controller, log_std: &[f64]) -> Result<Self, String> {
        let noise = DiagNormal::new(log_std)?;
        if noise.dim() != controller.dim() {
            return Err(format!(
                "log_std has {} entries, the controller acts in {} dimensions",
                noise.dim(),
                controller.dim()
            ));
        }
        Ok(GaussianControllerPolicy { controller, noise })
    }

    fn mean(&self, observation: &Point) -> Option<[f64; 2]> {
        let s = observation.as_vector()?;
        let mut mu = [0.0; 2];
        self.controller.act(s, &mut mu);
        Some(mu)
    }
}

impl Policy for GaussianControllerPolicy {
    fn num_params(&self) -> usize {
        self.noise.dim()
    }

    fn params(&self) -> Vec<f64> {
        self.noise.log_std().to_vec()
    }

    fn set_params(&mut self, params: &[f64]) {
        self.noise.set_log_std(params);
    }

    fn prob(&self, observation: &Point, action: &Point) -> f64 {
        self.log_prob(observation, action).exp()
    }

    fn log_prob(&self, observation: &Point, action: &Point) -> f64 {
        match (self.mean(observation), action.as_vector()) {
            (Some(mu), Some(a)) if a.len() == mu.len() => self.noise.log_density(a, &mu),
            _ => f64::NAN,
        }
    }

    fn grad_log_prob(&self, observation: &Point, action: &Point, grad: &mut [f64]) {
        grad.fill(f64::NAN);
        if let (Some(mut mu), Some(a)) = (self.mean(observation), action.as_vector())
            && a.len() == mu.len()
        {
            self.noise.grad(a, &mut mu, Some(grad));
        }
    }

    fn sample(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point) {
        self.sample_with_prob(observation, rng, out);
    }

    fn sample_with_prob(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point) -> f64 {
        let mu = self.mean(observation);
        sample_gaussian(&self.noise, out, rng, |x| {
            x.copy_from_slice(&mu.unwrap_or([f64::NAN; 2]));
            mu.is_some()
        })
    }

    fn to_spec(&self) -> PolicySpec {
        PolicySpec::GaussianController {
            controller: self.controller,
            log_std: self.noise.log_std().to_vec(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn density_and_gradient() {
        let p = GaussianControllerPolicy::new(Controller::CliffWorld, &[0.5f64.ln(), 0.0]).unwrap();
        let s = Point::Vector(vec![1.0, 0.5, 0.2, -0.1]);
        let mu = CliffWorld::default_action(&[1.0, 0.5, 0.2, -0.1]);
        let a = Point::Vector(vec![mu[0] + 0.25, mu[1] - 1.0]);
        // ln N(0.25; 0, 0.5²) + ln N(−1; 0, 1) = −0.125 − ln(0.5√(2π)) − 0.5 − ln √(2π).
        let want = -0.125
            - (0.5 * (2.0 * std::f64::consts::PI).sqrt()).ln()
            - 0.5
            - (2.0 * std::f64::consts::PI).sqrt().ln();
        assert!((p.log_prob(&s, &a) - want).abs() < 1e-12);
        // ∂/∂λ: (0.25/0.5)² − 1 = −0.75 and (1/1)² − 1 = 0.
        let mut g = [0.0; 2];
        p.grad_log_prob(&s, &a, &mut g);
        assert!((g[0] + 0.75).abs() < 1e-12 && g[1].abs() < 1e-12, "{g:?}");
        let back = p.to_spec().to_policy().unwrap();
        assert_eq!(back.log_prob(&s, &a), p.log_prob(&s, &a));
        let mut rng = EnvRng::seed_from_u64(1);
        let mut out = Point::Discrete(0);
        p.sample(&s, &mut rng, &mut out);
        assert_eq!(out.as_vector().map(<[f64]>::len), Some(2));
    }
}
