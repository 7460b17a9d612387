use super::*;
use nalgebra::{Isometry2, Vector2};

#[test]
fn regular_polygon_closes() {
    let b = Body::circle(36, BodyConfig::default()).unwrap();
    let p = b.positions();
    let c: (f64, f64) = p.iter().fold((0.0, 0.0), |a, q| (a.0 + q.x, a.1 + q.y));
    assert!(c.0.abs() < 1e-12 && c.1.abs() < 1e-12);
    for i in 0..36 {
        let d = (p[(i + 1) % 36] - p[i]).norm();
        assert!((d - 0.1).abs() < 1e-12);
    }
}

pub(super) fn wave_goals(n: usize, amp: f64, k: f64, phase: f64, out: &mut [f64]) {
    for (i, g) in out.iter_mut().enumerate() {
        *g = TAU / n as f64 + amp * (TAU * k * i as f64 / n as f64 - phase).cos();
    }
}

/// Rotation (rad) of the cells over one wave period, measured as the
/// Procrustes angle between the labelled shapes one period apart (the
/// labelled shape repeats exactly after a period).
pub(super) fn rotation_per_period(cfg: BodyConfig, amp: f64, steps: usize, period: f64) -> f64 {
    let n = 36;
    let mut b = Body::circle(n, cfg).unwrap();
    let mut g = vec![0.0; n];
    let en = vec![true; n];
    // A negative period reverses the wave.
    let dt = period.abs() / steps as f64;
    let w = TAU / period;
    let mut start = Vec::new();
    for s in 1..=(2 * steps) {
        if s == steps {
            start = b.positions().to_vec();
        }
        wave_goals(n, amp, 4.0, w * s as f64 * dt, &mut g);
        b.step(&g, &en, dt).unwrap();
    }
    procrustes(&start, b.positions(), None).rotation.angle()
}

fn unit(servo: ServoModel, friction: Friction) -> BodyConfig {
    BodyConfig {
        link_length: 1.0,
        servo,
        friction,
        ..Default::default()
    }
}

/// Every servo model with every friction model.
const EVERY_MODEL: [(ServoModel, Friction); 4] = [
    (ServoModel::Stiff, Friction::Viscous),
    (ServoModel::Stiff, Friction::Coulomb),
    (ServoModel::TorqueLimited, Friction::Viscous),
    (ServoModel::TorqueLimited, Friction::Coulomb),
];

/// A circle of `n` default cells under one model.
fn circle(n: usize, servo: ServoModel, friction: Friction) -> Body {
    let config = BodyConfig {
        servo,
        friction,
        ..Default::default()
    };
    Body::circle(n, config).unwrap()
}

fn pts(b: &Body) -> Vec<[f64; 2]> {
    b.positions().iter().map(|p| [p.x, p.y]).collect()
}

#[test]
fn projection_closes_and_keeps_closed_goals() {
    let n = 36;
    let mut proj = shape::Projector::new(n);
    let inv_w = vec![1.0; n];
    // Goals with the 0.1 rad excess and a 3-lobe pattern.
    let mut goal = vec![0.0; n];
    wave_goals(n, 0.4, 3.0, 0.3, &mut goal);
    for g in goal.iter_mut() {
        *g += 0.1;
    }
    let mut th = vec![TAU / n as f64; n];
    let (it, res) = proj.project(&mut th, &goal, &inv_w, 0.1, 1e-13, 50);
    assert!(res < 1e-10, "residual {res} after {it} iterations");
    let off: f64 = goal.iter().zip(&th).map(|(g, t)| g - t).sum::<f64>() / n as f64;
    assert!((off - 0.1).abs() < 1e-3, "offset {off}");
    // Projecting the closed result again (from another start) returns it.
    let closed = th.clone();
    let mut th2 = vec![TAU / n as f64; n];
    let (_, res2) = proj.project(&mut th2, &closed, &inv_w, 0.1, 1e-14, 50);
    assert!(res2 < 1e-10);
    for (a, b) in th2.iter().zip(&closed) {
        assert!((a - b).abs() < 1e-10);
    }
    // Warm start from the solution converges in very few iterations.
    let mut th3 = closed.clone();
    let (it3, _) = proj.project(&mut th3, &goal, &inv_w, 0.1, 1e-13, 50);
    assert!(it3 <= 3, "{it3}");
}

