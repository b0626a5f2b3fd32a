//! The exact variance of the one-episode IS estimator in a tabular MDP, by finite-horizon
//! dynamic programming: the objective behavior policy search minimises (Section 3.3), known in
//! closed form where the dynamics are.
//!
//! # Formula
//! Var_b\[IS\] = E_b[ρ² g(H)²] − v(π_e)², with ρ = Π_t w(A_t|S_t), w = π_e / π_b (Section 3.2).
//! Since ρ² g² factorises over steps, three quantities of (s, t) suffice, each with v(·, L) = 0
//! except m0(·, L) = 1 and no future after a terminal outcome:
//! m0(s,t) = Σ_a π_e(a|s)²/π_b(a|s) Σ_{s'} P(s'|s,a) m0(s',t+1),
//! m1(s,t) = Σ_a π_e(a|s)²/π_b(a|s) Σ_{s'} P(s'|s,a) [r m0' + γ m1'],
//! m2(s,t) = Σ_a π_e(a|s)²/π_b(a|s) Σ_{s'} P(s'|s,a) [r² m0' + 2γ r m1' + γ² m2'],
//! with primes at (s', t+1) and r the outcome's reward; E_b[ρ² g²] = Σ_s d_0(s) m2(s, 0).
//! The sums run over the actions π_b takes: where π_b(a|s) = 0 < π_e(a|s) IS is unbiased (and
//! m2 − v² its variance) only if every return through that action is 0.
//!
//! Hand-computed (the test below): one state, two actions that end the episode with rewards 1
//! and 0, π_e = (½, ½), π_b = (¼, ¾): E_b[ρ² g²] = ¼ · 2² · 1 = 1, v = ½, Var = ¾.

use crate::domains::env::{TabularMdp, exact_value};
use crate::policy::TabularPolicy;

/// E_b[ρ² g(H)²] of one episode of `behavior` weighted towards `eval`.
pub fn is_second_moment(
    mdp: &(impl TabularMdp + ?Sized),
    behavior: &TabularPolicy,
    eval: &TabularPolicy,
    gamma: f64,
    horizon: usize,
) -> f64 {
    let (ns, na) = (mdp.num_states(), mdp.num_actions());
    let outcomes: Vec<_> = (0..ns * na).map(|i| mdp.outcomes(i / na, i % na)).collect();
    let mut next = vec![(1.0, 0.0, 0.0); ns];
    for _ in 0..horizon {
        let now: Vec<(f64, f64, f64)> = (0..ns)
            .map(|s| {
                let mut m = (0.0, 0.0, 0.0);
                for a in 0..na {
                    let (e, b) = (eval.prob(s, a), behavior.prob(s, a));
                    if e == 0.0 || b == 0.0 {
                        continue;
                    }
                    let w = e * e / b;
                    for o in &outcomes[s * na + a] {
                        let (m0, m1, m2) = if o.terminal {
                            (1.0, 0.0, 0.0)
                        } else {
                            next[o.next]
                        };
                        let r = o.reward;
                        let p = w * o.prob;
                        m.0 += p * m0;
                        m.1 += p * (r * m0 + gamma * m1);
                        m.2 += p * (r * r * m0 + 2.0 * gamma * r * m1 + gamma * gamma * m2);
                    }
                }
                m
            })
            .collect();
        next = now;
    }
    mdp.initial().iter().map(|&(s, p)| p * next[s].2).sum()
}

/// Var_b\[IS\] of one episode: [`is_second_moment`] − v(π_e)².
pub fn is_variance(
    mdp: &(impl TabularMdp + ?Sized),
    behavior: &TabularPolicy,
    eval: &TabularPolicy,
    gamma: f64,
    horizon: usize,
) -> f64 {
    let v = exact_value(mdp, eval, gamma, horizon);
    is_second_moment(mdp, behavior, eval, gamma, horizon) - v * v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::env::Outcome;

    /// One state, two actions, each ending the episode with reward 1 (action 0) or 0.
    struct Coin;

    impl TabularMdp for Coin {
        fn num_states(&self) -> usize {
            1
        }
        fn num_actions(&self) -> usize {
            2
        }
        fn initial(&self) -> Vec<(usize, f64)> {
            vec![(0, 1.0)]
        }
        fn outcomes(&self, _: usize, action: usize) -> Vec<Outcome> {
            vec![Outcome {
                next: 0,
                prob: 1.0,
                reward: if action == 0 { 1.0 } else { 0.0 },
                terminal: true,
            }]
        }
    }

    #[test]
    fn one_step_by_hand() {
        // π_b(0) = ¼: ρ = 2 on action 0, so E[ρ² g²] = ¼ · 4 = 1, v = ½, Var = ¾.
        let e = TabularPolicy::from_rows(&[vec![0.5, 0.5]]).unwrap();
        let b = TabularPolicy::from_rows(&[vec![0.25, 0.75]]).unwrap();
        assert!((is_second_moment(&Coin, &b, &e, 1.0, 5) - 1.0).abs() < 1e-12);
        assert!((is_variance(&Coin, &b, &e, 1.0, 5) - 0.75).abs() < 1e-12);
        // On-policy: Var = ½ − ¼; the zero-variance π_b of Section 3.2 takes action 0 only.
        assert!((is_variance(&Coin, &e, &e, 1.0, 5) - 0.25).abs() < 1e-12);
        let best = TabularPolicy::from_rows(&[vec![1.0, 0.0]]).unwrap();
        assert!(is_variance(&Coin, &best, &e, 1.0, 5).abs() < 1e-12);
    }
}
