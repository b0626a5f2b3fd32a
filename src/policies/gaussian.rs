//! Gaussian policy with a mean linear in features and a state-independent diagonal standard
//! deviation (the linear-Gaussian policies of the Linear Dynamical System, Sections 5.5.2.3 and
//! 6.5, Appendix D: "linear in a second order polynomial transform of the state features").
//!
//! # Formula
//! A ~ N(μ(s), diag(σ²)) over ℝ^D with μ(s) = W φ(s) (W ∈ ℝ^{D×F}, the bias through the
//! constant feature of φ) and σ_j = exp(λ_j), λ = `log_std`:
//! ln π(a|s) = Σ_j [ −(a_j − μ_j(s))² / (2σ_j²) − λ_j − ½ ln 2π ],
//! ∂ ln π / ∂W_{jk} = (a_j − μ_j(s)) / σ_j² · φ_k(s),
//! ∂ ln π / ∂λ_j = (a_j − μ_j(s))² / σ_j² − 1.
//! θ = (W row-major, λ) when the standard deviation is learned, θ = W when it is fixed
//! (`learn_std = false`: λ stays as constructed, e.g. the fixed σ = 0.5 and 0.6 of π_e and π_b in
//! Appendix D).
//!
//! # Example
//! ```
//! use ripe::domains::env::Point;
//! use ripe::policies::Policy;
//! use ripe::policies::features::FeatureMap;
//! use ripe::policies::gaussian::GaussianLinearPolicy;
//!
//! // μ(s) = 1 + 2s, σ = 1: at s = 0.5, μ = 2, and π(2|s) = 1/√(2π).
//! let p = GaussianLinearPolicy::new(FeatureMap::identity(1), &[vec![1.0, 2.0]], &[0.0], true)?;
//! let density = p.prob(&Point::Vector(vec![0.5]), &Point::Vector(vec![2.0]));
//! assert!((density - 1.0 / (2.0 * std::f64::consts::PI).sqrt()).abs() < 1e-15);
//! # Ok::<(), String>(())
//! ```

use super::features::{Encoded, FeatureMap};
use super::scratch::with_scratch;
use super::{PairedSampler, Policy, separate_sampler};
use crate::domains::env::{EnvRng, Point, Space};
use crate::domains::noise::normal_pair;
use crate::policy::PolicySpec;

/// ½ ln 2π.
const HALF_LN_TAU: f64 = 0.918_938_533_204_672_8;

/// A diagonal normal's scale: λ = ln σ and what the density needs from it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct DiagNormal {
    log_std: Vec<f64>,
    std: Vec<f64>,
    inv_var: Vec<f64>,
    /// Σ_j λ_j + D ½ ln 2π.
    log_norm: f64,
}

impl DiagNormal {
    /// # Errors
    /// A description of an empty or non-finite `log_std`.
    pub(crate) fn new(log_std: &[f64]) -> Result<Self, String> {
        if log_std.is_empty() {
            return Err("log_std is empty: the actions need at least one coordinate".into());
        }
        if let Some(j) = log_std.iter().position(|x| !x.is_finite()) {
            return Err(format!("log_std[{j}] = {} is not finite", log_std[j]));
        }
        let mut n = DiagNormal {
            log_std: log_std.to_vec(),
            std: Vec::new(),
            inv_var: Vec::new(),
            log_norm: 0.0,
        };
        n.refresh();
        Ok(n)
    }

    /// [`DiagNormal::new`] for an action of exactly `dim` coordinates, `policy` naming what
    /// commands them in the error.
    ///
    /// # Errors
    /// As [`DiagNormal::new`], and a description of a `log_std` of another length.
    pub(crate) fn of_dim(log_std: &[f64], dim: usize, policy: &str) -> Result<Self, String> {
        let noise = DiagNormal::new(log_std)?;
        if noise.dim() != dim {
            return Err(format!(
                "log_std has {} entries, {policy} commands {dim} joints",
                noise.dim()
            ));
        }
        Ok(noise)
    }

    fn refresh(&mut self) {
        self.std = self.log_std.iter().map(|l| l.exp()).collect();
        self.inv_var = self.log_std.iter().map(|l| (-2.0 * l).exp()).collect();
        self.log_norm = self.log_std.iter().sum::<f64>() + self.log_std.len() as f64 * HALF_LN_TAU;
    }

    pub(crate) fn dim(&self) -> usize {
        self.log_std.len()
    }

    pub(crate) fn log_std(&self) -> &[f64] {
        &self.log_std
    }

