//! Checks every policy's tests share: gradients against central finite differences and Gaussian
//! samples against their mean and standard deviation.

use rand::{RngExt, SeedableRng};

use super::Policy;
use crate::domains::env::{EnvRng, Point};

/// n values uniform on (−scale, scale).
pub(crate) fn random_vec(rng: &mut EnvRng, n: usize, scale: f64) -> Vec<f64> {
    (0..n)
        .map(|_| scale * (2.0 * rng.random::<f64>() - 1.0))
        .collect()
}

/// ∂ ln π(a|s)/∂θ_k against (ln π(θ + h e_k) − ln π(θ − h e_k)) / 2h, h = 1e-6, for every k:
/// |numeric − exact| ≤ `tol` · max(1, |exact|). The truncation error is O(h²) and the rounding
/// error about ε |ln π| / h ≈ 1e-10 |ln π|, so 1e-8 leaves room for |ln π| up to ~100.
pub(crate) fn assert_gradient_matches(p: &mut dyn Policy, s: &Point, a: &Point, tol: f64) {
    let mut grad = vec![0.0; p.num_params()];
    p.grad_log_prob(s, a, &mut grad);
    let theta = p.params();
    assert_eq!(theta.len(), grad.len());
    let h = 1e-6;
    let mut t = theta.clone();
    for k in 0..theta.len() {
        t[k] = theta[k] + h;
        p.set_params(&t);
        let up = p.log_prob(s, a);
        t[k] = theta[k] - h;
        p.set_params(&t);
        let down = p.log_prob(s, a);
        t[k] = theta[k];
        let numeric = (up - down) / (2.0 * h);
        assert!(
            (numeric - grad[k]).abs() <= tol * grad[k].abs().max(1.0),
            "θ[{k}] at s = {s:?}, a = {a:?}: numeric {numeric} vs exact {}",
            grad[k]
        );
    }
    p.set_params(&theta);
    assert_eq!(p.params(), theta);
}

/// Draws 200 000 actions at `s` and checks, per coordinate, the sample mean within 4 standard
/// errors (σ/√n) of μ and the sample standard deviation within 4 standard errors (≈ σ/√(2n)) of
/// σ, the correlation of coordinates 0 and 1 within 4/√n of 0, and that a seed fixes the draws.
pub(crate) fn assert_gaussian_samples(p: &dyn Policy, s: &Point, mu: &[f64], sd: &[f64]) {
    let n = 200_000;
    let d = mu.len();
    let draw = |seed: u64, count: usize| {
        let mut rng = EnvRng::seed_from_u64(seed);
        let mut out = Point::Vector(vec![0.0; d]);
        let mut all = Vec::with_capacity(count * d);
        for _ in 0..count {
            p.sample(s, &mut rng, &mut out);
            all.extend_from_slice(out.as_vector().unwrap());
        }
        all
    };
    let x = draw(41, n);
    assert_eq!(draw(41, 100), x[..100 * d]);
    assert_ne!(draw(42, 100), x[..100 * d]);
    let nf = n as f64;
    let mean: Vec<f64> = (0..d)
        .map(|j| x.iter().skip(j).step_by(d).sum::<f64>() / nf)
        .collect();
    for j in 0..d {
        let var = x
            .iter()
            .skip(j)
            .step_by(d)
            .map(|v| (v - mean[j]).powi(2))
            .sum::<f64>()
            / (nf - 1.0);
        let (m_se, s_se) = (sd[j] / nf.sqrt(), sd[j] / (2.0 * nf).sqrt());
        assert!(
            (mean[j] - mu[j]).abs() < 4.0 * m_se,
            "mean[{j}] {} vs μ {}",
            mean[j],
            mu[j]
        );
        assert!(
            (var.sqrt() - sd[j]).abs() < 4.0 * s_se,
            "std[{j}] {} vs σ {}",
            var.sqrt(),
            sd[j]
        );
    }
    if d >= 2 {
        let cov = x
            .chunks(d)
            .map(|v| (v[0] - mean[0]) * (v[1] - mean[1]))
            .sum::<f64>()
            / nf;
        let corr = cov / (sd[0] * sd[1]);
        assert!(corr.abs() < 4.0 / nf.sqrt(), "correlation {corr}");
    }
}
