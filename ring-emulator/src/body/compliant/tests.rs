//! The O(N) solve against the dense oracle, system by system, on moving
//! rings.
//!
//! Two measures: the forward difference `max |z_dense - z_linear| /
//! max(|z_dense|, 1e-6)` (slower rates are a ring at rest), and the backward error of the linear solution (its
//! relative residual in the dense oracle's own matrix). Both solves are
//! backward stable, so their forward difference is bounded by the
//! system's condition number times the rounding unit. Under viscous
//! friction they agree to 1e-9. Under Coulomb friction the IRLS weights
//! spread over four decades (a cell at rest weighs f / eps_speed, a moving
//! one f / |v|), the condition number reaches about 1e10, and the forward
//! difference reaches about 1e-6 (measured: up to 1.3e-6 over N = 3..253)
//! while both residuals stay near 1e-16 (at most 1.2e-14 seen): there the
//! backward error is the test, and the forward difference is held to 1e-5.

use proptest::prelude::*;

use crate::body::{Body, BodyConfig, Friction, ServoModel};

/// Steps a ring of `n` cells under a travelling wave of goals, with the
/// joints in `limp` disabled, and returns the oracle's largest forward
/// difference and backward error over every substep.
fn differences(
    n: usize,
    friction: Friction,
    servo: ServoModel,
    limp: &[usize],
    steps: usize,
) -> (f64, f64) {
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
    body.oracle_differences()
}

/// The backward error every linear solve must meet (measured: 3e-16 to
/// 1.2e-14).
const RESIDUAL: f64 = 1e-12;

#[test]
fn linear_equals_dense_on_the_lab_ring() {
    for friction in [Friction::Viscous, Friction::Coulomb] {
        // The stiff model solves compliantly only with a limp joint.
        for (servo, limp) in [
            (ServoModel::Stiff, &[0usize, 5, 9][..]),
            (ServoModel::TorqueLimited, &[0, 5, 9]),
            (ServoModel::TorqueLimited, &[]),
        ] {
            let (d, r) = differences(36, friction, servo, limp, 30);
            assert!(
                d < 1e-9 && r < RESIDUAL,
                "{friction:?} {servo:?} {limp:?}: {d:e} {r:e}"
            );
        }
    }
}

proptest! {
    // A fixed seed: the same rings on every run (PROPTEST_CASES and
    // PROPTEST_RNG_SEED explore more).
    #![proptest_config(ProptestConfig {
        cases: 48,
        rng_seed: proptest::test_runner::RngSeed::Fixed(22),
        ..ProptestConfig::default()
    })]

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
        let (d, r) = differences(n, friction, servo, &limp, 6);
        prop_assert!(r < RESIDUAL, "n {} {:?} {:?} limp {:?}: residual {:e}", n, friction, servo, limp, r);
        let forward = if coulomb { 1e-5 } else { 1e-9 };
        prop_assert!(d < forward, "n {} {:?} {:?} limp {:?}: {:e}", n, friction, servo, limp, d);
    }
}
