//! A set of trajectory log files: paths and globs expanded, footers read, schemas checked.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::RecordBatch;
use arrow_schema::SchemaRef;
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::{
    ArrowReaderMetadata, ArrowReaderOptions, ParquetRecordBatchReaderBuilder,
};

use super::metadata::LogMetadata;
use super::schema::{ColumnMap, LogSchema, Needs};
use crate::error::{Error, Location, Result};

/// One opened Parquet file of a log.
#[derive(Debug, Clone)]
pub struct LogFile {
    /// Where it is.
    pub path: PathBuf,
    /// Its schema, checked against the format.
    pub schema: LogSchema,
    /// Its `ripe.*` metadata.
    pub metadata: LogMetadata,
    /// Number of rows.
    pub rows: u64,
    /// (first row, rows) of each row group.
    pub row_groups: Vec<(u64, u64)>,
    /// The Arrow schema as stored.
    pub arrow_schema: SchemaRef,
    source: FileSource,
}

/// Where a log file's rows live.
#[derive(Debug, Clone)]
enum FileSource {
    /// A Parquet file on disk.
    Parquet(ArrowReaderMetadata),
    /// Record batches in memory (a polars or pyarrow table); each batch is a row group.
    Memory(Arc<[RecordBatch]>),
}

/// Batches of one row group or file, decoded lazily.
pub(crate) type Batches<'a> = Box<dyn Iterator<Item = Result<RecordBatch>> + Send + 'a>;

impl LogFile {
    /// Batches of row group `g` with only the columns at `projection`, `batch_size` rows each.
    pub(crate) fn row_group_batches(
        &self,
        g: usize,
        projection: &[usize],
        batch_size: usize,
    ) -> Result<Batches<'_>> {
        let batch_size = batch_size.max(1);
        match &self.source {
            FileSource::Parquet(meta) => {
                let handle = File::open(&self.path).map_err(|e| Error::io(&self.path, e))?;
                let mask = ProjectionMask::roots(meta.parquet_schema(), projection.iter().copied());
                let first = self.row_groups[g].0;
                let reader =
                    ParquetRecordBatchReaderBuilder::new_with_metadata(handle, meta.clone())
                        .with_row_groups(vec![g])
                        .with_projection(mask)
                        .with_batch_size(batch_size)
                        .build()
                        .map_err(|e| {
                            Error::data(
                                Location::file(&self.path).row(first),
                                format!("cannot read row group {g}: {e}"),
                            )
                        })?;
                let path = self.path.clone();
                Ok(Box::new(reader.map(move |b| {
                    b.map_err(|e| {
                        Error::data(
                            Location::file(&path).row(first),
                            format!("cannot decode row group {g} (is the file truncated or corrupt?): {e}"),
                        )
                    })
                })))
            }
            FileSource::Memory(batches) => {
                let batch = batches[g].project(projection).map_err(|e| {
                    Error::Internal(format!("cannot project an in-memory batch: {e}"))
                })?;
                Ok(Box::new(slices(batch, batch_size)))
            }
        }
    }

    /// Every batch of the file in order, all columns.
    pub(crate) fn all_batches(&self, batch_size: usize) -> Result<Batches<'_>> {
        let batch_size = batch_size.max(1);
        match &self.source {
            FileSource::Parquet(meta) => {
                let handle = File::open(&self.path).map_err(|e| Error::io(&self.path, e))?;
                let reader =
                    ParquetRecordBatchReaderBuilder::new_with_metadata(handle, meta.clone())
                        .with_batch_size(batch_size)
                        .build()
                        .map_err(|e| {
                            Error::data(Location::file(&self.path), format!("cannot read: {e}"))
                        })?;
                let path = self.path.clone();
                Ok(Box::new(reader.map(move |b| {
                    b.map_err(|e| {
                        Error::data(
                            Location::file(&path),
                            format!("cannot decode (is the file truncated or corrupt?): {e}"),
                        )
                    })
                })))
            }
            FileSource::Memory(batches) => Ok(Box::new(
                batches
                    .iter()
                    .cloned()
                    .flat_map(move |b| slices(b, batch_size)),
            )),
        }
    }
}

