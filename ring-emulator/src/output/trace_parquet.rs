//! `trace.parquet`: the numbers of `trace.csv` in an Apache Parquet file,
//! for rings too large for text (`--trace-format parquet`).
//!
//! Layout: long (tidy), one row per sample and recorded cell, so that the
//! schema stays five columns whatever the ring size (a wide table of
//! 300,000 columns would make every reader slow):
//!
//! | column  | type   | unit | what                                   |
//! |---------|--------|------|----------------------------------------|
//! | `t`     | double | s    | robot time of the sample               |
//! | `cell`  | uint32 |      | ring index of the cell (0, K, 2K, ...) |
//! | `x`     | double | m    | world position, x right                |
//! | `y`     | double | m    | world position, y up                   |
//! | `theta` | double | rad  | joint angle, counter-clockwise positive|
//!
//! A run in a world that acts on the body adds its sample columns after these
//! (`contacts`, `normal_force_n`, ..., docs/environment.md), doubles set on
//! each sample's cell-0 row and null on the others.
//!
//! Rows come sample by sample, cells in increasing order; the values are
//! the `f64`s `trace.csv` prints, bit for bit. Row groups hold whole
//! samples, about [`ROW_GROUP_ROWS`] rows each, compressed with Snappy;
//! the writer keeps one row group in memory at most. The file's key-value
//! metadata holds `loopy.ring_cells` and `loopy.cell_stride`. In pandas,
//! `pd.read_parquet(p).pivot(index="t", columns="cell")` gives the wide
//! table of `trace.csv`.

use std::fs::File;
use std::io::{self, Write};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::Arc;

use arrow_array::{Array, Float64Array, RecordBatch, UInt32Array};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::errors::ParquetError;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

use super::budget::{PARQUET_CELL_ROW_BYTES, PARQUET_FILE_BYTES, PARQUET_ROW_GROUP_BYTES};
use super::error::OutputError;
use super::trace::{check_sample, check_values, Trace, TraceCells};

/// The first and last four bytes of every Parquet file.
pub const PARQUET_MAGIC: &[u8; 4] = b"PAR1";

/// Rows per row group, rounded down to whole samples (at least one).
pub const ROW_GROUP_ROWS: usize = 1 << 20;

/// Most rows (samples times cells) a trace read back may have: 100,000
/// cells for 1000 samples, 2.4 GB in memory.
pub const MAX_TRACE_ROWS: u64 = 100_000_000;

/// Rows decoded at a time when reading.
const READ_BATCH_ROWS: usize = 1 << 16;

/// The column names, in order.
const COLUMNS: [&str; 5] = ["t", "cell", "x", "y", "theta"];

/// Samples per row group for `recorded` cells.
pub(crate) fn samples_per_group(recorded: usize) -> usize {
    (ROW_GROUP_ROWS / recorded.max(1)).max(1)
}

fn schema(sample_columns: &[String]) -> SchemaRef {
    let f = |name: &str, ty: DataType| Field::new(name, ty, false);
    let mut fields = vec![
        f(COLUMNS[0], DataType::Float64),
        f(COLUMNS[1], DataType::UInt32),
        f(COLUMNS[2], DataType::Float64),
        f(COLUMNS[3], DataType::Float64),
        f(COLUMNS[4], DataType::Float64),
    ];
    fields.extend(
        sample_columns
            .iter()
            .map(|c| Field::new(c, DataType::Float64, true)),
    );
    Arc::new(Schema::new(fields))
}

/// One row group being filled.
#[derive(Default)]
struct Columns {
    t: Vec<f64>,
    cell: Vec<u32>,
    x: Vec<f64>,
    y: Vec<f64>,
    theta: Vec<f64>,
    /// One column per sample column, a value on each sample's first row.
    samples: Vec<Vec<Option<f64>>>,
}

impl Columns {
    fn with_capacity(rows: usize, sample_columns: usize) -> Self {
        Columns {
            t: Vec::with_capacity(rows),
            cell: Vec::with_capacity(rows),
            x: Vec::with_capacity(rows),
            y: Vec::with_capacity(rows),
            theta: Vec::with_capacity(rows),
            samples: (0..sample_columns)
                .map(|_| Vec::with_capacity(rows))
                .collect(),
        }
    }
}

