//! Domains that generate logs with known ground truth: the environments and policies of the
//! dissertation's experiments.
//!
//! - [`env`](mod@env): the environment interface and exact values of tabular MDPs.
//! - [`gridworld`]: the configurable grid world: `gridworld` (Appendix F.1.1), `gridworld-pg`
//!   (Section 6.4.1.1), `gridworld-stochastic` (Section 3.5.3), `gridworld-rare` (Section 3.5.4).
//! - [`singlepath`]: the SinglePath MDP (Figure 5.3, Appendix F.3.1).
//! - [`mountain_car`]: discretized Mountain Car (Section 6.4.1.2, Appendix F.4.1).
//! - [`lds`]: the 2-D linear dynamical system (Appendix F.3.3, Section 6.4.1.3).
//! - [`cliff_world`]: continuous Cliff World and its hand-coded π_d (Appendix F.4.2).
//! - [`cartpole`]: Gym's Cart Pole (Sections 4.4.1, 6.4.1.4).
//! - [`cartpole_swingup`]: rllab's Cart Pole Swing Up with the −1000 penalty (Appendix F.1.2).
//! - [`acrobot`]: the Sutton & Barto acrobot with a real torque (Appendix F.1.2).
//! - [`continuous`], [`noise`]: the shared point mass, real-action reading, Box–Muller normals.
//! - [`truth`]: v(π) by parallel, reproducible Monte Carlo rollouts.
//! - [`sample`]: running a policy in a tabular domain, one RNG stream per episode.
//! - [`generate`]: `ripe generate` as a library call: log, policy files and metadata.

pub mod acrobot;
pub mod cartpole;
pub mod cartpole_swingup;
pub mod catalog;
pub mod cliff_world;
pub mod continuous;
pub mod env;
pub mod generate;
pub mod gridworld;
pub mod lds;
pub mod mountain_car;
pub mod noise;
pub mod sample;
pub mod singlepath;
#[cfg(test)]
mod throughput;
pub mod truth;
