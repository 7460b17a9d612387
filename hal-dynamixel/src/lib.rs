//! Dynamixel Protocol 2.0 for `no_std`: packet codec, streaming decoder,
//! controller-side [`Bus`](bus::Bus), servo-side [`Device`](device::Device),
//! control tables, an in-memory simulated wire and (with `std`) a
//! `serialport` transport.
//!
//! Layers, bottom up: [`packet`] (header, CRC, stuffing, views),
//! [`instruction`] and [`status`] (typed parse/emit), [`decoder`]
//! (streaming, resyncing), [`table`] (models and items), [`device`] and
//! [`bus`] (the two ends of the wire), [`sim`] and `serial` (transports).
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod bus;
pub mod clock;
pub mod decoder;
pub mod device;
pub mod error;
pub mod instruction;
pub mod packet;
#[cfg(feature = "std")]
pub mod serial;
pub mod sim;
pub mod status;
pub mod table;

pub use bus::{Bus, BusConfig, PingInfo};
pub use clock::Clock;
pub use decoder::Decoder;
pub use device::{Device, DeviceBus, Reply};
pub use error::{BusError, DecodeError, EncodeError, ErrorByte, ParseError, StatusError};
pub use instruction::Instruction;
pub use packet::{Frame, Packet, BROADCAST_ID};
pub use sim::{SimClock, SimPort};
pub use status::Status;
pub use table::{ControlTable, ControlTableModel, Item, Reg};
