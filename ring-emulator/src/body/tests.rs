use super::*;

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
    let dt = period / steps as f64;
    let w = TAU / period;
    let mut start = Vec::new();
    for s in 1..=(2 * steps) {
        if s == steps {
            start = b.positions().iter().map(|p| [p.x, p.y]).collect::<Vec<_>>();
        }
        wave_goals(n, amp, 4.0, w * s as f64 * dt, &mut g);
        b.step(&g, &en, dt).unwrap();
    }
    let end: Vec<[f64; 2]> = b.positions().iter().map(|p| [p.x, p.y]).collect();
    procrustes(&start, &end, None).angle
}

#[test]
fn wave_rotation_print() {
    let cfg = BodyConfig {
        link_length: 1.0,
        ..Default::default()
    };
    for steps in [50, 200, 1000] {
        let r = rotation_per_period(cfg.clone(), 0.25, steps, 10.0);
        eprintln!("stiff viscous steps {steps}: {} deg", r.to_degrees());
    }
    let r2 = rotation_per_period(cfg.clone(), 0.125, 200, 10.0);
    eprintln!("amp 0.125: {} deg", r2.to_degrees());
    let cc = BodyConfig {
        link_length: 1.0,
        friction: Friction::Coulomb,
        ..Default::default()
    };
    let r = rotation_per_period(cc, 0.25, 200, 10.0);
    eprintln!("stiff coulomb: {} deg", r.to_degrees());
    for k in [5.0, 50.0, 500.0] {
        let c = BodyConfig {
            link_length: 1.0,
            servo: ServoModel::TorqueLimited,
            stiffness: k,
            torque_limit: 1e9,
            viscous_coeff: 1.0,
            ..Default::default()
        };
        let r = rotation_per_period(c, 0.25, 1000, 10.0);
        eprintln!("compliant k {k}: {} deg", r.to_degrees());
    }
}

#[test]
fn debug_limp() {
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
        for s in 0..2000 {
            let t = s as f64 * 0.01;
            for (i, gg) in g.iter_mut().enumerate() {
                *gg =
                    TAU / n as f64 + 0.1 + 0.3 * (TAU * 3.0 * i as f64 / n as f64 - 0.5 * t).cos();
            }
            match b.step(&g, &en, 0.01) {
                Ok(r) => {
                    if s % 200 == 0 {
                        eprintln!(
                            "{fr:?} {s} {:?} th0 {:.3} maxth {:.3}",
                            r,
                            b.joint_angles()[0],
                            b.joint_angles().iter().fold(0.0f64, |m, v| m.max(v.abs()))
                        );
                    }
                }
                Err(e) => {
                    eprintln!("{fr:?} step {s}: {e:?} {:?}", b.joint_angles());
                    break;
                }
            }
        }
    }
}
