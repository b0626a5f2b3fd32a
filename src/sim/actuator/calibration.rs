//! The calibration stage: a joint's gain and offset error between the commanded angle and the
//! angle its controller aims for.
//!
//! # Formula
//! u = k·c + o, with gain k and offset o (rad). Off: k = 1, o = 0.

/// k·c + o.
///
/// # Example
/// ```
/// use ripe::sim::actuator::calibration::apply;
/// assert_eq!(apply(0.5, 1.0, 0.0), 0.5);
/// assert!((apply(0.5, 0.9, 0.01) - 0.46).abs() < 1e-15);
/// ```
pub fn apply(command: f64, gain: f64, offset: f64) -> f64 {
    gain * command + offset
}
