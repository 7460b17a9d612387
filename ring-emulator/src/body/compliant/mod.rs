//! Compliant (torque-limited, possibly limp) servos on a ring under ground
//! friction, in reduced coordinates.
//!
//! Generalised velocity `z = (V_x, V_y, omega, thetadot_1, .., thetadot_{N-1})`
//! (size N + 2): a translation of joint 0, a rotation of the whole ring about
//! joint 0, and the joint rates of joints 1..N-1. `theta_0 = 2 pi - sum_{j>=1} theta_j`
//! keeps the winding exact. The velocity of cell `p` is
//! `v_p = V + sum_{j <= p} z_j R90 (p_p - p_j)` (column `j = 0` is `omega`):
//! turning joint `j` swings the later joints about `p_j`.
//!
//! Quasi-static, overdamped: friction `-M z` balances the servo generalised
//! forces `Q`, with `M = sum_p c_p Jp^T Jp` (exact friction metric of the cell
//! velocities; its V and omega rows are the zero net force and torque
//! conditions). Semi-implicit (linearly implicit Euler) in the servo springs and
//! with the two position-closure conditions `p_N - p_0 = 0` as constraints:
//!
//! `[M + B + dt K, -G^T; G, 0] [z; mu] = [Q; -beta C / dt]`
//!
//! `B` (added to `M`) is the servo's internal (back-EMF) damping on enabled
//! joints; it bounds the joint rates when a saturated servo out-pushes
//! Coulomb friction (otherwise the quasi-static problem has no solution).
//! `K` is the spring Hessian in these coordinates (`k_j delta_jl + k_0`, 0 for
//! saturated or limp joints, plus the joint-limit spring). [`Compliant::solve`]
//! reduces the system to O(N) numbers (a [`System`]: the chain, the friction
//! sample points and their coefficients); `articulated.rs` solves it in O(N)
//! by an articulated-body recursion along the chain. `dense.rs` (tests only)
//! forms `M` in O(N^2) and solves by a dense Cholesky of size N + 2 and a
//! 2x2 Schur complement: the oracle the O(N) solve is tested against, step
//! by step. This is
//! equivalent to the maximal-coordinate pin-joint model of docs/physics.md
//! (friction sampled at the cells), but far smaller.
//!
//! Coulomb friction: IRLS with `c_p = f_p / max(|v_p|, v_eps)`, weights from
//! the previous iterate's cell velocities (warm-started from the previous
//! substep), re-solved `coulomb_iterations` times per substep. Each re-solve
//! is a majorise-minimise step of the convex per-step problem
//! `sum_p f_p |v_p| h + 1/2 z^T (B h + K h^2) z - h Q^T z`, so it cannot diverge.

use nalgebra::Point2;

use super::friction::Law;
use super::world::PatchLaw;
use super::{closure, sample_points, shape, Body, BodyError, StepReport};

mod articulated;
#[cfg(test)]
mod dense;

