//! Adam (Kingma & Ba, 2015), the first-order optimiser of the fitted behavior policies
//! (π_D of Section 5.5.2.4, π_φ of Section 6.4.1.4).
//!
//! # Formula
//! At step t = 1, 2, … with gradient g of the loss:
//! m ← β₁ m + (1 − β₁) g, v ← β₂ v + (1 − β₂) g², and
//! θ ← θ − α (m / (1 − β₁ᵗ)) / (√(v / (1 − β₂ᵗ)) + ε), with β₁ = 0.9, β₂ = 0.999, ε = 10⁻⁸.
//!
//! # Example
//! ```
//! use ripe::learn::adam::Adam;
//!
//! // The first step moves every coordinate by α against the sign of its gradient.
//! let mut adam = Adam::new(2, 0.1);
//! let mut theta = [1.0, 1.0];
//! adam.step(&mut theta, &[4.0, -0.5]);
//! assert!((theta[0] - 0.9).abs() < 1e-8 && (theta[1] - 1.1).abs() < 1e-8);
//! ```

/// Adam's moments and step count for `n` parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    learning_rate: f64,
    m1: Vec<f64>,
    m2: Vec<f64>,
    t: i32,
}

const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;
const EPS: f64 = 1e-8;

impl Adam {
    /// Zero moments for `n` parameters and step size α = `learning_rate`.
    pub fn new(n: usize, learning_rate: f64) -> Self {
        Adam {
            learning_rate,
            m1: vec![0.0; n],
            m2: vec![0.0; n],
            t: 0,
        }
    }

    /// One descent step of `params` along `grad` (both of the length given to [`Adam::new`]).
    pub fn step(&mut self, params: &mut [f64], grad: &[f64]) {
        self.t += 1;
        let (c1, c2) = (1.0 - BETA1.powi(self.t), 1.0 - BETA2.powi(self.t));
        for (((p, g), m), v) in params
            .iter_mut()
            .zip(grad)
            .zip(&mut self.m1)
            .zip(&mut self.m2)
        {
            *m = BETA1 * *m + (1.0 - BETA1) * g;
            *v = BETA2 * *v + (1.0 - BETA2) * g * g;
            *p -= self.learning_rate * (*m / c1) / ((*v / c2).sqrt() + EPS);
        }
    }
}
