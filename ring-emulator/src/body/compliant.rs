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
//! saturated or limp joints, plus the joint-limit spring). `M` is formed in
//! O(N^2) from suffix sums, the system by a dense Cholesky of size N + 2 and a
//! 2x2 Schur complement. This is equivalent to the maximal-coordinate pin-joint
//! model of docs/physics.md (friction sampled at the cells), but far smaller.
//!
//! Coulomb friction: IRLS with `c_p = f_p / max(|v_p|, v_eps)`, weights from
//! the previous iterate's cell velocities (warm-started from the previous
//! substep), re-solved `iters` times per substep. Each re-solve is a
//! majorise-minimise step of the convex per-step problem
//! `sum_p f_p |v_p| h + 1/2 z^T (B h + K h^2) z - h Q^T z`, so it cannot diverge.

/// Preallocated workspace for the compliant step.
#[derive(Debug, Clone)]
pub struct Compliant {
    n: usize,
    nz: usize,
    a: Vec<f64>,
    y: Vec<f64>,
    gx: Vec<f64>,
    gy: Vec<f64>,
    yx: Vec<f64>,
    yy: Vec<f64>,
    q: Vec<f64>,
    z: Vec<f64>,
    s0: Vec<f64>,
    s1x: Vec<f64>,
    s1y: Vec<f64>,
    s2: Vec<f64>,
    px: Vec<f64>,
    py: Vec<f64>,
    kk: Vec<f64>,
    bb: Vec<f64>,
    pub tau: Vec<f64>,
    /// Friction coefficient of each sample point (N s/m), `kp` per link.
    pub c: Vec<f64>,
    kp: usize,
    frac: Vec<f64>,
    sx: Vec<f64>,
    sy: Vec<f64>,
}

/// Inputs that do not change within a step.
pub struct ServoParams<'a> {
    pub goal: &'a [f64],
    pub enabled: &'a [bool],
    pub stiffness: f64,
    pub torque_limit: f64,
    pub joint_limit: f64,
    pub limit_stiffness: f64,
    pub damping: f64,
}

impl Compliant {
    /// Workspace for `n` cells with friction sampled at the points
    /// `p_m + frac[q] (p_{m+1} - p_m)` of every link `m`.
    pub fn new(n: usize, frac: &[f64]) -> Self {
        let nz = n + 2;
        let kp = frac.len();
        Compliant {
            n,
            nz,
            a: vec![0.0; nz * nz],
            y: vec![0.0; nz],
            gx: vec![0.0; nz],
            gy: vec![0.0; nz],
            yx: vec![0.0; nz],
            yy: vec![0.0; nz],
            q: vec![0.0; nz],
            z: vec![0.0; nz],
            s0: vec![0.0; n + 1],
            s1x: vec![0.0; n + 1],
            s1y: vec![0.0; n + 1],
            s2: vec![0.0; n + 1],
            px: vec![0.0; n + 1],
            py: vec![0.0; n + 1],
            kk: vec![0.0; n],
            bb: vec![0.0; n],
            tau: vec![0.0; n],
            c: vec![0.0; n * kp],
            kp,
            frac: frac.to_vec(),
            sx: vec![0.0; n * kp],
            sy: vec![0.0; n * kp],
        }
    }

