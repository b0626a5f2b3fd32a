//! Which model DR, WDR and MB use, and the streaming pass that fits a regression model from a
//! log (pass 1 of `ripe estimate` on a continuous log).

use std::str::FromStr;
use std::sync::Arc;

use super::regression::{Basis, RegressionModel, RegressionSums, RewardKind, Shape};
use crate::error::{Error, Result};
use crate::io::{
    Episodes, LogSet, Needs, ScanOptions, ScanStats, ValueKind, ValuesRef, Visitor, scan,
};
use crate::policies::Policy;
use crate::policy::PolicySpec;

/// The model class of DR, WDR and MB.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ModelClass {
    /// Tabular for integer states and actions, `lr` for vectors.
    #[default]
    Auto,
    /// Counts (Section 2.2.3.2).
    Tabular,
    /// A regression model ([`super::regression`]).
    Regression(Basis),
}

impl FromStr for ModelClass {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(ModelClass::Auto),
            "tabular" => Ok(ModelClass::Tabular),
            other => other.parse().map(ModelClass::Regression).map_err(|_| {
                Error::usage(format!(
                    "unknown --model {s:?}: expected auto, tabular, lr or pr"
                ))
            }),
        }
    }
}

/// The model of DR, WDR and MB.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelOptions {
    /// Its class.
    pub class: ModelClass,
    /// π_e as a policy file of any kind, to act in a regression model (continuous logs).
    pub eval_policy: Option<PolicySpec>,
    /// K, model episodes per q̂(s, a, t) and v̂(s, t).
    pub value_samples: usize,
    /// R, model episodes per v̂(π_e, M̂) of MB-BOOTSTRAP.
    pub rollouts: usize,
    /// Seed of the model episodes.
    pub seed: u64,
}

impl Default for ModelOptions {
    /// Auto, K = 16, R = 256, seed 0.
    fn default() -> Self {
        ModelOptions {
            class: ModelClass::Auto,
            eval_policy: None,
            value_samples: 16,
            rollouts: 256,
            seed: 0,
        }
    }
}

impl ModelOptions {
    /// The regression basis DR, WDR and MB use on `log`, `None` for a tabular model.
    pub fn basis(&self, log: &LogSet) -> Option<Basis> {
        let schema = log.schema();
        let vectors = matches!(schema.state_kind, Some(ValueKind::Vector { .. }))
            && matches!(schema.action_kind, Some(ValueKind::Vector { .. }));
        match self.class {
            ModelClass::Regression(b) => Some(b),
            ModelClass::Auto if vectors => Some(Basis::Linear),
            _ => None,
        }
    }

    /// π_e as a policy to sample from.
    ///
    /// # Errors
    /// A usage error without a policy file or with an invalid one.
    pub fn policy(&self) -> Result<Arc<dyn Policy>> {
        let spec = self.eval_policy.as_ref().ok_or_else(|| {
            Error::usage("a regression model needs --eval-policy FILE: π_e acts in the model")
        })?;
        spec.to_policy()
            .map(Arc::from)
            .map_err(|m| Error::usage(format!("invalid evaluation policy: {m}")))
    }
}

/// The vector states and actions of `episodes`: (ds, states, da, actions).
///
/// # Errors
/// A usage error when either column holds integer ids.
pub fn vector_pairs<'a>(episodes: &Episodes<'a>) -> Result<(usize, &'a [f64], usize, &'a [f64])> {
    match (episodes.steps.state, episodes.steps.action) {
        (
            Some(ValuesRef::Vector { dim: ds, data: s }),
            Some(ValuesRef::Vector { dim: da, data: a }),
        ) => Ok((ds, s, da, a)),
        (Some(_), Some(_)) => Err(Error::usage(
            "a regression model needs real (vector) states and actions",
        )),
        _ => Err(Error::Internal("state and action were not decoded".into())),
    }
}

/// Pass 1 on a continuous log: the sums of a regression fit.
struct RegressionPass {
    basis: Basis,
}

impl Visitor for RegressionPass {
    type State = Option<RegressionSums>;

    fn init(&self) -> Option<RegressionSums> {
        None
    }

    fn visit(&self, sums: &mut Option<RegressionSums>, episodes: &Episodes<'_>) -> Result<()> {
        let (ds, states, da, actions) = vector_pairs(episodes)?;
        let shape = Shape {
            basis: self.basis,
            ds,
            da,
        };
        let sums = sums.get_or_insert_with(|| RegressionSums::new(shape));
        if sums.shape() != shape {
            return Err(Error::usage(
                "state or action vectors change length within the log",
            ));
        }
        let rewards = episodes.steps.reward;
        for r in episodes.ranges() {
            sums.add_episode(
                &states[r.start * ds..r.end * ds],
                &actions[r.start * da..r.end * da],
                &rewards[r],
                1.0,
            );
        }
        Ok(())
    }

    fn merge(&self, into: &mut Option<RegressionSums>, other: Option<RegressionSums>) {
        match (into.as_mut(), other) {
            (Some(a), Some(b)) => a.merge(&b),
            (None, Some(b)) => *into = Some(b),
            _ => {}
        }
    }
}

/// Fits the regression model with basis `basis` to `log` in one streaming pass; the reward is
/// the known one of the log's `ripe.domain` where there is one ([`RewardKind::for_domain`]).
///
/// # Errors
/// A usage error for a log without vector states and actions or without a transition; any
/// data error of the scan.
pub fn fit_regression(
    log: &LogSet,
    basis: Basis,
    batch_size: usize,
    horizon: Option<usize>,
) -> Result<(RegressionModel, ScanStats)> {
    let scan_options = ScanOptions {
        needs: Needs {
            state: true,
            action: true,
            terminal: true,
            ..Needs::default()
        },
        batch_size,
        horizon,
    };
    let (sums, stats) = scan(log, &scan_options, &RegressionPass { basis })?;
    let sums = sums.ok_or_else(|| Error::usage("the log has no episodes"))?;
    let shape = sums.shape();
    let reward = RewardKind::for_domain(log.metadata.domain.as_deref(), shape.ds, shape.da);
    Ok((sums.fit(reward)?, stats))
}
