//! Ctrl-C (SIGINT), `kill` (SIGTERM) and a closed terminal (SIGHUP) end a
//! command cleanly instead of killing it: the handler only stores the
//! signal's number in a [`Stop`], which the jobs poll.
//!
//! What a stop does (README-output.md, "Stopping a run"): `run`,
//! `experiment`, `morphospace` and `merge` give up, remove their partial
//! files and exit with 128 + the signal's number (130 for Ctrl-C, 143 for
//! SIGTERM); `drive` and `serve-bus`, which run until stopped, finish their
//! outputs (marked interrupted) and exit 0.

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};

use super::CliError;
use crate::jobs::Stop;

/// The `--help` footer of `run`, `experiment`, `morphospace` and `merge`.
pub(crate) const JOB_STOP_HELP: &str =
    "Ctrl-C (SIGINT), SIGTERM or SIGHUP stops it cleanly: no results are \
written, no .partial file is left, and the exit code is 128 + the signal (130 for Ctrl-C, 143 for \
SIGTERM). Exit code 2: a value outside its bound (named in the message) or a failed run.";

/// The `--help` footer of `drive` and `serve-bus`.
pub(crate) const HARDWARE_STOP_HELP: &str = "Ctrl-C (SIGINT), SIGTERM or SIGHUP is the normal end: the \
outputs are written (drive marks its as stopped early) and the exit code is 0. Exit code 2: a value \
outside its bound (named in the message) or a failed run.";

/// The signals that stop a command.
pub(crate) const STOP_SIGNALS: [i32; 3] = [SIGINT, SIGTERM, SIGHUP];

/// From now on each of [`STOP_SIGNALS`] stores its number in the returned
/// [`Stop`] instead of ending the process.
pub(crate) fn stop_on_signals() -> Result<Stop, CliError> {
    let stop = Stop::default();
    for signal in STOP_SIGNALS {
        // Signal numbers are small and positive.
        let value = usize::try_from(signal).unwrap_or(1);
        signal_hook::flag::register_usize(signal, stop.flag(), value).map_err(CliError::Signals)?;
    }
    Ok(stop)
}

/// The exit code of a command stopped by `signal`: 128 + its number, as a
/// shell reports a process the signal killed.
pub(crate) fn exit_code(signal: u8) -> u8 {
    128u8.saturating_add(signal)
}
