//! Body dynamics: the torso's motion over the stance foot, support switching, foot slip, the
//! tipping of a foot about its edge and the fall.
//!
//! # Formula
//! The joint angles give the pose (`kinematics`). With the stance sole flat on the ground the
//! torso's world pitch/roll are minus the stance sole's pitch/roll relative to the torso (a
//! load-weighted blend of both soles in double support), and the torso origin is the stance
//! sole minus the rotated sole vector: P = F_st − R·s_st. The other foot touches down when its
//! sole comes within `contact_height` of the ground and becomes the stance foot if it would go
//! below it. In double support the torso follows a load-weighted mean of what each foot
//! implies (weight from where the centre of mass lies between the feet), and the feet slide to
//! agree — shuffling feet in antiphase without lifting them does not move the body.
//!
//! A foot seldom lands exactly level with the one it takes over from (an ankle offset or the
//! slack of backlash tilts it a little), so the orientation the soles imply jumps when the
//! support changes. The body does not turn in no time: the jump goes into a settling offset
//! σ, added to the torso's pitch and roll, that keeps the orientation continuous and decays
//! as σ ← σ·e^(−Δt/τ) with τ = [`SETTLE_TIME`] while the landed foot comes flat. The same
//! offset takes up the change of the double-support blend as the load shifts between the feet.
//!
//! The linear inverted pendulum (LIPM) of height h over the support gives the zero-moment
//! point of the joint-driven motion, p = c − (h/g)·c̈ (per horizontal axis), with c the
//! centre of mass that loads the soles: the kinematic centre of mass followed through the
//! body's compliance at the world's natural frequency ([`super::compliance`]; a rigid body
//! takes the kinematic one itself). While p stays inside the support polygon (the stance sole's
//! rectangle, or the box around both in double support) the foot stays flat. When p passes an
//! edge e the foot tips about it: the tipping displacement d of the centre of mass obeys d̈ =
//! (g/h)·(d + (p − e)), with d kept on the side it tipped to and reset to rest when it lands
//! back (d = h·δ for a tilt δ of the whole body about the edge). In single support the stance
//! foot slips when the centre of mass' horizontal acceleration would need more than
//! μ·g of friction: the excess moves the foot. The robot has fallen when the torso tilts
//! more than `max_tilt` or a tip passes `max_tip`.

use super::compliance::follow;
use super::dimensions::{FOOT_LENGTH, FOOT_TOE, FOOT_WIDTH, HIP_OFFSET_Z};
use super::kinematics::Pose;

/// Gravity (m/s²).
pub const GRAVITY: f64 = 9.81;

/// Time constant τ (s) with which the body settles onto a foot that landed tilted relative to
/// the one before (chosen here: five control cycles of the NAO's 10 ms, about the time its
/// soles take to come flat after a touchdown).
pub const SETTLE_TIME: f64 = 0.05;

/// Which feet carry the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Support {
    /// The left foot alone.
    Left,
    /// The right foot alone.
    Right,
    /// Both feet.
    Double,
}

impl Support {
    /// 0 = left, 1 = right, 2 = double (for logs).
    pub fn code(self) -> usize {
        match self {
            Support::Left => 0,
            Support::Right => 1,
            Support::Double => 2,
        }
    }
}

/// The ground and fall constants of a world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyParams {
    /// Foot–ground friction coefficient μ.
    pub friction: f64,
    /// Sole height (m) under which a foot counts as touching the ground.
    pub contact_height: f64,
    /// Torso tilt (rad) beyond which the robot has fallen.
    pub max_tilt: f64,
    /// Tipping displacement (m) beyond which the robot has fallen.
    pub max_tip: f64,
    /// Natural frequency ω (rad/s) with which the centre of mass follows the joints' motion
    /// ([`super::compliance::follow`]); 0: a rigid body.
    pub compliance: f64,
}

