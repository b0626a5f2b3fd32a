//! Where each world puts the Arm Control optimum (Section 7.4.1.2): the real return of a
//! constant target b on both shoulder pitches, for b on a grid around p* = π/4, in the real
//! world, the simulator and the grounded simulator.
//!
//! GAT can only help where the simulator's best policy is not the real world's and the
//! grounded simulator's is (Section 7.4.2.1: Simspark's more responsive shoulders teach
//! weaker actions that fall short in Gazebo). The constant targets are the simplest policies
//! on which to read that off: `ripe experiment gat-arm` writes this table as
//! `constant_commands.csv`, with trial 0's first GAT grounding, and its summary names each
//! world's best b.

use std::fmt::Write as _;

use crate::domains::env::Environment;
use crate::domains::truth::monte_carlo_value;
use crate::error::Result;
use crate::grounding::{Grounded, Grounding, family};
use crate::sim::nao_arm::{ARM_JOINTS, NaoArm};
use crate::sim::world::World;

/// The targets b (rad): 0.65 to 0.90 in steps of 0.01, around p* = 0.785.
pub fn targets() -> Vec<f64> {
    (0..=25).map(|i| 0.65 + 0.01 * f64::from(i)).collect()
}

/// θ of the Arm Control family ([`family::nao_arm`]) for the constant target `b` on both
/// shoulders: every intercept b, every weight 0.
pub fn constant_theta(b: f64) -> Vec<f64> {
    let n = family::nao_arm().initial().len();
    let row = n / ARM_JOINTS.len();
    (0..n).map(|i| if i % row == 0 { b } else { 0.0 }).collect()
}

/// The mean return of each constant target of [`targets`] in each world.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// The targets b.
    pub targets: Vec<f64>,
    /// (world's label, its mean return at each target).
    pub worlds: Vec<(String, Vec<f64>)>,
}

impl Sweep {
    /// `episodes` episodes of each target from `seed` in `real`, `sim` and `sim` grounded by
    /// `grounding` at smoothing `alpha`.
    ///
    /// # Errors
    /// A usage error for a grounding of another joint count than the arm's, or α outside
    /// \[0, 1\].
    pub fn measure(
        (real, sim): (&World, &World),
        (grounding, alpha): (&Grounding, f64),
        (episodes, seed): (u64, u64),
    ) -> Result<Sweep> {
        let grounded = Grounded::new(NaoArm::new(sim), grounding.clone(), alpha)?;
        let targets = targets();
        let at = (&targets[..], episodes, seed);
        Ok(Sweep {
            worlds: vec![
                (real.name.clone(), values(&NaoArm::new(real), at)),
                (sim.name.clone(), values(&NaoArm::new(sim), at)),
                (format!("grounded {}", sim.name), values(&grounded, at)),
            ],
            targets,
        })
    }

    /// Each world's best target and its mean return.
    pub fn best(&self) -> Vec<(&str, f64, f64)> {
        self.worlds
            .iter()
            .map(|(label, values)| {
                let (i, v) = values
                    .iter()
                    .enumerate()
                    .max_by(|a, b| a.1.total_cmp(b.1))
                    .expect("at least one target");
                (label.as_str(), self.targets[i], *v)
            })
            .collect()
    }

    /// One row per target: `target`, then each world's mean return (`real`, `sim`,
    /// `grounded_sim` for the bundled pair).
    pub fn csv(&self) -> String {
        let mut out = String::from("target");
        for (label, _) in &self.worlds {
            let _ = write!(out, ",{}", label.replace(' ', "_"));
        }
        out.push('\n');
        for (i, b) in self.targets.iter().enumerate() {
            let _ = write!(out, "{b:.2}");
            for (_, values) in &self.worlds {
                let _ = write!(out, ",{}", values[i]);
            }
            out.push('\n');
        }
        out
    }

    /// A markdown table of each world's best target.
    pub fn summary(&self) -> String {
        let mut out = String::from(
            "| world | best constant target b (rad; p* = 0.785) | its mean return |\n|---|---|---|\n",
        );
        for (label, b, v) in self.best() {
            let _ = writeln!(out, "| {label} | {b:.2} | {v:.0} |");
        }
        out
    }
}

/// The mean return in `env` of each constant target, over `episodes` episodes from `seed`.
fn values<E: Environment>(env: &E, (targets, episodes, seed): (&[f64], u64, u64)) -> Vec<f64> {
    let family = family::nao_arm();
    targets
        .iter()
        .map(|&b| monte_carlo_value(env, &family.policy(&constant_theta(b)), episodes, seed).0)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::env::Point;
    use crate::grounding::{GroundingOptions, record_log};
    use crate::sim::nao_arm::HORIZON;

    #[test]
    fn a_constant_theta_commands_its_target_whatever_the_state() {
        let policy = family::nao_arm().policy(&constant_theta(0.81));
        let mut mean = [0.0; 2];
        for x in [[1.57, 1.57, 1.57, 1.57], [0.7, 0.9, 0.75, 0.95]] {
            assert!(policy.mean(&Point::Vector(x.to_vec()), &mut mean));
            assert_eq!(mean, [0.81, 0.81]);
        }
    }

    #[test]
    fn the_real_worlds_gain_moves_the_best_constant_target_above_the_simulators() {
        // `real`'s actuators reach 0.97 of a command (sample_data/worlds/real.json): a target
        // near p* = 0.785 that `sim` holds just short of 45° takes the real arm past it,
        // which ends the episode, so real's best constant target is the larger.
        let (real, sim) = (
            World::bundled("real").unwrap(),
            World::bundled("sim").unwrap(),
        );
        let start = family::nao_arm().policy(&constant_theta(0.85));
        let real_log = record_log(&NaoArm::new(&real), &start, HORIZON, 1, (0, 20)).unwrap();
        let sim_log = record_log(&NaoArm::new(&sim), &start, HORIZON, 2, (0, 20)).unwrap();
        let grounding = Grounding::fit(
            &real_log,
            &sim_log,
            &GroundingOptions {
                history: 6,
                ..GroundingOptions::default()
            },
        )
        .unwrap();
        let sweep = Sweep::measure((&real, &sim), (&grounding, 1.0), (10, 3)).unwrap();
        let best = sweep.best();
        assert_eq!(best.len(), 3);
        let (b_real, b_sim) = (best[0].1, best[1].1);
        assert!(b_real > b_sim, "{best:?}");
        assert!((0.78..=0.84).contains(&b_sim), "{best:?}");
        let csv = sweep.csv();
        assert_eq!(csv.lines().count(), 27);
        assert!(csv.starts_with("target,real,sim,grounded_sim\n0.65,"));
    }
}
