//! An experiment's plan run inside a domain: the domain's default policies, the truth of
//! each setting's π_e (exact by dynamic programming for tabular domains, Monte Carlo
//! otherwise), then [`run_setting`] for each setting.

use std::collections::BTreeMap;

use crate::domains::catalog::{Domain, DomainOptions, DomainTask, PolicyPair, truth, with_domain};
use crate::domains::env::{Environment, TabularMdp};
use crate::error::{Error, Result};
use crate::estimators::EstimatorKind;
use crate::ris::BehaviorClass;

use super::SettingEstimates;
use super::table::Row;
use super::trials::{Scale, Setting, Weights, run_setting};

/// One setting of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct SettingPlan {
    /// `off-policy` or `on-policy`.
    pub name: &'static str,
    /// π_e := π_b (Figs. 5.4c/d) instead of the domain's π_e.
    pub on_policy: bool,
    /// Each weighting with its estimators.
    pub methods: Vec<(Weights, Vec<EstimatorKind>)>,
}

/// What every setting of an experiment shares.
pub struct Plan<'a> {
    /// The domain.
    pub domain: Domain,
    /// The settings, in order.
    pub settings: Vec<SettingPlan>,
    /// π_D's class.
    pub class: BehaviorClass,
    /// Laplace smoothing of the independent / extra-data fits.
    pub smoothing: Option<f64>,
    /// The scale.
    pub scale: &'a Scale,
    /// Monte Carlo rollouts for a truth that is not exact.
    pub truth_episodes: u64,
    /// Called after each size.
    pub progress: &'a mut dyn FnMut(&str),
}

/// What a plan produced.
pub struct PlanOutput {
    /// One row per (setting, estimator, weights, m).
    pub rows: Vec<Row>,
    /// The raw estimates per setting.
    pub settings: BTreeMap<&'static str, SettingEstimates>,
    /// The truth and policies, for `summary.md`.
    pub notes: Vec<String>,
}

impl DomainTask for Plan<'_> {
    type Output = PlanOutput;

    fn run<E: Environment>(
        self,
        env: &E,
        mdp: Option<&dyn TabularMdp>,
        defaults: &dyn Fn() -> Result<PolicyPair>,
    ) -> Result<PlanOutput> {
        let pair = defaults()?;
        let mut out = PlanOutput {
            rows: Vec::new(),
            settings: BTreeMap::new(),
            notes: vec![
                format!("domain `{}` ({})", self.domain.name(), self.domain.source()),
                format!("policies: {}", pair.recipe),
            ],
        };
        for (salt, plan) in self.settings.iter().enumerate() {
            let eval = if plan.on_policy {
                pair.behavior.as_ref()
            } else {
                pair.eval.as_ref()
            };
            let t = truth(env, mdp, eval, self.truth_episodes, 0x5EED ^ salt as u64)?;
            out.notes.push(match t.std_error {
                Some(se) => format!(
                    "{}: v(π_e) = {:?} ({}, standard error {se:.3e}: every MSE includes the truth's own squared error, about {:.1e})",
                    plan.name,
                    t.value,
                    t.method,
                    se * se
                ),
                None => format!("{}: v(π_e) = {:?} ({})", plan.name, t.value, t.method),
            });
            let eval_table = match mdp {
                Some(_) => Some(eval.to_spec().to_table().map_err(Error::Internal)?),
                None => None,
            };
            let setting = Setting {
                name: plan.name,
                behavior: pair.behavior.as_ref(),
                eval,
                truth: t.value,
                eval_table,
                methods: plan.methods.clone(),
                class: self.class,
                smoothing: self.smoothing,
                mdp,
            };
            let (rows, estimates) =
                run_setting(env, &setting, salt as u64, self.scale, &mut *self.progress)?;
            out.rows.extend(rows);
            out.settings.insert(
                plan.name,
                SettingEstimates {
                    series: setting.series(),
                    estimates,
                    truth: t.value,
                },
            );
        }
        Ok(out)
    }
}

impl Plan<'_> {
    /// Runs the plan in its domain with the default options.
    ///
    /// # Errors
    /// Any error of the domain, generation, fitting or estimation.
    pub fn execute(self) -> Result<PlanOutput> {
        with_domain(self.domain, &DomainOptions::default(), self)
    }
}
