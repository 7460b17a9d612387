//! The output layer of a run: `summary.json`, `trace.csv`, PNG figures and
//! the HTML animation, all written through an atomic [`OutputDir`].
//!
//! This module depends on no other module of the crate: it takes plain `f64`
//! data (metres, radians, seconds, rad/s) so that the CLI, the experiments and
//! later tools can all feed it. The file formats are documented in
//! `ring-emulator/README-output.md`.
//!
//! Sign conventions used throughout: angles and angular velocities are
//! counter-clockwise positive, seen from above with x to the right and y up.

pub mod animation;
mod dir;
mod error;
pub mod plot;
pub mod summary;
pub mod trace;

pub use dir::OutputDir;
pub use error::OutputError;
pub use summary::{LinkErrors, PhysicsInfo, Summary, SCHEMA_VERSION};
pub use trace::{read_trace, Trace, TraceWriter};

#[cfg(test)]
mod tests;
