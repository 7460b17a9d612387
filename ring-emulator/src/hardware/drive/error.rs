//! Why a robot run refused to start or failed. Each variant names the port
//! and servo concerned and what to check.

use cell_firmware::{ModelError, ParamError};
use hal_dynamixel::BusError;

use crate::body::BodyError;
use crate::measure::MetricsError;
use crate::output::{OutputError, TooLarge};

/// A setting of [`DriveConfig`](super::DriveConfig) that cannot work.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// No `--port`.
    #[error("give at least one --port")]
    NoPorts,
    /// More servos than one ID space, or than 16 buses, hold.
    #[error(
        "{0} cells: one ID space holds 253 servos (Dynamixel IDs 0..252); --cells-per-bus \
         spreads up to 4048 over 16 buses, a --port each"
    )]
    TooManyCells(u32),
    /// `--cells-per-bus` and the ports do not match.
    #[error(
        "{cells} cells at --cells-per-bus {per_bus} make {buses} buses: give a --port for each \
         (got {ports}; at most 16 buses)"
    )]
    PortsForBuses {
        /// Servos in the ring.
        cells: u32,
        /// Servos per bus.
        per_bus: u16,
        /// The buses they make.
        buses: usize,
        /// The ports given.
        ports: usize,
    },
    /// Bad model parameters.
    #[error("parameters")]
    Params(#[source] ParamError),
    /// A number outside its bound.
    #[error("{what} must be {bound}, got {value}")]
    OutOfRange {
        /// The flag.
        what: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        bound: &'static str,
    },
    /// A servo ID the ring does not have.
    #[error("{what}: servo {id} does not exist in a ring of {cells} (IDs run 0..{})", cells.saturating_sub(1))]
    NoSuchServo {
        /// Where it was named.
        what: &'static str,
        /// The ID.
        id: u16,
        /// Servos in the ring.
        cells: u32,
    },
    /// A scheduled parameter value the model refuses.
    #[error("after the step {key} = {value}")]
    StepParam {
        /// The parameter.
        key: String,
        /// Its value.
        value: f32,
        /// Why not.
        #[source]
        error: ParamError,
    },
    /// Joint limits that are not min < max within +-3.1 rad.
    #[error("joint limits {min}..{max} rad: need min < max within +-3.1 rad")]
    JointLimits {
        /// The lower limit.
        min: f32,
        /// The upper limit.
        max: f32,
    },
    /// `trace.csv` would pass its size limit.
    #[error(transparent)]
    TooLarge(#[from] TooLarge),
}

/// Why a drive failed or refused to start.
#[derive(Debug, thiserror::Error)]
pub enum DriveError {
    /// A setting that cannot work.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A serial port would not open.
    #[error("cannot open {port}")]
    Open {
        /// The port.
        port: String,
        /// Why.
        #[source]
        error: serialport::Error,
    },
    /// A servo did not do what bring-up asked.
    #[error("{port}: servo {id}: {what}")]
    Servo {
        /// The port.
        port: String,
        /// The servo.
        id: u8,
        /// What was being done.
        what: &'static str,
        /// What the bus said.
        #[source]
        error: BusError,
    },
    /// A write to every servo of a port failed.
    #[error("{port}: {what}")]
    Port {
        /// The port.
        port: String,
        /// What was being written.
        what: &'static str,
        /// What the bus said.
        #[source]
        error: BusError,
    },
    /// A servo of another model answered.
    #[error(
        "{port}: servo {id} has model number {model} ({}), expected {} (XM430-W210)",
        hal_dynamixel::table::model_by_number(*model).map_or("unknown", |m| m.name),
        hal_dynamixel::table::XM430_W210.model_number
    )]
    WrongModel {
        /// The port.
        port: String,
        /// The servo.
        id: u8,
        /// Its model number.
        model: u16,
    },
    /// One ID answered on two ports.
    #[error("servo {id} answers on {first} and on {second}: two servos share an ID")]
    SharedId {
        /// The ID.
        id: u8,
        /// The first port.
        first: String,
        /// The second port.
        second: String,
    },
    /// Servos that never answered.
    #[error(
        "servo(s) {ids:?} did not answer on {ports}: check power, wiring, IDs and the baud \
         rate (docs/hardware.md)"
    )]
    Missing {
        /// Their cells (the IDs on one ID space).
        ids: Vec<usize>,
        /// The ports tried.
        ports: String,
    },
    /// Status Return Level 0: no reads are answered.
    #[error("{port}: Status Return Level 0 means no reads are answered; set it to 1 or 2")]
    NoReplies {
        /// The port.
        port: String,
    },
    /// Servos whose present position could not be read at start.
    #[error("could not read the present position of servo(s) {0:?}")]
    NoPresent(Vec<usize>),
    /// The chemistry refused the state.
    #[error("chemistry")]
    Chemistry(#[source] ModelError),
    /// A scheduled parameter the model refuses.
    #[error("step {key}")]
    Step {
        /// The parameter.
        key: String,
        /// Why not.
        #[source]
        error: ParamError,
    },
    /// The shape reconstruction failed.
    #[error("shape reconstruction")]
    Body(#[source] BodyError),
    /// A sample could not be measured.
    #[error("metrics at t = {t:.3} s")]
    Metrics {
        /// Robot time.
        t: f64,
        /// What was wrong.
        #[source]
        error: MetricsError,
    },
    /// Writing a result failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}
