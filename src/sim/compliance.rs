//! The body's compliant response to the joints' motion: the centre of mass that loads the
//! soles follows the one the joint angles place (the kinematic centre of mass) through the
//! give of the servos, gears and soles, so a cycle-to-cycle jerk of the joints (backlash
//! taking up its slack, a delayed command catching up) does not reach the ground as an
//! unbounded acceleration.
//!
//! # Formula
//! A critically damped second-order system of natural frequency ω (rad/s):
//! c̈ = ω²·(c_k − c) − 2ω·ċ, with c_k the kinematic centre of mass. Over one control cycle of
//! Δt, with c_k held at its new value, the error e = c_k − c has the exact solution
//! e(t) = (e₀ + (ė₀ + ω·e₀)·t)·e^(−ωt) and ė(t) = (ė₀ − ω·(ė₀ + ω·e₀)·t)·e^(−ωt), with
//! ė₀ = −ċ₀; then c = c_k − e and ċ = −ė. A unit step of c_k is followed as
//! 1 − (1 + ωt)·e^(−ωt), without overshoot. ω = 0 is the rigid body: c = c_k, and ċ is the
//! cycle's difference (c_k − c₀)/Δt.

/// The compliant centre of mass' new (position, velocity) along one axis after a cycle of
/// `dt` seconds toward the kinematic centre of mass `target`, from `position` and `velocity`,
/// for natural frequency `omega` (rad/s; 0: rigid).
pub fn follow(target: f64, position: f64, velocity: f64, omega: f64, dt: f64) -> (f64, f64) {
    if omega == 0.0 {
        return (target, (target - position) / dt);
    }
    let e0 = target - position;
    let de0 = -velocity;
    let decay = (-omega * dt).exp();
    let k = de0 + omega * e0;
    let e = (e0 + k * dt) * decay;
    let de = (de0 - omega * k * dt) * decay;
    (target - e, -de)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Follows a target held at `target` for `cycles` cycles from rest at 0.
    fn run(target: impl Fn(usize) -> f64, omega: f64, dt: f64, cycles: usize) -> Vec<(f64, f64)> {
        let mut s = (0.0, 0.0);
        (0..cycles)
            .map(|t| {
                s = follow(target(t), s.0, s.1, omega, dt);
                s
            })
            .collect()
    }

    #[test]
    fn rigid_is_the_kinematic_motion() {
        assert_eq!(follow(0.3, 0.1, 5.0, 0.0, 0.01), (0.3, (0.3 - 0.1) / 0.01));
    }

    #[test]
    fn a_step_is_followed_as_the_closed_form_without_overshoot() {
        let (omega, dt) = (50.0, 0.01);
        let out = run(|_| 1.0, omega, dt, 100);
        for (i, &(c, v)) in out.iter().enumerate() {
            let t = (i + 1) as f64 * dt;
            let want = 1.0 - (1.0 + omega * t) * (-omega * t).exp();
            let want_v = omega * omega * t * (-omega * t).exp();
            assert!((c - want).abs() < 1e-12, "t = {t}: {c} vs {want}");
            assert!((v - want_v).abs() < 1e-9, "t = {t}: {v} vs {want_v}");
            assert!(c <= 1.0);
        }
        // Reaches 1 − 2/e² = 72.9% at t = 2/ω (here 0.04 s, four cycles).
        assert!((out[3].0 - (1.0 - 3.0 * (-2.0f64).exp())).abs() < 1e-12);
    }

    #[test]
    fn a_ramp_is_tracked_with_the_lag_two_over_omega() {
        // For c_k = r·t a critically damped system lags 2r/ω behind, at the ramp's speed. Here
        // c_k is a staircase (each cycle's end value held), which leads the ramp by r·Δt/2 on
        // average, so the lag at the samples lies within r·Δt of 2r/ω.
        let (omega, dt, r) = (40.0, 0.01, 0.2);
        let out = run(|t| r * (t + 1) as f64 * dt, omega, dt, 400);
        let (c, v) = out[399];
        let lag = r * 400.0 * dt - c;
        assert!((lag - 2.0 * r / omega).abs() < r * dt, "{lag}");
        // In the periodic steady state every cycle moves r·Δt; the velocity sampled at the
        // cycle's end is within a few percent of r (it varies inside the cycle).
        assert!(((c - out[398].0) / dt - r).abs() < 1e-9);
        assert!((v - r).abs() < 0.05 * r, "{v}");
    }

    #[test]
    fn a_jump_reaches_the_ground_as_a_bounded_acceleration() {
        // A 3 mm jump in one cycle: rigid, its second difference is 30 m/s². Compliant, the
        // step response's acceleration ω²·e₀·(1 − ωt)·e^(−ωt) never exceeds ω²·e₀ (7.5 m/s²
        // at ω = 50 rad/s), nor then does any cycle's mean.
        let (omega, dt, jump) = (50.0, 0.01, 0.003);
        let (_, v_rigid) = follow(jump, 0.0, 0.0, 0.0, dt);
        assert!((v_rigid / dt - 30.0).abs() < 1e-9);
        let out = run(|_| jump, omega, dt, 50);
        let mut before = 0.0;
        for &(_, v) in &out {
            assert!(((v - before) / dt).abs() <= omega * omega * jump);
            before = v;
        }
    }
}
