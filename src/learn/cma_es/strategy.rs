//! One run of CMA-ES as a state with `ask` (sample λ candidates) and `tell` (rank them and
//! adapt the mean, the step size and the covariance matrix), following Hansen's tutorial.
//!
//! # Formula
//! N. Hansen, *The CMA Evolution Strategy: A Tutorial* (arXiv:1604.00772, 2016), Section 4 and
//! Appendix A, with positive recombination weights only (w_i = 0 for i > μ, the tutorial's
//! "default" without active covariance updates). n parameters, λ candidates, μ = ⌊λ/2⌋:
//! - w'_i = ln((λ + 1)/2) − ln i, w_i = w'_i / Σ_{j≤μ} w'_j; μ_eff = 1 / Σ w_i²;
//! - c_σ = (μ_eff + 2)/(n + μ_eff + 5), d_σ = 1 + 2 max(0, √((μ_eff − 1)/(n + 1)) − 1) + c_σ;
//! - c_c = (4 + μ_eff/n)/(n + 4 + 2μ_eff/n), c_1 = 2/((n + 1.3)² + μ_eff),
//!   c_μ = min(1 − c_1, 2(μ_eff − 2 + 1/μ_eff)/((n + 2)² + μ_eff));
//! - E‖N(0, I)‖ ≈ √n (1 − 1/(4n) + 1/(21n²)).
//!
//! Generation g: z_k ~ N(0, I), y_k = B D z_k, x_k = m + σ y_k (k = 1..λ, eq. 38–40); with
//! the candidates ranked by f, ⟨y⟩_w = Σ_{i≤μ} w_i y_{i:λ} and
//! - m ← m + σ ⟨y⟩_w (eq. 41, c_m = 1),
//! - p_σ ← (1 − c_σ) p_σ + √(c_σ(2 − c_σ) μ_eff) C^{−½} ⟨y⟩_w (eq. 43),
//! - σ ← σ exp((c_σ/d_σ)(‖p_σ‖/E‖N(0, I)‖ − 1)) (eq. 44),
//! - h_σ = 1 if ‖p_σ‖/√(1 − (1 − c_σ)^{2(g+1)}) < (1.4 + 2/(n + 1)) E‖N(0, I)‖, else 0,
//! - p_c ← (1 − c_c) p_c + h_σ √(c_c(2 − c_c) μ_eff) ⟨y⟩_w (eq. 45),
//! - C ← (1 + c_1 δ(h_σ) − c_1 − c_μ) C + c_1 p_c p_cᵀ + c_μ Σ_{i≤μ} w_i y_{i:λ} y_{i:λ}ᵀ
//!   with δ(h_σ) = (1 − h_σ) c_c (2 − c_c) (eq. 47 and Appendix A);
//!
//! then C = B D² Bᵀ by faer's symmetric eigendecomposition, every generation.
//!
//! Sampling draws from one stream per (seed, restart, generation), so the candidates of a
//! generation do not depend on how they are evaluated.

use faer::{Mat, Side};

use crate::domains::noise::fill_normal;
use crate::domains::sample::episode_rng;
use crate::error::{Error, Result};

/// The smallest eigenvalue kept in D² (relative to the largest), so C^{−½} stays finite.
const MIN_EIGEN_RATIO: f64 = 1e-20;

/// The strategy parameters of Appendix A for n parameters and λ candidates.
#[derive(Debug, Clone, PartialEq)]
pub struct StrategyParameters {
    /// λ.
    pub lambda: usize,
    /// μ.
    pub mu: usize,
    /// w_1 ≥ … ≥ w_μ > 0, summing to 1.
    pub weights: Vec<f64>,
    /// μ_eff.
    pub mu_eff: f64,
    /// c_σ.
    pub c_sigma: f64,
    /// d_σ.
    pub d_sigma: f64,
    /// c_c.
    pub c_c: f64,
    /// c_1.
    pub c_1: f64,
    /// c_μ.
    pub c_mu: f64,
    /// E‖N(0, I)‖.
    pub chi_n: f64,
}

