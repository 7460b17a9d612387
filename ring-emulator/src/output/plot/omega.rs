//! Angular velocities against time (the paper's main time-series figure).

use std::borrow::Cow;
use std::path::Path;

use plotters::prelude::*;

use super::{colors, font, padded_range, render, same_len, with_caption, Chart, DrawResult, Rgb};
use crate::output::error::OutputError;

/// Most samples drawn: 20,000 s at the 0.02 s sampling, so every shorter
/// run draws as before. A longer run is drawn every K-th sample (the
/// series are smoothed over 5 % of the run, far wider than K samples),
/// and the caption says so. The figure has a point per sample, not per
/// cell: a large ring draws no more than a small one.
pub const MAX_DRAWN_SAMPLES: usize = 1_000_000;

/// One angular velocity over time, with an optional ±σ band.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OmegaSeries {
    /// rad/s, CCW positive, one per time sample; NaN leaves a gap.
    pub values: Vec<f64>,
    /// Standard deviation (e.g. across cells), rad/s, one per sample.
    /// Drawn as a shaded band values ± sigma.
    pub sigma: Option<Vec<f64>>,
}

impl OmegaSeries {
    /// A series without band.
    pub fn new(values: Vec<f64>) -> Self {
        OmegaSeries {
            values,
            sigma: None,
        }
    }

    /// A series with a ±σ band.
    pub(crate) fn with_sigma(values: Vec<f64>, sigma: Vec<f64>) -> Self {
        OmegaSeries {
            values,
            sigma: Some(sigma),
        }
    }
}

/// A time window of an experiment step, shaded grey and labelled.
#[derive(Debug, Clone, PartialEq)]
pub struct StepWindow {
    /// Start, s of robot time.
    pub t0: f64,
    /// End, s.
    pub t1: f64,
    /// Label at the top of the window, e.g. `"v = -2"`.
    pub label: String,
}

/// Everything [`omega_png`] draws.
#[derive(Debug, Clone, PartialEq)]
pub struct OmegaPlot {
    /// Title, e.g. `"36 cells, preset calibrated, v = 1 (fidelity)"`.
    pub title: String,
    /// Caption naming the physics model, e.g. from
    /// [`PhysicsInfo::describe`](crate::output::PhysicsInfo::describe).
    pub caption: String,
    /// Sample times, s of robot time.
    pub t: Vec<f64>,
    /// Pattern along the chain (gold).
    pub omega_mc: OmegaSeries,
    /// Pattern in the environment (blue).
    pub omega_me: OmegaSeries,
    /// Cells in the environment (green).
    pub omega_ce: OmegaSeries,
    /// The analytic omega_mc per sample (rad/s), drawn dashed; may change
    /// between steps. Empty for none.
    pub omega_mc_analytic: Vec<f64>,
    /// Label of the analytic line in the legend.
    pub analytic_label: String,
    /// Step windows to shade; empty for none.
    pub steps: Vec<StepWindow>,
    /// Figure size in pixels.
    pub size: (u32, u32),
}

impl Default for OmegaPlot {
    fn default() -> Self {
        OmegaPlot {
            title: String::new(),
            caption: String::new(),
            t: Vec::new(),
            omega_mc: OmegaSeries::default(),
            omega_me: OmegaSeries::default(),
            omega_ce: OmegaSeries::default(),
            omega_mc_analytic: Vec::new(),
            analytic_label: "ω_mc analytic −2πv/(Ns)".into(),
            steps: Vec::new(),
            size: (1100, 600),
        }
    }
}

