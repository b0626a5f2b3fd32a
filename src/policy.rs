//! Policy files (`schemas/policy.schema.json`) and the tabular form every discrete policy is
//! evaluated in.
//!
//! Kinds:
//! - `tabular`: `num_states`, `num_actions`, `probs[s][a]` = π(a|s).
//! - `softmax`: `theta[s][a]` and `temperature` τ, with
//!   π(a|s) = exp(θ_sa / τ) / Σ_a' exp(θ_sa' / τ) (Appendix F.1.1, with τ = 1 there).
//! - `linear_softmax`: `features` φ, `weights[a]` = θ_a and `temperature` τ, with
//!   π(a|s) ∝ exp(θ_a·φ(s) / τ) ([`crate::policies::linear_softmax`]).
//! - `gaussian_linear`: `features` φ, `weights[j]` = row j of W, `log_std` λ and `learn_std`,
//!   with A ~ N(W φ(s), diag exp(2λ)) ([`crate::policies::gaussian`]).
//! - `gaussian_mlp`: `observation_dim`, `hidden` sizes, `activation`, `layers` (each
//!   `weights[i][j]` and `bias[i]`), `log_std` and `learn_std`, with A ~ N(net(s), diag exp(2λ))
//!   ([`crate::policies::gaussian_mlp`]).
//! - `gaussian_controller`: `controller` π_d and `log_std` λ, with A ~ N(π_d(s), diag exp(2λ))
//!   ([`crate::policies::controller`]).
//! - `linear_walk`: `w` (8 rows of 3), `b` (8), `c` and `log_std` (15), with
//!   A ~ N(π(x, y, t), diag exp(2λ)) around the linear walk policy of Section 7.4.1.3
//!   ([`crate::policies::linear_walk`]).
//! - `walk_engine`: `theta` (the 15 parameters of Table 7.1), optional `names` (their keys, a
//!   guard against a reordered vector) and `log_std` (15), with A ~ N(engine_θ(n, ḡ),
//!   diag exp(2λ)) on `nao-walk-engine` ([`crate::policies::walk_engine`]); without `log_std`
//!   it is the deterministic engine `ripe generate nao-walk --policy` runs, and no [`Policy`].
//!
//! Features are `{"kind": "identity", "dim": d}`, `{"kind": "polynomial", "dim": d, "degree": k}`
//! or `{"kind": "one_hot", "n": n}` ([`crate::policies::features`]).
//!
//! # Example
//! ```
//! use ripe::domains::env::Point;
//! use ripe::policy::PolicySpec;
//!
//! let text = r#"{ "kind": "gaussian_linear", "features": { "kind": "identity", "dim": 1 },
//!                 "weights": [[1.0, 2.0]], "log_std": [0.0] }"#;
//! let spec: PolicySpec = serde_json::from_str(text).unwrap();
//! let policy = spec.to_policy()?;
//! // μ(0.5) = 1 + 2 · 0.5 = 2 and σ = 1: the density at 2 is 1/√(2π).
//! let density = policy.prob(&Point::Vector(vec![0.5]), &Point::Vector(vec![2.0]));
//! assert!((density - 0.398_942_280_401_432_7).abs() < 1e-15);
//! assert!(spec.to_table().is_err(), "a Gaussian policy has no table");
//! # Ok::<(), String>(())
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Location, Result};
use crate::policies::Policy;
use crate::policies::controller::{Controller, GaussianControllerPolicy};
use crate::policies::features::{FeatureMap, FeatureSpec};
use crate::policies::gaussian::GaussianLinearPolicy;
use crate::policies::gaussian_mlp::GaussianMlpPolicy;
use crate::policies::linear_softmax::LinearSoftmaxPolicy;
use crate::policies::linear_walk::GaussianLinearWalkPolicy;
use crate::policies::mlp::{Activation, LayerSpec, Mlp};
use crate::policies::softmax::SoftmaxPolicy;
use crate::policies::softmax_mlp::SoftmaxMlpPolicy;
use crate::policies::walk_engine::GaussianWalkEnginePolicy;
use crate::sim::nao_walk_linear::LinearWalkPolicy;
use crate::sim::walk_params::WalkParams;

/// How far a tabular row may sum from 1.
pub const ROW_SUM_TOLERANCE: f64 = 1e-6;

