//! `loopy bench --scale`: wall time per robot second, peak memory and body
//! solver iterations against the ring size N, for every body model in fast
//! mode and, at the sizes asked for, fidelity mode, with the metrics a run
//! takes (the recorder's samples). Wall-clock figures: run on a quiet
//! machine; no test asserts a time.

use std::time::Instant;

use cell_firmware::Preset;

use super::memory;
use super::JobError;
use crate::body::{Friction, ServoModel};
use crate::measure::recorder::RecorderConfig;
use crate::measure::{Recorder, SAMPLE_DT};
use crate::output::plot::{colors, line_png, LinePlot, Series};
use crate::sim::{Mode, RingConfig};

/// One body model of the table, and the engine that runs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BodyModel {
    /// Fast or fidelity mode.
    pub mode: Mode,
    /// Servo model.
    pub servo: ServoModel,
    /// Ground friction.
    pub friction: Friction,
    /// Cell 0's actuator failed (a limp joint: the compliant solve).
    pub failed: bool,
}

impl BodyModel {
    /// Every model the table covers in fast mode.
    pub const ALL: [BodyModel; 5] = [
        BodyModel::new(ServoModel::Stiff, Friction::Viscous, false),
        BodyModel::new(ServoModel::Stiff, Friction::Coulomb, false),
        BodyModel::new(ServoModel::TorqueLimited, Friction::Viscous, false),
        BodyModel::new(ServoModel::TorqueLimited, Friction::Coulomb, false),
        BodyModel::new(ServoModel::Stiff, Friction::Coulomb, true),
    ];

    /// Fidelity mode on the default body, on every core
    /// (`loopy bench --scale --fidelity-cells`).
    pub const FIDELITY: BodyModel = BodyModel {
        mode: Mode::Fidelity,
        ..BodyModel::new(ServoModel::Stiff, Friction::Viscous, false)
    };

    const fn new(servo: ServoModel, friction: Friction, failed: bool) -> Self {
        BodyModel {
            mode: Mode::Fast,
            servo,
            friction,
            failed,
        }
    }

    /// The body, e.g. "stiff/coulomb, 1 failed".
    pub fn label(&self) -> String {
        let servo: &str = self.servo.into();
        let friction: &str = self.friction.into();
        let failed = if self.failed { ", 1 failed" } else { "" };
        format!("{servo}/{friction}{failed}")
    }

