//! The compliant model's linear solve in O(N) time and memory.
//!
//! In the theta block (the rows of `omega` and the joint rates) the matrix
//! `M + B + dt K + rho G^T G` is a diagonal plus a semiseparable part of
//! rank 6: for `l <= j`,
//! `M_jl = s2_j - x_j . s1_j - x_l . s1_j + s0_j x_j . x_l` (the suffix
//! sums of `m = max(j, l) = j`), the spring term `k_0` is the same for every
//! `j, l >= 1`, and `rho G^T G` is rank 2. So the block has the structured
//! Cholesky factor of [`semiseparable`](super::semiseparable), and the two
//! translation rows `V` and the two closure multipliers are a border of four
//! unknowns eliminated by 2x2 Schur complements. It solves the same system
//! as `dense.rs` (the test oracle), summed in another order.

use super::semiseparable::SemiseparableCholesky;
use super::System;
use crate::body::BodyError;

/// Rank of the semiseparable part: the three friction moments, the spring
/// of joint 0 and the two closure rows of the augmented Lagrangian.
const RANK: usize = 6;

/// Preallocated workspace of [`Linear::solve`].
#[derive(Debug, Clone)]
pub(super) struct Linear {
    factor: SemiseparableCholesky<RANK>,
    u: Vec<[f64; RANK]>,
    w: Vec<[f64; RANK]>,
    d: Vec<f64>,
    /// The two columns of the `V` border, then their solves.
    bx: Vec<f64>,
    by: Vec<f64>,
    fbx: Vec<f64>,
    fby: Vec<f64>,
    /// The solve of the servo forces alone (no closure multipliers).
    pub(super) y: Vec<f64>,
    gx: Vec<f64>,
    gy: Vec<f64>,
    yx: Vec<f64>,
    yy: Vec<f64>,
    /// The factors of the last solve.
    last: Option<Solved>,
}

/// The `V` border after the theta block's elimination: its 2x2 Schur
/// complement `[m00 m01; m01 m11]`.
#[derive(Debug, Clone, Copy)]
struct Border {
    m00: f64,
    m01: f64,
    m11: f64,
    det: f64,
}

impl Linear {
    /// Workspace for `n` cells.
    pub(super) fn new(n: usize) -> Linear {
        let nz = n + 2;
        Linear {
            factor: SemiseparableCholesky::default(),
            u: vec![[0.0; RANK]; n],
            w: vec![[0.0; RANK]; n],
            d: vec![0.0; n],
            bx: vec![0.0; n],
            by: vec![0.0; n],
            fbx: vec![0.0; n],
            fby: vec![0.0; n],
            y: vec![0.0; nz],
            gx: vec![0.0; nz],
            gy: vec![0.0; nz],
            yx: vec![0.0; nz],
            yy: vec![0.0; nz],
            last: None,
        }
    }

    /// Solves `sys` into `z` (length N + 2).
    pub(super) fn solve(&mut self, sys: &System, z: &mut [f64]) -> Result<(), BodyError> {
        let n = self.d.len();
        let nz = n + 2;
        let (ex, ey) = (sys.px[n], sys.py[n]);
        self.gx[..2].fill(0.0);
        self.gy[..2].fill(0.0);
        for j in 0..n {
            self.gx[2 + j] = -(ey - sys.py[j]);
            self.gy[2 + j] = ex - sys.px[j];
        }
        let bx = -sys.beta * (sys.px[n] - sys.px[0]) / sys.dt;
        let by = -sys.beta * (sys.py[n] - sys.py[0]) / sys.dt;
        // The augmented Lagrangian's weight, as in dense.rs.
        let rho = sys.s0[0] / n as f64;
        let k0 = sys.dt * sys.kk[0] + sys.bb[0];
        for j in 0..n {
            let (xj, yj) = (sys.px[j], sys.py[j]);
            let (s0, s1x, s1y) = (sys.s0[j], sys.s1x[j], sys.s1y[j]);
            // Joint 0's spring acts on every joint rate but omega's.
            let e = if j == 0 { 0.0 } else { 1.0 };
            let (gxj, gyj) = (self.gx[2 + j], self.gy[2 + j]);
            self.u[j] = [
                sys.s2[j] - xj * s1x - yj * s1y,
                s0 * xj - s1x,
                s0 * yj - s1y,
                k0 * e,
                rho * gxj,
                rho * gyj,
            ];
            self.w[j] = [1.0, xj, yj, e, gxj, gyj];
            self.d[j] = e * (sys.dt * sys.kk[j] + sys.bb[j]);
            // The V columns: M_{j,Vx} = s0 y_j - s1y, M_{j,Vy} = s1x - s0 x_j.
            self.bx[j] = self.u[j][2];
            self.by[j] = -self.u[j][1];
        }
        self.factor
            .factor(&self.d, &self.u, &self.w)
            .ok_or(BodyError::Singular)?;
        self.fbx.copy_from_slice(&self.bx);
        self.fby.copy_from_slice(&self.by);
        // Right-hand side: the servo forces plus rho G^T b.
        self.y[..3].fill(0.0);
        for j in 1..n {
            self.y[2 + j] = sys.tau[j] - sys.tau[0];
        }
        for (y, f) in self.y.iter_mut().zip(sys.force) {
            *y += f;
        }
        for r in 2..nz {
            self.y[r] += rho * (self.gx[r] * bx + self.gy[r] * by);
        }
        self.last = None;
        self.yx.copy_from_slice(&self.gx);
        self.yy.copy_from_slice(&self.gy);
        // The theta blocks of all five right-hand sides in one pass.
        self.factor.solve_many([
            &mut self.fbx[..],
            &mut self.fby[..],
            &mut self.y[2..],
            &mut self.yx[2..],
            &mut self.yy[2..],
        ]);
        let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
        let (m00, m01, m11) = (
            sys.s0[0] - dot(&self.bx, &self.fbx),
            -dot(&self.bx, &self.fby),
            sys.s0[0] - dot(&self.by, &self.fby),
        );
        let border = Border {
            m00,
            m01,
            m11,
            det: m00 * m11 - m01 * m01,
        };
        if !(border.det > 0.0) || !border.det.is_finite() {
            return Err(BodyError::Singular);
        }
        self.block_solve(&border, Rhs::Y);
        self.block_solve(&border, Rhs::Yx);
        self.block_solve(&border, Rhs::Yy);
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
        self.last = Some(Solved {
            border,
            schur: [s00, s01, s10, s11],
            det,
        });
        for i in 0..nz {
            z[i] = self.y[i] + self.yx[i] * mu0 + self.yy[i] * mu1;
        }
        Ok(())
    }

