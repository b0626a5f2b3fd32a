//! Fitting π_D over a log: one streaming, parallel pass (the first of RIS's two), and
//! [`fit_behavior`], which writes π_D as a policy file for inspection and reuse.

use serde::Serialize;

use super::counts::{CountsSummary, HistoryCounts, IdExtent, Smoothing};
use super::linear::{LinearGaussianFit, LinearGaussianSums, polynomial_features};
use super::mlp::{LossPoint, MlpArchitecture, MlpData, MlpFit, MlpTraining, fit_mlp};
use super::sorted::{PEAK_BYTES_PER_STEP, StepProbs, WindowRecords};
use super::{AUTO_DEGREE, BehaviorClass, PolicyBehavior, Window};
use crate::error::{Error, Result};
use crate::io::scan::DEFAULT_BATCH_SIZE;
use crate::io::{Episodes, LogSet, Needs, ScanOptions, ScanStats, ValueKind, Visitor, scan};
use crate::policies::Policy;
use crate::policy::PolicySpec;
use crate::weights::BehaviorModel;

/// How to fit π_D.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// The history each action is conditioned on (counts only; regressions use S_t).
    pub window: Window,
    /// The policy class.
    pub class: BehaviorClass,
    /// Laplace smoothing α for counts (for a π_D that weights other data); `None`: none.
    pub smoothing: Option<f64>,
    /// |A| for the smoothing; default: the largest logged action id + 1.
    pub num_actions: Option<usize>,
    /// L, when known: an episode longer than it is an error.
    pub horizon: Option<usize>,
    /// Rows per decoded batch.
    pub batch_size: usize,
    /// Gradient descent for an MLP π_D.
    pub training: MlpTraining,
    /// The most distinct windows one thread counts in hash maps before the fit counts by
    /// sorting instead ([`super::sorted`]); 0 sorts from the start.
    pub hashed_windows: usize,
    /// The most memory the sorted count may take (about
    /// [`super::sorted::PEAK_BYTES_PER_STEP`] a step); a longer log is counted in hash maps
    /// however many windows it has, in memory that grows with the distinct windows only.
    pub sort_memory: u64,
}

/// [`FitOptions::hashed_windows`] by default: maps of this size still fit in a core's cache.
pub const HASHED_WINDOWS: usize = 1 << 14;
/// [`FitOptions::sort_memory`] by default: 4 GiB.
pub const SORT_MEMORY: u64 = 4 << 30;

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            window: Window::Steps(0),
            class: BehaviorClass::Auto,
            smoothing: None,
            num_actions: None,
            horizon: None,
            batch_size: DEFAULT_BATCH_SIZE,
            training: MlpTraining::default(),
            hashed_windows: HASHED_WINDOWS,
            sort_memory: SORT_MEMORY,
        }
    }
}

/// A fitted π_D.
#[derive(Debug)]
pub enum FittedBehavior {
    /// Counts over windows.
    Counts(HistoryCounts),
    /// Counts over windows, by sorting, for the steps of the fitted log.
    Sorted(StepProbs),
    /// A linear-Gaussian regression.
    Linear {
        /// The fit.
        fit: LinearGaussianFit,
        /// The fit as a policy, evaluated at the logged steps.
        policy: PolicyBehavior,
    },
    /// A Gaussian with an MLP mean.
    Mlp {
        /// The fit.
        fit: MlpFit,
        /// The fit as a policy, evaluated at the logged steps.
        policy: PolicyBehavior,
    },
}

/// What was fitted, for reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "class", rename_all = "snake_case")]
pub enum BehaviorSummary {
    /// Counts.
    Counts(CountsSummary),
    /// Linear-Gaussian.
    Linear {
        /// Steps fitted.
        steps: u64,
        /// σ̂ per action coordinate.
        std: Vec<f64>,
        /// Σ_t ln π_D(A_t|S_t) over the fitting data.
        log_likelihood: f64,
    },
    /// A Gaussian with an MLP mean.
    Mlp {
        /// The network.
        architecture: MlpArchitecture,
        /// Steps in the training and validation splits.
        split: (usize, usize),
        /// Gradient steps taken, and the one kept (lowest validation loss).
        gradient_steps: usize,
        /// The step kept.
        best_step: usize,
        /// Its mean negative log-likelihood per validation step.
        best_validation: f64,
        /// σ̂ per action coordinate.
        std: Vec<f64>,
        /// Σ_t ln π_D(A_t|S_t) over the fitting data.
        log_likelihood: f64,
        /// Mean negative log-likelihood of both splits along the gradient steps.
        curve: Vec<LossPoint>,
    },
}

