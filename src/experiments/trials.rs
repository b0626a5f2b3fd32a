//! The trial loop shared by Chapter 5's experiments (Section 5.5): for each dataset size m,
//! K independent datasets of π_b in memory, every weighting of every estimator on each, and
//! the squared errors against the truth.
//!
//! Trial k at size m draws its datasets from seeds derived from (seed, setting, m, k) alone,
//! and trials are collected in order, so the results do not depend on the thread count.

use rayon::prelude::*;

use crate::domains::catalog::{Domain, PolicyPair};
use crate::domains::env::{Environment, Space, TabularMdp};
use crate::domains::generate::Truth;
use crate::domains::sample::{SampleOptions, sample};
use crate::error::Result;
use crate::estimate::{Behavior, EstimateOptions, estimate};
use crate::estimators::EstimatorKind;
use crate::io::write::steps_to_batch;
use crate::io::{ColumnMap, LogSet, Needs, Steps, Values, metadata};
use crate::policies::Policy;
use crate::policy::{PolicySpec, TabularPolicy};
use crate::ris::fit::{FitOptions, fit_behavior};
use crate::ris::mlp::MlpArchitecture;
use crate::ris::reg::RegSums;
use crate::ris::{BehaviorClass, Window};

use super::table::{Row, error_stats};
use crate::progress::Progress;

/// Where the importance weights' π_b comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weights {
    /// Ordinary importance sampling: the logged π_b.
    Ois,
    /// RIS(n): π_D^(n) fitted on the data it weights (Section 5.2).
    Ris(usize),
    /// π_D fitted on a second, independent dataset of the same size (Section 5.5.2.1).
    Independent,
    /// π_D fitted on both datasets, used on the first (Section 5.5.2.1).
    ExtraData,
    /// No weights: REG (Appendix D.3), which needs the MDP's d_0 and P.
    Reg,
    /// RIS(0) with π_D a Gaussian with an MLP mean (Section 5.5.2.4).
    RisMlp(MlpArchitecture),
}

impl Weights {
    /// The name in `results.csv`.
    pub fn name(self) -> String {
        match self {
            Weights::Ois => "ois".into(),
            Weights::Ris(n) => format!("ris{n}"),
            Weights::Independent => "independent".into(),
            Weights::ExtraData => "extra-data".into(),
            Weights::Reg => "reg".into(),
            Weights::RisMlp(arch) => format!("ris0-{arch}"),
        }
    }

    /// The name in legends.
    pub fn label(self) -> String {
        match self {
            Weights::Ois => "OIS".into(),
            Weights::Ris(n) => format!("RIS({n})"),
            Weights::Independent => "independent π_D".into(),
            Weights::ExtraData => "extra-data π_D".into(),
            Weights::Reg => "REG".into(),
            Weights::RisMlp(arch) => format!("RIS(0), {arch}"),
        }
    }

    fn needs_second_dataset(self) -> bool {
        matches!(self, Weights::Independent | Weights::ExtraData)
    }
}

/// One policy pair and what to run on its data.
pub struct Setting<'a> {
    /// `off-policy` or `on-policy`.
    pub name: &'static str,
    /// π_b, which collects the data.
    pub behavior: &'a dyn Policy,
    /// π_e, which is evaluated.
    pub eval: &'a dyn Policy,
    /// v(π_e).
    pub truth: f64,
    /// π_e as a table for DR / WDR; `None`: π_e from the `eval_prob` column.
    pub eval_table: Option<TabularPolicy>,
    /// Each weighting with the estimators run with it.
    pub methods: Vec<(Weights, Vec<EstimatorKind>)>,
    /// π_D's class for RIS and for the independent / extra-data fits.
    pub class: BehaviorClass,
    /// Laplace smoothing α of the independent / extra-data fits (counts only).
    pub smoothing: Option<f64>,
    /// The MDP, for REG.
    pub mdp: Option<&'a dyn TabularMdp>,
}

impl Setting<'_> {
    /// The series, (estimator, weights), in the order results are reported.
    pub fn series(&self) -> Vec<(EstimatorKind, Weights)> {
        self.methods
            .iter()
            .flat_map(|(w, kinds)| kinds.iter().map(move |&k| (k, *w)))
            .collect()
    }
}

/// The size of one experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct Scale {
    /// The dataset sizes m.
    pub sizes: Vec<u64>,
    /// K.
    pub trials: usize,
    /// The seed every trial's derives from.
    pub seed: u64,
}

