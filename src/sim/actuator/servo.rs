//! The servo stage: a position controller driving a joint of reflected inertia J against
//! viscous and Coulomb friction, its torque capped by the stiffness-scaled limit.
//!
//! # Formula
//! J·q̈ = τ + τ_L − b·q̇ − c·sgn(q̇), τ = clamp(k_p·(u − q) − k_d·q̇, −s·τ_max, s·τ_max),
//! with target u, position q, gains k_p, k_d, viscous b and Coulomb c friction, stiffness
//! s ∈ \[0, 1\], torque limit τ_max and the load τ_L the joint carries, held over the cycle
//! (gravity's, [`crate::sim::gravity_load`]; 0 in a world without it) (the issue's
//! J·q̈ = k_p·(q_cmd − q) − k_d·q̇ − friction).
//! Integrated over a sub-step h implicitly in q and q̇ (so any h is stable):
//! q̇' = (q̇ + (h/J)·k_p·(u − q) + (h/J)·τ_L) / (1 + h·(k_d + b)/J + h²·k_p/J) when the torque
//! is within its limit, q̇' = (q̇ + (h/J)·τ_lim + (h/J)·τ_L) / (1 + h·b/J) when it is not; the
//! servo's own torque τ alone meets the limit. Coulomb friction then takes
//! h·c/J off |q̇'| without reversing it (a joint at rest stays at rest while |τ| ≤ c); q' = q + h·q̇'.
//! Off values: b = 0 and c = 0 (no friction); τ_max = ∞ is not allowed (every real servo has one).

use serde::{Deserialize, Serialize};

/// A servo's constants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Servo {
    /// k_p (N·m/rad).
    pub kp: f64,
    /// k_d (N·m·s/rad).
    pub kd: f64,
    /// J (kg·m²), the joint's inertia seen by the motor.
    pub inertia: f64,
    /// τ_max (N·m) at full stiffness.
    pub max_torque: f64,
    /// s ∈ \[0, 1\], the NAO's stiffness setting, scaling τ_max.
    pub stiffness: f64,
    /// b (N·m·s/rad), viscous friction. Off: 0.
    pub viscous: f64,
    /// c (N·m), Coulomb friction. Off: 0.
    pub coulomb: f64,
}

impl Servo {
    /// One sub-step of `h` seconds from position `q` and velocity `v` towards target `u`, with
    /// the position gain scaled by `gain_factor` (heating), carrying the load `load` (N·m).
    /// Returns (q', q̇', τ).
    pub fn step(
        &self,
        q: f64,
        v: f64,
        u: f64,
        gain_factor: f64,
        load: f64,
        h: f64,
    ) -> (f64, f64, f64) {
        self.cycle(gain_factor, load, h).step(q, v, u)
    }

    /// The constants of sub-steps of `h` seconds with the position gain scaled by
    /// `gain_factor` and the load `load` (N·m): what [`Servo::step`] computes before it reads
    /// the state, once per control cycle.
    pub fn cycle(&self, gain_factor: f64, load: f64, h: f64) -> ServoCycle {
        let kp = self.kp * gain_factor;
        let hj = h / self.inertia;
        ServoCycle {
            kp,
            kd: self.kd,
            h,
            hj,
            hj_kp: hj * kp,
            hj_load: hj * load,
            free: 1.0 + hj * (self.kd + self.viscous) + hj * h * kp,
            limit: self.stiffness * self.max_torque,
            saturated: 1.0 + hj * self.viscous,
            slow: hj * self.coulomb,
        }
    }

    /// The time constant k_d/k_p (s) the servo approaches as J → 0 without friction.
    pub fn time_constant(&self) -> f64 {
        self.kd / self.kp
    }
}

/// A servo's constants over one control cycle ([`Servo::cycle`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ServoCycle {
    kp: f64,
    kd: f64,
    h: f64,
    /// h/J.
    hj: f64,
    /// (h/J)·k_p.
    hj_kp: f64,
    /// (h/J)·τ_L.
    hj_load: f64,
    /// The denominator of q̇' within the torque limit.
    free: f64,
    /// s·τ_max.
    limit: f64,
    /// The denominator of q̇' at the limit.
    saturated: f64,
    /// h·c/J, what Coulomb friction takes off |q̇'|.
    slow: f64,
}

