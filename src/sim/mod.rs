//! The bundled NAO simulator (Chapter 7): a reduced, fast and deterministic humanoid whose
//! worlds differ in the effects that matter for sim-to-real transfer.
//!
//! - [`joints`]: the 15 controlled joints of Section 7.4.1.1 and their ranges.
//! - [`dimensions`]: the NAO's published link lengths and masses.
//! - [`walk_params`], [`walk_engine`], [`leg_ik`]: the UNSW-style walk engine of Section 7.4.1.4
//!   driven by the 15 parameters of Table 7.1, and the legs' kinematics it steers with.

pub mod dimensions;
pub mod joints;

pub use joints::{Joint, NUM_JOINTS};

pub mod leg_ik;
pub mod walk_engine;
pub mod walk_params;