    pub(crate) fn set_log_std(&mut self, log_std: &[f64]) {
        self.log_std.copy_from_slice(log_std);
        self.refresh();
    }

    /// ln N(a; μ, diag σ²).
    #[inline]
    pub(crate) fn log_density(&self, a: &[f64], mu: &[f64]) -> f64 {
        let mut q = 0.0;
        for ((&x, &m), &iv) in a.iter().zip(mu).zip(&self.inv_var) {
            let d = x - m;
            q += d * d * iv;
        }
        -0.5 * q - self.log_norm
    }

    /// Overwrites `mu` with ∂ ln N / ∂μ = (a − μ) / σ², and writes ∂ ln N / ∂λ into
    /// `grad_log_std` when given.
    #[inline]
    pub(crate) fn grad(&self, a: &[f64], mu: &mut [f64], grad_log_std: Option<&mut [f64]>) {
        for ((m, &x), &iv) in mu.iter_mut().zip(a).zip(&self.inv_var) {
            *m = (x - *m) * iv;
        }
        if let Some(g) = grad_log_std {
            // (a − μ)² / σ² − 1 = ((a − μ)/σ²)² σ² − 1.
            for ((g, &gm), &iv) in g.iter_mut().zip(mu.iter()).zip(&self.inv_var) {
                *g = gm * gm / iv - 1.0;
            }
        }
    }

    /// Adds σ ⊙ Z, Z ~ N(0, I), to the mean in `x`.
    #[inline]
    pub(crate) fn add_noise(&self, x: &mut [f64], rng: &mut EnvRng) {
        let mut xs = x.chunks_exact_mut(2);
        let mut ss = self.std.chunks_exact(2);
        for (xp, sp) in (&mut xs).zip(&mut ss) {
            let (z0, z1) = normal_pair(rng);
            xp[0] += sp[0] * z0;
            xp[1] += sp[1] * z1;
        }
        if let ([x], [s]) = (xs.into_remainder(), ss.remainder()) {
            *x += s * normal_pair(rng).0;
        }
    }
}

/// Draws A = μ + σ ⊙ Z into `out`, with μ written by `mean`, and returns its density
/// N(A; μ, diag σ²) — computed as [`Policy::prob`] computes it, so the two agree to the bit.
pub(crate) fn sample_gaussian(
    noise: &DiagNormal,
    out: &mut Point,
    rng: &mut EnvRng,
    mean: impl FnOnce(&mut [f64]) -> bool,
) -> f64 {
    draw_gaussian(noise, out, rng, mean, |_, _| ()).0
}

/// The sampler of [`Policy::paired_sampler`] for two Gaussian policies of the same mean:
/// `mean(s, μ)` writes μ(s) and says whether it could read s; `other` is the second policy's
/// noise. Its density of A is N(A; μ, diag σ'²), computed as its [`Policy::prob`] computes
/// it; where the mean cannot read s, `other` itself is asked.
pub(crate) fn shared_mean_sampler<'a>(
    noise: &'a DiagNormal,
    other_noise: DiagNormal,
    other: &'a dyn Policy,
    mean: impl Fn(&Point, &mut [f64]) -> bool + 'a,
) -> PairedSampler<'a> {
    Box::new(move |observation, rng, out| {
        let mut read = false;
        let (p, q) = draw_gaussian(
            noise,
            out,
            rng,
            |x| {
                read = mean(observation, x);
                read
            },
            |a, mu| other_noise.log_density(a, mu).exp(),
        );
        (
            p,
            if read {
                q
            } else {
                other.prob(observation, out)
            },
        )
    })
}

/// Action lengths up to this keep the copy of μ on the stack while sampling.
const STACK_DIM: usize = 8;

/// Draws A = μ + σ ⊙ Z into `out` and returns N(A; μ, diag σ²) and `then(A, μ)`.
#[inline]
fn draw_gaussian<R>(
    noise: &DiagNormal,
    out: &mut Point,
    rng: &mut EnvRng,
    mean: impl FnOnce(&mut [f64]) -> bool,
    then: impl FnOnce(&[f64], &[f64]) -> R,
) -> (f64, R) {
    let x = out.vector_mut(noise.dim());
    mean(x);
    let mut stack = [0.0; STACK_DIM];
    let mut heap = Vec::new();
    let mu = if x.len() <= STACK_DIM {
        &mut stack[..x.len()]
    } else {
        heap.resize(x.len(), 0.0);
        &mut heap[..]
    };
    mu.copy_from_slice(x);
    noise.add_noise(x, rng);
    (noise.log_density(x, mu).exp(), then(x, mu))
}