/// Zero-copy slices of `batch` of at most `size` rows.
fn slices(batch: RecordBatch, size: usize) -> impl Iterator<Item = Result<RecordBatch>> + Send {
    let n = batch.num_rows();
    (0..n.div_ceil(size)).map(move |k| Ok(batch.slice(k * size, size.min(n - k * size))))
}

/// The files of one log, in the order given (globs and folders expanded in name order).
#[derive(Debug, Clone)]
pub struct LogSet {
    /// The files.
    pub files: Vec<LogFile>,
    /// The column renaming in force.
    pub map: ColumnMap,
    /// The metadata every file agrees on.
    pub metadata: LogMetadata,
}

impl LogSet {
    /// A log held in memory as record batches (e.g. a polars or pyarrow table), named `name`
    /// in messages. Each batch acts as a row group; `metadata` plays the role of the Parquet
    /// key-value metadata.
    ///
    /// # Errors
    /// As [`LogSet::open`] for the schema, metadata and emptiness checks.
    pub fn from_batches(
        name: &str,
        batches: Vec<RecordBatch>,
        metadata: &[(String, String)],
        map: ColumnMap,
        needs: Needs,
    ) -> Result<LogSet> {
        let path = PathBuf::from(name);
        let Some(first) = batches.first() else {
            return Err(Error::data(
                Location::file(&path),
                "the input holds no rows: expected at least one step",
            ));
        };
        let arrow_schema = first.schema();
        if let Some(b) = batches
            .iter()
            .find(|b| b.schema().fields() != arrow_schema.fields())
        {
            return Err(Error::data(
                Location::file(&path),
                format!(
                    "batches have different schemas: {} and {}",
                    arrow_schema,
                    b.schema()
                ),
            ));
        }
        let pairs: Vec<(String, Option<String>)> = metadata
            .iter()
            .map(|(k, v)| (k.clone(), Some(v.clone())))
            .collect();
        let file_metadata = LogMetadata::from_pairs(&pairs, &path)?;
        let schema = LogSchema::resolve(&arrow_schema, &map, needs, &path)?;
        let mut row_groups = Vec::new();
        let mut rows = 0u64;
        for b in &batches {
            row_groups.push((rows, b.num_rows() as u64));
            rows += b.num_rows() as u64;
        }
        if rows == 0 {
            return Err(Error::data(
                Location::file(&path),
                "the input holds no rows: expected at least one step",
            ));
        }
        let file = LogFile {
            path,
            schema,
            metadata: file_metadata.clone(),
            rows,
            row_groups,
            arrow_schema,
            source: FileSource::Memory(batches.into()),
        };
        Ok(LogSet {
            files: vec![file],
            map,
            metadata: file_metadata,
        })
    }

    /// Opens `inputs`: files, folders (every `*.parquet` inside) or glob patterns.
    ///
    /// # Errors
    /// A usage error when a pattern matches nothing; an I/O error for a file that cannot be
    /// opened; a data error for a file that is not Parquet or is truncated, a schema that lacks
    /// what `needs` asks for, files whose state or action kinds differ, conflicting metadata,
    /// or an input with no rows at all.
    pub fn open<P: AsRef<Path>>(inputs: &[P], map: ColumnMap, needs: Needs) -> Result<LogSet> {
        let paths = expand(inputs)?;
        let mut files = Vec::with_capacity(paths.len());
        for path in paths {
            files.push(open_file(&path, &map, needs)?);
        }
        if let Some(first) = files.first() {
            for f in &files[1..] {
                if f.schema.state_kind != first.schema.state_kind
                    || f.schema.action_kind != first.schema.action_kind
                {
                    return Err(Error::data(
                        Location::file(&f.path),
                        format!(
                            "state/action types ({:?}/{:?}) differ from {} ({:?}/{:?}); every file of a log must share them",
                            f.schema.state_kind,
                            f.schema.action_kind,
                            first.path.display(),
                            first.schema.state_kind,
                            first.schema.action_kind
                        ),
                    ));
                }
            }
        }
        let pairs: Vec<(&Path, &LogMetadata)> = files
            .iter()
            .map(|f| (f.path.as_path(), &f.metadata))
            .collect();
        let metadata = LogMetadata::combine(&pairs)?;
        let total: u64 = files.iter().map(|f| f.rows).sum();
        if total == 0 {
            let location = files
                .first()
                .map(|f| Location::file(&f.path))
                .unwrap_or_default();
            return Err(Error::data(
                location,
                "the input holds no rows: expected at least one step",
            ));
        }
        Ok(LogSet {
            files,
            map,
            metadata,
        })
    }

