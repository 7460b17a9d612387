//! A self-contained HTML page that plays the ring (no external scripts, no
//! network): an inline `<canvas>` and a little JavaScript.
//!
//! Cells are drawn as circles coloured by a per-cell value (joint angle or a
//! morphogen), links as lines, cell 0 highlighted with a red ring, and the
//! centroid's path as a grey trail. Controls: play/pause, a speed slider and
//! a time scrubber. The page title shows the run's preset and physics model.
//!
//! Size: frames are decimated to at most [`Animation::max_frames`] (600 by
//! default) and coordinates are stored as integers on a grid of about
//! 1/5000 of the ring's extent, so a 36-cell run is a few hundred kB.
//! A large ring is decimated too, so that a browser draws it smoothly:
//! above [`MAX_DRAWN_CELLS`] cells only every K-th cell (from cell 0) is
//! kept, and the frames are cut so that the page holds at most
//! [`MAX_DRAWN_POINTS`] points; the page says so under its title.

use std::fmt::Write as _;
use std::path::Path;

use super::error::OutputError;
use super::scene::{scene_json, Scene, SceneFrame};

/// Most cells drawn per frame; a larger ring is drawn every K-th cell.
pub const MAX_DRAWN_CELLS: usize = 2000;

/// Most points (cells times frames) on a page.
pub const MAX_DRAWN_POINTS: usize = 600_000;

/// The frames and labels of an animation.
///
/// Fill it with [`push`](Self::push) while the run goes: it keeps at most
/// `2 * max_frames` frames in memory by dropping every other frame and
/// doubling its sampling stride when full, so memory stays bounded however
/// long the run.
#[derive(Debug, Clone, PartialEq)]
pub struct Animation {
    /// Main title, e.g. `"Loopy: 36 cells, preset calibrated (fidelity)"`.
    pub title: String,
    /// Second line, e.g. the physics model.
    pub subtitle: String,
    /// Legend for the cell colours, e.g. `"joint angle θ (rad)"`.
    pub color_label: String,
    /// Robot time of each frame, s.
    pub times: Vec<f64>,
    /// World position of each cell per frame, m.
    pub frames: Vec<Vec<[f64; 2]>>,
    /// Colour value of each cell per frame (any unit); empty for a single
    /// colour. If not empty, one row per frame.
    pub values: Vec<Vec<f64>>,
    /// Most frames written to the page (evenly decimated); lowered for a
    /// large ring to keep [`MAX_DRAWN_POINTS`].
    pub max_frames: usize,
    /// Cells in the ring (0 before the first sample).
    pub ring_cells: usize,
    /// Every this many cells are kept, from cell 0 (1 up to
    /// [`MAX_DRAWN_CELLS`] cells).
    pub cell_stride: usize,
    /// The world around the ring, if any ([`Animation::in_world`]).
    pub scene: Option<Scene>,
    /// The world at each frame (with a scene: one per frame).
    pub scene_frames: Vec<SceneFrame>,
    stride: usize,
    /// Samples still to skip before the next kept one.
    seen: usize,
}

impl Animation {
    /// An empty animation with the default 600 frames.
    pub fn new(title: impl Into<String>, subtitle: impl Into<String>) -> Self {
        Animation {
            title: title.into(),
            subtitle: subtitle.into(),
            color_label: "joint angle θ (rad)".into(),
            times: Vec::new(),
            frames: Vec::new(),
            values: Vec::new(),
            max_frames: 600,
            ring_cells: 0,
            cell_stride: 1,
            scene: None,
            scene_frames: Vec::new(),
            stride: 1,
            seen: 0,
        }
    }

    /// The same animation with the world drawn under the ring; every
    /// frame then comes with its [`SceneFrame`] ([`Animation::push_in_world`]).
    pub fn in_world(mut self, scene: Scene) -> Self {
        self.scene = Some(scene);
        self
    }

