//! The argument groups every subcommand shares, flattened into each, and
//! the one parser of a flag that takes an enum's name ([`choice`]).

use std::path::PathBuf;
use std::str::FromStr;

use cell_firmware::{Params, Preset};
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::Args;
use strum::{EnumMessage, VariantArray};

use crate::body::{BodyConfig, Friction, ServoModel};
use crate::jobs::experiment::Kind;
use crate::jobs::{Guard, Stop};
use crate::output::budget::{limit_bytes, DEFAULT_MAX_OUTPUT_MB, MAX_OUTPUT_MB};
use crate::output::{TraceFormat, TraceLayout};
use crate::parse::{
    build_params, parse_cells, parse_param, parse_preset, real, seconds, whole, ArgError,
    ParamOverride,
};
use cell_firmware::Bound;

/// The model: ring size, preset and parameter overrides.
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// Number of cells in the ring, 3 to 16777215 (the bound of `--param cells=`; in fidelity mode the servos spread over Dynamixel buses of at most 253 IDs).
    #[arg(long, default_value_t = 36, allow_negative_numbers = true, value_parser = parse_cells)]
    pub cells: u32,
    /// Parameter preset (see `loopy presets`).
    #[arg(long, default_value = "calibrated-3-lobes", value_parser = parse_preset)]
    pub preset: Preset,
    /// Override one parameter by its paper name, e.g. `--param beta=300`
    /// (repeatable); each has a bound (cell-firmware's README, "Bounds").
    #[arg(long = "param", value_name = "KEY=VALUE", value_parser = parse_param)]
    pub params: Vec<ParamOverride>,
}

impl ModelArgs {
    /// The parameters: the preset for the ring, then the overrides.
    pub fn params(&self) -> Result<Params, ArgError> {
        build_params(self.preset, self.cells, &self.params)
    }

    /// The parameters prepared for experiment `kind`: the preset, the
    /// experiment's own values ([`Kind::base_params`]), then the overrides.
    pub fn params_for(&self, kind: Option<Kind>) -> Result<Params, ArgError> {
        let mut overrides: Vec<ParamOverride> = kind
            .map_or(&[][..], Kind::base_params)
            .iter()
            .map(|&(key, value)| ParamOverride {
                key: key.to_string(),
                value: value as f32,
            })
            .collect();
        overrides.extend(self.params.iter().cloned());
        build_params(self.preset, self.cells, &overrides)
    }
}

/// The body model.
#[derive(Args, Debug, Clone)]
pub struct BodyArgs {
    /// Ground friction model [default: viscous; the failure experiment: coulomb].
    #[arg(long, value_parser = choice::<Friction>())]
    pub friction: Option<Friction>,
    /// Servo model: stiff (nearest closed shape) or torque-limited (compliant)
    /// [default: stiff; the failure experiment: torque-limited].
    #[arg(long, value_parser = choice::<ServoModel>())]
    pub servo: Option<ServoModel>,
}

impl BodyArgs {
    /// The default body with these models, `defaults` where none is given.
    pub fn body(&self, defaults: (Friction, ServoModel)) -> BodyConfig {
        BodyConfig {
            friction: self.friction.unwrap_or(defaults.0),
            servo: self.servo.unwrap_or(defaults.1),
            ..BodyConfig::default()
        }
    }
}

/// The world around the ring.
#[derive(Args, Debug, Clone)]
pub struct WorldArgs {
    /// A world file: obstacles, floor patches, a slope, a light
    /// (docs/environment.md).
    #[arg(long, value_name = "FILE")]
    pub world: Option<PathBuf>,
}

impl WorldArgs {
    /// The world of `--world`, checked against the ring of `cells` cells
    /// with body `body` at t = 0.
    pub fn world(
        &self,
        cells: usize,
        body: &BodyConfig,
    ) -> Result<Option<std::sync::Arc<crate::world::World>>, crate::world::WorldFileError> {
        let Some(path) = &self.world else {
            return Ok(None);
        };
        let world = crate::world::World::read(path)?;
        if let Ok(ring) = crate::body::Body::circle(cells, body.clone()) {
            world.check_clear_of(ring.positions())?;
            world.check_body(body)?;
        }
        Ok(Some(std::sync::Arc::new(world)))
    }

    /// The text of `--world`, as a sweep run holds it.
    pub fn source(
        &self,
    ) -> Result<Option<crate::jobs::sweep::WorldSource>, crate::world::WorldFileError> {
        let Some(path) = &self.world else {
            return Ok(None);
        };
        Ok(Some(crate::jobs::sweep::WorldSource {
            file: path.display().to_string(),
            text: crate::world::World::read_text(path)?,
        }))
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

/// The bound of `--trace-cells` before the ring is known (then at most
/// `(cells - 1) / 2`, to keep 3 cells).
const TRACE_CELLS: Bound<i128> = Bound::whole(1, 1_000_000);

/// The trace's format and the cells it records (`loopy run`).
#[derive(Args, Debug, Clone)]
pub struct TraceLayoutArgs {
    /// The trace's file format (parquet: trace.parquet, for large rings).
    #[arg(long, default_value = "csv", value_parser = choice::<TraceFormat>())]
    pub trace_format: TraceFormat,
    /// Record every K-th cell in the trace, from cell 0: 1 (every cell) to
    /// (cells - 1) / 2, so that 3 cells are kept.
    #[arg(long, value_name = "K", default_value_t = 1, allow_negative_numbers = true, value_parser = whole::<usize>("--trace-cells", TRACE_CELLS))]
    pub trace_cells: usize,
}

impl TraceLayoutArgs {
    /// The layout asked for.
    pub fn layout(&self) -> TraceLayout {
        TraceLayout {
            format: self.trace_format,
            cell_stride: self.trace_cells,
        }
    }
}

/// The value parser of a flag that takes one of `E`'s names: each strum
/// name is a possible value, its strum message (without the final period,
/// as clap writes a doc comment) the value's help.
pub fn choice<E>() -> impl TypedValueParser<Value = E>
where
    E: VariantArray + EnumMessage + FromStr + Copy + Clone + Send + Sync + 'static,
    &'static str: From<E>,
    <E as FromStr>::Err: std::fmt::Display,
{
    let values = E::VARIANTS.iter().map(|&v| {
        let value = PossibleValue::new(<&'static str>::from(v));
        match v.get_message() {
            Some(help) => value.help(help.strip_suffix('.').unwrap_or(help)),
            None => value,
        }
    });
    PossibleValuesParser::new(values).try_map(|s| s.parse::<E>().map_err(|e| e.to_string()))
}
