//! Grounded action transformation (GAT, Chapter 7): learn f, a forward model of the real
//! world's joints, and f_sim⁻¹, an inverse model of the simulator's, from logged joint
//! positions and commands, and replace the simulator's actions with
//! g(s, a) = α f_sim⁻¹(s, f(s, a)) + (1 − α) a so that it moves like the real world under the
//! policy that made the logs (Algorithm 5, lines 3–7).
//!
//! - [`history`]: joint logs and the history windows the models read.
//! - [`regressor`]: least squares and MLPs, sine–cosine targets, model selection.
//! - [`open_loop`]: a linear f refined on its open-loop (multi-step) error.
//! - [`transform`]: f and f_sim⁻¹ together, the grounded environment, NOISE-ENVELOPE, and
//!   recording joint logs from any [`transform::JointEnvironment`].
//! - [`family`]: the policy families θ ↦ π_θ the loop searches.
//! - [`gsl`]: the GSL loop of Algorithm 5 built from these (record real and simulator logs
//!   with [`transform::record_log`], fit a [`transform::Grounding`], wrap the simulator in
//!   [`transform::Grounded`], optimise the policy there with [`crate::learn::cma_es`],
//!   evaluate each generation's best in real), with No Ground and NOISE-ENVELOPE as modes.
//! - [`task`]: the loop on the NAO tasks of Section 7.4.1, and its CSV and SVG reports.

pub mod family;
pub mod gsl;
pub mod history;
pub mod open_loop;
pub mod regressor;
pub mod task;
pub mod transform;

pub use history::{History, JointLog};
pub use open_loop::{ForwardFit, OpenLoopScore};
pub use regressor::{CandidateScore, Encoding, ModelSpec};
pub use transform::{
    Grounded, Grounding, GroundingOptions, JointEnvironment, NoiseEnvelope, record, record_log,
};