    /// Servo torques (clamped spring, limp = 0, joint-limit spring) and the
    /// effective stiffness of each joint for the implicit part.
    pub fn torques(&mut self, theta: &[f64], sp: &ServoParams) {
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
    /// point (N s/m). On success returns `z` (see the module docs).
    pub fn solve(&mut self, pts: &[[f64; 2]], dt: f64, beta: f64) -> Result<&[f64], ()> {
        let n = self.n;
        let nz = self.nz;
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
        // Suffix sums over the sample points of links m' >= m (a point on
        // link m moves with joints 0..=m).
        self.s0[n] = 0.0;
        self.s1x[n] = 0.0;
        self.s1y[n] = 0.0;
        self.s2[n] = 0.0;
        let kp = self.kp;
        for m in (0..n).rev() {
            let (mut a0, mut a1x, mut a1y, mut a2) = (0.0, 0.0, 0.0, 0.0);
            let (dx, dy) = (self.px[m + 1] - self.px[m], self.py[m + 1] - self.py[m]);
            for q in 0..kp {
                let i = m * kp + q;
                let f = self.frac[q];
                let (x, y) = (self.px[m] + f * dx, self.py[m] + f * dy);
                self.sx[i] = x;
                self.sy[i] = y;
                let c = self.c[i];
                a0 += c;
                a1x += c * x;
                a1y += c * y;
                a2 += c * (x * x + y * y);
            }
            self.s0[m] = self.s0[m + 1] + a0;
            self.s1x[m] = self.s1x[m + 1] + a1x;
            self.s1y[m] = self.s1y[m + 1] + a1y;
            self.s2[m] = self.s2[m + 1] + a2;
        }
        let a = &mut self.a;
        // Lower triangle of M + dt K (row-major, a[r*nz + col], col <= r).
        a[0] = self.s0[0];
        a[nz] = 0.0;
        a[nz + 1] = self.s0[0];
        for j in 0..n {
            let r = 2 + j;
            let (xj, yj) = (self.px[j], self.py[j]);
            let s0 = self.s0[j];
            a[r * nz] = -(self.s1y[j] - s0 * yj);
            a[r * nz + 1] = self.s1x[j] - s0 * xj;
            // columns l <= j: m = max(j, l) = j
            let s2 = self.s2[j];
            let (s1x, s1y) = (self.s1x[j], self.s1y[j]);
            for l in 0..=j {
                let (xl, yl) = (self.px[l], self.py[l]);
                a[r * nz + 2 + l] =
                    s2 - ((xj + xl) * s1x + (yj + yl) * s1y) + s0 * (xj * xl + yj * yl);
            }
        }
        // dt K + B on the theta block (j, l >= 1): (dt k_j + b_j) delta_jl + dt k_0 + b_0.
        let k0 = dt * self.kk[0] + self.bb[0];
        for j in 1..n {
            let r = 2 + j;
            for l in 1..=j {
                a[r * nz + 2 + l] += k0;
            }
            a[r * nz + 2 + j] += dt * self.kk[j] + self.bb[j];
        }
        // Right-hand side and constraint rows.
        self.q[0] = 0.0;
        self.q[1] = 0.0;
        self.q[2] = 0.0;
        for j in 1..n {
            self.q[2 + j] = self.tau[j] - self.tau[0];
        }
        let (ex, ey) = (self.px[n], self.py[n]);
        self.gx[0] = 0.0;
        self.gx[1] = 0.0;
        self.gy[0] = 0.0;
        self.gy[1] = 0.0;
        for j in 0..n {
            self.gx[2 + j] = -(ey - self.py[j]);
            self.gy[2 + j] = ex - self.px[j];
        }
        let cxr = self.px[n] - self.px[0];
        let cyr = self.py[n] - self.py[0];
        let bx = -beta * cxr / dt;
        let by = -beta * cyr / dt;

        // Augmented Lagrangian: add rho G^T (G z - b) to the first block row.
        // Same solution, but makes the matrix positive definite: the rate of
        // the last joint only moves the chain end p_N (not a cell), so M alone
        // is singular there when that joint is limp or saturated.
        let rho = self.s0[0] / n as f64;
        for r in 0..nz {
            let (gxr, gyr) = (self.gx[r], self.gy[r]);
            for col in 0..=r {
                a[r * nz + col] += rho * (gxr * self.gx[col] + gyr * self.gy[col]);
            }
            self.q[r] += rho * (gxr * bx + gyr * by);
        }
        cholesky(a, nz)?;
        self.y.copy_from_slice(&self.q);
        chol_solve(a, nz, &mut self.y);
        self.yx.copy_from_slice(&self.gx);
        chol_solve(a, nz, &mut self.yx);
        self.yy.copy_from_slice(&self.gy);
        chol_solve(a, nz, &mut self.yy);
        let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
        let s00 = dot(&self.gx, &self.yx);
        let s01 = dot(&self.gx, &self.yy);
        let s10 = dot(&self.gy, &self.yx);
        let s11 = dot(&self.gy, &self.yy);
        let r0 = bx - dot(&self.gx, &self.y);
        let r1 = by - dot(&self.gy, &self.y);
        let det = s00 * s11 - s01 * s10;
        if !(det.abs() > 0.0) || !det.is_finite() {
            return Err(());
        }
        let mu0 = (s11 * r0 - s01 * r1) / det;
        let mu1 = (-s10 * r0 + s00 * r1) / det;
        for i in 0..nz {
            self.z[i] = self.y[i] + self.yx[i] * mu0 + self.yy[i] * mu1;
        }
        Ok(&self.z)
    }

    /// Component `i` of the last solved `z`.
    pub fn z_at(&self, i: usize) -> f64 {
        self.z[i]
    }

    /// Speeds |v| of the friction sample points for a solved `z` (uses the
    /// coordinates of the last [`Compliant::solve`]); writes into `out`.
    pub fn sample_speeds(&self, out: &mut [f64]) {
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
                out[i] = (vx * vx + vy * vy).sqrt();
            }
        }
    }
}

/// In-place Cholesky of the lower triangle of a row-major `n x n` matrix.
fn cholesky(a: &mut [f64], n: usize) -> Result<(), ()> {
    for j in 0..n {
        let rj = j * n;
        let mut d = a[rj + j];
        for k in 0..j {
            d -= a[rj + k] * a[rj + k];
        }
        if !(d > 0.0) {
            return Err(());
        }
        let d = d.sqrt();
        a[rj + j] = d;
        let inv = 1.0 / d;
        for i in (j + 1)..n {
            let ri = i * n;
            let mut s = a[ri + j];
            for k in 0..j {
                s -= a[ri + k] * a[rj + k];
            }
            a[ri + j] = s * inv;
        }
    }
    Ok(())
}

/// Solve `L L^T x = b` in place.
fn chol_solve(a: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let ri = i * n;
        let mut s = b[i];
        for k in 0..i {
            s -= a[ri + k] * b[k];
        }
        b[i] = s / a[ri + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in (i + 1)..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
}
