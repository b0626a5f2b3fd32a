//! Every domain `ripe generate` knows: its name, where the dissertation describes it, its
//! default behavior and evaluation policies and how they were made, and its ground truth
//! (exact dynamic programming for tabular MDPs, Monte Carlo otherwise).
//!
//! A domain's environment type is generic, so callers hand [`with_domain`] a [`DomainTask`]
//! that is run with the concrete environment.

use serde::Serialize;

use super::acrobot::Acrobot;
use super::cartpole::CartPole;
use super::cartpole_swingup::CartpoleSwingup;
use super::cliff_world::CliffWorld;
use super::env::{Environment, TabularMdp, exact_value};
use super::generate::Truth;
use super::gridworld::{self, Gridworld, UP};
use super::lds::Lds;
use super::mountain_car::MountainCar;
use super::singlepath::SinglePath;
use super::truth::monte_carlo_value;
use crate::error::{Error, Result};
use crate::learn::cem::{CemOptions, cem};
use crate::policies::Policy;
use crate::policies::controller::{Controller, GaussianControllerPolicy};
use crate::policies::features::{FeatureMap, FeatureSpec};
use crate::policies::gaussian::GaussianLinearPolicy;
use crate::policies::gaussian_mlp::GaussianMlpPolicy;
use crate::policies::linear_softmax::LinearSoftmaxPolicy;
use crate::policies::mlp::{Activation, Mlp};
use crate::policy::PolicySpec;

/// The domains, by their `ripe generate` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Domain {
    /// 4×4 grid world (Appendix F.1.1, Section 3.5.1).
    Gridworld,
    /// 4×4 grid world of the policy-gradient chapter (Section 6.4.1.1).
    GridworldPg,
    /// 10×10 grid world with slips (Section 3.5.3).
    GridworldStochastic,
    /// Grid world with a rare, rewarding shortcut (Section 3.5.4).
    GridworldRare,
    /// The five-state chain of Fig. 5.3 (Appendix F.3.1).
    Singlepath,
    /// Mountain car on a discretized state (Section 6.4.1.2, Appendix F.4.1).
    MountainCar,
    /// 2-D linear dynamical system (Appendix F.3.3, Section 6.4.1.3).
    Lds,
    /// 2-D point mass among cliffs (Appendix F.4.2).
    CliffWorld,
    /// Cart-pole balancing (Sections 4.4.1, 6.4.1.4).
    Cartpole,
    /// Cart-pole swing-up (Section 3.5.1, Appendix F.1.2).
    CartpoleSwingup,
    /// Acrobot (Section 3.5.1, Appendix F.1.2).
    Acrobot,
}

impl Domain {
    /// Every domain, in the order of the table.
    pub const ALL: [Domain; 11] = [
        Domain::Gridworld,
        Domain::GridworldPg,
        Domain::GridworldStochastic,
        Domain::GridworldRare,
        Domain::Singlepath,
        Domain::MountainCar,
        Domain::Lds,
        Domain::CliffWorld,
        Domain::Cartpole,
        Domain::CartpoleSwingup,
        Domain::Acrobot,
    ];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Domain::Gridworld => "gridworld",
            Domain::GridworldPg => "gridworld-pg",
            Domain::GridworldStochastic => "gridworld-stochastic",
            Domain::GridworldRare => "gridworld-rare",
            Domain::Singlepath => "singlepath",
            Domain::MountainCar => "mountain-car",
            Domain::Lds => "lds",
            Domain::CliffWorld => "cliff-world",
            Domain::Cartpole => "cartpole",
            Domain::CartpoleSwingup => "cartpole-swingup",
            Domain::Acrobot => "acrobot",
        }
    }

    /// Where the dissertation describes it.
    pub fn source(self) -> &'static str {
        match self {
            Domain::Gridworld => "Appendix F.1.1, Section 3.5.1",
            Domain::GridworldPg => "Section 6.4.1.1",
            Domain::GridworldStochastic => "Section 3.5.3",
            Domain::GridworldRare => "Section 3.5.4",
            Domain::Singlepath => "Fig. 5.3, Appendix F.3.1",
            Domain::MountainCar => "Section 6.4.1.2, Appendix F.4.1",
            Domain::Lds => "Appendix F.3.3, Section 6.4.1.3",
            Domain::CliffWorld => "Appendix F.4.2",
            Domain::Cartpole => "Sections 4.4.1, 6.4.1.4",
            Domain::CartpoleSwingup => "Section 3.5.1, Appendix F.1.2",
            Domain::Acrobot => "Section 3.5.1, Appendix F.1.2",
        }
    }

    /// True when the truth is exact (a tabular MDP with known dynamics).
    pub fn is_tabular(self) -> bool {
        matches!(
            self,
            Domain::Gridworld
                | Domain::GridworldPg
                | Domain::GridworldStochastic
                | Domain::GridworldRare
                | Domain::Singlepath
        )
    }
}

