//! Regression models of a continuous environment for DR, WDR and MB (Section 8.4.1, Appendix
//! F.4.2): a Gaussian transition model fitted by least squares from sums that add up per
//! episode, so that the fit streams, merges, and refits a bootstrap resample from the
//! per-episode sums weighted by each episode's multiplicity (Algorithm 7) without touching
//! the data again.
//!
//! # Formula
//! With φ = φ(s, a) ∈ ℝ^F, the transition model is S' ~ N(Ŵᵀ φ(s, a), diag σ̂²) with, per
//! state coordinate j, Ŵ_j = (Σ c φφᵀ)⁻¹ Σ c φ S'_j and σ̂_j² = RSS_j / n, where
//! RSS_j = Σ c S'_j² − 2 Ŵ_jᵀ Σ c φ S'_j + Ŵ_jᵀ (Σ c φφᵀ) Ŵ_j and n = Σ c over the steps whose
//! next state is logged (every step but an episode's last), c the episode's multiplicity (1
//! for a plain fit): the maximum-likelihood fit. The normal equations are solved by the
//! Cholesky factorisation of [`crate::ris::linear`], with its smallest ridge when the design is
//! rank deficient. Two feature maps ([`Basis`]):
//! - `lr`: φ = [1, s, a], linear regression; for linear-Gaussian dynamics such as Cliff World's
//!   this is the true model class (converges to the true model as m → ∞);
//! - `pr`: φ = [1, s_1², s_1³, …, s_d², s_d³, a], for each state feature x the features 1, x²
//!   and x³ but not x (footnotes 29 and 36; the 1s of the features coincide, so one intercept),
//!   and the actions linearly: a model class that excludes the true dynamics.
//!
//! A fitted model clips each sampled next state to the box of states in its data (per
//! coordinate, the smallest and largest logged value): a model outside its true class (`pr`'s
//! cubics) otherwise extrapolates to states that grow without bound over a few dozen steps;
//! for `lr` on its own data the box is rarely reached. A bootstrap resample uses the box of
//! the whole log.
//!
//! Rewards and episode ends ([`Reward`]): when the log names a domain whose reward r(s, a, s')
//! and terminal rule are known functions of the transition (Cliff World: −(‖p − g‖₁ + ‖a‖₁),
//! minus the cliff penalty, ending the episode, when the segment p → p' touches a cliff), the
//! model uses them: the model is "an identical MDP to M except for the transition function and
//! initial state distribution" (Appendix E.1), and Theorem 8.1 assumes the reward known (line
//! 1676). Otherwise the reward is the least-squares fit r̂(s, a) = ŵ_rᵀ φ(s, a) over every
//! logged step (the expected reward given (s, a) is what the values need), and model episodes
//! end only at L: a log's terminal steps are then not modelled, which biases MB when they
//! matter (the diagnostics say which reward was used).

use std::fmt;
use std::str::FromStr;

use serde::Serialize;

use crate::domains::cliff_world::{CLIFF_PENALTY, CliffWorld};
use crate::error::{Error, Result};
use crate::ris::linear::{cholesky_solve, cholesky_with_ridge};

/// The feature map φ(s, a) of a regression model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Basis {
    /// [1, s, a].
    Linear,
    /// [1, s_j², s_j³ for each j, a].
    Polynomial,
}

impl Basis {
    /// The name on the command line (`lr`, `pr`).
    pub fn name(self) -> &'static str {
        match self {
            Basis::Linear => "lr",
            Basis::Polynomial => "pr",
        }
    }

    /// F for `ds` state and `da` action coordinates.
    pub fn num_features(self, ds: usize, da: usize) -> usize {
        match self {
            Basis::Linear => 1 + ds + da,
            Basis::Polynomial => 1 + 2 * ds + da,
        }
    }

    /// Writes φ(s, a) into `out` (length [`Basis::num_features`]).
    #[inline]
    pub fn write(self, s: &[f64], a: &[f64], out: &mut [f64]) {
        out[0] = 1.0;
        let mut k = 1;
        match self {
            Basis::Linear => {
                out[k..k + s.len()].copy_from_slice(s);
                k += s.len();
            }
            Basis::Polynomial => {
                for &x in s {
                    out[k] = x * x;
                    out[k + 1] = x * x * x;
                    k += 2;
                }
            }
        }
        out[k..k + a.len()].copy_from_slice(a);
    }
}

