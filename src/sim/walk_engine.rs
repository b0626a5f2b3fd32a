//! A UNSW-style walk engine: walk commands (forward, left, turn) in, the 15 joint targets of
//! Section 7.4.1.1 out, every 10 ms, shaped by the 15 parameters of Table 7.1.
//!
//! Section 7.4.1.4 optimises the open source UNSW walk engine (Ashar et al., 2015; Hall et al.,
//! 2016), which Hengst (2014) describes. This is an implementation of that description, not of
//! its code: the dissertation names the parameters and their initial values (Table 7.1) and the
//! features below; where it is silent the choices are this file's and are said so.
//!
//! - **Step period.** Each step (one foot's swing) lasts `base_walk_period`; the support
//!   switches at its end.
//! - **Command limits.** The requested command is clipped to the ellipsoid with semi-axes
//!   (max forward, max left, max turn) ([`clip_to_ellipsoid`]); at each step the command in
//!   effect moves toward it by at most the three max changes ([`rate_limit`]); both in
//!   [`super::walk_command`].
//! - **Foot placement.** As in Hengst (2014), the support foot moves back under the hip at the
//!   commanded speed (linearly in the step's phase) while the swing foot moves forward to mirror
//!   it (along a piecewise parabola), so a step covers forward·T. Sideways and turning steps
//!   open on the side of motion and close on the next step. Every foot is placed `com_offset`
//!   behind its hip.
//! - **Foot lift.** The swing foot rises along the parabola 4φ(1 − φ) of the step's phase φ to
//!   base leg lift + forward extra·|forward|/max forward + left extra·|left|/max left; the first
//!   step from standing lifts 1/start lift divisor of that ([`lift_height`]).
//! - **Sideways sway.** Hengst's walk rocks the body over the support foot; here the rock is
//!   planned with the linear inverted pendulum of height `pendulum_height` (Kajita et al.,
//!   2001): the periodic pendulum solution that keeps the zero-moment point over the support
//!   foot ([`sway`]). The dissertation does not say how the pendulum height enters the engine;
//!   this is this implementation's use of it.
//! - **Arm swing.** Each shoulder pitches by arm swing × the opposite foot's forward position,
//!   so an arm swings forward with the opposite foot.
//! - **Gyro feedback.** The low-passed gyro rates are added to the support ankle's pitch and
//!   roll ([`GYRO_GAIN`], not in Table 7.1) to damp the torso's rocking.
//! - **Joint targets** come from the legs' inverse kinematics ([`super::leg_ik`]) with the hips
//!   `walk_hip_height` above the soles.

use std::f64::consts::{FRAC_PI_2, SQRT_2};

use super::joints::{Joint, NUM_JOINTS};
use super::leg_ik::{self, Side, Vec3};
use super::walk_command::{WalkCommand, clip_to_ellipsoid, rate_limit};
use super::walk_params::WalkParams;

/// The control cycle (s): the NAO's 10 ms.
pub const CYCLE: f64 = 0.01;

/// Gravity (m/s²) of the sway pendulum.
const GRAVITY: f64 = 9.81;

/// Support-ankle correction per rad/s of low-passed gyro rate (s), pitch and roll alike: a torso
/// pitching forward (roll to the right) pitches (rolls) the support ankle the other way.
pub const GYRO_GAIN: f64 = 0.05;

/// Weight of the newest gyro reading in the low-pass filter, per cycle (a time constant of
/// about 0.1 s).
///
/// The support ankle's correction turns the torso itself, which the gyroscope then reads: a
/// correction G·ḡ_k tilts the torso by about −G·(ḡ_k − ḡ_{k−1}) within a cycle Δt, so with
/// filter weight a the filtered rate follows ḡ_{k+1} = (1 − a − aG/Δt)·ḡ_k + (aG/Δt)·ḡ_{k−1}.
/// With G = [`GYRO_GAIN`] = 0.05 s and Δt = 0.01 s (G/Δt = 5) that recursion is stable only for
/// small a: a = 0.5 has a root at −2.9 (the feedback rings up and the walk falls within a
/// second), a = 0.1 has roots 0.93 and −0.53.
pub const GYRO_FILTER: f64 = 0.1;

/// Shoulder roll that holds the arms clear of the body (rad; outward on both sides).
pub const ARM_ROLL: f64 = 0.1;