impl ServoCycle {
    /// One sub-step from position `q` and velocity `v` towards target `u` (module docs).
    /// Returns (q', q̇', τ), the same bits as [`Servo::step`]: the constants are the same
    /// expressions, only evaluated once per cycle instead of once per sub-step (the h/J
    /// division among them).
    #[inline(always)]
    pub fn step(&self, q: f64, v: f64, u: f64) -> (f64, f64, f64) {
        let err = u - q;
        // Without a load hj_load is +0.0, and adding it leaves every bit as it was.
        let v_free = (v + self.hj_kp * err + self.hj_load) / self.free;
        let tau_free = self.kp * (err - self.h * v_free) - self.kd * v_free;
        let (v_new, tau) = if tau_free.abs() <= self.limit {
            (v_free, tau_free)
        } else {
            let tau = self.limit.copysign(tau_free);
            ((v + self.hj * tau + self.hj_load) / self.saturated, tau)
        };
        let v_new = if v_new.abs() <= self.slow {
            0.0
        } else {
            v_new - self.slow.copysign(v_new)
        };
        (q + self.h * v_new, v_new, tau)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first_order(tau: f64) -> Servo {
        Servo {
            kp: 1.0,
            kd: tau,
            inertia: 1e-12,
            max_torque: 1e9,
            stiffness: 1.0,
            viscous: 0.0,
            coulomb: 0.0,
        }
    }

    #[test]
    fn a_cycles_constants_give_the_formulas_bits() {
        // The module docs' sub-step written out in full, every constant computed in place,
        // against the per-cycle constants: within the limit, at it, and under friction.
        let servo = Servo {
            kp: 40.0,
            kd: 0.6,
            inertia: 0.002,
            max_torque: 1.5,
            stiffness: 0.8,
            viscous: 0.05,
            coulomb: 0.02,
        };
        let (k, h) = (0.97, 0.0025);
        for (q, v, u, load) in [
            (0.1, 0.0, 0.12, 0.0),
            (0.0, 0.3, 1.5, 0.0),
            (-0.4, -2.0, 0.9, 0.0),
            (0.2, 1e-4, 0.2, 0.0),
            (0.1, 0.0, 0.12, -0.3),
            (0.0, 0.3, 1.5, 0.7),
            (0.2, 1e-4, 0.2, 0.01),
        ] {
            let cycle = servo.cycle(k, load, h);
            let (kp, hj) = (servo.kp * k, h / servo.inertia);
            let err = u - q;
            let free = (v + hj * kp * err + hj * load)
                / (1.0 + hj * (servo.kd + servo.viscous) + hj * h * kp);
            let tau_free = kp * (err - h * free) - servo.kd * free;
            let limit = servo.stiffness * servo.max_torque;
            let (v1, tau) = if tau_free.abs() <= limit {
                (free, tau_free)
            } else {
                let tau = limit.copysign(tau_free);
                ((v + hj * tau + hj * load) / (1.0 + hj * servo.viscous), tau)
            };
            let slow = hj * servo.coulomb;
            let v1 = if v1.abs() <= slow {
                0.0
            } else {
                v1 - slow.copysign(v1)
            };
            let want = (q + h * v1, v1, tau);
            assert_eq!(cycle.step(q, v, u), want);
            assert_eq!(servo.step(q, v, u, k, load, h), want);
        }
    }

    #[test]
    fn a_first_order_servo_reaches_63_percent_at_its_time_constant() {
        // J ≈ 0, k_p = 1, k_d = T = 0.05 s: T·q̇ = u − q, q(T) = 1 − e^{−1} = 0.632. The
        // implicit step is backward Euler: q_n = 1 − (1 + h/T)^{−n}; with h = 1 ms and n = 50,
        // 1 − 1.02^{−50} = 0.6285.
        let servo = first_order(0.05);
        let (mut q, mut v) = (0.0, 0.0);
        for _ in 0..50 {
            (q, v, _) = servo.step(q, v, 1.0, 1.0, 0.0, 0.001);
        }
        assert!((q - (1.0 - 1.02f64.powi(-50))).abs() < 1e-6, "{q}");
        assert!((q - (1.0 - (-1.0f64).exp())).abs() < 0.01, "{q}");
        assert!((servo.time_constant() - 0.05).abs() < 1e-15);
    }

    #[test]
    fn torque_limit_caps_acceleration_and_scales_with_stiffness() {
        // From rest, a far target saturates: q̇' = h·s·τ_max/J = 0.001·0.5·2/0.01 = 0.1 rad/s.
        let servo = Servo {
            kp: 100.0,
            kd: 1.0,
            inertia: 0.01,
            max_torque: 2.0,
            stiffness: 0.5,
            viscous: 0.0,
            coulomb: 0.0,
        };
        let (q, v, tau) = servo.step(0.0, 0.0, 1.0, 1.0, 0.0, 0.001);
        assert!((v - 0.1).abs() < 1e-12 && (q - 1e-4).abs() < 1e-15 && tau == 1.0);
    }

    #[test]
    fn a_load_sags_the_joint_by_load_over_kp_until_it_overpowers_the_limit() {
        // At rest under a held target, k_p·(u − q) + τ_L = 0: q = u + τ_L/k_p, 0.5/20 = 25 mrad
        // past the target. A load beyond s·τ_max = 1.5 N·m cannot be held: the joint runs away.
        let servo = Servo {
            kp: 20.0,
            kd: 0.5,
            inertia: 0.01,
            max_torque: 1.5,
            stiffness: 1.0,
            viscous: 0.0,
            coulomb: 0.0,
        };
        let settle = |load: f64| {
            let (mut q, mut v) = (0.0, 0.0);
            for _ in 0..5000 {
                (q, v, _) = servo.step(q, v, 0.0, 1.0, load, 0.001);
            }
            (q, v)
        };
        let (q, v) = settle(0.5);
        assert!((q - 0.025).abs() < 1e-9 && v.abs() < 1e-9, "{q} {v}");
        let (q, _) = settle(-0.5);
        assert!((q + 0.025).abs() < 1e-9, "{q}");
        let (q, v) = settle(1.6);
        assert!(q > 1.0 && v > 0.0, "{q} {v}");
    }

    #[test]
    fn coulomb_friction_holds_a_joint_below_its_breakaway_torque() {
        // k_p·err = 10·0.01 = 0.1 N·m < c = 0.2 N·m: the joint does not move.
        let servo = Servo {
            kp: 10.0,
            kd: 0.1,
            inertia: 0.01,
            max_torque: 5.0,
            stiffness: 1.0,
            viscous: 0.0,
            coulomb: 0.2,
        };
        let (mut q, mut v) = (0.0, 0.0);
        for _ in 0..100 {
            (q, v, _) = servo.step(q, v, 0.01, 1.0, 0.0, 0.001);
        }
        assert_eq!((q, v), (0.0, 0.0));
        // A larger error breaks away.
        let (q, _, _) = servo.step(0.0, 0.0, 0.1, 1.0, 0.0, 0.001);
        assert!(q > 0.0);
    }
}
