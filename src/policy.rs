//! Policy files (`schemas/policy.schema.json`) and the tabular form every discrete policy is
//! evaluated in.
//!
//! Kinds:
//! - `tabular`: `num_states`, `num_actions`, `probs[s][a]` = π(a|s).
//! - `softmax`: `theta[s][a]` and `temperature` τ, with
//!   π(a|s) = exp(θ_sa / τ) / Σ_a' exp(θ_sa' / τ) (Appendix F.1.1, with τ = 1 there).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Location, Result};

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
}

fn one() -> f64 {
    1.0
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
                return Err(format!("the probabilities of state {s} sum to {sum}, not 1"));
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
            return Err(format!("temperature {temperature} is not a positive number"));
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
            probs: self.probs.chunks(self.num_actions).map(<[f64]>::to_vec).collect(),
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
    /// The policy as a dense table.
    ///
    /// # Errors
    /// A description of what makes the policy invalid.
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
            PolicySpec::Softmax { theta, temperature } => TabularPolicy::softmax(theta, *temperature),
        }
    }

    /// Reads and checks a policy file.
    ///
    /// # Errors
    /// An I/O error, or a data error naming the file for invalid JSON or an invalid policy.
    pub fn load(path: &Path) -> Result<(PolicySpec, TabularPolicy)> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let spec: PolicySpec = serde_json::from_str(&text).map_err(|e| {
            Error::data(Location::file(path), format!("not a valid policy file: {e}"))
        })?;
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
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| Error::Internal(format!("cannot serialise a policy: {e}")))?;
        crate::io::write::write_text_atomic(path, &(text + "\n"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let tab: PolicySpec =
            serde_json::from_str(r#"{"kind":"tabular","num_states":1,"num_actions":2,"probs":[[0.5,0.5]]}"#).unwrap();
        assert_eq!(tab.to_table().unwrap().prob(0, 1), 0.5);
    }
}
