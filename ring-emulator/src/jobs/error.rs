//! The one error type of the jobs. Each variant says what to change.

use cell_firmware::ParamError;

use crate::body::BodyFileError;
use crate::measure::MetricsError;
use crate::output::OutputError;
use crate::recording::RecordingError;
use crate::sim::faults::FaultError;
use crate::sim::RingError;

/// Why a job refused to start or failed.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The ring could not be built or advanced.
    #[error(transparent)]
    Ring(#[from] RingError),
    /// A ring larger than the memory there is.
    #[error(transparent)]
    Memory(#[from] super::memory::TooLittleMemory),
    /// Writing or reading a result failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The world file does not fit the ring (an obstacle on it at t = 0).
    #[error(transparent)]
    World(#[from] crate::world::WorldFileError),
    /// A sample could not be measured.
    #[error("metrics at t = {t:.3} s")]
    Metrics {
        /// Robot time of the sample.
        t: f64,
        /// What was wrong with it.
        #[source]
        error: MetricsError,
    },
    /// A recording could not be read.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// A `body.json` could not be read or holds a value out of its bound.
    #[error(transparent)]
    BodyFile(#[from] BodyFileError),
    /// A built-in sweep (a world experiment) failed: a run, or its table.
    #[error(transparent)]
    Sweep(Box<super::sweep::SweepError>),
    /// A goal schedule and a body file of different ring sizes.
    #[error(
        "the goal schedule has {goals} cells, the body file {body}; they must be the same ring"
    )]
    CellsDiffer {
        /// Cells of the schedule.
        goals: usize,
        /// Cells of the body file.
        body: usize,
    },
    /// An analysis window with no usable frame.
    #[error(
        "no valid frame from {from} s to {to} s; the recording runs from {first} s to {last} s \
         (--from must be before --to, both within it, and not all in a gap)"
    )]
    EmptyWindow {
        /// The window asked for, s.
        from: f64,
        /// Its end, s.
        to: f64,
        /// The recording's first frame time, s.
        first: f64,
        /// The recording's last frame time, s.
        last: f64,
    },
    /// A fault schedule that cannot be read or cannot happen.
    #[error(transparent)]
    Fault(#[from] FaultError),
    /// A number outside its bound.
    #[error("{what} must be {bound}, got {value}")]
    OutOfRange {
        /// The flag or setting.
        what: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        bound: &'static str,
    },
    /// A failure schedule that is not a list of non-decreasing failed counts.
    #[error("failure steps are non-decreasing failed counts in 0..={cells}, got {value}")]
    FailureSteps {
        /// The offending value.
        value: f64,
        /// Cells in the ring.
        cells: u32,
    },
    /// A stepped parameter value the model refuses.
    #[error("step {param} = {value}")]
    StepParam {
        /// The parameter.
        param: &'static str,
        /// Its value.
        value: f64,
        /// Why not.
        #[source]
        error: ParamError,
    },
    /// The schedule has no steps.
    #[error("the schedule has no steps")]
    NoSteps,
    /// The failure experiment without an order.
    #[error("the failure experiment needs at least one order")]
    NoOrders,
    /// A morphospace grid without a beta or a gamma_act.
    #[error("the grid needs at least one beta and one gamma_act")]
    EmptyGrid,
    /// A morphospace grid value outside its parameter's bound.
    #[error("{flag}")]
    Grid {
        /// `--betas` or `--gamma-acts`.
        flag: &'static str,
        /// Why not.
        #[source]
        error: ParamError,
    },
    /// The worker threads could not start.
    #[error("cannot start the worker threads")]
    Threads(#[source] rayon::ThreadPoolBuildError),
    /// The observer thread of a run could not start.
    #[error("cannot start the run's observer thread")]
    ObserverThread(#[source] std::io::Error),
    /// The observer thread of a run ended without handing back its results.
    #[error("the run's observer thread stopped unexpectedly")]
    ObserverStopped,
    /// `merge` was given nothing.
    #[error("nothing to merge")]
    NothingToMerge,
    /// Stopped by a signal (or `Stop::request`)
    /// before it finished; nothing was written.
    #[error(
        "interrupted by {} ({signal}): stopped before the end, no results written",
        signal_name(*signal)
    )]
    Interrupted {
        /// The signal's number, e.g. 2 for SIGINT.
        signal: u8,
    },
    /// A shard file of another sweep (1-based file number).
    #[error(
        "file {0} is from a different sweep than file 1 (grid, preset, params, seed or seconds differ)"
    )]
    OtherSweep(usize),
    /// A grid point two shard files disagree on.
    #[error("point {index} (beta {beta}, gamma_act {gamma_act}) differs between files")]
    PointDiffers {
        /// The point's index.
        index: usize,
        /// Its beta.
        beta: f64,
        /// Its gamma_act.
        gamma_act: f64,
    },
}

/// The name of a stop signal, e.g. `SIGINT`.
pub(crate) fn signal_name(signal: u8) -> &'static str {
    match signal {
        1 => "SIGHUP",
        2 => "SIGINT",
        15 => "SIGTERM",
        _ => "a signal",
    }
}

/// A sample at `t` that could not be measured.
pub(crate) fn metrics_at(t: f64) -> impl Fn(MetricsError) -> JobError {
    move |error| JobError::Metrics { t, error }
}
