//! `ripe estimate` as a library call: every requested estimator of v(π_e) over one log, in one
//! streaming pass (two when a model-based estimator needs the tabular model first).

use std::collections::BTreeMap;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::estimators::accumulate::WeightSpread;
use crate::estimators::{Batch, EstimatorKind, EstimatorState, ModelTerms};
use crate::io::scan::DEFAULT_BATCH_SIZE;
use crate::io::{
    Column, Episodes, LogSchema, LogSet, Needs, ScanOptions, ScanStats, ValueKind, Visitor, scan,
};
use std::sync::Arc;

use crate::models::options::{fit_regression, vector_pairs};
use crate::models::{
    LastStep, ModelOptions, ModelValues, RegressionModel, Simulator, TabularCounts,
};
use crate::policies::Policy;
use crate::policy::{PolicySpec, TabularPolicy};
use crate::ris::fit::{BehaviorSummary, FitOptions, FittedBehavior, fit};
use crate::ris::mlp::MlpTraining;
use crate::ris::{BehaviorClass, PolicyBehavior, Window};
use crate::weights::{BehaviorSource, EvalSource, StepWeights, check_pairs, discrete_pairs};

/// Which π_b the importance weights divide by.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum Behavior {
    /// The log's `behavior_prob` column: ordinary importance sampling (OIS).
    #[default]
    Logged,
    /// Regression importance sampling, RIS(n) (Chapter 5): π_D fitted from the log itself in
    /// a first streaming pass.
    Ris {
        /// The history of each action's context.
        window: Window,
        /// π_D's class.
        class: BehaviorClass,
    },
    /// A policy file evaluated at the logged steps: π_b when the log has no propensities, or
    /// a π_D fitted on other data (the independent and extra-data estimates, Section 5.5.2.1).
    Policy(PolicySpec),
}

impl Behavior {
    /// How the report names it.
    fn describe(&self, log: &LogSet) -> String {
        match self {
            Behavior::Logged => format!("{} column", log.map.label(Column::BehaviorProb)),
            Behavior::Ris { window, .. } => {
                format!("{} fitted on this log", crate::ris::Weighting::Ris(*window))
            }
            Behavior::Policy(spec) => format!("policy file ({})", spec.kind()),
        }
    }
}

/// What to estimate and how.
#[derive(Debug, Clone)]
pub struct EstimateOptions {
    /// The estimators to run.
    pub estimators: Vec<EstimatorKind>,
    /// π_e as a table (the weights and the tabular model). Without it the weights evaluate
    /// `model.eval_policy` (any kind) at the logged steps, and without that they read the
    /// `eval_prob` column.
    pub eval_policy: Option<TabularPolicy>,
    /// γ; default: the log's `ripe.gamma`, else 1.
    pub gamma: Option<f64>,
    /// L; default: the log's `ripe.horizon`, else the longest episode.
    pub horizon: Option<usize>,
    /// Rows per decoded batch.
    pub batch_size: usize,
    /// π_b of the weights.
    pub behavior: Behavior,
    /// Gradient descent for an MLP π_D (`Behavior::Ris` with `BehaviorClass::Mlp`).
    pub training: MlpTraining,
    /// The model of DR, WDR and MB: tabular, or a regression model on continuous logs.
    pub model: ModelOptions,
}

impl Default for EstimateOptions {
    fn default() -> Self {
        EstimateOptions {
            estimators: EstimatorKind::ALL.to_vec(),
            behavior: Behavior::Logged,
            eval_policy: None,
            gamma: None,
            horizon: None,
            batch_size: DEFAULT_BATCH_SIZE,
            training: MlpTraining::default(),
            model: ModelOptions::default(),
        }
    }
}

impl EstimateOptions {
    /// The columns a log must have for these options: `behavior_prob` for any weighted
    /// estimator with logged propensities, `state` and `action` when π_e is a policy file or
    /// π_b is fitted or given as one. Open the log with these so a missing column is reported
    /// as the data error it is, naming the file.
    pub fn needs(&self) -> Needs {
        let weighted = self.estimators.iter().any(|k| k.needs_weights());
        let logged = self.behavior == Behavior::Logged;
        let tabular = (self.eval_policy.is_some() || self.model.eval_policy.is_some())
            && self
                .estimators
                .iter()
                .any(|k| k.needs_weights() || k.needs_model());
        let modelled = weighted && !logged;
        Needs {
            state: tabular || modelled,
            action: tabular || modelled,
            behavior_prob: weighted && logged,
            ..Needs::default()
        }
    }
}

