//! What `loopy drive` needs, with its defaults and its checks.

use std::ops::Range;
use std::path::PathBuf;

use cell_firmware::{CellConfig, JointLimits, Params};

use super::error::ConfigError;
use super::schedule::{Change, Step};
use crate::hardware::serve_bus::MAX_TIME_SCALE;
use crate::jobs::guard::{seconds_in_bound, Guard};
use crate::jobs::run::TRACE_DT;
use crate::output::trace::check_trace;
use crate::sim::bus::{BusLayout, MAX_HARDWARE_BUSES};

/// Slowest baud rate: the Dynamixel X series' lowest setting.
pub const BAUD_MIN: u32 = 9_600;
/// Fastest baud rate: the Dynamixel P series' highest setting.
pub const BAUD_MAX: u32 = 10_500_000;
/// Longest control cycle, ms (1 Hz).
pub const CYCLE_MS_MAX: f64 = 1000.0;
/// Largest Profile Velocity, the X series' item range (0.229 rpm units).
pub const PROFILE_VELOCITY_MAX: u32 = 32_767;
/// Widest joint limit, rad: just inside a half turn either way.
pub const JOINT_LIMIT_MAX: f64 = 3.1;
/// Longest extra reply time, us (a second).
pub const MARGIN_US_MAX: u32 = 1_000_000;
/// Most re-reads per cycle.
pub const RETRIES_MAX: u32 = 100;

/// How present positions are read.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantArray,
    strum::EnumMessage,
)]
#[strum(serialize_all = "kebab-case")]
pub enum ReadMode {
    /// FAST_SYNC_READ, falling back to SYNC_READ if the servos never answer it.
    #[strum(message = "FAST_SYNC_READ, SYNC_READ if the servos never answer it.")]
    Auto,
    /// FAST_SYNC_READ only.
    #[strum(message = "FAST_SYNC_READ only.")]
    Fast,
    /// SYNC_READ only.
    #[strum(message = "SYNC_READ only.")]
    Sync,
}

/// What a stop does.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantArray,
    strum::EnumMessage,
)]
#[strum(serialize_all = "kebab-case")]
pub enum OnStop {
    /// Keep torque on: the robot holds its last shape.
    #[strum(message = "Keep torque on: the robot holds its shape.")]
    Hold,
    /// Turn torque off on every servo: the robot goes limp.
    #[strum(message = "Torque off on every servo.")]
    TorqueOff,
}

impl OnStop {
    /// `"hold"` or `"torque-off"` (strum's).
    pub fn name(self) -> &'static str {
        self.into()
    }
}