/// Streams samples to a Parquet file, a row group at a time.
pub struct ParquetTraceWriter<W: Write + Send = File> {
    writer: ArrowWriter<W>,
    schema: SchemaRef,
    cells: TraceCells,
    ids: Vec<u32>,
    group: Columns,
    /// Samples in `group`.
    buffered: usize,
    per_group: usize,
    rows: u64,
    groups: u64,
    limit: Option<u64>,
    stopped_at: Option<f64>,
}

impl ParquetTraceWriter<File> {
    /// Creates (truncates) `path` for a trace of `cells`.
    pub fn create(path: impl AsRef<Path>, cells: TraceCells) -> io::Result<Self> {
        Self::create_with_columns(path, cells, &[])
    }

    /// As [`create`](Self::create), with `sample_columns` after the cells.
    pub fn create_with_columns(
        path: impl AsRef<Path>,
        cells: TraceCells,
        sample_columns: &[String],
    ) -> io::Result<Self> {
        ParquetTraceWriter::with_columns(File::create(path)?, cells, sample_columns)
    }
}

impl<W: Write + Send> ParquetTraceWriter<W> {
    /// Wraps `out` for a trace of `cells`; nothing is written before the
    /// first row group but the magic.
    pub fn new(out: W, cells: TraceCells) -> io::Result<Self> {
        Self::with_columns(out, cells, &[])
    }

    /// As [`new`](Self::new), with `sample_columns` after the cells: one
    /// double each per sample (see [`push_with`](Self::push_with)).
    pub fn with_columns(out: W, cells: TraceCells, sample_columns: &[String]) -> io::Result<Self> {
        let ids = cells
            .ids()
            .map(|i| u32::try_from(i).map_err(|_| io::Error::other("cell index above 2^32")))
            .collect::<io::Result<Vec<u32>>>()?;
        let per_group = samples_per_group(ids.len());
        let meta = |key: &str, value: usize| KeyValue::new(key.into(), value.to_string());
        let props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_max_row_group_row_count(Some(per_group * ids.len()))
            .set_key_value_metadata(Some(vec![
                meta("loopy.ring_cells", cells.ring()),
                meta("loopy.cell_stride", cells.stride()),
            ]))
            .build();
        let schema = schema(sample_columns);
        let writer = ArrowWriter::try_new(out, schema.clone(), Some(props)).map_err(io_error)?;
        Ok(ParquetTraceWriter {
            writer,
            schema,
            cells,
            group: Columns::with_capacity(per_group * ids.len(), sample_columns.len()),
            ids,
            buffered: 0,
            per_group,
            rows: 0,
            groups: 0,
            limit: None,
            stopped_at: None,
        })
    }

    /// Keeps the file at most `bytes` long, counting the row group in
    /// memory at [`PARQUET_CELL_ROW_BYTES`] a row and the footer still to
    /// come: the first sample that would pass the limit, and every sample
    /// after it, is left out (see [`stopped_at`](Self::stopped_at)).
    pub fn with_limit(mut self, bytes: u64) -> Self {
        self.limit = Some(bytes);
        self
    }

    /// The robot time of the first sample left out for the limit, if any.
    pub fn stopped_at(&self) -> Option<f64> {
        self.stopped_at
    }

    /// Number of samples taken so far (written or in the open row group).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// The file's size if it ended after one more sample, estimated from
    /// the bytes written so far.
    fn projected_bytes(&self) -> u64 {
        let rows = ((self.buffered + 1) * self.ids.len()) as u64;
        let groups = self.groups + 1;
        self.writer.bytes_written() as u64
            + rows * PARQUET_CELL_ROW_BYTES
            + PARQUET_FILE_BYTES
            + groups * PARQUET_ROW_GROUP_BYTES
    }

    /// Appends one sample, as [`TraceWriter::push`](super::TraceWriter::push):
    /// both slices have the ring's cells, of which the recorded ones are kept.
    pub fn push(&mut self, t: f64, positions: &[[f64; 2]], thetas: &[f64]) -> io::Result<()> {
        self.push_with(t, positions, thetas, &[])
    }

