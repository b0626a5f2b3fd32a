//! The GSL loop ([`super::gsl`]) on the NAO tasks of Section 7.4.1, between two worlds, and
//! its reports: one CSV row per CMA-ES generation, and the real return of each generation's
//! best policy as SVG (the curves behind Fig. 7.5 and Table 7.3).

use std::fmt::Write as _;
use std::str::FromStr;

use super::family::{self, PolicyFamily};
use super::gsl::{self, BatchSink, GslOptions, GslResult, SimData, Source};
use super::open_loop::ForwardFit;
use super::regressor::ModelSpec;
use super::transform::{GroundingOptions, JointEnvironment};
use crate::domains::env::EnvInfo;
use crate::error::{Error, Result};
use crate::experiments::svg::{Series, time_series};
use crate::policies::Policy;
use crate::policy::PolicySpec;
use crate::sim::nao_arm::NaoArm;
use crate::sim::nao_walk_engine::{NaoWalkEngine, REAL_TIME_LIMIT, SIM_TIME_LIMIT};
use crate::sim::nao_walk_linear::{FallPenalty, NaoWalkLinear};
use crate::sim::world::World;

/// α of g on the walk. The dissertation sets "α as high as possible subject to the walk
/// remaining stable" (Section 7.4.1.1); on `nao-walk-linear` (5 trials of seed 0, 10 + 50
/// grounding trajectories, k = 6, with the rigid body of the versions before
/// [`crate::sim::compliance`]) the best policies' real distance averaged 0.22 m at α = 1,
/// 0.45 m at α = 0.5 and 0.48 m at α = 0.25: GAT's candidates fell in real far more often at
/// α = 1.
pub const WALK_ALPHA: f64 = 0.5;

/// NOISE-ENVELOPE's σ on the walk (rad), chosen with the rigid body as [`WALK_ALPHA`]: the
/// arm's 0.02 made nearly every candidate fall in the noisy simulator (its mean training value
/// −24.9 of a possible −25), and 0.01 left the best policies' real distance at 0.09 m (5 trials
/// of seed 0); 0.005, the policy's own exploration σ, gave 0.35 m.
pub const WALK_NOISE_STD: f64 = 0.005;

/// α of g on the walk engine, the linear walk's [`WALK_ALPHA`]: over 5 trials of seed 0 at
/// the task's defaults, GAT's first-iteration policy beat π₀ in the loop's real evaluations in
/// 4 trials at α = 0.5, in 2 at α = 1 and in 2 at α = 0.25.
pub const ENGINE_ALPHA: f64 = WALK_ALPHA;

/// GAT's model class on the walk engine: least squares per joint
/// ([`ModelSpec::PerJointLinear`]). Each joint's actuator answers its own command alone, and
/// a full linear map fitted on π₀'s gait learns its correlations between joints, which the
/// candidates CMA-ES proposes break. Over 10 trials of `ripe gat --task nao-walk-engine
/// --iterations 1` (seed 0), 5 of the 100 generations' best policies beat π₀ in real with No
/// Ground, 9 with GAT's full linear maps, 11 per joint, 20 per joint with
/// [`ENGINE_GROUNDING_STD`], and 30 with No Ground in an oracle simulator, `sim` with `real`'s
/// actuators (the README's walk-engine section).
pub const ENGINE_MODELS: ModelSpec = ModelSpec::PerJointLinear;

/// σ (rad) of π_i's actions while it collects the walk engine's grounding data, ten times the
/// engine's own [`family::ENGINE_EXPLORATION_STD`], so that the commands vary about π_i's own
/// for f and f_sim⁻¹ to fit. Chosen on seed 0 with [`ENGINE_MODELS`] over the policy's own σ
/// (11 of 100 generations' best beat π₀ in real), 0.05 (6) and 0.02 with α = 1 (3).
pub const ENGINE_GROUNDING_STD: f64 = 0.02;

