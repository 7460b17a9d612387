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

/// Steps `body` under a travelling wave of goals, with the joints in
/// `limp` disabled.
fn wave(body: &mut Body, limp: &[usize], steps: usize) {
    let n = body.n;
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
}

/// Steps a ring of `n` cells of `cfg` under [`wave`] and returns the
/// oracle's largest forward difference and backward error over every
/// substep.
fn differences_of(n: usize, cfg: BodyConfig, limp: &[usize], steps: usize) -> (f64, f64) {
    let mut body = Body::circle(n, cfg).unwrap();
    body.check_against_dense_oracle();
    wave(&mut body, limp, steps);
    body.oracle_differences()
}

/// [`differences_of`] a default ring under `friction` and `servo`.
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
    differences_of(n, cfg, limp, steps)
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

/// With friction at the cells only, link N-1 has none about joint N-1, and
/// a limp joint N-1 is moved by the closure alone (the O(N) solve keeps
/// its rate as an unknown for this).
#[test]
fn a_limp_last_joint_without_friction_about_it_solves() {
    for friction in [Friction::Viscous, Friction::Coulomb] {
        let cfg = BodyConfig {
            friction,
            servo: ServoModel::TorqueLimited,
            friction_points_per_link: 0,
            ..BodyConfig::default()
        };
        for n in [3, 4, 36] {
            let (d, r) = differences_of(n, cfg.clone(), &[n - 1, n - 2, 0], 20);
            let forward = if friction == Friction::Coulomb {
                1e-5
            } else {
                1e-9
            };
            assert!(
                d < forward && r < RESIDUAL,
                "{friction:?} n {n}: {d:e} {r:e}"
            );
        }
    }
}

/// A ring of 100,000 cells with a failed actuator (the compliant solve at
/// a ring radius of 1,600 links; the semiseparable solve this replaced
/// found its matrix indefinite there): the cells' friction forces sum to
/// zero, as the system's translation rows say. Not to rounding: in these
/// coordinates a joint rate moves every cell beyond it, so the rounding of
/// each rate moves far cells by up to a ring radius times it, and the
/// stiff Coulomb weights (a cell at rest weighs f / eps_speed) turn that
/// into force. Measured: 3e-10 to 4e-8 of `sum c |v|`.
#[test]
fn a_ring_of_100000_cells_with_a_failed_actuator_balances_its_friction() {
    let n = 100_000;
    for friction in [Friction::Viscous, Friction::Coulomb] {
        let cfg = BodyConfig {
            friction,
            ..BodyConfig::default()
        };
        let mut body = Body::circle(n, cfg).unwrap();
        for _ in 0..3 {
            wave(&mut body, &[17], 1);
            let (net, scale) = body.comp.net_friction_force();
            assert!(net < 1e-6 * scale, "{friction:?}: net {net:e} of {scale:e}");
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