/// The parameters a domain takes on the command line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DomainOptions {
    /// `--slip` of `gridworld`.
    pub slip: f64,
    /// `--p` of `gridworld-rare`: π_e's probability of the rare UP in the initial state.
    pub p: f64,
    /// `--horizon` of `cartpole`.
    pub horizon: Option<usize>,
    /// Seed of the policy searches that make the default policies.
    pub policy_seed: u64,
    /// (π_b, π_e) preferences for the moves toward the goal, for the grid worlds' softmax
    /// defaults (`--behavior-strength`, `--eval-strength`).
    pub strengths: (Option<f64>, Option<f64>),
}

impl Default for DomainOptions {
    fn default() -> Self {
        DomainOptions {
            slip: 0.0,
            p: 0.05,
            horizon: None,
            policy_seed: 7,
            strengths: (None, None),
        }
    }
}

/// A domain's default behavior and evaluation policies, and how they were made.
pub struct PolicyPair {
    /// π_b.
    pub behavior: Box<dyn Policy>,
    /// π_e.
    pub eval: Box<dyn Policy>,
    /// How the two were made.
    pub recipe: String,
}

/// Work to run with a domain's concrete environment.
pub trait DomainTask {
    /// What the task returns.
    type Output;
    /// Runs with `env`; `mdp` is the same environment as a tabular MDP where its dynamics are
    /// known; `defaults` makes the default policy pair (which may run a policy search).
    ///
    /// # Errors
    /// Whatever the task finds wrong.
    fn run<E: Environment>(
        self,
        env: &E,
        mdp: Option<&dyn TabularMdp>,
        defaults: &dyn Fn() -> Result<PolicyPair>,
    ) -> Result<Self::Output>;
}

