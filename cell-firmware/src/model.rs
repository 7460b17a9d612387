//! The morphogen update: equations Qad, Qid, Qpd and time_update of the paper.
//!
//! For cell m with neighbours m-1 (left) and m+1 (right):
//!
//! ```text
//! qdot_act = v (a[m+1] - a[m-1]) / (2s) + gamma_act (a[m-1] - 2 a[m] + a[m+1]) / (2s)
//!            + (a[m] - a[m]^3 - i[m] + (alpha + k_light I[m]))
//! qdot_inh = v (i[m+1] - i[m-1]) / (2s) + gamma_inh (i[m-1] - 2 i[m] + i[m+1]) / (2s)
//!            + beta (a[m] - i[m])
//! qdot_pas = v (p[m+1] - p[m-1]) / (2s) + gamma_pas (p[m-1] - 2 p[m] + p[m+1]) / (2s)
//! Q[t+1]   = qdot dt + Q[t]
//! ```
//!
//! Only `+ - * /` on `f32`, in one fixed order shared by [`step`] and
//! [`step_ring`], so every platform and both functions give the same bits.
//! The order is `((v (r - l) + gamma ((l - 2 m) + r)) / (2s) + reaction) dt + q`:
//! transport and diffusion are summed before their common division by 2s.
//!
//! `I[m]` is cell m's own light reading ([`crate::light`]): the one source
//! term from outside the ring, added to the activator's production next to
//! the stimulation alpha. At `k_light = 0` the sum is not formed and alpha
//! is used as it is, so a dark ring gives today's bits whatever it reads.

use crate::params::Params;
use core::fmt;

/// The three morphogen quantities of one cell.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Morphogens {
    /// Activator q_act.
    pub act: f32,
    /// Inhibitor q_inh.
    pub inh: f32,
    /// Passive morphogen q_pas.
    pub pas: f32,
}

/// Errors of the ring kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelError {
    /// The six slices do not all have the same length.
    LengthMismatch,
    /// A ring needs at least 3 cells.
    TooFewCells,
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::LengthMismatch => write!(f, "ring slices differ in length"),
            ModelError::TooFewCells => write!(f, "a ring needs at least 3 cells"),
        }
    }
}

impl core::error::Error for ModelError {}

/// Coefficients read once per call, so the kernel's loop holds no struct loads.
#[derive(Clone, Copy)]
struct Coef {
    two_s: f32,
    v: f32,
    ga: f32,
    gi: f32,
    gp: f32,
    alpha: f32,
    k_light: f32,
    beta: f32,
    dt: f32,
}

impl Coef {
    #[inline(always)]
    fn new(p: &Params) -> Self {
        Coef {
            two_s: 2.0 * p.s,
            v: p.v,
            ga: p.gamma_act,
            gi: p.gamma_inh,
            gp: p.gamma_pas,
            alpha: p.alpha,
            k_light: p.k_light,
            beta: p.beta,
            dt: p.dt,
        }
    }
}

/// The activator's production at light reading `light`: alpha, plus
/// `k_light light` unless the gain is 0 (then alpha's own bits).
#[inline(always)]
fn production(c: Coef, light: f32) -> f32 {
    if c.k_light == 0.0 {
        c.alpha
    } else {
        c.alpha + c.k_light * light
    }
}

// The one place the arithmetic is written. Arguments: left, own, right.
// Transport and diffusion share the one division by 2s: the paper's terms
// v (r - l) / (2s) + gamma (l - 2m + r) / (2s), summed before dividing, which
// halves the divisions (the kernel's bottleneck). `production` is the
// function `production`'s value, computed once per ring when it is dark.
#[inline(always)]
fn act_next(c: Coef, l: f32, m: f32, r: f32, inh: f32, production: f32) -> f32 {
    let qdot =
        (c.v * (r - l) + c.ga * (l - 2.0 * m + r)) / c.two_s + (m - m * m * m - inh + production);
    qdot * c.dt + m
}

#[inline(always)]
fn inh_next(c: Coef, l: f32, m: f32, r: f32, act: f32) -> f32 {
    let qdot = (c.v * (r - l) + c.gi * (l - 2.0 * m + r)) / c.two_s + c.beta * (act - m);
    qdot * c.dt + m
}

