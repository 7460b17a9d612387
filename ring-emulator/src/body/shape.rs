//! Shape of a closed chain of equal links from its exterior joint angles.
//!
//! Indexing (used throughout `body` and `metrics`):
//! - cells/joints `0..N` in counter-clockwise (CCW) traversal order;
//! - link `i` goes from joint `i` to joint `i + 1 (mod N)`, so joint `i` sits
//!   between link `i - 1` and link `i`;
//! - `theta[i]` is the exterior (turning) angle at joint `i`: the heading of
//!   link `i` minus the heading of link `i - 1`, positive = CCW;
//! - headings relative to link 0: `psi[0] = 0`, `psi[m] = theta[1] + .. + theta[m]`;
//!   `theta[0]` (the turn from link `N - 1` back to link 0) only enters the
//!   winding condition.
//!
//! Closure `g(theta) = [sum theta - 2 pi, sum_m l cos psi_m, sum_m l sin psi_m] = 0`.
//! With the chain end `p_N = sum_m l e(psi_m)` (from `p_0 = 0`), the Jacobian of
//! the position part is `d p_N / d theta_j = R90 (p_N - p_j)` for `j >= 1` and 0
//! for `j = 0`: turning joint `j` swings every later joint about `p_j`.

use core::f64::consts::TAU;

/// How far above eps times the joints' summed distances the projection
/// stops (see [`Projector::project`]): `1 + 2 pi` is the bound's factor,
/// and the measured rounding exceeded it at 100,000 links.
const ROUNDING_MARGIN: f64 = 16.0;

/// Forward kinematics: fills `pts[0..=N]` (length N + 1) with the joint
/// positions of the open chain starting at `(x0, y0)` with link-0 heading
/// `phi0`. `pts[N]` is the chain end; it equals `pts[0]` when the shape closes.
pub(crate) fn forward(theta: &[f64], l: f64, x0: f64, y0: f64, phi0: f64, pts: &mut [[f64; 2]]) {
    let n = theta.len();
    let mut phi = phi0;
    let (mut x, mut y) = (x0, y0);
    pts[0] = [x, y];
    for m in 0..n {
        if m > 0 {
            phi += theta[m];
        }
        let (s, c) = phi.sin_cos();
        x += l * c;
        y += l * s;
        pts[m + 1] = [x, y];
    }
}

/// Closure residual `[sum theta - 2 pi, end_x - x0, end_y - y0]` of a chain
/// computed by [`forward`].
pub(crate) fn residual(theta: &[f64], pts: &[[f64; 2]]) -> [f64; 3] {
    let n = theta.len();
    let sum: f64 = theta.iter().sum();
    [sum - TAU, pts[n][0] - pts[0][0], pts[n][1] - pts[0][1]]
}

