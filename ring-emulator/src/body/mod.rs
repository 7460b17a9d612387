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
//!   correction. One dense Cholesky of size N + 2 per solve. See
//!   `compliant.rs`. As `k` grows it converges to the stiff projection
//!   (tested). Coulomb friction uses `coulomb_iterations` IRLS solves per
//!   substep, regularised below `coulomb_eps_speed`.
//!
//! No heap allocation happens in [`Body::step`]; all buffers live in [`Body`].
//!
//! # Cost and accuracy
//! Measured with `cargo bench -p ring-emulator --bench body` (N = 36,
//! dt = 10 ms, on a shared 2-core machine): stiff viscous about 2.3 us per
//! step, stiff Coulomb about 7.5 us, torque-limited viscous about 13 us,
//! torque-limited Coulomb about 26 us. The stiff model is O(N) per
//! iteration; the compliant model is O(N^3) (dense Cholesky), fine up to a
//! few hundred cells. The stiff step is quasi-static, so independent of dt
//! (rotation per wave period changes by 0.3 % between 50 and 1000 steps per
//! period); the compliant step is first order in dt (about 1.5 % lower
//! rotation at 10 ms than at 1 ms, 8 % at 50 ms), stable at any dt.

// Index loops read best in this numeric code; `!(x > 0.0)` deliberately
// catches NaN.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

mod compliant;
pub mod file;
mod friction;
mod shape;

pub use file::{BodyFile, BodyFileError};
pub use friction::{procrustes, Rigid};

use core::f64::consts::{PI, TAU};
use nalgebra::Point2;

/// Isotropic ground friction law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Friction {
    /// Force `-c l v` on each cell (`c` = [`BodyConfig::viscous_coeff`]).
    #[default]
    Viscous,
    /// Force `-f v/|v|` on each moving cell (`f` = [`BodyConfig::coulomb_force`]).
    Coulomb,
}

impl Friction {
    /// Both laws.
    pub const ALL: [Friction; 2] = [Friction::Viscous, Friction::Coulomb];

    /// `"viscous"` or `"coulomb"`, as summaries, captions and body.json
    /// name it.
    pub fn name(self) -> &'static str {
        match self {
            Friction::Viscous => "viscous",
            Friction::Coulomb => "coulomb",
        }
    }

    /// The law of this name.
    pub fn from_name(s: &str) -> Option<Friction> {
        Friction::ALL.into_iter().find(|f| f.name() == s)
    }
}

/// How the servos hold their goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ServoModel {
    /// Nearest closed shape to the goals (infinitely stiff equal servos).
    #[default]
    Stiff,
    /// Compliant servos with stiffness and a torque limit.
    TorqueLimited,
}

impl ServoModel {
    /// Both models.
    pub const ALL: [ServoModel; 2] = [ServoModel::Stiff, ServoModel::TorqueLimited];

    /// `"stiff"` or `"torque-limited"`, as summaries, captions and body.json
    /// name it.
    pub fn name(self) -> &'static str {
        match self {
            ServoModel::Stiff => "stiff",
            ServoModel::TorqueLimited => "torque-limited",
        }
    }

    /// The model of this name.
    pub fn from_name(s: &str) -> Option<ServoModel> {
        ServoModel::ALL.into_iter().find(|m| m.name() == s)
    }
}

