//! Linear softmax: discrete actions with preferences linear in features of the observation (the
//! Cart Pole policies of Section 4.5, "a softmax distribution over actions where the logits
//! come from a linear combination of state variables").
//!
//! # Formula
//! With features φ(s) ∈ ℝ^F ([`super::features`]), weights θ_a ∈ ℝ^F per action a and a
//! temperature τ > 0:
//! π(a|s) = exp(θ_a·φ(s) / τ) / Σ_b exp(θ_b·φ(s) / τ), and
//! ∂ ln π(a|s) / ∂θ_{b,k} = (1[b = a] − π(b|s)) φ_k(s) / τ.
//! Over `one_hot` features this is the tabular softmax of Appendix F.1.1 (θ_{a,s} = θ_sa).
//!
//! # Example
//! ```
//! use ripe::domains::env::Point;
//! use ripe::policies::Policy;
//! use ripe::policies::features::FeatureMap;
//! use ripe::policies::linear_softmax::LinearSoftmaxPolicy;
//!
//! // φ(s) = (1, s); θ_0 = (0, 0), θ_1 = (0, 1): at s = ln 3, π = (1, 3) / 4.
//! let p = LinearSoftmaxPolicy::new(FeatureMap::identity(1), &[vec![0.0, 0.0], vec![0.0, 1.0]], 1.0)?;
//! let s = Point::Vector(vec![3f64.ln()]);
//! assert!((p.prob(&s, &Point::Discrete(1)) - 0.75).abs() < 1e-15);
//! # Ok::<(), String>(())
//! ```

use rand::RngExt;

use super::Policy;
use super::features::{Encoded, FeatureMap};
use super::scratch::with_scratch;
use crate::domains::env::{EnvRng, Point, Space};
use crate::domains::sample::draw;
use crate::policy::PolicySpec;

/// A softmax over `num_actions` actions with logits θ_a·φ(s) / τ.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearSoftmaxPolicy {
    features: FeatureMap,
    num_actions: usize,
    temperature: f64,
    /// θ, row-major: `weights[a * F + k]` = θ_{a,k}.
    weights: Vec<f64>,
}

impl LinearSoftmaxPolicy {
    /// The policy of weight rows `weights[a]` = θ_a (each of length F) at temperature τ.
    ///
    /// # Errors
    /// A description of: no actions, a row whose length is not the number of features, a
    /// non-finite weight, or a temperature that is not a positive number.
    pub fn new(
        features: FeatureMap,
        weights: &[Vec<f64>],
        temperature: f64,
    ) -> Result<Self, String> {
        if weights.is_empty() {
            return Err(
                "a linear_softmax policy needs at least one action (one weight row)".into(),
            );
        }
        let f = features.num_features();
        if let Some(a) = weights.iter().position(|row| row.len() != f) {
            return Err(format!(
                "weights[{a}] has {} entries, the features have {f}",
                weights[a].len()
            ));
        }
        let mut p = LinearSoftmaxPolicy::uniform(features, weights.len(), temperature)?;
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

    /// The uniform policy: all weights zero.
    ///
    /// # Errors
    /// A description of zero actions or a temperature that is not a positive number.
    pub fn uniform(
        features: FeatureMap,
        num_actions: usize,
        temperature: f64,
    ) -> Result<Self, String> {
        if num_actions == 0 {
            return Err("a linear_softmax policy needs at least one action".into());
        }
        if !(temperature.is_finite() && temperature > 0.0) {
            return Err(format!(
                "temperature {temperature} is not a positive number"
            ));
        }
        let weights = vec![0.0; num_actions * features.num_features()];
        Ok(LinearSoftmaxPolicy {
            features,
            num_actions,
            temperature,
            weights,
        })
    }

    /// φ.
    pub fn features(&self) -> &FeatureMap {
        &self.features
    }

    /// |A|.
    pub fn num_actions(&self) -> usize {
        self.num_actions
    }

    /// τ.
    pub fn temperature(&self) -> f64 {
        self.temperature
    }

    /// Writes π(·|s) into `out` (`out.len() == num_actions()`); false, with NaN written, when
    /// the observation does not fit the features.
    pub fn probs(&self, observation: &Point, out: &mut [f64]) -> bool {
        with_scratch(self.features.num_features(), |phi| {
            let enc = self.features.encode(observation, phi);
            self.logits(enc, phi, out);
            let sum = exp_in_place(out);
            out.iter_mut().for_each(|e| *e /= sum);
            enc != Encoded::Invalid
        })
    }

    /// Writes the shifted logits θ_b·φ(s)/τ − max_c θ_c·φ(s)/τ into `z` (so the largest is 0 and
    /// exp cannot overflow).
    #[inline]
    fn logits(&self, enc: Encoded, phi: &[f64], z: &mut [f64]) {
        self.features.matvec(enc, phi, &self.weights, z);
        let inv_tau = 1.0 / self.temperature;
        let max = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        z.iter_mut().for_each(|v| *v = (*v - max) * inv_tau);
    }

    /// Runs `f` on the encoding, φ and the shifted logits of `observation`.
    #[inline]
    fn with_logits<R>(
        &self,
        observation: &Point,
        f: impl FnOnce(Encoded, &[f64], &mut [f64]) -> R,
    ) -> R {
        let nf = self.features.num_features();
        with_scratch(nf + self.num_actions, |buf| {
            let (phi, z) = buf.split_at_mut(nf);
            let enc = self.features.encode(observation, phi);
            self.logits(enc, phi, z);
            f(enc, phi, z)
        })
    }
}

/// Replaces every x by e^x and returns Σ e^x.
#[inline]
fn exp_in_place(x: &mut [f64]) -> f64 {
    let mut sum = 0.0;
    for v in x.iter_mut() {
        *v = v.exp();
        sum += *v;
    }
    sum
}

impl Policy for LinearSoftmaxPolicy {
    fn num_params(&self) -> usize {
        self.weights.len()
    }

