//! The emulator's `trace.csv` or `trace.parquet` (told apart by the
//! Parquet magic), through [`crate::output::read_trace`] and
//! [`crate::output::read_parquet_trace`] (the one parser of each format);
//! this file only checks what a recording needs on top: finite positions
//! and evenly spaced, increasing time (each step within 1 % of the median
//! step).

use std::path::Path;

use super::error::{ErrorKind, Position};
use super::raw::Raw;
use super::types::{Format, LengthUnit};
use crate::chain::Chain;
use crate::output::trace_parquet::PARQUET_MAGIC;
use crate::output::{read_parquet_trace, read_trace, OutputError, Trace};

/// Allowed deviation of one time step from the mean step.
const STEP_TOLERANCE: f64 = 0.01;

/// Reads the trace at `path`, whose content starts with `head`.
pub(super) fn read(path: &Path, head: &[u8]) -> Result<Raw, ErrorKind> {
    let trace = if head.starts_with(PARQUET_MAGIC) {
        read_parquet(path)?
    } else {
        read_csv(path)?
    };
    checked(trace)
}

fn read_parquet(path: &Path) -> Result<Trace, ErrorKind> {
    read_parquet_trace(path).map_err(|e| match e {
        OutputError::Io { source, .. } => ErrorKind::Io(source),
        OutputError::Format { message, .. } => ErrorKind::TraceParquet { message },
        // The path is the recording's own, named once by RecordingError.
        OutputError::Parquet { source, .. } => ErrorKind::TraceParquet {
            message: format!("not a readable Parquet file: {}", Chain(&source)),
        },
        other => ErrorKind::TraceParquet {
            message: other.to_string(),
        },
    })
}

fn read_csv(path: &Path) -> Result<Trace, ErrorKind> {
    read_trace(path).map_err(|e| match e {
        OutputError::Io { source, .. } => ErrorKind::Io(source),
        OutputError::Format { line, message, .. } => ErrorKind::Trace {
            at: Position::Line(line),
            message,
        },
        // read_trace returns no other kind; keep its text if that changes.
        other => ErrorKind::Trace {
            at: Position::Line(0),
            message: other.to_string(),
        },
    })
}

/// The trace as a recording: finite positions, even time steps.
fn checked(trace: Trace) -> Result<Raw, ErrorKind> {
    if trace.is_empty() {
        return Err(ErrorKind::NoFrames);
    }
    for (r, row) in trace.positions.iter().enumerate() {
        for (c, p) in row.iter().enumerate() {
            for (k, v) in p.iter().enumerate() {
                if !v.is_finite() {
                    return Err(ErrorKind::NotFinite {
                        at: Position::Row(r + 1),
                        what: format!("{}{c}", ['x', 'y'][k]),
                        value: *v,
                    });
                }
            }
        }
    }
    let t = &trace.t;
    let n = t.len();
    super::bounds::FRAMES.check(n as f64, "the data rows")?;
    // Each step is checked against the median step, so that one missing
    // sample is named where it is; the rate is then from the mean step.
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let median = steps[steps.len() / 2];
    for i in 1..n {
        let step = t[i] - t[i - 1];
        // Written so that NaN fails too.
        if !(step > 0.0 && (step - median).abs() <= STEP_TOLERANCE * median) {
            return Err(ErrorKind::TimeStep {
                at: Position::Row(i + 1),
                step_s: step,
                expected_s: median,
            });
        }
    }
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    let cells = trace.cells;
    Ok(Raw {
        format: Format::TraceCsv,
        labels: trace.cell_ids.iter().map(|i| format!("cell{i}")).collect(),
        skip_by_default: vec![false; cells],
        frame_rate_hz: 1.0 / dt,
        first_frame: 0,
        times_s: trace.t,
        units: LengthUnit::Metre,
        declared_up: None,
        planar: true,
        points: trace
            .positions
            .into_iter()
            .map(|row| row.into_iter().map(|[x, y]| Some([x, y, 0.0])).collect())
            .collect(),
    })
}
