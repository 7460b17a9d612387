//! The ring's shape: centroid, exterior angles, headings, the regular
//! N-gon, the turning distance (Arkin et al.) and tangential speeds.

// Index loops read best in this numeric code; `!(x > 0.0)` deliberately
// catches NaN.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use core::f64::consts::{PI, TAU};
use nalgebra::Point2;

use super::MetricsError;

/// Centroid (mean) of the points.
pub fn centroid(pts: &[Point2<f64>]) -> Point2<f64> {
    let n = pts.len().max(1) as f64;
    let (x, y) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.x, a.1 + p.y));
    Point2::new(x / n, y / n)
}

/// Exterior (turning) angles at each vertex of a closed CCW polygon, each in
/// `(-pi, pi]`: `out[i]` is the turn from edge `i-1 -> i` to edge `i -> i+1`.
pub fn exterior_angles(pts: &[Point2<f64>], out: &mut [f64]) {
    let n = pts.len();
    for i in 0..n {
        let a = pts[(i + n - 1) % n];
        let b = pts[i];
        let c = pts[(i + 1) % n];
        let u = b - a;
        let v = c - b;
        out[i] = (u.x * v.y - u.y * v.x).atan2(u.x * v.x + u.y * v.y);
    }
}

/// Ratio of the largest to the smallest cell distance from the centroid
/// (1 for a regular polygon).
pub fn radius_ratio(pts: &[Point2<f64>]) -> f64 {
    let c = centroid(pts);
    let (lo, hi) = pts.iter().fold((f64::MAX, 0.0f64), |a, p| {
        let r = (p - c).norm();
        (a.0.min(r), a.1.max(r))
    });
    hi / lo
}

/// Tangential speed of each cell between two samples `dt` apart: the
/// component of its velocity relative to the centroid, perpendicular to the
/// centroid radius, positive CCW (m/s). Uses mid-interval geometry.
pub fn tangential_speeds(prev: &[Point2<f64>], cur: &[Point2<f64>], dt: f64, out: &mut [f64]) {
    let c0 = centroid(prev);
    let c1 = centroid(cur);
    for i in 0..cur.len() {
        let r0 = prev[i] - c0;
        let r1 = cur[i] - c1;
        let rm = 0.5 * (r0 + r1);
        let v = (r1 - r0) / dt;
        let len = rm.norm();
        out[i] = if len > 0.0 {
            (rm.x * v.y - rm.y * v.x) / len
        } else {
            0.0
        };
    }
}

/// Mean |tangential speed| at the lobe tips and in the valleys (the
/// paper's claim 2). A cell is at a tip when its exterior angle is in the
/// top quarter of the ring's angles at that instant, in a valley when in the
/// bottom quarter (a tip first, should the two overlap).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TipValleySpeeds {
    tips: (f64, usize),
    valleys: (f64, usize),
    sorted: Vec<f64>,
}

impl TipValleySpeeds {
    /// Counts the cells `cells` of one instant: `angles` are the ring's
    /// exterior angles, `speeds` its tangential speeds (indexed alike).
    pub(crate) fn add(
        &mut self,
        angles: &[f64],
        speeds: &[f64],
        cells: impl IntoIterator<Item = usize>,
    ) {
        let n = angles.len();
        if n == 0 {
            return;
        }
        self.sorted.clear();
        self.sorted.extend_from_slice(angles);
        self.sorted.sort_by(f64::total_cmp);
        let (lo, hi) = (self.sorted[n / 4], self.sorted[3 * n / 4]);
        for cell in cells {
            let (Some(&a), Some(&v)) = (angles.get(cell), speeds.get(cell)) else {
                continue;
            };
            let bin = if a >= hi {
                &mut self.tips
            } else if a <= lo {
                &mut self.valleys
            } else {
                continue;
            };
            bin.0 += v.abs();
            bin.1 += 1;
        }
    }

