//! REG, the regression estimator of Li et al. (2015) extended to finite-horizon MDPs
//! (Appendix D.3, eq. D.11): REG(π_e, D) = Σ_{h ∈ D} Pr(h | π_e) ĝ(h, D), the mean return ĝ of
//! each distinct state–action trajectory h in D weighted by its probability under π_e,
//! Pr(h | π_e) = d_0(s_0) π_e(a_0|s_0) P(s_1|s_0, a_0) ⋯ π_e(a_{L−1}|s_{L−1}).
//!
//! REG needs the environment's d_0 and P (a [`TabularMdp`]), so it is a reference for
//! RIS(L − 1), which approximates it without them (Section 5.3), not an estimator of
//! `ripe estimate`. Trajectories of π_e that D never shows contribute nothing, so REG is biased
//! low in magnitude at small m and exact once D holds every trajectory π_e can produce.

use std::collections::HashMap;

use crate::domains::env::TabularMdp;
use crate::error::{Error, Result};
use crate::policy::TabularPolicy;

/// The running sums of REG: per distinct trajectory, its count and the sum of its returns.
/// Mergeable, so partitions of episodes can be summed separately.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RegSums {
    /// (s_0, a_0, s_1, a_1, …) → (c(h), Σ g).
    trajectories: HashMap<Vec<i64>, (u64, f64)>,
    episodes: u64,
}

impl RegSums {
    /// An empty sum.
    pub fn new() -> Self {
        RegSums::default()
    }

    /// Adds one episode: its states, actions and rewards (equal lengths), discounted by γ.
    ///
    /// # Errors
    /// A data error when the columns differ in length.
    pub fn add(
        &mut self,
        states: &[i64],
        actions: &[i64],
        rewards: &[f64],
        gamma: f64,
    ) -> Result<()> {
        if states.len() != actions.len() || states.len() != rewards.len() {
            return Err(Error::Internal(format!(
                "an episode of {} states, {} actions and {} rewards",
                states.len(),
                actions.len(),
                rewards.len()
            )));
        }
        let key: Vec<i64> = states
            .iter()
            .zip(actions)
            .flat_map(|(&s, &a)| [s, a])
            .collect();
        let g = crate::estimators::discounted_sum(rewards, gamma);
        let entry = self.trajectories.entry(key).or_default();
        entry.0 += 1;
        entry.1 += g;
        self.episodes += 1;
        Ok(())
    }

    /// Adds `other`'s episodes.
    pub fn merge(&mut self, other: &RegSums) {
        for (h, &(c, g)) in &other.trajectories {
            let entry = self.trajectories.entry(h.clone()).or_default();
            entry.0 += c;
            entry.1 += g;
        }
        self.episodes += other.episodes;
    }

    /// Episodes added.
    pub fn episodes(&self) -> u64 {
        self.episodes
    }

    /// Distinct trajectories seen.
    pub fn distinct(&self) -> usize {
        self.trajectories.len()
    }

    /// REG(π_e, D) (eq. D.11); `None` without episodes.
    ///
    /// # Errors
    /// A usage error when a logged state or action lies outside `mdp` or `eval`.
    pub fn finish(&self, mdp: &dyn TabularMdp, eval: &TabularPolicy) -> Result<Option<f64>> {
        if self.episodes == 0 {
            return Ok(None);
        }
        let initial = mdp.initial();
        let mut total = 0.0;
        // Summed in a fixed order, so the estimate does not depend on the map's.
        let mut keys: Vec<&Vec<i64>> = self.trajectories.keys().collect();
        keys.sort_unstable();
        for h in keys {
            let (c, g) = self.trajectories[h];
            total += trajectory_prob(h, mdp, &initial, eval)? * (g / c as f64);
        }
        Ok(Some(total))
    }
}