/// A policy file's contents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PolicySpec {
    /// Explicit action probabilities per state.
    Tabular {
        /// |S|.
        num_states: usize,
        /// |A|.
        num_actions: usize,
        /// `probs[s][a]` = π(a|s).
        probs: Vec<Vec<f64>>,
    },
    /// State-dependent softmax over action preferences.
    Softmax {
        /// `theta[s][a]`, the preference of action a in state s.
        theta: Vec<Vec<f64>>,
        /// τ > 0; 1 unless stated.
        #[serde(default = "one")]
        temperature: f64,
    },
    /// Softmax over discrete actions with logits linear in features of the observation.
    LinearSoftmax {
        /// φ.
        features: FeatureSpec,
        /// `weights[a][k]` = θ_{a,k}: one row of F weights per action.
        weights: Vec<Vec<f64>>,
        /// τ > 0; 1 unless stated.
        #[serde(default = "one")]
        temperature: f64,
    },
    /// Gaussian over real action vectors with a mean linear in features of the observation.
    GaussianLinear {
        /// φ.
        features: FeatureSpec,
        /// `weights[j][k]`: μ_j(s) = Σ_k `weights[j][k]` φ_k(s), one row per action coordinate.
        weights: Vec<Vec<f64>>,
        /// λ_j = ln σ_j, one per action coordinate.
        log_std: Vec<f64>,
        /// Whether λ is a learned parameter; true unless stated.
        #[serde(default = "yes")]
        learn_std: bool,
    },
    /// Gaussian around a hand-coded controller π_d(s), e.g. the cliff world's.
    GaussianController {
        /// Which controller.
        controller: Controller,
        /// λ_j = ln σ_j, one per action coordinate.
        log_std: Vec<f64>,
    },
    /// Gaussian around the linear walk policy of Section 7.4.1.3 (`nao-walk-linear`).
    LinearWalk {
        /// w, one row ⟨w_x, w_y, w_sin⟩ per left joint (8 rows).
        w: Vec<[f64; 3]>,
        /// b per left joint (rad), also the reflection point ψ of the right side (8).
        b: Vec<f64>,
        /// c, the sine's angular frequency (rad/s).
        c: f64,
        /// λ_j = ln σ_j, one per joint (15).
        log_std: Vec<f64>,
    },
    /// The walk engine of Section 7.4.1.4 (`nao-walk-engine`), a Gaussian around it with
    /// `log_std`.
    WalkEngine {
        /// θ in Table 7.1's order ([`crate::sim::walk_params::WalkParams::keys`]).
        theta: Vec<f64>,
        /// θ's keys, which must then be exactly [`crate::sim::walk_params::WalkParams::keys`].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        names: Option<Vec<String>>,
        /// λ_j = ln σ_j, one per joint (15); absent for the deterministic engine.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        log_std: Option<Vec<f64>>,
    },
    /// Gaussian over real action vectors with a neural-network mean.
    GaussianMlp {
        /// The length of the observation vector (the network's input).
        observation_dim: usize,
        /// The sizes of the hidden layers, e.g. `[64, 64]`; `[]` for a linear mean.
        hidden: Vec<usize>,
        /// The hidden layers' nonlinearity; tanh unless stated.
        #[serde(default)]
        activation: Activation,
        /// `hidden.len() + 1` layers, the last one linear with one output per action coordinate.
        layers: Vec<LayerSpec>,
        /// λ_j = ln σ_j, one per action coordinate.
        log_std: Vec<f64>,
        /// Whether λ is a learned parameter; true unless stated.
        #[serde(default = "yes")]
        learn_std: bool,
    },
    /// Softmax over discrete actions with logits from a neural network of the observation.
    SoftmaxMlp {
        /// The length of the observation vector (the network's input).
        observation_dim: usize,
        /// The sizes of the hidden layers, e.g. `[32, 32]`.
        hidden: Vec<usize>,
        /// The hidden layers' nonlinearity; tanh unless stated.
        #[serde(default)]
        activation: Activation,
        /// `hidden.len() + 1` layers, the last one linear with one logit per action.
        layers: Vec<LayerSpec>,
    },
}

/// The network of a policy file's `observation_dim`, `hidden`, `activation` and `layers`.
fn network(
    observation_dim: usize,
    hidden: &[usize],
    activation: Activation,
    layers: &[LayerSpec],
) -> std::result::Result<Mlp, String> {
    if layers.len() != hidden.len() + 1 {
        return Err(format!(
            "hidden has {} sizes, so layers needs {} entries, not {}",
            hidden.len(),
            hidden.len() + 1,
            layers.len()
        ));
    }
    if let Some(l) = hidden
        .iter()
        .zip(layers)
        .position(|(h, layer)| layer.weights.len() != *h)
    {
        return Err(format!(
            "hidden[{l}] is {} but layers[{l}] has {} units",
            hidden[l],
            layers[l].weights.len()
        ));
    }
    Mlp::from_layers(observation_dim, activation, layers)
}

fn one() -> f64 {
    1.0
}

fn yes() -> bool {
    true
}

/// A discrete policy as a dense table: π(a|s) = `probs[s * num_actions + a]`.
///
/// A value of this type is valid: every row is a probability distribution.
#[derive(Debug, Clone, PartialEq)]
pub struct TabularPolicy {
    num_states: usize,
    num_actions: usize,
    probs: Vec<f64>,
}