/// The result of `ripe estimate`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EstimateReport {
    /// Estimate per estimator name; an estimator that could not run is absent.
    pub estimates: BTreeMap<String, f64>,
    /// Everything that qualifies the estimates.
    pub diagnostics: Diagnostics,
    /// What was read.
    pub input: InputSummary,
}

/// What qualifies the estimates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Diagnostics {
    /// Episodes m.
    pub episodes: u64,
    /// Steps (rows).
    pub steps: u64,
    /// The horizon L used.
    pub horizon: usize,
    /// Where L came from: `option`, `metadata` or `longest episode`.
    pub horizon_source: String,
    /// The discount γ used.
    pub gamma: f64,
    /// Where γ came from: `option`, `metadata` or `default`.
    pub gamma_source: String,
    /// Shortest and longest episode.
    pub episode_length: (usize, usize),
    /// Episodes whose last step is flagged terminal.
    pub terminal_episodes: u64,
    /// Standard errors of the estimates that are means of per-episode terms.
    pub std_errors: BTreeMap<String, f64>,
    /// (Σρ)² / Σρ² of the full-trajectory weights.
    pub effective_sample_size: Option<f64>,
    /// The largest full-trajectory weight.
    pub max_weight: Option<f64>,
    /// The largest weight's share of Σρ.
    pub max_weight_share: Option<f64>,
    /// Episodes whose full-trajectory weight is 0.
    pub zero_weight_episodes: Option<u64>,
    /// The regression model of DR, WDR and MB on a continuous log.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// Distinct (s, a) pairs in the model.
    pub model_pairs: Option<usize>,
    /// Share of those pairs seen fewer than 2 times.
    pub rare_pair_share: Option<f64>,
    /// The exact v(π_e) from the log's `ripe.true_value`, when the generator wrote it.
    pub true_value: Option<f64>,
    /// Why each absent estimator did not run.
    pub unavailable: BTreeMap<String, String>,
    /// π_D, when the weights used RIS.
    pub behavior_fit: Option<BehaviorSummary>,
}

/// What was read.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InputSummary {
    /// The files, in order.
    pub files: Vec<String>,
    /// Where π_e(A_t|S_t) came from.
    pub eval_source: Option<String>,
    /// Where π_b(A_t|·) came from, when weights were computed.
    pub behavior_source: Option<String>,
    /// The `ripe.domain` metadata.
    pub domain: Option<String>,
    /// Every `ripe.*` metadata pair.
    pub metadata: BTreeMap<String, String>,
}

/// Runs the estimators of `options` over `log`.
///
/// # Errors
/// A usage error when an estimator needs π_e and there is neither a policy nor an `eval_prob`
/// column; any data error of the scan (see [`crate::io::scan()`]).
pub fn estimate(log: &LogSet, options: &EstimateOptions) -> Result<EstimateReport> {
    let prepared = Prepared::new(log, options)?;
    let visitor = Estimators {
        kinds: &prepared.run,
    };
    let (state, stats) = prepared.pass(log, options, &visitor)?;
    let weighted = prepared.weighted;
    let mut unavailable = prepared.unavailable.clone();
    let horizon = prepared.horizon_hint.unwrap_or(stats.longest);
    let horizon_source = match (options.horizon, log.metadata.horizon) {
        (Some(_), _) => "option",
        (None, Some(_)) => "metadata",
        (None, None) => "longest episode",
    };

    let mut estimates = BTreeMap::new();
    let mut std_errors = BTreeMap::new();
    for s in &state.states {
        let name = s.kind().name().to_string();
        match s.finish() {
            Some(e) if e.value.is_finite() => {
                estimates.insert(name.clone(), e.value);
                if let Some(se) = e.std_error {
                    std_errors.insert(name, se);
                }
            }
            Some(_) => {
                unavailable.insert(
                    name,
                    "not finite: an importance weight overflowed f64".into(),
                );
            }
            None => {
                unavailable.insert(name, "undefined: every importance weight is zero".into());
            }
        }
    }
    let spread = weighted.then_some(state.spread);
    let model = prepared.model.as_ref();
    let diagnostics = Diagnostics {
        episodes: stats.episodes,
        steps: stats.steps,
        horizon,
        horizon_source: horizon_source.into(),
        gamma: prepared.gamma,
        gamma_source: prepared.gamma_source.into(),
        episode_length: (stats.shortest, stats.longest),
        terminal_episodes: stats.terminal_episodes,
        std_errors,
        effective_sample_size: spread.and_then(|s| s.effective_sample_size()),
        max_weight: spread.map(|s| s.max_weight()),
        max_weight_share: spread.and_then(|s| s.max_share()),
        zero_weight_episodes: spread.map(|s| s.zeros()),
        model: prepared.regression.as_ref().map(|r| r.model.describe()),
        model_pairs: model.map(|(_, (seen, _))| *seen),
        rare_pair_share: model.map(|(_, (seen, rare))| {
            if *seen == 0 {
                0.0
            } else {
                *rare as f64 / *seen as f64
            }
        }),
        true_value: log.metadata.true_value,
        unavailable,
        behavior_fit: prepared
            .behavior_model
            .as_ref()
            .map(FittedBehavior::summary),
    };
    let eval_source = match prepared.source() {
        Some(EvalSource::Policy(_)) => Some("policy file".to_string()),
        Some(EvalSource::Model(p)) => Some(format!("policy file ({})", p.to_spec().kind())),
        Some(EvalSource::Column) => Some(format!("{} column", log.map.label(Column::EvalProb))),
        None => None,
    };
    let input = InputSummary {
        files: log
            .files
            .iter()
            .map(|f| f.path.display().to_string())
            .collect(),
        eval_source,
        behavior_source: weighted.then(|| options.behavior.describe(log)),
        domain: log.metadata.domain.clone(),
        metadata: log.metadata.all.iter().cloned().collect(),
    };
    Ok(EstimateReport {
        estimates,
        diagnostics,
        input,
    })
}