    /// Offers one sample; keeps it if it falls on the current stride.
    /// `values` may be empty (then no colour values are kept at all).
    pub fn push(&mut self, t: f64, positions: &[[f64; 2]], values: &[f64]) {
        self.push_in_world(t, positions, values, SceneFrame::default);
    }

    /// [`Animation::push`] with the world at this sample; `world` is only
    /// called for a kept sample of an animation with a scene.
    pub fn push_in_world(
        &mut self,
        t: f64,
        positions: &[[f64; 2]],
        values: &[f64],
        world: impl FnOnce() -> SceneFrame,
    ) {
        // `seen` counts down the samples to skip before the next kept one.
        if self.seen > 0 {
            self.seen -= 1;
            return;
        }
        self.seen = self.stride - 1;
        if self.times.is_empty() {
            self.fit_ring(positions.len());
        }
        let k = self.cell_stride;
        self.times.push(t);
        self.frames
            .push(positions.iter().step_by(k).copied().collect());
        if !values.is_empty() {
            self.values
                .push(values.iter().step_by(k).copied().collect());
        }
        if self.scene.is_some() {
            self.scene_frames.push(world());
        }
        let cap = 2 * self.max_frames.max(2);
        if self.frames.len() >= cap {
            keep_even(&mut self.times);
            keep_even(&mut self.frames);
            keep_even(&mut self.values);
            keep_even(&mut self.scene_frames);
            self.stride *= 2;
            // The frame just pushed sat at an odd index (cap is even) and
            // was dropped, so the next kept sample is half a new stride on.
            self.seen = self.stride / 2 - 1;
        }
    }
}

impl Animation {
    /// Sets the cell stride and frame count for a ring of `cells` cells.
    fn fit_ring(&mut self, cells: usize) {
        self.ring_cells = cells;
        self.cell_stride = cells.div_ceil(MAX_DRAWN_CELLS).max(1);
        let drawn = cells.div_ceil(self.cell_stride).max(1);
        self.max_frames = self.max_frames.min((MAX_DRAWN_POINTS / drawn).max(2));
    }

    /// What the page says of its decimation of a large ring, if any.
    fn decimation_note(&self, drawn: usize, frames: usize) -> Option<String> {
        (self.cell_stride > 1).then(|| {
            format!(
                "Decimated for the browser: 1 cell in {} of {} is drawn, from cell 0 \
                 ({drawn} points per frame), {frames} frames.",
                self.cell_stride, self.ring_cells
            )
        })
    }
}

/// Keeps the elements at even indices.
fn keep_even<T>(v: &mut Vec<T>) {
    let mut i = 0;
    v.retain(|_| {
        i += 1;
        (i - 1) % 2 == 0
    });
}

/// Writes `anim` as one self-contained HTML file.
pub fn write_html(path: impl AsRef<Path>, anim: &Animation) -> Result<(), OutputError> {
    let path = path.as_ref();
    let html = to_html(anim).map_err(|m| OutputError::data(path, m))?;
    super::dir::write_file(path, html.as_bytes())
}

