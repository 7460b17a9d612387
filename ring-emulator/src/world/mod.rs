//! The world around the ring (docs/environment.md): obstacles, fixed or
//! movable, floor patches with their own friction, a slope and a light.
//!
//! [`World::read`] reads `world.toml` (`file.rs`); the geometry is
//! dimforge's parry (`geometry.rs`: shapes, a BVH broad phase over the
//! fixed obstacles, contact points, normals and depths between the links
//! and the obstacles); the body solves the contacts (`body/compliant/contact.rs`).
//! A world with nothing but a light leaves the body as it is.

pub mod draw;
mod file;
mod geometry;
pub mod light;
mod record;

use std::path::{Path, PathBuf};

use nalgebra::{Point2, Vector2};

pub use file::{WorldFileError, MAX_WORLD_FILE_BYTES};
pub use geometry::{ContactPoint, Geometry};
pub use light::{Falloff, LightOrigin, LightSource};
pub use record::{
    LastContact, ObstacleContacts, WorldRecorder, WorldSummary, SAMPLE_COLUMNS, TURNING,
    WORLD_MODEL,
};

use crate::body::Friction;

/// An obstacle's outline in the world at t = 0.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A disc.
    Circle {
        /// Centre, m.
        center: Point2<f64>,
        /// Radius, m.
        radius: f64,
    },
    /// A rectangle.
    Box {
        /// Centre, m.
        center: Point2<f64>,
        /// Width (along its x before the turn) and height, m.
        size: Vector2<f64>,
        /// Turn about the centre, rad, counter-clockwise.
        angle: f64,
    },
    /// A simple polygon, convex or not, counter-clockwise.
    Polygon {
        /// Vertices, m.
        points: Vec<Point2<f64>>,
    },
}

/// A movable obstacle's mass and floor friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Movable {
    /// kg.
    pub mass: f64,
    /// Its floor friction under the body's law: the Coulomb coefficient
    /// mu (force mu m g), or the viscous coefficient in N s/m.
    pub friction: f64,
}

/// One `[[obstacle]]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// Its outline at t = 0.
    pub shape: Shape,
    /// `Some` when the ring can push it.
    pub movable: Option<Movable>,
    /// Coulomb coefficient between a link and this obstacle.
    pub contact_friction: f64,
    /// The line of its table in the world file.
    pub line: usize,
}

/// One `[[patch]]`: a floor region with its own friction.
#[derive(Debug, Clone, PartialEq)]
pub struct Patch {
    /// Its outline, counter-clockwise.
    pub points: Vec<Point2<f64>>,
    /// The law inside.
    pub friction: Friction,
    /// Coulomb: the coefficient mu (force mu x cell weight per cell);
    /// viscous: N s/m per metre of link, as `BodyConfig::viscous_coeff`.
    pub coefficient: f64,
}

impl Patch {
    /// Whether `p` lies inside.
    pub fn contains(&self, p: Point2<f64>) -> bool {
        geometry::inside(&self.points, p)
    }
}

/// `[slope]`: a tilted floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slope {
    /// Tilt, rad.
    pub angle: f64,
    /// The downhill direction in the floor plane, rad from +x.
    pub direction: f64,
    /// The line of `angle_deg` in the world file.
    pub line: usize,
}

impl Slope {
    /// The in-plane pull of gravity on `mass` kg, N.
    pub fn pull(&self, mass: f64, gravity: f64) -> Vector2<f64> {
        let f = mass * gravity * self.angle.sin();
        Vector2::new(f * self.direction.cos(), f * self.direction.sin())
    }
}

/// A checked world file.
#[derive(Debug, Clone)]
pub struct World {
    /// Obstacles, in file order.
    pub obstacles: Vec<Obstacle>,
    /// Friction patches, in file order; where they overlap the first wins.
    pub patches: Vec<Patch>,
    /// The tilt, if any.
    pub slope: Option<Slope>,
    /// The light, if any.
    pub light: Option<LightSource>,
    /// The file it came from, for messages.
    pub path: PathBuf,
    geometry: Geometry,
}

impl World {
    /// A world of these parts (checked by the caller, as [`World::read`] does).
    pub fn new(
        obstacles: Vec<Obstacle>,
        patches: Vec<Patch>,
        slope: Option<Slope>,
        light: Option<LightSource>,
        path: &Path,
    ) -> World {
        let geometry = Geometry::new(&obstacles);
        World {
            obstacles,
            patches,
            slope,
            light,
            path: path.to_path_buf(),
            geometry,
        }
    }

    /// Whether anything here changes how the body moves (a light alone
    /// does not; a zero slope does not).
    pub fn moves_body(&self) -> bool {
        !self.obstacles.is_empty()
            || !self.patches.is_empty()
            || self.slope.is_some_and(|s| s.angle != 0.0)
    }

    /// The obstacles' shapes and broad phase.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// The first patch holding `p`, if any.
    pub fn patch_at(&self, p: Point2<f64>) -> Option<&Patch> {
        self.patches.iter().find(|patch| patch.contains(p))
    }

    /// Refuses a slope the ring would slide down under `body`'s Coulomb
    /// friction: the pull m g sin(angle) of a cell at or above its friction
    /// force has no quasi-static motion (it accelerates).
    pub fn check_body(&self, body: &crate::body::BodyConfig) -> Result<(), WorldFileError> {
        let Some(s) = self.slope else { return Ok(()) };
        let pull = body.mass_per_cell * body.gravity * s.angle.sin();
        if body.friction == Friction::Coulomb && pull >= body.coulomb_force {
            let slide = (body.coulomb_force / (body.mass_per_cell * body.gravity)).asin();
            return Err(WorldFileError::Value {
                path: self.path.clone(),
                line: s.line,
                key: "slope.angle_deg".into(),
                problem: format!(
                    "under Coulomb friction the ring slides from {:.2} degrees (pull {pull:.3} N per cell >= friction {} N): no quasi-static motion",
                    slide.to_degrees(),
                    body.coulomb_force
                ),
            });
        }
        Ok(())
    }

    /// Refuses an obstacle that overlaps the ring of cells `cells` (links
    /// between consecutive cells) at t = 0, naming its line.
    pub fn check_clear_of(&self, cells: &[Point2<f64>]) -> Result<(), WorldFileError> {
        let n = cells.len();
        for m in 0..n {
            let (a, b) = (cells[m], cells[(m + 1) % n]);
            if let Some(i) = self.geometry.first_overlap(a, b) {
                return Err(WorldFileError::Value {
                    path: self.path.clone(),
                    line: self.obstacles[i].line,
                    key: format!("obstacle[{i}]"),
                    problem: format!(
                        "overlaps the ring at t = 0 (link {m}, from ({:.3}, {:.3}) to ({:.3}, {:.3}))",
                        a.x, a.y, b.x, b.y
                    ),
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
