//! `world.toml`: the world file (docs/environment.md), read by `toml` and
//! serde with every table closed to unknown keys, then every value checked
//! against its bound. Each error names the file, the line and the key.

use std::path::{Path, PathBuf};

use cell_firmware::Bound;
use nalgebra::{Point2, Vector2};
use serde::Deserialize;
use toml::Spanned;

use super::light::{Falloff, LightOrigin, LightSource};
use super::{Movable, Obstacle, Patch, Shape, Slope, World};
use crate::body::Friction;

/// The largest world file read, bytes.
pub const MAX_WORLD_FILE_BYTES: u64 = 16 << 20;

/// Every coordinate, m: a table, not a city.
pub const COORDINATE: Bound<f64> = Bound::closed(-1000.0, 1000.0);
/// A circle's radius or a box side, m.
pub const LENGTH: Bound<f64> = Bound::<f64>::positive_to(1000.0);
/// An angle, degrees.
pub const ANGLE_DEG: Bound<f64> = Bound::closed(-360.0, 360.0);
/// A slope, degrees: 60 is a wall more than a floor.
pub const SLOPE_DEG: Bound<f64> = Bound::closed(0.0, 60.0);
/// A movable obstacle's mass, kg.
pub const MASS: Bound<f64> = Bound::<f64>::positive_to(1000.0);
/// A floor friction (Coulomb coefficient, or viscous N s/m; N s/m^2 for
/// a patch).
pub const FRICTION: Bound<f64> = Bound::<f64>::positive_to(1.0e4);
/// The friction coefficient between a link and an obstacle.
pub const CONTACT_FRICTION: Bound<f64> = Bound::closed(0.0, 10.0);
/// A light's intensity.
pub const INTENSITY: Bound<f64> = Bound::closed(0.0, 1.0e6);
/// Vertices of one polygon.
pub const VERTICES: Bound<u64> = Bound::whole(3, 10_000);
/// Obstacles and patches in one world.
pub const ITEMS: Bound<u64> = Bound::whole(0, 100_000);

/// The default friction between a link and an obstacle (a printed link on
/// painted wood).
pub const DEFAULT_CONTACT_FRICTION: f64 = 0.3;

/// A world file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum WorldFileError {
    /// The file cannot be read.
    #[error("{}: cannot read the world file", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file is no TOML, or a key is unknown, missing or of the wrong
    /// type (toml's message names the key).
    #[error("{}:{line}: {}{message}", path.display(), key.as_ref().map(|k| format!("`{k}`: ")).unwrap_or_default())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line of the error (0: the whole file).
        line: usize,
        /// The key written on that line, if one is.
        key: Option<String>,
        /// toml's message.
        message: String,
    },
    /// A value outside its bound, or keys that do not fit together.
    #[error("{}:{line}: `{key}`: {problem}", path.display())]
    Value {
        /// The file.
        path: PathBuf,
        /// 1-based line of the key.
        line: usize,
        /// The key, with its table, e.g. `obstacle[1].radius`.
        key: String,
        /// What is wrong, with the bound.
        problem: String,
    },
}

