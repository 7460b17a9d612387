//! The body in a world (docs/environment.md): contacts with obstacles, the
//! slope's pull and the friction of floor patches, all in the compliant
//! model (stiff servos take it without a torque limit).
//!
//! Contacts are data: every substep asks the world's geometry (parry, a
//! BVH broad phase) for the contact points of each link closer than
//! [`CONTACT_MARGIN`], with their normals and gaps. The solver is apart
//! from the queries: the substep's linear system `A z = Q` is solved as
//! before, then each contact's unit normal and tangential forces are
//! solved for with the same factors (two O(N) solves per contact), giving
//! the contacts' Delassus matrix `D = J A^-1 J^T` (plus the movable
//! obstacles' own floor mobility). The contact impulses solve the small
//! LCP `0 <= lambda_n  _|_  D lambda + v + gap / h >= 0` with the Coulomb
//! bound `|lambda_t| <= mu lambda_n`, by projected Gauss-Seidel to
//! [`PGS_TOL`]; without friction it is the QP
//! `min 1/2 l^T D l + (v + gap/h)^T l, l >= 0`, and the tests hold the
//! iteration to its KKT conditions.

use std::sync::Arc;

use nalgebra::{Point2, Vector2};

use super::BodyError;
use crate::body::Friction;
use crate::world::{ContactPoint, World};

/// Links this close to an obstacle are contacts (a gap the ring may close
/// within the substep), m.
pub const CONTACT_MARGIN: f64 = 0.005;

/// PGS stops when no impulse changes by more than this fraction of the
/// largest, or after [`PGS_MAX_ITERATIONS`].
pub const PGS_TOL: f64 = 1e-10;

/// The iteration cap of the contact solve.
pub const PGS_MAX_ITERATIONS: usize = 2000;

/// Speed floor of a movable obstacle's Coulomb floor friction, m/s.
const OBSTACLE_EPS_SPEED: f64 = 1e-4;

/// What the world did to the body so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WorldStats {
    /// Substeps with at least one contact.
    pub contact_substeps: u64,
    /// Substeps so far.
    pub substeps: u64,
    /// The most contacts in one substep.
    pub max_contacts: usize,
    /// The largest force at one contact, N.
    pub peak_force: f64,
    /// The largest total contact force in one substep, N.
    pub peak_total_force: f64,
    /// The deepest penetration seen at the start of a substep, m.
    pub max_penetration: f64,
    /// The PGS sweeps of the hardest contact solve.
    pub max_iterations: usize,
}

/// One contact's impulse, N.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactForce {
    /// The contact.
    pub at: Option<ContactPoint>,
    /// Along the normal (>= 0).
    pub normal: f64,
    /// Along the tangent `R90 normal`.
    pub tangent: f64,
}

/// The world's state on one body.
#[derive(Debug, Clone)]
pub struct BodyWorld {
    world: Arc<World>,
    /// Every obstacle's pose (x, y, turn).
    poses: Vec<[f64; 3]>,
    start: Vec<[f64; 3]>,
    /// Each obstacle's speed in the last substep, m/s.
    speeds: Vec<f64>,
    /// Each obstacle's velocity (vx, vy, turn rate) of the last solve.
    velocity: Vec<[f64; 3]>,
    contacts: Vec<ContactPoint>,
    forces: Vec<ContactForce>,
    /// Whether each sample point lies in a patch, and which.
    patch_of: Vec<Option<usize>>,
    coulomb_patches: bool,
    stats: WorldStats,
    cols: Vec<Vec<f64>>,
    resp: Vec<Vec<f64>>,
    /// The Delassus diagonal of each row.
    d: Vec<f64>,
    v: Vec<f64>,
    lambda: Vec<f64>,
}

