//! The world in a figure: patches, obstacles (where they started and where
//! they are), the slope's arrow, the light, the ring and its contact forces
//! as arrows; one panel per case.

use std::path::Path;

use plotters::prelude::*;

use super::{LightOrigin, Shape, World};
use crate::body::{BodyWorld, ContactForce};
use crate::output::plot::{font, render, Area, DrawResult};
use crate::output::scene::{Fill, Scene, SceneFrame, SceneLight, ScenePolygon};
use crate::output::OutputError;

/// Metres of arrow per newton of contact force.
pub const FORCE_SCALE: f64 = 0.05;

/// One panel: a world and the ring in it.
#[derive(Debug, Clone)]
pub struct Panel<'a> {
    /// The panel's title.
    pub label: String,
    /// The world (None: the bare floor).
    pub world: Option<&'a World>,
    /// Obstacle poses at the end (x, y, turn), one per obstacle.
    pub poses: Vec<[f64; 3]>,
    /// The cells at the start and at the end, m.
    pub ring_start: Vec<[f64; 2]>,
    /// See `ring_start`.
    pub ring_end: Vec<[f64; 2]>,
    /// The last contacts and their forces.
    pub forces: Vec<ContactForce>,
    /// Lines of numbers under the title.
    pub notes: Vec<String>,
}

/// The outline of obstacle `shape`, moved from its start pose `start` to
/// `now` (x, y, turn).
fn outline(shape: &Shape, start: [f64; 3], now: [f64; 3]) -> Vec<(f64, f64)> {
    let local: Vec<(f64, f64)> = match shape {
        Shape::Circle { radius, .. } => (0..=48)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 48.0;
                (radius * a.cos(), radius * a.sin())
            })
            .collect(),
        Shape::Box { size, .. } => {
            let (w, h) = (size.x / 2.0, size.y / 2.0);
            [(-w, -h), (w, -h), (w, h), (-w, h), (-w, -h)]
                .into_iter()
                .map(|(x, y)| {
                    let (s, c) = start[2].sin_cos();
                    (c * x - s * y, s * x + c * y)
                })
                .collect()
        }
        Shape::Polygon { points } => points
            .iter()
            .chain(points.first())
            .map(|p| (p.x - start[0], p.y - start[1]))
            .collect(),
    };
    let (s, c) = (now[2] - start[2]).sin_cos();
    local
        .into_iter()
        .map(|(x, y)| (now[0] + c * x - s * y, now[1] + s * x + c * y))
        .collect()
}

fn panel(area: &Area<'_>, p: &Panel<'_>, half: f64) -> DrawResult {
    let mut chart = ChartBuilder::on(area)
        .caption(&p.label, font(17.0))
        .margin(6)
        .x_label_area_size(28)
        .y_label_area_size(40)
        .build_cartesian_2d(-half..half, -half..half)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(font(12.0))
        .draw()?;
    if let Some(w) = p.world {
        for patch in &w.patches {
            let pts: Vec<(f64, f64)> = patch.points.iter().map(|q| (q.x, q.y)).collect();
            chart.draw_series(std::iter::once(Polygon::new(
                pts,
                RGBColor(236, 222, 190).filled(),
            )))?;
        }
        let start = w.geometry().start_poses();
        for (i, o) in w.obstacles.iter().enumerate() {
            let now = p.poses.get(i).copied().unwrap_or(start[i]);
            if now[0].abs() > 2.0 * half || now[1].abs() > 2.0 * half {
                continue;
            }
            if o.movable.is_some() {
                chart.draw_series(LineSeries::new(
                    outline(&o.shape, start[i], start[i]),
                    RGBColor(170, 170, 170),
                ))?;
            }
            let fill = if o.movable.is_some() {
                RGBColor(120, 150, 200)
            } else {
                RGBColor(110, 110, 110)
            };
            chart.draw_series(std::iter::once(Polygon::new(
                outline(&o.shape, start[i], now),
                fill.filled(),
            )))?;
        }
        if let Some(s) = w.slope.filter(|s| s.angle != 0.0) {
            let (dx, dy) = (s.direction.cos() * 0.25, s.direction.sin() * 0.25);
            let (x0, y0) = (-0.7 * half, 0.8 * half);
            arrow(
                &mut chart,
                (x0, y0),
                (x0 + dx, y0 + dy),
                RGBColor(0, 120, 0),
            )?;
            chart.draw_series(std::iter::once(Text::new(
                format!("downhill {:.1}°", s.angle.to_degrees()),
                (x0 - 0.1 * half, y0 - 0.12 * half),
                font(12.0),
            )))?;
        }
        if let Some(l) = w.light {
            let at = match l.origin {
                LightOrigin::Point(q) => (
                    q.x.clamp(-0.95 * half, 0.95 * half),
                    q.y.clamp(-0.95 * half, 0.95 * half),
                ),
                LightOrigin::Distant(d) => (0.9 * half * d.x, 0.9 * half * d.y),
            };
            chart.draw_series(std::iter::once(Circle::new(
                at,
                8,
                RGBColor(240, 190, 0).filled(),
            )))?;
        }
    }
    let loop_of = |r: &[[f64; 2]]| {
        r.iter()
            .chain(r.first())
            .map(|q| (q[0], q[1]))
            .collect::<Vec<_>>()
    };
    chart.draw_series(LineSeries::new(
        loop_of(&p.ring_start),
        RGBColor(200, 200, 200),
    ))?;
    chart.draw_series(LineSeries::new(
        loop_of(&p.ring_end),
        RGBColor(31, 119, 180).stroke_width(2),
    ))?;
    for f in &p.forces {
        let Some(c) = f.at else { continue };
        let t = nalgebra::Vector2::new(-c.normal.y, c.normal.x);
        let v = c.normal * f.normal + t * f.tangent;
        let a = (c.point.x, c.point.y);
        arrow(
            &mut chart,
            a,
            (a.0 + FORCE_SCALE * v.x, a.1 + FORCE_SCALE * v.y),
            RGBColor(214, 39, 40),
        )?;
    }
    for (k, line) in p.notes.iter().enumerate() {
        chart.draw_series(std::iter::once(Text::new(
            line.clone(),
            (-0.97 * half, -0.62 * half - 0.1 * half * k as f64),
            font(12.0),
        )))?;
    }
    Ok(())
}