impl Body {
    /// One compliant step of `dt` towards `goal_buf` under friction `law`,
    /// servo torques clamped to `tau_max`, in substeps of at most
    /// `max_substep`.
    pub(super) fn compliant_step<L: Law>(
        &mut self,
        law: &L,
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
        for _ in 0..subs {
            // Pose of the chain from the world points.
            let (x0, y0) = (self.pos[0].x, self.pos[0].y);
            let mut phi0 = (self.pos[1].y - y0).atan2(self.pos[1].x - x0);
            shape::forward(&self.theta, l, x0, y0, phi0, &mut self.local);
            let sp = ServoParams {
                goal: &self.goal_buf,
                enabled,
                stiffness: self.cfg.stiffness,
                torque_limit: tau_max,
                joint_limit: self.cfg.joint_limit,
                limit_stiffness: self.cfg.limit_stiffness,
                damping: self.cfg.servo_damping,
            };
            self.comp.torques(&self.theta, &sp);
            let mut solves = law.solves();
            let mut measure = L::SPEED_DEPENDENT;
            if let Some(w) = &mut self.world {
                sample_points(&self.local[..n], &self.frac, &mut self.samp_world);
                let weight = (self.cfg.mass_per_cell, self.cfg.gravity);
                w.begin_substep(
                    &self.local,
                    &self.samp_world,
                    self.frac.len(),
                    weight,
                    &mut self.comp.force,
                );
                if w.coulomb_patches() {
                    solves = solves.max(self.cfg.coulomb_iterations);
                    measure = true;
                }
            }
            let patch_law = PatchLaw {
                link_length: l,
                points: self.frac.len(),
                normal_load: self.cfg.mass_per_cell
                    * self.cfg.gravity
                    * self
                        .world
                        .as_ref()
                        .and_then(|w| w.world().slope)
                        .map_or(1.0, |s| s.angle.cos()),
                eps_speed: self.cfg.coulomb_eps_speed,
            };
            for it in 0..solves {
                law.coefficients(&self.comp.speeds, &mut self.comp.c);
                if let Some(w) = &self.world {
                    w.patch_coefficients(&mut self.comp.c, &self.comp.speeds, patch_law);
                }
                self.comp.solve(&self.local, h, 1.0)?;
                if let Some(w) = &mut self.world {
                    self.comp.solve_contacts(
                        w,
                        &self.local,
                        h,
                        self.cfg.friction,
                        self.cfg.gravity,
                    )?;
                }
                if measure {
                    self.comp.measure_speeds();
                }
                rep.iterations = rep.iterations.max(it + 1);
            }
            if let Some(w) = &mut self.world {
                w.end_substep(h);
            }
            // Integrate.
            let z = &self.comp.z;
            let (vx, vy, om) = (z[0], z[1], z[2]);
            let mut dsum = 0.0;
            for j in 1..n {
                let d = h * z[2 + j];
                self.theta[j] += d;
                dsum += d;
            }
            self.theta[0] -= dsum;
            phi0 += h * om;
            let start = [x0 + h * vx, y0 + h * vy];
            shape::forward(&self.theta, l, start[0], start[1], phi0, &mut self.local);
            closure::close(&mut self.theta, &mut self.local, l, start, phi0);
            if self
                .local
                .iter()
                .any(|p| !(p[0].is_finite() && p[1].is_finite()))
            {
                return Err(BodyError::Singular);
            }
            for (p, &q) in self.pos.iter_mut().zip(&self.local[..n]) {
                *p = Point2::from(q);
            }
        }
        let c = [
            self.local[n][0] - self.local[0][0],
            self.local[n][1] - self.local[0][1],
        ];
        rep.closure_residual = c[0].abs().max(c[1].abs());
        Ok(rep)
    }
}

/// Preallocated workspace for the compliant step.
#[derive(Debug, Clone)]
pub(crate) struct Compliant {
    n: usize,
    /// Joint positions `p_0..=p_N` of the last solve, centred.
    px: Vec<f64>,
    py: Vec<f64>,
    /// Effective stiffness and internal damping of each joint.
    kk: Vec<f64>,
    bb: Vec<f64>,
    /// Servo torque of each joint.
    tau: Vec<f64>,
    /// Friction coefficient of each sample point (N s/m), `kp` per link.
    pub c: Vec<f64>,
    /// Speed of each sample point in the last measured solve (m/s).
    pub speeds: Vec<f64>,
    /// The last solve's generalised velocity (see the module docs).
    pub z: Vec<f64>,
    /// Generalised external force of the world (N + 2, in `z`'s order), or
    /// empty.
    pub force: Vec<f64>,
    kp: usize,
    frac: Vec<f64>,
    /// Sample points of the last solve, centred.
    sx: Vec<f64>,
    sy: Vec<f64>,
    articulated: articulated::Articulated,
    /// Tests only: the dense oracle solves every system too.
    #[cfg(test)]
    oracle: Option<Oracle>,
}

/// Inputs that do not change within a step.
pub(crate) struct ServoParams<'a> {
    pub goal: &'a [f64],
    pub enabled: &'a [bool],
    pub stiffness: f64,
    pub torque_limit: f64,
    pub joint_limit: f64,
    pub limit_stiffness: f64,
    pub damping: f64,
}

