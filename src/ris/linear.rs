//! π_D for real actions as a Gaussian with a mean linear in features of the state and a
//! state-independent standard deviation, fitted by ordinary least squares (Sections 5.4 and
//! 5.5.2.3; Appendix F.3.3: "second order polynomial basis functions … so that we can still
//! estimate π_D efficiently with ordinary least squares").
//!
//! # Formula
//! With φ_t = φ(S_t) ∈ ℝ^F and A_t ∈ ℝ^D, the maximum-likelihood fit of
//! A ~ N(W φ(s), diag σ²) is Ŵ_j = (Σ φφᵀ)⁻¹ Σ φ A_j per action coordinate j and
//! σ̂_j² = RSS_j / m with RSS_j = Σ A_j² − 2 Ŵ_jᵀ Σ φ A_j + Ŵ_jᵀ (Σ φφᵀ) Ŵ_j over the m steps.
//! The standard error of Ŵ_jk is σ̂_j √((Σ φφᵀ)⁻¹)_kk.
//!
//! Only the sums are kept, so the fit streams and merges across threads and files. We solve
//! the F×F normal equations by Cholesky (F is a few dozen at most for polynomial features, too
//! small to justify a linear-algebra dependency); a rank-deficient design gets the smallest
//! ridge 10⁻¹⁰·tr/F, 10× larger each try, that makes it positive definite.

use serde::Serialize;

use crate::domains::env::Point;
use crate::error::{Error, Result};
use crate::io::{Episodes, ValuesRef};
use crate::policies::features::{FeatureMap, FeatureSpec};
use crate::policy::PolicySpec;

/// Sums of a least-squares fit of vector actions on features of vector (or discrete) states.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearGaussianSums {
    features: FeatureMap,
    actions: usize,
    /// Σ φφᵀ, row-major F×F.
    xx: Vec<f64>,
    /// Σ φ Aᵀ, row-major F×D.
    xy: Vec<f64>,
    /// Σ A_j².
    yy: Vec<f64>,
    steps: u64,
}

/// A fitted linear-Gaussian π_D.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinearGaussianFit {
    /// The fitted policy (kind `gaussian_linear`).
    pub policy: PolicySpec,
    /// Standard errors of the weights, the shape of the policy's `weights`.
    pub weight_std_errors: Vec<Vec<f64>>,
    /// σ̂ per action coordinate.
    pub std: Vec<f64>,
    /// Steps fitted.
    pub steps: u64,
    /// Σ_t ln π_D(A_t|S_t) over the fitting data (the maximised (5.1)).
    pub log_likelihood: f64,
}

impl LinearGaussianSums {
    /// Empty sums for `features` and `actions` action coordinates.
    pub fn new(features: FeatureMap, actions: usize) -> Self {
        let f = features.num_features();
        LinearGaussianSums {
            features,
            actions,
            xx: vec![0.0; f * f],
            xy: vec![0.0; f * actions],
            yy: vec![0.0; actions],
            steps: 0,
        }
    }

    /// Adds every step of `episodes` (states and vector actions decoded).
    ///
    /// # Errors
    /// A usage error when the actions are not vectors of the expected length or a state does
    /// not fit the feature map.
    pub fn add_episodes(&mut self, episodes: &Episodes<'_>) -> Result<()> {
        let (states, actions) = state_action(episodes)?;
        let ValuesRef::Vector { dim, data } = actions else {
            return Err(Error::usage(
                "a linear-Gaussian behavior fit needs real (vector) actions",
            ));
        };
        if dim != self.actions {
            return Err(Error::usage(format!(
                "actions have {dim} coordinates, the fit expects {}",
                self.actions
            )));
        }
        let f = self.features.num_features();
        let mut phi = vec![0.0; f];
        let mut obs = Point::Discrete(0);
        for i in 0..episodes.steps.episode.len() {
            set_point(&states, i, &mut obs);
            if !self.features.write(&obs, &mut phi) {
                return Err(Error::usage(format!(
                    "a logged state does not fit the features {:?}",
                    self.features.spec()
                )));
            }
            let a = &data[i * dim..(i + 1) * dim];
            for (r, &pr) in phi.iter().enumerate() {
                let row = &mut self.xx[r * f..(r + 1) * f];
                for (x, &pc) in row.iter_mut().zip(&phi) {
                    *x += pr * pc;
                }
                for (x, &aj) in self.xy[r * dim..(r + 1) * dim].iter_mut().zip(a) {
                    *x += pr * aj;
                }
            }
            for (y, &aj) in self.yy.iter_mut().zip(a) {
                *y += aj * aj;
            }
        }
        self.steps += episodes.steps.episode.len() as u64;
        Ok(())
    }