/// What pass 2 of [`estimate`] does with every batch of complete episodes, their weights and
/// model terms: run the estimators, or collect per-episode statistics (the bootstrap of
/// [`crate::bound`]).
pub trait BatchVisitor: Sync {
    /// The running state.
    type State: Send;
    /// A fresh, empty state.
    fn init(&self) -> Self::State;
    /// Folds `batch` into `state`.
    fn visit(&self, state: &mut Self::State, batch: &Batch<'_>);
    /// Folds `other`, the state of rows that come after `into`'s, into `into`.
    fn merge(&self, into: &mut Self::State, other: Self::State);
}

/// Pass 2 of [`estimate`] with any [`BatchVisitor`].
#[derive(Debug)]
pub struct WeightedScan<S> {
    /// The visitor's state after every episode, merged in file order.
    pub state: S,
    /// What the scan counted.
    pub stats: ScanStats,
    /// γ used.
    pub gamma: f64,
}

/// Runs passes 0 and 1 of [`estimate`] (π_D for RIS, the tabular model) and then `visitor`
/// over every batch, with the weights and model terms `options.estimators` need.
///
/// # Errors
/// As [`estimate`], and a usage error saying why when an estimator of `options` cannot run
/// (DR, WDR and MB need a tabular model), where [`estimate`] reports it as unavailable.
pub fn scan_weighted<V: BatchVisitor>(
    log: &LogSet,
    options: &EstimateOptions,
    visitor: &V,
) -> Result<WeightedScan<V::State>> {
    let prepared = Prepared::new(log, options)?;
    if let Some((name, why)) = prepared.unavailable.first_key_value() {
        return Err(Error::usage(format!("{name} {why}")));
    }
    let (state, stats) = prepared.pass(log, options, visitor)?;
    Ok(WeightedScan {
        state,
        stats,
        gamma: prepared.gamma,
    })
}

/// Everything passes 0 and 1 of [`estimate`] find before the estimators run.
struct Prepared<'a> {
    run: Vec<EstimatorKind>,
    unavailable: BTreeMap<String, String>,
    weighted: bool,
    /// π_e as a table, for the weights and the tabular model.
    table: Option<&'a TabularPolicy>,
    /// π_e as any other policy file, for the weights when there is no table.
    eval_model: Option<Arc<dyn Policy>>,
    /// Whether every file has `eval_prob`.
    eval_column: bool,
    gamma: f64,
    gamma_source: &'static str,
    horizon_hint: Option<usize>,
    behavior_model: Option<FittedBehavior>,
    given_policy: Option<PolicyBehavior>,
    model: Option<(ModelValues, (usize, usize))>,
    regression: Option<PreparedRegression>,
    earlier_stats: Vec<ScanStats>,
}