/// NOISE-ENVELOPE's σ on the walk engine (rad): five times the engine's own exploration σ
/// ([`family::ENGINE_EXPLORATION_STD`]); not tuned.
pub const ENGINE_NOISE_STD: f64 = 0.01;

/// How f is fitted on `nao-arm`: open loop ([`crate::grounding::open_loop`]). Over 5 trials
/// of `ripe gat --task nao-arm` (seed 0) GAT's best real return averaged 842,372 against
/// 505,512 with the one-step fit in `real`, and 94,413 against 32,086 in `real-arm`; the
/// walks' forward models have too many coefficients for it.
pub const ARM_FORWARD_FIT: ForwardFit = ForwardFit::OpenLoop;

/// Where the simulator's grounding data comes from on `nao-arm` after the first grounding:
/// the simulator grounded by the previous g ([`SimData::Grounded`]). In the plain simulator
/// π₁ lifts the arms past 45° within 4–6 steps, and f_sim⁻¹ fitted on those steps drives the
/// grounded arm away from the target: over 5 trials each of `ripe gat --task nao-arm --real
/// real-arm` at seeds 0 and 1, the best grounded return of the second iteration stayed under
/// 300 in 7 of 10 trials, against 18,476–124,199 in the first.
pub const ARM_SIM_DATA: SimData = SimData::Grounded;

/// σ (rad) of π_i's actions while it collects the grounding data on `nao-arm`, ten times the
/// policy's own [`family::ARM_EXPLORATION_STD`]: π₀ commands a constant angle, so its own σ
/// leaves f and f_sim⁻¹ little variation in the command to fit. With [`ARM_SIM_DATA`], the mean
/// distance to the target of GAT's final policies (`ripe experiment gat-arm`, 10 trials) was
/// 0.297 and 0.395 rad at seeds 0 and 1 with the policy's own σ, 0.240 and 0.256 at 0.02, and
/// 0.205 and 0.198 at 0.05 (seeds 2 and 3, held out: 0.216 and 0.203).
pub const ARM_GROUNDING_STD: f64 = 0.05;

/// A task of Section 7.4.1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Task {
    /// Arm Control (Section 7.4.1.2).
    NaoArm,
    /// Linear Walk Policy (Section 7.4.1.3).
    NaoWalkLinear,
    /// Walk Engine Policy (Section 7.4.1.4).
    NaoWalkEngine,
}

