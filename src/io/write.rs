//! Output: Parquet files written to a temporary path beside the destination and renamed into
//! place when complete (so a failure never leaves a half file), and Arrow IPC streams.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use arrow_array::{RecordBatch, new_empty_array};
use arrow_ipc::writer::StreamWriter;
use arrow_schema::{DataType, SchemaRef};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_writer::{
    ArrowColumnChunk, ArrowColumnWriter, ArrowRowGroupWriterFactory, compute_leaves,
};
use parquet::basic::{Compression, Encoding, ZstdLevel};
use parquet::errors::ParquetError;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::ColumnPath;
use rayon::prelude::*;
use tempfile::NamedTempFile;

use crate::error::{Error, Result};

/// Parquet compression codecs ripe writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Codec {
    /// No compression: fastest to read.
    None,
    /// Snappy: fast, moderate ratio.
    #[default]
    Snappy,
    /// Zstandard level 3: smaller files, slower to read.
    Zstd,
}

/// How a Parquet file is written.
#[derive(Debug, Clone, PartialEq)]
pub struct WriteOptions {
    /// The codec.
    pub codec: Codec,
    /// Rows per row group (the unit of parallel reading).
    pub row_group_size: usize,
    /// Key-value metadata (e.g. `ripe.gamma`).
    pub metadata: Vec<(String, String)>,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            codec: Codec::Snappy,
            row_group_size: 1 << 20,
            metadata: Vec::new(),
        }
    }
}

impl WriteOptions {
    /// The writer's settings for a file of `schema`.
    ///
    /// Column encodings: `episode` and `step` are sorted runs whose deltas are small (0 or 1,
    /// and 1 or a drop at each new episode), which delta encoding packs into a few bits per
    /// row, where a dictionary would hash every row. Where the states are continuous (a list
    /// column), the float columns hold mostly distinct values, which a dictionary would hash
    /// only to fall back to plain encoding when it fills: they are written plain from the
    /// start. Discrete columns (integers, and every column of a tabular domain's log, whose
    /// rewards and probabilities take a few values) keep the dictionary, which keeps them small.
    fn properties(&self, schema: &arrow_schema::Schema) -> WriterProperties {
        let compression = match self.codec {
            Codec::None => Compression::UNCOMPRESSED,
            Codec::Snappy => Compression::SNAPPY,
            Codec::Zstd => Compression::ZSTD(ZstdLevel::try_new(3).unwrap_or_default()),
        };
        let kv: Vec<KeyValue> = self
            .metadata
            .iter()
            .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
            .collect();
        let continuous = schema
            .field_with_name("state")
            .is_ok_and(|f| matches!(f.data_type(), DataType::FixedSizeList(..)));
        let mut builder = WriterProperties::builder()
            .set_compression(compression)
            .set_max_row_group_row_count(Some(self.row_group_size.max(1)))
            .set_key_value_metadata((!kv.is_empty()).then_some(kv))
            .set_dictionary_enabled(!continuous);
        for field in schema.fields() {
            let path = ColumnPath::from(field.name().as_str());
            if matches!(field.name().as_str(), "episode" | "step") {
                builder = builder
                    .set_column_dictionary_enabled(path.clone(), false)
                    .set_column_encoding(path, Encoding::DELTA_BINARY_PACKED);
            } else if continuous && field.data_type() == &DataType::Int64 {
                builder = builder.set_column_dictionary_enabled(path, true);
            }
        }
        builder.build()
    }
}

