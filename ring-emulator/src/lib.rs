//! The Loopy host emulator (work in progress: see issue 4).
#![forbid(unsafe_code)]
pub mod link;
pub mod body;
pub mod metrics;
pub mod output;
pub mod servo;
pub mod ring;
pub mod cli_args;
pub mod run;
pub mod bench;
