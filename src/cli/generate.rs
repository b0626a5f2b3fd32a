//! `ripe generate DOMAIN -o OUT`: a log with its policies and the truth of v(π_e);
//! `ripe generate --list`: the domains with their defaults.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use ripe::diagnose::nao::Excitation;
use ripe::diagnose::steps_log::{parse_joint_names, write_arm_steps_log, write_joint_steps_log};
use ripe::domains::catalog::{self, Domain, DomainOptions, PolicyOverrides};
use ripe::domains::generate::GenerateOptions;
use ripe::io::write::{Codec, WriteOptions};
use ripe::policy::load_policy;
use ripe::sim::joints::Joint;
use ripe::sim::nao_walk_engine::time_limit_by_name;
use ripe::sim::walk_params::WalkParams;
use ripe::sim::walk_rollouts::generate_walk_log;
use ripe::sim::world::World;

/// What `ripe generate` makes: a log of one of the catalog's domains, or rollouts of the NAO
/// walk engine (`nao-walk`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// A domain of the catalog.
    Domain(Domain),
    /// Walk-engine rollouts of the NAO simulator (Section 7.4.1.4).
    NaoWalk,
    /// Random step commands on the NAO's shoulder pitches, for `ripe diagnose`.
    NaoArmSteps,
    /// Random step commands on any of the NAO's joints, for `ripe diagnose`.
    NaoJointSteps,
}

/// Every target: the catalog's domains, then `nao-walk`, `nao-arm-steps` and
/// `nao-joint-steps`.
const TARGETS: [Target; Domain::ALL.len() + 3] = {
    let mut all = [Target::NaoWalk; Domain::ALL.len() + 3];
    all[Domain::ALL.len() + 1] = Target::NaoArmSteps;
    all[Domain::ALL.len() + 2] = Target::NaoJointSteps;
    let mut i = 0;
    while i < Domain::ALL.len() {
        all[i] = Target::Domain(Domain::ALL[i]);
        i += 1;
    }
    all
};

impl clap::ValueEnum for Target {
    fn value_variants<'a>() -> &'a [Self] {
        &TARGETS
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        match self {
            Target::Domain(d) => d.to_possible_value(),
            Target::NaoWalk => Some(
                clap::builder::PossibleValue::new("nao-walk")
                    .help("NAO walk-engine rollouts in --world with --policy (Section 7.4.1.4)"),
            ),
            Target::NaoArmSteps => Some(clap::builder::PossibleValue::new("nao-arm-steps").help(
                "random step commands on the NAO's shoulder pitches in --world, read with \
                     --noise: a nao-arm log for ripe diagnose",
            )),
            Target::NaoJointSteps => {
                Some(clap::builder::PossibleValue::new("nao-joint-steps").help(
                    "random step commands on the NAO's --joints in --world, its legs free (in a \
                     harness), read with --noise: a nao-joints log for ripe diagnose",
                ))
            }
        }
    }
}

/// Arguments of `ripe generate`.
#[derive(Debug, Args)]
#[command(
    after_help = "Domains: gridworld, gridworld-pg, gridworld-stochastic, gridworld-rare, singlepath, \
mountain-car, lds, cliff-world, cartpole, cartpole-swingup, acrobot. `ripe generate --list` shows each with its \
source in the dissertation, spaces, horizon, discount and constants. `ripe generate nao-walk --world \
real --policy theta.json` writes walk-engine rollouts of the bundled NAO simulator; `ripe generate \
nao-arm-steps --world real --episodes 16` writes exciting measurements of its arm for ripe diagnose, \
`ripe generate nao-joint-steps --world real --joints legs` those of its legs."
)]
pub struct GenerateArgs {
    /// The domain.
    #[arg(value_enum, required_unless_present = "list")]
    pub domain: Option<Target>,

    /// List the domains with their defaults and exit.
    #[arg(long)]
    pub list: bool,

    /// Episodes to sample.
    #[arg(long, default_value_t = 1000, value_name = "N")]
    pub episodes: u64,

    /// Random seed: the same seed gives the same file, whatever the thread count.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,

    /// gridworld: probability that a move slips to a perpendicular direction.
    #[arg(long, default_value_t = 0.0, value_name = "P")]
    pub slip: f64,

    /// gridworld-rare: π_e's probability of the rewarding UP in the initial state.
    #[arg(long, default_value_t = 0.05, value_name = "P")]
    pub p: f64,

    /// cartpole: the horizon L (default 25, Section 4.4.1).
    #[arg(long, value_name = "L")]
    pub horizon: Option<usize>,

