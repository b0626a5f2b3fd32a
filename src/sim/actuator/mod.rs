//! One joint's actuator: command → calibration → delay → lag → rate limit → servo (with
//! friction and heating) → backlash → link angle. Each stage is its own module with an explicit "off" value,
//! usable alone (issue 9 fits each effect by replaying logs through it).
//!
//! - [`calibration`]: gain and offset error. Off: gain 1, offset 0.
//! - [`delay`]: command delay in control cycles. Off: 0.
//! - [`lag`]: a first-order low-pass filter on the command. Off: time constant 0.
//! - [`rate_limit`]: the target's slew limit. Off: `None`.
//! - [`servo`]: the PD servo with torque limit, stiffness, viscous and Coulomb friction.
//! - [`heating`]: slow gain drift under load. Off: drift 0.
//! - [`backlash`]: play between motor and link. Off: 0.
//!
//! The whole state of a joint is an [`ActuatorState`] (public fields), so a logged state plus
//! the command history replays exactly.

pub mod backlash;
pub mod calibration;
pub mod delay;
pub mod heating;
pub mod lag;
pub mod rate_limit;
pub mod servo;

use serde::{Deserialize, Serialize};

pub use delay::{DelayLine, MAX_DELAY_STEPS};
pub use servo::{Servo, ServoCycle};

/// Every effect of one joint's actuator, as a world file sets it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorParams {
    /// Calibration gain k (1 = off).
    pub gain: f64,
    /// Calibration offset o (rad, 0 = off).
    pub offset: f64,
    /// Command delay d in control cycles (0 = off, at most [`MAX_DELAY_STEPS`]).
    pub delay_steps: usize,
    /// First-order lag time constant τ (s, 0 = off; absent from older world files).
    #[serde(default)]
    pub lag_time_constant: f64,
    /// Target slew limit r (rad/s, `null` = off).
    pub max_rate: Option<f64>,
    /// The servo's constants and friction.
    pub servo: Servo,
    /// Backlash band width w (rad, 0 = off).
    pub backlash: f64,
    /// Heating gain drift δ (0 = off).
    pub heat_drift: f64,
    /// Heating time constant T_h (s).
    pub heat_time_constant: f64,
}

/// The full state of one joint's actuator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorState {
    /// The delay line's commands.
    pub delay: DelayLine,
    /// The lag filter's output of the previous cycle (rad).
    pub lagged: f64,
    /// The rate-limited target of the previous cycle (rad).
    pub target: f64,
    /// The motor's angle (rad).
    pub motor: f64,
    /// The motor's angular velocity (rad/s).
    pub motor_velocity: f64,
    /// The link's angle, what the encoder reads (rad).
    pub link: f64,
    /// The link's angular velocity over the last cycle (rad/s).
    pub link_velocity: f64,
    /// The heat θ.
    pub heat: f64,
}

impl ActuatorState {
    /// A joint at rest at angle `q`, its delay line and target holding `q`, cold.
    pub fn at_rest(q: f64) -> Self {
        ActuatorState {
            delay: DelayLine::filled(q),
            lagged: q,
            target: q,
            motor: q,
            motor_velocity: 0.0,
            link: q,
            link_velocity: 0.0,
            heat: 0.0,
        }
    }
}

/// An actuator ready to step: its parameters, its joint's range and the per-world constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    /// The parameters.
    pub params: ActuatorParams,
    /// (min, max) joint angle (rad).
    pub limits: (f64, f64),
    /// Control cycle Δt (s).
    pub dt: f64,
    /// Integration sub-steps per cycle.
    pub substeps: usize,
    lag: Option<f64>,
    heat_decay: f64,
}

impl Actuator {
    /// An actuator with `params` over `limits`, stepping `dt` seconds in `substeps` sub-steps.
    pub fn new(params: ActuatorParams, limits: (f64, f64), dt: f64, substeps: usize) -> Self {
        Actuator {
            params,
            limits,
            dt,
            substeps: substeps.max(1),
            lag: lag::factor(params.lag_time_constant, dt),
            heat_decay: heating::decay(params.heat_time_constant, dt),
        }
    }

    /// One control cycle with `command` (rad), the link carrying `load` (N·m; gravity's,
    /// [`crate::sim::gravity_load`], or 0): every stage in order.
    pub fn step(&self, s: &mut ActuatorState, command: f64, load: f64) {
        let mut cycle = self.begin(s, command, load);
        for _ in 0..self.substeps {
            self.substep(s, &mut cycle);
        }
        self.finish(s, &cycle);
    }