/// Whether `a` and `b` hold the same numbers, bit for bit.
pub(crate) fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// A ~ N(W φ(s), diag(exp(2λ))).
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianLinearPolicy {
    features: FeatureMap,
    /// W, row-major: `weights[j * F + k]`.
    weights: Vec<f64>,
    noise: DiagNormal,
    learn_std: bool,
}

impl GaussianLinearPolicy {
    /// The policy of weight rows `weights[j]` (μ_j(s) = `weights[j]`·φ(s), each of length F) and
    /// λ = `log_std` (one per action coordinate); `learn_std` makes λ part of θ.
    ///
    /// # Errors
    /// A description of: a number of rows other than `log_std.len()`, a row whose length is not
    /// the number of features, a non-finite weight, or an empty or non-finite `log_std`.
    pub fn new(
        features: FeatureMap,
        weights: &[Vec<f64>],
        log_std: &[f64],
        learn_std: bool,
    ) -> Result<Self, String> {
        let mut p = GaussianLinearPolicy::zeros(features, log_std, learn_std)?;
        let f = p.features.num_features();
        if weights.len() != log_std.len() {
            return Err(format!(
                "weights has {} rows, log_std has {} entries: one each per action coordinate",
                weights.len(),
                log_std.len()
            ));
        }
        if let Some(j) = weights.iter().position(|row| row.len() != f) {
            return Err(format!(
                "weights[{j}] has {} entries, the features have {f}",
                weights[j].len()
            ));
        }
        p.weights = weights.concat();
        if let Some(i) = p.weights.iter().position(|w| !w.is_finite()) {
            return Err(format!(
                "weights[{}][{}] = {} is not finite",
                i / f,
                i % f,
                p.weights[i]
            ));
        }
        Ok(p)
    }

    /// The policy with μ(s) = 0.
    ///
    /// # Errors
    /// A description of an empty or non-finite `log_std`.
    pub fn zeros(features: FeatureMap, log_std: &[f64], learn_std: bool) -> Result<Self, String> {
        let noise = DiagNormal::new(log_std)?;
        let weights = vec![0.0; noise.dim() * features.num_features()];
        Ok(GaussianLinearPolicy {
            features,
            weights,
            noise,
            learn_std,
        })
    }

    /// φ.
    pub fn features(&self) -> &FeatureMap {
        &self.features
    }

    /// D, the length of an action.
    pub fn action_dim(&self) -> usize {
        self.noise.dim()
    }

    /// λ = ln σ.
    pub fn log_std(&self) -> &[f64] {
        self.noise.log_std()
    }

    /// Whether λ is part of θ.
    pub fn learns_std(&self) -> bool {
        self.learn_std
    }

    /// Writes μ(s) into `out` (`out.len() == action_dim()`); false, with NaN written, when the
    /// observation does not fit the features.
    pub fn mean(&self, observation: &Point, out: &mut [f64]) -> bool {
        with_scratch(self.features.num_features(), |phi| {
            let enc = self.features.encode(observation, phi);
            self.features.matvec(enc, phi, &self.weights, out);
            enc != Encoded::Invalid
        })
    }

    fn action<'a>(&self, action: &'a Point) -> Option<&'a [f64]> {
        action.as_vector().filter(|a| a.len() == self.noise.dim())
    }
}

impl Policy for GaussianLinearPolicy {
    fn num_params(&self) -> usize {
        self.weights.len() + if self.learn_std { self.noise.dim() } else { 0 }
    }

    fn params(&self) -> Vec<f64> {
        let mut p = self.weights.clone();
        if self.learn_std {
            p.extend_from_slice(self.noise.log_std());
        }
        p
    }

    fn set_params(&mut self, params: &[f64]) {
        let (w, l) = params.split_at(self.weights.len());
        self.weights.copy_from_slice(w);
        if self.learn_std {
            self.noise.set_log_std(l);
        }
    }

    fn prob(&self, observation: &Point, action: &Point) -> f64 {
        self.log_prob(observation, action).exp()
    }

    fn log_prob(&self, observation: &Point, action: &Point) -> f64 {
        let Some(a) = self.action(action) else {
            return f64::NAN;
        };
        let nf = self.features.num_features();
        with_scratch(nf + a.len(), |buf| {
            let (phi, mu) = buf.split_at_mut(nf);
            let enc = self.features.encode(observation, phi);
            self.features.matvec(enc, phi, &self.weights, mu);
            self.noise.log_density(a, mu)
        })
    }

