//! The paper's qualitative claims on short default runs (fast mode, the
//! calibrated 3-lobe preset, stiff servos, viscous friction).

use std::sync::OnceLock;

use cell_firmware::Preset;
use ring_emulator::jobs::run::{run, RunSpec, TRACE_DT};
use ring_emulator::jobs::Guard;
use ring_emulator::output::Summary;
use ring_emulator::sim::{Mode, RingConfig};

/// Long enough for the 3-lobe pattern to form (about 250 s from noise 0.01)
/// and to settle in the second half.
const SECONDS: f64 = 600.0;

fn summary(preset: Preset, edit: impl FnOnce(&mut RingConfig)) -> Summary {
    let mut ring = RingConfig::new(preset.params(36));
    edit(&mut ring);
    let spec = RunSpec {
        ring,
        mode: Mode::Fast,
        preset: preset.name().into(),
        seconds: SECONDS,
        fail: Vec::new(),
        progress: false,
        trace_every: TRACE_DT,
        trace_layout: Default::default(),
        guard: Guard::default(),
        faults: Default::default(),
        goals: false,
    };
    run(&spec, None).expect("run").summary
}

/// The default 3-lobe run, shared by the tests that read it (run once per
/// test process).
fn default_3_lobes() -> &'static Summary {
    static DEFAULT: OnceLock<Summary> = OnceLock::new();
    DEFAULT.get_or_init(|| summary(Preset::Calibrated3Lobes, |_| {}))
}

#[test]
fn cells_rotate_opposite_to_the_pattern_and_everything_flips_with_v() {
    let fwd = default_3_lobes();
    let back = summary(Preset::Calibrated3Lobes, |r| r.params.v = -1.0);
    assert_eq!(fwd.lobes, 3, "{fwd:?}");
    assert_eq!(back.lobes, 3, "{back:?}");
    // The pattern travels one way along the chain and in the world, the
    // cells turn the other way.
    assert!(fwd.omega_mc < 0.0 && fwd.omega_me < 0.0, "{fwd:?}");
    assert!(fwd.omega_ce > 0.0, "{fwd:?}");
    assert!(fwd.omega_ce.abs() > 0.02 * fwd.omega_me.abs(), "{fwd:?}");
    // Every omega flips sign with v.
    for (a, b) in [
        (fwd.omega_mc, back.omega_mc),
        (fwd.omega_me, back.omega_me),
        (fwd.omega_ce, back.omega_ce),
    ] {
        assert!(a * b < 0.0, "{a} vs {b}");
        assert!((a + b).abs() < 0.1 * a.abs(), "{a} vs {b}");
    }
}

#[test]
fn omega_mc_matches_the_central_difference_phase_speed() {
    let s = default_3_lobes();
    let rel = (s.omega_mc - s.omega_mc_discrete).abs() / s.omega_mc_discrete.abs();
    assert!(
        rel < 0.02,
        "measured {} vs discrete {}",
        s.omega_mc,
        s.omega_mc_discrete
    );
    // The paper's continuum value is further off: 3 lobes on 36 cells move
    // 1 - sin(pi/6)/(pi/6) = 4.5 % slower than 2 pi v / (N s) under the
    // central difference, and the summary carries both.
    let continuum = (s.omega_mc_discrete - s.omega_mc_analytic).abs() / s.omega_mc_analytic.abs();
    assert!((continuum - 0.0451).abs() < 1e-3, "{continuum}");
    let measured = (s.omega_mc - s.omega_mc_analytic).abs() / s.omega_mc_analytic.abs();
    assert!(measured > 0.025 && measured < 0.065, "{measured}");
}

#[test]
fn a_circle_does_not_rotate() {
    let s = summary(Preset::CalibratedCircle, |_| {});
    assert_eq!(s.lobes, 0, "{s:?}");
    assert!(s.omega_ce.abs() < 1e-4, "{s:?}");
    assert!(s.turning_distance < 1e-3, "{s:?}");
}
