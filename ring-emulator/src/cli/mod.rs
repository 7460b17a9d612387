//! The `loopy` command line: one module per group of subcommands, the
//! argument groups they share, and how results print; the value parsers
//! are [`crate::parse`], shared with the robot's schedules.
//!
//! | module | holds |
//! |---|---|
//! | [`args`] | the shared groups (model, body, output), one value enum per concept |
//! | [`run`] | `run`, `bench`, `dispersion`, `presets` |
//! | [`experiment`] | `experiment`, `morphospace`, `merge` |
//! | [`sweep`] | `sweep` (and `merge` of its shards) |
//! | [`hardware`] | `serve-bus`, `drive` |
//! | [`analyze`] | `analyze`, `replay`, `export` |
//! | [`report`] | the figures of a summary, printed the same by every job |
//! | [`signals`] | Ctrl-C, SIGTERM and SIGHUP end a command cleanly |

pub mod analyze;
pub mod args;
pub mod experiment;
pub mod hardware;
pub mod report;
pub mod run;
pub mod signals;
pub mod sweep;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::chain::Chain;
use crate::hardware::{DriveError, ServeError};
use crate::jobs::{JobError, Stop};
pub use crate::parse::ArgError;
use crate::sim::qemu::QemuError;

/// The Loopy ring emulator: N servo cells running the paper's morphogen
/// chemistry, over simulated serial links, on a simulated floor.
#[derive(Parser, Debug)]
#[command(name = "loopy", version, about)]
pub(crate) struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run the emulated ring and write summary.json, trace.csv, omega.png and ring.html.
    Run(run::RunArgs),
    /// Measure kernel throughput and real-time factors.
    Bench(run::BenchArgs),
    /// Print the linear growth rate of every ring mode for the given parameters.
    Dispersion(args::ModelArgs),
    /// List the parameter presets.
    Presets,
    /// Emulate the robot's servos and body on pseudo-terminal(s) (first stdout line: the path).
    ServeBus(hardware::ServeBusArgs),
    /// Drive a real (or served) robot over serial ports: cells on the host, servos on the bus.
    Drive(hardware::DriveArgs),
    /// Run one of the paper's experiments (live parameter steps) and write
    /// steps.json, timeseries.csv, experiment.json and figures.
    Experiment(experiment::ExperimentArgs),
    /// Map lobe count and amplitude over a beta x gamma_act grid (parallel,
    /// fast mode) beside the linear-theory prediction; `--shard K/N` splits it.
    Morphospace(experiment::MorphospaceArgs),
    /// Join morphospace shard files into one result with its heatmaps, or
    /// sweep shard directories into one table.
    Merge(experiment::MergeArgs),
    /// Run a sweep spec (TOML: a base run and axes) over all cores, or as
    /// a Slurm job array; one table of results.
    Sweep(sweep::SweepArgs),
    /// The paper's metrics and figures of a recorded motion (trace.csv,
    /// Vicon Nexus CSV, C3D): summary.json, omega.png, ring.html.
    Analyze(analyze::AnalyzeArgs),
    /// Move the emulator's body on a goal schedule (goals.csv) and write
    /// its trace.csv.
    Replay(analyze::ReplayArgs),
    /// Write the body's parameters as a file (body.json).
    Export(analyze::ExportArgs),
}

/// Why a command failed.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A value on the command line.
    #[error(transparent)]
    Args(#[from] ArgError),
    /// A job.
    #[error(transparent)]
    Job(#[from] JobError),
    /// The robot run.
    #[error(transparent)]
    Drive(#[from] DriveError),
    /// The emulated robot on pseudo-terminals.
    #[error(transparent)]
    Serve(#[from] ServeError),
    /// QEMU for `--qemu-cells`.
    #[error("--qemu-cells")]
    Qemu(#[from] QemuError),
    /// `--qemu-cells` in fast mode.
    #[error("--qemu-cells needs --mode fidelity: QEMU cells talk over the links")]
    QemuNeedsFidelity,
    /// A file named on the command line that does not exist.
    #[error("{} does not exist", .0.display())]
    NoFile(PathBuf),
    /// The signal handlers could not be installed.
    #[error("cannot install the Ctrl-C/SIGTERM handlers")]
    Signals(#[source] std::io::Error),
    /// An output path that would overwrite an input, or of the wrong kind.
    #[error(transparent)]
    Paths(#[from] crate::output::paths::OutputClash),
    /// A world file (`--world`) that cannot be used.
    #[error(transparent)]
    World(#[from] crate::world::WorldFileError),
    /// A sweep.
    #[error(transparent)]
    Sweep(crate::jobs::sweep::SweepError),
}

impl From<crate::jobs::sweep::SweepError> for CliError {
    /// A stop stays a stop, for its exit code.
    fn from(e: crate::jobs::sweep::SweepError) -> Self {
        match e {
            crate::jobs::sweep::SweepError::Job(j) => CliError::Job(j),
            e => CliError::Sweep(e),
        }
    }
}

impl From<crate::sim::RingError> for CliError {
    fn from(e: crate::sim::RingError) -> Self {
        CliError::Job(JobError::Ring(e))
    }
}

/// Parses the command line and runs it: exit code 0; 2 with the error on
/// stderr; or, for a command a signal stopped, 128 + the signal's number
/// (see [`signals`]).
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    // Only the commands that poll a Stop catch the signals; the others
    // (quick, or bench's tight loops) are ended by them as usual.
    let stop = match cli.command {
        Command::Bench(_) | Command::Dispersion(_) | Command::Presets | Command::Export(_) => {
            Ok(Stop::default())
        }
        _ => signals::stop_on_signals(),
    };
    let result = stop.and_then(|stop| {
        let r = match cli.command {
            Command::Run(a) => run::cmd_run(a, &stop),
            Command::Bench(a) => run::cmd_bench(a),
            Command::Dispersion(a) => run::cmd_dispersion(a),
            Command::Presets => run::cmd_presets(),
            Command::ServeBus(a) => hardware::cmd_serve_bus(a, &stop),
            Command::Drive(a) => hardware::cmd_drive(a, &stop),
            Command::Experiment(a) => experiment::cmd_experiment(a, &stop),
            Command::Morphospace(a) => experiment::cmd_morphospace(a, &stop),
            Command::Merge(a) => experiment::cmd_merge(a, &stop),
            Command::Sweep(a) => sweep::cmd_sweep(a, &stop),
            Command::Analyze(a) => analyze::cmd_analyze(a, &stop),
            Command::Replay(a) => analyze::cmd_replay(a, &stop),
            Command::Export(a) => analyze::cmd_export(a),
        };
        // Whatever failed after a stop signal (QEMU cells die of the same
        // Ctrl-C) counts as stopped.
        match (r, stop.requested()) {
            (Err(e), Some(signal)) if !matches!(e, CliError::Job(JobError::Interrupted { .. })) => {
                eprintln!("error: {}", Chain(&e));
                Err(CliError::Job(JobError::Interrupted { signal }))
            }
            (r, _) => r,
        }
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", Chain(&e));
            match e {
                CliError::Job(JobError::Interrupted { signal }) => {
                    ExitCode::from(signals::exit_code(signal))
                }
                _ => ExitCode::from(2),
            }
        }
    }
}
