//! Per-decision importance weights: the vectorized kernels behind every estimator and
//! `ripe weights`.
//!
//! # Formula
//! ratio_t = π_e(A_t|S_t) / π_b(A_t|S_t) and ρ_t = Π_{j=0..t} ratio_j (Section 2.2.3.1),
//! computed as ln ρ_t = Σ_{j≤t} ln ratio_j so long horizons neither underflow nor overflow the
//! way products of raw probabilities do; ρ_t = exp(ln ρ_t) for the unnormalised estimators.

use std::sync::Arc;

use crate::domains::env::Point;
use crate::error::{Error, Location, Result};
use crate::io::{Column, Episodes, LogSet, ValuesRef};
use crate::policies::Policy;
use crate::policy::{PolicySpec, TabularPolicy};
use crate::ris::linear::{set_point, state_action};

/// Where π_e(A_t|S_t) comes from.
#[derive(Clone, Copy)]
pub enum EvalSource<'a> {
    /// The log's `eval_prob` column.
    Column,
    /// A policy file that is a table, evaluated at the logged (state, action); states and
    /// actions outside its range are errors.
    Policy(&'a TabularPolicy),
    /// Any other policy file — linear softmax, Gaussian, network — evaluated at the logged
    /// (S_t, A_t), the `state` column read as the policy's observation: a probability for a
    /// discrete action, a density for a real one.
    Model(&'a dyn Policy),
}

impl std::fmt::Debug for EvalSource<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EvalSource::Column => f.write_str("Column"),
            EvalSource::Policy(p) => f.debug_tuple("Policy").field(p).finish(),
            EvalSource::Model(p) => write!(f, "Model({})", p.to_spec().kind()),
        }
    }
}

/// π_e as a policy, owned: what [`EvalSource::Policy`] or [`EvalSource::Model`] borrow.
#[derive(Clone)]
pub enum EvalPolicy {
    /// A table.
    Table(TabularPolicy),
    /// Any policy, evaluated step by step.
    Model(Arc<dyn Policy>),
}

impl EvalPolicy {
    /// The table when `spec` is of a tabular kind (tabular, softmax, linear softmax over
    /// one-hot features), else the policy itself.
    ///
    /// # Errors
    /// Why `spec` is not a valid policy.
    pub fn from_spec(spec: &PolicySpec) -> std::result::Result<Self, String> {
        if spec.has_table() {
            spec.to_table().map(EvalPolicy::Table)
        } else {
            spec.to_policy().map(|p| EvalPolicy::Model(Arc::from(p)))
        }
    }

    /// The source of the weights that evaluates this policy.
    pub fn source(&self) -> EvalSource<'_> {
        match self {
            EvalPolicy::Table(t) => EvalSource::Policy(t),
            EvalPolicy::Model(p) => EvalSource::Model(p.as_ref()),
        }
    }
}

impl From<TabularPolicy> for EvalPolicy {
    fn from(table: TabularPolicy) -> Self {
        EvalPolicy::Table(table)
    }
}

impl std::fmt::Debug for EvalPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.source().fmt(f)
    }
}

/// A behavior policy evaluated at the logged steps: the π_b (or π_D, Chapter 5) that the
/// weights divide by when it does not come from the `behavior_prob` column.
pub trait BehaviorModel: Sync {
    /// π_b(A_t | ·) for every step of `episodes`, appended to `out`.
    ///
    /// # Errors
    /// A data error naming the step where π_b cannot be evaluated or is not positive.
    fn probs(&self, episodes: &Episodes<'_>, log: &LogSet, out: &mut Vec<f64>) -> Result<()>;
}

/// Where π_b(A_t|·) comes from.
#[derive(Clone, Copy)]
pub enum BehaviorSource<'a> {
    /// The log's `behavior_prob` column (ordinary importance sampling).
    Column,
    /// A model: RIS's π_D, or a policy file.
    Model(&'a dyn BehaviorModel),
}

impl std::fmt::Debug for BehaviorSource<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BehaviorSource::Column => "Column",
            BehaviorSource::Model(_) => "Model",
        })
    }
}

/// Below this a running product ρ_t is recomputed in log space.
pub const SAFE_MIN: f64 = 1e-200;
/// Above this a running product ρ_t is recomputed in log space.
pub const SAFE_MAX: f64 = 1e200;