impl BodyWorld {
    /// The world on a body with `samples` friction sample points.
    pub(super) fn new(world: Arc<World>, samples: usize) -> BodyWorld {
        let start = world.geometry().start_poses();
        let k = start.len();
        let coulomb_patches = world
            .patches
            .iter()
            .any(|p| p.friction == Friction::Coulomb);
        BodyWorld {
            poses: start.clone(),
            start,
            speeds: vec![0.0; k],
            velocity: vec![[0.0; 3]; k],
            contacts: Vec::new(),
            forces: Vec::new(),
            patch_of: vec![None; samples],
            coulomb_patches,
            stats: WorldStats::default(),
            cols: Vec::new(),
            resp: Vec::new(),
            d: Vec::new(),
            v: Vec::new(),
            lambda: Vec::new(),
            world,
        }
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Every obstacle's pose now: (x, y, turn in rad) of its centre.
    pub fn poses(&self) -> &[[f64; 3]] {
        &self.poses
    }

    /// How far each obstacle's centre has moved from its start, m.
    pub fn displacements(&self) -> impl Iterator<Item = f64> + '_ {
        self.poses
            .iter()
            .zip(&self.start)
            .map(|(p, s)| ((p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2)).sqrt())
    }

    /// The contacts of the last substep and their forces.
    pub fn contact_forces(&self) -> &[ContactForce] {
        &self.forces
    }

    /// What the world did so far.
    pub fn stats(&self) -> &WorldStats {
        &self.stats
    }

    /// Whether some patch has Coulomb friction (the compliant solve then
    /// measures the speeds and re-solves).
    pub(super) fn coulomb_patches(&self) -> bool {
        self.coulomb_patches
    }

    /// At the start of a substep: the contacts of the chain `pts` (N + 1
    /// joints), the patch of every sample point `samples`, and the
    /// slope's generalised force into `force` (N + 2; the weight of a cell
    /// spread over its link's sample points).
    pub(super) fn begin_substep(
        &mut self,
        pts: &[[f64; 2]],
        samples: &[Point2<f64>],
        kp: usize,
        cell_weight: (f64, f64),
        force: &mut Vec<f64>,
    ) {
        let n = pts.len() - 1;
        self.stats.substeps += 1;
        self.contacts.clear();
        let geometry = self.world.geometry();
        for m in 0..n {
            let (a, b) = (Point2::from(pts[m]), Point2::from(pts[m + 1]));
            geometry.link_contacts(m, a, b, CONTACT_MARGIN, &self.poses, &mut self.contacts);
        }
        for c in &self.contacts {
            self.stats.max_penetration = self.stats.max_penetration.max(-c.gap);
        }
        self.stats.max_contacts = self.stats.max_contacts.max(self.contacts.len());
        self.stats.contact_substeps += u64::from(!self.contacts.is_empty());
        if !self.world.patches.is_empty() {
            for (p, s) in self.patch_of.iter_mut().zip(samples) {
                *p = self
                    .world
                    .patches
                    .iter()
                    .position(|patch| patch.contains(*s));
            }
        }
        force.clear();
        let Some(slope) = self.world.slope else {
            return;
        };
        let (mass, g) = cell_weight;
        let pull = slope.pull(mass / kp as f64, g);
        force.resize(n + 2, 0.0);
        // Suffix sums: joint j turns every point of links m >= j.
        let (mut fx, mut fy, mut moment) = (0.0, 0.0, 0.0);
        for m in (0..n).rev() {
            for s in &samples[m * kp..(m + 1) * kp] {
                fx += pull.x;
                fy += pull.y;
                moment += s.x * pull.y - s.y * pull.x;
            }
            // (x - p_m) x F summed over the links past m.
            force[2 + m] = moment - (pts[m][0] * fy - pts[m][1] * fx);
        }
        force[0] = fx;
        force[1] = fy;
    }

    /// Friction coefficients of the sample points inside patches (N s/m),
    /// over what the body's law gave; `speeds` from the last solve.
    pub(super) fn patch_coefficients(&self, c: &mut [f64], speeds: &[f64], law: PatchLaw) {
        if self.world.patches.is_empty() {
            return;
        }
        for ((c, p), v) in c.iter_mut().zip(&self.patch_of).zip(speeds) {
            let Some(i) = p else { continue };
            let patch = &self.world.patches[*i];
            *c = match patch.friction {
                Friction::Viscous => patch.coefficient * law.link_length / law.points as f64,
                Friction::Coulomb => {
                    patch.coefficient * law.normal_load / law.points as f64 / v.max(law.eps_speed)
                }
            };
        }
    }
}

/// What a patch's coefficient is scaled by.
#[derive(Debug, Clone, Copy)]
pub(super) struct PatchLaw {
    pub link_length: f64,
    pub points: usize,
    /// A cell's weight on the floor, N (m g cos slope).
    pub normal_load: f64,
    pub eps_speed: f64,
}

