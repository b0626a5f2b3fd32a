//! Policy search used to make the dissertation's evaluation and behavior policies: REINFORCE
//! (Williams, 1992) and the cross-entropy method. The full learners of Chapters 3, 4 and 6
//! come later and build on these pieces.
//!
//! - [`rollout`]: episodes of a policy in an environment, reproducibly in parallel.
//! - [`reinforce`]: the Monte Carlo policy gradient with a constant baseline.
//! - [`adam`]: Adam with early stopping, the trainer of every network ripe fits.
//! - [`cem`]: the cross-entropy method over a policy's parameter vector.
//! - [`cma_es`]: CMA-ES, Chapter 7's policy optimiser, with bounds, restarts and parallel,
//!   reproducible evaluations.

pub mod adam;
pub mod cem;
pub mod cma_es;
pub mod reinforce;
pub mod rollout;