/// The swing foot's peak lift (m) for a step with command `c`.
///
/// # Formula
/// H = (base leg lift + forward extra·|f|/F + left extra·|l|/L) / (start lift divisor on the
/// first step from standing, else 1).
pub fn lift_height(c: WalkCommand, first_step: bool, p: &WalkParams) -> f64 {
    let h = p.base_leg_lift
        + p.forward_extra_foot_height * c.forward.abs() / p.max_forward
        + p.left_extra_foot_height * c.left.abs() / p.max_left;
    if first_step {
        h / p.start_lift_divisor
    } else {
        h
    }
}

/// The lift profile at phase φ ∈ \[0, 1\] of a step: the parabola 4φ(1 − φ), 1 at mid-step.
pub fn lift_profile(phase: f64) -> f64 {
    4.0 * phase * (1.0 - phase)
}

/// The swing foot's progress at phase φ: a piecewise parabola from 0 to 1 that starts and ends
/// at rest (2φ² up to φ = ½, then 1 − 2(1 − φ)²).
pub fn swing_profile(phase: f64) -> f64 {
    if phase < 0.5 {
        2.0 * phase * phase
    } else {
        1.0 - 2.0 * (1.0 - phase) * (1.0 - phase)
    }
}

/// How far the hips have swayed toward the support foot at phase φ of a step of period `t` (m).
///
/// # Formula
/// The linear inverted pendulum ÿ = (y − p)/T_c², T_c = √(h/g), h = pendulum height, with the
/// zero-moment point p at the support foot's y_f = 0.05 m (the hip offset) during the step, has
/// the periodic solution that crosses the midline at each support switch:
/// y(φ) = y_f·(1 − cosh((φ − ½)·t/T_c) / cosh(t/(2 T_c))); 0 at φ = 0 and 1, largest mid-step.
pub fn sway(phase: f64, period: f64, p: &WalkParams) -> f64 {
    let tc = (p.pendulum_height / 1000.0 / GRAVITY).sqrt();
    let y_f = super::dimensions::HIP_OFFSET_Y;
    y_f * (1.0 - ((phase - 0.5) * period / tc).cosh() / (period / (2.0 * tc)).cosh())
}

/// Where a foot is relative to its neutral spot under its hip (m), and the hip yaw-pitch.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Placement {
    /// Forward offset of the left and right foot.
    x: [f64; 2],
    /// Sideways offset of the left and right foot.
    y: [f64; 2],
    /// Hip yaw-pitch ψ (rad).
    psi: f64,
}

/// The walk engine's state between cycles.
#[derive(Debug, Clone, PartialEq)]
pub struct WalkEngine {
    params: WalkParams,
    /// The command in effect for the current step.
    command: WalkCommand,
    walking: bool,
    first_step: bool,
    support: Side,
    /// Time into the current step (s).
    time: f64,
    start: Placement,
    goal: Placement,
    now: Placement,
    lift: f64,
    gyro: [f64; 2],
}

impl WalkEngine {
    /// A standing engine with parameters `params`.
    pub fn new(params: WalkParams) -> WalkEngine {
        WalkEngine {
            params,
            command: WalkCommand::default(),
            walking: false,
            first_step: false,
            support: Side::Right,
            time: 0.0,
            start: Placement::default(),
            goal: Placement::default(),
            now: Placement::default(),
            lift: 0.0,
            gyro: [0.0; 2],
        }
    }

    /// The parameters.
    pub fn params(&self) -> &WalkParams {
        &self.params
    }

    /// The command in effect for the current step (after the ellipsoid and the rate limits).
    pub fn command(&self) -> WalkCommand {
        self.command
    }

    /// True while stepping; false while standing.
    pub fn is_walking(&self) -> bool {
        self.walking
    }

    /// The support foot of the current step (while walking).
    pub fn support(&self) -> Side {
        self.support
    }

    /// One 10 ms cycle: advances the gait toward `target` and returns the 15 joint targets
    /// (radians, in [`Joint`] order, inside the joints' ranges). `gyro` is the gyroscope's
    /// (forward–backward = pitch rate, side-to-side = roll rate) in rad/s, as the robot's
    /// sensors read it.
    pub fn tick(&mut self, target: WalkCommand, gyro: [f64; 2]) -> [f64; NUM_JOINTS] {
        filter_gyro(&mut self.gyro, gyro);
        self.plan(target).targets(self.gyro)
    }