impl super::compliant::Compliant {
    /// Solves the contacts of `bw` on the last solved system: adds their
    /// impulses to `z` and sets the movable obstacles' velocities.
    /// `pts` are the chain's N + 1 joints, `h` the substep.
    pub(super) fn solve_contacts(
        &mut self,
        bw: &mut BodyWorld,
        pts: &[[f64; 2]],
        h: f64,
        floor: Friction,
        gravity: f64,
    ) -> Result<(), BodyError> {
        let k = bw.contacts.len();
        bw.forces.clear();
        bw.velocity.iter_mut().for_each(|v| *v = [0.0; 3]);
        if k == 0 {
            return Ok(());
        }
        let nz = self.z.len();
        let rows = 2 * k;
        while bw.cols.len() < rows {
            bw.cols.push(vec![0.0; nz]);
            bw.resp.push(vec![0.0; nz]);
        }
        // Generalised force of a unit force along `dir` at the contact.
        for (a, c) in bw.contacts.iter().enumerate() {
            let t = Vector2::new(-c.normal.y, c.normal.x);
            for (r, dir) in [(2 * a, c.normal), (2 * a + 1, t)] {
                let col = &mut bw.cols[r];
                col.fill(0.0);
                col[0] = dir.x;
                col[1] = dir.y;
                for j in 0..=c.link {
                    let (dx, dy) = (c.point.x - pts[j][0], c.point.y - pts[j][1]);
                    col[2 + j] = dx * dir.y - dy * dir.x;
                }
                bw.resp[r].copy_from_slice(col);
                self.solve_more(&mut bw.resp[r])?;
            }
        }
        let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
        // A movable obstacle's own floor friction: its mobility C^-1.
        let mobility = |bw: &BodyWorld, o: usize| -> Option<[f64; 3]> {
            let m = bw.world.obstacles[o].movable?;
            let c = match floor {
                Friction::Viscous => m.friction,
                Friction::Coulomb => {
                    m.friction * m.mass * gravity / bw.speeds[o].max(OBSTACLE_EPS_SPEED)
                }
            };
            let g = bw.world.geometry().gyration(o).max(1e-12);
            Some([1.0 / c, 1.0 / c, 1.0 / (c * g)])
        };
        let jac = |bw: &BodyWorld, r: usize| -> [f64; 3] {
            let c = &bw.contacts[r / 2];
            let dir = if r.is_multiple_of(2) {
                c.normal
            } else {
                Vector2::new(-c.normal.y, c.normal.x)
            };
            let p = bw.poses[c.obstacle];
            let (dx, dy) = (c.point.x - p[0], c.point.y - p[1]);
            [dir.x, dir.y, dx * dir.y - dy * dir.x]
        };
        // The free velocities, and the diagonal of the Delassus matrix
        // D = J A^-1 J^T (+ the obstacle's mobility): PGS runs on `z` and the
        // obstacle velocities themselves, O(rows x N) a sweep, without
        // forming D.
        bw.v.clear();
        bw.d.clear();
        for r in 0..rows {
            bw.v.push(dot(&bw.cols[r], &self.z));
            let mut dd = dot(&bw.cols[r], &bw.resp[r]);
            if let Some(w) = mobility(bw, bw.contacts[r / 2].obstacle) {
                let j = jac(bw, r);
                dd += j[0] * w[0] * j[0] + j[1] * w[1] * j[1] + j[2] * w[2] * j[2];
            }
            bw.d.push(dd);
        }
        bw.lambda.clear();
        bw.lambda.resize(rows, 0.0);
        let bias = |gap: f64| if gap >= 0.0 { gap / h } else { 0.5 * gap / h };
        let mut sweeps = 0;
        while sweeps < PGS_MAX_ITERATIONS {
            sweeps += 1;
            let mut change: f64 = 0.0;
            let mut largest: f64 = 1e-300;
            for r in 0..rows {
                let dd = bw.d[r];
                if !(dd > 0.0) {
                    continue;
                }
                let c = bw.contacts[r / 2];
                let w = mobility(bw, c.obstacle);
                let j = jac(bw, r);
                // The velocity along the row relative to the obstacle.
                let mut res = dot(&bw.cols[r], &self.z);
                if w.is_some() {
                    let u = bw.velocity[c.obstacle];
                    res -= j[0] * u[0] + j[1] * u[1] + j[2] * u[2];
                }
                let old = bw.lambda[r];
                let new = if r.is_multiple_of(2) {
                    (old - (res + bias(c.gap)) / dd).max(0.0)
                } else {
                    let lim = bw.world.obstacles[c.obstacle].contact_friction * bw.lambda[r - 1];
                    (old - res / dd).clamp(-lim, lim)
                };
                let delta = new - old;
                if delta != 0.0 {
                    bw.lambda[r] = new;
                    for (z, q) in self.z.iter_mut().zip(&bw.resp[r]) {
                        *z += delta * q;
                    }
                    if let Some(w) = w {
                        for q in 0..3 {
                            bw.velocity[c.obstacle][q] -= w[q] * j[q] * delta;
                        }
                    }
                }
                change = change.max(delta.abs());
                largest = largest.max(new.abs());
            }
            if change <= PGS_TOL * largest {
                break;
            }
        }
        bw.stats.max_iterations = bw.stats.max_iterations.max(sweeps);
        let mut total = 0.0;
        for a in 0..k {
            let (ln, lt) = (bw.lambda[2 * a], bw.lambda[2 * a + 1]);
            let f = (ln * ln + lt * lt).sqrt();
            total += f;
            bw.stats.peak_force = bw.stats.peak_force.max(f);
            bw.forces.push(ContactForce {
                at: Some(bw.contacts[a]),
                normal: ln,
                tangent: lt,
            });
        }
        bw.stats.peak_total_force = bw.stats.peak_total_force.max(total);
        Ok(())
    }
}