impl TabularPolicy {
    /// Builds a table from rows.
    ///
    /// # Errors
    /// A usage-free description of the first bad row: wrong length, a negative or non-finite
    /// entry, or a sum further than [`ROW_SUM_TOLERANCE`] from 1.
    pub fn from_rows(rows: &[Vec<f64>]) -> std::result::Result<Self, String> {
        let num_states = rows.len();
        let num_actions = rows.first().map_or(0, Vec::len);
        if num_states == 0 || num_actions == 0 {
            return Err("the policy has no states or no actions".into());
        }
        let mut probs = Vec::with_capacity(num_states * num_actions);
        for (s, row) in rows.iter().enumerate() {
            if row.len() != num_actions {
                return Err(format!(
                    "state {s} has {} action probabilities, state 0 has {num_actions}",
                    row.len()
                ));
            }
            if let Some(a) = row.iter().position(|p| !(p.is_finite() && *p >= 0.0)) {
                return Err(format!("probs[{s}][{a}] = {} is not a probability", row[a]));
            }
            let sum: f64 = row.iter().sum();
            if (sum - 1.0).abs() > ROW_SUM_TOLERANCE {
                return Err(format!(
                    "the probabilities of state {s} sum to {sum}, not 1"
                ));
            }
            probs.extend_from_slice(row);
        }
        Ok(TabularPolicy {
            num_states,
            num_actions,
            probs,
        })
    }

    /// The softmax policy of preferences `theta` at temperature `temperature`.
    ///
    /// # Errors
    /// A description of a non-finite preference, ragged rows or a non-positive temperature.
    pub fn softmax(theta: &[Vec<f64>], temperature: f64) -> std::result::Result<Self, String> {
        if !(temperature.is_finite() && temperature > 0.0) {
            return Err(format!(
                "temperature {temperature} is not a positive number"
            ));
        }
        let rows: Vec<Vec<f64>> = theta
            .iter()
            .enumerate()
            .map(|(s, row)| {
                if let Some(a) = row.iter().position(|x| !x.is_finite()) {
                    return Err(format!("theta[{s}][{a}] = {} is not finite", row[a]));
                }
                Ok(softmax_row(row, temperature))
            })
            .collect::<std::result::Result<_, _>>()?;
        TabularPolicy::from_rows(&rows)
    }

    /// |S|.
    pub fn num_states(&self) -> usize {
        self.num_states
    }

    /// |A|.
    pub fn num_actions(&self) -> usize {
        self.num_actions
    }

    /// π(a|s); the caller guarantees `s < num_states` and `a < num_actions`.
    #[inline]
    pub fn prob(&self, s: usize, a: usize) -> f64 {
        self.probs[s * self.num_actions + a]
    }

    /// π(·|s).
    pub fn row(&self, s: usize) -> &[f64] {
        &self.probs[s * self.num_actions..(s + 1) * self.num_actions]
    }

    /// The whole table, row-major.
    pub fn probs(&self) -> &[f64] {
        &self.probs
    }

    /// The table as a `tabular` policy file.
    pub fn to_spec(&self) -> PolicySpec {
        PolicySpec::Tabular {
            num_states: self.num_states,
            num_actions: self.num_actions,
            probs: self
                .probs
                .chunks(self.num_actions)
                .map(<[f64]>::to_vec)
                .collect(),
        }
    }
}

/// exp(x_a / τ) / Σ exp(x_a' / τ), shifted by the maximum so large preferences do not overflow.
pub fn softmax_row(x: &[f64], temperature: f64) -> Vec<f64> {
    let max = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let e: Vec<f64> = x.iter().map(|v| ((v - max) / temperature).exp()).collect();
    let z: f64 = e.iter().sum();
    e.into_iter().map(|v| v / z).collect()
}

impl PolicySpec {
    /// Whether the policy is of a kind [`PolicySpec::to_table`] turns into a table (tabular,
    /// softmax, linear softmax over one-hot features), valid or not.
    pub fn has_table(&self) -> bool {
        matches!(
            self,
            PolicySpec::Tabular { .. }
                | PolicySpec::Softmax { .. }
                | PolicySpec::LinearSoftmax {
                    features: FeatureSpec::OneHot { .. },
                    ..
                }
        )
    }

    /// The policy as a dense table: `tabular`, `softmax`, and `linear_softmax` over `one_hot`
    /// features (θ_sa = `weights[a][s]`, the same table as the `softmax` kind).
    ///
    /// # Errors
    /// A description of what makes the policy invalid, or that its kind has no table (the other
    /// `linear_softmax` features, `gaussian_linear`, `gaussian_mlp`).
    pub fn to_table(&self) -> std::result::Result<TabularPolicy, String> {
        match self {
            PolicySpec::Tabular {
                num_states,
                num_actions,
                probs,
            } => {
                if probs.len() != *num_states {
                    return Err(format!(
                        "num_states is {num_states} but probs has {} rows",
                        probs.len()
                    ));
                }
                if probs.first().is_some_and(|r| r.len() != *num_actions) {
                    return Err(format!(
                        "num_actions is {num_actions} but probs[0] has {} entries",
                        probs[0].len()
                    ));
                }
                TabularPolicy::from_rows(probs)
            }
            PolicySpec::Softmax { theta, temperature } => {
                TabularPolicy::softmax(theta, *temperature)
            }
            PolicySpec::LinearSoftmax {
                features: features @ FeatureSpec::OneHot { n },
                weights,
                temperature,
            } => {
                // Checks the shapes, then θ_sa = θ_{a,s}: the tabular softmax exactly.
                LinearSoftmaxPolicy::new(FeatureMap::new(features)?, weights, *temperature)?;
                let theta: Vec<Vec<f64>> = (0..*n)
                    .map(|s| weights.iter().map(|row| row[s]).collect())
                    .collect();
                TabularPolicy::softmax(&theta, *temperature)
            }
            other => Err(format!(
                "a {} policy is not tabular (only tabular, softmax and linear_softmax over one_hot \
                 features are)",
                other.kind()
            )),
        }
    }

