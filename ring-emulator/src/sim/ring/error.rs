//! Why a ring cannot be built or advanced.

use cell_firmware::{ModelError, ParamError};
use hal_dynamixel::BusError;

use super::light::LightError;
use super::THREADS;
use crate::body::BodyError;
use crate::sim::bus::CellsPerBusError;
use crate::sim::fidelity::{FidelityError, QemuCellError};
use crate::sim::link::LinkError;

/// Why a ring cannot be built or advanced.
#[derive(Debug, thiserror::Error)]
pub enum RingError {
    /// Bad model parameters.
    #[error("parameters")]
    Params(#[source] ParamError),
    /// Bad body mechanics settings, or the body failed.
    #[error("body mechanics")]
    Body(#[source] BodyError),
    /// Bad link settings.
    #[error("neighbour link")]
    Link(#[source] LinkError),
    /// A virtual servo did not come up.
    #[error("servo {id} on bus {bus} did not start")]
    Servo {
        /// The servo's bus.
        bus: usize,
        /// The servo's ID.
        id: u8,
        /// What the bus reported.
        #[source]
        error: BusError,
    },
    /// The ring kernel refused the state.
    #[error("chemistry")]
    Chemistry(#[source] ModelError),
    /// A bus of no servos, or of more than its IDs.
    #[error(transparent)]
    Buses(CellsPerBusError),
    /// A thread count outside [`THREADS`].
    #[error("--threads must be {THREADS}, got {0}")]
    Threads(usize),
    /// The threads of the fidelity engine did not start.
    #[error("fidelity engine")]
    Fidelity(#[source] FidelityError),
    /// A servo baud rate of zero.
    #[error("the servo baud rate must be positive")]
    ZeroServoBaud,
    /// A body step that is not a positive number of seconds.
    #[error("the physics step must be a positive number of seconds, got {0}")]
    PhysicsStep(f64),
    /// A dt below one nanosecond.
    #[error("dt is below one nanosecond")]
    TickTooShort,
    /// A cell named that the ring does not have.
    #[error(
        "{what}: cell {cell} does not exist in a ring of {cells} cells (IDs run 0..{})",
        cells.saturating_sub(1)
    )]
    NoSuchCell {
        /// Where it was named (a flag or a call).
        what: &'static str,
        /// The cell.
        cell: usize,
        /// Cells in the ring.
        cells: usize,
    },
    /// QEMU cells run in lockstep only.
    #[error("QEMU cells run in lockstep; drop --sync free-running")]
    QemuNeedsLockstep,
    /// A QEMU cell failed.
    #[error(transparent)]
    Qemu(QemuCellError),
    /// A QEMU cell keeps the parameters of its config block.
    #[error(
        "QEMU cell {0} keeps the parameters of its config block; a parameter step needs host cells"
    )]
    QemuKeepsParams(usize),
    /// A running ring cannot change its size.
    #[error("a running ring of {from} cells cannot become {to} cells")]
    CellsChanged {
        /// Its size.
        from: u32,
        /// The size asked for.
        to: u32,
    },
    /// dt sets the tick rate and cannot change during a run.
    #[error("dt sets the tick rate and cannot change during a run")]
    DtChanged,
    /// Links exist only in fidelity mode.
    #[error("links exist only in fidelity mode")]
    NoLinks,
    /// A light input refused ([`Ring::set_light`], or QEMU cells in a lit ring).
    #[error(transparent)]
    Light(#[from] LightError),
}