/// Builds `domain` with `options` and runs `task` with it.
///
/// # Errors
/// A usage error for an option the domain does not take or an invalid value; whatever the
/// task returns.
pub fn with_domain<T: DomainTask>(
    domain: Domain,
    options: &DomainOptions,
    task: T,
) -> Result<T::Output> {
    if options.horizon.is_some() && domain != Domain::Cartpole {
        return Err(Error::usage(format!(
            "--horizon applies to cartpole only; {} has a fixed horizon",
            domain.name()
        )));
    }
    if options.slip != 0.0 && domain != Domain::Gridworld {
        return Err(Error::usage(format!(
            "--slip applies to gridworld only, not {}",
            domain.name()
        )));
    }
    let grid = matches!(
        domain,
        Domain::Gridworld | Domain::GridworldPg | Domain::GridworldStochastic
    );
    if !grid && (options.strengths.0.is_some() || options.strengths.1.is_some()) {
        return Err(Error::usage(format!(
            "--behavior-strength and --eval-strength apply to gridworld, gridworld-pg and gridworld-stochastic, not {}",
            domain.name()
        )));
    }
    let strength = |default_b: f64, default_e: f64| {
        (
            options.strengths.0.unwrap_or(default_b),
            options.strengths.1.unwrap_or(default_e),
        )
    };
    let seed = options.policy_seed;
    match domain {
        Domain::Gridworld => {
            let env = Gridworld::new(options.slip).map_err(Error::usage)?;
            let (b, e) = strength(0.5, 1.0);
            task.run(&env, Some(&env), &|| toward_goal_pair(&env, b, e))
        }
        Domain::GridworldPg => {
            let env = Gridworld::policy_gradient();
            let (b, e) = strength(0.5, 1.0);
            task.run(&env, Some(&env), &|| toward_goal_pair(&env, b, e))
        }
        Domain::GridworldStochastic => {
            let env = Gridworld::stochastic();
            let (b, e) = strength(1.0, 2.0);
            task.run(&env, Some(&env), &|| toward_goal_pair(&env, b, e))
        }
        Domain::GridworldRare => {
            let env = Gridworld::rare_event();
            let p = options.p;
            task.run(&env, Some(&env), &|| {
                let base = table(&env.toward_goal(1.0))?;
                Ok(PolicyPair {
                    behavior: Box::new(env.with_start_action(&base, UP, 0.5).map_err(Error::usage)?),
                    eval: Box::new(gridworld::rare_event_eval(p).map_err(Error::usage)?),
                    recipe: format!(
                        "pi_e: softmax toward the goal (theta = 1) with UP in the initial state w.p. p = {p}; pi_b: the same with UP w.p. 0.5, so the rare event is seen"
                    ),
                })
            })
        }
        Domain::Singlepath => {
            let env = SinglePath;
            task.run(&env, Some(&env), &|| {
                Ok(PolicyPair {
                    behavior: Box::new(SinglePath::behavior_policy()),
                    eval: Box::new(SinglePath::eval_policy()),
                    recipe: "pi_b(a0) = 0.6, pi_e(a0) = 0.4 in every state (Appendix F.3.1)".into(),
                })
            })
        }
        Domain::MountainCar => {
            let env = MountainCar::default();
            task.run(&env, None, &|| {
                Ok(PolicyPair {
                    behavior: Box::new(env.behavior_policy()),
                    eval: Box::new(env.eval_policy()),
                    recipe: "pi_b uniform; pi_e pushes in the direction of the velocity w.p. 0.9 (solves in about 34 steps)".into(),
                })
            })
        }
        Domain::Lds => {
            let env = Lds::default();
            task.run(&env, None, &|| lds_pair(&env, seed))
        }
        Domain::CliffWorld => {
            let env = CliffWorld::default();
            task.run(&env, None, &|| {
                Ok(PolicyPair {
                    behavior: Box::new(GaussianControllerPolicy::new(Controller::CliffWorld, &[0.0, 0.0]).map_err(Error::usage)?),
                    eval: Box::new(
                        GaussianControllerPolicy::new(Controller::CliffWorld, &[0.5f64.ln(), 0.5f64.ln()]).map_err(Error::usage)?,
                    ),
                    recipe: "pi_e = N(pi_d(s), 0.5^2 I), pi_b = N(pi_d(s), I) around the hand-coded controller pi_d (Appendix F.4.2)".into(),
                })
            })
        }
        Domain::Cartpole => {
            let env = match options.horizon {
                Some(l) => CartPole::with_horizon(l).map_err(Error::usage)?,
                None => CartPole::default(),
            };
            task.run(&env, None, &|| cartpole_pair(&env, seed))
        }
        Domain::CartpoleSwingup => {
            let env = CartpoleSwingup::new();
            task.run(&env, None, &|| mlp_pair(&env, seed))
        }
        Domain::Acrobot => {
            let env = Acrobot::new();
            task.run(&env, None, &|| mlp_pair(&env, seed))
        }
    }
}

/// v(π) in `env`: exact where `mdp` is given and π has a table, else Monte Carlo over
/// `episodes` rollouts with `seed`.
///
/// # Errors
/// A usage error for zero Monte Carlo episodes.
pub fn truth<E: Environment>(
    env: &E,
    mdp: Option<&dyn TabularMdp>,
    policy: &dyn Policy,
    episodes: u64,
    seed: u64,
) -> Result<Truth> {
    let info = env.info();
    if let (Some(mdp), Ok(table)) = (mdp, policy.to_spec().to_table()) {
        return Ok(Truth {
            value: exact_value(mdp, &table, info.gamma, info.horizon),
            std_error: None,
            method: "dynamic programming".into(),
        });
    }
    if episodes < 2 {
        return Err(Error::usage("Monte Carlo truth needs at least 2 episodes"));
    }
    let (value, se) = monte_carlo_value(env, policy, episodes, seed);
    Ok(Truth {
        value,
        std_error: Some(se),
        method: format!("monte carlo, {episodes} rollouts, seed {seed}"),
    })
}