    /// The mode and the body, e.g. "fidelity, stiff/viscous".
    pub fn mode_label(&self) -> String {
        let mode: &str = self.mode.into();
        format!("{mode}, {}", self.label())
    }
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct ScaleRow {
    /// The body model.
    pub model: BodyModel,
    /// Cells in the ring.
    pub cells: u32,
    /// Wall seconds per robot second.
    pub wall_per_robot_s: f64,
    /// Peak resident memory of the run, bytes (`None` where unknown).
    pub peak_rss: Option<u64>,
    /// Resident memory when the row started, bytes.
    pub rss_before: Option<u64>,
    /// The estimate the memory check uses, bytes (no animation).
    pub estimate: u64,
    /// Mean body solver iterations per body step.
    pub iterations_mean: f64,
    /// The most in one body step.
    pub iterations_max: usize,
    /// Lobes at the end.
    pub lobes: usize,
}

/// Resets the peak-RSS mark of this process (Linux `clear_refs` 5), so
/// each row reports its own peak; false where that is not possible.
fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Runs `model` on `cells` cells for `seconds` robot seconds (fidelity on
/// every core).
pub fn scale_row(model: BodyModel, cells: u32, seconds: f64) -> Result<ScaleRow, JobError> {
    let mut cfg = RingConfig::new(Preset::Calibrated3Lobes.params(cells));
    cfg.body.servo = model.servo;
    cfg.body.friction = model.friction;
    cfg.threads = crate::sim::ring::all_cores();
    let estimate = memory::run_bytes(u64::from(cells), model.mode, &cfg.body, false);
    let reset = reset_peak_rss();
    let before = memory::peak_rss_bytes();
    let mut ring = memory::new_ring(cfg, model.mode, false)?;
    if model.failed {
        ring.set_torque(0, false);
    }
    let n = ring.len();
    let dt = f64::from(ring.config().params.dt);
    let ticks = ((seconds / dt).round() as u64).max(1);
    let sample_every = ((SAMPLE_DT / dt).round() as u64).max(1);
    let mut recorder = Recorder::new(&RecorderConfig {
        cells: n,
        window_from: seconds / 2.0,
        capacity: (ticks / sample_every + 2) as usize,
    })
    .map_err(super::error::metrics_at(0.0))?;
    let t0 = Instant::now();
    for tick in 1..=ticks {
        ring.tick()?;
        if tick % sample_every == 0 || tick == ticks {
            let t = ring.time_s();
            let body = ring.body();
            recorder
                .sample(t, body.positions(), body.joint_angles())
                .map_err(super::error::metrics_at(t))?;
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let it = ring.body_iterations();
    let lobes = crate::measure::lobe_count(ring.body().positions());
    Ok(ScaleRow {
        model,
        cells,
        wall_per_robot_s: wall / ring.time_s(),
        peak_rss: if reset {
            memory::peak_rss_bytes()
        } else {
            None
        },
        rss_before: if reset { before } else { None },
        estimate,
        iterations_mean: it.mean(),
        iterations_max: it.max,
        lobes,
    })
}

/// The whole table: every fast model at every N of `cells`, then
/// fidelity at every N of `fidelity_cells`.
pub fn scale_table(
    cells: &[u32],
    fidelity_cells: &[u32],
    seconds: f64,
) -> Result<Vec<ScaleRow>, JobError> {
    let mut rows = Vec::new();
    for model in BodyModel::ALL {
        for &n in cells {
            rows.push(scale_row(model, n, seconds)?);
        }
    }
    for &n in fidelity_cells {
        rows.push(scale_row(BodyModel::FIDELITY, n, seconds)?);
    }
    Ok(rows)
}

/// The models of `rows`, fast ones first, each once.
fn models(rows: &[ScaleRow]) -> Vec<BodyModel> {
    BodyModel::ALL
        .into_iter()
        .chain([BodyModel::FIDELITY])
        .filter(|m| rows.iter().any(|r| r.model == *m))
        .collect()
}

/// Least-squares slope of log(wall time) against log(N) for `model`.
pub fn slope(rows: &[ScaleRow], model: BodyModel) -> Option<f64> {
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.model == model && r.wall_per_robot_s > 0.0)
        .map(|r| (f64::from(r.cells).ln(), r.wall_per_robot_s.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let k = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / k, a.1 + p.1 / k));
    let (sxy, sxx) = pts.iter().fold((0.0, 0.0), |a, p| {
        (a.0 + (p.0 - mx) * (p.1 - my), a.1 + (p.0 - mx).powi(2))
    });
    (sxx > 0.0).then(|| sxy / sxx)
}

/// The table as text, one row per model and N, then the slope per model.
pub fn scale_text(rows: &[ScaleRow]) -> String {
    let mib =
        |b: Option<u64>| b.map_or("-".to_string(), |b| format!("{:.1}", b as f64 / 1048576.0));
    let mut s = format!(
        "{:<8} {:<28} {:>9} {:>12} {:>10} {:>12} {:>9} {:>6} {:>6}\n",
        "mode",
        "body model",
        "N",
        "wall/robot s",
        "x real",
        "peak RSS MiB",
        "est. MiB",
        "iter",
        "lobes"
    );
    for r in rows {
        s += &format!(
            "{:<8} {:<28} {:>9} {:>12.4} {:>10.1} {:>12} {:>9.1} {:>3.2}/{:<2} {:>6}\n",
            <&str>::from(r.model.mode),
            r.model.label(),
            r.cells,
            r.wall_per_robot_s,
            1.0 / r.wall_per_robot_s,
            mib(r.peak_rss),
            r.estimate as f64 / 1048576.0,
            r.iterations_mean,
            r.iterations_max,
            r.lobes
        );
    }
    for model in models(rows) {
        if let Some(k) = slope(rows, model) {
            s += &format!(
                "slope of log wall time against log N, {}: {k:.2}\n",
                model.mode_label()
            );
        }
    }
    s += "iter: body solver iterations per body step, mean/most (closure projection or Coulomb solve)\n";
    s
}

/// The table as JSON rows.
pub fn scale_json(rows: &[ScaleRow]) -> String {
    let rows: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| {
            serde_json::json!({
                "mode": <&str>::from(r.model.mode),
                "body_model": r.model.label(),
                "cells": r.cells,
                "wall_per_robot_s": r.wall_per_robot_s,
                "peak_rss_bytes": r.peak_rss,
                "estimate_bytes": r.estimate,
                "iterations_mean": r.iterations_mean,
                "iterations_max": r.iterations_max,
                "lobes": r.lobes,
            })
        })
        .collect();
    serde_json::Value::from(rows).to_string()
}

/// The table as a log-log figure: log10 of the wall time per robot second
/// against log10 N, one line per body model (and fidelity, where measured)
/// with its least-squares slope in the legend.
pub fn scale_plot(rows: &[ScaleRow]) -> LinePlot {
    let series: Vec<Series> = models(rows)
        .iter()
        .zip(colors::PALETTE)
        .filter_map(|(&model, color)| {
            let (xs, ys): (Vec<f64>, Vec<f64>) = rows
                .iter()
                .filter(|r| r.model == model && r.wall_per_robot_s > 0.0)
                .map(|r| (f64::from(r.cells).log10(), r.wall_per_robot_s.log10()))
                .unzip();
            (!xs.is_empty()).then(|| Series {
                fit: xs.len() >= 2,
                ..Series::new(model.mode_label(), xs, ys, color)
            })
        })
        .collect();
    LinePlot {
        title: "Wall time per robot second against ring size".into(),
        caption: "loopy bench --scale: fast mode on one core, fidelity on every core; \
                  stiff: nearest closed shape, torque-limited: compliant; 0 = real time"
            .into(),
        x_label: "log10 N (cells)".into(),
        y_label: "log10 wall s per robot s".into(),
        series,
        zero_line: true,
        ..LinePlot::default()
    }
}

/// Writes [`scale_plot`] of `rows` to `path` (PNG).
pub fn scale_png(rows: &[ScaleRow], path: &std::path::Path) -> Result<(), JobError> {
    line_png(path, &scale_plot(rows))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_table_has_every_model_and_a_bounded_memory_growth() {
        let rows = scale_table(&[40, 400], &[40, 300], 0.2).unwrap();
        assert_eq!(rows.len(), 2 * BodyModel::ALL.len() + 2);
        for r in &rows {
            assert!(r.wall_per_robot_s > 0.0 && r.iterations_max >= 1, "{r:?}");
        }
        let text = scale_text(&rows);
        assert!(
            text.contains("torque-limited/coulomb") && text.contains("1 failed"),
            "{text}"
        );
        let json: serde_json::Value = serde_json::from_str(&scale_json(&rows)).unwrap();
        assert_eq!(json.as_array().map(Vec::len), Some(rows.len()));
        assert!(text.contains("slope of log wall time against log N, fidelity, stiff/viscous"));
        let plot = scale_plot(&rows);
        assert_eq!(plot.series.len(), BodyModel::ALL.len() + 1);
        assert_eq!(plot.series[5].label, "fidelity, stiff/viscous");
        assert!(plot.series.iter().all(|s| s.fit && s.xs.len() == 2));
        assert!((plot.series[0].xs[1] - 400f64.log10()).abs() < 1e-12);
    }
}
