//! The Loopy host: N `cell_firmware::Cell`s in a ring over simulated serial
//! links, each driving a virtual Dynamixel servo that speaks the real
//! protocol, the ring's body on a simulated floor, the paper's metrics and
//! experiments, and the bridges to real hardware.
//!
//! The modules follow the data flow (see README.md):
//!
//! | module | stage |
//! |---|---|
//! | [`sim`] | the simulated robot: links, virtual servos, the ring in fidelity or fast mode, QEMU cells |
//! | [`body`] | quasi-static body mechanics on the floor |
//! | [`recording`] | recorded motion in: the emulator's trace, Vicon CSV, C3D |
//! | [`measure`] | the paper's metrics from positions, and the one recorder every job uses |
//! | [`jobs`] | run, experiment, morphospace, bench, analyze |
//! | [`hardware`] | serve-bus (the emulated robot on pseudo-terminals) and drive (the real robot) |
//! | [`parse`] | value parsers of flags and schedules (`key=value`, ID lists, numbers in their bounds) |
//! | [`cli`] | the `loopy` command line |
//! | [`output`] | summary, trace, figures, animation, written atomically |
//! | [`bounded`], [`limits`] | the bounded reader of input files, and the longest run: below `sim`, so every stage uses them |
//! | [`world`] | the world around the ring: obstacles, floor patches, slope and light (world.toml) |
//! | [`api`] | the command line's jobs as a library, for the Python module |
//! | [`chain`] | an error with its causes, as the command line prints it |
#![forbid(unsafe_code)]
#![deny(missing_docs)]
pub mod api;
pub mod body;
pub mod bounded;
pub mod chain;
pub mod cli;
pub mod hardware;
pub mod jobs;
pub mod limits;
pub mod measure;
mod nullable;
pub mod output;
pub mod parse;
pub mod recording;
pub mod sim;
pub mod world;