/// SplitMix64's finaliser: a well-mixed 64-bit function of its input.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of dataset `which` (0 or 1) of trial `k` at size `m` in setting `salt`.
pub fn trial_seed(seed: u64, salt: u64, m: u64, k: u64, which: u64) -> u64 {
    [salt, m, k, which]
        .iter()
        .fold(mix(seed), |acc, &v| mix(acc ^ mix(v)))
}

/// m episodes of `behavior` in `env` as step chunks, with π_e's probabilities, episode ids
/// starting at `first_episode`.
fn draw<E: Environment>(
    env: &E,
    (behavior, eval): (&dyn Policy, &dyn Policy),
    m: u64,
    seed: u64,
    first_episode: i64,
) -> Result<Vec<Steps>> {
    let options = SampleOptions {
        episodes: m,
        horizon: env.info().horizon,
        seed,
    };
    let mut parts = Vec::new();
    sample(env, behavior, Some(eval), &options, |mut part| {
        part.episode.iter_mut().for_each(|e| *e += first_episode);
        parts.push(part);
        Ok(())
    })?;
    Ok(parts)
}

/// The chunks as an in-memory log with L, γ and the domain's name in its metadata (the name
/// gives a regression model the domain's known reward, [`crate::models::RewardKind`]).
fn to_log<E: Environment>(env: &E, name: &str, parts: &[Steps]) -> Result<LogSet> {
    let info = env.info();
    let batches = parts
        .iter()
        .map(|p| steps_to_batch(p.clone()))
        .collect::<Result<Vec<_>>>()?;
    let meta = metadata::domain_entries(&info, info.horizon);
    LogSet::from_batches(name, batches, &meta, ColumnMap::new(), Needs::default())
}

/// m episodes of the pair's π_b, with π_e's probabilities, as an in-memory log.
pub(super) fn draw_log<E: Environment>(
    env: &E,
    pair: &PolicyPair,
    m: u64,
    seed: u64,
) -> Result<LogSet> {
    let parts = draw(
        env,
        (pair.behavior.as_ref(), pair.eval.as_ref()),
        m,
        seed,
        0,
    )?;
    to_log(env, "D", &parts)
}

/// π_D fitted on `log` as a policy file, a table padded with uniform rows to every state of
/// the domain (a state the fitting data never reached may occur in the data it weights).
fn fit_policy<E: Environment>(env: &E, setting: &Setting<'_>, log: &LogSet) -> Result<PolicySpec> {
    let num_actions = match env.info().action {
        Space::Discrete { n } => Some(n),
        _ => None,
    };
    let options = FitOptions {
        window: Window::Steps(0),
        class: setting.class,
        smoothing: setting.smoothing,
        num_actions,
        horizon: Some(env.info().horizon),
        ..FitOptions::default()
    };
    let mut spec = fit_behavior(log, &options)?.policy;
    if let (
        PolicySpec::Tabular {
            num_states,
            num_actions,
            probs,
        },
        Space::Discrete { n },
    ) = (&mut spec, env.info().observation)
    {
        while probs.len() < n {
            probs.push(vec![1.0 / *num_actions as f64; *num_actions]);
        }
        *num_states = (*num_states).max(n);
    }
    Ok(spec)
}

/// One trial: every series' estimate on fresh data (`NaN` where an estimator is undefined).
fn trial<E: Environment>(
    env: &E,
    setting: &Setting<'_>,
    m: u64,
    seeds: (u64, u64),
) -> Result<Vec<f64>> {
    let first = draw(env, (setting.behavior, setting.eval), m, seeds.0, 0)?;
    let log = to_log(env, "D", &first)?;
    let second = if setting
        .methods
        .iter()
        .any(|(w, _)| w.needs_second_dataset())
    {
        Some(draw(
            env,
            (setting.behavior, setting.eval),
            m,
            seeds.1,
            m as i64,
        )?)
    } else {
        None
    };
    let mut out = Vec::new();
    for (weights, kinds) in &setting.methods {
        if *weights == Weights::Reg {
            let value = reg(env, setting, &first)?;
            out.extend(kinds.iter().map(|_| value));
            continue;
        }
        let behavior = match (weights, &second) {
            (Weights::Ois, _) => Behavior::Logged,
            (Weights::Ris(n), _) => Behavior::Ris {
                window: Window::Steps(*n),
                class: setting.class,
            },
            (Weights::RisMlp(arch), _) => Behavior::Ris {
                window: Window::Steps(0),
                class: BehaviorClass::Mlp(*arch),
            },
            (Weights::Independent, Some(second)) => {
                Behavior::Policy(fit_policy(env, setting, &to_log(env, "D'", second)?)?)
            }
            (Weights::ExtraData, Some(second)) => {
                let both: Vec<Steps> = first.iter().chain(second).cloned().collect();
                Behavior::Policy(fit_policy(env, setting, &to_log(env, "D+D'", &both)?)?)
            }
            (Weights::Reg, _) | (Weights::Independent | Weights::ExtraData, None) => {
                unreachable!(
                    "REG returns above; a second dataset is drawn whenever a method needs one"
                )
            }
        };
        let options = EstimateOptions {
            estimators: kinds.clone(),
            eval_policy: setting.eval_table.clone(),
            behavior,
            ..EstimateOptions::default()
        };
        let report = estimate(&log, &options)?;
        out.extend(
            kinds
                .iter()
                .map(|k| report.estimates.get(k.name()).copied().unwrap_or(f64::NAN)),
        );
    }
    Ok(out)
}

