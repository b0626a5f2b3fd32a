//! Forward kinematics of the reduced NAO: where the soles and the centre of mass are relative
//! to the torso, from the joint angles.
//!
//! # Formula
//! Torso frame: x forward, y left, z up, origin at the torso (hips at (0, ±Y_hip, −Z_hip)).
//! A leg with hip pitch θ_h (plus HipYawPitch·cos 45°, the pitch part of its tilted axis; its
//! yaw part is ignored), knee θ_k, ankle pitch θ_a, hip roll φ_h and ankle roll φ_a puts the
//! ankle at the sagittal point (a_x, a_z) = (−T·sin θ_h − B·sin(θ_h+θ_k),
//! −T·cos θ_h − B·cos(θ_h+θ_k)) rolled about x by φ_h: (a_x, −a_z·sin φ_h, a_z·cos φ_h), with
//! thigh T and tibia B; the sole is the foot height H below the ankle. The sole is pitched
//! θ_h+θ_k+θ_a and rolled φ_h+φ_a relative to the torso. Arms: the shoulder pitch ψ (0 =
//! forward, +π/2 = down) and roll ρ point the arm along (cos ψ·cos ρ, sin ρ, −sin ψ·cos ρ).
//! The centre of mass is the mass-weighted mean of the links' centres
//! (`dimensions`: torso, head, arms at 40% of their length, pelvis/hip at the hip, thighs and
//! tibias at their middles, feet at the ankles).

use super::dimensions::*;
use super::joints::{Joint, NUM_JOINTS};

/// Where the soles and the centre of mass are in the torso frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Sole centres under the ankles, \[left, right\] (m, torso frame).
    pub sole: [[f64; 3]; 2],
    /// Sole pitch relative to the torso, \[left, right\] (rad).
    pub sole_pitch: [f64; 2],
    /// Sole roll relative to the torso, \[left, right\] (rad).
    pub sole_roll: [f64; 2],
    /// The centre of mass (m, torso frame).
    pub com: [f64; 3],
}

/// Where the torso's own mass sits in the torso frame: the world's parameter shifts move it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorsoMass {
    /// Forward offset of the torso link's centre of mass (m).
    pub com_x: f64,
    /// Height of the torso link's centre of mass above the torso origin (m).
    pub com_z: f64,
    /// Extra mass carried at the torso's centre of mass (kg), e.g. a battery or shell.
    pub payload: f64,
}

/// Joint indices of one leg: hip roll, hip pitch, knee, ankle pitch, ankle roll.
pub(crate) const LEGS: [[Joint; 5]; 2] = [
    [
        Joint::LHipRoll,
        Joint::LHipPitch,
        Joint::LKneePitch,
        Joint::LAnklePitch,
        Joint::LAnkleRoll,
    ],
    [
        Joint::RHipRoll,
        Joint::RHipPitch,
        Joint::RKneePitch,
        Joint::RAnklePitch,
        Joint::RAnkleRoll,
    ],
];

/// Shoulder pitch and roll of each arm.
const ARMS: [[Joint; 2]; 2] = [
    [Joint::LShoulderPitch, Joint::LShoulderRoll],
    [Joint::RShoulderPitch, Joint::RShoulderRoll],
];

/// Where an arm's centre of mass sits along it, as a fraction of shoulder-to-wrist length.
const ARM_COM_FRACTION: f64 = 0.4;

/// The angles whose sines and cosines a pose takes: per side, the hip pitch θ_h, θ_h + θ_k,
/// the hip roll φ_h, the shoulder pitch ψ and roll ρ.
fn trig_angles(q: &[f64; NUM_JOINTS]) -> [f64; 10] {
    let yaw_pitch = q[Joint::LHipYawPitch.index()] * std::f64::consts::FRAC_1_SQRT_2;
    let mut angles = [0.0; 10];
    for side in 0..2 {
        let [roll, pitch, knee, ..] = LEGS[side].map(|j| q[j.index()]);
        let [psi, rho] = ARMS[side].map(|j| q[j.index()]);
        let hip_pitch = pitch + yaw_pitch;
        angles[5 * side..5 * side + 5].copy_from_slice(&[
            hip_pitch,
            hip_pitch + knee,
            roll,
            psi,
            rho,
        ]);
    }
    angles
}

/// sin and cos of `angle`: `known`'s where `known` is of the same angle to the bit (the same
/// values, computed once), else computed.
pub(crate) fn sin_cos_reusing(angle: f64, (known_angle, known): (f64, (f64, f64))) -> (f64, f64) {
    if angle.to_bits() == known_angle.to_bits() {
        known
    } else {
        angle.sin_cos()
    }
}

