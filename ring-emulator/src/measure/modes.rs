//! The ring's Fourier modes: which lobe pattern the exterior angles hold,
//! where it sits along the chain and in the environment, and how fast the
//! central difference moves it.

// Index loops read best in this numeric code; `!(x > 0.0)` deliberately
// catches NaN.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use core::f64::consts::TAU;
use nalgebra::Point2;

use super::shape::{centroid, exterior_angles};
use super::wrap;

/// Paper's continuum pattern speed along the chain in our CCW-positive
/// convention: `-2 pi v / (N s)` rad per time unit (see the module docs on
/// the sign). `s` = cell length in the units of `v`.
pub fn omega_mc_analytic(v: f64, n: usize, s: f64) -> f64 {
    -TAU * v / (n as f64 * s)
}

/// Phase speed of ring mode `k` under the central-difference transport term,
/// in our CCW-positive convention: `-v sin(2 pi k / N) / (k s)`.
/// (4.5 % slower than [`omega_mc_analytic`] for k = 3, N = 36.)
pub fn omega_mc_discrete(v: f64, n: usize, s: f64, k: usize) -> f64 {
    let k = k.max(1) as f64;
    -v * (TAU * k / n as f64).sin() / (k * s)
}

/// Ring Fourier coefficient `Y_k = sum_i x_i e^{-i 2 pi k i / N}` as (re, im).
pub fn ring_mode(x: &[f64], k: usize) -> (f64, f64) {
    let n = x.len();
    let (mut re, mut im) = (0.0, 0.0);
    for (i, v) in x.iter().enumerate() {
        let a = TAU * ((k * i) % n) as f64 / n as f64;
        let (s, c) = a.sin_cos();
        re += v * c;
        im -= v * s;
    }
    (re, im)
}

/// Dominant ring mode `k` in `1..=N/2` of a profile (largest `|Y_k|`), or 0
/// if the profile is flat (peak-to-peak below 1e-6).
pub fn dominant_mode(x: &[f64]) -> usize {
    strongest_mode_of(x, near_strongest(x), |k| ring_mode(x, k))
}

/// The `k` among `ks` (in increasing order) with the largest `|mode(k)|`,
/// the lowest on a tie, or 0 for a flat profile (peak-to-peak below 1e-6)
/// or fewer than three cells.
fn strongest_mode_of(
    x: &[f64],
    ks: impl IntoIterator<Item = usize>,
    mode: impl Fn(usize) -> (f64, f64),
) -> usize {
    let n = x.len();
    let (lo, hi) = x
        .iter()
        .fold((f64::MAX, f64::MIN), |a, v| (a.0.min(*v), a.1.max(*v)));
    if n < 3 || !(hi - lo > 1e-6) {
        return 0;
    }
    let mut best = (0, 0.0);
    for k in ks {
        let (re, im) = mode(k);
        let m = re * re + im * im;
        if m > best.1 {
            best = (k, m);
        }
    }
    best.0
}

/// Position of the mode-`k` pattern along the chain as a ring angle
/// (2 pi/N per cell, towards increasing index), in `(-pi/k, pi/k]`:
/// `-arg(Y_k) / k`. For `x_i = a cos(2 pi k (i - m)/N)` this is `2 pi m / N`.
pub fn chain_phase(x: &[f64], k: usize) -> f64 {
    let (re, im) = ring_mode(x, k);
    -im.atan2(re) / k.max(1) as f64
}

/// `Z_k = contour integral of r(alpha) e^{-i k alpha} d alpha` of the polygon
/// about `c` (trapezoid per edge), as (re, im).
fn radius_mode(pts: &[Point2<f64>], c: Point2<f64>, k: usize) -> (f64, f64) {
    let n = pts.len();
    let kf = k as f64;
    let (mut re, mut im) = (0.0, 0.0);
    let d0 = pts[0] - c;
    let (mut r_prev, mut a_prev) = (d0.norm(), d0.y.atan2(d0.x));
    for i in 1..=n {
        let d = pts[i % n] - c;
        let (r, a) = (d.norm(), d.y.atan2(d.x));
        let da = wrap(a - a_prev);
        let am = a_prev + 0.5 * da;
        let rm = 0.5 * (r + r_prev);
        let (s, co) = (kf * am).sin_cos();
        re += rm * co * da;
        im -= rm * s * da;
        r_prev = r;
        a_prev = a;
    }
    (re, im)
}