impl WorldFileError {
    /// The line the error names (0: none).
    pub fn line(&self) -> usize {
        match self {
            WorldFileError::Io { .. } => 0,
            WorldFileError::Parse { line, .. } | WorldFileError::Value { line, .. } => *line,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WorldToml {
    #[serde(default)]
    obstacle: Vec<Spanned<ObstacleToml>>,
    #[serde(default)]
    patch: Vec<Spanned<PatchToml>>,
    slope: Option<SlopeToml>,
    light: Option<Spanned<LightToml>>,
}

type Pair = Spanned<[f64; 2]>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleToml {
    shape: Spanned<String>,
    center: Option<Pair>,
    radius: Option<Spanned<f64>>,
    size: Option<Pair>,
    angle_deg: Option<Spanned<f64>>,
    points: Option<Spanned<Vec<[f64; 2]>>>,
    movable: Option<Spanned<bool>>,
    mass: Option<Spanned<f64>>,
    friction: Option<Spanned<f64>>,
    contact_friction: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PatchToml {
    points: Spanned<Vec<[f64; 2]>>,
    friction: Spanned<String>,
    coefficient: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SlopeToml {
    angle_deg: Spanned<f64>,
    #[serde(default)]
    direction_deg: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LightToml {
    position: Option<Pair>,
    direction_deg: Option<Spanned<f64>>,
    intensity: Option<Spanned<f64>>,
    falloff: Option<Spanned<String>>,
    scale: Option<Spanned<f64>>,
}

/// Names lines and keys of one file's errors.
struct Checker<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Checker<'_> {
    fn line(&self, span: core::ops::Range<usize>) -> usize {
        let end = span.start.min(self.text.len());
        self.text[..end].matches('\n').count() + 1
    }

    fn err(&self, span: core::ops::Range<usize>, key: String, problem: String) -> WorldFileError {
        WorldFileError::Value {
            path: self.path.to_path_buf(),
            line: self.line(span),
            key,
            problem,
        }
    }

    fn number(
        &self,
        v: &Spanned<f64>,
        key: String,
        bound: Bound<f64>,
    ) -> Result<f64, WorldFileError> {
        let x = *v.get_ref();
        if bound.contains(x) {
            Ok(x)
        } else {
            Err(self.err(v.span(), key, format!("{x} is not {bound}")))
        }
    }

    fn point(
        &self,
        p: [f64; 2],
        span: core::ops::Range<usize>,
        key: String,
    ) -> Result<Point2<f64>, WorldFileError> {
        for x in p {
            if !COORDINATE.contains(x) {
                return Err(self.err(span, key, format!("coordinate {x} is not {COORDINATE}")));
            }
        }
        Ok(Point2::new(p[0], p[1]))
    }

    fn polygon(
        &self,
        v: &Spanned<Vec<[f64; 2]>>,
        key: String,
    ) -> Result<Vec<Point2<f64>>, WorldFileError> {
        let n = v.get_ref().len() as u64;
        if !VERTICES.contains(n) {
            return Err(self.err(
                v.span(),
                key,
                format!("{n} points; a polygon has {VERTICES}"),
            ));
        }
        let pts = v
            .get_ref()
            .iter()
            .map(|&p| self.point(p, v.span(), key.clone()))
            .collect::<Result<Vec<_>, _>>()?;
        let area = signed_area(&pts);
        if area.abs() <= 1e-12 {
            return Err(self.err(v.span(), key, "the polygon has no area".into()));
        }
        if simple_polygon_crossing(&pts) {
            return Err(self.err(v.span(), key, "the polygon's edges cross".into()));
        }
        // Counter-clockwise as documented; a clockwise list is reversed.
        Ok(if area < 0.0 {
            pts.into_iter().rev().collect()
        } else {
            pts
        })
    }

    fn obstacle(&self, i: usize, o: &Spanned<ObstacleToml>) -> Result<Obstacle, WorldFileError> {
        let key = |k: &str| format!("obstacle[{i}].{k}");
        let t = o.get_ref();
        let kind: ShapeKind = t.shape.get_ref().parse().map_err(|_| {
            self.err(
                t.shape.span(),
                key("shape"),
                format!(
                    "\"{}\" is not one of circle, box, polygon",
                    t.shape.get_ref()
                ),
            )
        })?;
        let missing = |k: &str| {
            self.err(
                o.span(),
                key(k),
                format!("a {} obstacle needs `{k}`", kind.name()),
            )
        };
        let extra = |k: &str, span| {
            self.err(
                span,
                key(k),
                format!("a {} obstacle has no `{k}`", kind.name()),
            )
        };
        let center = |c: &Option<Pair>| -> Result<Point2<f64>, WorldFileError> {
            let c = c.as_ref().ok_or_else(|| missing("center"))?;
            self.point(*c.get_ref(), c.span(), key("center"))
        };
        let shape = match kind {
            ShapeKind::Circle => {
                for (k, s) in [
                    ("size", t.size.as_ref().map(|s| s.span())),
                    ("angle_deg", t.angle_deg.as_ref().map(|s| s.span())),
                    ("points", t.points.as_ref().map(|s| s.span())),
                ] {
                    if let Some(s) = s {
                        return Err(extra(k, s));
                    }
                }
                let r = t.radius.as_ref().ok_or_else(|| missing("radius"))?;
                Shape::Circle {
                    center: center(&t.center)?,
                    radius: self.number(r, key("radius"), LENGTH)?,
                }
            }
            ShapeKind::Box => {
                for (k, s) in [
                    ("radius", t.radius.as_ref().map(|s| s.span())),
                    ("points", t.points.as_ref().map(|s| s.span())),
                ] {
                    if let Some(s) = s {
                        return Err(extra(k, s));
                    }
                }
                let size = t.size.as_ref().ok_or_else(|| missing("size"))?;
                let [w, h] = *size.get_ref();
                for x in [w, h] {
                    if !LENGTH.contains(x) {
                        return Err(self.err(
                            size.span(),
                            key("size"),
                            format!("{x} is not {LENGTH}"),
                        ));
                    }
                }
                let angle = match &t.angle_deg {
                    Some(a) => self.number(a, key("angle_deg"), ANGLE_DEG)?,
                    None => 0.0,
                };
                Shape::Box {
                    center: center(&t.center)?,
                    size: Vector2::new(w, h),
                    angle: angle.to_radians(),
                }
            }
            ShapeKind::Polygon => {
                for (k, s) in [
                    ("center", t.center.as_ref().map(|s| s.span())),
                    ("radius", t.radius.as_ref().map(|s| s.span())),
                    ("size", t.size.as_ref().map(|s| s.span())),
                    ("angle_deg", t.angle_deg.as_ref().map(|s| s.span())),
                ] {
                    if let Some(s) = s {
                        return Err(extra(k, s));
                    }
                }
                let pts = t.points.as_ref().ok_or_else(|| missing("points"))?;
                Shape::Polygon {
                    points: self.polygon(pts, key("points"))?,
                }
            }
        };
        let movable = t.movable.as_ref().is_some_and(|m| *m.get_ref());
        let movable = if movable {
            let mass = t.mass.as_ref().ok_or_else(|| {
                self.err(
                    o.span(),
                    key("mass"),
                    "a movable obstacle needs `mass`".into(),
                )
            })?;
            let friction = t.friction.as_ref().ok_or_else(|| {
                self.err(
                    o.span(),
                    key("friction"),
                    "a movable obstacle needs `friction`".into(),
                )
            })?;
            Some(Movable {
                mass: self.number(mass, key("mass"), MASS)?,
                friction: self.number(friction, key("friction"), FRICTION)?,
            })
        } else {
            for (k, s) in [
                ("mass", t.mass.as_ref().map(|s| s.span())),
                ("friction", t.friction.as_ref().map(|s| s.span())),
            ] {
                if let Some(s) = s {
                    return Err(self.err(
                        s,
                        key(k),
                        "only a movable obstacle has it (movable = true)".into(),
                    ));
                }
            }
            None
        };
        let contact_friction = match &t.contact_friction {
            Some(c) => self.number(c, key("contact_friction"), CONTACT_FRICTION)?,
            None => DEFAULT_CONTACT_FRICTION,
        };
        Ok(Obstacle {
            shape,
            movable,
            contact_friction,
            line: self.line(o.span()),
        })
    }

    fn patch(&self, i: usize, p: &Spanned<PatchToml>) -> Result<Patch, WorldFileError> {
        let key = |k: &str| format!("patch[{i}].{k}");
        let t = p.get_ref();
        let friction: Friction = t.friction.get_ref().parse().map_err(|_| {
            self.err(
                t.friction.span(),
                key("friction"),
                format!(
                    "\"{}\" is not one of viscous, coulomb",
                    t.friction.get_ref()
                ),
            )
        })?;
        Ok(Patch {
            points: self.polygon(&t.points, key("points"))?,
            friction,
            coefficient: self.number(&t.coefficient, key("coefficient"), FRICTION)?,
        })
    }

    fn light(&self, l: &Spanned<LightToml>) -> Result<LightSource, WorldFileError> {
        let key = |k: &str| format!("light.{k}");
        let t = l.get_ref();
        let origin = match (&t.position, &t.direction_deg) {
            (Some(p), None) => {
                LightOrigin::Point(self.point(*p.get_ref(), p.span(), key("position"))?)
            }
            (None, Some(d)) => {
                let a = self
                    .number(d, key("direction_deg"), ANGLE_DEG)?
                    .to_radians();
                LightOrigin::Distant(Vector2::new(a.cos(), a.sin()))
            }
            (Some(_), Some(d)) => {
                return Err(self.err(
                    d.span(),
                    key("direction_deg"),
                    "a light has `position` or `direction_deg`, not both".into(),
                ))
            }
            (None, None) => {
                return Err(self.err(
                    l.span(),
                    key("position"),
                    "a light needs `position` or `direction_deg`".into(),
                ))
            }
        };
        let falloff = match &t.falloff {
            Some(f) => f.get_ref().parse().map_err(|_| {
                self.err(
                    f.span(),
                    key("falloff"),
                    format!(
                        "\"{}\" is not one of inverse-square, linear, none",
                        f.get_ref()
                    ),
                )
            })?,
            None => Falloff::default(),
        };
        Ok(LightSource {
            origin,
            intensity: match &t.intensity {
                Some(i) => self.number(i, key("intensity"), INTENSITY)?,
                None => 1.0,
            },
            falloff,
            scale: match &t.scale {
                Some(s) => self.number(s, key("scale"), LENGTH)?,
                None => 1.0,
            },
        })
    }
}

/// An obstacle's `shape`.
#[derive(Debug, Clone, Copy, strum::EnumString, strum::IntoStaticStr, strum::VariantArray)]
#[strum(serialize_all = "kebab-case")]
enum ShapeKind {
    Circle,
    Box,
    Polygon,
}

impl ShapeKind {
    fn name(self) -> &'static str {
        self.into()
    }
}

/// The signed area of a closed polygon (CCW > 0).
fn signed_area(p: &[Point2<f64>]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a.x * b.y - a.y * b.x
        })
        .sum::<f64>()
        / 2.0
}

/// Whether two non-adjacent edges of the closed polygon `p` cross.
fn simple_polygon_crossing(p: &[Point2<f64>]) -> bool {
    let n = p.len();
    if n > 2000 {
        // O(n^2): a long outline is taken as drawn.
        return false;
    }
    let cross = |o: Point2<f64>, a: Point2<f64>, b: Point2<f64>| (a - o).perp(&(b - o));
    for i in 0..n {
        for j in i + 2..n {
            if i == 0 && j == n - 1 {
                continue;
            }
            let (a, b, c, d) = (p[i], p[(i + 1) % n], p[j], p[(j + 1) % n]);
            let (d1, d2) = (cross(a, b, c), cross(a, b, d));
            let (d3, d4) = (cross(c, d, a), cross(c, d, b));
            if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
                return true;
            }
        }
    }
    false
}

impl World {
    /// Reads and checks the world file `path` (no check against a ring:
    /// see [`World::check_clear_of`]).
    pub fn read(path: &Path) -> Result<World, WorldFileError> {
        World::parse(path, &World::read_text(path)?)
    }