/// Writes the angular-velocity figure to `path` as PNG. Series that are
/// empty are left out; non-empty series must have one value per sample.
pub fn omega_png(path: impl AsRef<Path>, plot: &OmegaPlot) -> Result<(), OutputError> {
    let path = path.as_ref();
    check(path, plot, &named(plot))?;
    let drawn = decimated(plot);
    let plot = &*drawn;
    let named = named(plot);
    let (t0, t1) = padded_range(plot.t.iter().copied(), 0.0);
    let (y0, y1) = y_range(plot, &named);
    let corner = legend_corner(plot, &named, (t0, t1), (y0, y1));
    render(path, plot.size, |root| -> DrawResult {
        let (area, _) = with_caption(root, &plot.caption)?;
        let mut chart = ChartBuilder::on(&area)
            .caption(&plot.title, font(22.0))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(78)
            .build_cartesian_2d(t0..t1, y0..y1)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("robot time t (s)")
            .y_desc("angular velocity ω (rad/s, CCW +)")
            .axis_desc_style(font(17.0))
            .label_style(font(14.0))
            .x_label_formatter(&super::tick)
            .y_label_formatter(&super::tick)
            .draw()?;
        draw_steps(&mut chart, plot, (t0, t1), (y0, y1))?;
        // Zero line.
        chart.draw_series(LineSeries::new(
            [(t0, 0.0), (t1, 0.0)],
            RGBColor(150, 150, 150).stroke_width(1),
        ))?;
        // Bands first, so every line sits on top of every band.
        for (_, s, c) in &named {
            if let Some(sig) = &s.sigma {
                for poly in band_polygons(&plot.t, &s.values, sig) {
                    chart.draw_series(std::iter::once(Polygon::new(
                        poly,
                        c.pc().mix(0.22).filled(),
                    )))?;
                }
            }
        }
        draw_analytic(&mut chart, plot)?;
        for (name, s, c) in &named {
            draw_series(&mut chart, &plot.t, name, s, *c)?;
        }
        super::draw_legend(chart.configure_series_labels(), &corner, 28)
    })
}

/// A named series of the figure, with its colour.
type Named<'a> = (&'static str, &'a OmegaSeries, Rgb);

/// The three measured series of `plot`, named.
fn named(plot: &OmegaPlot) -> [Named<'_>; 3] {
    [
        (
            "ω_mc (pattern along chain)",
            &plot.omega_mc,
            colors::OMEGA_MC,
        ),
        (
            "ω_me (pattern in environment)",
            &plot.omega_me,
            colors::OMEGA_ME,
        ),
        (
            "ω_ce (cells in environment)",
            &plot.omega_ce,
            colors::OMEGA_CE,
        ),
    ]
}

/// `plot` with at most about [`MAX_DRAWN_SAMPLES`] samples: every K-th,
/// the last, and every sample where a series has no value (a gap).
fn decimated(plot: &OmegaPlot) -> Cow<'_, OmegaPlot> {
    let n = plot.t.len();
    if n <= MAX_DRAWN_SAMPLES {
        return Cow::Borrowed(plot);
    }
    let k = n.div_ceil(MAX_DRAWN_SAMPLES);
    let series = named(plot);
    let gap = |i: usize| {
        series
            .iter()
            .any(|(_, s, _)| s.values.get(i).is_some_and(|v| !v.is_finite()))
    };
    let keep: Vec<usize> = (0..n)
        .filter(|&i| i % k == 0 || i == n - 1 || gap(i))
        .collect();
    let pick = |v: &[f64]| -> Vec<f64> {
        if v.is_empty() {
            Vec::new()
        } else {
            keep.iter().map(|&i| v[i]).collect()
        }
    };
    let thin = |s: &OmegaSeries| OmegaSeries {
        values: pick(&s.values),
        sigma: s.sigma.as_deref().map(pick),
    };
    Cow::Owned(OmegaPlot {
        caption: format!("{}; drawn from 1 sample in {k} of {n}", plot.caption),
        t: pick(&plot.t),
        omega_mc: thin(&plot.omega_mc),
        omega_me: thin(&plot.omega_me),
        omega_ce: thin(&plot.omega_ce),
        omega_mc_analytic: pick(&plot.omega_mc_analytic),
        title: plot.title.clone(),
        analytic_label: plot.analytic_label.clone(),
        steps: plot.steps.clone(),
        size: plot.size,
    })
}

