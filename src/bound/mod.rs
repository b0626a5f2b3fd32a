//! High-confidence bounds on v(π_e) (Chapter 8): a number v_δ with v_δ ≤ v(π_e) with
//! probability at least 1 − δ, from bootstrap resamples of the logged episodes or from
//! concentration inequalities on per-episode terms.
//!
//! - `bootstrap:EST`: the percentile bootstrap of Algorithm 6 with estimator EST (is, wis,
//!   pdis, pdwis, dr, wdr, mb); with `dr`/`wdr` it is Algorithm 8's WDR-BOOTSTRAP (one model
//!   from all the data, the estimator on every resample; also `wdr-bootstrap`), with `mb`
//!   Algorithm 7's MB-BOOTSTRAP (a model rebuilt from every resample and solved by dynamic
//!   programming; also `mb-bootstrap`).
//! - `bca:EST`: the bias-corrected and accelerated bootstrap (footnote 30).
//! - `student-t:EST`, `hoeffding:EST`, `bernstein:EST` for the mean estimators (is, pdis, dr):
//!   bounds on the mean of their per-episode terms ([`concentration`]).
//!
//! The per-episode statistics are computed once, in one streaming pass of the `ripe estimate`
//! pipeline ([`crate::estimate::scan_weighted`], so OIS, a behavior policy file and RIS weights
//! all work), and every resample is evaluated from them ([`sample`], [`resample`]); PDWIS and
//! WDR, whose per-step normalisers are recomputed on every resample, take blocks of resamples
//! as one matrix product ([`matrix`]). All bootstrap methods of one call share the same b
//! resamples.
//!
//! # Example
//! ```no_run
//! use ripe::bound::{BoundOptions, bound};
//! use ripe::io::{ColumnMap, LogSet, Needs};
//!
//! let log = LogSet::open(&["sample_data/gridworld.parquet"], ColumnMap::new(), Needs::all())?;
//! let options = BoundOptions::new(vec!["bootstrap:pdis".parse()?]);
//! let report = bound(&log, &options)?;
//! println!("{}", report.bounds[0].bound);
//! # Ok::<(), ripe::Error>(())
//! ```

pub mod bca;
pub mod concentration;
pub mod dist;
pub mod matrix;
pub mod method;
pub mod percentile;
pub mod regression;
pub mod resample;
pub mod sample;
pub mod stream;

use serde::Serialize;

pub use concentration::{Interval, Range};
pub use method::{Family, Method};

use crate::error::{Error, Result};
use crate::estimate::{EstimateOptions, scan_weighted};
use crate::estimators::EstimatorKind;
use crate::io::Column;
use crate::io::LogSet;
use crate::progress::Progress;
use sample::{Collect, EpisodeSample, ModelSetup, Statistic};

/// What to bound and how.
#[derive(Debug, Clone)]
pub struct BoundOptions {
    /// The methods, each reported in order.
    pub methods: Vec<Method>,
    /// δ: the bound holds with probability at least 1 − δ.
    pub delta: f64,
    /// b, the bootstrap resamples.
    pub resamples: usize,
    /// The seed of the resamples.
    pub seed: u64,
    /// Report [lower, upper] at level 1 − δ instead of a lower bound.
    pub two_sided: bool,
    /// The range of the per-episode terms, for Hoeffding and Bernstein.
    pub range: Option<Range>,
    /// π_e, π_b, γ, L as for `ripe estimate` (its `estimators` are set from `methods`).
    pub estimate: EstimateOptions,
    /// Draw a progress bar of the resamples on stderr (when it is a terminal).
    pub progress: bool,
}

impl BoundOptions {
    /// `methods` at δ = 0.05 with b = 2000 resamples (Section 8.3), seed 0, OIS weights.
    pub fn new(methods: Vec<Method>) -> Self {
        let estimators = estimators(&methods);
        BoundOptions {
            methods,
            delta: 0.05,
            resamples: 2000,
            seed: 0,
            two_sided: false,
            range: None,
            estimate: EstimateOptions {
                estimators,
                ..EstimateOptions::default()
            },
            progress: false,
        }
    }

    /// The options of the estimate pass: `estimate` with the estimators the methods need.
    pub fn estimate_options(&self) -> EstimateOptions {
        EstimateOptions {
            estimators: estimators(&self.methods),
            ..self.estimate.clone()
        }
    }

