//! Forward and inverse kinematics of the NAO's legs from its published dimensions.
//!
//! Frame: the torso, upright, x forward, y left, z up; angles follow the right-hand rule about
//! each joint's axis, as in Aldebaran's conventions (a positive pitch swings the leg back, a
//! positive roll swings it left). Each leg is the chain
//! hip yaw-pitch (about an axis 45° between y and z) → hip roll (x) → hip pitch (y) →
//! thigh → knee pitch (y) → tibia → ankle pitch (y) → ankle roll (x) → foot height to the sole.
//! The NAO's two hip yaw-pitch joints share one motor, so both legs get the same angle ψ.

use super::dimensions::{FOOT_HEIGHT, HIP_OFFSET_Y, HIP_OFFSET_Z, THIGH_LENGTH, TIBIA_LENGTH};

/// A 3-vector.
pub type Vec3 = [f64; 3];
/// A rotation matrix, rows first.
pub type Mat3 = [[f64; 3]; 3];

/// Which leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The left leg (+y).
    Left,
    /// The right leg (−y).
    Right,
}

impl Side {
    /// +1 for the left side, −1 for the right.
    pub fn sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }

    /// The other side.
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

/// The five angles of one leg below the shared hip yaw-pitch (rad).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegAngles {
    /// Hip roll.
    pub hip_roll: f64,
    /// Hip pitch.
    pub hip_pitch: f64,
    /// Knee pitch (≥ 0: the knee bends backward only).
    pub knee_pitch: f64,
    /// Ankle pitch.
    pub ankle_pitch: f64,
    /// Ankle roll.
    pub ankle_roll: f64,
}

/// Where a sole is and how it is turned, in the torso frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootPose {
    /// The point of the sole under the ankle (m).
    pub sole: Vec3,
    /// The foot's orientation.
    pub rotation: Mat3,
}

/// The hip joint of `side` in the torso frame: 0.05 m to the side, 0.085 m down.
pub fn hip(side: Side) -> Vec3 {
    [0.0, side.sign() * HIP_OFFSET_Y, -HIP_OFFSET_Z]
}

/// The sole of `side` for hip yaw-pitch `psi` and `leg`'s angles.
///
/// # Formula
/// R = R_a(ψ)·R_x(hip roll)·R_y(hip pitch); knee = hip + R·(0, 0, −l_thigh);
/// R ← R·R_y(knee); ankle = knee + R·(0, 0, −l_tibia); R ← R·R_y(ankle pitch)·R_x(ankle roll);
/// sole = ankle + R·(0, 0, −h_foot), with a = (0, 1, −s)/√2 for side s = ±1 (left +1).
pub fn forward(side: Side, psi: f64, leg: &LegAngles) -> FootPose {
    let mut r = mul(
        &mul(&axis_angle(yaw_pitch_axis(side), psi), &rot_x(leg.hip_roll)),
        &rot_y(leg.hip_pitch),
    );
    let knee = add(hip(side), apply(&r, [0.0, 0.0, -THIGH_LENGTH]));
    r = mul(&r, &rot_y(leg.knee_pitch));
    let ankle = add(knee, apply(&r, [0.0, 0.0, -TIBIA_LENGTH]));
    r = mul(&mul(&r, &rot_y(leg.ankle_pitch)), &rot_x(leg.ankle_roll));
    FootPose {
        sole: add(ankle, apply(&r, [0.0, 0.0, -FOOT_HEIGHT])),
        rotation: r,
    }
}

