//! Quasi-static body mechanics of the Loopy ring on the floor
//! (`docs/physics.md`).
//!
//! # Conventions
//! - `N` cells indexed in counter-clockwise (CCW) order. Cell `i` sits at joint
//!   `i`; link `i` joins joint `i` to joint `i + 1 (mod N)`, so joint `i` sits
//!   between link `i - 1` and link `i`.
//! - `theta[i]` is the exterior (turning) angle at joint `i` in radians, the
//!   heading of link `i` minus that of link `i - 1`; positive = CCW. The ring
//!   starts as a regular N-gon (`theta_i = 2 pi / N`), which fixes the winding
//!   `sum theta = 2 pi` for good.
//! - SI units: metres, seconds, newtons, N m. Positions are world coordinates
//!   of the cells (= joints); the initial ring is a regular polygon centred
//!   on the origin, see [`Body::circle`].
//!
//! # Ground contact
//! Isotropic friction acts at sample points: by default 4 points per link
//! (midpoint rule, a uniform load along each link; see
//! [`BodyConfig::friction_points_per_link`], 0 = at the cells only). For equal
//! links the centroid of these points is the centroid of the cells.
//!
//! # Models and numerical methods
//! - [`ServoModel::Stiff`] (default): the shape is the nearest closed shape to
//!   the goals, `min sum (theta - goal)^2` subject to closure, by the
//!   Gauss-Newton/SQP iteration with Lagrange multipliers of docs/physics.md (3x3
//!   solve per iteration, warm-started from the present shape: 2-4 iterations
//!   to 1e-13), i.e. the static equilibrium of equal linear torsional springs.
//!   The floor then decides the rigid motion: [`Friction::Viscous`] uses the
//!   exact weighted 2-D Procrustes (Kabsch) fit of the new shape onto the
//!   previous world points (zero net force and torque; the centroid never
//!   moves; rotation emerges as a geometric phase), [`Friction::Coulomb`]
//!   uses IRLS on the same fit (weights `1/max(|d|, 1e-9 l)`, warm-started from the previous step's
//!   weights, to 1e-10 l or
//!   100 iterations; minimum friction work, so the ring can translate). The
//!   step does not depend on `dt` (quasi-static); goal changes larger than
//!   `max_goal_step` rad are subdivided with linearly interpolated goals. If
//!   any servo is disabled the step uses the compliant model below with
//!   `torque_limit = inf`, since a limp joint has no stiffness to project with.
//! - [`ServoModel::TorqueLimited`]: compliant servos,
//!   `tau = clamp(k (goal - theta), +-torque_limit)` minus the servo's
//!   internal damping `b thetadot`; limp joints `tau = 0`, no damping; a
//!   one-sided joint-limit spring at `|theta| = joint_limit`. Overdamped, in
//!   reduced coordinates (rigid velocity of joint 0 + rotation + joint rates
//!   1..N-1, the friction metric `M` built from the exact kinematic Jacobian
//!   in O(N^2) by suffix sums, the two position-closure conditions as
//!   constraints), linearly implicit (semi-implicit Euler in the springs) with
//!   at most `max_substep` s per substep, then a two-iteration closure
//!   correction (`closure.rs`). One dense Cholesky of size N + 2 per solve
//!   (`compliant/dense.rs`). See `compliant/mod.rs`. As `k` grows it converges to the stiff projection
//!   (tested). Coulomb friction uses `coulomb_iterations` IRLS solves per
//!   substep, regularised below `coulomb_eps_speed`.
//!
//! No heap allocation happens in [`Body::step`]; all buffers live in [`Body`].
//!
//! # Cost and accuracy
//! Measured with `cargo bench -p ring-emulator --bench body` (N = 36,
//! dt = 10 ms, on a shared 2-core machine): stiff viscous about 2.3 us per
//! step, stiff Coulomb about 7.5 us, torque-limited viscous about 13 us,
//! torque-limited Coulomb about 26 us (these two measured with the dense
//! solve, before the O(N) one). The stiff model is O(N) per iteration; the
//! compliant model is O(N) per solve (`compliant/articulated.rs`). The stiff step is quasi-static, so independent of dt
//! (rotation per wave period changes by 0.3 % between 50 and 1000 steps per
//! period); the compliant step is first order in dt (about 1.5 % lower
//! rotation at 10 ms than at 1 ms, 8 % at 50 ms), stable at any dt.

// Index loops read best in this numeric code; `!(x > 0.0)` deliberately
// catches NaN.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

mod closure;
mod compliant;
mod config;
mod error;
pub mod file;
mod friction;
mod shape;
mod stiff;
mod world;

pub use config::{BodyConfig, Field, FieldValue, Friction, ServoModel};
pub use error::BodyError;
pub use file::{BodyFile, BodyFileError};
pub use friction::procrustes;
pub use world::{BodyWorld, ContactForce, WorldStats, CONTACT_MARGIN};

use core::f64::consts::{PI, TAU};
use nalgebra::Point2;

use friction::{IrlsStart, Law};