/// [`ring_mode`] with a twiddle table `cos/sin(2 pi m / N)`.
pub(super) fn ring_mode_tw(x: &[f64], k: usize, c: &[f64], s: &[f64]) -> (f64, f64) {
    let n = x.len();
    let (mut re, mut im) = (0.0, 0.0);
    let mut m = 0;
    for v in x {
        re += v * c[m];
        im -= v * s[m];
        m += k;
        if m >= n {
            m -= n;
        }
    }
    (re, im)
}

/// [`dominant_mode`] with a twiddle table: the FFT's spectrum finds the
/// modes within rounding of the strongest, and those are compared exactly
/// ([`ring_mode_tw`]), so the answer is the direct sum's in O(N log N).
pub(super) fn dominant_mode_tw(x: &[f64], c: &[f64], s: &[f64]) -> usize {
    strongest_mode_of(x, near_strongest(x), |k| ring_mode_tw(x, k % x.len(), c, s))
}

/// The modes k in `1..=N/2` whose FFT power is within rounding of the
/// largest, in increasing order: the only ones that can be the strongest.
fn near_strongest(x: &[f64]) -> Vec<usize> {
    let n = x.len();
    if n < 3 {
        return Vec::new();
    }
    let power = mode_power(x);
    let top = power[1..=n / 2].iter().copied().fold(0.0, f64::max);
    let near = |k: &usize| power[*k] >= top * (1.0 - 1e-9) - 1e-300;
    (1..=n / 2).filter(near).collect()
}

/// `|Y_k|^2` for k = 0..=N/2, by a real FFT.
fn mode_power(x: &[f64]) -> Vec<f64> {
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(x.len());
    let mut input = x.to_vec();
    let mut spectrum = fft.make_output_vec();
    // The lengths are the plan's own.
    if fft.process(&mut input, &mut spectrum).is_err() {
        return vec![0.0; x.len() / 2 + 1];
    }
    spectrum.iter().map(|y| y.norm_sqr()).collect()
}

/// `out[r] = sum_j a[(j + r) mod N] b[j]` for every r, by FFT.
pub(super) fn circular_correlation(a: &[f64], b: &[f64]) -> Vec<f64> {
    let n = a.len();
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let forward = planner.plan_fft_forward(n);
    let inverse = planner.plan_fft_inverse(n);
    let (mut xa, mut xb) = (a.to_vec(), b.to_vec());
    let (mut fa, mut fb) = (forward.make_output_vec(), forward.make_output_vec());
    let mut out = inverse.make_output_vec();
    // The lengths are the plans' own.
    let ok = forward.process(&mut xa, &mut fa).is_ok() && forward.process(&mut xb, &mut fb).is_ok();
    for (p, q) in fa.iter_mut().zip(&fb) {
        *p *= q.conj();
    }
    // A real signal's spectrum has real ends; rounding may leave a trace.
    fa[0].im = 0.0;
    if n.is_multiple_of(2) {
        fa[n / 2].im = 0.0;
    }
    if !ok || inverse.process(&mut fa, &mut out).is_err() {
        return vec![f64::NAN; n];
    }
    let scale = 1.0 / n as f64;
    out.iter_mut().for_each(|v| *v *= scale);
    out
}

/// [`radius_mode`] from the radii and polar angles of the vertices.
pub(super) fn radius_mode_pa(r: &[f64], a: &[f64], k: usize) -> (f64, f64) {
    let n = r.len();
    let kf = k as f64;
    let (mut re, mut im) = (0.0, 0.0);
    for i in 0..n {
        let j = if i + 1 == n { 0 } else { i + 1 };
        let da = wrap(a[j] - a[i]);
        let am = a[i] + 0.5 * da;
        let rm = 0.5 * (r[i] + r[j]);
        let (sn, co) = (kf * am).sin_cos();
        re += rm * co * da;
        im -= rm * sn * da;
    }
    (re, im)
}