    /// Mean |speed| at the tips, m/s (NaN when none was counted).
    pub fn tips(&self) -> f64 {
        mean_of(self.tips)
    }

    /// Mean |speed| in the valleys, m/s (NaN when none was counted).
    pub fn valleys(&self) -> f64 {
        mean_of(self.valleys)
    }
}

fn mean_of((sum, n): (f64, usize)) -> f64 {
    if n == 0 {
        f64::NAN
    } else {
        sum / n as f64
    }
}

/// Unwrapped headings of the edges `i -> i+1` of a closed polygon, starting
/// at edge 0's heading and increasing by the exterior angles.
fn headings(pts: &[Point2<f64>], out: &mut [f64]) {
    let n = pts.len();
    let d = pts[1 % n] - pts[0];
    let mut h = d.y.atan2(d.x);
    out[0] = h;
    for i in 1..n {
        let u = pts[i] - pts[i - 1];
        let v = pts[(i + 1) % n] - pts[i];
        h += (u.x * v.y - u.y * v.x).atan2(u.x * v.x + u.y * v.y);
        out[i] = h;
    }
}

/// Vertices of a regular CCW N-gon with unit sides (the default reference).
pub fn regular_polygon(n: usize) -> Vec<Point2<f64>> {
    let r = 0.5 / (PI / n as f64).sin();
    (0..n)
        .map(|i| {
            let a = TAU * i as f64 / n as f64;
            Point2::new(r * a.cos(), r * a.sin())
        })
        .collect()
}

/// Turning distance (Arkin et al. 1991) between two closed CCW polygons with
/// the same number of vertices and equal edge lengths (as the ring's links
/// are): arc length is the edge index over N (perimeter scaled to 1), the
/// turning function `Theta(s)` is the edge heading, and
/// `d^2 = min over shifts r = 0..N-1 and rotations of integral (Theta_A(s + r/N) - Theta_B(s) - rot)^2 ds`,
/// where the optimal rotation is `theta*(t)` of docs/physics.md, so the bracket is
/// the variance of the heading differences. Returns `d` (rad). Invariant to
/// rotation, translation, scale and start index; 0 for identical shapes.
pub fn turning_distance(a: &[Point2<f64>], b: &[Point2<f64>]) -> Result<f64, MetricsError> {
    let n = a.len();
    if n < 3 {
        return Err(MetricsError::TooFewPoints(n));
    }
    if b.len() != n {
        return Err(MetricsError::LengthMismatch {
            expected: n,
            got: b.len(),
        });
    }
    let mut ha = vec![0.0; n];
    let mut hb = vec![0.0; n];
    headings(a, &mut ha);
    headings(b, &mut hb);
    let wind_a = ha[n - 1] - ha[0] + {
        let u = a[0] - a[n - 1];
        let v = a[1] - a[0];
        (u.x * v.y - u.y * v.x).atan2(u.x * v.x + u.y * v.y)
    };
    let nf = n as f64;
    // Two passes: mean, then variance (no cancellation).
    let exact = |r: usize| {
        let diff = |j: usize| {
            let idx = j + r;
            let h = if idx >= n {
                ha[idx - n] + wind_a
            } else {
                ha[idx]
            };
            h - hb[j]
        };
        let mean = (0..n).map(diff).sum::<f64>() / nf;
        (0..n).map(|j| (diff(j) - mean).powi(2)).sum::<f64>() / nf
    };
    // Small rings: every shift exactly. Larger: the FFT gives every shift's
    // variance in O(N log N), and the shifts within rounding of its minimum
    // are evaluated exactly. Against a regular N-gon the variance hardly
    // depends on the shift, so the two may differ in the last bits.
    let shifts = if n <= EVERY_SHIFT_MAX {
        (0..n).collect()
    } else {
        best_shifts(&ha, &hb, wind_a)
    };
    let mut best = f64::MAX;
    for r in shifts {
        best = best.min(exact(r));
    }
    Ok(best.sqrt())
}

