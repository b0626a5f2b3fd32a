//! The rate-limit stage: the position target moves towards the (delayed) command by at most
//! `max_rate · dt` per control cycle.
//!
//! # Formula
//! y_t = y_{t−1} + clamp(u_t − y_{t−1}, −r·Δt, r·Δt), r = `max_rate` (rad/s).
//! Off: r = ∞ (`None` in a world file: y_t = u_t).

/// y_t from the previous target `prev`, the input `input` and the limit `max_rate` (rad/s, `None`
/// for no limit) over `dt` seconds.
///
/// # Example
/// ```
/// use ripe::sim::actuator::rate_limit::limit;
/// // 2 rad/s over 10 ms moves at most 0.02 rad.
/// assert!((limit(0.0, 1.0, Some(2.0), 0.01) - 0.02).abs() < 1e-15);
/// assert_eq!(limit(0.0, 1.0, None, 0.01), 1.0);
/// ```
pub fn limit(prev: f64, input: f64, max_rate: Option<f64>, dt: f64) -> f64 {
    match max_rate {
        None => input,
        Some(r) => {
            let step = r * dt;
            prev + (input - prev).clamp(-step, step)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_becomes_a_ramp_of_the_set_slope() {
        // r = 5 rad/s, Δt = 0.01 s: 0.05 rad per cycle, so 1 rad takes 20 cycles.
        let mut y = 0.0;
        for t in 1..=25 {
            y = limit(y, 1.0, Some(5.0), 0.01);
            let expect = (0.05 * t as f64).min(1.0);
            assert!((y - expect).abs() < 1e-12, "t = {t}: {y} vs {expect}");
        }
        assert_eq!(limit(0.3, -0.2, Some(100.0), 0.01), -0.2);
    }
}
