//! Policy search used to make the dissertation's evaluation and behavior policies: REINFORCE
//! (Williams, 1992) and the cross-entropy method, and the learners of Chapters 3, 4 and 6.
//!
//! - [`rollout`]: episodes of a policy in an environment, reproducibly in parallel.
//! - [`reinforce`]: the Monte Carlo policy gradient with a constant baseline.
//! - [`adam`]: Adam with early stopping, the trainer of every network ripe fits.
//! - [`cem`]: the cross-entropy method over a policy's parameter vector.
//! - [`batch`], [`batch_pg`], [`sec`], [`sec_network`], [`sampling_error`]: batch policy
//!   gradient with the Monte Carlo and the sampling error corrected gradient (Algorithms 1
//!   and 4, Chapter 6).
//! - [`adam`]: the Adam optimiser of the fitted behavior policies.
//! - [`sampled`]: trajectories sampled online, kept as a ripe log (Chapter 4).
//! - [`fisher`]: exact Fisher factors and KL divergences of the policy classes.
//! - [`trust_region`]: TRPO's conjugate-gradient, KL-constrained step (Appendix F.2).
//! - [`value_baseline`]: the linear state-value baseline of the TRPO steps of Chapter 6.
//! - [`off_policy_pg`]: off-policy REINFORCE (eq. 4.2) and its step-size line search.
//! - [`pps`]: parallel policy search (Algorithm 3) and its on-policy TRPO baseline.
//! - [`bpg`]: behavior policy search by behavior policy gradient (Chapter 3).
//! - [`cma_es`]: CMA-ES, Chapter 7's policy optimiser, with bounds, restarts and parallel,
//!   reproducible evaluations.
//! - [`train`]: full-batch Adam with early stopping, the trainer of every fitted network.

pub mod adam;
pub mod batch;
pub mod batch_pg;
pub mod bpg;
pub mod cem;
pub mod cma_es;
pub mod fisher;
pub mod off_policy_pg;
pub mod pps;
pub mod reinforce;
pub mod rollout;
pub mod sampled;
pub mod sampling_error;
pub mod sec;
pub mod sec_network;
pub mod train;
pub mod trust_region;
pub mod value_baseline;
