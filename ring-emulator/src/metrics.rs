//! The paper's metrics, computed from world positions of the cells only (as a
//! motion-capture system would see them).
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

// Index loops read best in this numeric code; `!(x > 0.0)` deliberately
// catches NaN.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use core::f64::consts::{PI, TAU};
use nalgebra::Point2;
use std::collections::VecDeque;

/// Errors of the metrics functions.
#[derive(Debug, Clone, PartialEq)]
pub enum MetricsError {
    /// Wrong number of points (expected, got).
    LengthMismatch { expected: usize, got: usize },
    /// Fewer than 3 points.
    TooFewPoints(usize),
    /// Time did not increase, or a value is not finite.
    BadSample,
}

impl core::fmt::Display for MetricsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            MetricsError::LengthMismatch { expected, got } => {
                write!(f, "expected {expected} points, got {got}")
            }
            MetricsError::TooFewPoints(n) => write!(f, "need at least 3 points, got {n}"),
            MetricsError::BadSample => write!(f, "time must increase and values be finite"),
        }
    }
}

impl std::error::Error for MetricsError {}

/// Wrap an angle into `(-pi, pi]`.
#[inline]
pub fn wrap(a: f64) -> f64 {
    let mut x = a % TAU;
    if x > PI {
        x -= TAU;
    } else if x <= -PI {
        x += TAU;
    }
    x
}

/// Paper's continuum pattern speed along the chain in our CCW-positive
/// convention: `-2 pi v / (N s)` rad per time unit (see the module docs on
/// the sign). `s` = cell length in the units of `v`.
pub fn omega_mc_analytic(v: f64, n: usize, s: f64) -> f64 {
    -TAU * v / (n as f64 * s)
}

/// Phase speed of ring mode `k` under the central-difference transport term,
/// in our CCW-positive convention: `-v sin(2 pi k / N) / (k s)`.
/// (4.5 % slower than [`omega_mc_analytic`] for k = 3, N = 36.)
pub fn omega_mc_discrete(v: f64, n: usize, s: f64, k: usize) -> f64 {
    let k = k.max(1) as f64;
    -v * (TAU * k / n as f64).sin() / (k * s)
}

/// Centroid (mean) of the points.
pub fn centroid(pts: &[Point2<f64>]) -> Point2<f64> {
    let n = pts.len().max(1) as f64;
    let (x, y) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.x, a.1 + p.y));
    Point2::new(x / n, y / n)
}

/// Exterior (turning) angles at each vertex of a closed CCW polygon, each in
/// `(-pi, pi]`: `out[i]` is the turn from edge `i-1 -> i` to edge `i -> i+1`.
pub fn exterior_angles(pts: &[Point2<f64>], out: &mut [f64]) {
    let n = pts.len();
    for i in 0..n {
        let a = pts[(i + n - 1) % n];
        let b = pts[i];
        let c = pts[(i + 1) % n];
        let u = b - a;
        let v = c - b;
        out[i] = (u.x * v.y - u.y * v.x).atan2(u.x * v.x + u.y * v.y);
    }
}

/// Ring Fourier coefficient `Y_k = sum_i x_i e^{-i 2 pi k i / N}` as (re, im).
pub fn ring_mode(x: &[f64], k: usize) -> (f64, f64) {
    let n = x.len();
    let (mut re, mut im) = (0.0, 0.0);
    for (i, v) in x.iter().enumerate() {
        let a = TAU * ((k * i) % n) as f64 / n as f64;
        let (s, c) = a.sin_cos();
        re += v * c;
        im -= v * s;
    }
    (re, im)
}

/// Dominant ring mode `k` in `1..=N/2` of a profile (largest `|Y_k|`), or 0
/// if the profile is flat (peak-to-peak below 1e-6).
pub fn dominant_mode(x: &[f64]) -> usize {
    let n = x.len();
    let (lo, hi) = x
        .iter()
        .fold((f64::MAX, f64::MIN), |a, v| (a.0.min(*v), a.1.max(*v)));
    if n < 3 || !(hi - lo > 1e-6) {
        return 0;
    }
    let mut best = (0, 0.0);
    for k in 1..=n / 2 {
        let (re, im) = ring_mode(x, k);
        let m = re * re + im * im;
        if m > best.1 {
            best = (k, m);
        }
    }
    best.0
}

/// Position of the mode-`k` pattern along the chain as a ring angle
/// (2 pi/N per cell, towards increasing index), in `(-pi/k, pi/k]`:
/// `-arg(Y_k) / k`. For `x_i = a cos(2 pi k (i - m)/N)` this is `2 pi m / N`.
pub fn chain_phase(x: &[f64], k: usize) -> f64 {
    let (re, im) = ring_mode(x, k);
    -im.atan2(re) / k.max(1) as f64
}

