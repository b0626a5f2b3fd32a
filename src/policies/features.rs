//! Feature maps φ(s): the vector a linear policy takes inner products with.
//!
//! - `identity { dim }`: φ(s) = (1, s_1, …, s_d), the observation with a constant for the bias.
//! - `polynomial { dim, degree }`: every monomial of the coordinates of total degree ≤ k,
//!   the constant included (the basis of the Linear Dynamical System policies, Section 5.5.2.3
//!   and Appendix D, with k = 2).
//! - `one_hot { n }`: φ(s) = e_s for a discrete observation s ∈ {0, …, n − 1}; a linear softmax
//!   over it is the tabular softmax of Appendix F.1.1.
//!
//! # Formula
//! A polynomial map of degree k on d coordinates has C(d + k, k) features, ordered by degree and
//! then lexicographically by variable index (the order of scikit-learn's `PolynomialFeatures`):
//! for d = 2, k = 2, φ(s) = (1, s_1, s_2, s_1², s_1 s_2, s_2²); for d = 4, k = 2 there are
//! C(6, 2) = 15. A discrete observation i is read as the one-coordinate vector (i) by the
//! `identity` and `polynomial` maps of `dim` 1.
//!
//! # Example
//! ```
//! use ripe::domains::env::Point;
//! use ripe::policies::features::{FeatureMap, FeatureSpec};
//!
//! let phi = FeatureMap::new(&FeatureSpec::Polynomial { dim: 2, degree: 2 }).unwrap();
//! assert_eq!(phi.num_features(), 6);
//! let mut out = vec![0.0; 6];
//! assert!(phi.write(&Point::Vector(vec![2.0, 3.0]), &mut out));
//! // (1, s_1, s_2, s_1², s_1 s_2, s_2²) at s = (2, 3).
//! assert_eq!(out, [1.0, 2.0, 3.0, 4.0, 6.0, 9.0]);
//! ```

use serde::{Deserialize, Serialize};

use crate::domains::env::{Point, Space};

/// The most features a map may have (a guard against a degree that would exhaust memory).
pub const MAX_FEATURES: usize = 1 << 20;

/// A feature map as written in a policy file (`"features": {"kind": "polynomial", …}`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FeatureSpec {
    /// φ(s) = (1, s_1, …, s_d).
    Identity {
        /// d, the length of the observation vector.
        dim: usize,
    },
    /// All monomials of total degree ≤ `degree`, the constant first.
    Polynomial {
        /// d, the length of the observation vector.
        dim: usize,
        /// k ≥ 0.
        degree: usize,
    },
    /// φ(s) = e_s for a discrete observation s < n.
    OneHot {
        /// n, the number of discrete observations.
        n: usize,
    },
}

/// What [`FeatureMap::encode`] made of an observation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Encoded {
    /// φ(s) was written densely into the buffer.
    Dense,
    /// φ(s) = e_i (nothing was written).
    Index(usize),
    /// The observation does not fit the map.
    Invalid,
}

/// A validated feature map: its spec and, for polynomials, the recipe that builds each monomial
/// of degree ≥ 2 as a coordinate times an earlier monomial.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureMap {
    spec: FeatureSpec,
    num_features: usize,
    /// (variable i, earlier feature m): φ_j = s_i · φ_m for j = d + 1, d + 2, ….
    recipe: Vec<(u32, u32)>,
}

impl FeatureMap {
    /// Checks `spec` and builds the map.
    ///
    /// # Errors
    /// A description of a `one_hot` map with n = 0, or of a map with more than
    /// [`MAX_FEATURES`] features.
    pub fn new(spec: &FeatureSpec) -> Result<Self, String> {
        let (num_features, recipe) = match *spec {
            FeatureSpec::Identity { dim } => (checked_features(dim.checked_add(1))?, Vec::new()),
            FeatureSpec::Polynomial { dim, degree } => {
                let n = checked_features(binomial(dim, degree))?;
                (n, polynomial_recipe(dim, degree))
            }
            FeatureSpec::OneHot { n } => {
                if n == 0 {
                    return Err("a one_hot feature map needs n ≥ 1".into());
                }
                (checked_features(Some(n))?, Vec::new())
            }
        };
        Ok(FeatureMap {
            spec: spec.clone(),
            num_features,
            recipe,
        })
    }