    /// One control cycle of several joints at once, `commands[i]` to `actuators[i]` and
    /// `states[i]` carrying `loads[i]`: what [`Actuator::step`] does to each, the same bits,
    /// with the joints' servo sub-steps interleaved so that their chains of dependent
    /// divisions overlap. Every actuator must run the same number of sub-steps (one world's).
    pub fn step_all(
        actuators: &[Actuator],
        states: &mut [ActuatorState],
        commands: &[f64],
        loads: &[f64],
    ) {
        const MAX: usize = 32;
        assert!(
            actuators.len() <= MAX
                && states.len() == actuators.len()
                && commands.len() == actuators.len()
                && loads.len() == actuators.len()
        );
        let substeps = actuators.first().map_or(0, |a| a.substeps);
        assert!(actuators.iter().all(|a| a.substeps == substeps));
        let mut cycles = [Cycle::default(); MAX];
        for ((a, s), (c, (&command, &load))) in actuators
            .iter()
            .zip(&mut *states)
            .zip(cycles.iter_mut().zip(commands.iter().zip(loads)))
        {
            *c = a.begin(s, command, load);
        }
        for _ in 0..substeps {
            for ((a, s), c) in actuators.iter().zip(&mut *states).zip(&mut cycles) {
                a.substep(s, c);
            }
        }
        for ((a, s), c) in actuators.iter().zip(states).zip(&cycles) {
            a.finish(s, c);
        }
    }

    /// The stages before the servo: calibration, delay, lag, rate limit; the cycle's servo
    /// constants under the load `load` (N·m).
    #[inline(always)]
    fn begin(&self, s: &mut ActuatorState, command: f64, load: f64) -> Cycle {
        let p = &self.params;
        let (lo, hi) = self.limits;
        let calibrated = calibration::apply(command, p.gain, p.offset);
        let delayed = s.delay.push(calibrated, p.delay_steps);
        s.lagged = lag::filter(s.lagged, delayed, self.lag);
        s.target = rate_limit::limit(s.target, s.lagged, p.max_rate, self.dt).clamp(lo, hi);
        let h = self.dt / self.substeps as f64;
        let k = heating::gain_factor(s.heat, p.heat_drift);
        Cycle {
            servo: p.servo.cycle(k, load, h),
            start: s.link,
            tau: 0.0,
        }
    }

    /// One servo sub-step. The servo moves the motor by what it would move the link; the
    /// link follows through the backlash band. Hitting a joint stop zeroes the velocity.
    #[inline(always)]
    fn substep(&self, s: &mut ActuatorState, cycle: &mut Cycle) {
        let p = &self.params;
        let (lo, hi) = self.limits;
        let (q, v, t) = cycle.servo.step(s.link, s.motor_velocity, s.target);
        let motor = (s.motor + (q - s.link)).clamp(lo, hi);
        s.motor_velocity = if motor == lo || motor == hi { 0.0 } else { v };
        s.motor = motor;
        s.link = backlash::follow(s.link, motor, p.backlash);
        cycle.tau = t;
    }

    /// The stages after the servo: heating and the link's velocity over the cycle.
    #[inline(always)]
    fn finish(&self, s: &mut ActuatorState, cycle: &Cycle) {
        let p = &self.params;
        let load = cycle.tau / (p.servo.stiffness * p.servo.max_torque).max(f64::MIN_POSITIVE);
        s.heat = heating::update(s.heat, load, self.heat_decay);
        s.link_velocity = (s.link - cycle.start) / self.dt;
    }
}

/// A control cycle in progress: the servo's constants (sub-step h, heated gain), the link
/// angle at the start and the last sub-step's torque.
#[derive(Debug, Clone, Copy, Default)]
struct Cycle {
    servo: ServoCycle,
    start: f64,
    tau: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stiff, immediate actuator with every effect off.
    pub(crate) fn ideal() -> ActuatorParams {
        ActuatorParams {
            gain: 1.0,
            offset: 0.0,
            delay_steps: 0,
            lag_time_constant: 0.0,
            max_rate: None,
            servo: Servo {
                kp: 1.0,
                kd: 0.01,
                inertia: 1e-12,
                max_torque: 1e9,
                stiffness: 1.0,
                viscous: 0.0,
                coulomb: 0.0,
            },
            backlash: 0.0,
            heat_drift: 0.0,
            heat_time_constant: 60.0,
        }
    }

    fn response(params: ActuatorParams, steps: usize) -> Vec<f64> {
        let a = Actuator::new(params, (-2.0, 2.0), 0.01, 10);
        let mut s = ActuatorState::at_rest(0.0);
        (0..steps)
            .map(|_| {
                a.step(&mut s, 1.0, 0.0);
                s.link
            })
            .collect()
    }