/// The weights of a run of episodes, one entry per step.
///
/// ρ_t is a running product of ratios — one multiply per step — while it stays within
/// [`SAFE_MIN`, `SAFE_MAX`] (or is exactly 0 after a zero ratio). A block where it leaves that
/// range is recomputed exactly in log space and carries `log_rho`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepWeights {
    /// π_e(A_t|S_t).
    pub eval_prob: Vec<f64>,
    /// π_e / π_b.
    pub ratio: Vec<f64>,
    /// ρ_t (0 after underflow, +∞ after overflow: see `log_rho`).
    pub rho: Vec<f64>,
    /// ln ρ_t, present only when some ρ_t of the block left the safe range.
    pub log_rho: Option<Vec<f64>>,
}

impl StepWeights {
    /// Computes the weights of `episodes` (with `behavior_prob` or what `behavior` reads, and
    /// `eval_prob` or discrete `state`/`action` decoded).
    ///
    /// # Errors
    /// A data error naming file, row, episode and column for a state or action outside the
    /// policy's range, or where the behavior model fails; an internal error when a needed
    /// column was not decoded.
    pub fn compute(
        episodes: &Episodes<'_>,
        source: EvalSource<'_>,
        behavior: BehaviorSource<'_>,
        log: &LogSet,
    ) -> Result<Self> {
        let steps = &episodes.steps;
        let fitted;
        let behavior: &[f64] = match behavior {
            BehaviorSource::Column => steps
                .behavior_prob
                .ok_or_else(|| Error::Internal("behavior_prob was not decoded".into()))?,
            BehaviorSource::Model(model) => {
                let mut out = Vec::with_capacity(steps.episode.len());
                model.probs(episodes, log, &mut out)?;
                fitted = out;
                &fitted
            }
        };
        let eval_prob = eval_at_steps(source, episodes, log)?;
        Ok(Self::from_probs(eval_prob, behavior, &episodes.offsets))
    }

    /// The weights of steps with π_e(A_t|S_t) = `eval_prob` and π_b(A_t|S_t) = `behavior`,
    /// episodes starting at `offsets[..n]`.
    pub fn from_probs(eval_prob: Vec<f64>, behavior: &[f64], offsets: &[usize]) -> Self {
        let n = eval_prob.len();
        let ratio: Vec<f64> = eval_prob
            .iter()
            .zip(behavior)
            .map(|(&e, &b)| e / b)
            .collect();
        let mut rho = vec![0.0; n];
        let mut extreme = false;
        for w in offsets.windows(2) {
            let mut running = 1.0f64;
            for (r, &q) in rho[w[0]..w[1]].iter_mut().zip(&ratio[w[0]..w[1]]) {
                let next = running * q;
                // Left the safe range, unless it is an exact zero from a zero ratio (or after one).
                extreme |= !(next == 0.0 && (q == 0.0 || running == 0.0)
                    || (SAFE_MIN..=SAFE_MAX).contains(&next));
                running = next;
                *r = next;
            }
        }
        let log_rho = extreme.then(|| {
            let mut lr = vec![0.0; n];
            let mut scratch = vec![0.0; n];
            ratios(&eval_prob, behavior, &mut scratch, &mut lr);
            cumulative_log_rho(&mut lr, &offsets[..offsets.len().saturating_sub(1)], 0.0);
            exp_into(&lr, &mut rho);
            lr
        });
        StepWeights {
            eval_prob,
            ratio,
            rho,
            log_rho,
        }
    }

    /// ln ρ at step `i`.
    #[inline]
    pub fn log_rho_at(&self, i: usize) -> f64 {
        match &self.log_rho {
            Some(l) => l[i],
            None => self.rho[i].ln(),
        }
    }
}

/// π_e(A_t|S_t) from `source` at every step of `episodes` (a policy; the column is read as
/// it is).
///
/// # Errors
/// A data error naming file, row, episode and column for a state or action outside a table's
/// range, or where a policy gives no probability (NaN: it cannot read the logged state or
/// action) or a negative or infinite one; internal when a needed column was not decoded.
pub fn eval_at_steps(
    source: EvalSource<'_>,
    episodes: &Episodes<'_>,
    log: &LogSet,
) -> Result<Vec<f64>> {
    let mut out = Vec::with_capacity(episodes.steps.episode.len());
    match source {
        EvalSource::Column => out.extend_from_slice(
            episodes
                .steps
                .eval_prob
                .ok_or_else(|| Error::Internal("eval_prob was not decoded".into()))?,
        ),
        EvalSource::Policy(policy) => {
            let (states, actions) = discrete_pairs(episodes, log)?;
            eval_probs(policy, states, actions, &mut out).map_err(|(row, column, value)| {
                out_of_range(episodes, log, row, column, value, policy)
            })?;
        }
        EvalSource::Model(policy) => {
            policy_probs(policy, episodes, &mut out)?;
            if let Some(i) = out.iter().position(|p| !(*p >= 0.0 && p.is_finite())) {
                let (states, _) = state_action(episodes)?;
                let read = match states {
                    ValuesRef::Discrete(_) => "integer ids".to_string(),
                    ValuesRef::Vector { dim, .. } => format!("vectors of {dim}"),
                };
                return Err(Error::data(
                    step_location(episodes, log, i, Column::Action),
                    format!(
                        "the evaluation policy ({}) gives pi_e = {} for the logged action (expected a probability or density >= 0: does the policy read this log's states, {read}, and act in its actions?)",
                        policy.to_spec().kind(),
                        out[i]
                    ),
                ));
            }
        }
    }
    Ok(out)
}

