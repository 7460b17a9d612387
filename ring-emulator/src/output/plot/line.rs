//! Generic XY figure: several series, error bars, linear fits with the
//! slope in the legend, and an optional right-hand y axis.
//!
//! Used for omega against v (with fits) and for the failure experiment
//! (omega against failed motors, turning distance on the right axis).

use std::path::Path;

use plotters::prelude::*;

use super::{font, padded_range, render, same_len, with_caption, DrawResult, Rgb};
use crate::output::error::OutputError;

/// One XY series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label; with `fit`, the slope is appended.
    pub label: String,
    /// x of each point.
    pub xs: Vec<f64>,
    /// y of each point.
    pub ys: Vec<f64>,
    /// Symmetric error (e.g. std across cells) per point, drawn as bars.
    pub y_err: Option<Vec<f64>>,
    /// Colour of line, markers and bars.
    pub color: Rgb,
    /// Draw a marker at each point.
    pub markers: bool,
    /// Join the points with a line.
    pub line: bool,
    /// Draw the joining line dashed.
    pub dashed: bool,
    /// Add a least-squares line y = a x + b (dashed) and put
    /// "slope a" in the legend.
    pub fit: bool,
}

impl Series {
    /// A solid line with markers, no error bars, no fit.
    pub fn new(label: impl Into<String>, xs: Vec<f64>, ys: Vec<f64>, color: Rgb) -> Self {
        Series {
            label: label.into(),
            xs,
            ys,
            y_err: None,
            color,
            markers: true,
            line: true,
            dashed: false,
            fit: false,
        }
    }
}

/// A second y axis on the right, with its own series.
#[derive(Debug, Clone, PartialEq)]
pub struct RightAxis {
    /// Axis label with unit, e.g. `"turning distance (rad)"`.
    pub y_label: String,
    /// The series drawn against it.
    pub series: Vec<Series>,
}

/// Everything [`line_png`] draws.
#[derive(Debug, Clone, PartialEq)]
pub struct LinePlot {
    /// Title above the plot.
    pub title: String,
    /// Caption line naming the physics model.
    pub caption: String,
    /// x axis label with unit.
    pub x_label: String,
    /// Left y axis label with unit.
    pub y_label: String,
    /// The series on the left axis.
    pub series: Vec<Series>,
    /// A second y axis, if any.
    pub right: Option<RightAxis>,
    /// Draw a thin horizontal line at y = 0 (left axis).
    pub zero_line: bool,
    /// Figure size in pixels.
    pub size: (u32, u32),
}

impl Default for LinePlot {
    fn default() -> Self {
        LinePlot {
            title: String::new(),
            caption: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            series: Vec::new(),
            right: None,
            zero_line: true,
            size: (900, 600),
        }
    }
}

/// Least-squares line through the finite points: `Some((slope, intercept))`,
/// or `None` with fewer than two distinct x.
pub fn linear_fit(xs: &[f64], ys: &[f64]) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64)> = xs
        .iter()
        .zip(ys)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| (*x, *y))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let a = sxy / sxx;
    Some((a, my - a * mx))
}

fn check(path: &Path, s: &Series) -> Result<(), OutputError> {
    same_len(path, &s.label, s.xs.len(), s.ys.len())?;
    if let Some(e) = &s.y_err {
        same_len(path, &s.label, s.xs.len(), e.len())?;
    }
    Ok(())
}

fn y_extent(series: &[Series]) -> Vec<f64> {
    let mut v = Vec::new();
    for s in series {
        for (i, y) in s.ys.iter().enumerate() {
            let e = s.y_err.as_ref().map_or(0.0, |e| e[i].abs());
            let e = if e.is_finite() { e } else { 0.0 };
            v.push(y + e);
            v.push(y - e);
        }
    }
    v
}

/// The two axes' ranges and the legend corner of one figure.
struct Frame {
    x: (f64, f64),
    y: (f64, f64),
    right: (f64, f64),
    corner: SeriesLabelPosition,
}