    fn check(&self) -> Result<()> {
        if self.methods.is_empty() {
            return Err(Error::usage("no bound method given"));
        }
        if !(self.delta > 0.0 && self.delta < 1.0) {
            return Err(Error::usage(format!(
                "--delta {} is not in (0, 1)",
                self.delta
            )));
        }
        let bootstraps = self.methods.iter().any(|m| m.family.resamples());
        if bootstraps && self.resamples == 0 {
            return Err(Error::usage("--resamples must be at least 1"));
        }
        if self.range.is_none()
            && let Some(m) = self.methods.iter().find(|m| m.family.needs_range())
        {
            return Err(Error::usage(format!(
                "{m} needs the range of the per-episode terms: pass --range A,B"
            )));
        }
        Ok(())
    }
}

/// The estimators `methods` need, sorted, once each.
fn estimators(methods: &[Method]) -> Vec<EstimatorKind> {
    let mut kinds: Vec<EstimatorKind> = methods.iter().map(|m| m.estimator).collect();
    kinds.sort();
    kinds.dedup();
    kinds
}

/// The bootstrap distribution of one estimator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Distribution {
    /// Mean of the defined resample estimates.
    pub mean: f64,
    /// Their standard deviation (n − 1).
    pub std: f64,
    /// The smallest.
    pub min: f64,
    /// The largest.
    pub max: f64,
    /// Resamples whose estimate is undefined (every weight zero), left out.
    pub undefined: usize,
}

/// One method's bound.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundResult {
    /// The method, as on the command line (`bootstrap:pdis`).
    pub method: String,
    /// δ.
    pub delta: f64,
    /// b, for the bootstrap methods.
    pub resamples: Option<usize>,
    /// The estimator's estimate on the whole log.
    pub estimate: f64,
    /// The lower bound: v(π_e) ≥ bound with probability ≥ 1 − δ (the method's claim).
    pub bound: f64,
    /// The lower end of the two-sided interval (equal to `bound`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower: Option<f64>,
    /// The upper end of the two-sided interval.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub upper: Option<f64>,
    /// The bootstrap distribution, for the bootstrap methods.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distribution: Option<Distribution>,
    /// BCa's bias correction z₀ and acceleration a.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bca: Option<bca::Adjustment>,
}

/// The result of `ripe bound`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundReport {
    /// One bound per method, in the order asked.
    pub bounds: Vec<BoundResult>,
    /// Episodes m.
    pub episodes: u64,
    /// Steps.
    pub steps: u64,
    /// γ used.
    pub gamma: f64,
}

/// Bounds v(π_e) from `log` by every method of `options`.
///
/// # Errors
/// A usage error for invalid options, a method whose estimator cannot run on this log
/// (e.g. DR without discrete states), an estimate that is undefined or not finite, or a
/// per-episode term outside `--range`; any data error of the scan.
pub fn bound(log: &LogSet, options: &BoundOptions) -> Result<BoundReport> {
    options.check()?;
    let kinds = estimators(&options.methods);
    let estimate = options.estimate_options();
    let model = match (&estimate.eval_policy, kinds.contains(&EstimatorKind::Mb)) {
        (Some(policy), true) => Some(ModelSetup {
            policy: policy.clone(),
            horizon: estimate.horizon.or(log.metadata.horizon),
            has_terminal: log.all_have(Column::Terminal),
        }),
        _ => None,
    };
    let regression = match (
        estimate.model.basis(log),
        kinds.contains(&EstimatorKind::Mb),
    ) {
        (Some(basis), true) => match &estimate.model.eval_policy {
            Some(spec) => Some(regression::RegressionSetup {
                basis,
                spec: spec.clone(),
                policy: estimate.model.policy()?,
                horizon: estimate.horizon.or(log.metadata.horizon),
                rollouts: estimate.model.rollouts,
                seed: estimate.model.seed,
                domain: log.metadata.domain.clone(),
            }),
            // scan_weighted reports why MB cannot run.
            None => None,
        },
        _ => None,
    };
    let model = if regression.is_some() { None } else { model };
    let scan = scan_weighted(
        log,
        &estimate,
        &Collect {
            kinds: &kinds,
            model,
            regression,
        },
    )?;
    let sample = scan.state.finish();
    let bounds = bounds_of(&sample, options)?;
    Ok(BoundReport {
        bounds,
        episodes: scan.stats.episodes,
        steps: scan.stats.steps,
        gamma: scan.gamma,
    })
}