    fn params(&self) -> Vec<f64> {
        self.weights.clone()
    }

    fn set_params(&mut self, params: &[f64]) {
        self.weights.copy_from_slice(params);
    }

    fn prob(&self, observation: &Point, action: &Point) -> f64 {
        match action {
            Point::Discrete(a) if *a < self.num_actions => {
                self.with_logits(observation, |_, _, z| {
                    let sum = exp_in_place(z);
                    z[*a] / sum
                })
            }
            _ => 0.0,
        }
    }

    fn log_prob(&self, observation: &Point, action: &Point) -> f64 {
        match action {
            Point::Discrete(a) if *a < self.num_actions => {
                self.with_logits(observation, |_, _, z| {
                    let za = z[*a];
                    za - exp_in_place(z).ln()
                })
            }
            _ => f64::NEG_INFINITY,
        }
    }

    fn grad_log_prob(&self, observation: &Point, action: &Point, grad: &mut [f64]) {
        let a = match *action {
            Point::Discrete(a) if a < self.num_actions => a,
            _ => {
                grad.fill(0.0);
                return;
            }
        };
        let inv_tau = 1.0 / self.temperature;
        self.with_logits(observation, |enc, phi, z| {
            let scale = inv_tau / exp_in_place(z);
            // z becomes the coefficient (1[b = a] − π(b|s)) / τ of φ in row b.
            z.iter_mut().for_each(|e| *e *= -scale);
            z[a] += inv_tau;
            self.features.outer(enc, phi, z, grad);
        });
    }

    fn sample(&self, observation: &Point, rng: &mut EnvRng, out: &mut Point) {
        let u = rng.random::<f64>();
        let a = self.with_logits(observation, |_, _, z| {
            let sum = exp_in_place(z);
            draw(z, u * sum)
        });
        *out = Point::Discrete(a);
    }

    fn to_spec(&self) -> PolicySpec {
        PolicySpec::LinearSoftmax {
            features: self.features.spec().clone(),
            weights: self
                .weights
                .chunks(self.features.num_features())
                .map(<[f64]>::to_vec)
                .collect(),
            temperature: self.temperature,
        }
    }

