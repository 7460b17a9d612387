//! What `serve-bus` is asked to serve and the bounds it checks: the
//! servos, their buses, timing and the trace, and why a start fails.

use std::io;
use std::path::PathBuf;

use cell_firmware::params::{CELLS_MIN, DYNAMIXEL_IDS};

use crate::body::{BodyConfig, BodyError};
use crate::jobs::guard::{seconds_in_bound, Guard};
use crate::output::OutputError;
use crate::sim::bus::{BusLayout, MAX_HARDWARE_BUSES};

/// Most servos on one emulated bus (Dynamixel IDs 0..=252): the ring's
/// bound, `cell_firmware::params::DYNAMIXEL_IDS`.
pub(crate) const MAX_SERVOS: usize = DYNAMIXEL_IDS as usize;
/// Longest Return Delay Time, us: the item holds 254 units of 2 us.
pub(crate) const MAX_RETURN_DELAY_US: u16 = 508;
/// Fastest robot time, robot seconds per wall second.
pub(crate) const MAX_TIME_SCALE: f64 = 1000.0;

/// How the emulated hardware is set up.
#[derive(Clone, Debug)]
pub struct ServeConfig {
    /// Number of servos: the ring's cells, in order.
    pub cells: u16,
    /// Two pseudo-terminals: IDs `0..ceil(cells/2)` on the first, the rest
    /// on the second (0-17 and 18-35 for 36 servos, as on the lab robot).
    pub split: bool,
    /// Servos per bus (`--cells-per-bus`): cell i is ID `i % K` on the
    /// pseudo-terminal `i / K` (`sim::bus::BusLayout`), up to
    /// `MAX_HARDWARE_BUSES`. `None`: one ID space, cell i the ID i.
    pub cells_per_bus: Option<u16>,
    /// Return Delay Time written into every servo at power-on, us (rounded
    /// down to the item's 2 us unit; `None` keeps the factory 500 us).
    pub return_delay_us: Option<u32>,
    /// Robot seconds per body step.
    pub physics_dt: f64,
    /// Robot seconds per wall second (1 = real time).
    pub time_scale: f64,
    /// Body mechanics.
    pub body: BodyConfig,
    /// Ignore FAST_SYNC_READ and FAST_BULK_READ, as servos with firmware
    /// older than 45 do (for testing a client's fallback). In this mode a
    /// packet with a bad CRC gets no error status.
    pub no_fast_read: bool,
    /// If set, write `trace.csv` there at the end: one row per body step
    /// (robot time, world positions, joint angles).
    pub out: Option<PathBuf>,
    /// Robot seconds between rows of `trace.csv` (`None`: every body step),
    /// rounded to whole body steps.
    pub trace_every_s: Option<f64>,
    /// Size limit of `trace.csv`, bytes: rows past it are left out (see
    /// [`ServeReport::trace_stopped_at_s`]).
    pub max_output_bytes: u64,
}

impl ServeConfig {
    /// 36 servos on one port, factory return delay, 10 ms body steps, real
    /// time, default body.
    pub fn new(cells: u16) -> Self {
        ServeConfig {
            cells,
            split: false,
            cells_per_bus: None,
            return_delay_us: None,
            physics_dt: 0.01,
            time_scale: 1.0,
            body: BodyConfig::default(),
            no_fast_read: false,
            out: None,
            trace_every_s: None,
            max_output_bytes: Guard::default().max_output_bytes,
        }
    }

    /// Body steps between rows of `trace.csv`.
    pub(super) fn trace_steps(&self) -> u64 {
        self.trace_every_s
            .map_or(1, |s| ((s / self.physics_dt).round() as u64).max(1))
    }

    /// Robot seconds between rows of `trace.csv`.
    pub(crate) fn trace_interval(&self) -> f64 {
        self.trace_steps() as f64 * self.physics_dt
    }

    /// The buses, and each cell's bus and ID.
    pub(super) fn layout(&self) -> Result<(usize, Vec<(usize, u8)>), ServeError> {
        let bad = |what, value: f64, bound| ServeError::OutOfRange { what, value, bound };
        let n = usize::from(self.cells);
        let cells = f64::from(self.cells);
        if n < CELLS_MIN as usize {
            return Err(bad("--cells", cells, "at least 3 servos (a ring)"));
        }
        let Some(per_bus) = self.cells_per_bus else {
            if n > DYNAMIXEL_IDS as usize {
                return Err(bad(
                    "--cells",
                    cells,
                    "3 to 253 servos on one ID space (Dynamixel IDs 0..252); \
                     more over several buses with --cells-per-bus",
                ));
            }
            let first = n.div_ceil(2);
            let bus = |i: usize| usize::from(self.split && i >= first);
            // n <= 253, so the index fits an ID.
            let place = (0..n).map(|i| (bus(i), i as u8)).collect();
            return Ok((if self.split { 2 } else { 1 }, place));
        };
        if self.split {
            return Err(ServeError::SplitAndCellsPerBus);
        }
        let layout = BusLayout::new(n, per_bus).map_err(|_| {
            bad(
                "--cells-per-bus",
                f64::from(per_bus),
                "1 to 253 servos (the IDs 0..252 of one bus)",
            )
        })?;
        if layout.buses() > MAX_HARDWARE_BUSES {
            return Err(bad(
                "--cells",
                cells,
                "on at most 16 buses of --cells-per-bus servos",
            ));
        }
        Ok((layout.buses(), (0..n).map(|i| layout.place(i)).collect()))
    }

    pub(super) fn validate(&self) -> Result<(), ServeError> {
        let bad = |what, value: f64, bound| Err(ServeError::OutOfRange { what, value, bound });
        self.layout()?;
        if let Some(d) = self.return_delay_us {
            if d > u32::from(MAX_RETURN_DELAY_US) {
                return bad(
                    "--return-delay-us",
                    f64::from(d),
                    "at most 508 us (Return Delay Time holds 254 x 2 us)",
                );
            }
        }
        if let Some(every) = self.trace_every_s {
            if let Err(bound) = seconds_in_bound(every, false) {
                return bad("--trace-every", every, bound);
            }
        }
        if !(self.physics_dt.is_finite() && self.physics_dt > 0.0) {
            return bad(
                "the body step",
                self.physics_dt,
                "a positive number of seconds",
            );
        }
        if !(self.time_scale.is_finite()
            && self.time_scale > 0.0
            && self.time_scale <= MAX_TIME_SCALE)
        {
            return bad("--time-scale", self.time_scale, "in (0, 1000]");
        }
        self.body.validate().map_err(ServeError::Body)
    }
}

/// Why the emulated robot could not start or stop cleanly.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// A setting outside its bound.
    #[error("{what} must be {bound}, got {value}")]
    OutOfRange {
        /// The flag.
        what: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        bound: &'static str,
    },
    /// Two layouts of the buses at once.
    #[error("--split and --cells-per-bus each set the buses: give one")]
    SplitAndCellsPerBus,
    /// Bad body settings.
    #[error("body")]
    Body(#[source] BodyError),
    /// The pseudo-terminal or a thread could not be set up.
    #[error("cannot {0}")]
    System(&'static str, #[source] io::Error),
    /// The pseudo-terminal could not be configured.
    #[error("pseudo-terminal")]
    Pty(#[source] serialport::Error),
    /// Writing the trace failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}