impl Task {
    /// Every task.
    pub const ALL: [Task; 3] = [Task::NaoArm, Task::NaoWalkLinear, Task::NaoWalkEngine];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Task::NaoArm => "nao-arm",
            Task::NaoWalkLinear => "nao-walk-linear",
            Task::NaoWalkEngine => "nao-walk-engine",
        }
    }

    /// The GSL settings this task runs with unless told otherwise: [`GslOptions::default`] on
    /// `nao-arm` with f fitted open loop ([`ARM_FORWARD_FIT`]), grounding data of σ
    /// [`ARM_GROUNDING_STD`] and, after the first grounding, the simulator's data from the
    /// grounded simulator ([`ARM_SIM_DATA`]); on `nao-walk-linear` the
    /// robot's data budget of Section 7.4.1.3 (10 real trajectories for f, 50 simulator ones
    /// for f_sim⁻¹), α = [`WALK_ALPHA`] and
    /// NOISE-ENVELOPE's σ = [`WALK_NOISE_STD`]; on `nao-walk-engine` the robot's 15 real
    /// trajectories for f (Section 7.4.1.4) and 50 simulator ones for f_sim⁻¹, two iterations
    /// (Table 7.2's π₁ and π₂) of 10 CMA-ES generations of 150 candidates (the dissertation's,
    /// one rollout each where it runs 20: `sim` is deterministic but for the policy's σ),
    /// α = [`ENGINE_ALPHA`], per-joint models ([`ENGINE_MODELS`]) on grounding data of σ
    /// [`ENGINE_GROUNDING_STD`], and NOISE-ENVELOPE's σ = [`ENGINE_NOISE_STD`].
    pub fn default_options(self) -> GslOptions {
        match self {
            Task::NaoArm => {
                let defaults = GslOptions::default();
                GslOptions {
                    grounding: GroundingOptions {
                        forward_fit: ARM_FORWARD_FIT,
                        ..defaults.grounding
                    },
                    sim_data: ARM_SIM_DATA,
                    grounding_std: Some(ARM_GROUNDING_STD),
                    ..defaults
                }
            }
            Task::NaoWalkLinear => GslOptions {
                real_episodes: 10,
                sim_episodes: 50,
                alpha: WALK_ALPHA,
                noise_std: WALK_NOISE_STD,
                ..GslOptions::default()
            },
            Task::NaoWalkEngine => {
                let defaults = GslOptions::default();
                GslOptions {
                    real_episodes: 15,
                    sim_episodes: 50,
                    iterations: 2,
                    population: Some(150),
                    alpha: ENGINE_ALPHA,
                    noise_std: ENGINE_NOISE_STD,
                    grounding: GroundingOptions {
                        candidates: vec![ENGINE_MODELS],
                        ..defaults.grounding
                    },
                    grounding_std: Some(ENGINE_GROUNDING_STD),
                    ..defaults
                }
            }
        }
    }

    /// θ₀, the parameters of the task's π₀.
    pub fn initial(self) -> Vec<f64> {
        match self {
            Task::NaoArm => family::nao_arm().initial().to_vec(),
            Task::NaoWalkLinear => family::nao_walk_linear().initial().to_vec(),
            Task::NaoWalkEngine => family::nao_walk_engine().initial().to_vec(),
        }
    }

    /// The task's spaces, horizon and constants in `world` playing `role`.
    pub fn info(self, world: &World, role: Source) -> EnvInfo {
        use crate::domains::env::Environment;
        match self {
            Task::NaoArm => NaoArm::new(world).info(),
            Task::NaoWalkLinear => walk(world, role).info(),
            Task::NaoWalkEngine => engine(world, role).info(),
        }
    }

    /// The GSL loop on this task from `real` to `sim` (module docs of [`super::gsl`]), with
    /// the best policy's file.
    ///
    /// # Errors
    /// As [`gsl::run`].
    pub fn run(
        self,
        (real, sim): (&World, &World),
        options: &GslOptions,
        on_batch: &mut BatchSink<'_>,
    ) -> Result<(GslResult, PolicySpec)> {
        match self {
            Task::NaoArm => search(
                (&NaoArm::new(real), &NaoArm::new(sim)),
                &family::nao_arm(),
                options,
                on_batch,
            ),
            Task::NaoWalkLinear => search(
                (&walk(real, Source::Real), &walk(sim, Source::Sim)),
                &family::nao_walk_linear(),
                options,
                on_batch,
            ),
            Task::NaoWalkEngine => search(
                (&engine(real, Source::Real), &engine(sim, Source::Sim)),
                &family::nao_walk_engine(),
                options,
                on_batch,
            ),
        }
    }
}

/// [`gsl::run`] and the best policy's file.
fn search<E, P>(
    envs: (&E, &E),
    family: &PolicyFamily<P>,
    options: &GslOptions,
    on_batch: &mut BatchSink<'_>,
) -> Result<(GslResult, PolicySpec)>
where
    E: JointEnvironment + Clone,
    P: Policy + Clone,
{
    let result = gsl::run(envs, family, options, on_batch)?;
    let spec = family.policy(&result.best).to_spec();
    Ok((result, spec))
}

/// The seed of trial `k` of a run seeded `seed` (trial 0 included: no trial reuses `seed`).
pub fn trial_seed(seed: u64, k: u64) -> u64 {
    crate::experiments::trials::trial_seed(seed, TRIAL_SALT, k, 0, 0)
}

/// The salt of [`trial_seed`].
const TRIAL_SALT: u64 = 0x6A7_7000;