fn frame(plot: &LinePlot, right_series: &[Series]) -> Frame {
    let x = padded_range(
        plot.series
            .iter()
            .chain(right_series)
            .flat_map(|s| s.xs.iter().copied()),
        0.05,
    );
    let mut left_y = y_extent(&plot.series);
    if plot.zero_line {
        left_y.push(0.0);
    }
    let (y0, y1) = padded_range(left_y, 0.08);
    let (r0, r1) = padded_range(y_extent(right_series), 0.08);

    // Legend placement: right-axis points mapped onto the left axis range.
    let mut pts: Vec<(f64, f64)> = Vec::new();
    for s in &plot.series {
        pts.extend(s.xs.iter().copied().zip(s.ys.iter().copied()));
    }
    for s in right_series {
        let to_left = |r: f64| y0 + (r - r0) / (r1 - r0) * (y1 - y0);
        pts.extend(s.xs.iter().copied().zip(s.ys.iter().map(|&r| to_left(r))));
    }
    let corner = super::legend_corner(pts, x, (y0, y1));
    Frame {
        x,
        y: (y0, y1),
        right: (r0, r1),
        corner,
    }
}

/// What one series draws, in data coordinates.
struct Shapes {
    label: String,
    /// The finite points.
    pts: Vec<(f64, f64)>,
    /// Error bars: a vertical line and two caps per point.
    bars: Vec<Vec<(f64, f64)>>,
    /// The least-squares line's two ends.
    fit: Option<[(f64, f64); 2]>,
}

fn shapes(s: &Series, suffix: &str, x_span: f64) -> Shapes {
    let pts: Vec<(f64, f64)> =
        s.xs.iter()
            .zip(&s.ys)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(x, y)| (*x, *y))
            .collect();
    let fit = if s.fit {
        linear_fit(&s.xs, &s.ys)
    } else {
        None
    };
    let label = match fit {
        Some((a, _)) => format!("{}{suffix}: slope {}", s.label, fmt_num(a)),
        None => format!("{}{suffix}", s.label),
    };
    let mut bars = Vec::new();
    if let Some(err) = &s.y_err {
        let cap = 0.008 * x_span;
        for (i, (&x, &y)) in s.xs.iter().zip(&s.ys).enumerate() {
            let e = err[i].abs();
            if x.is_finite() && y.is_finite() && e.is_finite() && e > 0.0 {
                bars.push(vec![(x, y - e), (x, y + e)]);
                bars.push(vec![(x - cap, y - e), (x + cap, y - e)]);
                bars.push(vec![(x - cap, y + e), (x + cap, y + e)]);
            }
        }
    }
    let fit = fit.map(|(a, b)| {
        let (lo, hi) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                (l.min(p.0), h.max(p.0))
            });
        [(lo, a * lo + b), (hi, a * hi + b)]
    });
    Shapes {
        label,
        pts,
        bars,
        fit,
    }
}

/// The legend glyph of a series: two segments (with a gap when dashed,
/// touching when solid, empty when there is no line) and a marker.
#[derive(Clone, Copy)]
struct Glyph {
    segments: [(i32, i32); 2],
    line_width: u32,
    marker_radius: i32,
}

fn glyph(s: &Series) -> Glyph {
    let segments = match (s.line, s.dashed) {
        (true, true) => [(0, 4), (16, 20)],
        (true, false) => [(0, 10), (10, 20)],
        _ => [(10, 10), (10, 10)],
    };
    Glyph {
        segments,
        line_width: if s.line { 2 } else { 0 },
        marker_radius: if s.markers { 4 } else { 0 },
    }
}