/// Up to this many vertices [`turning_distance`] evaluates every shift
/// (O(N^2), 2.6e5 terms at 512), so the figures of every ring a Dynamixel
/// bus holds stay those of the definition to the bit.
const EVERY_SHIFT_MAX: usize = 512;

/// Most shifts [`turning_distance`] evaluates exactly above
/// [`EVERY_SHIFT_MAX`].
const SHIFT_CANDIDATES: usize = 32;

/// The shifts `r` whose heading-difference variance, computed for every `r`
/// at once by FFT cross-correlation, is within rounding of the smallest
/// (at most [`SHIFT_CANDIDATES`], the smallest first). `ha` extends past
/// its end by `ha[i] + wind`.
fn best_shifts(ha: &[f64], hb: &[f64], wind: f64) -> Vec<usize> {
    let n = ha.len();
    let nf = n as f64;
    let mean = |x: &[f64]| x.iter().sum::<f64>() / nf;
    let (ma, mb) = (mean(ha), mean(hb));
    // Centred: the variance does not change, the rounding shrinks.
    let a: Vec<f64> = ha.iter().map(|h| h - ma).collect();
    let b: Vec<f64> = hb.iter().map(|h| h - mb).collect();
    let circular = super::modes::circular_correlation(&a, &b);
    let (sum_a2, sum_b2) = (
        a.iter().map(|x| x * x).sum::<f64>(),
        b.iter().map(|x| x * x).sum::<f64>(),
    );
    // suffix_b[m] = sum of b[m..].
    let mut suffix_b = vec![0.0; n + 1];
    for j in (0..n).rev() {
        suffix_b[j] = suffix_b[j + 1] + b[j];
    }
    let mut prefix_a = 0.0;
    let mut var = Vec::with_capacity(n);
    for r in 0..n {
        // The window a[r..n], then a[0..r] + wind.
        let s1 = r as f64 * wind;
        let s2a = sum_a2 + 2.0 * wind * prefix_a + r as f64 * wind * wind;
        let cross = circular[r] + wind * suffix_b[n - r];
        let s2 = s2a - 2.0 * cross + sum_b2;
        var.push(s2 / nf - (s1 / nf).powi(2));
        prefix_a += a[r];
    }
    let floor = var.iter().copied().fold(f64::INFINITY, f64::min);
    let tol = 1e-9 * ((sum_a2 + sum_b2) / nf + wind * wind) + 1e-300;
    let mut near: Vec<usize> = (0..n).filter(|&r| var[r] <= floor + tol).collect();
    near.sort_by(|&x, &y| var[x].total_cmp(&var[y]));
    near.truncate(SHIFT_CANDIDATES);
    near
}

/// Turning distance against the regular N-gon.
pub fn turning_distance_to_regular(a: &[Point2<f64>]) -> Result<f64, MetricsError> {
    turning_distance(a, &regular_polygon(a.len()))
}

#[cfg(test)]
mod tests {
    use super::super::testing::{lobed, rotate};
    use super::*;

    #[test]
    fn turning_distance_properties() {
        let a = lobed(36, 3, 0.25, 0.0, 0.0);
        // Equalise edge lengths is not needed for identity/invariance checks.
        assert!(turning_distance(&a, &a).unwrap() < 1e-12);
        let b = rotate(&a, 1.1, 3.0, 0.7);
        assert!(turning_distance(&a, &b).unwrap() < 1e-12);
        let mut c = b.clone();
        c.rotate_left(7);
        assert!(turning_distance(&a, &c).unwrap() < 1e-12);
        assert!(turning_distance(&c, &a).unwrap() < 1e-12);
        let reg = regular_polygon(36);
        assert!(turning_distance_to_regular(&reg).unwrap() < 1e-12);
        let rot = rotate(&reg, 0.3, 2.0, 1.0);
        assert!(turning_distance_to_regular(&rot).unwrap() < 1e-12);
        let d = turning_distance_to_regular(&a).unwrap();
        assert!(d > 0.05, "{d}");
        // Bigger lobes: further from the circle.
        let a2 = lobed(36, 3, 0.4, 0.0, 0.0);
        assert!(turning_distance_to_regular(&a2).unwrap() > d);
        assert!(turning_distance(&a, &reg[..35]).is_err());
    }