/// The sines and cosines of a pose's angles (`trig_angles`), so that poses a few joints
/// apart (the central differences of [`super::gravity_load`]) compute only the ones that
/// differ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseTrig {
    angles: [f64; 10],
    sin_cos: [(f64, f64); 10],
}

impl PoseTrig {
    /// For joint angles `q`.
    pub fn new(q: &[f64; NUM_JOINTS]) -> PoseTrig {
        let angles = trig_angles(q);
        PoseTrig {
            angles,
            sin_cos: angles.map(f64::sin_cos),
        }
    }

    /// For joint angles `q`, taking from `self` every sine and cosine of an angle that is
    /// the same to the bit: the same values as [`PoseTrig::new`], computed once.
    pub fn reuse(&self, q: &[f64; NUM_JOINTS]) -> PoseTrig {
        let angles = trig_angles(q);
        PoseTrig {
            angles,
            sin_cos: std::array::from_fn(|i| {
                sin_cos_reusing(angles[i], (self.angles[i], self.sin_cos[i]))
            }),
        }
    }
}

/// The pose for joint angles `q`.
pub fn pose(q: &[f64; NUM_JOINTS], torso: &TorsoMass) -> Pose {
    pose_with(q, &PoseTrig::new(q), torso)
}

/// The pose for joint angles `q` with their sines and cosines `trig` (of the same `q`).
pub fn pose_with(q: &[f64; NUM_JOINTS], trig: &PoseTrig, torso: &TorsoMass) -> Pose {
    debug_assert!(
        trig.angles.map(f64::to_bits) == trig_angles(q).map(f64::to_bits),
        "trig is of another pose"
    );
    let mut sole = [[0.0; 3]; 2];
    let mut sole_pitch = [0.0; 2];
    let mut sole_roll = [0.0; 2];
    let upper = TORSO_MASS + torso.payload;
    let mut moment = [
        upper * torso.com_x,
        0.0,
        upper * torso.com_z + HEAD_MASS * (NECK_OFFSET_Z + 0.05),
    ];
    for side in 0..2 {
        let sign = if side == 0 { 1.0 } else { -1.0 };
        let [roll, _, knee, ankle, ankle_roll] = LEGS[side].map(|j| q[j.index()]);
        let hip_pitch = trig.angles[5 * side];
        let [(s1, c1), (s2, c2), (sr, cr), (sp, cp), (sa, ca)] =
            <[(f64, f64); 5]>::try_from(&trig.sin_cos[5 * side..5 * side + 5])
                .expect("five angles a side");
        let hip = [0.0, sign * HIP_OFFSET_Y, -HIP_OFFSET_Z];
        // Sagittal points (x, z) below the hip, then rolled about x.
        let place = |x: f64, z: f64| [hip[0] + x, hip[1] - z * sr, hip[2] + z * cr];
        let knee_p = (-THIGH_LENGTH * s1, -THIGH_LENGTH * c1);
        let ankle_p = (knee_p.0 - TIBIA_LENGTH * s2, knee_p.1 - TIBIA_LENGTH * c2);
        let a = place(ankle_p.0, ankle_p.1);
        sole[side] = [a[0], a[1], a[2] - FOOT_HEIGHT];
        sole_pitch[side] = hip_pitch + knee + ankle;
        sole_roll[side] = roll + ankle_roll;
        let thigh = place(0.5 * knee_p.0, 0.5 * knee_p.1);
        let tibia = place(0.5 * (knee_p.0 + ankle_p.0), 0.5 * (knee_p.1 + ankle_p.1));
        for (m, p) in [
            (PELVIS_HIP_MASS, hip),
            (THIGH_MASS, thigh),
            (TIBIA_MASS, tibia),
            (FOOT_MASS, a),
        ] {
            moment[0] += m * p[0];
            moment[1] += m * p[1];
            moment[2] += m * p[2];
        }
        let reach = ARM_COM_FRACTION * (UPPER_ARM_LENGTH + LOWER_ARM_LENGTH);
        moment[0] += ARM_MASS * reach * cp * ca;
        moment[1] += ARM_MASS * (sign * SHOULDER_OFFSET_Y + reach * sa);
        moment[2] += ARM_MASS * (SHOULDER_OFFSET_Z - reach * sp * ca);
    }
    let total = TOTAL_MASS + torso.payload;
    Pose {
        sole,
        sole_pitch,
        sole_roll,
        com: moment.map(|m| m / total),
    }
}

