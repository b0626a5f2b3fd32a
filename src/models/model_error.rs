//! `ripe model-error`: the estimable part of the model-error bound of Theorem 8.1 (Section 8.3,
//! Appendix E), a diagnostic of when MB-BOOTSTRAP should not be trusted: the importance-weighted
//! negative log-likelihood of a fitted regression model on the logged transitions, and the bound
//! on |v(π_e, M) − v(π_e, M̂)| it gives.
//!
//! # Formula
//! Theorem 8.1 with Corollary 8.1 (Appendix E.1.3): for a model M̂ that differs from M only in
//! its transitions P̂ and initial states d̂_0, and rewards with |r| ≤ r_max,
//!
//! ```text
//! |v(π_e, M̂) − v(π_e, M)| ≤ 2√2 · L · r_max · √KL,
//! KL = ε_0 + Σ_{t=0}^{L−2} E[ρ_t · D_KL(P(·|S_t, A_t) ‖ P̂(·|S_t, A_t)) | S_t, A_t ~ π_b]
//! ```
//!
//! with ρ_t = Π_{k≤t} π_e(A_k|S_k)/π_b(A_k|S_k) the per-decision weight of the step whose
//! transition S_t → S_{t+1} is modelled (time 0-based here; the dissertation counts from 1) and
//! ε_0 = D_KL(d_0 ‖ d̂_0). (The proof, Lemma E.1, needs only |g(h)| ≤ L·r_max, so rewards of
//! either sign with |r| ≤ r_max do; the dissertation states [0, r_max].) D_KL = H\[P, P̂\] − H\[P\]:
//! the cross-entropy minus the true entropy. What a log estimates is the cross-entropy part,
//!
//! ```text
//! Ĉ = (1/m) Σ_j Σ_{t<n_j−1} ρ_t^j · (−ln P̂(s_{t+1}^j | s_t^j, a_t^j)),
//! Ŵ = (1/m) Σ_j Σ_{t<n_j−1} ρ_t^j,
//! ```
//!
//! over the m logged episodes (n_j steps each; an episode's last step has no logged next
//! state), with −ln P̂ the Gaussian negative log-density of [`RegressionModel::log_density`]. The
//! true part, Σ_t E[ρ_t H[P(·|S_t, A_t)]], is unknown; when the true transitions have the same
//! differential entropy h at every (s, a) (additive noise, as in Cliff World: h = Σ_j ½ ln(2πe σ_j²)),
//! it is h·Ŵ, and a given h makes KL̂ = Ĉ − h·Ŵ (clipped at 0) and the bound
//! B̂ = 2√2 · L · r_max · √KL̂ plug-in estimates. Without h only the cross-entropy bound
//! 2√2 · L · r_max · √max(Ĉ, 0) is reported, which is what the dissertation's Corollary 8.2 drops
//! to (Appendix E.2): an upper bound on the KL bound for discrete states (entropy ≥ 0), but not
//! for continuous ones, whose differential entropy may be negative (then Ĉ < KL, and Ĉ < 0 is
//! possible).
//!
//! Also reported: Ĉ_L = (1/m) Σ_j ρ_{n_j−1}^j Σ_t (−ln P̂), Theorem 8.1's and Corollary 8.2's
//! full-trajectory weighting of the same terms (equal to Ĉ in expectation, higher variance), the
//! unweighted mean −ln P̂ per transition, and the largest ρ seen (a lower bound on Corollary 8.2's
//! ρ̄). ε_0 is not estimated: the regression model starts its episodes from the logged initial
//! states (an empirical d̂_0, which has no density), so the bound is that of a model with the true
//! d_0.
//!
//! # Errors
//! See [`model_error`].
//!
//! # Example
//! One episode, states 0 → 1 → 2 (1-D), actions 0, 0, 0, and a model S' ~ N(s + 1, 1): each
//! transition has −ln P̂ = ½ ln(2π) ≈ 0.9189. With π_e/π_b = 2 then 0.5 on the first two steps,
//! ρ_0 = 2, ρ_1 = 1, so Ĉ = 2·0.9189 + 1·0.9189 = 2.7568 and Ŵ = 3 ([`ModelErrorSums`] is the
//! streaming state; the unit tests check this case).

use serde::Serialize;

use super::options::{fit_regression, vector_pairs};
use super::regression::{Basis, RegressionModel};
use crate::domains::env::Point;
use crate::error::{Error, Result};
use crate::io::{Episodes, LogSet, Needs, ScanOptions, Visitor, scan};
use crate::policies::Policy;

