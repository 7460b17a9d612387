//! Ground friction for a shape change with stiff servos: the rigid motion that
//! the floor lets the ring make.
//!
//! Quasi-static: the friction forces on the cells sum to zero force and zero
//! torque. For isotropic viscous friction the exact discrete step is the
//! weighted 2-D Procrustes (Kabsch) fit of the new shape onto the previous
//! world points, minimising `sum w |R s + t - x|^2`. For isotropic Coulomb
//! friction the step minimises `sum w |R s + t - x|` (the friction work), by
//! iteratively reweighted least squares on the same fit.
//!
//! The law in force is chosen once, in [`Body::step`](super::Body::step),
//! as a [`Law`] both solvers use.

use nalgebra::{Isometry2, Point2, Translation2, UnitComplex, Vector2};

use super::BodyConfig;

/// A friction law as the two solvers use it.
pub(super) trait Law {
    /// Whether the compliant model's coefficients depend on the sample
    /// speeds (then every solve measures them).
    const SPEED_DEPENDENT: bool;

    /// Stiff model: the rigid motion that places the new shape's sample
    /// points `s` onto the previous world ones `x`, and the IRLS iterations
    /// it took (0 for a closed form).
    fn rigid_motion(
        &self,
        s: &[Point2<f64>],
        x: &[Point2<f64>],
        start: &mut IrlsStart,
    ) -> (Isometry2<f64>, usize);

    /// Compliant model: friction solves per substep.
    fn solves(&self) -> usize;

    /// Compliant model: the friction coefficient of each sample point
    /// (N s/m) from its speed in the last solve.
    fn coefficients(&self, speeds: &[f64], c: &mut [f64]);
}

/// Viscous friction, [`Friction::Viscous`](super::Friction::Viscous).
pub(super) struct Viscous {
    /// Coefficient of one sample point, N s/m.
    per_point: f64,
}

impl Viscous {
    /// The law of `cfg` with `points` sample points per link.
    pub(super) fn of(cfg: &BodyConfig, points: usize) -> Viscous {
        Viscous {
            per_point: cfg.viscous_coeff * cfg.link_length / points as f64,
        }
    }
}

impl Law for Viscous {
    const SPEED_DEPENDENT: bool = false;

    fn rigid_motion(
        &self,
        s: &[Point2<f64>],
        x: &[Point2<f64>],
        _: &mut IrlsStart,
    ) -> (Isometry2<f64>, usize) {
        (procrustes(s, x, None), 0)
    }

    fn solves(&self) -> usize {
        1
    }

    fn coefficients(&self, _: &[f64], c: &mut [f64]) {
        c.fill(self.per_point);
    }
}

/// Coulomb friction, [`Friction::Coulomb`](super::Friction::Coulomb).
pub(super) struct Coulomb {
    /// Force on one sample point, N.
    per_point: f64,
    /// IRLS speed floor of the compliant model, m/s.
    eps_speed: f64,
    /// IRLS solves per compliant substep.
    solves: usize,
    /// The stiff model's IRLS.
    irls: IrlsParams,
}

impl Coulomb {
    /// The law of `cfg` with `points` sample points per link.
    pub(super) fn of(cfg: &BodyConfig, points: usize) -> Coulomb {
        let l = cfg.link_length;
        Coulomb {
            per_point: cfg.coulomb_force / points as f64,
            eps_speed: cfg.coulomb_eps_speed,
            solves: cfg.coulomb_iterations,
            irls: IrlsParams {
                eps: 1e-9 * l,
                tol: 1e-10 * l,
                max_iter: 100,
            },
        }
    }
}

impl Law for Coulomb {
    const SPEED_DEPENDENT: bool = true;

    fn rigid_motion(
        &self,
        s: &[Point2<f64>],
        x: &[Point2<f64>],
        start: &mut IrlsStart,
    ) -> (Isometry2<f64>, usize) {
        let motion = coulomb_newton(s, x, None, self.irls, &mut start.weights, start.warm);
        start.warm = true;
        motion
    }

    fn solves(&self) -> usize {
        self.solves
    }

    fn coefficients(&self, speeds: &[f64], c: &mut [f64]) {
        for (c, v) in c.iter_mut().zip(speeds) {
            *c = self.per_point / v.max(self.eps_speed);
        }
    }
}

/// The stiff Coulomb step's IRLS weights, kept from step to step: the
/// motion changes little, so the last weights are a good start.
#[derive(Debug, Clone)]
pub(super) struct IrlsStart {
    weights: Vec<f64>,
    /// Whether `weights` hold a previous step's.
    warm: bool,
}

impl IrlsStart {
    /// No weights yet for `points` sample points.
    pub(super) fn new(points: usize) -> IrlsStart {
        IrlsStart {
            weights: vec![0.0; points],
            warm: false,
        }
    }
}