/// One substep's linear system in O(N) numbers, what a solver needs to form
/// and solve `[M + B + dt K, -G^T; G, 0] [z; mu] = [Q; -beta C / dt]`.
pub(crate) struct System<'a> {
    /// Joint positions `p_0..=p_N`, centred.
    pub px: &'a [f64],
    pub py: &'a [f64],
    /// The friction sample points, `kp` per link (those of link `m` move
    /// with joints `0..=m`), centred, and their coefficients (N s/m).
    pub sx: &'a [f64],
    pub sy: &'a [f64],
    pub c: &'a [f64],
    pub kp: usize,
    /// Servo torque, effective stiffness and internal damping of each joint.
    pub tau: &'a [f64],
    pub kk: &'a [f64],
    pub bb: &'a [f64],
    /// Generalised external force (the slope's weight), N + 2 entries
    /// in the order of `z`, or empty for none.
    pub force: &'a [f64],
    /// The substep, s.
    pub dt: f64,
    /// Fraction of the closure error removed in one substep.
    pub beta: f64,
}

impl Compliant {
    /// Workspace for `n` cells with friction sampled at the points
    /// `p_m + frac[q] (p_{m+1} - p_m)` of every link `m`.
    pub fn new(n: usize, frac: &[f64]) -> Self {
        let kp = frac.len();
        Compliant {
            n,
            px: vec![0.0; n + 1],
            py: vec![0.0; n + 1],
            kk: vec![0.0; n],
            bb: vec![0.0; n],
            tau: vec![0.0; n],
            c: vec![0.0; n * kp],
            speeds: vec![0.0; n * kp],
            z: vec![0.0; n + 2],
            force: Vec::new(),
            kp,
            frac: frac.to_vec(),
            sx: vec![0.0; n * kp],
            sy: vec![0.0; n * kp],
            articulated: articulated::Articulated::new(n),
            #[cfg(test)]
            oracle: None,
        }
    }
    /// Servo torques (clamped spring, limp = 0, joint-limit spring) and the
    /// effective stiffness of each joint for the implicit part.
    pub(crate) fn torques(&mut self, theta: &[f64], sp: &ServoParams) {
        for i in 0..self.n {
            let mut t = 0.0;
            let mut k = 0.0;
            if sp.enabled[i] {
                let e = sp.goal[i] - theta[i];
                t = sp.stiffness * e;
                k = sp.stiffness;
                if t.abs() > sp.torque_limit {
                    t = sp.torque_limit.copysign(t);
                    k = 0.0;
                }
            }
            let th = theta[i];
            if th > sp.joint_limit {
                t -= sp.limit_stiffness * (th - sp.joint_limit);
                k += sp.limit_stiffness;
            } else if th < -sp.joint_limit {
                t += sp.limit_stiffness * (-sp.joint_limit - th);
                k += sp.limit_stiffness;
            }
            self.tau[i] = t;
            self.kk[i] = k;
            self.bb[i] = if sp.enabled[i] { sp.damping } else { 0.0 };
        }
    }

    /// One linearly implicit substep. `pts` are the world joint positions of
    /// the chain (length N + 1, `pts[N]` the chain end, from forward
    /// kinematics); `self.c` holds the friction coefficient of each sample
    /// point (N s/m). On success `self.z` holds the solution.
    pub(crate) fn solve(&mut self, pts: &[[f64; 2]], dt: f64, beta: f64) -> Result<(), BodyError> {
        let n = self.n;
        // Centre coordinates for conditioning.
        let (mut cx, mut cy) = (0.0, 0.0);
        for p in &pts[..n] {
            cx += p[0];
            cy += p[1];
        }
        cx /= n as f64;
        cy /= n as f64;
        for i in 0..=n {
            self.px[i] = pts[i][0] - cx;
            self.py[i] = pts[i][1] - cy;
        }
        // The sample points of each link.
        let kp = self.kp;
        for m in 0..n {
            let (dx, dy) = (self.px[m + 1] - self.px[m], self.py[m + 1] - self.py[m]);
            for q in 0..kp {
                let i = m * kp + q;
                let f = self.frac[q];
                self.sx[i] = self.px[m] + f * dx;
                self.sy[i] = self.py[m] + f * dy;
            }
        }
        let system = System {
            px: &self.px,
            py: &self.py,
            sx: &self.sx,
            sy: &self.sy,
            c: &self.c,
            kp,
            tau: &self.tau,
            kk: &self.kk,
            bb: &self.bb,
            force: &self.force,
            dt,
            beta,
        };
        self.articulated.solve(&system, &mut self.z)?;
        #[cfg(test)]
        if let Some(oracle) = &mut self.oracle {
            let mut z = vec![0.0; self.z.len()];
            oracle.dense.solve(&system, &mut z)?;
            // Rates below 1e-6 m/s or rad/s are a ring at rest: there the
            // difference is measured against that floor.
            let scale = z.iter().fold(1e-6f64, |m, x| m.max(x.abs()));
            for (a, b) in z.iter().zip(&self.z) {
                oracle.difference = oracle.difference.max((a - b).abs() / scale);
            }
            let r = oracle
                .dense
                .relative_residual(&self.z, self.articulated.closure_force);
            oracle.residual = oracle.residual.max(r);
        }
        Ok(())
    }

