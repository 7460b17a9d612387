//! How large a growing output may get: the estimate made before a run
//! starts, held to a limit (`--max-output-mb`), so that a long run refuses
//! up front instead of filling the disk.
//!
//! The estimates are rows times an estimated row size. A `trace.csv` value
//! takes about 20 bytes with its separator (shortest round-trip form of
//! metres and radians), estimated at [`TRACE_VALUE_BYTES`] = 24; a
//! `timeseries.csv` row takes about 90 bytes, estimated at
//! [`TIMESERIES_ROW_BYTES`] = 128; `summary.json` grows by an entry per
//! fault of a schedule, 190 to 330 bytes, estimated at its upper bound
//! [`FAULT_ENTRY_BYTES`] = 384 (the rest of it is a few kB whatever the
//! run). A `trace.parquet` row (one sample of one cell: t, cell, x, y,
//! theta) takes 36 bytes plain, about 28 once `t` and `cell` are
//! dictionary-encoded, and Snappy adds at most a sixth to what it cannot
//! compress (runs write about 25): estimated at
//! [`PARQUET_CELL_ROW_BYTES`] = 36, plus
//! [`PARQUET_FILE_BYTES`] for the footer. Writers also stop at the limit itself
//! ([`TraceWriter::with_limit`](super::TraceWriter::with_limit)), so an
//! estimate that was too low cannot take a file past it. Each file checks
//! its own estimate (`trace::check_trace`, `goals::check_goals`).

use std::fmt;

/// Bytes per megabyte, as the limit counts them.
pub const MB: f64 = 1e6;
/// Default limit on a growing output file, MB.
pub const DEFAULT_MAX_OUTPUT_MB: f64 = 1000.0;
/// Largest limit `--max-output-mb` takes, MB (a terabyte).
pub(crate) const MAX_OUTPUT_MB: f64 = 1e6;
/// Estimated bytes per number in `trace.csv`, separator included.
pub const TRACE_VALUE_BYTES: u64 = 24;
/// Estimated bytes per cell and sample of `trace.parquet`, at most.
pub const PARQUET_CELL_ROW_BYTES: u64 = 36;
/// Estimated bytes of `trace.parquet`'s magic, schema and footer.
pub const PARQUET_FILE_BYTES: u64 = 4096;
/// Estimated bytes of `trace.parquet`'s footer per row group.
pub const PARQUET_ROW_GROUP_BYTES: u64 = 1024;
/// Estimated bytes per row of `timeseries.csv`.
pub const TIMESERIES_ROW_BYTES: u64 = 128;
/// Bytes per fault entry of `summary.json`, at most: seven keys, the
/// fault as written and four numbers of up to 24 characters each.
pub const FAULT_ENTRY_BYTES: u64 = 384;

/// The limit in bytes for `mb` megabytes.
pub(crate) fn limit_bytes(mb: f64) -> u64 {
    (mb * MB) as u64
}

/// Estimated bytes of one `trace.csv` row for `cells` cells.
pub(crate) fn trace_row_bytes(cells: usize) -> u64 {
    TRACE_VALUE_BYTES * (1 + 3 * cells as u64)
}

/// Estimated bytes of `trace.parquet` for `cells` recorded cells: the
/// fixed part, and one sample.
pub(crate) fn parquet_trace_bytes(cells: usize) -> (u64, u64) {
    let per_group = super::trace_parquet::samples_per_group(cells) as u64;
    (
        PARQUET_FILE_BYTES,
        PARQUET_CELL_ROW_BYTES * cells as u64 + PARQUET_ROW_GROUP_BYTES.div_ceil(per_group),
    )
}

/// What would bring an output under its limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Remedy {
    /// A row every this many seconds or more (`--trace-every`).
    TraceEvery(f64),
    /// Fewer or shorter steps.
    FewerSteps,
    /// A shorter run (a file with a row per body step).
    Shorter,
    /// Fewer faults (`summary.json` has an entry per fault).
    FewerFaults,
    /// Only a higher limit: not even one row fits.
    RaiseLimit,
}

/// A growing output whose estimate is above its limit.
#[derive(Clone, Debug, PartialEq)]
pub struct TooLarge {
    /// The file, e.g. `trace.csv`.
    pub file: &'static str,
    /// Rows it would get.
    pub rows: u64,
    /// Estimated bytes per row.
    pub row_bytes: u64,
    /// Estimated size, bytes.
    pub estimate: u64,
    /// The limit, bytes.
    pub limit: u64,
    /// What would fit.
    pub remedy: Remedy,
}