/// The body's dynamic state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// World (x, y) of each sole, \[left, right\] (m).
    pub feet: [[f64; 2]; 2],
    /// The foot the torso stands on (0 left, 1 right); in double support the more loaded one.
    pub stance: usize,
    /// Both feet on the ground.
    pub double: bool,
    /// The left foot's share of the load in double support (1 in left single support).
    pub load_left: f64,
    /// Tipping displacement d per axis (x, y) (m) and its rate (m/s).
    pub tip: [f64; 2],
    /// d's rate (m/s).
    pub tip_rate: [f64; 2],
    /// Torso world pitch and roll (rad).
    pub tilt: [f64; 2],
    /// Torso pitch and roll rates over the last cycle (rad/s).
    pub tilt_rate: [f64; 2],
    /// The settling offset σ of pitch and roll (rad): what is left of the orientation jumps of
    /// support changes.
    pub settle: [f64; 2],
    /// Torso origin in the world (m).
    pub torso: [f64; 3],
    /// Centre of mass (x, y) and its velocity (m, m/s).
    pub com: [f64; 2],
    /// The centre of mass' velocity (m/s).
    pub com_velocity: [f64; 2],
    /// The centre of mass of the joint-driven (untipped) motion as the soles feel it: the
    /// kinematic one followed through the compliance (m), for the ZMP.
    pub kin_com: [f64; 2],
    /// Its velocity (m/s).
    pub kin_velocity: [f64; 2],
    /// Height of the centre of mass above the ground (m).
    pub height: f64,
    /// The last zero-moment point of the joint-driven motion (m).
    pub zmp: [f64; 2],
    /// The robot has fallen.
    pub fell: bool,
}

/// `v` rotated by the torso's world orientation: R = R_y(pitch)·R_x(roll).
pub(crate) fn rotate(v: [f64; 3], (sp, cp): (f64, f64), (sr, cr): (f64, f64)) -> [f64; 3] {
    let y = v[1] * cr - v[2] * sr;
    let z = v[1] * sr + v[2] * cr;
    [v[0] * cp + z * sp, y, -v[0] * sp + z * cp]
}

/// The sole's rectangle as (x range, y range) around the sole point `f`.
fn sole_box(f: [f64; 2]) -> [(f64, f64); 2] {
    [
        (f[0] - (FOOT_LENGTH - FOOT_TOE), f[0] + FOOT_TOE),
        (f[1] - 0.5 * FOOT_WIDTH, f[1] + 0.5 * FOOT_WIDTH),
    ]
}

/// The tipping displacement's new (d, ḋ) after `dt` for ZMP `p` inside \[lo, hi\] or beyond.
fn tip_axis(d: f64, rate: f64, p: f64, (lo, hi): (f64, f64), omega2: f64, dt: f64) -> (f64, f64) {
    let edge = if d > 0.0 || (d == 0.0 && p > hi) {
        hi
    } else if d < 0.0 || p < lo {
        lo
    } else {
        return (0.0, 0.0);
    };
    let side = if edge == hi { 1.0 } else { -1.0 };
    let rate = rate + dt * omega2 * (d + (p - edge));
    let next = d + dt * rate;
    if next * side < 0.0 || (next == 0.0 && rate * side <= 0.0) {
        (0.0, 0.0)
    } else {
        (next, rate)
    }
}

impl BodyState {
    /// The body standing in double support on soles placed by `pose`, the torso at the
    /// world origin's (x, y) and at rest.
    pub fn standing(pose: &Pose) -> BodyState {
        let pitch = -0.5 * (pose.sole_pitch[0] + pose.sole_pitch[1]);
        let roll = -0.5 * (pose.sole_roll[0] + pose.sole_roll[1]);
        let (ps, rs) = (pitch.sin_cos(), roll.sin_cos());
        let sole = pose.sole.map(|s| rotate(s, ps, rs));
        let com = rotate(pose.com, ps, rs);
        let z = -0.5 * (sole[0][2] + sole[1][2]);
        let c = [com[0], com[1]];
        BodyState {
            feet: [[sole[0][0], sole[0][1]], [sole[1][0], sole[1][1]]],
            stance: 0,
            double: true,
            load_left: 0.5,
            tip: [0.0; 2],
            tip_rate: [0.0; 2],
            tilt: [pitch, roll],
            tilt_rate: [0.0; 2],
            settle: [0.0; 2],
            torso: [0.0, 0.0, z],
            com: c,
            com_velocity: [0.0; 2],
            kin_com: c,
            kin_velocity: [0.0; 2],
            height: z + com[2],
            zmp: c,
            fell: false,
        }
    }

