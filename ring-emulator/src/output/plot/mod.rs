//! PNG figures in the style of the paper: white background, axis labels with
//! units, a legend, a caption line naming the physics model.
//!
//! Drawing uses `plotters` with only its bitmap backend, line series and
//! `ab_glyph` text; PNG encoding uses the `png` crate directly (plotters'
//! own encoder would pull in the whole `image` crate). Text is set in
//! DejaVu Sans, embedded in the binary from `ring-emulator/assets/`
//! (Bitstream Vera license, see `assets/DejaVuSans-LICENSE.txt`), so no
//! system font is needed at run time.
//!
//! Every function renders in memory and writes the file only at the end;
//! on error no file is written.

mod backend;
mod heatmap;
mod line;
mod omega;
mod path;

pub use heatmap::{heatmap_png, Heatmap};
pub use line::{line_png, linear_fit, LinePlot, RightAxis, Series};
pub use omega::{omega_png, OmegaPlot, OmegaSeries, StepWindow};
pub use path::{path_png, PathPlot};

use std::error::Error;
use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::error::OutputError;

/// DejaVu Sans 2.37 (Debian `fonts-dejavu-core`), unmodified.
pub(crate) static FONT_TTF: &[u8] = include_bytes!("../../../assets/DejaVuSans.ttf");

/// The font family name the figures use; registered on first use.
const FAMILY: &str = "sans-serif";

/// An sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    fn pc(self) -> RGBColor {
        RGBColor(self.0, self.1, self.2)
    }
}

/// Colours of the three angular velocities, as in the paper's figures.
pub mod colors {
    use super::Rgb;
    /// omega_mc: gold.
    pub(crate) const OMEGA_MC: Rgb = Rgb(222, 160, 0);
    /// omega_me: blue.
    pub(crate) const OMEGA_ME: Rgb = Rgb(31, 100, 200);
    /// omega_ce: green.
    pub(crate) const OMEGA_CE: Rgb = Rgb(30, 150, 60);
    /// A qualitative palette for other series.
    pub(crate) const PALETTE: [Rgb; 8] = [
        Rgb(31, 100, 200),
        Rgb(222, 120, 0),
        Rgb(30, 150, 60),
        Rgb(200, 40, 40),
        Rgb(130, 80, 180),
        Rgb(140, 86, 75),
        Rgb(220, 90, 170),
        Rgb(90, 90, 90),
    ];
}

/// Viridis-like colour map: `u` in [0, 1] (clamped; NaN gives grey).
pub(crate) fn viridis(u: f64) -> Rgb {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    if u.is_nan() {
        return Rgb(190, 190, 190);
    }
    let x = u.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: u8, q: u8| (p as f64 + (q as f64 - p as f64) * f).round() as u8;
    Rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

pub(crate) fn ensure_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for fam in [FAMILY, "serif", "monospace"] {
            // The embedded font is known to be valid; a failure would only
            // make text disappear, so it is not fatal.
            let _ = plotters::style::register_font(fam, FontStyle::Normal, FONT_TTF);
        }
    });
}

pub(crate) type DrawResult = Result<(), Box<dyn Error>>;
pub(crate) type Area<'a> = DrawingArea<backend::Fig<'a>, Shift>;
/// A chart with two linear f64 axes, as every figure here draws.
pub(crate) type Chart<'a, 'b> = ChartContext<
    'a,
    backend::Fig<'b>,
    plotters::coord::cartesian::Cartesian2d<
        plotters::coord::types::RangedCoordf64,
        plotters::coord::types::RangedCoordf64,
    >,
>;

pub(crate) fn font(size: f64) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&BLACK)
}

/// Renders a `w`×`h` figure with `draw` and writes it as PNG to `path`.
pub(crate) fn render<F>(path: &Path, (w, h): (u32, u32), draw: F) -> Result<(), OutputError>
where
    F: FnOnce(&Area<'_>) -> DrawResult,
{
    if w < 64 || h < 64 || w > 8192 || h > 8192 {
        return Err(OutputError::data(path, format!("bad figure size {w}x{h}")));
    }
    ensure_font();
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let root = backend::Fig(BitMapBackend::with_buffer(&mut buf, (w, h))).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| OutputError::data(path, e.to_string()))?;
        draw(&root).map_err(|e| OutputError::data(path, format!("drawing failed: {e}")))?;
        root.present()
            .map_err(|e| OutputError::data(path, e.to_string()))?;
    }
    let png = encode_png(&buf, w, h).map_err(|e| OutputError::data(path, e.to_string()))?;
    super::dir::write_file(path, &png)
}

/// Encodes 8-bit RGB pixels as PNG.
pub(crate) fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::with_capacity(rgb.len() / 8);
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Balanced);
        let mut wr = enc.write_header()?;
        wr.write_image_data(rgb)?;
        wr.finish()?;
    }
    Ok(out)
}

/// Min and max of the finite values, padded by `pad` of the span; a
/// degenerate or empty range becomes a small range around it.
pub(crate) fn padded_range(vals: impl IntoIterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * (lo.abs() + hi.abs()).max(1e-300) {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return (lo - d, hi + d);
    }
    (lo - pad * span, hi + pad * span)
}

/// Axis tick label: shortest form, no float noise, no "-0".
pub(crate) fn tick(v: &f64) -> String {
    let r = (v * 1e9).round() / 1e9;
    if r == 0.0 {
        "0".into()
    } else if r.abs() >= 1e6 || r.abs() < 1e-4 {
        format!("{r:e}")
    } else {
        format!("{r}")
    }
}