    fn grad_log_prob(&self, observation: &Point, action: &Point, grad: &mut [f64]) {
        let Some(a) = self.action(action) else {
            grad.fill(f64::NAN);
            return;
        };
        let nf = self.features.num_features();
        with_scratch(nf + a.len(), |buf| {
            let (phi, mu) = buf.split_at_mut(nf);
            let enc = self.features.encode(observation, phi);
            self.features.matvec(enc, phi, &self.weights, mu);
            let (gw, gl) = grad.split_at_mut(self.weights.len());
            self.noise.grad(a, mu, self.learn_std.then_some(gl));
            self.features.outer(enc, phi, mu, gw);
        });
    }

    fn sample(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point) {
        sample_gaussian(&self.noise, out, rng, |x| self.mean(observation, x));
    }

    fn sample_with_prob(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point) -> f64 {
        sample_gaussian(&self.noise, out, rng, |x| self.mean(observation, x))
    }

    fn paired_sampler<'a>(&'a self, other: &'a dyn Policy) -> PairedSampler<'a> {
        // The same features and weights (π_b a wider copy of π_e): one mean for both.
        match other.to_spec() {
            PolicySpec::GaussianLinear {
                features,
                weights,
                log_std,
                ..
            } if features == *self.features.spec()
                && same_bits(&weights.concat(), &self.weights) =>
            {
                match DiagNormal::new(&log_std) {
                    Ok(other_noise) => {
                        shared_mean_sampler(&self.noise, other_noise, other, |s, x| self.mean(s, x))
                    }
                    Err(_) => separate_sampler(self, other),
                }
            }
            _ => separate_sampler(self, other),
        }
    }

    fn to_spec(&self) -> PolicySpec {
        PolicySpec::GaussianLinear {
            features: self.features.spec().clone(),
            weights: self
                .weights
                .chunks(self.features.num_features())
                .map(<[f64]>::to_vec)
                .collect(),
            log_std: self.noise.log_std().to_vec(),
            learn_std: self.learn_std,
        }
    }

    fn check_spaces(&self, observation: &Space, action: &Space) -> Result<(), String> {
        self.features.check_space(observation)?;
        check_box(action, self.noise.dim())
    }
}

