//! `trace.csv`: the world pose of every cell over time, streamed.
//!
//! Format: one header line `t,x0,y0,theta0,x1,y1,theta1,...`, then one line
//! per sample. With a cell stride K (`--trace-cells K`) only every K-th
//! cell from cell 0 is written, and the header names them by their ring
//! index: `t,x0,y0,theta0,xK,yK,thetaK,...`. `t` is robot time in seconds; `xi`, `yi` are the world
//! position of cell i in metres (x right, y up); `thetai` is the joint
//! (exterior turning) angle of cell i in radians, counter-clockwise
//! positive. A run in a world that acts on the body appends its columns
//! after the cells (`contacts,normal_force_n,...`, docs/environment.md);
//! other traces have none. Numbers use `.` as the decimal point, no thousands separator;
//! by default each is printed in the shortest form that reads back to the
//! same `f64` (so a trace round-trips exactly). Non-finite values are
//! written as `NaN`, `inf`, `-inf`. Lines end with `\n`.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{self, BufRead, BufReader, BufWriter, Write};
use std::path::Path;

use super::budget::{
    check_rows, parquet_trace_bytes, trace_row_bytes, Remedy, TooLarge, TwoDigits,
    TRACE_VALUE_BYTES,
};
use super::error::OutputError;
use super::float_text;

/// The file format of a run's trace (`--trace-format`).
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantArray,
    strum::EnumMessage,
)]
#[strum(serialize_all = "kebab-case")]
pub enum TraceFormat {
    /// `trace.csv`: a text line per sample, three columns per cell.
    #[default]
    #[strum(message = "trace.csv: a text line per sample, three columns per cell.")]
    Csv,
    /// `trace.parquet`: columnar, a row per sample and cell.
    #[strum(
        message = "trace.parquet: columnar, a row per sample and cell (t, cell, x, y, theta)."
    )]
    Parquet,
}

impl TraceFormat {
    /// The file the trace is written to.
    pub fn file_name(self) -> &'static str {
        match self {
            TraceFormat::Csv => "trace.csv",
            TraceFormat::Parquet => "trace.parquet",
        }
    }
}

/// How a run writes its trace: the format and the cell stride
/// (`--trace-format`, `--trace-cells`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TraceLayout {
    /// CSV or Parquet.
    pub format: TraceFormat,
    /// Every this many cells, from cell 0; 1 for all.
    pub cell_stride: usize,
}

impl Default for TraceLayout {
    /// `trace.csv` of every cell.
    fn default() -> Self {
        TraceLayout {
            format: TraceFormat::Csv,
            cell_stride: 1,
        }
    }
}

impl TraceLayout {
    /// The cells of a ring of `ring` cells this layout records; a stride
    /// that would keep fewer than 3 is refused with its bound.
    pub fn cells(&self, ring: usize) -> Result<TraceCells, OutputError> {
        TraceCells::every(ring, self.cell_stride).ok_or(OutputError::TraceCells {
            file: self.format.file_name(),
            stride: self.cell_stride,
            ring,
            max: TraceCells::max_stride(ring).max(1),
        })
    }
}

/// The cells a trace records: every `stride`-th cell of a ring, from cell 0
/// (`--trace-cells`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TraceCells {
    ring: usize,
    stride: usize,
}

impl TraceCells {
    /// Every cell of a ring of `ring` cells.
    pub fn all(ring: usize) -> Self {
        TraceCells { ring, stride: 1 }
    }

    /// Every `stride`-th cell of a ring of `ring` cells, if the stride
    /// keeps at least 3 cells (a ring): from 1 to [`max_stride`](Self::max_stride).
    pub fn every(ring: usize, stride: usize) -> Option<Self> {
        (1..=Self::max_stride(ring).max(1))
            .contains(&stride)
            .then_some(TraceCells { ring, stride })
    }

