//! polars in and out (feature `polars`): pass a polars [`DataFrame`] or [`LazyFrame`] of steps,
//! one row per step as in a Parquet log, wherever a log is accepted, and get the results back
//! as a [`DataFrame`].
//!
//! Columns cross between polars and arrow-rs through the Arrow C Data Interface, without
//! copying their buffers: each polars chunk becomes one arrow-rs [`RecordBatch`] (one row
//! group of an in-memory [`LogSet`]), and record batches come back as polars chunks. No helper
//! crate bridges arrow-rs 60 and polars 0.55; the two crates' C Data Interface structs have the
//! same `#[repr(C)]` layout, so one is reinterpreted as the other.
//!
//! # Metadata
//! A frame carries no key-value metadata. [`estimate`], [`weights`] and [`inspect`] read none:
//! give γ and L in [`EstimateOptions::gamma`] / [`EstimateOptions::horizon`] (else γ = 1 and L
//! is the longest episode) and [`WeightsOptions::horizon`]. To attach `ripe.*` pairs (e.g.
//! `ripe.gamma`, `ripe.true_value`) build the log with [`log_set`] and call the library
//! functions ([`crate::estimate::estimate`], …) on it.
//!
//! # Example
//! ```
//! use polars::prelude::*;
//! use ripe::estimate::EstimateOptions;
//! use ripe::io::ColumnMap;
//!
//! let steps = df!(
//!     "episode" => [0i64, 0, 1],
//!     "step" => [0i64, 1, 0],
//!     "reward" => [1.0, 0.0, 2.0],
//!     "behavior_prob" => [0.5, 0.5, 0.5],
//!     "eval_prob" => [1.0, 0.5, 0.25],
//! )
//! .unwrap();
//! let estimates = ripe::polars::estimate(&steps, &EstimateOptions::default(), ColumnMap::new())?;
//! println!("{estimates}");
//! # Ok::<(), ripe::Error>(())
//! ```

use std::sync::Arc;

use arrow_array::ffi::{FFI_ArrowArray, FFI_ArrowSchema, from_ffi};
use arrow_array::{Array as _, RecordBatch, RecordBatchOptions, make_array};
use arrow_schema::{Field, Schema};
use polars::prelude::{
    Column as PlColumn, CompatLevel, DataFrame, IntoColumn, LazyFrame, PolarsError, Series,
};
use polars_arrow::array::Array as PlArray;
use polars_arrow::datatypes::Field as PlField;
use polars_arrow::ffi::{ArrowArray, ArrowSchema};

use crate::error::{Error, Location, Result};
use crate::estimate::{EstimateOptions, EstimateReport};
use crate::estimators::EstimatorKind;
use crate::inspect::InspectReport;
use crate::io::{ColumnMap, LogSet, Needs};
use crate::weights_stage::{WeightsOptions, weights_batches, weights_schema};

/// The name a frame's log has in messages (where a file's path would be).
const NAME: &str = "DataFrame";

/// A table of steps in polars: a [`DataFrame`], or a [`LazyFrame`] that is collected first.
#[derive(Clone)]
pub enum Frame {
    /// An eager frame.
    Eager(DataFrame),
    /// A lazy query, collected when a log is made of it (boxed: a plan is large).
    Lazy(Box<LazyFrame>),
}

impl From<DataFrame> for Frame {
    fn from(df: DataFrame) -> Self {
        Frame::Eager(df)
    }
}

impl From<&DataFrame> for Frame {
    /// A cheap clone: polars columns share their buffers.
    fn from(df: &DataFrame) -> Self {
        Frame::Eager(df.clone())
    }
}

impl From<LazyFrame> for Frame {
    fn from(lf: LazyFrame) -> Self {
        Frame::Lazy(Box::new(lf))
    }
}

impl Frame {
    /// The frame as a [`DataFrame`], collecting a lazy query.
    ///
    /// # Errors
    /// A data error when polars cannot collect the query.
    pub fn collect(self) -> Result<DataFrame> {
        match self {
            Frame::Eager(df) => Ok(df),
            Frame::Lazy(lf) => lf
                .collect()
                .map_err(|e| polars_error("cannot collect the LazyFrame", &e)),
        }
    }
}

