//! The bundled NAO simulator (Chapter 7): a reduced, fast and deterministic humanoid whose
//! worlds differ in the effects that matter for sim-to-real transfer.
//!
//! - [`joints`]: the 15 controlled joints of Section 7.4.1.1 and their ranges.
//! - [`dimensions`]: the NAO's published link lengths and masses.

pub mod dimensions;
pub mod joints;

pub use joints::{Joint, NUM_JOINTS};