    /// The same policy with every action coordinate's σ at least `std`: λ_j = max(λ_j, ln
    /// `std`), the mean unchanged. `None` for the kinds without a Gaussian λ (tabular and
    /// softmax policies).
    pub fn with_min_std(&self, std: f64) -> Option<PolicySpec> {
        let mut spec = self.clone();
        let log_std = match &mut spec {
            PolicySpec::GaussianLinear { log_std, .. }
            | PolicySpec::GaussianController { log_std, .. }
            | PolicySpec::LinearWalk { log_std, .. }
            | PolicySpec::GaussianMlp { log_std, .. }
            | PolicySpec::WalkEngine {
                log_std: Some(log_std),
                ..
            } => log_std,
            _ => return None,
        };
        for l in log_std.iter_mut() {
            *l = l.max(std.ln());
        }
        Some(spec)
    }

    /// The `kind` tag of the file.
    pub fn kind(&self) -> &'static str {
        match self {
            PolicySpec::Tabular { .. } => "tabular",
            PolicySpec::Softmax { .. } => "softmax",
            PolicySpec::LinearSoftmax { .. } => "linear_softmax",
            PolicySpec::GaussianLinear { .. } => "gaussian_linear",
            PolicySpec::GaussianMlp { .. } => "gaussian_mlp",
            PolicySpec::GaussianController { .. } => "gaussian_controller",
            PolicySpec::LinearWalk { .. } => "linear_walk",
            PolicySpec::WalkEngine { .. } => "walk_engine",
            PolicySpec::SoftmaxMlp { .. } => "softmax_mlp",
        }
    }

    /// The policy, of whichever kind, as a [`Policy`].
    ///
    /// # Errors
    /// A description of what makes the policy invalid: shapes that do not agree (weight rows
    /// and features, `hidden` and `layers`, `log_std` and the outputs), non-finite numbers, a
    /// non-positive temperature, rows of a table that are not distributions.
    pub fn to_policy(&self) -> std::result::Result<Box<dyn Policy>, String> {
        Ok(match self {
            PolicySpec::Tabular { .. } => Box::new(self.to_table()?),
            PolicySpec::GaussianController {
                controller,
                log_std,
            } => Box::new(GaussianControllerPolicy::new(*controller, log_std)?),
            PolicySpec::LinearWalk { w, b, c, log_std } => {
                let rows = |name: &str, n: usize| {
                    format!("{name} has {n} entries, the walk policy drives 8 left joints")
                };
                let walk = LinearWalkPolicy {
                    w: w.as_slice().try_into().map_err(|_| rows("w", w.len()))?,
                    b: b.as_slice().try_into().map_err(|_| rows("b", b.len()))?,
                    c: *c,
                };
                Box::new(GaussianLinearWalkPolicy::new(walk, log_std)?)
            }
            PolicySpec::WalkEngine {
                theta,
                names,
                log_std,
            } => {
                let params = WalkParams::from_file(theta, names.as_deref())?;
                let log_std = log_std.as_deref().ok_or(
                    "a walk_engine policy without log_std is the deterministic engine: it \
                     acts as a policy only with a σ per joint (log_std, 15 entries)",
                )?;
                Box::new(GaussianWalkEnginePolicy::new(params, log_std)?)
            }
            PolicySpec::Softmax { theta, temperature } => {
                Box::new(SoftmaxPolicy::new(theta, *temperature)?)
            }
            PolicySpec::LinearSoftmax {
                features,
                weights,
                temperature,
            } => Box::new(LinearSoftmaxPolicy::new(
                FeatureMap::new(features)?,
                weights,
                *temperature,
            )?),
            PolicySpec::GaussianLinear {
                features,
                weights,
                log_std,
                learn_std,
            } => Box::new(GaussianLinearPolicy::new(
                FeatureMap::new(features)?,
                weights,
                log_std,
                *learn_std,
            )?),
            PolicySpec::GaussianMlp {
                observation_dim,
                hidden,
                activation,
                layers,
                log_std,
                learn_std,
            } => {
                let net = network(*observation_dim, hidden, *activation, layers)?;
                Box::new(GaussianMlpPolicy::new(net, log_std, *learn_std)?)
            }
            PolicySpec::SoftmaxMlp {
                observation_dim,
                hidden,
                activation,
                layers,
            } => Box::new(SoftmaxMlpPolicy::new(network(
                *observation_dim,
                hidden,
                *activation,
                layers,
            )?)?),
        })
    }

    /// Reads a policy file of any kind, without checking it.
    ///
    /// # Errors
    /// An I/O error, or a data error naming the file for JSON that is not a policy file.
    pub fn read(path: &Path) -> Result<PolicySpec> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        serde_json::from_str(&text).map_err(|e| {
            Error::data(
                Location::file(path),
                format!("not a valid policy file: {e}"),
            )
        })
    }

    /// The file's text: pretty JSON, with the number arrays of the parameterised kinds
    /// (`linear_softmax`, `gaussian_linear`, `gaussian_mlp`) on one line each.
    ///
    /// # Errors
    /// An internal error if serde cannot serialise the spec (a bug).
    pub fn to_json(&self) -> Result<String> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| Error::Internal(format!("cannot serialise a policy: {e}")))?;
        Ok(match self {
            PolicySpec::Tabular { .. } | PolicySpec::Softmax { .. } => text,
            _ => inline_number_arrays(&text),
        })
    }

    /// Reads and checks a policy file.
    ///
    /// # Errors
    /// An I/O error, or a data error naming the file for invalid JSON or an invalid policy.
    pub fn load(path: &Path) -> Result<(PolicySpec, TabularPolicy)> {
        let spec = PolicySpec::read(path)?;
        let table = spec
            .to_table()
            .map_err(|m| Error::data(Location::file(path), format!("invalid policy: {m}")))?;
        Ok((spec, table))
    }

    /// Writes the policy file atomically.
    ///
    /// # Errors
    /// An I/O error.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::io::write::write_text_atomic(path, &(self.to_json()? + "\n"))
    }
}