    /// Folds in sums of the same shape.
    pub fn merge(&mut self, other: &LinearGaussianSums) {
        for (a, b) in self.xx.iter_mut().zip(&other.xx) {
            *a += b;
        }
        for (a, b) in self.xy.iter_mut().zip(&other.xy) {
            *a += b;
        }
        for (a, b) in self.yy.iter_mut().zip(&other.yy) {
            *a += b;
        }
        self.steps += other.steps;
    }

    /// Solves for Ŵ and σ̂.
    ///
    /// # Errors
    /// A usage error with fewer steps than features, or when every residual is 0 (π_D would
    /// be a point mass and every density infinite).
    pub fn fit(&self) -> Result<LinearGaussianFit> {
        let f = self.features.num_features();
        let d = self.actions;
        if self.steps < f as u64 + 1 {
            return Err(Error::usage(format!(
                "a linear-Gaussian behavior fit with {f} features needs more than {f} steps, the log has {}",
                self.steps
            )));
        }
        let chol = cholesky_with_ridge(&self.xx, f);
        let m = self.steps as f64;
        let mut weights = vec![vec![0.0; f]; d];
        let mut std = vec![0.0; d];
        for j in 0..d {
            let b: Vec<f64> = (0..f).map(|r| self.xy[r * d + j]).collect();
            let w = cholesky_solve(&chol, f, &b);
            let wb: f64 = w.iter().zip(&b).map(|(x, y)| x * y).sum();
            let mut wxw = 0.0;
            for r in 0..f {
                let row = &self.xx[r * f..(r + 1) * f];
                wxw += w[r] * row.iter().zip(&w).map(|(x, y)| x * y).sum::<f64>();
            }
            let rss = (self.yy[j] - 2.0 * wb + wxw).max(0.0);
            let var = rss / m;
            if var.is_nan() || var <= f64::EPSILON * (self.yy[j] / m).max(f64::MIN_POSITIVE) {
                return Err(Error::usage(format!(
                    "action coordinate {j} is an exact linear function of the features: π_D would be a point mass"
                )));
            }
            std[j] = var.sqrt();
            weights[j] = w;
        }
        // ((Σφφᵀ)⁻¹)_kk from solving for the unit vectors.
        let inv_diag: Vec<f64> = (0..f)
            .map(|k| {
                let mut e = vec![0.0; f];
                e[k] = 1.0;
                cholesky_solve(&chol, f, &e)[k]
            })
            .collect();
        let weight_std_errors = std
            .iter()
            .map(|s| inv_diag.iter().map(|v| s * v.max(0.0).sqrt()).collect())
            .collect();
        // Σ ln N(A; μ, σ²) at the MLE: −m Σ_j (ln σ̂_j + ½ ln 2π + ½).
        let log_likelihood = -m
            * std
                .iter()
                .map(|s| s.ln() + 0.5 * (std::f64::consts::TAU).ln() + 0.5)
                .sum::<f64>();
        Ok(LinearGaussianFit {
            policy: PolicySpec::GaussianLinear {
                features: self.features.spec().clone(),
                weights,
                log_std: std.iter().map(|s| s.ln()).collect(),
                learn_std: true,
            },
            weight_std_errors,
            std,
            steps: self.steps,
            log_likelihood,
        })
    }
}