/// Every series has one value per time sample.
fn check(path: &Path, plot: &OmegaPlot, named: &[Named<'_>]) -> Result<(), OutputError> {
    let n = plot.t.len();
    if n < 2 {
        return Err(OutputError::data(path, "need at least two time samples"));
    }
    for (name, s, _) in named {
        if !s.values.is_empty() {
            same_len(path, name, n, s.values.len())?;
        }
        if let Some(sig) = &s.sigma {
            same_len(path, name, n, sig.len())?;
        }
    }
    if !plot.omega_mc_analytic.is_empty() {
        same_len(path, "analytic omega_mc", n, plot.omega_mc_analytic.len())?;
    }
    Ok(())
}

/// The values drawn (bands at their edges), as (t, y) points.
fn drawn_points(plot: &OmegaPlot, named: &[Named<'_>]) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = Vec::new();
    for (_, s, _) in named {
        for (i, (&t, &v)) in plot.t.iter().zip(&s.values).enumerate() {
            let d = s.sigma.as_ref().map_or(0.0, |sig| sig[i].abs());
            pts.push((t, v + d));
            pts.push((t, v - d));
        }
    }
    pts.extend(
        plot.t
            .iter()
            .copied()
            .zip(plot.omega_mc_analytic.iter().copied()),
    );
    pts
}

/// The y range: every value and band edge, zero, head room for step labels.
fn y_range(plot: &OmegaPlot, named: &[Named<'_>]) -> (f64, f64) {
    let mut ys: Vec<f64> = drawn_points(plot, named).iter().map(|p| p.1).collect();
    ys.push(0.0);
    let (y0, mut y1) = padded_range(ys, 0.06);
    if !plot.steps.is_empty() {
        y1 += 0.08 * (y1 - y0);
    }
    (y0, y1)
}

fn legend_corner(
    plot: &OmegaPlot,
    named: &[Named<'_>],
    t: (f64, f64),
    y: (f64, f64),
) -> SeriesLabelPosition {
    super::legend_corner(drawn_points(plot, named), t, y)
}

/// Step windows, alternately shaded, with labels.
fn draw_steps(
    chart: &mut Chart<'_, '_>,
    plot: &OmegaPlot,
    (t0, t1): (f64, f64),
    (y0, y1): (f64, f64),
) -> DrawResult {
    for (i, w) in plot.steps.iter().enumerate() {
        let shade = if i % 2 == 0 {
            RGBColor(228, 228, 228)
        } else {
            RGBColor(244, 244, 244)
        };
        let (a, b) = (w.t0.max(t0), w.t1.min(t1));
        if b > a {
            chart.draw_series(std::iter::once(Rectangle::new(
                [(a, y0), (b, y1)],
                shade.filled(),
            )))?;
            chart.draw_series(std::iter::once(Text::new(
                w.label.clone(),
                (a + 0.01 * (t1 - t0), y1 - 0.015 * (y1 - y0)),
                font(14.0).color(&RGBColor(60, 60, 60)),
            )))?;
        }
    }
    Ok(())
}

/// The analytic omega_mc, dashed.
fn draw_analytic<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, plot: &OmegaPlot) -> DrawResult {
    if plot.omega_mc_analytic.is_empty() {
        return Ok(());
    }
    let c = darker(colors::OMEGA_MC);
    let mut first = true;
    for run in super::finite_runs(&plot.t, &plot.omega_mc_analytic) {
        let anno = chart.draw_series(DashedLineSeries::new(run, 9, 6, c.stroke_width(2)))?;
        if first {
            anno.label(plot.analytic_label.clone())
                .legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (8, 0)], c.stroke_width(2))
                        + PathElement::new(vec![(13, 0), (21, 0)], c.stroke_width(2))
                });
            first = false;
        }
    }
    Ok(())
}