impl BehaviorSummary {
    /// Steps fitted.
    pub fn steps(&self) -> u64 {
        match self {
            BehaviorSummary::Counts(c) => c.steps,
            BehaviorSummary::Linear { steps, .. } => *steps,
            BehaviorSummary::Mlp { split, .. } => (split.0 + split.1) as u64,
        }
    }

    /// Σ_t ln π_D(A_t|S_t) over the fitting data.
    pub fn log_likelihood(&self) -> f64 {
        match self {
            BehaviorSummary::Counts(c) => c.log_likelihood,
            BehaviorSummary::Linear { log_likelihood, .. }
            | BehaviorSummary::Mlp { log_likelihood, .. } => *log_likelihood,
        }
    }

    /// The fit in a line of words, e.g. `linear-Gaussian by least squares, std [0.6, 0.61]`.
    pub fn describe(&self) -> String {
        let std_list = |std: &[f64]| {
            let v: Vec<String> = std.iter().map(|s| format!("{s:.4}")).collect();
            v.join(", ")
        };
        match self {
            BehaviorSummary::Counts(c) => format!(
                "counts over {} windows of n = {} ({} (window, action) pairs)",
                c.contexts,
                if c.n == usize::MAX {
                    "all".to_string()
                } else {
                    c.n.to_string()
                },
                c.pairs
            ),
            BehaviorSummary::Linear { std, .. } => {
                format!("linear-Gaussian by least squares, std [{}]", std_list(std))
            }
            BehaviorSummary::Mlp {
                architecture,
                split,
                gradient_steps,
                best_step,
                best_validation,
                std,
                ..
            } => format!(
                "Gaussian {architecture} (tanh) by Adam, std [{}]; kept step {best_step} of {gradient_steps}, validation NLL {best_validation:.4} per step ({} train / {} validation steps)",
                std_list(std),
                split.0,
                split.1
            ),
        }
    }
}

impl FittedBehavior {
    /// π_D as the weights use it.
    pub fn model(&self) -> &dyn BehaviorModel {
        match self {
            FittedBehavior::Counts(c) => c,
            FittedBehavior::Sorted(c) => c,
            FittedBehavior::Linear { policy, .. } | FittedBehavior::Mlp { policy, .. } => policy,
        }
    }

    /// What was fitted.
    pub fn summary(&self) -> BehaviorSummary {
        match self {
            FittedBehavior::Counts(c) => BehaviorSummary::Counts(c.summary()),
            FittedBehavior::Sorted(c) => BehaviorSummary::Counts(c.summary()),
            FittedBehavior::Linear { fit, .. } => BehaviorSummary::Linear {
                steps: fit.steps,
                std: fit.std.clone(),
                log_likelihood: fit.log_likelihood,
            },
            FittedBehavior::Mlp { fit, .. } => BehaviorSummary::Mlp {
                architecture: fit.architecture,
                split: fit.split,
                gradient_steps: fit.steps,
                best_step: fit.best_step,
                best_validation: fit.best_validation,
                std: fit.policy.log_std().iter().map(|l| l.exp()).collect(),
                log_likelihood: fit.log_likelihood,
                curve: fit.curve.clone(),
            },
        }
    }
}

/// The window length for the counts: `ris:full` conditions on the whole prefix, which the
/// keys of [`super::window`] give for any n at least the episode length.
fn window_steps(window: Window) -> usize {
    match window {
        Window::Steps(n) => n,
        Window::Full => usize::MAX,
    }
}

/// The class that `options.class` resolves to on `log`.
fn resolve_class(log: &LogSet, class: BehaviorClass) -> Result<BehaviorClass> {
    let action = log.schema().action_kind;
    Ok(match (class, action) {
        (BehaviorClass::Auto, Some(ValueKind::Discrete)) => BehaviorClass::Counts,
        (BehaviorClass::Auto, Some(ValueKind::Vector { .. })) => BehaviorClass::Linear {
            degree: AUTO_DEGREE,
        },
        (BehaviorClass::Auto, None) => {
            return Err(Error::Internal("action column not resolved".into()));
        }
        (c, _) => c,
    })
}