/// Writes the XY figure to `path` as PNG.
pub fn line_png(path: impl AsRef<Path>, plot: &LinePlot) -> Result<(), OutputError> {
    let path = path.as_ref();
    let right_series: &[Series] = plot.right.as_ref().map_or(&[], |r| &r.series);
    if plot
        .series
        .iter()
        .chain(right_series)
        .all(|s| s.xs.is_empty())
    {
        return Err(OutputError::data(path, "no data to plot"));
    }
    for s in plot.series.iter().chain(right_series) {
        check(path, s)?;
    }
    let Frame {
        x: (x0, x1),
        y: (y0, y1),
        right: (r0, r1),
        corner,
    } = frame(plot, right_series);

    render(path, plot.size, |root| -> DrawResult {
        let (area, _) = with_caption(root, &plot.caption)?;
        let mut builder = ChartBuilder::on(&area);
        builder
            .caption(&plot.title, font(22.0))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(78);
        if plot.right.is_some() {
            builder.right_y_label_area_size(78);
        }
        let mut chart = builder
            .build_cartesian_2d(x0..x1, y0..y1)?
            .set_secondary_coord(x0..x1, r0..r1);
        chart
            .configure_mesh()
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(222, 222, 222))
            .x_desc(plot.x_label.clone())
            .y_desc(plot.y_label.clone())
            .axis_desc_style(font(17.0))
            .label_style(font(14.0))
            .x_label_formatter(&super::tick)
            .y_label_formatter(&super::tick)
            .draw()?;
        if let Some(r) = &plot.right {
            chart
                .configure_secondary_axes()
                .y_desc(r.y_label.clone())
                .axis_desc_style(font(17.0))
                .label_style(font(14.0))
                .y_label_formatter(&super::tick)
                .draw()?;
        }
        if plot.zero_line && y0 < 0.0 && y1 > 0.0 {
            chart.draw_series(LineSeries::new(
                [(x0, 0.0), (x1, 0.0)],
                RGBColor(150, 150, 150).stroke_width(1),
            ))?;
        }

        // The primary and secondary charts are different types in plotters,
        // so the draw calls go through a macro.
        macro_rules! draw_one {
            ($draw:ident, $s:expr, $suffix:expr) => {{
                let s: &Series = $s;
                let col = s.color.pc();
                let shapes = shapes(s, $suffix, x1 - x0);
                let glyph = glyph(s);
                chart.$draw(
                    shapes
                        .bars
                        .into_iter()
                        .map(|b| PathElement::new(b, col.stroke_width(1))),
                )?;
                if let Some(ends) = shapes.fit {
                    chart.$draw(DashedLineSeries::new(ends, 8, 5, col.stroke_width(1)))?;
                }
                let pts = shapes.pts;
                if s.line && pts.len() >= 2 {
                    if s.dashed {
                        chart.$draw(DashedLineSeries::new(
                            pts.clone(),
                            8,
                            5,
                            col.stroke_width(2),
                        ))?;
                    } else {
                        chart.$draw(LineSeries::new(pts.clone(), col.stroke_width(2)))?;
                    }
                }
                let markers: &[(f64, f64)] = if s.markers { &pts } else { &[] };
                chart
                    .$draw(markers.iter().map(|&p| Circle::new(p, 4, col.filled())))?
                    .label(shapes.label)
                    .legend(move |(x, y)| {
                        let [a, b] = glyph.segments;
                        let style = col.stroke_width(glyph.line_width);
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(a.0, 0), (a.1, 0)], style)
                            + PathElement::new(vec![(b.0, 0), (b.1, 0)], style)
                            + Circle::new((10, 0), glyph.marker_radius, col.filled())
                    });
            }};
        }

        for s in &plot.series {
            draw_one!(draw_series, s, "");
        }
        if let Some(r) = &plot.right {
            for s in &r.series {
                draw_one!(draw_secondary_series, s, " (right axis)");
            }
        }

        super::draw_legend(chart.configure_series_labels(), &corner, 30)
    })
}

/// Four significant digits, plain or scientific.
fn fmt_num(v: f64) -> String {
    if v == 0.0 {
        // log10(0) is -inf: no digit count to take.
        return "0".into();
    }
    if v.abs() >= 1e-3 && v.abs() < 1e4 {
        let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 8) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_and_format() {
        let (a, b) = linear_fit(&[0.0, 1.0, 2.0], &[1.0, 3.0, 5.0]).unwrap();
        assert!((a - 2.0).abs() < 1e-12 && (b - 1.0).abs() < 1e-12);
        assert!(linear_fit(&[1.0, 1.0], &[0.0, 2.0]).is_none());
        assert_eq!(fmt_num(0.17453), "0.1745");
        assert_eq!(fmt_num(0.0), "0");
        assert_eq!(fmt_num(-0.0), "0");
        assert_eq!(fmt_num(-2.0), "-2.000");
        assert_eq!(fmt_num(1.5e-5), "1.500e-5");
    }
}
