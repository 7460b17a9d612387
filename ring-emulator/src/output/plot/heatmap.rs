//! A grid map of values with per-cell labels: the morphology space
//! (beta × gamma_act, coloured by lobe amplitude, labelled by lobe count).

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{font, padded_range, render, viridis, with_caption, DrawResult};
use crate::output::error::OutputError;

/// Everything [`heatmap_png`] draws. Row `r`, column `c` is the cell at
/// `y = ys[r]`, `x = xs[c]`; rows go upwards.
#[derive(Debug, Clone, PartialEq)]
pub struct Heatmap {
    /// Title above the plot.
    pub title: String,
    /// Caption line naming the physics model.
    pub caption: String,
    /// x axis label, e.g. `"β"`.
    pub x_label: String,
    /// y axis label, e.g. `"γ_act"`.
    pub y_label: String,
    /// Column values (tick labels), left to right.
    pub xs: Vec<f64>,
    /// Row values (tick labels), bottom to top.
    pub ys: Vec<f64>,
    /// `values[r][c]`, mapped to colour; NaN draws grey ("no data").
    pub values: Vec<Vec<f64>>,
    /// Optional text per cell (e.g. lobe count), `labels[r][c]`.
    pub labels: Option<Vec<Vec<String>>>,
    /// Colour bar label with unit, e.g. `"lobe amplitude (rad)"`.
    pub value_label: String,
    /// Figure size in pixels.
    pub size: (u32, u32),
}

impl Default for Heatmap {
    fn default() -> Self {
        Heatmap {
            title: String::new(),
            caption: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            xs: Vec::new(),
            ys: Vec::new(),
            values: Vec::new(),
            labels: None,
            value_label: String::new(),
            size: (900, 700),
        }
    }
}

/// Writes the grid map to `path` as PNG.
pub fn heatmap_png(path: impl AsRef<Path>, map: &Heatmap) -> Result<(), OutputError> {
    let path = path.as_ref();
    let (nc, nr) = (map.xs.len(), map.ys.len());
    if nc == 0 || nr == 0 {
        return Err(OutputError::data(path, "empty grid"));
    }
    let bad_shape = |m: &str| OutputError::data(path, format!("{m} must be {nr} rows of {nc}"));
    if map.values.len() != nr || map.values.iter().any(|r| r.len() != nc) {
        return Err(bad_shape("values"));
    }
    if let Some(l) = &map.labels {
        if l.len() != nr || l.iter().any(|r| r.len() != nc) {
            return Err(bad_shape("labels"));
        }
    }
    let (v0, v1) = padded_range(map.values.iter().flatten().copied(), 0.0);
    let norm = move |v: f64| if v1 > v0 { (v - v0) / (v1 - v0) } else { 0.5 };
    let (w, _) = map.size;
    let bar_w = 150u32;
    let tick = |vals: &[f64], i: f64| -> String {
        let k = i.round();
        if (i - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < vals.len() {
            short(vals[k as usize])
        } else {
            String::new()
        }
    };

    render(path, map.size, |root| -> DrawResult {
        let (area, _) = with_caption(root, &map.caption)?;
        let (main, bar) = area.split_horizontally(w - bar_w);
        // Cell (r, c) spans [c - 0.5, c + 0.5] x [r - 0.5, r + 0.5].
        let mut chart = ChartBuilder::on(&main)
            .caption(&map.title, font(22.0))
            .margin(12)
            .x_label_area_size(52)
            .y_label_area_size(78)
            .build_cartesian_2d(-0.5..nc as f64 - 0.5, -0.5..nr as f64 - 0.5)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(nc.max(2) * 2 + 1)
            .y_labels(nr.max(2) * 2 + 1)
            .x_label_formatter(&|v| tick(&map.xs, *v))
            .y_label_formatter(&|v| tick(&map.ys, *v))
            .x_desc(map.x_label.clone())
            .y_desc(map.y_label.clone())
            .axis_desc_style(font(17.0))
            .label_style(font(14.0))
            .draw()?;
        for r in 0..nr {
            for c in 0..nc {
                let v = map.values[r][c];
                let col = viridis(if v.is_finite() { norm(v) } else { f64::NAN });
                let (x, y) = (c as f64, r as f64);
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                    col.pc().filled(),
                )))?;
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                    WHITE.stroke_width(1),
                )))?;
                if let Some(l) = &map.labels {
                    let text = &l[r][c];
                    if !text.is_empty() {
                        // Dark text on the light end of the map, light on dark.
                        let light = v.is_finite() && norm(v) > 0.55 || !v.is_finite();
                        let tc = if light { BLACK } else { WHITE };
                        let style = font(18.0)
                            .color(&tc)
                            .pos(Pos::new(HPos::Center, VPos::Center));
                        chart.draw_series(std::iter::once(Text::new(
                            text.clone(),
                            (x, y),
                            style,
                        )))?;
                    }
                }
            }
        }

        super::colour_bar(&bar, v0, v1, &map.value_label, 70)
    })
}

/// A compact tick label: integers plain, others with up to 3 decimals.
fn short(v: f64) -> String {
    if v == v.round() && v.abs() < 1e9 {
        format!("{}", v as i64)
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}
