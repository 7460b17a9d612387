//! Dynamixel Protocol 2.0 for `no_std`: packet codec, streaming decoder,
//! controller-side [`Bus`], servo-side [`Device`],
//! control tables, an in-memory simulated wire and (with `std`) a
//! `serialport` transport.
//!
//! Layers, bottom up: [`packet`] (header, CRC, stuffing, views),
//! [`instruction`] and [`status`] (typed parse/emit), [`decoder`]
//! (streaming, resyncing, packet timeout), [`table`] and [`hardware_error`]
//! (models, items, the fault bits), [`device`] and [`bus`] (the two ends of
//! the wire), [`supervisor`] (keeping a servo through its faults), [`sim`]
//! and `serial` (transports). With the feature `invariants`,
//! `invariants` checks what the Bus guarantees on any reply (shared by the
//! fuzz target and the property tests).
//!
//! ```
//! use core::cell::Cell;
//! use hal_dynamixel::{bus::{Bus, BusConfig}, table::{regs, XM430_W210}};
//! use hal_dynamixel::{Device, DeviceBus, SimPort};
//!
//! let time = Cell::new(0);
//! let mut servos = DeviceBus::<2>::new();
//! servos.push(Device::new(1, &XM430_W210)).unwrap();
//! servos.push(Device::new(2, &XM430_W210)).unwrap();
//! let port = SimPort::new(servos, &time, 4_000_000);
//! let clock = port.clock();
//! let mut bus = Bus::new(port, clock, BusConfig::with_baud(4_000_000));
//!
//! assert_eq!(bus.ping(1)?.model().unwrap().name, "XM430-W210");
//! bus.sync_write(regs::GOAL_POSITION, &[(1, 1000i32), (2, -20)])?;
//! bus.port_mut().set_silent(2, true);
//! let mut goals = [Ok(0i32); 2];
//! bus.fast_sync_read(regs::GOAL_POSITION, &[1, 2], &mut goals)?;
//! assert_eq!(goals, [Ok(1000), Err(hal_dynamixel::BusError::Timeout)]);
//! # Ok::<(), hal_dynamixel::BusError>(())
//! ```
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod bus;
pub mod clock;
pub mod decoder;
pub mod device;
pub mod error;
pub mod hardware_error;
pub mod instruction;
#[cfg(feature = "invariants")]
pub mod invariants;
pub mod packet;
#[cfg(feature = "std")]
pub mod serial;
pub mod sim;
pub mod status;
pub mod supervisor;
pub mod table;

pub use bus::{Bus, BusConfig, PingInfo};
pub use clock::Clock;
pub use decoder::Decoder;
pub use device::{Device, DeviceBus, Reply};
pub use error::{BusError, DecodeError, EncodeError, ErrorByte, ParseError, StatusError};
pub use hardware_error::HardwareErrors;
pub use instruction::Instruction;
pub use packet::{Frame, Packet, BROADCAST_ID};
pub use sim::{SimClock, SimPort, TimeSource};
pub use status::Status;
pub use supervisor::{ServoSupervisor, SupervisorConfig};
pub use table::{ControlTable, ControlTableModel, Item, Reg};
