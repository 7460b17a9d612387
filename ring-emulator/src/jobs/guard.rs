//! What keeps a job safe to leave running: how long it may run, how large
//! its growing output may get, and a way to stop it cleanly.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use super::error::JobError;
use crate::output::budget::{limit_bytes, DEFAULT_MAX_OUTPUT_MB};

pub use crate::limits::MAX_SECONDS;

/// The limits a job is held to.
#[derive(Clone, Debug)]
pub struct Guard {
    /// Largest estimated size of a growing output file (`trace.csv`,
    /// `timeseries.csv`), bytes; see [`crate::output::budget`].
    pub max_output_bytes: u64,
    /// Set to end the job: it then returns [`JobError::Interrupted`] and
    /// leaves no file behind.
    pub stop: Stop,
}

impl Default for Guard {
    /// [`DEFAULT_MAX_OUTPUT_MB`], never stopped.
    fn default() -> Self {
        Guard {
            max_output_bytes: limit_bytes(DEFAULT_MAX_OUTPUT_MB),
            stop: Stop::default(),
        }
    }
}

/// A request to stop, shared between the job and whoever stops it (a
/// signal handler stores the signal's number, see `cli::signals`).
#[derive(Clone, Debug, Default)]
pub struct Stop(Arc<AtomicUsize>);

impl Stop {
    /// The number itself, for a signal handler to store into.
    pub fn flag(&self) -> Arc<AtomicUsize> {
        self.0.clone()
    }

    /// Asks the job to stop, as if by `signal` (e.g. 2 for SIGINT).
    pub fn request(&self, signal: u8) {
        self.0.store(usize::from(signal.max(1)), Ordering::Relaxed);
    }

    /// The signal that asked to stop, if any.
    pub(crate) fn requested(&self) -> Option<u8> {
        match self.0.load(Ordering::Relaxed) {
            0 => None,
            s => Some(u8::try_from(s).unwrap_or(u8::MAX)),
        }
    }

    /// `Err(JobError::Interrupted)` once a stop was asked for.
    pub(crate) fn check(&self) -> Result<(), JobError> {
        match self.requested() {
            Some(signal) => Err(JobError::Interrupted { signal }),
            None => Ok(()),
        }
    }
}

/// Checks a duration: finite, at most [`MAX_SECONDS`], and above 0 (or at
/// least 0 with `zero_ok`); the error is the bound it breaks.
pub(crate) fn seconds_in_bound(value: f64, zero_ok: bool) -> Result<(), &'static str> {
    let above = if zero_ok { value >= 0.0 } else { value > 0.0 };
    if value.is_finite() && above && value <= MAX_SECONDS {
        Ok(())
    } else if zero_ok {
        Err("a number of seconds from 0 to 100000")
    } else {
        Err("a number of seconds > 0 and <= 100000")
    }
}

/// [`seconds_in_bound`] for the duration setting `what` of a job.
pub(crate) fn check_seconds(what: &'static str, value: f64, zero_ok: bool) -> Result<(), JobError> {
    seconds_in_bound(value, zero_ok).map_err(|bound| JobError::OutOfRange { what, value, bound })
}