fn polars_error(what: &str, e: &PolarsError) -> Error {
    Error::data(Location::file(NAME), format!("{what}: {e}"))
}

/// The rows of `df` as arrow-rs record batches, one per polars chunk, sharing the frame's
/// buffers (the C Data Interface; nothing is copied). Columns whose chunks are not aligned are
/// rechunked first; strings cross as Arrow `Utf8View`, lists as `LargeList`.
///
/// # Errors
/// A data error for a column whose type Arrow cannot carry (a polars `Object`).
///
/// # Example
/// ```
/// use polars::prelude::*;
///
/// let df = df!("episode" => [0i64, 0], "reward" => [1.0, 2.0]).unwrap();
/// let batches = ripe::polars::frame_to_batches(&df)?;
/// assert_eq!(batches[0].num_rows(), 2);
/// # Ok::<(), ripe::Error>(())
/// ```
pub fn frame_to_batches(df: &DataFrame) -> Result<Vec<RecordBatch>> {
    if df.should_rechunk() {
        let mut aligned = df.clone();
        aligned.align_chunks();
        return frame_to_batches(&aligned);
    }
    let mut out = Vec::new();
    for chunk in df.iter_chunks(CompatLevel::newest(), false) {
        let rows = chunk.height();
        let (schema, arrays) = chunk.into_schema_and_arrays();
        let mut fields = Vec::with_capacity(arrays.len());
        let mut columns = Vec::with_capacity(arrays.len());
        for (field, array) in schema.iter_values().zip(arrays) {
            let (f, a) = polars_to_arrow(field, array)?;
            fields.push(f);
            columns.push(a);
        }
        let options = RecordBatchOptions::new().with_row_count(Some(rows));
        let batch =
            RecordBatch::try_new_with_options(Arc::new(Schema::new(fields)), columns, &options)
                .map_err(|e| {
                    Error::Internal(format!(
                        "cannot assemble a record batch from a polars chunk: {e}"
                    ))
                })?;
        out.push(batch);
    }
    Ok(out)
}

/// One polars column chunk as an arrow-rs field and array.
fn polars_to_arrow(
    field: &PlField,
    array: Box<dyn PlArray>,
) -> Result<(Field, arrow_array::ArrayRef)> {
    let bad = |e: String| {
        Error::data(
            Location::file(NAME).column(field.name.as_str()),
            format!(
                "a column of type {:?} cannot cross to Arrow: {e}",
                field.dtype()
            ),
        )
    };
    let schema = polars_arrow::ffi::export_field_to_c(field);
    let array = polars_arrow::ffi::export_array_to_c(array);
    // SAFETY: both crates' structs are the C Data Interface's `#[repr(C)]` ArrowSchema /
    // ArrowArray (sizes checked at compile time by `transmute` and in the tests); ownership,
    // and with it the release callback, moves with the value.
    let schema = unsafe { std::mem::transmute::<ArrowSchema, FFI_ArrowSchema>(schema) };
    let array = unsafe { std::mem::transmute::<ArrowArray, FFI_ArrowArray>(array) };
    let arrow_field = Field::try_from(&schema).map_err(|e| bad(e.to_string()))?;
    // SAFETY: polars exported a valid array of the schema's type just above.
    let data = unsafe { from_ffi(array, &schema) }.map_err(|e| bad(e.to_string()))?;
    Ok((arrow_field, make_array(data)))
}