fn table(spec: &PolicySpec) -> Result<crate::policy::TabularPolicy> {
    spec.to_table().map_err(Error::usage)
}

fn toward_goal_pair(env: &Gridworld, behavior: f64, eval: f64) -> Result<PolicyPair> {
    let policy = |strength: f64| env.toward_goal(strength).to_policy().map_err(Error::usage);
    Ok(PolicyPair {
        behavior: policy(behavior)?,
        eval: policy(eval)?,
        recipe: format!(
            "softmax with preference theta on the moves toward the goal (down, right): pi_b theta = {behavior}, pi_e theta = {eval}"
        ),
    })
}

/// Improves `template`'s parameters by the cross-entropy method, scoring each candidate by
/// its average return over `episodes` rollouts (common random numbers per iteration).
fn cem_policy<E: Environment, P: Policy + Clone>(
    env: &E,
    template: &P,
    options: &CemOptions,
    episodes: u64,
) -> P {
    let theta = cem(&template.params(), options, |theta, iteration| {
        let mut p = template.clone();
        p.set_params(theta);
        monte_carlo_value(
            env,
            &p,
            episodes,
            options.seed ^ ((iteration as u64 + 1) << 32),
        )
        .0
    });
    let mut best = template.clone();
    best.set_params(&theta);
    best
}

/// A copy of a Gaussian policy file with every ln σ raised by `delta`.
fn wider(spec: PolicySpec, delta: f64) -> Result<Box<dyn Policy>> {
    let spec = match spec {
        PolicySpec::GaussianLinear {
            features,
            weights,
            log_std,
            learn_std,
        } => PolicySpec::GaussianLinear {
            features,
            weights,
            log_std: log_std.iter().map(|l| l + delta).collect(),
            learn_std,
        },
        PolicySpec::GaussianMlp {
            observation_dim,
            hidden,
            activation,
            layers,
            log_std,
            learn_std,
        } => PolicySpec::GaussianMlp {
            observation_dim,
            hidden,
            activation,
            layers,
            log_std: log_std.iter().map(|l| l + delta).collect(),
            learn_std,
        },
        other => {
            return Err(Error::Internal(format!(
                "{} is not a Gaussian policy",
                other.kind()
            )));
        }
    };
    spec.to_policy().map_err(Error::Internal)
}

fn lds_pair(env: &Lds, seed: u64) -> Result<PolicyPair> {
    let features =
        FeatureMap::new(&FeatureSpec::Polynomial { dim: 4, degree: 2 }).map_err(Error::Internal)?;
    let template =
        GaussianLinearPolicy::zeros(features, &[0.5f64.ln(); 2], false).map_err(Error::Internal)?;
    let options = CemOptions {
        iterations: 10,
        population: 40,
        elite_fraction: 0.2,
        initial_std: 0.5,
        extra_std: 0.01,
        seed,
    };
    let eval = cem_policy(env, &template, &options, 16);
    Ok(PolicyPair {
        behavior: wider(eval.to_spec(), 0.6f64.ln() - 0.5f64.ln())?,
        recipe: format!(
            "mean linear in second-order polynomial features of the state; pi_e: 10 iterations of the cross-entropy method (population 40, elite 20%, 16 rollouts per candidate, seed {seed}) with std 0.5; pi_b: the same mean with std 0.6"
        ),
        eval: Box::new(eval),
    })
}

fn cartpole_pair(env: &CartPole, seed: u64) -> Result<PolicyPair> {
    let template =
        LinearSoftmaxPolicy::uniform(FeatureMap::identity(4), 2, 1.0).map_err(Error::Internal)?;
    let options = CemOptions {
        iterations: 8,
        population: 32,
        elite_fraction: 0.25,
        initial_std: 1.0,
        extra_std: 0.05,
        seed,
    };
    let eval = cem_policy(env, &template, &options, 16);
    let behavior = match eval.to_spec() {
        PolicySpec::LinearSoftmax {
            features, weights, ..
        } => PolicySpec::LinearSoftmax {
            features,
            weights,
            temperature: 2.0,
        },
        other => other,
    };
    Ok(PolicyPair {
        behavior: behavior.to_policy().map_err(Error::Internal)?,
        recipe: format!(
            "linear softmax over (1, x, x_dot, theta, theta_dot); pi_e: 8 iterations of the cross-entropy method (population 32, elite 25%, 16 rollouts per candidate, seed {seed}); pi_b: the same weights at temperature 2"
        ),
        eval: Box::new(eval),
    })
}

