//! One cell, configured by the input, fed arbitrary bytes and frames on
//! both sides with ticks in between: its state stays finite and in its
//! band, its goal is its state's and within its limits, what it sends
//! decodes cleanly, and it never stalls past its timeouts
//! (`cell_firmware::invariants::run_cell`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    cell_firmware::invariants::run_cell(data);
});