    /// The last solved system's response to one more generalised force
    /// (in place), the closure rows homogeneous.
    pub(crate) fn solve_more(&mut self, r: &mut [f64]) -> Result<(), BodyError> {
        self.articulated.solve_more(r)
    }

    /// Measures the speeds |v| of the friction sample points in the last
    /// [`Compliant::solve`] into `speeds`.
    pub(crate) fn measure_speeds(&mut self) {
        let z = &self.z;
        let (mut sw, mut swx, mut swy) = (0.0, 0.0, 0.0);
        for m in 0..self.n {
            sw += z[2 + m];
            swx += z[2 + m] * self.px[m];
            swy += z[2 + m] * self.py[m];
            for q in 0..self.kp {
                let i = m * self.kp + q;
                // v = V + R90 (sw * x - sum_{j<=m} z_j p_j)
                let ax = sw * self.sx[i] - swx;
                let ay = sw * self.sy[i] - swy;
                let vx = z[0] - ay;
                let vy = z[1] + ax;
                self.speeds[i] = (vx * vx + vy * vy).sqrt();
            }
        }
    }
}

#[cfg(test)]
impl Compliant {
    /// `|sum_p c_p v_p|` of the last measured solve's sample points, and
    /// `sum_p c_p |v_p|`: the net friction force and the scale it is zero
    /// against (without a world, the `V` rows say it is zero).
    pub(crate) fn net_friction_force(&mut self) -> (f64, f64) {
        self.measure_speeds();
        let z = &self.z;
        // Velocities along the chain, joint to joint (no sums about a far
        // origin): v_{m+1} = v_m + w_m R90 (p_{m+1} - p_m).
        let (mut vx, mut vy, mut w) = (z[0], z[1], 0.0);
        let (mut fx, mut fy, mut scale) = (0.0, 0.0, 0.0);
        for m in 0..self.n {
            w += z[2 + m];
            for i in m * self.kp..(m + 1) * self.kp {
                let (rx, ry) = (self.sx[i] - self.px[m], self.sy[i] - self.py[m]);
                fx += self.c[i] * (vx - w * ry);
                fy += self.c[i] * (vy + w * rx);
                scale += self.c[i] * self.speeds[i];
            }
            vx -= w * (self.py[m + 1] - self.py[m]);
            vy += w * (self.px[m + 1] - self.px[m]);
        }
        (fx.hypot(fy), scale)
    }
}

/// The dense solve beside the O(N) one, and the largest differences seen.
#[cfg(test)]
#[derive(Debug, Clone)]
struct Oracle {
    dense: dense::Dense,
    /// Largest `max |z_dense - z_linear| / max(|z_dense|, 1e-6)` of any solve.
    difference: f64,
    /// Largest relative residual of the O(N) solve in the dense matrix.
    residual: f64,
}

#[cfg(test)]
impl Body {
    /// From now on every compliant system is also solved by the dense
    /// oracle.
    pub(crate) fn check_against_dense_oracle(&mut self) {
        self.comp.oracle = Some(Oracle {
            dense: dense::Dense::new(self.n),
            difference: 0.0,
            residual: 0.0,
        });
    }

    /// The largest relative difference between the linear and the dense
    /// solution of any system so far, and the largest relative residual of
    /// the linear solution in the dense oracle's matrix.
    pub(crate) fn oracle_differences(&self) -> (f64, f64) {
        self.comp
            .oracle
            .as_ref()
            .map_or((0.0, 0.0), |o| (o.difference, o.residual))
    }
}

#[cfg(test)]
mod tests;