    /// The largest stride that keeps 3 cells of `ring`.
    pub fn max_stride(ring: usize) -> usize {
        ring.saturating_sub(1) / 2
    }

    /// Cells in the ring (what [`TraceWriter::push`] takes).
    pub fn ring(&self) -> usize {
        self.ring
    }

    /// The stride, 1 for every cell.
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// Cells recorded.
    pub fn recorded(&self) -> usize {
        self.ring.div_ceil(self.stride)
    }

    /// The ring index of each recorded cell, in order.
    pub fn ids(&self) -> impl Iterator<Item = usize> {
        (0..self.ring).step_by(self.stride)
    }
}

/// Streams samples to CSV with constant memory (one reused line buffer).
pub struct TraceWriter<W: Write = BufWriter<File>> {
    out: W,
    cells: TraceCells,
    sample_columns: usize,
    rows: u64,
    decimals: Option<usize>,
    line: String,
    bytes: u64,
    limit: Option<u64>,
    stopped_at: Option<f64>,
}

impl TraceWriter<BufWriter<File>> {
    /// Creates (truncates) `path` and writes the header.
    pub fn create(path: impl AsRef<Path>, cells: usize) -> io::Result<Self> {
        Self::create_cells(path, TraceCells::all(cells))
    }

    /// As [`create`](Self::create), recording only `cells`.
    pub fn create_cells(path: impl AsRef<Path>, cells: TraceCells) -> io::Result<Self> {
        Self::create_with_columns(path, cells, &[])
    }

    /// As [`create_cells`](Self::create_cells), with `sample_columns`
    /// after the cells.
    pub fn create_with_columns(
        path: impl AsRef<Path>,
        cells: TraceCells,
        sample_columns: &[String],
    ) -> io::Result<Self> {
        let f = File::create(path)?;
        TraceWriter::with_columns(BufWriter::with_capacity(1 << 16, f), cells, sample_columns)
    }
}

impl<W: Write> TraceWriter<W> {
    /// Wraps `out` and writes the header for `cells` cells.
    pub fn new(out: W, cells: usize) -> io::Result<Self> {
        Self::with_cells(out, TraceCells::all(cells))
    }

    /// Wraps `out` and writes the header of the recorded `cells`.
    pub fn with_cells(out: W, cells: TraceCells) -> io::Result<Self> {
        Self::with_columns(out, cells, &[])
    }

    /// Wraps `out` and writes the header of the recorded `cells`, then
    /// `sample_columns`: one number each per sample, after the cells
    /// (see [`push_with`](Self::push_with)).
    pub fn with_columns(
        mut out: W,
        cells: TraceCells,
        sample_columns: &[String],
    ) -> io::Result<Self> {
        let head = header_with(cells, sample_columns);
        out.write_all(head.as_bytes())?;
        Ok(TraceWriter {
            out,
            cells,
            sample_columns: sample_columns.len(),
            rows: 0,
            decimals: None,
            line: String::with_capacity(64 * cells.recorded() + 32),
            bytes: head.len() as u64,
            limit: None,
            stopped_at: None,
        })
    }

    /// Keeps the file at most `bytes` long: the first row that would pass
    /// the limit, and every row after it, is left out (see
    /// [`stopped_at`](Self::stopped_at)).
    pub fn with_limit(mut self, bytes: u64) -> Self {
        self.limit = Some(bytes);
        self
    }

    /// Bytes written so far, header included.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// The robot time of the first row left out for the limit, if any.
    pub fn stopped_at(&self) -> Option<f64> {
        self.stopped_at
    }

    /// Prints every later value with exactly `decimals` digits after the
    /// point (e.g. 6: micrometres and microradians) instead of the exact
    /// shortest form. Makes long traces smaller; values then round-trip
    /// only to that precision.
    pub fn with_decimals(mut self, decimals: usize) -> Self {
        self.decimals = Some(decimals);
        self
    }

    /// Number of cells per sample pushed (the ring's, see [`TraceCells`]).
    pub fn cells(&self) -> usize {
        self.cells.ring()
    }