/// Record batches (all of one schema) as a polars [`DataFrame`] with one chunk per batch,
/// sharing the batches' buffers (the C Data Interface; nothing is copied, except that polars
/// stores `Utf8` strings as views and `List` offsets as 64-bit). No batches: an empty frame.
///
/// # Errors
/// A data error when the batches' schemas differ or a column's type has no polars equivalent.
///
/// # Example
/// ```
/// use std::sync::Arc;
/// use arrow_array::{Float64Array, RecordBatch};
///
/// let batch = RecordBatch::try_from_iter([("rho", Arc::new(Float64Array::from(vec![0.5, 2.0])) as _)]).unwrap();
/// let df = ripe::polars::batches_to_frame(&[batch])?;
/// assert_eq!(df.height(), 2);
/// # Ok::<(), ripe::Error>(())
/// ```
pub fn batches_to_frame(batches: &[RecordBatch]) -> Result<DataFrame> {
    let Some(first) = batches.first() else {
        return Ok(DataFrame::empty());
    };
    let schema = first.schema();
    if let Some(b) = batches
        .iter()
        .find(|b| b.schema().fields() != schema.fields())
    {
        return Err(Error::data(
            Location::default(),
            format!(
                "record batches have different schemas: {} and {}",
                schema,
                b.schema()
            ),
        ));
    }
    let height: usize = batches.iter().map(RecordBatch::num_rows).sum();
    let mut columns: Vec<PlColumn> = Vec::with_capacity(schema.fields().len());
    for (i, field) in schema.fields().iter().enumerate() {
        let bad = |e: String| {
            Error::data(
                Location::default().column(field.name().as_str()),
                format!(
                    "a column of type {} cannot cross to polars: {e}",
                    field.data_type()
                ),
            )
        };
        let mut pl_field = None;
        let mut chunks = Vec::with_capacity(batches.len());
        for b in batches {
            let (f, a) = arrow_to_polars(field, b.column(i)).map_err(&bad)?;
            pl_field.get_or_insert(f);
            chunks.push(a);
        }
        let pl_field = pl_field.ok_or_else(|| Error::Internal("a column without chunks".into()))?;
        let series = Series::try_from((&pl_field, chunks)).map_err(|e| bad(e.to_string()))?;
        columns.push(series.into_column());
    }
    DataFrame::new(height, columns)
        .map_err(|e| Error::Internal(format!("cannot assemble a DataFrame: {e}")))
}

/// One arrow-rs column as a polars field and array chunk.
fn arrow_to_polars(
    field: &Field,
    array: &arrow_array::ArrayRef,
) -> std::result::Result<(PlField, Box<dyn PlArray>), String> {
    let schema = FFI_ArrowSchema::try_from(field).map_err(|e| e.to_string())?;
    let array = FFI_ArrowArray::new(&array.to_data());
    // SAFETY: as in `polars_to_arrow`, the other way round.
    let schema = unsafe { std::mem::transmute::<FFI_ArrowSchema, ArrowSchema>(schema) };
    let array = unsafe { std::mem::transmute::<FFI_ArrowArray, ArrowArray>(array) };
    // SAFETY: arrow-rs exported a valid field and array just above.
    let pl_field =
        unsafe { polars_arrow::ffi::import_field_from_c(&schema) }.map_err(|e| e.to_string())?;
    let pl_array =
        unsafe { polars_arrow::ffi::import_array_from_c(array, pl_field.dtype().clone()) }
            .map_err(|e| e.to_string())?;
    Ok((pl_field, pl_array))
}

/// An in-memory [`LogSet`] of `frame`'s steps, with `metadata` as its `ripe.*` key-value
/// pairs (what a Parquet file's footer would hold), columns renamed through `map`, and
/// checked for the columns `needs` asks for.
///
/// # Errors
/// A data error when a lazy query fails, a column cannot cross to Arrow, the schema lacks a
/// column `needs` asks for or has one of a wrong type, a metadata value does not parse, or the
/// frame has no rows.
///
/// # Example
/// ```
/// use polars::prelude::*;
/// use ripe::estimate::{estimate, EstimateOptions};
/// use ripe::io::{ColumnMap, Needs};
///
/// let steps = df!(
///     "episode" => [0i64, 0],
///     "step" => [0i64, 1],
///     "reward" => [1.0, 1.0],
///     "behavior_prob" => [0.5, 0.5],
///     "eval_prob" => [1.0, 1.0],
/// )
/// .unwrap();
/// let metadata = [("ripe.gamma".to_string(), "0.9".to_string())];
/// let log = ripe::polars::log_set(&steps, &metadata, ColumnMap::new(), Needs::default())?;
/// let report = estimate(&log, &EstimateOptions::default())?;
/// assert_eq!(report.diagnostics.gamma, 0.9);
/// # Ok::<(), ripe::Error>(())
/// ```
pub fn log_set(
    frame: impl Into<Frame>,
    metadata: &[(String, String)],
    map: ColumnMap,
    needs: Needs,
) -> Result<LogSet> {
    let df = frame.into().collect()?;
    let batches = frame_to_batches(&df)?;
    LogSet::from_batches(NAME, batches, metadata, map, needs)
}