impl fmt::Display for TooLarge {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} would grow to about {} MB ({} rows of about {} bytes), above the limit of {} MB (--max-output-mb); ",
            self.file,
            Megabytes(self.estimate),
            self.rows,
            self.row_bytes,
            Megabytes(self.limit)
        )?;
        match self.remedy {
            Remedy::TraceEvery(s) => write!(
                f,
                "thin it with --trace-every {} or more, run shorter, or raise --max-output-mb",
                TwoDigits(s)
            ),
            Remedy::FewerSteps => {
                f.write_str("run fewer or shorter steps, or raise --max-output-mb")
            }
            Remedy::Shorter => f.write_str("run shorter, or raise --max-output-mb"),
            Remedy::FewerFaults => f.write_str("schedule fewer faults, or raise --max-output-mb"),
            Remedy::RaiseLimit => f.write_str("raise --max-output-mb"),
        }
    }
}

// A message computed from the remedy, and no cause.
impl std::error::Error for TooLarge {}

/// Bytes as MB, one decimal below 10 MB.
struct Megabytes(u64);

impl fmt::Display for Megabytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mb = self.0 as f64 / MB;
        if mb < 10.0 {
            write!(f, "{mb:.1}")
        } else {
            write!(f, "{mb:.0}")
        }
    }
}

/// A positive number rounded up to two significant digits (to a whole
/// number above 10), e.g. 0.2725 -> 0.28.
pub(super) struct TwoDigits(pub(super) f64);

impl TwoDigits {
    /// Decimals that show two significant digits of `x`.
    fn decimals(x: f64) -> usize {
        (1 - x.log10().floor() as i32).max(0) as usize
    }

    pub(super) fn ceil(x: f64) -> f64 {
        let step = 10f64.powi(-(TwoDigits::decimals(x) as i32));
        // The epsilon keeps 0.05 / 0.001 = 50.000000000000007 at 50.
        ((x / step) * (1.0 - 1e-12)).ceil() * step
    }
}

impl fmt::Display for TwoDigits {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:.*}", TwoDigits::decimals(self.0), self.0)
    }
}

/// The summary note of a `trace.csv` that stopped at robot time `t` for
/// its `limit` (bytes).
pub(crate) fn trace_stopped_note(t: f64, limit: u64) -> String {
    trace_file_stopped_note("trace.csv", t, limit)
}

/// [`trace_stopped_note`] for the trace `file`.
pub(crate) fn trace_file_stopped_note(file: &str, t: f64, limit: u64) -> String {
    format!(
        "{file} stops at t = {t:.2} s: the next row would have taken it past its limit of {} MB (--max-output-mb)",
        Megabytes(limit)
    )
}

/// Checks `rows` rows of `row_bytes` (plus `header` bytes) against `limit`;
/// returns the estimate.
pub(crate) fn check_rows(
    file: &'static str,
    header: u64,
    rows: u64,
    row_bytes: u64,
    limit: u64,
    remedy: Remedy,
) -> Result<u64, TooLarge> {
    let estimate = header.saturating_add(rows.saturating_mul(row_bytes));
    if estimate <= limit {
        return Ok(estimate);
    }
    Err(TooLarge {
        file,
        rows,
        row_bytes,
        estimate,
        limit,
        remedy,
    })
}

/// Checks the fault entries of a `summary.json` for a schedule of
/// `faults` faults against `limit` bytes.
pub(crate) fn check_summary(faults: usize, limit: u64) -> Result<u64, TooLarge> {
    let rows = u64::try_from(faults).unwrap_or(u64::MAX);
    check_rows(
        super::SUMMARY_FILE,
        0,
        rows,
        FAULT_ENTRY_BYTES,
        limit,
        Remedy::FewerFaults,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_digits_round_up() {
        assert_eq!(TwoDigits(TwoDigits::ceil(0.2615)).to_string(), "0.27");
        assert_eq!(TwoDigits(TwoDigits::ceil(14.2)).to_string(), "15");
        assert_eq!(TwoDigits(TwoDigits::ceil(1234.2)).to_string(), "1235");
        assert_eq!(TwoDigits(TwoDigits::ceil(0.05)).to_string(), "0.050");
    }
}