impl fmt::Display for Basis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Basis {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "lr" | "linear" => Ok(Basis::Linear),
            "pr" | "polynomial" => Ok(Basis::Polynomial),
            other => Err(Error::usage(format!(
                "unknown regression model {other:?}: expected lr or pr"
            ))),
        }
    }
}

/// The shape of a regression model: basis, state and action dimensions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shape {
    /// φ.
    pub basis: Basis,
    /// State coordinates.
    pub ds: usize,
    /// Action coordinates.
    pub da: usize,
}

impl Shape {
    /// F.
    pub fn features(&self) -> usize {
        self.basis.num_features(self.ds, self.da)
    }

    /// The length of the flat sums: Σφφᵀ and Σφ S'ᵀ, Σ S'_j², n for the transitions; Σφφᵀ,
    /// Σφ r, Σ r², n for the rewards.
    pub fn sums_len(&self) -> usize {
        let f = self.features();
        f * f + f * self.ds + self.ds + 1 + f * f + f + 2
    }
}

/// The sufficient statistics of a fit, flat so that a weighted sum of them is one loop.
#[derive(Debug, Clone, PartialEq)]
pub struct RegressionSums {
    shape: Shape,
    data: Vec<f64>,
    /// The smallest and largest logged value of each state coordinate (not summed: merged by
    /// min and max, and set for a bootstrap resample by [`RegressionSums::set_box`]).
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl RegressionSums {
    /// Empty sums.
    pub fn new(shape: Shape) -> Self {
        RegressionSums {
            shape,
            data: vec![0.0; shape.sums_len()],
            lo: vec![f64::INFINITY; shape.ds],
            hi: vec![f64::NEG_INFINITY; shape.ds],
        }
    }

    /// The shape.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// The flat sums (per-episode storage for the bootstrap).
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// Adds one episode of n steps, `times` times: `states` and `actions` row-major (n·ds,
    /// n·da), `rewards` n. Step t < n − 1 adds the transition to S_{t+1}; every step adds its
    /// reward.
    pub fn add_episode(&mut self, states: &[f64], actions: &[f64], rewards: &[f64], times: f64) {
        let Shape { ds, da, .. } = self.shape;
        let f = self.shape.features();
        let n = rewards.len();
        let mut phi = vec![0.0; f];
        for s in states.chunks_exact(ds.max(1)) {
            for ((lo, hi), &x) in self.lo.iter_mut().zip(&mut self.hi).zip(s) {
                *lo = lo.min(x);
                *hi = hi.max(x);
            }
        }
        let (trans, rew) = self.data.split_at_mut(f * f + f * ds + ds + 1);
        let (xx, rest) = trans.split_at_mut(f * f);
        let (xy, rest) = rest.split_at_mut(f * ds);
        let (yy, count) = rest.split_at_mut(ds);
        let (rxx, rest) = rew.split_at_mut(f * f);
        let (rxy, rest) = rest.split_at_mut(f);
        for t in 0..n {
            let s = &states[t * ds..(t + 1) * ds];
            let a = &actions[t * da..(t + 1) * da];
            self.shape.basis.write(s, a, &mut phi);
            let r = rewards[t];
            for (i, &pi) in phi.iter().enumerate() {
                let w = times * pi;
                for (x, &pj) in rxx[i * f..(i + 1) * f].iter_mut().zip(&phi) {
                    *x += w * pj;
                }
                rxy[i] += w * r;
            }
            rest[0] += times * r * r;
            rest[1] += times;
            if t + 1 < n {
                let next = &states[(t + 1) * ds..(t + 2) * ds];
                for (i, &pi) in phi.iter().enumerate() {
                    let w = times * pi;
                    for (x, &pj) in xx[i * f..(i + 1) * f].iter_mut().zip(&phi) {
                        *x += w * pj;
                    }
                    for (x, &y) in xy[i * ds..(i + 1) * ds].iter_mut().zip(next) {
                        *x += w * y;
                    }
                }
                for (x, &y) in yy.iter_mut().zip(next) {
                    *x += times * y * y;
                }
                count[0] += times;
            }
        }
    }

    /// Adds `c` times the flat sums `other` (of the same shape): merging is `c` = 1, a
    /// bootstrap episode drawn k times is `c` = k.
    pub fn add_scaled(&mut self, other: &[f64], c: f64) {
        for (a, b) in self.data.iter_mut().zip(other) {
            *a += c * b;
        }
    }

    /// Folds in `other`.
    pub fn merge(&mut self, other: &RegressionSums) {
        self.add_scaled(&other.data, 1.0);
        self.set_box(&other.lo, &other.hi);
    }

    /// Widens the box of logged states to include `lo`..`hi`.
    pub fn set_box(&mut self, lo: &[f64], hi: &[f64]) {
        for (a, &b) in self.lo.iter_mut().zip(lo) {
            *a = a.min(b);
        }
        for (a, &b) in self.hi.iter_mut().zip(hi) {
            *a = a.max(b);
        }
    }

    /// The box of logged states: (lo, hi) per coordinate.
    pub fn state_box(&self) -> (&[f64], &[f64]) {
        (&self.lo, &self.hi)
    }

    /// Transitions counted (Σ c).
    pub fn transitions(&self) -> f64 {
        let f = self.shape.features();
        self.data[f * f + f * self.shape.ds + self.shape.ds]
    }

    /// Solves for Ŵ, σ̂ and the fitted reward weights.
    ///
    /// # Errors
    /// A usage error with no logged transition.
    pub fn fit(&self, reward: RewardKind) -> Result<RegressionModel> {
        let Shape { ds, .. } = self.shape;
        let f = self.shape.features();
        let (xx, rest) = self.data.split_at(f * f);
        let (xy, rest) = rest.split_at(f * ds);
        let (yy, rest) = rest.split_at(ds);
        let n = rest[0];
        let (rxx, rest) = rest[1..].split_at(f * f);
        let (rxy, _) = rest.split_at(f);
        if n <= 0.0 {
            return Err(Error::usage(
                "the regression model needs at least one logged transition (an episode of 2 or more steps)",
            ));
        }
        let (weights, rss) = least_squares(xx, xy, yy, f, ds);
        let std = rss.iter().map(|r| (r / n).max(0.0).sqrt()).collect();
        let reward = match reward {
            RewardKind::Fitted => {
                let (w, _) = least_squares(rxx, rxy, &[0.0], f, 1);
                Reward::Fitted(w)
            }
            RewardKind::CliffWorld => Reward::CliffWorld,
        };
        let bounds = self
            .lo
            .iter()
            .zip(&self.hi)
            .all(|(l, h)| l <= h)
            .then(|| (self.lo.clone(), self.hi.clone()));
        Ok(RegressionModel {
            shape: self.shape,
            weights,
            std,
            reward,
            bounds,
        })
    }
}

/// Ŵ (row-major F×D) minimising Σ (y − Wᵀφ)² from Σφφᵀ (`xx`), Σφyᵀ (`xy`) and Σ y_j² (`yy`),
/// with each column's residual sum of squares.
fn least_squares(xx: &[f64], xy: &[f64], yy: &[f64], f: usize, d: usize) -> (Vec<f64>, Vec<f64>) {
    let chol = cholesky_with_ridge(xx, f);
    let mut weights = vec![0.0; f * d];
    let mut rss = vec![0.0; d];
    for j in 0..d {
        let b: Vec<f64> = (0..f).map(|r| xy[r * d + j]).collect();
        let w = cholesky_solve(&chol, f, &b);
        let wb: f64 = w.iter().zip(&b).map(|(x, y)| x * y).sum();
        let mut wxw = 0.0;
        for r in 0..f {
            wxw += w[r]
                * xx[r * f..(r + 1) * f]
                    .iter()
                    .zip(&w)
                    .map(|(x, y)| x * y)
                    .sum::<f64>();
        }
        rss[j] = (yy[j] - 2.0 * wb + wxw).max(0.0);
        for r in 0..f {
            weights[r * d + j] = w[r];
        }
    }
    (weights, rss)
}

/// Where the model's rewards and episode ends come from (see the module's notes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum RewardKind {
    /// r̂(s, a) = ŵ_rᵀ φ(s, a) by least squares; episodes end at L.
    Fitted,
    /// Cliff World's known reward and cliff rule.
    CliffWorld,
}