    /// One 10 ms cycle without the gyroscope: advances the gait toward `target` and returns
    /// the pose, which [`Pose::targets`] turns into [`Self::tick`]'s joint targets for any
    /// low-passed gyro rate. The gait itself never reads the gyroscope (only the support
    /// ankle's correction does), so a fixed command gives the same poses whatever the robot
    /// does.
    pub fn plan(&mut self, target: WalkCommand) -> Pose {
        let target = clip_to_ellipsoid(target, &self.params);
        if self.walking {
            self.time += CYCLE;
            if self.time >= self.params.base_walk_period - 1e-9 {
                self.time -= self.params.base_walk_period;
                self.support = self.support.other();
                self.first_step = false;
                self.now = self.goal;
                if target.is_zero() && self.command.is_zero() && self.now == Placement::default() {
                    self.walking = false;
                } else {
                    self.begin_step(target);
                }
            }
        } else if !target.is_zero() {
            self.walking = true;
            self.first_step = true;
            self.time = 0.0;
            // The foot on the side of the sideways or turning motion steps first.
            self.support = if target.left < 0.0 || (target.left == 0.0 && target.turn < 0.0) {
                Side::Left
            } else {
                Side::Right
            };
            self.begin_step(target);
        }
        self.advance();
        self.pose()
    }

    /// The soles' target positions (left, right) in the torso frame (m), before gyro feedback.
    pub fn soles(&self) -> [Vec3; 2] {
        let sway = if self.walking {
            let period = self.params.base_walk_period;
            sway(self.phase(), period, &self.params) * self.support.sign()
        } else {
            0.0
        };
        [Side::Left, Side::Right].map(|side| {
            let i = index(side);
            let lift = if self.walking && side != self.support {
                self.lift * lift_profile(self.phase())
            } else {
                0.0
            };
            let hip = leg_ik::hip(side);
            [
                hip[0] + self.now.x[i] - self.params.com_offset,
                hip[1] + self.now.y[i] - sway,
                hip[2] - self.params.walk_hip_height + lift,
            ]
        })
    }

    /// The joint targets of a robot standing still with these parameters (what [`Self::tick`]
    /// returns for a zero command from standing, with the gyro at rest).
    pub fn standing_pose(params: WalkParams) -> [f64; NUM_JOINTS] {
        WalkEngine::new(params).pose().targets([0.0; 2])
    }

    fn phase(&self) -> f64 {
        (self.time / self.params.base_walk_period).clamp(0.0, 1.0)
    }

    /// Starts a step: the command moves toward `target`, and the feet's goals follow from it.
    fn begin_step(&mut self, target: WalkCommand) {
        let p = self.params;
        self.command = rate_limit(self.command, target, &p);
        self.start = self.now;
        let c = self.command;
        let period = p.base_walk_period;
        let (swing, support) = (index(self.support.other()), index(self.support));
        let swing_sign = self.support.other().sign();
        let (step_x, step_y, step_turn) = (c.forward * period, c.left * period, c.turn * period);
        let mut goal = Placement::default();
        goal.x[swing] = step_x / 2.0;
        goal.x[support] = -step_x / 2.0;
        // A sideways step opens when the swing foot is on the side of motion, closes otherwise.
        if step_y * swing_sign > 0.0 {
            goal.y[swing] = step_y;
            goal.y[support] = -step_y;
        }
        // A turning step opens the toes outward (ψ < 0) on the side of the turn; ψ turns each
        // foot by about ψ/√2 (see `leg_ik`), so ψ = −√2·|turn·T| turns the feet apart by 2·turn·T.
        if step_turn * swing_sign > 0.0 {
            goal.psi = -SQRT_2 * step_turn.abs();
        }
        self.goal = goal;
        self.lift = lift_height(c, self.first_step, &p);
    }

    /// Moves the feet to where the current phase puts them.
    fn advance(&mut self) {
        if !self.walking {
            return;
        }
        let phase = self.phase();
        let swing = index(self.support.other());
        let (s, g) = (self.start, self.goal);
        for i in 0..2 {
            let f = if i == swing {
                swing_profile(phase)
            } else {
                phase
            };
            self.now.x[i] = s.x[i] + (g.x[i] - s.x[i]) * f;
            self.now.y[i] = s.y[i] + (g.y[i] - s.y[i]) * f;
        }
        self.now.psi = s.psi + (g.psi - s.psi) * phase;
    }