fn arrow<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    a: (f64, f64),
    b: (f64, f64),
    colour: RGBColor,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = (dx * dx + dy * dy).sqrt();
    if len.is_nan() || len <= 1e-9 {
        return Ok(());
    }
    let (ux, uy) = (dx / len, dy / len);
    let head = (0.3 * len).min(0.04);
    let l = (b.0 - head * (ux + 0.5 * uy), b.1 - head * (uy - 0.5 * ux));
    let r = (b.0 - head * (ux - 0.5 * uy), b.1 - head * (uy + 0.5 * ux));
    chart.draw_series(std::iter::once(PathElement::new(
        vec![a, b],
        colour.stroke_width(2),
    )))?;
    chart.draw_series(std::iter::once(PathElement::new(
        vec![l, b, r],
        colour.stroke_width(2),
    )))?;
    Ok(())
}

/// Writes `panels` side by side (rows of three) to `path` as PNG, each
/// showing the square of half-width `half` m about the origin.
pub fn world_png(
    path: &Path,
    title: &str,
    caption: &str,
    panels: &[Panel<'_>],
    half: f64,
) -> Result<(), OutputError> {
    let cols = panels.len().clamp(1, 3);
    let rows = panels.len().div_ceil(cols).max(1);
    let size = (420 * cols as u32, 440 * rows as u32 + 70);
    render(path, size, |root| {
        let (top, rest) = root.split_vertically(40);
        top.draw(&Text::new(title.to_string(), (12, 10), font(20.0)))?;
        let (body, bottom) = rest.split_vertically(rest.dim_in_pixel().1.saturating_sub(26));
        bottom.draw(&Text::new(caption.to_string(), (12, 4), font(13.0)))?;
        for (area, p) in body.split_evenly((rows, cols)).iter().zip(panels) {
            panel(area, p, half)?;
        }
        Ok(())
    })
}

/// The world as `ring.html` draws it (patches, obstacles where they
/// start, the slope, the light).
pub fn scene(world: &World) -> Scene {
    let mut polygons: Vec<ScenePolygon> = world
        .patches
        .iter()
        .map(|p| ScenePolygon {
            points: p.points.iter().map(|q| [q.x, q.y]).collect(),
            fill: Fill::Patch,
        })
        .collect();
    let start = world.geometry().start_poses();
    for (o, &s) in world.obstacles.iter().zip(&start) {
        polygons.push(ScenePolygon {
            points: outline(&o.shape, s, s)
                .into_iter()
                .map(|(x, y)| [x, y])
                .collect(),
            fill: if o.movable.is_some() {
                Fill::Movable
            } else {
                Fill::Obstacle
            },
        });
    }
    Scene {
        polygons,
        slope: world
            .slope
            .filter(|s| s.angle != 0.0)
            .map(|s| (s.angle.to_degrees(), s.direction)),
        light: world.light.map(|l| {
            let origin = match l.origin {
                LightOrigin::Point(p) => SceneLight::Point([p.x, p.y]),
                LightOrigin::Distant(d) => SceneLight::Distant([d.x, d.y]),
            };
            (origin, l.intensity)
        }),
        force_scale: FORCE_SCALE,
    }
}

/// The world now: the movable obstacles' outlines and every contact's
/// force (normal and tangential together).
pub fn scene_frame(w: &BodyWorld) -> SceneFrame {
    let world = w.world();
    let start = world.geometry().start_poses();
    let moved = world
        .obstacles
        .iter()
        .enumerate()
        .filter(|(_, o)| o.movable.is_some())
        .map(|(i, o)| {
            let now = w.poses().get(i).copied().unwrap_or(start[i]);
            outline(&o.shape, start[i], now)
                .into_iter()
                .map(|(x, y)| [x, y])
                .collect()
        })
        .collect();
    let forces = w
        .contact_forces()
        .iter()
        .filter_map(|f| {
            let c = f.at?;
            let t = nalgebra::Vector2::new(-c.normal.y, c.normal.x);
            let v = c.normal * f.normal + t * f.tangent;
            Some([c.point.x, c.point.y, v.x, v.y])
        })
        .collect();
    SceneFrame { moved, forces }
}
