//! The path of one cell on the floor, coloured by its tangential speed,
//! with a colour bar (the paper's trajectory figure).

use std::path::Path;

use plotters::prelude::*;

use super::{font, padded_range, render, same_len, viridis, with_caption, DrawResult};
use crate::output::error::OutputError;

/// Labels and context for [`path_png`].
#[derive(Debug, Clone, PartialEq)]
pub struct PathPlot {
    /// Title above the plot.
    pub title: String,
    /// Caption line naming the physics model.
    pub caption: String,
    /// Colour bar label with unit.
    pub speed_label: String,
    /// Optional ring outline (world positions of all cells at one instant,
    /// m), drawn in grey for context.
    pub ring: Option<Vec<[f64; 2]>>,
    /// Figure size in pixels.
    pub size: (u32, u32),
}

impl Default for PathPlot {
    fn default() -> Self {
        PathPlot {
            title: String::new(),
            caption: String::new(),
            speed_label: "tangential speed (m/s)".into(),
            ring: None,
            size: (900, 760),
        }
    }
}

/// Most segments drawn; longer paths are decimated evenly.
const MAX_POINTS: usize = 20_000;

/// Writes the path `xs`, `ys` (m, world frame) coloured by `speeds` (one
/// per point, e.g. m/s) to `path` as PNG. Axes have equal scale. The start
/// is marked with a black dot, the end with a black ring.
pub fn path_png(
    path: impl AsRef<Path>,
    xs: &[f64],
    ys: &[f64],
    speeds: &[f64],
    plot: &PathPlot,
) -> Result<(), OutputError> {
    let path = path.as_ref();
    same_len(path, "y", xs.len(), ys.len())?;
    same_len(path, "speed", xs.len(), speeds.len())?;
    if xs.len() < 2 {
        return Err(OutputError::data(path, "need at least two path points"));
    }
    let step = xs.len().div_ceil(MAX_POINTS);
    let idx: Vec<usize> = (0..xs.len()).step_by(step).collect();

    let ring = plot.ring.clone().unwrap_or_default();
    let (mut xa, mut xb) = padded_range(xs.iter().copied().chain(ring.iter().map(|p| p[0])), 0.06);
    let (mut ya, mut yb) = padded_range(ys.iter().copied().chain(ring.iter().map(|p| p[1])), 0.06);
    let (s0, s1) = padded_range(speeds.iter().copied(), 0.0);

    // Equal aspect: widen the narrower range to the plotting area's shape.
    let (w, h) = plot.size;
    let bar_w = 150u32;
    let caption_h = if plot.caption.is_empty() { 0 } else { 26 };
    let pw = (w.saturating_sub(bar_w + 24 + 78)).max(10) as f64;
    let ph = (h.saturating_sub(caption_h + 24 + 40 + 48)).max(10) as f64;
    let (dx, dy) = (xb - xa, yb - ya);
    if dx / pw > dy / ph {
        let want = dx / pw * ph;
        let c = 0.5 * (ya + yb);
        ya = c - want / 2.0;
        yb = c + want / 2.0;
    } else {
        let want = dy / ph * pw;
        let c = 0.5 * (xa + xb);
        xa = c - want / 2.0;
        xb = c + want / 2.0;
    }
    let norm = move |s: f64| {
        if s1 > s0 {
            (s - s0) / (s1 - s0)
        } else {
            0.5
        }
    };

    render(path, plot.size, |root| -> DrawResult {
        let (area, _) = with_caption(root, &plot.caption)?;
        let (main, bar) = area.split_horizontally(w - bar_w);
        let mut chart = ChartBuilder::on(&main)
            .caption(&plot.title, font(22.0))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(78)
            .build_cartesian_2d(xa..xb, ya..yb)?;
        chart
            .configure_mesh()
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(225, 225, 225))
            .x_desc("x (m)")
            .y_desc("y (m)")
            .axis_desc_style(font(17.0))
            .label_style(font(14.0))
            .x_label_formatter(&super::tick)
            .y_label_formatter(&super::tick)
            .draw()?;

        if ring.len() >= 2 {
            let grey = RGBColor(170, 170, 170);
            let mut closed: Vec<(f64, f64)> = ring.iter().map(|p| (p[0], p[1])).collect();
            closed.push(closed[0]);
            chart.draw_series(LineSeries::new(closed, grey.stroke_width(1)))?;
            chart.draw_series(
                ring.iter()
                    .map(|p| Circle::new((p[0], p[1]), 3, grey.filled())),
            )?;
        }

        chart.draw_series(idx.windows(2).filter_map(|w| {
            let (i, j) = (w[0], w[1]);
            let ok = [xs[i], ys[i], xs[j], ys[j]].iter().all(|v| v.is_finite());
            ok.then(|| {
                let c = viridis(norm(0.5 * (speeds[i] + speeds[j])));
                PathElement::new(vec![(xs[i], ys[i]), (xs[j], ys[j])], c.pc().stroke_width(3))
            })
        }))?;
        let last = xs.len() - 1;
        chart.draw_series([
            Circle::new((xs[0], ys[0]), 6, BLACK.filled()),
            Circle::new((xs[last], ys[last]), 6, BLACK.stroke_width(2)),
        ])?;

        // Colour bar.
        super::colour_bar(&bar, s0, s1, &plot.speed_label, 60)
    })
}
