//! The compliant model's linear solve in O(N) time and memory: an
//! articulated-body recursion along the chain, with the loop's closing
//! joint as four unknowns.
//!
//! Link 0 is the base, free in the plane; joint `k` (1..N-1) at `p_k` turns
//! link `k` against link `k-1`; joint 0, at the chain end `p_N = p_0`,
//! closes the loop. A link's twist `t = (omega, v)` is taken at its first
//! joint, a wrench `(moment, force)` likewise, and every quantity a pass
//! carries stands at a joint: nothing is expanded about a far origin. (The
//! semiseparable solve this replaced did, and lost its translation border
//! to cancellation at 100,000 cells.)
//!
//! - Backward, tip to base: `A_k`, the friction metric (3x3) of the links
//!   beyond joint `k` as seen at `p_k`, with the joints beyond it
//!   eliminated: Featherstone's articulated-body inertia, with friction in
//!   place of mass and velocities in place of accelerations (the model is
//!   quasi-static).
//! - The unknowns it keeps, `xi`: the closing joint's wrench on link N-1
//!   (moment and force) and the rate of joint N-1. That joint is kept
//!   because its link may have no friction about it (friction at the cells
//!   only), and a limp one would then divide by zero.
//! - Forward, base to tip: the twists and joint rates, affine in `xi`.
//! - Four conditions fix `xi`: the closure's two velocity rows, the closing
//!   joint's spring and damping (`dt k_0 + b_0`), and joint N-1's moment.
//!
//! A generalised force (N + 2, in `z`'s order) is a wrench on the base at
//! `p_0` (its `V` and `omega` rows) and a torque at each joint. It solves
//! the system of `dense.rs` (the test oracle) without its augmented
//! Lagrangian term, which leaves the solution as it is.

use nalgebra::{Cholesky, Matrix3, Matrix3x4, Matrix4, Vector3, Vector4, LU, U3, U4};

use super::System;
use crate::body::BodyError;

/// A twist `(omega, v_x, v_y)` or a wrench `(moment, f_x, f_y)`.
type Screw = Vector3<f64>;

// The twist transform to a point `r` further on is
// `T = [1 0 0; -r_y 1 0; r_x 0 1]` (`v' = v + omega R90 r`); its transpose
// moves a wrench back by `r`. The helpers below apply it by its structure.

/// `T t`: a twist moved on by `r`.
fn twist_on(r: [f64; 2], t: Screw) -> Screw {
    Screw::new(t[0], t[1] - r[1] * t[0], t[2] + r[0] * t[0])
}

/// `T^T w`: a wrench moved back by `r`.
fn wrench_back(r: [f64; 2], w: Screw) -> Screw {
    Screw::new(w[0] - r[1] * w[1] + r[0] * w[2], w[1], w[2])
}

/// `T^T P` for the columns of `P` (wrenches), in place.
fn wrenches_back<const C: usize>(r: [f64; 2], p: &mut nalgebra::SMatrix<f64, 3, C>) {
    for mut col in p.column_iter_mut() {
        col[0] += -r[1] * col[1] + r[0] * col[2];
    }
}

/// `T^T A T`: a metric moved back by `r`.
fn metric_back(r: [f64; 2], a: &Matrix3<f64>) -> Matrix3<f64> {
    let mut b = *a;
    // A T: column 0 gains -r_y column 1 + r_x column 2.
    for i in 0..3 {
        b[(i, 0)] += -r[1] * a[(i, 1)] + r[0] * a[(i, 2)];
    }
    // T^T (A T): row 0 gains -r_y row 1 + r_x row 2.
    for j in 0..3 {
        b[(0, j)] += -r[1] * b[(1, j)] + r[0] * b[(2, j)];
    }
    b
}

/// Preallocated workspace of [`Articulated::solve`].
#[derive(Debug, Clone)]
pub(super) struct Articulated {
    n: usize,
    /// `link[k] = p_k - p_{k-1}`, k = 1..=N.
    link: Vec<[f64; 2]>,
    /// Per eliminated joint k = 1..N-2: `A_k s` (s = the unit rotation),
    /// its pivot `s^T A_k s + d_k`, and the row `s^T P_k` of the unknowns.
    column: Vec<Screw>,
    pivot: Vec<f64>,
    unknowns_row: Vec<Vector4<f64>>,
    /// Per eliminated joint: `s^T a_k`, the moment of the right-hand side's
    /// bias (one solve's workspace).
    bias: Vec<f64>,
    /// The base's metric `A_0`, factored, and its twist's response to `xi`.
    base: Option<Cholesky<f64, U3>>,
    base_response: Matrix3x4<f64>,
    /// `s^T H_{N-1}`: joint N-1's friction moment against link N-1's twist.
    leaf_moment: Screw,
    /// `dt k + b` of joint N-1 and of the closing joint 0.
    leaf_damping: f64,
    closing_damping: f64,
    /// The conditions' response to `xi`, factored.
    conditions: Option<LU<f64, U4, U4>>,
    /// `z`'s response to each unknown of `xi`.
    response: [Vec<f64>; 4],
    /// The right-hand side of one solve.
    rhs: Vec<f64>,
    /// The closing joint's force on the chain end in the last solve (the
    /// closure's multipliers).
    pub(super) closure_force: [f64; 2],
}

