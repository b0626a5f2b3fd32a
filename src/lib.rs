//! ripe: trustworthy answers from logged reinforcement-learning trajectories — how good would
//! an untested policy be, and how sure are we?
//!
//! Following J. P. Hanna, *Data Efficient Reinforcement Learning with Off-policy and Simulated
//! Data* (UT Austin, 2019); equation and section numbers in the docs refer to it.
//!
//! # Map
//! - [`io`]: Parquet trajectory logs in (streamed, checked, cut into complete episodes) and
//!   Parquet / Arrow IPC out.
//! - [`policy`]: policy files and the tabular form of discrete policies.
//! - [`policies`]: the policy classes (π, sampling, ∇θ ln π) behind policy files.
//! - [`weights`]: per-decision importance weights ρ_t.
//! - [`ris`]: regression importance sampling: π_D fitted from the data it weights (Ch. 5).
//! - [`estimators`]: IS, WIS, PDIS, PDWIS, DR, WDR, MB and on-policy MC, one file each, each a
//!   state with `update` / `merge` / `finish`.
//! - [`models`]: the tabular and regression models of the environment, their value functions,
//!   and the model-error estimate of Theorem 8.1 (`ripe model-error`).
//! - [`estimate`]: the `ripe estimate` pipeline as a library call.
//! - [`bound`]: high-confidence bounds on v(π_e): bootstrap, BCa and concentration (Ch. 8).
//! - [`weights_stage`]: the `ripe weights` pipeline stage.
//! - [`inspect`]: the `ripe inspect` summary.
//! - [`experiments`]: the dissertation's experiments (Chs. 5 and 8) as CSV, SVG and a summary.
//! - [`progress`]: progress bars, and stopping long runs on Ctrl-C.
//! - [`learn`]: REINFORCE and the cross-entropy method, which make the domains' policies.
//! - [`grounding`]: GAT's forward and inverse models and the grounded simulator (Ch. 7).
//! - [`domains`]: environments and policies that generate logs with known ground truth.
//! - [`sim`]: the bundled NAO simulator, its worlds and tasks (Ch. 7).
//! - `polars` (feature `polars`): polars `DataFrame`s / `LazyFrame`s in and out.
//!
//! # Example
//! ```no_run
//! use ripe::estimate::{estimate, EstimateOptions};
//! use ripe::io::{ColumnMap, LogSet, Needs};
//!
//! let log = LogSet::open(&["sample_data/gridworld.parquet"], ColumnMap::new(), Needs::all())?;
//! let report = estimate(&log, &EstimateOptions::default())?;
//! println!("{:?}", report.estimates);
//! # Ok::<(), ripe::Error>(())
//! ```

pub mod bound;
pub mod diagnose;
pub mod domains;
pub mod error;
pub mod estimate;
pub mod estimators;
pub mod experiments;
pub mod grounding;
pub mod inspect;
pub mod io;
pub mod learn;
pub mod models;
pub mod policies;
pub mod policy;
pub mod progress;
pub mod ris;
pub mod sim;
pub mod weights;
pub mod weights_stage;

#[cfg(feature = "polars")]
pub mod polars;

pub use error::{Error, Location, Result};
