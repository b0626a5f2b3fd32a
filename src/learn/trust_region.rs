//! The trust-region step of TRPO (Schulman et al., 2015), used by Chapter 4 for both the target
//! and the behavior policy (Section 4.4.1.3, Appendix F.2) and by Chapter 6's batch policy
//! gradient on the LDS and Cart Pole (Sections 6.4.1.3–6.4.1.4, [`super::batch_pg`]).
//!
//! # Formula
//! Over a batch of N state-action pairs (s_t, a_t) with coefficients c_t, drawn with the
//! action probabilities q_t, the surrogate of θ' is
//! L(θ') = (1/N) Σ_t π_θ'(a_t|s_t) / π_θ(a_t|s_t) · c_t
//! (eq. F.1 with c_t = q̂ or ρ q̂, eq. F.2 with c_t = (ρ g(h))²), to be maximised subject to
//! KL̄(θ, θ') = (1/N) Σ_t KL(π_θ(·|s_t) ‖ π_θ'(·|s_t)) ≤ ε.
//! The step: g = ∇L(θ) = (1/N) Σ_t c_t ∇ ln π_θ(a_t|s_t); x ≈ (F + δI)⁻¹ g by `cg_iters`
//! conjugate-gradient iterations on Fisher-vector products F v = (1/N) Σ_t F_{s_t} v (exact,
//! [`super::fisher`]) with damping δ; the full step Δ = √(2ε / xᵀ(F + δI)x) · x, the step
//! whose quadratic KL model equals ε; then a backtracking line search θ' = θ + 0.5^k Δ,
//! k = 0, 1, …, `backtracks` − 1, accepting the first θ' whose measured KL̄ ≤ ε and whose
//! surrogate improves, L(θ') > L(θ). When none qualifies θ stays. Candidates are compared
//! with π_θ's [`ActionDistribution`]s at the batch's states, taken before the search, so the
//! step needs only the one policy (it works on trait objects).

use super::fisher::{ActionDistribution, TrustRegionPolicy};
use crate::domains::env::Point;
use crate::error::{Error, Result};

/// Settings of a trust-region step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrustRegionOptions {
    /// ε, the bound on the mean KL divergence between successive policies.
    pub max_kl: f64,
    /// Conjugate-gradient iterations (OpenAI Baselines' default: 10).
    pub cg_iters: usize,
    /// δ, added to F's diagonal (Baselines' default: 0.01).
    pub cg_damping: f64,
    /// Halvings of the step the line search tries (Baselines: 10).
    pub backtracks: usize,
}

impl TrustRegionOptions {
    /// OpenAI Baselines' TRPO defaults with KL bound `max_kl`.
    pub fn with_max_kl(max_kl: f64) -> Self {
        TrustRegionOptions {
            max_kl,
            cg_iters: 10,
            cg_damping: 0.01,
            backtracks: 10,
        }
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// A usage error for a KL bound that is not positive and finite, or a negative damping.
    pub fn validate(&self) -> Result<()> {
        if self.max_kl.is_nan() || self.max_kl <= 0.0 || self.max_kl.is_infinite() {
            return Err(Error::usage(format!(
                "the KL bound {} is not a positive number",
                self.max_kl
            )));
        }
        if self.cg_damping.is_nan() || self.cg_damping < 0.0 || self.cg_damping.is_infinite() {
            return Err(Error::usage(format!(
                "the conjugate-gradient damping {} is not a non-negative number",
                self.cg_damping
            )));
        }
        Ok(())
    }
}

/// The batch a surrogate is built on: observations s_t, actions a_t and coefficients c_t.
#[derive(Debug, Clone, Copy)]
pub struct SurrogateBatch<'a> {
    /// s_t.
    pub observations: &'a [Point],
    /// a_t.
    pub actions: &'a [Point],
    /// c_t.
    pub coefficients: &'a [f64],
}