/// A Parquet file being written under a temporary name; [`ParquetSink::finish`] renames it.
///
/// The columns of each batch are encoded in parallel (rayon), one task per top-level column,
/// into the row group's column writers; a full row group is closed column by column in
/// parallel and appended in schema order. The writers see the same slices, in the same order,
/// as parquet's `ArrowWriter` would hand them, so the file's bytes are the same as its.
pub struct ParquetSink {
    dest: PathBuf,
    file: SerializedFileWriter<NamedTempFile>,
    factory: ArrowRowGroupWriterFactory,
    schema: SchemaRef,
    /// How many Parquet leaf columns each top-level field has (a nested field has several).
    leaves: Vec<usize>,
    /// The row group being filled: one writer per leaf column, and its rows so far.
    row_group: Option<(Vec<ArrowColumnWriter>, usize)>,
    /// Rows per row group.
    max_rows: usize,
    /// The sink's own threads: encoding never waits for a pool that may be busy sampling, or
    /// blocked waiting for this very sink (generation inside a parallel loop of trials).
    pool: rayon::ThreadPool,
    /// The row groups written so far, on their way to the disk while the next are encoded.
    writeback: Writeback,
}

/// Pushes a file's written bytes to the disk in the background while the rest is encoded, so
/// that the `sync_all` before the rename waits only for the last row group instead of the
/// whole file: a thread of its own runs `sync_data` on a second handle of the file each time
/// it is told that a row group was appended (once for several that came while it synced).
struct Writeback {
    notify: Option<std::sync::mpsc::Sender<()>>,
    thread: Option<std::thread::JoinHandle<std::io::Result<()>>>,
}

impl Writeback {
    fn new(file: &std::fs::File) -> std::io::Result<Self> {
        let file = file.try_clone()?;
        let (notify, appended) = std::sync::mpsc::channel::<()>();
        let thread = std::thread::Builder::new()
            .name("ripe-writeback".into())
            .spawn(move || {
                while appended.recv().is_ok() {
                    while appended.try_recv().is_ok() {}
                    file.sync_data()?;
                }
                Ok(())
            })?;
        Ok(Writeback {
            notify: Some(notify),
            thread: Some(thread),
        })
    }

    /// Asks for a sync of what the file holds now.
    fn start(&self) {
        if let Some(n) = &self.notify {
            // A send fails only when the thread has stopped on an error, which `wait` returns.
            let _ = n.send(());
        }
    }

    /// Stops the thread once it has synced what it was asked to, with its error.
    fn wait(&mut self) -> std::io::Result<()> {
        self.notify = None;
        match self.thread.take() {
            Some(t) => t
                .join()
                .unwrap_or_else(|_| Err(std::io::Error::other("the background sync panicked"))),
            None => Ok(()),
        }
    }
}

impl ParquetSink {
    /// Starts writing `dest` with `schema`.
    ///
    /// # Errors
    /// An I/O error when the temporary file cannot be created beside `dest`.
    pub fn create(dest: &Path, schema: SchemaRef, options: &WriteOptions) -> Result<Self> {
        let dir = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let tmp = tempfile::Builder::new()
            .prefix(".ripe-")
            .suffix(".tmp")
            .tempfile_in(&dir)
            .map_err(|e| Error::io(&dir, e))?;
        let start =
            |e: ParquetError| Error::Internal(format!("cannot start a Parquet writer: {e}"));
        let writeback = Writeback::new(tmp.as_file()).map_err(|e| Error::io(dest, e))?;
        let properties = options.properties(&schema);
        let max_rows = properties.max_row_group_row_count().unwrap_or(usize::MAX);
        // The ArrowWriter adds the Arrow schema to the file's metadata; its parts then encode.
        let (file, factory) = ArrowWriter::try_new(tmp, schema.clone(), Some(properties))
            .and_then(ArrowWriter::into_serialized_writer)
            .map_err(start)?;
        let leaves = schema
            .fields()
            .iter()
            .map(|f| compute_leaves(f, &new_empty_array(f.data_type())).map(|l| l.len()))
            .collect::<std::result::Result<_, _>>()
            .map_err(start)?;
        Ok(ParquetSink {
            dest: dest.to_path_buf(),
            file,
            factory,
            schema,
            leaves,
            row_group: None,
            max_rows,
            pool: rayon::ThreadPoolBuilder::new()
                .num_threads(rayon::current_num_threads())
                .thread_name(|i| format!("ripe-parquet-{i}"))
                .build()
                .map_err(|e| Error::Internal(format!("cannot start the Parquet encoders: {e}")))?,
            writeback,
        })
    }