    fn check_spaces(&self, observation: &Space, action: &Space) -> Result<(), String> {
        self.features.check_space(observation)?;
        match action {
            Space::Discrete { n } if *n == self.num_actions => Ok(()),
            other => Err(format!(
                "the policy chooses among {} discrete actions, the action space is {other:?}",
                self.num_actions
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::policies::features::FeatureSpec;
    use crate::policies::softmax::SoftmaxPolicy;
    use crate::policies::test_support::{assert_gradient_matches, random_vec};

    fn random_policy(
        spec: FeatureSpec,
        actions: usize,
        tau: f64,
        rng: &mut EnvRng,
    ) -> LinearSoftmaxPolicy {
        let mut p =
            LinearSoftmaxPolicy::uniform(FeatureMap::new(&spec).unwrap(), actions, tau).unwrap();
        let theta = random_vec(rng, p.num_params(), 1.0);
        p.set_params(&theta);
        p
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let mut rng = EnvRng::seed_from_u64(1);
        for (spec, obs) in [
            (
                FeatureSpec::Polynomial { dim: 3, degree: 2 },
                Point::Vector(vec![0.3, -1.2, 0.7]),
            ),
            (
                FeatureSpec::Identity { dim: 2 },
                Point::Vector(vec![2.0, -0.5]),
            ),
            (FeatureSpec::OneHot { n: 5 }, Point::Discrete(3)),
        ] {
            for tau in [1.0, 0.6] {
                let mut p = random_policy(spec.clone(), 4, tau, &mut rng);
                for a in 0..4 {
                    assert_gradient_matches(&mut p, &obs, &Point::Discrete(a), 1e-8);
                }
            }
        }
    }

    #[test]
    fn probabilities_sum_to_one_and_match_hand_computation() {
        let mut rng = EnvRng::seed_from_u64(2);
        let p = random_policy(
            FeatureSpec::Polynomial { dim: 2, degree: 3 },
            5,
            0.8,
            &mut rng,
        );
        let s = Point::Vector(vec![0.4, -0.9]);
        let total: f64 = (0..5).map(|a| p.prob(&s, &Point::Discrete(a))).sum();
        assert!((total - 1.0).abs() < 1e-14, "{total}");
        let mut probs = vec![0.0; 5];
        assert!(p.probs(&s, &mut probs));
        for (a, q) in probs.iter().enumerate() {
            assert!((q - p.prob(&s, &Point::Discrete(a))).abs() < 1e-15);
        }
        // Out of range: probability 0; an observation the features do not take: NaN.
        assert_eq!(p.prob(&s, &Point::Discrete(5)), 0.0);
        assert!(
            p.prob(&Point::Vector(vec![1.0]), &Point::Discrete(0))
                .is_nan()
        );
        assert!(!p.probs(&Point::Discrete(0), &mut probs));
        // Huge logits do not overflow.
        let big = LinearSoftmaxPolicy::new(
            FeatureMap::identity(1),
            &[vec![1e300, 0.0], vec![1e300, 0.0]],
            1.0,
        )
        .unwrap();
        assert_eq!(
            big.prob(&Point::Vector(vec![0.0]), &Point::Discrete(0)),
            0.5
        );
    }

    #[test]
    fn one_hot_features_give_the_tabular_softmax() {
        let theta = vec![vec![0.3, -0.2, 1.0], vec![0.0, 0.5, -1.0]];
        let tab = SoftmaxPolicy::new(&theta, 0.7).unwrap();
        // θ_{a,s} = θ_sa: transpose the table.
        let weights: Vec<Vec<f64>> = (0..3)
            .map(|a| theta.iter().map(|row| row[a]).collect())
            .collect();
        let lin = LinearSoftmaxPolicy::new(
            FeatureMap::new(&FeatureSpec::OneHot { n: 2 }).unwrap(),
            &weights,
            0.7,
        )
        .unwrap();
        for s in 0..2 {
            for a in 0..3 {
                let (o, x) = (Point::Discrete(s), Point::Discrete(a));
                assert!((lin.prob(&o, &x) - tab.prob(&o, &x)).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn sampling_is_seeded_and_follows_the_probabilities() {
        let mut rng = EnvRng::seed_from_u64(3);
        let p = random_policy(FeatureSpec::Identity { dim: 2 }, 3, 1.0, &mut rng);
        let s = Point::Vector(vec![0.5, 0.25]);
        let run = |seed: u64| {
            let mut rng = EnvRng::seed_from_u64(seed);
            let mut out = Point::Discrete(0);
            (0..40_000)
                .map(|_| {
                    p.sample(&s, &mut rng, &mut out);
                    out.as_discrete().unwrap()
                })
                .collect::<Vec<_>>()
        };
        let draws = run(9);
        assert_eq!(draws, run(9));
        assert_ne!(draws, run(10));
        for a in 0..3 {
            let q = p.prob(&s, &Point::Discrete(a));
            let freq = draws.iter().filter(|&&x| x == a).count() as f64 / draws.len() as f64;
            let se = (q * (1.0 - q) / draws.len() as f64).sqrt();
            assert!((freq - q).abs() < 4.0 * se, "action {a}: {freq} vs {q}");
        }
    }

    #[test]
    fn spaces_are_checked() {
        let p = LinearSoftmaxPolicy::uniform(FeatureMap::identity(2), 3, 1.0).unwrap();
        assert!(
            p.check_spaces(&Space::unbounded(2), &Space::Discrete { n: 3 })
                .is_ok()
        );
        assert!(
            p.check_spaces(&Space::unbounded(2), &Space::Discrete { n: 4 })
                .is_err()
        );
        assert!(
            p.check_spaces(&Space::unbounded(3), &Space::Discrete { n: 3 })
                .is_err()
        );
        assert!(
            p.check_spaces(&Space::unbounded(2), &Space::unbounded(3))
                .is_err()
        );
    }

    #[test]
    fn invalid_construction_is_rejected() {
        let f = FeatureMap::identity(1);
        assert!(LinearSoftmaxPolicy::new(f.clone(), &[], 1.0).is_err());
        assert!(LinearSoftmaxPolicy::new(f.clone(), &[vec![0.0]], 1.0).is_err());
        assert!(LinearSoftmaxPolicy::new(f.clone(), &[vec![0.0, f64::NAN]], 1.0).is_err());
        assert!(LinearSoftmaxPolicy::new(f, &[vec![0.0, 1.0]], 0.0).is_err());
    }
}
