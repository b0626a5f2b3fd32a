//! How far a batch's empirical action frequencies π_𝒯 are from the policy π_θ that drew them,
//! and how random π_θ is: Figs. 6.6b and 6.6c, for discrete states and actions.
//!
//! # Formula
//! With m(s) the visits of state s in the batch 𝒯 of m steps, d_𝒯(s) = m(s)/m and
//! π_𝒯(a|s) = m(s, a)/m(s) (Section 6.1):
//! - the earth mover's distance, per state, between π_𝒯(·|s) and π_θ(·|s) over the action set
//!   with ground distance 1 between any two different actions (the actions of the grid world
//!   and Mountain Car have no order that would make one move cheaper than another), which is
//!   the total variation ½ Σ_a |π_𝒯(a|s) − π_θ(a|s)|: the probability mass that must move
//!   (footnote 19); reported as its average over the batch's states,
//!   EMD = Σ_s d_𝒯(s) · ½ Σ_a |π_𝒯(a|s) − π_θ(a|s)|;
//! - the policy entropy over the same states, H = Σ_s d_𝒯(s) · (−Σ_a π_θ(a|s) ln π_θ(a|s)),
//!   in nats.
//!
//! Both are 0 for a deterministic π_θ; the EMD is 0 when every visited state's actions appear
//! at exactly π_θ's frequencies.

use std::collections::BTreeMap;

use serde::Serialize;

use super::batch::Batch;
use crate::domains::env::Point;
use crate::error::Result;
use crate::policies::Policy;
use crate::ris::counts::HistoryCounts;

/// Sampling error and entropy of one batch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SamplingError {
    /// Σ_s d_𝒯(s) · EMD(π_𝒯(·|s), π_θ(·|s)).
    pub emd: f64,
    /// Σ_s d_𝒯(s) · H(π_θ(·|s)), nats.
    pub entropy: f64,
}

/// The [`SamplingError`] of `batch` drawn by `policy` over `num_actions` actions; `None` when
/// the states or actions are not discrete or the batch is empty.
///
/// # Errors
/// Internal, when the batch's columns cannot be counted (a bug).
pub fn sampling_error(
    policy: &dyn Policy,
    batch: &Batch,
    num_actions: usize,
) -> Result<Option<SamplingError>> {
    let view = batch.view();
    let Some(states) = view.steps.state.and_then(|s| s.as_discrete()) else {
        return Ok(None);
    };
    if batch.is_empty() || view.steps.action.and_then(|a| a.as_discrete()).is_none() {
        return Ok(None);
    }
    let mut visits: BTreeMap<i64, u64> = BTreeMap::new();
    for &s in states {
        *visits.entry(s).or_default() += 1;
    }
    let mut counts = HistoryCounts::new(0);
    counts.add_episodes(&view)?;
    let m = batch.len() as f64;
    let (mut emd, mut entropy) = (0.0, 0.0);
    for (&s, &n) in &visits {
        let d = n as f64 / m;
        let state = Point::Discrete(s as usize);
        let (mut moved, mut h) = (0.0, 0.0);
        for a in 0..num_actions {
            let p = policy.prob(&state, &Point::Discrete(a));
            let observed = counts.markov_prob(s, a as i64).unwrap_or(0.0);
            moved += (observed - p).abs();
            if p > 0.0 {
                h -= p * p.ln();
            }
        }
        emd += d * 0.5 * moved;
        entropy += d * h;
    }
    Ok(Some(SamplingError { emd, entropy }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::rollout::Episode;
    use crate::policies::softmax::SoftmaxPolicy;

    #[test]
    fn emd_and_entropy_by_hand() {
        // π_θ(·|0) = (1/4, 3/4), π_θ(·|1) = (1/2, 1/2).
        let policy = SoftmaxPolicy::new(&[vec![0.0, 3f64.ln()], vec![0.0, 0.0]], 1.0).unwrap();
        // State 0 three times with actions 0, 0, 1 (π_𝒯 = (2/3, 1/3)); state 1 once, action 1.
        let e = Episode {
            observations: [0, 0, 0, 1].map(Point::Discrete).to_vec(),
            actions: [0, 0, 1, 1].map(Point::Discrete).to_vec(),
            rewards: vec![0.0; 4],
            terminal: false,
        };
        let batch = Batch::new(vec![e], 1.0).unwrap();
        let got = sampling_error(&policy, &batch, 2).unwrap().unwrap();
        // EMD: 3/4 · ½(|2/3 − 1/4| + |1/3 − 3/4|) + 1/4 · ½(1/2 + 1/2) = 3/4 · 5/12 + 1/8.
        assert!(
            (got.emd - (0.75 * 5.0 / 12.0 + 0.125)).abs() < 1e-15,
            "{got:?}"
        );
        let h0 = -(0.25 * 0.25f64.ln() + 0.75 * 0.75f64.ln());
        let h1 = 2f64.ln();
        assert!((got.entropy - (0.75 * h0 + 0.25 * h1)).abs() < 1e-15);
    }

    #[test]
    fn exact_frequencies_have_no_sampling_error() {
        let policy = SoftmaxPolicy::new(&[vec![0.0, 3f64.ln()]], 1.0).unwrap();
        let e = Episode {
            observations: vec![Point::Discrete(0); 4],
            actions: [0, 1, 1, 1].map(Point::Discrete).to_vec(),
            rewards: vec![0.0; 4],
            terminal: false,
        };
        let got = sampling_error(&policy, &Batch::new(vec![e], 1.0).unwrap(), 2)
            .unwrap()
            .unwrap();
        assert!(got.emd.abs() < 1e-15);
    }
}