/// The leg angles that put the sole of `side` at `sole` (torso frame) with the sole level
/// (its normal along the torso's z), given the hip yaw-pitch `psi`.
///
/// The foot's yaw is then whatever ψ gives it. A point beyond the straight leg's reach is
/// approached along the line from the hip: the leg is then straight and the sole level, short
/// of the target.
///
/// # Formula
/// ankle target p = sole + (0, 0, h_foot); v = R_a(ψ)ᵀ·(p − hip) = (x, y, z);
/// hip roll = atan2(y, −z); r = √(y² + z²); d = √(x² + r²) (capped at l₁ + l₂);
/// knee = acos((d² − l₁² − l₂²) / (2 l₁ l₂)) (law of cosines);
/// hip pitch = atan2(−x, r) − atan2(l₂ sin knee, l₁ + l₂ cos knee);
/// ankle: with z_s = R_legᵀ·e_z the world vertical in the tibia frame,
/// ankle roll = −asin(z_s,y), ankle pitch = atan2(z_s,x, z_s,z), so that
/// R_y(pitch)·R_x(roll)·e_z = z_s.
pub fn inverse(side: Side, psi: f64, sole: Vec3) -> LegAngles {
    let yaw_pitch = axis_angle(yaw_pitch_axis(side), psi);
    let target = add(sole, [0.0, 0.0, FOOT_HEIGHT]);
    let [x, y, z] = apply(&transpose(&yaw_pitch), sub(target, hip(side)));
    let hip_roll = y.atan2(-z);
    let r = y.hypot(z);
    let (l1, l2) = (THIGH_LENGTH, TIBIA_LENGTH);
    let d = x.hypot(r).min(l1 + l2);
    let cos_knee = ((d * d - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
    let knee_pitch = cos_knee.acos();
    let hip_pitch = (-x).atan2(r) - (l2 * knee_pitch.sin()).atan2(l1 + l2 * knee_pitch.cos());
    let leg = mul(
        &mul(&yaw_pitch, &rot_x(hip_roll)),
        &rot_y(hip_pitch + knee_pitch),
    );
    let [zx, zy, zz] = apply(&transpose(&leg), [0.0, 0.0, 1.0]);
    LegAngles {
        hip_roll,
        hip_pitch,
        knee_pitch,
        ankle_pitch: zx.atan2(zz),
        ankle_roll: -zy.clamp(-1.0, 1.0).asin(),
    }
}

/// The foot's yaw (rad, about z; positive turns the toes left) of rotation `r`.
pub fn yaw(r: &Mat3) -> f64 {
    r[1][0].atan2(r[0][0])
}

/// The hip yaw-pitch axis of `side`: (0, 1, −s)/√2, so that a positive ψ turns both feet's toes
/// inward and a negative ψ turns them outward.
fn yaw_pitch_axis(side: Side) -> Vec3 {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    [0.0, h, -side.sign() * h]
}

fn rot_x(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

fn rot_y(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

/// Rodrigues' rotation by `a` about the unit `axis`.
fn axis_angle(axis: Vec3, a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    let t = 1.0 - c;
    let [x, y, z] = axis;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

fn transpose(a: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = a[j][i];
        }
    }
    m
}

fn apply(a: &Mat3, v: Vec3) -> Vec3 {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOL: f64 = 1e-9;

    fn close(a: Vec3, b: Vec3, tol: f64) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < tol)
    }

    #[test]
    fn straight_legs_put_the_soles_under_the_hips() {
        // Hip at z = −0.085, then 0.100 + 0.1029 + 0.04519 m of leg: sole at z = −0.33309.
        let pose = forward(Side::Left, 0.0, &LegAngles::default());
        assert!(close(pose.sole, [0.0, 0.05, -0.33309], TOL));
        let pose = forward(Side::Right, 0.0, &LegAngles::default());
        assert!(close(pose.sole, [0.0, -0.05, -0.33309], TOL));
    }

    #[test]
    fn knee_bend_matches_the_law_of_cosines() {
        // Hip 0.23 m above the sole: hip–ankle distance d = 0.23 − 0.04519 = 0.18481 m;
        // cos(knee) = (d² − 0.1² − 0.1029²) / (2·0.1·0.1029) = 0.0135663 / 0.02058 = 0.659200,
        // knee = acos(0.659200) = 0.85104 rad (cos 0.85104 = 0.659200; the 0.8513 once written
        // here was a slip of the hand computation, cos 0.8513 = 0.65900).
        let expected = 0.85104;
        let leg = inverse(Side::Left, 0.0, [0.0, 0.05, -0.085 - 0.23]);
        assert!((leg.knee_pitch - expected).abs() < 1e-4);
        // Straight down: hip pitch and ankle pitch split the knee between them.
        assert!(leg.hip_pitch < 0.0 && leg.ankle_pitch < 0.0);
        assert!((leg.hip_pitch + leg.knee_pitch + leg.ankle_pitch).abs() < TOL);
        assert!(leg.hip_roll.abs() < TOL && leg.ankle_roll.abs() < TOL);
    }

    #[test]
    fn inverse_then_forward_returns_the_target_with_a_level_sole() {
        for side in [Side::Left, Side::Right] {
            for &psi in &[0.0, -0.3, 0.2] {
                for &(dx, dy, dz) in &[
                    (0.0, 0.0, 0.0),
                    (0.04, 0.0, 0.0),
                    (-0.05, 0.02, 0.01),
                    (0.03, -0.015, 0.025),
                ] {
                    let sole = add(add(hip(side), [dx, dy, -0.23]), [0.0, 0.0, dz]);
                    let leg = inverse(side, psi, sole);
                    let pose = forward(side, psi, &leg);
                    assert!(close(pose.sole, sole, 1e-9), "{side:?} {psi} {sole:?}");
                    // The sole's normal is the torso's z.
                    let r = pose.rotation;
                    assert!(close([r[0][2], r[1][2], r[2][2]], [0.0, 0.0, 1.0], 1e-9));
                }
            }
        }
    }

    #[test]
    fn out_of_reach_gives_a_straight_leg_toward_the_target() {
        let leg = inverse(Side::Left, 0.0, [0.0, 0.05, -0.6]);
        assert!(leg.knee_pitch.abs() < 1e-6);
        let pose = forward(Side::Left, 0.0, &leg);
        assert!(close(pose.sole, [0.0, 0.05, -0.33309], 1e-6));
    }

    #[test]
    fn negative_yaw_pitch_turns_the_toes_outward_on_both_sides() {
        // ψ = −0.3 about (0, 1, ∓1)/√2: yaw component about ±z of about 0.3/√2 ≈ 0.21 rad.
        for side in [Side::Left, Side::Right] {
            let sole = add(hip(side), [0.0, 0.0, -0.23]);
            let pose = forward(side, -0.3, &inverse(side, -0.3, sole));
            let turn = yaw(&pose.rotation) * side.sign();
            assert!(turn > 0.15 && turn < 0.3, "{side:?}: {turn}");
        }
    }
}