fn mlp_pair<E: Environment>(env: &E, seed: u64) -> Result<PolicyPair> {
    let info = env.info();
    let (obs, act) = (info.observation.dim(), info.action.dim());
    let mut rng = super::sample::episode_rng(seed, u64::MAX);
    let net =
        Mlp::glorot(&[obs, 32, 32, act], Activation::Tanh, &mut rng).map_err(Error::Internal)?;
    let template =
        GaussianMlpPolicy::new(net, &vec![0.5f64.ln(); act], false).map_err(Error::Internal)?;
    let options = CemOptions {
        iterations: 5,
        population: 24,
        elite_fraction: 0.25,
        initial_std: 0.1,
        extra_std: 0.0,
        seed,
    };
    let eval = cem_policy(env, &template, &options, 8);
    Ok(PolicyPair {
        behavior: wider(eval.to_spec(), 1.25f64.ln())?,
        recipe: format!(
            "Gaussian with a 2x32 tanh MLP mean (Glorot initialisation) and std 0.5; pi_e: {} iterations of the cross-entropy method on the weights maximising the return (population {}, elite 25%, initial std {}, 8 rollouts per candidate, seed {seed}); pi_b: the same mean with 1.25 times the std",
            options.iterations, options.population, options.initial_std
        ),
        eval: Box::new(eval),
    })
}

/// Policies given on the command line in place of a domain's defaults (`--behavior`, `--eval`).
#[derive(Default)]
pub struct PolicyOverrides {
    /// π_b.
    pub behavior: Option<Box<dyn Policy>>,
    /// π_e.
    pub eval: Option<Box<dyn Policy>>,
}

/// The domain's policy pair with `overrides` applied, each policy checked against the
/// domain's spaces.
fn chosen_pair<E: Environment>(
    env: &E,
    defaults: &dyn Fn() -> Result<PolicyPair>,
    overrides: PolicyOverrides,
) -> Result<PolicyPair> {
    let pair = match overrides {
        PolicyOverrides {
            behavior: Some(behavior),
            eval: Some(eval),
        } => PolicyPair {
            behavior,
            eval,
            recipe: "given by --behavior and --eval".into(),
        },
        PolicyOverrides { behavior, eval } => {
            let d = defaults()?;
            let recipe = match (&behavior, &eval) {
                (Some(_), _) => format!("pi_b given by --behavior; pi_e: {}", d.recipe),
                (_, Some(_)) => format!("pi_e given by --eval; pi_b: {}", d.recipe),
                _ => d.recipe,
            };
            PolicyPair {
                behavior: behavior.unwrap_or(d.behavior),
                eval: eval.unwrap_or(d.eval),
                recipe,
            }
        }
    };
    let info = env.info();
    for (name, p) in [("behavior", &pair.behavior), ("evaluation", &pair.eval)] {
        p.check_spaces(&info.observation, &info.action)
            .map_err(|m| {
                Error::usage(format!("the {name} policy does not fit {}: {m}", info.name))
            })?;
    }
    Ok(pair)
}