    /// Number of samples written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Appends one sample: robot time `t` (s), the world position of each
    /// cell (m) and each joint angle (rad). Both slices must have
    /// [`cells`](Self::cells) entries, else `InvalidInput` and nothing is
    /// written. Past the limit (see [`with_limit`](Self::with_limit)) the
    /// row is left out.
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
        check_values(self.sample_columns, values)?;
        self.line.clear();
        let d = self.decimals;
        num(&mut self.line, t, d);
        for i in self.cells.ids() {
            let (p, th) = (positions[i], thetas[i]);
            self.line.push(',');
            num(&mut self.line, p[0], d);
            self.line.push(',');
            num(&mut self.line, p[1], d);
            self.line.push(',');
            num(&mut self.line, th, d);
        }
        for &v in values {
            self.line.push(',');
            num(&mut self.line, v, d);
        }
        self.line.push('\n');
        let len = self.line.len() as u64;
        if self.stopped_at.is_some() || self.limit.is_some_and(|l| self.bytes + len > l) {
            self.stopped_at.get_or_insert(t);
            return Ok(());
        }
        self.out.write_all(self.line.as_bytes())?;
        self.bytes += len;
        self.rows += 1;
        Ok(())
    }

    /// Flushes and returns the inner writer. Always call this: dropping a
    /// `BufWriter` hides write errors.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// `InvalidInput` unless the sample has `ring` positions and angles.
pub(super) fn check_sample(ring: usize, positions: &[[f64; 2]], thetas: &[f64]) -> io::Result<()> {
    if positions.len() == ring && thetas.len() == ring {
        return Ok(());
    }
    Err(io::Error::new(
        io::ErrorKind::InvalidInput,
        format!(
            "trace sample has {} positions and {} angles, expected {ring} of each",
            positions.len(),
            thetas.len(),
        ),
    ))
}

/// `InvalidInput` unless a sample has one value per sample column.
pub(super) fn check_values(columns: usize, values: &[f64]) -> io::Result<()> {
    if values.len() == columns {
        return Ok(());
    }
    Err(io::Error::new(
        io::ErrorKind::InvalidInput,
        format!(
            "trace sample has {} column values, expected {columns}",
            values.len()
        ),
    ))
}

fn num(s: &mut String, v: f64, decimals: Option<usize>) {
    match decimals {
        // Writing to a String cannot fail.
        Some(d) if v.is_finite() => {
            let _ = write!(s, "{v:.d$}");
        }
        // As `{v}` writes it, faster (most of a trace's time).
        _ => float_text::push_f64(s, v),
    }
}

/// The header line (with `\n`) for `cells` cells.
pub fn header(cells: usize) -> String {
    header_of(TraceCells::all(cells))
}

/// The header line (with `\n`) of the recorded `cells`.
pub fn header_of(cells: TraceCells) -> String {
    header_ids(cells.ids())
}

/// The header line (with `\n`) of the recorded `cells`, then `sample_columns`.
pub fn header_with(cells: TraceCells, sample_columns: &[String]) -> String {
    let mut h = header_ids(cells.ids());
    h.pop();
    for c in sample_columns {
        h.push(',');
        h.push_str(c);
    }
    h.push('\n');
    h
}

fn header_ids(ids: impl Iterator<Item = usize>) -> String {
    let mut h = String::from("t");
    for i in ids {
        let _ = write!(h, ",x{i},y{i},theta{i}");
    }
    h.push('\n');
    h
}

/// A cell column's name: `x`, `y` or `theta` then the cell's index.
fn is_cell_column(name: &str) -> bool {
    ["theta", "x", "y"].iter().any(|p| {
        name.strip_prefix(p)
            .is_some_and(|i| !i.is_empty() && i.bytes().all(|b| b.is_ascii_digit()))
    })
}