    /// The torso's pitch and roll that put the supporting soles flat on the ground for `pose`:
    /// minus the stance sole's, or the load-weighted blend of both in double support.
    fn sole_orientation(&self, pose: &Pose) -> [f64; 2] {
        let w = if self.double {
            self.load_left
        } else if self.stance == 0 {
            1.0
        } else {
            0.0
        };
        [
            -(w * pose.sole_pitch[0] + (1.0 - w) * pose.sole_pitch[1]),
            -(w * pose.sole_roll[0] + (1.0 - w) * pose.sole_roll[1]),
        ]
    }

    /// Which feet carry the robot.
    pub fn support(&self) -> Support {
        match (self.double, self.stance) {
            (true, _) => Support::Double,
            (false, 0) => Support::Left,
            (false, _) => Support::Right,
        }
    }

    /// The pelvis (the hips' midpoint) in the world (m).
    pub fn pelvis(&self) -> [f64; 3] {
        let down = rotate(
            [0.0, 0.0, -HIP_OFFSET_Z],
            self.tilt[0].sin_cos(),
            self.tilt[1].sin_cos(),
        );
        [
            self.torso[0] + down[0],
            self.torso[1] + down[1],
            self.torso[2] + down[2],
        ]
    }

    /// Advances the body one control cycle of `dt` seconds to the joints' new `pose`.
    pub fn update(&mut self, pose: &Pose, params: &BodyParams, dt: f64) {
        if self.fell {
            self.tilt_rate = [0.0; 2];
            return;
        }
        let h = self.height.max(0.05);
        // Orientation with the soles flat (blended by load in double support), then settling.
        let [kin_pitch, kin_roll] = self.sole_orientation(pose);
        let kin_pitch = kin_pitch + self.settle[0];
        let kin_roll = kin_roll + self.settle[1];
        let pitch = kin_pitch + self.tip[0] / h;
        let roll = kin_roll - self.tip[1] / h;
        let (ps, rs) = (pitch.sin_cos(), roll.sin_cos());
        let sole = pose.sole.map(|s| rotate(s, ps, rs));
        let com = rotate(pose.com, ps, rs);
        let (st, other) = (self.stance, 1 - self.stance);
        // The torso from the stance foot, and the other sole's height above the ground.
        let mut stance = st;
        let mut torso = [
            self.feet[st][0] - sole[st][0],
            self.feet[st][1] - sole[st][1],
            -sole[st][2],
        ];
        let lift = sole[other][2] - sole[st][2];
        if lift < -params.contact_height {
            // The other foot reaches below the ground: it lands where it is and carries.
            self.feet[other] = [torso[0] + sole[other][0], torso[1] + sole[other][1]];
            stance = other;
            torso[2] = -sole[other][2];
        }
        let was_double = self.double;
        self.double = lift.abs() <= params.contact_height;
        if self.double {
            let (a, b) = (stance, 1 - stance);
            if !was_double && stance == st {
                self.feet[b] = [torso[0] + sole[b][0], torso[1] + sole[b][1]];
            }
            // Load share of foot a from where the centre of mass lies on the line b → a.
            let c = [torso[0] + com[0], torso[1] + com[1]];
            let ab = [
                self.feet[a][0] - self.feet[b][0],
                self.feet[a][1] - self.feet[b][1],
            ];
            let len2 = ab[0] * ab[0] + ab[1] * ab[1];
            let wa = if len2 > 1e-12 {
                (((c[0] - self.feet[b][0]) * ab[0] + (c[1] - self.feet[b][1]) * ab[1]) / len2)
                    .clamp(0.0, 1.0)
            } else {
                0.5
            };
            for k in 0..2 {
                torso[k] = wa * (self.feet[a][k] - sole[a][k])
                    + (1.0 - wa) * (self.feet[b][k] - sole[b][k]);
            }
            for (f, s) in self.feet.iter_mut().zip(&sole) {
                *f = [torso[0] + s[0], torso[1] + s[1]];
            }
            self.load_left = if a == 0 { wa } else { 1.0 - wa };
            self.stance = if self.load_left >= 0.5 { 0 } else { 1 };
        } else {
            let b = 1 - stance;
            self.feet[b] = [torso[0] + sole[b][0], torso[1] + sole[b][1]];
            self.stance = stance;
            self.load_left = if stance == 0 { 1.0 } else { 0.0 };
        }
        // Where the support or the load changed, the orientation the soles now imply differs
        // from the one used: σ takes up the difference, then decays.
        let after = self.sole_orientation(pose);
        let decay = (-dt / SETTLE_TIME).exp();
        self.settle = [kin_pitch - after[0], kin_roll - after[1]].map(|s| s * decay);
        let mut c = [torso[0] + com[0], torso[1] + com[1]];
        let grip = params.friction * GRAVITY;
        for k in 0..2 {
            let v = (c[k] - self.com[k]) / dt;
            let a = (v - self.com_velocity[k]) / dt;
            let excess = a - a.clamp(-grip, grip);
            if !self.double && excess != 0.0 {
                let shift = excess * dt * dt;
                self.feet[self.stance][k] -= shift;
                torso[k] -= shift;
                c[k] -= shift;
            }
            self.com_velocity[k] = (c[k] - self.com[k]) / dt;
            self.com[k] = c[k];
        }
        // ZMP of the joint-driven (untipped) motion and the tipping about the support's edges.
        let (kp, kr) = (kin_pitch.sin_cos(), kin_roll.sin_cos());
        let kin_com = rotate(pose.com, kp, kr);
        let kin_sole = rotate(pose.sole[self.stance], kp, kr);
        let ck = [
            self.feet[self.stance][0] - kin_sole[0] + kin_com[0],
            self.feet[self.stance][1] - kin_sole[1] + kin_com[1],
        ];
        let mut area = sole_box(self.feet[self.stance]);
        if self.double {
            let o = sole_box(self.feet[1 - self.stance]);
            for k in 0..2 {
                area[k] = (area[k].0.min(o[k].0), area[k].1.max(o[k].1));
            }
        }
        let omega2 = GRAVITY / h;
        for k in 0..2 {
            let (c, v) = follow(
                ck[k],
                self.kin_com[k],
                self.kin_velocity[k],
                params.compliance,
                dt,
            );
            let a = (v - self.kin_velocity[k]) / dt;
            self.kin_velocity[k] = v;
            self.kin_com[k] = c;
            self.zmp[k] = c - a / omega2;
            (self.tip[k], self.tip_rate[k]) = tip_axis(
                self.tip[k],
                self.tip_rate[k],
                self.zmp[k],
                area[k],
                omega2,
                dt,
            );
        }
        self.tilt_rate = [(pitch - self.tilt[0]) / dt, (roll - self.tilt[1]) / dt];
        self.tilt = [pitch, roll];
        self.torso = torso;
        self.height = torso[2] + com[2];
        self.fell = pitch.abs() > params.max_tilt
            || roll.abs() > params.max_tilt
            || self.tip[0].abs() > params.max_tip
            || self.tip[1].abs() > params.max_tip;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_by_pitch_moves_up_forward() {
        // R_y(+0.1)·(0, 0, 1) = (sin 0.1, 0, cos 0.1); R_x(+0.1)·(0, 0, 1) = (0, −sin 0.1, cos 0.1).
        let up = [0.0, 0.0, 1.0];
        let p = rotate(up, 0.1f64.sin_cos(), (0.0, 1.0));
        assert!((p[0] - 0.1f64.sin()).abs() < 1e-15 && (p[2] - 0.1f64.cos()).abs() < 1e-15);
        let r = rotate(up, (0.0, 1.0), 0.1f64.sin_cos());
        assert!((r[1] + 0.1f64.sin()).abs() < 1e-15);
    }

    #[test]
    fn tipping_grows_beyond_the_edge_and_lands_back_inside() {
        // ZMP 1 cm past the toe: d̈ = ω²·0.01 > 0 from rest.
        let (d, v) = tip_axis(0.0, 0.0, 0.11, (-0.06, 0.10), 30.0, 0.01);
        assert!((v - 0.003).abs() < 1e-12 && (d - 0.00003).abs() < 1e-12);
        // Inside the sole and at rest: nothing happens.
        assert_eq!(
            tip_axis(0.0, 0.0, 0.05, (-0.06, 0.10), 30.0, 0.01),
            (0.0, 0.0)
        );
        // A small tip with the ZMP well inside falls back and lands at rest.
        let (mut d, mut v) = (0.001, 0.0);
        for _ in 0..200 {
            (d, v) = tip_axis(d, v, 0.0, (-0.06, 0.10), 30.0, 0.01);
        }
        assert_eq!((d, v), (0.0, 0.0));
    }
}
