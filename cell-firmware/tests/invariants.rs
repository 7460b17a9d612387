//! The fuzz targets' invariants (`cell_firmware::invariants`, shared with
//! crates/fuzz-cell) on random scripts, and the inputs fuzzing found.
use cell_firmware::invariants::{run_cell, run_decoder};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1024))]

    /// Any bytes or built stream, any chunking: `push` and `feed` agree,
    /// the counters match, every frame is valid and near its bytes.
    #[test]
    fn decoder_invariants_hold(data in prop::collection::vec(any::<u8>(), 0..1500)) {
        run_decoder(&data);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// A cell fed arbitrary bytes and frames (wild steps and values,
    /// corrupted copies, its own output, reboots, new parameters) keeps a
    /// finite state in its band, a valid goal within its limits, sends
    /// frames that decode cleanly, and never stalls past its timeouts.
    #[test]
    fn cell_survives_arbitrary_input(data in prop::collection::vec(any::<u8>(), 0..1500)) {
        let run = run_cell(&data);
        prop_assert!(run.ticks > 0);
    }
}

// ---- what fuzzing found ----

/// A cell script (`run_cell`) of the 3-lobe preset with alpha = 1 and
/// v = 20 (band 3.24), two neighbours at q_act = -3.19 and +3.19 pushing
/// its q_act up by transport for 27 steps, then alpha = 0 (band 2.83) and
/// a tick with no frames: the cell kept a state its new band refuses, and
/// sent it until its next step.
fn new_band_script() -> Vec<u8> {
    let mut s = vec![2, 33, 3, 255, 85, 0, 68, 0, 0, 0, 0, 3, 0xC0, 0x40, 7];
    for _ in 0..27 {
        s.extend_from_slice(&[1, 8, 0, 156, 0, 6, 36, 9, 8, 0, 100, 0, 6, 36, 7]);
    }
    s.extend_from_slice(&[6, 1, 0, 0, 7]);
    s
}

#[test]
fn regression_new_parameters_whose_band_refuses_the_state() {
    run_cell(&new_band_script());
}

#[test]
fn new_parameters_whose_band_refuses_the_state_reset_the_cell() {
    use cell_firmware::{Cell, CellConfig, Flags, Frame, Morphogens, Params, Preset, Side};
    let p = Params {
        alpha: 1.0,
        v: 20.0,
        ..Preset::Calibrated3Lobes.params(36)
    };
    let mut cell = Cell::new(CellConfig::new(0, p)).unwrap();
    cell.tick();
    while cell.state().act < 2.9 {
        let frame = |act: f32| {
            let state = Morphogens {
                act,
                inh: 0.0,
                pas: 0.17,
            };
            let step = cell.step_number();
            Frame {
                step,
                state,
                flags: Flags::default(),
            }
            .to_wire()
        };
        let (left, right) = (frame(-3.2), frame(3.2));
        cell.receive(Side::Left, &left);
        cell.receive(Side::Right, &right);
        assert!(cell.tick().advanced);
        assert_eq!(cell.stats().self_resets, 0, "left the band on its own");
    }
    let narrower = Params { alpha: 0.0, ..p };
    cell.set_params(narrower).unwrap();
    assert!(cell.band().contains(&cell.state()), "{:?}", cell.state());
    assert_eq!(cell.stats().self_resets, 1);
    assert!(cell.just_rebooted() && cell.step_number() == 0);
    // Parameters whose band holds the state keep it.
    let before = cell.state();
    cell.set_params(Params {
        alpha: 0.5,
        ..narrower
    })
    .unwrap();
    assert_eq!((cell.state(), cell.stats().self_resets), (before, 1));
}