/// Runs the estimators of `options` over the steps in `frame` (see [`estimate_report`]) and
/// returns one row per estimator that produced a value, in the order of
/// [`EstimatorKind::ALL`], with the columns `estimator` (str), `estimate` (f64) and
/// `std_error` (f64, null for estimators without one: WIS, PDWIS, WDR, MB). Why an estimator is
/// missing is in the full report's `diagnostics.unavailable`.
///
/// γ and L come from `options` (no metadata; see the [module docs](self)).
///
/// # Errors
/// As [`estimate_report`].
///
/// # Example
/// ```
/// use polars::prelude::*;
/// use ripe::estimate::EstimateOptions;
/// use ripe::io::{Column, ColumnMap};
///
/// let steps = df!(
///     "traj" => [0i64, 0, 1],
///     "t" => [0i64, 1, 0],
///     "reward" => [1.0, 0.0, 2.0],
///     "pscore" => [0.5, 0.5, 0.5],
///     "eval_prob" => [1.0, 0.5, 0.25],
/// )
/// .unwrap();
/// let map = ColumnMap::new().with(Column::Episode, "traj").with(Column::Step, "t").with(Column::BehaviorProb, "pscore");
/// let options = EstimateOptions { gamma: Some(0.95), ..EstimateOptions::default() };
/// let estimates = ripe::polars::estimate(steps.lazy(), &options, map)?;
/// println!("{estimates}");
/// # Ok::<(), ripe::Error>(())
/// ```
pub fn estimate(
    frame: impl Into<Frame>,
    options: &EstimateOptions,
    map: ColumnMap,
) -> Result<DataFrame> {
    estimates_frame(&estimate_report(frame, options, map)?)
}

/// The full [`EstimateReport`] (estimates, standard errors, diagnostics) of the steps in
/// `frame`, as [`crate::estimate::estimate`] gives it for a Parquet log.
///
/// # Errors
/// As [`log_set`] for the frame; then as [`crate::estimate::estimate`]: a usage error when an
/// estimator needs π_e and there is neither a policy nor an `eval_prob` column, a data error
/// for a bad value (a null, a non-finite reward, a probability out of range, broken episodes).
///
/// # Example
/// ```
/// use polars::prelude::*;
/// use ripe::estimate::EstimateOptions;
/// use ripe::io::ColumnMap;
///
/// let steps = df!(
///     "episode" => [0i64, 1],
///     "step" => [0i64, 0],
///     "reward" => [1.0, 0.0],
///     "behavior_prob" => [0.5, 0.5],
///     "eval_prob" => [1.0, 0.0],
/// )
/// .unwrap();
/// let report = ripe::polars::estimate_report(&steps, &EstimateOptions::default(), ColumnMap::new())?;
/// println!("{:?}", report.diagnostics.effective_sample_size);
/// # Ok::<(), ripe::Error>(())
/// ```
pub fn estimate_report(
    frame: impl Into<Frame>,
    options: &EstimateOptions,
    map: ColumnMap,
) -> Result<EstimateReport> {
    let log = log_set(frame, &[], map, Needs::default())?;
    crate::estimate::estimate(&log, options)
}