/// `Z_k = contour integral of r(alpha) e^{-i k alpha} d alpha` of the polygon
/// about `c` (trapezoid per edge), as (re, im).
fn radius_mode(pts: &[Point2<f64>], c: Point2<f64>, k: usize) -> (f64, f64) {
    let n = pts.len();
    let kf = k as f64;
    let (mut re, mut im) = (0.0, 0.0);
    let d0 = pts[0] - c;
    let (mut r_prev, mut a_prev) = (d0.norm(), d0.y.atan2(d0.x));
    for i in 1..=n {
        let d = pts[i % n] - c;
        let (r, a) = (d.norm(), d.y.atan2(d.x));
        let da = wrap(a - a_prev);
        let am = a_prev + 0.5 * da;
        let rm = 0.5 * (r + r_prev);
        let (s, co) = (kf * am).sin_cos();
        re += rm * co * da;
        im -= rm * s * da;
        r_prev = r;
        a_prev = a;
    }
    (re, im)
}

/// [`ring_mode`] with a twiddle table `cos/sin(2 pi m / N)`.
fn ring_mode_tw(x: &[f64], k: usize, c: &[f64], s: &[f64]) -> (f64, f64) {
    let n = x.len();
    let (mut re, mut im) = (0.0, 0.0);
    let mut m = 0;
    for v in x {
        re += v * c[m];
        im -= v * s[m];
        m += k;
        if m >= n {
            m -= n;
        }
    }
    (re, im)
}

/// [`dominant_mode`] with a twiddle table.
fn dominant_mode_tw(x: &[f64], c: &[f64], s: &[f64]) -> usize {
    let n = x.len();
    let (lo, hi) = x
        .iter()
        .fold((f64::MAX, f64::MIN), |a, v| (a.0.min(*v), a.1.max(*v)));
    if n < 3 || !(hi - lo > 1e-6) {
        return 0;
    }
    let mut best = (0, 0.0);
    for k in 1..=n / 2 {
        let (re, im) = ring_mode_tw(x, k % n, c, s);
        let m = re * re + im * im;
        if m > best.1 {
            best = (k, m);
        }
    }
    best.0
}

/// [`radius_mode`] from the radii and polar angles of the vertices.
fn radius_mode_pa(r: &[f64], a: &[f64], k: usize) -> (f64, f64) {
    let n = r.len();
    let kf = k as f64;
    let (mut re, mut im) = (0.0, 0.0);
    for i in 0..n {
        let j = if i + 1 == n { 0 } else { i + 1 };
        let da = wrap(a[j] - a[i]);
        let am = a[i] + 0.5 * da;
        let rm = 0.5 * (r[i] + r[j]);
        let (sn, co) = (kf * am).sin_cos();
        re += rm * co * da;
        im -= rm * sn * da;
    }
    (re, im)
}

/// Polar angle of the mode-`k` lobe tips in the environment, in
/// `(-pi/k, pi/k]` (one of the `k` tips): `-arg(Z_k)/k`.
pub fn env_phase(pts: &[Point2<f64>], k: usize) -> f64 {
    let (re, im) = radius_mode(pts, centroid(pts), k.max(1));
    -im.atan2(re) / k.max(1) as f64
}

/// Number of lobes: the cyclic local maxima of the exterior-angle profile
/// whose prominence is at least 20 % of the profile's peak-to-peak range.
/// A profile flatter than 1e-3 rad peak-to-peak (a circle) has 0 lobes.
pub fn lobe_count_from_angles(theta: &[f64]) -> usize {
    let n = theta.len();
    if n < 3 {
        return 0;
    }
    let (lo, hi) = theta
        .iter()
        .fold((f64::MAX, f64::MIN), |a, v| (a.0.min(*v), a.1.max(*v)));
    let range = hi - lo;
    if !(range > 1e-3) {
        return 0;
    }
    let min_prom = 0.2 * range;
    let mut count = 0;
    for i in 0..n {
        let v = theta[i];
        let prev = theta[(i + n - 1) % n];
        let next = theta[(i + 1) % n];
        if !(v > prev && v >= next) {
            continue;
        }
        // Walk each way until a strictly higher value (or all the way round),
        // tracking the lowest value passed.
        let mut min_l = v;
        let mut min_r = v;
        let mut higher_l = false;
        let mut higher_r = false;
        for s in 1..n {
            let x = theta[(i + n - s) % n];
            if x > v {
                higher_l = true;
                break;
            }
            min_l = min_l.min(x);
        }
        for s in 1..n {
            let x = theta[(i + s) % n];
            if x > v {
                higher_r = true;
                break;
            }
            min_r = min_r.min(x);
        }
        let prom = if higher_l || higher_r {
            v - min_l.max(min_r)
        } else {
            v - lo
        };
        if prom >= min_prom {
            count += 1;
        }
    }
    count
}

/// Number of lobes of a ring from its cell positions (see
/// [`lobe_count_from_angles`]).
pub fn lobe_count(pts: &[Point2<f64>]) -> usize {
    let mut th = vec![0.0; pts.len()];
    exterior_angles(pts, &mut th);
    lobe_count_from_angles(&th)
}

