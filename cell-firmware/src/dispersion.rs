//! Linear stability of the homogeneous rest state, per ring mode.
//!
//! Linearise the reaction at rest (q_act = q_inh = q = alpha^(1/3)),
//! `f_a = 1 - 3 q^2`. Ring mode k (angle `theta = 2 pi k / N`) sees the
//! paper's `/(2s)` Laplacian as `-lambda_k` with
//! `lambda_k = (2 - 2 cos theta) / (2s)`, so its act/inh Jacobian is
//!
//! ```text
//! [[f_a - gamma_act lambda_k, -1], [beta, -beta - gamma_inh lambda_k]]
//! ```
//!
//! The growth rate is the largest real part of its eigenvalues. Transport
//! moves every morphogen at the same speed, so it adds `i v sin(theta) / s`
//! to both eigenvalues: a phase velocity, never growth. This is the
//! continuous-time rate; explicit Euler follows it for dt within
//! [`Params::max_stable_dt`](crate::params::Params::max_stable_dt).

use crate::model::rest_state;
use crate::params::Params;

/// Growth rate (largest real eigenvalue part, per time unit) of ring mode `k`.
pub fn growth_rate(p: &Params, k: u32) -> f32 {
    growth_rate_at_rest(p, rest_state(p).act, k)
}

/// [`growth_rate`] with the rest state's q (a Newton iteration) computed
/// once by the caller, for scans over every mode.
fn growth_rate_at_rest(p: &Params, q: f32, k: u32) -> f32 {
    let n = p.cells.max(1) as f32;
    let fa = 1.0 - 3.0 * q * q;
    let theta = core::f32::consts::TAU * k as f32 / n;
    let lambda = (2.0 - 2.0 * libm::cosf(theta)) / (2.0 * p.s);
    let a = fa - p.gamma_act * lambda;
    let d = -p.beta - p.gamma_inh * lambda;
    // Jacobian [[a, -1], [beta, d]]: trace a + d, determinant a d + beta.
    let half_tr = 0.5 * (a + d);
    let det = a * d + p.beta;
    let disc = half_tr * half_tr - det;
    if disc >= 0.0 {
        half_tr + libm::sqrtf(disc)
    } else {
        half_tr
    }
}

/// Number of distinct ring modes, k = 0..=N/2.
pub fn mode_count(p: &Params) -> usize {
    p.cells as usize / 2 + 1
}

/// Writes the growth rate of modes k = 0, 1, ... into `out` (as many as fit,
/// at most N/2 + 1) and returns how many were written.
pub fn fill_growth_rates(p: &Params, out: &mut [f32]) -> usize {
    let count = mode_count(p).min(out.len());
    let q = rest_state(p).act;
    for (k, slot) in out[..count].iter_mut().enumerate() {
        *slot = growth_rate_at_rest(p, q, k as u32);
    }
    count
}

/// Summary of the linear stability of a parameter set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Report {
    /// The fastest growing mode with k > 0 and its growth rate, whether
    /// positive or not.
    pub fastest: (u32, f32),
    /// The lowest and highest unstable mode (growth > 0), if any.
    pub band: Option<(u32, u32)>,
    /// How many modes k = 0..=N/2 are unstable.
    pub unstable_modes: u32,
    /// The predicted lobe count: the fastest growing mode k > 0 if it is
    /// unstable, `None` (a circle) otherwise.
    pub lobes: Option<u32>,
}

/// Scans every mode k = 0..=N/2 (no storage needed).
pub fn analyze(p: &Params) -> Report {
    // Every mode k = 0..=N/2, and k = 1 even below 2 cells, so that
    // `fastest` always names a mode.
    let modes = mode_count(p).max(2) as u32;
    let q = rest_state(p).act;
    let mut fastest = (1u32, f32::NEG_INFINITY);
    let mut band: Option<(u32, u32)> = None;
    let mut unstable = 0u32;
    for k in 0..modes {
        let g = growth_rate_at_rest(p, q, k);
        if k > 0 && g > fastest.1 {
            fastest = (k, g);
        }
        if g > 0.0 {
            unstable += 1;
            band = Some(match band {
                None => (k, k),
                Some((lo, _)) => (lo, k),
            });
        }
    }
    Report {
        fastest,
        band,
        unstable_modes: unstable,
        lobes: if fastest.1 > 0.0 {
            Some(fastest.0)
        } else {
            None
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Preset;

    /// The predicted lobe count at (gamma_act, beta) around `base`.
    fn lobes_of(base: Params) -> impl Fn(f32, f32) -> Option<u32> {
        move |gamma_act, beta| {
            analyze(&Params {
                gamma_act,
                beta,
                ..base
            })
            .lobes
        }
    }

    #[test]
    fn mode_scans_equal_growth_rate_bit_for_bit() {
        for &preset in Preset::ALL {
            let p = preset.params(36);
            let mut rates = [0.0f32; 19];
            assert_eq!(fill_growth_rates(&p, &mut rates), 19);
            for (k, g) in rates.iter().enumerate() {
                assert_eq!(g.to_bits(), growth_rate(&p, k as u32).to_bits(), "k {k}");
            }
        }
    }

    #[test]
    fn paper_preset_has_no_unstable_mode() {
        let r = analyze(&Preset::Paper.params(36));
        assert_eq!(r.unstable_modes, 0);
        assert_eq!(r.lobes, None);
        assert!(r.fastest.1 < -0.02 && r.fastest.1 > -0.05, "{r:?}");
    }

    #[test]
    fn calibrated_fastest_mode_is_three_at_gamma_act_1_3() {
        let p = Params {
            gamma_act: 1.3,
            ..Preset::Calibrated.params(36)
        };
        let r = analyze(&p);
        assert_eq!(r.lobes, Some(3), "{r:?}");
        assert_eq!(r.band, Some((2, 3)));
        assert_eq!(analyze(&Preset::Calibrated3Lobes.params(36)).lobes, Some(3));
    }

    #[test]
    fn calibration_table_linear() {
        // docs/calibration.md's table for gamma_inh = 500, s = 1.
        let c = Params {
            s: 1.0,
            ..Preset::Calibrated.params(36)
        };
        let lobes = lobes_of(c);
        assert_eq!(lobes(1.0, 225.0), Some(4));
        assert_eq!(lobes(0.9, 225.0), Some(4));
        assert_eq!(lobes(0.4, 225.0), Some(7));
        assert_eq!(lobes(1.0, 100.0), Some(4));
        assert_eq!(lobes(1.0, 300.0), Some(3));
        assert_eq!(lobes(1.0, 500.0), None);
    }

    #[test]
    fn chosen_calibration_linear() {
        // docs/calibration.md: s = 0.75 gives 6, 4, 3, 3 for gamma_act 0.4, 0.9,
        // 1.0, 1.3 and 4, 3, none for beta 100, 300, 500.
        let c = Preset::Calibrated.params(36);
        let lobes = lobes_of(c);
        let got = [0.4, 0.9, 1.0, 1.3].map(|ga| lobes(ga, 225.0));
        assert_eq!(got, [Some(6), Some(4), Some(3), Some(3)]);
        let got = [100.0, 300.0, 500.0].map(|b| lobes(1.0, b));
        assert_eq!(got, [Some(4), Some(3), None]);
    }

    #[test]
    fn fill_rates() {
        let p = Preset::Calibrated.params(36);
        let mut out = [0.0f32; 40];
        assert_eq!(fill_growth_rates(&p, &mut out), 19);
        assert!(out[0] < 0.0);
        let mut small = [0.0f32; 4];
        assert_eq!(fill_growth_rates(&p, &mut small), 4);
    }
}
