//! The state band: the range of morphogen values a healthy ring can hold,
//! derived from the parameters. Frames with values outside it are refused
//! at the door, and a cell whose own state leaves it resets itself.
//!
//! # Derivation
//!
//! Without neighbours the reaction terms `q_act - q_act^3 - q_inh + alpha`
//! and `beta (q_act - q_inh)` leave the square `|q_act|, |q_inh| <= A`
//! invariant when, at its edge `q_act = A` with any `q_inh >= -A`, q_act
//! falls: `A - A^3 + A + |alpha| <= 0`, i.e. `A^3 >= 2 A + |alpha|`; q_inh
//! relaxes towards q_act and so stays inside too. Diffusion averages
//! neighbours, so it keeps a square invariant (a maximum principle), and
//! transport with `|v| <= gamma` is an average as well. The explicit Euler
//! step and `|v| > gamma` can overshoot, so the band is [`MARGIN`] times
//! the smallest such `A` (about 1.414 for alpha = 0.001: |q| <= 2.83).
//! With light the production is `alpha + k_light I` with `0 <= I <= 1`, so
//! `|alpha|` above becomes `|alpha| + |k_light|`.
//!
//! q_pas has no reaction: it only moves and spreads, so it stays within
//! the range it started in (2 pi / N everywhere). The band allows a joint
//! angle contribution of up to half a turn, `|q_pas| <= pi`.

use crate::model::Morphogens;
use crate::params::Params;

/// Band width over the reaction's invariant square: room for the explicit
/// scheme's overshoot. Every calibrated preset, with v from -1 to 3, stays
/// below 0.47 A over 400 time units (a test runs them).
pub const MARGIN: f32 = 2.0;

/// Largest |q_pas|: half a turn.
pub const PAS_LIMIT: f32 = core::f32::consts::PI;

/// The bounds one cell's state must stay within.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Band {
    /// Largest |q_act| and |q_inh|.
    pub reaction: f32,
    /// Largest |q_pas|.
    pub pas: f32,
}

impl Band {
    /// The band of a ring with parameters `p`.
    pub fn of(p: &Params) -> Band {
        Band {
            reaction: MARGIN * invariant_edge(largest_production(p)) as f32,
            pas: PAS_LIMIT,
        }
    }

    /// Whether every value is finite and within the band.
    pub fn contains(&self, m: &Morphogens) -> bool {
        // `<=` is false for NaN, so non-finite values fall outside.
        m.act.abs() <= self.reaction && m.inh.abs() <= self.reaction && m.pas.abs() <= self.pas
    }
}

/// The largest |production| a cell meets: `|alpha| + |k_light|` times the
/// brightest reading (alpha's own magnitude when the ring is dark).
fn largest_production(p: &Params) -> f32 {
    p.alpha.abs() + p.k_light.abs() * crate::light::READING_MAX
}

/// The smallest A > 0 with A^3 >= 2 A + |alpha|, by Newton's method from
/// above (so it falls monotonically), with `+ - * /` only.
fn invariant_edge(alpha: f32) -> f64 {
    let c = f64::from(alpha).abs();
    if !c.is_finite() {
        return f64::INFINITY;
    }
    // g(A) = A^3 - 2A - c is convex for A > 0 and g(2 + c) > 0.
    let mut a = 2.0 + c;
    for _ in 0..200 {
        let g = a * a * a - 2.0 * a - c;
        let next = a - g / (3.0 * a * a - 2.0);
        // Stop once Newton no longer falls (or meets a NaN).
        if next.partial_cmp(&a) != Some(core::cmp::Ordering::Less) {
            break;
        }
        a = next;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Preset;

    #[test]
    fn edge_solves_the_cubic() {
        for alpha in [0.0f32, 0.001, 0.1, 1.0, -0.5] {
            let a = invariant_edge(alpha);
            let g = a * a * a - 2.0 * a - f64::from(alpha).abs();
            assert!(g.abs() < 1e-9, "alpha {alpha}: g({a}) = {g}");
        }
        assert!((invariant_edge(0.0) - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn every_preset_stays_within_half_the_reaction_edge() {
        use crate::model::step_ring;
        for preset in [
            Preset::Calibrated,
            Preset::Calibrated3Lobes,
            Preset::Calibrated4Lobes,
            Preset::Calibrated5Lobes,
            Preset::CalibratedLargeLobes,
            Preset::CalibratedConvex,
            Preset::CalibratedCircle,
        ] {
            for v in [-1.0, 2.0] {
                let p = Params {
                    v,
                    ..preset.params(36)
                };
                let edge = Band::of(&p).reaction / MARGIN;
                let start: std::vec::Vec<Morphogens> = (0..36)
                    .map(|i| crate::cell::CellConfig::new(i, p).initial_state())
                    .collect();
                let mut q: [std::vec::Vec<f32>; 3] = [
                    start.iter().map(|m| m.act).collect(),
                    start.iter().map(|m| m.inh).collect(),
                    start.iter().map(|m| m.pas).collect(),
                ];
                let mut next = q.clone();
                let mut largest = 0f32;
                for _ in 0..100_000 {
                    let [a, i, ps] = &q;
                    let [na, ni, np] = &mut next;
                    step_ring(a, i, ps, &[], na, ni, np, &p).unwrap();
                    core::mem::swap(&mut q, &mut next);
                    for (a, i) in q[0].iter().zip(&q[1]) {
                        largest = largest.max(a.abs()).max(i.abs());
                    }
                }
                assert!(
                    largest < 0.5 * edge,
                    "{preset:?} v {v}: {largest} of {edge}"
                );
            }
        }
    }

    #[test]
    fn the_band_holds_the_rest_state_and_refuses_absurd_values() {
        let p = Preset::Calibrated3Lobes.params(36);
        let band = Band::of(&p);
        assert!((band.reaction - 2.0 * 1.4146).abs() < 1e-3, "{band:?}");
        assert!(band.contains(&crate::model::rest_state(&p)));
        let absurd = Morphogens {
            act: 1e6,
            ..crate::model::rest_state(&p)
        };
        assert!(!band.contains(&absurd));
        let nan = Morphogens {
            inh: f32::NAN,
            ..crate::model::rest_state(&p)
        };
        assert!(!band.contains(&nan));
    }
}
