//! The O(N) solve against the dense oracle, step by step, on moving rings.

use proptest::prelude::*;

use crate::body::{Body, BodyConfig, Friction, ServoModel};

/// Steps a ring of `n` cells under a travelling wave of goals, with the
/// joints in `limp` disabled, and returns the largest relative difference
/// between the linear and the dense solve of any substep.
fn worst_difference(
    n: usize,
    friction: Friction,
    servo: ServoModel,
    limp: &[usize],
    steps: usize,
) -> f64 {
    let cfg = BodyConfig {
        friction,
        servo,
        ..BodyConfig::default()
    };
    let mut body = Body::circle(n, cfg).unwrap();
    body.check_against_dense_oracle();
    let mut enabled = vec![true; n];
    for &i in limp {
        enabled[i % n] = false;
    }
    let mut goals = vec![0.0; n];
    for step in 0..steps {
        let t = step as f64 * 0.1;
        for (i, g) in goals.iter_mut().enumerate() {
            let a = core::f64::consts::TAU * (3.0 * i as f64 / n as f64 - 0.05 * t);
            *g = core::f64::consts::TAU / n as f64 + 0.4 * a.sin();
        }
        body.step(&goals, &enabled, 0.1).unwrap();
    }
    body.oracle_difference()
}

#[test]
fn linear_equals_dense_on_the_lab_ring() {
    for friction in [Friction::Viscous, Friction::Coulomb] {
        for servo in [ServoModel::Stiff, ServoModel::TorqueLimited] {
            // The stiff model solves compliantly only with a limp joint.
            let d = worst_difference(36, friction, servo, &[0, 5, 9], 30);
            assert!(d < 1e-9, "{friction:?} {servo:?}: {d:e}");
            let d = worst_difference(36, friction, ServoModel::TorqueLimited, &[], 30);
            assert!(d < 1e-9, "{friction:?} all enabled: {d:e}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn linear_equals_dense(
        n in 3usize..=253,
        coulomb in any::<bool>(),
        torque_limited in any::<bool>(),
        limp in proptest::collection::vec(0usize..253, 0..12),
    ) {
        let friction = if coulomb { Friction::Coulomb } else { Friction::Viscous };
        let servo = if torque_limited || limp.is_empty() {
            ServoModel::TorqueLimited
        } else {
            ServoModel::Stiff
        };
        let d = worst_difference(n, friction, servo, &limp, 6);
        if d > 3e-10 { eprintln!("WORST n {} {:?} {:?} {}: {:e}", n, friction, servo, limp.len(), d); }
        prop_assert!(d < 1e-7, "n {} {:?} {:?} limp {:?}: {:e}", n, friction, servo, limp, d);
    }
}