    #[test]
    fn delay_shifts_the_whole_response_by_d_cycles() {
        let base = response(ideal(), 30);
        let delayed = response(
            ActuatorParams {
                delay_steps: 3,
                ..ideal()
            },
            30,
        );
        assert!(delayed[..3].iter().all(|&q| q == 0.0));
        for t in 3..30 {
            assert!((delayed[t] - base[t - 3]).abs() < 1e-12, "t = {t}");
        }
    }

    #[test]
    fn the_ideal_actuator_is_first_order_with_time_constant_kd_over_kp() {
        // T = 10 ms, h = 1 ms: after one cycle q = 1 − 1.1^{−10} = 0.6145, near 1 − e^{−1}.
        let q = response(ideal(), 1)[0];
        assert!((q - (1.0 - 1.1f64.powi(-10))).abs() < 1e-6, "{q}");
    }

    #[test]
    fn gain_offset_and_joint_limits_shape_the_final_angle() {
        let end = *response(
            ActuatorParams {
                gain: 0.9,
                offset: 0.05,
                ..ideal()
            },
            100,
        )
        .last()
        .unwrap();
        assert!((end - 0.95).abs() < 1e-6, "{end}");
        let a = Actuator::new(ideal(), (-0.5, 0.5), 0.01, 10);
        let mut s = ActuatorState::at_rest(0.0);
        for _ in 0..50 {
            a.step(&mut s, 1.0, 0.0);
        }
        assert!((s.link - 0.5).abs() < 1e-9);
    }

    #[test]
    fn the_lag_filters_the_command_before_the_servo_tracks_it() {
        // τ = 30 ms, Δt = 10 ms: the target after t cycles of a unit step is 1 − e^{−t/3}.
        let lagged = ActuatorParams {
            lag_time_constant: 0.03,
            ..ideal()
        };
        let a = Actuator::new(lagged, (-2.0, 2.0), 0.01, 10);
        let mut s = ActuatorState::at_rest(0.0);
        for t in 1..=10 {
            a.step(&mut s, 1.0, 0.0);
            let expect = 1.0 - (-(t as f64) / 3.0).exp();
            assert!((s.target - expect).abs() < 1e-12, "t = {t}");
        }
        assert!(s.link < response(ideal(), 10)[9]);
    }

    /// Stepping joints together gives each joint the bits of stepping it alone.
    #[test]
    fn stepping_joints_together_equals_stepping_each() {
        let variants = [
            ideal(),
            ActuatorParams {
                delay_steps: 2,
                max_rate: Some(3.0),
                backlash: 0.02,
                heat_drift: 0.3,
                ..ideal()
            },
            ActuatorParams {
                servo: Servo {
                    kp: 5.0,
                    kd: 0.2,
                    inertia: 0.01,
                    max_torque: 0.5,
                    stiffness: 0.8,
                    viscous: 0.05,
                    coulomb: 0.02,
                },
                gain: 0.95,
                offset: 0.01,
                ..ideal()
            },
        ];
        let actuators = variants.map(|p| Actuator::new(p, (-1.0, 1.0), 0.01, 4));
        let mut together = [0.1, -0.2, 0.3].map(ActuatorState::at_rest);
        let mut alone = together;
        for t in 0..80 {
            let commands = [0.9, -1.5, 0.4].map(|c| c * (t as f64 * 0.2).sin());
            let loads = [0.0, 0.2, -0.1].map(|l| l * (t as f64 * 0.1).cos());
            Actuator::step_all(&actuators, &mut together, &commands, &loads);
            for ((a, s), (&c, &l)) in actuators
                .iter()
                .zip(&mut alone)
                .zip(commands.iter().zip(&loads))
            {
                a.step(s, c, l);
            }
            assert_eq!(together, alone, "cycle {t}");
        }
        // The joints moved, and the heating one heated.
        assert!(
            alone
                .iter()
                .zip([0.1, -0.2, 0.3])
                .all(|(s, q0)| s.link != q0)
        );
        assert!(alone[1].heat != 0.0);
    }

    #[test]
    fn replay_from_a_copied_state_is_exact() {
        let params = ActuatorParams {
            delay_steps: 2,
            lag_time_constant: 0.02,
            max_rate: Some(3.0),
            backlash: 0.02,
            heat_drift: 0.3,
            ..ideal()
        };
        let a = Actuator::new(params, (-2.0, 2.0), 0.01, 4);
        let mut s = ActuatorState::at_rest(0.1);
        for t in 0..20 {
            a.step(&mut s, (t as f64 * 0.3).sin(), 0.0);
        }
        let mut copy = s;
        for t in 20..60 {
            let c = (t as f64 * 0.3).sin();
            a.step(&mut s, c, 0.1);
            a.step(&mut copy, c, 0.1);
        }
        assert_eq!(s, copy);
    }
}
