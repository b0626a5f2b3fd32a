//! Parquet and Arrow in and out. Everything past this module sees plain slices.
//!
//! - [`schema`]: canonical columns, `--column` renaming, schema checks.
//! - [`metadata`]: the `ripe.*` key-value metadata.
//! - [`source`]: opening files, folders and globs as one log.
//! - [`steps`]: decoded columns and [`Episodes`], the unit kernels consume.
//! - [`scan`](mod@scan): the parallel streaming scan over complete episodes.
//! - [`write`](mod@write): Parquet and Arrow IPC output, written atomically.

mod decode;
pub mod metadata;
pub mod scan;
pub mod schema;
pub mod source;
pub mod steps;
pub mod write;

pub use metadata::LogMetadata;
pub use scan::{ScanOptions, ScanStats, Visitor, for_each_batch, scan};
pub use schema::{Column, ColumnMap, LogSchema, Needs, ValueKind};
pub use source::{LogFile, LogSet};
pub use steps::{Episodes, Steps, StepsView, Values, ValuesRef};
