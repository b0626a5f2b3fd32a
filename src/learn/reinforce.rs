//! REINFORCE (Williams, 1992), the Monte Carlo policy gradient (Section 2.3, Algorithm 1).
//!
//! # Formula
//! ĝ = (1/m) Σ_i Σ_t ∇θ ln π_θ(A_t^i | S_t^i) (G_t^i − b), with G_t = Σ_{t'≥t} γ^{t'} R_{t'}
//! the discounted return from t and b the batch's mean return (a constant baseline); the step
//! θ ← θ + α ĝ.

use super::rollout::rollouts;
use crate::domains::env::Environment;
use crate::policies::Policy;

/// Settings of a REINFORCE run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReinforceOptions {
    /// Iterations.
    pub iterations: usize,
    /// Episodes per iteration.
    pub batch: u64,
    /// Step size α.
    pub step_size: f64,
    /// L.
    pub horizon: usize,
    /// Seed of every episode's stream.
    pub seed: u64,
}

/// The gradient estimate ĝ over `count` fresh episodes numbered from `first`.
pub fn gradient<E: Environment>(
    env: &E,
    policy: &dyn Policy,
    horizon: usize,
    seed: u64,
    first: u64,
    count: u64,
) -> Vec<f64> {
    let gamma = env.info().gamma;
    let episodes = rollouts(env, policy, horizon, seed, first, count);
    let baseline = episodes
        .iter()
        .map(|e| e.discounted_return(gamma))
        .sum::<f64>()
        / count.max(1) as f64;
    let mut grad = vec![0.0; policy.num_params()];
    let mut g_t = vec![0.0; policy.num_params()];
    for e in &episodes {
        for (t, go) in e.returns_to_go(gamma).iter().enumerate() {
            policy.grad_log_prob(&e.observations[t], &e.actions[t], &mut g_t);
            let baseline_t = baseline * gamma.powi(t as i32);
            for (g, d) in grad.iter_mut().zip(&g_t) {
                *g += d * (go - baseline_t);
            }
        }
    }
    grad.iter_mut().for_each(|g| *g /= count.max(1) as f64);
    grad
}

/// Runs REINFORCE from `policy`'s parameters, calling `snapshot(iteration, policy)` after
/// each step (to keep an early and a late policy, as Section 3.5.1 does).
pub fn reinforce<E: Environment>(
    env: &E,
    policy: &mut dyn Policy,
    options: &ReinforceOptions,
    mut snapshot: impl FnMut(usize, &dyn Policy),
) {
    for it in 0..options.iterations {
        let first = it as u64 * options.batch;
        let grad = gradient(
            env,
            policy,
            options.horizon,
            options.seed,
            first,
            options.batch,
        );
        let theta: Vec<f64> = policy
            .params()
            .iter()
            .zip(&grad)
            .map(|(p, g)| p + options.step_size * g)
            .collect();
        policy.set_params(&theta);
        snapshot(it + 1, policy);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::env::exact_value;
    use crate::domains::gridworld::{Gridworld, HORIZON, NUM_ACTIONS, NUM_STATES};
    use crate::policies::softmax::SoftmaxPolicy;

    fn value(world: &Gridworld, p: &SoftmaxPolicy) -> f64 {
        let table = p.to_spec().to_table().unwrap();
        exact_value(world, &table, 1.0, HORIZON)
    }

    #[test]
    fn reinforce_improves_the_grid_world_policy() {
        let world = Gridworld::new(0.0).unwrap();
        let mut p = SoftmaxPolicy::new(&vec![vec![0.0; NUM_ACTIONS]; NUM_STATES], 1.0).unwrap();
        let start = value(&world, &p);
        let options = ReinforceOptions {
            iterations: 20,
            batch: 50,
            step_size: 0.01,
            horizon: HORIZON,
            seed: 1,
        };
        reinforce(&world, &mut p, &options, |_, _| {});
        let end = value(&world, &p);
        // The uniform policy's exact value is far below the optimum (7); 20 steps must help.
        assert!(end > start + 5.0, "{start} -> {end}");
    }
}