/// The polynomial features of degree `degree` for states of `states` (a vector of length d:
/// polynomial in its coordinates; discrete ids: one-hot over `0..=max id`, not known here, so
/// refused).
///
/// # Errors
/// A usage error for discrete states.
pub fn polynomial_features(states: &ValuesRef<'_>, degree: usize) -> Result<FeatureMap> {
    match states {
        ValuesRef::Vector { dim, .. } => {
            FeatureMap::new(&FeatureSpec::Polynomial { dim: *dim, degree }).map_err(Error::usage)
        }
        ValuesRef::Discrete(_) => Err(Error::usage(
            "a linear-Gaussian behavior fit needs real (vector) states",
        )),
    }
}

/// The decoded state and action columns.
pub(crate) fn state_action<'a>(episodes: &Episodes<'a>) -> Result<(ValuesRef<'a>, ValuesRef<'a>)> {
    match (episodes.steps.state, episodes.steps.action) {
        (Some(s), Some(a)) => Ok((s, a)),
        _ => Err(Error::Internal("state and action were not decoded".into())),
    }
}

/// Sets `out` to row `i` of `values`.
pub(crate) fn set_point(values: &ValuesRef<'_>, i: usize, out: &mut Point) {
    match values {
        // A negative id becomes one no policy covers, so it gets probability 0.
        ValuesRef::Discrete(v) => {
            *out = Point::Discrete(usize::try_from(v[i]).unwrap_or(usize::MAX))
        }
        ValuesRef::Vector { dim, data } => out
            .vector_mut(*dim)
            .copy_from_slice(&data[i * dim..(i + 1) * dim]),
    }
}

/// The lower Cholesky factor of the symmetric `n`×`n` matrix `a`, with the smallest ridge
/// that makes it positive definite.
pub(crate) fn cholesky_with_ridge(a: &[f64], n: usize) -> Vec<f64> {
    let trace: f64 = (0..n)
        .map(|i| a[i * n + i])
        .sum::<f64>()
        .max(f64::MIN_POSITIVE);
    let mut ridge = 0.0;
    loop {
        if let Some(l) = cholesky(a, n, ridge) {
            return l;
        }
        ridge = if ridge == 0.0 {
            1e-10 * trace / n as f64
        } else {
            ridge * 10.0
        };
    }
}

/// The lower Cholesky factor of `a` + ridge·I, or `None` when it is not positive definite.
fn cholesky(a: &[f64], n: usize, ridge: f64) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let dot: f64 = (0..j).map(|k| l[i * n + k] * l[j * n + k]).sum();
            if i == j {
                let v = a[i * n + i] + ridge - dot;
                if v <= 0.0 || !v.is_finite() {
                    return None;
                }
                l[i * n + i] = v.sqrt();
            } else {
                l[i * n + j] = (a[i * n + j] - dot) / l[j * n + j];
            }
        }
    }
    Some(l)
}