impl Articulated {
    /// Workspace for `n` cells.
    pub(super) fn new(n: usize) -> Articulated {
        let nz = n + 2;
        Articulated {
            n,
            link: vec![[0.0; 2]; n + 1],
            column: vec![Screw::zeros(); n],
            pivot: vec![1.0; n],
            unknowns_row: vec![Vector4::zeros(); n],
            bias: vec![0.0; n],
            base: None,
            base_response: Matrix3x4::zeros(),
            leaf_moment: Screw::zeros(),
            leaf_damping: 0.0,
            closing_damping: 0.0,
            conditions: None,
            response: std::array::from_fn(|_| vec![0.0; nz]),
            rhs: vec![0.0; nz],
            closure_force: [0.0; 2],
        }
    }

    /// Solves `sys` into `z` (length N + 2).
    pub(super) fn solve(&mut self, sys: &System, z: &mut [f64]) -> Result<(), BodyError> {
        self.factor(sys)?;
        let n = self.n;
        self.rhs[..3].fill(0.0);
        for j in 1..n {
            self.rhs[2 + j] = sys.tau[j] - sys.tau[0];
        }
        for (r, f) in self.rhs.iter_mut().zip(sys.force) {
            *r += f;
        }
        let closure = [
            -sys.beta * (sys.px[n] - sys.px[0]) / sys.dt,
            -sys.beta * (sys.py[n] - sys.py[0]) / sys.dt,
        ];
        self.respond(closure, z)
    }

    /// The last solved system's response to one more generalised force
    /// `r` (N + 2, in place): the same matrix, the closure rows
    /// homogeneous (`G z = 0`). The contact solver's columns.
    pub(super) fn solve_more(&mut self, r: &mut [f64]) -> Result<(), BodyError> {
        if self.conditions.is_none() {
            return Err(BodyError::Singular);
        }
        self.rhs.copy_from_slice(r);
        self.respond([0.0; 2], r)
    }

    /// The friction metric of link `m` at its first joint `p_m`.
    fn metric(sys: &System, m: usize) -> Matrix3<f64> {
        let (mut c0, mut cx, mut cy, mut c2) = (0.0, 0.0, 0.0, 0.0);
        for i in m * sys.kp..(m + 1) * sys.kp {
            let (rx, ry) = (sys.sx[i] - sys.px[m], sys.sy[i] - sys.py[m]);
            let c = sys.c[i];
            c0 += c;
            cx += c * rx;
            cy += c * ry;
            c2 += c * (rx * rx + ry * ry);
        }
        Matrix3::new(c2, -cy, cx, -cy, c0, 0.0, cx, 0.0, c0)
    }

    /// The matrix's part: the backward pass of the metrics, the base, and
    /// the response of `z` and of the conditions to `xi`.
    fn factor(&mut self, sys: &System) -> Result<(), BodyError> {
        let n = self.n;
        self.conditions = None;
        for k in 1..=n {
            self.link[k] = [sys.px[k] - sys.px[k - 1], sys.py[k] - sys.py[k - 1]];
        }
        let damping = |k: usize| sys.dt * sys.kk[k] + sys.bb[k];
        // Link N-1, with the closing wrench at p_N and joint N-1's rate as
        // unknowns: X = H (T t + s phi) - T_N^T E.
        let mut a = Self::metric(sys, n - 1);
        self.leaf_moment = a.row(0).transpose();
        let mut p = Matrix3x4::identity();
        wrenches_back(self.link[n], &mut p);
        p.set_column(3, &(-a.column(0)));
        for k in (1..n - 1).rev() {
            let ak = Self::metric(sys, k) + metric_back(self.link[k + 1], &a);
            let mut pk = p;
            wrenches_back(self.link[k + 1], &mut pk);
            let u = ak.column(0).into_owned();
            let pivot = ak[(0, 0)] + damping(k);
            if !(pivot > 0.0 && pivot.is_finite()) {
                return Err(BodyError::Singular);
            }
            let row = pk.row(0).transpose();
            a = ak - u * (u.transpose() / pivot);
            p = pk - u * (row.transpose() / pivot);
            self.column[k] = u;
            self.pivot[k] = pivot;
            self.unknowns_row[k] = row;
        }
        let a0 = Self::metric(sys, 0) + metric_back(self.link[1], &a);
        // The closing wrench's reaction acts on the base at p_0.
        let mut p0 = p;
        wrenches_back(self.link[1], &mut p0);
        for i in 0..3 {
            p0[(i, i)] -= 1.0;
        }
        let base = a0.cholesky().ok_or(BodyError::Singular)?;
        self.base_response = base.solve(&p0);
        self.base = Some(base);
        self.leaf_damping = damping(n - 1);
        self.closing_damping = damping(0);
        let mut k = Matrix4::zeros();
        let mut response = std::mem::take(&mut self.response);
        for (i, zi) in response.iter_mut().enumerate() {
            let mut xi = Vector4::zeros();
            xi[i] = 1.0;
            let t0 = self.base_response * xi;
            let tip = self.forward(t0, &xi, false, zi);
            k.set_column(i, &self.residuals(t0, tip, &xi, [0.0; 2], 0.0));
        }
        self.response = response;
        let lu = k.lu();
        if !lu.is_invertible() || !k.iter().all(|x| x.is_finite()) {
            return Err(BodyError::Singular);
        }
        self.conditions = Some(lu);
        Ok(())
    }

