//! The board-independent parts of the Loopy Cortex-M4F image: the config
//! block the host writes at load time and the tick pacing. Host-testable:
//! `cargo test --lib --target x86_64-unknown-linux-gnu`.
//!
//! The image itself (`src/main.rs`) adds the CMSDK UART drivers, the
//! SysTick clock and the main loop.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod config;
pub mod pacing;
