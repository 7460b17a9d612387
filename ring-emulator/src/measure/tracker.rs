//! The tracker: sample by sample, the unwrapped polar angles of the cells
//! and the pattern's phases, hence omega_ce, omega_me and omega_mc, and
//! exact means over a window.

// Index loops read best in this numeric code; `!(x > 0.0)` deliberately
// catches NaN.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use core::f64::consts::TAU;
use nalgebra::Point2;
use std::collections::VecDeque;

use super::modes::{
    dominant_mode_tw, lobe_amplitude_from_angles, lobe_count_from_angles, radius_mode_pa,
    ring_mode_tw,
};
use super::shape::{centroid, exterior_angles};
use super::smoothing::{kernel_width, mean_std, smooth};
use super::{wrap, MetricsError};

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
    /// Robot time of the sample, s.
    pub t: f64,
    /// Mean over cells of the polar-angle rate (rad/s).
    pub omega_ce: f64,
    /// Std across cells of the polar-angle rate (rad/s).
    pub omega_ce_std: f64,
    /// Pattern rotation rate in the environment (rad/s).
    pub omega_me: f64,
    /// Pattern travel rate along the chain (rad/s).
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
    /// The first sample with rates after a gap ([`Tracker::gap`]): the
    /// series breaks before it.
    pub gap_before: bool,
}

/// Means over a window (from [`Tracker::start_window`] to the last sample).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WindowSummary {
    /// Robot time of the window's first sample, s.
    pub t0: f64,
    /// Robot time of the last sample, s.
    pub t1: f64,
    /// Seconds from t0 to t1 outside gaps ([`Tracker::gap`]): the means'
    /// denominator.
    pub span: f64,
    /// Mean cell rotation rate: mean over cells of (total rotation / time).
    pub omega_ce: f64,
    /// Std across cells of each cell's mean rotation rate.
    pub omega_ce_std: f64,
    /// Mean pattern rotation rate in the environment.
    pub omega_me: f64,
    /// Mean pattern travel rate along the chain.
    pub omega_mc: f64,
}

impl WindowSummary {
    /// Residual of the paper's frame identity, `omega_me - (omega_mc + omega_ce)`
    /// (not exactly 0 for large lobes: cells are unevenly spread in angle).
    pub(crate) fn frame_residual(&self) -> f64 {
        self.omega_me - (self.omega_mc + self.omega_ce)
    }
}

/// The retained samples as columns, for plots and smoothing.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SeriesColumns {
    /// Robot time per sample, s.
    pub t: Vec<f64>,
    /// [`Sample::omega_ce`] per sample.
    pub omega_ce: Vec<f64>,
    /// [`Sample::omega_ce_std`] per sample.
    pub omega_ce_std: Vec<f64>,
    /// [`Sample::omega_me`] per sample.
    pub omega_me: Vec<f64>,
    /// [`Sample::omega_mc`] per sample.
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
    /// Seconds spent in gaps ([`Tracker::gap`]) so far, and at the window start.
    gap_s: f64,
    win_gap_s: f64,
    /// The next sample starts a new segment (after a gap).
    after_gap: bool,
    /// The next sample with rates is the first of a segment.
    segment_start: bool,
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
            gap_s: 0.0,
            win_gap_s: 0.0,
            after_gap: false,
            segment_start: false,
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
        if self.count == 0 || self.after_gap {
            if self.count == 0 {
                self.win_t0 = t;
            } else {
                // Nothing is known between the samples either side of a gap.
                self.gap_s += t - self.prev_t;
                self.segment_start = true;
            }
            self.cell_prev_angle.copy_from_slice(&self.cur_angle);
            self.prev_r.copy_from_slice(&self.cur_r);
            self.prev_theta.copy_from_slice(&self.theta);
            self.cache = None;
            self.prev_t = t;
            self.count += 1;
            self.after_gap = false;
            self.last = Sample {
                t,
                lobes,
                amplitude,
                angle_ce: self.last.angle_ce,
                angle_me: self.angle_me,
                angle_mc: self.angle_mc,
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
            gap_before: std::mem::take(&mut self.segment_start),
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
    pub(crate) fn cell_angles(&self) -> &[f64] {
        &self.cell_angle
    }

    /// Marks a gap in the samples (frames a recording had to exclude): the
    /// next sample starts a new segment, no rate is taken across the gap,
    /// and its time does not count in the window means.
    pub fn gap(&mut self) {
        if self.count > 0 {
            self.after_gap = true;
        }
    }

    /// Start a new averaging window at the latest sample.
    pub fn start_window(&mut self) {
        self.win_t0 = self.prev_t;
        self.win_gap_s = self.gap_s;
        self.win_cells.copy_from_slice(&self.cell_angle);
        self.win_me = self.angle_me;
        self.win_mc = self.angle_mc;
    }

    /// Means from the window start (the first sample, or the last
    /// [`Tracker::start_window`]) to the latest sample, from the unwrapped
    /// angles (exact, no smoothing needed), over the time outside gaps.
    /// `None` if the window is empty.
    pub fn window_summary(&self) -> Option<WindowSummary> {
        let span = self.prev_t - self.win_t0 - (self.gap_s - self.win_gap_s);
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
            span,
            omega_ce: m,
            omega_ce_std: var.sqrt(),
            omega_me: (self.angle_me - self.win_me) / span,
            omega_mc: (self.angle_mc - self.win_mc) / span,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::shape::regular_polygon;
    use super::super::testing::{lobed, rotate};
    use super::*;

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
    fn a_gap_is_left_out_of_the_window_means() {
        // A rigid rotation at w whose samples 100..150 are missing; the
        // ring turns by 2.5 rad meanwhile, more than unwrapping could follow.
        let n = 36;
        let base = lobed(n, 3, 0.3, 0.2, 0.0);
        let w = 0.5;
        let dt = 0.1;
        let mut tr = Tracker::new(n, TrackerConfig::default()).unwrap();
        let mut skipped = false;
        for s in 0..300 {
            if (100..150).contains(&s) {
                if !skipped {
                    tr.gap();
                    skipped = true;
                }
                continue;
            }
            let t = s as f64 * dt;
            let a = if s >= 150 { w * t + 10.0 } else { w * t };
            let r = tr.push(t, &rotate(&base, a, 1.0, 0.3)).unwrap();
            assert_eq!(r.is_none(), s == 0 || s == 150, "sample {s}");
            assert_eq!(r.is_some_and(|r| r.gap_before), s == 151, "sample {s}");
        }
        let s = tr.window_summary().unwrap();
        assert!((s.omega_ce - w).abs() < 1e-9, "{s:?}");
        assert!((s.omega_me - w).abs() < 1e-9, "{s:?}");
        // 29.9 s of samples, 5.1 s of them the gap (from sample 99 to 150).
        assert!((s.t1 - s.t0 - 29.9).abs() < 1e-9);
        assert!((s.span - 24.8).abs() < 1e-9, "{s:?}");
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
