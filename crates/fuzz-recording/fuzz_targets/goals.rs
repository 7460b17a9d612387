//! The goals.csv reader of `loopy replay` on any bytes: no panic,
//! allocations within a small multiple of the input, every row it returns
//! finite and as wide as the header.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ring_emulator::output::{GoalRow, GoalsReader};

fuzz_target!(|data: &[u8]| {
    fuzz_recording::with_file("goals.csv", data, |p| {
        let Ok(mut r) = GoalsReader::open(p) else {
            return;
        };
        let cells = r.cells();
        let mut row = GoalRow::default();
        while let Ok(true) = r.next_row(&mut row) {
            assert!(row.t.is_finite(), "row t {}", row.t);
            assert!(row.goals.iter().all(|g| g.is_finite()), "{row:?}");
            assert_eq!((row.goals.len(), row.on.len()), (cells, cells));
        }
    });
});
