//! The one error type of the jobs. Each variant says what to change.

use std::fmt;

use cell_firmware::ParamError;

use crate::body::BodyFileError;
use crate::measure::MetricsError;
use crate::output::OutputError;
use crate::recording::RecordingError;
use crate::sim::faults::FaultError;
use crate::sim::RingError;

/// Why a job refused to start or failed.
#[derive(Debug)]
pub enum JobError {
    /// The ring could not be built or advanced.
    Ring(RingError),
    /// Writing or reading a result failed.
    Output(OutputError),
    /// A sample could not be measured.
    Metrics {
        /// Robot time of the sample.
        t: f64,
        /// What was wrong with it.
        error: MetricsError,
    },
    /// A recording could not be read.
    Recording(RecordingError),
    /// A `body.json` could not be read or holds a value out of its bound.
    BodyFile(BodyFileError),
    /// A goal schedule and a body file of different ring sizes.
    CellsDiffer {
        /// Cells of the schedule.
        goals: usize,
        /// Cells of the body file.
        body: usize,
    },
    /// An analysis window with no usable frame.
    EmptyWindow {
        /// The window asked for, s.
        from: f64,
        /// Its end, s.
        to: f64,
        /// The recording's first and last frame times, s.
        first: f64,
        last: f64,
    },
    /// A fault schedule that cannot be read or cannot happen.
    Fault(FaultError),
    /// A number outside its bound.
    OutOfRange {
        /// The flag or setting.
        what: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        bound: &'static str,
    },
    /// A failure schedule that is not a list of non-decreasing failed counts.
    FailureSteps {
        /// The offending value.
        value: f64,
        /// Cells in the ring.
        cells: u16,
    },
    /// A stepped parameter value the model refuses.
    StepParam {
        /// The parameter.
        param: &'static str,
        /// Its value.
        value: f64,
        /// Why not.
        error: ParamError,
    },
    /// The schedule has no steps.
    NoSteps,
    /// The failure experiment without an order.
    NoOrders,
    /// A morphospace grid without a beta or a gamma_act.
    EmptyGrid,
    /// A morphospace grid value outside its parameter's bound.
    Grid {
        /// `--betas` or `--gamma-acts`.
        flag: &'static str,
        /// Why not.
        error: ParamError,
    },
    /// The worker threads could not start.
    Threads(String),
    /// `merge` was given nothing.
    NothingToMerge,
    /// Stopped by a signal (or [`Stop::request`](super::guard::Stop::request))
    /// before it finished; nothing was written.
    Interrupted {
        /// The signal's number, e.g. 2 for SIGINT.
        signal: u8,
    },
    /// A shard file of another sweep (1-based file number).
    OtherSweep(usize),
    /// A grid point two shard files disagree on.
    PointDiffers {
        /// The point's index.
        index: usize,
        /// Its beta.
        beta: f64,
        /// Its gamma_act.
        gamma_act: f64,
    },
}

impl fmt::Display for JobError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            JobError::Ring(e) => write!(f, "{e}"),
            JobError::Output(e) => write!(f, "{e}"),
            JobError::Metrics { t, error } => write!(f, "metrics at t = {t:.3} s: {error}"),
            JobError::Recording(e) => write!(f, "{e}"),
            JobError::BodyFile(e) => write!(f, "{e}"),
            JobError::CellsDiffer { goals, body } => write!(
                f,
                "the goal schedule has {goals} cells, the body file {body}; they must be the same ring"
            ),
            JobError::EmptyWindow {
                from,
                to,
                first,
                last,
            } => write!(
                f,
                "no valid frame from {from} s to {to} s; the recording runs from {first} s to {last} s \
                 (--from must be before --to, both within it, and not all in a gap)"
            ),
            JobError::Fault(e) => write!(f, "{e}"),
            JobError::OutOfRange { what, value, bound } => {
                write!(f, "{what} must be {bound}, got {value}")
            }
            JobError::FailureSteps { value, cells } => write!(
                f,
                "failure steps are non-decreasing failed counts in 0..={cells}, got {value}"
            ),
            JobError::StepParam {
                param,
                value,
                error,
            } => write!(f, "step {param} = {value}: {error}"),
            JobError::NoSteps => f.write_str("the schedule has no steps"),
            JobError::NoOrders => {
                f.write_str("the failure experiment needs at least one order")
            }
            JobError::EmptyGrid => {
                f.write_str("the grid needs at least one beta and one gamma_act")
            }
            JobError::Grid { flag, error } => write!(f, "{flag}: {error}"),
            JobError::Threads(e) => write!(f, "cannot start the worker threads: {e}"),
            JobError::NothingToMerge => f.write_str("nothing to merge"),
            JobError::Interrupted { signal } => write!(
                f,
                "interrupted by {} ({signal}): stopped before the end, no results written",
                super::guard::signal_name(*signal)
            ),
            JobError::OtherSweep(i) => write!(
                f,
                "file {i} is from a different sweep than file 1 (grid, preset, params, seed or seconds differ)"
            ),
            JobError::PointDiffers {
                index,
                beta,
                gamma_act,
            } => write!(
                f,
                "point {index} (beta {beta}, gamma_act {gamma_act}) differs between files"
            ),
        }
    }
}

impl std::error::Error for JobError {}

impl From<RingError> for JobError {
    fn from(e: RingError) -> Self {
        JobError::Ring(e)
    }
}

impl From<OutputError> for JobError {
    fn from(e: OutputError) -> Self {
        JobError::Output(e)
    }
}

impl From<FaultError> for JobError {
    fn from(e: FaultError) -> Self {
        JobError::Fault(e)
    }
}

impl From<BodyFileError> for JobError {
    fn from(e: BodyFileError) -> Self {
        JobError::BodyFile(e)
    }
}

impl From<RecordingError> for JobError {
    fn from(e: RecordingError) -> Self {
        JobError::Recording(e)
    }
}

/// A sample at `t` that could not be measured.
pub fn metrics_at(t: f64) -> impl Fn(MetricsError) -> JobError {
    move |error| JobError::Metrics { t, error }
}