/// Pr(h | π_e) of the interleaved trajectory `h` = (s_0, a_0, s_1, a_1, …).
fn trajectory_prob(
    h: &[i64],
    mdp: &dyn TabularMdp,
    initial: &[(usize, f64)],
    eval: &TabularPolicy,
) -> Result<f64> {
    let (ns, na) = (mdp.num_states().min(eval.num_states()), mdp.num_actions());
    let index = |x: i64, n: usize, what: &str| {
        usize::try_from(x)
            .ok()
            .filter(|&i| i < n)
            .ok_or_else(|| Error::usage(format!("REG: {what} {x} is outside the MDP's 0..{n}")))
    };
    let steps: Vec<(usize, usize)> = h
        .chunks_exact(2)
        .map(|p| Ok((index(p[0], ns, "state")?, index(p[1], na, "action")?)))
        .collect::<Result<_>>()?;
    let Some(&(s0, _)) = steps.first() else {
        return Ok(0.0);
    };
    let mut prob: f64 = initial
        .iter()
        .filter(|(s, _)| *s == s0)
        .map(|(_, p)| p)
        .sum();
    for (t, &(s, a)) in steps.iter().enumerate() {
        prob *= eval.prob(s, a);
        if let Some(&(next, _)) = steps.get(t + 1) {
            prob *= mdp
                .outcomes(s, a)
                .iter()
                .filter(|o| o.next == next && !o.terminal)
                .map(|o| o.prob)
                .sum::<f64>();
        }
        if prob == 0.0 {
            break;
        }
    }
    Ok(prob)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::singlepath::SinglePath;

    fn pi(a0: f64) -> TabularPolicy {
        TabularPolicy::from_rows(&vec![vec![a0, 1.0 - a0]; 5]).expect("a policy")
    }

    #[test]
    fn hand_computed_on_the_single_path() {
        // Two episodes of L = 5 in the SinglePath MDP: all a0 (states 0,1,2,3,4, return 5)
        // twice, and a1 staying in 0 then a0 (states 0,0,1,2,3, return 4) once.
        let mut sums = RegSums::new();
        for _ in 0..2 {
            sums.add(&[0, 1, 2, 3, 4], &[0; 5], &[1.0; 5], 1.0)
                .expect("an episode");
        }
        sums.add(
            &[0, 0, 1, 2, 3],
            &[1, 0, 0, 0, 0],
            &[0.0, 1.0, 1.0, 1.0, 1.0],
            1.0,
        )
        .expect("an episode");
        assert_eq!(sums.distinct(), 2);
        assert_eq!(sums.episodes(), 3);
        // Pr under π_e(a0) = 0.4: 0.4^5 for the first; 0.6 · P(stay) = 0.5 · 0.4^4 for the second.
        let expected = 0.4f64.powi(5) * 5.0 + 0.6 * 0.5 * 0.4f64.powi(4) * 4.0;
        let reg = sums
            .finish(&SinglePath, &pi(0.4))
            .expect("REG")
            .expect("a value");
        assert!((reg - expected).abs() < 1e-15, "{reg} vs {expected}");
    }

    #[test]
    fn exact_once_every_trajectory_is_seen() {
        // Every trajectory of SinglePath with its returns: REG = v(π_e) = 5 π_e(a0) = 2.
        let mut sums = RegSums::new();
        let mut stack = vec![(vec![0i64], vec![], vec![])];
        while let Some((states, actions, rewards)) = stack.pop() {
            if actions.len() == 5 {
                sums.add(&states[..5], &actions, &rewards, 1.0)
                    .expect("an episode");
                continue;
            }
            let s = *states.last().expect("a state");
            for (a, r, nexts) in [
                (0, 1.0, vec![(s + 1).min(4)]),
                (1, 0.0, vec![s, (s + 1).min(4)]),
            ] {
                for next in nexts {
                    let (mut st, mut ac, mut rw) =
                        (states.clone(), actions.clone(), rewards.clone());
                    st.push(next);
                    ac.push(a);
                    rw.push(r);
                    stack.push((st, ac, rw));
                }
            }
        }
        let reg = sums
            .finish(&SinglePath, &pi(0.4))
            .expect("REG")
            .expect("a value");
        assert!((reg - 2.0).abs() < 1e-12, "{reg}");
        let mut half = RegSums::new();
        half.merge(&sums);
        assert_eq!(half, sums);
    }

    #[test]
    fn states_outside_the_mdp_are_an_error() {
        let mut sums = RegSums::new();
        sums.add(&[7], &[0], &[1.0], 1.0).expect("an episode");
        let err = sums.finish(&SinglePath, &pi(0.4)).expect_err("state 7");
        assert!(err.to_string().contains("state 7"), "{err}");
        assert_eq!(
            RegSums::new().finish(&SinglePath, &pi(0.4)).expect("ok"),
            None
        );
    }
}