/// Symmetric 3x3 solve (Cramer's rule on the adjugate). Returns `None` if singular.
pub(crate) fn solve3(a: &[[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1];
    let c01 = a[1][2] * a[2][0] - a[1][0] * a[2][2];
    let c02 = a[1][0] * a[2][1] - a[1][1] * a[2][0];
    let det = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02;
    let scale = a[0][0].abs() * a[1][1].abs() * a[2][2].abs();
    if !(det.abs() > 1e-300) || det.abs() < 1e-14 * scale {
        return None;
    }
    let inv = [
        [
            c00,
            a[0][2] * a[2][1] - a[0][1] * a[2][2],
            a[0][1] * a[1][2] - a[0][2] * a[1][1],
        ],
        [
            c01,
            a[0][0] * a[2][2] - a[0][2] * a[2][0],
            a[0][2] * a[1][0] - a[0][0] * a[1][2],
        ],
        [
            c02,
            a[0][1] * a[2][0] - a[0][0] * a[2][1],
            a[0][0] * a[1][1] - a[0][1] * a[1][0],
        ],
    ];
    let mut x = [0.0; 3];
    for (i, xi) in x.iter_mut().enumerate() {
        *xi = (inv[i][0] * b[0] + inv[i][1] * b[1] + inv[i][2] * b[2]) / det;
    }
    Some(x)
}

/// Scratch buffers for [`Projector::project`] (preallocated; no heap use per call).
#[derive(Debug, Clone)]
pub(crate) struct Projector {
    pts: Vec<[f64; 2]>,
    /// Rows 1 and 2 of the closure Jacobian (row 0 is all ones).
    jx: Vec<f64>,
    jy: Vec<f64>,
}

impl Projector {
    pub fn new(n: usize) -> Self {
        Projector {
            pts: vec![[0.0; 2]; n + 1],
            jx: vec![0.0; n],
            jy: vec![0.0; n],
        }
    }

    /// Joint positions `p_0..=p_N` (unit links, `p_0 = 0`, link 0 along +x)
    /// of the `theta` left by the last [`Projector::project`].
    pub fn points(&self) -> &[[f64; 2]] {
        &self.pts
    }

    /// Nearest closed shape: minimise `1/2 sum w_i (theta_i - goal_i)^2`
    /// subject to `g(theta) = 0`, by the Gauss-Newton / SQP iteration of
    /// docs/physics.md, starting from (warm) `theta`, which is overwritten:
    ///
    /// `lambda = (J W^-1 J^T)^-1 (g - J r)`, `theta <- theta - r - W^-1 J^T lambda`.
    ///
    /// `inv_w[i] = 1 / w_i` (all ones for equal servos). The fixed point is an
    /// exact KKT point. Stops when the step and the residual are below `tol`
    /// (radians / link lengths), or below the rounding of the chain's end
    /// point if that is larger (from about 40 links: a long chain cannot
    /// reach an absolute 1e-13).
    /// Returns `(iterations, |g|_inf)`.
    pub fn project(
        &mut self,
        theta: &mut [f64],
        goal: &[f64],
        inv_w: &[f64],
        l: f64,
        tol: f64,
        max_iter: usize,
    ) -> (usize, f64) {
        let n = theta.len();
        let mut iters = 0;
        let mut res;
        let mut tol_here;
        loop {
            forward(theta, 1.0, 0.0, 0.0, 0.0, &mut self.pts);
            res = residual(theta, &self.pts);
            // Jacobian rows in unit-link coordinates (the constraint is scaled by 1/l).
            let end = self.pts[n];
            self.jx[0] = 0.0;
            self.jy[0] = 0.0;
            let mut spread = 0.0;
            for j in 1..n {
                let p = self.pts[j];
                spread += p[0].hypot(p[1]);
                // R90 (end - p) = (-(end_y - p_y), end_x - p_x)
                self.jx[j] = -(end[1] - p[1]);
                self.jy[j] = end[0] - p[0];
            }
            // A = J W^-1 J^T, b = g - J r
            let mut a = [[0.0; 3]; 3];
            let mut jr = [0.0; 3];
            for i in 0..n {
                let r = theta[i] - goal[i];
                let w = inv_w[i];
                let (jx, jy) = (self.jx[i], self.jy[i]);
                a[0][0] += w;
                a[0][1] += w * jx;
                a[0][2] += w * jy;
                a[1][1] += w * jx * jx;
                a[1][2] += w * jx * jy;
                a[2][2] += w * jy * jy;
                jr[0] += r;
                jr[1] += jx * r;
                jr[2] += jy * r;
            }
            a[1][0] = a[0][1];
            a[2][0] = a[0][2];
            a[2][1] = a[1][2];
            // The rounding of the end point, a sum of N unit links whose
            // headings are running sums: each heading (up to 2 pi) rounds
            // by eps times itself and moves the end by its lever arm, so
            // up to (1 + 2 pi) eps times the joints' summed distances from
            // joint 0 (measured: 0.6x that sum at 1,000 links, 1.4x at
            // 8,000, up to 9x at 100,000).
            tol_here = tol.max(ROUNDING_MARGIN * f64::EPSILON * spread);
            let b = [res[0] - jr[0], res[1] - jr[1], res[2] - jr[2]];
            let lam = match solve3(&a, b) {
                Some(x) => x,
                None => break,
            };
            let mut step: f64 = 0.0;
            for i in 0..n {
                let new = goal[i] - inv_w[i] * (lam[0] + self.jx[i] * lam[1] + self.jy[i] * lam[2]);
                step = step.max((new - theta[i]).abs());
                theta[i] = new;
            }
            iters += 1;
            let gmax = res.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if (step < tol_here && gmax < tol_here) || iters >= max_iter {
                break;
            }
        }
        forward(theta, 1.0, 0.0, 0.0, 0.0, &mut self.pts);
        res = residual(theta, &self.pts);
        let gmax = res[0].abs().max(res[1].abs() * l).max(res[2].abs() * l);
        (iters, gmax)
    }
}