/// One measured series, labelled once.
fn draw_series<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    t: &[f64],
    name: &str,
    s: &OmegaSeries,
    c: Rgb,
) -> DrawResult {
    if s.values.is_empty() {
        return Ok(());
    }
    let col = c.pc();
    let label = if s.sigma.is_some() {
        format!("{name} ± σ")
    } else {
        name.to_string()
    };
    let mut first = true;
    for run in super::finite_runs(t, &s.values) {
        let anno = chart.draw_series(LineSeries::new(run, col.stroke_width(2)))?;
        if first {
            let band = s.sigma.is_some();
            anno.label(label.clone()).legend(move |(x, y)| {
                let h = if band { 6 } else { 0 };
                EmptyElement::at((x, y))
                    + Rectangle::new([(0, -h), (22, h)], col.mix(0.25).filled())
                    + PathElement::new(vec![(0, 0), (22, 0)], col.stroke_width(2))
            });
            first = false;
        }
    }
    Ok(())
}

fn darker(c: Rgb) -> RGBColor {
    RGBColor(
        (c.0 as f64 * 0.7) as u8,
        (c.1 as f64 * 0.7) as u8,
        (c.2 as f64 * 0.7) as u8,
    )
}

/// Closed polygons value+sigma forward, value-sigma backward, one per run
/// of finite samples.
fn band_polygons(t: &[f64], v: &[f64], sig: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut upper: Vec<(f64, f64)> = Vec::new();
    let mut lower: Vec<(f64, f64)> = Vec::new();
    let mut flush = |upper: &mut Vec<(f64, f64)>, lower: &mut Vec<(f64, f64)>| {
        if upper.len() >= 2 {
            let mut p = std::mem::take(upper);
            p.extend(lower.drain(..).rev());
            out.push(p);
        }
        upper.clear();
        lower.clear();
    };
    for ((&t, &v), &s) in t.iter().zip(v).zip(sig) {
        if t.is_finite() && v.is_finite() && s.is_finite() {
            upper.push((t, v + s.abs()));
            lower.push((t, v - s.abs()));
        } else {
            flush(&mut upper, &mut lower);
        }
    }
    flush(&mut upper, &mut lower);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plot(n: usize) -> OmegaPlot {
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.05).collect();
        let mut v: Vec<f64> = t.iter().map(|x| (x / 100.0).sin()).collect();
        v[n / 3] = f64::NAN;
        OmegaPlot {
            caption: "fast mode".into(),
            omega_mc: OmegaSeries::new(v.clone()),
            omega_ce: OmegaSeries::with_sigma(v.clone(), vec![0.1; n]),
            omega_mc_analytic: vec![-0.2; n],
            t,
            ..OmegaPlot::default()
        }
    }

    #[test]
    fn a_long_run_is_drawn_decimated_and_says_so() {
        let p = plot(2 * MAX_DRAWN_SAMPLES);
        let d = decimated(&p);
        let n = d.t.len();
        assert!(
            (MAX_DRAWN_SAMPLES..MAX_DRAWN_SAMPLES + 10).contains(&n),
            "{n}"
        );
        assert_eq!(d.omega_mc.values.len(), n);
        assert_eq!(d.omega_ce.sigma.as_ref().map(Vec::len), Some(n));
        assert!(d.omega_me.values.is_empty());
        assert_eq!(d.t[n - 1], p.t[p.t.len() - 1]);
        // The gap is kept, so the line still breaks there.
        assert!(d.omega_mc.values.iter().any(|v| v.is_nan()));
        assert_eq!(
            d.caption,
            format!(
                "fast mode; drawn from 1 sample in 2 of {}",
                2 * MAX_DRAWN_SAMPLES
            )
        );
    }

    #[test]
    fn a_run_up_to_the_bound_is_drawn_whole() {
        let p = plot(MAX_DRAWN_SAMPLES);
        assert!(matches!(decimated(&p), Cow::Borrowed(_)));
    }
}
