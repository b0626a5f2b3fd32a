//! The tabular model of the environment that DR, WDR and MB use, built from the same data
//! (Section 2.2.3.2), and its finite-horizon value functions under π_e.
//!
//! # Formula
//! P̂(s'|s,a) = n(s,a,s') / n(s,a), counting only transitions whose next state is known: the
//! next row's state, or the absorbing state s_∞ (value 0) after a step flagged terminal (or,
//! without a `terminal` column, the last step of an episode shorter than L). The last step of
//! an episode that reached L, or was cut short without a terminal flag, adds no transition.
//! r̂(s,a) = mean reward of (s,a). A pair with no known transition stays in s with reward
//! r̂(s,a), or 0 if never seen.
//!
//! q̂(s,a,t) = r̂(s,a) + γ Σ_s' P̂(s'|s,a) v̂(s',t+1),  v̂(s,t) = Σ_a π_e(a|s) q̂(s,a,t),
//! for t = L−1 down to 0 with v̂(·, L) = 0.

use super::counts::KeyCounts;
use crate::policy::TabularPolicy;

/// Marker of a pair with no entry in the compact pair index.
const NO_PAIR: u32 = u32::MAX;

/// Mergeable counts of (s, a, r, s') tuples.
#[derive(Debug, Clone, PartialEq)]
pub struct TabularCounts {
    num_states: usize,
    num_actions: usize,
    visits: Vec<u64>,
    reward_sum: Vec<f64>,
    /// (pair, next state) -> count, with next state `num_states` for the absorbing s_∞.
    transitions: KeyCounts,
    /// Last steps whose fate depends on L: (pair, episode length) -> count.
    undecided_last: KeyCounts,
    initial: Vec<u64>,
}

/// How the last step of an episode ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LastStep {
    /// Flagged terminal: goes to s_∞.
    Terminal,
    /// Not terminal (flag false, or L reached): no transition.
    Unknown,
    /// No flag in the log: terminal if the episode is shorter than L, decided when L is known.
    ByHorizon,
}

impl LastStep {
    /// How an episode of `len` steps ends: by its terminal flag where the log has the column,
    /// else terminal when shorter than the horizon, decided later when L is not yet known.
    pub fn of(has_terminal: bool, ends_terminal: bool, len: usize, horizon: Option<usize>) -> Self {
        match (has_terminal, horizon) {
            (true, _) if ends_terminal => LastStep::Terminal,
            (true, _) => LastStep::Unknown,
            (false, Some(l)) if len < l => LastStep::Terminal,
            (false, Some(_)) => LastStep::Unknown,
            (false, None) => LastStep::ByHorizon,
        }
    }
}

impl TabularCounts {
    /// Empty counts for |S| = `num_states`, |A| = `num_actions`.
    pub fn new(num_states: usize, num_actions: usize) -> Self {
        TabularCounts {
            num_states,
            num_actions,
            visits: vec![0; num_states * num_actions],
            reward_sum: vec![0.0; num_states * num_actions],
            transitions: KeyCounts::new(num_states * num_actions, num_states + 1),
            undecided_last: KeyCounts::new(num_states * num_actions, 0),
            initial: vec![0; num_states],
        }
    }

    /// Adds one episode; states and actions are in range (the caller checked).
    pub fn add_episode(
        &mut self,
        states: &[i64],
        actions: &[i64],
        rewards: &[f64],
        last: LastStep,
    ) {
        self.add_episode_times(states, actions, rewards, last, 1);
    }

    /// Adds one episode `times` times (a bootstrap resample's multiplicity, Algorithm 7).
    pub fn add_episode_times(
        &mut self,
        states: &[i64],
        actions: &[i64],
        rewards: &[f64],
        last: LastStep,
        times: u64,
    ) {
        let n = states.len();
        if n == 0 {
            return;
        }
        self.initial[states[0] as usize] += times;
        let absorbing = self.num_states as u32;
        for t in 0..n {
            let pair = states[t] as usize * self.num_actions + actions[t] as usize;
            self.visits[pair] += times;
            self.reward_sum[pair] += times as f64 * rewards[t];
            let key = pair as u32;
            if t + 1 < n {
                self.transitions.add(key, states[t + 1] as u32, times);
            } else {
                match last {
                    LastStep::Terminal => self.transitions.add(key, absorbing, times),
                    LastStep::Unknown => {}
                    LastStep::ByHorizon => self.undecided_last.add(key, n as u32, times),
                }
            }
        }
    }

