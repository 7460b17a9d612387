//! The output layer of a run: `summary.json`, `trace.csv` (or
//! `trace.parquet`), PNG figures and
//! the HTML animation, all written through an atomic [`OutputDir`].
//!
//! This module takes plain `f64` data (metres, radians, seconds, rad/s) so
//! that every job can feed it; of the rest of the crate it only serializes
//! the simulator's counters into `summary.json`. The file formats are documented in
//! `ring-emulator/README-output.md`.
//!
//! Sign conventions used throughout: angles and angular velocities are
//! counter-clockwise positive, seen from above with x to the right and y up.
//!
//! A run's output, in outline:
//!
//! ```no_run
//! use ring_emulator::output::{animation, plot, OutputDir, Summary};
//!
//! # fn run(summary: Summary, samples: Vec<(f64, Vec<[f64; 2]>, Vec<f64>)>)
//! #     -> Result<(), Box<dyn std::error::Error>> {
//! // Validate flags first; then open the directory.
//! let mut out = OutputDir::create("out")?;
//! let mut trace = out.trace_writer("trace.csv", 36)?;
//! let caption = summary.physics.describe();
//! let mut anim = animation::Animation::new("36 cells, preset calibrated", caption.clone());
//! for (t, positions, thetas) in &samples {
//!     trace.push(*t, positions, thetas)?;
//!     anim.push(*t, positions, thetas);
//! }
//! trace.finish()?;
//! let omega = plot::OmegaPlot { caption, ..Default::default() }; // + t and series
//! # let omega = plot::OmegaPlot { t: vec![0.0, 1.0], ..omega };
//! plot::omega_png(out.partial_path("omega.png")?, &omega)?;
//! animation::write_html(out.partial_path("animation.html")?, &anim)?;
//! out.write_json("summary.json", &summary)?;
//! out.commit()?; // only now do the files get their real names
//! # Ok(())
//! # }
//! ```

pub mod animation;
pub mod budget;
mod dir;
mod error;
mod float_text;
pub mod goals;
pub mod paths;
pub mod plot;
pub(crate) mod read;
pub mod scene;
pub mod summary;
pub mod trace;
mod trace_file;
pub mod trace_parquet;

pub use budget::TooLarge;
pub use dir::{OutputDir, PARTIAL_SUFFIX, SUMMARY_FILE};
pub use error::OutputError;
pub use goals::{GoalRow, GoalsReader, GoalsWriter};
pub use summary::{
    PhysicsInfo, ServoAlerts, Summary, MODEL_EMULATOR, MODEL_RECORDING, NO_BODY_MODEL,
    SCHEMA_VERSION,
};
// The counters of summary.json, each declared by the stage that counts it.
pub use crate::measure::recovery::FaultOutcome;
pub use crate::sim::chemistry::Chemistry;
pub use crate::sim::link::LinkErrors;
pub use crate::sim::servo::BusErrors;
pub use trace::{read_trace, strip_bom, Trace, TraceCells, TraceFormat, TraceLayout, TraceWriter};
pub use trace_file::TraceFile;
pub use trace_parquet::{read_parquet_trace, ParquetTraceWriter};

#[cfg(test)]
mod tests;