    /// Appends a batch.
    ///
    /// # Errors
    /// An I/O error when the disk write fails.
    pub fn write(&mut self, batch: &RecordBatch) -> Result<()> {
        let mut rest = batch.clone();
        while rest.num_rows() > 0 {
            let (writers, rows) = match &mut self.row_group {
                Some(group) => group,
                none => {
                    let index = self.file.flushed_row_groups().len();
                    let writers = self
                        .factory
                        .create_column_writers(index)
                        .map_err(|e| write_error(&self.dest, e))?;
                    none.insert((writers, 0))
                }
            };
            let take = (self.max_rows - *rows).min(rest.num_rows());
            let part = rest.slice(0, take);
            rest = rest.slice(take, rest.num_rows() - take);
            let (schema, leaves) = (&self.schema, &self.leaves);
            self.pool
                .install(|| encode(schema, leaves, writers, &part))
                .map_err(|e| write_error(&self.dest, e))?;
            *rows += take;
            if *rows >= self.max_rows {
                self.flush()?;
            }
        }
        Ok(())
    }

    /// Closes the row group being filled, if any, and appends it to the file.
    fn flush(&mut self) -> Result<()> {
        let Some((writers, _)) = self.row_group.take() else {
            return Ok(());
        };
        let append = || -> std::result::Result<(), ParquetError> {
            let chunks: Vec<ArrowColumnChunk> = self.pool.install(|| {
                writers
                    .into_par_iter()
                    .map(ArrowColumnWriter::close)
                    .collect::<std::result::Result<_, _>>()
            })?;
            let mut group = self.file.next_row_group()?;
            for chunk in chunks {
                chunk.append_to_row_group(&mut group)?;
            }
            group.close()?;
            self.file.flush().map_err(ParquetError::from)
        };
        append().map_err(|e| write_error(&self.dest, e))?;
        self.writeback.start();
        Ok(())
    }

    /// Closes the file and renames it to its destination.
    ///
    /// # Errors
    /// An I/O error when closing or renaming fails (the temporary file is then removed).
    pub fn finish(mut self) -> Result<()> {
        self.flush()?;
        self.writeback
            .wait()
            .map_err(|e| Error::io(&self.dest, e))?;
        let dest = self.dest;
        let tmp = self.file.into_inner().map_err(|e| write_error(&dest, e))?;
        publish(tmp, &dest)
    }
}

/// Encodes the columns of `batch` into `writers` (one per leaf column; `leaves[i]` of them
/// for field i), one rayon task per field.
fn encode(
    schema: &SchemaRef,
    leaves: &[usize],
    writers: &mut [ArrowColumnWriter],
    batch: &RecordBatch,
) -> std::result::Result<(), ParquetError> {
    if batch.num_columns() != leaves.len() {
        return Err(ParquetError::General(format!(
            "a batch of {} columns for a schema of {}",
            batch.num_columns(),
            leaves.len()
        )));
    }
    let mut tasks = Vec::with_capacity(leaves.len());
    let mut rest = writers;
    for ((field, column), &n) in schema.fields().iter().zip(batch.columns()).zip(leaves) {
        let (mine, tail) = std::mem::take(&mut rest).split_at_mut(n);
        tasks.push((field, column, mine));
        rest = tail;
    }
    tasks
        .into_par_iter()
        .try_for_each(|(field, column, writers)| {
            for (writer, leaf) in writers.iter_mut().zip(compute_leaves(field, column)?) {
                writer.write(&leaf)?;
            }
            Ok(())
        })
}

fn write_error(dest: &Path, e: ParquetError) -> Error {
    Error::io(dest, std::io::Error::other(e.to_string()))
}

/// Where `ripe weights` sends batches: a Parquet file, or Arrow IPC on standard output.
pub enum BatchSink {
    /// A Parquet file, renamed into place at the end.
    Parquet(ParquetSink),
    /// An Arrow IPC stream on standard output, started at the first batch (or at the end), so
    /// a failure before any row leaves standard output empty.
    Ipc {
        /// The stream's schema.
        schema: SchemaRef,
        /// The writer, once started.
        writer: Option<StreamWriter<BufWriter<std::io::Stdout>>>,
    },
}

