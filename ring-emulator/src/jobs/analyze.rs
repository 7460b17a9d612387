//! `loopy analyze`: the paper's metrics and figures of any recorded motion
//! (a `trace.csv` of the emulator or another engine, a Vicon Nexus CSV, a
//! C3D file), read by [`crate::recording`] and measured by the one
//! [`Recorder`] that `loopy run` uses, so the numbers mean the same.
//!
//! The settled window is the second half of the frames analysed (from the
//! first frame at or after the midpoint between the first and the last),
//! as in `loopy run`; `from` and `to` set it instead. Frames that the
//! recording had to exclude (a marker missing too long) are gaps: no rate
//! is taken across them and their time does not count in the means.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::Point2;
use serde::Serialize;

use super::error::{metrics_at, JobError};
use super::guard::Stop;
use super::replay::split_file;
use super::run::{omega_plot, write_results};
use crate::measure::recorder::{Measured, RecorderConfig, RunAbout};
use crate::measure::{exterior_angles, tangential_speeds, Recorder, TipValleySpeeds};
use crate::output::animation::Animation;
use crate::output::summary::{MODE_RECORDING, NO_BODY_MODEL};
use crate::output::{OutputDir, PhysicsInfo};
use crate::recording::{bounds, Recording};

/// How to analyse a recording.
#[derive(Clone, Debug, PartialEq)]
pub struct AnalyzeSpec {
    /// Start of the settled window, s; `None`: the midpoint of the frames.
    pub from: Option<f64>,
    /// Last frame time analysed, s; `None`: the end of the recording.
    pub to: Option<f64>,
    /// What produced the motion, for the summary and the captions
    /// ([`MODEL_RECORDING`](crate::output::MODEL_RECORDING) by default).
    pub model: String,
    /// Parameters known for the motion (only `v` and `s` are used: with
    /// both, the analytic omega_mc is given).
    pub params: BTreeMap<String, f64>,
}

/// The settled window's figures, for scripts (`--json`): the summary's,
/// plus the std across cells and the frame identity's residual.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindowReport {
    /// First sample of the window, s.
    pub t0: f64,
    /// Last sample of the window, s.
    pub t1: f64,
    /// Seconds of the window outside gaps (the means' denominator).
    pub measured_s: f64,
    /// Mean cell rotation rate in the environment, rad/s.
    pub omega_ce: f64,
    /// Std across cells of each cell's mean rotation rate, rad/s.
    pub omega_ce_std: f64,
    /// Mean pattern rotation rate in the environment, rad/s.
    pub omega_me: f64,
    /// Mean pattern travel rate along the chain, rad/s.
    pub omega_mc: f64,
    /// omega_me - (omega_mc + omega_ce), rad/s.
    pub frame_residual: f64,
    /// Lobes of the window's last shape (the summary's), 0 for no pattern.
    pub lobes: u32,
    /// Mean turning distance to the regular N-gon in the window, rad.
    pub turning_distance: f64,
    /// Mean lobe amplitude (RMS exterior-angle deviation) in the window, rad.
    pub amplitude: f64,
    /// Mean |tangential speed| about the centroid of the cells at the lobe
    /// tips (top quarter of the exterior angles) over the window, m/s: the
    /// paper's claim 2.
    pub speed_tips_m_s: f64,
    /// The same in the valleys (bottom quarter), m/s.
    pub speed_valleys_m_s: f64,
    /// Frames in the window.
    pub frames: usize,
    /// How many of those frames were excluded.
    pub excluded_frames: usize,
}

/// A measured recording.
#[derive(Debug)]
pub struct Analysis {
    /// The summary, samples and animation, as `loopy run` has them.
    pub measured: Measured,
    /// The window's figures.
    pub window: WindowReport,
}

/// What the JSON of `--json` holds.
#[derive(Serialize)]
struct JsonReport<'a> {
    window: &'a WindowReport,
    summary: &'a crate::output::Summary,
}

/// Tolerance on frame times, as a fraction of the frame period: a window
/// edge within it of a frame includes that frame.
const TIME_TOLERANCE: f64 = 1e-3;

/// The first frame at or after `t` (within the tolerance).
fn first_at(times: &[f64], t: f64, tol: f64) -> usize {
    times.partition_point(|&x| x < t - tol)
}