#[test]
fn closure_offset_is_reported() {
    let n = 36;
    let mut b = Body::circle(n, BodyConfig::default()).unwrap();
    let g = vec![TAU / n as f64 + 0.1; n];
    let r = b.step(&g, &vec![true; n], 0.01).unwrap();
    assert!((b.closure_offset() - 0.1).abs() < 1e-9);
    assert!(r.closure_residual < 1e-10);
    // Uniform excess: the shape stays the regular polygon.
    for t in b.joint_angles() {
        assert!((t - TAU / n as f64).abs() < 1e-9);
    }
}

#[test]
fn viscous_step_has_zero_net_force_and_torque() {
    for k in [0usize, 4] {
        zero_net_force_and_torque(k);
    }
}

fn samples(p: &[[f64; 2]], k: usize) -> Vec<[f64; 2]> {
    let frac: Vec<f64> = if k == 0 {
        vec![0.0]
    } else {
        (0..k).map(|q| (q as f64 + 0.5) / k as f64).collect()
    };
    let mut out = vec![Point2::origin(); p.len() * frac.len()];
    sample_points(p, &frac, &mut out);
    out.iter().map(|&q| q.into()).collect()
}

fn zero_net_force_and_torque(k: usize) {
    let n = 36;
    let cfg = BodyConfig {
        friction_points_per_link: k,
        ..unit(ServoModel::Stiff, Friction::Viscous)
    };
    let mut b = Body::circle(n, cfg).unwrap();
    let en = vec![true; n];
    let mut g = vec![0.0; n];
    let c0 = crate::measure::centroid(b.positions());
    for s in 1..=40 {
        let old = samples(&pts(&b), k);
        wave_goals(n, 0.3, 3.0, 0.05 * s as f64, &mut g);
        b.step(&g, &en, 0.01).unwrap();
        let new = samples(&pts(&b), k);
        let m = new.len();
        let c = new.iter().fold((0.0, 0.0), |a, p| {
            (a.0 + p[0] / m as f64, a.1 + p[1] / m as f64)
        });
        let c = nalgebra::Point2::new(c.0, c.1);
        let (mut fx, mut fy, mut tq, mut scale) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..m {
            // Friction force on cell i is -c * displacement / dt.
            let (dx, dy) = (new[i][0] - old[i][0], new[i][1] - old[i][1]);
            let (rx, ry) = (new[i][0] - c.x, new[i][1] - c.y);
            fx += dx;
            fy += dy;
            tq += rx * dy - ry * dx;
            scale += (dx * dx + dy * dy).sqrt() * (rx * rx + ry * ry).sqrt();
        }
        assert!(scale > 1e-6);
        assert!(fx.abs() < 1e-12 && fy.abs() < 1e-12, "{fx} {fy}");
        assert!(
            tq.abs() < 1e-12 * scale.max(1.0),
            "torque {tq} (scale {scale})"
        );
        assert!((c - c0).norm() < 1e-12);
    }
}

#[test]
fn travelling_wave_rotates_cells_backwards() {
    // docs/physics.md: 36 unit links, 4 lobes, amplitude 0.25 rad: -0.883 deg per
    // wave period in the reference prototype. The pattern
    // cos(2 pi 4 i/N - w t) travels towards increasing index (CCW along the
    // cells), and the cells turn clockwise (negative).
    let cfg = unit(ServoModel::Stiff, Friction::Viscous);
    let r = rotation_per_period(cfg.clone(), 0.25, 200, 10.0).to_degrees();
    assert!((r + 0.883).abs() < 0.002, "{r} deg per period");
    // Friction at the cells only: -0.878.
    let c0 = BodyConfig {
        friction_points_per_link: 0,
        ..cfg.clone()
    };
    let r0 = rotation_per_period(c0, 0.25, 200, 10.0).to_degrees();
    assert!((r0 + 0.878).abs() < 0.002, "{r0} deg per period");
    // Reversed wave: reversed rotation.
    let rr = rotation_per_period(cfg.clone(), 0.25, 200, -10.0).to_degrees();
    assert!((rr + r).abs() < 1e-3, "{rr} vs {r}");
    // Rotation ~ amplitude^2.
    let r2 = rotation_per_period(cfg, 0.125, 200, 10.0).to_degrees();
    let ratio = r / r2;
    // A circle does not rotate.
    let r_circle = rotation_per_period(unit(ServoModel::Stiff, Friction::Viscous), 0.0, 50, 10.0);
    assert!(r_circle.abs() < 1e-12, "{r_circle}");
    assert!((ratio - 4.0).abs() < 0.25, "ratio {ratio}");
}