    /// Folds in `other` (same |S| and |A|).
    pub fn merge(&mut self, other: &TabularCounts) {
        for (a, b) in self.visits.iter_mut().zip(&other.visits) {
            *a += b;
        }
        for (a, b) in self.reward_sum.iter_mut().zip(&other.reward_sum) {
            *a += b;
        }
        for (a, b) in self.initial.iter_mut().zip(&other.initial) {
            *a += b;
        }
        self.transitions.merge(&other.transitions);
        self.undecided_last.merge(&other.undecided_last);
    }

    /// Distinct (s, a) pairs seen, and how many of them were seen fewer than 2 times.
    pub fn pair_coverage(&self) -> (usize, usize) {
        let seen = self.visits.iter().filter(|&&n| n > 0).count();
        let rare = self.visits.iter().filter(|&&n| n == 1).count();
        (seen, rare)
    }

    /// Solves the model for π_e over horizon `horizon` with discount `gamma`.
    pub fn solve(&self, policy: &TabularPolicy, gamma: f64, horizon: usize) -> ModelValues {
        let (ns, na) = (self.num_states, self.num_actions);
        let mut pair_index = vec![NO_PAIR; ns * na];
        let mut pairs = Vec::new();
        for (p, &n) in self.visits.iter().enumerate() {
            if n > 0 {
                pair_index[p] = pairs.len() as u32;
                pairs.push(p);
            }
        }
        // Transitions per pair, sorted for a deterministic order of summation.
        let absorbing = ns as u32;
        let mut keys = self.transitions.sorted();
        for ((pair, len), count) in self.undecided_last.sorted() {
            if (len as usize) < horizon {
                keys.push(((pair, absorbing), count));
            }
        }
        keys.sort_unstable();
        let mut merged: Vec<((u32, u32), u64)> = Vec::with_capacity(keys.len());
        for (k, v) in keys {
            match merged.last_mut() {
                Some((lk, lv)) if *lk == k => *lv += v,
                _ => merged.push((k, v)),
            }
        }
        // CSR: successors of compact pair i in succ[start[i]..start[i + 1]] as (state, prob).
        let mut start = vec![0usize; pairs.len() + 1];
        let mut totals = vec![0u64; pairs.len()];
        for ((pair, _), v) in &merged {
            let i = pair_index[*pair as usize] as usize;
            start[i + 1] += 1;
            totals[i] += v;
        }
        for i in 0..pairs.len() {
            start[i + 1] += start[i];
        }
        let mut succ: Vec<(u32, f64)> = Vec::with_capacity(merged.len());
        for ((pair, next), v) in &merged {
            let i = pair_index[*pair as usize] as usize;
            succ.push((*next, *v as f64 / totals[i] as f64));
        }
        let reward: Vec<f64> = pairs
            .iter()
            .map(|&p| self.reward_sum[p] / self.visits[p] as f64)
            .collect();

        let np = pairs.len();
        let mut v = vec![0.0; (horizon + 1) * ns];
        let mut q = vec![0.0; horizon * np];
        for t in (0..horizon).rev() {
            let (now, next) = v.split_at_mut((t + 1) * ns);
            let v_now = &mut now[t * ns..];
            let v_next = &next[..ns];
            let q_t = &mut q[t * np..(t + 1) * np];
            for (i, &p) in pairs.iter().enumerate() {
                let s = p / na;
                let expected_next = if totals[i] == 0 {
                    v_next[s]
                } else {
                    succ[start[i]..start[i + 1]]
                        .iter()
                        .map(|&(sn, prob)| {
                            if sn == absorbing {
                                0.0
                            } else {
                                prob * v_next[sn as usize]
                            }
                        })
                        .sum()
                };
                q_t[i] = reward[i] + gamma * expected_next;
            }
            for s in 0..ns {
                let mut value = 0.0;
                for (a, &pe) in policy.row(s).iter().enumerate() {
                    let idx = pair_index[s * na + a];
                    value += pe
                        * if idx == NO_PAIR {
                            gamma * v_next[s]
                        } else {
                            q_t[idx as usize]
                        };
                }
                v_now[s] = value;
            }
        }
        ModelValues {
            num_states: ns,
            num_actions: na,
            horizon,
            num_pairs: np,
            gamma,
            v,
            q,
            pair_index,
            initial: self.initial.clone(),
        }
    }
}

/// q̂ and v̂ of the tabular model under π_e, for t = 0..L.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelValues {
    num_states: usize,
    num_actions: usize,
    horizon: usize,
    num_pairs: usize,
    gamma: f64,
    v: Vec<f64>,
    q: Vec<f64>,
    pair_index: Vec<u32>,
    initial: Vec<u64>,
}

impl ModelValues {
    /// v̂(s, t), 0 for t ≥ L.
    #[inline]
    pub fn v(&self, s: usize, t: usize) -> f64 {
        if t >= self.horizon {
            0.0
        } else {
            self.v[t * self.num_states + s]
        }
    }