/// Measures `rec` (see the module docs). `stop` ends it early.
pub fn analyze(rec: &Recording, spec: &AnalyzeSpec, stop: &Stop) -> Result<Analysis, JobError> {
    let times = &rec.times_s;
    let n = rec.cells();
    let (Some(&first), Some(&last)) = (times.first(), times.last()) else {
        return Err(JobError::EmptyWindow {
            from: spec.from.unwrap_or(0.0),
            to: spec.to.unwrap_or(0.0),
            first: f64::NAN,
            last: f64::NAN,
        });
    };
    let tol = TIME_TOLERANCE / rec.source.frame_rate_hz;
    let empty = || JobError::EmptyWindow {
        from: spec.from.unwrap_or(first),
        to: spec.to.unwrap_or(last),
        first,
        last,
    };
    // Frames 0..end are analysed; the window starts at frame `start`.
    let end = match spec.to {
        Some(to) => times.partition_point(|&x| x <= to + tol),
        None => times.len(),
    };
    if end == 0 {
        return Err(empty());
    }
    let start = match spec.from {
        Some(from) => first_at(&times[..end], from, tol),
        None => first_at(&times[..end], first + (times[end - 1] - first) / 2.0, tol),
    };
    // A rate needs two valid frames in the window.
    if start >= end || rec.valid[start..end].iter().filter(|v| **v).count() < 2 {
        return Err(empty());
    }
    let window_from = times[start];
    let mut recorder = Recorder::new(&RecorderConfig {
        cells: n,
        window_from,
        capacity: end + 2,
    })
    .map_err(metrics_at(first))?;
    let title = title(rec, &spec.model);
    let physics = PhysicsInfo {
        friction: NO_BODY_MODEL.into(),
        servo: NO_BODY_MODEL.into(),
        link_length_m: rec.mean_link_m(end),
        model: spec.model.clone(),
        world: None,
    };
    recorder = recorder.with_animation(Animation::new(title.clone(), physics.describe()));
    let mut pts = vec![Point2::origin(); n];
    let mut angles = vec![0.0; n];
    let mut speeds = vec![0.0; n];
    let mut tip_valley = TipValleySpeeds::default();
    // The previous frame and its time, when it was valid (no speed is
    // taken across a gap).
    let mut prev = vec![Point2::origin(); n];
    let mut prev_t: Option<f64> = None;
    let mut in_gap = false;
    let frames = times[..end].iter().zip(&rec.valid).zip(&rec.positions);
    for (i, ((&t, &valid), row)) in frames.enumerate() {
        if !valid {
            if !in_gap {
                recorder.gap();
                in_gap = true;
            }
            prev_t = None;
            continue;
        }
        in_gap = false;
        for (p, q) in pts.iter_mut().zip(row) {
            *p = Point2::new(q[0], q[1]);
        }
        exterior_angles(&pts, &mut angles);
        recorder.sample(t, &pts, &angles).map_err(metrics_at(t))?;
        if let Some(t_prev) = prev_t.filter(|_| i >= start) {
            tangential_speeds(&prev, &pts, t - t_prev, &mut speeds);
            tip_valley.add(&angles, &speeds, 0..n);
        }
        prev.copy_from_slice(&pts);
        prev_t = Some(t);
        if i % 4096 == 0 {
            stop.check()?;
        }
    }
    let window_summary = recorder.window_summary();
    let v = spec.params.get("v").copied().unwrap_or(f64::NAN);
    let s = spec.params.get("s").copied().unwrap_or(f64::NAN);
    let seconds = times[end - 1] - first;
    let excluded = rec.valid[start..end].iter().filter(|v| !**v).count();
    let mut notes = vec![format!(
        "measured from a recording ({}, {}): omega values are rad/s, counter-clockwise \
         positive, means over t = {} to {} s{}",
        rec.source.file,
        rec.source.format,
        window_summary.map_or(window_from, |w| w.t0),
        window_summary.map_or(times[end - 1], |w| w.t1),
        if excluded > 0 {
            format!(" without the {excluded} frames excluded in gaps")
        } else {
            String::new()
        }
    )];
    if v.is_nan() || s.is_nan() {
        notes.push(
            "v and s of the motion are not given (--param v=... --param s=...), so \
             omega_mc_analytic and omega_mc_discrete are null"
                .into(),
        );
    }
    let mut measured = recorder.finish(RunAbout {
        preset: "none",
        params: spec.params.clone(),
        transport: (v, s),
        mode: MODE_RECORDING,
        seconds,
        wall_s: 1.0,
        link_errors: Default::default(),
        servo_bus: Default::default(),
        physics,
        notes,
    });
    // Nothing was simulated.
    measured.summary.real_time_factor = f64::NAN;
    measured.summary.source = Some(serde_json::to_value(&rec.source).map_err(|e| {
        JobError::Output(crate::output::OutputError::Data {
            path: rec.source.file.clone().into(),
            message: format!("source block: {e}"),
        })
    })?);
    let in_window: Vec<_> = measured
        .samples
        .iter()
        .filter(|x| x.t >= window_from)
        .collect();
    let amplitude = if in_window.is_empty() {
        f64::NAN
    } else {
        in_window.iter().map(|x| x.amplitude).sum::<f64>() / in_window.len() as f64
    };
    let sm = &measured.summary;
    let w = window_summary;
    let window = WindowReport {
        t0: w.map_or(f64::NAN, |w| w.t0),
        t1: w.map_or(f64::NAN, |w| w.t1),
        measured_s: w.map_or(f64::NAN, |w| w.span),
        omega_ce: sm.omega_ce,
        omega_ce_std: w.map_or(f64::NAN, |w| w.omega_ce_std),
        omega_me: sm.omega_me,
        omega_mc: sm.omega_mc,
        frame_residual: w.map_or(f64::NAN, |w| w.frame_residual()),
        lobes: sm.lobes,
        turning_distance: sm.turning_distance,
        amplitude,
        speed_tips_m_s: tip_valley.tips(),
        speed_valleys_m_s: tip_valley.valleys(),
        frames: end - start,
        excluded_frames: excluded,
    };
    check_figures(rec, &measured, &window)?;
    Ok(Analysis { measured, window })
}