/// A regression model fitted in pass 1, with π_e and L.
struct PreparedRegression {
    model: RegressionModel,
    policy: Arc<dyn Policy>,
    horizon: usize,
}

impl<'a> Prepared<'a> {
    /// Checks `options` against `log` and runs pass 0 (π_D) and pass 1 (the model).
    fn new(log: &LogSet, options: &'a EstimateOptions) -> Result<Self> {
        let kinds = &options.estimators;
        let weighted = kinds.iter().any(|k| k.needs_weights());
        // A policy file wins over the column: π_e is what the user names.
        let table = options.eval_policy.as_ref();
        let eval_model = match (table, &options.model.eval_policy) {
            (None, Some(_)) if weighted => Some(options.model.policy()?),
            _ => None,
        };
        let eval_column = log.all_have(Column::EvalProb);
        if weighted && table.is_none() && eval_model.is_none() && !eval_column {
            return Err(Error::usage(
                "no evaluation policy: pass --eval-policy FILE or add an eval_prob column to the log (only on_policy_mc runs without one)",
            ));
        }
        let required = options.needs();
        for file in &log.files {
            LogSchema::resolve(&file.arrow_schema, &log.map, required, &file.path)?;
        }
        let mut unavailable = BTreeMap::new();
        let basis = options.model.basis(log);
        let model_reason = match basis {
            Some(_) => regression_unavailable(log, &options.model),
            None => model_unavailable(log, options),
        };
        let mut run: Vec<EstimatorKind> = Vec::new();
        for &k in kinds {
            match (&model_reason, k.needs_model()) {
                (Some(reason), true) => {
                    unavailable.insert(k.name().to_string(), reason.clone());
                }
                _ => run.push(k),
            }
        }
        let (gamma, gamma_source) = match (options.gamma, log.metadata.gamma) {
            (Some(g), _) => (g, "option"),
            (None, Some(g)) => (g, "metadata"),
            (None, None) => (1.0, "default"),
        };
        if !(0.0..=1.0).contains(&gamma) {
            return Err(Error::usage(format!("--gamma {gamma} is not in [0, 1]")));
        }
        let horizon_hint = options.horizon.or(log.metadata.horizon);
        let use_model = run.iter().any(|k| k.needs_model());
        let mut earlier_stats = Vec::new();

        // Pass 0: π_D for RIS, or π_b from a policy file.
        let behavior_model: Option<FittedBehavior> = match (&options.behavior, weighted) {
            (Behavior::Ris { window, class }, true) => {
                let fit_options = FitOptions {
                    window: *window,
                    class: *class,
                    horizon: horizon_hint,
                    batch_size: options.batch_size,
                    training: options.training,
                    ..FitOptions::default()
                };
                let (fitted, stats) = fit(log, &fit_options)?;
                earlier_stats.push(stats);
                Some(fitted)
            }
            _ => None,
        };
        let given_policy = match (&options.behavior, weighted) {
            (Behavior::Policy(spec), true) => {
                Some(PolicyBehavior::new(spec.to_policy().map_err(|m| {
                    Error::usage(format!("invalid behavior policy: {m}"))
                })?))
            }
            _ => None,
        };

        // Pass 1: the tabular model.
        let mut model: Option<(ModelValues, (usize, usize))> = None;
        let mut regression = None;
        if let (true, Some(basis)) = (use_model, basis) {
            let (fitted, stats) = fit_regression(log, basis, options.batch_size, horizon_hint)?;
            regression = Some(PreparedRegression {
                model: fitted,
                policy: options.model.policy()?,
                horizon: horizon_hint.unwrap_or(stats.longest),
            });
            earlier_stats.push(stats);
        } else if use_model {
            let policy = options
                .eval_policy
                .as_ref()
                .ok_or_else(|| Error::Internal("model without a policy".into()))?;
            let needs = Needs {
                state: true,
                action: true,
                terminal: true,
                ..Needs::default()
            };
            let scan_options = ScanOptions {
                needs,
                batch_size: options.batch_size,
                horizon: horizon_hint,
            };
            let pass = ModelPass {
                log,
                policy,
                horizon: horizon_hint,
                has_terminal: log.all_have(Column::Terminal),
            };
            let (counts, stats) = scan(log, &scan_options, &pass)?;
            let horizon = horizon_hint.unwrap_or(stats.longest);
            model = Some((counts.solve(policy, gamma, horizon), counts.pair_coverage()));
            earlier_stats.push(stats);
        }
        Ok(Prepared {
            run,
            unavailable,
            weighted,
            table,
            eval_model,
            eval_column,
            gamma,
            gamma_source,
            horizon_hint,
            behavior_model,
            given_policy,
            model,
            regression,
            earlier_stats,
        })
    }