impl BatchSink {
    /// A sink for `dest`: `-` is Arrow IPC on standard output, anything else a Parquet file.
    ///
    /// # Errors
    /// As [`ParquetSink::create`].
    pub fn create(dest: &Path, schema: SchemaRef, options: &WriteOptions) -> Result<Self> {
        if dest == Path::new("-") {
            Ok(BatchSink::Ipc {
                schema,
                writer: None,
            })
        } else {
            Ok(BatchSink::Parquet(ParquetSink::create(
                dest, schema, options,
            )?))
        }
    }

    /// Appends a batch.
    ///
    /// # Errors
    /// An I/O error, including a closed pipe.
    pub fn write(&mut self, batch: &RecordBatch) -> Result<()> {
        match self {
            BatchSink::Parquet(p) => p.write(batch),
            BatchSink::Ipc { schema, writer } => {
                start_ipc(writer, schema)?.write(batch).map_err(ipc_error)
            }
        }
    }

    /// Completes the output.
    ///
    /// # Errors
    /// As [`ParquetSink::finish`], or an I/O error on standard output.
    pub fn finish(self) -> Result<()> {
        match self {
            BatchSink::Parquet(p) => p.finish(),
            BatchSink::Ipc { schema, mut writer } => {
                let w = start_ipc(&mut writer, &schema)?;
                w.finish().map_err(ipc_error)?;
                w.get_mut().flush().map_err(|e| Error::io("<stdout>", e))
            }
        }
    }
}

type IpcWriter = StreamWriter<BufWriter<std::io::Stdout>>;

fn start_ipc<'a>(
    writer: &'a mut Option<IpcWriter>,
    schema: &SchemaRef,
) -> Result<&'a mut IpcWriter> {
    if writer.is_none() {
        *writer = Some(
            StreamWriter::try_new(BufWriter::new(std::io::stdout()), schema).map_err(ipc_error)?,
        );
    }
    writer
        .as_mut()
        .ok_or_else(|| Error::Internal("the IPC writer did not start".into()))
}

fn ipc_error(e: arrow_schema::ArrowError) -> Error {
    match e {
        arrow_schema::ArrowError::IoError(_, source) => Error::io("<stdout>", source),
        other => Error::io("<stdout>", std::io::Error::other(other.to_string())),
    }
}

/// A ripe log written chunk by chunk under a temporary name and renamed into place by
/// [`LogWriter::finish`], with γ, L and the domain's name in its metadata (the learners' logs of
/// every iteration's episodes, which `ripe estimate` reads back).
pub struct LogWriter {
    dest: PathBuf,
    options: WriteOptions,
    sink: Option<ParquetSink>,
}

impl LogWriter {
    /// A writer of `dest` for episodes of `info`'s domain of at most `horizon` steps, with the
    /// extra metadata `extra`.
    pub fn new(
        dest: &Path,
        info: &crate::domains::env::EnvInfo,
        horizon: usize,
        extra: &[(String, String)],
    ) -> Self {
        let mut options = WriteOptions::default();
        options
            .metadata
            .extend(crate::io::metadata::domain_entries(info, horizon));
        options.metadata.extend(extra.iter().cloned());
        LogWriter {
            dest: dest.to_path_buf(),
            options,
            sink: None,
        }
    }

    /// Appends `steps` (nothing for an empty chunk).
    ///
    /// # Errors
    /// An I/O error when the file cannot be created or written.
    pub fn write(&mut self, steps: &crate::io::Steps) -> Result<()> {
        if steps.is_empty() {
            return Ok(());
        }
        let sink = match &mut self.sink {
            Some(sink) => sink,
            None => {
                let schema = std::sync::Arc::new(trajectory_schema(steps));
                self.sink
                    .insert(ParquetSink::create(&self.dest, schema, &self.options)?)
            }
        };
        sink.write(&steps_to_batch(steps.clone())?)
    }

