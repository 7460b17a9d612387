//! `timeseries.csv`: every block of every run of an experiment, a row each.
//! Each run writes its own; the experiment reads them back and joins them.

use std::io::Write;
use std::path::Path;

use super::Row;
use crate::jobs::error::JobError;
use crate::jobs::run::dir_error;
use crate::output::{OutputDir, OutputError};

const HEADER: &str = "run,phase,step,t,value,failed,omega_mc,omega_me,omega_ce,omega_ce_std,lobes,amplitude,turning_distance";

/// Writes `rows` to `timeseries.csv` in `dir`.
pub(super) fn write_timeseries(dir: &mut OutputDir, rows: &[Row]) -> Result<(), JobError> {
    let mut f = dir.create_file("timeseries.csv")?;
    let io = |e: std::io::Error| dir_error("timeseries.csv", e);
    writeln!(f, "{HEADER}").map_err(io)?;
    for r in rows {
        writeln!(
            f,
            "{},{},{},{:.3},{},{},{:.6e},{:.6e},{:.6e},{:.6e},{},{:.5},{:.5}",
            r.run,
            r.phase,
            r.step,
            r.t,
            if r.value.is_finite() {
                r.value.to_string()
            } else {
                String::new()
            },
            r.failed,
            r.omega_mc,
            r.omega_me,
            r.omega_ce,
            r.omega_ce_std,
            r.lobes,
            r.amplitude,
            r.turning_distance
        )
        .map_err(io)?;
    }
    f.flush().map_err(io)?;
    Ok(())
}

/// The rows of `text`, a `timeseries.csv` that [`write_timeseries`] wrote
/// (read from `path`, named in the errors).
pub(super) fn read_timeseries(path: &Path, text: &str) -> Result<Vec<Row>, JobError> {
    let bad = |line: usize, message: String| {
        JobError::Output(OutputError::Format {
            path: path.to_path_buf(),
            line,
            message,
        })
    };
    let mut lines = text.lines();
    if lines.next() != Some(HEADER) {
        return Err(bad(1, format!("the header is not {HEADER:?}")));
    }
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let at = i + 2;
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 13 {
            return Err(bad(at, format!("{} fields, not 13", f.len())));
        }
        let real = |k: usize| -> Result<f64, JobError> {
            f[k].parse()
                .map_err(|_| bad(at, format!("field {}: {:?} is not a number", k + 1, f[k])))
        };
        let whole = |k: usize| -> Result<usize, JobError> {
            f[k].parse()
                .map_err(|_| bad(at, format!("field {}: {:?} is not a count", k + 1, f[k])))
        };
        let phase = match f[1] {
            "warmup" => "warmup",
            "step" => "step",
            other => return Err(bad(at, format!("phase {other:?} is not warmup or step"))),
        };
        rows.push(Row {
            run: whole(0)?,
            phase,
            step: f[2]
                .parse()
                .map_err(|_| bad(at, format!("step {:?} is not a whole number", f[2])))?,
            t: real(3)?,
            value: if f[4].is_empty() { f64::NAN } else { real(4)? },
            failed: whole(5)?,
            omega_mc: real(6)?,
            omega_me: real(7)?,
            omega_ce: real(8)?,
            omega_ce_std: real(9)?,
            lobes: whole(10)?,
            amplitude: real(11)?,
            turning_distance: real(12)?,
        });
    }
    Ok(rows)
}