    /// q̂(s, a, t) for t < L.
    #[inline]
    pub fn q(&self, s: usize, a: usize, t: usize) -> f64 {
        let idx = self.pair_index[s * self.num_actions + a];
        if idx == NO_PAIR {
            self.gamma * self.v(s, t + 1)
        } else {
            self.q[t * self.num_pairs + idx as usize]
        }
    }

    /// The model-based estimate Σ_s d̂_0(s) v̂(s, 0) under the empirical initial distribution.
    pub fn initial_value(&self) -> Option<f64> {
        let n: u64 = self.initial.iter().sum();
        (n > 0).then(|| {
            self.initial
                .iter()
                .enumerate()
                .map(|(s, &c)| c as f64 * self.v(s, 0))
                .sum::<f64>()
                / n as f64
        })
    }

    /// L.
    pub fn horizon(&self) -> usize {
        self.horizon
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_state_chain_by_hand() {
        // States 0, 1; one action. Episodes: 0 -r=1-> 1 -r=2-> end (terminal), seen twice,
        // and 0 -r=3-> 0 -r=1-> 1 -r=2-> end once.
        // n(0,·) = 4: to 1 three times, to 0 once -> P̂(1|0) = 3/4, P̂(0|0) = 1/4;
        // r̂(0) = (1 + 1 + 3 + 1) / 4 = 1.5; r̂(1) = 2, P̂(s_∞|1) = 1.
        // With L = 3, γ = 1: v(1, t) = 2 for t ≤ 2; v(0, 2) = 1.5;
        // v(0, 1) = 1.5 + 3/4·2 + 1/4·1.5 = 3.375; v(0, 0) = 1.5 + 3/4·2 + 1/4·3.375 = 3.84375.
        let mut c = TabularCounts::new(2, 1);
        c.add_episode(&[0, 1], &[0, 0], &[1.0, 2.0], LastStep::Terminal);
        c.add_episode(&[0, 1], &[0, 0], &[1.0, 2.0], LastStep::Terminal);
        c.add_episode(&[0, 0, 1], &[0, 0, 0], &[3.0, 1.0, 2.0], LastStep::Terminal);
        let policy = TabularPolicy::from_rows(&[vec![1.0], vec![1.0]]).unwrap();
        let m = c.solve(&policy, 1.0, 3);
        assert!((m.v(1, 2) - 2.0).abs() < 1e-12);
        assert!((m.v(0, 1) - 3.375).abs() < 1e-12);
        assert!((m.v(0, 0) - 3.84375).abs() < 1e-12);
        assert!((m.q(0, 0, 0) - 3.84375).abs() < 1e-12);
        assert_eq!(m.v(0, 3), 0.0);
        assert!((m.initial_value().unwrap() - 3.84375).abs() < 1e-12);
    }

    #[test]
    fn unseen_pairs_stay_put_with_zero_reward() {
        // One state, two actions; only action 0 seen (reward 1, terminal).
        // π_e = (1/2, 1/2), L = 2: v(0,1) = 1/2·1 + 1/2·(0 + v(0,2)) = 0.5;
        // v(0,0) = 1/2·1 + 1/2·v(0,1) = 0.75.
        let mut c = TabularCounts::new(1, 2);
        c.add_episode(&[0], &[0], &[1.0], LastStep::Terminal);
        let policy = TabularPolicy::from_rows(&[vec![0.5, 0.5]]).unwrap();
        let m = c.solve(&policy, 1.0, 2);
        assert!((m.v(0, 0) - 0.75).abs() < 1e-12);
        assert!((m.q(0, 1, 0) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn horizon_decides_untagged_last_steps() {
        // One state, one action, reward 1; one episode of length 2 without a terminal flag.
        // L = 2: the episode reached L, so its last step adds no transition: P̂(0|0) = 1,
        // v(0,1) = 1, v(0,0) = 2. L = 3: it ended early, so it is terminal:
        // P̂(0|0) = P̂(s_∞|0) = 1/2, v(0,2) = 1, v(0,1) = 1.5, v(0,0) = 1 + 0.75 = 1.75.
        let mut c = TabularCounts::new(1, 1);
        c.add_episode(&[0, 0], &[0, 0], &[1.0, 1.0], LastStep::ByHorizon);
        let policy = TabularPolicy::from_rows(&[vec![1.0]]).unwrap();
        assert!((c.solve(&policy, 1.0, 2).v(0, 0) - 2.0).abs() < 1e-12);
        assert!((c.solve(&policy, 1.0, 3).v(0, 0) - 1.75).abs() < 1e-12);
    }
}