/// What a step did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepReport {
    /// Whether a step was taken.
    pub accepted: bool,
    /// KL̄(θ, θ') measured on the batch (0 when no step was taken).
    pub kl: f64,
    /// L(θ') − L(θ) (0 when no step was taken).
    pub improvement: f64,
    /// Halvings of the full step before acceptance.
    pub backtracks: usize,
    /// |g|, the surrogate gradient's norm.
    pub grad_norm: f64,
}

/// x ≈ A⁻¹ b by at most `iters` conjugate-gradient iterations, stopping once |r|² < `tol`;
/// `apply(v, out)` writes A v for a symmetric positive definite A.
///
/// # Formula
/// x₀ = 0, r₀ = p₀ = b; α_k = r_kᵀr_k / p_kᵀAp_k, x ← x + α_k p_k, r ← r − α_k A p_k,
/// p ← r + (r_{k+1}ᵀr_{k+1} / r_kᵀr_k) p (Nocedal & Wright, Algorithm 5.2).
pub fn conjugate_gradient(
    mut apply: impl FnMut(&[f64], &mut [f64]),
    b: &[f64],
    iters: usize,
    tol: f64,
) -> Vec<f64> {
    let n = b.len();
    let mut x = vec![0.0; n];
    let mut r = b.to_vec();
    let mut p = b.to_vec();
    let mut ap = vec![0.0; n];
    let mut rr = dot(&r, &r);
    for _ in 0..iters {
        if rr < tol {
            break;
        }
        apply(&p, &mut ap);
        let pap = dot(&p, &ap);
        if pap.is_nan() || pap <= 0.0 {
            break;
        }
        let alpha = rr / pap;
        x.iter_mut().zip(&p).for_each(|(xi, pi)| *xi += alpha * pi);
        r.iter_mut()
            .zip(&ap)
            .for_each(|(ri, api)| *ri -= alpha * api);
        let next = dot(&r, &r);
        let beta = next / rr;
        p.iter_mut()
            .zip(&r)
            .for_each(|(pi, ri)| *pi = ri + beta * *pi);
        rr = next;
    }
    x
}

/// aᵀb.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The Fisher factors of a batch's states: F v = (1/N) Σ_t Σ_k u_{t,k} (u_{t,k}·v).
struct BatchFisher {
    factors: Vec<f64>,
    n: usize,
    states: usize,
}

impl BatchFisher {
    fn new<P: TrustRegionPolicy + ?Sized>(policy: &P, observations: &[Point]) -> Self {
        let mut factors = Vec::new();
        for s in observations {
            policy.fisher_factors(s, &mut factors);
        }
        BatchFisher {
            factors,
            n: policy.num_params(),
            states: observations.len().max(1),
        }
    }

    /// out = (F + δI) v.
    fn apply(&self, v: &[f64], damping: f64, out: &mut [f64]) {
        out.fill(0.0);
        for u in self.factors.chunks_exact(self.n) {
            let uv = dot(u, v);
            out.iter_mut().zip(u).for_each(|(o, ui)| *o += uv * ui);
        }
        let inv = 1.0 / self.states as f64;
        out.iter_mut()
            .zip(v)
            .for_each(|(o, x)| *o = *o * inv + damping * x);
    }
}

/// KL̄(θ, θ') over `observations`.
pub fn mean_kl(
    old: &dyn TrustRegionPolicy,
    new: &dyn TrustRegionPolicy,
    observations: &[Point],
) -> f64 {
    let total: f64 = observations.iter().map(|s| old.kl(new, s)).sum();
    total / observations.len().max(1) as f64
}

/// KL̄ of `policy` from the distributions `old` that θ had at `observations`.
fn kl_from<P: TrustRegionPolicy + ?Sized>(
    old: &[ActionDistribution],
    policy: &P,
    observations: &[Point],
) -> f64 {
    let total: f64 = old
        .iter()
        .zip(observations)
        .map(|(d, s)| d.kl(&policy.distribution(s)))
        .sum();
    total / observations.len().max(1) as f64
}