    /// φ(s) = (1, s_1, …, s_d).
    pub fn identity(dim: usize) -> Self {
        FeatureMap {
            spec: FeatureSpec::Identity { dim },
            num_features: dim + 1,
            recipe: Vec::new(),
        }
    }

    /// The spec, as written in a policy file.
    pub fn spec(&self) -> &FeatureSpec {
        &self.spec
    }

    /// The number of features, the length of φ(s).
    pub fn num_features(&self) -> usize {
        self.num_features
    }

    /// A readable name per feature: `1`, `s0`, `s0*s1`, `s1^2`, … (coordinates from 0), or
    /// `s=3` for a one-hot feature.
    pub fn feature_names(&self) -> Vec<String> {
        match self.spec {
            FeatureSpec::OneHot { n } => (0..n).map(|i| format!("s={i}")).collect(),
            FeatureSpec::Identity { dim } | FeatureSpec::Polynomial { dim, .. } => {
                // Exponents per feature, built with the same recipe as the values.
                let mut exps: Vec<Vec<u32>> = vec![vec![0; dim]];
                for i in 0..dim.min(self.num_features - 1) {
                    let mut e = vec![0; dim];
                    e[i] = 1;
                    exps.push(e);
                }
                for &(i, m) in &self.recipe {
                    let mut e = exps[m as usize].clone();
                    e[i as usize] += 1;
                    exps.push(e);
                }
                exps.iter()
                    .map(|e| {
                        let parts: Vec<String> = e
                            .iter()
                            .enumerate()
                            .filter(|(_, p)| **p > 0)
                            .map(|(i, &p)| {
                                if p == 1 {
                                    format!("s{i}")
                                } else {
                                    format!("s{i}^{p}")
                                }
                            })
                            .collect();
                        if parts.is_empty() {
                            "1".to_string()
                        } else {
                            parts.join("*")
                        }
                    })
                    .collect()
            }
        }
    }

    /// Writes φ(`observation`) into `out` (`out.len() == num_features()`).
    ///
    /// Returns false, with `out` filled with NaN, when the observation does not fit the map: a
    /// vector of another length, a discrete observation for a map of `dim` > 1, a vector for a
    /// one-hot map, or an id ≥ n.
    pub fn write(&self, observation: &Point, out: &mut [f64]) -> bool {
        match self.encode(observation, out) {
            Encoded::Dense => true,
            Encoded::Index(i) => {
                out.fill(0.0);
                out[i] = 1.0;
                true
            }
            Encoded::Invalid => {
                out.fill(f64::NAN);
                false
            }
        }
    }

    /// Whether observations of `space` fit the map.
    ///
    /// # Errors
    /// A description of the mismatch.
    pub fn check_space(&self, space: &Space) -> Result<(), String> {
        match (&self.spec, space) {
            (FeatureSpec::OneHot { n }, Space::Discrete { n: m }) if m <= n => Ok(()),
            (FeatureSpec::OneHot { n }, Space::Discrete { n: m }) => Err(format!(
                "the one_hot features cover {n} observations, the space has {m}"
            )),
            (FeatureSpec::OneHot { .. }, Space::Box { .. }) => {
                Err("one_hot features need discrete observations, the space is a box".into())
            }
            (FeatureSpec::Identity { dim } | FeatureSpec::Polynomial { dim, .. }, space) => {
                let ok = match space {
                    Space::Discrete { .. } => *dim == 1,
                    Space::Box { low, .. } => low.len() == *dim,
                };
                if ok {
                    Ok(())
                } else {
                    Err(format!(
                        "the features read observations of dimension {dim}, the space has dimension {}",
                        space.dim()
                    ))
                }
            }
        }
    }