    /// Where π_e(A_t|S_t) comes from: the table, else another policy file, else the column.
    fn source(&self) -> Option<EvalSource<'_>> {
        match (self.table, &self.eval_model) {
            (Some(t), _) => Some(EvalSource::Policy(t)),
            (None, Some(p)) => Some(EvalSource::Model(p.as_ref())),
            (None, None) => self.eval_column.then_some(EvalSource::Column),
        }
    }

    /// Pass 2: weights and model terms for every batch, handed to `visitor`.
    fn pass<V: BatchVisitor>(
        &self,
        log: &LogSet,
        options: &EstimateOptions,
        visitor: &V,
    ) -> Result<(V::State, ScanStats)> {
        let weighted = self.weighted;
        let behavior = match (&self.behavior_model, &self.given_policy) {
            (Some(f), _) => BehaviorSource::Model(f.model()),
            (None, Some(p)) => BehaviorSource::Model(p),
            (None, None) => BehaviorSource::Column,
        };
        let modelled = matches!(behavior, BehaviorSource::Model(_));
        let use_model = self.model.is_some() || self.regression.is_some();
        let source = self.source();
        let uses_policy = weighted && !matches!(source, Some(EvalSource::Column) | None);
        let needs = Needs {
            state: uses_policy || use_model || modelled,
            action: uses_policy || use_model || modelled,
            behavior_prob: weighted && !modelled,
            eval_prob: weighted && matches!(source, Some(EvalSource::Column)),
            terminal: true,
        };
        let scan_options = ScanOptions {
            needs,
            batch_size: options.batch_size,
            horizon: self.horizon_hint,
        };
        let pass = EstimatePass {
            log,
            visitor,
            source: if weighted { source } else { None },
            behavior,
            values: self.model.as_ref().map(|(m, _)| m),
            simulator: self
                .regression
                .as_ref()
                .map(|r| Simulator::new(&r.model, r.policy.as_ref(), self.gamma, r.horizon)),
            model_options: &options.model,
            deltas: self
                .run
                .iter()
                .any(|k| matches!(k, EstimatorKind::Dr | EstimatorKind::Wdr)),
            gamma: self.gamma,
        };
        let (state, stats) = scan(log, &scan_options, &pass)?;
        if self.earlier_stats.iter().any(|earlier| *earlier != stats) {
            return Err(Error::Internal("the passes saw different data".into()));
        }
        Ok((state, stats))
    }
}

/// Why DR/WDR/MB cannot run on `log` with the tabular model, or `None` when they can.
fn model_unavailable(log: &LogSet, options: &EstimateOptions) -> Option<String> {
    if options.eval_policy.is_none() {
        return Some(match &options.model.eval_policy {
            Some(spec) => format!(
                "needs a tabular --eval-policy on a log of integer states (this one is a {} policy): the tabular model's values need π_e(a|s) for every state and action",
                spec.kind()
            ),
            None => "needs --eval-policy: the tabular model's values need π_e(a|s) for every action, not only the logged one".into(),
        });
    }
    let schema = log.schema();
    if !log.all_have(Column::State) || !log.all_have(Column::Action) {
        return Some("needs state and action columns".into());
    }
    if schema.state_kind != Some(ValueKind::Discrete)
        || schema.action_kind != Some(ValueKind::Discrete)
    {
        return Some("needs discrete (integer) states and actions for the tabular model".into());
    }
    None
}

/// Why DR/WDR/MB cannot run on `log` with a regression model, or `None` when they can.
fn regression_unavailable(log: &LogSet, options: &ModelOptions) -> Option<String> {
    if options.eval_policy.is_none() {
        return Some(
            "needs --eval-policy: π_e acts in the regression model (any policy kind)".into(),
        );
    }
    if !log.all_have(Column::State) || !log.all_have(Column::Action) {
        return Some("needs state and action columns".into());
    }
    let schema = log.schema();
    if !matches!(schema.state_kind, Some(ValueKind::Vector { .. }))
        || !matches!(schema.action_kind, Some(ValueKind::Vector { .. }))
    {
        return Some("needs real (vector) states and actions for a regression model".into());
    }
    None
}