    /// [`push`](Self::push) with the sample's `values`, one per sample
    /// column, else `InvalidInput` and nothing is written.
    pub fn push_with(
        &mut self,
        t: f64,
        positions: &[[f64; 2]],
        thetas: &[f64],
        values: &[f64],
    ) -> io::Result<()> {
        check_sample(self.cells.ring(), positions, thetas)?;
        check_values(self.group.samples.len(), values)?;
        if self.stopped_at.is_some() || self.limit.is_some_and(|l| self.projected_bytes() > l) {
            self.stopped_at.get_or_insert(t);
            return Ok(());
        }
        for (&id, i) in self.ids.iter().zip(self.cells.ids()) {
            self.group.t.push(t);
            self.group.cell.push(id);
            self.group.x.push(positions[i][0]);
            self.group.y.push(positions[i][1]);
            self.group.theta.push(thetas[i]);
            let first = id == self.ids[0];
            for (col, &v) in self.group.samples.iter_mut().zip(values) {
                col.push(first.then_some(v));
            }
        }
        self.buffered += 1;
        self.rows += 1;
        if self.buffered == self.per_group {
            self.write_group()?;
        }
        Ok(())
    }

    /// Encodes and writes the open row group.
    fn write_group(&mut self) -> io::Result<()> {
        if self.buffered == 0 {
            return Ok(());
        }
        let rows = self.buffered * self.ids.len();
        let open = Columns::with_capacity(rows, self.group.samples.len());
        let g = std::mem::replace(&mut self.group, open);
        let mut columns: Vec<Arc<dyn Array>> = vec![
            Arc::new(Float64Array::from(g.t)),
            Arc::new(UInt32Array::from(g.cell)),
            Arc::new(Float64Array::from(g.x)),
            Arc::new(Float64Array::from(g.y)),
            Arc::new(Float64Array::from(g.theta)),
        ];
        columns.extend(
            g.samples
                .into_iter()
                .map(|c| Arc::new(Float64Array::from(c)) as Arc<dyn Array>),
        );
        let batch = RecordBatch::try_new(self.schema.clone(), columns).map_err(io::Error::other)?;
        self.writer.write(&batch).map_err(io_error)?;
        self.writer.flush().map_err(io_error)?;
        self.buffered = 0;
        self.groups += 1;
        Ok(())
    }

    /// Writes the last row group and the footer, and returns the inner
    /// writer. Always call this: without its footer the file is unreadable.
    pub fn finish(mut self) -> io::Result<W> {
        self.write_group()?;
        let mut out = self.writer.into_inner().map_err(io_error)?;
        out.flush()?;
        Ok(out)
    }
}

fn io_error(e: ParquetError) -> io::Error {
    match e {
        ParquetError::External(inner) => match inner.downcast::<io::Error>() {
            Ok(io) => *io,
            Err(other) => io::Error::other(other),
        },
        other => io::Error::other(other),
    }
}

/// Reads a `trace.parquet` written by [`ParquetTraceWriter`] (or any file
/// of its five columns, e.g. rewritten by pandas). At most
/// [`MAX_TRACE_ROWS`] rows; every sample must list the same cells, from
/// cell 0 at an even stride, under one time.
///
/// The parquet crate may panic on a corrupt file rather than return an
/// error; such a panic is caught here and reported as a corrupt file.
pub fn read_parquet_trace(path: impl AsRef<Path>) -> Result<Trace, OutputError> {
    let path = path.as_ref();
    let f = File::open(path).map_err(|e| OutputError::io("open", path, e))?;
    let fmt = |message: String| OutputError::Format {
        path: path.to_path_buf(),
        line: 0,
        message,
    };
    match catch_unwind(AssertUnwindSafe(|| decode(f))) {
        Ok(Ok(trace)) => Ok(trace),
        Ok(Err(Decode::Parquet(source))) => Err(OutputError::Parquet {
            path: path.to_path_buf(),
            source,
        }),
        Ok(Err(Decode::Layout(message))) => Err(fmt(message)),
        Err(_) => Err(fmt(
            "corrupt Parquet data: the decoder failed on it (a panic, caught)".into(),
        )),
    }
}