    /// Total rows over all files.
    pub fn rows(&self) -> u64 {
        self.files.iter().map(|f| f.rows).sum()
    }

    /// The first file's schema (every file has the same kinds).
    pub fn schema(&self) -> &LogSchema {
        &self.files[0].schema
    }

    /// True when every file has `column`.
    pub fn all_have(&self, column: super::schema::Column) -> bool {
        self.files.iter().all(|f| f.schema.has(column))
    }
}

fn expand<P: AsRef<Path>>(inputs: &[P]) -> Result<Vec<PathBuf>> {
    if inputs.is_empty() {
        return Err(Error::usage("no input files given"));
    }
    let mut out = Vec::new();
    for input in inputs {
        let input = input.as_ref();
        let text = input.to_string_lossy();
        if text.contains(['*', '?', '[']) {
            let mut matched: Vec<PathBuf> = glob::glob(&text)
                .map_err(|e| Error::usage(format!("bad glob pattern {text:?}: {e}")))?
                .filter_map(std::result::Result::ok)
                .filter(|p| p.is_file())
                .collect();
            if matched.is_empty() {
                return Err(Error::usage(format!("no files match {text:?}")));
            }
            matched.sort();
            out.extend(matched);
        } else if input.is_dir() {
            let mut matched: Vec<PathBuf> = std::fs::read_dir(input)
                .map_err(|e| Error::io(input, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
                .collect();
            if matched.is_empty() {
                return Err(Error::usage(format!(
                    "folder {} holds no .parquet files",
                    input.display()
                )));
            }
            matched.sort();
            out.extend(matched);
        } else {
            out.push(input.to_path_buf());
        }
    }
    Ok(out)
}

fn open_file(path: &Path, map: &ColumnMap, needs: Needs) -> Result<LogFile> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let reader_metadata =
        ArrowReaderMetadata::load(&file, ArrowReaderOptions::new()).map_err(|e| {
            Error::data(
                Location::file(path),
                format!("not a readable Parquet file (is it truncated or another format?): {e}"),
            )
        })?;
    let parquet_meta = reader_metadata.metadata();
    let pairs: Vec<(String, Option<String>)> = parquet_meta
        .file_metadata()
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .map(|k| (k.key.clone(), k.value.clone()))
                .collect()
        })
        .unwrap_or_default();
    let metadata = LogMetadata::from_pairs(&pairs, path)?;
    let schema = LogSchema::resolve(reader_metadata.schema(), map, needs, path)?;
    let mut row_groups = Vec::new();
    let mut first = 0u64;
    for rg in parquet_meta.row_groups() {
        let n = u64::try_from(rg.num_rows()).unwrap_or(0);
        row_groups.push((first, n));
        first += n;
    }
    Ok(LogFile {
        path: path.to_path_buf(),
        schema,
        metadata,
        rows: first,
        row_groups,
        arrow_schema: reader_metadata.schema().clone(),
        source: FileSource::Parquet(reader_metadata),
    })
}
