//! The backlash stage: play in the gear train. The link (whose angle the encoder reads and the
//! body feels) follows the motor only once the gap of width w is taken up.
//!
//! # Formula
//! ℓ_t = clamp(ℓ_{t−1}, m_t − w/2, m_t + w/2), with motor angle m_t and band width w (rad).
//! Off: w = 0 (ℓ_t = m_t).

/// ℓ_t from the previous link angle `link`, the motor angle `motor` and the band `width`.
///
/// # Example
/// ```
/// use ripe::sim::actuator::backlash::follow;
/// // A 0.1 rad band: the motor moves 0.03 inside the gap and the link stays put.
/// assert_eq!(follow(0.0, 0.03, 0.1), 0.0);
/// assert!((follow(0.0, 0.08, 0.1) - 0.03).abs() < 1e-15);
/// ```
pub fn follow(link: f64, motor: f64, width: f64) -> f64 {
    let half = 0.5 * width;
    link.clamp(motor - half, motor + half)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reversal_shows_a_dead_band_of_the_set_width() {
        // The motor sweeps 0 → 1 → 0 in steps of 0.01; with w = 0.1 the link lags by w/2 on the
        // way up, and on reversal stands still until the motor has come back by w.
        let w = 0.1;
        let mut link = 0.0;
        let mut motor: f64 = 0.0;
        for _ in 0..100 {
            motor += 0.01;
            link = follow(link, motor, w);
        }
        assert!((link - (1.0 - w / 2.0)).abs() < 1e-9);
        let top = link;
        let mut still = 0;
        for _ in 0..100 {
            motor -= 0.01;
            link = follow(link, motor, w);
            if (link - top).abs() < 1e-12 {
                still += 1;
            }
        }
        // The link stays at its top for w / 0.01 = 10 motor steps (the last one touches the band).
        assert_eq!(still, 10);
        assert!((link - w / 2.0).abs() < 1e-9);
        // Off: the link is the motor.
        assert_eq!(follow(0.2, 0.7, 0.0), 0.7);
    }
}