/// π(A_t|S_t) of `policy` at every step of `episodes`, appended to `out`: the `state` column
/// is the observation the policy reads.
///
/// # Errors
/// Internal when state or action was not decoded.
pub fn policy_probs(
    policy: &dyn Policy,
    episodes: &Episodes<'_>,
    out: &mut Vec<f64>,
) -> Result<()> {
    let (states, actions) = state_action(episodes)?;
    let rows = episodes.steps.episode.len();
    if let (ValuesRef::Vector { data: s, .. }, ValuesRef::Vector { data: a, .. }) =
        (&states, &actions)
    {
        policy.prob_rows(rows, s, a, out);
        return Ok(());
    }
    let (mut s, mut a) = (Point::Discrete(0), Point::Discrete(0));
    out.extend((0..rows).map(|i| {
        set_point(&states, i, &mut s);
        set_point(&actions, i, &mut a);
        policy.prob(&s, &a)
    }));
    Ok(())
}

/// Where step `row` of `episodes` lies: file, row, episode and `column`.
pub fn step_location(
    episodes: &Episodes<'_>,
    log: &LogSet,
    row: usize,
    column: Column,
) -> Location {
    let steps = &episodes.steps;
    Location::file(&log.files[steps.file].path)
        .row(steps.first_row + row as u64)
        .episode(steps.episode[row])
        .column(log.map.label(column))
}

/// The discrete (state, action) columns of `episodes`.
///
/// # Errors
/// A usage error when the columns hold vectors; internal when they were not decoded.
pub fn discrete_pairs<'a>(episodes: &Episodes<'a>, log: &LogSet) -> Result<(&'a [i64], &'a [i64])> {
    let get = |v: Option<ValuesRef<'a>>, c: Column| -> Result<&'a [i64]> {
        match v {
            Some(ValuesRef::Discrete(x)) => Ok(x),
            Some(ValuesRef::Vector { .. }) => Err(Error::usage(format!(
                "column {} holds vectors, but a tabular policy needs integer ids",
                log.map.label(c)
            ))),
            None => Err(Error::Internal(format!("column {c} was not decoded"))),
        }
    };
    Ok((
        get(episodes.steps.state, Column::State)?,
        get(episodes.steps.action, Column::Action)?,
    ))
}

fn out_of_range(
    episodes: &Episodes<'_>,
    log: &LogSet,
    row: usize,
    column: Column,
    value: i64,
    policy: &TabularPolicy,
) -> Error {
    let limit = match column {
        Column::State => policy.num_states(),
        _ => policy.num_actions(),
    };
    Error::data(
        step_location(episodes, log, row, column),
        format!("{column} {value} is outside the evaluation policy's range 0..{limit}"),
    )
}

/// Checks that every logged state and action lies in `policy`'s range.
///
/// # Errors
/// A data error naming file, row, episode and column of the first one outside it.
pub fn check_pairs(
    episodes: &Episodes<'_>,
    log: &LogSet,
    policy: &TabularPolicy,
    states: &[i64],
    actions: &[i64],
) -> Result<()> {
    let (ns, na) = (policy.num_states() as u64, policy.num_actions() as u64);
    let bad = states
        .iter()
        .zip(actions)
        .position(|(&s, &a)| s as u64 >= ns || a as u64 >= na);
    match bad {
        None => Ok(()),
        Some(i) if states[i] as u64 >= ns => Err(out_of_range(
            episodes,
            log,
            i,
            Column::State,
            states[i],
            policy,
        )),
        Some(i) => Err(out_of_range(
            episodes,
            log,
            i,
            Column::Action,
            actions[i],
            policy,
        )),
    }
}

