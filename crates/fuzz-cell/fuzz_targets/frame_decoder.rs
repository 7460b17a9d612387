//! The neighbour frame decoder on raw bytes or a stream built from the
//! input (frames with any values, corrupted, truncated, repeated, of
//! another version), in chunks: `push` and `feed` agree, the counters
//! match the results, every frame is valid and near the bytes it came
//! from (`cell_firmware::invariants::run_decoder`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    cell_firmware::invariants::run_decoder(data);
});