    /// The text of the world file `path`, within [`MAX_WORLD_FILE_BYTES`].
    pub fn read_text(path: &Path) -> Result<String, WorldFileError> {
        crate::bounded::read_to_string_within(path, MAX_WORLD_FILE_BYTES, "world file").map_err(
            |source| WorldFileError::Io {
                path: path.to_path_buf(),
                source,
            },
        )
    }

    /// Parses and checks `text`, the content of `path`.
    pub fn parse(path: &Path, text: &str) -> Result<World, WorldFileError> {
        let c = Checker { path, text };
        let file: WorldToml = toml::from_str(text).map_err(|e| {
            let line = e.span().map_or(0, |s| c.line(s));
            let key = text
                .lines()
                .nth(line.wrapping_sub(1))
                .and_then(|l| l.split_once('='))
                .map(|(k, _)| k.trim().to_string())
                .filter(|k| !k.is_empty());
            WorldFileError::Parse {
                path: path.to_path_buf(),
                line,
                key,
                message: e.message().trim().to_string(),
            }
        })?;
        for (what, n, span) in [
            (
                "obstacle",
                file.obstacle.len(),
                file.obstacle.last().map(|o| o.span()),
            ),
            (
                "patch",
                file.patch.len(),
                file.patch.last().map(|o| o.span()),
            ),
        ] {
            if !ITEMS.contains(n as u64) {
                return Err(c.err(
                    span.unwrap_or(0..0),
                    what.into(),
                    format!("{n} tables; a world has {ITEMS}"),
                ));
            }
        }
        let obstacles = file
            .obstacle
            .iter()
            .enumerate()
            .map(|(i, o)| c.obstacle(i, o))
            .collect::<Result<Vec<_>, _>>()?;
        let patches = file
            .patch
            .iter()
            .enumerate()
            .map(|(i, p)| c.patch(i, p))
            .collect::<Result<Vec<_>, _>>()?;
        let slope = match &file.slope {
            Some(s) => {
                let angle = c.number(&s.angle_deg, "slope.angle_deg".into(), SLOPE_DEG)?;
                let dir = match &s.direction_deg {
                    Some(d) => c.number(d, "slope.direction_deg".into(), ANGLE_DEG)?,
                    None => 0.0,
                };
                Some(Slope {
                    angle: angle.to_radians(),
                    direction: dir.to_radians(),
                    line: c.line(s.angle_deg.span()),
                })
            }
            None => None,
        };
        let light = file.light.as_ref().map(|l| c.light(l)).transpose()?;
        Ok(World::new(obstacles, patches, slope, light, path))
    }
}