    /// The response of the last solved system to one more generalised
    /// force `r` (N + 2, in place): the same matrix, the closure rows
    /// homogeneous (`G z = 0`). The contact solver's columns.
    pub(super) fn solve_more(&mut self, r: &mut [f64]) -> Result<(), BodyError> {
        let s = self.last.ok_or(BodyError::Singular)?;
        let (head, theta) = r.split_at_mut(2);
        self.factor.solve_many([theta]);
        let (mut rx, mut ry) = (head[0], head[1]);
        for j in 0..theta.len() {
            rx -= self.bx[j] * theta[j];
            ry -= self.by[j] * theta[j];
        }
        let b = s.border;
        let vx = (b.m11 * rx - b.m01 * ry) / b.det;
        let vy = (-b.m01 * rx + b.m00 * ry) / b.det;
        head[0] = vx;
        head[1] = vy;
        for j in 0..theta.len() {
            theta[j] -= self.fbx[j] * vx + self.fby[j] * vy;
        }
        let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
        let (r0, r1) = (-dot(&self.gx, r), -dot(&self.gy, r));
        let [s00, s01, s10, s11] = s.schur;
        let mu0 = (s11 * r0 - s01 * r1) / s.det;
        let mu1 = (-s10 * r0 + s00 * r1) / s.det;
        for i in 0..r.len() {
            r[i] += self.yx[i] * mu0 + self.yy[i] * mu1;
        }
        Ok(())
    }

    /// Finishes the solve of the full matrix (border and theta block) for
    /// one right-hand side whose theta block the factor has solved, in
    /// place.
    fn block_solve(&mut self, border: &Border, which: Rhs) {
        let r = match which {
            Rhs::Y => &mut self.y,
            Rhs::Yx => &mut self.yx,
            Rhs::Yy => &mut self.yy,
        };
        let (head, theta) = r.split_at_mut(2);
        let (mut rx, mut ry) = (head[0], head[1]);
        for j in 0..theta.len() {
            rx -= self.bx[j] * theta[j];
            ry -= self.by[j] * theta[j];
        }
        let vx = (border.m11 * rx - border.m01 * ry) / border.det;
        let vy = (-border.m01 * rx + border.m00 * ry) / border.det;
        head[0] = vx;
        head[1] = vy;
        for j in 0..theta.len() {
            theta[j] -= self.fbx[j] * vx + self.fby[j] * vy;
        }
    }
}

/// What [`Linear::solve`] keeps for [`Linear::solve_more`].
#[derive(Debug, Clone, Copy)]
struct Solved {
    border: Border,
    /// `G S G^T` of the closure multipliers, row-major, and its determinant.
    schur: [f64; 4],
    det: f64,
}

/// Which of the three right-hand sides [`Linear::block_solve`] solves.
#[derive(Clone, Copy)]
enum Rhs {
    Y,
    Yx,
    Yy,
}
