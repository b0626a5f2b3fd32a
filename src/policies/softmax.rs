//! Tabular softmax: one preference θ_sa per state and action (Appendix F.1.1).
//!
//! # Formula
//! π(a|s) = exp(θ_sa / τ) / Σ_b exp(θ_sb / τ), and
//! ∂ ln π(a|s) / ∂θ_{s'b} = 1[s' = s] (1[b = a] − π(b|s)) / τ.

use rand::RngExt;

use super::Policy;
use crate::domains::env::{EnvRng, Point, Space};
use crate::domains::sample::draw;
use crate::policy::{PolicySpec, softmax_row};

/// A tabular softmax policy over `num_states` × `num_actions` preferences.
#[derive(Debug, Clone, PartialEq)]
pub struct SoftmaxPolicy {
    num_actions: usize,
    temperature: f64,
    theta: Vec<f64>,
    probs: Vec<f64>,
}

impl SoftmaxPolicy {
    /// The policy of preferences `theta[s][a]` at temperature τ.
    ///
    /// # Errors
    /// A description of ragged rows, non-finite preferences or a non-positive temperature.
    pub fn new(theta: &[Vec<f64>], temperature: f64) -> Result<Self, String> {
        // Validation is the table's: same rules, one place.
        crate::policy::TabularPolicy::softmax(theta, temperature)?;
        let num_actions = theta.first().map_or(0, Vec::len);
        let mut p = SoftmaxPolicy {
            num_actions,
            temperature,
            theta: theta.concat(),
            probs: Vec::new(),
        };
        p.refresh();
        Ok(p)
    }

    fn refresh(&mut self) {
        self.probs = self
            .theta
            .chunks(self.num_actions)
            .flat_map(|row| softmax_row(row, self.temperature))
            .collect();
    }

    fn row(&self, s: usize) -> &[f64] {
        &self.probs[s * self.num_actions..(s + 1) * self.num_actions]
    }

    /// |A|.
    pub fn num_actions(&self) -> usize {
        self.num_actions
    }

    fn num_states(&self) -> usize {
        self.theta.len() / self.num_actions.max(1)
    }
}

impl Policy for SoftmaxPolicy {
    fn num_params(&self) -> usize {
        self.theta.len()
    }

    fn params(&self) -> Vec<f64> {
        self.theta.clone()
    }

    fn set_params(&mut self, params: &[f64]) {
        self.theta.copy_from_slice(params);
        self.refresh();
    }

    fn prob(&self, observation: &Point, action: &Point) -> f64 {
        match (observation, action) {
            (Point::Discrete(s), Point::Discrete(a))
                if *s < self.num_states() && *a < self.num_actions =>
            {
                self.row(*s)[*a]
            }
            _ => 0.0,
        }
    }

    fn grad_log_prob(&self, observation: &Point, action: &Point, grad: &mut [f64]) {
        grad.fill(0.0);
        if let (Point::Discrete(s), Point::Discrete(a)) = (observation, action) {
            let base = s * self.num_actions;
            for (b, &p) in self.row(*s).iter().enumerate() {
                grad[base + b] = (f64::from(u8::from(b == *a)) - p) / self.temperature;
            }
        }
    }

    fn sample(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point) {
        let s = observation
            .as_discrete()
            .unwrap_or(0)
            .min(self.num_states() - 1);
        *out = Point::Discrete(draw(self.row(s), rng.random::<f64>()));
    }

    fn to_spec(&self) -> PolicySpec {
        PolicySpec::Softmax {
            theta: self
                .theta
                .chunks(self.num_actions)
                .map(<[f64]>::to_vec)
                .collect(),
            temperature: self.temperature,
        }
    }

    fn check_spaces(&self, observation: &Space, action: &Space) -> Result<(), String> {
        super::check_tabular_spaces(self.num_states(), self.num_actions, observation, action)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_matches_finite_differences() {
        let mut p = SoftmaxPolicy::new(&[vec![0.3, -0.2, 1.0], vec![0.0, 0.5, -1.0]], 0.7).unwrap();
        let (s, a) = (Point::Discrete(1), Point::Discrete(2));
        let mut grad = vec![0.0; p.num_params()];
        p.grad_log_prob(&s, &a, &mut grad);
        let theta = p.params();
        let h = 1e-6;
        for k in 0..theta.len() {
            let mut up = theta.clone();
            up[k] += h;
            p.set_params(&up);
            let lp_up = p.log_prob(&s, &a);
            let mut down = theta.clone();
            down[k] -= h;
            p.set_params(&down);
            let lp_down = p.log_prob(&s, &a);
            p.set_params(&theta);
            let numeric = (lp_up - lp_down) / (2.0 * h);
            assert!(
                (numeric - grad[k]).abs() < 1e-7,
                "θ[{k}]: {numeric} vs {}",
                grad[k]
            );
        }
    }

    #[test]
    fn spec_round_trips() {
        let p = SoftmaxPolicy::new(&[vec![0.3, -0.2]], 1.0).unwrap();
        let spec = p.to_spec();
        match &spec {
            PolicySpec::Softmax { theta, temperature } => {
                assert_eq!(theta, &vec![vec![0.3, -0.2]]);
                assert_eq!(*temperature, 1.0);
            }
            other => panic!("{other:?}"),
        }
    }
}