#[test]
fn rotation_is_nearly_step_size_independent() {
    let cfg = unit(ServoModel::Stiff, Friction::Viscous);
    let a = rotation_per_period(cfg.clone(), 0.25, 50, 10.0);
    let b = rotation_per_period(cfg, 0.25, 500, 10.0);
    assert!((a / b - 1.0).abs() < 0.01, "{a} {b}");
}

#[test]
fn metrics_see_opposite_rotation_and_frame_identity() {
    use crate::measure::{Tracker, TrackerConfig};
    let n = 36;
    let mut b = Body::circle(n, unit(ServoModel::Stiff, Friction::Viscous)).unwrap();
    let en = vec![true; n];
    let mut g = vec![0.0; n];
    let period = 10.0;
    let steps = 200;
    let dt = period / steps as f64;
    let mut tr = Tracker::new(n, TrackerConfig::default()).unwrap();
    for s in 1..=(3 * steps) {
        let t = s as f64 * dt;
        wave_goals(n, 0.3, 3.0, TAU * t / period, &mut g);
        b.step(&g, &en, dt).unwrap();
        if s == steps {
            tr.push(t, b.positions()).unwrap();
            tr.start_window();
        } else if s > steps {
            tr.push(t, b.positions()).unwrap();
        }
    }
    let w = tr.window_summary().unwrap();
    let expect_mc = TAU / period / 3.0;
    assert!(w.omega_mc > 0.0 && w.omega_ce < 0.0, "{w:?}");
    assert!((w.omega_mc - expect_mc).abs() < 0.02 * expect_mc, "{w:?}");
    let sum = w.omega_mc + w.omega_ce;
    assert!((w.omega_me - sum).abs() < 0.1 * w.omega_mc.abs(), "{w:?}");
    assert_eq!(tr.last().lobes, 3);
}

#[test]
fn compliant_converges_to_stiff() {
    let stiff = rotation_per_period(unit(ServoModel::Stiff, Friction::Viscous), 0.25, 500, 10.0);
    let mut prev_err = f64::MAX;
    for k in [5.0, 50.0, 500.0] {
        let c = BodyConfig {
            stiffness: k,
            torque_limit: 1e9,
            viscous_coeff: 1.0,
            servo_damping: 0.0,
            ..unit(ServoModel::TorqueLimited, Friction::Viscous)
        };
        let r = rotation_per_period(c, 0.25, 500, 10.0);
        let err = (r - stiff).abs();
        assert!(err < prev_err, "k {k}: {r} vs stiff {stiff}");
        prev_err = err;
    }
    assert!(prev_err < 0.01 * stiff.abs(), "{prev_err}");
    // Static goals: the compliant shape settles on the projection.
    let n = 36;
    let mut g = vec![0.0; n];
    wave_goals(n, 0.3, 3.0, 0.0, &mut g);
    for v in g.iter_mut() {
        *v += 0.1;
    }
    let en = vec![true; n];
    let mut s = Body::circle(n, unit(ServoModel::Stiff, Friction::Viscous)).unwrap();
    s.step(&g, &en, 0.01).unwrap();
    let c = BodyConfig {
        stiffness: 1e4,
        torque_limit: 1e9,
        viscous_coeff: 1.0,
        ..unit(ServoModel::TorqueLimited, Friction::Viscous)
    };
    let mut b = Body::circle(n, c).unwrap();
    for _ in 0..200 {
        b.step(&g, &en, 0.01).unwrap();
    }
    for (a, e) in b.joint_angles().iter().zip(s.joint_angles()) {
        assert!((a - e).abs() < 1e-6, "{a} {e}");
    }
}