/// Why [`decode`] failed.
enum Decode {
    /// The parquet crate refused the file.
    Parquet(ParquetError),
    /// A readable file that is no loopy trace.
    Layout(String),
}

impl From<ParquetError> for Decode {
    fn from(e: ParquetError) -> Self {
        Decode::Parquet(e)
    }
}

fn decode(f: File) -> Result<Trace, Decode> {
    let builder = ParquetRecordBatchReaderBuilder::try_new(f)?;
    let declared = builder.metadata().file_metadata().num_rows();
    let declared = u64::try_from(declared)
        .map_err(|_| Decode::Layout(format!("the footer declares {declared} rows")))?;
    if declared > MAX_TRACE_ROWS {
        return Err(Decode::Layout(format!(
            "{declared} rows (samples times cells), above the {MAX_TRACE_ROWS} a trace may have \
             (thin it with --trace-every or --trace-cells)"
        )));
    }
    let sample_columns = check_schema(builder.schema())?;
    let reader = builder.with_batch_size(READ_BATCH_ROWS).build()?;
    let mut acc = Samples::default();
    acc.trace.sample_columns = sample_columns;
    for batch in reader {
        acc.add(&batch.map_err(|e| Decode::Parquet(e.into()))?)?;
        if acc.row > declared {
            return Err(Decode::Layout(format!(
                "more rows than the {declared} its footer declares"
            )));
        }
    }
    acc.finish()
}