    /// Writes φ(s) densely into `out`, or says which single feature is 1 (one-hot maps write
    /// nothing, so their buffer may be stale).
    #[inline]
    pub(crate) fn encode(&self, observation: &Point, out: &mut [f64]) -> Encoded {
        let (dim, scalar);
        let s: &[f64] = match (&self.spec, observation) {
            (FeatureSpec::OneHot { n }, Point::Discrete(i)) if i < n => return Encoded::Index(*i),
            (FeatureSpec::OneHot { .. }, _) => return Encoded::Invalid,
            (FeatureSpec::Identity { dim: d } | FeatureSpec::Polynomial { dim: d, .. }, obs) => {
                dim = *d;
                match obs {
                    Point::Vector(v) if v.len() == dim => v,
                    Point::Discrete(i) if dim == 1 => {
                        scalar = [*i as f64];
                        &scalar
                    }
                    _ => return Encoded::Invalid,
                }
            }
        };
        out[0] = 1.0;
        if self.num_features > 1 {
            out[1..=dim].copy_from_slice(s);
        }
        for (j, &(i, m)) in (dim + 1..).zip(&self.recipe) {
            out[j] = s[i as usize] * out[m as usize];
        }
        Encoded::Dense
    }

    /// `out[r] = Σ_k weights[r·F + k] φ_k` for r < `out.len()`, F = `num_features()`, from an
    /// encoding of φ (`phi` holds φ when it is dense).
    #[inline]
    pub(crate) fn matvec(&self, encoded: Encoded, phi: &[f64], weights: &[f64], out: &mut [f64]) {
        let f = self.num_features;
        match encoded {
            Encoded::Dense => {
                for (o, row) in out.iter_mut().zip(weights.chunks_exact(f)) {
                    *o = dot(row, &phi[..f]);
                }
            }
            Encoded::Index(i) => {
                for (r, o) in out.iter_mut().enumerate() {
                    *o = weights[r * f + i];
                }
            }
            Encoded::Invalid => out.fill(f64::NAN),
        }
    }

    /// `grad[r·F + k] = coef[r] φ_k` for r < `coef.len()` (the gradient of a linear output
    /// with respect to its weight matrix), from an encoding of φ.
    #[inline]
    pub(crate) fn outer(&self, encoded: Encoded, phi: &[f64], coef: &[f64], grad: &mut [f64]) {
        let f = self.num_features;
        let rows = grad[..coef.len() * f].chunks_exact_mut(f).zip(coef);
        match encoded {
            Encoded::Dense => {
                for (row, &c) in rows {
                    for (g, &p) in row.iter_mut().zip(&phi[..f]) {
                        *g = c * p;
                    }
                }
            }
            Encoded::Index(i) => {
                for (row, &c) in rows {
                    row.fill(0.0);
                    row[i] = c;
                }
            }
            Encoded::Invalid => {
                for (row, _) in rows {
                    row.fill(f64::NAN);
                }
            }
        }
    }
}

