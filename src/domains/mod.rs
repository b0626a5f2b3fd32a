//! Domains that generate logs with known ground truth: the environments and policies of the
//! dissertation's experiments.
//!
//! - [`env`]: the environment interface and exact values of tabular MDPs.
//! - [`gridworld`]: the 4×4 grid world of Appendix F.1.1.
//! - [`sample`]: running a policy in a tabular domain, one RNG stream per episode.
//! - [`generate`]: `ripe generate` as a library call: log, policy files and metadata.

pub mod env;
pub mod generate;
pub mod gridworld;
pub mod sample;