/// What one [`Body::step`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepReport {
    /// Internal substeps taken.
    pub substeps: usize,
    /// Largest number of projection (stiff) or IRLS iterations in a substep.
    pub iterations: usize,
    /// Closure residual after the step (rad or m, max norm).
    pub closure_residual: f64,
    /// Joints at their torque limit.
    pub saturated: usize,
}

/// The ring on the floor. See the module docs for conventions and models.
///
/// ```
/// use ring_emulator::body::{Body, BodyConfig};
/// use ring_emulator::measure::{Tracker, TrackerConfig};
/// let n = 36;
/// let mut body = Body::circle(n, BodyConfig::default()).unwrap();
/// let mut tracker = Tracker::new(n, TrackerConfig::default()).unwrap();
/// let enabled = vec![true; n];
/// let mut goals = vec![0.0; n];
/// let dt = 0.01;
/// for step in 1..=1000 {
///     let t = step as f64 * dt;
///     for (i, g) in goals.iter_mut().enumerate() {
///         let x = std::f64::consts::TAU * 3.0 * i as f64 / n as f64;
///         *g = std::f64::consts::TAU / n as f64 + 0.1 + 0.3 * (x - 0.7 * t).cos();
///     }
///     body.step(&goals, &enabled, dt).unwrap();
///     tracker.push(t, body.positions()).unwrap();
/// }
/// let w = tracker.window_summary().unwrap();
/// assert!(w.omega_mc > 0.0 && w.omega_ce < 0.0); // cells turn against the pattern
/// assert!((body.closure_offset() - 0.1).abs() < 1e-3);
/// ```
#[derive(Debug, Clone)]
pub struct Body {
    n: usize,
    cfg: BodyConfig,
    theta: Vec<f64>,
    theta_old: Vec<f64>,
    /// World positions of the cells.
    pos: Vec<Point2<f64>>,
    vel: Vec<f64>,
    torque: Vec<f64>,
    sat: Vec<bool>,
    last_goal: Vec<f64>,
    have_last_goal: bool,
    goal_buf: Vec<f64>,
    sub_goal: Vec<f64>,
    inv_w: Vec<f64>,
    /// Joint positions of the open chain, `N + 1` (the last is the chain end).
    local: Vec<[f64; 2]>,
    /// Where along each link the floor acts.
    frac: Vec<f64>,
    irls: IrlsStart,
    samp_local: Vec<Point2<f64>>,
    samp_world: Vec<Point2<f64>>,
    proj: shape::Projector,
    comp: compliant::Compliant,
    offset: f64,
    /// Obstacles, patches and slope, when a world moves the body.
    world: Option<Box<BodyWorld>>,
}

impl Body {
    /// A regular N-gon of side `link_length`, centred on the origin, with
    /// link 0 heading along +x (cell 0 at the bottom-left of the bottom edge).
    /// All joint angles `2 pi / N`, at rest.
    pub fn circle(n: usize, config: BodyConfig) -> Result<Body, BodyError> {
        config.validate()?;
        if n < 3 {
            return Err(BodyError::TooFewCells(n));
        }
        let l = config.link_length;
        let theta = vec![TAU / n as f64; n];
        let mut local = vec![[0.0; 2]; n + 1];
        let r = l / (2.0 * (PI / n as f64).sin());
        let apothem = r * (PI / n as f64).cos();
        shape::forward(&theta, l, -l / 2.0, -apothem, 0.0, &mut local);
        let frac: Vec<f64> = match config.friction_points_per_link {
            0 => vec![0.0],
            k => (0..k).map(|q| (q as f64 + 0.5) / k as f64).collect(),
        };
        let kp = frac.len();
        let pos = local[..n].iter().map(|&p| Point2::from(p)).collect();
        Ok(Body {
            n,
            theta_old: theta.clone(),
            last_goal: theta.clone(),
            goal_buf: theta.clone(),
            sub_goal: theta.clone(),
            theta,
            pos,
            vel: vec![0.0; n],
            torque: vec![0.0; n],
            sat: vec![false; n],
            have_last_goal: false,
            inv_w: vec![1.0; n],
            local,
            irls: IrlsStart::new(n * kp),
            samp_local: vec![Point2::origin(); n * kp],
            samp_world: vec![Point2::origin(); n * kp],
            proj: shape::Projector::new(n),
            comp: compliant::Compliant::new(n, &frac),
            frac,
            offset: 0.0,
            world: None,
            cfg: config,
        })
    }

    /// Puts the body in `world` (docs/environment.md). A world that does
    /// not move the body (nothing, or only a light) leaves it as it is, to
    /// the bit; otherwise every step takes the compliant model, stiff
    /// servos without a torque limit.
    pub fn set_world(&mut self, world: std::sync::Arc<crate::world::World>) {
        if world.moves_body() {
            let samples = self.samp_local.len();
            self.world = Some(Box::new(BodyWorld::new(world, samples)));
        }
    }