/// What to compute.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelErrorOptions {
    /// The model's features.
    pub basis: Basis,
    /// r_max, the bound on |r|; default: the largest |reward| in the log.
    pub r_max: Option<f64>,
    /// h, the differential entropy of the true transitions at every (s, a), per transition.
    pub entropy: Option<f64>,
    /// L; default: the log's `ripe.horizon`, else the longest episode.
    pub horizon: Option<usize>,
    /// Rows per decoded batch.
    pub batch_size: usize,
}

impl ModelErrorOptions {
    /// The defaults for `basis`.
    pub fn new(basis: Basis) -> Self {
        ModelErrorOptions {
            basis,
            r_max: None,
            entropy: None,
            horizon: None,
            batch_size: crate::io::scan::DEFAULT_BATCH_SIZE,
        }
    }
}

/// The running sums of the estimate: per episode j, x_j = Σ_t ρ_t ℓ_t (ℓ_t = −ln P̂), w_j = Σ_t ρ_t
/// and y_j = ρ_{n−1} Σ_t ℓ_t, summed; with the unweighted Σ ℓ_t, counts and maxima.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct ModelErrorSums {
    /// m.
    pub episodes: u64,
    /// Transitions (steps with a logged next state).
    pub transitions: u64,
    /// Σ_j x_j.
    pub weighted_nll: f64,
    /// Σ_j x_j².
    pub weighted_nll_sq: f64,
    /// Σ_j w_j.
    pub weight: f64,
    /// Σ_j y_j.
    pub trajectory_nll: f64,
    /// Σ ℓ_t.
    pub nll: f64,
    /// The largest ρ_t.
    pub max_rho: f64,
    /// The largest |R_t|.
    pub max_abs_reward: f64,
}

impl ModelErrorSums {
    /// Adds one episode: `nll[t]` = −ln P̂(s_{t+1}|s_t, a_t) for its n − 1 transitions, `ln_ratio[t]`
    /// = ln π_e(a_t|s_t) − ln π_b(a_t|s_t) for its n steps, its rewards.
    pub fn update(&mut self, nll: &[f64], ln_ratio: &[f64], rewards: &[f64]) {
        let (mut x, mut w, mut total, mut ln_rho) = (0.0, 0.0, 0.0, 0.0);
        for (i, &lr) in ln_ratio.iter().enumerate() {
            ln_rho += lr;
            let rho = ln_rho.exp();
            self.max_rho = self.max_rho.max(rho);
            if let Some(&l) = nll.get(i) {
                x += rho * l;
                w += rho;
                total += l;
            }
        }
        self.episodes += 1;
        self.transitions += nll.len() as u64;
        self.weighted_nll += x;
        self.weighted_nll_sq += x * x;
        self.weight += w;
        self.trajectory_nll += ln_rho.exp() * total;
        self.nll += total;
        for &r in rewards {
            self.max_abs_reward = self.max_abs_reward.max(r.abs());
        }
    }

    /// Folds in `other`.
    pub fn merge(&mut self, other: &ModelErrorSums) {
        self.episodes += other.episodes;
        self.transitions += other.transitions;
        self.weighted_nll += other.weighted_nll;
        self.weighted_nll_sq += other.weighted_nll_sq;
        self.weight += other.weight;
        self.trajectory_nll += other.trajectory_nll;
        self.nll += other.nll;
        self.max_rho = self.max_rho.max(other.max_rho);
        self.max_abs_reward = self.max_abs_reward.max(other.max_abs_reward);
    }

    /// (Ĉ, its standard error, Ŵ, Ĉ_L, mean −ln P̂); `None` without a transition.
    pub fn finish(&self) -> Option<(f64, f64, f64, f64, f64)> {
        if self.transitions == 0 {
            return None;
        }
        let m = self.episodes as f64;
        let mean = self.weighted_nll / m;
        let var = if self.episodes > 1 {
            ((self.weighted_nll_sq - m * mean * mean) / (m - 1.0)).max(0.0)
        } else {
            f64::NAN
        };
        Some((
            mean,
            (var / m).sqrt(),
            self.weight / m,
            self.trajectory_nll / m,
            self.nll / self.transitions as f64,
        ))
    }
}

