//! ripe's integration tests, in one test binary: each module was once a file of its own
//! under `tests/`. Every test binary links ripe with arrow, parquet and (with the `polars`
//! feature) polars — about 150 MB apiece in a debug build — so one binary links once,
//! builds faster and needs a fraction of the disk. Run one module's tests with a filter:
//! `cargo test --test integration diagnose::`.

mod common;

mod bad_input;
mod bound;
mod cli;
mod diagnose;
mod diagnose_body;
mod experiments;
mod gat;
mod generate;
mod grounding;
mod model_error;
mod models;
mod polars_frames;
mod policy_weights;
mod properties;
mod ris;
mod schemas;
mod statistical;