#[inline(always)]
fn pas_next(c: Coef, l: f32, m: f32, r: f32) -> f32 {
    let qdot = (c.v * (r - l) + c.gp * (l - 2.0 * m + r)) / c.two_s;
    qdot * c.dt + m
}

/// One explicit Euler step of one cell. `left` is cell m-1, `right` is cell
/// m+1 (the paper's indices), `light` the cell's own reading. Pure: depends
/// on nothing but its arguments.
#[inline]
pub fn step(
    own: Morphogens,
    left: Morphogens,
    right: Morphogens,
    light: f32,
    p: &Params,
) -> Morphogens {
    let c = Coef::new(p);
    step_with(c, own, left, right, production(c, light))
}

#[inline(always)]
fn step_with(
    c: Coef,
    own: Morphogens,
    left: Morphogens,
    right: Morphogens,
    production: f32,
) -> Morphogens {
    Morphogens {
        act: act_next(c, left.act, own.act, right.act, own.inh, production),
        inh: inh_next(c, left.inh, own.inh, right.inh, own.act),
        pas: pas_next(c, left.pas, own.pas, right.pas),
    }
}

/// Cube root by Newton's method in f64 with `+ - * /` only, so it is the
/// same on every target (no libm).
fn cbrt(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let (sign, a) = if x < 0.0 { (-1.0, -x) } else { (1.0, x) };
    // Start above the root: Newton on a convex function then falls monotonically.
    let mut y = if a > 1.0 { a } else { 1.0 };
    for _ in 0..200 {
        let next = (2.0 * y + a / (y * y)) / 3.0;
        if next >= y {
            break;
        }
        y = next;
    }
    sign * y
}

/// The homogeneous rest state: q_act = q_inh = alpha^(1/3) (computed without
/// libm) and q_pas = 2 pi / N, so the joint angles sum to one turn.
pub fn rest_state(p: &Params) -> Morphogens {
    let q = cbrt(p.alpha as f64) as f32;
    Morphogens {
        act: q,
        inh: q,
        pas: core::f32::consts::TAU / p.cells.max(1) as f32,
    }
}

/// One step of a whole ring held as structure-of-arrays slices: cell i's
/// left is i-1 and right is i+1, wrapping around; `light[i]` is cell i's
/// reading, and an empty `light` is a dark ring (every reading 0).
/// Bit-identical to calling [`step`] on each cell (same arithmetic in the
/// same order). The two wrap-around cells are done apart so the interior
/// loop vectorizes.
#[allow(clippy::too_many_arguments)]
pub fn step_ring(
    act: &[f32],
    inh: &[f32],
    pas: &[f32],
    light: &[f32],
    next_act: &mut [f32],
    next_inh: &mut [f32],
    next_pas: &mut [f32],
    p: &Params,
) -> Result<(), ModelError> {
    let n = act.len();
    if inh.len() != n
        || pas.len() != n
        || next_act.len() != n
        || next_inh.len() != n
        || next_pas.len() != n
        || !(light.is_empty() || light.len() == n)
    {
        return Err(ModelError::LengthMismatch);
    }
    if n < 3 {
        return Err(ModelError::TooFewCells);
    }
    let c = Coef::new(p);
    let dark = production(c, 0.0);
    let production_at = |i: usize| light.get(i).map_or(dark, |&l| production(c, l));
    let cell = |i: usize| Morphogens {
        act: act[i],
        inh: inh[i],
        pas: pas[i],
    };
    // Wrap-around cells.
    for (i, l, r) in [(0, n - 1, 1), (n - 1, n - 2, 0)] {
        let s = step_with(c, cell(i), cell(l), cell(r), production_at(i));
        next_act[i] = s.act;
        next_inh[i] = s.inh;
        next_pas[i] = s.pas;
    }
    // Interior: every slice cut to the same length m so bounds checks vanish.
    let m = n - 2;
    let (al, ac, ar) = (&act[..m], &act[1..m + 1], &act[2..m + 2]);
    let (il, ic, ir) = (&inh[..m], &inh[1..m + 1], &inh[2..m + 2]);
    let (pl, pc, pr) = (&pas[..m], &pas[1..m + 1], &pas[2..m + 2]);
    let na = &mut next_act[1..m + 1];
    let ni = &mut next_inh[1..m + 1];
    let np = &mut next_pas[1..m + 1];
    if light.is_empty() || c.k_light == 0.0 {
        for i in 0..m {
            na[i] = act_next(c, al[i], ac[i], ar[i], ic[i], dark);
            ni[i] = inh_next(c, il[i], ic[i], ir[i], ac[i]);
            np[i] = pas_next(c, pl[i], pc[i], pr[i]);
        }
    } else {
        let lc = &light[1..m + 1];
        for i in 0..m {
            na[i] = act_next(c, al[i], ac[i], ar[i], ic[i], production(c, lc[i]));
            ni[i] = inh_next(c, il[i], ic[i], ir[i], ac[i]);
            np[i] = pas_next(c, pl[i], pc[i], pr[i]);
        }
    }
    Ok(())
}