/// Lobe amplitude: RMS of `theta_i - 2 pi / N` over the exterior angles (rad).
pub fn lobe_amplitude_from_angles(theta: &[f64]) -> f64 {
    let n = theta.len() as f64;
    let m = TAU / n;
    (theta.iter().map(|t| (t - m) * (t - m)).sum::<f64>() / n).sqrt()
}

/// Ratio of the largest to the smallest cell distance from the centroid
/// (1 for a regular polygon).
pub fn radius_ratio(pts: &[Point2<f64>]) -> f64 {
    let c = centroid(pts);
    let (lo, hi) = pts.iter().fold((f64::MAX, 0.0f64), |a, p| {
        let r = (p - c).norm();
        (a.0.min(r), a.1.max(r))
    });
    hi / lo
}

/// Tangential speed of each cell between two samples `dt` apart: the
/// component of its velocity relative to the centroid, perpendicular to the
/// centroid radius, positive CCW (m/s). Uses mid-interval geometry.
pub fn tangential_speeds(prev: &[Point2<f64>], cur: &[Point2<f64>], dt: f64, out: &mut [f64]) {
    let c0 = centroid(prev);
    let c1 = centroid(cur);
    for i in 0..cur.len() {
        let r0 = prev[i] - c0;
        let r1 = cur[i] - c1;
        let rm = 0.5 * (r0 + r1);
        let v = (r1 - r0) / dt;
        let len = rm.norm();
        out[i] = if len > 0.0 {
            (rm.x * v.y - rm.y * v.x) / len
        } else {
            0.0
        };
    }
}

/// Unwrapped headings of the edges `i -> i+1` of a closed polygon, starting
/// at edge 0's heading and increasing by the exterior angles.
fn headings(pts: &[Point2<f64>], out: &mut [f64]) {
    let n = pts.len();
    let d = pts[1 % n] - pts[0];
    let mut h = d.y.atan2(d.x);
    out[0] = h;
    for i in 1..n {
        let u = pts[i] - pts[i - 1];
        let v = pts[(i + 1) % n] - pts[i];
        h += (u.x * v.y - u.y * v.x).atan2(u.x * v.x + u.y * v.y);
        out[i] = h;
    }
}

/// Vertices of a regular CCW N-gon with unit sides (the default reference).
pub fn regular_polygon(n: usize) -> Vec<Point2<f64>> {
    let r = 0.5 / (PI / n as f64).sin();
    (0..n)
        .map(|i| {
            let a = TAU * i as f64 / n as f64;
            Point2::new(r * a.cos(), r * a.sin())
        })
        .collect()
}

/// Turning distance (Arkin et al. 1991) between two closed CCW polygons with
/// the same number of vertices and equal edge lengths (as the ring's links
/// are): arc length is the edge index over N (perimeter scaled to 1), the
/// turning function `Theta(s)` is the edge heading, and
/// `d^2 = min over shifts r = 0..N-1 and rotations of integral (Theta_A(s + r/N) - Theta_B(s) - rot)^2 ds`,
/// where the optimal rotation is `theta*(t)` of physics.md, so the bracket is
/// the variance of the heading differences. Returns `d` (rad). Invariant to
/// rotation, translation, scale and start index; 0 for identical shapes.
pub fn turning_distance(a: &[Point2<f64>], b: &[Point2<f64>]) -> Result<f64, MetricsError> {
    let n = a.len();
    if n < 3 {
        return Err(MetricsError::TooFewPoints(n));
    }
    if b.len() != n {
        return Err(MetricsError::LengthMismatch {
            expected: n,
            got: b.len(),
        });
    }
    let mut ha = vec![0.0; n];
    let mut hb = vec![0.0; n];
    headings(a, &mut ha);
    headings(b, &mut hb);
    let wind_a = ha[n - 1] - ha[0] + {
        let u = a[0] - a[n - 1];
        let v = a[1] - a[0];
        (u.x * v.y - u.y * v.x).atan2(u.x * v.x + u.y * v.y)
    };
    let nf = n as f64;
    let mut best = f64::MAX;
    for r in 0..n {
        // Two passes: mean, then variance (no cancellation).
        let diff = |j: usize| {
            let idx = j + r;
            let h = if idx >= n {
                ha[idx - n] + wind_a
            } else {
                ha[idx]
            };
            h - hb[j]
        };
        let mean = (0..n).map(diff).sum::<f64>() / nf;
        let var = (0..n).map(|j| (diff(j) - mean).powi(2)).sum::<f64>() / nf;
        best = best.min(var);
    }
    Ok(best.sqrt())
}

/// Turning distance against the regular N-gon.
pub fn turning_distance_to_regular(a: &[Point2<f64>]) -> Result<f64, MetricsError> {
    turning_distance(a, &regular_polygon(a.len()))
}

