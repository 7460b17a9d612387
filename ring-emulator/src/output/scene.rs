//! The world as `ring.html` draws it: plain outlines, the slope, the light,
//! and per frame the moved obstacles and the contact forces. The world
//! module fills it in (`world::scene`), so the page knows nothing of the
//! geometry library.

use std::fmt::Write as _;

/// What a polygon of the scene is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fill {
    /// A floor patch with its own friction.
    Patch,
    /// A fixed obstacle.
    Obstacle,
    /// A movable obstacle where it started (its outline now is in each
    /// [`SceneFrame`]).
    Movable,
}

impl Fill {
    fn code(self) -> u8 {
        match self {
            Fill::Patch => 0,
            Fill::Obstacle => 1,
            Fill::Movable => 2,
        }
    }
}

/// One outline, m.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenePolygon {
    /// Its corners in order.
    pub points: Vec<[f64; 2]>,
    /// What it is.
    pub fill: Fill,
}

/// Where the light comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SceneLight {
    /// A point source at this floor point, m.
    Point([f64; 2]),
    /// A distant source in this direction (unit vector).
    Distant([f64; 2]),
}

/// The parts of a world that do not change during a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Patches first, then obstacles, in file order.
    pub polygons: Vec<ScenePolygon>,
    /// The tilt, degrees, and the downhill direction, rad from +x.
    pub slope: Option<(f64, f64)>,
    /// The light and its intensity.
    pub light: Option<(SceneLight, f64)>,
    /// Metres of arrow per newton of contact force.
    pub force_scale: f64,
}

/// The world at one frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SceneFrame {
    /// Each movable obstacle's outline now, in the order of the
    /// [`Fill::Movable`] polygons.
    pub moved: Vec<Vec<[f64; 2]>>,
    /// Each contact's point and force (x, y, fx, fy): m and N.
    pub forces: Vec<[f64; 4]>,
}

/// The scene as the page's `D.w` object: coordinates as integers on the
/// page's grid (`grid` maps metres to it), forces as arrows of
/// `force_scale` m per N on the same grid.
pub(crate) fn scene_json(
    scene: &Scene,
    frames: &[&SceneFrame],
    grid: &dyn Fn([f64; 2]) -> [i64; 2],
    q: f64,
) -> String {
    let mut o = String::from("{\"polys\":[");
    for (k, p) in scene.polygons.iter().enumerate() {
        if k > 0 {
            o.push(',');
        }
        let _ = write!(o, "{{\"f\":{},\"p\":", p.fill.code());
        points(&mut o, &p.points, grid);
        o.push('}');
    }
    o.push(']');
    let _ = write!(o, ",\"fs\":{}", scene.force_scale);
    if let Some((deg, dir)) = scene.slope {
        let _ = write!(o, ",\"slope\":[{deg},{dir}]");
    }
    if let Some((light, intensity)) = scene.light {
        let (kind, [a, b]) = match light {
            SceneLight::Point(p) => {
                let g = grid(p);
                ("point", [g[0] as f64, g[1] as f64])
            }
            SceneLight::Distant(d) => ("distant", d),
        };
        let _ = write!(
            o,
            ",\"light\":{{\"kind\":\"{kind}\",\"at\":[{a},{b}],\"i\":{intensity}}}"
        );
    }
    o.push_str(",\"m\":[");
    for (k, f) in frames.iter().enumerate() {
        if k > 0 {
            o.push(',');
        }
        o.push('[');
        for (j, outline) in f.moved.iter().enumerate() {
            if j > 0 {
                o.push(',');
            }
            points(&mut o, outline, grid);
        }
        o.push(']');
    }
    o.push_str("],\"fc\":[");
    let per_n = scene.force_scale / q;
    for (k, f) in frames.iter().enumerate() {
        if k > 0 {
            o.push(',');
        }
        o.push('[');
        for (j, c) in f.forces.iter().enumerate() {
            if j > 0 {
                o.push(',');
            }
            let g = grid([c[0], c[1]]);
            let (dx, dy) = ((c[2] * per_n).round(), (c[3] * per_n).round());
            let _ = write!(o, "{},{},{},{}", g[0], g[1], finite(dx), finite(dy));
        }
        o.push(']');
    }
    o.push_str("]}");
    o
}

fn finite(v: f64) -> i64 {
    if v.is_finite() {
        v as i64
    } else {
        0
    }
}

fn points(o: &mut String, pts: &[[f64; 2]], grid: &dyn Fn([f64; 2]) -> [i64; 2]) {
    o.push('[');
    for (k, p) in pts.iter().enumerate() {
        if k > 0 {
            o.push(',');
        }
        let g = grid(*p);
        let _ = write!(o, "{},{}", g[0], g[1]);
    }
    o.push(']');
}
