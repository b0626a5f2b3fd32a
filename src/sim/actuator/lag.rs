//! The first-order lag stage: the (delayed) command reaches the rate limit and the servo
//! through a low-pass filter, as a servo's own position filter or a slow command bus does.
//!
//! # Formula
//! y_t = y_{t−1} + α·(u_t − y_{t−1}), α = 1 − e^{−Δt/τ}, with time constant τ (s): the exact
//! discretisation of τ·ẏ = u − y for u held over the cycle. Off: τ = 0 (y_t = u_t).

/// The filter's factor α for time constant `time_constant` (s) over `dt` seconds, or `None`
/// when the stage is off (τ = 0); computed once per actuator, not per step.
pub fn factor(time_constant: f64, dt: f64) -> Option<f64> {
    (time_constant > 0.0).then(|| 1.0 - (-dt / time_constant).exp())
}

/// y_t from the previous output `prev`, the input `input` and the factor from [`factor`].
///
/// # Example
/// ```
/// use ripe::sim::actuator::lag::{factor, filter};
/// // τ = Δt: a unit step covers 1 − e^{−1} of the way in one cycle.
/// let alpha = factor(0.01, 0.01);
/// assert!((filter(0.0, 1.0, alpha) - (1.0 - (-1.0f64).exp())).abs() < 1e-15);
/// assert_eq!(filter(0.3, 1.0, factor(0.0, 0.01)), 1.0);
/// ```
pub fn filter(prev: f64, input: f64, factor: Option<f64>) -> f64 {
    match factor {
        None => input,
        Some(alpha) => prev + alpha * (input - prev),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_approaches_its_value_as_one_minus_e_to_the_minus_t_over_tau() {
        // τ = 30 ms, Δt = 10 ms: after t cycles y = 1 − e^{−t/3}, exactly for a held input.
        let alpha = factor(0.03, 0.01);
        let mut y = 0.0;
        for t in 1..=20 {
            y = filter(y, 1.0, alpha);
            let expect = 1.0 - (-(t as f64) / 3.0).exp();
            assert!((y - expect).abs() < 1e-12, "t = {t}: {y} vs {expect}");
        }
        assert_eq!(factor(0.0, 0.01), None);
        assert_eq!(filter(-0.4, 0.2, None), 0.2);
    }
}
