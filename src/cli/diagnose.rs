//! `ripe diagnose --real LOG... --sim WORLD --out DIR`: where the simulator and the measured
//! logs disagree, which effect of the library is missing, the corrected model, and the gap
//! before and after on held-out episodes (issue 9).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use ripe::diagnose::cartpole::{CartPoleModel, CartPoleReplay};
use ripe::diagnose::{DiagnoseOptions, Replay, diagnose, report};
use ripe::diagnose::{nao, nao_body};
use ripe::io::{ColumnMap, LogSet, Needs};
use ripe::sim::walk_rollouts::LoggedWalk;
use ripe::sim::world::World;

use super::output::{create_dir, put};

/// Arguments of `ripe diagnose`.
#[derive(Debug, Args)]
#[command(
    after_help = "Logs: nao-arm and nao-walk-engine logs (ripe gat, ripe generate \
nao-walk) are diagnosed joint by joint against a NAO world, and on a walk log the body too \
(gyroscope bias and noise, ground friction, the torso's mass); cartpole logs against the cart-pole \
model (--sim gym, or a model file this command wrote). Writes DIR/report.md, DIR/report.html, \
DIR/findings.json, SVG plots, and the corrected model (DIR/world.json or DIR/model.json)."
)]
pub struct DiagnoseArgs {
    /// The measured logs: Parquet files, folders of them, or glob patterns.
    #[arg(long, required = true, num_args = 1.., value_name = "LOG")]
    pub real: Vec<PathBuf>,

    /// The simulator: a NAO world (a bundled name, sim, real, real-arm or real-loaded, or a world file), or for
    /// cart-pole logs gym or a cart-pole model file.
    #[arg(long, value_name = "WORLD")]
    pub sim: String,

    /// The output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,

    /// The share of episodes (the last ones) held out to verify on.
    #[arg(long, default_value_t = DiagnoseOptions::default().holdout, value_name = "SHARE")]
    pub holdout: f64,

    /// ΔBIC an effect needs to be named.
    #[arg(long, default_value_t = DiagnoseOptions::default().min_delta_bic, value_name = "D")]
    pub min_delta_bic: f64,

    /// The share of the structured residual an effect must explain to be named.
    #[arg(long, default_value_t = DiagnoseOptions::default().min_explained, value_name = "SHARE")]
    pub min_explained: f64,

    /// The most rounds of the search (each names at most one effect per joint).
    #[arg(long, default_value_t = DiagnoseOptions::default().max_rounds, value_name = "N")]
    pub max_rounds: usize,

    /// Read canonical column NAME from the file's column SOURCE (repeatable).
    #[arg(long = "column", value_name = "NAME=SOURCE")]
    pub columns: Vec<String>,
}

/// Runs `ripe diagnose`.
pub fn run(args: DiagnoseArgs) -> anyhow::Result<()> {
    let needs = Needs {
        state: true,
        action: true,
        terminal: true,
        ..Needs::default()
    };
    let log = LogSet::open(&args.real, ColumnMap::parse(&args.columns)?, needs)?;
    match log.metadata.domain.as_deref() {
        Some("cartpole") => {
            let model = if args.sim == "gym" {
                CartPoleModel::default()
            } else {
                let text = std::fs::read_to_string(&args.sim)
                    .with_context(|| format!("reading {}", args.sim))?;
                serde_json::from_str(&text)
                    .with_context(|| format!("{} is not a cart-pole model file", args.sim))?
            };
            let episodes = ripe::diagnose::cartpole::read_log(&log)?;
            finish(
                &args,
                &CartPoleReplay,
                &model,
                &episodes,
                "model.json",
                |m| Ok(serde_json::to_string_pretty(m)? + "\n"),
                |_| Vec::new(),
            )
        }
        _ => {
            let world = World::named_or_read(&args.sim)?;
            let (joints, episodes) = nao::read_log(&log)?;
            let walk = (log.files.len() == 1)
                .then(|| LoggedWalk::from_metadata(&log.metadata.all))
                .flatten();
            finish(
                &args,
                &joints,
                &world,
                &episodes,
                "world.json",
                |w| {
                    let mut w = w.clone();
                    w.name = format!("{}-diagnosed", w.name);
                    Ok(w.to_json()? + "\n")
                },
                |corrected| {
                    walk.iter()
                        .map(|w| nao_body::closed_loop_note(w, &world, corrected))
                        .collect()
                },
            )
        }
    }
}

/// Diagnoses, writes the report and the corrected model, prints the findings.
fn finish<R: Replay>(
    args: &DiagnoseArgs,
    sim: &R,
    model: &R::Model,
    episodes: &[R::Episode],
    model_file: &str,
    write_model: impl Fn(&R::Model) -> anyhow::Result<String>,
    notes: impl Fn(&R::Model) -> Vec<String>,
) -> anyhow::Result<()> {
    let options = DiagnoseOptions {
        min_delta_bic: args.min_delta_bic,
        min_explained: args.min_explained,
        max_rounds: args.max_rounds,
        holdout: args.holdout,
    };
    let d = diagnose(sim, model, episodes, &options)?;
    let notes = notes(&d.model);
    create_dir(&args.out)?;
    let held_out = &episodes[d.episodes.0..];
    let title = format!(
        "Diagnosis of {} against the simulator {}",
        logs(&args.real),
        args.sim
    );
    for (name, text) in report::render(sim, model, &d, held_out, &title, &notes)? {
        put(&args.out, &name, &text)?;
    }
    put(&args.out, model_file, &write_model(&d.model)?)?;
    if d.findings.is_empty() {
        super::say("no effect of the library is supported by the data")?;
    }
    for f in &d.findings {
        super::say(report::sentence(f))?;
    }
    for u in &d.unexplained {
        super::say(format!(
            "unexplained residual on {} (open-loop RMS {:.3e}, white-noise level {:.3e})",
            u.residuals.variable, u.residuals.open_loop_rms, u.noise
        ))?;
    }
    let (b, a) = (&d.held_out_before, &d.held_out_after);
    for (b, a) in b.by_unit.iter().zip(&a.by_unit) {
        super::say(format!(
            "held out ({} episodes), in {} ({} of the variables): one-step RMS {:.4e} -> \
             {:.4e}, open-loop RMS {:.4e} -> {:.4e}",
            d.episodes.1,
            b.unit,
            b.variables,
            b.one_step_rms,
            a.one_step_rms,
            b.open_loop_rms,
            a.open_loop_rms
        ))?;
    }
    if let (Some(gb), Some(ga)) = (b.value_gap, a.value_gap) {
        super::say(format!(
            "held out: {} gap v(π, real) - v(π, sim) {gb:.4e} -> {ga:.4e}",
            sim.value_name()
        ))?;
    }
    for n in notes {
        super::say(n)?;
    }
    Ok(())
}

fn logs(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}
