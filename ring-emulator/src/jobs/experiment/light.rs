//! `light`: steps in the light gain k_light, both signs, with every cell
//! reading a fixed linear light gradient along +x at its own position.
//! Per step, over its settled half, the centroid's drift: does the ring
//! translate, which way, how fast.
//!
//! The gradient is computed here from each cell's body position, unless
//! the world file (`--world`) has a `[light]` of its own: then the ring
//! reads that one (`Ring`'s world light) and the gradient is not used.

use serde::{Deserialize, Serialize};

use crate::jobs::error::JobError;
use crate::output::plot::{colors, line_png, LinePlot, Series};
use crate::output::OutputDir;
use crate::sim::{Ring, RingError};
use nalgebra::Point2;

use super::{Resolved, StepResult};

/// Half the span of the gradient, m: the reading rises linearly from 0 at
/// x = -L to full scale at x = +L, so the ring of 36 cells (radius 0.573 m)
/// starts reading 0.21 to 0.79 across its diameter.
pub const GRADIENT_HALF_SPAN_M: f64 = 1.0;

/// The reading at `x`: 0 at `-L`, 1 at `+L` ([`GRADIENT_HALF_SPAN_M`]),
/// clipped there as a photodiode at full scale clips.
pub fn gradient_reading(x: f64) -> f32 {
    (0.5 + x / (2.0 * GRADIENT_HALF_SPAN_M)).clamp(0.0, 1.0) as f32
}

/// Gives every cell the reading of the gradient at its body position.
pub(super) fn set_readings(ring: &mut Ring, readings: &mut Vec<f32>) -> Result<(), RingError> {
    readings.clear();
    readings.extend(
        ring.body()
            .positions()
            .iter()
            .map(|p| gradient_reading(p.x)),
    );
    ring.set_light(readings)
}

/// The centroid of the cells' positions, m.
pub(super) fn centroid(points: &[Point2<f64>]) -> [f64; 2] {
    let n = points.len().max(1) as f64;
    let (x, y) = points
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p.x, y + p.y));
    [x / n, y / n]
}

/// How the centroid moved over a step's settled half.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Drift {
    /// Centroid at the start of the settled half, m.
    pub from: [f64; 2],
    /// Centroid at its end, m.
    pub to: [f64; 2],
    /// Mean velocity along +x, up the gradient (towards the light), m/s.
    #[serde(with = "crate::nullable")]
    pub toward_light: f64,
    /// Mean velocity along +y, across the gradient, m/s.
    #[serde(with = "crate::nullable")]
    pub across: f64,
    /// Mean speed |displacement| / time, m/s.
    #[serde(with = "crate::nullable")]
    pub speed: f64,
}

impl Drift {
    /// The drift from `from` to `to` in `seconds`.
    pub(super) fn new(from: [f64; 2], to: [f64; 2], seconds: f64) -> Drift {
        let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
        let t = seconds.max(f64::MIN_POSITIVE);
        Drift {
            from,
            to,
            toward_light: dx / t,
            across: dy / t,
            speed: dx.hypot(dy) / t,
        }
    }
}

/// `drift_vs_k_light.png`: the centroid's mean velocity per gain.
pub(super) fn drift_figure(
    dir: &mut OutputDir,
    spec: &Resolved<'_>,
    physics: &str,
    steps: &[StepResult],
) -> Result<(), JobError> {
    let drifts: Vec<(f64, Drift)> = steps
        .iter()
        .filter_map(|s| s.drift.map(|d| (s.value, d)))
        .collect();
    if drifts.len() < 2 {
        return Ok(());
    }
    let xs: Vec<f64> = drifts.iter().map(|(k, _)| *k).collect();
    // mm/s reads better than m/s at these speeds.
    let series = |label: &str, f: fn(&Drift) -> f64, color| {
        let mut s = Series::new(
            label,
            xs.clone(),
            drifts.iter().map(|(_, d)| 1e3 * f(d)).collect(),
            color,
        );
        s.line = true;
        s
    };
    let plot = LinePlot {
        title: format!(
            "light: centroid drift per gain, {} cells, preset {}",
            spec.ring.params.cells, spec.base.preset
        ),
        caption: format!(
            "{} mode; {physics}; reading 0 at x = -{L} m to 1 at x = +{L} m; means over the settled half of {} s steps",
            spec.mode.name(),
            spec.step_seconds,
            L = GRADIENT_HALF_SPAN_M
        ),
        x_label: "light gain k_light (1/s)".into(),
        y_label: "centroid velocity (mm/s)".into(),
        series: vec![
            series("towards the light (+x)", |d| d.toward_light, colors::OMEGA_MC),
            series("across (+y)", |d| d.across, colors::OMEGA_ME),
            series("speed", |d| d.speed, colors::OMEGA_CE),
        ],
        ..LinePlot::default()
    };
    let p = dir.partial_path("drift_vs_k_light.png")?;
    line_png(&p, &plot)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gradient_rises_along_x_and_clips_at_full_scale() {
        assert_eq!(gradient_reading(0.0), 0.5);
        assert_eq!(gradient_reading(-1.0), 0.0);
        assert_eq!(gradient_reading(1.0), 1.0);
        assert_eq!(gradient_reading(5.0), 1.0);
        assert_eq!(gradient_reading(-5.0), 0.0);
        assert!((gradient_reading(0.573) - 0.7865).abs() < 1e-4);
    }

    #[test]
    fn every_step_reports_its_drift() {
        use super::super::{run_experiment, ExperimentSpec, Kind};
        use crate::jobs::sweep::RunArgs;
        let base = RunArgs {
            cells: 12,
            mode: "fast".into(),
            ..RunArgs::default()
        };
        let mut spec = ExperimentSpec::new(Kind::Light, base);
        spec.values = Some(vec![0.0, 0.004]);
        spec.step_seconds = 5.0;
        spec.warmup_seconds = 0.0;
        let dir = std::env::temp_dir().join(format!("loopy-light-drift-{}", std::process::id()));
        let out = run_experiment(&spec, &dir).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(out.steps.len(), 2);
        for s in &out.steps {
            let d = s.drift.unwrap();
            assert!(d.speed.is_finite() && d.toward_light.is_finite(), "{d:?}");
            assert!((d.toward_light.hypot(d.across) - d.speed).abs() < 1e-12);
        }
        assert_eq!(out.info.param, "k_light");
    }

    #[test]
    fn drift_is_displacement_over_time() {
        let d = Drift::new([0.0, 0.0], [0.3, -0.4], 100.0);
        assert!((d.toward_light - 0.003).abs() < 1e-12);
        assert!((d.across + 0.004).abs() < 1e-12);
        assert!((d.speed - 0.005).abs() < 1e-12);
    }
}