/// A trace read back into memory, row by row.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// Number of cells recorded.
    pub cells: usize,
    /// The ring index of each recorded cell: `0..cells`, or every K-th
    /// cell (`0, K, 2K, ...`) of a trace written with `--trace-cells K`.
    pub cell_ids: Vec<usize>,
    /// Robot time of each sample, s.
    pub t: Vec<f64>,
    /// `positions[row][cell]` = world `[x, y]` in metres.
    pub positions: Vec<Vec<[f64; 2]>>,
    /// `thetas[row][cell]` = joint angle in radians, CCW positive.
    pub thetas: Vec<Vec<f64>>,
    /// The columns after the cells (a world's contacts and obstacle
    /// poses), empty for a run without a world that acts on the body.
    pub sample_columns: Vec<String>,
    /// `sample_values[row][k]` = the value of `sample_columns[k]`.
    pub sample_values: Vec<Vec<f64>>,
}

impl Trace {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True if there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The path of one cell: its x and y over time (m).
    pub fn cell_path(&self, cell: usize) -> (Vec<f64>, Vec<f64>) {
        self.positions
            .iter()
            .map(|row| (row[cell][0], row[cell][1]))
            .unzip()
    }
}

/// `text` without its UTF-8 byte-order mark, if it has one: the one place
/// every text reader (trace.csv, Vicon CSV) drops it.
pub fn strip_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