/// A vertical viridis colour bar for values `v0..v1` in `area`, titled
/// `label`, with `margin_bottom` pixels left below it.
pub(crate) fn colour_bar(
    area: &Area<'_>,
    v0: f64,
    v1: f64,
    label: &str,
    margin_bottom: u32,
) -> DrawResult {
    let mut cb = ChartBuilder::on(area)
        .margin_top(60)
        .margin_bottom(margin_bottom)
        .margin_left(10)
        .right_y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, v0..v1.max(v0 + 1e-12))?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .label_style(font(13.0))
        .y_label_formatter(&tick)
        .draw()?;
    bar_title(area, label)?;
    let n = 120;
    cb.draw_series((0..n).map(|k| {
        let a = v0 + (v1 - v0) * k as f64 / n as f64;
        let b = v0 + (v1 - v0) * (k + 1) as f64 / n as f64;
        let c = viridis((k as f64 + 0.5) / n as f64);
        Rectangle::new([(0.0, a), (1.0, b)], c.pc().filled())
    }))?;
    Ok(())
}

/// Draws `label` horizontally, centred, above a colour bar in `area`.
pub(crate) fn bar_title(area: &Area<'_>, label: &str) -> DrawResult {
    let (w, _) = area.dim_in_pixel();
    let style = font(14.0).pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Top,
    ));
    // "name (unit)" goes on two lines to fit the narrow strip.
    let lines: Vec<&str> = match label.find(" (") {
        Some(i) => vec![&label[..i], &label[i + 1..]],
        None => vec![label],
    };
    for (k, l) in lines.iter().enumerate() {
        let y = 14 + 18 * k as i32;
        area.draw(&Text::new(
            l.to_string(),
            (w as i32 / 2 - 20, y),
            style.clone(),
        ))?;
    }
    Ok(())
}

/// The legend corner that hides the fewest points: counts the points in a
/// box of 40 % x 30 % of the plot at each corner.
pub(crate) fn legend_corner(
    points: impl IntoIterator<Item = (f64, f64)>,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> SeriesLabelPosition {
    let (bw, bh) = (0.4 * (x1 - x0), 0.3 * (y1 - y0));
    // Upper right, lower right, upper left, lower left: the order of
    // preference on ties.
    let mut counts = [0usize; 4];
    for (x, y) in points {
        let right = x >= x1 - bw;
        let left = x <= x0 + bw;
        let top = y >= y1 - bh;
        let bottom = y <= y0 + bh;
        counts[0] += (right && top) as usize;
        counts[1] += (right && bottom) as usize;
        counts[2] += (left && top) as usize;
        counts[3] += (left && bottom) as usize;
    }
    let best = (0..4).min_by_key(|&i| counts[i]).unwrap_or(0);
    [
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::LowerRight,
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::LowerLeft,
    ][best]
        .clone()
}

/// Draws the legend box, in the same style on every figure.
pub(crate) fn draw_legend<'a, 'b, 'c: 'a, CT: CoordTranslate>(
    mut labels: plotters::chart::SeriesLabelStyle<'a, 'b, backend::Fig<'c>, CT>,
    corner: &SeriesLabelPosition,
    area_size: u32,
) -> DrawResult {
    labels
        .position(corner.clone())
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(120, 120, 120))
        .label_font(font(15.0))
        .legend_area_size(area_size)
        .draw()?;
    Ok(())
}

/// Splits `values` into runs of finite points, so a NaN makes a gap.
pub(crate) fn finite_runs(xs: &[f64], ys: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for (&x, &y) in xs.iter().zip(ys) {
        if x.is_finite() && y.is_finite() {
            cur.push((x, y));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// Draws the caption line (small, grey, left aligned) into `area`.
pub(crate) fn draw_caption(area: &Area<'_>, caption: &str) -> DrawResult {
    if !caption.is_empty() {
        let style = font(15.0).color(&RGBColor(70, 70, 70));
        area.draw(&Text::new(caption.to_string(), (12, 4), style))?;
    }
    Ok(())
}

/// Splits off a caption strip at the bottom when there is a caption.
pub(crate) fn with_caption<'a>(root: &Area<'a>, caption: &str) -> DrawResult2<'a> {
    let (_, h) = root.dim_in_pixel();
    if caption.is_empty() {
        return Ok((root.clone(), None));
    }
    let (top, bottom) = root.split_vertically(h.saturating_sub(26));
    draw_caption(&bottom, caption)?;
    Ok((top, Some(bottom)))
}

pub(crate) type DrawResult2<'a> = Result<(Area<'a>, Option<Area<'a>>), Box<dyn Error>>;

/// Checks that two slices have the same length.
pub(crate) fn same_len(path: &Path, what: &str, a: usize, b: usize) -> Result<(), OutputError> {
    if a != b {
        return Err(OutputError::data(
            path,
            format!("{what}: {b} values for {a} samples"),
        ));
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod test_util {
    use std::path::PathBuf;

    /// A fresh empty temporary directory for one test.
    pub(crate) fn tmpdir(tag: &str) -> PathBuf {
        use std::sync::atomic::{AtomicU32, Ordering};
        static N: AtomicU32 = AtomicU32::new(0);
        let d = std::env::temp_dir().join(format!(
            "loopy-output-{}-{}-{}",
            tag,
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// Asserts `path` is a PNG of non-trivial size.
    pub(crate) fn assert_png(path: &std::path::Path) {
        let b = std::fs::read(path).unwrap();
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        assert!(b.len() > 5_000, "PNG too small: {} bytes", b.len());
        assert_eq!(&b[12..16], b"IHDR");
    }
}
