//! Test shapes shared by the measurement tests.

use core::f64::consts::TAU;
use nalgebra::Point2;

/// A closed star-shaped polygon: cell i at polar angle 2 pi i/N + rot,
/// radius 1 + a cos(k (alpha - tip)).
pub(crate) fn lobed(n: usize, k: usize, a: f64, tip: f64, rot: f64) -> Vec<Point2<f64>> {
    (0..n)
        .map(|i| {
            let al = TAU * i as f64 / n as f64 + rot;
            let r = 1.0 + a * (k as f64 * (al - tip)).cos();
            Point2::new(r * al.cos(), r * al.sin())
        })
        .collect()
}

pub(crate) fn rotate(p: &[Point2<f64>], ang: f64, scale: f64, dx: f64) -> Vec<Point2<f64>> {
    let (s, c) = ang.sin_cos();
    p.iter()
        .map(|q| {
            Point2::new(
                scale * (c * q.x - s * q.y) + dx,
                scale * (s * q.x + c * q.y) - dx,
            )
        })
        .collect()
}
