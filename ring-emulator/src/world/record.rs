//! What a run in a world records: `summary.json`'s `world` block, and the
//! trace's sample columns: the contacts, their forces, the deepest
//! penetration and every obstacle's pose, at every trace row.

use std::collections::BTreeSet;

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use crate::body::{Body, ContactForce};
use crate::world::ContactPoint;

/// How the body meets the world, as `physics.world` says it.
pub const WORLD_MODEL: &str = "contacts, patches and slope in the compliant model \
    (stiff servos: the compliant model without a torque limit); contact impulses by \
    projected Gauss-Seidel on the contacts' Delassus matrix";

/// The trace's first sample columns in a world: contacts (a count),
/// normal and tangential force summed over the contacts (N), the peak
/// force at one contact (N), the deepest penetration (m).
pub const SAMPLE_COLUMNS: [&str; 5] = [
    "contacts",
    "normal_force_n",
    "tangent_force_n",
    "peak_force_n",
    "penetration_m",
];

/// |omega_ce| above this is a ring that still turns, rad/s.
pub const TURNING: f64 = 1e-3;

/// One obstacle's contacts over the run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ObstacleContacts {
    /// Its index in the world file.
    pub obstacle: usize,
    /// The line of its table.
    pub line: usize,
    /// Robot time of the first contact, s (null: never touched).
    pub first_contact_s: Option<f64>,
    /// Robot seconds in contact (body steps with a contact x their length).
    pub contact_s: f64,
    /// The links that touched it.
    pub links: Vec<usize>,
    /// The largest total force on it, N.
    pub peak_force_n: f64,
    /// How far its centre moved, m (0 for a fixed one).
    pub displacement_m: f64,
    /// Its final pose: x, y (m), turn (rad).
    pub final_pose: [f64; 3],
}

/// `summary.json`'s `world` block (only for a run with `--world`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WorldSummary {
    /// The world file.
    pub file: String,
    /// Obstacles, of which movable; patches; slope in degrees.
    pub obstacles: usize,
    /// Movable obstacles.
    pub movable: usize,
    /// Friction patches.
    pub patches: usize,
    /// The slope, degrees (0: flat).
    pub slope_deg: f64,
    /// Whether a light is given (every cell's sensor reads it; it acts
    /// through `k_light`).
    pub light: bool,
    /// Body steps with at least one contact.
    pub contact_steps: u64,
    /// The most contacts at once.
    pub max_contacts: usize,
    /// Every obstacle touched, with its contacts.
    pub contacts: Vec<ObstacleContacts>,
    /// The largest force at one contact, N.
    pub peak_force_n: f64,
    /// The deepest penetration of a link into an obstacle, m.
    pub max_penetration_m: f64,
    /// The largest distance an obstacle's centre moved, m.
    pub max_obstacle_displacement_m: f64,
    /// The cells' centroid at the start and at the end, m.
    pub centroid_start: [f64; 2],
    /// See `centroid_start`.
    pub centroid_end: [f64; 2],
    /// Distance from the centroid to the nearest obstacle's centre at the
    /// start and at the end, m (null without obstacles).
    pub clearance_start_m: Option<f64>,
    /// See `clearance_start_m`.
    pub clearance_end_m: Option<f64>,
    /// Whether the centroid ended more than 1 cm further from the nearest
    /// obstacle than it started.
    pub moved_away: Option<bool>,
    /// Whether |omega_ce| over the settled window exceeds [`TURNING`].
    pub still_turns: bool,
    /// The most PGS sweeps one contact solve took.
    pub max_solver_sweeps: usize,
    /// The contacts of the last body step, with their forces (contact as
    /// data: what a figure of the end draws).
    #[serde(default)]
    pub last_contacts: Vec<LastContact>,
}

/// One contact of the last body step and its force.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct LastContact {
    /// The link.
    pub link: usize,
    /// The obstacle.
    pub obstacle: usize,
    /// The point on the link, m.
    pub point: [f64; 2],
    /// Unit normal from the obstacle towards the link.
    pub normal: [f64; 2],
    /// Signed distance, m (< 0: penetration).
    pub gap: f64,
    /// Force along the normal, N (>= 0).
    pub normal_n: f64,
    /// Force along the tangent (the normal turned by +90 degrees), N.
    pub tangent_n: f64,
}

impl LastContact {
    /// The contact force `f` of a body step, if it is at a contact.
    pub fn of(f: &ContactForce) -> Option<LastContact> {
        let at = f.at?;
        Some(LastContact {
            link: at.link,
            obstacle: at.obstacle,
            point: [at.point.x, at.point.y],
            normal: [at.normal.x, at.normal.y],
            gap: at.gap,
            normal_n: f.normal,
            tangent_n: f.tangent,
        })
    }

    /// Back as the body's [`ContactForce`].
    pub fn force(&self) -> ContactForce {
        ContactForce {
            at: Some(ContactPoint {
                link: self.link,
                obstacle: self.obstacle,
                point: Point2::new(self.point[0], self.point[1]),
                normal: nalgebra::Vector2::new(self.normal[0], self.normal[1]),
                gap: self.gap,
            }),
            normal: self.normal_n,
            tangent: self.tangent_n,
        }
    }
}

/// Watches the world on a body during a run.
#[derive(Debug, Clone)]
pub struct WorldRecorder {
    per: Vec<(Option<f64>, f64, BTreeSet<usize>, f64)>,
    contact_steps: u64,
    centroid_start: Point2<f64>,
}