    /// Completes the file.
    ///
    /// # Errors
    /// A usage error when no steps were written (there is no log to leave); an I/O error when
    /// the file cannot be completed.
    pub fn finish(self) -> Result<()> {
        match self.sink {
            Some(sink) => sink.finish(),
            None => Err(Error::usage(format!(
                "no steps to write to {}",
                self.dest.display()
            ))),
        }
    }
}

/// Writes `text` to `dest` atomically (temporary file, then rename).
///
/// # Errors
/// An I/O error when writing or renaming fails.
pub fn write_text_atomic(dest: &Path, text: &str) -> Result<()> {
    let dir = match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(".ripe-")
        .suffix(".tmp")
        .tempfile_in(&dir)
        .map_err(|e| Error::io(&dir, e))?;
    tmp.write_all(text.as_bytes())
        .map_err(|e| Error::io(dest, e))?;
    publish(tmp, dest)
}

/// Syncs a finished temporary file, gives it ordinary permissions and renames it to `dest`.
fn publish(tmp: NamedTempFile, dest: &Path) -> Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .map_err(|e| Error::io(dest, e))?;
    }
    tmp.as_file().sync_all().map_err(|e| Error::io(dest, e))?;
    tmp.persist(dest).map_err(|e| Error::io(dest, e.error))?;
    Ok(())
}

/// The canonical Arrow schema of a trajectory log (`schemas/trajectory.md`): `episode` int64,
/// `step` int64, `state` and `action` int64 (discrete) or fixed-size lists of float64,
/// `reward`, `behavior_prob`, optional `eval_prob` float64, optional `terminal` bool.
pub fn trajectory_schema(steps: &crate::io::Steps) -> arrow_schema::Schema {
    use arrow_schema::{DataType, Field};
    let values_type = |v: &crate::io::Values| match v {
        crate::io::Values::Discrete(_) => DataType::Int64,
        crate::io::Values::Vector { dim, .. } => DataType::FixedSizeList(
            std::sync::Arc::new(Field::new("item", DataType::Float64, false)),
            *dim as i32,
        ),
    };
    let mut fields = vec![
        Field::new("episode", DataType::Int64, false),
        Field::new("step", DataType::Int64, false),
    ];
    if let Some(v) = &steps.state {
        fields.push(Field::new("state", values_type(v), false));
    }
    if let Some(v) = &steps.action {
        fields.push(Field::new("action", values_type(v), false));
    }
    fields.push(Field::new("reward", DataType::Float64, false));
    if steps.behavior_prob.is_some() {
        fields.push(Field::new("behavior_prob", DataType::Float64, false));
    }
    if steps.eval_prob.is_some() {
        fields.push(Field::new("eval_prob", DataType::Float64, false));
    }
    if steps.terminal.is_some() {
        fields.push(Field::new("terminal", DataType::Boolean, false));
    }
    arrow_schema::Schema::new(fields)
}

/// `steps` as a record batch of [`trajectory_schema`], its columns moved, not copied.
///
/// # Errors
/// An internal error when the columns disagree in length.
pub fn steps_to_batch(steps: crate::io::Steps) -> Result<RecordBatch> {
    use arrow_array::{ArrayRef, BooleanArray, FixedSizeListArray, Float64Array, Int64Array};
    use std::sync::Arc;
    let schema = Arc::new(trajectory_schema(&steps));
    let values_array = |v: crate::io::Values| -> Result<ArrayRef> {
        Ok(match v {
            crate::io::Values::Discrete(x) => Arc::new(Int64Array::from(x)),
            crate::io::Values::Vector { dim, data } => {
                let field = Arc::new(arrow_schema::Field::new(
                    "item",
                    arrow_schema::DataType::Float64,
                    false,
                ));
                Arc::new(
                    FixedSizeListArray::try_new(
                        field,
                        dim as i32,
                        Arc::new(Float64Array::from(data)),
                        None,
                    )
                    .map_err(|e| Error::Internal(format!("vector column: {e}")))?,
                )
            }
        })
    };
    let mut columns: Vec<ArrayRef> = vec![
        Arc::new(Int64Array::from(steps.episode)),
        Arc::new(Int64Array::from(steps.step)),
    ];
    if let Some(v) = steps.state {
        columns.push(values_array(v)?);
    }
    if let Some(v) = steps.action {
        columns.push(values_array(v)?);
    }
    columns.push(Arc::new(Float64Array::from(steps.reward)));
    if let Some(v) = steps.behavior_prob {
        columns.push(Arc::new(Float64Array::from(v)));
    }
    if let Some(v) = steps.eval_prob {
        columns.push(Arc::new(Float64Array::from(v)));
    }
    if let Some(v) = steps.terminal {
        columns.push(Arc::new(BooleanArray::from(v)));
    }
    RecordBatch::try_new(schema, columns)
        .map_err(|e| Error::Internal(format!("cannot assemble a trajectory batch: {e}")))
}