impl BodyWorld {
    /// The last contact problem, as data for another solver to check the
    /// solve against (the tests, and `benches/contact.rs`, use clarabel):
    /// its rows (normal and tangent per contact), the Delassus matrix
    /// (row-major, the ring's part: fixed obstacles), the free velocities
    /// plus the gap bias of each row, and the impulses PGS found. Forms D
    /// in O(rows^2 N), which the solve itself never does.
    pub fn last_problem(&self, h: f64) -> (usize, Vec<f64>, Vec<f64>, Vec<f64>) {
        // Fixed obstacles only: the ring's part of D.
        let rows = 2 * self.contacts.len();
        let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
        let d = (0..rows * rows)
            .map(|ij| dot(&self.cols[ij / rows], &self.resp[ij % rows]))
            .collect();
        let q = (0..rows)
            .map(|r| {
                let gap = self.contacts[r / 2].gap;
                let bias = if gap >= 0.0 { gap / h } else { 0.5 * gap / h };
                self.v[r] + if r.is_multiple_of(2) { bias } else { 0.0 }
            })
            .collect();
        (rows, d, q, self.lambda.clone())
    }
}

impl BodyWorld {
    /// The normal rows of a [`BodyWorld::last_problem`] (`rows`, `d`, `q`)
    /// as the QP `min 1/2 l^T P l + q^T l, l >= 0` it is without friction
    /// between link and obstacle: the contacts `k`, the upper triangle of P
    /// (row by row) and q, for another solver to check the solve against.
    pub fn normal_qp(rows: usize, d: &[f64], q: &[f64]) -> (usize, Vec<Vec<f64>>, Vec<f64>) {
        let k = rows / 2;
        let p = (0..k)
            .map(|i| {
                (0..k)
                    .map(|j| if j >= i { d[2 * i * rows + 2 * j] } else { 0.0 })
                    .collect()
            })
            .collect();
        let qn = (0..k).map(|i| q[2 * i]).collect();
        (k, p, qn)
    }
}

impl BodyWorld {
    /// Moves the movable obstacles by their last velocities over `h`.
    pub(super) fn end_substep(&mut self, h: f64) {
        for (o, (p, u)) in self.poses.iter_mut().zip(&self.velocity).enumerate() {
            if self.world.obstacles[o].movable.is_none() {
                continue;
            }
            p[0] += h * u[0];
            p[1] += h * u[1];
            p[2] += h * u[2];
            self.speeds[o] = (u[0] * u[0] + u[1] * u[1]).sqrt();
        }
    }
}