/// π(a_t|s_t) for every step, appended to `out`.
///
/// # Errors
/// `(row, column, value)` of the first state or action outside the policy's range.
pub fn eval_probs(
    policy: &TabularPolicy,
    states: &[i64],
    actions: &[i64],
    out: &mut Vec<f64>,
) -> std::result::Result<(), (usize, Column, i64)> {
    let (ns, na) = (policy.num_states() as u64, policy.num_actions() as u64);
    for (i, (&s, &a)) in states.iter().zip(actions).enumerate() {
        if s as u64 >= ns {
            return Err((i, Column::State, s));
        }
        if a as u64 >= na {
            return Err((i, Column::Action, a));
        }
        out.push(policy.prob(s as usize, a as usize));
    }
    Ok(())
}

/// ratio = π_e / π_b and ln ratio for every step (π_b > 0 is checked on reading).
pub fn ratios(eval: &[f64], behavior: &[f64], ratio: &mut [f64], log_ratio: &mut [f64]) {
    for (((r, lr), &pe), &pb) in ratio
        .iter_mut()
        .zip(log_ratio.iter_mut())
        .zip(eval)
        .zip(behavior)
    {
        let q = pe / pb;
        *r = q;
        // ln(pe / pb) unless the quotient left f64's range; then the difference of logs.
        *lr = if q.is_normal() || q == 0.0 && pe == 0.0 {
            q.ln()
        } else {
            pe.ln() - pb.ln()
        };
    }
}

/// Turns ln ratio into ln ρ in place: a running sum that restarts at every index in `starts`
/// (sorted); rows before the first start continue the sum `carry`. Returns the running sum at
/// the end, the carry of a stream that continues in the next batch.
pub fn cumulative_log_rho(x: &mut [f64], starts: &[usize], carry: f64) -> f64 {
    let n = x.len();
    let mut running = carry;
    let mut from = 0;
    for bound in starts.iter().copied().chain(std::iter::once(n)) {
        for v in &mut x[from..bound] {
            running += *v;
            *v = running;
        }
        if bound < n {
            running = 0.0;
        }
        from = bound;
    }
    running
}

/// exp of every element.
pub fn exp_into(x: &[f64], out: &mut [f64]) {
    for (o, &v) in out.iter_mut().zip(x) {
        *o = v.exp();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_product_restarts_per_episode() {
        // ratios [2, 0.5, 4 | 3, 3]: ρ = [2, 1, 4 | 3, 9].
        let e = [1.0, 0.25, 1.0, 0.75, 0.75];
        let b = [0.5, 0.5, 0.25, 0.25, 0.25];
        let (mut r, mut lr) = (vec![0.0; 5], vec![0.0; 5]);
        ratios(&e, &b, &mut r, &mut lr);
        assert_eq!(r, vec![2.0, 0.5, 4.0, 3.0, 3.0]);
        cumulative_log_rho(&mut lr, &[0, 3], 0.0);
        let mut rho = vec![0.0; 5];
        exp_into(&lr, &mut rho);
        for (got, want) in rho.iter().zip([2.0, 1.0, 4.0, 3.0, 9.0]) {
            assert!((got - want).abs() < 1e-12, "{rho:?}");
        }
    }

    #[test]
    fn carry_continues_an_episode_across_batches() {
        let mut a = vec![1.0, 2.0];
        let c = cumulative_log_rho(&mut a, &[], 0.5);
        assert_eq!(a, vec![1.5, 3.5]);
        assert_eq!(c, 3.5);
        let mut b = vec![1.0, 1.0, 1.0];
        let c = cumulative_log_rho(&mut b, &[1], c);
        assert_eq!(b, vec![4.5, 1.0, 2.0]);
        assert_eq!(c, 2.0);
    }

    #[test]
    fn long_horizons_do_not_underflow() {
        // 2000 steps of ratio 0.5: ρ = 2^-2000 underflows f64, ln ρ does not.
        let e = vec![0.25; 2000];
        let b = vec![0.5; 2000];
        let (mut r, mut lr) = (vec![0.0; 2000], vec![0.0; 2000]);
        ratios(&e, &b, &mut r, &mut lr);
        cumulative_log_rho(&mut lr, &[0], 0.0);
        assert!((lr[1999] - 2000.0 * 0.5f64.ln()).abs() < 1e-9);
    }

    #[test]
    fn zero_eval_probability_gives_zero_weight() {
        let (mut r, mut lr) = (vec![0.0; 2], vec![0.0; 2]);
        ratios(&[0.0, 1.0], &[0.5, 0.5], &mut r, &mut lr);
        cumulative_log_rho(&mut lr, &[0], 0.0);
        assert_eq!(lr[1], f64::NEG_INFINITY);
    }
}
