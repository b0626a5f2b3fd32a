//! The NAO's body in the diagnosis of a walk log: the gyroscope, the torso's pitch and roll
//! and the pelvis' forward travel, replayed from the measured joint angles, with the
//! world-level effects of the library — gyroscope bias, gyroscope noise, ground friction and
//! the torso's mass placement (Section 7.4.1's simulator and robot differ in them, as
//! SimSpark and the NAO do).
//!
//! The body does not push back on the servos (`sim::body`), so it replays from the logged
//! angles: the joints' replay ([`super::nao`]) tests the actuators, this one the body, and an
//! error in one does not leak into the other's fit.
//!
//! # Replay
//! The body starts standing on the logged start angles and follows the logged angles. Before
//! each cycle it is moved forward so that its pelvis is where the log says (the feet, torso,
//! centre of mass and ZMP together): a foot that slid a little more in the replay than on the
//! robot would otherwise leave every later position off by the difference. In [`Mode::OneStep`]
//! the torso's pitch and roll are also set to the logged ones before each cycle, and
//! `pelvis.forward` is the logged position plus the cycle's predicted travel; in
//! [`Mode::OpenLoop`] it is the sum of the predicted travels. What the log does not hold (the
//! centre of mass' velocity, the tipping, the settling) is carried on by the replay.
//!
//! # Variables
//! `gyro.pitch_rate`, `gyro.roll_rate` (rad/s), `torso.pitch`, `torso.roll` (rad),
//! `torso.pitch_rate`, `torso.roll_rate` (rad/s: the logged tilt differenced over the control
//! cycle, the rate the gyroscope measures) and `pelvis.forward` (m: x_t − x_0, the running sum
//! of the log's rewards R_t = x_{t+1} − x_t).
//!
//! The gyroscope is replayed as the sensor it is: its reading is predicted from the logged
//! rotation (the torso's logged rates plus the bias), so its residual is the sensor's own
//! error and not the body model's. Were it predicted from the replayed rotation, a tip that
//! came a cycle early would swamp a bias of a few mrad/s. The body model's rotation is judged
//! on the torso's tilt and rates instead. So the bias and the noise change only the
//! gyroscope; friction and the torso's mass change the tilt, its rates and the pelvis, and
//! are fitted with each other.
//!
//! Gyroscope noise changes no prediction, only the spread of the residuals about them, so it
//! is a noise candidate ([`noise_library`]) named from the residuals' white-noise level.
//!
//! # Limits
//! Where π_0's stance foot slides into a stumble (grip μ below about 0.6 in `sim`) or the walk
//! tips over, a little more or less grip or torso mass changes when the replay tips, and least
//! squares has narrow valleys rather than one: friction is then found within a few per cent,
//! and the torso's mass not at all, the tilt's residual reported unexplained. (With the rigid
//! body of the versions before [`crate::sim::compliance`], π_0 fell after 1–1.5 s in the
//! bundled `real` world and its torso placement went unnamed; now it walks there, and the
//! diagnosis names it.)

use super::effect::{Candidate, Param, Scale};
use super::replay::{Mode, Trace};
use crate::sim::NUM_JOINTS;
use crate::sim::body::BodyState;
use crate::sim::kinematics::pose;
use crate::sim::nao_walk_engine::BLEND_CYCLES;
use crate::sim::robot::{body_params, torso_mass};
use crate::sim::walk_engine::CYCLE;
use crate::sim::walk_rollouts::LoggedWalk;
use crate::sim::world::World;

/// The body's variables, in trace order after the joints.
pub const VARIABLES: [&str; 7] = [
    "gyro.pitch_rate",
    "gyro.roll_rate",
    "torso.pitch",
    "torso.roll",
    "torso.pitch_rate",
    "torso.roll_rate",
    "pelvis.forward",
];

/// The units of [`VARIABLES`].
pub const UNITS: [&str; 7] = ["rad/s", "rad/s", "rad", "rad", "rad/s", "rad/s", "m"];

/// Index of `torso.pitch`, the first of the body model's own variables, among [`VARIABLES`].
const TILT: usize = 2;

/// Index of `torso.pitch_rate` among [`VARIABLES`].
const RATE: usize = 4;

/// Index of `pelvis.forward` among [`VARIABLES`].
const FORWARD: usize = 6;

/// Grid points of the friction's fit: the pelvis' travel jumps where a little more or less
/// grip turns a slide of the stance foot into a stumble, so its least squares has many
/// narrow valleys, and 121 points over \[0.1, 2\] (2.5% apart) put one near the deepest.
const FRICTION_POINTS: usize = 121;