/// x with L Lᵀ x = b.
pub(crate) fn cholesky_solve(l: &[f64], n: usize, b: &[f64]) -> Vec<f64> {
    let mut y = b.to_vec();
    for i in 0..n {
        let dot: f64 = (0..i).map(|k| l[i * n + k] * y[k]).sum();
        y[i] = (y[i] - dot) / l[i * n + i];
    }
    for i in (0..n).rev() {
        let dot: f64 = (i + 1..n).map(|k| l[k * n + i] * y[k]).sum();
        y[i] = (y[i] - dot) / l[i * n + i];
    }
    y
}

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};

    use super::*;
    use crate::domains::env::EnvRng;
    use crate::domains::noise::standard_normal;
    use crate::io::StepsView;

    #[test]
    fn least_squares_recovers_a_known_linear_gaussian_policy() {
        // A ~ N(W φ(s), diag(0.6², 0.3²)), φ the degree-2 monomials of s ∈ [−1, 1]².
        let map = FeatureMap::new(&FeatureSpec::Polynomial { dim: 2, degree: 2 }).unwrap();
        let w = [
            [0.5, -1.0, 2.0, 0.3, -0.7, 1.1],
            [-0.2, 0.4, 0.0, -1.5, 0.9, 0.25],
        ];
        let sigma = [0.6, 0.3];
        let m = 20_000;
        let mut rng = EnvRng::seed_from_u64(11);
        let (mut states, mut actions) = (Vec::new(), Vec::new());
        let mut phi = vec![0.0; map.num_features()];
        for _ in 0..m {
            let s = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
            map.write(&Point::Vector(s.to_vec()), &mut phi);
            for j in 0..2 {
                let mean: f64 = w[j].iter().zip(&phi).map(|(a, b)| a * b).sum();
                actions.push(mean + sigma[j] * standard_normal(&mut rng));
            }
            states.extend(s);
        }
        let episode: Vec<i64> = (0..m as i64).collect();
        let episodes = Episodes {
            steps: StepsView {
                file: 0,
                first_row: 0,
                episode: &episode,
                step: &[],
                reward: &[],
                state: Some(ValuesRef::Vector {
                    dim: 2,
                    data: &states,
                }),
                action: Some(ValuesRef::Vector {
                    dim: 2,
                    data: &actions,
                }),
                behavior_prob: None,
                eval_prob: None,
                terminal: None,
            },
            offsets: (0..=m).collect(),
        };
        let mut sums = LinearGaussianSums::new(map.clone(), 2);
        sums.add_episodes(&episodes).unwrap();
        let fit = sums.fit().unwrap();
        let PolicySpec::GaussianLinear { weights, .. } = &fit.policy else {
            panic!("not gaussian_linear");
        };
        for j in 0..2 {
            for k in 0..6 {
                let z = (weights[j][k] - w[j][k]) / fit.weight_std_errors[j][k];
                assert!(
                    z.abs() < 4.0,
                    "W[{j}][{k}] = {} vs {}, z = {z}",
                    weights[j][k],
                    w[j][k]
                );
                assert!(fit.weight_std_errors[j][k] < 0.05);
            }
            // se(σ̂) ≈ σ / √(2m).
            let z = (fit.std[j] - sigma[j]) / (sigma[j] / (2.0 * m as f64).sqrt());
            assert!(z.abs() < 4.0, "σ[{j}] = {}, z = {z}", fit.std[j]);
        }
        // The log-likelihood is that of the fitted policy on the data.
        let policy = fit.policy.to_policy().unwrap();
        let ll: f64 = (0..m)
            .map(|i| {
                policy.log_prob(
                    &Point::Vector(states[2 * i..2 * i + 2].to_vec()),
                    &Point::Vector(actions[2 * i..2 * i + 2].to_vec()),
                )
            })
            .sum();
        assert!(
            (ll - fit.log_likelihood).abs() < 1e-6 * ll.abs(),
            "{ll} vs {}",
            fit.log_likelihood
        );
    }

    #[test]
    fn cholesky_solves_and_ridges_a_singular_design() {
        // [[4, 2], [2, 3]] x = [2, 1] → x = [0.5, 0].
        let l = cholesky_with_ridge(&[4.0, 2.0, 2.0, 3.0], 2);
        let x = cholesky_solve(&l, 2, &[2.0, 1.0]);
        assert!((x[0] - 0.5).abs() < 1e-12 && x[1].abs() < 1e-12, "{x:?}");
        // Rank 1: [[1, 1], [1, 1]] gets a ridge and still solves to a finite x.
        let l = cholesky_with_ridge(&[1.0, 1.0, 1.0, 1.0], 2);
        let x = cholesky_solve(&l, 2, &[2.0, 2.0]);
        assert!(x.iter().all(|v| v.is_finite()));
        assert!((x[0] + x[1] - 2.0).abs() < 1e-6, "{x:?}");
    }
}
