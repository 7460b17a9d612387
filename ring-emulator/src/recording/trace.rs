//! The emulator's `trace.csv`, through [`crate::output::read_trace`] (the
//! one parser of that format); this file only checks what a recording needs
//! on top: finite positions and evenly spaced, increasing time (each step
//! within 1 % of the median step).

use std::path::Path;

use super::error::{ErrorKind, Position};
use super::raw::Raw;
use super::types::{Format, LengthUnit};
use crate::output::{read_trace, OutputError};

/// Allowed deviation of one time step from the mean step.
const STEP_TOLERANCE: f64 = 0.01;

pub(super) fn read(path: &Path) -> Result<Raw, ErrorKind> {
    let trace = read_trace(path).map_err(|e| match e {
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
    })?;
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
        labels: (0..cells).map(|i| format!("cell{i}")).collect(),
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