/// Weighted 2-D Procrustes without scaling: the rigid motion minimising
/// `sum_i w_i |R s_i + t - x_i|^2`. Closed form: weighted centroids are matched
/// and `angle = atan2(sum w (s' x x'), sum w (s' . x'))` for the centred points.
/// At the optimum the residual "forces" `w_i (x_i - R s_i - t)` have zero sum
/// and zero moment. `w` may be `None` for equal weights.
pub fn procrustes(s: &[Point2<f64>], x: &[Point2<f64>], w: Option<&[f64]>) -> Isometry2<f64> {
    let n = s.len();
    let (mut sw, mut sx, mut sy, mut xx, mut xy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let wi = w.map_or(1.0, |w| w[i]);
        sw += wi;
        sx += wi * s[i].x;
        sy += wi * s[i].y;
        xx += wi * x[i].x;
        xy += wi * x[i].y;
    }
    let (csx, csy, cxx, cxy) = (sx / sw, sy / sw, xx / sw, xy / sw);
    let (mut dot, mut cross) = (0.0, 0.0);
    for i in 0..n {
        let wi = w.map_or(1.0, |w| w[i]);
        let (ax, ay) = (s[i].x - csx, s[i].y - csy);
        let (bx, by) = (x[i].x - cxx, x[i].y - cxy);
        dot += wi * (ax * bx + ay * by);
        cross += wi * (ax * by - ay * bx);
    }
    let rotation = UnitComplex::new(cross.atan2(dot));
    let translation = Vector2::new(cxx, cxy) - rotation * Vector2::new(csx, csy);
    Isometry2::from_parts(Translation2::from(translation), rotation)
}

/// Stopping parameters of the Coulomb solves: [`coulomb_newton`], and
/// `coulomb_irls`, its test oracle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct IrlsParams {
    /// Displacement floor of the weights (length).
    pub eps: f64,
    /// Stop when the motion changes by less than this (length).
    pub tol: f64,
    /// Iteration cap.
    pub max_iter: usize,
}

/// Coulomb step: minimise `sum_i f_i |R s_i + t - x_i|` (f_i = friction force
/// of cell i) by IRLS: weights `f_i / max(d_i, eps)` from the previous iterate,
/// then a weighted Procrustes fit, repeated until the motion changes by less
/// than `tol` (in length units, rotation measured at the ring's radius) or
/// `max_iter` is reached. `wbuf` (length N) receives the final weights; with
/// `warm` it must hold the weights of a previous call, used as the start.
/// Returns the motion and the number of iterations. The stiff step uses
/// [`coulomb_newton`]; this is its test oracle.
#[cfg(test)]
pub(crate) fn coulomb_irls(
    s: &[Point2<f64>],
    x: &[Point2<f64>],
    f: Option<&[f64]>,
    p: IrlsParams,
    wbuf: &mut [f64],
    warm: bool,
) -> (Isometry2<f64>, usize) {
    let n = s.len();
    let mut rig = first_motion(s, x, f, wbuf, warm);
    let rad = radius(s);
    let IrlsParams { eps, tol, max_iter } = p;
    let mut it = 0;
    while it < max_iter {
        for i in 0..n {
            let y = rig * s[i];
            let d = ((y.x - x[i].x).powi(2) + (y.y - x[i].y).powi(2)).sqrt();
            wbuf[i] = f.map_or(1.0, |f| f[i]) / d.max(eps);
        }
        let next = procrustes(s, x, Some(wbuf));
        it += 1;
        let change = motion_change(&rig, &next, rad);
        rig = next;
        if change < tol {
            break;
        }
    }
    (rig, it)
}

/// The start of a Coulomb solve: the Procrustes fit with the weights of the
/// previous call (`warm`: the motion changes little from step to step), or
/// the viscous (least-squares) one.
fn first_motion(
    s: &[Point2<f64>],
    x: &[Point2<f64>],
    f: Option<&[f64]>,
    wbuf: &[f64],
    warm: bool,
) -> Isometry2<f64> {
    procrustes(s, x, if warm { Some(wbuf) } else { f })
}

/// The length at which a Coulomb solve measures rotation: the largest
/// |x| + |y| of the shape.
fn radius(s: &[Point2<f64>]) -> f64 {
    s.iter().fold(0.0, |r, p| r.max(p.x.abs() + p.y.abs()))
}

/// How far `b` moves from `a`: the larger of the translation's change and
/// the rotation's at `rad`.
fn motion_change(a: &Isometry2<f64>, b: &Isometry2<f64>, rad: f64) -> f64 {
    let (t, t0) = (b.translation.vector, a.translation.vector);
    (t.x - t0.x)
        .abs()
        .max((t.y - t0.y).abs())
        .max((b.rotation.angle() - a.rotation.angle()).abs() * rad)
}