/// Polar angle of the mode-`k` lobe tips in the environment, in
/// `(-pi/k, pi/k]` (one of the `k` tips): `-arg(Z_k)/k`.
pub fn env_phase(pts: &[Point2<f64>], k: usize) -> f64 {
    let (re, im) = radius_mode(pts, centroid(pts), k.max(1));
    -im.atan2(re) / k.max(1) as f64
}

/// Number of lobes: the cyclic local maxima of the exterior-angle profile
/// whose prominence is at least 20 % of the profile's peak-to-peak range.
/// A profile flatter than 1e-3 rad peak-to-peak (a circle) has 0 lobes.
pub fn lobe_count_from_angles(theta: &[f64]) -> usize {
    let n = theta.len();
    if n < 3 {
        return 0;
    }
    let (lo, hi) = theta
        .iter()
        .fold((f64::MAX, f64::MIN), |a, v| (a.0.min(*v), a.1.max(*v)));
    let range = hi - lo;
    if !(range > 1e-3) {
        return 0;
    }
    let min_prom = 0.2 * range;
    let mut count = 0;
    for i in 0..n {
        let v = theta[i];
        let prev = theta[(i + n - 1) % n];
        let next = theta[(i + 1) % n];
        if !(v > prev && v >= next) {
            continue;
        }
        // Walk each way until a strictly higher value (or all the way round),
        // tracking the lowest value passed.
        let mut min_l = v;
        let mut min_r = v;
        let mut higher_l = false;
        let mut higher_r = false;
        for s in 1..n {
            let x = theta[(i + n - s) % n];
            if x > v {
                higher_l = true;
                break;
            }
            min_l = min_l.min(x);
        }
        for s in 1..n {
            let x = theta[(i + s) % n];
            if x > v {
                higher_r = true;
                break;
            }
            min_r = min_r.min(x);
        }
        let prom = if higher_l || higher_r {
            v - min_l.max(min_r)
        } else {
            v - lo
        };
        if prom >= min_prom {
            count += 1;
        }
    }
    count
}

/// Number of lobes of a ring from its cell positions (see
/// [`lobe_count_from_angles`]).
pub fn lobe_count(pts: &[Point2<f64>]) -> usize {
    let mut th = vec![0.0; pts.len()];
    exterior_angles(pts, &mut th);
    lobe_count_from_angles(&th)
}

/// Lobe amplitude: RMS of `theta_i - 2 pi / N` over the exterior angles (rad).
pub fn lobe_amplitude_from_angles(theta: &[f64]) -> f64 {
    let n = theta.len() as f64;
    let m = TAU / n;
    (theta.iter().map(|t| (t - m) * (t - m)).sum::<f64>() / n).sqrt()
}

#[cfg(test)]
mod tests {
    use super::super::shape::{radius_ratio, regular_polygon};
    use super::super::testing::lobed;
    use super::*;

    #[test]
    fn analytic_signs_and_ratio() {
        let a = omega_mc_analytic(1.0, 36, 1.0);
        let d = omega_mc_discrete(1.0, 36, 1.0, 3);
        assert!(a < 0.0 && d < 0.0);
        assert!((a + TAU / 36.0).abs() < 1e-15);
        assert!(((d / a) - (1.0 - 0.0452)).abs() < 1e-3, "{}", d / a);
        assert!(omega_mc_analytic(-1.0, 36, 1.0) > 0.0);
    }

    #[test]
    fn exact_pattern_shift_gives_omega_mc() {
        // Directly on an exterior-angle profile.
        let n = 36;
        let mut th0 = vec![0.0; n];
        let mut th1 = vec![0.0; n];
        for i in 0..n {
            th0[i] = 0.3 * (TAU * 3.0 * (i as f64 - 0.0) / n as f64).cos();
            th1[i] = 0.3 * (TAU * 3.0 * (i as f64 - 1.5) / n as f64).cos();
        }
        let d = chain_phase(&th1, 3) - chain_phase(&th0, 3);
        assert!((d - TAU * 1.5 / n as f64).abs() < 1e-12);
    }