/// Width (odd, >= 1) of the paper's centred rectangular kernel covering
/// `fraction` of a window of `len` samples: `round(fraction * len)`, made odd
/// by adding one if even.
pub fn kernel_width(len: usize, fraction: f64) -> usize {
    let w = ((fraction * len as f64).round() as usize).max(1);
    if w % 2 == 1 {
        w
    } else {
        w + 1
    }
}

/// Centred moving average with an odd window `width = 2h + 1` (even widths
/// are rounded up). At the ends the window shrinks symmetrically (half-width
/// `min(h, i, len - 1 - i)`), so it stays centred: constants and linear
/// trends are preserved exactly, the end samples are less smoothed.
pub fn smooth(values: &[f64], width: usize) -> Vec<f64> {
    let n = values.len();
    let h = width.max(1) / 2;
    let mut pre = Vec::with_capacity(n + 1);
    pre.push(0.0);
    let mut acc = 0.0;
    for v in values {
        acc += v;
        pre.push(acc);
    }
    (0..n)
        .map(|i| {
            let hi = h.min(i).min(n - 1 - i);
            (pre[i + hi + 1] - pre[i - hi]) / (2 * hi + 1) as f64
        })
        .collect()
}

/// The paper's smoothing: [`smooth`] with a kernel covering 5 % of the window.
pub fn smooth_paper(values: &[f64]) -> Vec<f64> {
    smooth(values, kernel_width(values.len(), 0.05))
}

/// Mean and (population) standard deviation.
pub fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len().max(1) as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n;
    (m, v.sqrt())
}

/// Configuration of a [`Tracker`].
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerConfig {
    /// Lobe mode `k` for omega_me and omega_mc; `None` = the dominant mode of
    /// the exterior angles at each sample.
    pub mode: Option<usize>,
    /// How many samples to retain for [`Tracker::series`] (oldest dropped);
    /// 0 keeps none. Default 65 536 (about 7 MB).
    pub capacity: usize,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            mode: None,
            capacity: 1 << 16,
        }
    }
}

/// One sample of the tracker: rates over the interval ending at `t`, and the
/// cumulative unwrapped angles since the first sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    pub t: f64,
    /// Mean over cells of the polar-angle rate (rad/s).
    pub omega_ce: f64,
    /// Std across cells of the polar-angle rate (rad/s).
    pub omega_ce_std: f64,
    pub omega_me: f64,
    pub omega_mc: f64,
    /// Cumulative mean cell rotation since the first sample (rad).
    pub angle_ce: f64,
    /// Cumulative pattern rotation in the environment (rad).
    pub angle_me: f64,
    /// Cumulative pattern travel along the chain (ring angle, rad).
    pub angle_mc: f64,
    /// Mode used for the pattern phases (0 if flat: no pattern rotation).
    pub mode: usize,
    /// Lobe count at `t`.
    pub lobes: usize,
    /// Lobe amplitude (RMS exterior-angle deviation) at `t`.
    pub amplitude: f64,
}

/// Means over a window (from [`Tracker::start_window`] to the last sample).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WindowSummary {
    pub t0: f64,
    pub t1: f64,
    /// Mean cell rotation rate: mean over cells of (total rotation / time).
    pub omega_ce: f64,
    /// Std across cells of each cell's mean rotation rate.
    pub omega_ce_std: f64,
    pub omega_me: f64,
    pub omega_mc: f64,
}

impl WindowSummary {
    /// Residual of the paper's frame identity, `omega_me - (omega_mc + omega_ce)`
    /// (not exactly 0 for large lobes: cells are unevenly spread in angle).
    pub fn frame_residual(&self) -> f64 {
        self.omega_me - (self.omega_mc + self.omega_ce)
    }
}

/// The retained samples as columns, for plots and smoothing.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SeriesColumns {
    pub t: Vec<f64>,
    pub omega_ce: Vec<f64>,
    pub omega_ce_std: Vec<f64>,
    pub omega_me: Vec<f64>,
    pub omega_mc: Vec<f64>,
}

impl SeriesColumns {
    /// Each rate column smoothed with the paper's centred rectangular kernel
    /// covering `fraction` of the series (0.05 in the paper), see [`smooth`].
    pub fn smoothed(&self, fraction: f64) -> SeriesColumns {
        let w = kernel_width(self.t.len(), fraction);
        SeriesColumns {
            t: self.t.clone(),
            omega_ce: smooth(&self.omega_ce, w),
            omega_ce_std: smooth(&self.omega_ce_std, w),
            omega_me: smooth(&self.omega_me, w),
            omega_mc: smooth(&self.omega_mc, w),
        }
    }
}

/// The mode `k` of a sample with its chain and radius coefficients.
type ModeCache = (usize, (f64, f64), (f64, f64));