impl RewardKind {
    /// The known reward of the domain named `domain` (the log's `ripe.domain`) when it is a
    /// function of (s, a, s') with `ds` state and `da` action coordinates, else `Fitted`.
    pub fn for_domain(domain: Option<&str>, ds: usize, da: usize) -> Self {
        match domain {
            Some("cliff-world") if ds == 4 && da == 2 => RewardKind::CliffWorld,
            _ => RewardKind::Fitted,
        }
    }

    /// How the report names it.
    pub fn describe(self) -> &'static str {
        match self {
            RewardKind::Fitted => "least-squares r(s, a), episodes end at L",
            RewardKind::CliffWorld => "cliff-world's known reward and cliff rule",
        }
    }
}

/// The model's reward.
#[derive(Debug, Clone, PartialEq)]
pub enum Reward {
    /// ŵ_r, length F.
    Fitted(Vec<f64>),
    /// Cliff World's.
    CliffWorld,
}

/// A fitted regression model.
#[derive(Debug, Clone, PartialEq)]
pub struct RegressionModel {
    shape: Shape,
    /// Ŵ, row-major F×ds.
    weights: Vec<f64>,
    std: Vec<f64>,
    reward: Reward,
    /// The box of logged states that model states are clipped to, if any.
    bounds: Option<(Vec<f64>, Vec<f64>)>,
}