/// Parameters of the body. All fields are public; call [`BodyConfig::validate`]
/// (done by [`Body::circle`]) after changing them.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyConfig {
    /// Link length = cell pitch, m. Default 0.1 m (an XM430-sized cell).
    pub link_length: f64,
    /// Ground friction law. Default viscous.
    pub friction: Friction,
    /// Servo model. Default stiff.
    pub servo: ServoModel,
    /// Servo stiffness k, N m/rad. Default 5 N m/rad: with the 1.5 N m limit
    /// the linear zone is +-0.3 rad, three times the ~0.1 rad closure offset.
    pub stiffness: f64,
    /// Servo torque limit, N m. Default 1.5 N m (the lab's clip; an
    /// XM430-W210 stalls at about 3.0 N m at 12 V).
    pub torque_limit: f64,
    /// Internal damping of an enabled servo, N m s/rad (compliant model
    /// only). Default 0.6 = stall torque / no-load speed of an XM430-W210 at
    /// 12 V (3.0 N m / 4.8 rad/s): the back-EMF torque-speed slope.
    pub servo_damping: f64,
    /// Where the floor acts: 0 = at the cells (joints) only; K >= 1 = at K
    /// points per link (midpoint rule, uniform load along the links). The
    /// friction of a link is split evenly over its points. Default 4: the
    /// load of a cell is spread along its link, and it reproduces docs/physics.md's
    /// reference rotation (-0.883 deg per period; -0.878 at the joints only).
    pub friction_points_per_link: usize,
    /// Viscous coefficient c, N s/m per metre of link (per cell: c * l).
    /// Default 100, i.e. 10 N s/m per 0.1 m cell: a cell at 5 cm/s feels 0.5 N,
    /// the same as the Coulomb default.
    pub viscous_coeff: f64,
    /// Coulomb friction force per cell (mu * normal load), N. Default 0.5 N,
    /// so that torque_limit = 30 x friction x link length (docs/physics.md).
    pub coulomb_force: f64,
    /// Speed below which Coulomb friction is regularised (IRLS floor), m/s.
    /// Default 1e-4 m/s.
    pub coulomb_eps_speed: f64,
    /// IRLS solves per compliant substep under Coulomb friction. Default 2.
    pub coulomb_iterations: usize,
    /// Joint-angle limit, rad (keeps free links from folding through each
    /// other). Default 2.2 rad.
    pub joint_limit: f64,
    /// Stiffness of the joint-limit spring, N m/rad. Default 20.
    pub limit_stiffness: f64,
    /// Largest compliant substep, s. Default 0.01 s.
    pub max_substep: f64,
    /// Largest goal change per stiff substep, rad. Default 0.05 rad.
    pub max_goal_step: f64,
}

impl Default for BodyConfig {
    fn default() -> Self {
        BodyConfig {
            link_length: 0.1,
            friction: Friction::Viscous,
            servo: ServoModel::Stiff,
            stiffness: 5.0,
            torque_limit: 1.5,
            servo_damping: 0.6,
            friction_points_per_link: 4,
            viscous_coeff: 100.0,
            coulomb_force: 0.5,
            coulomb_eps_speed: 1e-4,
            coulomb_iterations: 2,
            joint_limit: 2.2,
            limit_stiffness: 20.0,
            max_substep: 0.01,
            max_goal_step: 0.05,
        }
    }
}

/// Errors of the body model.
#[derive(Debug, Clone, PartialEq)]
pub enum BodyError {
    /// A configuration value is out of its bound.
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        bound: FieldBound,
    },
    /// Fewer than 3 cells.
    TooFewCells(usize),
    /// A slice passed to [`Body::step`] has the wrong length.
    LengthMismatch { expected: usize, got: usize },
    /// A goal or dt is NaN or infinite, or dt <= 0.
    NonFinite,
    /// The linear system became singular (degenerate shape).
    Singular,
}

impl core::fmt::Display for BodyError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            BodyError::InvalidConfig {
                field,
                value,
                bound,
            } => {
                write!(f, "invalid body config: {field} = {value} {bound}")
            }
            BodyError::TooFewCells(n) => write!(f, "a ring needs at least 3 cells, got {n}"),
            BodyError::LengthMismatch { expected, got } => {
                write!(f, "expected {expected} values, got {got}")
            }
            BodyError::NonFinite => write!(f, "goal or dt is not finite (or dt <= 0)"),
            BodyError::Singular => write!(f, "degenerate ring shape: singular friction system"),
        }
    }
}

impl std::error::Error for BodyError {}

/// The values one [`BodyConfig`] number may take: `min..=max`, `min`
/// itself excluded when `min_open`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldBound {
    /// The field's name in [`BodyConfig`].
    pub field: &'static str,
    /// Smallest value.
    pub min: f64,
    /// Whether `min` is excluded.
    pub min_open: bool,
    /// Largest value.
    pub max: f64,
}

impl FieldBound {
    /// `0 < value <= max`.
    pub const fn positive(field: &'static str, max: f64) -> FieldBound {
        FieldBound {
            field,
            min: 0.0,
            min_open: true,
            max,
        }
    }

    /// `min <= value <= max`.
    pub const fn closed(field: &'static str, min: f64, max: f64) -> FieldBound {
        FieldBound {
            field,
            min,
            min_open: false,
            max,
        }
    }

    /// Whether `v` is in the bound (NaN is not).
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite()
            && (if self.min_open {
                v > self.min
            } else {
                v >= self.min
            })
            && v <= self.max
    }
}

impl core::fmt::Display for FieldBound {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let op = if self.min_open { ">" } else { ">=" };
        if self.max.is_finite() {
            write!(f, "must be {op} {} and <= {}", self.min, self.max)
        } else {
            write!(f, "must be a finite number {op} {}", self.min)
        }
    }
}