/// Feeds on `(t, positions)` sample by sample, unwraps the angles and
/// produces time series of the three omegas and window means.
///
/// Memory: O(N) for the state, plus `capacity` retained [`Sample`]s (about
/// 100 bytes each). Cost: about 2.6 us per [`Tracker::push`] for N = 36
/// (mostly the 2N `atan2` of the polar and exterior angles). Sampling must be fine enough that a cell's polar angle
/// changes by less than pi and the pattern by less than pi/k between samples.
#[derive(Debug, Clone)]
pub struct Tracker {
    n: usize,
    cfg: TrackerConfig,
    count: u64,
    prev_t: f64,
    prev_theta: Vec<f64>,
    prev_r: Vec<f64>,
    cur_r: Vec<f64>,
    cur_angle: Vec<f64>,
    tw_cos: Vec<f64>,
    tw_sin: Vec<f64>,
    cache: Option<ModeCache>,
    theta: Vec<f64>,
    cell_prev_angle: Vec<f64>,
    cell_angle: Vec<f64>,
    rates: Vec<f64>,
    angle_me: f64,
    angle_mc: f64,
    win_t0: f64,
    win_cells: Vec<f64>,
    win_me: f64,
    win_mc: f64,
    series: VecDeque<Sample>,
    last: Sample,
}

impl Tracker {
    /// A tracker for `n >= 3` cells.
    pub fn new(n: usize, cfg: TrackerConfig) -> Result<Tracker, MetricsError> {
        if n < 3 {
            return Err(MetricsError::TooFewPoints(n));
        }
        Ok(Tracker {
            n,
            series: VecDeque::with_capacity(cfg.capacity.min(1 << 16)),
            cfg,
            count: 0,
            prev_t: 0.0,
            prev_theta: vec![0.0; n],
            prev_r: vec![0.0; n],
            cur_r: vec![0.0; n],
            cur_angle: vec![0.0; n],
            tw_cos: (0..n).map(|m| (TAU * m as f64 / n as f64).cos()).collect(),
            tw_sin: (0..n).map(|m| (TAU * m as f64 / n as f64).sin()).collect(),
            cache: None,
            theta: vec![0.0; n],
            cell_prev_angle: vec![0.0; n],
            cell_angle: vec![0.0; n],
            rates: vec![0.0; n],
            angle_me: 0.0,
            angle_mc: 0.0,
            win_t0: 0.0,
            win_cells: vec![0.0; n],
            win_me: 0.0,
            win_mc: 0.0,
            last: Sample::default(),
        })
    }

    /// Add a sample. Returns `None` for the first sample (no rate yet), the
    /// new [`Sample`] afterwards. `t` must increase strictly.
    pub fn push(&mut self, t: f64, pts: &[Point2<f64>]) -> Result<Option<Sample>, MetricsError> {
        let n = self.n;
        if pts.len() != n {
            return Err(MetricsError::LengthMismatch {
                expected: n,
                got: pts.len(),
            });
        }
        if !t.is_finite() || pts.iter().any(|p| !(p.x.is_finite() && p.y.is_finite())) {
            return Err(MetricsError::BadSample);
        }
        if self.count > 0 && !(t > self.prev_t) {
            return Err(MetricsError::BadSample);
        }
        let c = centroid(pts);
        exterior_angles(pts, &mut self.theta);
        let lobes = lobe_count_from_angles(&self.theta);
        let amplitude = lobe_amplitude_from_angles(&self.theta);
        for i in 0..n {
            let d = pts[i] - c;
            self.cur_angle[i] = d.y.atan2(d.x);
            self.cur_r[i] = d.norm();
        }
        if self.count == 0 {
            self.cell_prev_angle.copy_from_slice(&self.cur_angle);
            self.prev_r.copy_from_slice(&self.cur_r);
            self.prev_theta.copy_from_slice(&self.theta);
            self.cache = None;
            self.prev_t = t;
            self.win_t0 = t;
            self.count = 1;
            self.last = Sample {
                t,
                lobes,
                amplitude,
                ..Default::default()
            };
            return Ok(None);
        }
        let dt = t - self.prev_t;
        for i in 0..n {
            let da = wrap(self.cur_angle[i] - self.cell_prev_angle[i]);
            self.cell_angle[i] += da;
            self.rates[i] = da / dt;
        }
        let (ce, ce_std) = mean_std(&self.rates);
        let k = self
            .cfg
            .mode
            .unwrap_or_else(|| dominant_mode_tw(&self.theta, &self.tw_cos, &self.tw_sin));
        let (mut dme, mut dmc) = (0.0, 0.0);
        if k > 0 {
            let kf = k as f64;
            let y1 = ring_mode_tw(&self.theta, k, &self.tw_cos, &self.tw_sin);
            let z1 = radius_mode_pa(&self.cur_r, &self.cur_angle, k);
            // The previous sample's modes, cached when it used the same k.
            let (y0, z0) = match self.cache {
                Some((kc, y0, z0)) if kc == k => (y0, z0),
                _ => (
                    ring_mode_tw(&self.prev_theta, k, &self.tw_cos, &self.tw_sin),
                    radius_mode_pa(&self.prev_r, &self.cell_prev_angle, k),
                ),
            };
            // Chain phase, if the pattern is not flat.
            let floor = 1e-9 * n as f64;
            if y1.0.hypot(y1.1) > floor && y0.0.hypot(y0.1) > floor {
                dmc = -wrap(y1.1.atan2(y1.0) - y0.1.atan2(y0.0)) / kf;
            }
            let scale = self.cur_r[0].max(1e-300);
            if z1.0.hypot(z1.1) > 1e-9 * scale && z0.0.hypot(z0.1) > 1e-9 * scale {
                dme = -wrap(z1.1.atan2(z1.0) - z0.1.atan2(z0.0)) / kf;
            }
            self.cache = Some((k, y1, z1));
        } else {
            self.cache = None;
        }
        self.angle_me += dme;
        self.angle_mc += dmc;
        self.cell_prev_angle.copy_from_slice(&self.cur_angle);
        self.prev_r.copy_from_slice(&self.cur_r);
        self.prev_theta.copy_from_slice(&self.theta);
        self.prev_t = t;
        self.count += 1;
        let s = Sample {
            t,
            omega_ce: ce,
            omega_ce_std: ce_std,
            omega_me: dme / dt,
            omega_mc: dmc / dt,
            angle_ce: self.cell_angle.iter().sum::<f64>() / n as f64,
            angle_me: self.angle_me,
            angle_mc: self.angle_mc,
            mode: k,
            lobes,
            amplitude,
        };
        if self.cfg.capacity > 0 {
            if self.series.len() == self.cfg.capacity {
                self.series.pop_front();
            }
            self.series.push_back(s);
        }
        self.last = s;
        Ok(Some(s))
    }

