//! `ripe gat`: the grounded simulator learning loop of Algorithm 5 (Chapter 7) on a NAO task,
//! from a simulator world to a "real" one, with GAT or a baseline (No Ground, NOISE-ENVELOPE);
//! writes the results, the best policy, the real and simulator logs and the real-return curve.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use ripe::grounding::gsl::{GslOptions, Method, RealData, SimData, Source};
use ripe::grounding::regressor::ModelSpec;
use ripe::grounding::task::{self, Task};
use ripe::grounding::{ForwardFit, GroundingOptions};
use ripe::io::write::LogWriter;
use ripe::sim::world::World;

use super::output::{create_dir, finish_log, put};

/// Arguments of `ripe gat`.
#[derive(Debug, Args)]
pub struct GatArgs {
    /// The task: nao-arm (Section 7.4.1.2), nao-walk-linear (Section 7.4.1.3) or
    /// nao-walk-engine (Section 7.4.1.4).
    #[arg(long, value_name = "TASK")]
    pub task: Task,

    /// The world playing the real robot: a bundled name (sim, real, real-arm, real-loaded) or a world file.
    #[arg(long, value_name = "WORLD")]
    pub real: String,

    /// The simulator's world: a bundled name (sim, real, real-arm, real-loaded) or a world file.
    #[arg(long, value_name = "WORLD")]
    pub sim: String,

    /// gat, no-ground (the plain simulator) or noise-envelope (noise on its actions).
    #[arg(long, default_value = "gat", value_name = "METHOD")]
    pub method: Method,

    /// The most GSL iterations (re-groundings) [default: 3; 2 on nao-walk-engine, Table 7.2's
    /// π₁ and π₂].
    #[arg(long, value_name = "N")]
    pub iterations: Option<usize>,

    /// Independent trials K, each from a seed of its own.
    #[arg(long, default_value_t = 1, value_name = "K")]
    pub trials: u64,

    /// The seed every trial's streams derive from.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,

    /// α, the smoothing of g (GAT) [default: 1 on nao-arm, 0.5 on the walks].
    #[arg(long, value_name = "ALPHA")]
    pub alpha: Option<f64>,

    /// k, the steps of history in the grounding models' input (GAT).
    #[arg(long, default_value_t = GslOptions::default().grounding.history, value_name = "K")]
    pub history: usize,

    /// The grounding models' candidate classes, chosen on held-out episodes: linear,
    /// per-joint-linear (each joint's change or command from its own positions and commands
    /// alone) and mlp:LAYERSxWIDTH, comma-separated (GAT) [default: linear;
    /// per-joint-linear on nao-walk-engine].
    #[arg(long, value_delimiter = ',', value_name = "MODEL,...")]
    pub models: Option<Vec<ModelSpec>>,

    /// How the forward model f is fitted: one-step (least squares on one-step changes) or
    /// open-loop (then refined so that f run on its own predictions follows the real
    /// episodes; a linear f of at most 400 coefficients, an MLP is kept as trained) (GAT)
    /// [default: open-loop on nao-arm, one-step on the walks].
    #[arg(long, value_name = "FIT")]
    pub forward_fit: Option<ForwardFit>,

    /// n: real trajectories of the current policy per grounding (GAT) [default: 50 on
    /// nao-arm; as on the robot, 10 on nao-walk-linear and 15 on nao-walk-engine].
    #[arg(long, value_name = "N")]
    pub real_episodes: Option<u64>,

    /// Simulator trajectories of the current policy per grounding (GAT) [default: 50].
    #[arg(long, value_name = "N")]
    pub sim_episodes: Option<u64>,

    /// σ (rad) of the current policy's actions while it collects the grounding data, where
    /// larger than its own: data farther from its mean for f and f_sim⁻¹ (GAT) [default: 0.05
    /// on nao-arm, 0.02 on nao-walk-engine; on nao-walk-linear the policy's own σ, as in
    /// Algorithm 5].
    #[arg(long, value_name = "SIGMA")]
    pub grounding_std: Option<f64>,

    /// Where the simulator's data for f_sim⁻¹ comes from after the first grounding: plain
    /// (the current policy in the simulator, Algorithm 5) or grounded (the current policy in
    /// the simulator grounded by the previous g, fitted on the commands g applied; its
    /// episodes in sim_trial{k}.parquet carry the policy's actions) (GAT) [default: grounded
    /// on nao-arm, plain on the walks].
    #[arg(long, value_name = "DATA")]
    pub sim_data: Option<SimData>,

    /// Which real trajectories f is fitted on: current (the current policy's n of this
    /// grounding, Algorithm 5) or all (every real trajectory the run has used so far, the
    /// evaluations of π₀ and of every generation's best included; no further real
    /// trajectory) (GAT) [default: current].
    #[arg(long, value_name = "DATA")]
    pub real_data: Option<RealData>,

    /// Real trajectories per evaluation of a generation's best policy.
    #[arg(long, default_value_t = GslOptions::default().eval_episodes, value_name = "N")]
    pub eval_episodes: u64,

    /// CMA-ES generations per GSL iteration.
    #[arg(long, default_value_t = GslOptions::default().generations, value_name = "N")]
    pub generations: u64,

    /// CMA-ES candidates per generation λ (Section 7.4.1.1: 150) [default: 16; 150 on
    /// nao-walk-engine].
    #[arg(long, value_name = "LAMBDA")]
    pub population: Option<usize>,

