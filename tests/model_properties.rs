//! Properties of the morphogen update on a ring: locality, conservation of
//! the passive morphogen, the central difference's phase speed, and the ring
//! kernel's bit-identity with the per-cell step.
// Ring code indexes neighbours (i - 1, i + 1), so index loops read best.
#![allow(clippy::needless_range_loop)]
mod common;

use cell_firmware::model::{count_lobes, step_cells, step_ring};
use cell_firmware::{step, CellConfig, Morphogens, Params, Preset};
use common::{bits, run};
use proptest::prelude::*;

fn ring_distance(a: usize, b: usize, n: usize) -> usize {
    let d = a.abs_diff(b);
    d.min(n - d)
}

/// Any finite parameters (stability is irrelevant for these properties).
fn params() -> impl Strategy<Value = Params> {
    (
        (0.0f32..5.0, 0.0f32..600.0, 0.0f32..5.0),
        (-1.0f32..1.0, 0.0f32..600.0, -3.0f32..3.0),
        (0.25f32..2.0, 1e-5f32..1e-3),
    )
        .prop_map(|((ga, gi, gp), (alpha, beta, v), (s, dt))| Params {
            gamma_act: ga,
            gamma_inh: gi,
            gamma_pas: gp,
            alpha,
            beta,
            v,
            s,
            dt,
            cells: 36,
        })
}

fn morphogens() -> impl Strategy<Value = Morphogens> {
    (-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0).prop_map(|(act, inh, pas)| Morphogens {
        act,
        inh,
        pas,
    })
}

fn ring(min: usize, max: usize) -> impl Strategy<Value = Vec<Morphogens>> {
    prop::collection::vec(morphogens(), min..max)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// Cell m's next state does not change when any cell at distance >= 2 changes.
    #[test]
    fn next_state_ignores_cells_two_away(p in params(), cur in ring(5, 40), m_seed in any::<usize>(),
                                          j_seed in any::<usize>(), new in morphogens()) {
        let n = cur.len();
        let m = m_seed % n;
        let far: Vec<usize> = (0..n).filter(|&j| ring_distance(j, m, n) >= 2).collect();
        let j = far[j_seed % far.len()];
        let before = step(cur[m], cur[(m + n - 1) % n], cur[(m + 1) % n], &p);
        let mut changed = cur.clone();
        changed[j] = new;
        let after = step(changed[m], changed[(m + n - 1) % n], changed[(m + 1) % n], &p);
        prop_assert_eq!(bits(before), bits(after));
        // The same through the ring loop.
        let r1 = run(&cur, &p, 1);
        let r2 = run(&changed, &p, 1);
        prop_assert_eq!(bits(r1[m]), bits(r2[m]));
    }

    /// After k steps a change at cell j has reached no cell beyond distance k.
    #[test]
    fn change_spreads_at_most_one_cell_per_step(p in params(), cur in ring(3, 30), j_seed in any::<usize>(),
                                                 new in morphogens(), k in 0usize..8) {
        let n = cur.len();
        let j = j_seed % n;
        let mut changed = cur.clone();
        changed[j] = new;
        let a = run(&cur, &p, k);
        let b = run(&changed, &p, k);
        for i in 0..n {
            if ring_distance(i, j, n) > k {
                prop_assert_eq!(bits(a[i]), bits(b[i]), "cell {} reached from {} in {} steps", i, j, k);
            }
        }
    }

    /// Sum of q_pas is conserved for any v and gamma_pas, to float rounding.
    ///
    /// In exact arithmetic the transport and diffusion terms telescope to
    /// zero around the ring. In f32 each cell's update `qdot*dt + q` rounds
    /// with relative error of a few eps (eps = 2^-24) of the largest magnitude
    /// involved, and the terms of qdot round too; so one step moves the sum by
    /// at most about N * 4 eps * max|q| (max|q*dt| is smaller). Over T steps
    /// the worst case adds up linearly: tolerance T * N * 8 eps * max|q|.
    #[test]
    fn passive_sum_is_conserved(p in params(), cur in ring(3, 64)) {
        let n = cur.len();
        let steps = 200;
        let sum = |r: &[Morphogens]| r.iter().map(|c| c.pas as f64).sum::<f64>();
        let s0 = sum(&cur);
        let mut a = cur.clone();
        let mut b = cur.clone();
        let mut max_abs = 0.0f64;
        for _ in 0..steps {
            step_cells(&a, &mut b, &p).unwrap();
            std::mem::swap(&mut a, &mut b);
            for c in &a {
                max_abs = max_abs.max(c.pas.abs() as f64);
            }
        }
        let tol = steps as f64 * n as f64 * 8.0 * f32::EPSILON as f64 / 2.0 * max_abs.max(1.0);
        prop_assert!((sum(&a) - s0).abs() <= tol, "drift {} > tol {}", (sum(&a) - s0).abs(), tol);
    }

    /// The SoA ring kernel gives the same bits as `step` per cell, N = 3 included.
    #[test]
    fn ring_kernel_is_bit_identical(p in params(), cur in ring(3, 80), steps in 1usize..5) {
        let n = cur.len();
        let mut act: Vec<f32> = cur.iter().map(|c| c.act).collect();
        let mut inh: Vec<f32> = cur.iter().map(|c| c.inh).collect();
        let mut pas: Vec<f32> = cur.iter().map(|c| c.pas).collect();
        let (mut na, mut ni, mut np) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for _ in 0..steps {
            step_ring(&act, &inh, &pas, &mut na, &mut ni, &mut np, &p).unwrap();
            std::mem::swap(&mut act, &mut na);
            std::mem::swap(&mut inh, &mut ni);
            std::mem::swap(&mut pas, &mut np);
        }
        let reference = run(&cur, &p, steps);
        for i in 0..n {
            prop_assert_eq!(bits(reference[i]), [act[i].to_bits(), inh[i].to_bits(), pas[i].to_bits()]);
        }
    }
}