/// The smoothed friction work of [`coulomb_newton`]: `f h(r)` with `h(r) =
/// r` from `eps` up and `r^2 / (2 eps) + eps / 2` below (Huber), the
/// objective whose minimiser `coulomb_irls` converges to.
fn huber(r: f64, eps: f64) -> f64 {
    if r >= eps {
        r
    } else {
        r * r / (2.0 * eps) + eps / 2.0
    }
}

/// `sum_i f_i h(|R(angle) s_i + t - x_i|)`.
fn friction_work(
    s: &[Point2<f64>],
    x: &[Point2<f64>],
    f: Option<&[f64]>,
    eps: f64,
    m: &Isometry2<f64>,
) -> f64 {
    s.iter()
        .zip(x)
        .enumerate()
        .map(|(i, (a, b))| f.map_or(1.0, |f| f[i]) * huber((m * a - b).norm(), eps))
        .sum()
}

/// Coulomb step as `coulomb_irls` states it, by Newton's method on the
/// three unknowns (angle, translation) of the smoothed friction work, with
/// a backtracking line search: quadratic near the minimum, so its
/// iterations stay at a few at every ring size where IRLS, linear, needs
/// more the larger the ring (rotation is measured at its radius). A step
/// whose Hessian is not positive definite, or that finds no descent, is an
/// IRLS step instead. Same arguments, `wbuf` and return as `coulomb_irls`.
pub(crate) fn coulomb_newton(
    s: &[Point2<f64>],
    x: &[Point2<f64>],
    f: Option<&[f64]>,
    p: IrlsParams,
    wbuf: &mut [f64],
    warm: bool,
) -> (Isometry2<f64>, usize) {
    let n = s.len();
    let mut rig = first_motion(s, x, f, wbuf, warm);
    let rad = radius(s);
    let IrlsParams { eps, tol, max_iter } = p;
    let mut work = friction_work(s, x, f, eps, &rig);
    let mut it = 0;
    while it < max_iter {
        it += 1;
        // Gradient and Hessian in (angle, tx, ty); y = R s + t, dy/dangle =
        // a = R90 (R s), d2y/dangle2 = -R s.
        let mut g = [0.0; 3];
        let mut h = [[0.0; 3]; 3];
        for i in 0..n {
            let fi = f.map_or(1.0, |f| f[i]);
            let rs = rig.rotation * s[i].coords;
            let d = rs + rig.translation.vector - x[i].coords;
            let r = d.norm();
            let a = Vector2::new(-rs.y, rs.x);
            wbuf[i] = fi / r.max(eps);
            // h'(r) d / r, and the Hessian of h(|d|) in d.
            let (gd, hd) = if r >= eps {
                let u = d / r;
                (u, (nalgebra::Matrix2::identity() - u * u.transpose()) / r)
            } else {
                (d / eps, nalgebra::Matrix2::identity() / eps)
            };
            let ha = hd * a;
            g[0] += fi * gd.dot(&a);
            g[1] += fi * gd.x;
            g[2] += fi * gd.y;
            h[0][0] += fi * (a.dot(&ha) - gd.dot(&rs));
            h[0][1] += fi * ha.x;
            h[0][2] += fi * ha.y;
            h[1][1] += fi * hd[(0, 0)];
            h[1][2] += fi * hd[(0, 1)];
            h[2][2] += fi * hd[(1, 1)];
        }
        h[1][0] = h[0][1];
        h[2][0] = h[0][2];
        h[2][1] = h[1][2];
        let hm = nalgebra::Matrix3::from_fn(|r, c| h[r][c]);
        let newton = hm
            .cholesky()
            .map(|c| -c.solve(&nalgebra::Vector3::new(g[0], g[1], g[2])));
        let step_to = |m: &Isometry2<f64>, d: &nalgebra::Vector3<f64>, alpha: f64| {
            Isometry2::new(
                m.translation.vector + alpha * Vector2::new(d[1], d[2]),
                m.rotation.angle() + alpha * d[0],
            )
        };
        let mut next = None;
        if let Some(d) = newton {
            let mut alpha = 1.0;
            for _ in 0..30 {
                let cand = step_to(&rig, &d, alpha);
                let w = friction_work(s, x, f, eps, &cand);
                if w <= work {
                    next = Some((cand, w));
                    break;
                }
                alpha *= 0.5;
            }
        }
        let (cand, w) = match next {
            Some(c) => c,
            None => {
                // wbuf holds the weights of `rig`: one IRLS step.
                let c = procrustes(s, x, Some(wbuf));
                let w = friction_work(s, x, f, eps, &c);
                if w > work {
                    break;
                }
                (c, w)
            }
        };
        let change = motion_change(&rig, &cand, rad);
        rig = cand;
        work = w;
        if change < tol {
            break;
        }
    }
    (rig, it)
}