    /// m: simulator episodes per candidate.
    #[arg(long, default_value_t = GslOptions::default().rollouts, value_name = "M")]
    pub rollouts: u64,

    /// σ of NOISE-ENVELOPE's action noise (rad) [default: 0.02 on nao-arm, 0.005 on
    /// nao-walk-linear, 0.01 on nao-walk-engine].
    #[arg(long, value_name = "SIGMA")]
    pub noise_std: Option<f64>,

    /// The folder for results.json, results.csv, policy.json, real_return.svg, the logs
    /// real_trial{k}.parquet and (GAT) sim_trial{k}.parquet, and (GAT) each iteration's f and
    /// f_sim⁻¹ in models_trial{k}_iter{i}.json.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// Runs `ripe gat`.
pub fn run(args: GatArgs) -> anyhow::Result<()> {
    let world = |w: &str, flag: &str| {
        World::named_or_read(w).with_context(|| format!("reading --{flag} {w}"))
    };
    let (real, sim) = (world(&args.real, "real")?, world(&args.sim, "sim")?);
    let defaults = args.task.default_options();
    let options = GslOptions {
        method: args.method,
        alpha: args.alpha.unwrap_or(defaults.alpha),
        noise_std: args.noise_std.unwrap_or(defaults.noise_std),
        grounding: GroundingOptions {
            history: args.history,
            candidates: args
                .models
                .clone()
                .unwrap_or_else(|| defaults.grounding.candidates.clone()),
            forward_fit: args.forward_fit.unwrap_or(defaults.grounding.forward_fit),
            ..defaults.grounding.clone()
        },
        iterations: args.iterations.unwrap_or(defaults.iterations),
        real_episodes: args.real_episodes.unwrap_or(defaults.real_episodes),
        sim_episodes: args.sim_episodes.unwrap_or(defaults.sim_episodes),
        grounding_std: args.grounding_std.or(defaults.grounding_std),
        sim_data: args.sim_data.unwrap_or(defaults.sim_data),
        real_data: args.real_data.unwrap_or(defaults.real_data),
        eval_episodes: args.eval_episodes,
        rollouts: args.rollouts,
        generations: args.generations,
        population: args.population.or(defaults.population),
        seed: args.seed,
    };
    options.check(args.task.info(&sim, Source::Sim).action.dim())?;
    if args.trials == 0 {
        return Err(ripe::Error::usage("--trials must be at least 1").into());
    }
    create_dir(&args.out)?;
    let start = std::time::Instant::now();
    let mut results = Vec::new();
    let mut best: Option<(f64, ripe::policy::PolicySpec)> = None;
    for k in 0..args.trials {
        let seed = task::trial_seed(args.seed, k);
        let trial = GslOptions {
            seed,
            ..options.clone()
        };
        let extra = [
            ("ripe.gat.method".to_string(), args.method.to_string()),
            ("ripe.gat.trial".to_string(), k.to_string()),
        ];
        let log = |world: &World, name: &str, role: Source| {
            let info = args.task.info(world, role);
            let path = args.out.join(format!("{name}_trial{k}.parquet"));
            (LogWriter::new(&path, &info, info.horizon, &extra), path)
        };
        let ((mut real_log, real_path), (mut sim_log, sim_path)) = (
            log(&real, "real", Source::Real),
            log(&sim, "sim", Source::Sim),
        );
        let mut sim_batches = 0;
        let (result, spec) =
            args.task
                .run((&real, &sim), &trial, &mut |source, batch| match source {
                    Source::Real => real_log.write(&batch.log),
                    Source::Sim => {
                        sim_batches += 1;
                        sim_log.write(&batch.log)
                    }
                })?;
        finish_log(real_log, &real_path)?;
        if sim_batches > 0 {
            finish_log(sim_log, &sim_path)?;
        }
        eprintln!(
            "trial {k}: {} real v̂ π₀ {:.4} → best {:.4}, {} real trajectories, {} iterations",
            args.method,
            result.initial_real,
            result.best_real,
            result.real_trajectories,
            result.iterations.len()
        );
        for it in &result.iterations {
            if let Some(grounding) = &it.grounding {
                let name = format!("models_trial{k}_iter{}.json", it.iteration);
                put(
                    &args.out,
                    &name,
                    &serde_json::to_string_pretty(&grounding.to_file())?,
                )?;
            }
        }
        if best.as_ref().is_none_or(|(v, _)| result.best_real > *v) {
            best = Some((result.best_real, spec));
        }
        results.push((k as usize, seed, result));
    }
    let rows: Vec<(usize, &_)> = results.iter().map(|(k, _, r)| (*k, r)).collect();
    let json: Vec<serde_json::Value> = results
        .iter()
        .map(|(k, seed, r)| serde_json::json!({ "trial": k, "seed": seed, "options": GslOptions { seed: *seed, ..options.clone() }, "result": r }))
        .collect();
    put(
        &args.out,
        "results.json",
        &serde_json::to_string_pretty(&json)?,
    )?;
    put(&args.out, "results.csv", &task::generations_csv(&rows))?;
    if let Some((_, spec)) = &best {
        put(&args.out, "policy.json", &spec.to_json()?)?;
    }
    let title = format!(
        "{}: {} from {} to {}",
        args.task, args.method, args.sim, args.real
    );
    put(
        &args.out,
        "real_return.svg",
        &task::real_curve_svg(&title, &rows),
    )?;
    eprintln!("ripe gat done in {:.1} s", start.elapsed().as_secs_f64());
    Ok(())
}