/// L(θ') with ratios against the log-probabilities `old_log_probs` of θ.
fn surrogate<P: TrustRegionPolicy + ?Sized>(
    policy: &P,
    batch: &SurrogateBatch<'_>,
    old: &[f64],
) -> f64 {
    let total: f64 = batch
        .observations
        .iter()
        .zip(batch.actions)
        .zip(batch.coefficients.iter().zip(old))
        .map(|((s, a), (c, lp))| (policy.log_prob(s, a) - lp).exp() * c)
        .sum();
    total / batch.observations.len().max(1) as f64
}

/// g = ∇L(θ) = (1/N) Σ_t c_t ∇ ln π_θ(a_t|s_t).
pub fn surrogate_gradient<P: TrustRegionPolicy + ?Sized>(
    policy: &P,
    batch: &SurrogateBatch<'_>,
) -> Vec<f64> {
    let n = policy.num_params();
    let mut g = vec![0.0; n];
    let mut score = vec![0.0; n];
    for ((s, a), c) in batch
        .observations
        .iter()
        .zip(batch.actions)
        .zip(batch.coefficients)
    {
        policy.grad_log_prob(s, a, &mut score);
        g.iter_mut().zip(&score).for_each(|(gi, si)| *gi += c * si);
    }
    let inv = 1.0 / batch.observations.len().max(1) as f64;
    g.iter_mut().for_each(|gi| *gi *= inv);
    g
}

