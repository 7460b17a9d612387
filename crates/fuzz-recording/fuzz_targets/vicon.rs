//! `recording::read` as ViconCsv on any bytes: no panic, allocations within a
//! small multiple of the input, a refusal names the file, an accepted file
//! is inside every bound and analyses to finite figures
//! (`ring_emulator::recording::invariants`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use ring_emulator::recording::Format;

fuzz_target!(|data: &[u8]| {
    fuzz_recording::recording("vicon.csv", Format::ViconCsv, data);
});
