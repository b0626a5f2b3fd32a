//! `ripe weights`: the pipeline stage that adds importance weights to a log, streamed in the
//! input's row order, so polars, DuckDB or pandas users can take them into their own analysis.
//!
//! Added columns: `ratio` = π_e(A_t|S_t)/π_b(A_t|S_t), `rho` = ρ_t (Section 2.2.3.1),
//! `log_rho` = ln ρ_t (exact where ρ_t under- or overflows), and `eval_prob` when π_e came
//! from a policy file (replacing any `eval_prob` column of the input).

use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use serde::Serialize;

use crate::error::{Error, Location, Result};
use crate::io::scan::{DEFAULT_BATCH_SIZE, for_each_batch};
use crate::io::write::{BatchSink, WriteOptions};
use crate::io::{Column, LogSet, Needs, ScanOptions};
use crate::weights::{EvalPolicy, cumulative_log_rho, eval_at_steps, exp_into, ratios};

/// Options of `ripe weights`.
#[derive(Debug, Clone, Default)]
pub struct WeightsOptions {
    /// π_e (a table, or any policy evaluated at the logged steps); without it, the
    /// `eval_prob` column.
    pub eval_policy: Option<EvalPolicy>,
    /// When known, an episode longer than this is an error.
    pub horizon: Option<usize>,
    /// Rows per batch (0: the default).
    pub batch_size: usize,
}

/// What `ripe weights` wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct WeightsSummary {
    /// Rows written.
    pub rows: u64,
    /// Episodes.
    pub episodes: u64,
}

/// The columns the stage needs to decode.
pub fn needs(policy: bool) -> Needs {
    Needs {
        state: policy,
        action: policy,
        behavior_prob: true,
        eval_prob: !policy,
        terminal: true,
    }
}

/// Streams `log` to `dest` (Parquet, or Arrow IPC on standard output for `-`) with the weight
/// columns added.
///
/// # Errors
/// A usage error without π_e; a data error when files' schemas differ or any check of the
/// scan fails; an I/O error on output (a Parquet destination is never left half-written).
pub fn write_weights(
    log: &LogSet,
    options: &WeightsOptions,
    dest: &Path,
    write: &WriteOptions,
) -> Result<WeightsSummary> {
    let schema = weights_schema(log, options)?;
    let mut write = write.clone();
    write.metadata.extend(log.metadata.all.iter().cloned());
    let mut sink = BatchSink::create(dest, schema, &write)?;
    let summary = weights_batches(log, options, |batch| sink.write(&batch))?;
    sink.finish()?;
    Ok(summary)
}

/// The schema of the batches [`weights_batches`] produces: the input's columns less those it
/// rewrites, then `eval_prob` (from a policy), `ratio`, `rho`, `log_rho`.
///
/// # Errors
/// As [`weights_batches`] before it reads any row.
pub fn weights_schema(log: &LogSet, options: &WeightsOptions) -> Result<SchemaRef> {
    Ok(plan(log, options)?.1)
}

/// Streams `log` with the weight columns added to `sink`, one record batch at a time in the
/// input's row order (each batch has the schema of [`weights_schema`]).
///
/// # Errors
/// A usage error without π_e; a data error when files' schemas differ or any check of the
/// scan fails; any error `sink` returns, which stops the stream.
pub fn weights_batches(
    log: &LogSet,
    options: &WeightsOptions,
    mut sink: impl FnMut(RecordBatch) -> Result<()>,
) -> Result<WeightsSummary> {
    let policy = options.eval_policy.as_ref();
    let (replaced, output_schema) = plan(log, options)?;
    let scan_options = ScanOptions {
        needs: needs(policy.is_some()),
        batch_size: if options.batch_size == 0 {
            DEFAULT_BATCH_SIZE
        } else {
            options.batch_size
        },
        horizon: options.horizon.or(log.metadata.horizon),
    };
    let mut carry = 0.0;
    let stats = for_each_batch(log, &scan_options, |batch, steps, starts| {
        let view = steps.as_view();
        let eval = match policy {
            Some(p) => {
                let episodes = crate::io::Episodes {
                    steps: view,
                    offsets: vec![0, view.len()],
                };
                eval_at_steps(p.source(), &episodes, log)?
            }
            None => view
                .eval_prob
                .ok_or_else(|| Error::Internal("eval_prob not decoded".into()))?
                .to_vec(),
        };
        let behavior = view
            .behavior_prob
            .ok_or_else(|| Error::Internal("behavior_prob not decoded".into()))?;
        let n = eval.len();
        let (mut ratio, mut log_rho, mut rho) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        ratios(&eval, behavior, &mut ratio, &mut log_rho);
        carry = cumulative_log_rho(&mut log_rho, starts, carry);
        exp_into(&log_rho, &mut rho);
        let mut columns: Vec<ArrayRef> = batch
            .columns()
            .iter()
            .enumerate()
            .filter(|(i, _)| !replaced.contains(i))
            .map(|(_, c)| c.clone())
            .collect();
        if policy.is_some() {
            columns.push(Arc::new(Float64Array::from(eval)));
        }
        columns.push(Arc::new(Float64Array::from(ratio)));
        columns.push(Arc::new(Float64Array::from(rho)));
        columns.push(Arc::new(Float64Array::from(log_rho)));
        let out = RecordBatch::try_new(output_schema.clone(), columns)
            .map_err(|e| Error::Internal(format!("cannot assemble the weights batch: {e}")))?;
        sink(out)
    })?;
    Ok(WeightsSummary {
        rows: stats.steps,
        episodes: stats.episodes,
    })
}

/// The input columns the stage rewrites, and the output schema; checks π_e and the files.
fn plan(log: &LogSet, options: &WeightsOptions) -> Result<(Vec<usize>, SchemaRef)> {
    let policy = options.eval_policy.as_ref();
    if policy.is_none() && !log.all_have(Column::EvalProb) {
        return Err(Error::usage(
            "no evaluation policy: pass --eval-policy FILE or add an eval_prob column to the log",
        ));
    }
    let first = log.files[0].arrow_schema.clone();
    for f in &log.files[1..] {
        if f.arrow_schema.fields() != first.fields() {
            return Err(Error::data(
                Location::file(&f.path),
                format!(
                    "its columns differ from {}: weights are written as one table",
                    log.files[0].path.display()
                ),
            ));
        }
    }
    // Input columns the stage rewrites: earlier weights, and eval_prob when a policy replaces it.
    let eval_index = policy.and_then(|_| log.schema().get(Column::EvalProb).map(|c| c.index));
    let replaced: Vec<usize> = first
        .fields()
        .iter()
        .enumerate()
        .filter(|(i, f)| Some(*i) == eval_index || ADDED.contains(&f.name().as_str()))
        .map(|(i, _)| i)
        .collect();
    let schema = output_schema(&first, &replaced, policy.is_some());
    Ok((replaced, schema))
}

/// The weight columns the stage adds, in order.
const ADDED: [&str; 3] = ["ratio", "rho", "log_rho"];

fn output_schema(input: &Schema, replaced: &[usize], with_eval: bool) -> SchemaRef {
    let mut fields: Vec<Field> = input
        .fields()
        .iter()
        .enumerate()
        .filter(|(i, _)| !replaced.contains(i))
        .map(|(_, f)| f.as_ref().clone())
        .collect();
    if with_eval {
        fields.push(Field::new("eval_prob", DataType::Float64, false));
    }
    for name in ADDED {
        fields.push(Field::new(name, DataType::Float64, false));
    }
    Arc::new(Schema::new(fields))
}