/// One trust-region step of the module's formula on `policy`, in place.
///
/// # Errors
/// A usage error for invalid options; an internal error when the batch's columns differ in
/// length.
pub fn trust_region_step<P: TrustRegionPolicy + ?Sized>(
    policy: &mut P,
    batch: &SurrogateBatch<'_>,
    options: &TrustRegionOptions,
) -> Result<StepReport> {
    options.validate()?;
    let n = batch.observations.len();
    if batch.actions.len() != n || batch.coefficients.len() != n {
        return Err(Error::Internal(format!(
            "a surrogate batch of {n} observations, {} actions and {} coefficients",
            batch.actions.len(),
            batch.coefficients.len()
        )));
    }
    let g = surrogate_gradient(policy, batch);
    let grad_norm = dot(&g, &g).sqrt();
    let report = StepReport {
        grad_norm,
        ..StepReport::default()
    };
    if grad_norm.is_nan() || grad_norm <= 0.0 || grad_norm.is_infinite() {
        return Ok(report);
    }
    let fisher = BatchFisher::new(policy, batch.observations);
    let apply = |v: &[f64], out: &mut [f64]| fisher.apply(v, options.cg_damping, out);
    let x = conjugate_gradient(apply, &g, options.cg_iters, 1e-10);
    let mut fx = vec![0.0; x.len()];
    fisher.apply(&x, options.cg_damping, &mut fx);
    let shs = dot(&x, &fx);
    if shs.is_nan() || shs <= 0.0 || shs.is_infinite() {
        return Ok(report);
    }
    let scale = (2.0 * options.max_kl / shs).sqrt();
    let theta = policy.params();
    let old_log_probs: Vec<f64> = batch
        .observations
        .iter()
        .zip(batch.actions)
        .map(|(s, a)| policy.log_prob(s, a))
        .collect();
    let old: Vec<ActionDistribution> = batch
        .observations
        .iter()
        .map(|s| policy.distribution(s))
        .collect();
    let before = surrogate(policy, batch, &old_log_probs);
    let mut fraction = 1.0;
    for k in 0..options.backtracks {
        let step: Vec<f64> = theta
            .iter()
            .zip(&x)
            .map(|(t, xi)| t + fraction * scale * xi)
            .collect();
        policy.set_params(&step);
        let kl = kl_from(&old, &*policy, batch.observations);
        let improvement = surrogate(&*policy, batch, &old_log_probs) - before;
        if kl <= options.max_kl && improvement > 0.0 {
            return Ok(StepReport {
                accepted: true,
                kl,
                improvement,
                backtracks: k,
                grad_norm,
            });
        }
        fraction *= 0.5;
    }
    policy.set_params(&theta);
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::cartpole::CartPole;
    use crate::domains::env::Environment;
    use crate::learn::rollout::rollouts;
    use crate::policies::Policy;
    use crate::policies::features::FeatureMap;
    use crate::policies::linear_softmax::LinearSoftmaxPolicy;

    #[test]
    fn conjugate_gradient_solves_a_small_fisher_system() {
        // F = Σ_k u_k u_kᵀ + 0.1 I for u_1 = (1, 2, 0), u_2 = (0, 1, −1), u_3 = (1, 0, 1):
        // F = [[2.1, 2, 1], [2, 5.1, −1], [1, −1, 2.1]]; 3 iterations solve a 3×3 system.
        let f = [2.1, 2.0, 1.0, 2.0, 5.1, -1.0, 1.0, -1.0, 2.1];
        let apply = |v: &[f64], out: &mut [f64]| {
            for (o, row) in out.iter_mut().zip(f.chunks_exact(3)) {
                *o = dot(row, v);
            }
        };
        let b = [1.0, -2.0, 0.5];
        let x = conjugate_gradient(apply, &b, 10, 1e-24);
        for (i, (row, bi)) in f.chunks_exact(3).zip(b).enumerate() {
            let fx = dot(row, &x);
            assert!((fx - bi).abs() < 1e-10, "row {i}: {fx} vs {bi}");
        }
    }

    fn cartpole_batch(policy: &LinearSoftmaxPolicy) -> (Vec<Point>, Vec<Point>, Vec<f64>) {
        let env = CartPole::default();
        let episodes = rollouts(&env, policy, 25, 7, 0, 40);
        let (mut s, mut a, mut c) = (Vec::new(), Vec::new(), Vec::new());
        for e in &episodes {
            let g = e.discounted_return(env.info().gamma);
            s.extend(e.observations.iter().cloned());
            a.extend(e.actions.iter().cloned());
            c.extend(std::iter::repeat_n(g, e.rewards.len()));
        }
        (s, a, c)
    }

    #[test]
    fn the_step_respects_its_kl_bound_and_improves_the_surrogate() {
        for max_kl in [1e-4, 1e-3, 1e-2, 1e-1] {
            let mut p = LinearSoftmaxPolicy::uniform(FeatureMap::identity(4), 2, 1.0).unwrap();
            let (s, a, c) = cartpole_batch(&p);
            let batch = SurrogateBatch {
                observations: &s,
                actions: &a,
                coefficients: &c,
            };
            let old = p.clone();
            let report =
                trust_region_step(&mut p, &batch, &TrustRegionOptions::with_max_kl(max_kl))
                    .unwrap();
            assert!(report.accepted, "ε = {max_kl}: {report:?}");
            let kl = mean_kl(&old, &p, &s);
            assert!(kl <= max_kl, "ε = {max_kl}: KL {kl}");
            assert_eq!(kl, report.kl);
            // The quadratic model is tight for small steps: the first try lands near ε.
            assert!(
                kl > 0.25 * max_kl,
                "ε = {max_kl}: KL {kl} far inside the bound"
            );
            assert!(report.improvement > 0.0);
            assert_ne!(old.params(), p.params());
        }
    }

    #[test]
    fn a_zero_gradient_takes_no_step() {
        let mut p = LinearSoftmaxPolicy::uniform(FeatureMap::identity(4), 2, 1.0).unwrap();
        let (s, a, _) = cartpole_batch(&p);
        let zeros = vec![0.0; s.len()];
        let batch = SurrogateBatch {
            observations: &s,
            actions: &a,
            coefficients: &zeros,
        };
        let report =
            trust_region_step(&mut p, &batch, &TrustRegionOptions::with_max_kl(0.01)).unwrap();
        assert!(!report.accepted);
        assert!(p.params().iter().all(|&t| t == 0.0));
    }
}
