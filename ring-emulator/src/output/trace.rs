//! `trace.csv`: the world pose of every cell over time, streamed.
//!
//! Format: one header line `t,x0,y0,theta0,x1,y1,theta1,...`, then one line
//! per sample. `t` is robot time in seconds; `xi`, `yi` are the world
//! position of cell i in metres (x right, y up); `thetai` is the joint
//! (exterior turning) angle of cell i in radians, counter-clockwise
//! positive. Numbers use `.` as the decimal point, no thousands separator;
//! by default each is printed in the shortest form that reads back to the
//! same `f64` (so a trace round-trips exactly). Non-finite values are
//! written as `NaN`, `inf`, `-inf`. Lines end with `\n`.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{self, BufRead, BufReader, BufWriter, Write};
use std::path::Path;

use super::budget::{check_rows, trace_row_bytes, Remedy, TooLarge, TwoDigits};
use super::error::OutputError;

/// Streams samples to CSV with constant memory (one reused line buffer).
pub struct TraceWriter<W: Write = BufWriter<File>> {
    out: W,
    cells: usize,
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
        let f = File::create(path)?;
        TraceWriter::new(BufWriter::with_capacity(1 << 16, f), cells)
    }
}

impl<W: Write> TraceWriter<W> {
    /// Wraps `out` and writes the header for `cells` cells.
    pub fn new(mut out: W, cells: usize) -> io::Result<Self> {
        let head = header(cells);
        out.write_all(head.as_bytes())?;
        Ok(TraceWriter {
            out,
            cells,
            rows: 0,
            decimals: None,
            line: String::with_capacity(64 * cells + 32),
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

    /// Number of cells per row.
    pub fn cells(&self) -> usize {
        self.cells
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
        if positions.len() != self.cells || thetas.len() != self.cells {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "trace sample has {} positions and {} angles, expected {} of each",
                    positions.len(),
                    thetas.len(),
                    self.cells
                ),
            ));
        }
        self.line.clear();
        let d = self.decimals;
        num(&mut self.line, t, d);
        for (p, th) in positions.iter().zip(thetas) {
            self.line.push(',');
            num(&mut self.line, p[0], d);
            self.line.push(',');
            num(&mut self.line, p[1], d);
            self.line.push(',');
            num(&mut self.line, *th, d);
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

fn num(s: &mut String, v: f64, decimals: Option<usize>) {
    // Writing to a String cannot fail.
    let _ = match decimals {
        Some(d) if v.is_finite() => write!(s, "{v:.d$}"),
        _ => write!(s, "{v}"),
    };
}

/// The header line (with `\n`) for `cells` cells.
pub fn header(cells: usize) -> String {
    let mut h = String::from("t");
    for i in 0..cells {
        let _ = write!(h, ",x{i},y{i},theta{i}");
    }
    h.push('\n');
    h
}

/// A trace read back into memory, row by row.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// Number of cells.
    pub cells: usize,
    /// Robot time of each sample, s.
    pub t: Vec<f64>,
    /// `positions[row][cell]` = world `[x, y]` in metres.
    pub positions: Vec<Vec<[f64; 2]>>,
    /// `thetas[row][cell]` = joint angle in radians, CCW positive.
    pub thetas: Vec<Vec<f64>>,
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

/// Reads a `trace.csv` written by [`TraceWriter`]. The header must match
/// exactly; every row must have `1 + 3 * cells` numbers.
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
    if cols.is_empty() || cols[0] != "t" || cols.len() % 3 != 1 {
        return Err(fmt(1, format!("not a trace header: {head:.60}")));
    }
    let cells = (cols.len() - 1) / 3;
    if head.trim_end() != header(cells).trim_end() {
        return Err(fmt(
            1,
            "header columns must be t,x0,y0,theta0,x1,... in order".into(),
        ));
    }
    let mut tr = Trace {
        cells,
        ..Trace::default()
    };
    for (i, line) in lines.enumerate() {
        let lineno = i + 2;
        let line = line.map_err(|e| OutputError::io("read", path, e))?;
        let line = line.trim_end();
        if line.is_empty() {
            continue;
        }
        let mut vals = Vec::with_capacity(1 + 3 * cells);
        for field in line.split(',') {
            let v: f64 = field
                .trim()
                .parse()
                .map_err(|_| fmt(lineno, format!("not a number: {field:?}")))?;
            vals.push(v);
        }
        if vals.len() != 1 + 3 * cells {
            return Err(fmt(
                lineno,
                format!("{} fields, expected {}", vals.len(), 1 + 3 * cells),
            ));
        }
        tr.t.push(vals[0]);
        let mut pos = Vec::with_capacity(cells);
        let mut th = Vec::with_capacity(cells);
        for c in vals[1..].chunks_exact(3) {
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
    let header = header(cells).len() as u64;
    let row = trace_row_bytes(cells);
    let fit = limit.saturating_sub(header) / row;
    let remedy = if fit == 0 {
        Remedy::RaiseLimit
    } else {
        // Rows scale as 1 / every.
        Remedy::TraceEvery(TwoDigits::ceil(every * rows as f64 / fit as f64))
    };
    check_rows("trace.csv", header, rows, row, limit, remedy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::budget::limit_bytes;

    #[test]
    fn a_long_trace_is_refused_with_the_interval_that_fits() {
        // 1e5 s at 0.05 s: 2e6 rows of 24 * 109 = 2616 bytes, 5.2 GB.
        let e = check_trace(36, 0.05, 2_000_000, limit_bytes(1000.0)).unwrap_err();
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
        assert!(check_trace(36, every, rows, limit_bytes(1000.0)).is_ok());
        // The default run fits.
        assert!(check_trace(36, 0.05, 12_000, limit_bytes(1000.0)).is_ok());
        let tiny = check_trace(36, 0.05, 12_000, 10).unwrap_err();
        assert_eq!(tiny.remedy, Remedy::RaiseLimit);
    }
}