/// The columns a fit needs.
pub fn fit_needs() -> Needs {
    Needs {
        state: true,
        action: true,
        terminal: true,
        ..Needs::default()
    }
}

/// Fits π_D on `log` in one streaming pass over its files.
///
/// # Errors
/// A usage error for a linear fit on discrete states or actions, a window on a regression,
/// or too little data; any data error of the scan.
pub fn fit(log: &LogSet, options: &FitOptions) -> Result<(FittedBehavior, ScanStats)> {
    let class = resolve_class(log, options.class)?;
    if matches!(class, BehaviorClass::Linear { .. } | BehaviorClass::Mlp(_))
        && options.window != Window::Steps(0)
    {
        return Err(Error::usage(format!(
            "a regression π_D (linear or MLP) conditions on S_t only: use ris:0, not {}",
            super::Weighting::Ris(options.window)
        )));
    }
    let scan_options = ScanOptions {
        needs: fit_needs(),
        batch_size: options.batch_size,
        horizon: options.horizon,
    };
    let n = window_steps(options.window);
    let rows: u64 = log.files.iter().map(|f| f.rows).sum();
    let can_sort = rows.saturating_mul(PEAK_BYTES_PER_STEP) <= options.sort_memory;
    let counting = if can_sort && options.hashed_windows == 0 {
        Counting::Sorted(WindowRecords::new(n, log))
    } else {
        Counting::Hashed {
            max_windows: if can_sort {
                options.hashed_windows
            } else {
                usize::MAX
            },
        }
    };
    let pass = FitPass { class, n, counting };
    let (mut state, mut stats) = scan(log, &scan_options, &pass)?;
    if matches!(state, FitState::Overflow) {
        let pass = FitPass {
            counting: Counting::Sorted(WindowRecords::new(n, log)),
            ..pass
        };
        (state, stats) = scan(log, &scan_options, &pass)?;
    }
    let smoothing = |extent: IdExtent| match options.smoothing {
        None => Ok(None),
        Some(alpha) if alpha > 0.0 && alpha.is_finite() => Ok(Some(Smoothing {
            alpha,
            num_actions: options.num_actions.unwrap_or(extent.action_ids()),
        })),
        Some(alpha) => Err(Error::usage(format!(
            "--smoothing {alpha} must be positive and finite"
        ))),
    };
    let fitted = match state {
        FitState::Counts(c) => {
            let smoothing = smoothing(c.extent())?;
            FittedBehavior::Counts(c.with_smoothing(smoothing))
        }
        FitState::Records(r) => {
            let smoothing = smoothing(r.extent())?;
            FittedBehavior::Sorted(r.finish(smoothing)?)
        }
        FitState::Overflow => {
            return Err(Error::Internal("the sorted count overflowed".into()));
        }
        FitState::Linear(sums) => {
            let sums = sums.ok_or_else(|| Error::usage("the log has no steps to fit π_D on"))?;
            let fit = sums.fit()?;
            let policy = fit
                .policy
                .to_policy()
                .map_err(|m| Error::Internal(format!("fitted policy is invalid: {m}")))?;
            FittedBehavior::Linear {
                fit,
                policy: PolicyBehavior::new(policy),
            }
        }
        FitState::Mlp(data) => {
            let BehaviorClass::Mlp(architecture) = class else {
                return Err(Error::Internal("an MLP fit of another class".into()));
            };
            let fit = fit_mlp(&data, architecture, &options.training)?;
            let policy = PolicyBehavior::new(Box::new(fit.policy.clone()));
            FittedBehavior::Mlp { fit, policy }
        }
    };
    Ok((fitted, stats))
}

/// The fitting pass.
struct FitPass {
    class: BehaviorClass,
    n: usize,
    counting: Counting,
}

/// How the pass counts windows.
enum Counting {
    /// In hash maps, until one holds more than `max_windows`.
    Hashed { max_windows: usize },
    /// By sorting records (each state a clone of this empty one).
    Sorted(WindowRecords),
}

/// Its running state.
enum FitState {
    Counts(HistoryCounts),
    /// The hash maps grew too large: the pass is run again with sorting.
    Overflow,
    Records(WindowRecords),
    /// Built at the first batch, which fixes the state's length.
    Linear(Option<LinearGaussianSums>),
    /// The steps, for gradient descent.
    Mlp(MlpData),
}

impl Visitor for FitPass {
    type State = FitState;