    /// Grid worlds: softmax preference of π_e for the moves toward the goal.
    #[arg(long, value_name = "THETA")]
    pub eval_strength: Option<f64>,

    /// Grid worlds: softmax preference of π_b (the logging policy) for the moves toward the goal.
    #[arg(long, value_name = "THETA")]
    pub behavior_strength: Option<f64>,

    /// π_b as a policy file instead of the domain's default.
    #[arg(long, value_name = "FILE")]
    pub behavior: Option<PathBuf>,

    /// π_e as a policy file instead of the domain's default.
    #[arg(long, value_name = "FILE")]
    pub eval: Option<PathBuf>,

    /// Monte Carlo rollouts for the truth of v(π_e) where it is not exact.
    #[arg(long, default_value_t = 100_000, value_name = "N")]
    pub truth_episodes: u64,

    /// Leave out the eval_prob column (π_e is then only in the policy file).
    #[arg(long)]
    pub no_eval_prob: bool,

    /// Parquet compression.
    #[arg(long, value_enum, default_value_t = Codec::Snappy)]
    pub compression: Codec,

    /// Rows per row group.
    #[arg(long, default_value_t = 1 << 20, value_name = "ROWS")]
    pub row_group_size: usize,

    /// nao-arm-steps, nao-joint-steps: the encoders' noise (rad, standard deviation).
    #[arg(long, default_value_t = 2e-4, value_name = "SIGMA")]
    pub noise: f64,

    /// nao-joint-steps: the joints stepped, comma-separated Aldebaran names (LKneePitch,…),
    /// or `all`, `legs` (the 11 leg joints) or `arms` (the 4 shoulder joints).
    #[arg(long, default_value = "all", value_name = "LIST")]
    pub joints: String,

    /// nao-walk, nao-arm-steps, nao-joint-steps: the world, `sim`, `real`, `real-arm`, `real-loaded` or a world file.
    #[arg(long, default_value = "sim", value_name = "WORLD")]
    pub world: String,

    /// nao-walk: the walk-engine policy file (schemas/walk_engine.schema.json); Table 7.1's
    /// initial parameters unless given.
    #[arg(long, value_name = "FILE")]
    pub policy: Option<PathBuf>,

    /// nao-walk: end every episode at this many seconds (default: 7.5 in the bundled `sim`,
    /// SimSpark's, and 30 in any other world, the robot's; an episode also ends at 4 m or a
    /// fall). nao-arm-steps, nao-joint-steps: every
    /// episode's length (default 2 s; heating shows over tens of seconds).
    #[arg(long, value_name = "SECONDS")]
    pub time_limit: Option<f64>,

    /// Output Parquet file; the policies are written beside it.
    #[arg(short, long, value_name = "OUT", required_unless_present = "list")]
    pub output: Option<PathBuf>,
}

impl GenerateArgs {
    /// The domain options these arguments set.
    pub fn domain_options(&self) -> DomainOptions {
        DomainOptions {
            slip: self.slip,
            p: self.p,
            horizon: self.horizon,
            strengths: (self.behavior_strength, self.eval_strength),
            ..DomainOptions::default()
        }
    }
}

/// Runs `ripe generate`.
pub fn run(args: GenerateArgs) -> anyhow::Result<()> {
    if args.list {
        return list();
    }
    let (Some(target), Some(output)) = (args.domain, args.output.as_ref()) else {
        anyhow::bail!(ripe::Error::usage("a domain and -o OUT are required"));
    };
    let write = WriteOptions {
        codec: args.compression,
        row_group_size: args.row_group_size,
        metadata: Vec::new(),
    };
    let domain = match target {
        Target::Domain(d) => d,
        Target::NaoWalk => return nao_walk(&args, &write, output),
        Target::NaoArmSteps | Target::NaoJointSteps => return joint_steps(&args, target, output),
    };
    let load = |p: &Option<PathBuf>, flag: &str| {
        p.as_ref()
            .map(|p| load_policy(p).with_context(|| format!("reading {flag} {}", p.display())))
            .transpose()
    };
    let overrides = PolicyOverrides {
        behavior: load(&args.behavior, "--behavior")?,
        eval: load(&args.eval, "--eval")?,
    };
    let options = GenerateOptions {
        episodes: args.episodes,
        seed: args.seed,
        horizon: None,
        eval_prob_column: !args.no_eval_prob,
        write,
    };
    let summary = catalog::generate_domain(
        domain,
        &args.domain_options(),
        overrides,
        args.truth_episodes,
        &options,
        output,
    )?;
    super::say(format!(
        "wrote {} episodes ({} steps) to {}\npolicies: {} (behavior), {} (evaluation)\nv(pi_e) = {}{}; v(pi_b) = {}",
        summary.episodes,
        summary.steps,
        summary.log.display(),
        summary.behavior_policy.display(),
        summary.eval_policy.display(),
        summary.true_value,
        summary
            .true_value_se
            .map(|se| format!(" ± {se} (Monte Carlo)"))
            .unwrap_or_else(|| " exactly".into()),
        summary
            .behavior_value
            .map(|v| v.to_string())
            .unwrap_or_else(|| "not computed".into())
    ))
}

