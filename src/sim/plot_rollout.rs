//! `ripe plot-rollout`: one joint's command and position over time in several worlds, as SVG
//! (the style of Figs. 7.6–7.7).

use std::path::Path;

use rand::SeedableRng;

use super::joints::{Joint, NUM_JOINTS};
use super::nao_walk_linear::LinearWalkPolicy;
use super::robot::{Robot, STAND, Sensors};
use super::world::World;
use crate::domains::env::EnvRng;
use crate::error::Result;
use crate::experiments::svg::{Series, time_series};

/// What drives the robot during a rollout.
#[derive(Debug, Clone, PartialEq)]
pub enum Driver {
    /// The standing pose, with this joint target (rad) held on the plotted joint.
    Constant(f64),
    /// The linear walk policy of Section 7.4.1.3 on (gyro x, gyro y, t).
    Walk(Box<LinearWalkPolicy>),
}

impl Driver {
    /// The 15 joint targets for `joint` after the sensors read `s`.
    pub fn command(&self, joint: Joint, s: &Sensors) -> [f64; NUM_JOINTS] {
        match self {
            Driver::Constant(value) => {
                let mut c = STAND;
                c[joint.index()] = *value;
                c
            }
            Driver::Walk(p) => p.act(&[s.gyro[1], s.gyro[0], s.time]),
        }
    }
}

/// One joint's signal over a rollout.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// The world's name.
    pub world: String,
    /// Time after each cycle (s).
    pub time: Vec<f64>,
    /// The joint's target in each cycle (rad).
    pub command: Vec<f64>,
    /// The joint's angle after each cycle (rad).
    pub position: Vec<f64>,
    /// The robot fell during the rollout.
    pub fell: bool,
}

/// Runs `steps` control cycles in `world` from reset (seeded by `seed`) and records `joint`.
pub fn trace(world: &World, joint: Joint, driver: &Driver, steps: usize, seed: u64) -> Trace {
    let mut robot = Robot::new(world);
    let mut rng = EnvRng::seed_from_u64(seed);
    robot.reset(&mut rng);
    let mut out = Trace {
        world: world.name.clone(),
        time: Vec::with_capacity(steps),
        command: Vec::with_capacity(steps),
        position: Vec::with_capacity(steps),
        fell: false,
    };
    for _ in 0..steps {
        let command = driver.command(joint, &robot.sensors());
        robot.step(&command, &mut rng);
        let s = robot.sensors();
        out.time.push(s.time);
        out.command.push(command[joint.index()]);
        out.position.push(s.joint_positions[joint.index()]);
        out.fell |= s.fell;
    }
    out
}

/// The SVG of `traces` of `joint`: per world its command (dashed) and position, in degrees.
pub fn render(joint: Joint, traces: &[Trace]) -> String {
    let series: Vec<Series> = traces
        .iter()
        .flat_map(|t| {
            let line = |label: String, ys: &[f64], dashed: bool| Series {
                label,
                points: t
                    .time
                    .iter()
                    .zip(ys)
                    .map(|(&x, &y)| (x, y.to_degrees(), 0.0, 0.0))
                    .collect(),
                dashed,
            };
            [
                line(format!("{} command", t.world), &t.command, true),
                line(format!("{} position", t.world), &t.position, false),
            ]
        })
        .collect();
    time_series(
        &format!("{} in {}", joint.name(), world_names(traces)),
        "time (s)",
        "angle (degrees)",
        &series,
    )
}

fn world_names(traces: &[Trace]) -> String {
    traces
        .iter()
        .map(|t| t.world.as_str())
        .collect::<Vec<_>>()
        .join(" and ")
}

/// Traces `joint` in every world, renders them and writes the SVG to `dest` atomically.
///
/// # Errors
/// An I/O error when `dest` cannot be written.
pub fn plot_rollout(
    worlds: &[World],
    joint: Joint,
    driver: &Driver,
    steps: usize,
    seed: u64,
    dest: &Path,
) -> Result<Vec<Trace>> {
    let traces: Vec<Trace> = worlds
        .iter()
        .map(|w| trace(w, joint, driver, steps, seed))
        .collect();
    crate::io::write::write_text_atomic(dest, &render(joint, &traces))?;
    Ok(traces)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cycles until the joint has covered half the way from its start to `target`.
    fn half_way(t: &Trace, target: f64) -> usize {
        let start = std::f64::consts::FRAC_PI_2;
        t.position
            .iter()
            .position(|&q| (q - start).abs() >= 0.5 * (target - start).abs())
            .unwrap_or(usize::MAX)
    }

    #[test]
    fn fig_7_6_sim_follows_a_constant_command_at_once_and_real_slowly() {
        // A constant −15° LShoulderPitch command from the hanging arm (90°).
        let target = (-15.0f64).to_radians();
        let driver = Driver::Constant(target);
        let joint = Joint::LShoulderPitch;
        let sim = trace(&World::bundled("sim").unwrap(), joint, &driver, 150, 1);
        let real = trace(&World::bundled("real").unwrap(), joint, &driver, 150, 1);
        let (hs, hr) = (half_way(&sim, target), half_way(&real, target));
        assert!(hs <= 5, "sim takes {hs} cycles to go half way");
        assert!(hr >= 4 * hs.max(1), "real takes {hr} cycles, sim {hs}");
        // Both get there within 1.5 s, sim within 1°.
        assert!((sim.position[149] - target).abs() < 1f64.to_radians());
        assert!((real.position[149] - target).abs() < 5f64.to_radians());
        assert!(sim.command.iter().all(|&c| c == target));
    }

    #[test]
    fn the_plot_has_a_command_and_a_position_line_per_world() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("arm.svg");
        let worlds = [
            World::bundled("sim").unwrap(),
            World::bundled("real").unwrap(),
        ];
        let traces = plot_rollout(
            &worlds,
            Joint::LShoulderPitch,
            &Driver::Constant(0.5),
            50,
            0,
            &dest,
        )
        .unwrap();
        assert_eq!(traces.len(), 2);
        let svg = std::fs::read_to_string(&dest).unwrap();
        assert_eq!(svg.matches("<polyline").count(), 4);
        assert!(svg.contains("real position") && svg.contains("sim command"));
    }
}