#[test]
fn ring_kernel_bit_identical_at_three_cells() {
    let p = Preset::Calibrated3Lobes.params(3);
    let cur = [
        Morphogens {
            act: 0.3,
            inh: -0.2,
            pas: 1.0,
        },
        Morphogens {
            act: -0.7,
            inh: 0.1,
            pas: 0.5,
        },
        Morphogens {
            act: 0.05,
            inh: 0.4,
            pas: -1.0,
        },
    ];
    let mut next = [Morphogens::default(); 3];
    step_cells(&cur, &mut next, &p).unwrap();
    let (a, i, q) = (cur.map(|c| c.act), cur.map(|c| c.inh), cur.map(|c| c.pas));
    let (mut na, mut ni, mut nq) = ([0.0f32; 3], [0.0f32; 3], [0.0f32; 3]);
    step_ring(&a, &i, &q, &mut na, &mut ni, &mut nq, &p).unwrap();
    for c in 0..3 {
        assert_eq!(
            bits(next[c]),
            [na[c].to_bits(), ni[c].to_bits(), nq[c].to_bits()]
        );
    }
}

/// Phase (rad) of ring mode k of a profile: the argument of its discrete
/// Fourier coefficient sum_m x_m e^{-i 2 pi k m / N}.
fn mode_phase(x: &[f32], k: usize) -> f64 {
    let n = x.len() as f64;
    let (mut re, mut im) = (0.0f64, 0.0f64);
    for (m, &v) in x.iter().enumerate() {
        let a = std::f64::consts::TAU * k as f64 * m as f64 / n;
        re += v as f64 * a.cos();
        im -= v as f64 * a.sin();
    }
    im.atan2(re)
}

/// Transport only: mode k moves along the chain at v sin(2 pi k / N) / (k s)
/// radians of ring angle per time unit (towards lower cell indices for v > 0).
///
/// The passive morphogen with gamma_pas = 0 is pure transport (it has no
/// reaction). For x_m = cos(theta m), theta = 2 pi k / N, central differences
/// give xdot = v (x_{m+1} - x_{m-1}) / (2s), i.e. the mode's complex
/// amplitude grows in phase at omega = v sin(theta) / s, which is the ring
/// angle speed omega / k. Forward Euler multiplies by (1 + i dt omega) per
/// step: phase atan(dt omega) (relative error (dt omega)^2 / 3, about 1e-8
/// here) and a slight amplitude growth that does not affect the phase.
#[test]
fn transport_phase_speed_is_the_central_difference_one() {
    for &(k, n, v, s) in &[
        (3usize, 36u32, 1.0f32, 1.0f32),
        (3, 36, -2.0, 0.75),
        (1, 36, 1.0, 1.0),
        (5, 20, 0.5, 1.0),
    ] {
        let p = Params {
            gamma_act: 0.0,
            gamma_inh: 0.0,
            gamma_pas: 0.0,
            alpha: 0.0,
            beta: 0.0,
            v,
            s,
            dt: 1e-3,
            cells: n,
        };
        let theta = std::f64::consts::TAU * k as f64 / n as f64;
        let mut cur: Vec<Morphogens> = (0..n as usize)
            .map(|m| Morphogens {
                act: 0.0,
                inh: 0.0,
                pas: (theta * m as f64).cos() as f32,
            })
            .collect();
        let steps = 2000;
        let phase0 = mode_phase(&cur.iter().map(|c| c.pas).collect::<Vec<_>>(), k);
        cur = run(&cur, &p, steps);
        let phase1 = mode_phase(&cur.iter().map(|c| c.pas).collect::<Vec<_>>(), k);
        let time = steps as f64 * p.dt as f64;
        // The phase moved by less than pi, so no unwrapping is needed.
        let mut dphi = phase1 - phase0;
        if dphi > std::f64::consts::PI {
            dphi -= std::f64::consts::TAU;
        }
        if dphi < -std::f64::consts::PI {
            dphi += std::f64::consts::TAU;
        }
        let measured = dphi / time / k as f64; // ring angle per time unit
        let expected = v as f64 * theta.sin() / (k as f64 * s as f64);
        assert!(
            (measured - expected).abs() <= 1e-4 * expected.abs(),
            "k {k} N {n} v {v} s {s}: measured {measured}, expected {expected}"
        );
        if k == 3 && n == 36 {
            // 4.5 % slower than the paper's 2 pi v / (N s).
            let paper = std::f64::consts::TAU * v as f64 / (n as f64 * s as f64);
            let slower = 1.0 - measured / paper;
            assert!((slower - 0.0451).abs() < 1e-3, "slower by {slower}");
        }
    }
}

