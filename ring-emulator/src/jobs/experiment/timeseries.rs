//! `timeseries.csv`: every block of every run of an experiment, a row each.

use std::io::Write;

use super::Row;
use crate::jobs::error::JobError;
use crate::jobs::run::dir_error;
use crate::output::OutputDir;

/// Writes `rows` to `timeseries.csv` in `dir`.
pub(super) fn write_timeseries(dir: &mut OutputDir, rows: &[Row]) -> Result<(), JobError> {
    let mut f = dir.create_file("timeseries.csv")?;
    let io = |e: std::io::Error| dir_error("timeseries.csv", e);
    writeln!(
        f,
        "run,phase,step,t,value,failed,omega_mc,omega_me,omega_ce,omega_ce_std,lobes,amplitude,turning_distance"
    )
    .map_err(io)?;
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