/// `ripe generate DOMAIN`: a log of π_b in `domain` with π_e's truth (exact where the domain
/// is tabular, else Monte Carlo over `truth_episodes` rollouts) and the policies beside it.
///
/// # Errors
/// A usage error for options the domain does not take or policies that do not fit it; an
/// I/O error when writing fails.
pub fn generate_domain(
    domain: Domain,
    options: &DomainOptions,
    overrides: PolicyOverrides,
    truth_episodes: u64,
    generate: &super::generate::GenerateOptions,
    out: &std::path::Path,
) -> Result<super::generate::GenerateSummary> {
    struct Task<'a> {
        overrides: PolicyOverrides,
        truth_episodes: u64,
        generate: &'a super::generate::GenerateOptions,
        out: &'a std::path::Path,
    }
    impl DomainTask for Task<'_> {
        type Output = super::generate::GenerateSummary;
        fn run<E: Environment>(
            self,
            env: &E,
            mdp: Option<&dyn TabularMdp>,
            defaults: &dyn Fn() -> Result<PolicyPair>,
        ) -> Result<Self::Output> {
            let pair = chosen_pair(env, defaults, self.overrides)?;
            let seed = self.generate.seed ^ 0x7275_7468; // the truth's rollouts differ from the log's
            let eval_truth = truth(env, mdp, pair.eval.as_ref(), self.truth_episodes, seed)?;
            let behavior_value = match mdp {
                Some(_) => truth(env, mdp, pair.behavior.as_ref(), 0, 0)
                    .ok()
                    .filter(|t| t.std_error.is_none())
                    .map(|t| t.value),
                None => None,
            };
            let mut options = self.generate.clone();
            options
                .write
                .metadata
                .push(("ripe.policy_recipe".into(), pair.recipe));
            super::generate::generate(
                env,
                pair.behavior.as_ref(),
                pair.eval.as_ref(),
                &eval_truth,
                behavior_value,
                &options,
                self.out,
            )
        }
    }
    with_domain(
        domain,
        options,
        Task {
            overrides,
            truth_episodes,
            generate,
            out,
        },
    )
}

/// `ripe truth DOMAIN --policy FILE`: v(π) exactly or by Monte Carlo.
///
/// # Errors
/// As [`with_domain`]; a usage error when the policy does not fit the domain.
pub fn domain_truth(
    domain: Domain,
    options: &DomainOptions,
    policy: &dyn Policy,
    episodes: u64,
    seed: u64,
) -> Result<Truth> {
    struct Task<'a> {
        policy: &'a dyn Policy,
        episodes: u64,
        seed: u64,
    }
    impl DomainTask for Task<'_> {
        type Output = Truth;
        fn run<E: Environment>(
            self,
            env: &E,
            mdp: Option<&dyn TabularMdp>,
            _: &dyn Fn() -> Result<PolicyPair>,
        ) -> Result<Truth> {
            let info = env.info();
            self.policy
                .check_spaces(&info.observation, &info.action)
                .map_err(|m| Error::usage(format!("the policy does not fit {}: {m}", info.name)))?;
            truth(env, mdp, self.policy, self.episodes, self.seed)
        }
    }
    with_domain(
        domain,
        options,
        Task {
            policy,
            episodes,
            seed,
        },
    )
}

/// One row of `ripe generate --list`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Listing {
    /// The name.
    pub name: &'static str,
    /// Where the dissertation describes it.
    pub source: &'static str,
    /// Spaces, horizon, discount and constants.
    pub info: super::env::EnvInfo,
    /// Whether `ripe truth` is exact for it.
    pub exact_truth: bool,
}

/// Every domain with its defaults, for `ripe generate --list`.
///
/// # Errors
/// An internal error if a domain cannot be built with its defaults.
pub fn list() -> Result<Vec<Listing>> {
    struct Task;
    impl DomainTask for Task {
        type Output = super::env::EnvInfo;
        fn run<E: Environment>(
            self,
            env: &E,
            _: Option<&dyn TabularMdp>,
            _: &dyn Fn() -> Result<PolicyPair>,
        ) -> Result<Self::Output> {
            Ok(env.info())
        }
    }
    Domain::ALL
        .iter()
        .map(|&d| {
            Ok(Listing {
                name: d.name(),
                source: d.source(),
                info: with_domain(d, &DomainOptions::default(), Task)?,
                exact_truth: d.is_tabular(),
            })
        })
        .collect()
}

/// The default policy pair of `domain` as policy files, with its recipe (for
/// `sample_data/policies/`).
///
/// # Errors
/// As [`with_domain`].
pub fn default_policies(
    domain: Domain,
    options: &DomainOptions,
) -> Result<(PolicySpec, PolicySpec, String)> {
    struct Task;
    impl DomainTask for Task {
        type Output = (PolicySpec, PolicySpec, String);
        fn run<E: Environment>(
            self,
            _: &E,
            _: Option<&dyn TabularMdp>,
            defaults: &dyn Fn() -> Result<PolicyPair>,
        ) -> Result<Self::Output> {
            let d = defaults()?;
            Ok((d.behavior.to_spec(), d.eval.to_spec(), d.recipe))
        }
    }
    with_domain(domain, options, Task)
}