fn centroid(p: &[Point2<f64>]) -> Point2<f64> {
    let s = p
        .iter()
        .fold(nalgebra::Vector2::zeros(), |a, q| a + q.coords);
    Point2::from(s / p.len() as f64)
}

impl WorldRecorder {
    /// A recorder for `body` at t = 0.
    pub fn new(body: &Body) -> WorldRecorder {
        let k = body.world().map_or(0, |w| w.poses().len());
        WorldRecorder {
            per: vec![(None, 0.0, BTreeSet::new(), 0.0); k],
            contact_steps: 0,
            centroid_start: centroid(body.positions()),
        }
    }

    /// After a body step of `dt` ending at `t`.
    pub fn observe(&mut self, t: f64, dt: f64, body: &Body) {
        let Some(w) = body.world() else { return };
        let forces = w.contact_forces();
        if forces.is_empty() {
            return;
        }
        self.contact_steps += 1;
        let mut touched = BTreeSet::new();
        let mut total = vec![0.0; self.per.len()];
        for f in forces {
            let Some(c) = f.at else { continue };
            let per = &mut self.per[c.obstacle];
            per.0.get_or_insert(t);
            per.2.insert(c.link);
            touched.insert(c.obstacle);
            total[c.obstacle] += f.normal;
        }
        for o in touched {
            self.per[o].1 += dt;
            self.per[o].3 = f64::max(self.per[o].3, total[o]);
        }
    }

    /// The trace's sample columns for `body`'s world (none without one):
    /// the contacts, their summed normal and tangential forces, the peak
    /// force at one contact, the deepest penetration, then each obstacle's
    /// pose.
    pub fn sample_columns(body: &Body) -> Vec<String> {
        let Some(w) = body.world() else {
            return Vec::new();
        };
        let mut c: Vec<String> = SAMPLE_COLUMNS.iter().map(|c| c.to_string()).collect();
        for i in 0..w.poses().len() {
            c.extend(["x", "y", "turn"].map(|q| format!("obstacle{i}_{q}")));
        }
        c
    }

    /// Appends the values of [`sample_columns`](Self::sample_columns) now
    /// to `out`.
    pub fn push_sample_values(body: &Body, out: &mut Vec<f64>) {
        let Some(w) = body.world() else { return };
        let f = w.contact_forces();
        let (mut n, mut tg, mut peak, mut pen) = (0.0, 0.0, 0.0f64, 0.0f64);
        for c in f {
            n += c.normal;
            tg += c.tangent;
            peak = peak.max((c.normal * c.normal + c.tangent * c.tangent).sqrt());
            pen = pen.max(c.at.map_or(0.0, |a| -a.gap));
        }
        out.extend([f.len() as f64, n, tg, peak, pen]);
        for p in w.poses() {
            out.extend(p);
        }
    }

    /// The `world` block at the end of the run; `omega_ce` the summary's.
    pub fn finish(&self, body: &Body, omega_ce: f64) -> Option<WorldSummary> {
        let w = body.world()?;
        let world = w.world();
        let stats = w.stats();
        let end = centroid(body.positions());
        let nearest = |c: Point2<f64>, poses: &[[f64; 3]]| {
            poses
                .iter()
                .map(|p| ((p[0] - c.x).powi(2) + (p[1] - c.y).powi(2)).sqrt())
                .reduce(f64::min)
        };
        let start_poses = world.geometry().start_poses();
        let clearance_start = nearest(self.centroid_start, &start_poses);
        let clearance_end = nearest(end, w.poses());
        let displacements: Vec<f64> = w.displacements().collect();
        let contacts = self
            .per
            .iter()
            .enumerate()
            .filter(|(_, p)| p.0.is_some())
            .map(|(i, p)| ObstacleContacts {
                obstacle: i,
                line: world.obstacles[i].line,
                first_contact_s: p.0,
                contact_s: p.1,
                links: p.2.iter().copied().collect(),
                peak_force_n: p.3,
                displacement_m: displacements[i],
                final_pose: w.poses()[i],
            })
            .collect();
        Some(WorldSummary {
            file: world.path.display().to_string(),
            obstacles: world.obstacles.len(),
            movable: world
                .obstacles
                .iter()
                .filter(|o| o.movable.is_some())
                .count(),
            patches: world.patches.len(),
            slope_deg: world.slope.map_or(0.0, |s| s.angle.to_degrees()),
            light: world.light.is_some(),
            contact_steps: self.contact_steps,
            max_contacts: stats.max_contacts,
            contacts,
            peak_force_n: stats.peak_force,
            max_penetration_m: stats.max_penetration.max(0.0),
            max_obstacle_displacement_m: displacements.iter().copied().fold(0.0, f64::max),
            centroid_start: [self.centroid_start.x, self.centroid_start.y],
            centroid_end: [end.x, end.y],
            clearance_start_m: clearance_start,
            clearance_end_m: clearance_end,
            moved_away: clearance_start
                .zip(clearance_end)
                .map(|(a, b)| b > a + 0.01),
            still_turns: omega_ce.abs() > TURNING,
            max_solver_sweeps: stats.max_iterations,
            last_contacts: w
                .contact_forces()
                .iter()
                .filter_map(LastContact::of)
                .collect(),
        })
    }
}