    /// The current placement's pose: its 15 joint targets with arm swing, before gyro feedback.
    fn pose(&self) -> Pose {
        let mut q = [0.0; NUM_JOINTS];
        let mut gain = [0.0; 2];
        let soles = self.soles();
        let psi = self.now.psi;
        q[Joint::LHipYawPitch.index()] = psi;
        for side in [Side::Left, Side::Right] {
            let leg = leg_ik::inverse(side, psi, soles[index(side)]);
            let supporting = !self.walking || side == self.support;
            gain[index(side)] = if supporting { GYRO_GAIN } else { 0.0 };
            let [roll, pitch, knee, ankle_pitch, ankle_roll] = super::kinematics::LEGS[index(side)];
            q[roll.index()] = leg.hip_roll;
            q[pitch.index()] = leg.hip_pitch;
            q[knee.index()] = leg.knee_pitch;
            q[ankle_pitch.index()] = leg.ankle_pitch;
            q[ankle_roll.index()] = leg.ankle_roll;
        }
        let swing = self.params.arm_swing;
        q[Joint::LShoulderPitch.index()] = FRAC_PI_2 - swing * self.now.x[index(Side::Right)];
        q[Joint::RShoulderPitch.index()] = FRAC_PI_2 - swing * self.now.x[index(Side::Left)];
        q[Joint::LShoulderRoll.index()] = ARM_ROLL;
        q[Joint::RShoulderRoll.index()] = -ARM_ROLL;
        Pose { joints: q, gain }
    }
}

/// Low-passes the gyroscope: one cycle of the engine's filter (weight [`GYRO_FILTER`]) from
/// `filtered` toward `reading` (rad/s, pitch then roll).
pub fn filter_gyro(filtered: &mut [f64; 2], reading: [f64; 2]) {
    for (g, new) in filtered.iter_mut().zip(reading) {
        *g += GYRO_FILTER * (new - *g);
    }
}

/// One cycle's joint targets before the gyro feedback and the joints' ranges: what
/// [`WalkEngine::plan`] returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// The 15 targets (rad, [`Joint`] order), the ankles uncorrected.
    joints: [f64; NUM_JOINTS],
    /// The ankle correction per rad/s of low-passed gyro rate of the left and right leg:
    /// [`GYRO_GAIN`] on a support leg, 0 on a swing leg.
    gain: [f64; 2],
}

impl Pose {
    /// The joint targets with the support ankles corrected by the low-passed gyro rates
    /// `gyro` (pitch, roll; rad/s), clamped into the joints' ranges.
    ///
    /// # Formula
    /// q_ankle pitch += G·ḡ_pitch and q_ankle roll += G·ḡ_roll on each leg, G its gain.
    pub fn targets(&self, gyro: [f64; 2]) -> [f64; NUM_JOINTS] {
        let mut q = self.joints;
        for (legs, gain) in super::kinematics::LEGS.iter().zip(self.gain) {
            let [.., ankle_pitch, ankle_roll] = *legs;
            q[ankle_pitch.index()] += gain * gyro[0];
            q[ankle_roll.index()] += gain * gyro[1];
        }
        for (j, v) in Joint::ALL.into_iter().zip(q.iter_mut()) {
            *v = j.clamp_angle(*v);
        }
        q
    }
}

