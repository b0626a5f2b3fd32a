//! `ripe plot-rollout`: one joint's command and position over time in several NAO worlds, as
//! SVG (Figs. 7.6–7.7).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use ripe::sim::Joint;
use ripe::sim::plot_rollout::{Driver, plot_rollout};
use ripe::sim::world::World;

/// Arguments of `ripe plot-rollout`.
#[derive(Debug, Args)]
pub struct PlotRolloutArgs {
    /// The joint, by Aldebaran's name (e.g. LShoulderPitch, RAnklePitch).
    #[arg(long, default_value = "LShoulderPitch", value_name = "JOINT")]
    pub joint: String,

    /// Worlds: bundled names (sim, real, real-arm, real-loaded) or world files (repeatable).
    #[arg(long = "world", default_values_t = ["sim".to_string(), "real".to_string()], value_name = "WORLD")]
    pub worlds: Vec<String>,

    /// A constant target for the joint, in degrees (every other joint stands).
    #[arg(
        long,
        default_value_t = -15.0,
        value_name = "DEGREES",
        conflicts_with = "policy",
        allow_negative_numbers = true
    )]
    pub command: f64,

    /// Drive the robot with a linear walk policy file (JSON: w, b, c) instead.
    #[arg(long, value_name = "FILE")]
    pub policy: Option<PathBuf>,

    /// Control cycles (10 ms each).
    #[arg(long, default_value_t = 150, value_name = "N")]
    pub steps: usize,

    /// Seed of the worlds' noise.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,

    /// The SVG to write.
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
}

/// Runs `ripe plot-rollout`.
pub fn run(args: PlotRolloutArgs) -> anyhow::Result<()> {
    let joint = Joint::from_name(&args.joint)
        .ok_or_else(|| ripe::Error::usage(format!("unknown joint {:?}", args.joint)))?;
    let worlds = args
        .worlds
        .iter()
        .map(|w| World::named_or_read(w).with_context(|| format!("reading --world {w}")))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let driver = match &args.policy {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading --policy {}", path.display()))?;
            Driver::Walk(Box::new(serde_json::from_str(&text).with_context(
                || format!("--policy {}: not a linear walk policy", path.display()),
            )?))
        }
        None => Driver::Constant(args.command.to_radians()),
    };
    let traces = plot_rollout(&worlds, joint, &driver, args.steps, args.seed, &args.output)
        .with_context(|| format!("writing {}", args.output.display()))?;
    for t in &traces {
        let last = t.position.last().copied().unwrap_or(f64::NAN);
        super::say(format!(
            "{}: {} ends at {:.2} degrees{}",
            t.world,
            joint.name(),
            last.to_degrees(),
            if t.fell { " (fell)" } else { "" }
        ))?;
    }
    super::say(format!("wrote {}", args.output.display()))
}