    /// The world's state on the body, if a world moves it.
    pub fn world(&self) -> Option<&BodyWorld> {
        self.world.as_deref()
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false (a ring has at least 3 cells).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The configuration in use.
    pub fn config(&self) -> &BodyConfig {
        &self.cfg
    }

    /// World positions of the cells (m).
    pub fn positions(&self) -> &[Point2<f64>] {
        &self.pos
    }

    /// Present joint angles (rad).
    pub fn joint_angles(&self) -> &[f64] {
        &self.theta
    }

    /// Joint rates over the last step (rad/s).
    pub(crate) fn joint_velocities(&self) -> &[f64] {
        &self.vel
    }

    /// Torque each servo exerts (N m): the spring torque `k (goal - theta)`
    /// at the present shape, clamped to the torque limit, 0 when limp. In the
    /// stiff model this is the equilibrium torque (including the uniform
    /// closure-offset part, about 0.5 N m by default); the compliant model's
    /// internal damping and the joint-limit reaction are not included.
    pub(crate) fn joint_torques(&self) -> &[f64] {
        &self.torque
    }

    /// Enabled joints whose spring torque `k |goal - theta|` at the present
    /// shape exceeds the torque limit (the servo's overload condition).
    pub(crate) fn saturated(&self) -> &[bool] {
        &self.sat
    }

    /// Closure offset of the last step: mean of `goal - theta` (rad). About
    /// 0.1 rad on a 36-cell ring at rest, since the goals do not close.
    pub fn closure_offset(&self) -> f64 {
        self.offset
    }

    /// Advance the body by `dt` seconds towards the servo `goals` (rad, one
    /// per joint). `enabled[i] == false` means Torque Enable = 0: the joint is
    /// limp and moves only when its neighbours push it, against friction.
    pub fn step(
        &mut self,
        goals: &[f64],
        enabled: &[bool],
        dt: f64,
    ) -> Result<StepReport, BodyError> {
        let n = self.n;
        if goals.len() != n {
            return Err(BodyError::LengthMismatch {
                expected: n,
                got: goals.len(),
            });
        }
        if enabled.len() != n {
            return Err(BodyError::LengthMismatch {
                expected: n,
                got: enabled.len(),
            });
        }
        if !(dt.is_finite() && dt > 0.0) || goals.iter().any(|g| !g.is_finite()) {
            return Err(BodyError::NonFinite);
        }
        let lim = self.cfg.joint_limit;
        for i in 0..n {
            self.goal_buf[i] = goals[i].clamp(-lim, lim);
        }
        self.theta_old.copy_from_slice(&self.theta);
        // The friction law, chosen here once for both solvers.
        let points = self.frac.len();
        let mut report = match self.cfg.friction {
            Friction::Viscous => {
                self.advance(&friction::Viscous::of(&self.cfg, points), enabled, dt)?
            }
            Friction::Coulomb => {
                self.advance(&friction::Coulomb::of(&self.cfg, points), enabled, dt)?
            }
        };
        self.last_goal.copy_from_slice(&self.goal_buf);
        self.have_last_goal = true;
        let k = self.cfg.stiffness;
        let tl = self.cfg.torque_limit;
        let mut off = 0.0;
        let mut nsat = 0;
        for i in 0..n {
            self.vel[i] = (self.theta[i] - self.theta_old[i]) / dt;
            off += goals[i] - self.theta[i];
            // Spring torque at the new shape, clamped; limp servos exert none.
            let t = k * (self.goal_buf[i] - self.theta[i]);
            self.sat[i] = enabled[i] && t.abs() > tl;
            self.torque[i] = if enabled[i] { t.clamp(-tl, tl) } else { 0.0 };
            nsat += self.sat[i] as usize;
        }
        self.offset = off / n as f64;
        report.saturated = nsat;
        Ok(report)
    }

    /// The step of the servo model under friction `law`. A limp joint has no
    /// stiffness to project with, so stiff servos with any limp one take the
    /// compliant step without a torque limit.
    fn advance<L: Law>(
        &mut self,
        law: &L,
        enabled: &[bool],
        dt: f64,
    ) -> Result<StepReport, BodyError> {
        match (self.cfg.servo, enabled.iter().all(|&e| e)) {
            (ServoModel::Stiff, _) if self.world.is_some() => {
                self.compliant_step(law, enabled, dt, f64::INFINITY)
            }
            (ServoModel::Stiff, true) => Ok(self.stiff_step(law)),
            (ServoModel::Stiff, false) => self.compliant_step(law, enabled, dt, f64::INFINITY),
            (ServoModel::TorqueLimited, _) => {
                let t = self.cfg.torque_limit;
                self.compliant_step(law, enabled, dt, t)
            }
        }
    }
}

/// Points `p_m + frac[q] (p_{m+1 mod N} - p_m)` of every link `m` of a closed
/// ring with joints `pts[0..N]`, `frac.len()` per link, into `out` (N * K).
fn sample_points<P: Copy + Into<[f64; 2]>>(pts: &[P], frac: &[f64], out: &mut [Point2<f64>]) {
    let kp = frac.len();
    let n = pts.len();
    for m in 0..n {
        let (a, b): ([f64; 2], [f64; 2]) = (pts[m].into(), pts[(m + 1) % n].into());
        for (q, f) in frac.iter().enumerate() {
            out[m * kp + q] = Point2::new(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]));
        }
    }
}

#[cfg(test)]
mod tests;