/// Iterations of REINFORCE after which the grid world's π1 ("early in learning") is taken.
pub const PI1_ITERATIONS: usize = 10;
/// Iterations after which π2 ("nearly converged") is taken.
pub const PI2_ITERATIONS: usize = 300;

/// The grid world's π1 and π2 of Section 3.5.1: REINFORCE started at the uniform softmax
/// policy, batches of 100 episodes (Appendix F.1.3), step size 0.01; π1 after
/// [`PI1_ITERATIONS`] iterations, π2 after [`PI2_ITERATIONS`].
///
/// # Errors
/// An internal error if the policy cannot be built.
pub fn gridworld_pi1_pi2(seed: u64) -> Result<(PolicySpec, PolicySpec, String)> {
    use crate::learn::reinforce::{ReinforceOptions, reinforce};
    use crate::policies::softmax::SoftmaxPolicy;
    let env = Gridworld::new(0.0).map_err(Error::Internal)?;
    let mut policy = SoftmaxPolicy::new(
        &vec![vec![0.0; gridworld::NUM_ACTIONS]; gridworld::NUM_STATES],
        1.0,
    )
    .map_err(Error::Internal)?;
    let options = ReinforceOptions {
        iterations: PI2_ITERATIONS,
        batch: 100,
        step_size: 0.01,
        horizon: gridworld::HORIZON,
        seed,
    };
    let mut pi1 = None;
    reinforce(&env, &mut policy, &options, |it, p| {
        if it == PI1_ITERATIONS {
            pi1 = Some(p.to_spec());
        }
    });
    let pi1 = pi1.ok_or_else(|| Error::Internal("REINFORCE stopped before pi1".into()))?;
    let recipe = format!(
        "REINFORCE from the uniform softmax policy, batches of 100 episodes, step size 0.01, seed {seed}: pi1 after {PI1_ITERATIONS} iterations, pi2 after {PI2_ITERATIONS}"
    );
    Ok((pi1, policy.to_spec(), recipe))
}

/// Writes every domain's default policy pair (`DOMAIN.behavior_policy.json`,
/// `DOMAIN.eval_policy.json`), the grid world's π1 and π2 (`gridworld.pi1.json`,
/// `gridworld.pi2.json`) and `RECIPES.md`, saying how each was made, into `dir`.
///
/// # Errors
/// An I/O error when writing fails.
pub fn write_policy_library(
    dir: &std::path::Path,
    options: &DomainOptions,
) -> Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut written = Vec::new();
    let mut recipes = String::from(
        "# Policies of the domains\n\nWritten by `ripe policies --out sample_data/policies`; every file is reproduced exactly by that command.\n\n| files | domain | how they were made |\n| --- | --- | --- |\n",
    );
    for domain in Domain::ALL {
        let (behavior, eval, recipe) = default_policies(domain, options)?;
        for (spec, role) in [(&behavior, "behavior"), (&eval, "eval")] {
            let path = dir.join(format!("{}.{role}_policy.json", domain.name()));
            std::fs::write(&path, spec.to_json()? + "\n").map_err(|e| Error::io(&path, e))?;
            written.push(path);
        }
        recipes += &format!(
            "| `{0}.behavior_policy.json`, `{0}.eval_policy.json` | {0} ({1}) | {2} |\n",
            domain.name(),
            domain.source(),
            recipe
        );
    }
    let (pi1, pi2, recipe) = gridworld_pi1_pi2(options.policy_seed)?;
    for (spec, name) in [(&pi1, "gridworld.pi1.json"), (&pi2, "gridworld.pi2.json")] {
        let path = dir.join(name);
        std::fs::write(&path, spec.to_json()? + "\n").map_err(|e| Error::io(&path, e))?;
        written.push(path);
    }
    recipes += &format!(
        "| `gridworld.pi1.json`, `gridworld.pi2.json` | gridworld (Section 3.5.1) | {recipe} |\n"
    );
    let path = dir.join("RECIPES.md");
    std::fs::write(&path, recipes).map_err(|e| Error::io(&path, e))?;
    written.push(path);
    Ok(written)
}