/// `ripe generate nao-walk`.
fn nao_walk(
    args: &GenerateArgs,
    write: &WriteOptions,
    output: &std::path::Path,
) -> anyhow::Result<()> {
    let world = World::named_or_read(&args.world)
        .with_context(|| format!("reading --world {}", args.world))?;
    let params = match &args.policy {
        Some(p) => {
            WalkParams::load(p).with_context(|| format!("reading --policy {}", p.display()))?
        }
        None => WalkParams::default(),
    };
    let s = generate_walk_log(
        &world,
        &params,
        args.episodes,
        args.seed,
        args.time_limit
            .unwrap_or_else(|| time_limit_by_name(&args.world)),
        write,
        output,
    )?;
    super::say(format!(
        "wrote {} episodes ({} steps) to {}\nworld {}: mean velocity {:.4} m/s, {} of {} fell",
        s.episodes.len(),
        s.steps,
        s.log.display(),
        world.name,
        s.mean_velocity,
        s.falls,
        s.episodes.len()
    ))
}

/// `ripe generate nao-arm-steps` and `nao-joint-steps`.
fn joint_steps(
    args: &GenerateArgs,
    target: Target,
    output: &std::path::Path,
) -> anyhow::Result<()> {
    let world = World::named_or_read(&args.world)
        .with_context(|| format!("reading --world {}", args.world))?;
    let mut plan = Excitation {
        episodes: args.episodes as usize,
        noise: args.noise,
        ..Excitation::default()
    };
    if let Some(seconds) = args.time_limit {
        let steps = seconds / world.control_dt;
        if !(steps.is_finite() && steps >= 2.0) {
            anyhow::bail!(ripe::Error::usage(format!(
                "--time-limit must give an episode at least two control cycles ({} s) long, \
                 got {seconds}",
                2.0 * world.control_dt
            )));
        }
        plan.steps = steps.round() as usize;
    }
    let (rows, which) = if target == Target::NaoArmSteps {
        let rows = write_arm_steps_log(&world, &plan, args.seed, output)?;
        (rows, "the shoulder pitches".to_string())
    } else {
        let joints = joint_list(&args.joints)?;
        let rows = write_joint_steps_log(&world, &joints, &plan, args.seed, output)?;
        let s = if joints.len() == 1 { "" } else { "s" };
        (rows, format!("{} joint{s}", joints.len()))
    };
    super::say(format!(
        "wrote {} episodes ({rows} steps) of random step commands on {which} in world {} to {}",
        plan.episodes,
        world.name,
        output.display()
    ))
}

/// The joints `--joints` names.
fn joint_list(list: &str) -> anyhow::Result<Vec<Joint>> {
    let all = Joint::ALL;
    let joints = match list {
        "all" => all.to_vec(),
        "legs" => all[..11].to_vec(),
        "arms" => all[11..].to_vec(),
        names => parse_joint_names(names).ok_or_else(|| {
            ripe::Error::usage(format!(
                "--joints takes all, legs, arms or comma-separated joint names ({}), got {names:?}",
                all.map(|j| j.name()).join(", ")
            ))
        })?,
    };
    Ok(joints)
}

fn list() -> anyhow::Result<()> {
    let mut out = String::new();
    for d in catalog::list()? {
        out += &format!(
            "{:<22}{}\n  L = {}, gamma = {}, observations {}, actions {}, truth {}\n",
            d.name,
            d.source,
            d.info.horizon,
            d.info.gamma,
            space(&d.info.observation),
            space(&d.info.action),
            if d.exact_truth {
                "exact (dynamic programming)"
            } else {
                "Monte Carlo"
            }
        );
        for (k, v) in &d.info.constants {
            out += &format!("  {k}: {v}\n");
        }
    }
    std::io::stdout().lock().write_all(out.as_bytes())?;
    Ok(())
}

fn space(s: &ripe::domains::env::Space) -> String {
    match s {
        ripe::domains::env::Space::Discrete { n } => format!("{n} discrete"),
        ripe::domains::env::Space::Box { low, .. } => format!("{}-D real", low.len()),
    }
}
