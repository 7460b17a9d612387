//! The Loopy host emulator (work in progress: see issue 4).
#![forbid(unsafe_code)]
pub mod bench;
pub mod body;
pub mod cli_args;
pub mod experiment;
pub mod hardware;
pub mod link;
pub mod metrics;
pub mod output;
pub mod qemu;
pub mod ring;
pub mod run;
pub mod servo;
pub mod fidelity;
