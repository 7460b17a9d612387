//! The one error type of the output layer. Every variant names the path it
//! was working on, so a message alone tells the user which file failed.

use std::io;
use std::path::{Path, PathBuf};

/// An error while writing or reading an output file.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file system operation failed. `action` says what was being done,
    /// e.g. "create output directory" or "rename".
    #[error("cannot {action} {}", path.display())]
    Io {
        /// What was being done.
        action: &'static str,
        /// The file or directory.
        path: PathBuf,
        /// Why it failed.
        source: io::Error,
    },
    /// JSON could not be encoded or decoded.
    #[error("invalid JSON in {}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// Why serde_json failed.
        source: serde_json::Error,
    },
    /// A file exists but does not have the expected format (e.g. a trace CSV
    /// with a wrong header). `line` is 1-based, 0 when not applicable.
    #[error("{}: {message}", at(path, *line))]
    Format {
        /// The file.
        path: PathBuf,
        /// The line, 1-based (0: none).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The data handed to a writer is inconsistent (e.g. series of different
    /// lengths, nothing to plot), or drawing failed.
    #[error("cannot write {}: {message}", path.display())]
    Data {
        /// The file.
        path: PathBuf,
        /// What is inconsistent.
        message: String,
    },
    /// The parquet crate could not read a file as Parquet.
    #[error("{}: not a readable Parquet file", path.display())]
    Parquet {
        /// The file.
        path: PathBuf,
        /// Why the parquet crate refused it.
        source: parquet::errors::ParquetError,
    },
    /// A `--trace-cells` stride that would keep fewer than 3 cells.
    #[error(
        "{file}: --trace-cells must be a whole number from 1 to {max} for a ring of {ring} \
         cells (the trace keeps every K-th cell, and at least 3), got {stride}"
    )]
    TraceCells {
        /// The trace file.
        file: &'static str,
        /// The stride asked for.
        stride: usize,
        /// Cells in the ring.
        ring: usize,
        /// The largest stride that keeps 3 cells.
        max: usize,
    },
    /// A growing file would pass its size limit; refused before writing.
    #[error(transparent)]
    TooLarge(#[from] super::budget::TooLarge),
}

impl OutputError {
    pub(crate) fn io(action: &'static str, path: &Path, source: io::Error) -> Self {
        OutputError::Io {
            action,
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn data(path: &Path, message: impl Into<String>) -> Self {
        OutputError::Data {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    /// The path the failed operation was working on.
    pub fn path(&self) -> &Path {
        match self {
            OutputError::Io { path, .. }
            | OutputError::Json { path, .. }
            | OutputError::Format { path, .. }
            | OutputError::Data { path, .. }
            | OutputError::Parquet { path, .. } => path,
            OutputError::TraceCells { file, .. } => Path::new(file),
            OutputError::TooLarge(t) => Path::new(t.file),
        }
    }
}

/// `path:line`, or `path` alone for line 0.
fn at(path: &Path, line: usize) -> String {
    if line > 0 {
        format!("{}:{line}", path.display())
    } else {
        path.display().to_string()
    }
}
