//! Measuring the ring as motion capture would: from world positions of the
//! cells only.
//!
//!
//! # Conventions
//! Cells are indexed counter-clockwise (CCW); angles are radians, positive CCW,
//! all polar angles are about the centroid (mean of the cell positions).
//!
//! - `omega_ce`: rotation of the cells in the environment, the rate of the
//!   mean unwrapped polar angle of the cells (per cell too, for the std).
//! - `omega_me`: rotation of the lobe pattern in the environment. Method: the
//!   `k`-th Fourier coefficient of the radius-vs-polar-angle profile,
//!   `Z_k = contour integral of r(alpha) e^{-i k alpha} d alpha` (trapezoid
//!   over the polygon's edges, so bunched cells do not bias it). The lobe
//!   tips sit at `alpha = -arg(Z_k)/k (mod 2 pi/k)`; its increments are
//!   unwrapped sample to sample. `k` is the dominant mode of the exterior
//!   angle profile (or fixed by the user).
//! - `omega_mc`: how fast the pattern moves along the chain, from positions:
//!   exterior angles estimated from the positions, their ring mode
//!   `Y_k = sum_i theta_i e^{-i 2 pi k i / N}`, pattern position on the chain
//!   as a ring angle `-arg(Y_k)/k` (2 pi/N per cell), unwrapped, then its rate.
//!   Positive = the pattern moves towards increasing cell index = CCW
//!   relative to the cells.
//! - Frame identity (paper eq. frame_match): `omega_me ~ omega_mc + omega_ce`
//!   (approximate: lobes make the polar angle per cell non-uniform).
//!
//! # Sign of the analytic omega_mc
//! The paper's transport term `v (q[m+1] - q[m-1]) / (2 s)` moves a pattern
//! towards LOWER cell index for `v > 0`, i.e. clockwise relative to
//! CCW-indexed cells. In this module's CCW-positive convention the expected
//! `omega_mc` for `v > 0` is therefore negative: [`omega_mc_analytic`] is
//! `-2 pi v / (N s)` and [`omega_mc_discrete`] is `-v sin(2 pi k/N) / (k s)`.
//! The paper's figures use the opposite sign; the magnitudes are the paper's.

use core::f64::consts::{PI, TAU};

pub mod modes;
pub mod recorder;
pub mod recovery;
pub mod shape;
pub mod smoothing;
#[cfg(test)]
mod testing;
pub mod tracker;

pub use modes::{
    chain_phase, dominant_mode, env_phase, lobe_amplitude_from_angles, lobe_count,
    lobe_count_from_angles, omega_mc_analytic, omega_mc_discrete, ring_mode,
};
pub use recorder::{most_common_lobes, Recorder, RecorderConfig, Rotation, SAMPLE_DT};
pub use shape::{
    centroid, exterior_angles, radius_ratio, regular_polygon, tangential_speeds, turning_distance,
    turning_distance_to_regular, TipValleySpeeds,
};
pub use smoothing::{kernel_width, mean_std, smooth, smooth_paper};
pub use tracker::{Sample, SeriesColumns, Tracker, TrackerConfig, WindowSummary};

/// Errors of the metrics functions.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricsError {
    /// Wrong number of points (expected, got).
    #[error("expected {expected} points, got {got}")]
    LengthMismatch {
        /// The number of points needed.
        expected: usize,
        /// The number of points given.
        got: usize,
    },
    /// Fewer than 3 points.
    #[error("need at least 3 points, got {0}")]
    TooFewPoints(usize),
    /// Time did not increase, or a value is not finite.
    #[error("time must increase and values be finite")]
    BadSample,
}

/// Wrap an angle into `(-pi, pi]`.
#[inline]
pub(crate) fn wrap(a: f64) -> f64 {
    let mut x = a % TAU;
    if x > PI {
        x -= TAU;
    } else if x <= -PI {
        x += TAU;
    }
    x
}
