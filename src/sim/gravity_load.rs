//! The joints' share of the body's weight: the static torque gravity puts on every joint,
//! the feet standing on the ground.
//!
//! # Formula
//! Statics by virtual work, with the torso held at its world orientation R (pitch and roll,
//! [`super::body`]). Gravity pulls the centre of mass c(q) down with the whole weight M·g,
//! and the ground pushes each supporting foot i up with its share w_i·M·g (w_left the body's
//! load share of the left foot: 1 in left single support, 0 in right) at its centre of
//! pressure. The centres of pressure lie under the centre of mass in balance: p_i = s_i + d,
//! s_i the sole point and d = c − Σ_i w_i·s_i horizontally, so that Σ_i w_i·p_i = c (in single
//! support p = c; standing evenly on both feet, each foot presses straight under itself). The
//! potential is U(q) = M·g·z(R·c(q)) − Σ_i w_i·M·g·z_i(q), z_i the height of p_i carried by
//! foot i (d fixed in the foot's frame, the foot turned by R and its sole's pitch and roll
//! relative to the torso; [`super::kinematics::pose`]), and the torque on joint j is
//! τ_j = −∂U/∂q_j: it turns the stance leg's joints the way that lowers the body over the
//! foot, and a swing leg's or an arm's the way that lowers that limb. The dynamic loads (the
//! body's acceleration) are left out. ∂U/∂q_j is taken by central differences of [`STEP`] rad;
//! the 30 poses reuse q's sines and cosines where their angles are q's to the bit
//! ([`PoseTrig::reuse`]), which gives the same torques as computing every one anew.
//!
//! A world's `load.gravity` scales the torques: 1 is the body's weight, 0 (the default, and
//! every bundled world's but `real-loaded`) a simulator whose joints do not feel it.

use super::body::{GRAVITY, rotate};
use super::dimensions::TOTAL_MASS;
use super::joints::NUM_JOINTS;
use super::kinematics::{PoseTrig, TorsoMass, pose_with, sin_cos_reusing};

/// The central difference's step (rad): small against the angles, large against rounding
/// (U's rounding error over 2·STEP is about 10⁻¹⁶·M·g·0.3 m / 2·10⁻⁶ ≈ 10⁻⁹ N·m).
pub const STEP: f64 = 1e-6;