/// Everything `drive` needs.
#[derive(Clone, Debug)]
pub struct DriveConfig {
    /// Serial ports (e.g. `/dev/ttyUSB0`): on one ID space every ID may be
    /// on any of them; with `cells_per_bus`, port k is bus k.
    pub ports: Vec<String>,
    /// Servos per bus (`--cells-per-bus`): cell i is ID `i % K` on port
    /// `i / K` (`sim::bus::BusLayout`), a port per bus. `None`: one ID
    /// space of at most 253 servos, cell i the ID i.
    pub cells_per_bus: Option<u16>,
    /// Baud rate the servos are set to.
    pub baud: u32,
    /// Model parameters (`params.cells` servos, IDs 0..N-1).
    pub params: Params,
    /// Preset name, for the summary.
    pub preset: String,
    /// Seed of the initial noise.
    pub seed: u64,
    /// Amplitude of the initial noise on q_act and q_inh (`None`: the
    /// cell's default).
    pub noise: Option<f32>,
    /// Robot seconds of chemistry computed before the robot moves (0: start
    /// from the noise; 300: start from the formed 3-lobe pattern).
    pub prerun_s: f64,
    /// Robot seconds to drive after the ramp.
    pub seconds: f64,
    /// Robot seconds per wall second. 1 on hardware; more only against
    /// `serve-bus --time-scale` with the same value.
    pub time_scale: f64,
    /// Shortest wall time of one control cycle, ms (0: as fast as the bus).
    pub cycle_ms: f64,
    /// Robot seconds of the start ramp.
    pub ramp_s: f64,
    /// Servos whose torque is turned off (the paper's actuator failure).
    pub fail: Vec<u16>,
    /// Changes at given robot times, in time order.
    pub schedule: Vec<Step>,
    /// Profile Velocity written to every servo (0.229 rpm units; 0 = none).
    pub profile_velocity: u32,
    /// Joint limits of the goal (also written as the servos' position limits).
    pub limits: JointLimits,
    /// What a stop does.
    pub on_stop: OnStop,
    /// Extra reply time per read: USB latency and scheduling, us.
    pub margin_us: u32,
    /// Reads of the IDs that did not answer, repeated in the same cycle.
    pub retries: u32,
    /// Fast or sync reads.
    pub read: ReadMode,
    /// Output directory (`summary.json`, `trace.csv`, `hardware.json`,
    /// `ring.html`).
    pub out: Option<PathBuf>,
    /// Robot seconds between rows of `trace.csv`.
    pub trace_every_s: f64,
    /// Largest estimated size of `trace.csv`, bytes; it never grows past it.
    pub max_output_bytes: u64,
    /// Print progress lines on stderr.
    pub verbose: bool,
}

impl DriveConfig {
    /// Defaults for the lab robot: 4 Mbaud, hold on stop, 100 Hz cycles,
    /// 3 s ramp, profile velocity 200 (4.8 rad/s), 3 ms margin, one retry.
    pub fn new(ports: Vec<String>, params: Params, preset: &str) -> Self {
        DriveConfig {
            ports,
            cells_per_bus: None,
            baud: 4_000_000,
            params,
            preset: preset.to_string(),
            seed: 1,
            noise: None,
            prerun_s: 0.0,
            seconds: 600.0,
            time_scale: 1.0,
            cycle_ms: 10.0,
            ramp_s: 3.0,
            fail: Vec::new(),
            schedule: Vec::new(),
            profile_velocity: 200,
            limits: JointLimits::default(),
            on_stop: OnStop::Hold,
            margin_us: 3_000,
            retries: 1,
            read: ReadMode::Auto,
            out: None,
            trace_every_s: TRACE_DT,
            max_output_bytes: Guard::default().max_output_bytes,
            verbose: false,
        }
    }

    /// The configuration of cell `id` (seed and noise as set here).
    pub(crate) fn cell_config(&self, id: u32) -> CellConfig {
        let mut c = CellConfig::new(id, self.params);
        c.seed = self.seed;
        if let Some(x) = self.noise {
            c.noise = x;
        }
        c
    }

    /// The cells each port holds, in port order: all of them on each port
    /// on one ID space (every ID may be on any port), else its bus's.
    pub(crate) fn port_cells(&self) -> Vec<Range<usize>> {
        let n = self.params.cells as usize;
        match self.cells_per_bus.and_then(|k| BusLayout::new(n, k).ok()) {
            Some(layout) => (0..self.ports.len()).map(|b| layout.cells_on(b)).collect(),
            None => vec![0..n; self.ports.len()],
        }
    }