#[cfg(test)]
mod tests {
    use parquet::file::reader::{FileReader, SerializedFileReader};

    use super::*;
    use crate::io::{Steps, Values};

    /// Two episodes of three steps with `state` and `action` as given.
    fn steps(state: Values, action: Values) -> Steps {
        Steps {
            episode: vec![0, 0, 0, 1, 1, 1],
            step: vec![0, 1, 2, 0, 1, 2],
            reward: vec![-1.0, -1.0, 10.0, -1.0, -1.0, 10.0],
            state: Some(state),
            action: Some(action),
            behavior_prob: Some(vec![0.25; 6]),
            eval_prob: Some(vec![0.5; 6]),
            terminal: Some(vec![false, false, true, false, false, true]),
            ..Steps::default()
        }
    }

    /// Writes `steps` and returns, per leaf column, its path and whether any of its pages is
    /// dictionary-encoded, and whether it is delta-encoded.
    fn encodings(steps: Steps) -> Vec<(String, bool, bool)> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log.parquet");
        let schema = std::sync::Arc::new(trajectory_schema(&steps));
        let mut sink = ParquetSink::create(&path, schema, &WriteOptions::default()).unwrap();
        sink.write(&steps_to_batch(steps).unwrap()).unwrap();
        sink.finish().unwrap();
        let reader = SerializedFileReader::new(std::fs::File::open(&path).unwrap()).unwrap();
        let group = reader.metadata().row_group(0);
        group
            .columns()
            .iter()
            .map(|c| {
                let e: Vec<Encoding> = c.encodings().collect();
                (
                    c.column_path().string(),
                    e.contains(&Encoding::RLE_DICTIONARY)
                        || e.contains(&Encoding::PLAIN_DICTIONARY),
                    e.contains(&Encoding::DELTA_BINARY_PACKED),
                )
            })
            .collect()
    }

    #[test]
    fn continuous_floats_are_plain_discrete_columns_keep_the_dictionary() {
        let continuous = encodings(steps(
            Values::Vector {
                dim: 2,
                data: (0..12).map(|i| f64::from(i) * 0.37).collect(),
            },
            Values::Discrete(vec![0, 1, 1, 0, 2, 1]),
        ));
        for &(ref path, dictionary, delta) in &continuous {
            match path.as_str() {
                "episode" | "step" => assert!(delta && !dictionary, "{path}"),
                "action" => assert!(dictionary, "{path}"),
                "terminal" => {}
                _ => assert!(!dictionary && !delta, "{path} in a continuous log"),
            }
        }
        assert!(continuous.iter().any(|(p, ..)| p.starts_with("state.")));
        let discrete = encodings(steps(
            Values::Discrete(vec![0, 1, 2, 0, 4, 5]),
            Values::Discrete(vec![0, 1, 1, 0, 2, 1]),
        ));
        for &(ref path, dictionary, delta) in &discrete {
            match path.as_str() {
                "episode" | "step" => assert!(delta && !dictionary, "{path}"),
                "terminal" => {}
                _ => assert!(dictionary, "{path} in a discrete log"),
            }
        }
    }
}