    /// The O(N^2) definition: every shift evaluated exactly.
    fn turning_distance_by_every_shift(a: &[Point2<f64>], b: &[Point2<f64>]) -> f64 {
        let n = a.len();
        let (mut ha, mut hb) = (vec![0.0; n], vec![0.0; n]);
        headings(a, &mut ha);
        headings(b, &mut hb);
        let u = a[0] - a[n - 1];
        let v = a[1] - a[0];
        let wind = ha[n - 1] - ha[0] + (u.x * v.y - u.y * v.x).atan2(u.x * v.x + u.y * v.y);
        let nf = n as f64;
        let mut best = f64::MAX;
        for r in 0..n {
            let d: Vec<f64> = (0..n)
                .map(|j| {
                    let i = j + r;
                    (if i >= n { ha[i - n] + wind } else { ha[i] }) - hb[j]
                })
                .collect();
            let mean = d.iter().sum::<f64>() / nf;
            best = best.min(d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / nf);
        }
        best.sqrt()
    }

    #[test]
    fn turning_distance_by_fft_is_the_minimum_over_every_shift() {
        for (n, k, amp, noise) in [
            (36, 3, 0.25, 0.0),
            (253, 7, 0.05, 0.002),
            (513, 5, 0.1, 0.01),
            (1000, 3, 0.2, 0.001),
            (1031, 9, 1e-4, 1e-5),
        ] {
            let mut rng = fastrand::Rng::with_seed(n as u64);
            let mut a = lobed(n, k, amp, 0.3, 0.0);
            for p in &mut a {
                p.x += noise * (rng.f64() - 0.5);
                p.y += noise * (rng.f64() - 0.5);
            }
            let mut b = lobed(n, k + 1, amp * 0.5, 1.0, 0.0);
            b.rotate_left(n / 3);
            for (x, y) in [(&a, &b), (&a, &regular_polygon(n)), (&b, &a)] {
                let fast = turning_distance(x, y).unwrap();
                let every = turning_distance_by_every_shift(x, y);
                if n <= EVERY_SHIFT_MAX {
                    assert_eq!(fast.to_bits(), every.to_bits(), "N {n}");
                } else {
                    assert!(
                        (fast - every).abs() <= 1e-12 * every,
                        "N {n}: {fast} {every}"
                    );
                }
            }
        }
    }

    #[test]
    fn tips_are_the_top_quarter_of_angles_and_valleys_the_bottom() {
        let angles: Vec<f64> = (0..12).map(f64::from).collect();
        let speeds: Vec<f64> = angles.iter().map(|a| -2.0 * a).collect();
        let mut tv = TipValleySpeeds::default();
        assert!(tv.tips().is_nan() && tv.valleys().is_nan());
        tv.add(&angles, &speeds, 0..12);
        // Tips: angles 9, 10, 11; valleys: 0 to 3.
        assert_eq!(tv.tips(), 20.0);
        assert_eq!(tv.valleys(), 3.0);
        // One cell of a second instant, and a cell out of range, ignored.
        tv.add(&angles, &speeds, [11, 40]);
        assert_eq!(tv.tips(), 20.5);
    }

    #[test]
    fn tangential_speed_of_rigid_rotation() {
        let p0 = regular_polygon(12);
        let w = 0.01;
        let p1 = rotate(&p0, w, 1.0, 0.0);
        let mut out = vec![0.0; 12];
        tangential_speeds(&p0, &p1, 1.0, &mut out);
        let r = (p0[0] - centroid(&p0)).norm();
        for v in out {
            assert!((v - r * w).abs() < 1e-6 * r);
        }
    }
}