/// The torso's own mass at the torso origin and no payload: the tests' reference body.
#[cfg(test)]
pub(crate) const UPRIGHT: TorsoMass = TorsoMass {
    com_x: 0.0,
    com_z: 0.0,
    payload: 0.0,
};

#[cfg(test)]
mod tests {
    use super::*;

    fn arms_down() -> [f64; NUM_JOINTS] {
        let mut q = [0.0; NUM_JOINTS];
        q[Joint::LShoulderPitch.index()] = std::f64::consts::FRAC_PI_2;
        q[Joint::RShoulderPitch.index()] = std::f64::consts::FRAC_PI_2;
        q
    }

    #[test]
    fn reused_sines_and_cosines_give_the_same_pose_to_the_bit() {
        let mut q = arms_down();
        for (j, x) in q.iter_mut().enumerate() {
            *x += 0.05 * (j as f64 * 0.9).cos();
        }
        let base = PoseTrig::new(&q);
        for j in 0..NUM_JOINTS {
            for step in [1e-6, -1e-6, 0.3] {
                let mut moved = q;
                moved[j] += step;
                let reused = base.reuse(&moved);
                let fresh = PoseTrig::new(&moved);
                assert_eq!(
                    reused.sin_cos.map(|(s, c)| (s.to_bits(), c.to_bits())),
                    fresh.sin_cos.map(|(s, c)| (s.to_bits(), c.to_bits())),
                    "joint {j}"
                );
                assert_eq!(pose_with(&moved, &reused, &UPRIGHT), pose(&moved, &UPRIGHT));
            }
        }
        // Only the moved joint's angles are computed anew: the knee moves one of the ten.
        let mut knee = q;
        knee[Joint::LKneePitch.index()] += 0.1;
        let reused = base.reuse(&knee);
        let same = (0..10)
            .filter(|&i| reused.sin_cos[i] == base.sin_cos[i])
            .count();
        assert_eq!(same, 9);
    }

    #[test]
    fn straight_legs_put_the_soles_a_leg_length_below_the_hips() {
        let p = pose(&arms_down(), &UPRIGHT);
        for (side, y) in [(0, HIP_OFFSET_Y), (1, -HIP_OFFSET_Y)] {
            let s = p.sole[side];
            assert!(s[0].abs() < 1e-12 && (s[1] - y).abs() < 1e-12);
            assert!((s[2] + HIP_OFFSET_Z + LEG_LENGTH).abs() < 1e-12);
            assert_eq!((p.sole_pitch[side], p.sole_roll[side]), (0.0, 0.0));
        }
        // Symmetric pose: the centre of mass is on the mid-plane and above the hips.
        assert!(p.com[1].abs() < 1e-12 && p.com[0].abs() < 1e-12);
        assert!(p.com[2] > -HIP_OFFSET_Z && p.com[2] < 0.05, "{:?}", p.com);
    }

    #[test]
    fn bent_knees_with_matching_hip_and_ankle_keep_the_sole_flat() {
        // θ_h = −0.4, θ_k = 0.8, θ_a = −0.4: sole pitch 0; ankle x = −0.1·sin(−0.4) −
        // 0.1029·sin(0.4) = 0.03894 − 0.04007 = −0.00113 m.
        let mut q = arms_down();
        q[Joint::LHipPitch.index()] = -0.4;
        q[Joint::LKneePitch.index()] = 0.8;
        q[Joint::LAnklePitch.index()] = -0.4;
        let p = pose(&q, &UPRIGHT);
        assert!(p.sole_pitch[0].abs() < 1e-15);
        let expect = -THIGH_LENGTH * (-0.4f64).sin() - TIBIA_LENGTH * 0.4f64.sin();
        assert!((p.sole[0][0] - expect).abs() < 1e-12);
        assert!((expect + 0.00113).abs() < 1e-5);
        // Hip roll 0.1 moves the left foot outwards (+y): a_z = −0.2029·cos 0.4 = −0.186884,
        // y = 0.05 + 0.186884·sin 0.1 = 0.068657.
        q[Joint::LHipRoll.index()] = 0.1;
        assert!((pose(&q, &UPRIGHT).sole[0][1] - 0.068657).abs() < 1e-5);
    }

    #[test]
    fn arms_forward_move_the_centre_of_mass_forward() {
        let down = pose(&arms_down(), &UPRIGHT).com[0];
        let forward = pose(&[0.0; NUM_JOINTS], &UPRIGHT).com[0];
        // 2 arms · 0.57858 kg · 0.4 · 0.16095 m / 5.24843 kg = 0.014194 m.
        assert!(
            (forward - down - 0.014194).abs() < 1e-5,
            "{}",
            forward - down
        );
    }
}