/// The five columns of the names and types [`ParquetTraceWriter`] writes,
/// then any sample columns (doubles, each name once): their names.
fn check_schema(schema: &Schema) -> Result<Vec<String>, Decode> {
    let want = schema_types();
    let got: Vec<(String, DataType)> = schema
        .fields()
        .iter()
        .map(|f| (f.name().clone(), f.data_type().clone()))
        .collect();
    if got.len() < want.len() || got.iter().zip(&want).any(|(g, w)| g.0 != w.0 || g.1 != w.1) {
        let show = |c: &[(String, DataType)]| {
            c.iter()
                .map(|(n, t)| format!("{n}: {t}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let want: Vec<(String, DataType)> = want
            .iter()
            .map(|(n, t)| (n.to_string(), t.clone()))
            .collect();
        return Err(Decode::Layout(format!(
            "not a loopy trace: columns {}, expected {}",
            show(&got),
            show(&want)
        )));
    }
    let extra = &got[want.len()..];
    for (k, (name, ty)) in extra.iter().enumerate() {
        if *ty != DataType::Float64 || COLUMNS.contains(&name.as_str()) {
            return Err(Decode::Layout(format!(
                "sample column {name}: {ty}, expected a double of a name of its own"
            )));
        }
        if extra[..k].iter().any(|(n, _)| n == name) {
            return Err(Decode::Layout(format!("sample column {name} is repeated")));
        }
    }
    Ok(extra.iter().map(|(n, _)| n.clone()).collect())
}

fn schema_types() -> Vec<(&'static str, DataType)> {
    schema(&[])
        .fields()
        .iter()
        .zip(COLUMNS)
        .map(|(f, n)| (n, f.data_type().clone()))
        .collect()
}

/// Rows gathered into samples.
#[derive(Default)]
struct Samples {
    trace: Trace,
    /// Rows seen, for the messages (1-based once a row is seen).
    row: u64,
    /// Cells of the open sample.
    open: usize,
    /// The first sample's cells are still being listed.
    first: bool,
}

impl Samples {
    fn add(&mut self, batch: &RecordBatch) -> Result<(), Decode> {
        let col = |i: usize| batch.column(i);
        let f64s = |i: usize| {
            col(i)
                .as_any()
                .downcast_ref::<Float64Array>()
                .ok_or_else(|| Decode::Layout(format!("column {} is not double", COLUMNS[i])))
        };
        let (t, x, y, theta) = (f64s(0)?, f64s(2)?, f64s(3)?, f64s(4)?);
        let cell = col(1)
            .as_any()
            .downcast_ref::<UInt32Array>()
            .ok_or_else(|| Decode::Layout("column cell is not uint32".into()))?;
        for (i, c) in batch.columns().iter().enumerate().take(COLUMNS.len()) {
            if c.null_count() > 0 {
                return Err(Decode::Layout(format!(
                    "column {} has {} missing values",
                    COLUMNS[i],
                    c.null_count()
                )));
            }
        }
        let samples = (COLUMNS.len()..batch.num_columns())
            .map(|i| {
                col(i)
                    .as_any()
                    .downcast_ref::<Float64Array>()
                    .ok_or_else(|| {
                        Decode::Layout(format!(
                            "column {} is not double",
                            batch.schema().field(i).name()
                        ))
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        for r in 0..batch.num_rows() {
            self.row += 1;
            let c = cell.value(r) as usize;
            self.push(t.value(r), c, [x.value(r), y.value(r)], theta.value(r))?;
            if c == 0 && !samples.is_empty() {
                let mut values = Vec::with_capacity(samples.len());
                for (k, s) in samples.iter().enumerate() {
                    if s.is_null(r) {
                        let name = &self.trace.sample_columns[k];
                        return Err(self.bad(format!("{name} is missing at cell 0")));
                    }
                    values.push(s.value(r));
                }
                self.trace.sample_values.push(values);
            }
        }
        Ok(())
    }

    fn bad(&self, message: String) -> Decode {
        Decode::Layout(format!("row {}: {message}", self.row))
    }

    fn push(&mut self, t: f64, cell: usize, p: [f64; 2], theta: f64) -> Result<(), Decode> {
        let tr = &mut self.trace;
        if tr.t.is_empty() {
            self.first = true;
        } else if self.first && cell == 0 {
            // The first sample is complete: its cells are every sample's.
            self.first = false;
            check_stride(&tr.cell_ids).map_err(|m| self.bad(m))?;
            self.open = 0;
        } else if !self.first && self.open == tr.cells {
            self.open = 0;
        }
        let tr = &mut self.trace;
        if self.open == 0 {
            if cell != 0 {
                return Err(self.bad(format!("a sample starts at cell {cell}, expected 0")));
            }
            tr.t.push(t);
            tr.positions.push(Vec::with_capacity(tr.cells));
            tr.thetas.push(Vec::with_capacity(tr.cells));
        } else {
            let t0 = tr.t[tr.t.len() - 1];
            if t.to_bits() != t0.to_bits() {
                return Err(self.bad(format!("t = {t} within the sample of t = {t0}")));
            }
            if !self.first && tr.cell_ids[self.open] != cell {
                let want = tr.cell_ids[self.open];
                return Err(self.bad(format!("cell {cell}, expected {want}")));
            }
        }
        if self.first {
            tr.cell_ids.push(cell);
            tr.cells += 1;
        }
        let last = tr.t.len() - 1;
        tr.positions[last].push(p);
        tr.thetas[last].push(theta);
        self.open += 1;
        Ok(())
    }

    fn finish(mut self) -> Result<Trace, Decode> {
        if self.first {
            check_stride(&self.trace.cell_ids).map_err(|m| self.bad(m))?;
        } else if self.open != self.trace.cells {
            return Err(self.bad(format!(
                "the last sample has {} of its {} cells",
                self.open, self.trace.cells
            )));
        }
        self.trace.cells = self.trace.cell_ids.len();
        Ok(self.trace)
    }
}

/// The cells of a sample: 0, K, 2K, ... for some K >= 1.
fn check_stride(ids: &[usize]) -> Result<(), String> {
    let stride = ids.get(1).copied().unwrap_or(1);
    let even = stride >= 1 && ids.iter().enumerate().all(|(k, &c)| c == k * stride);
    if even {
        Ok(())
    } else {
        Err(format!(
            "the cells of a sample must be 0, K, 2K, ... in order, got {}",
            show_ids(ids)
        ))
    }
}

fn show_ids(ids: &[usize]) -> String {
    let mut s: Vec<String> = ids.iter().take(8).map(usize::to_string).collect();
    if ids.len() > 8 {
        s.push("...".into());
    }
    s.join(", ")
}

#[cfg(test)]
#[path = "trace_parquet_tests.rs"]
mod tests;