    /// The response to `self.rhs` with the closure's velocity target
    /// `closure`, into `z`.
    fn respond(&mut self, closure: [f64; 2], z: &mut [f64]) -> Result<(), BodyError> {
        let n = self.n;
        // Backward: the bias of each subtree (joint torques beyond it).
        let mut bias = Screw::zeros();
        for k in (1..n - 1).rev() {
            let ak = wrench_back(self.link[k + 1], bias);
            self.bias[k] = ak[0];
            bias = ak - self.column[k] * ((self.rhs[2 + k] + ak[0]) / self.pivot[k]);
        }
        let (Some(base), Some(conditions)) = (&self.base, &self.conditions) else {
            return Err(BodyError::Singular);
        };
        let on_base = Screw::new(self.rhs[2], self.rhs[0], self.rhs[1]);
        let t0 = base.solve(&(on_base + wrench_back(self.link[1], bias)));
        let none = Vector4::zeros();
        let tip = self.forward(t0, &none, true, z);
        let r0 = self.residuals(t0, tip, &none, closure, self.rhs[n + 1]);
        let xi = conditions.solve(&-r0).ok_or(BodyError::Singular)?;
        if !xi.iter().all(|x| x.is_finite()) {
            return Err(BodyError::Singular);
        }
        for (i, zi) in self.response.iter().enumerate() {
            for (a, b) in z.iter_mut().zip(zi) {
                *a += xi[i] * b;
            }
        }
        self.closure_force = [xi[1], xi[2]];
        Ok(())
    }

    /// Base to tip from the base twist `t0`: the joint rates into `z`
    /// (with `V` and `omega`), for the unknowns `xi` and, with `biased`,
    /// the right-hand side's joint torques. Returns link N-1's twist.
    fn forward(&self, t0: Screw, xi: &Vector4<f64>, biased: bool, z: &mut [f64]) -> Screw {
        let n = self.n;
        z[0] = t0[1];
        z[1] = t0[2];
        z[2] = t0[0];
        let mut t = t0;
        for k in 1..n - 1 {
            t = twist_on(self.link[k], t);
            let load = if biased {
                self.rhs[2 + k] + self.bias[k]
            } else {
                0.0
            };
            let rate =
                (load + self.unknowns_row[k].dot(xi) - self.column[k].dot(&t)) / self.pivot[k];
            z[2 + k] = rate;
            t[0] += rate;
        }
        t = twist_on(self.link[n - 1], t);
        z[n + 1] = xi[3];
        t[0] += xi[3];
        t
    }

    /// The four conditions' residuals for the base twist `t0`, link N-1's
    /// twist `tip`, the unknowns `xi`, the closure's velocity target and
    /// joint N-1's torque.
    fn residuals(
        &self,
        t0: Screw,
        tip: Screw,
        xi: &Vector4<f64>,
        closure: [f64; 2],
        leaf_torque: f64,
    ) -> Vector4<f64> {
        let r = self.link[self.n];
        let end = twist_on(r, tip);
        // The closing wrench's moment about p_{N-1}.
        let moment = xi[0] - r[1] * xi[1] + r[0] * xi[2];
        Vector4::new(
            end[1] - t0[1] - closure[0],
            end[2] - t0[2] - closure[1],
            xi[0] + self.closing_damping * (tip[0] - t0[0]),
            self.leaf_moment.dot(&tip) - moment + self.leaf_damping * xi[3] - leaf_torque,
        )
    }
}