/// Every method's bound from the per-episode statistics `sample`.
///
/// # Errors
/// As [`bound`].
pub fn bounds_of(sample: &EpisodeSample, options: &BoundOptions) -> Result<Vec<BoundResult>> {
    options.check()?;
    let m = u32::try_from(sample.len())
        .map_err(|_| Error::usage("more than 2³² − 1 episodes: too many to resample"))?;
    if m == 0 {
        return Err(Error::usage("the log has no episodes"));
    }
    let stat = |k: EstimatorKind| {
        sample
            .get(k)
            .ok_or_else(|| Error::Internal(format!("no statistics for {k}")))
    };
    // The bootstrap estimators, each resampled once on the shared resamples.
    let mut boot_kinds: Vec<EstimatorKind> = options
        .methods
        .iter()
        .filter(|m| m.family.resamples())
        .map(|m| m.estimator)
        .collect();
    boot_kinds.sort();
    boot_kinds.dedup();
    let boot_stats: Vec<&Statistic> = boot_kinds.iter().map(|&k| stat(k)).collect::<Result<_>>()?;
    let bar = (options.progress && !boot_stats.is_empty())
        .then(|| Progress::new("resamples", options.resamples));
    let replicates = resample::replicates(
        &boot_stats,
        m,
        options.seed,
        options.resamples,
        bar.as_ref(),
    )?;
    if let Some(bar) = &bar {
        bar.finish();
    }
    let all: Vec<u32> = (0..m).collect();

    let mut out = Vec::with_capacity(options.methods.len());
    for method in &options.methods {
        let s = stat(method.estimator)?;
        let estimate = s
            .evaluate(&all)
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                Error::usage(format!(
                    "{method}: the estimate is undefined or not finite (every weight zero, or one overflowed)"
                ))
            })?;
        let (interval, distribution, bca) = if method.family.resamples() {
            let i = boot_kinds
                .iter()
                .position(|&k| k == method.estimator)
                .ok_or_else(|| Error::Internal("a bootstrap estimator was not resampled".into()))?;
            let mut sorted: Vec<f64> = replicates[i].iter().flatten().copied().collect();
            let undefined = options.resamples - sorted.len();
            if sorted.iter().any(|v| !v.is_finite()) {
                return Err(Error::usage(format!(
                    "{method}: a resample's estimate is not finite (an importance weight overflowed)"
                )));
            }
            if sorted.is_empty() {
                return Err(Error::usage(format!(
                    "{method}: every resample's estimate is undefined (all weights zero)"
                )));
            }
            sorted.sort_by(f64::total_cmp);
            let dist = summarize(&sorted, undefined);
            match method.family {
                Family::Bca => {
                    let adj = bca::Adjustment::new(&sorted, estimate, &s.leave_one_out())
                        .map_err(|e| Error::usage(format!("{method}: {e}")))?;
                    let interval = adj.interval(&sorted, options.delta, options.two_sided);
                    (interval, Some(dist), Some(adj))
                }
                _ => (
                    percentile::percentile(&sorted, options.delta, options.two_sided),
                    Some(dist),
                    None,
                ),
            }
        } else {
            let terms = s
                .terms()
                .ok_or_else(|| Error::Internal("a concentration bound on a ratio".into()))?;
            let (d, two) = (options.delta, options.two_sided);
            let range = options
                .range
                .ok_or_else(|| Error::Internal("no range".into()));
            let interval = match method.family {
                Family::StudentT => concentration::student_t(terms, d, two)?,
                Family::Hoeffding => concentration::hoeffding(terms, range?, d, two)?,
                _ => concentration::bernstein(terms, range?, d, two)?,
            };
            (interval, None, None)
        };
        out.push(BoundResult {
            method: method.to_string(),
            delta: options.delta,
            resamples: method.family.resamples().then_some(options.resamples),
            estimate,
            bound: interval.lower,
            lower: interval.upper.map(|_| interval.lower),
            upper: interval.upper,
            distribution,
            bca,
        });
    }
    Ok(out)
}

/// Mean, standard deviation and extremes of the ascending `sorted`.
fn summarize(sorted: &[f64], undefined: usize) -> Distribution {
    let n = sorted.len() as f64;
    let mean = sorted.iter().sum::<f64>() / n;
    let var = if sorted.len() > 1 {
        sorted.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    Distribution {
        mean,
        std: var.sqrt(),
        min: sorted[0],
        max: sorted[sorted.len() - 1],
        undefined,
    }
}
