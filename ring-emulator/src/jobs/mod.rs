//! The jobs: each one drives a source of motion (the emulated ring, a
//! recording) through the measurement and writes the results.
//!
//! | module | job |
//! |---|---|
//! | [`run`] | `loopy run`: the emulated ring for a while |
//! | [`experiment`] | the paper's four experiments, the morphology space |
//! | [`bench`](mod@bench) | `loopy bench`: kernel throughput and real-time factors |
//! | [`bench_scale`] | `loopy bench --scale`: wall time, memory and solver iterations against N |
//! | [`analyze`] | `loopy analyze`: the metrics and figures of a recorded motion |
//! | [`replay`] | `loopy replay`: the body on a goal schedule |
//! | [`sweep`] | `loopy sweep`: many runs from a spec, one table |
//! | [`error`] | the jobs' one error type |
//! | [`guard`] | what keeps a job safe to leave running: its longest time, its output limit |
//! | [`memory`] | what a fast run needs per cell, and the refusal of a ring larger than memory |
//! | `observer` | a run's metrics and trace on a thread beside the ring |

pub mod analyze;
pub mod bench;
pub mod bench_scale;
pub mod error;
pub mod experiment;
pub mod guard;
pub mod memory;
mod observer;
pub mod replay;
pub mod run;
pub mod sweep;
pub mod world_experiment;

pub use error::JobError;
pub use guard::{Guard, Stop, MAX_SECONDS};