/// Grid points per parameter of the torso's fit (2 mm and 25 g apart), for the same reason.
const TORSO_POINTS: usize = 21;

/// The site of the gyroscope's effects.
const GYROSCOPE: &str = "gyroscope";

/// The site of the ground's effects.
const GROUND: &str = "ground";

/// The site of the torso's mass placement.
const TORSO: &str = "torso";

/// The body's effects, as candidates against `world`, its variables starting at trace index
/// `first`.
pub fn library(world: &World, first: usize) -> Vec<Candidate> {
    let bias = |axis: usize, name: &str| {
        Param::new(
            name,
            "rad/s",
            -0.1,
            0.1,
            Scale::Linear,
            world.gyro.bias[axis],
        )
    };
    vec![
        Candidate {
            effect: "gyroscope bias".into(),
            site: GYROSCOPE.into(),
            params: vec![bias(0, "gyro.bias.pitch"), bias(1, "gyro.bias.roll")],
            variables: vec![first, first + 1],
        },
        Candidate {
            effect: "torso mass placement".into(),
            site: TORSO.into(),
            params: vec![
                Param::new(
                    "torso.com_x",
                    "m",
                    -0.02,
                    0.02,
                    Scale::Linear,
                    world.torso.com_x,
                )
                .dense(TORSO_POINTS),
                Param::new(
                    "torso.payload",
                    "kg",
                    0.0,
                    0.5,
                    Scale::Linear,
                    world.torso.payload,
                )
                .dense(TORSO_POINTS),
            ],
            variables: (first + TILT..first + VARIABLES.len()).collect(),
        },
        Candidate {
            effect: "ground friction".into(),
            site: GROUND.into(),
            params: vec![
                Param::new(
                    "ground.friction",
                    "",
                    0.1,
                    2.0,
                    Scale::Log,
                    world.ground.friction,
                )
                .dense(FRICTION_POINTS),
            ],
            variables: (first + TILT..first + VARIABLES.len()).collect(),
        },
    ]
}

/// The body's noise candidates against `world`: the gyroscope's noise on both its readings.
pub fn noise_library(world: &World, first: usize) -> Vec<Candidate> {
    vec![Candidate {
        effect: "gyroscope noise".into(),
        site: GYROSCOPE.into(),
        params: vec![Param::new(
            "gyro.noise_std",
            "rad/s",
            0.0,
            1.0,
            Scale::Linear,
            world.gyro.noise_std,
        )],
        variables: vec![first, first + 1],
    }]
}

/// Sets `candidate`'s parameters to `params` in `world` where it is one of the body's; returns
/// whether it was.
pub fn apply(world: &mut World, candidate: &Candidate, params: &[f64]) -> bool {
    if ![GYROSCOPE, GROUND, TORSO].contains(&candidate.site.as_str()) {
        return false;
    }
    for (spec, &value) in candidate.params.iter().zip(params) {
        match spec.name.as_str() {
            "gyro.bias.pitch" => world.gyro.bias[0] = value,
            "gyro.bias.roll" => world.gyro.bias[1] = value,
            "gyro.noise_std" => world.gyro.noise_std = value.max(0.0),
            "ground.friction" => world.ground.friction = value,
            "torso.com_x" => world.torso.com_x = value,
            "torso.payload" => world.torso.payload = value.max(0.0),
            _ => {}
        }
    }
    true
}

