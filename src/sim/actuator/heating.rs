//! The heating stage: a slow drift of the servo gain as the motor warms under load.
//!
//! # Formula
//! θ̇ = ((τ/τ_max)² − θ)/T_h, with heat θ ≥ 0 (its steady state is the mean squared load
//! fraction) and time constant T_h (s); the position gain is scaled by
//! k(θ) = max(1 − δ·θ, 0.1), with drift δ. Off: δ = 0 (k = 1; θ is still tracked).

/// The factor e^{−Δt/T_h} by which the heat's distance to its steady state shrinks in `dt`
/// seconds (computed once per world, not per step).
pub fn decay(time_constant: f64, dt: f64) -> f64 {
    (-dt / time_constant).exp()
}

/// θ after one interval at load fraction `load` = τ/τ_max, by exact integration of the linear
/// equation over the interval (load held constant), with `decay` from [`decay`].
pub fn update(heat: f64, load: f64, decay: f64) -> f64 {
    let target = load * load;
    target + (heat - target) * decay
}

/// The gain factor k(θ).
pub fn gain_factor(heat: f64, drift: f64) -> f64 {
    (1.0 - drift * heat).max(0.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heat_approaches_the_squared_load_with_its_time_constant() {
        // Full load from cold: after one time constant θ = 1 − e^{−1}.
        let mut heat = 0.0;
        let k = decay(10.0, 0.01);
        for _ in 0..1000 {
            heat = update(heat, 1.0, k);
        }
        assert!((heat - (1.0 - (-1.0f64).exp())).abs() < 1e-9);
        assert!((gain_factor(heat, 0.2) - (1.0 - 0.2 * heat)).abs() < 1e-15);
        assert_eq!(gain_factor(heat, 0.0), 1.0);
        assert_eq!(gain_factor(100.0, 0.5), 0.1);
    }
}