/// Settles a preset's ring from the cells' default initial states (seed 0)
/// for `time` units with the ring kernel; returns q_act.
fn settle(preset: Preset, time: f32) -> Vec<f32> {
    let p = preset.params(36);
    let n = p.cells as usize;
    let init: Vec<Morphogens> = (0..n)
        .map(|i| CellConfig::new(i as u32, p).initial_state())
        .collect();
    let mut act: Vec<f32> = init.iter().map(|c| c.act).collect();
    let mut inh: Vec<f32> = init.iter().map(|c| c.inh).collect();
    let mut pas: Vec<f32> = init.iter().map(|c| c.pas).collect();
    let (mut na, mut ni, mut np) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for _ in 0..(time / p.dt) as usize {
        step_ring(&act, &inh, &pas, &mut na, &mut ni, &mut np, &p).unwrap();
        std::mem::swap(&mut act, &mut na);
        std::mem::swap(&mut inh, &mut ni);
        std::mem::swap(&mut pas, &mut np);
    }
    act
}

fn range(x: &[f32]) -> f32 {
    x.iter().cloned().fold(f32::NEG_INFINITY, f32::max)
        - x.iter().cloned().fold(f32::INFINITY, f32::min)
}

#[test]
fn calibrated_three_lobe_preset_settles_to_three_lobes() {
    let act = settle(Preset::Calibrated3Lobes, 500.0);
    assert_eq!(count_lobes(&act, 1e-3), 3, "act {act:?}");
    assert!(range(&act) > 0.3, "pattern amplitude {}", range(&act));
}

/// The nonlinear counts the calibration documents, for the default seed.
#[test]
fn experiment_presets_settle_to_their_morphology() {
    for (preset, lobes) in [
        (Preset::Calibrated, 3),
        (Preset::Calibrated4Lobes, 4),
        (Preset::Calibrated5Lobes, 5),
        (Preset::CalibratedLargeLobes, 4),
        (Preset::CalibratedConvex, 3),
        (Preset::CalibratedCircle, 0),
    ] {
        let act = settle(preset, 500.0);
        assert_eq!(
            count_lobes(&act, 1e-3),
            lobes,
            "{}: act {act:?}",
            preset.name()
        );
    }
    // Lobe size falls with beta: large > moderate > convex.
    let large = range(&settle(Preset::CalibratedLargeLobes, 500.0));
    let moderate = range(&settle(Preset::Calibrated, 500.0));
    let convex = range(&settle(Preset::CalibratedConvex, 500.0));
    assert!(
        large > moderate && moderate > convex && convex > 0.1,
        "{large} {moderate} {convex}"
    );
}

#[test]
fn paper_preset_relaxes_to_a_circle() {
    let p = Preset::Paper.params(36);
    let n = p.cells as usize;
    let init: Vec<Morphogens> = (0..n)
        .map(|i| CellConfig::new(i as u32, p).initial_state())
        .collect();
    let end = run(&init, &p, (250.0 / p.dt) as usize);
    let act: Vec<f32> = end.iter().map(|c| c.act).collect();
    assert_eq!(count_lobes(&act, 1e-3), 0);
}
