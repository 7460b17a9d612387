//! The trace of a run in the format it asked for (`--trace-format`): one
//! type over the CSV and Parquet writers, so a job streams to either.

use std::fs::File;
use std::io::{self, BufWriter};

use super::trace::{TraceCells, TraceFormat, TraceWriter};
use super::trace_parquet::ParquetTraceWriter;

/// A trace being written, `trace.csv` or `trace.parquet`.
pub enum TraceFile {
    /// `trace.csv`.
    Csv(TraceWriter<BufWriter<File>>),
    /// `trace.parquet` (boxed: its writer's state is much larger than CSV's).
    Parquet(Box<ParquetTraceWriter<File>>),
}

impl TraceFile {
    /// The file written.
    pub fn file_name(&self) -> &'static str {
        self.format().file_name()
    }

    /// The format written.
    pub fn format(&self) -> TraceFormat {
        match self {
            TraceFile::Csv(_) => TraceFormat::Csv,
            TraceFile::Parquet(_) => TraceFormat::Parquet,
        }
    }

    /// Creates `path` for `format`, recording `cells` and then
    /// `sample_columns`, held to `limit` bytes.
    pub(crate) fn create(
        path: &std::path::Path,
        format: TraceFormat,
        cells: TraceCells,
        sample_columns: &[String],
        limit: u64,
    ) -> io::Result<Self> {
        Ok(match format {
            TraceFormat::Csv => TraceFile::Csv(
                TraceWriter::create_with_columns(path, cells, sample_columns)?.with_limit(limit),
            ),
            TraceFormat::Parquet => TraceFile::Parquet(Box::new(
                ParquetTraceWriter::create_with_columns(path, cells, sample_columns)?
                    .with_limit(limit),
            )),
        })
    }

    /// Appends one sample of the whole ring and its sample columns'
    /// `values`; see [`TraceWriter::push_with`].
    pub fn push(
        &mut self,
        t: f64,
        positions: &[[f64; 2]],
        thetas: &[f64],
        values: &[f64],
    ) -> io::Result<()> {
        match self {
            TraceFile::Csv(w) => w.push_with(t, positions, thetas, values),
            TraceFile::Parquet(w) => w.push_with(t, positions, thetas, values),
        }
    }

    /// Samples written so far.
    pub fn rows(&self) -> u64 {
        match self {
            TraceFile::Csv(w) => w.rows(),
            TraceFile::Parquet(w) => w.rows(),
        }
    }

    /// The robot time of the first sample left out for the size limit.
    pub fn stopped_at(&self) -> Option<f64> {
        match self {
            TraceFile::Csv(w) => w.stopped_at(),
            TraceFile::Parquet(w) => w.stopped_at(),
        }
    }

    /// Flushes (CSV) or writes the last row group and the footer
    /// (Parquet). Always call this before committing the directory.
    pub fn finish(self) -> io::Result<()> {
        match self {
            TraceFile::Csv(w) => w.finish().map(drop),
            TraceFile::Parquet(w) => w.finish().map(drop),
        }
    }
}
