//! The Loopy cell: the paper's morphogen update, the neighbour wire format and
//! the per-tick state machine of one cell of the ring.
//!
//! The crate does no I/O: bytes from the two neighbour UARTs go in, frames for
//! both neighbours and the joint's goal position come out. The same code runs
//! on the microcontroller, in the host emulator and in QEMU.
//!
//! | module | holds |
//! |---|---|
//! | [`params`] | [`Params`], declared one entry per parameter (its `table.rs`: field, unit, bound, printed value, help text), presets (named by strum), validation (explicit-Euler bounds) |
//! | [`model`] | the update `step` (equations Qad, Qid, Qpd, time_update) and the ring kernel |
//! | [`dispersion`] | linear stability of the rest state per ring mode |
//! | [`light`] | the cell's light reading: its bound, the boards' `LightSensor` trait |
//! | [`angle`] | joint angle, Dynamixel goal ticks, joint limits |
//! | [`wire`] | the neighbour frame: sync word, CRC, Reed-Solomon parity, streaming decoder |
//! | [`bound`] | [`Bound`], the one bound type of every checked number, and its message phrase |
//! | [`band`] | the state band derived from the parameters: what a healthy state holds |
//! | [`cell`] | the tick state machine: lockstep or free-running, timeouts, reboots, self-reset |
//! | [`config`] | the 96-byte board config block (cell ID, parameters, board settings, CRC) |
//! | [`rng`] | a tiny seeded PRNG for the initial noise |
//! | `invariants` | (feature `invariants`) what the decoder and a cell guarantee on any input, checked; shared by the fuzz targets and the property tests |
//!
//! The update uses only `+ - * /` on `f32`, so host and target give
//! bit-identical results. `libm` is used only by [`dispersion`].
//!
//! Features (none in an image): `std` links std; `host-speed` trades flash
//! for speed in [`wire`] (per-position CRC tables, an 88 KiB parity table,
//! forced inlining; the same bytes); `invariants` adds the checks above.
//!
//! A ring of three cells wired through byte buffers:
//!
//! ```
//! use cell_firmware::{Cell, CellConfig, Preset, Side};
//!
//! let p = Preset::Calibrated3Lobes.params(3);
//! let mut cells: Vec<Cell> = (0..3)
//!     .map(|id| Cell::new(CellConfig::new(id, p)).unwrap())
//!     .collect();
//! for _ in 0..11 {
//!     let outs: Vec<_> = cells.iter_mut().map(|c| c.tick()).collect();
//!     for (i, o) in outs.iter().enumerate() {
//!         cells[(i + 2) % 3].receive(Side::Right, o.to_left.as_bytes());
//!         cells[(i + 1) % 3].receive(Side::Left, o.to_right.as_bytes());
//!     }
//! }
//! // Lockstep: the first tick only sends; then one step per tick.
//! assert!(cells.iter().all(|c| c.step_number() == 10));
//! let goal = cells[0].tick().command.ticks; // Dynamixel goal position
//! assert!(goal > 2048); // q_pas + q_act > 0: counter-clockwise
//! ```
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod angle;
pub mod band;
pub mod bound;
pub mod cell;
pub mod config;
pub mod dispersion;
#[cfg(feature = "invariants")]
pub mod invariants;
pub mod light;
pub mod model;
pub mod params;
pub mod rng;
pub mod wire;

pub use angle::{command, joint_angle, ticks_to_rad, AngleCommand, JointLimits};
pub use band::Band;
pub use bound::{Bound, BoundValue, Num};
pub use cell::{
    frames_per_tick, Cell, CellConfig, CellStats, NeighbourStatus, Side, SyncMode, TickOutput,
    WireBuf, UNPLACED_STEP,
};
pub use light::{LightSensor, ReadingError};
pub use model::{rest_state, step, step_ring, ModelError, Morphogens};
pub use params::{ParamError, Params, Preset};
pub use wire::{Flags, Frame, FrameDecoder, WireError, WireStats, MAX_WIRE_LEN};