impl StrategyParameters {
    /// The defaults for `n` parameters and `lambda` candidates (module docs).
    ///
    /// # Errors
    /// A usage error for n = 0 or λ < 2.
    pub fn new(n: usize, lambda: usize) -> Result<Self> {
        if n == 0 || lambda < 2 {
            return Err(Error::usage(format!(
                "CMA-ES needs at least one parameter and two candidates (n = {n}, λ = {lambda})"
            )));
        }
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let total: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / total).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let nf = n as f64;
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let c_1 = 2.0 / ((nf + 1.3).powi(2) + mu_eff);
        let c_mu =
            (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + mu_eff));
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Ok(StrategyParameters {
            lambda,
            mu,
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n,
        })
    }

    /// The default λ = 4 + ⌊3 ln n⌋.
    pub fn default_lambda(n: usize) -> usize {
        4 + (3.0 * (n.max(1) as f64).ln()).floor() as usize
    }
}

/// One generation's candidates: the steps y_k and the points x_k = m + σ y_k (both n long).
#[derive(Debug, Clone, PartialEq)]
pub struct Population {
    /// The generation they belong to.
    pub generation: u64,
    /// y_k.
    pub steps: Vec<Vec<f64>>,
    /// x_k, unbounded (the caller maps them into a box if it has one).
    pub points: Vec<Vec<f64>>,
}

/// The state of one CMA-ES run.
#[derive(Debug, Clone)]
pub struct Strategy {
    params: StrategyParameters,
    mean: Vec<f64>,
    sigma: f64,
    p_sigma: Vec<f64>,
    p_c: Vec<f64>,
    /// C, row-major n × n.
    cov: Vec<f64>,
    /// B, row-major: column j is the j-th eigenvector.
    basis: Vec<f64>,
    /// D: the square roots of C's eigenvalues.
    scales: Vec<f64>,
    generation: u64,
    seed: u64,
    stream: u64,
}

impl Strategy {
    /// A run from `mean` with step size `sigma`, C = I, drawing from the streams of `seed`
    /// numbered from `stream` (one per generation).
    ///
    /// # Errors
    /// A usage error for a non-finite mean, σ ≤ 0, or bad parameters.
    pub fn new(
        params: StrategyParameters,
        mean: Vec<f64>,
        sigma: f64,
        seed: u64,
        stream: u64,
    ) -> Result<Self> {
        let n = mean.len();
        if mean.iter().any(|m| !m.is_finite()) || !(sigma > 0.0 && sigma.is_finite()) {
            return Err(Error::usage(
                "CMA-ES needs a finite initial mean and a positive, finite step size",
            ));
        }
        let mut identity = vec![0.0; n * n];
        (0..n).for_each(|i| identity[i * n + i] = 1.0);
        Ok(Strategy {
            params,
            mean,
            sigma,
            p_sigma: vec![0.0; n],
            p_c: vec![0.0; n],
            cov: identity.clone(),
            basis: identity,
            scales: vec![1.0; n],
            generation: 0,
            seed,
            stream,
        })
    }

    /// n.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// The strategy parameters.
    pub fn parameters(&self) -> &StrategyParameters {
        &self.params
    }

    /// m.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// σ.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// p_c.
    pub fn evolution_path(&self) -> &[f64] {
        &self.p_c
    }

    /// C_ii.
    pub fn variance(&self, i: usize) -> f64 {
        self.cov[i * self.dim() + i]
    }

    /// max D / min D, the square root of C's condition number.
    pub fn axis_ratio(&self) -> f64 {
        let max = self.scales.iter().copied().fold(0.0, f64::max);
        let min = self.scales.iter().copied().fold(f64::INFINITY, f64::min);
        max / min
    }

    /// Generations told so far.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Samples this generation's λ candidates (eq. 38–40) from its own stream.
    pub fn ask(&self) -> Population {
        let n = self.dim();
        let mut rng = episode_rng(self.seed, self.stream + self.generation);
        let mut z = vec![0.0; n];
        let (mut steps, mut points) = (Vec::new(), Vec::new());
        for _ in 0..self.params.lambda {
            fill_normal(&mut rng, 1.0, &mut z);
            let dz: Vec<f64> = z.iter().zip(&self.scales).map(|(a, d)| a * d).collect();
            let y: Vec<f64> = (0..n)
                .map(|i| dot(&self.basis[i * n..(i + 1) * n], &dz))
                .collect();
            points.push(
                self.mean
                    .iter()
                    .zip(&y)
                    .map(|(m, v)| m + self.sigma * v)
                    .collect(),
            );
            steps.push(y);
        }
        Population {
            generation: self.generation,
            steps,
            points,
        }
    }

