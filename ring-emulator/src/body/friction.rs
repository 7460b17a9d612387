//! Ground friction for a shape change with stiff servos: the rigid motion that
//! the floor lets the ring make.
//!
//! Quasi-static: the friction forces on the cells sum to zero force and zero
//! torque. For isotropic viscous friction the exact discrete step is the
//! weighted 2-D Procrustes (Kabsch) fit of the new shape onto the previous
//! world points, minimising `sum w |R s + t - x|^2`. For isotropic Coulomb
//! friction the step minimises `sum w |R s + t - x|` (the friction work), by
//! iteratively reweighted least squares on the same fit.

/// A rigid motion `x = R(angle) s + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid {
    pub angle: f64,
    pub cos: f64,
    pub sin: f64,
    pub tx: f64,
    pub ty: f64,
}

impl Rigid {
    #[inline]
    pub fn apply(&self, s: [f64; 2]) -> [f64; 2] {
        [
            self.cos * s[0] - self.sin * s[1] + self.tx,
            self.sin * s[0] + self.cos * s[1] + self.ty,
        ]
    }
}

/// Weighted 2-D Procrustes without scaling: the rigid motion minimising
/// `sum_i w_i |R s_i + t - x_i|^2`. Closed form: weighted centroids are matched
/// and `angle = atan2(sum w (s' x x'), sum w (s' . x'))` for the centred points.
/// At the optimum the residual "forces" `w_i (x_i - R s_i - t)` have zero sum
/// and zero moment. `w` may be `None` for equal weights.
pub fn procrustes(s: &[[f64; 2]], x: &[[f64; 2]], w: Option<&[f64]>) -> Rigid {
    let n = s.len();
    let (mut sw, mut sx, mut sy, mut xx, mut xy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let wi = w.map_or(1.0, |w| w[i]);
        sw += wi;
        sx += wi * s[i][0];
        sy += wi * s[i][1];
        xx += wi * x[i][0];
        xy += wi * x[i][1];
    }
    let (csx, csy, cxx, cxy) = (sx / sw, sy / sw, xx / sw, xy / sw);
    let (mut dot, mut cross) = (0.0, 0.0);
    for i in 0..n {
        let wi = w.map_or(1.0, |w| w[i]);
        let (ax, ay) = (s[i][0] - csx, s[i][1] - csy);
        let (bx, by) = (x[i][0] - cxx, x[i][1] - cxy);
        dot += wi * (ax * bx + ay * by);
        cross += wi * (ax * by - ay * bx);
    }
    let angle = cross.atan2(dot);
    let (sin, cos) = angle.sin_cos();
    Rigid {
        angle,
        cos,
        sin,
        tx: cxx - (cos * csx - sin * csy),
        ty: cxy - (sin * csx + cos * csy),
    }
}

/// Stopping parameters of [`coulomb_irls`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrlsParams {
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
pub fn coulomb_irls(
    s: &[[f64; 2]],
    x: &[[f64; 2]],
    f: Option<&[f64]>,
    p: IrlsParams,
    wbuf: &mut [f64],
    warm: bool,
) -> (Rigid, usize) {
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
        rad = rad.max(p[0].abs() + p[1].abs());
    }
    let IrlsParams { eps, tol, max_iter } = p;
    let mut it = 0;
    while it < max_iter {
        for i in 0..n {
            let y = rig.apply(s[i]);
            let d = ((y[0] - x[i][0]).powi(2) + (y[1] - x[i][1]).powi(2)).sqrt();
            wbuf[i] = f.map_or(1.0, |f| f[i]) / d.max(eps);
        }
        let next = procrustes(s, x, Some(wbuf));
        it += 1;
        let change = (next.tx - rig.tx)
            .abs()
            .max((next.ty - rig.ty).abs())
            .max((next.angle - rig.angle).abs() * rad);
        rig = next;
        if change < tol {
            break;
        }
    }
    (rig, it)
}