impl RegressionModel {
    /// A model from its parameters: Ŵ row-major F×ds, σ̂ per state coordinate, the reward.
    ///
    /// # Errors
    /// A usage error when a length does not match `shape` or a σ̂ is negative or not finite.
    pub fn new(shape: Shape, weights: Vec<f64>, std: Vec<f64>, reward: Reward) -> Result<Self> {
        let f = shape.features();
        let reward_ok = match &reward {
            Reward::Fitted(w) => w.len() == f,
            Reward::CliffWorld => shape.ds == 4 && shape.da == 2,
        };
        if weights.len() != f * shape.ds || std.len() != shape.ds || !reward_ok {
            return Err(Error::usage(
                "regression model parameters do not match its shape",
            ));
        }
        if std.iter().any(|s| !(s.is_finite() && *s >= 0.0)) {
            return Err(Error::usage(
                "a regression model's σ must be finite and ≥ 0",
            ));
        }
        Ok(RegressionModel {
            shape,
            weights,
            std,
            reward,
            bounds: None,
        })
    }

    /// The shape.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// Ŵ, row-major F×ds: column j predicts state coordinate j.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// σ̂ per state coordinate.
    pub fn std(&self) -> &[f64] {
        &self.std
    }

    /// The reward model.
    pub fn reward(&self) -> &Reward {
        &self.reward
    }

    /// Where the rewards come from.
    pub fn reward_kind(&self) -> RewardKind {
        match self.reward {
            Reward::Fitted(_) => RewardKind::Fitted,
            Reward::CliffWorld => RewardKind::CliffWorld,
        }
    }

    /// How a report names the model: basis, features, σ̂ and reward.
    pub fn describe(&self) -> String {
        let std: Vec<String> = self.std.iter().map(|s| format!("{s:.4}")).collect();
        format!(
            "{} regression, {} features, sigma = [{}], {}",
            self.shape.basis,
            self.shape.features(),
            std.join(", "),
            self.reward_kind().describe()
        )
    }

    /// E[S' | s, a] = Ŵᵀ φ into `out`, with φ(s, a) written into `phi`.
    #[inline]
    pub fn mean(&self, s: &[f64], a: &[f64], phi: &mut [f64], out: &mut [f64]) {
        let ds = self.shape.ds;
        self.shape.basis.write(s, a, phi);
        out.fill(0.0);
        for (row, &p) in self.weights.chunks_exact(ds).zip(phi.iter()) {
            for (o, &w) in out.iter_mut().zip(row) {
                *o += p * w;
            }
        }
    }

    /// Clips a sampled next state to the box of logged states (no box: unchanged).
    #[inline]
    pub fn clip(&self, next: &mut [f64]) {
        if let Some((lo, hi)) = &self.bounds {
            for ((x, &l), &h) in next.iter_mut().zip(lo).zip(hi) {
                *x = x.clamp(l, h);
            }
        }
    }

    /// The reward of the transition (s, a, s') and whether it ends the episode; `phi` holds
    /// φ(s, a).
    #[inline]
    pub fn reward_of(&self, s: &[f64], a: &[f64], next: &[f64], phi: &[f64]) -> (f64, bool) {
        match &self.reward {
            Reward::Fitted(w) => (w.iter().zip(phi).map(|(x, y)| x * y).sum(), false),
            Reward::CliffWorld => {
                let state = [s[0], s[1], s[2], s[3]];
                let r = CliffWorld::reward(&state, [a[0], a[1]]);
                if CliffWorld::falls([s[0], s[1]], [next[0], next[1]]) {
                    (r - CLIFF_PENALTY, true)
                } else {
                    (r, false)
                }
            }
        }
    }

