//! The argument groups every subcommand shares, flattened into each, and
//! one value enum per concept.

use std::path::PathBuf;

use cell_firmware::{Params, Preset, SyncMode};
use clap::{Args, ValueEnum};

use crate::body::{BodyConfig, Friction, ServoModel};
use crate::hardware::{OnStop, ReadMode};
use crate::jobs::experiment::Kind;
use crate::jobs::{Guard, Stop};
use crate::output::budget::{limit_bytes, DEFAULT_MAX_OUTPUT_MB, MAX_OUTPUT_MB};
use crate::parse::{
    build_params, parse_cells, parse_param, parse_preset, real, seconds, ArgError, ParamOverride,
};
use crate::sim::Mode;
use cell_firmware::Bound;

/// The model: ring size, preset and parameter overrides.
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// Number of cells in the ring, 3 to 253 (the bound of `--param cells=`).
    #[arg(long, default_value_t = 36, allow_negative_numbers = true, value_parser = parse_cells)]
    pub cells: u16,
    /// Parameter preset (see `loopy presets`).
    #[arg(long, default_value = "calibrated-3-lobes", value_parser = parse_preset)]
    pub preset: Preset,
    /// Override one parameter by its paper name, e.g. `--param beta=300`
    /// (repeatable); each has a bound (cell-firmware's README, "Bounds").
    #[arg(long = "param", value_name = "KEY=VALUE", value_parser = parse_param)]
    pub params: Vec<ParamOverride>,
}

impl ModelArgs {
    /// The parameters, prepared for experiment `kind` if given.
    pub fn params(&self, kind: Option<Kind>) -> Result<Params, ArgError> {
        build_params(self.preset, self.cells, kind, &self.params)
    }
}

/// The body model.
#[derive(Args, Debug, Clone)]
pub struct BodyArgs {
    /// Ground friction model [default: viscous; the failure experiment: coulomb].
    #[arg(long, value_enum)]
    pub friction: Option<FrictionArg>,
    /// Servo model: stiff (nearest closed shape) or torque-limited (compliant)
    /// [default: stiff; the failure experiment: torque-limited].
    #[arg(long, value_enum)]
    pub servo: Option<ServoArg>,
}

impl BodyArgs {
    /// The default body with these models, `defaults` where none is given.
    pub fn body(&self, defaults: (Friction, ServoModel)) -> BodyConfig {
        BodyConfig {
            friction: self.friction.map_or(defaults.0, Friction::from),
            servo: self.servo.map_or(defaults.1, ServoModel::from),
            ..BodyConfig::default()
        }
    }
}

/// Where the results go.
#[derive(Args, Debug, Clone)]
pub struct OutputArgs {
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

/// How large a growing output file may get.
#[derive(Args, Debug, Clone)]
pub struct BudgetArgs {
    /// Refuse to start when a growing output file (trace.csv,
    /// timeseries.csv, goals.csv, summary.json's fault entries) is
    /// estimated above this many MB (1 MB = 1e6 bytes),
    /// and never write one past it; > 0 and <= 1000000.
    #[arg(long, value_name = "MB", default_value_t = DEFAULT_MAX_OUTPUT_MB, allow_negative_numbers = true, value_parser = real("--max-output-mb", Bound::<f64>::positive_to(MAX_OUTPUT_MB)))]
    pub max_output_mb: f64,
}

impl BudgetArgs {
    /// The limits of a job with this budget, stopped by `stop`.
    pub fn guard(&self, stop: &Stop) -> Guard {
        Guard {
            max_output_bytes: self.max_output_bytes(),
            stop: stop.clone(),
        }
    }

    /// The limit in bytes.
    pub fn max_output_bytes(&self) -> u64 {
        limit_bytes(self.max_output_mb)
    }
}

/// How often `trace.csv` gets a row, and its size limit.
#[derive(Args, Debug, Clone)]
pub struct TraceArgs {
    /// Robot seconds between rows of trace.csv, > 0 and <= 100000, rounded
    /// to whole ticks [default: 0.05; serve-bus: every 10 ms body step].
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true, value_parser = seconds("--trace-every"))]
    pub trace_every: Option<f64>,
    /// Size limits of trace.csv.
    #[command(flatten)]
    pub budget: BudgetArgs,
}

/// Simulation modes.
#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum ModeArg {
    /// Every byte over links and servo buses.
    Fidelity,
    /// Direct neighbour exchange.
    Fast,
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Mode {
        match m {
            ModeArg::Fidelity => Mode::Fidelity,
            ModeArg::Fast => Mode::Fast,
        }
    }
}

/// Ground friction models.
#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum FrictionArg {
    /// Isotropic viscous.
    Viscous,
    /// Isotropic Coulomb.
    Coulomb,
}

impl From<FrictionArg> for Friction {
    fn from(f: FrictionArg) -> Friction {
        match f {
            FrictionArg::Viscous => Friction::Viscous,
            FrictionArg::Coulomb => Friction::Coulomb,
        }
    }
}

/// Servo models.
#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum ServoArg {
    /// Nearest closed shape.
    Stiff,
    /// Compliant, torque-limited.
    TorqueLimited,
}

impl From<ServoArg> for ServoModel {
    fn from(s: ServoArg) -> ServoModel {
        match s {
            ServoArg::Stiff => ServoModel::Stiff,
            ServoArg::TorqueLimited => ServoModel::TorqueLimited,
        }
    }
}

/// Cell pacing.
#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum SyncArg {
    /// A cell steps when it holds both neighbours' previous step.
    Lockstep,
    /// A cell steps every tick with the latest it heard.
    FreeRunning,
}

impl From<SyncArg> for SyncMode {
    fn from(s: SyncArg) -> SyncMode {
        match s {
            SyncArg::Lockstep => SyncMode::Lockstep,
            SyncArg::FreeRunning => SyncMode::FreeRunning,
        }
    }
}

/// Read modes of `drive`.
#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum ReadArg {
    /// FAST_SYNC_READ, SYNC_READ if the servos never answer it.
    Auto,
    /// FAST_SYNC_READ only.
    Fast,
    /// SYNC_READ only.
    Sync,
}

impl From<ReadArg> for ReadMode {
    fn from(r: ReadArg) -> ReadMode {
        match r {
            ReadArg::Auto => ReadMode::Auto,
            ReadArg::Fast => ReadMode::Fast,
            ReadArg::Sync => ReadMode::Sync,
        }
    }
}

/// Stop actions of `drive`.
#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum OnStopArg {
    /// Keep torque on: the robot holds its shape.
    Hold,
    /// Torque off on every servo.
    TorqueOff,
}

impl From<OnStopArg> for OnStop {
    fn from(o: OnStopArg) -> OnStop {
        match o {
            OnStopArg::Hold => OnStop::Hold,
            OnStopArg::TorqueOff => OnStop::TorqueOff,
        }
    }
}
