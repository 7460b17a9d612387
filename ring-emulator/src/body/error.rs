//! Errors of the body model.

use cell_firmware::Bound;

/// Errors of the body model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BodyError {
    /// A configuration value is out of its bound.
    #[error("invalid body config: {field} = {value} must be {bound}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        bound: Bound<f64>,
    },
    /// Fewer than 3 cells.
    #[error("a ring needs at least 3 cells, got {0}")]
    TooFewCells(usize),
    /// A slice passed to [`Body::step`](super::Body::step) has the wrong length.
    #[error("expected {expected} values, got {got}")]
    LengthMismatch {
        /// The number of values needed.
        expected: usize,
        /// The number of values given.
        got: usize,
    },
    /// A goal or dt is NaN or infinite, or dt <= 0.
    #[error("goal or dt is not finite (or dt <= 0)")]
    NonFinite,
    /// The linear system became singular (degenerate shape).
    #[error("degenerate ring shape: singular friction system")]
    Singular,
}
