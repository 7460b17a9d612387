//! The simulated robot: cells over simulated serial links, each driving a
//! virtual servo that speaks the real protocol; the ring in fidelity or fast
//! mode; cells run as firmware in QEMU.
//!
//! | module | holds |
//! |---|---|
//! | [`link`] | one direction of a simulated UART: wire time, latency, seeded faults |
//! | [`servo`] | a virtual XM430-W210 on hal-dynamixel's `SimPort`, driven by the cell's `Bus` |
//! | [`bus`] | which Dynamixel bus (of at most 253 IDs) each cell's servo is on, with which ID |
//! | [`chemistry`] | the whole ring's chemistry in structure-of-arrays form (fast mode, `drive`) |
//! | [`fidelity`] | every cell a `Cell` (or QEMU firmware) with its inboxes and servo |
//! | [`qemu`] | cells as board images in QEMU, over sockets on 127.0.0.1 |
//! | [`ring`] | the ring: either engine, the body, parameter steps, failures, cuts |
//! | [`faults`] | fault schedules (`--fault`), applied to a running ring, and how the ring recovered |

pub mod bus;
pub mod chemistry;
pub mod faults;
pub mod fidelity;
pub mod link;
pub mod qemu;
pub mod ring;
pub mod servo;

pub use chemistry::RingChemistry;
pub use ring::{Mode, QemuSetup, Ring, RingConfig, RingError};