    /// Ranks `population` by `values` (lower is better; NaN ranks last, ties by index) and
    /// adapts m, σ, p_σ, p_c and C (eq. 41–47). Returns the ranking, best first.
    ///
    /// # Errors
    /// A usage error when `population` is not this generation's or `values` has another
    /// length; an internal error when the eigendecomposition fails.
    pub fn tell(&mut self, population: &Population, values: &[f64]) -> Result<Vec<usize>> {
        let n = self.dim();
        let p = &self.params;
        if population.generation != self.generation || values.len() != p.lambda {
            return Err(Error::usage(format!(
                "tell got {} values for generation {}, expected {} for generation {}",
                values.len(),
                population.generation,
                p.lambda,
                self.generation
            )));
        }
        let order = rank(values);
        let mut yw = vec![0.0; n];
        for (&w, &k) in p.weights.iter().zip(&order) {
            yw.iter_mut()
                .zip(&population.steps[k])
                .for_each(|(a, y)| *a += w * y);
        }
        self.mean
            .iter_mut()
            .zip(&yw)
            .for_each(|(m, y)| *m += self.sigma * y);
        // C^{−½} ⟨y⟩_w = B D⁻¹ Bᵀ ⟨y⟩_w.
        let bt_y: Vec<f64> = (0..n)
            .map(|j| (0..n).map(|i| self.basis[i * n + j] * yw[i]).sum::<f64>() / self.scales[j])
            .collect();
        let c_sig = (p.c_sigma * (2.0 - p.c_sigma) * p.mu_eff).sqrt();
        for i in 0..n {
            let w = dot(&self.basis[i * n..(i + 1) * n], &bt_y);
            self.p_sigma[i] = (1.0 - p.c_sigma) * self.p_sigma[i] + c_sig * w;
        }
        let norm = dot(&self.p_sigma, &self.p_sigma).sqrt();
        self.sigma *= ((p.c_sigma / p.d_sigma) * (norm / p.chi_n - 1.0)).exp();
        let decay = 1.0 - (1.0 - p.c_sigma).powf(2.0 * (self.generation + 1) as f64);
        let h_sigma = norm / decay.sqrt() < (1.4 + 2.0 / (n as f64 + 1.0)) * p.chi_n;
        let c_path = (p.c_c * (2.0 - p.c_c) * p.mu_eff).sqrt();
        let h = f64::from(u8::from(h_sigma));
        self.p_c
            .iter_mut()
            .zip(&yw)
            .for_each(|(pc, y)| *pc = (1.0 - p.c_c) * *pc + h * c_path * y);
        let delta = (1.0 - h) * p.c_c * (2.0 - p.c_c);
        let keep = 1.0 + p.c_1 * delta - p.c_1 - p.c_mu;
        for i in 0..n {
            for j in 0..=i {
                let rank_mu: f64 = p
                    .weights
                    .iter()
                    .zip(&order)
                    .map(|(w, &k)| w * population.steps[k][i] * population.steps[k][j])
                    .sum();
                let v = keep * self.cov[i * n + j]
                    + p.c_1 * self.p_c[i] * self.p_c[j]
                    + p.c_mu * rank_mu;
                self.cov[i * n + j] = v;
                self.cov[j * n + i] = v;
            }
        }
        self.decompose()?;
        self.generation += 1;
        Ok(order)
    }

    /// C = B D² Bᵀ.
    fn decompose(&mut self) -> Result<()> {
        let n = self.dim();
        let c = Mat::from_fn(n, n, |i, j| self.cov[i * n + j]);
        let eig = c
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| Error::Internal(format!("CMA-ES covariance eigendecomposition: {e:?}")))?;
        let (u, s) = (eig.U(), eig.S());
        let top = (0..n).map(|j| s[j]).fold(0.0, f64::max);
        if !(top.is_finite() && top > 0.0) {
            return Err(Error::Internal(format!(
                "the CMA-ES covariance lost its positive eigenvalues (largest {top})"
            )));
        }
        for j in 0..n {
            self.scales[j] = s[j].max(top * MIN_EIGEN_RATIO).sqrt();
            for i in 0..n {
                self.basis[i * n + j] = u[(i, j)];
            }
        }
        Ok(())
    }
}