/// Pass 1: counts for the tabular model.
struct ModelPass<'a> {
    log: &'a LogSet,
    policy: &'a TabularPolicy,
    horizon: Option<usize>,
    has_terminal: bool,
}

impl Visitor for ModelPass<'_> {
    type State = TabularCounts;

    fn init(&self) -> TabularCounts {
        TabularCounts::new(self.policy.num_states(), self.policy.num_actions())
    }

    fn visit(&self, counts: &mut TabularCounts, episodes: &Episodes<'_>) -> Result<()> {
        let (states, actions) = discrete_pairs(episodes, self.log)?;
        check_pairs(episodes, self.log, self.policy, states, actions)?;
        let rewards = episodes.steps.reward;
        for (i, r) in episodes.ranges().enumerate() {
            let last = LastStep::of(
                self.has_terminal,
                episodes.ends_terminal(i),
                r.len(),
                self.horizon,
            );
            counts.add_episode(&states[r.clone()], &actions[r.clone()], &rewards[r], last);
        }
        Ok(())
    }

    fn merge(&self, into: &mut TabularCounts, other: TabularCounts) {
        into.merge(&other);
    }
}

/// Pass 2: weights and model terms for every batch, handed to a [`BatchVisitor`].
struct EstimatePass<'a, V> {
    log: &'a LogSet,
    visitor: &'a V,
    source: Option<EvalSource<'a>>,
    behavior: BehaviorSource<'a>,
    values: Option<&'a ModelValues>,
    simulator: Option<Simulator<'a>>,
    model_options: &'a ModelOptions,
    /// Whether DR or WDR run (else the regression model's δ are not needed).
    deltas: bool,
    gamma: f64,
}

impl<V: BatchVisitor> Visitor for EstimatePass<'_, V> {
    type State = V::State;

    fn init(&self) -> V::State {
        self.visitor.init()
    }

    fn visit(&self, state: &mut V::State, episodes: &Episodes<'_>) -> Result<()> {
        let weights = match self.source {
            Some(source) => Some(StepWeights::compute(
                episodes,
                source,
                self.behavior,
                self.log,
            )?),
            None => None,
        };
        let model = match (self.values, &self.simulator) {
            (Some(values), _) => {
                let (states, actions) = discrete_pairs(episodes, self.log)?;
                Some(ModelTerms::compute(
                    episodes, states, actions, values, self.gamma,
                ))
            }
            (None, Some(sim)) => {
                let (_, states, _, actions) = vector_pairs(episodes)?;
                let o = self.model_options;
                Some(sim.terms(
                    episodes,
                    states,
                    actions,
                    o.value_samples,
                    o.seed,
                    self.deltas,
                ))
            }
            (None, None) => None,
        };
        let batch = Batch {
            episodes,
            weights: weights.as_ref(),
            model: model.as_ref(),
            gamma: self.gamma,
        };
        self.visitor.visit(state, &batch);
        Ok(())
    }

    fn merge(&self, into: &mut V::State, other: V::State) {
        self.visitor.merge(into, other);
    }
}

/// The estimators of `ripe estimate`, as pass 2's visitor.
struct Estimators<'a> {
    kinds: &'a [EstimatorKind],
}

/// The running states of [`Estimators`].
struct EstimateState {
    states: Vec<EstimatorState>,
    spread: WeightSpread,
}

impl BatchVisitor for Estimators<'_> {
    type State = EstimateState;

    fn init(&self) -> EstimateState {
        EstimateState {
            states: self.kinds.iter().map(|&k| EstimatorState::new(k)).collect(),
            spread: WeightSpread::default(),
        }
    }

    fn visit(&self, state: &mut EstimateState, batch: &Batch<'_>) {
        if let Some(w) = batch.weights {
            for r in batch.episodes.ranges() {
                state.spread.add(w.log_rho_at(r.end - 1));
            }
        }
        for s in &mut state.states {
            s.update(batch);
        }
    }

    fn merge(&self, into: &mut EstimateState, other: EstimateState) {
        for (a, b) in into.states.iter_mut().zip(&other.states) {
            // Both sides come from `init`, so kinds always match.
            let _ = a.merge(b);
        }
        into.spread.merge(&other.spread);
    }
}
