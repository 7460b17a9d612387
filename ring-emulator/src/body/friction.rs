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
        let motion = coulomb_irls(s, x, None, self.irls, &mut start.weights, start.warm);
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

/// Stopping parameters of [`coulomb_irls`].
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
/// Returns the motion and the number of iterations.
pub(crate) fn coulomb_irls(
    s: &[Point2<f64>],
    x: &[Point2<f64>],
    f: Option<&[f64]>,
    p: IrlsParams,
    wbuf: &mut [f64],
    warm: bool,
) -> (Isometry2<f64>, usize) {
    let n = s.len();
    // Start from the weights of the previous call (`warm`: the motion changes
    // little from step to step) or from the viscous (least-squares) solution.
    let mut rig = if warm {
        procrustes(s, x, Some(wbuf))
    } else {
        procrustes(s, x, f)
    };
    // Length scale for the rotation change.
    let mut rad: f64 = 0.0;
    for p in s {
        rad = rad.max(p.x.abs() + p.y.abs());
    }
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
        let (t, t0) = (next.translation.vector, rig.translation.vector);
        let change = (t.x - t0.x)
            .abs()
            .max((t.y - t0.y).abs())
            .max((next.rotation.angle() - rig.rotation.angle()).abs() * rad);
        rig = next;
        if change < tol {
            break;
        }
    }
    (rig, it)
}
