//! A fixed table π(a|s) as a [`Policy`] (no parameters).

use rand::RngExt;

use super::Policy;
use crate::domains::env::{EnvRng, Point, Space};
use crate::domains::sample::draw;
use crate::policy::{PolicySpec, TabularPolicy};

impl Policy for TabularPolicy {
    fn num_params(&self) -> usize {
        0
    }

    fn params(&self) -> Vec<f64> {
        Vec::new()
    }

    fn set_params(&mut self, _params: &[f64]) {}

    fn prob(&self, observation: &Point, action: &Point) -> f64 {
        match (observation, action) {
            (Point::Discrete(s), Point::Discrete(a))
                if *s < self.num_states() && *a < self.num_actions() =>
            {
                TabularPolicy::prob(self, *s, *a)
            }
            _ => 0.0,
        }
    }

    fn grad_log_prob(&self, _observation: &Point, _action: &Point, _grad: &mut [f64]) {}

    fn sample(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point) {
        let s = observation
            .as_discrete()
            .unwrap_or(0)
            .min(self.num_states() - 1);
        *out = Point::Discrete(draw(self.row(s), rng.random::<f64>()));
    }

    fn to_spec(&self) -> PolicySpec {
        TabularPolicy::to_spec(self)
    }

    fn check_spaces(&self, observation: &Space, action: &Space) -> Result<(), String> {
        super::check_tabular_spaces(self.num_states(), self.num_actions(), observation, action)
    }
}
