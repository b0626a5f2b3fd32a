//! Regression importance sampling (Chapter 5): importance weights with the behavior policy
//! re-estimated from the very data being weighted,
//! π_e(A_t|S_t) / π_D^(n)(A_t | H_{t−n:t}) with π_D^(n) the maximum-likelihood policy of
//! eq. (5.1), instead of the logged π_b(A_t|S_t). RIS(n) needs no `behavior_prob` column,
//! so it also works when π_b is unknown.
//!
//! - [`window`]: the history windows H_{t−n:t} as 128-bit keys.
//! - [`counts`]: π_D by counts over those keys (discrete actions, Section 5.2.1).
//! - [`linear`]: π_D as a linear-Gaussian policy by least squares (real actions, Section 5.4).
//! - [`mlp`]: π_D as a Gaussian with an MLP mean by gradient descent (Section 5.5.2.4).
//! - [`fit`]: the streaming pass that fits π_D over a log, and [`fit::fit_behavior`].
//! - [`sorted`]: the same counts by sorting, for long windows with few repeats.
//! - [`reg`]: the REG estimator (Appendix D.3), RIS(L − 1)'s reference where P is known.
//!
//! A π_D fitted on other data (the *independent* and *extra-data* estimates of Section
//! 5.5.2.1) is a policy file, used through [`PolicyBehavior`].

pub mod counts;
pub mod fit;
#[cfg(test)]
mod flat;
pub mod linear;
pub mod mlp;
pub mod reg;
pub mod sorted;
pub mod window;

use std::fmt;
use std::str::FromStr;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::io::{Column, Episodes, LogSet};
use crate::policies::Policy;
use crate::weights::{BehaviorModel, policy_probs, step_location};
use counts::HistoryCounts;

/// How many earlier steps a window H_{t−n:t} holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Window {
    /// n.
    Steps(usize),
    /// n = L − 1: the whole history (`ris:full`).
    Full,
}

impl Window {
    /// n for horizon L.
    pub fn steps(self, horizon: usize) -> usize {
        match self {
            Window::Steps(n) => n,
            Window::Full => horizon.saturating_sub(1),
        }
    }
}

/// Which π_b the weights divide by: `ois` (the logged `behavior_prob`), `ris:N` or `ris:full`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Weighting {
    /// Ordinary importance sampling: the logged π_b(A_t|S_t).
    #[default]
    Ois,
    /// RIS(n): π_D^(n) fitted from the log itself.
    Ris(Window),
}

impl FromStr for Weighting {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        let s = s.trim().to_ascii_lowercase();
        let bad = || {
            Error::usage(format!(
                "unknown weights {s:?}: expected ois, ris (= ris:0), ris:N (N ≥ 0 earlier steps) or ris:full"
            ))
        };
        match s.as_str() {
            "ois" => Ok(Weighting::Ois),
            "ris" => Ok(Weighting::Ris(Window::Steps(0))),
            "ris:full" => Ok(Weighting::Ris(Window::Full)),
            other => match other.strip_prefix("ris:") {
                Some(n) => n
                    .parse()
                    .map(|n| Weighting::Ris(Window::Steps(n)))
                    .map_err(|_| bad()),
                None => Err(bad()),
            },
        }
    }
}

impl fmt::Display for Weighting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Weighting::Ois => f.write_str("ois"),
            Weighting::Ris(Window::Steps(n)) => write!(f, "ris:{n}"),
            Weighting::Ris(Window::Full) => f.write_str("ris:full"),
        }
    }
}

/// How π_D is represented.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum BehaviorClass {
    /// Counts for discrete actions, a linear-Gaussian fit on degree-2 polynomial features
    /// (Appendix F.3.3's class) for real actions.
    #[default]
    Auto,
    /// π_D(a|h) = c(h, a) / c(h).
    Counts,
    /// A ~ N(W φ(s), diag σ²) with φ the polynomial features of degree `degree`.
    Linear {
        /// Degree of the polynomial features.
        degree: usize,
    },
    /// A ~ N(net(s), diag σ²), a tanh MLP fitted by gradient descent (`mlp:LAYERSxWIDTH`).
    Mlp(mlp::MlpArchitecture),
}

impl FromStr for BehaviorClass {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        let s = s.trim().to_ascii_lowercase();
        let bad = || {
            Error::usage(format!(
                "unknown behavior model {s:?}: expected auto, counts, linear:DEGREE or mlp:LAYERSxWIDTH (e.g. mlp:2x64, mlp:0 for a mean linear in the state)"
            ))
        };
        match s.as_str() {
            "auto" => Ok(BehaviorClass::Auto),
            "counts" => Ok(BehaviorClass::Counts),
            "linear" => Ok(BehaviorClass::Linear { degree: 1 }),
            other => {
                if let Some(d) = other.strip_prefix("linear:") {
                    return d
                        .parse()
                        .map(|degree| BehaviorClass::Linear { degree })
                        .map_err(|_| bad());
                }
                let arch = other.strip_prefix("mlp:").ok_or_else(bad)?;
                let (layers, width) = arch.split_once('x').unwrap_or((arch, "0"));
                let hidden_layers: usize = layers.parse().map_err(|_| bad())?;
                let width: usize = width.parse().map_err(|_| bad())?;
                if hidden_layers > 0 && width == 0 {
                    return Err(bad());
                }
                Ok(BehaviorClass::Mlp(mlp::MlpArchitecture {
                    hidden_layers,
                    width,
                }))
            }
        }
    }
}

/// The degree of the polynomial features of [`BehaviorClass::Auto`] for real actions.
pub const AUTO_DEGREE: usize = 2;

impl BehaviorModel for HistoryCounts {
    fn probs(&self, episodes: &Episodes<'_>, _log: &LogSet, out: &mut Vec<f64>) -> Result<()> {
        HistoryCounts::probs(self, episodes, out)
    }
}

/// A behavior policy given as a policy file — the true π_b when the log has no propensities,
/// or a π_D fitted on other data — evaluated at the logged (S_t, A_t).
pub struct PolicyBehavior {
    policy: Box<dyn Policy>,
}

impl PolicyBehavior {
    /// Wraps `policy`.
    pub fn new(policy: Box<dyn Policy>) -> Self {
        PolicyBehavior { policy }
    }
}

impl fmt::Debug for PolicyBehavior {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("PolicyBehavior")
            .field("policy", &self.policy.to_spec().kind())
            .finish()
    }
}

impl BehaviorModel for PolicyBehavior {
    fn probs(&self, episodes: &Episodes<'_>, log: &LogSet, out: &mut Vec<f64>) -> Result<()> {
        let first = out.len();
        policy_probs(self.policy.as_ref(), episodes, out)?;
        if let Some(i) = out[first..]
            .iter()
            .position(|p| !(*p > 0.0 && p.is_finite()))
        {
            return Err(Error::data(
                step_location(episodes, log, i, Column::Action),
                format!(
                    "the behavior policy gives the logged action probability {} (expected a positive, finite probability or density; fit it with smoothing, or check that it matches the log)",
                    out[first + i]
                ),
            ));
        }
        Ok(())
    }
}
