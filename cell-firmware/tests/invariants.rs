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
