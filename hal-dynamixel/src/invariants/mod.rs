//! What the controller-side [`Bus`](crate::Bus), the streaming decoder
//! and the [`Device`](crate::Device) guarantee on any input, written once
//! for the fuzz targets (`crates/fuzz-dynamixel`: `bus`, `decoder`,
//! `device`) and the property tests (`tests/props.rs`). Feature
//! `invariants`; never in a board image. [`run_decoder`] and
//! [`run_device`] say theirs.
//!
//! [`run_bus`] reads a script from arbitrary bytes through
//! [`arbitrary::Unstructured`] (integers little-endian, missing bytes read
//! as zero, byte runs cut short at the end): a bus configuration, then requests (PING, READ, WRITE, SYNC_READ,
//! FAST_SYNC_READ, BULK_READ, FAST_BULK_READ, broadcast PING), each
//! answered by a [`ScriptedPort`] with raw bytes or with status packets
//! and fast replies built from the script (valid CRCs, any IDs, error
//! bytes and lengths, noise and truncation around them). It panics when
//! the Bus
//!
//! - panics, or does not return (the port runs dry; time moves while it
//!   waits, so every deadline comes);
//! - fails a call with an error the call cannot have (a request's own
//!   errors are argument errors and `ReplyDisabled`; each reply's are
//!   `Timeout`, `Decode`, `WrongLength` and `Status` naming the ID asked);
//! - returns a value the reply did not carry: a PING's model and firmware,
//!   READ data and each sync or bulk slot's data come from a packet (or
//!   fast-reply slot) of the ID asked, with the length asked and no error
//!   number, whose alert bit is the one the Bus reports for that ID; a
//!   scan's answers are PING replies of IDs in 0..=252;
//! - counts answers that are not its `Ok` slots.

mod bus;
mod decoder;
mod device;
mod script;

pub use bus::{has_status, run_bus, BusRun};
pub use decoder::run_decoder;
pub use device::{check_device, run_device};
pub use script::{reply, ScriptedBus, ScriptedClock, ScriptedPort, Time, REPLY_MAX};