/// Reads a `trace.csv` written by [`TraceWriter`]. The cells' header must
/// match exactly, then any sample columns (named, each once); every row
/// must have a number per column.
pub fn read_trace(path: impl AsRef<Path>) -> Result<Trace, OutputError> {
    let path = path.as_ref();
    let f = File::open(path).map_err(|e| OutputError::io("open", path, e))?;
    let fmt = |line: usize, message: String| OutputError::Format {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut lines = BufReader::new(f).lines();
    let head = match lines.next() {
        Some(l) => l.map_err(|e| OutputError::io("read", path, e))?,
        None => return Err(fmt(1, "empty file, expected a trace header".into())),
    };
    let head = strip_bom(&head);
    let cols: Vec<&str> = head.trim_end().split(',').collect();
    // The cells' columns come first, then any sample columns.
    let cell_cols = cols
        .iter()
        .skip(1)
        .take_while(|c| is_cell_column(c))
        .count();
    if cols.is_empty() || cols[0] != "t" || cell_cols % 3 != 0 {
        return Err(fmt(1, format!("not a trace header: {head:.60}")));
    }
    let cells = cell_cols / 3;
    let sample_columns: Vec<String> = cols[1 + cell_cols..]
        .iter()
        .map(|c| c.to_string())
        .collect();
    if let Some(c) = sample_columns
        .iter()
        .enumerate()
        .find(|(k, c)| c.is_empty() || sample_columns[..*k].contains(c))
    {
        return Err(fmt(
            1,
            format!("column {:?} after the cells is empty or repeated", c.1),
        ));
    }
    // The stride is the second cell's index; 1 for a single cell.
    let stride = cols
        .get(4)
        .and_then(|c| c.strip_prefix('x'))
        .and_then(|i| i.parse::<usize>().ok())
        .unwrap_or(1)
        .max(1);
    let cell_ids: Vec<usize> = (0..cells).map(|k| k * stride).collect();
    let cell_head = cols[..1 + cell_cols].join(",");
    if cell_head != header_ids(cell_ids.iter().copied()).trim_end() {
        return Err(fmt(
            1,
            "header columns must be t,x0,y0,theta0,x1,... (or every K-th cell: \
             t,x0,y0,theta0,xK,...) in order"
                .into(),
        ));
    }
    let width = 1 + 3 * cells + sample_columns.len();
    let mut tr = Trace {
        cells,
        cell_ids,
        sample_columns,
        ..Trace::default()
    };
    for (i, line) in lines.enumerate() {
        let lineno = i + 2;
        let line = line.map_err(|e| OutputError::io("read", path, e))?;
        let line = line.trim_end();
        if line.is_empty() {
            continue;
        }
        let mut vals = Vec::with_capacity(width);
        for field in line.split(',') {
            let v: f64 = field
                .trim()
                .parse()
                .map_err(|_| fmt(lineno, format!("not a number: {field:?}")))?;
            vals.push(v);
        }
        if vals.len() != width {
            return Err(fmt(
                lineno,
                format!("{} fields, expected {width}", vals.len()),
            ));
        }
        tr.t.push(vals[0]);
        let mut pos = Vec::with_capacity(cells);
        let mut th = Vec::with_capacity(cells);
        let (cell_vals, sample_vals) = vals[1..].split_at(3 * cells);
        if !tr.sample_columns.is_empty() {
            tr.sample_values.push(sample_vals.to_vec());
        }
        for c in cell_vals.chunks_exact(3) {
            pos.push([c[0], c[1]]);
            th.push(c[2]);
        }
        tr.positions.push(pos);
        tr.thetas.push(th);
    }
    Ok(tr)
}

/// Checks a `trace.csv` of `cells` cells with `rows` rows, one every
/// `every` seconds, against `limit` bytes; the remedy is the
/// `--trace-every` that would fit.
pub(crate) fn check_trace(
    cells: usize,
    every: f64,
    rows: u64,
    limit: u64,
) -> Result<u64, TooLarge> {
    check_trace_file(
        TraceFormat::Csv,
        TraceCells::all(cells),
        &[],
        every,
        rows,
        limit,
    )
}

/// [`check_trace`] for a trace of `format` recording `cells`, then
/// `sample_columns`.
pub(crate) fn check_trace_file(
    format: TraceFormat,
    cells: TraceCells,
    sample_columns: &[String],
    every: f64,
    rows: u64,
    limit: u64,
) -> Result<u64, TooLarge> {
    let values = TRACE_VALUE_BYTES * sample_columns.len() as u64;
    let (header, row) = match format {
        TraceFormat::Csv => (
            header_with(cells, sample_columns).len() as u64,
            trace_row_bytes(cells.recorded()) + values,
        ),
        TraceFormat::Parquet => {
            let (file, sample) = parquet_trace_bytes(cells.recorded());
            (file, sample + values)
        }
    };
    let fit = limit.saturating_sub(header) / row;
    let remedy = if fit == 0 {
        Remedy::RaiseLimit
    } else {
        // Rows scale as 1 / every.
        Remedy::TraceEvery(TwoDigits::ceil(every * rows as f64 / fit as f64))
    };
    check_rows(format.file_name(), header, rows, row, limit, remedy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::budget::limit_bytes;

    #[test]
    fn a_long_trace_is_refused_with_the_interval_that_fits() {
        // 1e5 s at 0.05 s: 2e6 rows of 24 * 109 = 2616 bytes, 5.2 GB.
        let csv = |every, rows, limit| check_trace(36, every, rows, limit);
        let e = csv(0.05, 2_000_000, limit_bytes(1000.0)).unwrap_err();
        assert_eq!(e.row_bytes, 2616);
        let msg = e.to_string();
        assert!(
            msg.starts_with("trace.csv would grow to about 5232 MB (2000000 rows of about 2616 bytes), above the limit of 1000 MB (--max-output-mb); thin it with --trace-every 0.27 or more"),
            "{msg}"
        );
        let Remedy::TraceEvery(every) = e.remedy else {
            panic!("{e:?}")
        };
        let rows = (1e5 / every) as u64;
        assert!(csv(every, rows, limit_bytes(1000.0)).is_ok());
        // The default run fits.
        assert!(csv(0.05, 12_000, limit_bytes(1000.0)).is_ok());
        let tiny = csv(0.05, 12_000, 10).unwrap_err();
        assert_eq!(tiny.remedy, Remedy::RaiseLimit);
    }
}