/// The page as a string (what [`write_html`] writes).
pub(crate) fn to_html(anim: &Animation) -> Result<String, String> {
    let n_frames = anim.frames.len();
    if n_frames == 0 {
        return Err("no frames to animate".into());
    }
    if anim.times.len() != n_frames {
        return Err(format!("{} times for {n_frames} frames", anim.times.len()));
    }
    let cells = anim.frames[0].len();
    if cells == 0 || anim.frames.iter().any(|f| f.len() != cells) {
        return Err("every frame needs the same, non-zero number of cells".into());
    }
    let has_values = !anim.values.is_empty();
    if has_values && (anim.values.len() != n_frames || anim.values.iter().any(|v| v.len() != cells))
    {
        return Err("values need one row of one value per cell for every frame".into());
    }

    // Evenly spaced frame indices, first and last included.
    let max = anim.max_frames.max(2);
    let idx: Vec<usize> = if n_frames <= max {
        (0..n_frames).collect()
    } else {
        let mut v: Vec<usize> = (0..max)
            .map(|k| ((k as f64) * (n_frames - 1) as f64 / (max - 1) as f64).round() as usize)
            .collect();
        v.dedup();
        v
    };

    // Quantisation grid.
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for &i in &idx {
        for p in &anim.frames[i] {
            if p[0].is_finite() && p[1].is_finite() {
                x0 = x0.min(p[0]);
                x1 = x1.max(p[0]);
                y0 = y0.min(p[1]);
                y1 = y1.max(p[1]);
            }
        }
    }
    if !x0.is_finite() {
        return Err("no finite positions".into());
    }
    let extent = (x1 - x0).max(y1 - y0).max(1e-9);
    let q = 10f64.powf((extent / 5000.0).log10().floor());
    let (v0, v1) = if has_values {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for &i in &idx {
            for &v in &anim.values[i] {
                if v.is_finite() {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
        }
        if lo.is_finite() {
            (lo, hi)
        } else {
            (0.0, 1.0)
        }
    } else {
        (0.0, 1.0)
    };

    let mut data = String::with_capacity(idx.len() * cells * 12 + 1024);
    data.push_str("{\"cells\":");
    let _ = write!(data, "{cells},\"q\":{q:e},\"x0\":{x0},\"y0\":{y0},");
    let _ = write!(data, "\"v0\":{},\"v1\":{},", js_num(v0), js_num(v1));
    data.push_str("\"t\":[");
    for (k, &i) in idx.iter().enumerate() {
        if k > 0 {
            data.push(',');
        }
        let t = anim.times[i];
        let _ = write!(data, "{}", js_num((t * 1000.0).round() / 1000.0));
    }
    // Positions: per frame a flat list x0,y0,x1,y1,... in grid units from
    // (x0, y0); a missing (non-finite) coordinate is null.
    data.push_str("],\"p\":[");
    for (k, &i) in idx.iter().enumerate() {
        if k > 0 {
            data.push(',');
        }
        data.push('[');
        for (c, p) in anim.frames[i].iter().enumerate() {
            if c > 0 {
                data.push(',');
            }
            for (d, (&v, o)) in p.iter().zip([x0, y0]).enumerate() {
                if d > 0 {
                    data.push(',');
                }
                if v.is_finite() {
                    let _ = write!(data, "{}", ((v - o) / q).round() as i64);
                } else {
                    data.push_str("null");
                }
            }
        }
        data.push(']');
    }
    // Values: per frame one integer 0..255 per cell on [v0, v1], -1 = none.
    data.push_str("],\"v\":[");
    if has_values {
        for (k, &i) in idx.iter().enumerate() {
            if k > 0 {
                data.push(',');
            }
            data.push('[');
            for (c, &v) in anim.values[i].iter().enumerate() {
                if c > 0 {
                    data.push(',');
                }
                let u = if !v.is_finite() {
                    -1
                } else if v1 > v0 {
                    (((v - v0) / (v1 - v0)) * 255.0).round() as i64
                } else {
                    128
                };
                let _ = write!(data, "{u}");
            }
            data.push(']');
        }
    }
    data.push(']');
    if let Some(scene) = &anim.scene {
        if anim.scene_frames.len() != n_frames {
            return Err(format!(
                "{} world frames for {n_frames} frames",
                anim.scene_frames.len()
            ));
        }
        let frames: Vec<&SceneFrame> = idx.iter().map(|&i| &anim.scene_frames[i]).collect();
        let grid = |p: [f64; 2]| -> [i64; 2] {
            let g = |v: f64, o: f64| {
                let u = ((v - o) / q).round();
                // Far outside the page's grid: pinned, the canvas clips it.
                u.clamp(-1e12, 1e12) as i64
            };
            [g(p[0], x0), g(p[1], y0)]
        };
        data.push_str(",\"w\":");
        data.push_str(&scene_json(scene, &frames, &grid, q));
    }
    data.push('}');

    let title = html_escape(&anim.title);
    let subtitle = html_escape(&anim.subtitle);
    let note = anim
        .decimation_note(cells, idx.len())
        .map(|n| format!("\n<div class=\"sub\">{}</div>", html_escape(&n)))
        .unwrap_or_default();
    let meta = format!(
        "{{\"title\":{},\"subtitle\":{},\"label\":{}}}",
        js_str(&anim.title),
        js_str(&anim.subtitle),
        js_str(&anim.color_label)
    );
    let page = TEMPLATE
        .replace("@@TITLE@@", &title)
        .replace("@@SUBTITLE@@", &subtitle)
        .replace("@@NOTE@@", &note)
        .replace("@@META@@", &meta)
        .replace("@@DATA@@", &data);
    Ok(page)
}

fn js_num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "null".into()
    }
}

