//! DR-BPG's running estimate over all of D as sums that are linear in the tabular model's
//! values, so that rebuilding the model ("Update", Fig. 3.5a) re-estimates D in O(L|S||A|)
//! instead of a pass over every episode collected so far.
//!
//! # Formula
//! Episode H's DR estimate (eq. 2.9, with δ_t as [`ModelTerms::compute`] forms it) is
//! v̂(S_0, 0) + Σ_t γ^t ρ_t (R_t − q̂(S_t, A_t, t) + γ v̂(S_{t+1}, t + 1)), the last v̂ taken
//! as 0 after the episode's last step. Summed over the n episodes of D, it is
//! Σ_H Σ_t γ^t ρ_t R_t − Σ_{t,s,a} W_t(s, a) q̂(s, a, t) + Σ_{t,s} U_t(s) v̂(s, t), with
//! W_t(s, a) = Σ γ^t ρ_t over the visits of (s, a) at step t and U_t(s) = Σ γ^t ρ_{t−1} over
//! the visits of s at step t (ρ_{−1} = 1); DR(D) is that sum over n. Without a model (v̂ = q̂
//! = 0) it is PDIS.
//!
//! [`ModelTerms::compute`]: crate::estimators::ModelTerms::compute

use crate::models::ModelValues;

/// The sums of DR over D: n, Σ γ^t ρ_t R_t, W and U (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct DrSums {
    num_states: usize,
    num_actions: usize,
    gamma: f64,
    episodes: u64,
    weighted_rewards: f64,
    /// W_t(s, a) at `(t · |S| + s) · |A| + a`.
    q_weights: Vec<f64>,
    /// U_t(s) at `t · |S| + s`.
    v_weights: Vec<f64>,
    /// 1 + the last step t any episode reached (the rows of W and U in use).
    steps: usize,
}

impl DrSums {
    /// Empty sums for |S| states, |A| actions, episodes of at most `horizon` steps and γ.
    pub fn new(num_states: usize, num_actions: usize, horizon: usize, gamma: f64) -> Self {
        DrSums {
            num_states,
            num_actions,
            gamma,
            episodes: 0,
            weighted_rewards: 0.0,
            q_weights: vec![0.0; horizon * num_states * num_actions],
            v_weights: vec![0.0; horizon * num_states],
            steps: 0,
        }
    }

    /// Adds one episode: its states, actions, rewards and ρ_t (at most `horizon` steps, each
    /// state and action in range).
    pub fn add_episode(&mut self, states: &[i64], actions: &[i64], rewards: &[f64], rho: &[f64]) {
        let (ns, na) = (self.num_states, self.num_actions);
        let mut discount = 1.0;
        let mut previous_rho = 1.0;
        for (t, ((&s, &a), (&r, &rho_t))) in states
            .iter()
            .zip(actions)
            .zip(rewards.iter().zip(rho))
            .enumerate()
        {
            let (s, a) = (s as usize, a as usize);
            self.weighted_rewards += discount * rho_t * r;
            self.q_weights[(t * ns + s) * na + a] += discount * rho_t;
            self.v_weights[t * ns + s] += discount * previous_rho;
            previous_rho = rho_t;
            discount *= self.gamma;
        }
        self.steps = self.steps.max(states.len());
        self.episodes += 1;
    }

    /// DR(D) with `values` (PDIS without them); NaN before any episode.
    pub fn value(&self, values: Option<&ModelValues>) -> f64 {
        if self.episodes == 0 {
            return f64::NAN;
        }
        let mut total = self.weighted_rewards;
        if let Some(m) = values {
            let (ns, na) = (self.num_states, self.num_actions);
            for t in 0..self.steps {
                for s in 0..ns {
                    let u = self.v_weights[t * ns + s];
                    if u != 0.0 {
                        total += u * m.v(s, t);
                    }
                    let row = &self.q_weights[(t * ns + s) * na..(t * ns + s + 1) * na];
                    for (a, &w) in row.iter().enumerate() {
                        if w != 0.0 {
                            total -= w * m.q(s, a, t);
                        }
                    }
                }
            }
        }
        total / self.episodes as f64
    }
}

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};

    use super::*;
    use crate::domains::env::EnvRng;
    use crate::models::{LastStep, TabularCounts};
    use crate::policy::TabularPolicy;

    /// One episode: (states, actions, rewards, ρ_t).
    type Episode = (Vec<i64>, Vec<i64>, Vec<f64>, Vec<f64>);

    #[test]
    fn without_a_model_it_is_pdis() {
        // Episode 1: 0.5·1 + 0.9·0.25·2 = 0.95; episode 2: 2·4 = 8; their mean 4.475.
        let mut sums = DrSums::new(2, 2, 3, 0.9);
        assert!(sums.value(None).is_nan());
        sums.add_episode(&[0, 1], &[1, 0], &[1.0, 2.0], &[0.5, 0.25]);
        sums.add_episode(&[1], &[1], &[4.0], &[2.0]);
        assert!((sums.value(None) - 4.475).abs() < 1e-12);
    }

    #[test]
    fn with_a_model_it_is_the_mean_of_the_episodes_dr() {
        // Random episodes of a 3-state, 2-action chain, the model fitted on them: the sums give
        // the mean over the episodes of v̂(S_0, 0) + Σ_t γ^t ρ_t (R_t − q̂(S_t, A_t, t)
        // + γ v̂(S_{t+1}, t + 1)), written out here.
        let (ns, na, horizon, gamma) = (3, 2, 6, 0.95);
        let mut rng = EnvRng::seed_from_u64(4);
        let episodes: Vec<Episode> = (0..40)
            .map(|_| {
                let len = rng.random_range(1..=horizon);
                let states = (0..len).map(|_| rng.random_range(0..ns as i64)).collect();
                let actions = (0..len).map(|_| rng.random_range(0..na as i64)).collect();
                let rewards = (0..len).map(|_| rng.random_range(-2.0..3.0)).collect();
                let mut rho = 1.0;
                let rhos = (0..len)
                    .map(|_| {
                        rho *= rng.random_range(0.2..2.0);
                        rho
                    })
                    .collect();
                (states, actions, rewards, rhos)
            })
            .collect();
        let mut counts = TabularCounts::new(ns, na);
        let mut sums = DrSums::new(ns, na, horizon, gamma);
        for (s, a, r, rho) in &episodes {
            let last = LastStep::of(true, s.len() < horizon, s.len(), Some(horizon));
            counts.add_episode(s, a, r, last);
            sums.add_episode(s, a, r, rho);
        }
        let pi = TabularPolicy::from_rows(&vec![vec![0.3, 0.7]; ns]).unwrap();
        let m = counts.solve(&pi, gamma, horizon);
        let dr = |(s, a, r, rho): &Episode| {
            let mut total = m.v(s[0] as usize, 0);
            for t in 0..s.len() {
                let next = if t + 1 < s.len() {
                    m.v(s[t + 1] as usize, t + 1)
                } else {
                    0.0
                };
                let delta = r[t] - m.q(s[t] as usize, a[t] as usize, t) + gamma * next;
                total += gamma.powi(t as i32) * rho[t] * delta;
            }
            total
        };
        let want = episodes.iter().map(dr).sum::<f64>() / episodes.len() as f64;
        let got = sums.value(Some(&m));
        assert!(
            (got - want).abs() < 1e-10 * want.abs().max(1.0),
            "{got} vs {want}"
        );
        // And the model matters: DR differs from PDIS here.
        assert!((got - sums.value(None)).abs() > 1e-3);
    }
}