/// REG on the drawn chunks (`NaN` without the MDP or a table of π_e).
fn reg<E: Environment>(env: &E, setting: &Setting<'_>, parts: &[Steps]) -> Result<f64> {
    let (Some(mdp), Some(eval)) = (setting.mdp, &setting.eval_table) else {
        return Ok(f64::NAN);
    };
    let mut sums = RegSums::new();
    for part in parts {
        let (Some(Values::Discrete(s)), Some(Values::Discrete(a))) = (&part.state, &part.action)
        else {
            return Ok(f64::NAN);
        };
        let mut start = 0;
        while start < part.len() {
            let id = part.episode[start];
            let end = start
                + part.episode[start..]
                    .iter()
                    .take_while(|&&e| e == id)
                    .count();
            sums.add(
                &s[start..end],
                &a[start..end],
                &part.reward[start..end],
                env.info().gamma,
            )?;
            start = end;
        }
    }
    Ok(sums.finish(mdp, eval)?.unwrap_or(f64::NAN))
}

/// Trials 0..K of size m, run in parallel under a progress bar labelled `label` and
/// collected in trial order (so the thread count does not matter); `progress` then gets a
/// line with their time.
///
/// # Errors
/// The first error in trial order.
pub fn parallel_trials<T: Send>(
    scale: &Scale,
    label: &str,
    progress: &mut dyn FnMut(&str),
    trial: impl Fn(u64) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let bar = Progress::new(label, scale.trials);
    let out = (0..scale.trials as u64)
        .into_par_iter()
        .map(|k| {
            let out = trial(k);
            bar.tick();
            out
        })
        .collect::<Result<_>>()?;
    bar.finish();
    progress(&format!(
        "{label}: {} trials in {:.1} s",
        scale.trials,
        bar.elapsed()
    ));
    Ok(out)
}

/// The notes every experiment opens with: its domain, the policies, and v(π_e) with how it
/// was found.
pub fn domain_notes(domain: Domain, pair: &PolicyPair, truth: &Truth, remark: &str) -> Vec<String> {
    vec![
        format!("domain `{}` ({}){remark}", domain.name(), domain.source()),
        format!("policies: {}", pair.recipe),
        format!(
            "v(π_e) = {:?} ({}{})",
            truth.value,
            truth.method,
            truth
                .std_error
                .map_or(String::new(), |se| format!(", standard error {se:.3e}"))
        ),
    ]
}

/// The estimates of every series, `[series][size][trial]`.
pub type Estimates = Vec<Vec<Vec<f64>>>;

/// Runs K trials at every size of `scale` in `setting`, calling `progress` after each size.
///
/// # Errors
/// Any error of generation, fitting or estimation (the first in trial order).
pub fn run_setting<E: Environment>(
    env: &E,
    setting: &Setting<'_>,
    salt: u64,
    scale: &Scale,
    progress: &mut dyn FnMut(&str),
) -> Result<(Vec<Row>, Estimates)> {
    let series = setting.series();
    let mut estimates: Estimates = vec![Vec::new(); series.len()];
    let mut rows = Vec::new();
    for &m in &scale.sizes {
        let label = format!("{}: m = {m}", setting.name);
        let trials: Vec<Vec<f64>> = parallel_trials(scale, &label, progress, |k| {
            let seeds = (
                trial_seed(scale.seed, salt, m, k, 0),
                trial_seed(scale.seed, salt, m, k, 1),
            );
            trial(env, setting, m, seeds)
        })?;
        for (i, &(kind, weights)) in series.iter().enumerate() {
            let values: Vec<f64> = trials.iter().map(|t| t[i]).collect();
            if let Some(stats) = error_stats(&values, setting.truth) {
                rows.push(Row {
                    setting: setting.name.into(),
                    estimator: kind.name().into(),
                    weights: weights.name(),
                    m,
                    stats,
                    truth: setting.truth,
                });
            }
            estimates[i].push(values);
        }
    }
    Ok((rows, estimates))
}