fn index(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::sim::walk_command::tests::{close, cmd};
    use crate::sim::walk_params::INITIAL;

    const P: WalkParams = INITIAL;

    /// Ticks until the engine has begun `n` steps (the step in progress counts).
    fn run_steps(engine: &mut WalkEngine, target: WalkCommand, n: usize) {
        let mut support = None;
        let mut begun = 0;
        while begun < n || engine.time + CYCLE < engine.params.base_walk_period - 1e-9 {
            engine.tick(target, [0.0; 2]);
            if support != Some(engine.support) {
                support = Some(engine.support);
                begun += 1;
            }
        }
    }

    #[test]
    fn the_engine_reaches_full_speed_in_two_steps() {
        let mut e = WalkEngine::new(P);
        e.tick(WalkCommand::forward(1.0), [0.0; 2]);
        // Clipped to 0.3, then limited to 0.15 on the first step and 0.3 on the second.
        assert!(close(e.command(), WalkCommand::forward(0.15)));
        run_steps(&mut e, WalkCommand::forward(1.0), 2);
        assert!(close(e.command(), WalkCommand::forward(0.3)));
    }

    #[test]
    fn lift_grows_with_the_command_and_the_first_step_is_lower() {
        // First step at 0.15 m/s: (0.012 + 0.01·0.15/0.3) / 3.5 = 0.017 / 3.5 = 0.0048571 m.
        assert!((lift_height(WalkCommand::forward(0.15), true, &P) - 0.017 / 3.5).abs() < 1e-15);
        // Full speed forward and left: 0.012 + 0.01 + 0.02 = 0.042 m.
        assert!((lift_height(cmd(0.3, 0.2, 0.0), false, &P) - 0.042).abs() < 1e-15);
        assert_eq!(lift_profile(0.0), 0.0);
        assert_eq!(lift_profile(0.5), 1.0);
        assert_eq!(lift_profile(1.0), 0.0);
        assert_eq!(lift_profile(0.25), 0.75);
        // In the engine: the swing sole's highest point over the first and the third step. A
        // step's swing foot is known from its first cycle on (the support switches there), and
        // its last cycle is the one before the next switch.
        let mut e = WalkEngine::new(P);
        let ground = e.soles()[0][2];
        let peak = |e: &mut WalkEngine| {
            e.tick(WalkCommand::forward(0.3), [0.0; 2]);
            let swing = index(e.support.other());
            let mut top = e.soles()[swing][2] - ground;
            while e.time + CYCLE < P.base_walk_period - 1e-9 {
                e.tick(WalkCommand::forward(0.3), [0.0; 2]);
                top = top.max(e.soles()[swing][2] - ground);
            }
            top
        };
        let first = peak(&mut e);
        // Phase on the 10 ms grid comes within 0.005/0.23 of ½: profile ≥ 1 − 4·0.0217² > 0.998.
        assert!(
            first <= 0.017 / 3.5 + 1e-12 && first > 0.998 * 0.017 / 3.5,
            "{first}"
        );
        peak(&mut e);
        let third = peak(&mut e);
        assert!(third <= 0.022 + 1e-12 && third > 0.998 * 0.022, "{third}");
    }

    #[test]
    fn steady_steps_cover_forward_times_period_and_arms_swing_against_the_opposite_foot() {
        let mut e = WalkEngine::new(P);
        run_steps(&mut e, WalkCommand::forward(0.3), 3);
        // The third step (at full speed) is on its last cycle; the next cycle switches the
        // support and shows where the step ended: the foot that swung is 0.3·0.23/2 = 0.0345 m
        // ahead of its neutral spot (which is 0.01 m behind the hip) and now supports, the
        // other 0.0345 m behind and about to swing.
        let swung = e.support.other();
        let q = e.tick(WalkCommand::forward(0.3), [0.0; 2]);
        assert_eq!(e.support, swung);
        let half = 0.3 * 0.23 / 2.0;
        let soles = e.soles();
        assert!((soles[index(swung)][0] - (half - 0.01)).abs() < 1e-12);
        assert!((soles[index(swung.other())][0] - (-half - 0.01)).abs() < 1e-12);
        // The arm opposite the forward foot is forward (pitch below π/2) by 6·0.0345 = 0.207 rad.
        let (forward_arm, back_arm) = match swung {
            Side::Left => (Joint::RShoulderPitch, Joint::LShoulderPitch),
            Side::Right => (Joint::LShoulderPitch, Joint::RShoulderPitch),
        };
        assert!((q[forward_arm.index()] - (FRAC_PI_2 - 0.207)).abs() < 1e-12);
        assert!((q[back_arm.index()] - (FRAC_PI_2 + 0.207)).abs() < 1e-12);
    }

    #[test]
    fn zero_command_stands_still_with_the_feet_under_the_hips() {
        let mut e = WalkEngine::new(P);
        let stand = WalkEngine::standing_pose(P);
        for _ in 0..500 {
            assert_eq!(e.tick(WalkCommand::default(), [0.0; 2]), stand);
            assert!(!e.is_walking());
        }
        // 0.01 m behind each hip (the centre-of-mass offset), 0.23 m below it.
        for (sole, y) in e.soles().iter().zip([0.05, -0.05]) {
            let expected = [-0.01, y, -0.085 - 0.23];
            assert!(
                sole.iter()
                    .zip(&expected)
                    .all(|(a, b)| (a - b).abs() < 1e-15)
            );
        }
        // The legs mirror each other and the yaw-pitch is zero.
        assert_eq!(stand[Joint::LHipYawPitch.index()], 0.0);
        assert!((stand[Joint::LHipRoll.index()] + stand[Joint::RHipRoll.index()]).abs() < 1e-12);
        assert!(
            (stand[Joint::LKneePitch.index()] - stand[Joint::RKneePitch.index()]).abs() < 1e-12
        );
    }

    #[test]
    fn walking_winds_down_to_standing_when_the_command_returns_to_zero() {
        let mut e = WalkEngine::new(P);
        run_steps(&mut e, WalkCommand::forward(0.3), 4);
        for _ in 0..200 {
            e.tick(WalkCommand::default(), [0.0; 2]);
        }
        assert!(!e.is_walking());
        assert_eq!(
            e.tick(WalkCommand::default(), [0.0; 2]),
            WalkEngine::standing_pose(P)
        );
    }

    #[test]
    fn sway_follows_the_periodic_pendulum() {
        // T_c = √(0.3/9.81) = 0.174874 s; cosh(0.23/(2·0.174874)) = cosh(0.657615) = 1.224134;
        // mid-step sway 0.05·(1 − 1/1.224134) = 0.0091548 m.
        assert!(sway(0.0, 0.23, &P).abs() < 1e-15);
        assert!(sway(1.0, 0.23, &P).abs() < 1e-15);
        assert!((sway(0.5, 0.23, &P) - 0.009154812790239681).abs() < 1e-12);
        // While walking the hips sway toward the support foot: both soles move the other way.
        let mut e = WalkEngine::new(P);
        let neutral = e.soles();
        for _ in 0..11 {
            e.tick(WalkCommand::forward(0.1), [0.0; 2]);
        }
        let shift = e.support.sign() * (e.soles()[0][1] - neutral[0][1]);
        assert!(shift < -0.008, "{shift}");
    }

    #[test]
    fn gyro_feedback_moves_only_the_support_ankle() {
        let mut quiet = WalkEngine::new(P);
        let mut shaken = WalkEngine::new(P);
        for _ in 0..5 {
            quiet.tick(WalkCommand::forward(0.2), [0.0; 2]);
        }
        for _ in 0..5 {
            shaken.tick(WalkCommand::forward(0.2), [0.4, 0.2]);
        }
        let base = quiet.tick(WalkCommand::forward(0.2), [0.0; 2]);
        let q_next = shaken.tick(WalkCommand::forward(0.2), [0.4, 0.2]);
        // Filtered rate after 6 readings: 0.4·(1 − 0.9⁶) = 0.4·0.468559 = 0.1874236 (roll
        // 0.0937118); gain 0.05 s.
        let (pitch, roll, other) = match shaken.support {
            Side::Left => (Joint::LAnklePitch, Joint::LAnkleRoll, Joint::RAnklePitch),
            Side::Right => (Joint::RAnklePitch, Joint::RAnkleRoll, Joint::LAnklePitch),
        };
        let d = |j: Joint| q_next[j.index()] - base[j.index()];
        assert!((d(pitch) - 0.05 * 0.187_423_6).abs() < 1e-12);
        assert!((d(roll) - 0.05 * 0.093_711_8).abs() < 1e-12);
        assert_eq!(d(other), 0.0);
    }

    #[test]
    fn sideways_and_turning_steps_open_on_the_side_of_motion() {
        let mut e = WalkEngine::new(P);
        e.tick(cmd(0.0, 0.2, 0.8), [0.0; 2]);
        // The left foot swings first, outward; the hip yaw-pitch opens the toes (ψ < 0).
        assert_eq!(e.support, Side::Right);
        assert!(e.goal.y[0] > 0.0 && e.goal.y[1] < 0.0 && e.goal.psi < 0.0);
        run_steps(&mut e, cmd(0.0, 0.2, 0.8), 2);
        // The closing step brings both back.
        assert_eq!(e.support, Side::Left);
        assert_eq!((e.goal.y, e.goal.psi), ([0.0; 2], 0.0));
    }
}
