//! `loopy replay`: the emulator's body on a goal schedule (`goals.csv`, as
//! `loopy run --goals` writes it, or a robot's goal log), into a
//! `trace.csv` in the emulator's format.
//!
//! Each row's goals are held over the interval that ends at its `t` (the
//! first from t = 0, the regular N-gon at rest), as the servo's goal register
//! holds them. Step lengths are taken in whole nanoseconds, as the ring's
//! clock counts them, so replaying a run's own schedule with its body
//! reproduces its `trace.csv` byte for byte. The trace gets the initial pose
//! at t = 0 and a row at the end of every step whose time reaches the next
//! multiple of the trace interval.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::error::JobError;
use super::guard::{check_seconds, Guard, MAX_SECONDS};
use super::run::{as_arrays, dir_error};
use crate::body::{Body, BodyConfig};
use crate::output::budget::trace_stopped_note;
use crate::output::{GoalRow, GoalsReader, OutputDir, OutputError};

/// Longest step between two goal rows, s: a servo goal log has a row at
/// least once a second.
pub(crate) const MAX_STEP_S: f64 = 1.0;

/// What to replay.
#[derive(Clone, Debug)]
pub struct ReplaySpec {
    /// The goal schedule.
    pub goals: PathBuf,
    /// The body.
    pub body: BodyConfig,
    /// The ring size the body file names, checked against the schedule's.
    pub cells: Option<usize>,
    /// The trace to write (atomically: a partial file renamed at the end).
    pub out: PathBuf,
    /// Robot seconds between trace rows.
    pub trace_every: f64,
    /// The limits the replay is held to.
    pub guard: Guard,
    /// The world around the ring (`--world`), if any.
    pub world: Option<std::sync::Arc<crate::world::World>>,
}

/// A finished replay.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayOutcome {
    /// Cells.
    pub cells: usize,
    /// Goal rows replayed.
    pub steps: u64,
    /// Robot time of the last row, s.
    pub seconds: f64,
    /// Trace rows written, the t = 0 row included.
    pub trace_rows: u64,
    /// Wall-clock seconds.
    pub wall_s: f64,
}

/// Nanoseconds of a time in seconds (the ring's clock unit).
fn nanos(t: f64) -> i64 {
    (t * 1e9).round() as i64
}

/// The directory and plain file name of an output file path.
pub(crate) fn split_file(path: &Path) -> Result<(PathBuf, String), JobError> {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| {
            JobError::Output(OutputError::Format {
                path: path.to_path_buf(),
                line: 0,
                message: "not a file name".into(),
            })
        })?
        .to_string();
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Ok((dir, name))
}

/// Replays `spec.goals` through the body into `spec.out`.
pub fn replay(spec: &ReplaySpec) -> Result<ReplayOutcome, JobError> {
    check_seconds("--trace-every", spec.trace_every, false)?;
    let mut goals = GoalsReader::open(&spec.goals)?;
    let n = goals.cells();
    if let Some(c) = spec.cells {
        if c != n {
            return Err(JobError::CellsDiffer { goals: n, body: c });
        }
    }
    let mut body = Body::circle(n, spec.body.clone())
        .map_err(|e| JobError::Ring(crate::sim::RingError::Body(e)))?;
    if let Some(w) = &spec.world {
        w.check_clear_of(body.positions())?;
        body.set_world(w.clone());
    }
    let (dir, name) = split_file(&spec.out)?;
    let mut out = OutputDir::create(&dir)?;
    let limit = spec.guard.max_output_bytes;
    let mut trace = out.trace_writer(&name, n)?.with_limit(limit);
    let every = nanos(spec.trace_every).max(1);
    let mut pts = Vec::with_capacity(n);
    let mut push = |t: f64, body: &Body, trace: &mut crate::output::TraceWriter<_>| {
        as_arrays(body.positions(), &mut pts);
        trace
            .push(t, &pts, body.joint_angles())
            .map_err(|e| dir_error("trace.csv", e))
    };
    push(0.0, &body, &mut trace)?;
    let started = Instant::now();
    let mut row = GoalRow::default();
    let (mut prev, mut next, mut steps, mut t_last) = (0i64, every, 0u64, 0.0);
    while goals.next_row(&mut row)? {
        let bad = |message: String| {
            JobError::Output(OutputError::Format {
                path: spec.goals.clone(),
                line: row.line,
                message,
            })
        };
        if row.t > MAX_SECONDS {
            return Err(bad(format!(
                "t = {} s, above the longest run of {MAX_SECONDS} s",
                row.t
            )));
        }
        let now = nanos(row.t);
        let step = now - prev;
        if !(1..=nanos(MAX_STEP_S)).contains(&step) {
            return Err(bad(format!(
                "a step of {} s from the row before, expected 1 ns to {MAX_STEP_S} s",
                step as f64 / 1e9
            )));
        }
        // The same expression as the ring's body step: ns as f64 times 1e-9.
        let dt = step as f64 * 1e-9;
        body.step(&row.goals, &row.on, dt).map_err(|e| {
            bad(format!(
                "the body cannot take this step: {}",
                crate::chain::Chain(&e)
            ))
        })?;
        if now >= next {
            push(row.t, &body, &mut trace)?;
            next = (now / every + 1) * every;
        }
        prev = now;
        t_last = row.t;
        steps += 1;
        if steps % 4096 == 0 {
            spec.guard.stop.check()?;
        }
    }
    if steps == 0 {
        return Err(JobError::Output(OutputError::Format {
            path: spec.goals.clone(),
            line: 2,
            message: "no rows after the header; a schedule needs at least one step".into(),
        }));
    }
    if let Some(t) = trace.stopped_at() {
        return Err(JobError::Output(OutputError::Data {
            path: spec.out.clone(),
            message: trace_stopped_note(t, limit),
        }));
    }
    let trace_rows = trace.rows();
    trace.finish().map_err(|e| dir_error("trace.csv", e))?;
    spec.guard.stop.check()?;
    out.commit()?;
    Ok(ReplayOutcome {
        cells: n,
        steps,
        seconds: t_last,
        trace_rows,
        wall_s: started.elapsed().as_secs_f64(),
    })
}