/// One step of a ring held as an array of cells, calling [`step`] per cell
/// with its reading `light[i]` (empty: a dark ring): the centralized
/// reference loop.
pub fn step_cells(
    cur: &[Morphogens],
    light: &[f32],
    next: &mut [Morphogens],
    p: &Params,
) -> Result<(), ModelError> {
    let n = cur.len();
    if next.len() != n || !(light.is_empty() || light.len() == n) {
        return Err(ModelError::LengthMismatch);
    }
    if n < 3 {
        return Err(ModelError::TooFewCells);
    }
    for (i, out) in next.iter_mut().enumerate() {
        let l = cur[(i + n - 1) % n];
        let r = cur[(i + 1) % n];
        *out = step(cur[i], l, r, light.get(i).copied().unwrap_or(0.0), p);
    }
    Ok(())
}

/// Number of lobes of a ring profile: the local maxima around the ring
/// (a plateau counts once). A profile whose range is below `min_amplitude`
/// counts as flat (0 lobes), so rounding noise on a circle is no lobe.
pub fn count_lobes(values: &[f32], min_amplitude: f32) -> usize {
    let n = values.len();
    if n < 3 {
        return 0;
    }
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for &x in values {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    let range = hi - lo;
    if range.is_nan() || range < min_amplitude {
        return 0;
    }
    // A maximum: strictly above the left, not below the right (plateaus once).
    (0..n)
        .filter(|&i| {
            let l = values[(i + n - 1) % n];
            let r = values[(i + 1) % n];
            values[i] > l && values[i] >= r
        })
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Preset;

    #[test]
    fn one_step_by_hand() {
        // s = 1 (2s = 2), dt = 0.5, v = 1, gamma_act = 1, gamma_inh = 2,
        // gamma_pas = 3, alpha = 0.25, beta = 4. All values below are exact
        // in binary, so every intermediate is exact.
        // own = (0.5, 0.25, 1), left = (0, 0, 0), right = (1, 0.5, 2).
        // act: transport 1*(1-0)/2 = 0.5; diffusion 1*(0 - 1 + 1)/2 = 0;
        //      reaction 0.5 - 0.125 - 0.25 + 0.25 = 0.375;
        //      qdot = 0.875; next = 0.875*0.5 + 0.5 = 0.9375
        // inh: transport (0.5-0)/2 = 0.25; diffusion 2*(0 - 0.5 + 0.5)/2 = 0;
        //      reaction 4*(0.5 - 0.25) = 1; qdot = 1.25; next = 0.625 + 0.25 = 0.875
        // pas: transport (2-0)/2 = 1; diffusion 3*(0 - 2 + 2)/2 = 0;
        //      qdot = 1; next = 0.5 + 1 = 1.5
        let p = Params {
            gamma_act: 1.0,
            gamma_inh: 2.0,
            gamma_pas: 3.0,
            alpha: 0.25,
            k_light: 0.0,
            beta: 4.0,
            v: 1.0,
            s: 1.0,
            dt: 0.5,
            cells: 3,
        };
        let own = Morphogens {
            act: 0.5,
            inh: 0.25,
            pas: 1.0,
        };
        let left = Morphogens::default();
        let right = Morphogens {
            act: 1.0,
            inh: 0.5,
            pas: 2.0,
        };
        let n = step(own, left, right, 0.0, &p);
        assert_eq!(
            n,
            Morphogens {
                act: 0.9375,
                inh: 0.875,
                pas: 1.5
            }
        );

        // Light: k_light = 0.5 at reading 0.5 adds 0.25 to the production:
        // act qdot = 0.5 + (0.375 + 0.25) = 1.125, next = 0.5625 + 0.5;
        // inhibitor and passive morphogen unchanged.
        let lit = step(own, left, right, 0.5, &Params { k_light: 0.5, ..p });
        assert_eq!(
            lit,
            Morphogens {
                act: 1.0625,
                inh: 0.875,
                pas: 1.5
            }
        );
        // At gain 0 any reading gives the dark bits.
        assert_eq!(step(own, left, right, 1.0, &p), n);

        // Diffusion alone, uneven neighbours: v = 0, alpha = 0, beta = 0.
        // own = (0,0,0), left = (1, 2, 4), right = (3, 2, 0)
        // act: gamma_act*(1 - 0 + 3)/2 = 2; reaction 0; next = 2*0.5 = 1
        // inh: 2*(2 + 2)/2 = 4; next = 2
        // pas: 3*(4 + 0)/2 = 6; next = 3
        let p2 = Params {
            v: 0.0,
            alpha: 0.0,
            beta: 0.0,
            ..p
        };
        let n = step(
            Morphogens::default(),
            Morphogens {
                act: 1.0,
                inh: 2.0,
                pas: 4.0,
            },
            Morphogens {
                act: 3.0,
                inh: 2.0,
                pas: 0.0,
            },
            0.0,
            &p2,
        );
        assert_eq!(
            n,
            Morphogens {
                act: 1.0,
                inh: 2.0,
                pas: 3.0
            }
        );
    }

    #[test]
    fn rest_state_is_a_fixed_point() {
        let p = Preset::Paper.params(36);
        let r = rest_state(&p);
        assert!((r.act - 0.1).abs() < 1e-7);
        assert_eq!(r.act, r.inh);
        assert!((r.pas - core::f32::consts::TAU / 36.0).abs() < 1e-9);
        let n = step(r, r, r, 0.0, &p);
        assert!((n.act - r.act).abs() < 1e-8 && n.inh == r.inh && n.pas == r.pas);
        assert_eq!(cbrt(-27.0), -3.0);
        assert_eq!(cbrt(8.0), 2.0);
        assert_eq!(cbrt(0.0), 0.0);
    }

    #[test]
    fn ring_kernel_checks_lengths() {
        let p = Preset::Paper.params(3);
        let a = [0.0f32; 3];
        let mut o = [0.0f32; 3];
        let mut o2 = [0.0f32; 3];
        let mut short = [0.0f32; 2];
        assert_eq!(
            step_ring(&a, &a, &a, &[], &mut o, &mut o2, &mut short, &p),
            Err(ModelError::LengthMismatch)
        );
        let s2 = [0.0f32; 2];
        let mut t1 = [0.0f32; 2];
        let mut t2 = [0.0f32; 2];
        let mut t3 = [0.0f32; 2];
        assert_eq!(
            step_ring(&s2, &s2, &s2, &[], &mut t1, &mut t2, &mut t3, &p),
            Err(ModelError::TooFewCells)
        );
    }

    #[test]
    fn lobe_count() {
        assert_eq!(count_lobes(&[0.0; 10], 1e-3), 0);
        assert_eq!(count_lobes(&[0.0, 1.0, 0.0, 1.0, 0.0, 1.0], 1e-3), 3);
        assert_eq!(count_lobes(&[0.0, 1.0, 1.0, 0.0, 0.0, 0.0], 1e-3), 1);
        assert_eq!(count_lobes(&[1.0, 0.0, 0.0, 0.0, 0.0, 1.0], 1e-3), 1);
    }
}
