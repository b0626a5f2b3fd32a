//! The bundled NAO simulator (Chapter 7): a reduced, fast and deterministic humanoid whose
//! worlds differ in the effects that matter for sim-to-real transfer.
//!
//! - [`joints`]: the 15 controlled joints of Section 7.4.1.1 and their ranges.
//! - [`dimensions`]: the NAO's published link lengths and masses.
//! - [`actuator`]: each joint's command → delay → rate limit → servo → backlash chain.
//! - [`kinematics`]: soles and centre of mass relative to the torso.
//! - [`body`]: the LIPM/ZMP body over the stance foot, support switching, slip and falls.
//! - [`compliance`]: the centre of mass the ground feels, following the joints through their
//!   give.
//! - [`gravity_load`]: the torque the body's weight puts on every joint, in a world whose
//!   joints feel it (`real-loaded`).
//! - [`world`]: world files and the bundled `sim`, `real`, `real-arm` and `real-loaded`
//!   worlds.
//! - [`robot`]: the robot: step it with joint targets, read its sensors.
//! - [`nao_arm`], [`nao_walk_linear`]: the tasks of Sections 7.4.1.2 and 7.4.1.3.
//! - [`plot_rollout`]: a joint's command and position over time in several worlds, as SVG.
//! - [`walk_params`], [`walk_command`], [`walk_engine`], [`leg_ik`]: the UNSW-style walk
//!   engine of Section 7.4.1.4 driven by the 15 parameters of Table 7.1, and the legs'
//!   kinematics it steers with.
//! - [`nao_walk_engine`], [`walk_rollouts`]: the walk-engine task (v = average forward
//!   velocity) and `ripe generate nao-walk`'s logs.

pub mod actuator;
pub mod body;
pub mod compliance;
pub mod dimensions;
pub mod gravity_load;
pub mod joints;
pub mod kinematics;
pub mod nao_arm;
pub mod nao_walk_linear;
pub mod plot_rollout;
pub mod robot;
pub mod world;

pub use joints::{Joint, NUM_JOINTS};

pub mod leg_ik;
pub mod nao_walk_engine;
pub mod walk_command;
pub mod walk_engine;
pub mod walk_params;
pub mod walk_rollouts;