/// Whether `space` is a box of `dim` coordinates.
pub(crate) fn check_box(space: &Space, dim: usize) -> Result<(), String> {
    match space {
        Space::Box { low, .. } if low.len() == dim => Ok(()),
        other => Err(format!(
            "the policy's actions are vectors of {dim} reals, the action space is {other:?}"
        )),
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::policies::features::FeatureSpec;
    use crate::policies::test_support::{
        assert_gaussian_samples, assert_gradient_matches, random_vec,
    };

    fn random_policy(
        spec: FeatureSpec,
        dim: usize,
        learn_std: bool,
        rng: &mut EnvRng,
    ) -> GaussianLinearPolicy {
        let log_std = random_vec(rng, dim, 0.5);
        let mut p =
            GaussianLinearPolicy::zeros(FeatureMap::new(&spec).unwrap(), &log_std, learn_std)
                .unwrap();
        let theta = random_vec(rng, p.num_params(), 1.0);
        p.set_params(&theta);
        p
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let mut rng = EnvRng::seed_from_u64(11);
        for (spec, obs) in [
            (
                FeatureSpec::Polynomial { dim: 2, degree: 2 },
                Point::Vector(vec![0.3, -1.2]),
            ),
            (
                FeatureSpec::Identity { dim: 3 },
                Point::Vector(vec![2.0, -0.5, 0.1]),
            ),
            (FeatureSpec::OneHot { n: 4 }, Point::Discrete(2)),
        ] {
            for learn_std in [true, false] {
                let mut p = random_policy(spec.clone(), 2, learn_std, &mut rng);
                for _ in 0..3 {
                    let a = Point::Vector(random_vec(&mut rng, 2, 1.5));
                    assert_gradient_matches(&mut p, &obs, &a, 1e-8);
                }
            }
        }
    }

    #[test]
    fn density_matches_the_closed_form() {
        // μ(s) = (0.5 + s_1 − s_2, −1 + 2 s_2), σ = (e^{0.2}, e^{−0.3}) at s = (0.4, 1.5):
        // μ = (−0.6, 2.0).
        let p = GaussianLinearPolicy::new(
            FeatureMap::identity(2),
            &[vec![0.5, 1.0, -1.0], vec![-1.0, 0.0, 2.0]],
            &[0.2, -0.3],
            true,
        )
        .unwrap();
        let s = Point::Vector(vec![0.4, 1.5]);
        let a = [0.1, 2.5];
        let mut mu = [0.0; 2];
        assert!(p.mean(&s, &mut mu));
        assert!(
            (mu[0] + 0.6).abs() < 1e-15 && (mu[1] - 2.0).abs() < 1e-15,
            "{mu:?}"
        );
        let normal = |x: f64, m: f64, sd: f64| {
            (-(x - m) * (x - m) / (2.0 * sd * sd)).exp()
                / (sd * (2.0 * std::f64::consts::PI).sqrt())
        };
        let expected = normal(a[0], -0.6, 0.2f64.exp()) * normal(a[1], 2.0, (-0.3f64).exp());
        let got = p.prob(&s, &Point::Vector(a.to_vec()));
        assert!(
            (got - expected).abs() < 1e-14 * expected,
            "{got} vs {expected}"
        );
        // A wrong-length action or observation has no density.
        assert!(p.prob(&s, &Point::Vector(vec![0.0])).is_nan());
        assert!(
            p.prob(&Point::Vector(vec![0.0]), &Point::Vector(a.to_vec()))
                .is_nan()
        );
    }

    #[test]
    fn one_dimensional_density_integrates_to_one() {
        let p =
            GaussianLinearPolicy::new(FeatureMap::identity(1), &[vec![0.3, -0.8]], &[-0.4], true)
                .unwrap();
        let s = Point::Vector(vec![1.1]);
        // μ = 0.3 − 0.8·1.1 = −0.58, σ = e^{−0.4} ≈ 0.67: the trapezoid rule over −0.5 ± 8
        // (beyond ±11σ).
        let (lo, hi, n) = (-0.5 - 8.0, -0.5 + 8.0, 20_000);
        let h = (hi - lo) / f64::from(n);
        let total: f64 = (0..=n)
            .map(|i| {
                let w = if i == 0 || i == n { 0.5 } else { 1.0 };
                w * p.prob(&s, &Point::Vector(vec![lo + h * f64::from(i)]))
            })
            .sum::<f64>()
            * h;
        assert!((total - 1.0).abs() < 1e-10, "{total}");
    }

    #[test]
    fn samples_have_the_policy_mean_and_std() {
        let mut rng = EnvRng::seed_from_u64(12);
        let p = random_policy(
            FeatureSpec::Polynomial { dim: 2, degree: 2 },
            3,
            true,
            &mut rng,
        );
        let s = Point::Vector(vec![0.7, -0.2]);
        let mut mu = [0.0; 3];
        p.mean(&s, &mut mu);
        let sd: Vec<f64> = p.log_std().iter().map(|l| l.exp()).collect();
        assert_gaussian_samples(&p, &s, &mu, &sd);
    }

    #[test]
    fn fixed_std_is_not_a_parameter() {
        let p =
            GaussianLinearPolicy::zeros(FeatureMap::identity(2), &[0.5f64.ln()], false).unwrap();
        assert_eq!(p.num_params(), 3);
        let mut q =
            GaussianLinearPolicy::zeros(FeatureMap::identity(2), &[0.5f64.ln()], true).unwrap();
        assert_eq!(q.num_params(), 4);
        q.set_params(&[0.0, 0.0, 0.0, 0.0]);
        assert_eq!(q.log_std(), &[0.0]);
    }

    #[test]
    fn invalid_construction_is_rejected() {
        let f = FeatureMap::identity(1);
        assert!(GaussianLinearPolicy::new(f.clone(), &[vec![0.0, 0.0]], &[], true).is_err());
        assert!(
            GaussianLinearPolicy::new(f.clone(), &[vec![0.0, 0.0]], &[0.0, 0.0], true).is_err()
        );
        assert!(GaussianLinearPolicy::new(f.clone(), &[vec![0.0]], &[0.0], true).is_err());
        assert!(
            GaussianLinearPolicy::new(f.clone(), &[vec![0.0, f64::INFINITY]], &[0.0], true)
                .is_err()
        );
        assert!(GaussianLinearPolicy::new(f, &[vec![0.0, 0.0]], &[f64::NAN], true).is_err());
    }

    #[test]
    fn spaces_are_checked() {
        let p = GaussianLinearPolicy::zeros(FeatureMap::identity(2), &[0.0, 0.0], true).unwrap();
        assert!(
            p.check_spaces(&Space::unbounded(2), &Space::unbounded(2))
                .is_ok()
        );
        assert!(
            p.check_spaces(&Space::unbounded(2), &Space::unbounded(1))
                .is_err()
        );
        assert!(
            p.check_spaces(&Space::unbounded(2), &Space::Discrete { n: 2 })
                .is_err()
        );
    }
}