impl BodyConfig {
    /// Every number's bound, checked by [`validate`](Self::validate) (and
    /// named by `body.json`'s errors). The upper bounds keep a step finite:
    /// a longer link or more substeps than these is no robot on a table.
    pub const BOUNDS: [FieldBound; 13] = [
        FieldBound::positive("link_length", 10.0),
        FieldBound::positive("stiffness", f64::INFINITY),
        FieldBound::positive("torque_limit", f64::INFINITY),
        FieldBound::closed("servo_damping", 0.0, f64::INFINITY),
        FieldBound::closed("friction_points_per_link", 0.0, 64.0),
        FieldBound::positive("viscous_coeff", f64::INFINITY),
        FieldBound::positive("coulomb_force", f64::INFINITY),
        FieldBound::positive("coulomb_eps_speed", 1.0),
        FieldBound::closed("coulomb_iterations", 1.0, 100.0),
        FieldBound {
            field: "joint_limit",
            min: 0.0,
            min_open: true,
            // Strictly below pi: a joint at pi folds its links onto each other.
            max: PI - 1e-9,
        },
        FieldBound::closed("limit_stiffness", 0.0, f64::INFINITY),
        FieldBound::closed("max_substep", 1e-5, 1.0),
        FieldBound::closed("max_goal_step", 1e-4, PI),
    ];

    /// The value of the number field `field` (a name in [`BOUNDS`](Self::BOUNDS)).
    fn number(&self, field: &str) -> Option<f64> {
        Some(match field {
            "link_length" => self.link_length,
            "stiffness" => self.stiffness,
            "torque_limit" => self.torque_limit,
            "servo_damping" => self.servo_damping,
            "friction_points_per_link" => self.friction_points_per_link as f64,
            "viscous_coeff" => self.viscous_coeff,
            "coulomb_force" => self.coulomb_force,
            "coulomb_eps_speed" => self.coulomb_eps_speed,
            "coulomb_iterations" => self.coulomb_iterations as f64,
            "joint_limit" => self.joint_limit,
            "limit_stiffness" => self.limit_stiffness,
            "max_substep" => self.max_substep,
            "max_goal_step" => self.max_goal_step,
            _ => return None,
        })
    }

