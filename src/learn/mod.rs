//! Policy search used to make the dissertation's evaluation and behavior policies: REINFORCE
//! (Williams, 1992) and the cross-entropy method. The full learners of Chapters 3, 4 and 6
//! come later and build on these pieces.
//!
//! - [`rollout`]: episodes of a policy in an environment, reproducibly in parallel.
//! - [`reinforce`]: the Monte Carlo policy gradient with a constant baseline.
//! - [`cem`]: the cross-entropy method over a policy's parameter vector.
//! - [`batch`], [`batch_pg`], [`sec`], [`sec_network`], [`sampling_error`]: batch policy
//!   gradient with the Monte Carlo and the sampling error corrected gradient (Algorithms 1
//!   and 4, Chapter 6).
//! - [`adam`]: the Adam optimiser of the fitted behavior policies.

pub mod adam;
pub mod batch;
pub mod batch_pg;
pub mod cem;
pub mod reinforce;
pub mod rollout;
pub mod sampling_error;
pub mod sec;
pub mod sec_network;