/// The result of [`model_error`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelErrorReport {
    /// The fitted model, described.
    pub model: String,
    /// m.
    pub episodes: u64,
    /// Transitions with a logged next state.
    pub transitions: u64,
    /// L.
    pub horizon: usize,
    /// r_max.
    pub r_max: f64,
    /// Where r_max came from.
    pub r_max_source: String,
    /// Ĉ, the ρ_t-weighted cross-entropy (estimated).
    pub cross_entropy: f64,
    /// Its standard error over episodes.
    pub cross_entropy_se: f64,
    /// Ŵ, the ρ_t-weighted number of transitions per episode (estimated).
    pub weighted_transitions: f64,
    /// Ĉ_L, the same terms weighted by the full-trajectory ρ (Theorem 8.1, Corollary 8.2).
    pub cross_entropy_trajectory: f64,
    /// The unweighted mean −ln P̂ per transition (the model's training loss).
    pub mean_nll: f64,
    /// The largest ρ_t in the log.
    pub max_rho: f64,
    /// h given, per transition.
    pub entropy: Option<f64>,
    /// KL̂ = max(Ĉ − h·Ŵ, 0), with h.
    pub kl: Option<f64>,
    /// 2√2·L·r_max·√max(Ĉ, 0): the cross-entropy in place of the KL.
    pub bound_cross_entropy: f64,
    /// 2√2·L·r_max·√KL̂, with h.
    pub bound: Option<f64>,
    /// What is estimated and what is not.
    pub notes: Vec<String>,
}

/// The factor 2√2·L·r_max of Theorem 8.1.
pub fn bound_factor(horizon: usize, r_max: f64) -> f64 {
    2.0 * std::f64::consts::SQRT_2 * horizon as f64 * r_max
}

/// The scan: −ln P̂ and ln(π_e/π_b) per step.
struct ModelErrorPass<'a> {
    model: &'a RegressionModel,
    eval: Option<&'a dyn Policy>,
}

impl Visitor for ModelErrorPass<'_> {
    type State = ModelErrorSums;

    fn init(&self) -> ModelErrorSums {
        ModelErrorSums::default()
    }

    fn visit(&self, sums: &mut ModelErrorSums, episodes: &Episodes<'_>) -> Result<()> {
        let (ds, states, da, actions) = vector_pairs(episodes)?;
        let steps = &episodes.steps;
        let behavior = steps
            .behavior_prob
            .ok_or_else(|| Error::Internal("behavior_prob was not decoded".into()))?;
        let (mut obs, mut act) = (Point::Vector(vec![0.0; ds]), Point::Vector(vec![0.0; da]));
        let (mut nll, mut ln_ratio) = (Vec::new(), Vec::new());
        for r in episodes.ranges() {
            nll.clear();
            ln_ratio.clear();
            for i in r.clone() {
                let s = &states[i * ds..(i + 1) * ds];
                let a = &actions[i * da..(i + 1) * da];
                let ln_eval = match (self.eval, steps.eval_prob) {
                    (Some(p), _) => {
                        obs.vector_mut(ds).copy_from_slice(s);
                        act.vector_mut(da).copy_from_slice(a);
                        p.log_prob(&obs, &act)
                    }
                    (None, Some(e)) => e[i].ln(),
                    (None, None) => {
                        return Err(Error::usage(
                            "the log has no eval_prob column: give --eval-policy FILE",
                        ));
                    }
                };
                ln_ratio.push(ln_eval - behavior[i].ln());
                if i + 1 < r.end {
                    let next = &states[(i + 1) * ds..(i + 2) * ds];
                    nll.push(-self.model.log_density(s, a, next));
                }
            }
            sums.update(&nll, &ln_ratio, &steps.reward[r]);
        }
        Ok(())
    }

    fn merge(&self, into: &mut ModelErrorSums, other: ModelErrorSums) {
        into.merge(&other);
    }
}

