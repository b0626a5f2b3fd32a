//! Errors: one enum for the whole library, variants that carry what went wrong and where.
//!
//! A [`Error::Data`] is the user's input being wrong (exit code 1 in the binary); a
//! [`Error::Usage`] is a wrong request, such as an unknown estimator name (exit code 2); an
//! [`Error::Internal`] is a broken invariant inside ripe and always a bug.

use std::fmt;
use std::path::PathBuf;

/// The result type of every fallible ripe function.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Where in the input a problem was found. Every field is optional because not every check
/// knows every coordinate (a schema problem has no row; a metadata problem has no column).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Location {
    /// The file the row came from.
    pub file: Option<PathBuf>,
    /// Zero-based row index within the file.
    pub row: Option<u64>,
    /// The episode id of the row.
    pub episode: Option<i64>,
    /// The canonical column name (with the source name when `--column` renamed it).
    pub column: Option<String>,
}

impl Location {
    /// A location naming only a file.
    pub fn file(path: impl Into<PathBuf>) -> Self {
        Location {
            file: Some(path.into()),
            ..Location::default()
        }
    }

    /// Adds the row.
    pub fn row(mut self, row: u64) -> Self {
        self.row = Some(row);
        self
    }

    /// Adds the episode id.
    pub fn episode(mut self, episode: i64) -> Self {
        self.episode = Some(episode);
        self
    }

    /// Adds the column.
    pub fn column(mut self, column: impl Into<String>) -> Self {
        self.column = Some(column.into());
        self
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut parts = Vec::new();
        if let Some(file) = &self.file {
            parts.push(file.display().to_string());
        }
        if let Some(row) = self.row {
            parts.push(format!("row {row}"));
        }
        if let Some(episode) = self.episode {
            parts.push(format!("episode {episode}"));
        }
        if let Some(column) = &self.column {
            parts.push(format!("column {column}"));
        }
        write!(f, "{}", parts.join(", "))
    }
}

/// Everything that can go wrong in ripe.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The input data is wrong: a bad value, a missing column, a file that is not Parquet.
    #[error("{location}: {message}")]
    Data {
        /// Where the problem is.
        location: Location,
        /// What was expected and what was found.
        message: String,
    },
    /// The request is wrong: an unknown name, an option that cannot apply to this input.
    #[error("{0}")]
    Usage(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A broken invariant inside ripe.
    #[error("internal error (this is a bug in ripe, please report it): {0}")]
    Internal(String),
    /// The user stopped the run ([`crate::progress::interrupt`], e.g. on Ctrl-C).
    #[error("interrupted")]
    Interrupted,
}

impl Error {
    /// A data error at `location`.
    pub fn data(location: Location, message: impl Into<String>) -> Self {
        Error::Data {
            location,
            message: message.into(),
        }
    }

    /// True for [`Error::Interrupted`].
    pub fn is_interrupted(&self) -> bool {
        matches!(self, Error::Interrupted)
    }

    /// A usage error.
    pub fn usage(message: impl Into<String>) -> Self {
        Error::Usage(message.into())
    }

    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// True for errors caused by how ripe was called rather than by the data.
    pub fn is_usage(&self) -> bool {
        matches!(self, Error::Usage(_))
    }

    /// True when the error is a closed output pipe (e.g. `ripe weights -o - | head`).
    pub fn is_broken_pipe(&self) -> bool {
        matches!(self, Error::Io { source, .. } if source.kind() == std::io::ErrorKind::BrokenPipe)
    }
}