    /// The bound of `field`, if it is a number field.
    pub fn bound(field: &str) -> Option<&'static FieldBound> {
        Self::BOUNDS.iter().find(|b| b.field == field)
    }

    /// Check every field is finite and in range ([`BOUNDS`](Self::BOUNDS)).
    pub fn validate(&self) -> Result<(), BodyError> {
        for b in &Self::BOUNDS {
            if let Some(v) = self.number(b.field) {
                if !b.contains(v) {
                    return Err(BodyError::InvalidConfig {
                        field: b.field,
                        value: v,
                        bound: *b,
                    });
                }
            }
        }
        Ok(())
    }
}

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
    pos: Vec<Point2<f64>>,
    world: Vec<[f64; 2]>,
    vel: Vec<f64>,
    torque: Vec<f64>,
    sat: Vec<bool>,
    last_goal: Vec<f64>,
    have_last_goal: bool,
    goal_buf: Vec<f64>,
    sub_goal: Vec<f64>,
    inv_w: Vec<f64>,
    local: Vec<[f64; 2]>,
    wbuf: Vec<f64>,
    speeds: Vec<f64>,
    frac: Vec<f64>,
    irls_warm: bool,
    samp_local: Vec<[f64; 2]>,
    samp_world: Vec<[f64; 2]>,
    proj: shape::Projector,
    comp: compliant::Compliant,
    offset: f64,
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
        let world: Vec<[f64; 2]> = local[..n].to_vec();
        let frac: Vec<f64> = match config.friction_points_per_link {
            0 => vec![0.0],
            k => (0..k).map(|q| (q as f64 + 0.5) / k as f64).collect(),
        };
        let kp = frac.len();
        let pos = world.iter().map(|p| Point2::new(p[0], p[1])).collect();
        Ok(Body {
            n,
            theta_old: theta.clone(),
            last_goal: theta.clone(),
            goal_buf: theta.clone(),
            sub_goal: theta.clone(),
            theta,
            pos,
            world,
            vel: vec![0.0; n],
            torque: vec![0.0; n],
            sat: vec![false; n],
            have_last_goal: false,
            inv_w: vec![1.0; n],
            local,
            wbuf: vec![0.0; n * kp],
            speeds: vec![0.0; n * kp],
            samp_local: vec![[0.0; 2]; n * kp],
            samp_world: vec![[0.0; 2]; n * kp],
            proj: shape::Projector::new(n),
            comp: compliant::Compliant::new(n, &frac),
            irls_warm: false,
            frac,
            offset: 0.0,
            cfg: config,
        })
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
    pub fn joint_velocities(&self) -> &[f64] {
        &self.vel
    }

    /// Torque each servo exerts (N m): the spring torque `k (goal - theta)`
    /// at the present shape, clamped to the torque limit, 0 when limp. In the
    /// stiff model this is the equilibrium torque (including the uniform
    /// closure-offset part, about 0.5 N m by default); the compliant model's
    /// internal damping and the joint-limit reaction are not included.
    pub fn joint_torques(&self) -> &[f64] {
        &self.torque
    }

    /// Enabled joints whose spring torque `k |goal - theta|` at the present
    /// shape exceeds the torque limit (the servo's overload condition).
    pub fn saturated(&self) -> &[bool] {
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
        let all_enabled = enabled.iter().all(|&e| e);
        let mut report = match (self.cfg.servo, all_enabled) {
            (ServoModel::Stiff, true) => self.stiff_step()?,
            (ServoModel::Stiff, false) => self.compliant_step(enabled, dt, f64::INFINITY)?,
            (ServoModel::TorqueLimited, _) => {
                let t = self.cfg.torque_limit;
                self.compliant_step(enabled, dt, t)?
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
        for i in 0..n {
            self.pos[i] = Point2::new(self.world[i][0], self.world[i][1]);
        }
        report.saturated = nsat;
        Ok(report)
    }

    fn stiff_step(&mut self) -> Result<StepReport, BodyError> {
        let n = self.n;
        let l = self.cfg.link_length;
        if !self.have_last_goal {
            self.last_goal.copy_from_slice(&self.theta);
        }
        let mut dmax: f64 = 0.0;
        for i in 0..n {
            dmax = dmax.max((self.goal_buf[i] - self.last_goal[i]).abs());
        }
        let subs = ((dmax / self.cfg.max_goal_step).ceil() as usize).clamp(1, 10_000);
        let mut rep = StepReport {
            substeps: subs,
            ..Default::default()
        };
        for s in 1..=subs {
            let f = s as f64 / subs as f64;
            for i in 0..n {
                self.sub_goal[i] = self.last_goal[i] + f * (self.goal_buf[i] - self.last_goal[i]);
            }
            let (it, res) =
                self.proj
                    .project(&mut self.theta, &self.sub_goal, &self.inv_w, l, 1e-13, 30);
            rep.closure_residual = res;
            rep.iterations = rep.iterations.max(it);
            // The projector's last forward kinematics is the new shape (unit links).
            for (q, p) in self.local.iter_mut().zip(self.proj.points()) {
                *q = [l * p[0], l * p[1]];
            }
            // Friction sample points of the new shape (local) and of the
            // previous world shape (the closing link ends at joint 0).
            sample_points(&self.local[..n], &self.frac, &mut self.samp_local);
            sample_points(&self.world, &self.frac, &mut self.samp_world);
            let rig = match self.cfg.friction {
                Friction::Viscous => friction::procrustes(&self.samp_local, &self.samp_world, None),
                Friction::Coulomb => {
                    let (rig, it) = friction::coulomb_irls(
                        &self.samp_local,
                        &self.samp_world,
                        None,
                        friction::IrlsParams {
                            eps: 1e-9 * l,
                            tol: 1e-10 * l,
                            max_iter: 100,
                        },
                        &mut self.wbuf,
                        self.irls_warm,
                    );
                    self.irls_warm = true;
                    rep.iterations = rep.iterations.max(it);
                    rig
                }
            };
            for i in 0..n {
                self.world[i] = rig.apply(self.local[i]);
            }
        }
        Ok(rep)
    }

    fn compliant_step(
        &mut self,
        enabled: &[bool],
        dt: f64,
        tau_max: f64,
    ) -> Result<StepReport, BodyError> {
        let n = self.n;
        let l = self.cfg.link_length;
        let subs = ((dt / self.cfg.max_substep).ceil() as usize).clamp(1, 1_000_000);
        let h = dt / subs as f64;
        let mut rep = StepReport {
            substeps: subs,
            ..Default::default()
        };
        let coulomb = self.cfg.friction == Friction::Coulomb;
        for _ in 0..subs {
            // Pose of the chain from the world points.
            let (x0, y0) = (self.world[0][0], self.world[0][1]);
            let mut phi0 = (self.world[1][1] - y0).atan2(self.world[1][0] - x0);
            shape::forward(&self.theta, l, x0, y0, phi0, &mut self.local);
            let sp = compliant::ServoParams {
                goal: &self.goal_buf,
                enabled,
                stiffness: self.cfg.stiffness,
                torque_limit: tau_max,
                joint_limit: self.cfg.joint_limit,
                limit_stiffness: self.cfg.limit_stiffness,
                damping: self.cfg.servo_damping,
            };
            self.comp.torques(&self.theta, &sp);
            let iters = if coulomb {
                self.cfg.coulomb_iterations
            } else {
                1
            };
            for it in 0..iters {
                if coulomb {
                    let f = self.cfg.coulomb_force;
                    let eps = self.cfg.coulomb_eps_speed;
                    let f = f / self.frac.len() as f64;
                    for (c, v) in self.comp.c.iter_mut().zip(&self.speeds) {
                        *c = f / v.max(eps);
                    }
                } else {
                    let c = self.cfg.viscous_coeff * l / self.frac.len() as f64;
                    self.comp.c.fill(c);
                }
                self.comp
                    .solve(&self.local, h, 1.0)
                    .map_err(|_| BodyError::Singular)?;
                if coulomb {
                    self.comp.sample_speeds(&mut self.speeds);
                }
                rep.iterations = rep.iterations.max(it + 1);
            }
            // Integrate.
            let z = self.compliant_z();
            let (vx, vy, om) = (z[0], z[1], z[2]);
            let mut dsum = 0.0;
            for j in 1..n {
                let d = h * self.comp_z(2 + j);
                self.theta[j] += d;
                dsum += d;
            }
            self.theta[0] -= dsum;
            phi0 += h * om;
            shape::forward(
                &self.theta,
                l,
                x0 + h * vx,
                y0 + h * vy,
                phi0,
                &mut self.local,
            );
            // Closure correction: minimal-norm change of theta_1..N-1 (theta_0
            // compensates, keeping the winding) that closes the chain, two
            // Gauss-Newton iterations. Removes the O(h^2) drift of the
            // linearised step.
            let (x1, y1) = (x0 + h * vx, y0 + h * vy);
            for _ in 0..2 {
                let (cx, cy) = (self.local[n][0] - x1, self.local[n][1] - y1);
                let (ex, ey) = (self.local[n][0], self.local[n][1]);
                let (mut a00, mut a01, mut a11) = (0.0, 0.0, 0.0);
                for j in 1..n {
                    let gx = -(ey - self.local[j][1]);
                    let gy = ex - self.local[j][0];
                    a00 += gx * gx;
                    a01 += gx * gy;
                    a11 += gy * gy;
                }
                let det = a00 * a11 - a01 * a01;
                if !(det.abs() > 0.0) {
                    break;
                }
                let m0 = (a11 * cx - a01 * cy) / det;
                let m1 = (-a01 * cx + a00 * cy) / det;
                let mut dsum = 0.0;
                for j in 1..n {
                    let gx = -(ey - self.local[j][1]);
                    let gy = ex - self.local[j][0];
                    let d = -(gx * m0 + gy * m1);
                    self.theta[j] += d;
                    dsum += d;
                }
                self.theta[0] -= dsum;
                shape::forward(&self.theta, l, x1, y1, phi0, &mut self.local);
            }
            if self
                .local
                .iter()
                .any(|p| !(p[0].is_finite() && p[1].is_finite()))
            {
                return Err(BodyError::Singular);
            }
            self.world.copy_from_slice(&self.local[..n]);
        }
        let c = [
            self.local[n][0] - self.local[0][0],
            self.local[n][1] - self.local[0][1],
        ];
        rep.closure_residual = c[0].abs().max(c[1].abs());
        Ok(rep)
    }

    fn compliant_z(&self) -> [f64; 3] {
        [self.comp_z(0), self.comp_z(1), self.comp_z(2)]
    }

    fn comp_z(&self, i: usize) -> f64 {
        self.comp.z_at(i)
    }
}

/// Points `p_m + frac[q] (p_{m+1 mod N} - p_m)` of every link `m` of a closed
/// ring with joints `pts[0..N]`, `frac.len()` per link, into `out` (N * K).
fn sample_points(pts: &[[f64; 2]], frac: &[f64], out: &mut [[f64; 2]]) {
    let kp = frac.len();
    let n = pts.len();
    for m in 0..n {
        let (a, b) = (pts[m], pts[(m + 1) % n]);
        for (q, f) in frac.iter().enumerate() {
            out[m * kp + q] = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
        }
    }
}

#[cfg(test)]
mod tests;
