//! Where a simulator and measured data disagree (issue 9, pairing with GAT of Chapter 7): find
//! the residuals, name the missing effect, add it to the model, and show the gap shrink.
//!
//! GAT (Section 7.2) corrects a simulator with a learned black box; this module answers the
//! engineer's question instead — *what* is missing — with a fitted effect from a library of
//! named simulator modules, chosen by an information criterion.
//!
//! The workflow, one module per step:
//! - [`replay`]: the [`Replay`] trait a simulator implements, and its two replays of measured
//!   episodes: one step from each logged state, and open loop from each logged start.
//! - [`localise`]: where the residuals live — which variables, which conditions, which lags.
//! - [`effect`]: a candidate effect, its site and its named parameters.
//! - [`fit`]: fitting one candidate's parameters by replaying (least squares), with standard
//!   errors.
//! - [`criterion`]: BIC and AIC of a fit against the model without the effect.
//! - [`search`]: the stepwise search — fit every candidate with the effects already named at
//!   its site, name the best by ΔBIC, add it, repeat — and the residuals no candidate explains.
//! - [`verify`]: errors on held-out episodes before and after.
//! - [`report`]: `report.md`, a self-contained `report.html` and SVG plots.
//! - [`nao`]: the bundled NAO simulator's joints as a [`Replay`] (actuator effects per joint).
//! - [`nao_body`]: the body on a walk log (gyroscope bias and noise, ground friction).
//! - [`cartpole`]: cart-pole as a [`Replay`] (motor force, cart and pole friction, pole length).
//! - [`steps_log`]: exciting step-command measurements of NAO joints written as a log to
//!   diagnose.

pub mod cartpole;
pub mod criterion;
pub mod effect;
pub mod fit;
pub mod localise;
pub mod nao;
pub mod nao_body;
pub mod replay;
pub mod report;
pub mod search;
pub mod steps_log;
pub mod verify;

pub use effect::{Candidate, Param, Scale};
pub use replay::{Mode, Replay, Trace};
pub use search::{DiagnoseOptions, Diagnosis, Finding, Unexplained, diagnose};
