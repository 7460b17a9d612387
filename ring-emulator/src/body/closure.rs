//! The compliant step's closure correction: the linearised step leaves the
//! chain open by O(h^2); this closes it again.

use super::shape;

/// Gauss-Newton iterations of [`close`].
const ITERATIONS: usize = 2;

/// Closes the chain `pts` (forward kinematics of `theta` from `start` with
/// link-0 heading `phi0` and link length `l`, N + 1 points, on entry and on
/// return) by the minimal-norm change of `theta[1..]`, `theta[0]`
/// compensating so the winding stays exact.
pub(super) fn close(theta: &mut [f64], pts: &mut [[f64; 2]], l: f64, start: [f64; 2], phi0: f64) {
    let n = theta.len();
    let [x1, y1] = start;
    for _ in 0..ITERATIONS {
        let (cx, cy) = (pts[n][0] - x1, pts[n][1] - y1);
        let (ex, ey) = (pts[n][0], pts[n][1]);
        let (mut a00, mut a01, mut a11) = (0.0, 0.0, 0.0);
        for j in 1..n {
            let gx = -(ey - pts[j][1]);
            let gy = ex - pts[j][0];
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
            let gx = -(ey - pts[j][1]);
            let gy = ex - pts[j][0];
            let d = -(gx * m0 + gy * m1);
            theta[j] += d;
            dsum += d;
        }
        theta[0] -= dsum;
        shape::forward(theta, l, x1, y1, phi0, pts);
    }
}