/// The estimates of `report` as the [`DataFrame`] [`estimate`] returns.
///
/// # Errors
/// None in practice (an internal error if polars rejects the columns).
pub fn estimates_frame(report: &EstimateReport) -> Result<DataFrame> {
    let mut names = Vec::new();
    let mut values = Vec::new();
    let mut std_errors = Vec::new();
    for kind in EstimatorKind::ALL {
        let name = kind.name();
        if let Some(&v) = report.estimates.get(name) {
            names.push(name);
            values.push(v);
            std_errors.push(report.diagnostics.std_errors.get(name).copied());
        }
    }
    let height = names.len();
    let columns = vec![
        PlColumn::new("estimator".into(), names),
        PlColumn::new("estimate".into(), values),
        PlColumn::new("std_error".into(), std_errors),
    ];
    DataFrame::new(height, columns)
        .map_err(|e| Error::Internal(format!("cannot assemble the estimates: {e}")))
}

/// The steps in `frame` with importance weights added, in the input's row order, as `ripe
/// weights` writes them: every input column (less an earlier `ratio`, `rho`, `log_rho`, and
/// `eval_prob` when π_e is a policy), then `eval_prob` (from a policy), `ratio`
/// = π_e(A_t|S_t)/π_b(A_t|S_t), `rho` = ρ_t and `log_rho` = ln ρ_t. Input columns are not
/// copied.
///
/// L comes from `options.horizon` (no metadata; see the [module docs](self)).
///
/// # Errors
/// As [`log_set`] for the frame; a usage error with neither `options.eval_policy` nor an
/// `eval_prob` column; a data error for a bad value or, with a policy, a state or action it
/// does not cover.
///
/// # Example
/// ```
/// use polars::prelude::*;
/// use ripe::io::ColumnMap;
/// use ripe::weights_stage::WeightsOptions;
///
/// let steps = df!(
///     "episode" => [0i64, 0],
///     "step" => [0i64, 1],
///     "reward" => [1.0, 0.0],
///     "behavior_prob" => [0.5, 0.5],
///     "eval_prob" => [1.0, 0.25],
/// )
/// .unwrap();
/// let weighted = ripe::polars::weights(&steps, &WeightsOptions::default(), ColumnMap::new())?;
/// assert_eq!(weighted.column("rho").unwrap().f64().unwrap().get(1), Some(1.0));
/// # Ok::<(), ripe::Error>(())
/// ```
pub fn weights(
    frame: impl Into<Frame>,
    options: &WeightsOptions,
    map: ColumnMap,
) -> Result<DataFrame> {
    let needs = crate::weights_stage::needs(options.eval_policy.is_some());
    let log = log_set(frame, &[], map, needs)?;
    let schema = weights_schema(&log, options)?;
    let mut batches = Vec::new();
    weights_batches(&log, options, |b| {
        batches.push(b);
        Ok(())
    })?;
    if batches.is_empty() {
        batches.push(RecordBatch::new_empty(schema));
    }
    batches_to_frame(&batches)
}

/// The `ripe inspect` summary of the steps in `frame`.
///
/// # Errors
/// As [`log_set`] for the frame; any data error of the scan.
///
/// # Example
/// ```
/// use polars::prelude::*;
/// use ripe::io::ColumnMap;
///
/// let steps = df!("episode" => [0i64, 0], "step" => [0i64, 1], "reward" => [1.0, 0.0]).unwrap();
/// let report = ripe::polars::inspect(&steps, ColumnMap::new())?;
/// assert_eq!(report.episodes, 1);
/// # Ok::<(), ripe::Error>(())
/// ```
pub fn inspect(frame: impl Into<Frame>, map: ColumnMap) -> Result<InspectReport> {
    let log = log_set(frame, &[], map, Needs::default())?;
    crate::inspect::inspect(&log)
}

#[cfg(test)]
mod tests {
    use std::mem::{align_of, size_of};

    use super::*;

    #[test]
    fn ffi_structs_have_one_layout() {
        assert_eq!(size_of::<ArrowSchema>(), size_of::<FFI_ArrowSchema>());
        assert_eq!(align_of::<ArrowSchema>(), align_of::<FFI_ArrowSchema>());
        assert_eq!(size_of::<ArrowArray>(), size_of::<FFI_ArrowArray>());
        assert_eq!(align_of::<ArrowArray>(), align_of::<FFI_ArrowArray>());
    }
}