    /// ln P̂(s' | s, a) = Σ_j [−½ ln(2π σ̂_j²) − (s'_j − μ_j)² / (2σ̂_j²)], −∞ or +∞ when some
    /// σ̂_j = 0.
    pub fn log_density(&self, s: &[f64], a: &[f64], next: &[f64]) -> f64 {
        let mut phi = vec![0.0; self.shape.features()];
        let mut mu = vec![0.0; self.shape.ds];
        self.mean(s, a, &mut phi, &mut mu);
        let mut total = 0.0;
        for ((&y, &m), &sd) in next.iter().zip(&mu).zip(&self.std) {
            let z = (y - m) / sd;
            total += -0.5 * (std::f64::consts::TAU * sd * sd).ln() - 0.5 * z * z;
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::domains::env::EnvRng;
    use crate::domains::noise::standard_normal;

    const LR1: Shape = Shape {
        basis: Basis::Linear,
        ds: 1,
        da: 1,
    };

    #[test]
    fn features_by_hand() {
        let mut out = vec![0.0; 6];
        Basis::Polynomial.write(&[2.0, -1.0], &[0.5], &mut out);
        assert_eq!(out, [1.0, 4.0, 8.0, 1.0, -1.0, 0.5]);
        let mut out = vec![0.0; 4];
        Basis::Linear.write(&[2.0, -1.0], &[0.5], &mut out);
        assert_eq!(out, [1.0, 2.0, -1.0, 0.5]);
        assert_eq!("PR".parse::<Basis>().unwrap(), Basis::Polynomial);
        assert!("nn".parse::<Basis>().unwrap_err().is_usage());
    }

    #[test]
    fn hand_computed_least_squares() {
        // One episode s = 0, 1, 2, 4 with a = 0, 1, 0, (last); transitions (s, a) -> s':
        // (0,0)->1, (1,1)->2, (2,0)->4. φ = [1, s, a]: three equations, three unknowns,
        // w0 + 0 + 0 = 1, w0 + w1 + w2 = 2, w0 + 2 w1 = 4 -> w0 = 1, w1 = 1.5, w2 = -0.5;
        // the fit is exact, σ̂ = 0.
        let mut sums = RegressionSums::new(LR1);
        sums.add_episode(
            &[0.0, 1.0, 2.0, 4.0],
            &[0.0, 1.0, 0.0, 0.0],
            &[1.0, 2.0, 3.0, 4.0],
            1.0,
        );
        assert_eq!(sums.transitions(), 3.0);
        let m = sums.fit(RewardKind::Fitted).unwrap();
        for (got, want) in m.weights().iter().zip([1.0, 1.5, -0.5]) {
            assert!((got - want).abs() < 1e-9, "{:?}", m.weights());
        }
        assert!(m.std()[0] < 1e-6);
        // Rewards on all four steps: rows (1, s, a) = (1,0,0) (1,1,1) (1,2,0) (1,4,0), r = 1..4.
        // XᵀX = [[4, 7, 1], [7, 21, 1], [1, 1, 1]], Xᵀr = [10, 24, 2]. Rows 1 and 2 minus row 3:
        // 3 w0 + 6 w1 = 8, 6 w0 + 20 w1 = 22 -> w1 = 0.75, w0 = 7/6, w2 = 2 − 7/6 − 0.75 = 1/12.
        let Reward::Fitted(w) = m.reward() else {
            panic!("fitted reward")
        };
        for (got, want) in w.iter().zip([7.0 / 6.0, 0.75, 1.0 / 12.0]) {
            assert!((got - want).abs() < 1e-9, "{w:?}");
        }
    }

    #[test]
    fn noisy_fit_by_hand() {
        // Transitions with φ = [1, s, a] where a = 0 and s alternates 0, 1: the fit of s' on
        // [1, s] is the mean of s' per s value. Episodes (0 -> 1), (0 -> 3), (1 -> 2), (1 -> 6)
        // (two-step episodes): mean at s=0 is 2, at s=1 is 4 -> w0 = 2, w1 = 2, the a column is
        // all zero (ridged to w2 = 0). Residuals ±1, ±2: RSS = 1 + 1 + 4 + 4 = 10, σ̂² = 10/4.
        let mut sums = RegressionSums::new(LR1);
        for (s, n) in [(0.0, 1.0), (0.0, 3.0), (1.0, 2.0), (1.0, 6.0)] {
            sums.add_episode(&[s, n], &[0.0, 0.0], &[0.0, 0.0], 1.0);
        }
        let m = sums.fit(RewardKind::Fitted).unwrap();
        assert!((m.weights()[0] - 2.0).abs() < 1e-6 && (m.weights()[1] - 2.0).abs() < 1e-6);
        assert!((m.std()[0] - 2.5f64.sqrt()).abs() < 1e-6, "{:?}", m.std());
        // ln N(3; 2, 2.5) = −½ ln(2π·2.5) − 1/5.
        let want = -0.5 * (std::f64::consts::TAU * 2.5).ln() - 0.2;
        assert!((m.log_density(&[0.0], &[0.0], &[3.0]) - want).abs() < 1e-6);
    }

    /// Episodes of s' = 0.5 + 0.9 s − 0.3 a + 0.2 z, a ~ N(0, 1), 10 steps each.
    fn linear_episode(rng: &mut EnvRng) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (mut s, mut a, mut r) = (vec![standard_normal(rng)], Vec::new(), Vec::new());
        for t in 0..10 {
            a.push(standard_normal(rng));
            r.push(s[t]);
            if t < 9 {
                s.push(0.5 + 0.9 * s[t] - 0.3 * a[t] + 0.2 * standard_normal(rng));
            }
        }
        (s, a, r)
    }

    #[test]
    fn recovers_linear_gaussian_dynamics_within_standard_errors() {
        let mut rng = EnvRng::seed_from_u64(11);
        let mut sums = RegressionSums::new(LR1);
        for _ in 0..500 {
            let (s, a, r) = linear_episode(&mut rng);
            sums.add_episode(&s, &a, &r, 1.0);
        }
        let m = sums.fit(RewardKind::Fitted).unwrap();
        // 4500 transitions; s has variance ≈ (0.09·... ) of order 1, a variance 1: the
        // standard error of each weight is about σ/√(n var) ≈ 0.2/√4500·(1 to 2) ≤ 0.006;
        // 5 standard errors: 0.03.
        for (got, want) in m.weights().iter().zip([0.5, 0.9, -0.3]) {
            assert!((got - want).abs() < 0.03, "{:?}", m.weights());
        }
        // σ̂² has relative standard error √(2/n) ≈ 0.021; 5 of them on σ̂: ≈ 5%.
        assert!((m.std()[0] - 0.2).abs() < 0.01, "{:?}", m.std());
    }

    #[test]
    fn multiplicities_equal_repeated_episodes() {
        let mut rng = EnvRng::seed_from_u64(5);
        let episodes: Vec<_> = (0..4).map(|_| linear_episode(&mut rng)).collect();
        let per_episode: Vec<RegressionSums> = episodes
            .iter()
            .map(|(s, a, r)| {
                let mut e = RegressionSums::new(LR1);
                e.add_episode(s, a, r, 1.0);
                e
            })
            .collect();
        let times = [2.0, 0.0, 1.0, 3.0];
        let mut weighted = RegressionSums::new(LR1);
        let mut repeated = RegressionSums::new(LR1);
        for (i, &c) in times.iter().enumerate() {
            weighted.add_scaled(per_episode[i].as_slice(), c);
            for _ in 0..c as usize {
                let (s, a, r) = &episodes[i];
                repeated.add_episode(s, a, r, 1.0);
            }
        }
        let (a, b) = (
            weighted.fit(RewardKind::Fitted).unwrap(),
            repeated.fit(RewardKind::Fitted).unwrap(),
        );
        for (x, y) in a.weights().iter().zip(b.weights()) {
            assert!((x - y).abs() < 1e-10);
        }
        assert!((a.std()[0] - b.std()[0]).abs() < 1e-10);
        assert_eq!(a.reward(), b.reward());
    }

    #[test]
    fn no_transition_is_a_usage_error() {
        let mut sums = RegressionSums::new(LR1);
        sums.add_episode(&[1.0], &[0.0], &[1.0], 1.0);
        assert!(sums.fit(RewardKind::Fitted).unwrap_err().is_usage());
    }
}
