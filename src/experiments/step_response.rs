//! Fig. 7.6: the Arm Control task's LShoulderPitch under a constant command in the real world,
//! the simulator and the grounded simulator, with the command g that the grounded simulator
//! applies instead (Section 7.4.2.1).

use super::svg::{Series, time_series};
use crate::domains::env::Point;
use crate::domains::sample::episode_rng;
use crate::error::Result;
use crate::grounding::{Grounded, Grounding, JointEnvironment};
use crate::sim::nao_arm::{ARM_JOINTS, NaoArm};
use crate::sim::world::World;

/// The command of Fig. 7.6: −15° on both shoulder pitches.
pub const COMMAND_DEGREES: f64 = -15.0;

/// Control cycles drawn (1 s).
pub const STEPS: usize = 100;

/// The first arm joint's angle (rad) after each of `steps` cycles of `command` on every arm
/// joint in `env`, from reset on stream 0 of `seed`, the episode's end ignored; `applied`
/// sees each state after its step.
pub fn response<E: JointEnvironment>(
    env: &E,
    command: f64,
    (steps, seed): (usize, u64),
    mut applied: impl FnMut(&E::State),
) -> Vec<f64> {
    let mut rng = episode_rng(seed, 0);
    let mut state = env.reset(&mut rng);
    let action = Point::Vector(vec![command; ARM_JOINTS.len()]);
    let mut x = vec![0.0; env.joints()];
    (0..steps)
        .map(|_| {
            env.step(&mut state, &action, &mut rng);
            applied(&state);
            env.positions(&state, &mut x);
            x[0]
        })
        .collect()
}

/// Fig. 7.6 as SVG, in degrees over time: the command, real's, `sim`'s and the grounded
/// simulator's position (`grounding` at smoothing `alpha`), and the grounded action.
///
/// # Errors
/// A usage error for a grounding of another joint count than the arm's, or α outside \[0, 1\].
pub fn figure(
    (real, sim): (&World, &World),
    grounding: &Grounding,
    alpha: f64,
    seed: u64,
) -> Result<String> {
    let command = COMMAND_DEGREES.to_radians();
    let grounded = Grounded::new(NaoArm::new(sim), grounding.clone(), alpha)?;
    let mut actions = Vec::with_capacity(STEPS);
    let grounded_state = response(&grounded, command, (STEPS, seed), |s| {
        actions.push(s.last_applied()[0]);
    });
    let run = |world: &World| response(&NaoArm::new(world), command, (STEPS, seed), |_| {});
    let line = |label: &str, ys: &[f64], dashed: bool| Series {
        label: label.into(),
        points: ys
            .iter()
            .enumerate()
            .map(|(t, y)| ((t + 1) as f64, y.to_degrees(), 0.0, 0.0))
            .collect(),
        dashed,
    };
    let series = [
        line("Action", &[command; STEPS], true),
        line("Real State", &run(real), false),
        line("No Grounding State", &run(sim), false),
        line("Grounded State", &grounded_state, false),
        line("Grounded Action", &actions, true),
    ];
    Ok(time_series(
        &format!("LShoulderPitch under a constant {COMMAND_DEGREES}° command (Fig. 7.6)"),
        "control cycle (10 ms)",
        "angle (degrees)",
        &series,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grounding::family;
    use crate::grounding::gsl::GslOptions;
    use crate::grounding::record_log;
    use crate::sim::nao_arm::HORIZON;

    fn rms(a: &[f64], b: &[f64]) -> f64 {
        (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
    }

    /// Grounded with π₀'s data as GAT's first iteration is (50 + 50 trajectories), the
    /// simulator's shoulder follows the −15° step more like real's: slower than plain `sim`'s,
    /// which reaches the command at once (Fig. 7.6's reading).
    #[test]
    fn the_grounded_shoulder_follows_a_step_more_like_real() {
        let (real, sim) = (
            World::bundled("real").unwrap(),
            World::bundled("sim").unwrap(),
        );
        let arm = family::nao_arm();
        let pi0 = arm.policy(arm.initial());
        let options = GslOptions::default();
        let log = |w: &World, seed| record_log(&NaoArm::new(w), &pi0, HORIZON, seed, (0, 50));
        let grounding = Grounding::fit(
            &log(&real, 1).unwrap(),
            &log(&sim, 2).unwrap(),
            &options.grounding,
        )
        .unwrap();
        let command = COMMAND_DEGREES.to_radians();
        let run = |w: &World| response(&NaoArm::new(w), command, (STEPS, 3), |_| {});
        let grounded = Grounded::new(NaoArm::new(&sim), grounding.clone(), 1.0).unwrap();
        let mut applied = Vec::new();
        let g = response(&grounded, command, (STEPS, 3), |s| {
            applied.push(s.last_applied()[0])
        });
        let (r, s) = (run(&real), run(&sim));
        let deg = |v: &[f64], t: usize| v[t].to_degrees();
        for t in [4, 9, 19, 39, 99] {
            println!(
                "cycle {}: real {:.1}°, sim {:.1}°, grounded {:.1}°, grounded action {:.1}°",
                t + 1,
                deg(&r, t),
                deg(&s, t),
                deg(&g, t),
                deg(&applied, t)
            );
        }
        let (sim_error, grounded_error) = (rms(&s, &r), rms(&g, &r));
        println!("RMS vs real: sim {sim_error:.4} rad, grounded {grounded_error:.4} rad");
        assert!(
            grounded_error < 0.7 * sim_error,
            "{grounded_error} vs {sim_error}"
        );
        assert!(
            figure((&real, &sim), &grounding, 1.0, 3)
                .unwrap()
                .starts_with("<svg")
        );
    }
}