/// Gravity's torque (N·m) on each joint for joint angles `q`, the torso at world pitch and
/// roll `tilt` (rad), the left foot carrying the share `load_left` ∈ \[0, 1\] of the weight,
/// scaled by `gravity` (module docs).
pub fn torques(
    q: &[f64; NUM_JOINTS],
    torso: &TorsoMass,
    tilt: [f64; 2],
    load_left: f64,
    gravity: f64,
) -> [f64; NUM_JOINTS] {
    let weight = gravity * (TOTAL_MASS + torso.payload) * GRAVITY;
    let (pitch, roll) = (tilt[0].sin_cos(), tilt[1].sin_cos());
    let world = |v: [f64; 3]| rotate(v, pitch, roll);
    let shares = [load_left, 1.0 - load_left];
    let trig = PoseTrig::new(q);
    let here = pose_with(q, &trig, torso);
    let c = world(here.com);
    let s = here.sole.map(world);
    let d = [
        c[0] - (shares[0] * s[0][0] + shares[1] * s[1][0]),
        c[1] - (shares[0] * s[0][1] + shares[1] * s[1][1]),
        0.0,
    ];
    // Each foot's world pitch and roll, with their sines and cosines, at q.
    let feet: [[(f64, (f64, f64)); 2]; 2] = std::array::from_fn(|i| {
        [tilt[0] + here.sole_pitch[i], tilt[1] + here.sole_roll[i]].map(|a| (a, a.sin_cos()))
    });
    let potential = |q: &[f64; NUM_JOINTS]| {
        let p = pose_with(q, &trig.reuse(q), torso);
        let mut u = weight * world(p.com)[2];
        for (i, &share) in shares.iter().enumerate() {
            if share > 0.0 {
                let foot = (
                    sin_cos_reusing(tilt[0] + p.sole_pitch[i], feet[i][0]),
                    sin_cos_reusing(tilt[1] + p.sole_roll[i], feet[i][1]),
                );
                let z = world(p.sole[i])[2] + rotate(d, foot.0, foot.1)[2];
                u -= share * weight * z;
            }
        }
        u
    };
    std::array::from_fn(|j| {
        let (mut up, mut down) = (*q, *q);
        up[j] += STEP;
        down[j] -= STEP;
        -(potential(&up) - potential(&down)) / (2.0 * STEP)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::dimensions::{FOOT_MASS, TIBIA_LENGTH, TIBIA_MASS};
    use crate::sim::joints::Joint;
    use crate::sim::kinematics::{UPRIGHT, pose};
    use crate::sim::robot::STAND;

    /// The torso's tilt that puts the sole of foot `side` flat on the ground.
    fn flat_on(q: &[f64; NUM_JOINTS], side: usize) -> [f64; 2] {
        let p = pose(q, &UPRIGHT);
        [-p.sole_pitch[side], -p.sole_roll[side]]
    }

    /// The height (m) of the centre of mass above the sole of foot `side`, that sole flat.
    fn height_over_sole(q: &[f64; NUM_JOINTS], side: usize) -> f64 {
        let p = pose(q, &UPRIGHT);
        let [pitch, roll] = flat_on(q, side).map(f64::sin_cos);
        rotate(p.com, pitch, roll)[2] - rotate(p.sole[side], pitch, roll)[2]
    }

    /// A pose off the symmetric stand: legs, hips and arms moved by different amounts.
    fn crooked() -> [f64; NUM_JOINTS] {
        let mut q = STAND;
        for (j, x) in q.iter_mut().enumerate() {
            *x += 0.03 * ((j as f64 * 1.7).sin());
        }
        q
    }

    #[test]
    fn in_single_support_it_is_the_weight_held_over_a_flat_stance_sole() {
        // A second derivation: with one foot alone on the ground and flat, the torque is
        // −M·g·∂h/∂q_j, h the centre of mass' height above that sole with the whole body
        // turned to keep the sole flat. The two agree on every joint, stance leg, swing leg
        // and arms, on either foot: exactly in the standing pose, and to 0.1% in a crooked
        // one, where the turned body of the one and the turned foot of the other compose
        // pitch and roll differently (both add the angles, which is exact to first order).
        let weight = TOTAL_MASS * GRAVITY;
        for q in [STAND, crooked()] {
            for side in 0..2 {
                let tau = torques(&q, &UPRIGHT, flat_on(&q, side), 1.0 - side as f64, 1.0);
                for j in 0..NUM_JOINTS {
                    let (mut up, mut down) = (q, q);
                    up[j] += STEP;
                    down[j] -= STEP;
                    let dh = height_over_sole(&up, side) - height_over_sole(&down, side);
                    let want = -weight * dh / (2.0 * STEP);
                    let tol = if q == STAND {
                        1e-6
                    } else {
                        1e-6 + 1e-3 * want.abs()
                    };
                    assert!(
                        (tau[j] - want).abs() < tol,
                        "side {side}, joint {j}: {} vs {want}",
                        tau[j]
                    );
                }
            }
        }
    }

    #[test]
    fn the_stance_ankle_carries_the_weight_times_its_lever_arm() {
        // Left single support in the standing pose (the sole level with the torso, so the
        // torso upright): the ankle pitch holds the body at the horizontal distance between the
        // centre of mass and the sole point, and gravity pushes a centre of mass ahead of it to
        // negative ankle pitch, the way that leans the body forward.
        let p = pose(&STAND, &UPRIGHT);
        let tau = torques(&STAND, &UPRIGHT, [0.0, 0.0], 1.0, 1.0)[Joint::LAnklePitch.index()];
        let want = -TOTAL_MASS * GRAVITY * (p.com[0] - p.sole[0][0]);
        assert!((tau - want).abs() < 1e-6, "{tau} vs {want}");
        assert!(tau.abs() > 1e-3 && tau.abs() < 1.0, "{tau}");
    }

    #[test]
    fn a_forward_lean_loads_the_stance_ankle_like_an_inverted_pendulum() {
        // Ankle pitch −δ pitches the body forward by δ about the sole: the lever grows by
        // about L·δ, L the centre of mass' height above the sole, so the torque changes by
        // M·g·L per radian of ankle, in the direction that leans further (the stiffness a
        // servo's k_p must beat to stand).
        let ankle = Joint::LAnklePitch.index();
        let mut leaned = STAND;
        leaned[ankle] -= 0.05;
        let at = |q: &[f64; NUM_JOINTS]| torques(q, &UPRIGHT, flat_on(q, 0), 1.0, 1.0)[ankle];
        let per_rad = (at(&leaned) - at(&STAND)) / -0.05;
        let p = pose(&STAND, &UPRIGHT);
        let want = TOTAL_MASS * GRAVITY * (p.com[2] - p.sole[0][2]);
        assert!((per_rad - want).abs() < 0.02 * want, "{per_rad} vs {want}");
        // By hand: the sole 0.085 + 0.2029·cos 0.4 + 0.04519 = 0.31707 m below the torso
        // origin, the centre of mass 0.05075 m below it (head, arms and legs' moments over
        // 5.24843 kg), L = 0.26632 m and M·g·L = 13.71 N·m/rad.
        assert!((want - 13.71).abs() < 0.01, "{want}");
    }

    #[test]
    fn the_swing_knee_carries_only_its_shank_and_foot() {
        // Right single support: the left (swing) knee bent 0.8 rad holds the tibia and foot
        // below it. Bending it by δ raises them (the shank points 0.4 rad back from the
        // vertical, the torso upright in the standing pose), so gravity's torque is
        // −g·(m_tibia·B/2 + m_foot·B)·sin 0.4: it straightens the knee.
        let tau = torques(&STAND, &UPRIGHT, [0.0, 0.0], 0.0, 1.0)[Joint::LKneePitch.index()];
        let lever = 0.4f64.sin() * TIBIA_LENGTH;
        let want = -GRAVITY * (TIBIA_MASS * 0.5 * lever + FOOT_MASS * lever);
        assert!((tau - want).abs() < 1e-6, "{tau} vs {want}");
    }

    #[test]
    fn standing_evenly_on_both_feet_loads_no_roll_joint() {
        // Each foot presses straight up under its own leg, so neither the hip nor the ankle
        // rolls carry anything; on one foot they hold the body beside it.
        let rolls = [
            Joint::LHipRoll,
            Joint::RHipRoll,
            Joint::LAnkleRoll,
            Joint::RAnkleRoll,
        ];
        let both = torques(&STAND, &UPRIGHT, [0.0, 0.0], 0.5, 1.0);
        let one = torques(&STAND, &UPRIGHT, [0.0, 0.0], 1.0, 1.0);
        for j in rolls.map(Joint::index) {
            assert!(both[j].abs() < 1e-6, "joint {j}: {}", both[j]);
        }
        assert!(one[Joint::LHipRoll.index()].abs() > 1.0, "{:?}", one);
        assert!(one[Joint::LAnkleRoll.index()].abs() > 1.0, "{:?}", one);
    }

    #[test]
    fn the_torques_scale_with_gravity() {
        let q = crooked();
        let full = torques(&q, &UPRIGHT, [0.02, -0.01], 0.3, 1.0);
        let half = torques(&q, &UPRIGHT, [0.02, -0.01], 0.3, 0.5);
        assert!(
            torques(&q, &UPRIGHT, [0.02, -0.01], 0.3, 0.0)
                .iter()
                .all(|&t| t == 0.0)
        );
        for j in 0..NUM_JOINTS {
            assert!((half[j] - 0.5 * full[j]).abs() < 1e-9, "joint {j}");
        }
    }
}