    #[test]
    fn lobe_counts() {
        for k in [3usize, 4, 5] {
            let p = lobed(36, k, 0.25, 0.1, 0.0);
            assert_eq!(lobe_count(&p), k, "k = {k}");
            let mut th = vec![0.0; 36];
            exterior_angles(&p, &mut th);
            assert_eq!(dominant_mode(&th), k);
            assert!(lobe_amplitude_from_angles(&th) > 0.01);
        }
        let c = regular_polygon(36);
        assert_eq!(lobe_count(&c), 0);
        let mut th = vec![0.0; 36];
        exterior_angles(&c, &mut th);
        assert!(lobe_amplitude_from_angles(&th) < 1e-12);
        assert!((radius_ratio(&c) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn fast_mode_helpers_match_reference() {
        let n = 36;
        let p = lobed(n, 4, 0.2, 0.3, 0.1);
        let mut th = vec![0.0; n];
        exterior_angles(&p, &mut th);
        let c: Vec<f64> = (0..n).map(|m| (TAU * m as f64 / n as f64).cos()).collect();
        let s: Vec<f64> = (0..n).map(|m| (TAU * m as f64 / n as f64).sin()).collect();
        assert_eq!(dominant_mode_tw(&th, &c, &s), dominant_mode(&th));
        let ctr = centroid(&p);
        let r: Vec<f64> = p.iter().map(|q| (q - ctr).norm()).collect();
        let a: Vec<f64> = p.iter().map(|q| (q.y - ctr.y).atan2(q.x - ctr.x)).collect();
        for k in 1..=18 {
            let (x0, y0) = ring_mode(&th, k);
            let (x1, y1) = ring_mode_tw(&th, k, &c, &s);
            assert!((x0 - x1).abs() < 1e-12 && (y0 - y1).abs() < 1e-12);
            let (x0, y0) = radius_mode(&p, ctr, k);
            let (x1, y1) = radius_mode_pa(&r, &a, k);
            assert!((x0 - x1).abs() < 1e-12 && (y0 - y1).abs() < 1e-12);
        }
    }

    #[test]
    fn the_fft_finds_the_direct_sums_dominant_mode() {
        for (n, k) in [(36, 3), (37, 5), (253, 11), (1000, 3), (4099, 40)] {
            let mut rng = fastrand::Rng::with_seed(n as u64);
            let th: Vec<f64> = (0..n)
                .map(|i| {
                    let a = TAU * (k * i) as f64 / n as f64;
                    0.2 * a.cos() + 0.1 * (2.0 * a).sin() + 0.05 * (rng.f64() - 0.5)
                })
                .collect();
            let c: Vec<f64> = (0..n).map(|m| (TAU * m as f64 / n as f64).cos()).collect();
            let s: Vec<f64> = (0..n).map(|m| (TAU * m as f64 / n as f64).sin()).collect();
            assert_eq!(dominant_mode_tw(&th, &c, &s), dominant_mode(&th), "N {n}");
            assert_eq!(dominant_mode(&th), k, "N {n}");
            let other: Vec<f64> = th.iter().map(|x| x * x - 0.3).collect();
            let corr = circular_correlation(&th, &other);
            for r in [0, 1, n / 2, n - 1] {
                let direct: f64 = (0..n).map(|j| th[(j + r) % n] * other[j]).sum();
                assert!((corr[r] - direct).abs() < 1e-12 * n as f64, "N {n} r {r}");
            }
        }
        assert_eq!(dominant_mode_tw(&[0.0; 40], &[1.0; 40], &[0.0; 40]), 0);
    }

    #[test]
    fn lobe_tip_phase_in_environment() {
        let p = lobed(72, 3, 0.2, 0.4, 0.0);
        assert!(
            (env_phase(&p, 3) - 0.4).abs() < 1e-3,
            "{}",
            env_phase(&p, 3)
        );
    }
}