/// Every figure `loopy analyze` prints is finite and within
/// [`bounds::FIGURE`], or the analysis fails naming it.
fn check_figures(rec: &Recording, m: &Measured, w: &WindowReport) -> Result<(), JobError> {
    let s = &m.summary;
    let figures = [
        ("window start t0, s", w.t0),
        ("window end t1, s", w.t1),
        ("measured time, s", w.measured_s),
        ("omega_mc, rad/s", s.omega_mc),
        ("omega_me, rad/s", s.omega_me),
        ("omega_ce, rad/s", s.omega_ce),
        ("turning distance", s.turning_distance),
        ("mean link length, m", s.physics.link_length_m),
        ("tangential speed in the valleys, m/s", w.speed_valleys_m_s),
        ("tangential speed at the lobe tips, m/s", w.speed_tips_m_s),
    ];
    for (field, value) in figures {
        bounds::FIGURE
            .check_named(field, value, "the analysis")
            .map_err(|k| k.at(std::path::Path::new(&rec.source.file)))?;
    }
    Ok(())
}

/// Writes the analysis: into `out` (summary.json, omega.png, ring.html,
/// atomically) and/or `json` (the window and the summary), each only when
/// everything succeeded.
pub fn write(
    analysis: &Analysis,
    rec: &Recording,
    out: Option<&Path>,
    json: Option<&Path>,
    stop: &Stop,
) -> Result<(), JobError> {
    // The JSON file is prepared first and committed last, after the
    // directory, so a failure before leaves neither.
    let json_dir = match json {
        Some(p) => {
            let (dir, name) = split_file(p)?;
            let mut d = OutputDir::create(&dir)?;
            d.write_json(
                &name,
                &JsonReport {
                    window: &analysis.window,
                    summary: &analysis.measured.summary,
                },
            )?;
            Some(d)
        }
        None => None,
    };
    if let Some(out) = out {
        let dir = OutputDir::create(out)?;
        let m = &analysis.measured;
        let source = format!("{} recording", rec.source.format);
        let plot = omega_plot(
            &m.summary,
            &m.samples,
            title(rec, &m.summary.physics.model),
            &source,
        );
        write_results(dir, m, &plot, stop)?;
    }
    if let Some(d) = json_dir {
        stop.check()?;
        d.commit()?;
    }
    Ok(())
}

/// The figures' title: the model (`recording` unless named), the file, its format and rate.
fn title(rec: &Recording, model: &str) -> String {
    let s = &rec.source;
    let name = Path::new(&s.file)
        .file_name()
        .map_or(s.file.clone(), |n| n.to_string_lossy().into_owned());
    // The rate to 4 decimals, without trailing zeros (100 Hz, 119.88 Hz).
    let rate = (s.frame_rate_hz * 1e4).round() / 1e4;
    format!(
        "Loopy {model}: {name}, {}, {rate} Hz, {} markers",
        s.format, s.marker_count
    )
}
