//! The compliant model's linear solve by a dense Cholesky factorisation:
//! O(N^2) to form, O(N^3) to factor. Kept as the oracle of any faster solve
//! of the same [`System`].

use super::System;
use crate::body::BodyError;

/// Preallocated workspace of [`Dense::solve`].
#[derive(Debug, Clone)]
pub(super) struct Dense {
    /// Size of `z`, N + 2.
    nz: usize,
    /// The matrix, then its Cholesky factor (lower triangle, row-major).
    a: Vec<f64>,
    y: Vec<f64>,
    gx: Vec<f64>,
    gy: Vec<f64>,
    yx: Vec<f64>,
    yy: Vec<f64>,
    q: Vec<f64>,
    /// Suffix sums over the sample points of links `m' >= m` (a point on
    /// link `m` moves with joints `0..=m`): `sum c`, `sum c x`, `sum c y`,
    /// `sum c |x|^2`.
    s0: Vec<f64>,
    s1x: Vec<f64>,
    s1y: Vec<f64>,
    s2: Vec<f64>,
    /// The last assembled matrix (lower triangle) and right-hand side,
    /// before factoring: what a solution's residual is measured against.
    pub(super) matrix: Vec<f64>,
    pub(super) rhs: Vec<f64>,
}

impl Dense {
    /// Workspace for `n` cells.
    pub(super) fn new(n: usize) -> Dense {
        let nz = n + 2;
        Dense {
            nz,
            a: vec![0.0; nz * nz],
            y: vec![0.0; nz],
            gx: vec![0.0; nz],
            gy: vec![0.0; nz],
            yx: vec![0.0; nz],
            yy: vec![0.0; nz],
            q: vec![0.0; nz],
            s0: vec![0.0; n + 1],
            s1x: vec![0.0; n + 1],
            s1y: vec![0.0; n + 1],
            s2: vec![0.0; n + 1],
            matrix: vec![0.0; nz * nz],
            rhs: vec![0.0; nz],
        }
    }

    /// The residual of `x` and the closure multipliers `mu` in the first
    /// block row of the last assembled system, `A x - G^T mu = rhs`,
    /// relative to the largest of its terms.
    pub(super) fn relative_residual(&self, x: &[f64], mu: [f64; 2]) -> f64 {
        let nz = self.nz;
        let entry = |r: usize, c: usize| self.matrix[r.max(c) * nz + r.min(c)];
        let (mut worst, mut scale) = (0.0f64, 0.0f64);
        for r in 0..nz {
            let g = [-self.gx[r] * mu[0], -self.gy[r] * mu[1]];
            let mut s = g[0] + g[1] - self.rhs[r];
            scale = scale.max(g[0].abs()).max(g[1].abs());
            for (c, xc) in x.iter().enumerate() {
                let t = entry(r, c) * xc;
                s += t;
                scale = scale.max(t.abs());
            }
            worst = worst.max(s.abs());
        }
        worst / scale
    }

    /// The suffix sums of the friction moments of `sys`.
    fn suffix_sums(&mut self, sys: &System) {
        let n = self.nz - 2;
        self.s0[n] = 0.0;
        self.s1x[n] = 0.0;
        self.s1y[n] = 0.0;
        self.s2[n] = 0.0;
        for m in (0..n).rev() {
            let (mut a0, mut a1x, mut a1y, mut a2) = (0.0, 0.0, 0.0, 0.0);
            for i in m * sys.kp..(m + 1) * sys.kp {
                let (x, y, c) = (sys.sx[i], sys.sy[i], sys.c[i]);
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
    }

    /// Solves `sys` into `z` (length N + 2).
    pub(super) fn solve(&mut self, sys: &System, z: &mut [f64]) -> Result<(), BodyError> {
        let nz = self.nz;
        let n = nz - 2;
        self.suffix_sums(sys);
        let a = &mut self.a;
        // Lower triangle of M + dt K (row-major, a[r*nz + col], col <= r).
        a[0] = self.s0[0];
        a[nz] = 0.0;
        a[nz + 1] = self.s0[0];
        for j in 0..n {
            let r = 2 + j;
            let (xj, yj) = (sys.px[j], sys.py[j]);
            let s0 = self.s0[j];
            a[r * nz] = -(self.s1y[j] - s0 * yj);
            a[r * nz + 1] = self.s1x[j] - s0 * xj;
            // columns l <= j: m = max(j, l) = j
            let s2 = self.s2[j];
            let (s1x, s1y) = (self.s1x[j], self.s1y[j]);
            for l in 0..=j {
                let (xl, yl) = (sys.px[l], sys.py[l]);
                a[r * nz + 2 + l] =
                    s2 - ((xj + xl) * s1x + (yj + yl) * s1y) + s0 * (xj * xl + yj * yl);
            }
        }
        // dt K + B on the theta block (j, l >= 1): (dt k_j + b_j) delta_jl + dt k_0 + b_0.
        let k0 = sys.dt * sys.kk[0] + sys.bb[0];
        for j in 1..n {
            let r = 2 + j;
            for l in 1..=j {
                a[r * nz + 2 + l] += k0;
            }
            a[r * nz + 2 + j] += sys.dt * sys.kk[j] + sys.bb[j];
        }
        // Right-hand side and constraint rows.
        self.q[0] = 0.0;
        self.q[1] = 0.0;
        self.q[2] = 0.0;
        for j in 1..n {
            self.q[2 + j] = sys.tau[j] - sys.tau[0];
        }
        for (q, f) in self.q.iter_mut().zip(sys.force) {
            *q += f;
        }
        let (ex, ey) = (sys.px[n], sys.py[n]);
        self.gx[0] = 0.0;
        self.gx[1] = 0.0;
        self.gy[0] = 0.0;
        self.gy[1] = 0.0;
        for j in 0..n {
            self.gx[2 + j] = -(ey - sys.py[j]);
            self.gy[2 + j] = ex - sys.px[j];
        }
        let cxr = sys.px[n] - sys.px[0];
        let cyr = sys.py[n] - sys.py[0];
        let bx = -sys.beta * cxr / sys.dt;
        let by = -sys.beta * cyr / sys.dt;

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
        self.matrix.copy_from_slice(a);
        self.rhs.copy_from_slice(&self.q);
        cholesky(a, nz).ok_or(BodyError::Singular)?;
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
            return Err(BodyError::Singular);
        }
        let mu0 = (s11 * r0 - s01 * r1) / det;
        let mu1 = (-s10 * r0 + s00 * r1) / det;
        for i in 0..nz {
            z[i] = self.y[i] + self.yx[i] * mu0 + self.yy[i] * mu1;
        }
        Ok(())
    }
}

/// In-place Cholesky of the lower triangle of a row-major `n x n` matrix.
fn cholesky(a: &mut [f64], n: usize) -> Option<()> {
    for j in 0..n {
        let rj = j * n;
        let mut d = a[rj + j];
        for k in 0..j {
            d -= a[rj + k] * a[rj + k];
        }
        if !(d > 0.0) {
            return None;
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
    Some(())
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