/// Fits the regression model of `options.basis` to `log` and estimates its importance-weighted
/// cross-entropy and the model-error bound of Theorem 8.1 (see the module's formula). π_e(a|s)
/// comes from `eval` (any policy kind) or, without it, from the log's `eval_prob` column;
/// π_b from `behavior_prob`.
///
/// # Errors
/// A usage error for a log without vector states and actions or without a transition, or for
/// r_max or h that is not finite (r_max also ≤ 0); any data error of the scans.
pub fn model_error(
    log: &LogSet,
    eval: Option<&dyn Policy>,
    options: &ModelErrorOptions,
) -> Result<ModelErrorReport> {
    if options.r_max.is_some_and(|r| !(r.is_finite() && r > 0.0)) {
        return Err(Error::usage("--r-max must be a finite number > 0"));
    }
    if options.entropy.is_some_and(|h| !h.is_finite()) {
        return Err(Error::usage("--entropy must be a finite number"));
    }
    let horizon_hint = options.horizon.or(log.metadata.horizon);
    let (model, first) = fit_regression(log, options.basis, options.batch_size, horizon_hint)?;
    let scan_options = ScanOptions {
        needs: Needs {
            state: true,
            action: true,
            behavior_prob: true,
            eval_prob: eval.is_none(),
            terminal: true,
        },
        batch_size: options.batch_size,
        horizon: horizon_hint,
    };
    let pass = ModelErrorPass {
        model: &model,
        eval,
    };
    let (sums, stats) = scan(log, &scan_options, &pass)?;
    if stats != first {
        return Err(Error::Internal("the passes saw different data".into()));
    }
    let (c, se, w, c_traj, mean_nll) = sums
        .finish()
        .ok_or_else(|| Error::usage("the log has no transition (every episode has one step)"))?;
    let horizon = horizon_hint.unwrap_or(stats.longest);
    let (r_max, r_max_source) = match options.r_max {
        Some(r) => (r, "--r-max".to_string()),
        None => (
            sums.max_abs_reward,
            "the largest |reward| in the log (an estimate: the theorem needs a bound)".to_string(),
        ),
    };
    let factor = bound_factor(horizon, r_max);
    let kl = options.entropy.map(|h| (c - h * w).max(0.0));
    let mut notes = vec![
        "estimated: the cross-entropy part of Corollary 8.1's KL terms, Ĉ = (1/m) Σ_j Σ_t ρ_t (−ln P̂(s_{t+1} | s_t, a_t))".to_string(),
        "not estimated: the true transitions' entropy (KL = Ĉ − Σ_t E[ρ_t H(P(·|S_t, A_t))]) and ε_0 = KL(d_0 ‖ d̂_0) (the model starts from the logged initial states)".to_string(),
    ];
    notes.push(match options.entropy {
        Some(h) => format!("KL̂ = max(Ĉ − h·Ŵ, 0) with the given h = {h} per transition; the bound is a plug-in estimate, not a high-confidence bound"),
        None => "the cross-entropy bound puts Ĉ in place of the KL (as Corollary 8.2 does): an upper bound for discrete states; for real states the differential entropy can be negative, so it is not (give --entropy h for KL̂)".to_string(),
    });
    Ok(ModelErrorReport {
        model: model.describe(),
        episodes: sums.episodes,
        transitions: sums.transitions,
        horizon,
        r_max,
        r_max_source,
        cross_entropy: c,
        cross_entropy_se: se,
        weighted_transitions: w,
        cross_entropy_trajectory: c_traj,
        mean_nll,
        max_rho: sums.max_rho,
        entropy: options.entropy,
        kl,
        bound_cross_entropy: factor * c.max(0.0).sqrt(),
        bound: kl.map(|k| factor * k.sqrt()),
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_sums() {
        // The module's example: ℓ = ½ ln(2π) for both transitions; ratios 2, 0.5, 1:
        // ρ = 2, 1, 1. Ĉ = 2ℓ + 1ℓ = 3ℓ, Ŵ = 3, Ĉ_L = ρ_2·(2ℓ) = 2ℓ, mean ℓ.
        let l = 0.5 * std::f64::consts::TAU.ln();
        let mut sums = ModelErrorSums::default();
        sums.update(&[l, l], &[2f64.ln(), 0.5f64.ln(), 0.0], &[-1.0, 3.0, 0.5]);
        let (c, se, w, c_traj, mean) = sums.finish().unwrap();
        assert!((c - 3.0 * l).abs() < 1e-12 && (c - 2.756_815_599_614_018).abs() < 1e-12);
        assert!(se.is_nan(), "one episode has no standard error");
        assert!((w - 3.0).abs() < 1e-12);
        assert!((c_traj - 2.0 * l).abs() < 1e-12);
        assert!((mean - l).abs() < 1e-12);
        assert_eq!((sums.max_rho, sums.max_abs_reward), (2.0, 3.0));
        // A second episode, one transition ℓ = 1 at ρ_0 = 1: x = (3ℓ, 1), mean (3ℓ + 1)/2,
        // s² = (3ℓ − 1)²/2, se = s/√2 = |3ℓ − 1|/2.
        let mut other = ModelErrorSums::default();
        other.update(&[1.0], &[0.0, 0.0], &[0.0, 0.0]);
        sums.merge(&other);
        let (c, se, w, _, _) = sums.finish().unwrap();
        assert!((c - (3.0 * l + 1.0) / 2.0).abs() < 1e-12);
        assert!((se - (3.0 * l - 1.0).abs() / 2.0).abs() < 1e-12);
        assert!((w - 2.0).abs() < 1e-12);
        assert_eq!(ModelErrorSums::default().finish(), None);
    }

    /// Four two-step episodes of 1-D states, s_0 → s_1 = (0 → 1), (0 → 3), (1 → 2), (1 → 6),
    /// actions 0, rewards (−1, 2); π_e/π_b = 2 on the first episode's first step, 1 elsewhere.
    fn four_episodes() -> LogSet {
        use crate::io::write::steps_to_batch;
        use crate::io::{ColumnMap, Steps, Values};
        let steps = Steps {
            file: 0,
            first_row: 0,
            episode: vec![0, 0, 1, 1, 2, 2, 3, 3],
            step: vec![0, 1, 0, 1, 0, 1, 0, 1],
            reward: vec![-1.0, 2.0, -1.0, 2.0, -1.0, 2.0, -1.0, 2.0],
            state: Some(Values::Vector {
                dim: 1,
                data: vec![0.0, 1.0, 0.0, 3.0, 1.0, 2.0, 1.0, 6.0],
            }),
            action: Some(Values::Vector {
                dim: 1,
                data: vec![0.0; 8],
            }),
            behavior_prob: Some(vec![0.25, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]),
            eval_prob: Some(vec![0.5; 8]),
            terminal: None,
        };
        let batch = steps_to_batch(steps).unwrap();
        LogSet::from_batches("four", vec![batch], &[], ColumnMap::new(), Needs::all()).unwrap()
    }

    #[test]
    fn hand_computed_log() {
        // The lr fit (regression.rs's noisy_fit_by_hand): S' ~ N(2 + 2s, 2.5), residuals −1, +1,
        // −2, +2. −ln P̂ = ½ ln(2π·2.5) + e²/5 = c + 0.2 (episodes 0, 1), c + 0.8 (2, 3) with
        // c = ½ ln(5π). ρ_0 = 2, 1, 1, 1 (the second step's ratio has no transition).
        // Ĉ = (2(c + 0.2) + (c + 0.2) + 2(c + 0.8))/4 = (5c + 2.2)/4, Ŵ = 5/4, mean ℓ = c + 0.5,
        // Ĉ_L = Ĉ (ρ_1 = ρ_0). L = 2, r_max = 2: factor 2√2·2·2 = 8√2.
        let c = 0.5 * (5.0 * std::f64::consts::PI).ln();
        let mut options = ModelErrorOptions::new(Basis::Linear);
        let report = model_error(&four_episodes(), None, &options).unwrap();
        let want = (5.0 * c + 2.2) / 4.0;
        assert!((report.cross_entropy - want).abs() < 1e-6, "{report:?}");
        assert!((report.cross_entropy_trajectory - want).abs() < 1e-6);
        assert!((report.weighted_transitions - 1.25).abs() < 1e-12);
        assert!((report.mean_nll - (c + 0.5)).abs() < 1e-6);
        assert_eq!(
            (report.horizon, report.r_max, report.max_rho),
            (2, 2.0, 2.0)
        );
        assert_eq!((report.episodes, report.transitions), (4, 4));
        let factor = 8.0 * std::f64::consts::SQRT_2;
        assert!((report.bound_cross_entropy - factor * want.sqrt()).abs() < 1e-5);
        assert_eq!(report.bound, None);
        // h = c + 0.2 (the entropy of N(·, 2.5) is ½ ln(2πe·2.5) = c + 0.5; any h will do):
        // KL̂ = Ĉ − h·Ŵ = (5c + 2.2)/4 − 5(c + 0.2)/4 = 1.2/4 = 0.3.
        options.entropy = Some(c + 0.2);
        options.r_max = Some(10.0);
        let report = model_error(&four_episodes(), None, &options).unwrap();
        assert!((report.kl.unwrap() - 0.3).abs() < 1e-6, "{report:?}");
        let bound = 2.0 * std::f64::consts::SQRT_2 * 2.0 * 10.0 * 0.3f64.sqrt();
        assert!((report.bound.unwrap() - bound).abs() < 1e-4);
        options.r_max = Some(0.0);
        assert!(
            model_error(&four_episodes(), None, &options)
                .unwrap_err()
                .is_usage()
        );
    }

    #[test]
    fn bound_factor_by_hand() {
        // 2√2 · 40 · 10 = 1131.37…
        assert!((bound_factor(40, 10.0) - 800.0 * std::f64::consts::SQRT_2).abs() < 1e-9);
    }
}