/// The body replayed under `world` from the joint angles `start` and `angles` (T × 15, after
/// each command) in `mode`; `measured` (T × 7, [`VARIABLES`]) gives the logged values a
/// one-step replay starts each cycle from, and the logged rotation the gyroscope reads.
/// T × 7 predictions, step-major.
pub fn replay(
    world: &World,
    start: &[f64],
    angles: &Trace,
    measured: &Trace,
    mode: Mode,
) -> Vec<f64> {
    let torso = torso_mass(world);
    let params = body_params(world);
    let joints = |row: &[f64]| -> [f64; NUM_JOINTS] { std::array::from_fn(|i| row[i]) };
    let mut body = BodyState::standing(&pose(&joints(start), &torso));
    let x0 = body.pelvis()[0];
    let steps = angles.steps();
    let mut out = Vec::with_capacity(steps * VARIABLES.len());
    let mut travelled = 0.0;
    for (t, row) in angles.values.chunks(angles.variables).enumerate() {
        if t > 0 {
            if mode == Mode::OneStep {
                body.tilt = [measured.at(t - 1, TILT), measured.at(t - 1, TILT + 1)];
            }
            let logged = x0 + measured.at(t - 1, FORWARD);
            let dx = logged - body.pelvis()[0];
            shift_forward(&mut body, dx);
        }
        let before = body.pelvis()[0];
        body.update(&pose(&joints(row), &torso), &params, world.control_dt);
        let travel = body.pelvis()[0] - before;
        travelled += travel;
        let forward = match mode {
            Mode::OneStep => before - x0 + travel,
            Mode::OpenLoop => travelled,
        };
        let gyro = world
            .gyro
            .mean_reading([measured.at(t, RATE), measured.at(t, RATE + 1)]);
        let [pitch, roll] = body.tilt;
        let [pitch_rate, roll_rate] = body.tilt_rate;
        out.extend([
            gyro[0], gyro[1], pitch, roll, pitch_rate, roll_rate, forward,
        ]);
    }
    out
}

/// The closed-loop check of a walk log's diagnosis, as a sentence: the log's walk engine run
/// again on its episodes' streams in the `original` world and the `corrected` one, against
/// the logged velocity — v(π, real) − v(π, sim) of the policy itself, not of its logged joint
/// motion.
pub fn closed_loop_note(walk: &LoggedWalk, original: &World, corrected: &World) -> String {
    let (before, after) = (walk.velocity_in(original), walk.velocity_in(corrected));
    format!(
        "Closed loop: the log's walk engine, run again on its {} episodes' streams, walks {:.4} \
         m/s in the log, {:.4} m/s in the original world (gap v(π, real) − v(π, sim) = {:+.2} \
         cm/s) and {:.4} m/s in the corrected one (gap {:+.2} cm/s).",
        walk.episodes,
        walk.velocity,
        before,
        100.0 * (walk.velocity - before),
        after,
        100.0 * (walk.velocity - after)
    )
}

/// Moves the whole body `dx` forward (m): the feet, the torso, the centre of mass and the ZMP.
fn shift_forward(body: &mut BodyState, dx: f64) {
    for f in &mut body.feet {
        f[0] += dx;
    }
    body.torso[0] += dx;
    body.com[0] += dx;
    body.kin_com[0] += dx;
    body.zmp[0] += dx;
}

/// The walk's value in a trace of the body's variables starting at index `first`: the average
/// forward velocity after the engine's blend into walking (Section 7.4.1.4's v(θ), m/s), or
/// `None` for an episode that ends within the blend.
pub fn velocity(trace: &Trace, first: usize) -> Option<f64> {
    let steps = trace.steps();
    (steps > BLEND_CYCLES).then(|| {
        let x = |t: usize| trace.at(t, first + FORWARD);
        (x(steps - 1) - x(BLEND_CYCLES - 1)) / ((steps - BLEND_CYCLES) as f64 * CYCLE)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candidates_change_only_their_own_fields() {
        let sim = World::bundled("sim").unwrap();
        for c in library(&sim, 15).iter().chain(&noise_library(&sim, 15)) {
            let mut w = sim.clone();
            assert!(apply(&mut w, c, &c.current()), "{}", c.label());
            assert_eq!(w, sim, "{} at its current values", c.label());
        }
        let bias = &library(&sim, 15)[0];
        let mut w = sim.clone();
        apply(&mut w, bias, &[0.02, -0.01]);
        assert_eq!(w.gyro.bias, [0.02, -0.01]);
        assert_eq!(bias.variables, vec![15, 16]);
        let joint = Candidate {
            site: "LKneePitch".into(),
            ..bias.clone()
        };
        assert!(!apply(&mut w, &joint, &[0.5, 0.5]));
    }

    #[test]
    fn the_velocity_is_the_travel_after_the_blend_over_its_time() {
        // pelvis.forward = 0.002·t m after cycle t: 2 mm per 10 ms cycle is 0.2 m/s.
        let steps = BLEND_CYCLES + 30;
        let trace = Trace {
            variables: VARIABLES.len(),
            values: (0..steps)
                .flat_map(|t| [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.002 * t as f64])
                .collect(),
        };
        assert!((velocity(&trace, 0).unwrap() - 0.2).abs() < 1e-12);
        let short = Trace {
            variables: VARIABLES.len(),
            values: vec![0.0; BLEND_CYCLES * VARIABLES.len()],
        };
        assert_eq!(velocity(&short, 0), None);
    }
}