    fn init(&self) -> FitState {
        match self.class {
            BehaviorClass::Linear { .. } => FitState::Linear(None),
            BehaviorClass::Mlp(_) => FitState::Mlp(MlpData::new()),
            _ => match &self.counting {
                Counting::Hashed { .. } => FitState::Counts(HistoryCounts::new(self.n)),
                Counting::Sorted(empty) => FitState::Records(empty.clone()),
            },
        }
    }

    fn visit(&self, state: &mut FitState, episodes: &Episodes<'_>) -> Result<()> {
        match state {
            FitState::Counts(c) => {
                c.add_episodes(episodes)?;
                if let Counting::Hashed { max_windows } = self.counting
                    && c.hashed_windows() > max_windows
                {
                    *state = FitState::Overflow;
                }
                Ok(())
            }
            FitState::Overflow => Ok(()),
            FitState::Records(r) => r.add_episodes(episodes),
            FitState::Mlp(data) => data.add_episodes(episodes),
            FitState::Linear(sums) => {
                if sums.is_none() {
                    let (s, a) = super::linear::state_action(episodes)?;
                    let degree = match self.class {
                        BehaviorClass::Linear { degree } => degree,
                        _ => AUTO_DEGREE,
                    };
                    let dim = match a {
                        crate::io::ValuesRef::Vector { dim, .. } => dim,
                        crate::io::ValuesRef::Discrete(_) => {
                            return Err(Error::usage(
                                "a linear-Gaussian π_D needs real (vector) actions; use counts for discrete ones",
                            ));
                        }
                    };
                    *sums = Some(LinearGaussianSums::new(
                        polynomial_features(&s, degree)?,
                        dim,
                    ));
                }
                match sums {
                    Some(s) => s.add_episodes(episodes),
                    None => Ok(()),
                }
            }
        }
    }

    fn merge(&self, into: &mut FitState, other: FitState) {
        match (into, other) {
            (FitState::Counts(a), FitState::Counts(b)) => a.merge(b),
            (FitState::Records(a), FitState::Records(b)) => a.merge(b),
            (into, FitState::Overflow) => *into = FitState::Overflow,
            (into @ FitState::Counts(_), FitState::Records(_)) => *into = FitState::Overflow,
            (FitState::Mlp(a), FitState::Mlp(b)) => a.merge(b),
            (FitState::Linear(a), FitState::Linear(Some(b))) => match a {
                Some(a) => a.merge(&b),
                None => *a = Some(b),
            },
            _ => {}
        }
    }
}

/// π_D as a policy file with how it was fitted.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BehaviorFile {
    /// The policy.
    pub policy: PolicySpec,
    /// The fit.
    pub summary: BehaviorSummary,
}

/// Fits π_D on `log` and returns it as a policy file: a table for counts (n = 0, discrete
/// states), `gaussian_linear` for a regression. A state never logged gets the uniform row.
///
/// # Errors
/// A usage error for counts with n > 0 (a history-conditioned π_D is no policy over states),
/// or for vector states with counts; the errors of [`fit`].
pub fn fit_behavior(log: &LogSet, options: &FitOptions) -> Result<BehaviorFile> {
    let (fitted, _) = fit(log, options)?;
    let summary = fitted.summary();
    let policy = match &fitted {
        FittedBehavior::Linear { fit, .. } => fit.policy.clone(),
        FittedBehavior::Mlp { fit, .. } => fit.policy.to_spec(),
        FittedBehavior::Counts(c) if c.n() == 0 => {
            let (states, actions) = c.extent().discrete_extent().ok_or_else(|| {
                Error::usage("a policy table needs discrete (integer) states and actions")
            })?;
            let actions = options.num_actions.unwrap_or(actions).max(actions);
            let probs = (0..states)
                .map(|s| {
                    let row: Option<Vec<f64>> = (0..actions)
                        .map(|a| c.markov_prob(s as i64, a as i64))
                        .collect();
                    row.unwrap_or_else(|| vec![1.0 / actions as f64; actions])
                })
                .collect();
            PolicySpec::Tabular {
                num_states: states,
                num_actions: actions,
                probs,
            }
        }
        FittedBehavior::Counts(_) | FittedBehavior::Sorted(_) => {
            return Err(Error::usage(
                "only π_D^(0) is a policy over states; RIS(n) with n > 0 is fitted in place by ripe estimate --weights ris:N",
            ));
        }
    };
    Ok(BehaviorFile { policy, summary })
}