/// Reads a policy file of any kind as a [`Policy`].
///
/// # Errors
/// An I/O error, or a data error naming the file for invalid JSON or an invalid policy.
pub fn load_policy(path: &Path) -> Result<Box<dyn Policy>> {
    PolicySpec::read(path)?
        .to_policy()
        .map_err(|m| Error::data(Location::file(path), format!("invalid policy: {m}")))
}

/// Pretty JSON with every array of numbers on one line: `"bias": [0.0, 1.5]`.
fn inline_number_arrays(pretty: &str) -> String {
    let lines: Vec<&str> = pretty.lines().collect();
    let number = |line: &str| {
        let t = line.trim().trim_end_matches(',');
        !t.is_empty() && !t.starts_with('"') && t.parse::<f64>().is_ok()
    };
    let mut out = String::with_capacity(pretty.len());
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        if line.ends_with('[') {
            let j = (i + 1..lines.len())
                .find(|&j| !number(lines[j]))
                .unwrap_or(lines.len());
            if j > i + 1 && j < lines.len() && lines[j].trim_start().starts_with(']') {
                let items: Vec<&str> = lines[i + 1..j]
                    .iter()
                    .map(|l| l.trim().trim_end_matches(','))
                    .collect();
                out.push_str(line);
                out.push_str(&items.join(", "));
                out.push_str(lines[j].trim_start());
                out.push('\n');
                i = j + 1;
                continue;
            }
        }
        out.push_str(line);
        out.push('\n');
        i += 1;
    }
    out.pop();
    out
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::domains::env::{EnvRng, Point};
    use crate::policies::test_support::random_vec;

    #[test]
    fn softmax_matches_hand_computation() {
        // θ = [0, ln 3]: e^0 = 1, e^{ln 3} = 3, so π = [1/4, 3/4].
        let p = TabularPolicy::softmax(&[vec![0.0, 3f64.ln()]], 1.0).unwrap();
        assert!((p.prob(0, 0) - 0.25).abs() < 1e-15);
        assert!((p.prob(0, 1) - 0.75).abs() < 1e-15);
        // τ = 2 halves the preferences: [1, √3] / (1 + √3).
        let p = TabularPolicy::softmax(&[vec![0.0, 3f64.ln()]], 2.0).unwrap();
        assert!((p.prob(0, 0) - 1.0 / (1.0 + 3f64.sqrt())).abs() < 1e-15);
    }

    #[test]
    fn huge_preferences_do_not_overflow() {
        let p = TabularPolicy::softmax(&[vec![1000.0, 1000.0]], 1.0).unwrap();
        assert_eq!(p.row(0), &[0.5, 0.5]);
    }

    #[test]
    fn invalid_tables_are_rejected() {
        assert!(TabularPolicy::from_rows(&[vec![0.5, 0.6]]).is_err());
        assert!(TabularPolicy::from_rows(&[vec![1.5, -0.5]]).is_err());
        assert!(TabularPolicy::from_rows(&[vec![1.0], vec![0.5, 0.5]]).is_err());
        assert!(TabularPolicy::softmax(&[vec![0.0]], 0.0).is_err());
    }

    #[test]
    fn json_round_trip() {
        let spec = PolicySpec::Softmax {
            theta: vec![vec![0.0, 1.0]],
            temperature: 1.0,
        };
        let text = serde_json::to_string(&spec).unwrap();
        assert!(text.contains("\"kind\":\"softmax\""));
        let back: PolicySpec = serde_json::from_str(&text).unwrap();
        assert_eq!(back, spec);
        let tab: PolicySpec = serde_json::from_str(
            r#"{"kind":"tabular","num_states":1,"num_actions":2,"probs":[[0.5,0.5]]}"#,
        )
        .unwrap();
        assert_eq!(tab.to_table().unwrap().prob(0, 1), 0.5);
    }

    #[test]
    fn with_min_std_raises_only_the_smaller_deviations() {
        let spec = PolicySpec::GaussianLinear {
            features: FeatureSpec::Identity { dim: 1 },
            weights: vec![vec![1.0, 2.0], vec![3.0, 4.0]],
            log_std: vec![0.01f64.ln(), 0.5f64.ln()],
            learn_std: false,
        };
        let Some(PolicySpec::GaussianLinear {
            weights, log_std, ..
        }) = spec.with_min_std(0.1)
        else {
            panic!("a gaussian_linear spec stays one");
        };
        assert_eq!(weights, vec![vec![1.0, 2.0], vec![3.0, 4.0]]);
        assert!((log_std[0].exp() - 0.1).abs() < 1e-15);
        assert!((log_std[1].exp() - 0.5).abs() < 1e-15);
        let table = PolicySpec::Softmax {
            theta: vec![vec![0.0, 1.0]],
            temperature: 1.0,
        };
        assert_eq!(table.with_min_std(0.1), None);
    }

    /// One policy of every kind with random parameters, and observations it reads.
    fn one_of_each(rng: &mut EnvRng) -> Vec<(Box<dyn Policy>, Vec<Point>)> {
        let vectors = |rng: &mut EnvRng, d: usize| {
            (0..4)
                .map(|_| Point::Vector(random_vec(rng, d, 1.5)))
                .collect()
        };
        let ids = (0..3).map(Point::Discrete).collect::<Vec<_>>();
        let mut out: Vec<(Box<dyn Policy>, Vec<Point>)> = Vec::new();
        out.push((
            Box::new(
                TabularPolicy::from_rows(&[vec![0.2, 0.8], vec![0.5, 0.5], vec![1.0, 0.0]])
                    .unwrap(),
            ),
            ids.clone(),
        ));
        let theta: Vec<Vec<f64>> = (0..3).map(|_| random_vec(rng, 2, 1.0)).collect();
        out.push((
            Box::new(SoftmaxPolicy::new(&theta, 0.9).unwrap()),
            ids.clone(),
        ));
        for (spec, obs) in [
            (
                FeatureSpec::Polynomial { dim: 3, degree: 2 },
                vectors(rng, 3),
            ),
            (FeatureSpec::OneHot { n: 3 }, ids.clone()),
        ] {
            let mut p =
                LinearSoftmaxPolicy::uniform(FeatureMap::new(&spec).unwrap(), 4, 0.7).unwrap();
            p.set_params(&random_vec(rng, p.num_params(), 1.0));
            out.push((Box::new(p), obs));
        }
        for learn_std in [true, false] {
            let features = FeatureMap::new(&FeatureSpec::Polynomial { dim: 2, degree: 3 }).unwrap();
            let mut p =
                GaussianLinearPolicy::zeros(features, &random_vec(rng, 2, 0.5), learn_std).unwrap();
            p.set_params(&random_vec(rng, p.num_params(), 1.0));
            out.push((Box::new(p), vectors(rng, 2)));
        }
        for (sizes, activation) in [
            (vec![4, 8, 8, 2], Activation::Tanh),
            (vec![4, 1], Activation::Relu),
        ] {
            let net = Mlp::glorot(&sizes, activation, rng).unwrap();
            let mut p =
                GaussianMlpPolicy::new(net, &[0.1, -0.2][..*sizes.last().unwrap()], true).unwrap();
            p.set_params(&random_vec(rng, p.num_params(), 0.8));
            out.push((Box::new(p), vectors(rng, 4)));
        }
        let p = GaussianControllerPolicy::new(Controller::CliffWorld, &random_vec(rng, 2, 0.5))
            .unwrap();
        out.push((Box::new(p), vectors(rng, 4)));
        let walk = crate::grounding::family::nao_walk_linear().policy(&random_vec(rng, 33, 0.3));
        out.push((Box::new(walk), vectors(rng, 3)));
        out
    }

    #[test]
    fn sample_with_prob_draws_as_sample_and_returns_prob() {
        let mut rng = EnvRng::seed_from_u64(77);
        for (p, observations) in one_of_each(&mut rng) {
            for s in &observations {
                let (mut r1, mut r2) = (EnvRng::seed_from_u64(5), EnvRng::seed_from_u64(5));
                let (mut a1, mut a2) = (Point::Discrete(0), Point::Discrete(0));
                p.sample(s, &mut r1, &mut a1);
                let prob = p.sample_with_prob(s, &mut r2, &mut a2);
                assert_eq!(a1, a2, "{}", p.to_spec().kind());
                assert_eq!(
                    prob.to_bits(),
                    p.prob(s, &a2).to_bits(),
                    "{}",
                    p.to_spec().kind()
                );
            }
        }
    }

    #[test]
    fn every_kind_round_trips_through_its_file() {
        let mut rng = EnvRng::seed_from_u64(51);
        let dir = tempfile::tempdir().unwrap();
        let mut kinds = Vec::new();
        for (i, (p, observations)) in one_of_each(&mut rng).into_iter().enumerate() {
            let spec = p.to_spec();
            kinds.push(spec.kind());
            let text = spec.to_json().unwrap();
            let back: PolicySpec = serde_json::from_str(&text).unwrap();
            assert_eq!(serde_json::to_value(&spec).unwrap()["kind"], spec.kind());
            let path = dir.path().join(format!("{i}.json"));
            spec.save(&path).unwrap();
            let q = load_policy(&path).unwrap();
            assert_eq!(q.to_spec(), back);
            // With serde_json's `float_roundtrip` the parameters come back exactly; the bound
            // stays loose so a reader without it would still pass.
            assert_eq!(q.num_params(), p.num_params());
            for (x, y) in p.params().iter().zip(q.params()) {
                assert!(
                    (x - y).abs() <= 2.0 * f64::EPSILON * x.abs(),
                    "{}: {x} vs {y}",
                    spec.kind()
                );
            }
            for s in &observations {
                for _ in 0..3 {
                    let mut a = Point::Discrete(0);
                    p.sample(s, &mut rng, &mut a);
                    let (x, y) = (p.prob(s, &a), q.prob(s, &a));
                    assert!(x > 0.0 && x.is_finite(), "{}: {x}", spec.kind());
                    assert!((x - y).abs() <= 1e-13 * x, "{}: {x} vs {y}", spec.kind());
                }
            }
        }
        assert_eq!(
            kinds,
            [
                "tabular",
                "softmax",
                "linear_softmax",
                "linear_softmax",
                "gaussian_linear",
                "gaussian_linear",
                "gaussian_mlp",
                "gaussian_mlp",
                "gaussian_controller",
                "linear_walk"
            ]
        );
    }

    #[test]
    fn only_tabular_kinds_have_a_table() {
        let theta = vec![vec![0.3, -0.2, 1.0], vec![0.0, 0.5, -1.0]];
        let softmax = PolicySpec::Softmax {
            theta: theta.clone(),
            temperature: 0.7,
        };
        let weights: Vec<Vec<f64>> = (0..3)
            .map(|a| theta.iter().map(|row| row[a]).collect())
            .collect();
        let linear = PolicySpec::LinearSoftmax {
            features: FeatureSpec::OneHot { n: 2 },
            weights,
            temperature: 0.7,
        };
        assert_eq!(linear.to_table().unwrap(), softmax.to_table().unwrap());
        let mut rng = EnvRng::seed_from_u64(52);
        let dir = tempfile::tempdir().unwrap();
        for (p, _) in one_of_each(&mut rng) {
            let spec = p.to_spec();
            let tabular = matches!(
                spec,
                PolicySpec::Tabular { .. }
                    | PolicySpec::Softmax { .. }
                    | PolicySpec::LinearSoftmax {
                        features: FeatureSpec::OneHot { .. },
                        ..
                    }
            );
            assert_eq!(spec.to_table().is_ok(), tabular, "{}", spec.kind());
            let path = dir.path().join("p.json");
            spec.save(&path).unwrap();
            match PolicySpec::load(&path) {
                Ok((_, table)) => assert!(tabular && table.num_states() == 3),
                Err(e) => {
                    assert!(!tabular);
                    let message = e.to_string();
                    assert!(
                        message.contains("invalid policy") && message.contains("not tabular"),
                        "{message}"
                    );
                }
            }
        }
    }

    #[test]
    fn inconsistent_files_are_rejected() {
        let bad = [
            // Two weights per row, but identity features of dim 2 have 3.
            r#"{"kind":"linear_softmax","features":{"kind":"identity","dim":2},"weights":[[0,1]]}"#,
            r#"{"kind":"linear_softmax","features":{"kind":"identity","dim":1},"weights":[[0,1]],"temperature":0}"#,
            r#"{"kind":"gaussian_linear","features":{"kind":"identity","dim":1},"weights":[[0,1]],"log_std":[0,0]}"#,
            r#"{"kind":"gaussian_linear","features":{"kind":"one_hot","n":0},"weights":[[]],"log_std":[0]}"#,
            r#"{"kind":"gaussian_mlp","observation_dim":1,"hidden":[2],"layers":[{"weights":[[1]],"bias":[0]}],"log_std":[0]}"#,
            r#"{"kind":"gaussian_mlp","observation_dim":1,"hidden":[2],"layers":[{"weights":[[1],[1]],"bias":[0,0]},{"weights":[[1,1]],"bias":[0]}],"log_std":[0,0]}"#,
            r#"{"kind":"gaussian_mlp","observation_dim":2,"hidden":[],"layers":[{"weights":[[1]],"bias":[0]}],"log_std":[0]}"#,
        ];
        for text in bad {
            let spec: PolicySpec = serde_json::from_str(text).unwrap();
            assert!(spec.to_policy().is_err(), "{text}");
        }
        // Unknown fields and activations are not policy files.
        for text in [
            r#"{"kind":"gaussian_linear","features":{"kind":"identity","dim":1},"weights":[[0,1]],"log_std":[0],"std":[1]}"#,
            r#"{"kind":"gaussian_mlp","observation_dim":1,"hidden":[],"activation":"sigmoid","layers":[{"weights":[[1]],"bias":[0]}],"log_std":[0]}"#,
        ] {
            assert!(serde_json::from_str::<PolicySpec>(text).is_err(), "{text}");
        }
        // Defaults: τ = 1, learned σ, tanh.
        let ok: PolicySpec = serde_json::from_str(
            r#"{"kind":"gaussian_mlp","observation_dim":1,"hidden":[2],"layers":[{"weights":[[1],[2]],"bias":[0,0]},{"weights":[[1,1]],"bias":[0]}],"log_std":[0]}"#,
        )
        .unwrap();
        assert!(matches!(
            ok,
            PolicySpec::GaussianMlp {
                activation: Activation::Tanh,
                learn_std: true,
                ..
            }
        ));
        assert_eq!(ok.to_policy().unwrap().num_params(), 2 + 2 + 2 + 1 + 1);
    }

    #[test]
    fn parameterised_files_keep_number_arrays_on_one_line() {
        let spec = PolicySpec::GaussianLinear {
            features: FeatureSpec::Identity { dim: 1 },
            weights: vec![vec![1.0, -2.5]],
            log_std: vec![0.0],
            learn_std: false,
        };
        let expected = "{\n  \"kind\": \"gaussian_linear\",\n  \"features\": {\n    \"kind\": \"identity\",\n    \"dim\": 1\n  },\n  \"weights\": [\n    [1.0, -2.5]\n  ],\n  \"log_std\": [0.0],\n  \"learn_std\": false\n}";
        assert_eq!(spec.to_json().unwrap(), expected);
        // The existing kinds keep serde's layout.
        let softmax = PolicySpec::Softmax {
            theta: vec![vec![0.0, 1.0]],
            temperature: 1.0,
        };
        assert_eq!(
            softmax.to_json().unwrap(),
            serde_json::to_string_pretty(&softmax).unwrap()
        );
        assert_eq!(inline_number_arrays("[\n  []\n]"), "[\n  []\n]");
    }

    fn doc(path: &str) -> String {
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(path)).unwrap()
    }

    #[test]
    fn files_follow_the_schema_fields() {
        // Every serialised kind has the schema's required fields and no others, features too.
        let schema: serde_json::Value =
            serde_json::from_str(&doc("schemas/policy.schema.json")).unwrap();
        let entry = |list: &serde_json::Value, kind: &str| {
            list.as_array()
                .unwrap()
                .iter()
                .find(|k| k["properties"]["kind"]["const"] == kind)
                .unwrap_or_else(|| panic!("{kind} is not in the schema"))
                .clone()
        };
        let check = |value: &serde_json::Value, entry: &serde_json::Value| {
            let keys: Vec<&String> = value.as_object().unwrap().keys().collect();
            let props = entry["properties"].as_object().unwrap();
            assert!(
                keys.iter().all(|k| props.contains_key(*k)),
                "{keys:?} vs {props:?}"
            );
            for r in entry["required"].as_array().unwrap() {
                assert!(
                    keys.contains(&&r.as_str().unwrap().to_string()),
                    "{r} missing from {value}"
                );
            }
        };
        let mut rng = EnvRng::seed_from_u64(53);
        for (p, _) in one_of_each(&mut rng) {
            let value = serde_json::to_value(p.to_spec()).unwrap();
            check(
                &value,
                &entry(&schema["oneOf"], value["kind"].as_str().unwrap()),
            );
            if let Some(f) = value.get("features") {
                check(
                    f,
                    &entry(
                        &schema["$defs"]["features"]["oneOf"],
                        f["kind"].as_str().unwrap(),
                    ),
                );
            }
        }
        for spec in [
            FeatureSpec::Identity { dim: 2 },
            FeatureSpec::OneHot { n: 2 },
        ] {
            let f = serde_json::to_value(&spec).unwrap();
            check(
                &f,
                &entry(
                    &schema["$defs"]["features"]["oneOf"],
                    f["kind"].as_str().unwrap(),
                ),
            );
        }
    }

    #[test]
    fn trajectory_md_examples_are_valid_policies() {
        let text = doc("schemas/trajectory.md");
        let section = &text[text.find("## Policy files").unwrap()..];
        let block = section
            .split("```json")
            .nth(1)
            .unwrap()
            .split("```")
            .next()
            .unwrap();
        let kinds: Vec<&str> = block
            .lines()
            .filter(|l| !l.trim().is_empty())
            .map(|line| {
                let spec: PolicySpec =
                    serde_json::from_str(line).unwrap_or_else(|e| panic!("{line}: {e}"));
                spec.to_policy().unwrap_or_else(|e| panic!("{line}: {e}"));
                spec.kind()
            })
            .collect();
        assert_eq!(
            kinds,
            [
                "tabular",
                "softmax",
                "linear_softmax",
                "gaussian_linear",
                "gaussian_mlp",
                "gaussian_controller",
                "linear_walk"
            ]
        );
    }
}