/// Indices of `values` from lowest to highest, NaN last, ties by index.
fn rank(values: &[f64]) -> Vec<usize> {
    let key = |v: f64| if v.is_nan() { f64::INFINITY } else { v };
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| key(values[a]).total_cmp(&key(values[b])).then(a.cmp(&b)));
    order
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_parameters_match_the_tutorial() {
        // n = 10: λ = 4 + ⌊3 ln 10⌋ = 4 + ⌊6.91⌋ = 10, μ = 5.
        assert_eq!(StrategyParameters::default_lambda(10), 10);
        assert_eq!(StrategyParameters::default_lambda(2), 6);
        let p = StrategyParameters::new(10, 10).unwrap();
        assert_eq!(p.mu, 5);
        // w'_i = ln 5.5 − ln i: 1.7047, 1.0116, 0.6061, 0.3185, 0.0953; Σ = 3.7362.
        let raw = [1.704_748, 1.011_601, 0.606_136, 0.318_454, 0.095_310];
        let total: f64 = raw.iter().sum();
        for (w, r) in p.weights.iter().zip(raw) {
            assert!((w - r / total).abs() < 1e-6, "{w} vs {}", r / total);
        }
        // μ_eff = 1/Σw² ≈ 3.1672 (pycma prints 3.17 for λ = 10).
        assert!((p.mu_eff - 3.1672).abs() < 1e-3, "{}", p.mu_eff);
        // c_σ = 5.1672/18.1672 ≈ 0.2844; c_1 = 2/(11.3² + 3.1672) ≈ 0.01524.
        assert!((p.c_sigma - 0.28443).abs() < 1e-4, "{}", p.c_sigma);
        assert!((p.c_1 - 0.015_28).abs() < 1e-4, "{}", p.c_1);
        // E‖N(0, I₁₀)‖ ≈ 3.0847.
        assert!((p.chi_n - 3.0847).abs() < 1e-3, "{}", p.chi_n);
        assert!(StrategyParameters::new(0, 10).is_err());
        assert!(StrategyParameters::new(3, 1).is_err());
    }

    #[test]
    fn ranking_puts_nan_last_and_breaks_ties_by_index() {
        assert_eq!(rank(&[3.0, f64::NAN, 1.0, 3.0, -2.0]), vec![4, 2, 0, 3, 1]);
    }

    #[test]
    fn ask_is_a_function_of_seed_and_generation() {
        let p = StrategyParameters::new(3, 8).unwrap();
        let s = Strategy::new(p.clone(), vec![0.0; 3], 0.5, 7, 0).unwrap();
        let t = Strategy::new(p, vec![0.0; 3], 0.5, 7, 0).unwrap();
        assert_eq!(s.ask(), t.ask());
        assert_eq!(s.ask().points.len(), 8);
        // C = I at the start: x_k = m + σ z_k.
        for (x, y) in s.ask().points.iter().zip(&s.ask().steps) {
            for (a, b) in x.iter().zip(y) {
                assert!((a - 0.5 * b).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn tell_checks_its_input_and_keeps_c_symmetric_positive() {
        let p = StrategyParameters::new(4, 8).unwrap();
        let mut s = Strategy::new(p, vec![1.0; 4], 0.3, 1, 0).unwrap();
        let pop = s.ask();
        assert!(s.tell(&pop, &[0.0; 3]).is_err());
        for _ in 0..30 {
            let pop = s.ask();
            let values: Vec<f64> = pop
                .points
                .iter()
                .map(|x| {
                    x.iter()
                        .enumerate()
                        .map(|(i, v)| (i + 1) as f64 * v * v)
                        .sum()
                })
                .collect();
            s.tell(&pop, &values).unwrap();
        }
        assert!(s.tell(&pop, &[0.0; 8]).is_err(), "a stale population");
        assert!(s.scales.iter().all(|d| *d > 0.0 && d.is_finite()));
        let n = 4;
        for i in 0..n {
            for j in 0..n {
                assert_eq!(s.cov[i * n + j], s.cov[j * n + i]);
            }
        }
    }
}