    /// Checks every setting; the error says what to change.
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        let n = self.params.cells;
        if self.ports.is_empty() {
            return Err(ConfigError::NoPorts);
        }
        match self.cells_per_bus {
            None if n > cell_firmware::params::DYNAMIXEL_IDS => {
                return Err(ConfigError::TooManyCells(n));
            }
            None => {}
            Some(k) => {
                let layout =
                    BusLayout::new(n as usize, k).map_err(|_| ConfigError::OutOfRange {
                        what: "--cells-per-bus",
                        value: f64::from(k),
                        bound: "1 to 253 servos (the IDs 0..252 of one bus)",
                    })?;
                if layout.buses() != self.ports.len() || layout.buses() > MAX_HARDWARE_BUSES {
                    return Err(ConfigError::PortsForBuses {
                        cells: n,
                        per_bus: k,
                        buses: layout.buses(),
                        ports: self.ports.len(),
                    });
                }
            }
        }
        self.params.validate().map_err(ConfigError::Params)?;
        let durations = [
            ("--seconds", self.seconds, false),
            ("--trace-every", self.trace_every_s, false),
            ("--prerun", self.prerun_s, true),
            ("--ramp", self.ramp_s, true),
        ];
        for (what, value, zero_ok) in durations {
            seconds_in_bound(value, zero_ok).map_err(|bound| ConfigError::OutOfRange {
                what,
                value,
                bound,
            })?;
        }
        if !(self.time_scale.is_finite()
            && self.time_scale > 0.0
            && self.time_scale <= MAX_TIME_SCALE)
        {
            return Err(ConfigError::OutOfRange {
                what: "--time-scale",
                value: self.time_scale,
                bound: "a number > 0 and <= 1000",
            });
        }
        if self.out.is_some() {
            // A row per cycle at most, at least every trace_every_s.
            let rows = (self.seconds / self.trace_every_s).ceil() as u64 + 1;
            check_trace(n as usize, self.trace_every_s, rows, self.max_output_bytes)
                .map_err(ConfigError::TooLarge)?;
        }
        if !(0.0..=CYCLE_MS_MAX).contains(&self.cycle_ms) {
            return Err(ConfigError::OutOfRange {
                what: "--cycle-ms",
                value: self.cycle_ms,
                bound: "from 0 to 1000",
            });
        }
        let whole = [
            (
                "--baud",
                self.baud,
                BAUD_MIN,
                BAUD_MAX,
                "from 9600 to 10500000",
            ),
            (
                "--profile-velocity",
                self.profile_velocity,
                0,
                PROFILE_VELOCITY_MAX,
                "from 0 to 32767",
            ),
            (
                "--margin-us",
                self.margin_us,
                0,
                MARGIN_US_MAX,
                "from 0 to 1000000",
            ),
            ("--retries", self.retries, 0, RETRIES_MAX, "from 0 to 100"),
        ];
        for (what, value, min, max, bound) in whole {
            if !(min..=max).contains(&value) {
                return Err(ConfigError::OutOfRange {
                    what,
                    value: f64::from(value),
                    bound,
                });
            }
        }
        if let Some(noise) = self.noise {
            if !(0.0..=1.0).contains(&noise) {
                return Err(ConfigError::OutOfRange {
                    what: "--noise",
                    value: f64::from(noise),
                    bound: "from 0 to 1",
                });
            }
        }
        let servo = |what, ids: &[u16]| match ids.iter().find(|&&id| u32::from(id) >= n) {
            Some(&id) => Err(ConfigError::NoSuchServo { what, id, cells: n }),
            None => Ok(()),
        };
        servo("--fail", &self.fail)?;
        let mut p = self.params;
        for st in &self.schedule {
            match &st.change {
                Change::Param(k, v) => {
                    let refused = |error| ConfigError::StepParam {
                        key: k.clone(),
                        value: *v,
                        error,
                    };
                    p.set(k, *v).map_err(refused)?;
                    p.validate().map_err(refused)?;
                }
                Change::TorqueOff(ids) | Change::TorqueOn(ids) => servo("--step", ids)?,
            }
        }
        let l = &self.limits;
        if !(l.min_rad < l.max_rad
            && f64::from(l.min_rad) >= -JOINT_LIMIT_MAX
            && f64::from(l.max_rad) <= JOINT_LIMIT_MAX)
        {
            return Err(ConfigError::JointLimits {
                min: l.min_rad,
                max: l.max_rad,
            });
        }
        Ok(())
    }
}