#[test]
fn all_limp_nothing_moves() {
    let n = 36;
    for (servo, fr) in EVERY_MODEL {
        let mut b = circle(n, servo, fr);
        let before = pts(&b);
        let mut g = vec![0.0; n];
        wave_goals(n, 0.4, 3.0, 0.0, &mut g);
        for _ in 0..20 {
            b.step(&g, &vec![false; n], 0.01).unwrap();
        }
        for (p, q) in pts(&b).iter().zip(&before) {
            assert!((p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12);
        }
        assert!(b.joint_torques().iter().all(|t| *t == 0.0));
    }
}

#[test]
fn limp_joint_is_pushed_by_neighbours() {
    let n = 36;
    for servo in [ServoModel::Stiff, ServoModel::TorqueLimited] {
        let mut b = Body::circle(
            n,
            BodyConfig {
                servo,
                ..Default::default()
            },
        )
        .unwrap();
        let mut en = vec![true; n];
        en[5] = false;
        let mut g = vec![0.0; n];
        for s in 1..=300 {
            wave_goals(n, 0.4, 3.0, 0.02 * s as f64, &mut g);
            b.step(&g, &en, 0.01).unwrap();
        }
        let th = b.joint_angles();
        assert!(
            (th[5] - TAU / n as f64).abs() > 1e-3,
            "limp joint never moved"
        );
        assert_eq!(b.joint_torques()[5], 0.0);
        assert!(th.iter().all(|t| t.abs() <= 2.2 + 0.05));
    }
}

#[test]
fn torque_saturation_is_reported() {
    let n = 36;
    let mut b = Body::circle(
        n,
        BodyConfig {
            servo: ServoModel::TorqueLimited,
            ..Default::default()
        },
    )
    .unwrap();
    let mut g = vec![TAU / n as f64 + 0.1; n];
    g[7] += 1.0; // 1.0 rad error x 5 N m/rad > 1.5 N m
    b.step(&g, &vec![true; n], 0.01).unwrap();
    assert!(b.saturated()[7]);
    assert!((b.joint_torques()[7] - 1.5).abs() < 1e-12);
    assert!(!b.saturated()[20]);
    // The stiff model reports it too (spring torque over the limit): goals
    // 0.4 rad over the closed ring on every joint.
    let mut s = Body::circle(n, BodyConfig::default()).unwrap();
    let g = vec![TAU / n as f64 + 0.4; n];
    let r = s.step(&g, &vec![true; n], 0.01).unwrap();
    assert!(s.saturated().iter().all(|&x| x) && r.saturated == n);
    assert!(s.joint_torques().iter().all(|t| (t - 1.5).abs() < 1e-12));
}

#[test]
fn coulomb_wave_rotates_and_irls_converges() {
    let n = 36;
    let cfg = unit(ServoModel::Stiff, Friction::Coulomb);
    let r = rotation_per_period(cfg.clone(), 0.25, 200, 10.0);
    assert!(r < -1e-3, "{}", r.to_degrees());
    let mut b = Body::circle(n, cfg).unwrap();
    let mut g = vec![0.0; n];
    for s in 1..=100 {
        wave_goals(n, 0.25, 4.0, 0.05 * s as f64, &mut g);
        let rep = b.step(&g, &vec![true; n], 0.01).unwrap();
        assert!(rep.iterations < 100, "IRLS did not converge: {rep:?}");
    }
    // Torque-limited Coulomb also rotates the same way.
    let c = BodyConfig {
        stiffness: 500.0,
        torque_limit: 1e9,
        coulomb_iterations: 3,
        ..unit(ServoModel::TorqueLimited, Friction::Coulomb)
    };
    let rc = rotation_per_period(c, 0.25, 500, 10.0);
    assert!(
        rc < 0.0 && (rc / r - 1.0).abs() < 0.2,
        "{} vs {}",
        rc.to_degrees(),
        r.to_degrees()
    );
}

#[test]
fn coulomb_ring_can_translate() {
    // A non-symmetric shape change (one lobe growing) under Coulomb friction
    // moves the centroid; under viscous friction it cannot.
    let n = 36;
    let mut moved = [0.0; 2];
    for (slot, fr) in [Friction::Viscous, Friction::Coulomb]
        .into_iter()
        .enumerate()
    {
        let mut b = Body::circle(n, unit(ServoModel::Stiff, fr)).unwrap();
        let c0 = crate::measure::centroid(b.positions());
        let mut g = vec![TAU / n as f64; n];
        for s in 1..=50 {
            for (i, v) in g.iter_mut().enumerate() {
                let x = TAU * i as f64 / n as f64;
                *v = TAU / n as f64 + 0.01 * s as f64 * (x.cos() + 0.5 * (2.0 * x).sin());
            }
            b.step(&g, &vec![true; n], 0.01).unwrap();
        }
        moved[slot] = (crate::measure::centroid(b.positions()) - c0).norm();
    }
    assert!(moved[0] < 1e-12, "viscous centroid moved {}", moved[0]);
    assert!(moved[1] > 1e-3, "coulomb centroid moved only {}", moved[1]);
}

#[test]
fn coulomb_irls_minimises_friction_work() {
    // The IRLS rigid motion is a minimum of sum |R s + t - x|: perturbing it
    // does not lower the objective.
    let n = 24;
    let x: Vec<Point2<f64>> = (0..n)
        .map(|i| {
            let a = TAU * i as f64 / n as f64;
            Point2::new(
                (1.0 + 0.2 * (3.0 * a).cos()) * a.cos(),
                (1.0 + 0.2 * (3.0 * a).cos()) * a.sin(),
            )
        })
        .collect();
    let s: Vec<Point2<f64>> = x
        .iter()
        .enumerate()
        .map(|(i, p)| {
            Point2::new(
                p.x + 0.01 * (i as f64).sin(),
                p.y + 0.01 * (2.0 * i as f64).cos(),
            )
        })
        .collect();
    let mut w = vec![0.0; n];
    let (rig, it) = friction::coulomb_irls(
        &s,
        &x,
        None,
        friction::IrlsParams {
            eps: 1e-12,
            tol: 1e-14,
            max_iter: 500,
        },
        &mut w,
        false,
    );
    assert!(it < 500);
    let cost =
        |r: &Isometry2<f64>| -> f64 { s.iter().zip(&x).map(|(a, b)| (r * a - b).norm()).sum() };
    let c0 = cost(&rig);
    for d in [
        [1e-5, 0.0, 0.0],
        [0.0, 1e-5, 0.0],
        [0.0, 0.0, 1e-5],
        [-1e-5, 0.0, 0.0],
        [0.0, 0.0, -1e-5],
    ] {
        let t = rig.translation.vector;
        let r2 = Isometry2::new(
            Vector2::new(t.x + d[0], t.y + d[1]),
            rig.rotation.angle() + d[2],
        );
        assert!(cost(&r2) >= c0 - 1e-12);
    }
}

#[test]
fn compliant_default_is_stable_at_10ms_with_limp_cells() {
    let n = 36;
    for fr in [Friction::Viscous, Friction::Coulomb] {
        let cfg = BodyConfig {
            servo: ServoModel::TorqueLimited,
            friction: fr,
            ..Default::default()
        };
        let mut b = Body::circle(n, cfg).unwrap();
        let mut g = vec![0.0; n];
        let mut en = vec![true; n];
        for e in en.iter_mut().take(12) {
            *e = false;
        }
        for s in 0..1500 {
            let t = s as f64 * 0.01;
            for (i, gg) in g.iter_mut().enumerate() {
                *gg =
                    TAU / n as f64 + 0.1 + 0.3 * (TAU * 3.0 * i as f64 / n as f64 - 0.5 * t).cos();
            }
            let r = b.step(&g, &en, 0.01).unwrap();
            assert!(r.closure_residual < 1e-9, "{r:?}");
        }
        assert!(b.joint_angles().iter().all(|t| t.abs() < 2.3));
        for i in 0..n {
            let d = (b.positions()[(i + 1) % n] - b.positions()[i]).norm();
            assert!((d - 0.1).abs() < 1e-9);
        }
    }
}

#[test]
fn bad_inputs_are_rejected() {
    assert!(matches!(
        Body::circle(2, BodyConfig::default()),
        Err(BodyError::TooFewCells(2))
    ));
    let bad = BodyConfig {
        link_length: -1.0,
        ..Default::default()
    };
    assert_eq!(
        bad.validate().unwrap_err().to_string(),
        "invalid body config: link_length = -1 must be a number > 0 and <= 10"
    );
    let bad = BodyConfig {
        joint_limit: 4.0,
        ..Default::default()
    };
    assert!(bad.validate().is_err());
    assert!(BodyConfig::default().validate().is_ok());
    let mut b = Body::circle(8, BodyConfig::default()).unwrap();
    let g = vec![TAU / 8.0; 8];
    assert!(matches!(
        b.step(&g[..7], &[true; 8], 0.01),
        Err(BodyError::LengthMismatch {
            expected: 8,
            got: 7
        })
    ));
    assert!(b.step(&g, &[true; 7], 0.01).is_err());
    assert_eq!(b.step(&g, &[true; 8], 0.0), Err(BodyError::NonFinite));
    let mut gn = g.clone();
    gn[2] = f64::NAN;
    assert_eq!(b.step(&gn, &[true; 8], 0.01), Err(BodyError::NonFinite));
}

#[test]
fn cells_are_fastest_in_the_valleys() {
    // Paper: tangential speed is highest in the valleys between lobes and near
    // zero at the lobe tips. Bin each cell's tangential speed by the phase of
    // its joint angle in the travelling wave (tip = goal maximum).
    let n = 36;
    let mut b = Body::circle(n, BodyConfig::default()).unwrap();
    let en = vec![true; n];
    let mut g = vec![0.0; n];
    let period = 9.0;
    let dt = 0.01;
    let steps = (period / dt) as usize;
    let mut tip = (0.0, 0usize);
    let mut valley = (0.0, 0usize);
    let mut all = (0.0, 0usize);
    let mut v = vec![0.0; n];
    for s in 1..=(2 * steps) {
        let t = s as f64 * dt;
        let ph = TAU * t / period;
        wave_goals(n, 0.4, 3.0, ph, &mut g);
        let prev = b.positions().to_vec();
        b.step(&g, &en, dt).unwrap();
        if s > steps {
            crate::measure::tangential_speeds(&prev, b.positions(), dt, &mut v);
            for i in 0..n {
                let c = (TAU * 3.0 * i as f64 / n as f64 - ph).cos();
                all.0 += v[i];
                all.1 += 1;
                if c > 0.9 {
                    tip.0 += v[i];
                    tip.1 += 1;
                } else if c < -0.9 {
                    valley.0 += v[i];
                    valley.1 += 1;
                }
            }
        }
    }
    let (tip, valley, all) = (
        tip.0 / tip.1 as f64,
        valley.0 / valley.1 as f64,
        all.0 / all.1 as f64,
    );
    eprintln!("tangential speed: tips {tip:.2e} m/s, valleys {valley:.2e} m/s, mean {all:.2e} m/s");
    // All negative (clockwise) on average; valleys several times faster.
    assert!(
        all < 0.0 && valley < 0.0,
        "tip {tip} valley {valley} mean {all}"
    );
    assert!(
        valley.abs() > 3.0 * tip.abs(),
        "tip {tip} valley {valley} mean {all}"
    );
}

#[test]
fn large_lobes_stay_well_behaved() {
    // Goals up to +-1.3 rad (big lobes) converge in a few projection
    // iterations and keep the links rigid, in every model.
    let n = 36;
    for (servo, fr) in EVERY_MODEL {
        let mut b = circle(n, servo, fr);
        let en = vec![true; n];
        let mut g = vec![0.0; n];
        let mut maxit = 0;
        for s in 1..=600 {
            wave_goals(n, 1.2, 3.0, 0.01 * s as f64, &mut g);
            for v in g.iter_mut() {
                *v += 0.1;
            }
            let r = b.step(&g, &en, 0.01).unwrap();
            if s > 100 {
                maxit = maxit.max(r.iterations);
            }
            assert!(r.closure_residual < 1e-9, "{servo:?} {fr:?} {r:?}");
        }
        if servo == ServoModel::Stiff && fr == Friction::Viscous {
            assert!(maxit <= 5, "{maxit} projection iterations");
        }
        let p = b.positions();
        for i in 0..n {
            assert!(((p[(i + 1) % n] - p[i]).norm() - 0.1).abs() < 1e-9);
        }
        assert_eq!(crate::measure::lobe_count(p), 3, "{servo:?} {fr:?}");
    }
}

#[test]
fn models_keep_their_names() {
    use strum::{EnumMessage, VariantArray};
    let names: Vec<&str> = Friction::VARIANTS.iter().map(|&f| f.into()).collect();
    assert_eq!(names, ["viscous", "coulomb"]);
    let names: Vec<&str> = ServoModel::VARIANTS.iter().map(|&m| m.into()).collect();
    assert_eq!(names, ["stiff", "torque-limited"]);
    assert_eq!("torque-limited".parse(), Ok(ServoModel::TorqueLimited));
    assert_eq!("coulomb".parse(), Ok(Friction::Coulomb));
    assert!("Coulomb".parse::<Friction>().is_err());
    assert_eq!(Friction::Viscous.get_message(), Some("Isotropic viscous."));
}

/// A long chain's closure cannot reach an absolute 1e-13 (its end point
/// sums N unit links): the projection stops at its rounding instead of
/// running to the cap, in a few iterations at every N.
#[test]
fn the_projection_of_a_long_chain_stops_at_its_rounding() {
    for n in [1000usize, 8000, 100_000] {
        let mut proj = shape::Projector::new(n);
        let inv_w = vec![1.0; n];
        let mut goal = vec![0.0; n];
        wave_goals(n, 0.4, (n / 12) as f64, 0.3, &mut goal);
        for g in goal.iter_mut() {
            *g += 0.1;
        }
        let mut th = vec![TAU / n as f64; n];
        let (first, _) = proj.project(&mut th, &goal, &inv_w, 0.1, 1e-13, 30);
        assert!(first < 30, "{n}: {first} iterations from the circle");
        // A body step's small change of the goals, from the warm shape.
        for (i, g) in goal.iter_mut().enumerate() {
            *g += 1e-3 * (i as f64 * 0.37).sin();
        }
        let (it, res) = proj.project(&mut th, &goal, &inv_w, 0.1, 1e-13, 30);
        assert!(it <= 12, "{n}: {it} iterations");
        // Within the margin of the end point's rounding: eps times the
        // joints' summed distances from joint 0 (about 2 N^2 / pi^2 links
        // of 0.1 m on a circle).
        let rounding = 16.0 * f64::EPSILON * 2.0 * (n * n) as f64 / (PI * PI) * 0.1;
        assert!(res < rounding.max(1e-9), "{n}: closure residual {res}");
    }
}

/// The stiff Coulomb step's Newton solve reaches the minimum IRLS
/// converges to (IRLS run to 1e-15 here), in a few iterations at every
/// ring size, where IRLS needs more the larger the ring.
#[test]
fn coulomb_newton_agrees_with_irls_in_few_iterations() {
    for n in [24usize, 300, 3000] {
        let x: Vec<Point2<f64>> = (0..n)
            .map(|i| {
                let a = TAU * i as f64 / n as f64;
                let r = n as f64 / TAU * (1.0 + 0.2 * (3.0 * a).cos());
                Point2::new(r * a.cos(), r * a.sin())
            })
            .collect();
        let s: Vec<Point2<f64>> = x
            .iter()
            .enumerate()
            .map(|(i, p)| {
                // A shape change, then a small rigid motion the floor undoes.
                let q = Point2::new(
                    p.x + 0.01 * (i as f64).sin(),
                    p.y + 0.01 * (2.0 * i as f64).cos(),
                );
                Isometry2::new(Vector2::new(0.02, -0.01), 1e-3) * q
            })
            .collect();
        let oracle = friction::IrlsParams {
            eps: 1e-9,
            tol: 1e-15,
            max_iter: 100_000,
        };
        let mut w = vec![0.0; n];
        let (want, irls_it) = friction::coulomb_irls(&s, &x, None, oracle, &mut w, false);
        let p = friction::IrlsParams {
            tol: 1e-10,
            max_iter: 100,
            ..oracle
        };
        let (got, it) = friction::coulomb_newton(&s, &x, None, p, &mut w, false);
        let dt = (got.translation.vector - want.translation.vector).amax();
        let da = (got.rotation.angle() - want.rotation.angle()).abs();
        let radius = n as f64 / TAU * 1.2;
        assert!(dt < 1e-9 && da * radius < 1e-9, "{n}: {dt:e}, {da:e}");
        assert!(
            it <= 10,
            "{n}: Newton took {it} iterations (IRLS {irls_it})"
        );
        // Warm from its own weights, the same problem is solved at once.
        let (again, warm_it) = friction::coulomb_newton(&s, &x, None, p, &mut w, true);
        assert!(warm_it <= 3, "{n}: {warm_it}");
        assert!((again.translation.vector - got.translation.vector).amax() < 1e-9);
    }
}