    /// The retained samples (at most `capacity`, oldest first).
    pub fn series(&self) -> impl Iterator<Item = &Sample> + '_ {
        self.series.iter()
    }

    /// The retained samples as columns (allocates; for output at the end).
    pub fn columns(&self) -> SeriesColumns {
        let mut c = SeriesColumns::default();
        for s in &self.series {
            c.t.push(s.t);
            c.omega_ce.push(s.omega_ce);
            c.omega_ce_std.push(s.omega_ce_std);
            c.omega_me.push(s.omega_me);
            c.omega_mc.push(s.omega_mc);
        }
        c
    }

    /// The latest sample (rates are 0 until the second sample).
    pub fn last(&self) -> Sample {
        self.last
    }

    /// Cumulative unwrapped polar angle of each cell since the first sample.
    pub fn cell_angles(&self) -> &[f64] {
        &self.cell_angle
    }

    /// Start a new averaging window at the latest sample.
    pub fn start_window(&mut self) {
        self.win_t0 = self.prev_t;
        self.win_cells.copy_from_slice(&self.cell_angle);
        self.win_me = self.angle_me;
        self.win_mc = self.angle_mc;
    }

    /// Means from the window start (the first sample, or the last
    /// [`Tracker::start_window`]) to the latest sample, from the unwrapped
    /// angles (exact, no smoothing needed). `None` if the window is empty.
    pub fn window_summary(&self) -> Option<WindowSummary> {
        let span = self.prev_t - self.win_t0;
        if self.count < 2 || !(span > 0.0) {
            return None;
        }
        let n = self.n as f64;
        let rate = |i: usize| (self.cell_angle[i] - self.win_cells[i]) / span;
        let m = (0..self.n).map(rate).sum::<f64>() / n;
        let var = (0..self.n).map(|i| (rate(i) - m).powi(2)).sum::<f64>() / n;
        Some(WindowSummary {
            t0: self.win_t0,
            t1: self.prev_t,
            omega_ce: m,
            omega_ce_std: var.sqrt(),
            omega_me: (self.angle_me - self.win_me) / span,
            omega_mc: (self.angle_mc - self.win_mc) / span,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed star-shaped polygon: cell i at polar angle 2 pi i/N + rot,
    /// radius 1 + a cos(k (alpha - tip)).
    fn lobed(n: usize, k: usize, a: f64, tip: f64, rot: f64) -> Vec<Point2<f64>> {
        (0..n)
            .map(|i| {
                let al = TAU * i as f64 / n as f64 + rot;
                let r = 1.0 + a * (k as f64 * (al - tip)).cos();
                Point2::new(r * al.cos(), r * al.sin())
            })
            .collect()
    }

    fn rotate(p: &[Point2<f64>], ang: f64, scale: f64, dx: f64) -> Vec<Point2<f64>> {
        let (s, c) = ang.sin_cos();
        p.iter()
            .map(|q| {
                Point2::new(
                    scale * (c * q.x - s * q.y) + dx,
                    scale * (s * q.x + c * q.y) - dx,
                )
            })
            .collect()
    }

    #[test]
    fn analytic_signs_and_ratio() {
        let a = omega_mc_analytic(1.0, 36, 1.0);
        let d = omega_mc_discrete(1.0, 36, 1.0, 3);
        assert!(a < 0.0 && d < 0.0);
        assert!((a + TAU / 36.0).abs() < 1e-15);
        assert!(((d / a) - (1.0 - 0.0452)).abs() < 1e-3, "{}", d / a);
        assert!(omega_mc_analytic(-1.0, 36, 1.0) > 0.0);
    }

    #[test]
    fn rigid_rotation_gives_omega_ce_and_me() {
        let n = 36;
        let base = lobed(n, 3, 0.3, 0.2, 0.0);
        let w = 0.37;
        let mut tr = Tracker::new(n, TrackerConfig::default()).unwrap();
        let dt = 0.05;
        for s in 0..400 {
            let t = s as f64 * dt;
            tr.push(t, &rotate(&base, w * t, 1.0, 0.3)).unwrap();
        }
        let last = tr.last();
        assert_eq!(last.mode, 3);
        assert!((last.omega_ce - w).abs() < 1e-9);
        assert!(last.omega_ce_std < 1e-9);
        assert!((last.omega_me - w).abs() < 1e-9, "{}", last.omega_me);
        assert!(last.omega_mc.abs() < 1e-9);
        let s = tr.window_summary().unwrap();
        assert!((s.omega_ce - w).abs() < 1e-9 && (s.omega_me - w).abs() < 1e-9);
        assert!(s.frame_residual().abs() < 1e-9);
        let cols = tr.columns().smoothed(0.05);
        assert_eq!(cols.t.len(), 399);
        assert!(cols.omega_ce.iter().all(|v| (v - w).abs() < 1e-9));
        assert!(s.omega_mc.abs() < 1e-9 && s.omega_ce_std < 1e-9, "{s:?}");
        // Total rotation exceeds a full turn: unwrapping works.
        assert!(last.angle_ce > TAU);
    }

    #[test]
    fn pattern_shift_along_chain_gives_omega_mc() {
        // Exterior angles theta_i = 2 pi/N + a cos(2 pi k (i - m(t))/N): the
        // pattern moves towards increasing index at dm/dt cells per second.
        let n = 36;
        let k = 4;
        let rate = 0.8; // cells per second
        let mut tr = Tracker::new(n, TrackerConfig::default()).unwrap();
        let dt = 0.1;
        let mut th = vec![0.0; n];
        for s in 0..200 {
            let t = s as f64 * dt;
            for (i, v) in th.iter_mut().enumerate() {
                *v = TAU / n as f64
                    + 0.2 * (TAU * k as f64 * (i as f64 - rate * t) / n as f64).cos();
            }
            // Positions of the (not exactly closed) chain do not matter for
            // the exterior angle estimate except at the closing vertex, so
            // build them from the chain and close it by the last edge.
            let mut p = Vec::with_capacity(n);
            let (mut x, mut y, mut h) = (0.0, 0.0, 0.0);
            for v in th.iter().take(n) {
                p.push(Point2::new(x, y));
                h += v;
                x += h.cos();
                y += h.sin();
            }
            let _ = tr.push(t, &p).unwrap();
        }
        let expect = TAU * rate / n as f64;
        let s = tr.window_summary().unwrap();
        // The closing vertex distorts the estimate a little.
        assert!(
            (s.omega_mc - expect).abs() < 0.05 * expect,
            "{} vs {}",
            s.omega_mc,
            expect
        );
    }

    #[test]
    fn exact_pattern_shift_gives_omega_mc() {
        // Directly on an exterior-angle profile.
        let n = 36;
        let mut th0 = vec![0.0; n];
        let mut th1 = vec![0.0; n];
        for i in 0..n {
            th0[i] = 0.3 * (TAU * 3.0 * (i as f64 - 0.0) / n as f64).cos();
            th1[i] = 0.3 * (TAU * 3.0 * (i as f64 - 1.5) / n as f64).cos();
        }
        let d = chain_phase(&th1, 3) - chain_phase(&th0, 3);
        assert!((d - TAU * 1.5 / n as f64).abs() < 1e-12);
    }

    #[test]
    fn lobe_counts() {
        for k in [3usize, 4, 5] {
            let p = lobed(36, k, 0.25, 0.1, 0.0);
            assert_eq!(lobe_count(&p), k, "k = {k}");
            let mut th = vec![0.0; 36];
            exterior_angles(&p, &mut th);
            assert_eq!(dominant_mode(&th), k);
            assert!(lobe_amplitude_from_angles(&th) > 0.01);
        }
        let c = regular_polygon(36);
        assert_eq!(lobe_count(&c), 0);
        let mut th = vec![0.0; 36];
        exterior_angles(&c, &mut th);
        assert!(lobe_amplitude_from_angles(&th) < 1e-12);
        assert!((radius_ratio(&c) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn fast_mode_helpers_match_reference() {
        let n = 36;
        let p = lobed(n, 4, 0.2, 0.3, 0.1);
        let mut th = vec![0.0; n];
        exterior_angles(&p, &mut th);
        let c: Vec<f64> = (0..n).map(|m| (TAU * m as f64 / n as f64).cos()).collect();
        let s: Vec<f64> = (0..n).map(|m| (TAU * m as f64 / n as f64).sin()).collect();
        assert_eq!(dominant_mode_tw(&th, &c, &s), dominant_mode(&th));
        let ctr = centroid(&p);
        let r: Vec<f64> = p.iter().map(|q| (q - ctr).norm()).collect();
        let a: Vec<f64> = p.iter().map(|q| (q.y - ctr.y).atan2(q.x - ctr.x)).collect();
        for k in 1..=18 {
            let (x0, y0) = ring_mode(&th, k);
            let (x1, y1) = ring_mode_tw(&th, k, &c, &s);
            assert!((x0 - x1).abs() < 1e-12 && (y0 - y1).abs() < 1e-12);
            let (x0, y0) = radius_mode(&p, ctr, k);
            let (x1, y1) = radius_mode_pa(&r, &a, k);
            assert!((x0 - x1).abs() < 1e-12 && (y0 - y1).abs() < 1e-12);
        }
    }

    #[test]
    fn lobe_tip_phase_in_environment() {
        let p = lobed(72, 3, 0.2, 0.4, 0.0);
        assert!(
            (env_phase(&p, 3) - 0.4).abs() < 1e-3,
            "{}",
            env_phase(&p, 3)
        );
    }

    #[test]
    fn turning_distance_properties() {
        let a = lobed(36, 3, 0.25, 0.0, 0.0);
        // Equalise edge lengths is not needed for identity/invariance checks.
        assert!(turning_distance(&a, &a).unwrap() < 1e-12);
        let b = rotate(&a, 1.1, 3.0, 0.7);
        assert!(turning_distance(&a, &b).unwrap() < 1e-12);
        let mut c = b.clone();
        c.rotate_left(7);
        assert!(turning_distance(&a, &c).unwrap() < 1e-12);
        assert!(turning_distance(&c, &a).unwrap() < 1e-12);
        let reg = regular_polygon(36);
        assert!(turning_distance_to_regular(&reg).unwrap() < 1e-12);
        let rot = rotate(&reg, 0.3, 2.0, 1.0);
        assert!(turning_distance_to_regular(&rot).unwrap() < 1e-12);
        let d = turning_distance_to_regular(&a).unwrap();
        assert!(d > 0.05, "{d}");
        // Bigger lobes: further from the circle.
        let a2 = lobed(36, 3, 0.4, 0.0, 0.0);
        assert!(turning_distance_to_regular(&a2).unwrap() > d);
        assert!(turning_distance(&a, &reg[..35]).is_err());
    }

    #[test]
    fn smoothing() {
        let c = vec![2.5; 101];
        assert!(smooth_paper(&c).iter().all(|v| (v - 2.5).abs() < 1e-12));
        assert_eq!(kernel_width(100, 0.05), 5);
        assert_eq!(kernel_width(200, 0.05), 11);
        assert_eq!(kernel_width(10, 0.05), 1);
        // A unit impulse spreads over exactly `width` samples of 1/width.
        let mut x = vec![0.0; 100];
        x[50] = 1.0;
        let s = smooth_paper(&x);
        let nz: Vec<usize> = (0..100).filter(|&i| s[i] != 0.0).collect();
        assert_eq!(nz, vec![48, 49, 50, 51, 52]);
        assert!(nz.iter().all(|&i| (s[i] - 0.2).abs() < 1e-15));
        // Linear trends are preserved, including at the ends.
        let lin: Vec<f64> = (0..50).map(|i| 0.5 * i as f64 - 3.0).collect();
        let s = smooth(&lin, 7);
        assert!(lin.iter().zip(&s).all(|(a, b)| (a - b).abs() < 1e-12));
        assert!(smooth(&[], 5).is_empty());
    }

    #[test]
    fn tangential_speed_of_rigid_rotation() {
        let p0 = regular_polygon(12);
        let w = 0.01;
        let p1 = rotate(&p0, w, 1.0, 0.0);
        let mut out = vec![0.0; 12];
        tangential_speeds(&p0, &p1, 1.0, &mut out);
        let r = (p0[0] - centroid(&p0)).norm();
        for v in out {
            assert!((v - r * w).abs() < 1e-6 * r);
        }
    }

    #[test]
    fn tracker_capacity_bounds_memory() {
        let p = regular_polygon(8);
        let mut tr = Tracker::new(
            8,
            TrackerConfig {
                mode: None,
                capacity: 10,
            },
        )
        .unwrap();
        for s in 0..100 {
            tr.push(s as f64, &p).unwrap();
        }
        assert_eq!(tr.series().count(), 10);
        assert!(tr.push(50.0, &p).is_err());
        assert!(tr.push(200.0, &p[..7]).is_err());
        let s = tr.last();
        assert_eq!((s.lobes, s.mode), (0, 0));
        assert_eq!(s.omega_me, 0.0);
    }
}