/// A JSON string literal safe inside `<script>`.
fn js_str(s: &str) -> String {
    serde_json::to_string(s)
        .unwrap_or_else(|_| "\"\"".into())
        .replace("</", "<\\/")
        .replace("<!--", "<\\!--")
}

fn html_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// The page; `@@...@@` are filled in by [`to_html`].
const TEMPLATE: &str = include_str!("animation.html");

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(n: usize, t: f64) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64 + 0.1 * t;
                [0.6 * a.cos() + 0.01 * t, 0.6 * a.sin()]
            })
            .collect()
    }

    #[test]
    fn a_world_is_drawn_frame_by_frame_with_its_forces() {
        use crate::output::scene::{Fill, Scene, SceneFrame, SceneLight, ScenePolygon};
        let scene = Scene {
            polygons: vec![ScenePolygon {
                points: vec![[0.6, -0.5], [0.8, -0.5], [0.8, 0.5], [0.6, 0.5]],
                fill: Fill::Obstacle,
            }],
            slope: Some((3.0, 0.0)),
            light: Some((SceneLight::Distant([0.0, 1.0]), 1.0)),
            force_scale: 0.05,
        };
        let mut a = Animation::new("world", "").in_world(scene);
        for k in 0..3000 {
            let t = k as f64 * 0.1;
            // Frame k's one contact pushes with k newtons: which frames
            // survive the decimation shows in the forces.
            a.push_in_world(t, &ring(36, t), &[], || SceneFrame {
                moved: vec![],
                forces: vec![[0.6, 0.0, -(k as f64), 0.0]],
            });
        }
        assert_eq!(a.scene_frames.len(), a.frames.len());
        for (t, f) in a.times.iter().zip(&a.scene_frames) {
            assert_eq!(f.forces[0][2], -(t * 10.0).round(), "frame at {t}");
        }
        let html = to_html(&a).unwrap();
        assert!(
            html.contains(",\"w\":{\"polys\":[{\"f\":1,\"p\":["),
            "{}",
            &html[..200]
        );
        assert!(html.contains("\"slope\":[3,0]"));
        assert!(html.contains("\"light\":{\"kind\":\"distant\",\"at\":[0,1],\"i\":1}"));
        assert!(html.contains("contact forces"));
    }

    #[test]
    fn html_has_data_and_no_urls() {
        let mut a = Animation::new("Loopy <36 cells> preset calibrated", "viscous friction");
        for k in 0..5000 {
            let t = k as f64 * 0.1;
            let th: Vec<f64> = (0..36).map(|i| (i as f64 + t).sin()).collect();
            a.push(t, &ring(36, t), &th);
        }
        assert!(a.frames.len() <= 1200, "bounded memory: {}", a.frames.len());
        let dir = crate::output::plot::test_util::tmpdir("anim");
        let p = dir.join("animation.html");
        write_html(&p, &a).unwrap();
        let html = std::fs::read_to_string(&p).unwrap();
        assert!(!html.to_lowercase().contains("http"), "no external URLs");
        assert!(!html.contains("<script src"));
        assert!(html.contains("<canvas"));
        assert!(html.contains("const D = {\"cells\":36,"));
        assert!(html.contains("&lt;36 cells&gt;"), "title escaped");
        assert!(html.contains("viscous friction"));
        // 600 frames of 72 coordinates each.
        let p_start = html.find("\"p\":[").unwrap();
        let p_end = html.find("],\"v\":[").unwrap();
        let frames = html[p_start..p_end].split("],[").count();
        assert_eq!(frames, 600);
        assert!(html.len() < 2_000_000, "size {}", html.len());
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_large_ring_is_decimated_and_the_page_says_so() {
        let n = 100_000;
        let mut a = Animation::new("Loopy: 100000 cells", "fast mode");
        let th = vec![0.5; n];
        for k in 0..1000 {
            a.push(k as f64 * 0.05, &ring(n, k as f64 * 0.05), &th);
        }
        assert_eq!((a.ring_cells, a.cell_stride), (n, 50));
        assert_eq!(a.max_frames, MAX_DRAWN_POINTS / MAX_DRAWN_CELLS);
        assert!(a.frames.iter().all(|f| f.len() == MAX_DRAWN_CELLS));
        assert!(a.values.iter().all(|v| v.len() == MAX_DRAWN_CELLS));
        // Cell 0 is kept, then every 50th.
        assert_eq!(a.frames[3][0], ring(n, a.times[3])[0]);
        assert_eq!(a.frames[3][7], ring(n, a.times[3])[350]);
        assert!(a.frames.len() < 2 * a.max_frames, "bounded memory");
        let html = to_html(&a).unwrap();
        assert!(html.contains(
            "<div class=\"sub\">Decimated for the browser: 1 cell in 50 of 100000 is drawn, \
             from cell 0 (2000 points per frame), 300 frames.</div>"
        ));
        assert!(html.contains("const D = {\"cells\":2000,"));
        let p_start = html.find("\"p\":[").unwrap();
        let p_end = html.find("],\"v\":[").unwrap();
        assert_eq!(html[p_start..p_end].split("],[").count(), 300);
        assert!(html.len() < 20_000_000, "size {}", html.len());
    }

    #[test]
    fn a_ring_up_to_the_bound_is_drawn_whole() {
        let mut a = Animation::new("x", "y");
        for k in 0..10 {
            a.push(k as f64, &ring(MAX_DRAWN_CELLS, 0.0), &[]);
        }
        assert_eq!((a.cell_stride, a.max_frames), (1, 300));
        let mut b = Animation::new("x", "y");
        b.push(0.0, &ring(253, 0.0), &[]);
        b.push(1.0, &ring(253, 0.0), &[]);
        assert_eq!((b.cell_stride, b.max_frames), (1, 600));
        let html = to_html(&b).unwrap();
        assert!(html.contains("<div class=\"sub\">y</div>\n<canvas"));
        assert!(!html.contains("Decimated"));
    }

    #[test]
    fn push_keeps_even_spacing() {
        let mut a = Animation::new("x", "y");
        a.max_frames = 4;
        for k in 0..100 {
            a.push(k as f64, &ring(3, 0.0), &[]);
        }
        let d: Vec<f64> = a.times.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(d.iter().all(|&x| x == d[0]), "{:?}", a.times);
        assert_eq!(a.times[0], 0.0);
        assert!(a.frames.len() < 8 && a.frames.len() >= 4);
    }

    #[test]
    fn rejects_bad_input() {
        let a = Animation::new("x", "y");
        assert!(to_html(&a).is_err());
        let mut b = Animation::new("x", "y");
        b.push(0.0, &ring(3, 0.0), &[]);
        b.push(1.0, &ring(4, 0.0), &[]);
        assert!(to_html(&b).is_err());
    }
}