/// Σ x_i y_i with four independent accumulators.
#[inline]
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut acc = [0.0; 4];
    let (xc, yc) = (x.chunks_exact(4), y.chunks_exact(4));
    let (xr, yr) = (xc.remainder(), yc.remainder());
    for (a, b) in xc.zip(yc) {
        acc[0] += a[0] * b[0];
        acc[1] += a[1] * b[1];
        acc[2] += a[2] * b[2];
        acc[3] += a[3] * b[3];
    }
    let mut tail = 0.0;
    for (a, b) in xr.iter().zip(yr) {
        tail += a * b;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

fn checked_features(n: Option<usize>) -> Result<usize, String> {
    match n {
        Some(n) if n <= MAX_FEATURES => Ok(n),
        _ => Err(format!(
            "the feature map would have more than {MAX_FEATURES} features"
        )),
    }
}

/// C(d + k, k), the number of monomials of degree ≤ k in d variables, or None past `usize`.
fn binomial(d: usize, k: usize) -> Option<usize> {
    // C(d + k, k) = Π_{i=1..k} (d + i) / i; every partial product is itself a binomial.
    let mut c: u128 = 1;
    for i in 1..=k as u128 {
        c = c.checked_mul(d as u128 + i)? / i;
        if c > MAX_FEATURES as u128 {
            return None;
        }
    }
    usize::try_from(c).ok()
}

/// How to build the monomials of degree 2..=k: each is s_i times a monomial of the previous
/// degree whose lowest variable is ≥ i (features 0..=d are 1, s_1, …, s_d).
fn polynomial_recipe(dim: usize, degree: usize) -> Vec<(u32, u32)> {
    let mut recipe = Vec::new();
    if degree < 2 {
        return recipe;
    }
    // Lowest variable of every feature so far (the constant has none).
    let mut lowest: Vec<usize> = std::iter::once(usize::MAX).chain(0..dim).collect();
    let mut prev = 1..dim + 1;
    for _ in 2..=degree {
        let start = lowest.len();
        for i in 0..dim {
            for m in prev.clone() {
                if lowest[m] >= i {
                    recipe.push((i as u32, m as u32));
                    lowest.push(i);
                }
            }
        }
        prev = start..lowest.len();
    }
    recipe
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(spec: FeatureSpec) -> FeatureMap {
        FeatureMap::new(&spec).unwrap()
    }

    #[test]
    fn polynomial_counts_are_binomials() {
        // A second-order polynomial of a 4-D state has C(6, 2) = 15 terms.
        assert_eq!(
            map(FeatureSpec::Polynomial { dim: 4, degree: 2 }).num_features(),
            15
        );
        assert_eq!(
            map(FeatureSpec::Polynomial { dim: 2, degree: 3 }).num_features(),
            10
        );
        assert_eq!(
            map(FeatureSpec::Polynomial { dim: 3, degree: 0 }).num_features(),
            1
        );
        assert_eq!(
            map(FeatureSpec::Polynomial { dim: 3, degree: 1 }).num_features(),
            4
        );
        assert_eq!(map(FeatureSpec::Identity { dim: 3 }).num_features(), 4);
        for (d, k) in [(1, 5), (3, 3), (5, 4), (6, 2)] {
            let m = map(FeatureSpec::Polynomial { dim: d, degree: k });
            assert_eq!(m.recipe.len() + d + 1, m.num_features(), "d = {d}, k = {k}");
        }
        assert!(
            FeatureMap::new(&FeatureSpec::Polynomial {
                dim: 100,
                degree: 10
            })
            .is_err()
        );
        assert!(FeatureMap::new(&FeatureSpec::OneHot { n: 0 }).is_err());
    }

    #[test]
    fn polynomial_values_and_order() {
        let m = map(FeatureSpec::Polynomial { dim: 3, degree: 3 });
        let s = [2.0, 3.0, 5.0];
        let mut out = vec![0.0; m.num_features()];
        assert!(m.write(&Point::Vector(s.to_vec()), &mut out));
        // Each feature is the monomial its name says.
        for (name, value) in m.feature_names().iter().zip(&out) {
            let expected: f64 = name
                .split('*')
                .filter(|p| *p != "1")
                .map(|p| {
                    let (var, pow) = p[1..].split_once('^').unwrap_or((&p[1..], "1"));
                    s[var.parse::<usize>().unwrap()].powi(pow.parse().unwrap())
                })
                .product();
            assert_eq!(*value, expected, "{name}");
        }
        assert_eq!(
            m.feature_names()[..10],
            [
                "1", "s0", "s1", "s2", "s0^2", "s0*s1", "s0*s2", "s1^2", "s1*s2", "s2^2"
            ]
        );
        assert_eq!(m.feature_names()[10..13], ["s0^3", "s0^2*s1", "s0^2*s2"]);
    }

    #[test]
    fn identity_discrete_and_one_hot() {
        let m = FeatureMap::identity(2);
        let mut out = vec![0.0; 3];
        assert!(m.write(&Point::Vector(vec![-1.0, 4.0]), &mut out));
        assert_eq!(out, [1.0, -1.0, 4.0]);
        assert!(!m.write(&Point::Vector(vec![1.0]), &mut out));
        assert!(out.iter().all(|x| x.is_nan()));
        assert!(!m.write(&Point::Discrete(1), &mut out));
        let scalar = map(FeatureSpec::Polynomial { dim: 1, degree: 2 });
        let mut out = vec![0.0; 3];
        assert!(scalar.write(&Point::Discrete(3), &mut out));
        assert_eq!(out, [1.0, 3.0, 9.0]);
        let hot = map(FeatureSpec::OneHot { n: 3 });
        assert!(hot.write(&Point::Discrete(1), &mut out));
        assert_eq!(out, [0.0, 1.0, 0.0]);
        assert!(!hot.write(&Point::Discrete(3), &mut out));
        assert!(!hot.write(&Point::Vector(vec![0.0]), &mut out));
    }

    #[test]
    fn spaces_are_checked() {
        let hot = map(FeatureSpec::OneHot { n: 4 });
        assert!(hot.check_space(&Space::Discrete { n: 4 }).is_ok());
        assert!(hot.check_space(&Space::Discrete { n: 5 }).is_err());
        assert!(hot.check_space(&Space::unbounded(1)).is_err());
        let poly = map(FeatureSpec::Polynomial { dim: 2, degree: 2 });
        assert!(poly.check_space(&Space::unbounded(2)).is_ok());
        assert!(poly.check_space(&Space::unbounded(3)).is_err());
        assert!(poly.check_space(&Space::Discrete { n: 3 }).is_err());
        assert!(
            FeatureMap::identity(1)
                .check_space(&Space::Discrete { n: 3 })
                .is_ok()
        );
    }

    #[test]
    fn matvec_and_outer_agree_with_dense_features() {
        for spec in [
            FeatureSpec::OneHot { n: 3 },
            FeatureSpec::Polynomial { dim: 1, degree: 2 },
        ] {
            let m = map(spec);
            let obs = Point::Discrete(2);
            let w: Vec<f64> = (0..6).map(|i| f64::from(i) * 0.5 - 1.0).collect();
            let mut phi = vec![0.0; 3];
            let enc = m.encode(&obs, &mut phi);
            let mut out = [0.0; 2];
            m.matvec(enc, &phi, &w, &mut out);
            let mut dense = vec![0.0; 3];
            assert!(m.write(&obs, &mut dense));
            assert_eq!(out[0], dot(&w[..3], &dense));
            assert_eq!(out[1], dot(&w[3..], &dense));
            let mut g = vec![7.0; 6];
            m.outer(enc, &phi, &[2.0, -1.0], &mut g);
            let expected: Vec<f64> = [2.0, -1.0]
                .iter()
                .flat_map(|c| dense.iter().map(move |p| c * p))
                .collect();
            assert_eq!(g, expected);
        }
    }

    #[test]
    fn spec_json_layout() {
        let spec = FeatureSpec::Polynomial { dim: 4, degree: 2 };
        let text = serde_json::to_string(&spec).unwrap();
        assert_eq!(text, r#"{"kind":"polynomial","dim":4,"degree":2}"#);
        assert_eq!(serde_json::from_str::<FeatureSpec>(&text).unwrap(), spec);
        assert!(
            serde_json::from_str::<FeatureSpec>(r#"{"kind":"identity","dim":2,"x":1}"#).is_err()
        );
        assert_eq!(dot(&[1.0, 2.0, 3.0, 4.0, 5.0], &[1.0; 5]), 15.0);
    }
}