/// The walk task in `world` playing `role`, its falls charged as Section 7.4.1.3 does there:
/// −25 in the simulator, the distance walked on the robot. The role decides, not the world's
/// name, so that a world file of one's own robot scores as the robot.
pub fn walk(world: &World, role: Source) -> NaoWalkLinear {
    let penalty = match role {
        Source::Real => FallPenalty::ZeroDistance,
        Source::Sim => FallPenalty::Minus25,
    };
    NaoWalkLinear::new(world, penalty)
}

/// The walk-engine task in `world` playing `role`: SimSpark's time limit in the simulator,
/// the robot's in the real world (Section 7.4.1.4), whatever the worlds are named.
pub fn engine(world: &World, role: Source) -> NaoWalkEngine {
    let limit = match role {
        Source::Real => REAL_TIME_LIMIT,
        Source::Sim => SIM_TIME_LIMIT,
    };
    NaoWalkEngine::new(world, limit)
}

impl FromStr for Task {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Task::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| {
                Error::usage(format!(
                    "unknown task {s:?}: expected nao-arm, nao-walk-linear or nao-walk-engine"
                ))
            })
    }
}

impl std::fmt::Display for Task {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One row per CMA-ES generation of each (trial, result): `trial, method, iteration,
/// generation, grounded_value, sim_value, real_value, real_trajectories`.
pub fn generations_csv(results: &[(usize, &GslResult)]) -> String {
    let mut out = String::from(
        "trial,method,iteration,generation,grounded_value,sim_value,real_value,real_trajectories\n",
    );
    for (trial, r) in results {
        for it in &r.iterations {
            for g in &it.generations {
                let _ = writeln!(
                    out,
                    "{trial},{},{},{},{},{},{},{}",
                    r.method,
                    it.iteration,
                    g.generation,
                    g.grounded_value,
                    g.sim_value,
                    g.real_value,
                    g.real_trajectories
                );
            }
        }
    }
    out
}

/// The real return of each generation's best policy against the CMA-ES generation counted
/// over all iterations, with π₀'s at generation 0: one line per (trial, result).
pub fn real_curve_svg(title: &str, results: &[(usize, &GslResult)]) -> String {
    let series: Vec<Series> = results
        .iter()
        .map(|(trial, r)| {
            let mut points = vec![(0.0, r.initial_real, 0.0, 0.0)];
            let values = r
                .iterations
                .iter()
                .flat_map(|it| it.generations.iter().map(|g| g.real_value));
            points.extend(
                values
                    .enumerate()
                    .map(|(k, v)| ((k + 1) as f64, v, 0.0, 0.0)),
            );
            Series {
                label: format!("{} #{trial}", r.method),
                points,
                dashed: r.method != gsl::Method::Gat,
            }
        })
        .collect();
    time_series(
        title,
        "CMA-ES generation (all GSL iterations)",
        "real return of the generation's best",
        &series,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The role a world plays, not its name, sets the walk's charge for a fall and the walk
    /// engine's time limit: a copy of `real` under another name plays the robot as `real` does,
    /// and `real` itself plays a simulator as `sim` does.
    #[test]
    fn a_world_plays_the_role_it_is_given_whatever_its_name() {
        let real = World::bundled("real").unwrap();
        let mut robot = real.clone();
        robot.name = "my-robot".into();
        let charge = |world: &World, role| {
            let info = Task::NaoWalkLinear.info(world, role);
            let ret = info.constants.iter().find(|(k, _)| k == "return").unwrap();
            ret.1.clone()
        };
        let cycles = |world: &World, role| Task::NaoWalkEngine.info(world, role).horizon;
        assert_eq!(charge(&robot, Source::Real), "forward travel * (1 - fell)");
        assert_eq!(charge(&real, Source::Sim), "forward travel - 25 * fell");
        let dt = real.control_dt;
        for (role, limit) in [
            (Source::Real, REAL_TIME_LIMIT),
            (Source::Sim, SIM_TIME_LIMIT),
        ] {
            assert_eq!(cycles(&robot, role), cycles(&real, role));
            assert!(
                (cycles(&robot, role) as f64 * dt - limit).abs() <= dt,
                "{role:?}"
            );
        }
    }
}
